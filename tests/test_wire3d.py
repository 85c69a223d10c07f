"""Three-component wires, frames and the 3-D statics."""

import numpy as np
import pytest
import sympy as sp

from e2esus import Model, ParameterError, load_model
from e2esus.assembly import S
from e2esus.elements import DisplacementSource, PointMass
from e2esus.elements.wire3d import Wire3D
from e2esus.frames import kardan, wire_frame

from conftest import MODELS


def _num(M):
    return np.array(M.evalf(), dtype=complex)


def test_wire_frame_is_a_rotation_with_z_along_the_wire():
    top = sp.Matrix([0.1, -0.2, 0.0])
    bottom = sp.Matrix([0.3, 0.1, 0.9])
    R, length, u = wire_frame(top, bottom, numeric_direction=[0.2, 0.3, 0.9])
    R = np.array(R.evalf(), dtype=float)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-14) and np.linalg.det(R) == pytest.approx(1.0)
    d = np.array([0.2, 0.3, 0.9])
    assert np.allclose(R[2], d / np.linalg.norm(d)) and float(length) == pytest.approx(np.linalg.norm(d))
    K = np.array(kardan(0.1, -0.2, 0.3).evalf(), dtype=float)
    assert np.allclose(K @ K.T, np.eye(3), atol=1e-14)
    # first order: 1 - epsilon (note eq. 56)
    e = 1e-7
    K1 = np.array(kardan(e, 2 * e, 3 * e).evalf(), dtype=float)
    eps = np.array([[0, -3 * e, 2 * e], [3 * e, 0, -e], [-2 * e, e, 0]])
    assert np.allclose(K1, np.eye(3) - eps, atol=1e-13)


def _tilted_wire(gammas=(0.0, 0.0, 0.0)):
    w = Wire3D("w", 6e-4, 1.6e4, list(gammas), tension=54.0)
    w.set_geometry(sp.Matrix([0, 0, 0]), sp.Matrix([0.1, -0.1, 0.4]), numeric_direction=[0.2, -0.2, 0.9])
    return w


def test_static_limit_transverse_and_axial_stiffness():
    w = _tilted_wire()
    s = sp.I * 2 * sp.pi / 100                       # 0.01 Hz, evaluated with 40 digits
    Y = np.array((w.stamp(S).Y / S**2).subs(S, s).evalf(40), dtype=complex)   # compliances, m/N
    same, cross = Y[:3, :3], Y[:3, 3:]
    u = np.array([0.1, -0.1, 0.4]) / np.sqrt(0.18)
    length = np.sqrt(0.18)
    # equal and opposite end forces: stretch compliance 2 (C_same - C_cross)
    flex = 2 * (same - cross)
    ref = length / 54.0 * (np.eye(3) - np.outer(u, u)) + length / 1.6e4 * np.outer(u, u)
    assert np.allclose(flex.real, ref, rtol=1e-6, atol=1e-14)   # dynamic terms ~ (omega l/a)^2
    assert np.allclose(Y, Y.T)          # reciprocity


def test_unequal_damping_uses_the_full_frame():
    w = _tilted_wire((0.5, 0.1, 0.2))
    s = 2j * np.pi * 3.0
    Y = _num(w.stamp(S).Y.subs(S, s))
    R = np.array(w.rotation.evalf(), dtype=float)
    loc = R @ Y[:3, :3] @ R.T                     # back in the preferred frame: diagonal
    assert np.max(np.abs(loc - np.diag(np.diag(loc)))) < 1e-12 * np.max(np.abs(loc))
    assert abs(loc[0, 0] - loc[1, 1]) > 1e-6 * abs(loc[0, 0])


def test_3d_double_pendulum_equals_the_1d_model():
    m3 = load_model(MODELS / "double_pendulum_3d.toml")
    m1 = load_model(MODELS / "double_pendulum.toml")
    f = np.logspace(-1, 3, 300)
    ins = ["top.x", "force1.x", "force2.x"]
    ref = m1.frequency_response(f, ["mass1.x", "mass2.x"], ins, backend="numpy")
    hx = m3.frequency_response(f, ["mass1.x", "mass2.x"], ins, backend="numpy")
    hy = m3.frequency_response(f, ["mass1.y", "mass2.y"], [i.replace(".x", ".y") for i in ins], backend="numpy")
    assert np.allclose(hx, ref, rtol=1e-8, atol=0)
    assert np.allclose(hy, ref, rtol=1e-8, atol=0)
    # x drive: no y or z motion of vertical wires
    hz = m3.frequency_response(f, ["mass1.y", "mass1.z", "mass2.z"], ["top.x"], backend="numpy")
    assert np.max(np.abs(hz)) == 0
    assert m3.element_data()["wire1"]["tension"] == pytest.approx(m1.element_data()["wire1"]["tension"], rel=1e-14)


