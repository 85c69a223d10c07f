r"""Near-degenerate damped roots resolved together: the roots of ``D`` inside a circle, from its log on the circle.

The damped and closed-loop searches of :mod:`e2esus.analysis.modes` follow
every undamped mode, one at a time, while the losses and the loop gains
switch on.  A group of modes closer than the losses move them (the violin
modes of four equal wires between the same bodies: a double root and two
single ones within 2e-8 of each other, moved by 6e-10 in frequency but by
5e-6 in damping) cannot be followed that way: a secant started from one
member converges to whichever member, or, on ``D^(1/m)`` of a double one
next to two single ones, to a point between them.  The two paths of the
finder then disagreed on the group (one line x4 against x2 + x1 + x1), and
the double member's error estimate was 1.9e-7 relative.  So every group of
roots closer than :data:`GROUP` is solved again, at the final parameters,
by the argument principle.

**Power sums from the log.**  On a circle ``s = c + r e^{i theta}`` that
holds the ``n`` zeros ``a_j`` of ``D`` (``D`` has no poles: the wires'
poles are divided out) and no other,

.. math::

    \log D(s) = \log g(s) + n \log r + i n \theta
                - \sum_{k \ge 1} \frac{q_k}{k} e^{-i k \theta},
    \qquad q_k = \sum_j b_j^k, \quad b_j = (a_j - c) / r,

with ``g`` analytic and without zeros in the disc, so that it contributes
only non-negative Fourier orders.  The phase of ``log D``, unwrapped
around the circle, winds ``n`` times (the count, checked against the
group's total multiplicity); with the winding removed, the Fourier
coefficients of order ``-k`` give ``q_k = -k c_{-k}``.  Newton's
identities turn ``q_1 ... q_n`` into the monic polynomial whose roots are
the ``b_j``.  The radius is the smallest of a ladder of radii (from the
group's spread, in steps of 3, up to a third of the distance to the
nearest root outside it) at which the count is ``n`` (1.5 times it when a
root lies beyond 0.8 of it: the power sums of orders above ``n``, the
consistency check, fall off as ``|b|^k``).

**Accuracy.**  With ``log D`` known to an absolute ``delta`` on the
circle, a simple root moves by ``~ r delta / |p'(b)|`` and a root of
multiplicity ``m`` splits by ``~ r delta^(1/m)``.  Roots closer than
``MERGE r sqrt(delta)`` are one root of the summed multiplicity.  On the
compiled kernel ``delta`` is ~1e-7 next to the thermal quad's group of
four fibre modes at 503.74 Hz (a double root 2.3e-9 below a single one,
2.1e-8 below the other; radius 2e-8 of ``|s|``): the double root comes
out split by 1e-3 of the radius, 2e-11 of ``|s|``, the distinct members
0.1 and 0.6 of the radius apart, and the threshold is 6e-3 of it.  Each root is
then polished by the complex secant on ``D^(1/m)`` with the group's other
roots divided out; its error estimate is the secant's last step and the
spread of restarts beside it.

**Resolution.**  Damped roots closer than :data:`RESOLVE` (1e-9 of
``|s|``) are listed as one line of their summed multiplicity, its spread
in the error estimate.  That is 1e-4 of the bandwidth of a mode of Q 1e5,
physically one line; and the damped searches resolve roots only to
~1e-10 (the thermal quad's four fibre modes at 429.52 Hz lie within
4e-10 of each other, and the contour places them with misfits of 1e-5),
so a finer line would depend on the path and the band.
"""

import math

import numpy as np

__all__ = ["GROUP", "MERGE", "RESOLVE", "contour_roots", "log_at", "refine_groups"]

#: roots closer than this (relative) are solved together
GROUP = 1e-7
#: damped roots closer than this (relative) are one line of their summed multiplicity: 1e-4 of the
#: bandwidth of a mode of Q 1e5, and above the damped searches' resolution in the shipped models (~1e-10)
RESOLVE = 1e-9
#: roots of the contour's polynomial closer than this times ``radius * sqrt(noise)`` are one root
MERGE = 10.0
#: samples on the circle (doubled up to :data:`MAX_SAMPLES` while the winding is not an integer)
SAMPLES = 256
MAX_SAMPLES = 1024


