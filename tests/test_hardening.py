"""Bad values never get through: complex and non-finite values, reserved names, duplicate joints, unsupported
models, bad drive weights and frequencies give one specific error naming file and key."""

import math

import numpy as np
import pytest
import sympy as sp

import e2esus
from e2esus.elements import DisplacementSource, PointMass, Wire
from e2esus.errors import ChannelError, E2esusError, FrequencyError, ModelError, NumericalError, ParameterError

from conftest import MODELS

PEND = (MODELS / "simple_pendulum.toml").read_text()
DOUBLE = (MODELS / "double_pendulum.toml").read_text()


def load_text(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return e2esus.load_model(p), str(p)


def expect(tmp_path, text, exc, *parts):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(exc) as info:
        m = e2esus.load_model(p)
        m.element_data()
    msg = str(info.value)
    assert msg.startswith(str(p) + ": ") and "\n" not in msg and len(msg) <= 300, msg
    for part in parts:
        assert part in msg, msg
    return msg


@pytest.mark.parametrize("value, word", [
    ('"sqrt(length - 5)"', "not real"), ('"I"', "must be real"), ('"acos(2)"', "not real"),
    ('"nan"', "finite"), ('"oo"', "finite"), ('"zoo"', "finite"), ('"1/0"', "finite"),
    ('"length/(length - 1)"', "not finite"),
])
def test_complex_and_non_finite_values(tmp_path, value, word):
    text = PEND.replace('length = "length"', f"length = {value}")
    assert text != PEND
    expect(tmp_path, text, ModelError, "elements.wire1.length", word)


def test_values_stay_real_for_overrides(tmp_path):
    text = PEND.replace('length = "length"', 'length = "sqrt(length)"')
    m, _ = load_text(tmp_path, text)
    with pytest.raises(ParameterError, match="elements.wire1.length"):
        m.with_params(length=-1.0)


@pytest.mark.parametrize("name", ["s", "pi", "E", "I", "sqrt", "cos", "lambda", "oo"])
def test_reserved_parameter_names(tmp_path, name):
    text = PEND.replace("[parameters]", f"[parameters]\n{name} = 1.0")
    expect(tmp_path, text, ParameterError, f"parameters.{name}", "reserved")


def test_parameter_spelling_never_matters():
    """A Python model whose parameter Symbol is spelled 'pi' is evaluated like any other (numpy = compiled)."""
    p, m = sp.Symbol("pi", positive=True), sp.Symbol("m", positive=True)
    els = [DisplacementSource("top"), Wire("w", p, sp.pi * 1e-6 * 8e3), PointMass("bob", m)]
    g = sp.Symbol("g", positive=True)
    model = e2esus.Model(els, [("w.top", "top"), ("w.bottom", "bob")], {"pi": 1.0, "m": 10.0, "g": 9.81},
                         symbols={"pi": p, "m": m, "g": g})
    ref = e2esus.Model([DisplacementSource("top"), Wire("w", 1.0, sp.pi * 1e-6 * 8e3), PointMass("bob", m)],
                       [("w.top", "top"), ("w.bottom", "bob")], {"m": 10.0, "g": 9.81}, symbols={"m": m, "g": g})
    f = np.geomspace(0.1, 300, 200)
    a = model.frequency_response(f, backend="numpy")
    b = ref.frequency_response(f, backend="numpy")
    assert np.max(np.abs(a - b) / np.abs(b)) < 1e-12


def test_duplicate_and_self_joints(tmp_path):
    dup = DOUBLE.replace('  ["wire2.bottom", "mass2"],', '  ["wire2.bottom", "mass2"],\n  ["mass2", "wire2.bottom"],')
    assert dup != DOUBLE
    expect(tmp_path, dup, ModelError, "connect[4]", "same as joint")
    self_joint = PEND.replace('["wire1.bottom", "mass1"]', '["wire1.bottom", "mass1"], ["wire1.top", "wire1.bottom"]')
    assert self_joint != PEND
    expect(tmp_path, self_joint, ModelError, "to itself")


def test_floating_model_has_no_support(tmp_path):
    text = DOUBLE.replace('  ["wire1.top", "top"],\n', "").replace('[[elements]]\nname = "top"\ntype = "displacement"\n', "")
    text = text.replace('  ["wire1.bottom", "mass1"],', '  ["wire1.bottom", "mass1"], ["wire1.top", "floater"],')
    text += '\n[[elements]]\nname = "floater"\ntype = "mass"\nmass = 1.0\n'
    expect(tmp_path, text, ModelError, "tension", "no support")


@pytest.mark.parametrize("w", ["nan", "inf", "-inf"])
def test_non_finite_drive_weights(tmp_path, w):
    text = (MODELS / "los_mirror.toml").read_text().replace('common_x = { "susp1.x" = 1.0', f'common_x = {{ "susp1.x" = {w}')
    expect(tmp_path, text, ModelError, "drives.common_x.susp1.x", "finite")


def test_names_are_identifiers(tmp_path):
    expect(tmp_path, PEND.replace('name = "simple_pendulum"', 'name = "../escaped"'), ModelError, "model.name")
    text = (MODELS / "los_mirror.toml").read_text().replace("common_x = {", '"a/b" = {')
    expect(tmp_path, text, ModelError, "drives.a/b", "identifiers")


def test_modes_bound(tmp_path):
    text = PEND.replace('name = "wire1"\ntype = "wire"', 'name = "wire1"\ntype = "wire"\nmodes = 10000000')
    assert text != PEND
    expect(tmp_path, text, ModelError, "elements.wire1.modes", "at most")


@pytest.mark.parametrize("f", [[0.0, 1.0], [1.0, np.nan], [np.inf], [1e308], [1e-320], [None, 1.0], "1 Hz",
                               [[1.0, 2.0]], [1 + 2j], [[1.0], [1.0, 2.0]], []])
def test_bad_frequencies(f):
    m = e2esus.load_model("simple_pendulum")
    with pytest.raises(FrequencyError):
        m.frequency_response(f, backend="numpy")
    with pytest.raises(FrequencyError):
        m.sweep(f, backend="numpy")


def test_bad_api_arguments():
    m = e2esus.load_model("simple_pendulum")
    with pytest.raises(ChannelError):
        m.transfer_function(0, 0)
    with pytest.raises(ModelError):
        e2esus.load_model(None)
    with pytest.raises(ParameterError):
        m.frequency_response([1.0], params=[1.0], backend="numpy")
    with pytest.raises(ParameterError):
        e2esus.load_model("simple_pendulum", params=["mass"])


def test_overflow_is_an_error_not_nan(tmp_path):
    m, _ = load_text(tmp_path, PEND)
    huge = m.with_params(mass=1e308)
    with pytest.raises(NumericalError, match="not finite"):
        huge.frequency_response([1.0, 10.0], backend="numpy")


def test_errors_are_one_readable_line(tmp_path):
    long = "x" * 50000
    msg = expect(tmp_path, PEND.replace('length = "length"', f'length = "{long}"'), ParameterError, "elements.wire1.length")
    assert " ... " in msg
    assert issubclass(FrequencyError, E2esusError) and issubclass(NumericalError, E2esusError)
    assert math.isfinite(1.0)
