"""Stiff wires made of segments (thick-ended and tapered fibres) against independent references.

References, none of them using the package's segment algebra:

* the uniform stiff wire (``StiffWire``, its own closed forms) for a wire cut
  into identical segments;
* a plain 4 x 4 transfer-matrix product in mpmath, written here from the
  equation of motion (the exponential basis of the roots of
  ``EI k^4 - T k^2 + P = 0``), with enough digits to absorb its
  ``exp(2 lambda_1 l)`` cancellation and keep 30;
* the independent finite-element model of a fibre pendulum
  (``tests/taperref.py``: Hermite beams, graded mesh, Richardson);
* a chain of ideal strings (2 x 2 transfer matrices) for ``EI -> 0``.
"""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus
import taperref
from e2esus.backends.numpy_backend import shared_lambdify
from e2esus.elements.mass import PointMass
from e2esus.elements.stiff_wire import Segment, SegmentedStiffWire, StiffWire
from e2esus.errors import ModelError
from e2esus.loss import Loss
from e2esus.modelfile import build_from_dict

S = sp.Symbol("s")
G = 9.81
E_SILICA, RHO_SILICA = 7.2e10, 2200.0
M_BOB = 10.0
T_FIBRE = M_BOB * G


def round_segment(length, radius, E=E_SILICA, density=RHO_SILICA, phi=0.0):
    return Segment(length, density * math.pi * radius**2, E, math.pi * radius**4 / 4, Loss.of(phi), radius)


#: the fibre of the brief: 0.6 m, 200 um thin middle, 400 um x 20 mm ends
STEP_FIBRE = [(0.02, 400e-6), (0.56, 200e-6), (0.02, 400e-6)]


def stamp_function(wire):
    """``(C_tt, C_tb, C_bb, Z12, Z22)`` of an element as a numpy function of ``s`` (the numpy backend's route)."""
    fn = shared_lambdify([S], list(wire.end_compliances(S)))
    return lambda s: np.array([complex(np.ravel(v)[0]) for v in fn(np.array([s], dtype=complex))])


# -- an independent reference: the plain transfer-matrix product in mpmath -----------------
def mp_transfer(s, T, EI, rho, length):
    """Transfer matrix of ``(u, u', EI u'', T u' - EI u''')`` over one uniform segment (mpmath).

    ``F = V diag(exp(k_j l)) V^-1`` over the four roots ``k_j`` of
    ``EI k^4 - T k^2 + rho s^2 = 0``, ``V`` holding the state of ``exp(k z)``.
    """
    P = rho * s**2
    r = mpmath.sqrt(T**2 - 4 * EI * P)
    k1, k2 = mpmath.sqrt((T + r) / (2 * EI)), mpmath.sqrt((T - r) / (2 * EI))
    ks = [k1, -k1, k2, -k2]
    V = mpmath.matrix([[1] * 4, ks, [EI * k**2 for k in ks], [T * k - EI * k**3 for k in ks]])
    D = mpmath.diag([mpmath.exp(k * length) for k in ks])
    return V * D * mpmath.inverse(V)


