"""Suspension thermal noise of the aLIGO quad: e2esus's exact FDT against pygwinc's.

pygwinc (``pip install gwinc``; not a dependency of e2esus) computes, in
``gwinc.noise.suspensionthermal.susptherm_stage``, the test mass's
horizontal displacement noise from a lumped four-stage chain: each stage's
spring ``M g/l`` gets the loss ``phi/dilution`` (dilution ``l/sqrt(E I/T)``),
the bottom fibres the continuum model of Gonzalez (2000), and the vertical
noise through the blades, times the tilt ``theta = L/R_earth`` of the beam.
Its breakdown is by joint (the two ends of every wire), e2esus's by element
(the whole wire); the totals are comparable one to one.

Variants (pygwinc's aLIGO budget, modified as below; temperature 290 K):

* ``structural_only``: round fibres of radius 205 um and length 0.602 m; no
  thermoelastic or surface loss; computed dilutions.  e2esus model:
  ``aligo_quad`` (loss angles 2e-4 and 4.1e-10).
* ``same_as_simple``: round fibres as above, with pygwinc's thermoelastic and
  surface losses.  e2esus model: ``aligo_quad_thermal`` (the shipped
  materials, the same constants).

Run:  python benchmarks/compare_pygwinc_thermal.py [--quad3d]

``--quad3d`` adds the 3-D quad's vertical noise (``aligo_quad_3d_thermal``, its own masses, lengths and
blade frequencies, which are not pygwinc's) next to pygwinc's vertical.
"""

from __future__ import annotations

import sys

import numpy as np

try:
    import gwinc
    import gwinc.noise.suspensionthermal as gst
    import gwinc.suspension as gsus
except ImportError:
    sys.exit("pygwinc is not installed (pip install gwinc)")

import e2esus

F = np.array([1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 300.0])
STAGES = ["Top", "UIM", "PUM", "TM"]


def pygwinc_ifo(variant):
    """pygwinc's aLIGO ifo struct at ``F`` for a variant (see the module notes)."""
    ifo = gwinc.load_budget("aLIGO", freq=F).ifo
    sus = ifo.Suspension
    sus.FiberType = "Round"
    sus.Fiber.Radius = 205e-6
    sus.Stage[0].Length = 0.602
    if variant == "structural_only":
        for mat in ("Silica", "C70Steel", "MaragingSteel"):
            sus[mat].Alpha = 0.0
            sus[mat].dlnEdT = 0.0
            sus[mat].Dissdepth = 0.0
        for st in sus.Stage:
            st.Dilution = float("nan")
    return ifo


def pygwinc_noise(variant):
    """``(per-stage horizontal ASD, horizontal total ASD, vertical coupled total ASD)``, m/sqrt(Hz), one test mass."""
    ifo = pygwinc_ifo(variant)
    sustf = gsus.precomp_suspension(F, ifo)
    h = {name: gst.susptherm_stage(F, ifo.Suspension, sustf, n, "horiz") for n, name in enumerate(STAGES)}
    v = {name: gst.susptherm_stage(F, ifo.Suspension, sustf, n, "vert") for n, name in enumerate(STAGES)}
    return ({k: np.sqrt(np.abs(p)) for k, p in h.items()}, np.sqrt(np.abs(sum(h.values()))),
            np.sqrt(np.abs(sum(v.values()))))


def vertical_comparison():
    """The 3-D quad's vertical (times the tilt) next to pygwinc's, and the blades' stiffnesses of both."""
    theta = 6.3e-4
    model = e2esus.load_model("aligo_quad_3d_thermal", params={"g": gwinc.const.g})
    ours = model.thermal_noise(F, "tm.z", backend="numpy")
    mine_h = model.thermal_noise(F, "tm.x", backend="numpy", breakdown=False)
    _, _, vert = pygwinc_noise("same_as_simple")
    ifo = pygwinc_ifo("same_as_simple")
    k_py = [st.K for st in ifo.Suspension.Stage[::-1]][:3]
    data = model.element_data()
    k_ours = [data[f"blade{k}_yp"]["stiffness"] for k in (1, 2, 3)]
    print("\n--- vertical: e2esus aligo_quad_3d_thermal tm.z x 6.3e-4 vs pygwinc same_as_simple x theta (6.26e-4)")
    print("  blade stiffness per blade [N/m]: e2esus " + ", ".join(f"{k:.0f}" for k in k_ours)
          + "; pygwinc stage K " + ", ".join(f"{k:.0f}" for k in k_py))
    print(f"{'f [Hz]':>8s} {'e2esus':>11s} {'pygwinc':>11s} {'ratio-1':>9s}   e2esus tm.x")
    for k, fk in enumerate(F):
        print(f"{fk:8g} {theta * ours.total[k]:11.4e} {vert[k]:11.4e} {theta * ours.total[k] / vert[k] - 1:+9.2%}"
              f"   {mine_h.total[k]:11.4e}")


def main():
    print(f"pygwinc {gwinc.__version__}; one test mass, horizontal, m/sqrt(Hz)")
    g = gwinc.const.g
    for variant, name in (("structural_only", "aligo_quad"), ("same_as_simple", "aligo_quad_thermal")):
        model = e2esus.load_model(name, params={"g": g})
        ours = model.thermal_noise(F, "test_mass.x", backend="numpy")
        stages, total, vert = pygwinc_noise(variant)
        print(f"\n--- {variant}: e2esus {name} vs pygwinc")
        print(f"{'f [Hz]':>8s} {'e2esus':>11s} {'pygwinc':>11s} {'ratio-1':>9s}   pygwinc vertical x theta")
        for k, fk in enumerate(F):
            print(f"{fk:8g} {ours.total[k]:11.4e} {total[k]:11.4e} {ours.total[k] / total[k] - 1:+9.2%}"
                  f"   {vert[k]:11.4e}")
        print("  per element (e2esus)  |  per stage (pygwinc, by joint: a wire's two ends in two stages)")
        for k, fk in enumerate(F):
            if fk not in (10.0, 20.0, 50.0, 100.0):
                continue
            mine = "  ".join(f"{e}={c[k]:.2e}" for e, c in ours.contributions.items())
            theirs = "  ".join(f"{s}={stages[s][k]:.2e}" for s in STAGES)
            print(f"{fk:6g} Hz  {mine}  |  {theirs}")
    if "--quad3d" in sys.argv:
        vertical_comparison()


if __name__ == "__main__":
    main()
