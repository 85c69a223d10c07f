"""The compiled constraint check accepts exactly what the one-by-one sympy check accepts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import e2esus
from e2esus.errors import ParameterError

MODELS = {name: e2esus.load_model(name) for name in
          ("aligo_quad_thermal", "cella_chain", "double_pendulum_3d", "los_mirror", "double_pendulum_damped")}


def _exact(model, values):
    """The sympy check alone (the fast path switched off): the error message, or None."""
    fast = model._constraints_hold
    model._constraints_hold = lambda *a: False
    try:
        model.check_parameters(values)
        return None
    except ParameterError as exc:
        return str(exc)
    finally:
        model._constraints_hold = fast


@pytest.mark.parametrize("name", sorted(MODELS))
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_fast_check_agrees_with_the_exact_one(name, data):
    model = MODELS[name]
    values = {**model.parameter_values, **model.loss_switch_values}
    names = sorted(values)
    picked = data.draw(st.lists(st.sampled_from(names), min_size=1, max_size=4, unique=True))
    for k in picked:
        factor = data.draw(st.sampled_from([-1.0, 0.0, 1e-3, 0.5, 2.0, 1e3]))
        values[k] = values[k] * factor if values[k] != 0 else factor
    try:
        table = model._aux.table(values)
    except ParameterError:
        return
    fast = model._constraints_hold(values, table)
    exact = _exact(model, values)
    if fast:
        assert exact is None, (picked, exact)
    else:
        # the fast path declines only where the exact check finds a violation
        assert exact is not None, picked


def test_a_violation_names_its_key():
    m = MODELS["cella_chain"]
    with pytest.raises(ParameterError, match=r"parameters\.m9.*> 0"):
        m.parameter_vector({"m9": -1.0})
    np.testing.assert_array_equal(m.parameter_vector({"m9": m.parameter_values["m9"]}), m.parameter_vector())
