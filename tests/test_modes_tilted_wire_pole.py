"""The modes at and beside the first violin pole of the 3-D quad's steel wires ``w2`` (top mass -> UIM).

Four identical wires give eight fixed-end modes at their clamped-clamped frequency (4 wires x 2 transverse
polarisations).  A combination of them whose end forces exert no net force or torque on either body (and no
load on the blade tips the wires hang from) leaves everything else still and stays exactly at the pole; the
others move the bodies and shift.  The number at the pole is therefore ``8 - rank`` of the map from the eight
modes to the generalised forces on the bodies and blade tips, counted here from the attachment geometry of
``aligo_quad_3d.toml`` alone: the ``w2`` wires lean in ``y`` (0.20 m apart at the top, 0.06 m at the
bottom), so the yaw torques of the x-polarised and in-plane combinations differ between the two bodies and
the rank is 6 (two modes at the pole); the vertical fibres ``w4`` (equal lever arms at both ends) give rank
3 (five at the pole), which the tables show too.

The two modes beside the ``w2`` pole are checked against the roots of ``det T`` computed in 50-digit
arithmetic from the model's own joint-form ``T`` (``benchmarks/pole_window_digits.py``: a secant on
``det T (s / p - 1)^6`` in mpmath, the pole from the wire's hyperbolic argument), independent of both paths'
searches: to 3e-11 in frequency, and their damping ``Re s`` to 3e-12 rad/s (the loops hardly reach 493 Hz
and the wires are lossless: 8e-13 and 3.2e-11 rad/s, slightly growing).  Their offsets from the pole are
2.3e-9 and 2.1e-8; over last-bit changes of the pole the unfolded pencil that places them (on either path's
numeric form) moves them by up to 1.6e-11 in frequency and 1.4e-12 rad/s in ``Re s``.

Before the fix the compiled table of the damped quad had three modes at the pole (the 2.3e-9 one merged into
it by an error estimate of the pencil) and its damped roots beside the pole were followed on a rounding
``log D`` (one of them landed 2.3e-8 above the pole); the reference placed the 2.1e-8 one 1e-10 off.
"""

import math
import pathlib
import tomllib

import numpy as np
import pytest

import e2esus
from e2esus.analysis import mode_search
from e2esus.analysis.mode_problem import Problem
from e2esus.backends.route import kernel_available

MODEL_FILE = pathlib.Path(e2esus.__file__).resolve().parent / "models" / "aligo_quad_3d.toml"

#: the w2 wires' first fixed-end frequency, Hz (Im z(i omega) = pi, 30 digits)
POLE_HZ = 493.72853814241781794
#: roots of det T beside it, Hz, of the lossless plant and of the damped quad's closed loop (50 digits)
UNDAMPED_HZ = (493.72853929828751028, 493.72854871003455739)
CLOSED_HZ = (493.72853929830282149, 493.72854871003470586)
CLOSED_RE_S = (-6.7529216e-12, 3.2223911e-11)     # rad/s
FREQ_TOL = 3e-11          # relative
RE_S_TOL = 3e-12          # rad/s
WINDOW = 1e-7             # relative: the lines within this of the pole
#: relative: a line this close to POLE_HZ is at the pole.  The pole follows the wires' tension, which the 3-D
#: statics solve in double precision: the four w2 tensions (278.5655 N) differ among themselves by up to
#: 2.4e-12 and move by as much with the rounding of the statics' functions, so the pole lies within ~1e-12
#: of POLE_HZ; the modes beside it are 2.3e-9 and more away
AT_POLE = 1e-11


def _coupling(par, stage, blades):
    """Generalised forces of the eight fixed-end modes of a stage's four wires (columns): on the upper
    body's six coordinates (force, torque about its centre of mass), the lower body's six and, with blades,
    the vertical load on the two blade tips (``+y`` and ``-y``).  A taut string's fundamental pulls both
    ends along its polarisation alike; the ends' bending moments act about ``t x e`` (added with arbitrary
    weights: they reach no new combination)."""
    xh, yu, yl, d, l = (par[k] for k in (f"x{stage}", f"y{stage}u", f"y{stage}l", "d", f"l{stage}"))
    drop = math.sqrt(l**2 - (yu - yl) ** 2)
    cols = []
    for sx in (1, -1):
        for sy in (1, -1):
            top, bottom = np.array([sx * xh, sy * yu, d]), np.array([sx * xh, sy * yl, -d])
            t = np.array([0.0, sy * (yl - yu), drop]) / l
            for e in (np.array([1.0, 0.0, 0.0]), np.cross(t, [1.0, 0.0, 0.0])):
                e = e / np.linalg.norm(e)
                col = np.concatenate([e, np.cross(top, e) + 0.3e-2 * np.cross(t, e),
                                      e, np.cross(bottom, e) - 0.2e-2 * np.cross(t, e), np.zeros(2)])
                if blades:
                    col[12 if sy > 0 else 13] = e[2]
                cols.append(col)
    return np.array(cols).T