def mp_compliances(s, T, segments, digits=30):
    """``(C_tt, C_tb, C_bb, Z12, Z22)`` (m/N) of a segmented wire, clamped slopes, from the plain product.

    ``segments``: ``(EI, rho, l)`` top first.  The product loses about
    ``2 sum Re(lambda_1) l / ln 10`` digits; that many more are carried.
    """
    with mpmath.workdps(30):
        growth = sum(mpmath.re(mpmath.sqrt((T + mpmath.sqrt(T**2 - 4 * EI * rho * mpmath.mpc(s) ** 2)) / (2 * EI)))
                     * L for EI, rho, L in segments)
    dps = int(digits + 20 + 2 * growth / math.log(10))
    with mpmath.workdps(dps):
        s, T = mpmath.mpc(s), mpmath.mpf(T)
        F = mpmath.eye(4)
        for EI, rho, L in segments:
            F = mp_transfer(s, T, mpmath.mpmathify(EI), mpmath.mpf(rho), mpmath.mpf(L)) * F
        # state y = (u, u', M, V); top: u' = 0, V = -g; bottom: u' = 0, V = r

        def ends(g, r):
            A = mpmath.matrix([[F[1, 0], F[1, 2]], [F[3, 0], F[3, 2]]])
            x = mpmath.lu_solve(A, mpmath.matrix([F[1, 3] * g, r + F[3, 3] * g]))
            return x[0], F[0, 0] * x[0] + F[0, 2] * x[1] - F[0, 3] * g

        ut, ub = ends(1, 0)
        vt, vb = ends(0, 1)
        dt, db = ends(1, -1)
        return [complex(x) for x in (ut, vt, vb, ut - ub, dt - db)]


# -- 1. limits ----------------------------------------------------------------------------
FIBRE_1 = (T_FIBRE, E_SILICA * math.pi * 200e-6**4 / 4, RHO_SILICA * math.pi * 200e-6**2)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_identical_segments_equal_one_segment(n):
    """N identical segments = the uniform stiff wire to 1e-12, 0.1 Hz to above the 25th violin mode (loss angle on).

    Near a violin mode the wire is within ~2d/l of a pole of its end compliances, and the end-to-end
    differences of a symmetric wire are small there (|Z| ~ 1e-3 |C_tt|, a removable 0/0 in the
    segment formulas): there they agree to 1e-12 of 1 % of the compliance, everywhere else to 1e-12 of
    themselves.
    """
    T, EI, rho = FIBRE_1
    L, phi = 0.6, 1e-4
    one = StiffWire("w", L, rho, E_SILICA, math.pi * 200e-6**4 / 4, loss_angle=phi, tension=T)
    same, cross = one.compliances(S)
    _Q, Z = one.conditioned_stamp(S)
    ref_fn = shared_lambdify([S], [same, cross, Z[0, 1] / S**2, Z[1, 1] / S**2])
    segs = SegmentedStiffWire("w", [round_segment(L / n, 200e-6, phi=phi)] * n, tension=T)
    got_fn = stamp_function(segs)
    f1 = float(one.violin_frequency(1))
    between = (0.1, 1.0, 37.0, 0.43 * f1, 1.5 * f1, 10.5 * f1, 12.3 * f1, 25.7 * f1)
    near = (0.999 * f1, 1.001 * float(one.violin_frequency(2)), 0.9995 * float(one.violin_frequency(10)))
    worst = 0.0
    for f in between + near:
        s = 2j * math.pi * f
        ctt, ctb, z12, z22 = np.array([complex(np.ravel(v)[0]) for v in ref_fn(np.array([s]))])
        got = got_fn(s)
        err = np.abs(got[:3] / np.array([ctt, ctb, ctt]) - 1)
        assert np.all(err < 1e-12), (f, err)
        scale = np.abs([z12, z22]) if f in between else np.maximum(np.abs([z12, z22]), 1e-2 * abs(ctt))
        zerr = np.abs(got[3:] - [z12, z22]) / scale
        assert np.all(zerr < 1e-12), (f, zerr)
        worst = max(worst, float(err.max()), float(zerr.max()))
    assert worst > 0          # the two routes are different computations


