"""The ``e2esus`` command.

Subcommands: ``sweep``, ``tf``, ``info``, ``modes``, ``figures`` (and the
ones registered by other modules).  A problem with the input prints one line to stderr and exits
with status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .errors import E2esusError, ModelError

__all__ = ["main"]


def _parse_sets(items):
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ModelError("--set", it, "expected name=value")
        k, v = it.split("=", 1)
        k = k.strip()
        try:
            out[k] = float(v)
        except ValueError:
            raise ModelError("--set", k, f"value {v!r} is not a number") from None
    return out


def _load(args):
    from .modelfile import load_model

    return load_model(args.model, params=_parse_sets(getattr(args, "set", None)))


def _add_model_args(p):
    p.add_argument("model", help="model file (TOML)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (SI units); repeatable")


def _outdir(path):
    if os.path.exists(path) and not os.path.isdir(path):
        raise ModelError(path, "--out", "exists and is not a directory")
    os.makedirs(path, exist_ok=True)
    return path


def cmd_sweep(args):
    """``e2esus sweep``: sweep, write CSV/NPZ and Bode plots; returns the exit status."""
    if not (args.fmin > 0 and args.fmax > args.fmin):
        raise ModelError(args.model, "--fmin/--fmax", f"need 0 < fmin < fmax, got {args.fmin:g}, {args.fmax:g}")
    if args.points < 2:
        raise ModelError(args.model, "--points", f"need at least 2 points, got {args.points}")
    model = _load(args)
    f = np.logspace(np.log10(args.fmin), np.log10(args.fmax), args.points)
    if getattr(args, "drive", None):
        return _sweep_drives(model, f, args)
    from .progress import Reporter, sweep_with_progress

    resp = sweep_with_progress(model, f, Reporter(quiet=args.quiet), outputs=args.output, inputs=args.input,
                               backend=args.backend, threads=args.threads)
    return _write_sweep(resp, model.name, args, kind="response", what="input")


def _write_sweep(resp, name, args, kind, what):
    """Write the CSV, NPZ and one Bode plot per input (or drive) of a sweep."""
    from .plot import bode_plot, save_figure

    out = _outdir(args.out)
    stem = os.path.join(out, name)
    resp.to_csv(f"{stem}_{kind}.csv")
    resp.to_npz(f"{stem}_{kind}.npz")
    files = [f"{stem}_{kind}.csv", f"{stem}_{kind}.npz"]
    for inp in resp.inputs:
        plot = bode_plot(resp, pairs=[(o, inp) for o in resp.outputs], title=f"{name}: {what} {inp}")
        png = f"{stem}_bode_{inp.replace('.', '_')}.png"
        save_figure(plot.figure, png)
        plot.figure.clf()
        files.append(png)
    if not args.quiet:
        for p in files:
            print(p)
    return 0


def _sweep_drives(model, f, args):
    """``sweep --drive NAME``: responses to named input combinations of the model file."""
    if args.input:
        raise ModelError(args.model, "--drive", "give either --drive or --input, not both")
    resp = model.drive_sweep(f, args.drive, outputs=args.output, backend=args.backend, threads=args.threads)
    return _write_sweep(resp, model.name, args, kind="drives", what="drive")


def cmd_tf(args):
    """``e2esus tf``: print a closed-form transfer function in ``s`` (rad/s)."""
    import sympy as sp

    model = _load(args)
    expr = model.transfer_function(args.output, args.input, symbolic=args.symbolic, simplify=not args.no_simplify)
    from .model import TIDY_MAX_REACTIONS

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


def _fmt_list(v):
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_list(x) for x in v) + "]"
    return f"{v:.4g}"


def cmd_info(args):
    """``e2esus info``: parameters, channels and derived quantities (SI units)."""
    model = _load(args)
    info = {
        "name": model.name,
        "description": model.description,
        "file": model.source,
        "parameters": model.parameter_values,
        "inputs": model.inputs,
        "outputs": model.outputs,
        "reactions": list(model.assembly.unknowns),
        "derived": model.derived(),
        "elements": model.element_data(),
        "drives": model.drives,
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{model.name}: {model.description}")
    print(f"file: {model.source}")
    print("parameters:")
    for k, v in model.parameter_values.items():
        print(f"  {k} = {v:g}")
    print("inputs:  " + ", ".join(model.inputs))
    print("outputs: " + ", ".join(model.outputs))
    print(f"T is {len(model.assembly.unknowns)} x {len(model.assembly.unknowns)}")
    if info["derived"]:
        print("derived: " + ", ".join(f"{k}={v:.6g}" for k, v in info["derived"].items()))
    if model.drives:
        print("drives:  " + ", ".join(model.drives))
    print("elements:")
    for el, d in info["elements"].items():
        items = []
        for k, v in d.items():
            if isinstance(v, list):
                items.append(f"{k}={_fmt_list(v)}")
            elif isinstance(v, float):
                items.append(f"{k}={v:.6g}")
            else:
                items.append(f"{k}={v}")
        print(f"  {el}: " + ", ".join(items))
    return 0


def build_parser():
    """Return the ``argparse`` parser of the ``e2esus`` command."""
    p = argparse.ArgumentParser(prog="e2esus", description="Frequency-domain mechanics of suspensions.")
    sub = p.add_subparsers(dest="command", required=True)

    sw = sub.add_parser("sweep", help="frequency sweep: Bode plots (PNG), CSV and NPZ of the response")
    _add_model_args(sw)
    sw.add_argument("--fmin", type=float, default=0.1, help="lowest frequency, Hz (default 0.1)")
    sw.add_argument("--fmax", type=float, default=1000.0, help="highest frequency, Hz (default 1000)")
    sw.add_argument("--points", type=int, default=2000, help="number of log-spaced points (default 2000)")
    sw.add_argument("--output", action="append", help="output channel (repeatable; default all)")
    sw.add_argument("--input", action="append", help="input channel (repeatable; default all)")
    sw.add_argument("--drive", action="append",
                    help="named input combination of the model's [drives] table (repeatable; instead of --input)")
    sw.add_argument("--backend", default="compiled", choices=["compiled", "casadi", "numpy"])
    sw.add_argument("--threads", type=int, default=1, help="worker threads of the compiled backends")
    sw.add_argument("--out", required=True, help="output directory")
    sw.add_argument("--quiet", action="store_true", help="print nothing on success")
    sw.set_defaults(func=cmd_sweep)

    tf = sub.add_parser("tf", help="print a closed-form transfer function in s")
    _add_model_args(tf)
    tf.add_argument("--output", required=True, help="output channel, e.g. mass1.x")
    tf.add_argument("--input", required=True, help="input channel, e.g. top.x")
    tf.add_argument("--symbolic", action="store_true", help="keep parameters as symbols")
    tf.add_argument("--latex", action="store_true", help="print LaTeX")
    tf.add_argument("--no-simplify", action="store_true", help="skip simplification")
    tf.add_argument("--cse", action="store_true",
                    help="print shared sub-expressions first (automatic for large closed forms)")
    tf.set_defaults(func=cmd_tf)

    inf = sub.add_parser("info", help="parameters, channels and derived quantities")
    _add_model_args(inf)
    inf.add_argument("--json", action="store_true", help="print JSON")
    inf.set_defaults(func=cmd_info)

    for register in _extra_commands():
        register(sub)
    return p


def _extra_commands():
    regs = []
    try:
        from .backends.compiled import register_cli  # codegen
    except ImportError:
        pass
    else:
        regs.append(register_cli)
    from .commands import register_cli as modes_and_figures
    from .simulate import register_cli as simulate

    regs.append(modes_and_figures)
    regs.append(simulate)
    return regs


def main(argv=None):
    """Entry point of the ``e2esus`` command; returns the exit status."""
    from threadpoolctl import threadpool_limits

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # e2esus's linear algebra is many small problems: BLAS threads only contend
        with threadpool_limits(limits=1, user_api="blas"):
            return int(args.func(args) or 0)
    except E2esusError as exc:
        print(f"e2esus: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("e2esus: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (e2esus modes ... | head): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
