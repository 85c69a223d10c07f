"""The undamped search of the mode finder: the roots of ``det T(i omega)`` on the imaginary axis.

Bracketing by the inertia counts of the factorisation of ``T`` (the compiled path's
:func:`~e2esus.analysis.mode_search.undamped_on_inertia`, or 30-digit counts on the reference path), a cut of
half-width :data:`GUARD` around every pole of the wires' entries, the modes exactly at such a pole from the
bordered null space, and a polish of each bracket's root.  The derivation is in :mod:`e2esus.analysis.modes`.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from ..errors import ModelError
from .mode_precision import RootInfo, det_error, merge_degenerate, root_error
from .mode_problem import Problem, problem_data, rational_poles
from .mode_search import segment_grid, undamped_on_inertia

__all__ = ["GUARD", "clear_of_poles", "undamped_roots", "undamped_search"]


GUARD = 1e-11          # relative half-width of the cut around a pole of T's entries


def _pole_modes(prob, p, jump, gap):
    """Mode shapes (joint-form reactions) of the modes exactly at the pole ``p`` (rad/s), or ``None``.

    Near the pole ``K(w) = -T(i w)/w^2 = K_reg - A A^T/(w - p)`` with ``A A^T``
    the (positive semi-definite) residue.  A mode ``K R = 0`` at ``w -> p``
    needs ``K_reg R + A q = 0`` and ``A^T R = 0`` (``q = -A^T R/(w - p)``):
    the null space of the bordered matrix ``[[K_reg, A], [A^T, 0]]``.  Its
    dimension is ``rank(A) - jump``, ``jump`` being the rise of the negative
    count across the pole; both are measured, and must agree.
    """
    delta = min(1e-6 * p, 0.25 * gap)
    w = np.array([p - delta, p + delta])
    T = prob.T(1j * w).real
    K = -T / (w**2)[:, None, None]
    K = 0.5 * (K + np.swapaxes(K, 1, 2))
    B = 0.5 * (K[0] - K[1]) * delta
    Kreg = 0.5 * (K[0] + K[1])
    lam, U = np.linalg.eigh(0.5 * (B + B.T))
    # B = A A^T - K_reg' delta^2: the regular part's slope (K_reg' >= 0, Foster) adds a negative part that can be
    # far larger than the residue (the end forces of nearly massless wires, 1/(rho l w^2)); the residue's rank is
    # counted above the rounding of the whole of B
    big = lam > 1e-8 * max(float(np.max(np.abs(lam))), 1e-300)
    rank = int(np.count_nonzero(big))
    count = rank - jump
    if count <= 0:
        return None
    A = U[:, big] * np.sqrt(lam[big])
    A *= np.linalg.norm(Kreg, 2) / max(np.linalg.norm(A, 2), 1e-300)
    n = Kreg.shape[0]
    M = np.block([[Kreg, A], [A.T, np.zeros((rank, rank))]])
    vh = np.linalg.svd(M)[2]
    return [vh[-1 - j][:n].astype(complex) for j in range(count)]


def undamped_roots(prob, w_lo, w_hi, n_grid, pole_grid=4000):
    """Resonances of an undamped problem: list of ``(omega, multiplicity)``.

    Sets on ``prob``: ``ranks`` (per hyperbolic argument, the largest jump of
    the count across its poles), ``pole_orders`` (``(p, k, n, jump)`` of
    every cut pole: the factor that removes it from ``det T``),
    ``pole_modes`` and ``root_info`` (``omega -> RootInfo``).
    """
    from scipy.optimize import brentq

    na = len(prob.args)
    poles = [(p, k) for p, k in prob.poles_on_axis(w_lo, w_hi) if w_lo < p < w_hi]
    poles += [(p, na) for p, _ in rational_poles(prob.model, prob.pvec, w_lo, w_hi, n_grid=pole_grid)]
    sub = {k: sp.Float(float(v)) for k, v in zip(prob.parameters, prob.pvec)}
    for el in prob.model.elements:
        poles += [(p, na) for p in el.axis_poles(sub, w_lo, w_hi)]
    poles.sort()
    merged, spread = [], {}
    for p, k in poles:   # coincident poles (e.g. two identical wires) are cut once
        if merged and p <= merged[-1][0] * (1 + 4 * GUARD):
            spread[merged[-1][0]] = p - merged[-1][0]
            continue
        merged.append((p, k))
    poles = merged
    prob.pole_list = [p for p, _ in poles]
    edges = [(w_lo, None)]
    for p, k in poles:
        # (the cut covers every pole merged into it: four identical wires' poles differ by 1.6e-11 in the
        # 3-D tapered quad, the rounding of their tensions, and a count between them is a count at a pole)
        edges += [(p * (1 - GUARD), k), ((p + spread.get(p, 0.0)) * (1 + GUARD), k)]
    edges.append((w_hi, None))
    segments = [(edges[i][0], edges[i + 1][0]) for i in range(0, len(edges), 2)]
    # pole ranks (the jump of the negative count across each cut)
    rank_of = {}
    prob.pole_orders = []
    if poles:
        cut = np.array([e[0] for e in edges[1:-1]])
        nc = prob.neg(cut)
        for j, (p, k) in enumerate(poles):
            jump = int(nc[2 * j + 1] - nc[2 * j])
            rank_of.setdefault(k, []).append(jump)
            if k < na:
                prob.pole_orders.append((p, k, prob.harmonic(k, p), jump))
    prob.ranks = [max(rank_of[k]) if rank_of.get(k) else 1 for k in range(na)]
    # modes exactly at a pole (a wire vibrating between motionless ends, several wires in a collective
    # mode): the jump of the count across the pole is the rank of the pole's residue minus their number
    found, info = [], []
    prob.pole_modes = {}
    if poles:
        pw = [p for p, _ in poles]
        for j, (p, k) in enumerate(poles):
            others = [abs(q - p) for q in pw if q != p]
            at = _pole_modes(prob, p, int(nc[2 * j + 1] - nc[2 * j]), min(others) if others else p)
            if at is not None:
                prob.pole_modes[p] = at
                found.append((p, len(at)))
                info.append(RootInfo(GUARD * p + spread.get(p, 0.0), "pole", len(at), p))

    span = math.log(w_hi / w_lo)
    widened = {}    # index in found -> the eigenvalue's root, of roots taken from a widened bracket
    near_pole = prob.NEAR_POLE

    def nearest_pole(x):
        return min(prob.pole_list, key=lambda q: abs(x - q)) if prob.pole_list else None

    def careful(a, b):
        """A simple root bracketed within NEAR_POLE of a pole: Brent on the 30-digit determinant."""
        xtol = 1e-15 * b
        _, ref = prob.mp_det(a)
        try:
            root = brentq(lambda x: prob.mp_det(x, ref)[0], a, b, xtol=xtol, rtol=4 * np.finfo(float).eps)
        except ValueError:      # the double count at an edge and the 30-digit sign there disagree: a root at it
            return 0.5 * (a + b), b - a
        return root, max(xtol, np.finfo(float).eps * root)

    def isolate(a, b, na, nb, lo, hi, depth=0):
        c = na - nb
        if c <= 0:
            return
        near = prob._near_pole(np.array([a, b]))
        if near[0] != near[1]:
            # a bracket reaching into the neighbourhood of a pole: split at its edge (counted in double)
            q = nearest_pole(b if near[1] else a)
            edge = q * (1 - near_pole * (1 + 1e-6)) if near[1] else q * (1 + near_pole * (1 + 1e-6))
            if a < edge < b and not prob._near_pole(np.array([edge]))[0]:
                ne = int(prob.neg([edge])[0])
                isolate(a, edge, na, ne, lo, hi, depth + 1)
                isolate(edge, b, ne, nb, lo, hi, depth + 1)
                return
            near[:] = True          # (from the edge itself) the near side decides
        if c == 1 and near[0]:
            root, err = careful(a, b)
            found.append((root, 1))
            info.append(RootInfo(err, "30-digit"))
            return
        if c == 1:
            k = na - 1
            fa, fb = prob.eig(a, k), prob.eig(b, k)
            if fa >= 0 or fb <= 0:
                x = a if fa >= 0 else b
                found.append((x, 1))
                info.append(RootInfo(max(b - a, root_error(prob, x, 1)), "double"))
                return
            # the eigenvalue brackets the root to 1e-9; the determinant polishes it to rounding
            root = brentq(lambda x: prob.eig(x, k), a, b, xtol=1e-9 * b, rtol=1e-9)
            polished = _polish(prob, a, b, root, *clear_of_poles(prob.pole_list, near_pole, a, b, lo, hi))
            on_det = polished != root and a <= polished <= b
            if not on_det:
                # no sign change of the determinant in the bracket: the eigenvalue refined, kept in case the
                # widened bracket's root turns out to be another mode's (checked once all are found)
                fallback = brentq(lambda x: prob.eig(x, k), a, b, xtol=1e-15 * b, rtol=1e-15)
                if polished == root:
                    polished = fallback
                else:
                    widened[len(found)] = fallback
            found.append((polished, 1))
            info.append(RootInfo(det_error(prob, polished) if on_det else root_error(prob, polished, 1),
                                 "double"))
            return
        if b - a <= 1e-13 * b or depth > 200:
            x = 0.5 * (a + b)
            found.append((x, c))
            info.append(RootInfo(max(b - a, root_error(prob, x, c)), "30-digit" if near.any() else "double"))
            return
        m = math.sqrt(a * b)
        if near[0]:
            # next to a pole: halve the distance to it geometrically while the two ends' distances differ
            q = nearest_pole(m)
            da, db = abs(a / q - 1), abs(b / q - 1)
            if (a - q) * (b - q) > 0 and max(da, db) > 2 * min(da, db) > 0:
                m = q * (1 + math.copysign(math.sqrt(da * db), a - q))
        nm = int(prob.neg([m])[0])
        isolate(a, m, na, nm, lo, hi, depth + 1)
        isolate(m, b, nm, nb, lo, hi, depth + 1)

    for a, b in segments:
        if b <= a:
            continue
        w = segment_grid(a, b, n_grid, span)
        nw = prob.neg(w)
        if np.any(np.diff(nw) > 0):
            raise ModelError(prob.model.source, "modes",
                             "the flexibility matrix is not monotone in frequency (is the model lossless and reciprocal?)")
        for i in np.nonzero(nw[:-1] > nw[1:])[0]:
            isolate(w[i], w[i + 1], int(nw[i]), int(nw[i + 1]), a, b)
    # a widened bracket may reach the root of a neighbouring mode (two nearly degenerate violin modes whose
    # determinant has a double root): such a root found twice is replaced by the eigenvalue's roots
    twice = [i for i in widened if any(j != i and abs(found[i][0] / x - 1) < 1e-9 for j, (x, _) in enumerate(found))]
    for i in twice:
        found[i] = (widened[i], 1)
        info[i] = RootInfo(root_error(prob, widened[i], 1), "double")
    order = sorted(range(len(found)), key=lambda i: found[i][0])
    out, infos = merge_degenerate([found[i] for i in order], [info[i] for i in order])
    prob.root_info = dict(zip([w for w, _ in out], infos))
    return out


def undamped_search(prob, w_lo, w_hi, n_grid):
    """Resonances of an undamped problem, ``[(omega, multiplicity)]``: on the numeric form's inertia
    (:func:`~e2esus.analysis.mode_search.undamped_on_inertia`) with the compiled kernel, the reference
    search (:func:`undamped_roots`) for the windows next to the wires' poles it cannot resolve, or throughout
    without the kernel."""
    if prob.factor is None:
        return undamped_roots(prob, w_lo, w_hi, n_grid)

    def reference(pr, lo, hi):
        # the reference path throughout (its determinant too: the compiled one next to a pole is the rounding
        # the careful path is there to avoid), its results set on ``pr``
        whole = (lo, hi) == (w_lo, w_hi)
        ref = Problem(pr.model, pr.pvec, data=problem_data(pr.model, False))
        ref.NEAR_POLE = pr.NEAR_POLE
        out = undamped_roots(ref, lo, hi, n_grid if whole else 3, pole_grid=4000 if whole else 16)
        for name in ("ranks", "pole_orders", "pole_modes", "root_info", "pole_list"):
            setattr(pr, name, getattr(ref, name))
        return out

    return undamped_on_inertia(prob, w_lo, w_hi, n_grid, reference)


def clear_of_poles(poles, near_pole, a, b, lo, hi):
    """The part of the segment ``(lo, hi)`` around the bracket ``(a, b)`` (rad/s) that stays outside every
    pole's neighbourhood of relative half-width ``near_pole``.

    There the double-precision determinant is rounding: on the quad it changes sign 5.5e-9 above the w4
    wires' pole, where the 30-digit counts show no mode.  A widened polish (:func:`_polish`) of a bracket
    outside those neighbourhoods must not reach into one.

    Parameters
    ----------
    poles : sequence of float
        Poles of the wires' entries on the axis, rad/s.
    near_pole : float
        Relative half-width of a pole's neighbourhood.
    a, b : float
        Bracket, rad/s, outside every neighbourhood.
    lo, hi : float
        Segment between pole cuts containing the bracket, rad/s.

    Returns
    -------
    (float, float)
        The narrowed ``(lo, hi)``, rad/s.
    """
    for q in poles:
        if q < a:
            lo = max(lo, q * (1 + near_pole * (1 + 1e-6)))
        elif q > b:
            hi = min(hi, q * (1 - near_pole * (1 + 1e-6)))
    return lo, hi


def _polish(prob, a, b, root, lo=None, hi=None, reach=0.02):
    """A simple root bracketed near ``(a, b)`` refined on ``det T`` of the numeric form (:meth:`Problem.det_sign`).

    The count's eigenvalue brackets the root but, for modes whose reactions
    differ by lever arms of millimetres (pitch of a body hung 1 mm above its
    centre of mass), places it only to about 1e-3: the sign change of the
    count can fall one grid interval away from the resonance.  The
    determinant of the bordered form changes sign at the resonance and
    resolves it to rounding.  Without a sign change in ``(a, b)`` the bracket
    is widened step by step (doubling, within the segment ``(lo, hi)``
    between pole cuts and at most ``reach`` relative on either side); the
    first sign change found, on the side nearer ``root``, is refined.
    ``root`` is kept if there is none (no bordered form, or a double root).

    Parameters
    ----------
    prob : Problem
    a, b : float
        Bracket of the count's sign change, rad/s.
    root : float
        Zero of the count's eigenvalue in ``(a, b)``, rad/s.
    lo, hi : float, optional
        Segment between pole cuts (rad/s) the widened bracket stays in.
    reach : float
        Largest relative widening on either side.
    """
    from scipy.optimize import brentq

    lo = a if lo is None else lo
    hi = b if hi is None else hi
    try:
        fa, ref = prob.det_sign(a)
        fb, _ = prob.det_sign(b, ref)

        def sign(x):
            return prob.det_sign(x, ref)[0]

        def changes(fx, fy):
            return fx != 0 and fy != 0 and (fx > 0) != (fy > 0)

        bracket = None
        if changes(fa, fb):
            bracket = (a, b)
        else:
            step = max(b / a - 1.0, 1e-6)
            la, lf, ra, rf = a, fa, b, fb
            while bracket is None and step <= 2 * reach:
                na_ = max(lo, a / (1 + step), root / (1 + reach))
                nb_ = min(hi, b * (1 + step), root * (1 + reach))
                sides = []
                if na_ < la:
                    fna = sign(na_)
                    if changes(fna, lf):
                        sides.append((root - la, (na_, la)))
                    la, lf = na_, fna
                if nb_ > ra:
                    fnb = sign(nb_)
                    if changes(rf, fnb):
                        sides.append((ra - root, (ra, nb_)))
                    ra, rf = nb_, fnb
                if sides:
                    bracket = min(sides)[1]
                step *= 2
        if bracket is None:
            return root
        return brentq(sign, bracket[0], bracket[1], xtol=1e-15 * bracket[1], rtol=1e-15)
    except (ValueError, np.linalg.LinAlgError):
        return root
