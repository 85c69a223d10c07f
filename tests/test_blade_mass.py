"""Blades with mass: a distributed blade passes its inertia to the body it is clamped to, a tip mass rides on it.

References written from the physics, not from the element:
- a finite-element model of the same suspension along the vertical, the beam in cubic Hermite elements (its
  degrees of freedom relative to the body, consistent mass), extrapolated in the element size (h^4);
- the 4-degree-of-freedom chain ground - wires - body - blade spring - tip mass - wire - mass;
- the boundary-value determinants of the beam (``tests/test_blade.py``) for the poles.
"""

import math
import tomllib

import numpy as np
import pytest

from e2esus.errors import ModelError
from e2esus.modelfile import build_from_dict

M_BODY, M_LOW, M_TIP = 20.0, 5.0, 0.2
E_WIRE, R_WIRE = 2.0e11, 4.0e-4
EA = E_WIRE * math.pi * R_WIRE**2
L1, L3 = 0.49, 0.45                      # the two upper wires and the lower one, m
BEAM = dict(length=0.4, width=0.1, thickness=4.2e-3, youngs_modulus=1.86e11, density=7800.0)
G = 9.81

_MODEL = """
[model]
name = "blade_bounce"
ground_reference = [0, 0, 0]
connect = [["w1.top", "s1"], ["w1.bottom", "body.p1"], ["w2.top", "s2"], ["w2.bottom", "body.p2"],
           ["w3.top", "body.tip"], ["w3.bottom", "lower"]]
outputs = ["body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw", "lower.x", "lower.y", "lower.z",
           "blade.deflection"]
[parameters]
m = 20.0
m2 = 5.0
E_wire = 2.0e11
r = 4.0e-4
rho = 7.8e-6         # kg/m^3: practically massless wires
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
name = "w3"
type = "wire3d"
radius = "r"
density = "rho"
youngs_modulus = "E_wire"
[[elements]]
name = "blade"
type = "blade"
carries = ["w3.top"]
BLADE
[[elements]]
name = "body"
type = "rigid_body"
mass = "m"
inertia = [0.2, 0.2, 0.2]
position = [0, 0, 0.5]
points = { p1 = [0, -0.1, -0.01], p2 = [0, 0.1, -0.01], tip = [0, 0, 0.05] }
[[elements]]
name = "lower"
type = "mass"
mass = "m2"
position = [0, 0, 1.0]
"""

_DISTRIBUTED = """length = 0.4
width = 0.1
thickness = 4.2e-3
youngs_modulus = 1.86e11
density = DENSITY
tip_mass = 0.2
mass_at = "body.tip"
"""


def _model(blade=None, density=7800.0):
    blade = blade if blade is not None else _DISTRIBUTED.replace("DENSITY", repr(density))
    text = _MODEL.replace("BLADE", blade)
    if "mass_at" not in blade:       # a massless blade has no port and no deflection channel of its own
        text = text.replace(',\n           "blade.deflection"', "")
    return build_from_dict(tomllib.loads(text), source="bounce.toml")