def _hang(mass_pos, tops, axial=1.0e5, tension=None):
    els = [PointMass("bob", sp.Symbol("m", real=True), dofs=("x", "y", "z"), position=mass_pos)]
    joints = []
    for k, top in enumerate(tops):
        els.append(DisplacementSource(f"top{k}", dofs=("x", "y", "z"), position=top))
        els.append(Wire3D(f"w{k}", 1e-3, axial, 0, tension=tension))
        joints += [(f"w{k}.top", f"top{k}"), (f"w{k}.bottom", "bob")]
    return Model(els, joints, {"m": 2.0, "g": 9.8})


def test_vertical_mode_of_a_single_3d_pendulum():
    model = _hang([0, 0, 1.0], [[0, 0, 0]], axial=1.0e5)
    ev = model._evaluator("numpy")
    f = np.linspace(30, 40, 4001)
    T = ev.matrices(2j * np.pi * f, model.parameter_vector())["T"]
    d = np.linalg.det(T).real
    k = np.where(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    f_z = f[k[np.argmin(np.abs(f[k] - 35.6))]]
    ref = np.sqrt(1.0e5 / (2.0 + 1e-3 / 3)) / (2 * np.pi)    # spring with a third of its mass
    assert f_z == pytest.approx(ref, rel=1e-4)


def test_statically_indeterminate_fan_uses_axial_elasticity():
    L, a = 1.0, 0.5
    model = _hang([0, 0, L], [[-a, 0, 0], [0, 0, 0], [a, 0, 0]], axial=2.0e4)
    t = {k: model.element_data()[f"w{k}"]["tension"] for k in range(3)}
    ls = np.hypot(a, L)
    cos = L / ls
    k_c, k_s = 2.0e4 / L, 2.0e4 / ls
    dz = 2.0 * 9.8 / (k_c + 2 * k_s * cos**2)
    assert t[1] == pytest.approx(k_c * dz, rel=1e-10)
    assert t[0] == pytest.approx(k_s * cos * dz, rel=1e-10) and t[2] == pytest.approx(t[0], rel=1e-10)


def test_non_equilibrium_geometry_is_reported():
    with pytest.raises(ParameterError, match="not an equilibrium"):
        _hang([0.2, 0, 1.0], [[0, 0, 0]])
    with pytest.raises(ParameterError, match="push"):
        _hang([0, 0, -1.0], [[0, 0, 0]])


def test_slack_wire_and_unbalanced_body_are_named():
    # the mass hangs right under the second top: the first wire would carry nothing (tension ~1e-13)
    with pytest.raises(ParameterError, match=r"elements\.w0: carries no load.*'bob' is balanced without it"):
        _hang([0.3, 0, 1.0], [[0, 0, 0], [0.3, 0, 0]])
    # above its support: not in equilibrium, with the net force on it (its weight, 2 kg x 9.8 m/s^2 along +z)
    with pytest.raises(ParameterError, match=r"'bob' is not in equilibrium: .*net static force on it is "
                                             r"\[0, 0, 19.6\] N.*pushing \(tension -19.6 N\)"):
        _hang([0, 0, -1.0], [[0, 0, 0]])


def test_wire3d_count_is_a_bundle_of_identical_wires(models_dir, tmp_path):
    """count = 2 wires of half the cross-section (radius / sqrt 2) are the same member as one wire."""
    text = (models_dir / "double_pendulum_3d.toml").read_text()
    one = load_model(models_dir / "double_pendulum_3d.toml")
    bundle_text = text.replace('name = "wire1"\ntype = "wire3d"\nradius = "wire_radius"',
                               'name = "wire1"\ntype = "wire3d"\ncount = 2\nradius = "wire_radius/sqrt(2)"')
    assert bundle_text != text
    (tmp_path / "bundle.toml").write_text(bundle_text)
    two = load_model(tmp_path / "bundle.toml")
    f = np.geomspace(0.1, 300.0, 400)
    H1, H2 = (m.frequency_response(f, backend="numpy") for m in (one, two))
    assert np.max(np.abs(H1 - H2)) <= 1e-12 * np.max(np.abs(H1))
    d1, d2 = one.element_data()["wire1"], two.element_data()["wire1"]
    assert d2["count"] == 2 and d2["tension"] == pytest.approx(d1["tension"] / 2, rel=1e-13)
    assert d2["wave_speed_transverse"] == pytest.approx(d1["wave_speed_transverse"], rel=1e-13)
