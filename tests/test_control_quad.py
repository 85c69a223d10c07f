"""The damped 3-D quad (``models/aligo_quad_3d_damped.toml``): its sensors, actuators and noise path.

The closed-loop mode table (Q before and after damping, margins) takes minutes and is measured in
``benchmarks/loops.py --quad`` (``benchmarks/RESULTS.md``); here the quick, independent checks.
"""

import numpy as np
import pytest

from e2esus import load_model


@pytest.fixture(scope="module")
def quad():
    return load_model("aligo_quad_3d_damped")


def test_extends_the_quad_with_six_loops(quad):
    base = load_model("aligo_quad_3d", params={"blade_loss_angle": 1e-4})   # the damped file sets it
    assert set(base.outputs) < set(quad.outputs) and set(base.inputs) < set(quad.inputs)
    assert len(quad.control.loops) == 6 and quad.mechanical_assembly.T.shape == base.assembly.T.shape
    # the plant of the damped model is the undamped quad, response for response
    f = [0.5, 3.0]
    a = quad.plant.drive_response(f, "ground_x", ["tm.x", "top.pitch"], backend="numpy")
    b = base.drive_response(f, "ground_x", ["tm.x", "top.pitch"], backend="numpy")
    # two assemblies of the same plant round differently (the threaded solves too): measured up to 1.7e-12
    assert np.max(np.abs(a - b) / np.abs(b)) < 1e-10


def test_relative_sensors_subtract_the_structure(quad):
    """Loops open: each sensor is its top-mass channel minus the structure's rigid motion at the CM."""
    f = [0.3, 2.0, 7.0]
    z_top = quad.derived()["z_top"]
    p = quad.open_loop_params()
    cases = {"ground_x": ("top_x", "top.x", 1.0), "ground_pitch": ("top_x", "top.x", z_top),
             "ground_y": ("top_y", "top.y", 1.0), "ground_roll": ("top_y", "top.y", -z_top),
             "ground_z": ("top_z", "top.z", 1.0), "ground_yaw": ("top_yaw", "top.yaw", 1.0)}
    for drive, (sensor, channel, structure) in cases.items():
        H = quad.drive_response(f, drive, [f"sensor.{sensor}", channel], backend="numpy", params=p)
        assert np.max(np.abs(H[:, 0] - (H[:, 1] - structure))) < 1e-12 * np.max(np.abs(H[:, 1]) + 1), drive


def _filter(loop, f):
    """``K(2 pi i f)`` of a ``[[loops]]`` table of the model file, from the zpk convention of docs/control.md."""
    s = 2j * np.pi * np.asarray(f, dtype=float)

    def factor(root, x):
        if isinstance(root, dict):
            w = 2 * np.pi * root["f"]
            return 1 + x / (w * root["q"]) + x**2 / w**2
        return x / (2 * np.pi) if root == 0 else 1 + x / (2 * np.pi * root)

    def shape(x):
        return np.prod([factor(z, x) for z in loop["zeros"]], axis=0) / np.prod([factor(p, x) for p in loop["poles"]],
                                                                                axis=0)

    s1 = 2j * np.pi * loop["norm_hz"]
    return loop["gain"] * shape(s) / abs(shape(s1))


def _tables():
    import tomllib

    from e2esus.modelfile import resolve_model_path

    with open(resolve_model_path("aligo_quad_3d_damped"), "rb") as fh:
        return {lp["name"]: lp for lp in tomllib.load(fh)["loops"]}


LOOPS = ["damp_x", "damp_y", "damp_z", "damp_roll", "damp_pitch", "damp_yaw"]
SENSORS = [f"top_{n[5:]}" for n in LOOPS]
BAND = np.array([10.0, 10.5, 11.0, 12.0, 13.0, 15.0, 17.0, 20.0])


def test_sensor_noise_reaches_the_test_mass_below_1e_9(quad):
    """The design's bound: every sensor's noise reaches tm.x below 1e-9 m/m (m/rad) from 10 to 20 Hz.

    Checked against the six loops closed by hand on the open-loop plant: u = K (P u + n), so
    tm.x = P_tm (I - K P)^-1 K n, with K from the model file's zpk tables (docs/control.md's convention).
    """
    tables = _tables()
    f = BAND
    sens, acts = [f"sensor.{s}" for s in SENSORS], [f"actuator_noise.{s}" for s in SENSORS]
    op = quad.frequency_response(f, sens + ["tm.x", "tm.z"], acts, backend="numpy", params=quad.open_loop_params())
    closed = quad.frequency_response(f, ["tm.x", "tm.z"], [f"sensor_noise.{s}" for s in SENSORS], backend="numpy")
    for k in range(len(f)):
        K = np.diag([_filter(tables[n], f[k]) for n in LOOPS])
        P, P_tm = op[k, :6, :], op[k, 6:, :]
        by_hand = P_tm @ np.linalg.solve(np.eye(6) - K @ P, K)
        # the symmetric chain leaves y, z, roll, yaw out of tm.x: there both sides are rounding (< 1e-20)
        big = np.abs(by_hand) > 1e-18
        assert np.allclose(closed[k][big], by_hand[big], rtol=1e-7, atol=0), f[k]
    assert np.all(np.abs(closed[:, 0, :]) <= 1e-9)
    # the vertical sensor's own channel: 1e-4 of it at 10 Hz (docs/control.md: why not 1e-9 there too)
    assert 1e-5 < np.abs(closed[0, 1, 2]) < 1e-3
    # and the loop does damp: the top mass's response to ground at its 2 Hz pendulum mode drops
    f = np.linspace(1.9, 2.1, 41)
    closed = np.abs(quad.drive_response(f, "ground_x", ["top.x"], backend="numpy")[:, 0])
    opened = np.abs(quad.drive_response(f, "ground_x", ["top.x"], backend="numpy",
                                        params=quad.open_loop_params())[:, 0])
    assert closed.max() < 0.2 * opened.max()


