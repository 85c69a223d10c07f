"""Accuracy and cost of the stiff wire made of segments (the numbers of docs/stiff_wire.md, "Segmented wires").

* the end compliances through the numpy route (the stamp's sympy expressions, common sub-expressions
  shared, as the numpy backend evaluates them) against a plain 4 x 4 transfer-matrix product in
  mpmath carried with enough digits to keep 30 (``tests/test_segmented_wire.py``), from 0.01 Hz to
  above the 30th violin mode, for the thick-ended fibre of the issue and an asymmetric four-segment
  wire with loss angles; the same plain product in double precision, for comparison;
* a wire cut into N identical segments against the uniform stiff wire;
* the pendulum and violin modes against the finite-element reference (``tests/taperref.py``);
* the cost: expression-tree size and the time of the symbolic passes for N = 1 ... 7.

Run:  python benchmarks/segmented_wire.py          (about two minutes)
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

import numpy as np
import sympy as sp

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import taperref  # noqa: E402
import test_segmented_wire as tsw  # noqa: E402
from e2esus.backends.numpy_backend import shared_lambdify  # noqa: E402
from e2esus.elements.stiff_wire import SegmentedStiffWire, StiffWire  # noqa: E402

S = sp.Symbol("s")


def naive_double(s, T, segments):
    """The plain product in double precision (``F = V diag(exp(k l)) V^-1``): what the compound avoids."""
    F = np.eye(4, dtype=complex)
    with np.errstate(all="ignore"):
        for EI, rho, L in segments:
            P = rho * s * s
            r = np.sqrt(T * T - 4 * EI * P + 0j)
            k1, k2 = np.sqrt((T + r) / (2 * EI)), np.sqrt((T - r) / (2 * EI))
            ks = np.array([k1, -k1, k2, -k2])
            V = np.array([np.ones(4), ks, EI * ks**2, T * ks - EI * ks**3])
            F = V @ np.diag(np.exp(ks * L)) @ np.linalg.inv(V) @ F
        A = np.array([[F[1, 0], F[1, 2]], [F[3, 0], F[3, 2]]])
        try:
            x = np.linalg.solve(A, np.array([F[1, 3], F[3, 3]]))
        except np.linalg.LinAlgError:       # the two columns of the product have become parallel
            return np.nan
    return x[0]


def accuracy(name, pieces, f1):
    """pieces: (length, radius, phi).  Errors against the 30-digit product, and per unit of conditioning.

    Near a pole or a zero of a compliance its value is sensitive to the last bit of its inputs: the
    rounding of ``lambda_2 l ~ n pi`` shifts the pole by ``eps n pi``, for any double-precision
    evaluation.  The condition number ``kappa = |d ln C/d ln s|`` (from the reference) measures it; the
    error per unit of it, ``err/kappa``, is what the algorithm adds.
    """
    wire = SegmentedStiffWire("w", [tsw.round_segment(L, r, phi=phi) for L, r, phi in pieces], tension=tsw.T_FIBRE)
    fn = tsw.stamp_function(wire)
    segs = [(tsw.E_SILICA * (1 + 1j * phi) * math.pi * r**4 / 4, tsw.RHO_SILICA * math.pi * r**2, L)
            for L, r, phi in pieces]
    f = np.concatenate([np.geomspace(0.01, 0.9 * f1, 25), np.linspace(0.93 * f1, 33.3 * f1, 120)])
    worst, per_kappa, calm = np.zeros(5), np.zeros(5), np.zeros(5)
    naive = []
    for fk in f:
        s = 2j * math.pi * fk
        ref = np.array(tsw.mp_compliances(s, tsw.T_FIBRE, segs))
        dref = np.array(tsw.mp_compliances(s * (1 + 1e-9), tsw.T_FIBRE, segs))
        kappa = np.maximum(np.abs(dref / ref - 1) / 1e-9, 1.0)
        got = fn(s)
        err = np.abs(got / ref - 1)
        worst = np.maximum(worst, err)
        per_kappa = np.maximum(per_kappa, err / kappa)
        calm = np.maximum(calm, np.where(kappa < 30, err, 0))
        naive.append(abs(naive_double(s, tsw.T_FIBRE, segs) / ref[0] - 1))
    naive = np.array(naive)
    print(f"{name}: {len(f)} points, 0.01 Hz - {f[-1]:.0f} Hz (33 f1)")
    print("  max relative error          C_tt %.1e  C_tb %.1e  C_bb %.1e  Z12 %.1e  Z22 %.1e" % tuple(worst))
    print("  max error / kappa           C_tt %.1e  C_tb %.1e  C_bb %.1e  Z12 %.1e  Z22 %.1e" % tuple(per_kappa))
    print("  max error where kappa < 30  C_tt %.1e  C_tb %.1e  C_bb %.1e  Z12 %.1e  Z22 %.1e" % tuple(calm))
    print("  plain double product, C_tt: median error %.1e, %d of %d points off by more than 1e-3"
          % (np.nanmedian(np.where(np.isfinite(naive), naive, np.inf)), int(np.sum(~(naive < 1e-3))), len(f)))


def uniform_closed_form():
    """The uniform stiff wire's own closed forms over the same sweep: the conditioning is the wire's, not the method's."""
    T, _EI, rho = tsw.FIBRE_1
    one = StiffWire("w", 0.6, rho, tsw.E_SILICA, math.pi * 200e-6**4 / 4, tension=T)
    same, cross = one.compliances(S)
    fn = shared_lambdify([S], [same, cross])
    segs = [(tsw.E_SILICA * math.pi * 200e-6**4 / 4, rho, 0.6)]
    f1 = float(one.violin_frequency(1))
    worst = 0.0
    for fk in np.linspace(0.93 * f1, 33.3 * f1, 120):
        s = 2j * math.pi * fk
        ref = np.array(tsw.mp_compliances(s, T, segs))
        got = np.array([complex(np.ravel(v)[0]) for v in fn(np.array([s]))])
        worst = max(worst, float(np.max(np.abs(got / ref[:2] - 1))))
    print(f"uniform fibre, the stiff wire's closed forms over the same sweep: max relative error {worst:.1e}")


