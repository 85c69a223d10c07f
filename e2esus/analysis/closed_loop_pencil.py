r"""Every closed-loop root in a band at once, from the linearised numeric form, refined and counted.

:mod:`e2esus.analysis.modes` follows each open-loop root while the loops
close; where that fails and ``T_n(s)`` is a matrix polynomial on the band's
circles (:mod:`e2esus.analysis.mode_pencil`), this module finds every root
at once.  Three steps:

1. **Eigenpairs.**  The pencils of :func:`~e2esus.analysis.mode_pencil.pencil_eigenpairs`
   give each root ``s_0`` with a vector ``x_0``, ``T_n(s_0) x_0 ~ 0``.  Their
   accuracy is that of the Laurent coefficients, the rounding of ``T_n`` on
   the whole circle: in the crowd of real roots at the platform's blend
   poles (each degree of freedom's moving root next to the copy of its
   filters' pole that no gain moves, 0.07-0.18 Hz) the eigenvalues of the quad
   on the platform lie up to 1e-2 from their roots, as far as the roots are
   apart, and the complex secant on ``D = det T_n`` from them ends on a
   neighbour.
2. **Newton on the eigenpair.**  The vector tells the roots apart where
   ``det`` cannot: ``(s, x)`` is refined by Newton's method on
   ``T_n(s) x = 0``, ``v^H x = 1`` (``v = x_0``),

   .. math::

       u = T_n(s)^{-1} T_n'(s) x, \qquad s \leftarrow s - \frac{v^H x}{v^H u},
       \qquad x \leftarrow \frac{u}{v^H u},

   (``T_n'`` by the central difference over ``1e-6 |s|``: it sets the rate,
   not the fixed point), which converges to the root whose null vector
   ``x_0`` approximates, however close another root of ``det T_n`` is.
   Each root is then polished by the complex secant on ``D`` with the roots
   found within 5 % of it divided out; a root within :data:`DISTINCT` of one
   found before is the same root.  Its error estimate is the larger of the
   secant's (the last step, the spread of a restart beside it) and the
   rounding of ``D`` beside it (:func:`rounding_error`): next to the blend
   poles ``D`` holds five digits or fewer (the compiled and the reference
   ``log |D|`` differ by 1e-5 at 2e-7 of ``|s|`` from a root of the
   platform), and restarts of the secant converge to the same rounded
   point, 7e-10 from where the other path puts it.
3. **The count.**  The number of zeros of ``D`` between two circles
   ``|s| = R_1`` and ``|s| = R_2`` about the origin (the band widened by
   :data:`MARGIN`, each radius moved into the widest gap of the roots' moduli
   near it) is the winding of ``log D`` along them, sampled adaptively until
   its phase steps by less than 0.5 rad (:func:`winding_adaptive`).  It must
   equal the roots found there.  Where it is larger (two eigenpairs that
   converged to one root), the roots are grouped (single linkage at 10 %
   of ``|s|``), each group's circle counted the same way, and a group's
   missing roots are those of ``D`` with every root found divided out,
   by the argument principle (:func:`~e2esus.analysis.mode_clusters.contour_roots`)
   and the secant; a count that still differs, anywhere, is a failure.

**Band edges.**  A closed-loop root belongs to the band ``[w_lo, w_hi)`` with both edges moved down by
:data:`EDGE` (relative): ``w_lo (1 - EDGE) <= |s| < w_hi (1 - EDGE)`` (:func:`in_band`).  A root on an edge
(the platform's blend pole at exactly 0.1 Hz, computed to ``0.1 (1 +- 1e-15)``) is in the band above that
edge whichever way its last bits fall, so two bands sharing an edge share no root and miss none.
``EDGE = 1e-9`` is far above the roots' errors (~1e-13 relative) and below the spacing of any roots the
searches resolve.
"""

from __future__ import annotations

import math

import numpy as np

from .mode_clusters import contour_roots, log_at
from .mode_pencil import pencil_eigenpairs

__all__ = ["DISTINCT", "EDGE", "MARGIN", "closed_loop_roots", "in_band", "newton_eigenpair", "rounding_error",
           "winding_adaptive"]

