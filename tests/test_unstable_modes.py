"""A closed-loop root with Re s > 0 beyond its error estimate is a growing mode: the table says so.

Before, such a root printed Q = inf, the same as a lossless mode.  Flipping the sign of the double pendulum's
velocity-damping loop turns its damping into anti-damping: to first order in the loop gain the damping rate
``-Re s`` of each mode is linear in the gain, so the flipped loop's roots lie at ``Re s`` opposite to the
damped ones (to the second-order terms, ~1/Q of it: the closed-loop Q is 11 and 57).
"""

from __future__ import annotations

import json
import math

import pytest

import e2esus


@pytest.fixture(scope="module")
def tables():
    m = e2esus.load_model("double_pendulum_damped")
    gain = m.parameter_values["damp_gain"]
    return m.modes(0.1, 10.0), m.modes(0.1, 10.0, params={"damp_gain": -gain})


def test_flipped_damping_loop_gives_growing_modes(tables):
    damped, flipped = tables
    assert len(damped) == len(flipped) == 2
    for d, g in zip(damped, flipped):
        assert not d.unstable and d.growth_time == math.inf and d.damped
        assert g.unstable and not g.damped and g.q == math.inf
        assert g.s.real > 1e6 * g.error
        # first order in the gain: the same rate, the other sign (Q 57 and 11: second order, 0.15 % and 1.4 % here)
        assert g.s.real == pytest.approx(-d.s.real, rel=0.3 / d.q)
        assert g.growth_time == pytest.approx(1 / g.s.real, rel=1e-15)


def test_table_and_json_name_the_growing_modes(tables):
    damped, flipped = tables
    text = flipped.format()
    for g in flipped:
        assert f"{-abs(g.s) / (2 * g.s.real):.4g}" in text and g.q == math.inf
    assert "Q < 0: 2 growing mode(s)" in text
    assert "Q < 0" not in damped.format()
    rows = json.loads(flipped.to_json())["modes"]
    assert all(r["unstable"] and r["q"] is None for r in rows)
    assert [r["growth_time_s"] for r in rows] == pytest.approx([g.growth_time for g in flipped], rel=1e-15)
    assert not any("unstable" in r for r in json.loads(damped.to_json())["modes"])