def _modes_at_pole(stage, blades):
    par = tomllib.loads(MODEL_FILE.read_text())["parameters"]
    sv = np.linalg.svd(_coupling(par, stage, blades), compute_uv=False)
    rank = int(np.count_nonzero(sv > 1e-8 * sv[0]))
    assert rank == len(sv) or sv[rank] < 1e-12 * sv[0]         # a clear gap: the rank is structural
    return 8 - rank


def test_the_count_at_the_poles_from_the_geometry():
    assert _modes_at_pole(2, blades=True) == 2       # w2: leaning wires from the UIM's blades
    assert _modes_at_pole(4, blades=False) == 5      # w4: vertical fibres


def _window(table, pole_hz):
    return [m for m in table if abs(m.frequency / pole_hz - 1) <= WINDOW]


@pytest.mark.skipif(not kernel_available(), reason="no C compiler")
def test_damped_quad_compiled_table_at_the_w2_pole():
    table = e2esus.load_model("aligo_quad_3d_damped").modes(490.0, 500.0)
    lines = _window(table, POLE_HZ)
    at = [m for m in lines if abs(m.frequency / POLE_HZ - 1) <= AT_POLE]
    beside = sorted((m for m in lines if m not in at), key=lambda m: m.frequency)
    assert [m.multiplicity for m in at] == [_modes_at_pole(2, blades=True)]
    assert [m.multiplicity for m in beside] == [1, 1]
    for m, f, re_s in zip(beside, CLOSED_HZ, CLOSED_RE_S):
        assert abs(m.frequency / f - 1) <= FREQ_TOL, (m.frequency, f)
        assert abs(m.s.real - re_s) <= RE_S_TOL, (m.s, re_s)
    # the eight w2 modes (within 0.5 Hz below their pole: the labels of lines 1e-9 apart name the dominant
    # wires of a nearly degenerate group, which a change of the loops reorders), and the fibres' five at
    # their own pole 0.19 Hz above
    w2 = [m for m in table if POLE_HZ - 0.5 < m.frequency < POLE_HZ + 0.1]
    assert sum(m.multiplicity for m in w2) == 8
    assert all("w2_" in m.label for m in w2)
    fibres = [m for m in table if abs(m.frequency - 493.9177) < 1e-3 and m.method == "damped pole"]
    assert [m.multiplicity for m in fibres] == [_modes_at_pole(4, blades=False)]


def test_undamped_quad_reference_table_at_the_w2_pole():
    table = e2esus.load_model("aligo_quad_3d").modes(493.70, 493.76, backend="numpy", shapes=False)
    lines = _window(table, POLE_HZ)
    at = [m for m in lines if abs(m.frequency / POLE_HZ - 1) <= AT_POLE]
    beside = sorted((m for m in lines if m not in at), key=lambda m: m.frequency)
    assert [m.multiplicity for m in at] == [_modes_at_pole(2, blades=True)]
    assert [m.multiplicity for m in beside] == [1, 1]
    for m, f in zip(beside, UNDAMPED_HZ):
        assert abs(m.frequency / f - 1) <= FREQ_TOL, (m.frequency, f)


def test_closed_loop_roots_beside_the_w2_pole_on_the_reference_form():
    # (the reference path's damped roots there, without its minutes of search: the same pencil on its numpy
    # numeric form; the compiled path's are in its table above)
    model = e2esus.load_model("aligo_quad_3d_damped")
    prob = Problem(model, model.parameter_vector({}), compiled=False)
    p = 2 * math.pi * POLE_HZ
    n_at, roots = mode_search.damped_window_roots(prob, p, 1j * p, 2 * math.pi * 0.19)
    assert n_at == _modes_at_pole(2, blades=True)
    assert len(roots) == 2
    for (s, err), f, re_s in zip(sorted(roots, key=lambda t: t[0].imag), CLOSED_HZ, CLOSED_RE_S):
        assert abs(abs(s) / (2 * math.pi * f) - 1) <= FREQ_TOL, (s, f)
        assert abs(s.real - re_s) <= RE_S_TOL, (s, re_s)
        assert err >= abs(abs(s) - 2 * math.pi * f)        # the error estimate covers the error


@pytest.mark.skipif(not kernel_available(), reason="no C compiler")
def test_damped_quad_second_fibre_violin_group_is_in_the_fibres():
    """The fibres' second violin group (987.835-987.838 Hz) with the loops closed: at twice their first violin
    frequency, 1000 times the pendulum modes, the bodies hardly move, so its energy is the fibres', and every
    line of it, the pair 0.84 mHz above the pole included, is labelled as theirs (its null space once held the
    top mass's actuator force, labelled "vertical/z (top)")."""
    table = e2esus.load_model("aligo_quad_3d_damped").modes(987.83, 987.84)
    assert sum(m.multiplicity for m in table) == 8
    for m in table:
        assert "w4_" in m.label, (m.frequency, m.label)
        assert sum(v for k, v in m.energy.items() if k.startswith("w4_")) >= 0.99, (m.frequency, m.energy)
