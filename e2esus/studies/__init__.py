"""Parameter studies: Monte Carlo samples and grids of a model's parameters, run on Dask.

``e2esus.study(model, spec, out)`` (and ``e2esus study MODEL --spec
study.toml --out DIR``) samples the parameters a specification names
(:mod:`~e2esus.studies.spec`), computes per sample the quantities it asks
for (:mod:`~e2esus.studies.quantities`: mode frequencies and Q, responses,
thermal noise, user functions) in batches on a Dask cluster (a local one
by default) or in a plain loop, and writes one Parquet file per batch
(:mod:`~e2esus.studies.runner`); :mod:`~e2esus.studies.results` reads and
summarises them, :func:`e2esus.plot.study_histograms` and
:func:`e2esus.plot.corner_plot` draw them.

The specification format, the results' layout and the scaling numbers: :doc:`/studies` (``docs/studies.md``).
"""

from __future__ import annotations

from pathlib import Path

from .quantities import QUANTITY_KINDS, Quantity, register_quantity
from .results import StudyResult, Summary, read_manifest, read_results, summarize
from .runner import run_study
from .spec import StudySpec, load_spec, parse_spec

__all__ = ["study", "run_study", "load_spec", "parse_spec", "StudySpec", "StudyResult", "read_results",
           "read_manifest", "summarize", "Summary", "Quantity", "register_quantity", "QUANTITY_KINDS"]


def study(model, spec, out, *, workers=None, scheduler=None, client=None, reporter=None, overwrite=False,
          max_batches=None):
    """Run (or resume) a parameter study and write its results.

    Parameters
    ----------
    model : Model or str
        A model, or a model file / shipped model name (:func:`e2esus.load_model`).
    spec : StudySpec, dict or str or path
        The specification: parsed, as a dict of the TOML structure, or a TOML file.
    out : str or path
        Study directory: ``study.json`` and ``samples/part-*.parquet``.
    workers : int, optional
        Worker processes of a local Dask cluster (default one per core); ``0``
        runs a plain loop in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler.
    client : dask.distributed.Client, optional
    reporter : e2esus.progress.Reporter, optional
        Progress bar (samples per second).
    overwrite : bool
        Discard a different study found in ``out``.
    max_batches : int, optional
        Compute at most this many batches now (resume later).

    Returns
    -------
    StudyResult
        ``.table()`` (pyarrow), ``.summary()``, ``.manifest``.

    Raises
    ------
    ModelError
        A wrong key or value in the specification (one line naming it).
    StudyError
        ``out`` holds another study, or the scheduler cannot be reached.
    """
    if isinstance(model, (str, Path)):
        from ..modelfile import load_model

        model = load_model(model)
    if isinstance(spec, (str, Path)):
        spec = load_spec(spec, model)
    elif isinstance(spec, dict):
        spec = parse_spec(spec, model)
    return run_study(model, spec, out, workers=workers, scheduler=scheduler, client=client, reporter=reporter,
                     overwrite=overwrite, max_batches=max_batches)
