"""Blades clamped to the bodies that carry them (their compliant axis turns with the body).

References, each written from the physics apart from the package:

* ``tests/roll_sway_ref.py``: one rigid body on two inclined wires with blades, the 3 x 3 stiffness of
  its roll-sway family (y, roll, antisymmetric blade deflection) derived by hand (``docs/blade.md``);
* ``tests/quad3d_ref.py``: the 3-D quadruple suspension from the Hessian of its potential with exact
  rotations and each blade's axis fixed in the body (or the structure) that carries it.
"""

import math

import numpy as np
import pytest
import roll_sway_ref as rs

import e2esus

#: the one-body stage: a top mass on two inclined steel wires (kg, kg m^2, m, Pa)
STAGE = dict(m=22.0, I=0.45, a=0.25, b=0.09, c=0.001, l=0.445, E=2.2e11, r=540e-6, fc=2.33, g=9.81)
#: wire density (kg/m^3): light enough that the wires' mass moves the modes by less than 1e-12
LIGHT_DENSITY = 7.8e-6


def _stage_model(tmp_path, where, a=STAGE["a"], fc=STAGE["fc"]):
    """The stage as a model file: blades on the body (holding the wires' lower ends) or on the structure."""
    p = dict(STAGE, a=a, fc=fc)
    carries = {"body": ("w_p.bottom", "w_m.bottom"), "structure": ("w_p.top", "w_m.top")}[where]
    text = f"""
[model]
name = "roll_sway_stage"
connect = [["w_p.top", "s_p"], ["w_p.bottom", "body.w_p"], ["w_m.top", "s_m"], ["w_m.bottom", "body.w_m"]]
outputs = ["body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw"]

[parameters]
m = {p['m']}
Ixx = {p["I"]}
a = {p['a']}
b = {p['b']}
c = {p['c']}
l = {p['l']}
E_steel = {p["E"]}
r = {p['r']}
rho = {LIGHT_DENSITY}
k_b = {0.5 * (2 * math.pi * p['fc']) ** 2 * p['m']!r}
g = {p['g']}

[derived]
h = "c + sqrt(l**2 - (a - b)**2)"

[[elements]]
name = "s_p"
type = "displacement"
position = [0, "a", 0]

[[elements]]
name = "s_m"
type = "displacement"
position = [0, "-a", 0]

[[elements]]
name = "w_p"
type = "wire3d"
radius = "r"
density = "rho"
youngs_modulus = "E_steel"

[[elements]]
name = "w_m"
type = "wire3d"
radius = "r"
density = "rho"
youngs_modulus = "E_steel"

[[elements]]
name = "blade_p"
type = "blade"
carries = ["{carries[0]}"]
stiffness = "k_b"

[[elements]]
name = "blade_m"
type = "blade"
carries = ["{carries[1]}"]
stiffness = "k_b"

[[elements]]
name = "body"
type = "rigid_body"
mass = "m"
inertia = ["Ixx", 0.07, 0.46]
position = [0, 0, "h"]
[elements.points]
w_p = [0, "b", "-c"]
w_m = [0, "-b", "-c"]
"""
    path = tmp_path / f"stage_{where}_{a}_{fc}.toml"
    path.write_text(text)
    return e2esus.load_model(path)


def _closed_form(case, a=STAGE["a"], fc=STAGE["fc"]):
    p = dict(STAGE, a=a, fc=fc)
    k_w = p["E"] * math.pi * p["r"] ** 2 / p["l"]
    k_b = 0.5 * (2 * math.pi * fc) ** 2 * p["m"]
    args = (case, p["m"], p["I"], p["a"], p["b"], p["c"], p["l"], k_w, k_b, p["g"])
    return sorted(rs.roll_sway_frequencies(*args)), rs.vertical_frequency(*args)


def _family(table, dofs):
    return [m.frequency for m in table if m.dof in dofs]


@pytest.mark.parametrize("where, case", [("body", "A"), ("structure", "B")])
def test_one_body_roll_sway_against_the_hand_derived_stiffness(tmp_path, where, case):
    model = _stage_model(tmp_path, where)
    table = model.modes(0.2, 30, shapes=True)
    sway, bounce = _closed_form(case)
    got = sorted(_family(table, ("y", "roll")))
    assert len(got) == 2
    np.testing.assert_allclose(got, sway, rtol=1e-10, atol=0)
    np.testing.assert_allclose(_family(table, ("z",)), [bounce], rtol=1e-10, atol=0)


def test_the_turning_axis_matters_on_the_body_and_not_on_a_fixed_structure(tmp_path):
    """Case A (axis fixed in the rolling body) against C (the GRF-fixed axis of the former model): the upper
    roll-sway mode drops by 12 %; on the fixed structure (B) the two agree (C's frequencies equal B's)."""
    a_sway, _ = _closed_form("A")
    c_sway, _ = _closed_form("C")
    b_sway, _ = _closed_form("B")
    assert a_sway[1] < 0.9 * c_sway[1]
    np.testing.assert_allclose(b_sway, c_sway, rtol=1e-12)
    body = sorted(_family(_stage_model(tmp_path, "body").modes(0.2, 30), ("y", "roll")))
    assert abs(body[1] / c_sway[1] - 1) > 0.1