def log_at(logd, s):
    """``logd`` at each of the points ``s`` (complex array): through ``logd.many`` (a vectorised form, e.g.
    :func:`~e2esus.analysis.mode_damped.log_det_many`) where the callable has one, else point by point."""
    many = getattr(logd, "many", None)
    if many is not None:
        return np.asarray(many(np.asarray(s, dtype=complex)), dtype=complex)
    return np.array([complex(logd(complex(x))) for x in s], dtype=complex)


def _winding_and_log(logd, centre, radius, samples):
    theta = 2 * math.pi * np.arange(samples) / samples
    s = centre + radius * np.exp(1j * theta)
    L = log_at(logd, s)
    if not np.all(np.isfinite(L)):
        return None, None
    phase = np.unwrap(np.concatenate([L.imag, L.imag[:1]]))
    wind = (phase[-1] - phase[0]) / (2 * math.pi)
    return wind, (L.real, phase[:-1], theta)


def winding(logd, centre, radius, samples=SAMPLES):
    """The number of zeros of ``D`` inside the circle ``|s - centre| = radius`` (rad/s), or ``None``.

    ``None`` when ``log D`` is not finite on the circle or its phase, sampled at up to
    :data:`MAX_SAMPLES` points, does not wind by a whole number of turns.
    """
    while samples <= MAX_SAMPLES:
        wind, _ = _winding_and_log(logd, centre, radius, samples)
        if wind is None:
            return None
        if abs(wind - round(wind)) < 0.02:
            return int(round(wind))
        samples *= 2
    return None


