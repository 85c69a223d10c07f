"""Blade springs: the distributed cantilever against the beam's own characteristic equations
(mpmath, 30 digits), and the massless blade as a spring in series with its wires."""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from e2esus.elements.blade import Blade
from e2esus.errors import ModelError
from e2esus.modelfile import build_from_dict


def load_model_text(text, source):
    import tomllib

    return build_from_dict(tomllib.loads(text), source=source)

S = sp.Symbol("s")
# a blade of maraging steel: 0.4 m x 0.1 m x 4.2 mm
BEAM = dict(length=0.4, width=0.1, thickness=4.2e-3, youngs_modulus=1.86e11, density=7800.0)


def _blade():
    return Blade("b", [("w", "top")], beam=BEAM)


def _EI_rhoA():
    b = BEAM
    return b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12, b["density"] * b["width"] * b["thickness"]


def _receptance(omega, dps=30):
    """The element's compliance C(i omega), evaluated with mpmath at ``dps`` digits."""
    C = _blade().compliance(S)
    fn = sp.lambdify(S, C, modules=["mpmath"])
    with mpmath.workdps(dps):
        return fn(mpmath.mpc(0, mpmath.re(omega)))


def test_static_stiffness_is_3EI_over_L3():
    EI, _ = _EI_rhoA()
    k = 3 * EI / BEAM["length"] ** 3
    assert float(_blade().static_stiffness()) == pytest.approx(k, rel=1e-14)
    # the dynamic compliance tends to it: relative correction O((lambda L)^4), 1e-15 at 1e-6 rad/s
    c = _receptance(1e-6)
    assert abs(complex(c) * k - 1) < 1e-12
    assert abs(complex(c).imag) < 1e-20


def _clamped_free_root(n, mass_ratio=0.0):
    """Root n (1-based) of 1 + cos x cosh x + r x (cos x sinh x - sin x cosh x) = 0 (tip mass ratio r)."""
    def f(x):
        return 1 + mpmath.cos(x) * mpmath.cosh(x) + mass_ratio * x * (mpmath.cos(x) * mpmath.sinh(x)
                                                                        - mpmath.sin(x) * mpmath.cosh(x))
    with mpmath.workdps(30):
        guess = (n - 0.5) * mpmath.pi if mass_ratio == 0 else mpmath.mpf(1.0 if n == 1 else (n - 0.9) * math.pi)
        return mpmath.findroot(f, guess)


def _omega(x):
    EI, rhoA = _EI_rhoA()
    return (x / BEAM["length"]) ** 2 * mpmath.sqrt(EI / rhoA)


def test_first_internal_mode_is_the_clamped_free_beams():
    # the pole of the tip receptance: zero of 1/C on the imaginary axis
    x1 = _clamped_free_root(1)
    assert float(x1) == pytest.approx(1.8751040687119611, rel=1e-15)
    w1 = _omega(x1)
    with mpmath.workdps(30):
        root = mpmath.findroot(lambda w: mpmath.re(1 / _receptance(w)), float(w1) * 1.001)
    assert abs(root / w1 - 1) < 1e-9


def _guided_root(n, mass_ratio=0.0, pinned=False):
    """Root n (1-based) of the 4x4 boundary determinant of a beam with its root guided (w' = 0, no shear
    force: floating in translation) or clamped-pinned, its tip free of moment and carrying a rigid mass."""
    def det(x):
        x = mpmath.mpf(x)

        def rows(xx):
            ch, sh, c, s = mpmath.cosh(x * xx), mpmath.sinh(x * xx), mpmath.cos(x * xx), mpmath.sin(x * xx)
            return ([ch, sh, c, s], [x * sh, x * ch, -x * s, x * c], [x**2 * ch, x**2 * sh, -x**2 * c, -x**2 * s],
                    [x**3 * sh, x**3 * ch, x**3 * s, -x**3 * c])
        w0, d0, _m0, v0 = rows(0)
        w1, _d1, m1, v1 = rows(1)
        if pinned:     # w(0) = w'(0) = 0, w''(1) = 0, w(1) = 0
            M = mpmath.matrix([w0, d0, m1, w1])
        else:          # w'(0) = 0, w'''(0) = 0, w''(1) = 0, E I w'''(1) = -M omega^2 w(1) (units E I = L = rho A = 1)
            M = mpmath.matrix([d0, v0, m1, [v1[k] + mass_ratio * x**4 * w1[k] for k in range(4)]])
        return mpmath.det(M) / mpmath.cosh(x) ** 2
    with mpmath.workdps(30):
        grid = [0.05 * k for k in range(1, 400)]
        brackets = [(a, b) for a, b in zip(grid, grid[1:]) if det(a) * det(b) < 0]
        return mpmath.findroot(det, brackets[n - 1], solver="anderson")


@pytest.mark.parametrize("tip_mass", [None, 0.6])
def test_poles_of_the_blade_with_mass(tip_mass):
    """A blade with mass: its accelerance floats with its body (guided-free modes, tip mass included) and its
    factored form has the clamped-pinned ones; the element's pole list against the boundary determinants."""
    mb = BEAM["density"] * BEAM["length"] * BEAM["width"] * BEAM["thickness"]
    blade = Blade("b", [("w", "top")], beam=BEAM, tip_mass=tip_mass)
    mu = 0.0 if tip_mass is None else tip_mass / mb
    expected = sorted([float(_omega(_guided_root(n, mu))) for n in (1, 2, 3)]
                      + [float(_omega(_guided_root(n, pinned=True))) for n in (1, 2)])
    w_hi = 0.999 * min(float(_omega(_guided_root(4, mu))), float(_omega(_guided_root(3, pinned=True))))
    poles = blade.axis_poles({}, 1.0, w_hi)
    assert len(poles) == len(expected)
    assert np.allclose(poles, expected, rtol=1e-11, atol=0)


