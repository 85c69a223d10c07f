"""The ``e2esus codegen`` subcommand: a standalone C evaluator of the frequency response."""

from __future__ import annotations

import re
from pathlib import Path

from ..backends.standalone_c import write_standalone_c
from ..errors import ModelError
from .common import MAX_NAME, add_model_args, load_model_arg, output_directory, safe_output_path

__all__ = ["register", "cmd_codegen", "c_prefix"]

#: a prefix of C symbols that CasADi also accepts for its function names: a letter, then letters, digits
#: and single underscores between them
C_PREFIX = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")


def c_prefix(name, source, given):
    """The base name of the generated files and prefix of their C symbols.

    Parameters
    ----------
    name : str
        ``--name`` as given, or the model name.
    source : str
        The model file, for the message.
    given : bool
        ``name`` is the ``--name`` option: it must already be a valid
        prefix.  Otherwise (the model name) it is made one: characters other
        than letters and digits become ``_``, runs of ``_`` and leading or
        trailing ones are dropped, ``m`` is put before a leading digit and
        the result is cut to :data:`~e2esus.cli.common.MAX_NAME` characters.

    Returns
    -------
    str
        A string matching :data:`C_PREFIX`, at most ``MAX_NAME`` characters:
        a C identifier, a valid CasADi function name with any suffix
        ``_xxx``, and a safe file-name component.

    Raises
    ------
    e2esus.errors.ModelError
        ``given`` and ``name`` is not a valid prefix (key ``--name``).
    """
    if given:
        if len(name) > MAX_NAME or not C_PREFIX.fullmatch(name):
            shown = repr(name) if len(repr(name)) <= 60 else repr(name)[:57] + "..."
            raise ModelError(source, "--name", f"must be a C identifier of at most {MAX_NAME} characters (a letter, "
                                               f"then letters, digits and single underscores), got {shown}")
        return name
    out = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]", "_", str(name))).strip("_")
    if not out or not out[0].isalpha():
        out = "m" + ("_" if out else "") + out
    return out[:MAX_NAME].rstrip("_")


def cmd_codegen(args):
    """Run ``e2esus codegen``: write ``NAME.c`` and ``NAME.h`` into ``--out``.

    The generated functions take frequencies in Hz and the model's independent
    parameters in SI units (the derived quantities and the statics are computed
    in C; ``NAME_sweep_full`` takes a full parameter vector instead); the
    model's parameter values (with the ``--set`` overrides) are written as
    ``NAME_default_params``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``codegen`` subparser: the ``out`` directory,
        the base ``name`` of the files and C symbols (``None``: the model
        name), the ``output`` and ``input`` channels (``None``: all) and
        ``quiet``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.E2esusError
        Invalid model file, channel or output directory, a ``--name`` that
        is not a C identifier prefix (see :func:`c_prefix`), or the model
        cannot be translated to C.
    """
    if args.name is not None:
        c_prefix(args.name, args.model, given=True)
    model = load_model_arg(args)
    if args.name is not None:
        name = args.name
    else:
        name = c_prefix(getattr(model, "name", None) or Path(args.model).stem, args.model, given=False)
    out = output_directory(args.out)
    for suffix in (".c", ".h"):
        safe_output_path(out, name, suffix)      # inside --out (the prefix has no separator or dot)
    values = model.parameter_values_for()
    try:
        c_path, h_path = write_standalone_c(
            model, out, name, source=args.model, inputs=args.input, outputs=args.output,
            defaults=[values[k] for k in model.parameter_names])
    except OSError as exc:
        raise ModelError(args.model, "--out", f"cannot write into {out}: {exc.strerror or exc}") from None
    if not args.quiet:
        print(c_path)
        print(h_path)
    return 0


def register(subparsers):
    """Add the ``codegen`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    cg = subparsers.add_parser("codegen", help="write a standalone C evaluator (.c and .h) of the frequency response")
    add_model_args(cg)
    cg.add_argument("--out", required=True, help="output directory")
    cg.add_argument("--name", help="base name of the files and prefix of the C symbols: a letter, then letters, "
                         "digits and single underscores, at most 100 characters (default: the model name)")
    cg.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    cg.add_argument("--input", action="append", help="input channel (repeatable; default all)")
    cg.add_argument("--quiet", action="store_true", help="print nothing on success")
    cg.set_defaults(func=cmd_codegen)
