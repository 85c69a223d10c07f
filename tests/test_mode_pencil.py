"""The closed-loop roots of a rational model all at once (e2esus.analysis.mode_pencil), against a state space
built from the physics without the package's mode finder.

A reduced copy of the active platform (docs/platforms.md): one stage on three six-axis springs at 120 degrees
(no preload), a seismometer's proof mass on a damped six-axis spring at its centre of mass, the x displacement sensor
and the x seismometer blended into the x actuator by the platform's own stage-1 x loops (the same zeros,
poles and gains as ``blend1_x_seis`` and ``blend1_x_cps`` in ``active_platform.toml``).  The reference
assembles ``M q'' + C q' + K q = B u`` over the two bodies' twelve coordinates (the legs' stiffness through
their lever arms), the filters as scipy state spaces of their
polynomials, closes the x loops (``u = K_seis (x - x_s) + K_cps x``, positive as written) and takes the
eigenvalues of the closed-loop state matrix.
"""

import math

import mpmath
import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.analysis import mode_closed_bands as bands
from e2esus.analysis import mode_closed_loop as closed
from e2esus.errors import ModelError
from e2esus.analysis.mode_pencil import laurent_coefficients, pencil_roots
from e2esus.analysis.mode_problem import Problem, problem_data
from e2esus.analysis.modes import find_modes
from e2esus.modelfile import load_model

M, I_T, I_Y = 3000.0, 739.0, 1353.75          # kg, kg m^2: stage (tilt, yaw)
K_T = [3e5, 3.5e5, 4.5e5]                      # N/m: the spring's x, y, z stiffnesses
K_R = [4e4, 4.2e4, 3.8e4]                      # N m/rad: roll, pitch, yaw
MS, IS = 5.0, 0.05                             # kg, kg m^2: proof mass
FS = [0.95, 0.96, 0.97, 0.98, 0.99, 1.0]       # Hz: the seismometer's axes
QS = 5.0
CS, CRS = MS * 2 * math.pi / QS, IS * 2 * math.pi / QS    # N s/m, N m s/rad (the platform's c_seis, cr_seis)
F_B = (0.07, 0.1, 0.14)
F_BL = 1 / sum(1 / f for f in F_B)
F_BH = sum(F_B)
G_SEIS, G_CPS = -18146495355.562283, -63184138.3203606

LEG_R = 0.8                                    # m: three legs at 120 degrees on this radius, in the stage's plane
ANGLES = [0.0, 2 * math.pi / 3, 4 * math.pi / 3]
LEGS = [(LEG_R * math.cos(a), LEG_R * math.sin(a), 0.0) for a in ANGLES]

MODEL = f"""
[model]
name = "one_stage_x_loops"
ground_reference = [0, 0, 0]
outputs = ["stage.x", "seis.x"]
[parameters]
[[elements]]
name = "support"
type = "displacement"
position = [0, 0, -1.0]
mounts = {{ {", ".join(f"leg{k} = {list(p)}" for k, p in enumerate(LEGS))} }}
[[elements]]
name = "stage"
type = "rigid_body"
mass = {M}
inertia = [{I_T}, {I_T}, {I_Y}]
position = [0, 0, -1.0]
actuators = true
mounts = {{ {", ".join(f"leg{k} = {list(p)}" for k, p in enumerate(LEGS))}, seis = [0, 0, 0] }}
[[elements]]
name = "seis"
type = "rigid_body"
mass = {MS}
inertia = [{IS}, {IS}, {IS}]
position = [0, 0, -1.0]
mounts = {{ base = [0, 0, 0] }}
""" + "".join(f"""
[[elements]]
name = "leg{k}"
type = "spring6"
a = "support.leg{k}"
b = "stage.leg{k}"
translational_stiffness = {K_T}
rotational_stiffness = {K_R}
""" for k in range(3)) + f"""
[[elements]]
name = "seis_spring"
type = "spring6"
a = "stage.seis"
b = "seis.base"
translational_stiffness = {[MS * (2 * math.pi * f) ** 2 for f in FS[:3]]}
rotational_stiffness = {[IS * (2 * math.pi * f) ** 2 for f in FS[3:]]}
damping = [{CS}, {CS}, {CS}, {CRS}, {CRS}, {CRS}]
[sensors]
cps_x = {{ "stage.x" = 1, "support.x" = -1, unit = "m" }}
seis_x = {{ "stage.x" = 1, "seis.x" = -1 }}
[actuators]
act_x = {{ "stage.x" = 1 }}
[[loops]]
name = "blend_x_seis"
sensor = "seis_x"
actuator = "act_x"
zeros = [{F_BH}, {{ f = {1.003 * FS[0]}, q = {QS * FS[0]} }}, 13.33]
poles = [0.07, 0.1, 0.14, 120.0, {{ f = 300.0, q = 0.7 }}]
gain = {G_SEIS}
[[loops]]
name = "blend_x_cps"
sensor = "cps_x"
actuator = "act_x"
zeros = [{F_BL}, 13.33]
poles = [0.07, 0.1, 0.14, 120.0, {{ f = 300.0, q = 0.7 }}]
gain = {G_CPS}
"""


