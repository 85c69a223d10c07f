"""The careful path of a damped root (``mode_precision.mp_polish``): the secant on the 30-digit determinant
of the joint form, against the compiled path's double-precision roots and their error estimates."""

import mpmath
import numpy as np
import pytest

import e2esus
from e2esus.analysis.mode_precision import mp_polish
from e2esus.analysis.mode_problem import Problem, problem_data

EPS = np.finfo(float).eps


@pytest.mark.parametrize("name", ["double_pendulum_damped", "aligo_quad_thermal"])
def test_polished_roots_are_the_compiled_ones_within_their_estimates(name):
    model = e2esus.load_model(name)
    table = model.modes(0.1, 200.0)
    prob = Problem(model, model.parameter_vector(), data=problem_data(model, False))
    for m in table:
        if m.multiplicity != 1 or m.s.real == 0:
            continue
        a = mp_polish(prob, m.s * (1 + 3e-9))
        b = mp_polish(prob, m.s * (1 - 2e-9j))
        assert a is not None and b is not None
        # two starts give one root, to the rounding of a double
        assert abs(a[0] - b[0]) <= 8 * EPS * abs(m.s), (m.frequency, a, b)
        # the compiled root is that root within its error estimate (a statistical one: within 3 times it; the
        # double pendulum's real filter-pole root at -173.37 rad/s is 8 eps off, its estimate 4 eps)
        assert abs(a[0] - m.s) <= 3 * m.error + 4 * EPS * abs(m.s), (m.frequency, abs(a[0] - m.s), m.error)
        # and the 30-digit determinant vanishes there, to the rounding of the root to a double (1e-16 of |s|):
        # 1e-10 beside it, it is 1e4 times larger at least
        with mpmath.workdps(30):
            z = mpmath.mpc(a[0].real, a[0].imag)
            at = abs(mpmath.det(prob.mp_T(z)))
            beside = abs(mpmath.det(prob.mp_T(z * (1 + mpmath.mpf("1e-10")))))
        assert at * 1e4 <= beside, (m.frequency, at, beside)
