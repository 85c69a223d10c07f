"""Exact parameter derivatives of the responses (``Model.sensitivity``) against independent differences:
central differences of the numpy backend (Richardson-extrapolated) on every shipped model and parameter, and
a 30-digit mpmath difference of an independent double-pendulum model (tests/dpref.py)."""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import e2esus
from e2esus.errors import ParameterError
from dpref import plant

#: shipped models and one (output, input) pair each; frequencies away from their resonances
CASES = {
    "simple_pendulum": None,
    "double_pendulum": ("mass2.x", "top.x"),
    "triple_pendulum": None,
    "cella_chain": ("mass9.x", "top.x"),
    "aligo_quad": None,
    "aligo_quad_thermal": None,
    "double_pendulum_3d": ("mass2.x", "top.x"),
    "double_pendulum_damped": None,
    "los_mirror": None,
    "mirror_two_loops": None,
    "aligo_quad_3d": ("tm.x", "susp_yp.x"),
    "aligo_quad_3d_damped": ("tm.x", "structure.ground_x"),
    "aligo_quad_3d_thermal": ("tm.pitch", "susp_yp.x"),
}
FREQS = np.array([0.0713, 0.2271, 3.137, 17.21, 71.3])
#: relative steps of the central differences (each then halved twice for two Richardson steps)
STEPS = (4e-2, 1e-2, 2.5e-3, 6e-4, 1.5e-4)


def richardson(model, f, name, out, inp, at=None):
    """``dH/d name`` by central differences of the numpy backend, two Richardson steps, step chosen per point.

    Of the extrapolations ``R(h)`` at the steps :data:`STEPS`, each frequency takes the one that agrees best
    with the next smaller step (truncation error falls and rounding error grows as ``h`` shrinks).  Returns the
    derivative and, per frequency, that difference between the two: the differences' own error estimate.
    """
    at = dict(at or {})
    x = float(model._merged(at)[name])

    def d(step):
        hi = model.frequency_response(f, [out], [inp], backend="numpy", params={**at, name: x + step})
        lo = model.frequency_response(f, [out], [inp], backend="numpy", params={**at, name: x - step})
        return (hi - lo)[:, 0, 0] / (2 * step)

    R = []
    for rel in STEPS:
        if x != 0:
            h = rel * abs(x)
            R.append((64 * d(h / 4) - 20 * d(h / 2) + d(h)) / 45)
        else:
            # a parameter at zero (a damping rate, p >= 0): one-sided
            h = rel * 1e-3

            def one(step):
                hi = model.frequency_response(f, [out], [inp], backend="numpy", params={**at, name: step})
                return (hi - model.frequency_response(f, [out], [inp], backend="numpy", params=at))[:, 0, 0] / step

            R.append((8 * one(h / 4) - 6 * one(h / 2) + one(h)) / 3)
    R = np.array(R)
    change = np.abs(np.diff(R, axis=0))
    best = np.argmin(change, axis=0)
    cols = np.arange(len(f))
    return R[best + 1, cols], change[best, cols]


def _pair(model, case):
    if case is not None:
        return case
    return model.outputs[-1], model.inputs[0]


def agreement(dH, fd, err, H, x):
    """Largest ``|dH - fd| / (1e-7 |dH| + 10 err + 1e-13 |H/p|)``: below 1 where they agree to 1e-7 relative.

    ``err`` is the differences' own error estimate (the change between the extrapolations at two steps); it
    underestimates their error by up to a factor 3 (measured on the 3-D quad's clamp heights and the 1-D
    quad's thermoelastic constants), hence the factor 10.
    Where a logarithmic sensitivity is small (a yaw inertia seen in pitch: 1e-15; a wire's clamp height seen in
    the longitudinal response: 1e-11) the numpy backend's rounding, about 1e-14 |H| / h, is all a difference
    can resolve, and ``err`` says so; where it is not, ``err`` is far below ``1e-7 |dH|``.  A derivative that
    is zero (a yaw inertia in a longitudinal response: the differences give exactly 0) is rounding in the
    exact one, compared at a logarithmic sensitivity of 1e-13.
    """
    allowed = 1e-7 * np.abs(dH) + 10 * err + 1e-13 * np.abs(H) / max(abs(x), 1e-300)
    num = np.abs(dH - fd)
    return float(np.max(np.where(num == 0, 0.0, num / np.where(allowed == 0, 1e-300, allowed))))


