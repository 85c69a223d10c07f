r"""Every root of a rational model's ``D(s)`` at once: the numeric form as a matrix polynomial, linearised.

The closed-loop search of :mod:`e2esus.analysis.modes` follows each
undamped mode and each filter pole while the losses and then the loops
switch on.  On the active platform (``active_platform``: 24 loops whose
gains reach 2e10, unity-gain frequencies near 40 Hz, plant modes at
1.2-1.6 Hz) that continuation is not robust:

* a loop of large gain moves the roots of its own degree of freedom by
  as much in the first 1e-4 of the straight path from zero gain as over
  the rest, so the steps have to shrink by six orders of magnitude at the
  start and grow again;
* the two loops of a degree of freedom (seismometer and displacement
  sensor, blended into one actuator) share their denominators, so every
  shared pole is a double root at zero gain of which one copy never moves;
  with the seismometer loops' zeros 0.3 % from the seismometer's own
  resonance, dozens of roots crowd the blend's 0.07-0.2 Hz, where the
  paths meet at branch points (a pair meeting on the real axis, two real roots leaving it) and a step
  may land on the neighbouring path: the reversibility test then rejects
  it and the step falls below its minimum (the failure reported, at
  1.176 Hz and then at the blend's 0.1 Hz pole).

The platform has no wires: its numeric form ``T_n(s)`` (the bodies'
coordinates bordered, the loops as polynomial rows) is a matrix Laurent
polynomial, row by row: the mechanical rows of degree 0-2, a loop's row
of degree 6 (its filter's denominator and numerator).  So
``D(s) = det T_n(s)`` is, up to a power of ``s``, a polynomial, and its roots are the finite eigenvalues of a linear pencil:

1. ``T_n`` is sampled at ``N`` points of a circle ``|s| = r`` (one circle
   per annulus of the band, at most 2 wide) and its Laurent coefficients in
   ``t = s / r`` are the discrete Fourier transform of the samples; the
   orders beyond 16 must vanish to 1e-9 of each entry's largest (else the
   form is not a polynomial and the method is not used);
2. each row is shifted to non-negative powers (``s^k`` times a row: extra
   roots at ``s = 0`` only, below any band), and the matrix polynomial
   ``P(t) = sum_k B_k t^k`` is linearised column by column: a column of
   degree ``c`` contributes the unknowns ``x, t x, ..., t^(c-1) x`` and
   the ``c - 1`` chain equations between them (or the rows, on ``P^T``,
   when that is smaller), a pencil whose determinant is ``det P`` up to a
   constant;
3. its finite generalised eigenvalues (QZ) are the roots of ``D``, each with
   its null vector (the first unknown of each column's chain): the starting
   points that :mod:`e2esus.analysis.closed_loop_pencil` refines by Newton's
   method on the eigenpair, polishes on ``D`` and counts by the argument
   principle.  The eigenvalues are accurate to the rounding of ``T_n`` on the
   whole circle, not at the root: in the crowd of real roots at the blend
   poles of the quad on the platform (0.077-0.1 Hz) up to 1e-2 off, as far
   as the roots are apart.

A model with wires is not rational, but well below the wires' first
violin pole their entries are analytic in a disc reaching past the band:
their Laurent coefficients on a circle inside it fall off geometrically
(``(r/R)^k``, ``R`` the nearest pole) and are below the rounding after a
dozen orders (the quad on the platform up to 25 Hz: orders -2 ... 12).
The truncated series is then a matrix polynomial to rounding on the
circle, and the same steps apply; a circle near a pole fails the check of
the middle orders, and the method is not used.

Nothing is followed, so there is no path to lose; the price is that a
root's open-loop origin is not known (the table's ``open_frequency`` is
empty).  :func:`~e2esus.analysis.modes.find_modes` uses it when the
closed-loop continuation fails.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

__all__ = ["laurent_coefficients", "pencil_eigenpairs", "pencil_roots"]

#: samples on the circle (the Laurent span of the platform's rows is 9; the rest checks the form is rational)
SAMPLES = 64
#: coefficients beyond a row's span must be below this, relative to the row's largest
RATIONAL_TOL = 1e-9
#: a coefficient below this, relative to its entry's largest on the circle, is the transform's rounding
LIVE_TOL = 1e-13


def laurent_coefficients(T_of_s, radius, samples=SAMPLES):
    """Laurent coefficients of a matrix function on the circle ``|s| = radius``, in ``t = s / radius``.

    Parameters
    ----------
    T_of_s : callable
        ``s -> (len(s), n, n)`` complex array, ``s`` in rad/s.
    radius : float
        Radius of the circle, rad/s.
    samples : int
        Points on the circle.

    Returns
    -------
    (ndarray, ndarray) or None
        ``(orders, B)``: ``B[j]`` the ``(n, n)`` coefficient of ``t**orders[j]`` (dimensionless ``t``), with
        every row's coefficients outside its span removed; ``None`` when the coefficients of the middle orders
        (which a Laurent polynomial of span well below ``samples`` does not have) exceed
        :data:`RATIONAL_TOL` of an entry's largest: the function is not a matrix Laurent polynomial.
    """
    theta = 2 * math.pi * np.arange(samples) / samples
    T = np.asarray(T_of_s(radius * np.exp(1j * theta)), dtype=complex)
    if not np.all(np.isfinite(T)):
        return None
    a = np.fft.fft(T, axis=0) / samples            # a[k] the coefficient of t^k (k >= samples/2: k - samples)
    orders = np.where(np.arange(samples) < samples // 2, np.arange(samples), np.arange(samples) - samples)
    # entry by entry: a loop's row holds its filter's denominator (~1) beside the gain times the numerator (~1e10)
    entry_max = np.max(np.abs(a), axis=0)
    entry_max[entry_max == 0] = 1.0
    rel = np.abs(a) / entry_max[None]               # (orders, rows, columns)
    quarter = samples // 4
    middle = (orders >= quarter) | (orders < -quarter)
    if np.any(rel[middle] > RATIONAL_TOL):
        return None
    a = np.where(rel > LIVE_TOL, a, 0.0)            # the rounding of the transform, ~1e-15 of the entry's largest
    keep = ~middle
    orders, a = orders[keep], a[keep]
    idx = np.argsort(orders)
    orders, a = orders[idx], a[idx]
    return orders, a


def _column_pencil(P):
    """The pencil ``(A, B)`` with ``det(A - t B) ~ det P(t)`` for ``P = [P_0, P_1, ...]`` (powers of ``t``),
    and the index of each column's ``x`` among the pencil's unknowns."""
    d, n, _ = P.shape
    scale = np.max(np.abs(P), axis=(0, 1))
    nz = np.abs(P) > 1e-14 * np.where(scale > 0, scale, 1.0)[None, None, :]
    deg = np.array([max((k for k in range(d) if nz[k, :, j].any()), default=0) for j in range(n)])
    width = np.maximum(deg, 1)
    start = np.concatenate([[0], np.cumsum(width)])
    N = int(start[-1])
    A = np.zeros((N, N), dtype=complex)
    B = np.zeros((N, N), dtype=complex)
    row = n
    for j in range(n):
        c, o = int(deg[j]), int(start[j])
        if c == 0:
            A[:n, o] = P[0, :, j]
            continue
        for k in range(c):
            A[:n, o + k] = P[k, :, j]
        B[:n, o + c - 1] = -P[c, :, j]
        for m in range(c - 1):
            B[row, o + m] = -1.0
            A[row, o + m + 1] = -1.0
            row += 1
    return A, B, start[:-1]


def _pencil_eigenpairs(T_of_s, r):
    """The finite eigenvalues (rad/s) of the linearised pencil from the coefficients on ``|s| = r``, with their
    null vectors of ``T`` (or of ``T^T``, when the smaller pencil is that of the transpose), or ``None``."""
    got = laurent_coefficients(T_of_s, r)
    if got is None:
        return None
    orders, a = got
    n = a.shape[1]
    # each row shifted to non-negative powers: its lowest order with a non-zero coefficient to t^0
    live = a != 0
    lo = np.array([orders[live[:, i, :].any(axis=1)].min() if live[:, i, :].any() else 0 for i in range(n)])
    hi = np.array([orders[live[:, i, :].any(axis=1)].max() if live[:, i, :].any() else 0 for i in range(n)])
    d = int(np.max(hi - lo)) + 1
    P = np.zeros((d, n, n), dtype=complex)
    for i in range(n):
        for j, k in enumerate(orders):
            if lo[i] <= k <= hi[i]:
                P[k - lo[i], i, :] = a[j, i, :]
    # rows and columns balanced (the gains reach 1e10 against the sensors' unit rows)
    rs = np.max(np.abs(P), axis=(0, 2))
    rs = np.where(rs > 0, rs, 1.0)
    P /= rs[None, :, None]
    cs = np.max(np.abs(P), axis=(0, 1))
    cs = np.where(cs > 0, cs, 1.0)
    P /= cs[None, None, :]
    plain, transposed = _column_pencil(P), _column_pencil(np.transpose(P, (0, 2, 1)))
    use_t = transposed[0].shape[0] < plain[0].shape[0]
    A, B, start = transposed if use_t else plain
    ab, vr = scipy.linalg.eig(A, B, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    finite = np.abs(beta) > 1e-12 * np.abs(alpha)
    # the first unknown of each column's chain is that column's x; the balancing undone
    X = vr[start][:, finite] / (rs if use_t else cs)[:, None]
    return r * alpha[finite] / beta[finite], X.T, use_t


def _pencil_eigenvalues(T_of_s, r):
    """The finite eigenvalues (rad/s) of the linearised pencil from the coefficients on ``|s| = r``, or ``None``."""
    got = _pencil_eigenpairs(T_of_s, r)
    return None if got is None else got[0]


def pencil_eigenpairs(T_of_s, w_lo, w_hi, margin=1.3, ratio=2.0):
    """The eigenvalues of :func:`pencil_roots` with their approximate null vectors.

    Parameters
    ----------
    T_of_s, w_lo, w_hi, margin, ratio
        As :func:`pencil_roots` (``w_lo``, ``w_hi`` in rad/s).

    Returns
    -------
    list of (complex, ndarray, bool) or None
        ``(s, x, transposed)``: the eigenvalue (rad/s), a vector ``x`` with ``T(s) x ~ 0`` (``T(s)^T x ~ 0``
        when ``transposed``), of the pencil of the annulus holding ``s``; ``None`` when ``T`` is not a matrix
        Laurent polynomial.
    """
    lo, hi = w_lo / margin, w_hi * margin
    k = max(1, int(math.ceil(math.log(hi / lo) / math.log(ratio))))
    edges = np.geomspace(lo, hi, k + 1)
    if laurent_coefficients(T_of_s, math.sqrt(edges[-2] * edges[-1])) is None:
        return None         # (the outermost circle first: a wire's pole below it fails there, before any QZ)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        got = _pencil_eigenpairs(T_of_s, math.sqrt(a * b))
        if got is None:
            return None
        s, X, use_t = got
        keep = (np.abs(s) >= a) & (np.abs(s) < b)
        out += [(complex(x), v, use_t) for x, v in zip(s[keep], X[keep])]
    return out


def pencil_roots(T_of_s, w_lo, w_hi, margin=1.3, ratio=2.0):
    """The roots of ``det T(s)`` with ``w_lo / margin <= |s| <= w_hi * margin``, for a matrix Laurent polynomial.

    The coefficients are exact only to the rounding of ``T`` on the circle they are taken on, so a root far
    inside or outside it is placed poorly (at 1/30 of the radius, to ~1e-3 on the platform; on the quad on
    the platform, annuli 4 wide missed 7 of the 48 roots near 0.1 Hz that the argument principle counts):
    the band is cut into annuli at most ``ratio`` wide, and each annulus's roots are those of the pencil
    from the circle through its middle.  Even so a crowd of close roots may give fewer eigenvalues than it
    holds, or two next to one root: :func:`~e2esus.analysis.closed_loop_pencil.closed_loop_roots` counts.

    Parameters
    ----------
    T_of_s : callable
        ``s -> (len(s), n, n)`` complex array (the numeric form at the Laplace points ``s``, rad/s).
    w_lo, w_hi : float
        The band, rad/s.
    margin : float
        The band widened by this factor at both ends.
    ratio : float
        The largest ratio of an annulus's outer to inner radius.

    Returns
    -------
    ndarray of complex or None
        The eigenvalues of the linearised pencils in the widened band (rad/s), approximate (to be polished
        on ``D`` itself), or ``None`` when ``T`` is not a matrix Laurent polynomial.
    """
    got = pencil_eigenpairs(T_of_s, w_lo, w_hi, margin, ratio)
    return None if got is None else np.array([s for s, _, _ in got], dtype=complex)