def contour_roots(logd, centre, radius, n, samples=SAMPLES):
    """The ``n`` zeros of ``D`` inside ``|s - centre| = radius`` from ``log D`` on the circle.

    Parameters
    ----------
    logd : callable
        ``s -> log D(s)``, complex ``s`` in rad/s; ``D`` analytic without poles in the disc.
    centre : complex
        Centre of the circle, rad/s.
    radius : float
        Radius, rad/s.
    n : int
        Number of zeros expected inside (the winding is checked against it).
    samples : int
        Points on the circle (doubled while the phase's winding is not a whole number).

    Returns
    -------
    (ndarray of complex, float) or None
        The zeros (rad/s), a multiple one as several close ones, and the noise of the power sums (the
        largest misfit of those of orders ``n+1 ... n+3`` to the roots, or the Fourier coefficients of
        ``log D`` of the middle orders, which only its rounding makes; relative to 1, the scale of the
        power sums of roots on the circle).  ``None`` if the winding is not ``n`` or that misfit exceeds
        1e-5.
    """
    while samples <= MAX_SAMPLES:
        wind, data = _winding_and_log(logd, centre, radius, samples)
        if wind is None:
            return None
        if abs(wind - round(wind)) < 0.02:
            break
        samples *= 2
    else:
        return None
    if int(round(wind)) != n:
        return None
    logabs, phase, theta = data
    F = logabs + 1j * (phase - n * theta)
    c = np.fft.fft(F) / samples
    kmax = n + 3
    q = np.array([-k * c[samples - k] for k in range(1, kmax + 1)])
    e = [1.0 + 0j]
    for k in range(1, n + 1):
        e.append(sum((-1) ** (i - 1) * e[k - i] * q[i - 1] for i in range(1, k + 1)) / k)
    poly = [((-1) ** k) * e[k] for k in range(n + 1)]
    b = np.roots(poly) if n > 0 else np.array([], dtype=complex)
    misfit = max([abs(np.sum(b ** k) - q[k - 1]) for k in range(n + 1, kmax + 1)] + [0.0])
    if misfit > 1e-5:
        return None
    noise = max(misfit, float(np.max(np.abs(c[samples // 4: 3 * samples // 4]))))
    return centre + radius * b, noise


def _merge(points, tol):
    groups = []
    for p in points:
        for g in groups:
            if abs(p - np.mean(g)) <= tol:
                g.append(p)
                break
        else:
            groups.append([p])
    return [(complex(np.mean(g)), len(g)) for g in groups]


def _groups(roots, skip, rel=GROUP):
    """The roots not in ``skip`` in runs of neighbours closer than ``rel |s|`` (single linkage, by ``|s|``)."""
    order = sorted((r for r in roots if r[0] not in skip), key=lambda t: abs(t[0]))
    out = []
    for s, m in order:
        if out and abs(s - out[-1][-1][0]) <= rel * abs(s):
            out[-1].append((s, m))
        else:
            out.append([(s, m)])
    return out


def refine_groups(roots, errors, logd, secant, skip=()):
    """Every group of roots closer than :data:`GROUP` solved together; returns the new roots and what changed.

    Parameters
    ----------
    roots : list of (complex, int)
        Roots (rad/s, upper half plane) with their multiplicity, as the searches found them.
    errors : dict
        ``{root: error estimate, rad/s}`` of those roots.
    logd : callable
        ``s -> log D(s)`` at the final parameters.
    secant : callable
        ``(s0, mult, deflate) -> (s, converged, last step rad/s)``: the polish, on ``D^(1/mult)`` with the
        roots ``deflate`` (``[(root, mult)]``) divided out.
    skip : iterable of complex
        Roots that are not zeros of ``D`` (modes at a wire's pole): left as they are.

    Returns
    -------
    (list of (complex, int), dict)
        The roots, and ``{new root: (old root it replaces, error rad/s)}`` for those of refined groups.
    """
    skip = set(skip)
    groups = _groups(roots, skip)
    others = [r for r in roots if r[0] in skip]
    flat = sorted((abs(s), s) for s, _ in roots)
    out, changed = list(others), {}
    for g in groups:
        n = sum(m for _, m in g)
        if n < 2:
            out += g
            continue
        res = _solve_group(g, n, flat, errors, logd, secant)
        if res is None:
            out += g
            continue
        for s_new, m_new, err in res:
            old = min(g, key=lambda t: abs(t[0] - s_new))[0]
            out.append((s_new, m_new))
            changed[s_new] = (old, err)
    return _resolve(out, skip, errors, changed)


def _resolve(roots, skip, errors, changed):
    """Roots closer than :data:`RESOLVE` merged into one of the summed multiplicity (single linkage, in order
    of ``|s|``); its error estimate holds the spread."""
    keep = [r for r in roots if r[0] in skip]
    for run in _groups(roots, skip, RESOLVE):
        if len(run) == 1:
            keep.append(run[0])
            continue
        n = sum(m for _, m in run)
        s_new = complex(sum(s * m for s, m in run) / n)
        err = max([abs(s - s_new) for s, _ in run]
                  + [changed[s][1] if s in changed else errors.get(s, 0.0) for s, _ in run])
        old = changed[run[0][0]][0] if run[0][0] in changed else run[0][0]
        for s, _ in run:
            changed.pop(s, None)
        keep.append((s_new, n))
        changed[s_new] = (old, err)
    return keep, changed


def _solve_group(g, n, flat, errors, logd, secant):
    pts = np.array([s for s, _ in g])
    wts = np.array([m for _, m in g], dtype=float)
    centre = complex(np.sum(pts * wts) / np.sum(wts))
    scale = abs(centre)
    spread = max(float(np.max(np.abs(pts - centre))), 1e-11 * scale)
    members = set(complex(s) for s, _ in g)
    gap = min([abs(s - centre) for _, s in flat if complex(s) not in members] + [abs(centre.imag)])
    r_top = gap / 3
    r = 1.5 * spread
    found = None
    while r <= r_top:
        w = winding(logd, centre, r)
        if w == n:
            found = r
            break
        if w is not None and w > n:
            return None
        r *= 3
    if found is None:
        return None
    R = found
    got = contour_roots(logd, centre, R, n)
    if got is not None and np.max(np.abs(got[0] - centre)) > 0.8 * R and 1.5 * R <= r_top:
        R *= 1.5            # (roots next to the circle: their power sums fall off slowly)
        got = contour_roots(logd, centre, R, n)
    if got is None:
        return None
    zs, noise = got
    # a root of multiplicity 2 comes out split by ~ R sqrt(noise); distinct roots closer than ten times that are
    # not resolved and are one root
    merged = _merge(list(zs), MERGE * R * math.sqrt(max(noise, 1e-16)))
    res = []
    for i, (z, m) in enumerate(merged):
        rest = [(q, k) for j, (q, k) in enumerate(merged) if j != i]
        s, ok, last = secant(z, m, rest)
        near = min([abs(z - q) for q, _ in rest] + [R])
        if not ok or abs(s - z) > 0.25 * near:
            return None
        again, ok2, _ = secant(s * (1 + 1e-9), m, rest)
        noise_s = abs(again - s) if ok2 else near
        # (a root of multiplicity m is no better known than the rounding of D allows: R noise^(1/m))
        floor = R * max(noise, 1e-16) ** (1.0 / m) if m > 1 else 0.0
        res.append((s, m, max(last, noise_s, floor, np.finfo(float).eps * abs(s))))
    return res
