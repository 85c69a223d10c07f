r"""``log det`` of the reference path's matrices: dense LU for small or dense ones, sparse LU for large sparse ones.

The numeric form of a large model is sparse (the quad on its platform: 294 x 294 with 1960 nonzeros).  Its
determinant from a sparse LU with partial pivoting (SuperLU, :func:`scipy.sparse.linalg.splu`) is the same
determinant as the dense ``slogdet``'s: ``P_r A P_c = L U`` with ``L`` unit lower triangular, so

.. math::

    \det A = \operatorname{sgn}(P_r)\,\operatorname{sgn}(P_c) \prod_i U_{ii},
    \qquad
    \log\det A = \sum_i \log|U_{ii}| + i\,\arg\Big(\pm\prod_i U_{ii}/|U_{ii}|\Big),

the sum of ``log|U_ii|`` kept as a sum (no over- or underflow), the phase from the unit phases.  The columns
are taken in their natural order (``P_c = I``), so the pivots are chosen as LAPACK's dense LU chooses them,
by rows over each whole column: where ``T`` is ill-conditioned the two routes then round alike.  (On the
active platform's blend loops at 0.1-0.3 Hz a COLAMD column order gave a ``log D`` 2e-5 from the dense one,
enough to make the argument principle's adaptive circles refine without end; the natural order agrees
with it to 3.8e-11.)
"""

from __future__ import annotations

import numpy as np

__all__ = ["SPARSE_MIN_N", "SPARSE_MAX_DENSITY", "log_det", "log_det_sparse", "permutation_sign", "sparse_suits"]

#: matrices at least this large ... (per point, entries included, on the shipped forms: 168 x 168 of the active
#: platform 1.49 ms sparse against 1.23 ms dense; 216, 243 and 294 rows (the passive stack, the quad with its
#: reaction chain, the quad on the platform) 1.65, 0.84 and 1.35 ms sparse against 1.82, 1.70 and 2.80 ms dense)
SPARSE_MIN_N = 200
#: ... with at most this fraction of nonzero entries go to the sparse LU
SPARSE_MAX_DENSITY = 0.1


def sparse_suits(n, nnz):
    """Whether an ``n x n`` matrix with ``nnz`` nonzero entries goes to the sparse LU (:func:`log_det`)."""
    return n >= SPARSE_MIN_N and nnz <= SPARSE_MAX_DENSITY * n * n


def permutation_sign(perm):
    """Sign (+1 or -1) of the permutation ``perm`` (array of the images of ``0 .. n-1``): ``(-1)^(n - cycles)``."""
    perm = np.asarray(perm)
    seen = np.zeros(perm.size, dtype=bool)
    cycles = 0
    for i in range(perm.size):
        if not seen[i]:
            cycles += 1
            j = i
            while not seen[j]:
                seen[j] = True
                j = perm[j]
    return -1 if (perm.size - cycles) % 2 else 1


def log_det_sparse(T):
    """``log det T`` (principal ``log|det|`` plus ``i`` times the phase in ``(-pi, pi]``) from SuperLU.

    Parameters
    ----------
    T : ndarray or scipy.sparse matrix
        Square complex matrix (any units: ``T`` of the numeric form is in m/s^2 per N).

    Returns
    -------
    complex
        ``-inf`` real part for a singular matrix (an exactly zero pivot).
    """
    import scipy.sparse
    import scipy.sparse.linalg

    if scipy.sparse.issparse(T) and T.format == "csc" and T.dtype == complex:
        A = T
    else:
        A = scipy.sparse.csc_matrix(T, dtype=complex)
    try:
        lu = scipy.sparse.linalg.splu(A, permc_spec="NATURAL")
    except RuntimeError:           # "Factor is exactly singular"
        return complex(-np.inf, 0.0)
    d = lu.U.diagonal()
    mag = np.abs(d)
    if not np.all(mag > 0):
        return complex(-np.inf, 0.0)
    sign = permutation_sign(lu.perm_r) * permutation_sign(lu.perm_c)
    phase = sign * np.prod(d / mag)
    return complex(float(np.sum(np.log(mag))), float(np.angle(phase)))


def log_det(T):
    """``log det T`` of one square complex matrix: dense ``slogdet``, or :func:`log_det_sparse` for a matrix of
    at least :data:`SPARSE_MIN_N` rows with at most :data:`SPARSE_MAX_DENSITY` of its entries nonzero.

    Parameters
    ----------
    T : ndarray
        Square complex matrix.

    Returns
    -------
    complex
        ``log|det T| + i arg det T`` (``-inf`` real part where singular).
    """
    if T.shape[0] >= SPARSE_MIN_N and sparse_suits(T.shape[0], np.count_nonzero(T)):    # (no count below)
        return log_det_sparse(T)
    sign, logabs = np.linalg.slogdet(T)
    return complex(logabs) + 1j * float(np.angle(sign))