def test_string_limit():
    """EI -> 0 (moduli x 1e-14): the segmented wire tends to the chain of ideal strings, error O(d/l)."""
    T = T_FIBRE
    pieces = [(0.05, 500e-6), (0.4, 200e-6), (0.15, 300e-6)]
    wire = SegmentedStiffWire("w", [round_segment(L, r, E=E_SILICA * 1e-14) for L, r in pieces], tension=T)
    fn = stamp_function(wire)
    d_over_l = max(math.sqrt(E_SILICA * 1e-14 * math.pi * r**4 / 4 / T) / L for L, r in pieces)
    for f in (0.3, 47.0, 812.0, 2900.0):
        s = 2j * math.pi * f
        # the string chain: (u, T u') through 2 x 2 transfer matrices
        F = np.eye(2, dtype=complex)
        for L, r in pieces:
            k = s * math.sqrt(RHO_SILICA * math.pi * r**2 / T)
            F = np.array([[np.cosh(k * L), np.sinh(k * L) / (T * k)], [T * k * np.sinh(k * L), np.cosh(k * L)]]) @ F
        ctt, ctb, cbb = F[1, 1] / F[1, 0], 1 / F[1, 0], F[0, 0] / F[1, 0]
        got = fn(s)
        for g, r in zip(got[:3], (ctt, ctb, cbb)):
            assert abs(g / r - 1) < 40 * d_over_l
        # and far from it with the real modulus (so the comparison can fail)
    real = stamp_function(SegmentedStiffWire("w", [round_segment(L, r) for L, r in pieces], tension=T))
    assert abs(real(2j * math.pi * 812.0)[0] / fn(2j * math.pi * 812.0)[0] - 1) > 1e-3


def test_reciprocity_reversal_and_passivity():
    """Turning the wire upside down swaps C_tt and C_bb and keeps C_tb; with losses (C - C^H)/2i <= 0."""
    pieces = [round_segment(0.03, 450e-6, phi=2e-4), round_segment(0.5, 200e-6, phi=1e-5),
              round_segment(0.02, 350e-6, phi=5e-4)]
    down = stamp_function(SegmentedStiffWire("w", pieces, tension=T_FIBRE, gamma_over_rho=0.05))
    up = stamp_function(SegmentedStiffWire("w", pieces[::-1], tension=T_FIBRE, gamma_over_rho=0.05))
    for f in np.geomspace(0.05, 8000, 37):
        s = 2j * math.pi * f
        a, b = down(s), up(s)
        assert abs(a[0] / b[2] - 1) < 1e-11 and abs(a[2] / b[0] - 1) < 1e-11 and abs(a[1] / b[1] - 1) < 1e-11
        C = np.array([[a[0], a[1]], [a[1], a[2]]])
        H = (C - C.conj().T) / 2j
        lam = np.linalg.eigvalsh(H)
        assert lam.max() <= 1e-12 * np.abs(C).max(), (f, lam)     # power flows into the wire, never out
        assert lam.min() < 0


# -- 2. against the plain product at 30 digits ------------------------------------------------
ASYM = [(0.025, 420e-6, 3e-4), (0.01, 300e-6, 1e-4), (0.54, 210e-6, 4e-7), (0.015, 380e-6, 2e-4)]


def _asym_wire():
    return [round_segment(L, r, phi=phi) for L, r, phi in ASYM]


def _asym_mp(s):
    return mp_compliances(s, T_FIBRE, [(E_SILICA * (1 + 1j * phi) * math.pi * r**4 / 4, RHO_SILICA * math.pi * r**2, L)
                                       for L, r, phi in ASYM])


def test_compliances_match_30_digit_transfer_product():
    """The element's compliances (numpy route) = the 30-digit plain product to 1e-12, 1 Hz ... 3 kHz and above."""
    fn = stamp_function(SegmentedStiffWire("w", _asym_wire(), tension=T_FIBRE))
    for f in (0.01, 1.0, 100.0, 3000.0, 7400.0):
        s = 2j * math.pi * f
        ref = _asym_mp(s)
        got = fn(s)
        err = [abs(g / r - 1) for g, r in zip(got, ref)]
        assert max(err) < 1e-12, (f, err)


