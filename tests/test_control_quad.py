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


def test_sensor_noise_reaches_the_test_mass_below_1e_3(quad):
    H = quad.frequency_response([10.0], ["tm.x"], ["sensor_noise.top_x"], backend="numpy")[0, 0, 0]
    assert abs(H) < 1e-3
    # and the loop does damp: the top mass's response to ground at its 2 Hz pendulum mode drops
    f = np.linspace(1.9, 2.1, 41)
    closed = np.abs(quad.drive_response(f, "ground_x", ["top.x"], backend="numpy")[:, 0])
    opened = np.abs(quad.drive_response(f, "ground_x", ["top.x"], backend="numpy",
                                        params=quad.open_loop_params())[:, 0])
    assert closed.max() < 0.2 * opened.max()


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