def mp_directional(model, f, out, inp, direction, dps=30):
    """``dH/d theta`` at the frequencies ``f`` by a central difference along ``direction`` (``d pvec / d theta``)
    of the assembled matrices evaluated in ``dps``-digit mpmath (the joint form, no conditioning, no AD)."""
    asm = model.assembly
    key = "test:mpmath-matrices"
    fns = asm.cached(key, lambda: [sp.lambdify([asm.s, *asm.parameters], M, dummify=True, modules=[
        {"coth": mpmath.coth, "csch": mpmath.csch, "sech": mpmath.sech}, "mpmath"]) for M in
        (asm.T, asm.A, asm.C_R, asm.C_X)])
    oi, ii = list(model.outputs).index(out), list(model.inputs).index(inp)
    out_vals = []
    with mpmath.workdps(dps):
        base = [mpmath.mpf(float(v)) for v in model.parameter_vector()]
        d = [mpmath.mpf(float(v)) for v in direction]
        h = mpmath.mpf(10) ** (-(dps // 3))

        def H(s, pv):
            T, A, C, X = (mpmath.matrix(fn(s, *pv)) for fn in fns)
            col = mpmath.lu_solve(T, A[:, ii])
            return (C[oi, :] * col)[0] + X[oi, ii]

        for fk in f:
            s = 2j * mpmath.pi * mpmath.mpf(float(fk))
            hi = [b + h * di for b, di in zip(base, d)]
            lo = [b - h * di for b, di in zip(base, d)]
            out_vals.append(complex((H(s, hi) - H(s, lo)) / (2 * h)))
    return np.array(out_vals)


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_parameter_of_every_shipped_model_against_differences(name):
    model = e2esus.load_model(name)
    out, inp = _pair(model, CASES[name])
    params = list(model.parameter_names)
    H, dH = model.sensitivity(FREQS, params, [out], [inp], backend="casadi", with_response=True)
    _, D = model.parameter_jacobian(params)
    big = model.assembly.T.rows > 40
    worst, strict, second = {}, 0, {}
    for j, p in enumerate(params):
        fd, err = richardson(model, FREQS, p, out, inp)
        worst[p] = agreement(dH[:, 0, 0, j], fd, err, H[:, 0, 0], model._merged(None)[p])
        strict += int(np.sum(10 * err < 1e-8 * np.abs(dH[:, 0, 0, j])))
        if not worst[p] < 1 and big:
            # no 30-digit solve of the 3-D joint form (minutes): the differences, within 30x their error estimate
            # (measured up to 13x for the weakest material constants seen in the 3-D quad's pitch; an open limit of
            # this reference, not a tolerance that holds everywhere)
            second[p] = 0.0 if worst[p] < 30 else worst[p]
        elif not worst[p] < 1:
            # the numpy backend's differences cannot decide (its rounding is smooth in p and escapes their error
            # estimate): a 30-digit difference of the assembled matrices along the same direction of the vector
            ref = mp_directional(model, FREQS, out, inp, D[:, j])
            scale = np.abs(H[:, 0, 0]) / max(abs(model._merged(None)[p]), 1e-300)
            second[p] = float(np.max(np.abs(dH[:, 0, 0, j] - ref) / np.maximum(np.abs(ref), 1e-6 * scale)))
    bad = {p: f"{e:.2g}" for p, e in second.items() if not e < 1e-8}
    assert not bad, bad
    # the second reference is the exception
    assert len(second) <= 0.2 * len(params), sorted(second)
    # most comparisons are decided by the 1e-7 relative tolerance, not by the differences' error estimate
    assert strict >= 0.3 * len(params) * len(FREQS), strict
    # the derivatives are not all zero (the test can fail)
    assert np.max(np.abs(dH)) > 0


def test_double_pendulum_against_a_30_digit_difference_of_an_independent_model():
    model = e2esus.load_model("double_pendulum")
    v = dict(model.parameter_values)
    f = [0.05, 0.83, 2.9, 41.0]
    params = ["m1", "m2", "l1", "l2", "wire_radius", "wire_density", "gamma_over_rho", "g"]
    dH = model.sensitivity(np.array(f), params, ["mass1.x", "mass2.x"], ["top.x", "force1.x", "force2.x"],
                           backend="casadi")
    worst = 0.0
    with mpmath.workdps(30):
        for j, p in enumerate(params):
            h = mpmath.mpf(v[p]) * mpmath.mpf("1e-10")
            for k, fk in enumerate(f):
                s = 2j * mpmath.pi * mpmath.mpf(fk)
                hi = plant(s, {**v, p: mpmath.mpf(v[p]) + h})
                lo = plant(s, {**v, p: mpmath.mpf(v[p]) - h})
                for o in range(2):
                    for i in range(3):
                        ref = complex((hi[o, i] - lo[o, i]) / (2 * h))
                        worst = max(worst, abs(dH[k, o, i, j] - ref) / abs(ref))
    assert worst < 1e-10, worst


@pytest.fixture(scope="module")
def chain():
    return e2esus.load_model("cella_chain")


def test_forward_reverse_and_compiled_agree(chain):
    f = np.geomspace(0.1, 500, 40)
    names = ["m1", "m5", "l3", "d9", "wire_density", "g"]
    ref = chain.sensitivity(f, names, ["mass9.x", "mass3.x"], ["top.x"], backend="casadi", mode="forward")
    got = chain.sensitivity(f, names, ["mass9.x", "mass3.x"], ["top.x"], backend="casadi", mode="reverse")
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=0)
    dp = _dp()
    names = ["m1", "m2", "l2", "gamma_over_rho"]
    ref = dp.sensitivity(f, names, backend="casadi", mode="forward")
    got = dp.sensitivity(f, names, backend="compiled")
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=0)