@pytest.mark.parametrize("mass_ratio", [0.3, 2.0])
def test_first_mode_with_a_tip_load(mass_ratio):
    """A mass m_t held rigidly at the tip: zeros of 1/C(i w) - m_t w^2 against the beam-with-tip-mass equation."""
    EI, rhoA = _EI_rhoA()
    mt = mass_ratio * rhoA * BEAM["length"]
    x1 = _clamped_free_root(1, mass_ratio)
    w1 = _omega(x1)
    # sanity: the tip mass on the static stiffness alone is a little above (the beam's own mass lowers it)
    w_static = math.sqrt(3 * EI / BEAM["length"] ** 3 / mt)
    assert float(w1) < w_static
    with mpmath.workdps(30):
        root = mpmath.findroot(lambda w: mpmath.re(1 / _receptance(w)) - mt * w**2, float(w1) * 1.001)
    assert abs(root / w1 - 1) < 1e-9


def test_massless_blade_compliance_and_loss():
    b = Blade("b", [("w", "top")], stiffness=sp.Integer(2000), loss_angle=sp.Rational(1, 100))
    assert complex(b.compliance(S)) == pytest.approx(1 / (2000 * (1 + 0.01j)), rel=1e-15)
    st = b.stamp(S)
    assert st.Y.shape == (0, 0) and st.joint_compliance.C.shape == (3, 3)
    # only the vertical component is compliant
    C = np.array(st.joint_compliance.C.evalf(), dtype=complex)
    assert np.count_nonzero(C) == 1 and C[2, 2] != 0


_SERIES_MODEL = """
[model]
name = "bounce"
connect = [["w1.top", "s1"], ["w1.bottom", "body.p1"], ["w2.top", "s2"], ["w2.bottom", "body.p2"]]
outputs = ["body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw"]
[parameters]
m = 20.0
k_blade = 2000.0
E_wire = 2.0e11
r = 4.0e-4
rho = 7.8e-3        # kg/m^3: practically massless wires
g = 9.81
[[elements]]
name = "s1"
type = "displacement"
position = [0, -0.1, 0]
[[elements]]
name = "s2"
type = "displacement"
position = [0, 0.1, 0]
[[elements]]
name = "w1"
type = "wire3d"
radius = "r"
density = "rho"
youngs_modulus = "E_wire"
[[elements]]
name = "w2"
type = "wire3d"
radius = "r"
density = "rho"
youngs_modulus = "E_wire"
[[elements]]
name = "blade1"
type = "blade"
carries = ["w1.top"]
stiffness = "k_blade"
[[elements]]
name = "blade2"
type = "blade"
carries = ["w2.top"]
stiffness = "k_blade"
[[elements]]
name = "body"
type = "rigid_body"
mass = "m"
inertia = [0.2, 0.2, 0.2]
position = [0, 0, 0.5]
points = { p1 = [0, -0.1, -0.01], p2 = [0, 0.1, -0.01] }
"""


def test_massless_blade_is_a_spring_in_series_with_the_wire():
    from e2esus.analysis.modes import find_modes

    m = load_model_text(_SERIES_MODEL, "bounce.toml")
    k, E, r, l, mass = 2000.0, 2e11, 4e-4, 0.49, 20.0
    k_series = 1 / (1 / k + l / (E * math.pi * r**2))
    f_bounce = math.sqrt(2 * k_series / mass) / (2 * math.pi)
    modes = find_modes(m, 0.5, 5.0)
    vertical = [md for md in modes if md.dof == "z"]
    assert len(vertical) == 1
    assert vertical[0].frequency == pytest.approx(f_bounce, rel=1e-6)
    # statics: each blade carries half the weight and deflects by it over k
    info = m.element_data()
    wire_weight = 7.8e-3 * math.pi * r**2 * l * 9.81          # the wire's own weight hangs on the blade too
    for name in ("blade1", "blade2"):
        assert info[name]["load"] == pytest.approx(mass * 9.81 / 2 + wire_weight, rel=1e-12)
        assert info[name]["deflection"] == pytest.approx((mass * 9.81 / 2 + wire_weight) / k, rel=1e-12)
    # low-frequency vertical response to the ground: 1; above the bounce it falls as (f_bounce/f)^2
    H = m.frequency_response([1e-3, 50.0], ["body.z"], ["s1.z"], backend="numpy")[:, 0, 0] * 2
    assert H[0].real == pytest.approx(1.0, rel=1e-6)
    assert H[1].real == pytest.approx(-(f_bounce / 50.0) ** 2 / (1 - (f_bounce / 50.0) ** 2), rel=1e-6)


@pytest.mark.parametrize("change, key", [
    ('carries = ["w1.top"]\nstiffness = "k_blade"', None),
    ('carries = ["w1.nowhere"]\nstiffness = "k_blade"', "elements.blade1"),
    ('carries = "w1.top"\nstiffness = "k_blade"', "elements.blade1.carries"),
    ('carries = ["w1.top"]', "elements.blade1.stiffness"),
    ('carries = ["w1.top"]\nstiffness = "k_blade"\nlength = 0.3', "elements.blade1.stiffness"),
    ('carries = ["w1.top"]\nstiffness = "-k_blade"', "elements.blade1.stiffness"),
])
def test_bad_blade_tables_name_the_key(change, key):
    text = _SERIES_MODEL.replace('carries = ["w1.top"]\nstiffness = "k_blade"', change, 1)
    if key is None:
        load_model_text(text, "bounce.toml")
        return
    with pytest.raises(ModelError) as err:
        load_model_text(text, "bounce.toml").assembly
    msg = str(err.value)
    assert "\n" not in msg and key in msg and "bounce.toml" in msg
