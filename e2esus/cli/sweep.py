"""The ``e2esus sweep`` subcommand: frequency sweep to CSV, NPZ and Bode plots."""

from __future__ import annotations

import numpy as np

from ..analysis.grid import refine_around_resonances
from ..errors import ModelError
from ..progress import Reporter, sweep_with_progress
from .common import add_model_args, load_model_arg, write_sweep

__all__ = ["register", "cmd_sweep"]


def cmd_sweep(args):
    """Run ``e2esus sweep``: sweep the model and write CSV, NPZ and Bode plots.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``sweep`` subparser: the frequency band
        ``fmin``/``fmax`` (Hz), the number of log-spaced ``points`` and the
        ``grid`` (``"resonances"``: points added around every resonance), the
        channels (``output``, ``input``) or named ``drive`` combinations, the
        ``backend`` and its ``threads``, the ``out`` directory and ``quiet``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.ModelError
        Invalid band, point count, model file, channel or drive, or both
        ``--drive`` and ``--input`` given.
    """
    if not (args.fmin > 0 and args.fmax > args.fmin):
        raise ModelError(args.model, "--fmin/--fmax", f"need 0 < fmin < fmax, got {args.fmin:g}, {args.fmax:g}")
    if args.points < 2:
        raise ModelError(args.model, "--points", f"need at least 2 points, got {args.points}")
    model = load_model_arg(args)
    f = np.logspace(np.log10(args.fmin), np.log10(args.fmax), args.points)
    added = None
    if args.grid == "resonances":
        rep = Reporter(quiet=args.quiet)
        with rep.status(f"locating the resonances of {model.name} in {args.fmin:g}-{args.fmax:g} Hz"):
            f, added, _ = refine_around_resonances(model, f)
    if getattr(args, "drive", None):
        return _sweep_drives(model, f, added, args)
    resp = sweep_with_progress(model, f, Reporter(quiet=args.quiet), outputs=args.output, inputs=args.input,
                               backend=args.backend, threads=args.threads)
    resp.added = added
    return write_sweep(resp, model.name, args, kind="response", what="input")


def _sweep_drives(model, f, added, args):
    """``sweep --drive NAME``: responses to named input combinations of the model file."""
    if args.input:
        raise ModelError(args.model, "--drive", "give either --drive or --input, not both")
    resp = model.drive_sweep(f, args.drive, outputs=args.output, backend=args.backend, threads=args.threads)
    resp.added = added
    return write_sweep(resp, model.name, args, kind="drives", what="drive")


def register(subparsers):
    """Add the ``sweep`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    sw = subparsers.add_parser("sweep", help="frequency sweep: Bode plots (PNG), CSV and NPZ of the response")
    add_model_args(sw)
    sw.add_argument("--fmin", type=float, default=0.1, help="lowest frequency, Hz (default 0.1)")
    sw.add_argument("--fmax", type=float, default=1000.0, help="highest frequency, Hz (default 1000)")
    sw.add_argument("--points", type=int, default=2000, help="number of log-spaced points (default 2000)")
    sw.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    sw.add_argument("--input", action="append", help="input channel (repeatable; default all)")
    sw.add_argument("--drive", action="append",
                    help="named input combination of the model's [drives] table (repeatable; instead of --input)")
    sw.add_argument("--grid", default="resonances", choices=["resonances", "exact"],
                    help="resonances (default): add points around every resonance in the band (mode finder), "
                         "so that sharp peaks are resolved; exact: only the log-spaced points")
    sw.add_argument("--backend", default="compiled", choices=["compiled", "casadi", "numpy"])
    sw.add_argument("--threads", type=int, default=1, help="worker threads of the compiled backends")
    sw.add_argument("--out", required=True, help="output directory")
    sw.add_argument("--quiet", action="store_true", help="print nothing on success")
    sw.set_defaults(func=cmd_sweep)
