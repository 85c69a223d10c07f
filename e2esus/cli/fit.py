"""The ``e2esus fit`` subcommand: fit model parameters to measured transfer functions."""

from __future__ import annotations

import sys

from ..analysis.fit import check_free, fit, parse_free, read_measurements
from ..errors import ParameterError
from .common import add_model_args, load_model_arg, output_directory, safe_output_path, write_files

__all__ = ["cmd_fit", "register"]


def cmd_fit(args):
    """Run ``e2esus fit``: the JSON of the result, the CSV of data, model and residuals, and the fit plot.

    Parameters
    ----------
    args : argparse.Namespace
        ``model`` (file or shipped name) with ``set`` (start values and
        fixed parameters, SI units), ``data`` (CSV of measured transfer
        functions, see :func:`e2esus.analysis.fit.read_measurements`),
        ``free`` (``NAME`` or ``NAME=LO:HI``, SI units), ``residual``,
        ``backend``, ``max_nfev``, ``scale_covariance``, ``out`` directory,
        ``quiet``.

    Returns
    -------
    int
        The exit status, 0 (also when the solver did not converge: the
        summary, the JSON and a warning on stderr say so).

    Raises
    ------
    e2esus.errors.E2esusError
        A bad model, data file, free parameter (unknown, ``lo >= hi``, start
        outside the bounds) or output directory.
    """
    from ..plot import close_figure, fit_plot, save_figure
    from ..response import atomic_write

    if args.max_nfev is not None and args.max_nfev < 1:
        raise ParameterError(args.model, "--max-nfev", f"must be at least 1, got {args.max_nfev}")
    model = load_model_arg(args)
    free = parse_free(args.free, model.source)
    check_free(model, free, key="--free")
    data = read_measurements(args.data, model)
    out = output_directory(args.out)
    result = fit(model, data, free, residual=args.residual.replace("-", "_"), backend=args.backend,
                 max_nfev=args.max_nfev, scale_covariance=True if args.scale_covariance else None)
    curves = result.curves()

    def write_png(path):
        fig = fit_plot(result, data, curves=curves).figure
        try:
            save_figure(fig, path)
        finally:
            close_figure(fig)

    text = result.to_json()
    files = write_files([
        (safe_output_path(out, model.name, "_fit.json"), lambda p: atomic_write(p, lambda fh: fh.write(text + "\n"))),
        (safe_output_path(out, model.name, "_fit.csv"), lambda p: atomic_write(p, result.write_csv, newline="")),
        (safe_output_path(out, model.name, "_fit_bode.png"), write_png),
    ], model.source)
    if not args.quiet:
        print(result.summary())
        for p in files:
            print(p)
    elif result.warnings:
        for w in result.warnings:
            print(f"e2esus fit: warning: {w}", file=sys.stderr)
    return 0


def register(subparsers):
    """Add the ``fit`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    p = subparsers.add_parser("fit", help="fit model parameters to measured transfer functions (weighted least "
                                          "squares, exact Jacobian): JSON, CSV and plot")
    add_model_args(p)
    p.add_argument("--data", required=True, metavar="CSV",
                   help="measured transfer functions: columns f_hz,output,input,re,im (or mag,phase_deg) and "
                        "optionally sigma, coherence, averages (see docs/fitting.md)")
    p.add_argument("--free", required=True, action="append", metavar="NAME[=LO:HI]",
                   help="a parameter to fit, optionally with bounds in SI units (either may be empty); repeatable; "
                        "its start value is the model's (or --set's)")
    p.add_argument("--residual", default="complex", choices=["complex", "magnitude-phase", "magnitude"],
                   help="residuals: real and imaginary parts (default), magnitude and phase, or magnitude only")
    p.add_argument("--backend", default="compiled", choices=["compiled", "casadi"],
                   help="backend of the responses and their derivatives (default compiled)")
    p.add_argument("--max-nfev", type=int, default=None, metavar="N",
                   help="most residual evaluations (default 100 per free parameter)")
    p.add_argument("--scale-covariance", action="store_true",
                   help="scale the covariance by chi2/dof (the uncertainties then follow the scatter of the "
                        "residuals; always so when the data carry neither sigma nor coherence)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--quiet", action="store_true", help="print nothing on success (warnings go to stderr)")
    p.set_defaults(func=cmd_fit)
