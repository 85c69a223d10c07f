"""``log D`` on arrays of points (the circles of the argument-principle counts) against ``log D`` point by point.

The batch route evaluates and factorises the reference path's matrices many points at once and applies the
wires' factors and the divided-out roots and denominators on arrays; the one-point route is the one the
secant and the searches use.  On a closed-loop model with wires (the damped double pendulum: loop rows, the
wires' hyperbolic factors) both must give the same ``D``, at points off and near the imaginary axis and with
roots divided out.
"""

from __future__ import annotations

import math

import numpy as np

import e2esus
from e2esus.analysis.mode_clusters import log_at
from e2esus.analysis.mode_damped import MANY_CHUNK, log_det, log_det_many
from e2esus.analysis.mode_problem import Problem, problem_data


def _points(n):
    rng = np.random.default_rng(3)
    r = 2 * math.pi * rng.uniform(0.2, 400.0, n)
    return r * np.exp(1j * rng.uniform(0.0, 2 * math.pi, n))


#: the two routes evaluate the entries differently (numpy scalars at one point, arrays in a batch), equal to
#: the rounding of each matrix's largest entry (test below); ``D`` amplifies that by its conditioning (on the
#: reference path ``log D`` carries ~1e-9 of rounding next to a root: ``closed_loop_pencil.rounding_error``)
LOG_TOL = 1e-10


def _same(a, b):
    # the same complex logarithm: equal moduli, phases equal modulo 2 pi
    np.testing.assert_allclose(a.real, b.real, rtol=0, atol=LOG_TOL * np.max(np.abs(a.real)))
    assert np.max(np.abs(np.exp(1j * (a.imag - b.imag)) - 1)) < LOG_TOL


def test_batch_equals_point_by_point_on_the_reference_path():
    m = e2esus.load_model("double_pendulum_damped")
    prob = Problem(m, np.asarray(m.parameter_vector(), dtype=float), data=problem_data(m, False))
    assert prob.factor is None and prob.args
    s = _points(2 * MANY_CHUNK + 5)            # more than one batch, and a partial one
    for numeric in (False, True):
        prob.det_numeric = numeric
        one = np.array([log_det(prob, x) for x in s])
        assert np.all(np.isfinite(one))
        _same(log_det_many(prob, s), one)
        prob.deflate_roots = [(s[4] * (1 + 1e-3), 1), (s[9] * (1 - 1e-3), 2)]
        try:
            _same(log_det_many(prob, s), np.array([log_det(prob, x) for x in s]))
        finally:
            prob.deflate_roots = []


def test_log_at_uses_the_vectorised_form_where_offered():
    calls = []

    def one(z):
        calls.append("one")
        return np.log(z - 1.0)

    def many(z):
        calls.append("many")
        return np.log(np.asarray(z) - 1.0)

    pts = np.array([2.0 + 1j, -3.0, 0.5j])
    plain = log_at(one, pts)
    assert calls == ["one"] * 3
    one.many = many
    calls.clear()
    np.testing.assert_array_equal(log_at(one, pts), plain)
    assert calls == ["many"]


def test_one_point_matrices_equal_the_batched_ones():
    """The numpy evaluator at one point (numpy scalars, placed by index) against the same point in a batch
    (arrays): every matrix, to the rounding of its largest entry; the same entries infinite."""
    m = e2esus.load_model("double_pendulum_damped")
    prob = Problem(m, np.asarray(m.parameter_vector(), dtype=float), data=problem_data(m, False))
    s = np.concatenate([_points(12), 2j * math.pi * np.array([0.7, 10.0, 250.0])])
    for ev in (prob.ev, prob.ev_det):
        batch = ev.matrices(s, prob.pvec)
        for n, x in enumerate(s):
            one = ev.matrices(np.array([x]), prob.pvec)
            assert set(one) == set(batch)
            for key, M in one.items():
                ref = batch[key][n]
                assert M.shape == (1,) + ref.shape
                fin = np.isfinite(ref)
                np.testing.assert_array_equal(np.isfinite(M[0]), fin)
                scale = np.max(np.abs(ref[fin]), initial=0.0)
                assert np.max(np.abs(M[0][fin] - ref[fin]), initial=0.0) <= 1e-14 * scale
