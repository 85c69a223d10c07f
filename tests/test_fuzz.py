"""Property-based fuzzing of model files and frequency arrays (Hypothesis, fixed example budget).

The property: loading, describing and sweeping a mutated model either succeeds with finite numbers or
raises an ``e2esus.errors`` exception whose message is one line of at most 300 characters naming the file
(for model errors); never another exception, never NaN.  ``benchmarks/fuzz.py`` runs the same properties
with a larger budget.
"""

import copy
import math
import tomllib
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from e2esus.errors import E2esusError, ModelError
from e2esus.modelfile import build_from_dict

from conftest import MODELS

SOURCE = "fuzz.toml"
BASES = {name: tomllib.loads((MODELS / f"{name}.toml").read_text())
         for name in ("simple_pendulum", "double_pendulum", "double_pendulum_3d")}
F = np.array([0.05, 0.7, 3.0, 60.0, 400.0])

BAD_NUMBERS = [0, -1, -1e-300, 0.0, math.nan, math.inf, -math.inf, 1e308, 1e-308, 5e-324, True]
BAD_STRINGS = ["I", "sqrt(-1)", "acos(2)", "1/0", "nan", "oo", "zoo", "x" * 400, "", "__import__('os')",
               "length*", "s", "pi", "E", "1e400", "../x", "a/b", "\x00", "q" * 300]
NAMES = ["../escaped", "a/b", "x\x00y", "n" * 300, "", "1abc", "ok_name"]


def _tables(doc):
    """(container, key) of every scalar in the document, for mutation."""
    out = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if isinstance(v, (dict, list)):
                    walk(v)
                out.append((node, k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                if isinstance(v, (dict, list)):
                    walk(v)
                out.append((node, i))

    walk(doc)
    return out


@st.composite
def mutated_models(draw):
    base = draw(st.sampled_from(sorted(BASES)))
    doc = copy.deepcopy(BASES[base])
    for _ in range(draw(st.integers(1, 3))):
        spots = _tables(doc)
        container, key = draw(st.sampled_from(spots))
        action = draw(st.sampled_from(["delete", "rename", "number", "string", "retype", "duplicate", "name"]))
        if action == "delete":
            del container[key]
        elif action == "rename" and isinstance(container, dict):
            container[key + draw(st.sampled_from(["_x", "s", "/"]))] = container.pop(key)
        elif action == "number":
            container[key] = draw(st.sampled_from(BAD_NUMBERS))
        elif action == "string":
            container[key] = draw(st.sampled_from(BAD_STRINGS))
        elif action == "retype":
            v = container[key]
            container[key] = [v] if not isinstance(v, list) else (v[0] if v else {})
        elif action == "duplicate":
            if isinstance(container, list):
                container.append(copy.deepcopy(container[key]))
            else:
                container[key + "_2"] = copy.deepcopy(container[key])
        else:
            container[key] = draw(st.sampled_from(NAMES))
    return doc


def _check_error(exc):
    msg = str(exc)
    assert "\n" not in msg and len(msg) <= 300, msg
    if isinstance(exc, ModelError):
        assert msg.startswith(SOURCE + ": "), msg


@settings(max_examples=120, deadline=timedelta(seconds=30), derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated_models())
def test_mutated_models_fail_cleanly_or_give_finite_numbers(doc):
    try:
        model = build_from_dict(doc, source=SOURCE)
        _ = model.assembly
        data = model.element_data()
        H = model.frequency_response(F, backend="numpy")
    except E2esusError as exc:
        _check_error(exc)
        return
    assert np.all(np.isfinite(H))
    for values in data.values():
        for v in values.values():
            if isinstance(v, float):
                assert math.isfinite(v)


@pytest.fixture(scope="module")
def pendulum():
    return build_from_dict(copy.deepcopy(BASES["simple_pendulum"]), source=SOURCE)


frequency_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-3, max_value=1e3),
    st.sampled_from([0.0, -1.0, 5e-324, 1e-300, 1e308, None, "1", 1j]),
)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.one_of(st.lists(frequency_values, max_size=6), frequency_values,
                 st.lists(st.lists(st.floats(1e-2, 1e2), min_size=1, max_size=3), min_size=1, max_size=3)))
def test_frequency_arrays(pendulum, f):
    try:
        H = pendulum.frequency_response(f, backend="numpy")
    except E2esusError as exc:
        _check_error(exc)
        return
    assert np.all(np.isfinite(H))