@pytest.mark.parametrize("dof", ["x", "y", "z", "roll", "yaw"])
def test_isolation_from_10_to_20_hz_within_2x_of_the_open_loop(quad, dof):
    """Closing the loops puts the sensors' view of the ground back on the chain: at most 2x, 10-20 Hz."""
    closed = quad.drive_response(BAND, f"ground_{dof}", [f"tm.{dof}"], backend="numpy")[:, 0]
    opened = quad.drive_response(BAND, f"ground_{dof}", [f"tm.{dof}"], backend="numpy",
                                 params=quad.open_loop_params())[:, 0]
    assert np.all(np.abs(closed) <= 2 * np.abs(opened)), np.abs(closed / opened)


def test_structure_pitch_reaches_the_chain_only_through_the_sensors(quad):
    """A structure pitch moves no wire top (open loop: exactly 0); closed, it reaches tm.x only through the
    sensors that read it, top_x with weight -z_top and top_pitch with -1, as their noise does."""
    z_top = quad.derived()["z_top"]
    pitch = quad.drive_response([10.0], "ground_pitch", ["tm.x"], backend="numpy")[0, 0]
    noise = quad.frequency_response([10.0], ["tm.x"], ["sensor_noise.top_x", "sensor_noise.top_pitch"],
                                    backend="numpy")[0, 0]
    assert pitch == pytest.approx(-z_top * noise[0] - noise[1], rel=1e-8)
    assert quad.drive_response([10.0], "ground_pitch", ["tm.x"], backend="numpy",
                               params=quad.open_loop_params())[0, 0] == 0


def test_every_loop_keeps_30_degrees_of_phase_margin(quad):
    """Each loop's gain ``-K P`` (the others open) built by hand, its unity-gain crossings found on a log grid
    and, inside every lightly damped peak of the plant, on grids of 1e-6 relative spacing around it."""
    from e2esus.analysis.modes import plant_resonances

    tables = _tables()
    peaks = plant_resonances(quad, 0.01, 100.0)       # where to sample densely, nothing more
    f = np.unique(np.concatenate([np.geomspace(0.01, 100.0, 20001)]
                                 + [p * (1 + np.linspace(-5e-4, 5e-4, 1001)) for p in peaks]))
    opened = quad.open_loop_params()
    P = quad.frequency_response(f, [f"sensor.{s}" for s in SENSORS], [f"actuator_noise.{s}" for s in SENSORS],
                                backend="compiled", params=opened)
    for j, name in enumerate(LOOPS):
        def gain(x, j=j, name=name):
            x = np.atleast_1d(x)
            h = quad.frequency_response(x, [f"sensor.{SENSORS[j]}"], [f"actuator_noise.{SENSORS[j]}"],
                                        backend="compiled", params=opened)[:, 0, 0]
            return -_filter(tables[name], x) * h

        lg = np.log(np.abs(-_filter(tables[name], f) * P[:, j, j]))
        cross = np.flatnonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))
        assert len(cross) > 0, name
        # each crossing bisected on log|g| (|g| is continuous between samples but for poles, where it is
        # infinite on both sides, so the bisection ends on a crossing), its phase taken there
        lo, hi, up = f[cross], f[cross + 1], lg[cross] < 0
        for _ in range(50):
            mid = np.sqrt(lo * hi)
            below = np.log(np.abs(gain(mid))) < 0
            lo, hi = np.where(below == up, mid, lo), np.where(below == up, hi, mid)
        g = gain(np.sqrt(lo * hi))
        assert np.allclose(np.abs(g), 1.0, rtol=1e-3), name
        pm = 180.0 - np.degrees(np.abs(np.angle(g)))
        assert pm.min() >= 30.0, (name, lo[np.argmin(pm)], pm.min())


def test_info_json_of_the_damped_quad(tmp_path):
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "info", "aligo_quad_3d_damped", "--json"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["drives"]["ground_x"]["structure.ground_x"] == 1.0
    assert data["control"]["loops"]["damp_x"]["sensor"] == "top_x"