def test_backends_match_30_digit_transfer_product():
    """numpy and compiled backends of a model holding the wire = the 30-digit product to 1e-10 at 1, 100, 3000 Hz.

    The wire hangs between two light masses with forces on them: ``x = (C^-1 + s^2 diag(m))^-1 f``,
    computed in mpmath from the reference compliances.
    """
    m1, m2 = 2e-4, 7e-4
    wire = SegmentedStiffWire("fibre", _asym_wire(), tension=T_FIBRE)
    model = e2esus.Model([PointMass("a", m1, force="fa"), wire, PointMass("b", m2, force="fb")],
                         [("fibre.top", "a"), ("fibre.bottom", "b")], {})
    f = np.array([1.0, 100.0, 3000.0])
    outs = [model.outputs.index(c) for c in ("a.x", "b.x")]
    ins = [model.inputs.index(c) for c in ("fa.x", "fb.x")]
    H = {b: model.frequency_response(f, backend=b)[:, outs][:, :, ins] for b in ("numpy", "compiled")}
    for k, fk in enumerate(f):
        s = 2j * math.pi * fk
        ctt, ctb, cbb, _z12, _z22 = _asym_mp(s)
        with mpmath.workdps(30):
            C = mpmath.matrix([[ctt, ctb], [ctb, cbb]])
            ref = mpmath.inverse(mpmath.inverse(C) + mpmath.mpc(s) ** 2 * mpmath.diag([m1, m2]))
        for backend, h in H.items():
            for i in range(2):
                for j in range(2):
                    assert abs(h[k, i, j] / complex(ref[i, j]) - 1) < 1e-10, (backend, fk, i, j)


# -- 3. against the finite-element reference -----------------------------------------------------
def fibre_pendulum(profile, **wire):
    """The pendulum of ``taperref.fibre_modes``: top clamped to ground, point mass M at the bottom, uniform tension.

    e2esus's 1-D wire takes as tension the weight hanging below it, its own weight included; the
    reference's tension is uniform and excludes the fibre, so ``tension = M g`` is given explicitly.  The
    point mass is M alone: the fibre's inertia is in its own Green's function, as in the reference's
    mass matrix.
    """
    table = {"name": "fibre", "type": "wire", "transverse": "stiff", "density": RHO_SILICA,
             "youngs_modulus": E_SILICA, "tension": "M*g", **wire}
    if profile is not None:
        table["segments"] = [{"length": L, "radius": r} for L, r in profile]
    data = {"model": {"connect": [["fibre.top", "top"], ["fibre.bottom", "bob"]]},
            "parameters": {"M": M_BOB, "g": G, "phi": 1e-5},
            "elements": [{"name": "top", "type": "displacement"}, table,
                         {"name": "bob", "type": "mass", "mass": "M", "force": "f"}]}
    return build_from_dict(data, "fibre_pendulum.toml")


@pytest.fixture(scope="module")
def step_fe():
    return taperref.fibre_modes(STEP_FIBRE, T_FIBRE, M_BOB, E_SILICA, RHO_SILICA, n_modes=4)


def test_pendulum_and_violin_modes_match_finite_elements(step_fe):
    """Thick-ended fibre pendulum: the pendulum and the first three violin modes = FE to 1e-9 (target 1e-6)."""
    model = fibre_pendulum(STEP_FIBRE)
    table = model.modes(0.1, 1.1 * step_fe["freq_hz"][3])
    assert len(table) == 4
    assert table[0].label == "pendulum/x (bob)"
    assert [m.label for m in table[1:]] == [f"violin {n} of fibre" for n in (1, 2, 3)]
    got = np.array([m.frequency for m in table])
    rel = np.abs(got / step_fe["freq_hz"] - 1)
    assert np.all(rel < 1e-9), rel
    assert np.all(np.abs(got - step_fe["freq_hz"]) < 10 * step_fe["err_estimate"]["freq_hz"] + 1e-12 * got)
    # the thick ends matter: the uniform 200 um fibre is off by far more
    thin = taperref.fibre_modes([(0.6, 200e-6)], T_FIBRE, M_BOB, E_SILICA, RHO_SILICA, n_modes=4)
    assert np.all(np.abs(thin["freq_hz"] / got - 1) > 1e-4)