#: the band of the pencils and of the count, widened by this factor at both ends
MARGIN = 1.3
#: two polished roots closer than this (relative) are one
DISTINCT = 1e-9
#: a root within this (relative) below a band edge is on it (and in the band above it)
EDGE = 1e-9


def in_band(s, w_lo, w_hi):
    """Whether the root ``s`` is in the band from ``w_lo`` to ``w_hi``: ``w_lo (1 - EDGE) <= |s| < w_hi (1 - EDGE)``.

    Parameters
    ----------
    s : complex
        The root, rad/s.
    w_lo, w_hi : float
        The band's edges, rad/s.

    Returns
    -------
    bool
        A root within :data:`EDGE` (relative) below an edge counts as on it, and belongs to the band above it.
    """
    return w_lo * (1 - EDGE) <= abs(s) < w_hi * (1 - EDGE)


def newton_eigenpair(T_of_s, s0, x0, transposed=False, reach=0.2, maxit=40):
    """The root of ``det T`` whose null vector ``x0`` approximates, by Newton's method on the eigenpair.

    Parameters
    ----------
    T_of_s : callable
        ``s -> (len(s), n, n)`` complex array, ``s`` in rad/s.
    s0 : complex
        Starting point, rad/s.
    x0 : ndarray
        Approximate null vector of ``T(s0)`` (of ``T(s0)^T`` when ``transposed``).
    transposed : bool
        Iterate on ``T^T`` (the same roots).
    reach : float
        The root must lie within this (relative) of ``s0``.
    maxit : int
        Iterations at most.

    Returns
    -------
    complex or None
        The root (rad/s): the iteration stops at a step below 1e-14 of ``|s|``, or once the steps stop
        shrinking below 1e-7 of it (the rounding of ``T``); ``None`` when it does not get there or leaves the
        reach.
    """
    x = np.asarray(x0, dtype=complex)
    nrm = np.linalg.norm(x)
    if not np.isfinite(nrm) or nrm == 0:
        return None
    v = x / nrm
    x = v.copy()
    s = complex(s0)
    prev = math.inf
    for _ in range(maxit):
        h = 1e-6 * abs(s)
        with np.errstate(all="ignore"):
            T3 = np.asarray(T_of_s(np.array([s, s + h, s - h])), dtype=complex)
        if transposed:
            T3 = np.transpose(T3, (0, 2, 1))
        if not np.all(np.isfinite(T3)):
            return None
        try:
            u = np.linalg.solve(T3[0], (T3[1] - T3[2]) @ x / (2 * h))
        except np.linalg.LinAlgError:
            return s          # exactly singular: on the root
        den = np.vdot(v, u)
        if den == 0 or not np.isfinite(den):
            return None
        step = np.vdot(v, x) / den
        s = s - step
        x = u / den
        if abs(s - s0) > reach * abs(s0) or not np.isfinite(s):
            return None
        rel = abs(step) / abs(s)
        if rel <= 1e-14 or (rel < 1e-7 and rel > 0.5 * prev):
            return s
        prev = rel
    return s if prev < 1e-7 else None


def winding_adaptive(logd, centre, radius, samples=512, max_samples=1 << 17, max_step=0.5):
    """The number of zeros of ``D`` inside ``|s - centre| = radius`` (rad/s), or ``None``.

    ``log D`` is sampled on the circle and every interval over which its phase steps by more than
    ``max_step`` rad (or its modulus by more than a factor ``e``) is halved, until none does; the winding is
    the sum of the steps over ``2 pi``.  ``None`` when ``log D`` is not finite on the circle, the samples would
    exceed ``max_samples``, or the sum is not a whole number to 0.05.

    Parameters
    ----------
    logd : callable
        ``s -> log D(s)`` (complex, rad/s).
    centre : complex
        Centre, rad/s.
    radius : float
        Radius, rad/s.
    samples : int
        Initial samples.
    max_samples : int
        Samples at most.
    max_step : float
        The largest accepted phase step between neighbours, rad.

    Returns
    -------
    int or None
    """
    theta = list(2 * math.pi * np.arange(samples + 1) / samples)

    def at(t):
        return log_at(logd, centre + radius * np.exp(1j * np.asarray(t, dtype=float)))

    vals = list(at(theta[:-1]))
    vals.append(vals[0])
    if not all(np.isfinite(v) for v in vals):
        return None
    while True:
        L = np.array(vals)
        dph = np.angle(np.exp(1j * np.diff(L.imag)))
        dmod = np.abs(np.diff(L.real))
        bad = np.nonzero((np.abs(dph) > max_step) | (dmod > 1.0))[0]
        if len(bad) == 0:
            wind = float(np.sum(dph)) / (2 * math.pi)
            return int(round(wind)) if abs(wind - round(wind)) < 0.05 else None
        if len(theta) + len(bad) > max_samples:
            return None
        new_t = [0.5 * (theta[i] + theta[i + 1]) for i in bad]
        new_v = at(new_t)
        if not np.all(np.isfinite(new_v)):
            return None
        order = np.argsort(np.concatenate([theta, new_t]), kind="stable")
        theta = list(np.concatenate([theta, new_t])[order])
        vals = list(np.concatenate([vals, new_v])[order])


