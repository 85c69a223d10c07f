"""The ``e2esus tf`` subcommand: a closed-form transfer function in ``s``."""

from __future__ import annotations

import sympy as sp

from ..closedform import TIDY_MAX_REACTIONS
from .common import add_model_args, load_model_arg

__all__ = ["register", "cmd_tf"]


def cmd_tf(args):
    """Run ``e2esus tf``: print a closed-form transfer function in ``s`` (rad/s).

    Long chains (more than :data:`e2esus.closedform.TIDY_MAX_REACTIONS` reactions)
    or ``--cse`` print the shared sub-expressions ``x0 = ...`` first and then
    ``H = ...``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``tf`` subparser: the ``output`` and ``input``
        channels and the flags ``symbolic``, ``latex``, ``no_simplify`` and
        ``cse``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.ModelError
        Invalid model file or unknown channel.
    """
    model = load_model_arg(args)
    expr = model.transfer_function(args.output, args.input, symbolic=args.symbolic, simplify=not args.no_simplify)
    if args.cse or len(model.assembly.unknowns) > TIDY_MAX_REACTIONS:
        # long chains: shared sub-expressions once each, then the result
        defs, (body,) = sp.cse(expr, symbols=sp.numbered_symbols("x"))
        show = sp.latex if args.latex else sp.sstr
        for sym, val in defs:
            print(f"{show(sym)} = {show(val)}")
        print(f"H = {show(body)}")
        return 0
    print(sp.latex(expr) if args.latex else sp.sstr(expr))
    return 0


def register(subparsers):
    """Add the ``tf`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    tf = subparsers.add_parser("tf", help="print a closed-form transfer function in s")
    add_model_args(tf)
    tf.add_argument("--output", required=True, help="output channel, e.g. mass1.x")
    tf.add_argument("--input", required=True, help="input channel, e.g. top.x")
    tf.add_argument("--symbolic", action="store_true", help="keep parameters as symbols")
    tf.add_argument("--latex", action="store_true", help="print LaTeX")
    tf.add_argument("--no-simplify", action="store_true", help="skip simplification")
    tf.add_argument("--cse", action="store_true",
                    help="print shared sub-expressions first (automatic for large closed forms)")
    tf.set_defaults(func=cmd_tf)
