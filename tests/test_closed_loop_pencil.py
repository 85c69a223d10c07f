"""The closed-loop driver of the linearised numeric form (e2esus.analysis.closed_loop_pencil), on matrix
functions whose roots are known by construction: ``T(s) = U diag(p_j(s)) V`` with constant dense ``U``, ``V``,
so that ``det T`` is a constant times the product of the ``p_j`` and every entry of ``T`` mixes all of them.
"""

import math

import numpy as np

from e2esus.analysis.closed_loop_pencil import EDGE, closed_loop_roots, in_band, newton_eigenpair, winding_adaptive


def _mixed(polys, seed=3):
    """``T(s) = U diag(p_j(s)) V`` (``polys``: coefficient lists, highest power first) and ``U``, ``V``."""
    rng = np.random.default_rng(seed)
    n = len(polys)
    U = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    V = np.eye(n) + 0.3 * rng.standard_normal((n, n))

    def T(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        d = np.array([[np.polyval(p, x) for p in polys] for x in s])
        return np.einsum("ij,kj,jl->kil", U, d, V)

    return T, U, V


def _logd(T):
    def logd(z, divided):
        sign, logabs = np.linalg.slogdet(T([z])[0])
        val = complex(logabs) + 1j * float(np.angle(sign))
        for r in divided:
            val -= np.log(complex(z - r))
        return val
    return logd


def _secant(logd):
    """``(s0, divided) -> (s, error)``: the complex secant on ``D`` with the roots ``divided`` divided out."""
    def polish(s0, divided):
        a, b = complex(s0), complex(s0) * (1 + 1e-7) + 1e-9 * abs(s0)
        la, lb = logd(a, divided), logd(b, divided)
        for _ in range(200):
            den = 1.0 - np.exp(la - lb)
            if den == 0 or not np.isfinite(den):
                return None
            step = (b - a) / den
            a, la = b, lb
            b = b - step
            if abs(step) <= 1e-14 * abs(b):
                return b, abs(step)
            lb = logd(b, divided)
            if lb.real == -np.inf:
                return b, 0.0
        return None
    return polish


def test_newton_on_the_eigenpair_goes_to_the_root_of_its_vector():
    # two real roots 1e-3 apart; from a point 0.9 of the way to the first, with the second's null vector
    a, b = -1.0, -1.001
    T, U, V = _mixed([[1.0, -a], [1.0, -b], [1.0, 5.0]])
    x = np.linalg.solve(V, np.eye(3)[1])               # T(b) x = 0
    s0 = b + 0.9 * (a - b) + 1e-5j
    s = newton_eigenpair(T, s0, x + 1e-3 * np.ones(3))
    assert s is not None and abs(s - b) < 1e-12
    # the transposed problem has the same roots: the left null vector of T(a)
    y = np.linalg.solve(U.T, np.eye(3)[0])
    s = newton_eigenpair(T, b + 0.1j * (a - b), y, transposed=True)
    assert s is not None and abs(s - a) < 1e-12
    # a start whose root lies beyond the reach
    assert newton_eigenpair(T, -0.5, x, reach=0.2) is None


def test_adaptive_winding_counts_a_crowd_and_roots_beside_the_circle():
    rng = np.random.default_rng(7)
    crowd = -1.0 + 0.01 * rng.standard_normal(30) + 0.01j * rng.standard_normal(30)
    near_in, near_out = 2.0 * (1 - 1e-6) * np.exp(1j * 0.3), 2.0 * (1 + 1e-6) * np.exp(-1j * 2.0)
    roots = np.concatenate([crowd, [near_in, near_out, 5.0 + 1j]])

    def logd(z):
        return complex(np.sum(np.log(z - roots)))

    assert winding_adaptive(logd, 0.0, 2.0) == 31
    assert winding_adaptive(logd, -1.0, 0.2) == 30
    assert winding_adaptive(logd, 5.0, 0.5) == 0


def test_band_edges_are_half_open_with_a_margin():
    w = 2 * math.pi * 0.1
    for rel in (-0.5 * EDGE, -1e-15, 0.0, 1e-15):
        s = -w * (1 + rel)
        assert in_band(s, w, 10 * w) and not in_band(s, 0.5 * w, w)        # on the edge: the band above it
    assert not in_band(-w * (1 - 2 * EDGE), w, 10 * w) and in_band(-w * (1 - 2 * EDGE), 0.5 * w, w)
    assert in_band(1j * w * (1 + 3 * EDGE), 0.5 * w, 10 * w)


def test_every_root_of_a_crowd_of_real_roots_counted():
    # the platform's pattern: at each of twelve scaled filter poles a fixed root and a moving one 1e-3 to 6.5e-3
    # beside it (closer, D = det T places them only to its rounding over their spacing), with a pair of complex
    # roots per degree of freedom, all mixed by U and V
    polys, want = [], []
    for j in range(12):
        r = 1.0 + 0.02 * j
        a = -2 * math.pi * 0.1 * r
        b = a * (1 + 1e-3 * (1 + j / 2))
        w = 2 * math.pi * 1.2 * r
        pc = [1.0 / (w * w), 0.2 / w, 1.0]
        polys.append(list(np.polymul([1.0, -a], [1.0, -b])))
        polys.append(pc)
        want += [a, b] + list(np.roots(pc))
    T, _, _ = _mixed(polys)
    logd = _logd(T)
    w_lo, w_hi = 2 * math.pi * 0.05, 2 * math.pi * 5.0
    got = closed_loop_roots(T, logd, _secant(logd), w_lo, w_hi)
    assert got is not None
    found = np.array([r for r, _ in got])
    assert len(found) == len(want)
    nearest = [int(np.argmin(np.abs(found - w))) for w in want]
    assert len(set(nearest)) == len(want)
    # (D places the close pairs to its rounding over their spacing: ~1e-10 here), and the error estimates say so
    assert max(abs(found[k] - w) / abs(w) for k, w in zip(nearest, want)) < 1e-8
    err = np.array([e for _, e in got])
    assert all(abs(found[k] - w) <= 3 * err[k] + 1e-14 * abs(w) for k, w in zip(nearest, want))
