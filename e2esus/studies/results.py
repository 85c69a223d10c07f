"""Reading a study's results and summarising them (percentiles, failures)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import StudyError

__all__ = ["StudyResult", "MANIFEST", "PARTS", "identical_tables", "read_results", "read_manifest", "summarize", "Summary", "column_arrays", "DEFAULT_PERCENTILES"]

#: manifest file name in the study directory
MANIFEST = "study.json"
#: directory of the batch files
PARTS = "samples"

#: percentiles of :func:`summarize`
DEFAULT_PERCENTILES = (5.0, 50.0, 95.0)


def read_manifest(directory):
    """The manifest ``study.json`` of a study directory (dict).

    Raises
    ------
    StudyError
        No study in ``directory``, or an unreadable manifest.
    """
    path = Path(directory) / MANIFEST
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise StudyError(f"{directory}: no study here (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: unreadable manifest ({exc})") from None


def read_results(directory, columns=None):
    """A study's results as one table, in sample order.

    Parameters
    ----------
    directory : str or path
        The study directory.
    columns : sequence of str, optional
        Columns to read (default all).

    Returns
    -------
    pyarrow.Table
        One row per computed sample (batches not yet computed are absent):
        ``sample``, ``grid_index`` (with a grid), the parameters (SI units),
        the quantities, ``status`` (``ok``, ``partial``, ``failed``) and
        ``message``.  ``table.to_pandas()`` gives a DataFrame where pandas
        is installed.

    Raises
    ------
    StudyError
        No study in ``directory``, or an unknown column.
    """
    man = read_manifest(directory)
    known = list(man.get("columns", {}))
    if columns is not None:
        columns = list(columns)
        bad = [c for c in columns if c not in known]
        if bad:
            raise StudyError(f"{directory}: no column {bad[0]!r} (columns: {', '.join(known)})")
    parts = sorted((Path(directory) / PARTS).glob("part-*.parquet"))
    tables = []
    for p in parts:
        try:
            tables.append(pq.read_table(p, columns=columns))
        except (OSError, pa.ArrowException) as exc:
            raise StudyError(f"{p}: unreadable results file ({exc})") from None
    if not tables:
        fields = [pa.field(c, pa.string() if t == "string" else (pa.int64() if t == "int64" else pa.float64()))
                  for c, t in man.get("columns", {}).items() if columns is None or c in columns]
        return pa.schema(fields).empty_table()
    return pa.concat_tables(tables)


def identical_tables(a, b):
    """Whether two results tables have the same schema and the same bits in every column.

    Floats are compared as their bit patterns, so NaN equals NaN (``pyarrow.Table.equals`` calls
    NaN unequal) and ``0.0`` differs from ``-0.0``.

    Parameters
    ----------
    a, b : pyarrow.Table

    Returns
    -------
    bool
    """
    if not a.schema.equals(b.schema) or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a.column(name).to_numpy(zero_copy_only=False), b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(np.int64), y.view(np.int64)):
                return False
        elif list(x) != list(y):
            return False
    return True


def column_arrays(table, columns):
    """``{column: ndarray}`` of float columns of a results table (NaN where a sample failed)."""
    out = {}
    for c in columns:
        if c not in table.column_names:
            raise StudyError(f"no column {c!r} in the results (columns: {', '.join(table.column_names)})")
        col = table.column(c)
        if pa.types.is_string(col.type):
            raise StudyError(f"column {c!r} holds text (mode labels, messages), not numbers")
        out[c] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
    return out


@dataclass
class Summary:
    """Percentiles of a study's numeric columns and its failures.

    Attributes
    ----------
    rows : list of dict
        Per column: ``column``, ``n`` (finite values), ``mean``, ``std``,
        ``min``, ``p5`` ... (the percentiles), ``max``.
    percentiles : tuple of float
    samples : int
        Samples in the study.
    computed : int
        Samples computed so far.
    status : dict
        ``{status: count}``.
    messages : list of (str, int)
        The most frequent failure messages and their counts.
    state : str
        ``complete`` or ``incomplete`` (from the manifest).
    """

    rows: list
    percentiles: tuple
    samples: int
    computed: int
    status: dict
    messages: list = field(default_factory=list)
    state: str = ""
    directory: str = ""

    def format(self):
        """The summary as text: the counts, then one line per column."""
        pk = [f"p{p:g}" for p in self.percentiles]
        head = ["column", "n", "mean", "std", "min", *pk, "max"]
        lines = [f"{self.directory}: {self.computed} of {self.samples} samples computed ({self.state}); "
                 + ", ".join(f"{k} {v}" for k, v in sorted(self.status.items()))]
        table = [head] + [[r["column"], str(r["n"])] + [_g(r[k]) for k in head[2:]] for r in self.rows]
        widths = [max(len(row[i]) for row in table) for i in range(len(head))]
        for row in table:
            lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
        if self.messages:
            lines.append("failures:")
            lines += [f"  {n} x {m}" for m, n in self.messages]
        return "\n".join(lines)

    def to_json(self, indent=2):
        """JSON text of the summary (non-finite numbers as null)."""
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        return json.dumps({"directory": self.directory, "samples": self.samples, "computed": self.computed,
                           "state": self.state, "status": self.status, "percentiles": list(self.percentiles),
                           "columns": [{k: clean(v) for k, v in r.items()} for r in self.rows],
                           "failures": [{"message": m, "count": n} for m, n in self.messages]}, indent=indent)


def _g(v):
    return "nan" if not math.isfinite(v) else f"{v:.6g}"


def summarize(directory, columns=None, percentiles=DEFAULT_PERCENTILES, status=("ok", "partial")):
    """Percentiles of a study's numeric columns.

    Parameters
    ----------
    directory : str or path
    columns : sequence of str, optional
        Default: every parameter and numeric quantity column.
    percentiles : sequence of float
        In percent.
    status : sequence of str
        Samples counted (default: those computed fully or in part; NaN
        entries are skipped per column).

    Returns
    -------
    Summary
    """
    man = read_manifest(directory)
    table = read_results(directory)
    if columns is None:
        columns = [c for c, t in man["columns"].items()
                   if t == "double" and c not in ("sample", "grid_index")]
    st = table.column("status").to_pylist() if table.num_rows else []
    keep = np.array([s in status for s in st], dtype=bool)
    arrays = column_arrays(table, columns)
    rows = []
    for c in columns:
        x = arrays[c][keep] if keep.size else arrays[c]
        x = x[np.isfinite(x)]
        if x.size:
            q = np.percentile(x, list(percentiles))
            row = {"column": c, "n": int(x.size), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1
                   else math.nan, "min": float(x.min()),
                   **{f"p{p:g}": float(v) for p, v in zip(percentiles, q)}, "max": float(x.max())}
        else:
            row = {"column": c, "n": 0, "mean": math.nan, "std": math.nan, "min": math.nan,
                   **{f"p{p:g}": math.nan for p in percentiles}, "max": math.nan}
        rows.append(row)
    counts = {}
    for s in st:
        counts[s] = counts.get(s, 0) + 1
    msgs = {}
    if table.num_rows:
        for s, m in zip(st, table.column("message").to_pylist()):
            if s != "ok" and m:
                msgs[m] = msgs.get(m, 0) + 1
    top = sorted(msgs.items(), key=lambda kv: (-kv[1], kv[0]))[:5]
    return Summary(rows=rows, percentiles=tuple(percentiles), samples=int(man.get("samples", 0)),
                   computed=table.num_rows, status=counts, messages=top, state=man.get("state", ""),
                   directory=str(directory))


@dataclass
class StudyResult:
    """A study directory and what the run did.

    Attributes
    ----------
    directory : pathlib.Path
    manifest : dict
        Contents of ``study.json``.
    computed : int
        Batches computed by this run (the others were already written).
    seconds : float
        Wall time of this run.
    """

    directory: Path
    manifest: dict
    computed: int = 0
    seconds: float = 0.0

    def table(self, columns=None):
        """The results as one ``pyarrow.Table`` in sample order (see :func:`read_results`)."""
        return read_results(self.directory, columns=columns)

    def summary(self, **kw):
        """Percentiles of the columns (see :func:`~e2esus.studies.results.summarize`)."""
        return summarize(self.directory, **kw)
