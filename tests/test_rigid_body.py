"""The rigid body: the restoring matrix D against a numerical derivative of
the dead-load torque, the stamp against elementary rigid-body mechanics, and
frame independence."""

import tomllib

import numpy as np
import sympy as sp

from e2esus.assembly import S
from e2esus.elements.rigid_body import RigidBody
from e2esus.frames import kardan
from e2esus.modelfile import build_from_dict

from conftest import MODELS

RNG = np.random.default_rng(7)


def _body(points, forces=None, eq=None, inertia=(0.3, 0.5, 0.7), mass=2.0):
    b = RigidBody("b", mass, inertia, (0, 0, 0), {f"p{k}": p for k, p in enumerate(points)},
                  forces={f"f{k}": q for k, q in enumerate(forces or [])})
    if eq is not None:
        for k, F in enumerate(eq):
            b.equilibrium_forces[f"p{k}"] = sp.Matrix(F)
    return b


def test_D_is_the_derivative_of_the_dead_load_torque():
    p = RNG.normal(size=(3, 3))
    T = RNG.normal(size=(3, 3))       # any constant forces (not necessarily in equilibrium)
    D = np.array(_body(p.tolist(), eq=T.tolist()).dead_load_matrix(), dtype=float)

    def torque(w):   # body-frame torque of the space-fixed forces on the turned body (eq. 61)
        Rs2b = np.array(kardan(*w).evalf(), dtype=float)       # = R_b2s^T
        return sum(np.cross(p[i], Rs2b @ T[i]) for i in range(3))

    h = 1e-6
    num = np.column_stack([(torque(h * e) - torque(-h * e)) / (2 * h) for e in np.eye(3)])
    assert np.allclose(D, num, rtol=1e-6, atol=1e-8)


def test_free_body_stamp_is_newton_and_euler():
    p = RNG.normal(size=(2, 3))
    q = RNG.normal(size=(1, 3))
    I = np.array([0.3, 0.5, 0.7])
    st = _body(p.tolist(), forces=q.tolist()).stamp(S)
    Y = np.array(st.Y.subs(S, 1.0), dtype=float)    # no dead loads: independent of s
    B = np.array(st.B.subs(S, 1.0), dtype=float)
    F = RNG.normal(size=6)
    f = RNG.normal(size=3)
    forces = [(p[0], F[:3]), (p[1], F[3:]), (q[0], f)]
    acc = sum(Fi for _, Fi in forces) / 2.0
    alpha = sum(np.cross(r, Fi) for r, Fi in forces) / I
    ref = np.concatenate([acc + np.cross(alpha, p[0]), acc + np.cross(alpha, p[1])])
    assert np.allclose(Y @ F + B @ f, ref, rtol=1e-12)
    assert np.allclose(Y, Y.T)


def test_stamp_is_reciprocal_with_equilibrium_loads():
    # two wires pulling up-and-out at points above the CM, in equilibrium with gravity
    p = [[0.0, -0.12, -0.03], [0.0, 0.12, -0.03]]
    t = 50.0
    T = [[0.0, 0.24 * t, -0.97 * t], [0.0, -0.24 * t, -0.97 * t]]
    st = _body(p, eq=T).stamp(S)
    for s in (0.7j, 3.0 + 2.0j, 40j):
        Y = np.array(st.Y.subs(S, s).evalf(), dtype=complex)
        assert np.allclose(Y, Y.T, rtol=1e-12, atol=1e-15)


def test_turned_body_frame_gives_the_same_physics():
    """The LOS mirror described in a body frame yawed by 90 degrees."""
    path = MODELS / "los_mirror.toml"
    data = tomllib.loads(path.read_text())
    ref = build_from_dict(tomllib.loads(path.read_text()), source=str(path))
    mirror = next(e for e in data["elements"] if e["name"] == "mirror")
    # S = R GRF with R = kardan(0, 0, pi/2): GRF (x, y, z) -> S (y, -x, z)
    rot = lambda v: [v[1], f"-({v[0]})" if v[0] != 0 else 0, v[2]]  # noqa: E731
    mirror["points"] = {k: rot(v) for k, v in mirror["points"].items()}
    mirror["forces"] = {k: rot(v) for k, v in mirror["forces"].items()}
    mirror["orientation"] = [0, 0, "pi/2"]
    del mirror["radius"], mirror["length"]
    axis = "mirror_mass*mirror_radius**2/2"
    side = "mirror_mass*(3*mirror_radius**2 + mirror_length**2)/12"
    mirror["inertia"] = [side, axis, side]
    turned = build_from_dict(data, source=str(path))
    f = np.array([0.3, 0.7, 1.3, 12.0, 19.0, 300.0])
    a = ref.frequency_response(f, ["mirror.x", "mirror.y", "mirror.z"], backend="numpy")
    b = turned.frequency_response(f, ["mirror.x", "mirror.y", "mirror.z"], backend="numpy")
    assert np.allclose(a, b, rtol=1e-8, atol=1e-12 * np.max(np.abs(a)))
    # angles about the turned axes: S x = GRF y (pitch), S y = -GRF x (roll)
    ang_ref = ref.frequency_response(f, ["mirror.pitch", "mirror.roll", "mirror.yaw"], backend="numpy")
    ang = turned.frequency_response(f, ["mirror.roll", "mirror.pitch", "mirror.yaw"], backend="numpy")
    ang_ref[:, 1] *= -1
    assert np.allclose(ang, ang_ref, rtol=1e-8, atol=1e-12 * np.max(np.abs(ang_ref)))
