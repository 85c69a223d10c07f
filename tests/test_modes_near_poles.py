"""Modes within 1e-6 of a pole of T's entries: the LOS violin quartet against a 30-digit count."""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import e2esus


def mp_negative_count(model, f, dps=40):
    """Negative eigenvalues of -Re T(i w)/w^2 of the joint-form T, in `dps` digits (written independently)."""
    asm = model.assembly
    fT = sp.lambdify([asm.s, *asm.parameters], asm.T,
                     modules=[{"coth": mpmath.coth, "csch": mpmath.csch, "sech": mpmath.sech}, "mpmath"])
    with mpmath.workdps(dps):
        w = 2 * mpmath.pi * mpmath.mpf(f)
        T = mpmath.matrix(fT(mpmath.mpc(0, w), *[mpmath.mpf(float(x)) for x in model.parameter_vector()]))
        K = mpmath.matrix(T.rows, T.cols)
        for i in range(T.rows):
            for j in range(T.cols):
                K[i, j] = -(T[i, j].real + T[j, i].real) / (2 * w**2)
        return sum(1 for e in mpmath.eigsy(K, eigvals_only=True) if e < 0)


@pytest.fixture(scope="module")
def los():
    return e2esus.load_model("models/los_mirror.toml")


def test_first_violin_quartet(los):
    modes = [m for m in los.modes(300, 400)]
    assert len(modes) == 4                      # two wires, two transverse polarisations
    assert all(m.label.startswith("violin 1") for m in modes)
    f = sorted(m.frequency for m in modes)
    # between consecutive modes the 40-digit inertia count drops by one, and not elsewhere
    probes = [f[0] * (1 - 1e-8), *[math.sqrt(a * b) for a, b in zip(f, f[1:])], f[-1] * (1 + 1e-8)]
    counts = [mp_negative_count(los, x) for x in probes]
    assert all(a - b == 1 for a, b in zip(counts, counts[1:])), counts
    # and each mode is a pole of the response (a sign change of an undamped response through infinity)
    H = los.frequency_response(np.array([f[0] * (1 - 1e-9), f[0] * (1 + 1e-9), f[0] * (1 - 1e-5)]),
                               outputs=["mirror.z"], inputs=["susp1.y"], backend="numpy")[:, 0, 0].real
    assert H[0] * H[1] < 0 and min(abs(H[:2])) > 30 * abs(H[2])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(1, 9), st.lists(st.floats(-1.0, 1.0), min_size=81, max_size=81),
       st.lists(st.integers(-8, 8), min_size=81, max_size=81), st.lists(st.booleans(), min_size=81, max_size=81))
def test_mp_inertia_count_equals_eigenvalue_count(n, vals, exps, zero):
    """The 30-digit pivoted L D L^T count of negative eigenvalues equals the count of mpmath's eigsy
    on symmetric matrices with entries over 16 decades and structural zeros (well separated from
    singular: the smallest |eigenvalue| above 1e-20 of the largest)."""
    import mpmath

    from e2esus.analysis.mode_problem import mp_negative_count as _mp_negative_count

    with mpmath.workdps(30):
        K = mpmath.matrix(n, n)
        for i in range(n):
            for j in range(i, n):
                k = 9 * i + j
                v = 0 if zero[k] else mpmath.mpf(vals[k]) * mpmath.mpf(10) ** exps[k]
                K[i, j] = K[j, i] = v
        ev = mpmath.eigsy(K, eigvals_only=True)
        big = max(abs(e) for e in ev)
        assume(big > 0 and min(abs(e) for e in ev) > mpmath.mpf(10) ** -20 * big)
        assert _mp_negative_count(K) == sum(1 for e in ev if e < 0)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.floats(1.0, 1e4), min_size=0, max_size=12), st.floats(1e-9, 1e-5),
       st.floats(1.0, 1e4), st.floats(1e-12, 1e-2))
def test_widened_polish_stays_clear_of_poles(poles, near, a, width):
    """The segment a widened polish may search keeps the bracket and enters no pole's neighbourhood, where the
    double-precision determinant is rounding."""
    from e2esus.analysis.mode_undamped import clear_of_poles

    b = a * (1 + width)
    poles = sorted(poles)
    assume(all(abs(x / q - 1) >= near * 1.01 for q in poles for x in (a, b)) and
           not any(a <= q <= b for q in poles))
    lo, hi = 0.5 * a, 2.0 * b
    nlo, nhi = clear_of_poles(poles, near, a, b, lo, hi)
    assert lo <= nlo <= a and b <= nhi <= hi
    for q in poles:     # each neighbourhood (q (1 - near), q (1 + near)) lies outside (nlo, nhi)
        assert q * (1 + near) <= nlo or q * (1 - near) >= nhi
