"""The ``e2esus figures`` subcommand: recompute the note's figures (LIGO-T990014)."""

from __future__ import annotations

import os

from ..errors import ModelError
from ..figures import build_figures
from ..progress import Reporter
from .common import output_directory

__all__ = ["register", "cmd_figures"]


def cmd_figures(args):
    """Run ``e2esus figures``: recompute the note's figures (LIGO-T990014) (PNG) and ``index.html`` into ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``figures`` subparser: the ``out`` directory,
        the figure numbers ``only`` (``None``: all), the ``models`` directory,
        the ``backend`` and ``quiet``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.E2esusError
        A figure's model cannot be loaded or evaluated, an unknown figure
        number, or the output directory cannot be created or written (the
        file names are fixed, ``figNN.png`` and ``index.html``, always
        inside ``--out``).
    """
    rep = Reporter(quiet=args.quiet)
    out = output_directory(args.out)
    try:
        done = build_figures(out, only=args.only, models_dir=args.models, backend=args.backend, reporter=rep)
    except OSError as exc:
        raise ModelError(out, "--out", f"cannot write the figures: {exc.strerror or exc}") from None
    if not args.quiet:
        for number, path, text in done:
            print(f"Fig. {number}: {path}" if path else f"Fig. {number}: {text}")
        print(os.path.join(out, "index.html"))
    return 0


def register(subparsers):
    """Add the ``figures`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    fg = subparsers.add_parser("figures", help="recompute the note's figures (LIGO-T990014) (PNG) and write index.html")
    fg.add_argument("--out", required=True, help="output directory")
    fg.add_argument("--only", action="append", metavar="N", help="figure number (repeatable; default all)")
    fg.add_argument("--models", default=None, help="directory of the model files (default: the shipped models)")
    fg.add_argument("--backend", default="compiled", choices=["compiled", "casadi", "numpy"])
    fg.add_argument("--quiet", action="store_true", help="print nothing on success")
    fg.set_defaults(func=cmd_figures)