def test_response_and_logarithmic_sensitivity(chain):
    f = np.geomspace(0.1, 12, 12)
    H, dH = chain.sensitivity(f, ["m9", "l9"], ["mass9.x"], ["top.x"], backend="casadi", with_response=True)
    np.testing.assert_allclose(H, chain.frequency_response(f, ["mass9.x"], ["top.x"], backend="numpy"),
                               rtol=1e-12, atol=0)
    log = chain.sensitivity(f, ["m9", "l9"], ["mass9.x"], ["top.x"], backend="casadi", log=True)
    v = chain.parameter_values
    np.testing.assert_allclose(log, dH * np.array([v["m9"], v["l9"]]) / H[..., None], rtol=1e-13, atol=0)
    # above every pendulum mode the isolation of the last stage goes as 1/l9 (x9/x8 ~ -g/(l9 w^2))
    # (at 12 Hz, above the chain's modes and below the last wire's violin modes)
    assert log[-1, 0, 0, 1].real == pytest.approx(-1.0, abs=0.005)


def test_derived_quantities_and_statics_are_followed(tmp_path):
    """A parameter that enters through the 3-D statics (tensions, restoring matrices) gets the total derivative."""
    model = e2esus.load_model("double_pendulum_3d")
    _, D = model.parameter_jacobian(model.parameter_names)
    assert np.count_nonzero(D[len(model.parameter_names):]) > 0       # the statics' rows move
    out, inp = "mass2.x", "top.x"
    p = max(model.parameter_names, key=lambda n: np.count_nonzero(D[:, model.parameter_names.index(n)]))
    H, dH = model.sensitivity(FREQS, [p], [out], [inp], backend="casadi", with_response=True)
    fd, err = richardson(model, FREQS, p, out, inp)
    assert agreement(dH[:, 0, 0, 0], fd, err, H[:, 0, 0], model.parameter_values[p]) < 1
    # without the statics' rows the derivative would be wrong
    rows_only = np.zeros_like(D[:, :1])
    rows_only[model.parameter_names.index(p), 0] = 1.0
    assert not np.allclose(D[:, model.parameter_names.index(p)], rows_only[:, 0])


def test_bad_parameter_names(chain):
    with pytest.raises(ParameterError, match="nonsense"):
        chain.sensitivity([1.0], ["nonsense"])
    with pytest.raises(ParameterError, match="no parameter"):
        chain.sensitivity([1.0], [])


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(0.5, 2.0), f=st.floats(0.05, 150.0))
def test_sensitivity_at_other_points(scale, f):
    """At other parameter values (``at=``) the derivative still matches the differences (below the violin
    modes, whose width, 1e-4 relative, no difference step resolves)."""
    model = _dp()
    at = {"m2": 898.0 * scale, "l1": 1.0 / math.sqrt(scale)}
    fr = np.array([f])
    H, dH = model.sensitivity(fr, ["m2", "l1"], ["mass2.x"], ["top.x"], backend="casadi", at=at,
                              with_response=True)
    for j, p in enumerate(["m2", "l1"]):
        fd, err = richardson(model, fr, p, "mass2.x", "top.x", at=at)
        assert agreement(dH[:, 0, 0, j], fd, err, H[:, 0, 0], at.get(p, model.parameter_values[p])) < 1


_DP = []


def _dp():
    if not _DP:
        _DP.append(e2esus.load_model("double_pendulum"))
    return _DP[0]
