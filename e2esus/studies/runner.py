"""Running a study: batches of samples on Dask (or in process), written as Parquet, resumable.

Layout of a study directory ``DIR``::

    DIR/study.json                 manifest: spec, fingerprint, columns, batches, state, timings
    DIR/samples/part-000000.parquet  one file per batch, rows in sample order

The client (the process that runs :func:`run_study`) prepares the
quantities once (checks, evaluators built and compiled), ships one
:class:`StudyTask` to every worker (``Client.scatter(..., broadcast=True)``:
the model without its caches, the sampler, the evaluators as their C
source), submits one task per batch and writes each batch's table as it
arrives, through a temporary name and a rename.  Workers write nothing,
so no shared file system is assumed.  Only ``DIR`` is written.

A batch's samples depend only on the spec (see :mod:`e2esus.studies.spec`),
and every sample is computed with one BLAS thread, so the results are the
same bit for bit whatever the number of workers, in a plain loop
(``workers=0``) or after a resume: a study restarted with the same spec
and model computes only the batches whose files are missing.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from threadpoolctl import threadpool_limits

from ..errors import StudyError
from ..response import atomic_write
from .quantities import SampleFailure, make_quantities
from .results import MANIFEST, PARTS, StudyResult
from .spec import StudySpec

__all__ = ["StudyTask", "run_study", "schema", "model_identity"]

#: version of the directory layout
LAYOUT_VERSION = 1


def model_identity(model):
    """A JSON-able description of the model that a resumed study must match."""
    return {"name": model.name, "source": os.path.basename(model.source),
            "parameters": {k: repr(float(v)) for k, v in sorted(model.parameter_values.items())},
            "elements": [f"{e.name}:{type(e).__name__}" for e in model.elements],
            "inputs": list(model.inputs), "outputs": list(model.outputs)}


class StudyTask:
    """Everything a worker needs to compute batches: model, sampler, prepared quantities.

    Parameters
    ----------
    model : Model
        The model at the study's base parameters.
    spec : StudySpec
    quantities : list of Quantity
        Prepared (:func:`~e2esus.studies.quantities.make_quantities`).
    """

    def __init__(self, model, spec, quantities):
        self.model, self.spec, self.quantities = model, spec, list(quantities)
        self.schema = schema(spec, self.quantities)

    def run(self, b):
        """Compute batch ``b``.

        Returns
        -------
        pyarrow.Table
            One row per sample of the batch, columns of :attr:`schema`.
        """
        spec = self.spec
        start, stop = spec.batch_range(b)
        drawn = spec.sample(start, stop)
        pnames = spec.parameter_columns
        n = stop - start
        cols = {c: [] for c in self.schema.names}
        cols["sample"] = np.arange(start, stop, dtype=np.int64)
        if spec.grid:
            cols["grid_index"] = drawn["grid_index"]
        for p in pnames:
            cols[p] = drawn[p]
        qcols = [[c for c, _ in q.columns] for q in self.quantities]
        with threadpool_limits(1):
            for k in range(n):
                params = {p: float(drawn[p][k]) for p in pnames}
                notes, failed = [], 0
                for q, names in zip(self.quantities, qcols):
                    try:
                        with np.errstate(all="ignore"):
                            vals, note = q.evaluate(self.model, params)
                    except SampleFailure as exc:
                        vals, note = None, str(exc)
                    except q.recorded as exc:
                        vals, note = None, f"{q.name}: {type(exc).__name__}: {exc}"
                    if vals is None:
                        failed += 1
                        vals = [math.nan if t == "float64" else "" for _, t in q.columns]
                    if note:
                        notes.append(" ".join(str(note).split()))
                    for c, v in zip(names, vals):
                        cols[c].append(v)
                status = "ok" if not notes else ("failed" if failed == len(self.quantities) else "partial")
                cols["status"].append(status)
                cols["message"].append("; ".join(notes))
        arrays = [pa.array(cols[f.name], type=f.type) for f in self.schema]
        return pa.Table.from_arrays(arrays, schema=self.schema)


def schema(spec, quantities):
    """The results' columns: sample, [grid_index], parameters, quantities, status, message."""
    fields = [pa.field("sample", pa.int64())]
    if spec.grid:
        fields.append(pa.field("grid_index", pa.int64()))
    fields += [pa.field(p, pa.float64()) for p in spec.parameter_columns]
    for q in quantities:
        fields += [pa.field(c, pa.float64() if t == "float64" else pa.string()) for c, t in q.columns]
    fields += [pa.field("status", pa.string()), pa.field("message", pa.string())]
    return pa.schema(fields)