def _fe_matrices(ne, density=7800.0, tip_mass=M_TIP):
    """K, M of the vertical motion: body u_b, beam nodes (v, theta) relative to the body (root clamped to it),
    the lower mass; the wires are axial springs EA/l."""
    b = BEAM
    EI = b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12
    rhoA = density * b["width"] * b["thickness"]
    L, h = b["length"], b["length"] / ne
    n = 2 + 2 * ne
    K, M = np.zeros((n, n)), np.zeros((n, n))
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = rhoA * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                    [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    shape_integral = rhoA * h * np.array([0.5, h / 12, 0.5, -h / 12])   # couples the body's motion to the beam's

    def dofs(node):
        return [None, None] if node == 0 else [2 * node - 1, 2 * node]
    for e in range(ne):
        d = dofs(e) + dofs(e + 1)
        for i, di in enumerate(d):
            if di is None:
                continue
            M[0, di] += shape_integral[i]
            M[di, 0] += shape_integral[i]
            for j, dj in enumerate(d):
                if dj is not None:
                    K[di, dj] += ke[i, j]
                    M[di, dj] += me[i, j]
    tip, low = dofs(ne)[0], n - 1
    M[0, 0] += M_BODY + rhoA * L + tip_mass
    M[tip, tip] += tip_mass
    M[0, tip] += tip_mass
    M[tip, 0] += tip_mass
    M[low, low] += M_LOW
    K[0, 0] += 2 * EA / L1
    c = np.zeros(n)
    c[[low, 0, tip]] = [1.0, -1.0, -1.0]
    K += EA / L3 * np.outer(c, c)
    return K, M, tip, low


def _fe_response(f, ne):
    K, M, tip, low = _fe_matrices(ne)
    out = []
    for x in f:
        F = np.zeros(K.shape[0])
        F[0] = 2 * EA / L1           # a unit ground displacement through the upper wires
        u = np.linalg.solve(K - (2 * math.pi * x) ** 2 * M, F)
        out.append((u[low], u[0], u[tip]))
    return np.array(out)


def _extrapolated(fn, ne=40):
    """Richardson in the element size: the Hermite beam's error falls as h^4."""
    a, b = fn(ne), fn(2 * ne)
    return b + (b - a) / 15


@pytest.fixture(scope="module")
def model():
    return _model()


F = np.array([0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0])


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_distributed_blade_matches_a_finite_element_beam(model, backend):
    """Ground z to the lower mass, the body and the blade's deflection, 0.3 Hz - 1 kHz (internal modes at
    81, 150, 326, 645 Hz): the beam's inertia reaches the body."""
    h = model.drive_response(F, "ground_z", ["lower.z", "body.z", "blade.deflection"], backend=backend)
    ref = _extrapolated(lambda ne: _fe_response(F, ne))
    # measured: 4e-8 (the extrapolated FE's own rounding); 8e-7 against 200 elements without it
    assert np.all(np.abs(h / ref - 1) < 4e-7)


def test_the_body_feels_the_blade_inertia(model):
    """The comparison can see the beam's inertial reaction: the same FE with the beam's momentum kept out
    of the body's equation (only its elastic force passed) differs by 2.1 % and 1.1 % at 200 and 500 Hz."""
    f = np.array([200.0, 500.0])
    h = model.drive_response(f, "ground_z", ["body.z"], backend="numpy")[:, 0]
    ref = _extrapolated(lambda ne: _fe_response(f, ne))[:, 1]
    assert np.all(np.abs(h / ref - 1) < 1e-6)
    # the same FE with the beam's mass taken out of the body's equations (only the tip load passed)
    K, M, tip, low = _fe_matrices(80)
    M0 = M.copy()
    M0[0, 1:low] = 0.0
    M0[1:low, 0] = 0.0
    M0[0, 0] = M_BODY
    lumped = []
    for x in f:
        rhs = np.zeros(K.shape[0])
        rhs[0] = 2 * EA / L1
        lumped.append(np.linalg.solve(K - (2 * math.pi * x) ** 2 * M0, rhs)[0])
    assert np.all(np.abs(np.array(lumped) / ref - 1) > 5e-3)


def test_every_numeric_form_agrees_and_T_is_symmetric(model):
    from e2esus.backends.numpy_backend import NumpyEvaluator

    asm = model.assembly
    ins = [asm.inputs.index("s1.z"), asm.inputs.index("s2.z")]
    outs = [asm.outputs.index(o) for o in ("lower.z", "body.z", "blade.deflection")]
    s = 2j * math.pi * np.array([0.7, 45.0, 400.0])
    results = []
    # the numeric forms (the plain joint form keeps only a few digits with wires this light: the reason the
    # conditioned one exists)
    forms = [asm.bordered, asm.conditioned]
    assert all(form is not None for form in forms)
    for form in forms:
        mats = NumpyEvaluator(form).matrices(s, model.parameter_vector())
        T, A, CR, CX = (mats[k] for k in ("T", "A", "C_R", "C_X"))
        for k in range(len(s)):
            assert np.max(np.abs(T[k] - T[k].T)) <= 1e-12 * np.max(np.abs(T[k]))
        H = np.einsum("kij,kjl->kil", CR, np.linalg.solve(T, A)) + CX
        results.append(H[:, outs][:, :, ins].sum(axis=2))
    for other in results[1:]:
        assert np.all(np.abs(other / results[0] - 1) < 1e-9)


def test_vertical_modes_and_the_blade_internal_labels(model):
    modes = model.modes(1.0, 1200.0)
    vertical = [m for m in modes if max(abs(m.shape.get(c, 0)) for c in ("lower.z", "body.z", "blade.deflection"))
                > 0.5 and max(abs(v) for k, v in m.shape.items() if k.endswith((".x", ".y", "roll", "pitch", "yaw")))
                < 1e-6]
    import scipy.linalg as sl

    def eig(ne):
        K, M, _, _ = _fe_matrices(ne)
        w = np.sqrt(sl.eigh(K, M, eigvals_only=True)) / (2 * math.pi)
        return w[(w > 1.0) & (w < 1200.0)]
    # the two lowest converge by 20 elements (and finer meshes lose them to rounding: the mesh's highest
    # eigenvalue grows as h^-4); the beam's own by extrapolating 40 and 80
    ref = np.concatenate([eig(20)[:2], _extrapolated(eig, 40)[2:]])
    assert len(vertical) == len(ref) == 7
    assert np.allclose([m.frequency for m in vertical], ref, rtol=1e-8, atol=0)
    # the five above 50 Hz are the beam's own: labelled with their order
    internal = [m for m in vertical if m.frequency > 50]
    assert [m.label for m in internal] == [f"blade internal {n} (blade)" for n in (1, 2, 3, 4, 5)]
    assert all(m.energy["blade"] > 0.6 for m in internal)


def _chain_response(f, k_blade):
    """ground -(2 EA/l1)- body -(blade k; tip mass rides on its tip)- tip -(EA/l3)- lower: 3 dof."""
    k1, k3 = 2 * EA / L1, EA / L3
    K = np.array([[k1 + k_blade, -k_blade, 0], [-k_blade, k_blade + k3, -k3], [0, -k3, k3]])
    M = np.diag([M_BODY, M_TIP, M_LOW])
    out = []
    for x in f:
        u = np.linalg.solve(K - (2 * math.pi * x) ** 2 * M, np.array([k1, 0, 0]))
        out.append((u[2], u[0], u[1] - u[0]))
    return np.array(out)


def test_a_tip_mass_on_a_massless_blade_is_a_three_mass_chain():
    k = 3000.0
    model = _model(f'stiffness = {k}\ntip_mass = {M_TIP}\nmass_at = "body.tip"\n')
    h = model.drive_response(F, "ground_z", ["lower.z", "body.z", "blade.deflection"], backend="numpy")
    ref = _chain_response(F, k)
    # measured 6e-11 (the chain has no wire mass at all)
    assert np.all(np.abs(h / ref - 1) < 1e-9)


def test_a_light_beam_is_the_massless_blade_of_stiffness_3EI_over_L3():
    b = BEAM
    k = 3 * b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12 / b["length"] ** 3
    f = np.array([0.3, 3.0, 30.0, 100.0])
    light = _model(_DISTRIBUTED.replace("DENSITY", "7.8e-9").replace("tip_mass = 0.2", "tip_mass = 1e-9"))
    massless = _model(f"stiffness = {k!r}\n")
    outs = ["lower.z", "body.z"]
    h1 = light.drive_response(f, "ground_z", outs, backend="numpy")
    h0 = massless.drive_response(f, "ground_z", outs, backend="numpy")
    # the beam weighs 1.3e-12 kg (and the tip 1e-9 kg) against 25 kg; its first internal mode moves to 21 MHz.
    # measured 1.6e-9
    assert np.all(np.abs(h1 / h0 - 1) < 1e-8)


def test_statics_hang_the_blade_on_its_body_and_load_its_tip(model):
    vals = dict(zip(model.assembly.parameters and [str(p) for p in model.assembly.parameters],
                    model.parameter_vector()))
    mb = BEAM["density"] * BEAM["length"] * BEAM["width"] * BEAM["thickness"]
    # every weight hangs from the two upper wires; the blade's tip holds the lower mass, the tip mass and
    # 3/8 of the beam (its self-weight deflects the tip like that: q L^4 / 8 E I against F L^3 / 3 E I)
    assert vals["w1_tension"] == pytest.approx((M_BODY + mb + M_TIP + M_LOW) * G / 2, rel=1e-12)
    assert vals["w3_tension"] == pytest.approx(M_LOW * G, rel=1e-12)
    assert vals["blade_load"] == pytest.approx((M_LOW + M_TIP + 3 * mb / 8) * G, rel=1e-12)
    info = next(el for el in model.elements if el.name == "blade").info(lambda v: float(v.xreplace(
        {sym: vals[str(sym)] for sym in getattr(v, "free_symbols", ())})) if hasattr(v, "xreplace") else float(v))
    EI = BEAM["youngs_modulus"] * BEAM["width"] * BEAM["thickness"] ** 3 / 12
    delta = (M_LOW + M_TIP) * G * BEAM["length"] ** 3 / (3 * EI) + mb * G * BEAM["length"] ** 3 / (8 * EI)
    assert info["clamped_to"] == "body"
    assert info["deflection_body_frame"] == pytest.approx([0, 0, delta], rel=1e-12, abs=1e-15)
    assert info["mass"] == pytest.approx(mb + M_TIP, rel=1e-14)


@pytest.mark.parametrize("blade, key", [
    (_DISTRIBUTED.replace("DENSITY", "7800.0").replace('mass_at = "body.tip"\n', ""), "mass_at"),
    ('stiffness = 3000.0\ntip_mass = 0.1\n', "mass_at"),
    ('stiffness = 3000.0\nmass_at = "body.tip"\n', "mass_at"),
    ('stiffness = 3000.0\ntip_mass = 0.1\nmass_at = "body.nowhere"\n', "mass_at"),
    ('stiffness = 3000.0\ntip_mass = -0.1\nmass_at = "body.tip"\n', "tip_mass"),
])
def test_bad_blade_mass_tables_name_the_key(blade, key):
    with pytest.raises(ModelError) as err:
        _model(blade).assembly
    msg = str(err.value)
    assert "\n" not in msg and key in msg and "bounce.toml" in msg