def test_dilution_matches_finite_elements(step_fe):
    """1/(Q phi) of the modes with a loss angle phi = the FE's bending share E_bend/(E_bend + E_tens).

    To first order in phi the loss of a mode is phi times the fraction of its potential energy stored in
    bending; the pendulum's Q (1.5e7 here) is resolved to some 1e-5 by the mode finder, the violin modes'
    far better.  The thick ends carry the bending: the pendulum's dilution is L/d_end = 154, not L/d = 620.
    """
    phi = 1e-5
    model = fibre_pendulum(STEP_FIBRE, loss_angle="phi")
    table = model.modes(0.1, 1.1 * step_fe["freq_hz"][3], damping=["phi"])
    got = np.array([1 / (m.q * phi) for m in table])
    r = step_fe["energy_ratio"]
    rel = np.abs(got / (r / (1 + r)) - 1)
    assert rel[0] < 1e-4 and np.all(rel[1:] < 1e-9), rel
    assert 1 / got[0] == pytest.approx(0.6 / math.sqrt(E_SILICA * math.pi * 400e-6**4 / 4 / T_FIBRE), rel=0.05)


def test_taper_shorthand_matches_finite_elements_of_its_segments():
    """The tapered-fibre keys make the piecewise-constant profile the FE model is given (modes to 1e-9), and that
    profile approaches the linear taper as the segments per taper grow."""
    L_end, taper = 0.02, 0.004
    model = fibre_pendulum(None, length=0.6, radius=200e-6, end_radius=400e-6, end_length=L_end,
                           taper_length=taper, taper_segments=1)
    wire = model.element("fibre")
    radii = [float(s.radius) for s in wire.segments]
    lengths = [float(s.length) for s in wire.segments]
    assert radii == pytest.approx([400e-6, 300e-6, 200e-6, 300e-6, 400e-6], rel=1e-15)
    assert lengths == pytest.approx([0.02, 0.004, 0.552, 0.004, 0.02], rel=1e-14)
    fe = taperref.fibre_modes(list(zip(lengths, radii)), T_FIBRE, M_BOB, E_SILICA, RHO_SILICA, n_modes=2)
    table = model.modes(0.1, 1.2 * fe["freq_hz"][1])
    got = np.array([m.frequency for m in table])
    assert np.all(np.abs(got / fe["freq_hz"] - 1) < 1e-9)
    # the midpoint radii approximate the linear taper: the error falls like 1/n^2 with n segments per taper
    two = fibre_pendulum(None, length=0.6, radius=200e-6, end_radius=400e-6, end_length=L_end,
                         taper_length=taper, taper_segments=2).element("fibre")
    assert [float(s.radius) for s in two.segments[1:3]] == pytest.approx([350e-6, 250e-6])
    linear = taperref.fibre_modes(taperref.tapered_profile(0.6, 200e-6, 400e-6, L_end, taper, E=E_SILICA,
                                                           density=RHO_SILICA), T_FIBRE, M_BOB, n_modes=2)
    fe2 = taperref.fibre_modes([(float(s.length), float(s.radius)) for s in two.segments], T_FIBRE, M_BOB,
                               E_SILICA, RHO_SILICA, n_modes=2)
    e1, e2 = abs(got[1] / linear["freq_hz"][1] - 1), abs(fe2["freq_hz"][1] / linear["freq_hz"][1] - 1)
    assert e1 < 2e-5 and 3 < e1 / e2 < 5


