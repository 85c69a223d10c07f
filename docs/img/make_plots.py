"""Regenerate the Bode plots of ``docs/img/`` (run from anywhere: ``python docs/img/make_plots.py``).

Computes every response first, then draws it with :func:`e2esus.plot.bode_plot`:

* ``double_pendulum_bode.png`` -- ``models/double_pendulum.toml``, all inputs
  (top.x in m, force1.x and force2.x in N): m/m and m/N on separate axes.
* ``double_pendulum_undamped_unwrapped.png`` -- the same model with
  ``gamma_over_rho = 0``, suspension-point input, unwrapped phase.
* ``los_mirror_common_x.png`` -- ``models/los_mirror.toml``, drive
  ``common_x``: the outputs zero by symmetry listed, not drawn.
* ``triple_pendulum_bode.png`` -- ``models/triple_pendulum.toml``, all inputs.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import e2esus
from e2esus.plot import bode_plot, save_figure

HERE = pathlib.Path(__file__).resolve().parent
MODELS = HERE.parents[1] / "models"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="output directory (default: this one)")
    ap.add_argument("--backend", default="numpy", help="sweep backend (default numpy)")
    ap.add_argument("--points", type=int, default=3000, help="frequencies per sweep, 0.1-1000 Hz")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    f = np.geomspace(0.1, 1000.0, args.points)

    dp = e2esus.load_model(MODELS / "double_pendulum.toml")
    dp0 = e2esus.load_model(MODELS / "double_pendulum.toml", params={"gamma_over_rho": 0.0})
    los = e2esus.load_model(MODELS / "los_mirror.toml")
    tp = e2esus.load_model(MODELS / "triple_pendulum.toml")
    responses = {
        "double_pendulum_bode": (dp.sweep(f, backend=args.backend), {}),
        "double_pendulum_undamped_unwrapped": (
            dp0.sweep(f, inputs=["top.x"], backend=args.backend),
            {"wrap_phase": False, "title": "double_pendulum, gamma = 0: unwrapped phase"}),
        "los_mirror_common_x": (los.drive_sweep(f, "common_x", backend=args.backend),
                                {"title": "los_mirror (gamma = 0): drive common_x (susp1.x + susp2.x)"}),
        "triple_pendulum_bode": (tp.sweep(f, backend=args.backend), {"title": tp.description}),
    }
    for name, (resp, kw) in responses.items():
        p = bode_plot(resp, **kw)
        path = out / f"{name}.png"
        save_figure(p.figure, str(path), dpi=110)
        p.figure.clf()
        print(path, "zero to rounding:", ", ".join(f"{o} / {i}" for o, i in p.zero) or "none")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