def identical():
    T, _EI, rho = tsw.FIBRE_1
    one = StiffWire("w", 0.6, rho, tsw.E_SILICA, math.pi * 200e-6**4 / 4, loss_angle=1e-4, tension=T)
    same, cross = one.compliances(S)
    ref_fn = shared_lambdify([S], [same, cross])
    f1 = float(one.violin_frequency(1))
    f = np.concatenate([np.geomspace(0.1, 0.9 * f1, 20), np.linspace(0.93 * f1, 30.7 * f1, 90)])
    for n in (2, 3, 5, 7):
        fn = tsw.stamp_function(SegmentedStiffWire("w", [tsw.round_segment(0.6 / n, 200e-6, phi=1e-4)] * n,
                                                   tension=T))
        worst = 0.0
        for fk in f:
            s = 2j * math.pi * fk
            ref = np.array([complex(np.ravel(v)[0]) for v in ref_fn(np.array([s]))])
            got = fn(s)
            worst = max(worst, float(np.max(np.abs(got[:3] / ref[[0, 1, 0]] - 1))))
        print(f"  N = {n}: max relative difference of C_tt, C_tb, C_bb from the uniform wire, "
              f"0.1 Hz - 31 f1: {worst:.1e}")


def fe():
    model = tsw.fibre_pendulum(tsw.STEP_FIBRE)
    ref = taperref.fibre_modes(tsw.STEP_FIBRE, tsw.T_FIBRE, tsw.M_BOB, tsw.E_SILICA, tsw.RHO_SILICA, n_modes=4)
    got = np.array([m.frequency for m in model.modes(0.1, 1.1 * ref["freq_hz"][3])])
    print("thick-ended fibre pendulum vs finite elements:")
    for g, r, e in zip(got, ref["freq_hz"], ref["err_estimate"]["freq_hz"]):
        print(f"  {g:.12g} Hz  FE {r:.12g} Hz  difference {g / r - 1:+.1e}  (FE error estimate {e / r:.1e})")
    linear = taperref.fibre_modes(taperref.tapered_profile(0.6, 200e-6, 400e-6, 0.02, 0.005, E=tsw.E_SILICA,
                                                           density=tsw.RHO_SILICA), tsw.T_FIBRE, tsw.M_BOB,
                                  n_modes=4)
    print("5 mm linear tapers as n uniform segments (midpoint radii), FE of both profiles:")
    for n in (1, 2):
        wire = tsw.fibre_pendulum(None, length=0.6, radius=200e-6, end_radius=400e-6, end_length=0.02,
                                  taper_length=0.005, taper_segments=n).element("fibre")
        prof = [(float(s.length), float(s.radius)) for s in wire.segments]
        pc = taperref.fibre_modes(prof, tsw.T_FIBRE, tsw.M_BOB, tsw.E_SILICA, tsw.RHO_SILICA, n_modes=4)
        print(f"  n = {n}: relative change from the linear taper "
              + ", ".join(f"{x:+.1e}" for x in pc["freq_hz"] / linear["freq_hz"] - 1))


def paths(expr, memo):
    k = id(expr)
    if k not in memo:
        memo[k] = 1 + sum(paths(a, memo) for a in expr.args)
    return memo[k]


def cost():
    print("cost of the exact expressions (one wire, numeric sections, symbolic tension and loss angle):")
    T, phi = sp.symbols("T phi", positive=True)
    for n in (1, 3, 5, 7):
        segs = [tsw.round_segment(0.6 / n, 200e-6 * (1 + k / n), phi=phi) for k in range(n)]
        t = time.perf_counter()
        wire = SegmentedStiffWire("w", segs, tension=T)
        out = wire.end_compliances(S)
        t_build = time.perf_counter() - t
        memo = {}
        tree = sum(paths(x, memo) for x in out)
        t = time.perf_counter()
        shared_lambdify([S, T, phi], list(out))
        t_lambdify = time.perf_counter() - t
        print(f"  N = {n}: tree {tree:.2e} nodes (graph {len(memo)}), build {t_build:.2f} s, "
              f"numpy function {t_lambdify:.2f} s")


def main():
    f1 = 502.6
    accuracy("thick-ended fibre (400 um x 20 mm ends, 200 um middle)",
             [(L, r, 0.0) for L, r in tsw.STEP_FIBRE], f1)
    accuracy("asymmetric wire of four segments with loss angles", tsw.ASYM, 490.0)
    uniform_closed_form()
    print("a uniform fibre cut into N identical segments (loss angle 1e-4):")
    identical()
    fe()
    cost()


if __name__ == "__main__":
    main()