# -- 4. model files ------------------------------------------------------------------------------
def _table(**wire):
    base = {"name": "w", "type": "wire", "transverse": "stiff", "density": RHO_SILICA, "youngs_modulus": E_SILICA,
            "tension": "M*g", "segments": [{"length": 0.02, "radius": 4e-4}, {"length": 0.58, "radius": 2e-4}]}
    base.update(wire)
    for k in [k for k, v in base.items() if v is None]:
        del base[k]
    return {"model": {"connect": [["w.top", "top"], ["w.bottom", "bob"]]},
            "parameters": {"M": 10.0, "g": 9.81, "l2": 0.58},
            "materials": {"glass": {"density": 2500.0, "youngs_modulus": 6e10, "loss_angle": 1e-4}},
            "elements": [{"name": "top", "type": "displacement"}, base,
                         {"name": "bob", "type": "mass", "mass": "M", "force": "f"}]}


def test_model_file_segments_and_defaults():
    """The wire's density, modulus and loss angle are the segments' defaults; a segment's own material wins."""
    m = build_from_dict(_table(loss_angle=2e-6, segments=[
        {"length": 0.02, "radius": 4e-4}, {"length": "l2", "diameter": 4e-4, "material": "glass"}]), "p.toml")
    w = m.element("w")
    sub = {m.symbols[k]: v for k, v in m.parameter_values.items()}

    def num(e):
        return float(sp.sympify(e).xreplace(sub))

    assert isinstance(w, SegmentedStiffWire) and len(w.segments) == 2
    top, mid = w.segments
    assert num(top.youngs_modulus) == E_SILICA and num(top.loss.structural) == 2e-6
    assert num(top.linear_density) == pytest.approx(RHO_SILICA * math.pi * 16e-8)
    assert num(mid.youngs_modulus) == 6e10 and num(mid.linear_density) == pytest.approx(2500 * math.pi * 4e-8)
    assert num(mid.loss.structural) == 1e-4                 # the segment's material, not the wire's loss_angle
    assert num(w.length) == pytest.approx(0.6)
    m3 = build_from_dict(_table(length=0.05, segments=[
        {"length": 0.02, "radius": 4e-4},
        {"length": 0.03, "linear_density": 1e-3, "second_moment": 2e-14, "loss_angle": 3e-6}]), "p.toml")
    s2 = m3.element("w").segments[1]
    assert float(s2.second_moment) == 2e-14 and float(s2.loss.structural) == 3e-6 and s2.radius is None
    info = m3.element_data()["w"]
    assert info["segment_length"] == pytest.approx([0.02, 0.03]) and info["segments"] == "2 segments"
    assert info["segment_flexural_length"][0] == pytest.approx(math.sqrt(E_SILICA * math.pi * 4e-4**4 / 4 / 98.1))
    assert "segment_radius" not in info        # the second segment gives no radius


