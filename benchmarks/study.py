"""Throughput of parameter studies: a plain loop, one and two local Dask workers.

Two studies of the shipped models:

* a response study of ``aligo_quad``: the four masses and four lengths
  normal (0.5 %, 0.2 %), |H| from ground to test mass at 1, 3 and 10 Hz,
  compiled evaluator (``--samples``, default 1e5);
* a mode-table study of ``double_pendulum``: both masses normal (1 %), the
  two pendulum modes and their Q (``--mode-samples``, default 2000).

Each runs in a plain loop in this process, then on a local cluster of one
and of two worker processes, every run into a fresh directory; the results
of the three runs are compared bit for bit.  Printed: wall time, samples
per second, the ratio two workers / one worker, and the per-sample
overhead of the Dask path over the loop (one worker against the loop).

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/study.py`` on an idle machine.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time

import e2esus
from e2esus.studies import parse_spec, read_results, run_study
from e2esus.studies.results import identical_tables


def response_spec(n, batch):
    m = {k: {"distribution": "normal", "rel_std": 0.005} for k in ("m_top", "m_uim", "m_pum", "m_tm")}
    m.update({k: {"distribution": "normal", "rel_std": 0.002} for k in ("l_top", "l_uim", "l_pum", "l_tm")})
    return {"study": {"samples": n, "seed": 1, "batch": batch}, "parameters": m,
            "quantity": [{"kind": "response", "name": "iso", "output": "test_mass.x", "input": "top.x",
                          "f": [1.0, 3.0, 10.0]}]}


def mode_spec(n, batch):
    return {"study": {"samples": n, "seed": 2, "batch": batch},
            "parameters": {"m1": {"distribution": "normal", "rel_std": 0.01},
                           "m2": {"distribution": "normal", "rel_std": 0.01}},
            "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 5.0, "count": 2}]}


def run(model, spec_dict, label, root):
    spec = parse_spec(spec_dict, model)
    rows, tables = [], []
    for workers in (0, 1, 2):
        out = os.path.join(root, f"{label}-{workers}")
        t0 = time.perf_counter()
        res = run_study(model, spec, out, workers=workers)
        wall = time.perf_counter() - t0
        r = res.manifest["last_run"]
        rows.append({"workers": workers, "wall": wall, "prep": r["prepare_s"], "start": r["start_s"],
                     "compute": r["compute_s"], "task": r["task_s"], "rate": spec.total / r["compute_s"]})
        tables.append(read_results(out))
        shutil.rmtree(out)
    ident = all(identical_tables(tables[0], t) for t in tables[1:])
    print(f"\n{label}: {spec.total} samples, batch {spec.batch}; loop / 1 / 2 workers bit-identical: {ident}")
    print(f"{'run':>10} {'wall s':>8} {'prep s':>7} {'start s':>8} {'compute s':>10} {'samples/s':>10} "
          f"{'us/sample':>10} {'in tasks s':>10}")
    for r in rows:
        w = r["workers"]
        name = "loop" if w == 0 else f"{w} worker" + ("s" if w > 1 else "")
        print(f"{name:>10} {r['wall']:8.1f} {r['prep']:7.1f} {r['start']:8.1f} {r['compute']:10.1f} "
              f"{r['rate']:10.1f} {1e6 / r['rate']:10.1f} {r['task']:10.1f}")
    loop, one, two = rows
    print(f"throughput (samples/s while computing) 2 workers / 1 worker: {two['rate'] / one['rate']:.2f}x; "
          f"2 workers / loop: {two['rate'] / loop['rate']:.2f}x; wall with the cluster's start: "
          f"{one['wall'] / two['wall']:.2f}x")
    print(f"Dask path overhead per sample (1 worker against the loop, while computing): "
          f"{1e6 * (one['compute'] - loop['compute']) / spec.total:.1f} us "
          f"({100 * (one['compute'] / loop['compute'] - 1):.1f} %); cluster start {one['start']:.1f} s")
    return ident


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--batch", type=int, default=2000)
    ap.add_argument("--mode-samples", type=int, default=2000)
    ap.add_argument("--mode-batch", type=int, default=100)
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores; e2esus {e2esus.__version__}")
    root = tempfile.mkdtemp(prefix="e2esus-study-bench-")
    try:
        ok = run(e2esus.load_model("aligo_quad"), response_spec(args.samples, args.batch), "response", root)
        ok &= run(e2esus.load_model("double_pendulum"), mode_spec(args.mode_samples, args.mode_batch), "modes", root)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    if not ok:
        raise SystemExit("results differ between the loop and the workers")


if __name__ == "__main__":
    main()
