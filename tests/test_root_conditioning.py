"""The error estimate of a complex root from the conditioning (``damped_conditioning``) against the shift
of the roots of perturbed matrix functions, computed independently by ``scipy.linalg.eig``."""

import numpy as np
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.analysis.mode_precision import EPS, damped_conditioning


def pencil(seed, n, mult):
    """``M(s) = P diag(s - r_k) Q`` with ``mult`` equal roots ``r_0`` (semi-simple) and random well-scaled
    ``P, Q``; returns ``(M, r_0, P, Q, r)``."""
    rng = np.random.default_rng(seed)
    P = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    Q = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    r0 = complex(-rng.uniform(0.01, 1.0), rng.uniform(1.0, 10.0))
    r = np.array([r0] * mult + list(rng.uniform(-1, 0, n - mult) + 1j * rng.uniform(12, 30, n - mult)))
    return (lambda s: P @ np.diag(s - r) @ Q), r0, P, Q, r


def perturbed_roots(P, Q, r, E):
    """The roots of ``M(s) + E``: eigenvalues of the pencil ``(P diag(r) Q - E, P Q)``."""
    return scipy.linalg.eigvals(P @ np.diag(r) @ Q - E, P @ Q)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1), st.integers(3, 8), st.integers(1, 2))
def test_estimate_bounds_and_is_reached_by_the_worst_perturbation(seed, n, mult):
    M, r0, P, Q, r = pencil(seed, n, mult)
    est = damped_conditioning(M, r0, mult=mult)
    scale = EPS * np.linalg.norm(M(r0))             # ||E||_2 the estimate assumes
    assert est > EPS * abs(r0)
    rng = np.random.default_rng(seed + 1)
    # perturbations of 2-norm 1e6 eps ||M||_F (first order holds: the roots move by ~1e-9 of their spacing)
    size = 1e6 * scale
    bound = 1e6 * est
    for _ in range(5):
        E = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
        E *= size / np.linalg.norm(E, 2)
        near = sorted(perturbed_roots(P, Q, r, E), key=lambda z: abs(z - r0))[:mult]
        assert max(abs(z - r0) for z in near) <= 1.01 * bound
    # the worst case: E = size * y x^H along the smallest singular directions of M(r0) (mult 1) moves the root
    # by the bound itself
    if mult == 1:
        U, _, Vh = np.linalg.svd(M(r0))
        E = size * np.outer(U[:, -1], Vh[-1])
        z = min(perturbed_roots(P, Q, r, E), key=lambda z: abs(z - r0))
        assert 0.99 * bound <= abs(z - r0) <= 1.01 * bound
