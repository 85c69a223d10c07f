"""Compare the aLIGO quad model with pygwinc's suspension model (where they overlap).

pygwinc (``pip install gwinc``; not a dependency of e2esus) computes, in
``gwinc.suspension.suspQuad``, the test-mass force-to-displacement response
of a four-stage chain of point masses: lumped springs ``M g/l`` for the upper
stages, with a loss ``phi/dilution`` (dilution ``l/d``), and the continuum
formula of González (2000) for the bottom fibres, which includes their
violin modes.  This script evaluates both on the same parameters and prints
where they differ; the differences are explained in ``docs/stiff_wire.md``.

Run:  python benchmarks/compare_pygwinc.py
"""

from __future__ import annotations

import copy
import math
import pathlib
import sys

import numpy as np

try:
    import gwinc
    from gwinc.suspension import suspQuad
except ImportError:
    sys.exit("pygwinc is not installed (pip install gwinc)")

import e2esus

ROOT = pathlib.Path(__file__).resolve().parents[1]
G = gwinc.const.g  # pygwinc's g (scipy.constants.g)


def gwinc_suspension(same_as_e2esus=True):
    """pygwinc's aLIGO suspension struct, optionally reduced to the e2esus model.

    ``same_as_e2esus``: round 205 um fibres of length 0.602 m, dilution from
    ``d`` for every stage, no thermoelastic or surface loss (pure structural
    loss angles), so that only the mechanical models differ.
    """
    sus = copy.deepcopy(gwinc.load_budget("aLIGO").ifo.Suspension)
    if same_as_e2esus:
        sus.FiberType = "Round"
        sus.Stage[0].Length = 0.602
        for st in sus.Stage:
            st.Dilution = float("nan")
        for mat in ("Silica", "C70Steel"):
            sus[mat].Alpha = 0.0
            sus[mat].dlnEdT = 0.0
            if "Dissdepth" in sus[mat]:
                sus[mat].Dissdepth = 0.0
    return sus


def peaks(f, h):
    """Frequencies of the local maxima of |h| (Hz), refined by a parabola in log|h|."""
    a = np.log(np.abs(h))
    idx = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    out = []
    for i in idx:
        y0, y1, y2 = a[i - 1], a[i], a[i + 1]
        den = y0 - 2 * y1 + y2
        t = 0.5 * (y0 - y2) / den if den else 0.0
        out.append(f[i] * (f[i + 1] / f[i]) ** t)
    return np.array(out)


def main():
    model = e2esus.load_model(ROOT / "models" / "aligo_quad.toml", params={"g": G})
    # responses: pendulum band, GW band, around the violin modes
    bands = {"pendulum": np.geomspace(0.3, 5, 40000), "gw": np.geomspace(5, 300, 200),
             "violin": np.linspace(470, 495, 50001)}
    print(f"{'':28s} {'e2esus':>14s} {'pygwinc':>14s}  ratio-1")
    for label, sus in (("same parameters", gwinc_suspension(True)), ("pygwinc nominal aLIGO", gwinc_suspension(False))):
        print(f"--- {label}")
        for band, f in bands.items():
            h_ours = model.frequency_response(f, outputs=["test_mass.x"], inputs=["force_tm.x"], backend="numpy")[:, 0, 0]
            h_gw = suspQuad(f, sus)[4]
            if band == "gw":
                for fk in (10.0, 30.0, 100.0):
                    i = int(np.argmin(abs(f - fk)))
                    print(f"|x/F| at {f[i]:6.1f} Hz (m/N)      {abs(h_ours[i]):14.6e} {abs(h_gw[i]):14.6e}  "
                          f"{abs(h_ours[i]) / abs(h_gw[i]) - 1:+.2e}")
                    print(f"Im(x/F)/|x/F| at {f[i]:6.1f} Hz      {h_ours[i].imag / abs(h_ours[i]):14.6e} "
                          f"{h_gw[i].imag / abs(h_gw[i]):14.6e}  "
                          f"{(h_ours[i].imag / abs(h_ours[i])) / (h_gw[i].imag / abs(h_gw[i])) - 1:+.2e}")
            else:
                po, pg = peaks(f, h_ours), peaks(f, h_gw)
                for k in range(max(len(po), len(pg))):
                    a = po[k] if k < len(po) else math.nan
                    b = pg[k] if k < len(pg) else math.nan
                    print(f"{band} peak {k + 1} (Hz)            {a:14.6f} {b:14.6f}  {a / b - 1:+.2e}")
    modes = model.modes(0.1, 10, damping=["phi_steel", "phi_silica"])
    print("--- e2esus pendulum modes (f Hz, Q):", [(round(m.frequency, 5), float(f"{m.q:.4g}")) for m in modes])


if __name__ == "__main__":
    main()
