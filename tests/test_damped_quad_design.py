"""The shipped damping design of ``models/aligo_quad_3d_damped.toml`` meets its requirements, loop by loop.

docs/control.md states them: every loop (the others open) keeps a phase margin of at least 30 degrees at each
of its unity-gain crossings; its own sensor's noise reaches the test mass's same degree of freedom at 10 Hz
at most 1e-9 (m/m, rad/rad); and closing the loops leaves ground -> test mass in the same degree of freedom
at 10 Hz within a factor 2 of the open loop.  A structure pitch moves no wire top (open loop: exactly 0), so
for pitch the bound is on what reaches tm.pitch through the two sensors that read it.
"""

import numpy as np
import pytest

from e2esus import load_model
from e2esus.analysis.loops import loop_reports

DOFS = ["x", "y", "z", "roll", "pitch", "yaw"]


@pytest.fixture(scope="module")
def quad():
    return load_model("aligo_quad_3d_damped")


def test_every_loop_keeps_30_degrees_at_every_crossing(quad):
    reports = loop_reports(quad, points=400, backend="compiled")
    assert [r.name for r in reports] == [f"damp_{d}" for d in DOFS]
    for r in reports:
        assert len(r.ugf) > 0, r.name
        assert min(r.phase_margins) >= 30.0, (r.name, list(zip(r.ugf, r.phase_margins)))


def test_sensor_noise_at_10_hz_below_1e_9_for_every_loop(quad):
    H = quad.frequency_response([10.0], [f"tm.{d}" for d in DOFS], [f"sensor_noise.top_{d}" for d in DOFS],
                                backend="numpy")[0]
    own = np.abs(np.diag(H))
    assert np.all(own <= 1e-9), dict(zip(DOFS, own))


def test_isolation_at_10_hz_within_2x_of_the_open_loop(quad):
    drives = [f"ground_{d}" for d in DOFS]
    outs = [f"tm.{d}" for d in DOFS]
    closed = quad.drive_response([10.0], drives, outs, backend="numpy")[0]
    opened = quad.drive_response([10.0], drives, outs, backend="numpy", params=quad.open_loop_params())[0]
    for i, d in enumerate(DOFS):
        if d != "pitch":
            assert abs(closed[i, i]) <= 2 * abs(opened[i, i]), d
    # ground pitch: 0 open; closed, only through top_x (weight -z_top) and top_pitch (-1), as their noise
    k = DOFS.index("pitch")
    assert opened[k, k] == 0
    z_top = quad.derived()["z_top"]
    noise = quad.frequency_response([10.0], ["tm.pitch"], ["sensor_noise.top_x", "sensor_noise.top_pitch"],
                                    backend="numpy")[0, 0]
    assert closed[k, k] == pytest.approx(-z_top * noise[0] - noise[1], rel=1e-8)
    assert abs(closed[k, k]) <= 2e-9