def _skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def _poly(roots):
    """``prod (1 + s/w)`` and ``(1 + s/(w q) + s^2/w^2)`` (the package's zpk convention), highest power first."""
    p = np.array([1.0])
    for r in roots:
        if isinstance(r, tuple):
            w = 2 * math.pi * r[0]
            p = np.polymul(p, [1 / w ** 2, 1 / (w * r[1]), 1.0])
        else:
            p = np.polymul(p, [1 / (2 * math.pi * r), 1.0])
    return p


def _cascade(gain, sections):
    """State space ``(A, B, C, D)`` of ``gain * prod N_k/D_k`` (each section a proper ratio of :func:`_poly`)."""
    A = np.zeros((0, 0))
    B, C, D = np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    for zeros, poles in sections:
        a2, b2, c2, d2 = scipy.signal.tf2ss(_poly(zeros), _poly(poles))
        n1, n2 = A.shape[0], a2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [b2 @ C, a2]])
        B = np.vstack([B, b2 @ D])
        C = np.hstack([d2 @ C, c2])
        D = d2 @ D
    return A, B, gain * C, gain * D


def _reference_poles():
    """Closed-loop poles (rad/s) of the reduced platform: state space from the physics, scipy and numpy only.

    Coordinates: the stage's centre-of-mass translation and rotation (6), the proof mass's (6).  A leg at
    ``p`` (from the centre of mass) is strained by ``delta = u + theta x p = u - [p]x theta``, ``Dtheta =
    theta`` (the support at rest): its stiffness on the stage is ``J^T diag(k_t, k_r) J``,
    ``J = [[I, -[p]x], [0, I]]``.  The seismometer's spring joins the two centres of mass.
    """
    Mm = np.diag([M, M, M, I_T, I_T, I_Y, MS, MS, MS, IS, IS, IS])
    K6 = np.diag(K_T + K_R)
    Ks = np.zeros((12, 12))
    for p in LEGS:
        J = np.block([[np.eye(3), -_skew(p)], [np.zeros((3, 3)), np.eye(3)]])
        Ks[:6, :6] += J.T @ K6 @ J
    ks = np.diag([MS * (2 * math.pi * f) ** 2 for f in FS[:3]] + [IS * (2 * math.pi * f) ** 2 for f in FS[3:]])
    cs = np.diag([CS] * 3 + [CRS] * 3)
    E = np.block([[np.eye(6), -np.eye(6)]])          # stage minus proof mass
    Km = Ks + E.T @ ks @ E
    Cm = E.T @ cs @ E
    Minv = np.linalg.inv(Mm)
    A = np.block([[np.zeros((12, 12)), np.eye(12)], [-Minv @ Km, -Minv @ Cm]])
    B = np.concatenate([np.zeros(12), Minv[:, 0]])[:, None]          # the actuator's force on the stage, x
    C_seis = np.zeros((1, 24))
    C_seis[0, 0], C_seis[0, 6] = 1.0, -1.0                          # x - x_s
    C_cps = np.zeros((1, 24))
    C_cps[0, 0] = 1.0                                               # x (the support at rest)
    # each filter a cascade of first- and second-order sections (one polynomial of degree 6 in s would lose
    # eight digits of its low-frequency roots to the spread of its coefficients)
    seis = [([F_BH], [0.07]), ([13.33], [0.1]), ([(1.003 * FS[0], QS * FS[0])], [(300.0, 0.7)]), ([], [0.14]),
            ([], [120.0])]
    cps = [([F_BL], [0.07]), ([13.33], [0.1]), ([], [0.14]), ([], [120.0]), ([], [(300.0, 0.7)])]
    blocks = [_cascade(G_SEIS, seis) + (C_seis,), _cascade(G_CPS, cps) + (C_cps,)]
    N = 24 + sum(b[0].shape[0] for b in blocks)
    Acl = np.zeros((N, N))
    Acl[:24, :24] = A
    o = 24
    for Af, Bf, Cf, Df, C in blocks:
        k = Af.shape[0]
        Acl[o:o + k, o:o + k] = Af
        Acl[o:o + k, :24] = Bf @ C                    # the filter's input: its sensor
        Acl[:24, o:o + k] += B @ Cf                   # its output: the actuator's force
        Acl[:24, :24] += B @ Df @ C
        o += k
    # the eigenvalues in 30 digits: double precision's QZ has a normwise backward error, and the loops' gains
    # of 1e10 beside the filters' unit coefficients cost the low-frequency real roots eight digits
    # (numpy.linalg.eigvals places the roots at 0.07, 0.1 and 0.14 Hz, exactly known, to 3e-8)
    with mpmath.workdps(30):
        ev = mpmath.eig(mpmath.matrix(Acl.tolist()), left=False, right=False)
    return np.array([complex(x) for x in ev])


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("pencil") / "one_stage.toml"
    path.write_text(MODEL)
    return load_model(str(path))


