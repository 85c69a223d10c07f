"""The ``e2esus study`` subcommand: Monte Carlo and grid studies of a model on Dask, and their summaries."""

from __future__ import annotations

import os

from ..errors import ModelError, StudyError
from ..progress import Reporter
from .common import load_model_arg, output_directory

__all__ = ["cmd_study", "register"]

#: most columns drawn by default in the histograms and the corner plot
_MAX_HIST, _MAX_CORNER = 9, 6


def _columns(text, known, key):
    cols = [c.strip() for c in text.split(",") if c.strip()]
    if not cols:
        raise StudyError(f"{key}: give comma-separated column names")
    for c in cols:
        if c not in known:
            raise StudyError(f"{key}: no column {c!r} (columns: {', '.join(known)})")
    return cols


def _default_plots(manifest):
    """Histogram columns (the numeric quantities) and corner columns (varied parameters, first quantities)."""
    numeric = {c for c, t in manifest["columns"].items() if t == "double"}
    quants = [c for group in manifest["quantities"] for c in group if c in numeric]
    params = [p for p in manifest["parameters"] if p in numeric]
    hist = quants[:_MAX_HIST]
    corner = (params[:max(1, _MAX_CORNER - 2)] + quants)[:_MAX_CORNER]
    return hist, corner


def write_plots(directory, manifest, hist, corner):
    """Write ``histograms.png`` and ``corner.png`` of the chosen columns into the study directory.

    Returns
    -------
    list of str
        The files written.
    """
    from ..plot import close_figure, corner_plot, save_figure, study_histograms

    from ..studies import read_results       # (Dask and Parquet: imported by the study commands only)

    table = read_results(directory, columns=sorted(set(hist) | set(corner) | {"status"}))
    name = manifest.get("model", {}).get("name", "study")
    written = []
    for stem, cols, draw in (("histograms", hist, study_histograms), ("corner", corner, corner_plot)):
        if len(cols) < (2 if draw is corner_plot else 1):
            continue
        fig = draw(table, cols, title=f"{name}: {table.num_rows} samples").figure
        path = os.path.join(os.fspath(directory), f"{stem}.png")
        try:
            save_figure(fig, path)
        finally:
            close_figure(fig)
        written.append(path)
    return written


def cmd_study(args):
    """Run ``e2esus study``: run or resume a study, or summarise one (``--summary DIR``).

    Parameters
    ----------
    args : argparse.Namespace
        ``model`` with ``set``/``plugin``, ``spec`` (TOML), ``out``
        (directory), ``workers`` (0 = a plain loop), ``scheduler``,
        ``overwrite``, ``max_batches``, ``plot``/``corner``/``no_plot``,
        ``summary`` (a directory), ``json``, ``quiet``.

    Returns
    -------
    int
        0 on success (a study with failed samples included: the summary
        counts them); 2 is returned by the caller for errors.

    Raises
    ------
    e2esus.errors.E2esusError
        A bad model, spec, directory, column or scheduler address.
    """
    from ..studies import load_spec, read_manifest, run_study, summarize

    if args.summary is not None:
        if args.model is not None or args.spec is not None:
            raise StudyError("--summary DIR takes no MODEL or --spec")
        manifest = read_manifest(args.summary)
        summary = summarize(args.summary)
        print(summary.to_json() if args.json else summary.format())
        if args.plot or args.corner:
            known = list(manifest["columns"])
            hist = _columns(args.plot, known, "--plot") if args.plot else []
            corner = _columns(args.corner, known, "--corner") if args.corner else []
            for p in write_plots(args.summary, manifest, hist, corner):
                print(p)
        return 0
    if args.model is None or args.spec is None or args.out is None:
        raise StudyError("give MODEL --spec SPEC --out DIR (or --summary DIR)")
    if args.workers is not None and args.workers < 0:
        raise ModelError(args.model, "--workers", f"must be >= 0, got {args.workers}")
    if args.max_batches is not None and args.max_batches < 1:
        raise ModelError(args.model, "--max-batches", f"must be >= 1, got {args.max_batches}")
    if args.scheduler is not None and args.workers is not None:
        raise ModelError(args.model, "--scheduler", "give --workers or --scheduler, not both")
    model = load_model_arg(args)
    spec = load_spec(args.spec, model)
    out = output_directory(args.out)
    reporter = Reporter(quiet=args.quiet)
    result = run_study(model, spec, out, workers=args.workers, scheduler=args.scheduler, reporter=reporter,
                       overwrite=args.overwrite, max_batches=args.max_batches)
    manifest = result.manifest
    files = []
    if not args.no_plot and manifest["batches_done"]:
        known = list(manifest["columns"])
        hist, corner = _default_plots(manifest)
        if args.plot:
            hist = _columns(args.plot, known, "--plot")
        if args.corner:
            corner = _columns(args.corner, known, "--corner")
        files = write_plots(out, manifest, hist, corner)
    if not args.quiet:
        run = manifest["last_run"]
        print(f"{result.directory}: {run['samples']} samples in {run['batches']} batches "
              f"({run['mode']}, {run['workers'] or 1} worker{'s' if (run['workers'] or 1) > 1 else ''}), "
              f"{run['wall_s']:.1f} s"
              + (f", {run['samples_per_s']:.1f} samples/s" if run["samples_per_s"] else "")
              + f"; {manifest['batches_done']} of {manifest['batches']} batches done ({manifest['state']})")
        for f in run.get("failed_batches", []):
            print(f"e2esus study: warning: task {f['task']} failed: {f['error']} (rerun to retry it)")
        print(summarize(out).format())
        for p in files:
            print(p)
    return 0


def register(subparsers):
    """Add the ``study`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The subcommand registry of :func:`e2esus.cli.build_parser`.
    """
    p = subparsers.add_parser("study", help="Monte Carlo or grid study of a model's parameters on Dask (Parquet "
                                            "results, resumable), or the summary of one (--summary DIR)")
    p.add_argument("model", nargs="?", help="model file (TOML), or the name of a shipped model")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (SI units); repeatable")
    p.add_argument("--plugin", action="append", metavar="FILE_OR_MODULE",
                   help="import a Python file or module that registers element types; repeatable")
    p.add_argument("--spec", metavar="TOML", help="the study specification (see docs/studies.md)")
    p.add_argument("--out", metavar="DIR", help="study directory (study.json, samples/part-*.parquet, plots)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local Dask cluster (default one per core); 0: a plain loop")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--overwrite", action="store_true", help="discard a different study found in DIR")
    p.add_argument("--max-batches", type=int, default=None, metavar="N",
                   help="compute at most N batches now (run again to resume)")
    p.add_argument("--summary", metavar="DIR", help="print the percentiles of a study's columns and its failures")
    p.add_argument("--json", action="store_true", help="with --summary: JSON instead of the table")
    p.add_argument("--plot", metavar="COLS", help="comma-separated columns of histograms.png")
    p.add_argument("--corner", metavar="COLS", help="comma-separated columns of corner.png")
    p.add_argument("--no-plot", action="store_true", help="write no plots after the run")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_study)
