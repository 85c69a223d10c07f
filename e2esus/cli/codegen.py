"""The ``e2esus codegen`` subcommand: a standalone C evaluator of the frequency response."""

from __future__ import annotations

from pathlib import Path

from ..backends.standalone_c import write_standalone_c
from .common import add_model_args, load_model_arg, output_directory

__all__ = ["register", "cmd_codegen"]


def cmd_codegen(args):
    """Run ``e2esus codegen``: write ``NAME.c`` and ``NAME.h`` into ``--out``.

    The generated functions take frequencies in Hz and parameters in SI units;
    the model's parameter values (with the ``--set`` overrides) are written as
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
        Invalid model file, channel or output directory, or the model cannot
        be translated to C.
    """
    model = load_model_arg(args)
    out = output_directory(args.out)
    name = args.name or getattr(model, "name", None) or Path(args.model).stem
    c_path, h_path = write_standalone_c(
        model.assembly, out, name, source=args.model, inputs=args.input, outputs=args.output,
        defaults=model.parameter_vector())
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
    cg.add_argument("--name", help="base name of the files and prefix of the C symbols (default: model name)")
    cg.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    cg.add_argument("--input", action="append", help="input channel (repeatable; default all)")
    cg.add_argument("--quiet", action="store_true", help="print nothing on success")
    cg.set_defaults(func=cmd_codegen)