def _in_band(poles, fmin, fmax):
    up = [p for p in poles if p.imag >= -1e-9 * abs(p)]
    up = [complex(p.real, abs(p.imag)) if abs(p.imag) <= 1e-9 * abs(p) else p for p in up]
    f = np.array([abs(p) / (2 * math.pi) for p in up])
    # no reference root within 1 % of the band's edges (the shared filter poles sit exactly at 0.07, 0.1, 0.14 Hz)
    assert not np.any((np.abs(f / fmin - 1) < 0.01) | (np.abs(f / fmax - 1) < 0.01))
    return sorted([p for p, x in zip(up, f) if fmin < x < fmax], key=abs)


def _compare(found, ref):
    """Largest relative differences of frequency and Q (Q compared as 1/Q: real roots have Q 1/2)."""
    assert len(found) == len(ref), (len(found), len(ref))
    df = dq = 0.0
    for s, r in zip(sorted(found, key=abs), ref):
        df = max(df, abs(abs(s) / abs(r) - 1))
        qs, qr = -2 * s.real / abs(s), -2 * r.real / abs(r)     # 1/Q
        dq = max(dq, abs(qs - qr) / max(abs(qr), 1e-300))
    return df, dq


def test_laurent_coefficients_of_a_polynomial_matrix():
    A = [np.array([[1.0, 2.0], [0.0, 3.0]]), np.array([[0.5, 0.0], [1e10, 0.0]]), np.array([[0.0, 1.0], [0.0, 0.0]])]

    def T(s):
        return np.array([A[0] + A[1] * x + A[2] * x ** 2 / x ** 3 for x in s])

    orders, a = laurent_coefficients(T, 2.0)
    got = {int(k): a[j] for j, k in enumerate(orders)}
    assert np.allclose(got[0], A[0], rtol=0, atol=1e-14)
    assert np.allclose(got[1], A[1] * 2.0, rtol=1e-14, atol=1e-4)       # in t = s / r
    assert np.allclose(got[-1], A[2] / 2.0, rtol=0, atol=1e-14)
    assert laurent_coefficients(lambda s: np.array([np.exp(x) * np.eye(2) for x in s]), 2.0) is None


def test_closed_loop_roots_against_the_state_space(model):
    fmin, fmax = 0.05, 50.0
    ref = _in_band(_reference_poles(), fmin, fmax)
    table = find_modes(model, fmin, fmax, shapes=False)
    df, dq = _compare([m.s for m in table], ref)
    assert df < 1e-10 and dq < 1e-10, (df, dq)


def test_the_pencil_alone_against_the_state_space(model):
    """The all-at-once path (used when the continuation fails) on the same model, called directly."""
    fmin, fmax = 0.05, 50.0
    ref = _in_band(_reference_poles(), fmin, fmax)
    pvec = model.parameter_vector({})
    prob = Problem(model, pvec, data=problem_data(model))
    prob.det_numeric = True
    w_lo, w_hi = 2 * math.pi * fmin, 2 * math.pi * fmax
    seeds = pencil_roots(lambda x: prob.numeric_matrices(x)["T"], w_lo, w_hi)
    roots, origin, meta = bands.pencil_roots(prob, w_lo, w_hi)
    assert origin == {}
    df, dq = _compare([s for s, _ in roots], ref)
    assert df < 1e-10 and dq < 1e-10, (df, dq)
    # the unpolished eigenvalues: starting points, within 1e-3 of the roots (1e-4 at the blend's crowd of real
    # roots, rounding elsewhere)
    for r in ref:
        assert min(np.min(np.abs(seeds - r)), np.min(np.abs(seeds - r.conjugate()))) < 1e-3 * abs(r)


