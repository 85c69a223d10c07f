"""The ``e2esus sweep`` subcommand: frequency sweep to CSV, NPZ and Bode plots."""

from __future__ import annotations

import numpy as np

from ..analysis.grid import refine_around_resonances
from ..errors import ModelError
from ..progress import Reporter, sweep_with_progress
from .common import (add_band_args, add_model_args, check_band, check_memory, count_arg, load_model_arg,
                     output_directory, safe_output_path, sweep_bytes, threads_arg, write_sweep)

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
        Invalid band (finite, within :data:`~e2esus.model.FREQUENCY_RANGE_HZ`,
        1e-6 Hz to 1e9 Hz), point count (at least 2; the result within
        :func:`~e2esus.cli.common.memory_budget`), thread count (at least 1;
        more than the CPUs are capped with a note on stderr), output
        directory, model file, channel or drive, or both ``--drive`` and
        ``--input`` given.
    e2esus.errors.NumericalError
        The response is not finite; nothing is written.
    """
    check_band(args.fmin, args.fmax, args.model)
    if args.points < 2:
        raise ModelError(args.model, "--points", f"need at least 2 points, got {args.points}")
    threads = threads_arg(args.threads, args.model)
    model = load_model_arg(args)
    drives = getattr(args, "drive", None)
    if drives and args.input:
        raise ModelError(args.model, "--drive", "give either --drive or --input, not both")
    n_out = len(args.output or model.outputs)
    n_in = len(args.input or model.inputs)
    if drives:                      # the inputs the drives use, then one column per drive
        n_in = max(n_in, len(drives))
    if args.backend == "numpy":     # the reference evaluates every channel, then selects
        n_out, n_in = max(n_out, len(model.outputs)), max(n_in, len(model.inputs))
    what = f"a sweep of {args.points} points x {n_out} output(s) x {n_in} input(s)"
    check_memory(sweep_bytes(args.points, n_out, n_in), "--points", args.model, what)
    out = output_directory(args.out)        # before the work: a bad --out fails at once
    safe_output_path(out, model.name, "_response.csv")
    f = np.logspace(np.log10(args.fmin), np.log10(args.fmax), args.points)
    added = None
    if args.grid == "resonances":
        rep = Reporter(quiet=args.quiet)
        with rep.status(f"locating the resonances of {model.name} in {args.fmin:g}-{args.fmax:g} Hz"):
            f, added, _ = refine_around_resonances(model, f)
        check_memory(sweep_bytes(len(f), n_out, n_in), "--points", args.model,
                     f"a sweep of {len(f)} points (with those added around resonances) x {n_out} x {n_in}")
    if drives:
        return _sweep_drives(model, f, added, args, threads)
    resp = sweep_with_progress(model, f, Reporter(quiet=args.quiet), outputs=args.output, inputs=args.input,
                               backend=args.backend, threads=threads)
    resp.added = added
    return write_sweep(resp, model.name, args, kind="response", what="input")


def _sweep_drives(model, f, added, args, threads):
    """``sweep --drive NAME``: responses to named input combinations of the model file."""
    resp = model.drive_sweep(f, args.drive, outputs=args.output, backend=args.backend, threads=threads)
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
    add_band_args(sw)
    sw.add_argument("--points", type=count_arg, default=2000,
                    help="number of log-spaced points (default 2000; the response must fit in 2 GiB of memory, "
                         "or half the physical memory if less)")
    sw.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    sw.add_argument("--input", action="append", help="input channel (repeatable; default all)")
    sw.add_argument("--drive", action="append",
                    help="named input combination of the model's [drives] table (repeatable; instead of --input)")
    sw.add_argument("--grid", default="resonances", choices=["resonances", "exact"],
                    help="resonances (default): add points around every resonance in the band (mode finder), "
                         "so that sharp peaks are resolved; exact: only the log-spaced points")
    sw.add_argument("--backend", default="compiled", choices=["compiled", "casadi", "numpy"])
    sw.add_argument("--threads", type=count_arg, default=1,
                    help="worker threads of the compiled backends (default 1; at most the number of CPUs)")
    sw.add_argument("--out", required=True, help="output directory")
    sw.add_argument("--quiet", action="store_true", help="print nothing on success")
    sw.set_defaults(func=cmd_sweep)
