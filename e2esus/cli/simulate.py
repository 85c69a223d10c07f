"""The ``e2esus simulate`` subcommand: time-domain responses through fitted digital filters."""

from __future__ import annotations

import json
import sys

import numpy as np

from ..analysis.statespace import fit_statespace, read_series, seismic_demo
from ..errors import ModelError
from ..response import atomic_write
from .common import (FREQUENCY_RANGE_HZ, add_model_args, check_band, check_memory, check_number, count_arg,
                     load_model_arg, output_directory, safe_output_path, write_files)

#: the files ``simulate`` writes, after the (made safe) model name
SUFFIXES = ("_simulation.csv", "_filters.json", "_statespace.npz", "_fit.json")

__all__ = ["register", "cmd_simulate"]


def cmd_simulate(args):
    """Run ``e2esus simulate``: fit, discretise and filter; write the time series, the filters and a report.

    Writes ``NAME_simulation.csv`` (time in s, then the input and output
    series in SI units), ``NAME_filters.json``, ``NAME_statespace.npz`` and
    ``NAME_fit.json`` into ``--out``.  Prints a warning to stderr when the
    filters reproduce the model only to worse than 1e-3 (relative).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``simulate`` subparser: the sample ``rate``
        (Hz), the ``input`` series ``CHANNEL=FILE`` or ``seismic_demo``
        channel with its ``duration`` (s) and ``seed``, the fit band
        ``fmin``/``fmax`` (Hz), ``tol``, the ``output`` channels, the
        ``backend``, the ``out`` directory and ``quiet``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    e2esus.errors.ModelError
        Invalid rate (finite, within :data:`~e2esus.model.FREQUENCY_RANGE_HZ`),
        band (finite, within that range, fmin < fmax < rate/2), tolerance
        (0 < tol < 1), duration (finite, > 0, at least 2 samples), seed
        (>= 0), channel, input series, output directory or model file, or a
        record too long for :func:`~e2esus.cli.common.memory_budget`.  Every
        option is checked before any work; nothing is left when a file
        cannot be written.
    """
    fs, src = args.rate, args.model
    lo, hi = FREQUENCY_RANGE_HZ
    check_number(fs, "--rate", src, lo, hi, unit="Hz")
    check_number(args.tol, "--tol", src, 0.0, 1.0, lo_open=True, hi_open=True)
    check_number(args.duration, "--duration", src, 0.0, lo_open=True, unit="s")
    if args.seed < 0:
        raise ModelError(src, "--seed", f"must be >= 0, got {args.seed}")
    fmax = args.fmax if args.fmax is not None else 0.4 * fs
    check_band(args.fmin, fmax, src)
    if not fmax < fs / 2:
        raise ModelError(src, "--fmax", f"need fmax < rate/2 = {fs / 2:g} Hz, got {fmax:g}")
    if args.seismic_demo:
        n_demo = round(args.duration * fs)
        if n_demo < 2:
            raise ModelError(src, "--duration",
                             f"{args.duration!r} s at {fs:g} Hz gives {n_demo} sample(s); need at least 2")
        # the record, its spectrum (complex, several temporaries) and the output table
        check_memory(n_demo * 8 * 8, "--duration", src, f"a record of {n_demo} samples",
                     hint="shorten --duration or lower --rate")
    model = load_model_arg(args)
    series = {}
    for item in args.input or []:
        if "=" not in item:
            raise ModelError(src, "--input", f"expected CHANNEL=FILE, got {item!r}")
        ch, path = item.split("=", 1)
        if ch not in model.inputs:
            raise ModelError(src, "--input", f"unknown input channel {ch!r} (known: {', '.join(model.inputs)})")
        series[ch] = read_series(path, fs)
    if args.seismic_demo:
        ch = args.seismic_demo
        if ch == "auto":   # the first displacement input (the suspension point)
            asm = model.assembly
            disp = [i for i, u in zip(asm.inputs, asm.input_units) if u == "m"]
            if not disp:
                raise ModelError(src, "--seismic-demo", "the model has no displacement input to drive")
            ch = disp[0]
        if ch not in model.inputs:
            raise ModelError(src, "--seismic-demo", f"unknown input channel {ch!r}")
        series[ch] = seismic_demo(args.duration, fs, seed=args.seed)
    if not series:
        raise ModelError(src, "--input", "give --input CHANNEL=FILE or --seismic-demo CHANNEL")
    lengths = {len(v) for v in series.values()}
    if len(lengths) != 1:
        raise ModelError(src, "--input", f"input series have different lengths {sorted(lengths)}")
    n = lengths.pop()
    outputs = args.output or model.outputs
    # the time column, the inputs and the outputs, each twice (the series and the table written)
    check_memory(n * 8 * 2 * (1 + len(series) + len(outputs)), "--input", src,
                 f"{n} samples x {len(series)} input(s) and {len(outputs)} output(s)",
                 hint="use shorter series or fewer outputs")
    out = output_directory(args.out)      # before the fit: a bad --out fails at once
    paths = {sfx: safe_output_path(out, model.name, sfx) for sfx in SUFFIXES}
    fit = fit_statespace(model, args.fmin, fmax, outputs=outputs, inputs=list(series), tol=args.tol,
                         backend=args.backend)
    dig = fit.discretize(fs, fmax=fmax)
    ys = dig.simulate(series)
    t = np.arange(n) / fs
    cols = ["t_s"] + list(series) + list(ys)
    data = np.column_stack([t] + [series[k] for k in series] + [ys[k] for k in ys])
    A, B, C, D = fit.matrices()
    report = {"band_hz": list(fit.band), "states": fit.order, "continuous_error": fit.error,
              "digital_band_hz": list(dig.band), "digital_error": dig.error, "rate_hz": fs,
              "sections": int(sum(len(v) for v in dig.sections.values()))}
    writers = [
        (paths["_simulation.csv"], lambda p: atomic_write(p, lambda fh: np.savetxt(
            fh, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g"))),
        (paths["_filters.json"], dig.to_json),
        (paths["_statespace.npz"], lambda p: atomic_write(p, lambda fh: np.savez(
            fh, A=A, B=B, C=C, D=D, inputs=np.array(fit.inputs), outputs=np.array(fit.outputs)), mode="wb")),
        (paths["_fit.json"], lambda p: atomic_write(p, lambda fh: json.dump(report, fh, indent=1))),
    ]
    files = write_files(writers, src)
    if max(fit.error, dig.error) > 1e-3:
        print(f"e2esus: warning: the filters reproduce the model only to {max(fit.error, dig.error):.1e} "
              f"(relative) over {fit.band[0]:g}-{dig.band[1]:g} Hz: the response spans too many decades for a "
              "sum of sections in double precision; narrow the band (--fmin/--fmax) or choose fewer outputs",
              file=sys.stderr)
    if not args.quiet:
        print(f"state space: {fit.order} states, max relative error {fit.error:.2e} over "
              f"{fit.band[0]:g}-{fit.band[1]:g} Hz")
        print(f"digital filters at {fs:g} Hz: {report['sections']} sections, max relative error "
              f"{dig.error:.2e} up to {dig.band[1]:g} Hz")
        for p in files:
            print(p)
    return 0


def register(subparsers):
    """Add the ``simulate`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    p = subparsers.add_parser("simulate", help="time-domain response through fitted digital filters")
    add_model_args(p)
    p.add_argument("--input", action="append", metavar="CHANNEL=FILE",
                   help="input time series (one value per line, or t,value), sampled at --rate; repeatable")
    p.add_argument("--seismic-demo", metavar="CHANNEL", nargs="?", const="auto",
                   help="drive CHANNEL (default: the first displacement input) with a synthetic ground-motion record")
    p.add_argument("--duration", type=float, default=100.0, help="length of the demo record, s (default 100; > 0)")
    p.add_argument("--seed", type=count_arg, default=0, help="random seed of the demo record")
    p.add_argument("--rate", type=float, required=True, help="sample rate, Hz (1e-06-1e+09)")
    p.add_argument("--fmin", type=float, default=0.01, help="low edge of the fit band, Hz (default 0.01)")
    p.add_argument("--fmax", type=float, default=None, help="high edge of the fit band, Hz (default 0.4 rate)")
    p.add_argument("--tol", type=float, default=1e-6,
                   help="target relative error of the fit (default 1e-6; 0 < tol < 1)")
    p.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    p.add_argument("--backend", default="numpy", choices=["compiled", "casadi", "numpy"],
                   help="backend of the exact response (default numpy)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_simulate)