def test_a_root_on_a_band_edge_belongs_to_the_band_above_it(model):
    """The shared filter pole at exactly 0.1 Hz (a root no gain moves) on the edge between two bands."""
    below = find_modes(model, 0.05, 0.1, shapes=False)
    above = find_modes(model, 0.1, 50.0, shapes=False)
    whole = find_modes(model, 0.05, 50.0, shapes=False)
    assert len(below) + len(above) == len(whole)
    on_edge = [m for m in whole if abs(m.frequency / 0.1 - 1) < 1e-12]
    assert len(on_edge) == 1
    assert any(abs(m.frequency / 0.1 - 1) < 1e-12 for m in above)
    assert not any(abs(m.frequency / 0.1 - 1) < 1e-6 for m in below)


def test_blended_loops_share_their_denominators(model, tmp_path):
    """The x blend's two loops drive one actuator through the same poles; with one pole moved they do not."""
    def values(m):
        return {sym: float(v) for sym, v in zip(problem_data(m).parameters, m.parameter_vector({}))}

    assert bands.shared_denominators(model, values(model))
    path = tmp_path / "moved.toml"
    path.write_text(MODEL.replace("poles = [0.07, 0.1, 0.14, 120.0, { f = 300.0, q = 0.7 }]\ngain = " + str(G_CPS),
                                  "poles = [0.07, 0.1, 0.15, 120.0, { f = 300.0, q = 0.7 }]\ngain = " + str(G_CPS)))
    moved = load_model(str(path))
    assert "0.15, 120.0" in path.read_text()
    assert not bands.shared_denominators(moved, values(moved))


def test_above_a_pretended_wire_pole_the_continuation_with_the_shared_poles_divided_out(model, monkeypatch):
    """The route of a model whose numeric form is a polynomial only well below its wires' first pole.

    The every-root-at-once path is made to refuse every band reaching above 100 Hz (as a wire's violin pole
    at 400 Hz would make it), so 0.05-500 Hz is split: that path below about 100 Hz, and above it the
    continuation, through the blend loops' shared poles at 120 and 300 Hz (the copies no gain moves divided
    out and placed at the poles), checked by the argument principle on its band.  Against the state space.
    """
    fmin, fmax = 0.05, 500.0
    ref = _in_band(_reference_poles(), fmin, fmax)
    pencil = bands.pencil_roots
    below = bands.pencil_below_poles
    calls = []

    def polynomial_below_100_hz(prob, w_lo, w_hi, split=False):
        calls.append(w_hi / (2 * math.pi))
        return None if w_hi > 2 * math.pi * 100.0 else pencil(prob, w_lo, w_hi, split=split)

    # the driver's name and the one the split below the poles calls
    monkeypatch.setattr(closed, "pencil_roots", polynomial_below_100_hz)
    monkeypatch.setattr(bands, "pencil_roots", polynomial_below_100_hz)
    monkeypatch.setattr(closed, "pencil_below_poles",
                        lambda prob, w_lo, w_hi, poles: below(prob, w_lo, w_hi, [2 * math.pi * 400.0]))
    table = find_modes(model, fmin, fmax, shapes=False)
    assert calls[0] == pytest.approx(fmax) and min(calls) == pytest.approx(100.0)
    methods = {m.method for m in table}
    assert "pencil" in methods and "double" in methods
    # the split lies in the top 15 % of the band the pencil took
    assert max(m.frequency for m in table if m.method == "pencil") < 100.0
    assert min(m.frequency for m in table if m.method != "pencil") > 100.0 / 1.15
    df, dq = _compare([m.s for m in table], ref)
    assert df < 1e-10 and dq < 1e-10, (df, dq)
    # the shared poles above the split, each once more than the loops move: at the filter's values
    for f in (120.0, 300.0):
        assert any(abs(m.frequency / f - 1) < 1e-12 for m in table)


def _band_5_500(model):
    """The numeric-form problem of the reduced platform and the state space's roots in 5-500 Hz."""
    prob = Problem(model, model.parameter_vector({}), data=problem_data(model))
    prob.det_numeric = True
    roots = [(complex(r), 1) for r in _in_band(_reference_poles(), 5.0, 500.0)]
    return prob, roots, 2 * math.pi * 5.0, 2 * math.pi * 500.0