def _run_batch(task, b):
    """Dask task: one batch (a module-level function, so it pickles by reference)."""
    t0 = time.perf_counter()
    table = task.run(b)
    return b, table, time.perf_counter() - t0


def _part_path(directory, b):
    return Path(directory) / PARTS / f"part-{b:06d}.parquet"


def _write_manifest(directory, manifest):
    text = json.dumps(manifest, indent=2, sort_keys=False)
    atomic_write(Path(directory) / MANIFEST, lambda fh: fh.write(text + "\n"))


def _done_batches(directory, spec):
    """Batches whose files are complete (readable, with the batch's number of rows)."""
    done = set()
    parts = Path(directory) / PARTS
    if not parts.is_dir():
        return done
    for b in range(spec.batches):
        path = _part_path(directory, b)
        if not path.is_file():
            continue
        start, stop = spec.batch_range(b)
        try:
            if pq.read_metadata(path).num_rows == stop - start:
                done.add(b)
        except (OSError, pa.ArrowException):
            pass
    return done


def _prepare_directory(directory, fingerprint, overwrite):
    directory = Path(directory)
    manifest_path = directory / MANIFEST
    if directory.exists() and not directory.is_dir():
        raise StudyError(f"{directory}: not a directory")
    if manifest_path.is_file():
        try:
            old = json.loads(manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise StudyError(f"{manifest_path}: unreadable manifest ({exc}): use another --out") from None
        if old.get("fingerprint") != fingerprint:
            if not overwrite:
                raise StudyError(f"{directory}: holds a different study (another spec, seed or model): "
                                 "use another --out, or --overwrite to discard it")
            for p in (directory / PARTS).glob("part-*.parquet"):
                p.unlink()
    (directory / PARTS).mkdir(parents=True, exist_ok=True)
    return directory


def _local_client(workers):
    import logging

    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_study(model, spec, out, *, workers=None, scheduler=None, client=None, reporter=None, overwrite=False,
              max_batches=None, in_flight=None):
    """Run (or resume) a study and write its results under ``out``.

    Parameters
    ----------
    model : Model
    spec : StudySpec
        See :func:`~e2esus.studies.spec.load_spec`.
    out : str or path
        Study directory (created; only it is written).
    workers : int, optional
        ``0``: a plain loop in this process (no Dask).  Otherwise the number
        of worker processes of a local Dask cluster (default: one per core).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); its
        workers need e2esus installed (and any plugin element modules).
    client : dask.distributed.Client, optional
        An existing client (instead of ``workers``/``scheduler``).
    reporter : e2esus.progress.Reporter, optional
        Progress bar with samples per second.
    overwrite : bool
        Discard the results of a different study in ``out``.
    max_batches : int, optional
        Stop after computing this many batches (the rest remain for a resume).
    in_flight : int, optional
        Batches submitted ahead of the results (bounds the client's memory;
        default four per worker).

    Returns
    -------
    StudyResult

    Raises
    ------
    StudyError
        ``out`` holds another study, or the scheduler cannot be reached.
    ModelError
        A quantity does not fit the model.
    """
    t_start = time.perf_counter()
    if not isinstance(spec, StudySpec):
        raise TypeError("spec must be a StudySpec (see e2esus.studies.load_spec / parse_spec)")
    base = model.with_params(**spec.params) if spec.params else model
    fingerprint = spec.fingerprint(model_identity(base))
    directory = _prepare_directory(out, fingerprint, overwrite)
    done = _done_batches(directory, spec)
    todo = [b for b in range(spec.batches) if b not in done]
    if max_batches is not None:
        todo = todo[:max(0, int(max_batches))]
    t0 = time.perf_counter()
    quantities = make_quantities(spec, base)
    task = StudyTask(base, spec, quantities)
    prepare_s = time.perf_counter() - t0
    manifest = {
        "layout": LAYOUT_VERSION, "fingerprint": fingerprint, "model": model_identity(base),
        "spec": spec.raw, "source": spec.source, "samples": spec.total, "batch": spec.batch,
        "batches": spec.batches, "columns": {f.name: str(f.type) for f in task.schema},
        "parameters": spec.parameter_columns,
        "quantities": [[c for c, _ in q.columns] for q in quantities],
        "state": "running",
    }
    _write_manifest(directory, manifest)
    n_todo = sum(spec.batch_range(b)[1] - spec.batch_range(b)[0] for b in todo)
    busy = 0.0
    info = {"workers": 0, "scheduler": None}
    from contextlib import nullcontext

    bar = reporter.bar("samples", n_todo, unit="samples") if reporter is not None else nullcontext(lambda n=1: None)
    with bar as advance:
        if not todo:
            info["mode"] = "none"
        elif workers == 0 and client is None and scheduler is None:
            info["mode"] = "loop"
            info["t_compute"] = time.perf_counter()
            for b in todo:
                _, table, dt = _run_batch(task, b)
                busy += dt
                _write_part(directory, b, table)
                advance(table.num_rows)
        else:
            info["mode"] = "dask"
            busy = _run_dask(task, todo, directory, workers, scheduler, client, advance, in_flight, info)
    t_end = time.perf_counter()
    t_compute = info.pop("t_compute", t_end)
    # start_s: starting the cluster and shipping the task; compute_s: from then to the last batch written
    start_s, compute_s = t_compute - t0 - prepare_s, t_end - t_compute
    done = _done_batches(directory, spec)
    wall = time.perf_counter() - t_start
    manifest.update(state="complete" if len(done) == spec.batches else "incomplete",
                    batches_done=len(done), last_run={
                        **info, "batches": len(todo), "samples": n_todo, "wall_s": round(wall, 3),
                        "prepare_s": round(prepare_s, 3), "start_s": round(start_s, 3),
                        "compute_s": round(compute_s, 3), "task_s": round(busy, 3),
                        "samples_per_s": round(n_todo / max(compute_s, 1e-9), 3) if n_todo else None})
    _write_manifest(directory, manifest)
    return StudyResult(directory, manifest, computed=len(todo), seconds=wall)


def _write_part(directory, b, table):
    path = _part_path(directory, b)
    atomic_write(path, lambda fh: pq.write_table(table, fh, compression="zstd"), mode="wb")


def _worker_version():
    """The installed e2esus version on a worker (``None`` without e2esus)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("e2esus")
    except PackageNotFoundError:
        return None


def _check_workers(client):
    """Every worker of an existing cluster runs this e2esus version, else :class:`StudyError`."""
    __version__ = _worker_version()

    try:
        versions = client.run(_worker_version)
    except (OSError, TimeoutError) as exc:
        raise StudyError(f"cannot reach the cluster's workers: {exc}") from None
    if not versions:
        raise StudyError("the Dask cluster has no workers")
    bad = {w: v for w, v in versions.items() if v != __version__}
    if bad:
        w, v = next(iter(bad.items()))
        raise StudyError(f"worker {w} has {'no e2esus' if v is None else 'e2esus ' + v} (this is e2esus "
                         f"{__version__}): install the same version on every worker")


def _run_dask(task, todo, directory, workers, scheduler, client, advance, in_flight, info):
    from dask.distributed import Client, as_completed

    own = None
    if client is None:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise StudyError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
            own = (client, None)
        else:
            n = workers if workers is not None else (os.cpu_count() or 1)
            if n < 1:
                raise StudyError(f"workers must be >= 0, got {workers!r}")
            client, cluster = _local_client(n)
            own = (client, cluster)
    try:
        if scheduler is not None or own is None:
            _check_workers(client)
        info["workers"] = len(client.scheduler_info().get("workers", {}))
        info["scheduler"] = client.scheduler.address if scheduler is not None else "local"
        shipped = client.scatter(task, broadcast=True, hash=False)
        info["t_compute"] = time.perf_counter()
        limit = in_flight or max(2, 4 * max(1, info["workers"]))
        pending = iter(todo)
        busy = 0.0
        futures = as_completed()

        def submit_next():
            b = next(pending, None)
            if b is not None:
                futures.add(client.submit(_run_batch, shipped, b, pure=False, retries=1,
                                          key=f"e2esus-batch-{b}-{id(task)}"))

        for _ in range(min(limit, len(todo))):
            submit_next()
        failed = info.setdefault("failed_batches", [])
        for fut in futures:
            try:
                b, table, dt = fut.result()
            except Exception as exc:       # a worker lost twice, or a fault outside the samples: recorded
                failed.append({"task": str(fut.key), "error": f"{type(exc).__name__}: {exc}"[:500]})
                table = None
            fut.release()
            if table is not None:
                busy += dt
                _write_part(directory, b, table)
                advance(table.num_rows)
            submit_next()
        return busy
    finally:
        if own is not None:
            own[0].close()
            if own[1] is not None:
                own[1].close()