def rounding_error(logd, r, rel=1e-7, samples=16, mult=1):
    """The error of a root ``r`` (rad/s) of ``D`` from the rounding of ``log D`` beside it, rad/s.

    On the circle ``|s - r| = rho`` (``rho = rel |r|``, no other root nearby) ``log D(s) - mult log(s - r)`` is
    analytic (``mult``: the multiplicity of the root, a degenerate group's members within rounding of it), so its Fourier coefficients of negative order vanish; what they hold is the rounding of
    ``log D`` (relative, of ``D``).  A rounding of ``delta`` at each of the ``N`` samples, uncorrelated, gives
    each coefficient a variance ``delta^2 / N``, so ``delta = sqrt(N mean |c_k|^2)`` over the negative
    orders.  An absolute rounding ``delta |D| = delta |D'| rho`` of ``D`` moves its root by ``delta rho``: the
    estimate, independent of ``rho`` while ``delta`` is above the transform's own rounding.  (On the
    platform.s root at 0.15765 Hz: 1.9e-12 relative on the compiled kernel, 1.0e-9 on the numpy
    evaluators, whose roots differ by 7.1e-10.)

    Parameters
    ----------
    logd : callable
        ``s -> log D(s)`` (complex, rad/s).
    r : complex
        The root, rad/s.
    rel : float
        ``rho / |r|``.
    samples : int
        Points on the circle.
    mult : int
        Multiplicity of the root.

    Returns
    -------
    float
        ``delta rho`` (rad/s); ``inf`` where ``log D`` is not finite on the circle.
    """
    rho = rel * abs(r)
    theta = 2 * math.pi * np.arange(samples) / samples
    e = np.exp(1j * theta)
    g = log_at(logd, r + rho * e) - mult * np.log(rho * e)
    if not np.all(np.isfinite(g)):
        return math.inf
    g = g.real + 1j * np.unwrap(g.imag)
    c = np.fft.fft(g) / samples
    neg = c[samples // 2 + 1:]                       # orders -(N/2 - 1) ... -1
    return math.sqrt(samples * float(np.mean(np.abs(neg) ** 2))) * rho


def gap_radius(mods, lo, hi):
    """A radius in the middle of the widest gap (in ``log``) of the moduli ``mods`` between ``lo`` and ``hi``.

    Parameters
    ----------
    mods : iterable of float
        Moduli of roots, rad/s.
    lo, hi : float
        The interval searched, rad/s.

    Returns
    -------
    float
        The geometric mean of the two moduli (or interval ends) around the widest gap, rad/s.
    """
    inner = sorted([lo] + [m for m in mods if lo < m < hi] + [hi])
    k = int(np.argmax(np.diff(np.log(inner))))
    return math.sqrt(inner[k] * inner[k + 1])


def _groups(roots, link=0.1):
    """Single-linkage groups of ``roots`` (rad/s): members closer than ``link`` of ``|s|``."""
    todo = sorted(roots, key=lambda z: (abs(z), z.imag))
    groups = []
    for z in todo:
        hit = [g for g in groups if any(abs(z - y) < link * abs(z) for y in g)]
        merged = [z] + [y for g in hit for y in g]
        groups = [g for g in groups if not any(g is h for h in hit)] + [merged]
    return groups


def _divided(logd, divided):
    """``s -> logd(s, divided)``, with ``logd.many`` (arrays of points) carried over where ``logd`` has it."""
    def one(z):
        return logd(z, divided)

    many = getattr(logd, "many", None)
    if many is not None:
        one.many = lambda z: many(z, divided)
    return one


def closed_loop_roots(T_of_s, logd, polish, w_lo, w_hi, margin=MARGIN):
    """Every root of ``D`` with ``w_lo / margin <= |s| <= w_hi * margin``, counted, when ``T`` is a matrix polynomial.

    Parameters
    ----------
    T_of_s : callable
        ``s -> (len(s), n, n)`` complex array: the numeric form at the Laplace points ``s`` (rad/s).
    logd : callable
        ``(s, divided) -> log D(s)`` with the roots ``divided`` (rad/s) divided out; its attribute ``many``,
        where it has one, is the same on an array of points (the circles' samples evaluated at once).
    polish : callable
        ``(s0, divided) -> (s, error)`` or ``None``: the root of ``D`` (the roots ``divided`` divided out) that
        the secant from ``s0`` converges to, and its error estimate, rad/s.
    w_lo, w_hi : float
        The band, rad/s.
    margin : float
        The band widened by this factor at both ends (the pencils' and the count's).

    Returns
    -------
    list of (complex, float) or None
        Every root (rad/s, both members of a pair of the real form) with its error estimate (rad/s), in the
        widened band; ``None`` when ``T`` is not a matrix polynomial there or the roots found are not what the
        argument principle counts.
    """
    pairs = pencil_eigenpairs(T_of_s, w_lo, w_hi, margin=margin)
    if pairs is None:
        return None
    found = []          # [(root, error)]

    def add(s0, divided=None, reach=1e-4):
        near = [r for r, _ in found if abs(r - s0) < 0.05 * abs(s0)] if divided is None else divided
        got = polish(s0, near)
        if got is None:
            return False
        r, err = got
        if not np.isfinite(r) or abs(r - s0) > reach * abs(s0) \
                or any(abs(r - q) <= DISTINCT * abs(r) for q, _ in found):
            return False
        found.append((complex(r), float(err)))
        return True

    for s0, x0, transposed in sorted(pairs, key=lambda p: abs(p[0])):
        s = newton_eigenpair(T_of_s, s0, x0, transposed)
        if s is not None:
            add(s)

    lo, hi = w_lo / margin, w_hi * margin
    for _ in range(3):
        mods = [abs(r) for r, _ in found]
        r1, r2 = gap_radius(mods, lo, lo * 1.15), gap_radius(mods, hi / 1.15, hi)
        n1 = winding_adaptive(_divided(logd, ()), 0.0, r1)
        n2 = winding_adaptive(_divided(logd, ()), 0.0, r2)
        if n1 is None or n2 is None:
            return None
        inside = [r for r, _ in found if r1 < abs(r) < r2]
        if n2 - n1 == len(inside):
            # the secant's own estimate, or the rounding of D beside the root, whichever is larger
            return [(r, max(e, rounding_error(_divided(logd, ()), r))) for r, e in found if r1 < abs(r) < r2]
        if n2 - n1 < len(inside):
            return None
        # missing roots: the groups whose count exceeds the roots found in them
        progress = False
        for g in _groups(inside):
            c = 0.5 * (min(z.real for z in g) + max(z.real for z in g)) \
                + 0.5j * (min(z.imag for z in g) + max(z.imag for z in g))
            rad = max(abs(z - c) for z in g) + 0.03 * abs(c)
            dist = sorted(abs(abs(r - c) - rad) for r, _ in found)
            if dist and dist[0] < 1e-3 * rad:
                rad *= 1.01
            count = winding_adaptive(_divided(logd, ()), c, rad)
            if count is None:
                continue
            have = [r for r, _ in found if abs(r - c) < rad]
            k = count - len(have)
            if k <= 0:
                continue
            every = [r for r, _ in found]
            got = contour_roots(_divided(logd, every), c, rad, k)
            if got is None:
                continue
            for z in got[0]:
                progress |= add(complex(z), [r for r, _ in found], reach=0.5 * rad / abs(complex(z)))
        if not progress:
            return None
    return None