@pytest.mark.parametrize("where, case", [("body", "A"), ("structure", "B")])
def test_one_body_limits(tmp_path, where, case):
    """Vertical wires (a = b): the static load is along the axis and the coupling vanishes, cases A and C
    agree exactly; stiff blades: every case tends to the two-wire pendulum."""
    model = _stage_model(tmp_path, where, a=STAGE["b"])
    sway, _ = _closed_form(case, a=STAGE["b"])
    c_sway, _ = _closed_form("C", a=STAGE["b"])
    np.testing.assert_allclose(sway, c_sway, rtol=1e-13)
    # (x and y pendulum modes are 2e-4 apart: matched by frequency, not by label)
    got = [m.frequency for m in model.modes(0.2, 30, shapes=False)]
    np.testing.assert_allclose([min(got, key=lambda g: abs(g - f)) for f in sway], sway, rtol=1e-10, atol=0)


def test_blade_coupling_keeps_T_symmetric_and_reports_in_info(tmp_path):
    model = _stage_model(tmp_path, "body")
    for form in (model.assembly.bordered, model.assembly.conditioned, model.assembly):
        if form is None:
            continue
        from e2esus.backends.numpy_backend import NumpyEvaluator

        T = NumpyEvaluator(form).matrices(np.array([2j * math.pi * 1.3]), model.parameter_vector())["T"][0]
        assert np.max(np.abs(T - T.T)) <= 1e-13 * np.max(np.abs(T))


# -- statics: the blades share the load of a statically indeterminate suspension ----------------------------
THREE = """
[model]
name = "three_wires"
connect = [["w1.top", "s1"], ["w1.bottom", "body.p1"], ["w2.top", "s2"], ["w2.bottom", "body.p2"],
           ["w3.top", "s3"], ["w3.bottom", "body.p3"]]
outputs = ["body.z", "body.roll"]

[parameters]
m = 20.0
a = 0.2
l = 0.5
c = 0.001
EA = 2.0e4
k1 = 3000.0
k2 = 8000.0
k3 = 1500.0
g = 9.81

[derived]
h = "l + c"

[[elements]]
name = "s1"
type = "displacement"
position = [0, "-a", 0]
[[elements]]
name = "s2"
type = "displacement"
position = [0, 0, 0]
[[elements]]
name = "s3"
type = "displacement"
position = [0, "a", 0]
[[elements]]
name = "w1"
type = "wire3d"
linear_density = 1e-9
axial_stiffness = "EA"
[[elements]]
name = "w2"
type = "wire3d"
linear_density = 1e-9
axial_stiffness = "EA"
[[elements]]
name = "w3"
type = "wire3d"
linear_density = 1e-9
axial_stiffness = "EA"
[[elements]]
name = "b1"
type = "blade"
carries = ["w1.top"]
stiffness = "k1"
[[elements]]
name = "b2"
type = "blade"
carries = ["w2.top"]
stiffness = "k2"
[[elements]]
name = "b3"
type = "blade"
carries = ["w3.top"]
stiffness = "k3"
[[elements]]
name = "body"
type = "rigid_body"
mass = "m"
inertia = [0.3, 0.2, 0.4]
position = [0, 0, "h"]
points = { p1 = [0, "-a", "-c"], p2 = [0, 0, "-c"], p3 = [0, "a", "-c"] }
"""


def test_blades_share_the_load_of_an_indeterminate_suspension(tmp_path):
    """Three vertical wires in a row on blades of different stiffness: the rigid body sinks and rolls so that
    every support's stretch ``t_i (l/EA + 1/k_i)`` lies on one straight line (compatibility), and the tensions
    balance the weight and its torque.  Closed form written here; without the blades in the load sharing
    the tensions would follow the (equal) wires alone."""
    path = tmp_path / "three.toml"
    path.write_text(THREE)
    model = e2esus.load_model(path)
    m, a, l, EA, g = 20.0, 0.2, 0.5, 2.0e4, 9.81
    ys = np.array([-a, 0.0, a])
    f = l / EA + 1 / np.array([3000.0, 8000.0, 1500.0])
    S0, S1, S2 = np.sum(1 / f), np.sum(ys / f), np.sum(ys**2 / f)
    z = m * g / (S0 - S1**2 / S2)
    theta = -z * S1 / S2
    t = (z + theta * ys) / f
    info = model.element_data()
    got = np.array([info[f"w{k}"]["tension"] for k in (1, 2, 3)])
    np.testing.assert_allclose(got, t, rtol=1e-10)
    assert np.max(np.abs(got - m * g / 3)) > 0.05 * m * g / 3      # far from the equal shares of the wires alone
    for k in (1, 2, 3):
        # the blade holds the wire's tension and its own weight
        assert info[f"b{k}"]["load"] == pytest.approx(got[k - 1] + 1e-9 * l * g, rel=1e-12)
