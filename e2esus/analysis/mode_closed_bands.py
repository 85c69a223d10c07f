"""Closed-loop roots band by band: the matrix pencil, the split below the wires' poles, the roots the
continuation missed (argument principle, ring by ring) and the band's count.

The shared-denominator loops' fixed factors are divided out of the determinant here.  The derivation is in
``docs/modes.md`` and :mod:`e2esus.analysis.closed_loop_pencil`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from .closed_loop_pencil import EDGE, closed_loop_roots, gap_radius, in_band, winding_adaptive
from .mode_clusters import contour_roots
from .mode_damped import log_det, log_det_many, secant

__all__ = ["check_band_count", "missing_roots", "ring_discs", "pencil_below_poles", "pencil_roots", "shared_denominators",
           "shared_loops"]


def shared_denominators(model, values):
    """Whether two of ``model``'s loops drive one actuator through filters with the same poles (to 1e-12).

    Their pair's ``det`` holds one copy of those poles that no gain moves, next to the one that moves (a
    blended seismometer and displacement sensor: the active platform, docs/modes.md).
    """
    return bool(shared_loops(model, values))


def shared_loops(model, values):
    """The loops (in ``model.control.loops``' order) whose filter has the poles (to 1e-12) of an earlier loop
    into the same actuator: ``D`` holds their denominators as exact factors at every gain (docs/modes.md)."""
    def same(p, q):
        rest = list(q)
        for z in p:
            k = next((i for i, y in enumerate(rest) if abs(z - y) <= 1e-12 * max(abs(z), 1e-300)), None)
            if k is None:
                return False
            rest.pop(k)
        return not rest

    by_actuator, out = {}, []
    for ln, lp in model.control.loops.items():
        poles = lp.filter.pole_values(values)
        if poles and any(same(poles, other) for other in by_actuator.get(lp.actuator, [])):
            out.append(ln)
            continue
        by_actuator.setdefault(lp.actuator, []).append(poles)
    return out


def _deflated_logD(prob, z, divided):
    """``log D(z)`` with the simple roots ``divided`` (rad/s) divided out: at a point, or at each of an array of
    points (:func:`~e2esus.analysis.mode_damped.log_det_many`)."""
    prob.deflate_roots = [(r, 1) for r in divided]
    try:
        return log_det(prob, z) if np.ndim(z) == 0 else log_det_many(prob, z)
    finally:
        prob.deflate_roots = []


def _deflated_secant(prob, s0, divided):
    """The secant on ``D`` from ``s0`` (rad/s) with the roots ``divided`` divided out: ``(root, error)`` or ``None``.

    The error is the last step, or the rounding of ``D`` near the root (the secant once more from beside it),
    whichever is larger.
    """
    prob.deflate_roots = [(r, 1) for r in divided]
    try:
        r, ok = secant(prob, s0, tol=1e-13, maxit=400)
        if not ok or not np.isfinite(r):
            return None
        steps = []
        again, ok2 = secant(prob, r * (1 + 1e-9), steps=steps, tol=1e-13, maxit=400)
    finally:
        prob.deflate_roots = []
    noise = abs(again - r) if ok2 else 1e-9 * abs(r)
    return complex(r), max(steps[0] if steps else abs(r) * 1e-13, noise)


def pencil_roots(prob, w_lo, w_hi, split=False):
    """The closed-loop roots of a model whose numeric form is a matrix polynomial on the band, all at once.

    Used when the continuation of :func:`~e2esus.analysis.mode_closed_loop.closed_loop_mode_roots` fails (its docstring says why on the active
    platform): :func:`~e2esus.analysis.closed_loop_pencil.closed_loop_roots` on ``D`` (this model's
    :func:`~e2esus.analysis.mode_damped.log_det`, polished by :func:`~e2esus.analysis.mode_damped.secant`).  A root is kept once, in the upper half plane (of a pair
    ``s``, ``conj(s)`` of the real form; with a loss angle the lower member of a pair is the upper's image to
    ``O(phi)`` and is dropped, a root near the real axis without such an image is kept), if it is in the band
    (:func:`~e2esus.analysis.closed_loop_pencil.in_band`).

    With ``split``, the band's top is moved down into the widest gap (in ``log``) of the moduli of the roots
    found within 15 % below ``w_hi``, and returned with the roots.

    Returns
    -------
    (list of (complex, int), dict, dict) or None
        As :func:`~e2esus.analysis.mode_closed_loop.closed_loop_mode_roots` (no open-loop origins), or ``None`` when the numeric form is not a
        matrix polynomial or the roots found are not those the argument principle counts; with ``split``,
        the band's new top (rad/s) as a fourth member.
    """
    def logd(z, divided):
        return _deflated_logD(prob, z, divided)

    logd.many = logd

    def polish(s0, divided):
        return _deflated_secant(prob, s0, divided)

    found = closed_loop_roots(lambda x: prob.numeric_matrices(x)["T"], logd, polish, w_lo, w_hi)
    if found is None:
        return None
    error = dict(found)
    upper = [r for r in error if r.imag > 0]
    keep = list(upper)
    for r in error:
        if r.imag <= 0 and not any(abs(r.conjugate() - u) < 0.5 * abs(r.imag) for u in upper):
            keep.append(r)
    if split:
        w_hi = gap_radius([abs(r) for r in error], w_hi / 1.15, w_hi)
    roots, meta = [], {}
    for r in sorted(keep, key=abs):
        s = r.conjugate() if r.imag < 0 else r
        if in_band(s, w_lo, w_hi):
            roots.append((s, 1))
            meta[s] = (error[r], "pencil", None, 0)
    return (roots, {}, meta, w_hi) if split else (roots, {}, meta)


def pencil_below_poles(prob, w_lo, w_hi, poles):
    """Every closed-loop root at once below a band's first pole of the wires' entries, and where to split.

    The numeric form is a matrix polynomial to rounding on circles well inside the first pole ``w_p``
    (:mod:`~e2esus.analysis.mode_pencil`): :func:`pencil_roots` is tried on ``[w_lo, w_p / 2^k)``,
    ``k = 2, 3, 4, 5``, the first that applies and counts.  The split is then moved into the widest gap
    (in ``log``) of the roots' moduli in the top 15 % of that band (every root there is found and counted,
    the count's circles lying outside it), so that no root lies near it.

    Parameters
    ----------
    prob : Problem
        The closed loop at its parameters.
    w_lo, w_hi : float
        The band, rad/s.
    poles : list of float
        The poles of the wires' entries in the band, rad/s.

    Returns
    -------
    (list of (complex, int), dict, dict, float) or None
        The roots below the split as :func:`pencil_roots` and the split (rad/s); ``None`` when
        the band has no pole or no such band applies.
    """
    if not poles:
        return None
    first = min(poles)
    for k in (2, 3, 4, 5):
        top = first / 2 ** k
        if not 4 * w_lo < top < w_hi:
            continue
        got = pencil_roots(prob, w_lo, top, split=True)
        if got is not None:
            return got
    return None


def ring_discs(a, b):
    """Discs covering the ring ``a <= |s| <= b``: their radius ``rho = 0.75 (b - a)`` and their centres, on the
    circle ``|s| = sqrt(a b)``, as many as that every point of the ring is within ``rho`` of one.

    A point at radius ``r`` midway (in angle ``D/2``) between two centres at radius ``m`` is at the distance
    ``sqrt(m^2 + r^2 - 2 m r cos(D/2))`` from them; it must be at most ``rho`` at both edges ``r = a, b``
    (the outer edge binds: centres 1.1 widths apart along the middle circle, as before, left slivers of a
    ring of ratio 1.2 next to its outer edge uncovered).  The spacing is then shrunk by 2 % for margin.

    Parameters
    ----------
    a, b : float
        The ring's radii, ``0 < a < b``, rad/s.

    Returns
    -------
    (float, numpy.ndarray)
        ``rho`` (rad/s) and the complex centres (rad/s).
    """
    mid, rho = math.sqrt(a * b), 0.75 * (b - a)
    cos_half = max((mid**2 + r**2 - rho**2) / (2 * mid * r) for r in (a, b))
    step = 0.98 * 2 * math.acos(min(1.0, cos_half))
    n_disc = max(3, int(math.ceil(2 * math.pi / step)))
    return rho, mid * np.exp(2j * math.pi * np.arange(n_disc) / n_disc)


def missing_roots(prob, roots, meta, w_lo, w_hi, ratio=1.2):
    """The roots of ``D`` in ``[w_lo, w_hi)`` (rad/s) that the continuation did not reach, by the argument principle.

    A path may stop (on the quad on the platform each seismometer loop's lead pole, 120-146 Hz, moves to the
    negative real axis at 23-25 Hz, next to the others'), and roots carried into the band from below the
    seeds are never followed (the platform's closed-loop rigid-body modes).  With the roots found divided
    out of ``D`` of ``prob`` (the shared denominators divided out: the roots followed, and their images
    below the real axis, each polished by the secant from the conjugate; not the modes at the wires' poles,
    which are no zeros of ``D``), the winding of the quotient along a circle ``|s| = R`` is the number of
    roots missing inside it (:func:`~e2esus.analysis.closed_loop_pencil.winding_adaptive`).  The band is cut
    into rings of ratio ``ratio``; a ring that misses roots is covered by discs (:func:`ring_discs`), each disc's missing roots found from the quotient
    (:func:`~e2esus.analysis.mode_clusters.contour_roots`) and polished by the secant.  The band's count
    (:func:`check_band_count`) then checks the whole.

    Returns
    -------
    list of (complex, int)
        The new roots (upper half plane and real axis), recorded in ``meta`` with their error estimates
        (rad/s).
    """
    known = []
    for r, m in roots:
        if meta.get(r, (0.0, "double"))[1] == "damped pole":
            # its merged members (roots beside the pole within the finder's resolution) are zeros of D: at
            # the pole and its image, to that resolution (D is not evaluated at the pole itself)
            known += [r, r.conjugate()] * merged_zeros(r, m, meta)
            continue
        known += [r] * m
        if abs(r.imag) > 1e-9 * abs(r):
            img, ok = secant(prob, r.conjugate(), tol=1e-13, maxit=200)
            known += [img if ok and abs(img - r.conjugate()) < 1e-6 * abs(r) else r.conjugate()] * m

    def logq(z):
        return _deflated_logD(prob, z, known)

    logq.many = logq

    def polish(z):
        return _deflated_secant(prob, complex(z), known)

    new = []
    k = max(1, int(math.ceil(math.log(w_hi / w_lo) / math.log(ratio))))
    edges = np.geomspace(w_lo * (1 - EDGE), w_hi * (1 - EDGE), k + 1)
    inner = winding_adaptive(logq, 0.0, edges[0])
    for a, b in zip(edges[:-1], edges[1:]):
        outer = winding_adaptive(logq, 0.0, b)
        # a ring whose circles' windings did not converge is searched disc by disc all the same (each disc's
        # count is its own); the band's count then says whether anything is still missing
        if inner is None or outer is None or outer - inner > 0:
            rho, centres = ring_discs(a, b)
            for c in centres:
                count = winding_adaptive(logq, c, rho)
                if not count or count < 0:
                    continue
                got = contour_roots(logq, c, rho, count)
                if got is None:
                    continue
                for z in got[0]:
                    hit = polish(z)
                    if hit is None or abs(hit[0] - z) > 0.5 * rho \
                            or any(abs(hit[0] - q) <= 1e-9 * abs(hit[0]) for q in known):
                        continue
                    r, err = hit
                    known.append(r)
                    if r.imag < -1e-9 * abs(r):
                        continue        # a lower member: its upper image is found (or was) on its own
                    s = complex(r.real, 0.0) if abs(r.imag) <= 1e-9 * abs(r) else r
                    new.append(s)
                    meta[s] = (err, "double", None, 0)
            # the ring again, with what was found divided out
            outer = winding_adaptive(logq, 0.0, b)
        inner = outer
    return [(s, 1) for s in new]


def merged_zeros(s, mult, meta):
    """How many of the ``mult`` modes of the damped-pole line ``s`` are zeros of ``D``: the roots beside the
    pole merged into its line (within the finder's resolution, ``MERGE_MAX``), not the modes exactly at it
    (``meta[s][3]``), which the wires' factors remove from ``D``.  On the quad on the platform the w3
    wires' second violin pole (844.6 Hz) has two modes at it and two 5e-11 and 1.7e-10 above it, one line
    of four."""
    return mult - int(meta[s][3])


def check_band_count(model, prob, roots, meta, w_lo, w_hi):
    """Check the continuation's roots in ``[w_lo, w_hi)`` (rad/s) against the argument principle.

    The zeros of ``D`` (:func:`~e2esus.analysis.mode_damped.log_det`) between the circles ``|s| = w_lo (1 - EDGE)`` and ``w_hi (1 - EDGE)``
    are the windings of ``log D`` along them
    (:func:`~e2esus.analysis.closed_loop_pencil.winding_adaptive`); a root off the real axis (relative
    imaginary part above 1e-9) stands for itself and its lower image, a real one for itself, each with its
    multiplicity; the modes at a pole of the wires' entries are not zeros of ``D``.  A difference is a
    :class:`~e2esus.errors.ModelError`.
    """
    def logd(z):
        return log_det(prob, z)

    logd.many = lambda z: log_det_many(prob, z)
    counts = [winding_adaptive(logd, 0.0, w * (1 - EDGE)) for w in (w_lo, w_hi)]
    if None in counts:
        raise ModelError(model.source, "modes", f"the count of closed-loop roots between "
                         f"{w_lo / (2 * math.pi):.6g} and {w_hi / (2 * math.pi):.6g} Hz did not converge")
    want = counts[1] - counts[0]
    have = sum((m if meta.get(s, (0.0, "double"))[1] != "damped pole" else merged_zeros(s, m, meta))
               * (1 if abs(s.imag) <= 1e-9 * abs(s) else 2) for s, m in roots)
    if want != have:
        at_poles = sum(m - merged_zeros(s, m, meta) for s, m in roots
                       if meta.get(s, (0.0, "double"))[1] == "damped pole")
        raise ModelError(model.source, "modes", f"{have} closed-loop roots found between "
                         f"{w_lo / (2 * math.pi):.6g} and {w_hi / (2 * math.pi):.6g} Hz (with their images "
                         f"below the real axis; {at_poles} modes at the wires' poles left out), where the "
                         f"argument principle counts {want}")
