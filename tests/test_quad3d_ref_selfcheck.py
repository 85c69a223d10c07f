"""Self-checks of the independent quadruple-pendulum reference model
(tests/quad3d_ref.py).  Fast (a few seconds); the sympy Hessian cross-check
(about a minute) runs only with QUAD3D_REF_SYMPY=1."""

import copy
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import quad3d_ref as qr  # noqa: E402


@pytest.fixture(scope="module")
def sysm():
    return qr.quad_system()


def _total_weight(s):
    return s.masses.sum() * s.g


def test_equilibrium_gradient_vanishes(sysm):
    res = qr.equilibrium_residual()
    assert np.max(np.abs(res)) < 1e-12 * _total_weight(sysm)


def test_static_tensions(sysm):
    # vertical components of each stage carry the weight below
    for st in range(4):
        ws = [w for w in sysm.wires if w.stage == st]
        vert = sum(w.tension * qr._wire_vector(w, sysm.cm)[2] / w.length
                   for w in ws)
        assert vert == pytest.approx(sysm.g * sysm.masses[st:].sum(),
                                     rel=1e-14)


def test_geometry(sysm):
    h1 = math.sqrt(0.445 ** 2 - 0.16 ** 2)
    assert sysm.cm[0, 2] == pytest.approx(h1 + 0.001, rel=1e-15)
    h2 = math.sqrt(0.3085 ** 2 - 0.14 ** 2)
    assert sysm.cm[1, 2] - sysm.cm[0, 2] == pytest.approx(h2 + 0.002,
                                                          rel=1e-14)
    assert sysm.cm[3, 2] - sysm.cm[2, 2] == pytest.approx(0.602, rel=1e-14)
    assert len(sysm.wires) == 14 and len(sysm.blades) == 6


def test_symmetric_positive_definite(sysm):
    assert np.allclose(sysm.M, sysm.M.T, rtol=0, atol=0)
    assert np.max(np.abs(sysm.K - sysm.K.T)) <= 1e-14 * np.max(np.abs(sysm.K))
    s = 1 / np.sqrt(np.diag(sysm.M))
    assert np.linalg.eigvalsh(sysm.K * s[:, None] * s[None, :]).min() > 0


def test_rotation_second_derivatives_sympy():
    """The analytic d^2(R p)/da_i da_j used in the assembly."""
    import sympy as sp
    a = sp.symbols("a0:3")
    R = sp.Matrix(qr._rot(a[0], a[1], a[2], sp.cos, sp.sin))
    p = sp.Matrix(sp.symbols("p0:3"))
    Rp = R * p
    pn = np.array([0.3, -0.7, 1.1])
    zero = {**{s: 0 for s in a}, **dict(zip(p, pn))}
    for i in range(3):
        assert np.allclose(np.array(Rp.diff(a[i]).subs(zero), float).ravel(),
                           qr._L[i] @ pn, atol=1e-15)
        for j in range(3):
            lo, hi = min(i, j), max(i, j)
            ref = qr._L[hi] @ qr._L[lo] @ pn
            val = np.array(Rp.diff(a[i]).diff(a[j]).subs(zero), float).ravel()
            assert np.allclose(val, ref, atol=1e-15)


def test_hessian_matches_literal_potential_mpmath(sysm):
    """Analytic Hessian vs high-precision differences of the literal V."""
    H, grad = qr.hessian_mpmath(sysm)
    scale = np.max(np.abs(sysm.K_full))
    assert np.max(np.abs(H - sysm.K_full)) < 1e-13 * scale
    nqd = 24 + len(sysm.blades)
    assert np.max(np.abs(grad[:nqd])) < 1e-12 * _total_weight(sysm)


@pytest.mark.skipif(os.environ.get("QUAD3D_REF_SYMPY") != "1",
                    reason="slow symbolic cross-check (set QUAD3D_REF_SYMPY=1)")
def test_hessian_matches_literal_potential_sympy(sysm):
    H, grad = qr.hessian_sympy(sysm)
    scale = np.max(np.abs(sysm.K_full))
    assert np.max(np.abs(H - sysm.K_full)) < 1e-13 * scale


