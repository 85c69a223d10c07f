"""Cost and backend agreement of the thermal-noise breakdown.

For the 1-D quad with the materials' losses (``aligo_quad_thermal``) and the 3-D quad
(``aligo_quad_3d_thermal``): the time of one breakdown (total + one sweep per dissipative element)
with the numpy and the compiled backends, the compiled evaluator's build time and C size, and the
largest relative difference of ``Im H`` between the backends (all losses on, and the fibres alone).

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/thermal.py [--quad3d] [--points N]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import time

import numpy as np

import e2esus


def c_size(model):
    """Bytes of the generated C of the compiled evaluators built so far (from the cache directory)."""
    cache = pathlib.Path(os.environ.get("XDG_CACHE_HOME", pathlib.Path.home() / ".cache")) / "e2esus"
    return sum(p.stat().st_size for p in cache.rglob("*.c")) if cache.exists() else 0


def run(name, output, points, fibres):
    t0 = time.perf_counter()
    model = e2esus.load_model(name)
    t_load = time.perf_counter() - t0
    f = np.geomspace(1, 1000, points)
    t0 = time.perf_counter()
    n_np = model.thermal_noise(f, output, backend="numpy")
    t_np = time.perf_counter() - t0
    t0 = time.perf_counter()
    model.thermal_noise(f[:2], output, backend="compiled", breakdown=False)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    n_c = model.thermal_noise(f, output, backend="compiled")
    t_c = time.perf_counter() - t0
    sweeps = 1 + len(model.loss_switches)
    print(f"{name}: {len(model.loss_switches)} dissipative elements, {points} points, {sweeps} sweeps per breakdown")
    print(f"  load {t_load:.1f} s; numpy breakdown {t_np:.2f} s ({t_np / sweeps / points * 1e6:.0f} us/point/sweep); "
          f"compiled: first call (build) {t_build:.1f} s, breakdown {t_c:.3f} s "
          f"({t_c / sweeps / points * 1e6:.2f} us/point/sweep); numpy/compiled {t_np / t_c:.0f}x")
    worst = float(np.max(np.abs(n_c.total / n_np.total - 1)))
    print(f"  total ASD compiled vs numpy: max rel diff {worst:.1e}")
    inputs = [model.plant.inputs[model.plant.inputs.index(c)] for c in
              e2esus.analysis.noise.parse_output(model, output)[1]]
    off = {p: 0.0 for e, p in model.loss_switches.items() if not e.startswith(fibres)}
    h = {b: model.frequency_response(f, outputs=[output], inputs=inputs, backend=b, params=off)[:, 0, 0]
         for b in ("numpy", "compiled")}
    print(f"  Im H, fibres' loss alone (4.1e-10 bulk): compiled vs numpy max rel diff "
          f"{float(np.max(np.abs(h['compiled'].imag / h['numpy'].imag - 1))):.1e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quad3d", action="store_true", help="also the 3-D quad (its compile takes minutes)")
    ap.add_argument("--points", type=int, default=1000)
    args = ap.parse_args()
    run("aligo_quad_thermal", "test_mass.x", args.points, "fibre")
    if args.quad3d:
        run("aligo_quad_3d_thermal", "tm.x", args.points, "w4")


if __name__ == "__main__":
    main()
