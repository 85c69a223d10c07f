"""``log det`` from the sparse LU against determinants known in closed form, and against the dense LU.

A matrix built as ``P_1 L U P_2`` from random sparse unit-lower ``L``, upper ``U`` and permutations has the
determinant ``sgn(P_1) sgn(P_2) prod(diag U)`` by construction, independent of any factorisation.  The
permutations' signs are checked against the parity of their inversions, counted pair by pair.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.analysis.logdet import SPARSE_MIN_N, log_det, log_det_sparse, permutation_sign

assert SPARSE_MIN_N <= 240          # (the dispatch test below is at 240 rows)


def _inversion_sign(perm):
    n = sum(1 for i, j in itertools.combinations(range(len(perm)), 2) if perm[i] > perm[j])
    return -1 if n % 2 else 1


@settings(max_examples=40, deadline=None)
@given(st.permutations(list(range(7))))
def test_permutation_sign_is_the_parity_of_the_inversions(perm):
    assert permutation_sign(np.array(perm)) == _inversion_sign(perm)


def _built(seed, n, density, scale):
    """``(A, log det A)``: ``A = P1 L U P2`` with the determinant from the construction (exact sums).

    ``U``'s diagonal has moduli within a decade of ``10^scale``: ``|det|`` is far outside the floating-point
    range for ``|scale| >= 4`` (``n >= 96``), while ``A`` stays well conditioned (the LU's rounding, ``n eps``
    times its growth, is then what separates the two logarithms)."""
    rng = np.random.default_rng(seed)
    L = np.eye(n, dtype=complex)
    U = np.zeros((n, n), dtype=complex)
    mask = rng.random((n, n)) < density
    vals = rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))
    L[np.tril(mask, -1)] = 0.3 * vals[np.tril(mask, -1)]
    U[np.triu(mask, 1)] = 0.3 * 10.0**scale * vals[np.triu(mask, 1)]     # (rows of U on the diagonal's scale)
    # diagonal of U: moduli over many decades (the product would overflow; the sum of logs does not)
    mod = 10.0 ** (scale + rng.uniform(-0.5, 0.5, n))
    ph = rng.uniform(-math.pi, math.pi, n)
    U[np.diag_indices(n)] = mod * np.exp(1j * ph)
    p1, p2 = rng.permutation(n), rng.permutation(n)
    A = (L @ U)[p1][:, p2]
    logabs = math.fsum(math.log(x) for x in mod)
    phase = math.fsum(ph) + (0.0 if _inversion_sign(list(p1)) * _inversion_sign(list(p2)) > 0 else math.pi)
    return A, complex(logabs, phase)


def _same_log(a, b, tol):
    assert abs(a.real - b.real) <= tol * max(1.0, abs(b.real))
    assert abs(np.exp(1j * (a.imag - b.imag)) - 1) <= tol


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10**6), st.integers(96, 260), st.floats(0.005, 0.05), st.sampled_from([-4.0, 0.0, 4.0]))
def test_sparse_log_det_equals_the_constructed_determinant(seed, n, density, scale):
    A, ref = _built(seed, n, density, scale)
    got = log_det_sparse(A)
    assert -math.pi < got.imag <= math.pi
    # rounding of the LU and of forming A: n eps times their growth (at most 1.9e-14 over 360 such matrices)
    _same_log(got, ref, 1e-12)


def test_sparse_and_dense_routes_agree_and_the_dispatch_takes_the_sparse_one():
    A, ref = _built(11, 240, 0.01, scale=1.0)
    assert np.count_nonzero(A) < 0.1 * A.size        # the dispatch's sparse case
    sign, logabs = np.linalg.slogdet(A)
    dense = complex(logabs, float(np.angle(sign)))
    _same_log(log_det(A), dense, 1e-12)
    _same_log(log_det(A), ref, 1e-12)
    _same_log(log_det_sparse(A), log_det(A), 0.0)    # log_det on this matrix is the sparse route itself


def test_singular_matrix_has_minus_infinite_log_modulus():
    A, _ = _built(5, 120, 0.02, scale=1.0)
    A[:, 7] = 0.0
    assert log_det_sparse(A).real == -math.inf
    assert log_det(A).real == -math.inf


def test_reference_path_of_a_large_model_takes_the_sparse_lu():
    """The passive stack's numeric form (216 x 216, 984 nonzeros): ``sparse_T`` is the one-point dense ``T``
    entry for entry, and the reference ``log det`` (sparse LU) equals the dense LU's at random points."""
    import e2esus
    from e2esus.analysis.logdet import sparse_suits
    from e2esus.analysis.mode_problem import Problem

    m = e2esus.load_model("passive_stack")
    p = Problem(m, m.parameter_vector({}), compiled=False)
    ev = p.ev_det
    assert sparse_suits(ev.assembly.T.rows, ev.t_nonzeros)
    rng = np.random.default_rng(1)
    pts = 2 * math.pi * rng.uniform(0.1, 300, 12) * np.exp(1j * rng.uniform(0, 2 * math.pi, 12))
    for s in pts:
        T = ev.matrices(np.array([s]), p.pvec)["T"][0]
        assert np.array_equal(ev.sparse_T(s, p.pvec).toarray(), T)
        sign, logabs = np.linalg.slogdet(T)
        # |log det| up to 160 here; the two LUs differ by their rounding, measured at 1.1e-13 in log|det|
        # and 3.6e-15 in the phase
        _same_log(p.logdet(s), complex(logabs, float(np.angle(sign))), 5e-14)
    batch = p.logdet_many(pts)          # the same sparse LU of the same one-point entries
    for a, s in zip(batch, pts):
        _same_log(a, p.logdet(s), 0.0)