def test_dc_limits():
    assert abs(qr.quad_response(1e-4, "ground_x", "tm.x")[0] - 1) < 1e-6
    assert abs(qr.quad_response(1e-4, "ground_y", "tm.y")[0] - 1) < 1e-6
    assert abs(qr.quad_response(1e-4, "ground_z", "tm.z")[0] - 1) < 1e-6
    assert abs(qr.quad_response(1e-4, "ground_yaw", "tm.yaw")[0] - 1) < 1e-6
    # exact static rigid-body invariance
    s = qr.quad_system()
    for drv, out in [("ground_x", "x"), ("ground_y", "y"), ("ground_z", "z")]:
        ug, _ = qr.drive_vectors(drv)
        q = np.linalg.solve(s.K, -s.K_qg @ ug)
        for b in qr.BODY_NAMES:
            assert q[s.names.index(f"{b}.{out}")] == pytest.approx(1, abs=1e-9)


def test_high_frequency_free_mass():
    m = qr.quad_parameters()["bodies"][3]["mass"]
    for f in (1e4, 1e5):
        w = 2 * math.pi * f
        h = qr.quad_response(f, "tm.fx", "tm.x")[0]
        assert h.real * (-m * w ** 2) == pytest.approx(1, rel=1e-5 if f < 5e4
                                                       else 1e-6)


def test_ground_x_symmetry():
    f = np.array([0.1, 0.44, 1.0, 3.0, 10.0])
    for b in qr.BODY_NAMES:
        for d in ("y", "roll", "yaw"):
            h = qr.quad_response(f, "ground_x", f"{b}.{d}")
            assert np.max(np.abs(h)) < 1e-12
    # and ground_pitch about the origin moves no structure point
    ug, _ = qr.drive_vectors("ground_pitch")
    assert np.all(ug == 0)


def test_lowest_longitudinal_mode():
    modes = qr.quad_modes()
    long = [f for f, name, _ in modes if name.endswith(".x")]
    assert 0.4 < min(long) < 0.5
    assert all(f > 0.2 for f, _, _ in modes)


def _one_body_toy(k_ax):
    """One body hanging from 2 blades (at the structure) on 2 vertical
    wires of axial stiffness ``k_ax`` [N/m]."""
    p = qr.quad_parameters()
    m, l, r = 22.11, 0.4, 540e-6
    p["bodies"] = [dict(name="top", mass=m, inertia=(0.4, 0.07, 0.4))]
    p["stages"] = [dict(name="toy", length=l, radius=r,
                        E=k_ax * l / (math.pi * r ** 2),
                        upper_x=0.0, upper_y=0.1, upper_dz=0.0,
                        lower_x=0.0, lower_y=0.1, lower_dz=-0.001,
                        blade_fc=2.33, blade_mass=m)]
    return p


def test_blade_condensation_toy_rigid_wires():
    """With (nearly) rigid vertical wires the bounce is f_c."""
    s = qr.quad_system(_one_body_toy(1e10))
    assert s.K.shape == (6, 6) and len(s.blades) == 2
    assert np.max(np.abs(qr.equilibrium_residual(s.params))) < 1e-12 * 217
    modes = qr.quad_modes(s.params)
    bounce = [f for f, name, _ in modes if name == "top.z"]
    assert len(bounce) == 1
    assert bounce[0] == pytest.approx(2.33, rel=1e-6)
    k_b = 0.5 * (2 * math.pi * 2.33) ** 2 * 22.11
    assert s.K[2, 2] == pytest.approx(2 * k_b, rel=1e-6)
    # and the simple pendulum (length from blade tip to CM: 0.401 m)
    fx = [f for f, name, _ in modes if name == "top.x"]
    assert fx[0] == pytest.approx(math.sqrt(9.81 / 0.401) / (2 * math.pi),
                                  rel=1e-2)


def test_blade_series_stiffness_toy():
    """Finite wires: vertical stiffness = blade and wire in series, x2."""
    k_w = 2.2e11 * math.pi * 540e-6 ** 2 / 0.4
    s = qr.quad_system(_one_body_toy(k_w))
    k_b = 0.5 * (2 * math.pi * 2.33) ** 2 * 22.11
    assert s.K[2, 2] == pytest.approx(2 / (1 / k_b + 1 / k_w), rel=1e-12)
    # coupling to ground z is minus the same stiffness (split over 2 points)
    assert s.K_qg[2, 2] + s.K_qg[2, 5] == pytest.approx(-s.K[2, 2],
                                                         rel=1e-12)


def test_params_copy_independent():
    p = copy.deepcopy(qr.quad_parameters())
    p["stages"][3]["E"] *= 2
    s2 = qr.quad_system(p)
    assert not np.allclose(s2.K, qr.quad_system().K)
