"""
A tolerance study on a local Dask cluster
=========================================

How much do the double pendulum's two pendulum modes and its isolation at
10 Hz spread when the masses and the lower wire's length vary within their
manufacturing tolerances?  :func:`e2esus.study` answers this by Monte Carlo.
It samples the parameters, computes the quantities of every sample in
batches on Dask workers, and writes one Parquet file per batch.  The spec
format, the results' layout and the scaling numbers are on the
:doc:`/studies` page.
"""

# %%
# The specification
# -----------------
# The two masses are normal with a 1 % standard deviation.  The lower
# wire's length is uniform within +-2 mm of its design value.  Each
# sample gets its mode table between 0.1 and 5 Hz and the magnitude of the
# ground-to-bottom-mass response at 1 and 10 Hz.  The same structure
# written as TOML goes to ``e2esus study MODEL --spec study.toml --out DIR``.
import tempfile

import numpy as np

import e2esus
from e2esus.plot import corner_plot, study_histograms

spec = {
    "study": {"samples": 400, "seed": 7, "batch": 50},
    "parameters": {
        "m1": {"distribution": "normal", "rel_std": 0.01},
        "m2": {"distribution": "normal", "rel_std": 0.01},
        "l2": {"distribution": "uniform", "tolerance": 2e-3},
    },
    "quantity": [
        {"kind": "modes", "fmin": 0.1, "fmax": 5.0},
        {"kind": "response", "name": "iso", "output": "mass2.x", "input": "top.x", "f": [1.0, 10.0]},
    ],
}

# %%
# Running it on two local workers
# -------------------------------
# ``workers=2`` starts a ``LocalCluster`` with two worker processes; the
# default is one per core, and ``scheduler="tcp://host:8786"`` uses an
# existing cluster.  Each worker receives the model, without its caches,
# and the compiled evaluator of the response, as its C source; it
# compiles that source once into its own cache.  The same spec and seed give
# the same bits on any number of workers or in a plain loop
# (``workers=0``).  Running the same call again on the same directory
# resumes: only missing batches are computed.
out = tempfile.mkdtemp(prefix="e2esus-tutorial-study-")
res = e2esus.study("double_pendulum", spec, out, workers=2)
print(res.manifest["last_run"])
print(res.summary().format())

# %%
# The results
# -----------
# :meth:`~e2esus.studies.StudyResult.table` returns a ``pyarrow.Table``
# with one row per sample: the sampled parameters, the quantities, a
# status and a message.  ``table.to_pandas()`` works where pandas is
# installed.  The upper pendulum mode follows the masses; the lower one
# barely moves.
table = res.table()
print(table.schema)
f2 = np.asarray(table.column("modes.f2"))
print(f"upper mode: {f2.mean():.4f} Hz +- {f2.std(ddof=1):.4f} Hz "
      f"(5-95 %: {np.percentile(f2, 5):.4f} - {np.percentile(f2, 95):.4f} Hz)")

# %%
# Histograms and a corner plot
# ----------------------------
study_histograms(table, ["modes.f1", "modes.f2", "iso.mag@10Hz"],
                 units={"modes.f1": "Hz", "modes.f2": "Hz", "iso.mag@10Hz": "m/m"},
                 title="double pendulum: mode and isolation spread")

# %%
# The corner plot shows how each quantity depends on each parameter.  The
# upper mode falls with ``m1`` and rises with ``m2``, while the length
# tolerance acts mostly on the lower mode.
corner_plot(table, ["m1", "m2", "l2", "modes.f1", "modes.f2"], title="double pendulum: 400 samples")