def test_the_band_count_rejects_a_missing_root(model):
    """The argument-principle check of the continuation's band fails when a root found is left out."""
    prob, roots, w_lo, w_hi = _band_5_500(model)
    bands.check_band_count(model, prob, roots, {}, w_lo, w_hi)
    with pytest.raises(ModelError):
        bands.check_band_count(model, prob, roots[1:], {}, w_lo, w_hi)


def test_the_band_count_takes_the_roots_merged_into_a_damped_pole_line(model):
    """A line of a wire's damped pole stands for its modes exactly at the pole (no zeros of ``D``: the wires'
    factors remove them) and for the roots beside it merged into it (zeros of ``D``).  A root of the state
    space marked as such a line with no mode at the pole is still counted; marked as a pole's mode, it is not
    (and the count fails); the recovery of missing roots does not find it again."""
    prob, roots, w_lo, w_hi = _band_5_500(model)
    r0 = next(r for r, _ in roots if abs(r.imag) > 1e-6 * abs(r))
    merged = {r0: (0.0, "damped pole", None, 0)}
    bands.check_band_count(model, prob, roots, merged, w_lo, w_hi)
    assert bands.missing_roots(prob, roots, merged, w_lo, w_hi) == []
    at_pole = {r0: (0.0, "damped pole", None, 1)}
    with pytest.raises(ModelError):
        bands.check_band_count(model, prob, roots, at_pole, w_lo, w_hi)


def test_the_rings_find_the_roots_a_continuation_missed(model):
    """``missing_roots``: the roots of ``D`` that a search did not reach, found ring by ring by the argument
    principle with the known roots divided out.  A third of the pencil's roots (complex pairs and real roots)
    are withheld; the rings give them back, and the whole is the state space's set of poles."""
    fmin, fmax = 0.05, 50.0
    ref = _in_band(_reference_poles(), fmin, fmax)
    prob = Problem(model, model.parameter_vector({}), data=problem_data(model))
    prob.det_numeric = True
    w_lo, w_hi = 2 * math.pi * fmin, 2 * math.pi * fmax
    roots, _, meta = bands.pencil_roots(prob, w_lo, w_hi)
    kept = [r for k, r in enumerate(roots) if k % 3]
    withheld = [r for k, r in enumerate(roots) if not k % 3]
    assert any(abs(s.imag) > 1e-9 * abs(s) for s, _ in withheld) and any(abs(s.imag) <= 1e-9 * abs(s) for s, _ in withheld)
    meta_kept = {s: meta[s] for s, _ in kept}
    new = bands.missing_roots(prob, kept, meta_kept, w_lo, w_hi)
    assert sum(m for _, m in new) == sum(m for _, m in withheld)
    for s, _ in new:
        assert min(abs(s - r) for r, _ in withheld) < 1e-9 * abs(s)
        assert meta_kept[s][0] < 1e-9 * abs(s)               # each with its error estimate
    df, dq = _compare([s for s, m in kept + new for _ in range(m)], ref)
    assert df < 1e-10 and dq < 1e-10, (df, dq)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.floats(1e-2, 1e4), st.floats(1.001, 2.0))
def test_the_rings_discs_cover_the_ring(a, ratio):
    """Every point of the ring ``a <= |s| <= b``, its edges midway between two centres included (where the
    covering is thinnest), is inside one of the discs that search it for missing roots."""
    b = a * ratio
    rho, centres = bands.ring_discs(a, b)
    n = len(centres)
    half = np.pi / n
    angles = np.concatenate([np.linspace(0.0, 2 * np.pi, 8 * n, endpoint=False), half + 2 * np.pi * np.arange(n) / n])
    radii = np.linspace(a, b, 21)
    pts = (radii[:, None] * np.exp(1j * angles)[None, :]).ravel()
    # the centres nearest each point in angle: the one below it and the one above
    k = np.floor(np.angle(pts) % (2 * np.pi) / (2 * half)).astype(int) % n
    dist = np.minimum(np.abs(pts - centres[k]), np.abs(pts - centres[(k + 1) % n]))
    assert np.all(dist <= rho)
    # and the discs stay near the ring: no wider than it needs (at most twice the circle's length in centres)
    assert n <= 2 * math.ceil(2 * math.pi * math.sqrt(a * b) / (b - a))
