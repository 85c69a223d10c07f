"""A degenerate violin pair that one loop splits by less than the secant resolves.

The 3-D double pendulum with a velocity damper on its upper mass in x (as ``double_pendulum_damped`` in 1-D):
each wire's violin modes are pairs (x and y polarisation, equal by symmetry).  The loop moves the x member by
some 1e-9 of its frequency and leaves the y member exactly where it was: the model is symmetric under
``y -> -y`` and the loop senses and pushes in x only, so the y-polarised modes do not see it.  Before, the
closed-loop search stopped ("closed-loop search from the open-loop mode at 169.166 Hz did not converge").
"""

from __future__ import annotations

import pytest

import e2esus

MODEL = """
[model]
extends = "double_pendulum_3d"
name = "dp3_x_damped"
[sensors]
top_x = { "mass1.x" = 1, "top.x" = -1 }
[actuators]
top_x = { "force1.x" = 1 }
[[loops]]
name = "damp"
sensor = "top_x"
actuator = "top_x"
zeros = [0]
poles = [30, 30]
gain = -1000.0
norm_hz = 1.0
"""


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("split") / "dp3_x_damped.toml"
    path.write_text(MODEL)
    return e2esus.load_model(str(path))


def test_the_loop_splits_each_violin_pair_and_leaves_its_y_member(model):
    closed = model.modes(150.0, 200.0)
    opened = model.modes(150.0, 200.0, params=model.open_loop_params(True, {}))
    assert [m.multiplicity for m in opened] == [2, 2]
    assert len(closed) == 4 and all(m.multiplicity == 1 for m in closed)
    for o in opened:
        pair = [m for m in closed if abs(m.frequency / o.frequency - 1) < 1e-6]
        assert len(pair) == 2
        # one member is the open-loop root itself (the y polarisation), to the roots' accuracy
        dist = sorted(abs(m.s - o.s) / abs(o.s) for m in pair)
        assert dist[0] < 1e-12, dist
        # the other is moved, by far more than that accuracy and far less than the mode's bandwidth
        assert 1e-11 < dist[1] < 1e-3 / o.q, dist           # measured 1.8e-9 (169 Hz); 1/Q = 9.4e-4


def test_both_paths_split_the_pair_alike(model):
    a = model.modes(160.0, 175.0)
    b = model.modes(160.0, 175.0, backend="numpy")
    assert len(a) == len(b) == 2
    for x, y in zip(a, b):
        assert abs(x.s - y.s) <= 1e-11 * abs(x.s)