@pytest.mark.parametrize("change,key,text", [
    (dict(segments=[{"length": 0.0, "radius": 4e-4}, {"length": 0.6, "radius": 2e-4}]),
     "elements.w.segments[0].length", "> 0"),
    (dict(segments=[{"length": 0.02, "radius": -4e-4}, {"length": 0.58, "radius": 2e-4}]),
     "elements.w.segments[0].radius", "> 0"),
    (dict(length=0.7), "elements.w.segments", "sum to 0.6 m, not length = 0.7 m"),
    (dict(length="l2"), "elements.w.segments", "cannot show"),
    (dict(segments=[{"length": 0.6, "radius": 2e-4, "colour": "red"}]), "elements.w.segments[0].colour",
     "unknown key for a segment"),
    (dict(segments=[{"radius": 2e-4}]), "elements.w.segments[0].length", "missing required key"),
    (dict(segments=[]), "elements.w.segments", "non-empty list"),
    (dict(segments={"length": 0.6}), "elements.w.segments", "non-empty list"),
    (dict(segments=[{"length": 0.05, "radius": 2e-4}] * 12), "elements.w.segments", "at most 7 segments"),
    (dict(segments=[{"length": 0.6}]), "elements.w.segments[0].radius", "give radius or diameter"),
    (dict(segments=[{"length": 0.6, "radius": 2e-4}], density=None), "elements.w.segments[0].density", "missing"),
    (dict(segments=[{"length": 0.6, "radius": 2e-4}], youngs_modulus=None), "elements.w.segments[0].youngs_modulus",
     "missing"),
    (dict(loss_angle="phi_x"), "elements.w.loss_angle", "unknown parameter"),
    (dict(segments=[{"length": 0.6, "linear_density": 1e-3}]), "elements.w.segments[0].second_moment",
     "second_moment"),
    (dict(ends="pinned"), "elements.w.ends", "clamped"),
    (dict(end_radius=4e-4), "elements.w.end_radius", "either segments or the tapered-fibre keys"),
    (dict(radius=2e-4), "elements.w.radius", "per segment"),
    (dict(transverse="string", youngs_modulus=None), "elements.w.segments", 'needs transverse = "stiff"'),
    (dict(segments=None, length=0.6, radius=2e-4, end_radius=4e-4, end_length=0.35), "elements.w.length",
     "leave no middle"),
    (dict(segments=None, length=0.6, radius=2e-4, end_length=0.02), "elements.w.end_radius", "missing"),
    (dict(segments=None, length=0.6, radius=2e-4, end_radius=4e-4, end_length=0.02, taper_length=0.01,
          taper_segments=3), "elements.w.taper_segments", "exceed"),
    (dict(segments=None, length=0.6, radius=2e-4, end_radius=4e-4, end_length=0.02, taper_segments=0),
     "elements.w.taper_segments", "positive integer"),
    (dict(segments=None, radius=2e-4, end_radius=4e-4, end_length=0.02), "elements.w.length", "missing"),
])
def test_model_file_errors(change, key, text):
    with pytest.raises(ModelError) as exc:
        build_from_dict(_table(**change), "p.toml")
    assert exc.value.key == key, str(exc.value)
    assert text in exc.value.message and "\n" not in str(exc.value)
    assert str(exc.value).startswith("p.toml: ")


def test_material_loss_per_segment():
    """Without a loss_angle each segment takes its material's loss with its own diameter and static stress:
    phi = phi_0 (1 + 8 d_s/d) + Delta w tau/(1 + w^2 tau^2), Delta = E T0 (alpha - beta sigma/E)^2/(rho C),
    tau = 0.0737 rho C d^2/K, sigma = T/(pi r^2) (fused silica's constants, written here)."""
    m = build_from_dict(_table(youngs_modulus=None, density=None, material="fused_silica", segments=None,
                               length=0.6, radius=2e-4, end_radius=4e-4, end_length=0.02, taper_length=0.004),
                        "p.toml")
    got = m.element_data()["w"]["segment_loss_angle_at_100hz"]
    rho, E, phi0, alpha, beta, C, K, ds, T0 = 2200.0, 72e9, 4.1e-10, 3.9e-7, 1.52e-4, 772.0, 1.38, 1.5e-2, 290.0
    w = 2 * math.pi * 100
    for r, phi in zip((4e-4, 3e-4, 2e-4, 3e-4, 4e-4), got):
        d, sigma = 2 * r, 98.1 / (math.pi * r**2)
        delta = E * T0 * (alpha - beta * sigma / E) ** 2 / (rho * C)
        tau = 0.0737 * rho * C * d**2 / K
        assert phi == pytest.approx(phi0 * (1 + 8 * ds / d) + delta * w * tau / (1 + (w * tau) ** 2), rel=1e-12)
    assert got[2] > 10 * got[0]            # the thin middle's thermoelastic peak is near 100 Hz


def test_info_shows_the_segments(capsys):
    from e2esus.cli import main

    assert main(["info", "tapered_fibre_pendulum"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.strip().startswith("fibre:"))
    for word in ("segments=tapered fibre", "segment_length=[", "segment_radius=[", "segment_flexural_length=[",
                 "violin_estimate_hz=["):
        assert word in line, line
