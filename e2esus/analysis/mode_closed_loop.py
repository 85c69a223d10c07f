"""Closed-loop modes: the undamped plant's modes and the filters' poles followed while loss and gain switch
on, with the pencil and the argument principle where the continuation cannot pass
(:mod:`e2esus.analysis.mode_closed_bands`).  The derivation is in :mod:`e2esus.analysis.modes`.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from ..errors import ModelError
from .closed_loop_pencil import in_band, winding_adaptive
from .mode_closed_bands import (check_band_count, missing_roots, pencil_below_poles, pencil_roots,
                                shared_loops)
from .mode_clusters import contour_roots
from .mode_damped import (damped_from, damped_pole_root, damping_parameters, follow, is_real, log_det, log_det_many,
                          secant,
                          window_seeds)
from .mode_problem import Problem
from .mode_undamped import undamped_search

__all__ = ["closed_loop_mode_roots"]


def closed_loop_mode_roots(model, prob, params, damping, w_lo, w_hi, n_grid):
    r"""Closed-loop poles: the undamped mechanical modes and the filters' poles, followed as loss and gain switch on.

    The determinant of the closed-loop numeric form is
    ``det T * prod_l D_l(s) * det(I - K P)`` (:mod:`e2esus.control`); with
    the loop gains and the mechanical losses at zero its zeros are the
    undamped modes of the plant (found by the count) and the roots of the
    filters' denominators.  Each is followed by the complex secant on the
    pole-free ``D(s)`` first while the mechanical losses switch on (the
    open-loop modes, reported as ``open_frequency``/``open_q``), then while
    the loop gains go from zero to their values.

    The modes exactly at a pole of the wires' entries (wires vibrating
    between motionless ends) are invisible to ``D`` and to the loops: they
    are placed at the damped wires' pole (:func:`~e2esus.analysis.mode_damped.damped_pole_root`).

    Where a path does not get through (the active platform: loops of gain
    2e10 that share their denominators in pairs, so that dozens of roots
    crowd the blend's 0.07-0.2 Hz and meet at branch points; docs/modes.md)
    and the numeric form is a matrix polynomial, every root is found at
    once instead (:func:`~e2esus.analysis.mode_closed_bands.pencil_roots`, without open-loop
    origins); otherwise the failure is a :class:`~e2esus.errors.ModelError`.
    Two loops into one actuator through the same poles
    (:func:`~e2esus.analysis.mode_closed_bands.shared_denominators`) make such double roots by construction:
    that model tries every root at once first.  Where that does not apply
    on the whole band (the wires' violin poles), every root at once below
    the first pole (:func:`~e2esus.analysis.mode_closed_bands.pencil_below_poles`) and the continuation above
    the split; the continuation of such a model divides the later loop's
    denominator of each shared pair out of ``D`` at every stage (an exact
    factor at every gain: the copy of the poles that no gain moves), places
    those copies at the poles' values, and its roots are checked against the
    argument principle on its band (:func:`~e2esus.analysis.mode_closed_bands.check_band_count`).

    Returns
    -------
    (list of (complex, int), dict, dict)
        The roots with their multiplicity, ``{root: (open-loop root or
        None, loop name or None)}`` (a loop name marks a filter's pole) and
        ``{root: (error in rad/s, method, undamped pole or None, modes at it)}``.
    """
    plant = model.plant
    params = dict(params or {})
    mech_params = {k: v for k, v in params.items() if k in plant.symbols}
    names = damping_parameters(plant, damping)
    gains = model.control.gain_names()
    pvec = model.parameter_vector(params)
    p_lossless = model.parameter_vector({**params, **{n: 0.0 for n in names}, **{g: 0.0 for g in gains}})
    p_open = model.parameter_vector({**params, **{g: 0.0 for g in gains}})
    p_plant = plant.parameter_vector({**mech_params, **{n: 0.0 for n in names}})

    compiled = prob.factor is not None
    pdata = prob.data.plant

    def plant_modes():
        prob0 = Problem(plant, p_plant, compiled=compiled, data=pdata)
        if not is_real(prob0, w_lo, w_hi):
            raise ModelError(model.source, "modes.damping",
                             "T(i omega) of the plant stays complex with the damping parameters set to zero; "
                             "name them with damping=[...]")
        found = undamped_search(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
        # the pole orders by the plant's argument expressions (the closed loop numbers its own)
        orders = [(q, prob0.args[k][0], prob0.args[k][1], sp.srepr(prob0.args[k][2]), n, jump)
                  for q, k, n, jump in prob0.pole_orders]
        return found, prob0.ranks, orders, dict(prob0.root_info)

    # the plant's undamped modes do not depend on the loops: kept on its assembly (a gain scan finds them once)
    key = ("modes:plant-undamped", tuple(float(x) for x in p_plant), w_lo, w_hi, n_grid, compiled)
    if pdata is not None:
        if key not in pdata.cache:
            pdata.cache[key] = plant_modes()
        undamped, ranks, plant_orders, info = pdata.cache[key]
    else:
        undamped, ranks, plant_orders, info = plant.assembly.cached(key, plant_modes)
    index = {(name, kind, sp.srepr(arg)): k for k, (name, kind, arg) in enumerate(prob.args)}
    prob.pole_orders = [(q, index[(name, kind, rep)], n, jump) for q, name, kind, rep, n, jump in plant_orders
                        if (name, kind, rep) in index]
    meta, seed_error = {}, {}
    seeds = []
    for w, m in undamped:
        inf = info[w]
        if inf.at_pole:
            # modes at a wire's pole: the bodies stay at rest, the loops do not see them (open = closed)
            hit = damped_pole_root(prob.with_pvec(p_open), prob.pole_orders, inf.pole)
            if hit is None:
                raise ModelError(model.source, "modes", f"the damped pole of the wires' entries at "
                                 f"{inf.pole / (2 * math.pi):.6g} Hz (modes exactly at it) was not found")
            sp_, err = hit
            if sp_.imag < 0:
                sp_ = sp_.conjugate()
            if in_band(sp_, w_lo, w_hi):
                # (roots merged with the pole, within the finder's resolution of it, go with it: zeros of D
                # beside the pole, m - at_pole of them, which the band's count and recovery take as found)
                meta[sp_] = (max(err, inf.error), "damped pole", inf.pole, inf.at_pole)
                seeds.append((sp_, m, "pole"))
            continue
        seeds.append((1j * w, m, None))
        seed_error[1j * w] = inf.error if m > 1 else 0.0
    sub = {sym: float(v) for sym, v in zip(prob.parameters, pvec)}
    for ln, lp in model.control.loops.items():
        for r in lp.filter.pole_values(sub):
            if r.imag >= 0 and w_lo * 0.98 <= abs(r) <= w_hi * 1.02:
                # off the real axis a little, so that two real roots may meet and become a pair
                seeds.append((complex(r.real, max(r.imag, 1e-6 * abs(r))), 1, ln))
    prob.ranks = ranks
    prob.det_numeric = True
    order = list(model.control.loops)
    shared = shared_loops(model, sub)
    low = None
    if shared:
        # two loops into one actuator through the same poles: at zero gain a double root at each, which the
        # continuation cannot follow through the branch points (docs/modes.md); every root at once, where
        # the numeric form is a matrix polynomial on the band (else the continuation, as for any model)
        found = pencil_roots(prob.with_pvec(pvec), w_lo, w_hi)
        if found is not None:
            return _with_copies(model, sub, shared, found, w_lo, w_hi)
        # not on the whole band (the wires' violin poles): every root at once below the first pole, where it
        # applies, and the continuation above, with the shared denominators divided out
        low = pencil_below_poles(prob.with_pvec(pvec), w_lo, w_hi, [q for q, *_ in prob.pole_orders])
        if low is not None:
            low = _with_copies(model, sub, shared, low[:3], w_lo, low[3]) + (low[3],)
            w_lo = low[3]
            seeds = [sd for sd in seeds if abs(sd[0]) >= 0.98 * w_lo]
    roots, origin = [], {}

    pnames = [str(x) for x in prob.parameters]
    gidx = [pnames.index(g) for g in gains]
    dens = [model.control.loops[ln].filter.den_function(sub) for ln in order]
    later = {order.index(ln) for ln in shared}
    # the copies of the shared poles that no gain moves: exact factors of D at every stage, divided out
    fixed = prob
    if later:
        fixed = prob.with_pvec(pvec)
        fixed.deflate = [dens[k] for k in sorted(later)]

    at_stage = [[] for _ in order]       # the roots found at the end of each stage, for distinctness
    lost = []                            # where a path stopped

    def members_on(parts, j, p_next, tol):
        """The members ``parts`` of a root split at stage ``j``, each followed through the later stages."""
        out = []
        for r, m in parts:
            at_stage[j].append(r)
            rest = [(r, m)] if j + 1 == len(order) else staged(j + 1, r, m, tol, p_next)
            if rest is None:
                return None
            out += rest
        return out

    def staged(i, s, mult=1, tol=1e-13, p_start=None):
        """Follow a root while the loops switch on one after the other, from loop ``i``.

        The denominators of the loops still open are divided out, so that
        equal filters in several loops (a root of multiplicity several at
        zero gain) do not mix; and modes that only one loop moves (those of
        another symmetry family) stay put while the others switch on, so a
        path never has to pass close to a root of an unrelated family.
        A mechanical mode starts at loop 0, a filter's pole at its own loop
        (before, it does not move).
        """
        p_cur = (p_open if p_start is None else p_start).copy()    # (p_start: loops before i closed)
        for j in range(i):
            p_cur[gidx[j]] = pvec[gidx[j]]
        for j in range(i, len(order)):
            p_next = p_cur.copy()
            p_next[gidx[j]] = pvec[gidx[j]]
            stage = prob.with_pvec(p_cur)
            stage.deflate = [dens[k] for k in range(len(order)) if k > j or k in later]
            if mult > 1:
                # a degenerate root: the loop may split it (its members found a little along the path, each
                # followed on through the later loops), or move it whole
                parts = _split_follow(stage, p_cur, p_next, s, mult, tol, at_stage[j])
                if parts is not None and (len(parts) > 1 or parts[0][1] != mult):
                    return members_on(parts, j, p_next, tol)
                nxt = parts[0][0] if parts is not None else None
            else:
                nxt = None
            if nxt is None:
                nxt = follow(stage, p_cur, p_next, s, at_stage[j], mult=mult, tol=tol)
            if nxt is None:
                # a root the loop hardly moves (a violin mode): its motion is below the secant's rounding, which
                # the path's reversibility test cannot tell from a jump; the stepped secant, within 1e-6 (tried
                # before the finer path below, which such a root fails as well, at many times the cost)
                hit = damped_from(stage, p_cur, p_next, s, mult, tol, [], at_stage[j], max_move=1e-6)
                nxt = None if hit is None else hit[0]
            if nxt is None:         # once more with finer steps (a path through a crowded region)
                nxt = follow(stage, p_cur, p_next, s, at_stage[j], max_move=0.02, h_min=1e-5, mult=mult, tol=tol)
            if nxt is None and mult > 1:
                # a degenerate root the loop splits by less than the members' separation the secant resolves
                # (a violin pair of a wire the loop barely reaches): its members at the stage's end from the
                # argument principle on a small circle about it
                st = prob.with_pvec(p_next)
                st.deflate = stage.deflate
                parts = _split_by_contour(st, s, mult, tol)
                if parts is not None:
                    return members_on(parts, j, p_next, tol)
            if nxt is None:
                lost.append(s)
                return None
            at_stage[j].append(nxt)
            s, p_cur = nxt, p_next
        return [(s, mult)]


    window = window_seeds(prob, [p_open, pvec], [(w, m) for w, m in undamped], info,
                           [q for q, *_ in prob.pole_orders])
    for w0, ((s_open, s_closed), err) in window.items():
        if w_lo <= abs(s_closed) <= w_hi:
            roots.append((s_closed, 1))
            origin[s_closed] = (s_open, None)
            meta[s_closed] = (err, "window", None, 0)
    copies = []
    for ln in shared:
        # a pole of a loop whose denominator an earlier loop into the same actuator repeats: a root of D at
        # every gain (the copy the sum of the two filters does not need), at the pole's value
        for r in model.control.loops[ln].filter.pole_values(sub):
            r = complex(r)
            if r.imag >= 0 and in_band(r, w_lo, w_hi):
                copies.append((r, 1))
                origin[r] = (None, ln)
                meta[r] = (4 * np.finfo(float).eps * abs(r), "double", None, 0)
    for s0, mult, loop in seeds:
        if loop in shared:
            continue
        if loop == "pole":
            roots.append((s0, mult))
            origin[s0] = (s0, None)
            continue
        if loop is None and s0.imag in window:
            continue
        tol = max(1e-13, 2 * seed_error.get(s0, 0.0) / abs(s0))
        s_open = s0 if loop is not None else follow(prob, p_lossless, p_open, s0, [], mult=mult, tol=tol)
        if s_open is None and loop is None:
            # a mode the losses hardly move (a violin mode damped by the blades alone): the stepped secant
            hit = damped_from(prob, p_lossless, p_open, s0, mult, tol, [], [], max_move=1e-4)
            s_open = None if hit is None else hit[0]
        if s_open is None:
            raise ModelError(model.source, "modes", f"open-loop search from the undamped mode at "
                             f"{abs(s0) / (2 * math.pi):.6g} Hz did not converge")
        paths = staged(0 if loop is None else order.index(loop), s_open, mult, tol)
        if paths is None:
            message = (f"closed-loop search from the open-loop mode at {abs(s_open) / (2 * math.pi):.6g} Hz "
                       + ("" if loop is None else f"(a pole of loop {loop}'s filter) ") + "did not converge")
            # every root at once from the linearised numeric form, where it is a matrix polynomial on the band's
            # circles (a rational model; wires far below their first violin pole, to rounding): else None
            found = pencil_roots(prob.with_pvec(pvec), w_lo, w_hi)
            if found is not None:
                return _with_copies(model, sub, shared, found, w_lo, w_hi)
            if shared:
                continue        # the root is sought where its path stopped, by the argument principle (below)
            raise ModelError(model.source, "modes", message)
        for s, m in paths:
            _closed_root(fixed, s, m, s0, s_open, loop, pvec, p_open, tol, w_lo, w_hi, roots, origin, meta,
                         seed_error)
    if shared:
        roots += [(s, m) for s, m in missing_roots(fixed, roots, meta, w_lo, w_hi) if in_band(s, w_lo, w_hi)]
    roots += copies
    if shared:
        # no eigenpairs to count against here: the argument principle on the band the continuation covered
        check_band_count(model, prob.with_pvec(pvec), roots, meta, w_lo, w_hi)
    if low is not None:
        roots = low[0] + roots
        origin.update(low[1])
        meta.update(low[2])
    return roots, origin, meta


#: a root of the pencil this close (relative) to a shared pair's fixed pole is that pole's copy
COPY_MATCH = 1e-8


def _with_copies(model, sub, shared, found, w_lo, w_hi):
    """The pencil's roots ``(roots, origin, meta)`` with the fixed copies of the shared pairs' poles marked.

    A pole of a loop whose denominator an earlier loop into the same actuator repeats is a root of ``D`` at
    every gain; the pencil finds it as any other root.  The root nearest each such pole (within
    :data:`COPY_MATCH`) is put at the pole's value and labelled as the loop's filter pole, as the continuation
    does (the plant does not move in it: a label from its shape would be the rounding's).
    """
    roots, origin, meta = list(found[0]), dict(found[1]), dict(found[2])
    for ln in shared:
        for r in model.control.loops[ln].filter.pole_values(sub):
            r = complex(r)
            if r.imag < 0 or not in_band(r, w_lo, w_hi) or not roots:
                continue
            k = min(range(len(roots)), key=lambda j: abs(roots[j][0] - r))
            s, mult = roots[k]
            if abs(s - r) > COPY_MATCH * abs(r) or origin.get(s, (None, None))[1] is not None:
                continue
            roots[k] = (r, mult)
            meta[r] = (4 * np.finfo(float).eps * abs(r), meta.get(s, (0.0, "double"))[1], None, 0)
            origin[r] = (None, ln)
    return roots, origin, meta


def _closed_root(prob, s, mult, s0, s_open, loop, pvec, p_open, tol, w_lo, w_hi, roots, origin, meta, seed_error):
    """Record a closed-loop root ``s`` (and the other real root of a pair that became overdamped) with its
    error estimate, in ``roots``, ``origin`` and ``meta``."""
    if s.imag < 0:
        s = s.conjugate()
    found = [s]
    if loop is None and abs(s.imag) <= 1e-9 * abs(s) and abs(s_open.imag) > 1e-9 * abs(s_open):
        # an overdamped mode: the pair became two real roots; the conjugate's path ends at the other
        other = follow(prob, p_open, pvec, s_open.conjugate(), [r for r, _ in roots] + [s])
        if other is not None and abs(other.imag) <= 1e-9 * abs(other):
            found.append(complex(other.real, 0.0))
    for s in found:
        if in_band(s, w_lo, w_hi):
            roots.append((s, mult))
            origin[s] = (s_open if loop is None else None, loop)
            steps = []
            # the last step, and the rounding of D near the root: the secant once more from beside it
            again, ok2 = secant(prob, s * (1 + 1e-9), steps=steps, mult=mult, tol=tol, maxit=400)
            noise = abs(again - s) if ok2 else 1e-9 * abs(s)
            meta[s] = (max(steps[0] if steps else abs(s) * 1e-13, noise, seed_error.get(s0, 0.0)), "double",
                       None, 0)


#: relative radii of the circles about a degenerate root on which its split members are sought
SPLIT_RADII = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)


def _split_by_contour(prob, s0, mult, tol):
    """The ``mult`` roots of ``D`` of ``prob`` nearest the degenerate root ``s0`` (rad/s), or ``None``.

    On circles about ``s0`` of the relative radii :data:`SPLIT_RADII`, the first whose winding of ``log D`` is
    ``mult`` and whose power sums are consistent holds the members: they follow from the power sums (:func:`~e2esus.analysis.mode_clusters.
    contour_roots`), each polished by the secant with the others divided out.  A circle holding more roots
    than ``mult`` ends the search (the members are not alone).  Members within 1e-9 are one, with their
    multiplicity.
    """
    def logq(z):
        return log_det(prob, z)

    logq.many = lambda z: log_det_many(prob, z)
    for rel in SPLIT_RADII:
        rho = rel * abs(s0)
        n = winding_adaptive(logq, s0, rho)
        if n is None or n < mult:
            continue
        if n > mult:
            return None
        got = contour_roots(logq, s0, rho, n)
        if got is None:
            continue            # (on the smallest circles the power sums can be the rounding's)
        found = [complex(z) for z in got[0]]
        members = []
        for k, z in enumerate(found):
            prob.deflate_roots = [(q, 1) for i, q in enumerate(found) if i != k]
            try:
                r, ok = secant(prob, z, tol=tol, maxit=200)
            finally:
                prob.deflate_roots = []
            r = complex(r) if ok and abs(r - z) <= rho else z
            near = [i for i, (q, _) in enumerate(members) if abs(r - q) <= 1e-9 * abs(q)]
            if near:
                members[near[0]] = (members[near[0]][0], members[near[0]][1] + 1)
            else:
                members.append((r, 1))
        return members
    return None


def _split_follow(prob, p_from, p_to, s0, mult, tol, taken):
    """The members of a degenerate root ``s0`` that the parameters' path from ``p_from`` to ``p_to`` splits,
    followed to its end: ``[(root, multiplicity)]`` or ``None``.

    A little along the path (``alpha`` of it, 1e-2 first: the members then lie far apart compared with the
    secant's accuracy at a multiple root, about 1e-8) they have separated by ``O(alpha)``: the complex
    secant from points on rings around ``s0`` finds them one at a time, each found one divided out of ``D``
    (``deflate_roots``), so that the next converges to another; a member found again after it was divided
    out is a multiple one (the members no loop moves stay together).  Each is then followed on.
    """
    for alpha in (1e-2, 1e-3, 1e-4):
        p_a = p_from + alpha * (p_to - p_from)
        pa = prob.with_pvec(p_a)
        members = []
        for rho in (1e-9, 1e-7, 1e-5, 1e-3, 1e-2):
            for k in range(8):
                if sum(m for _, m in members) >= mult:
                    break
                pa.deflate_roots = [(r, m) for r, m in members]
                start = s0 * (1 + rho * np.exp(1j * (2 * math.pi * k / 8 + 0.3)))
                r, ok = secant(pa, start, tol=tol, maxit=200)
                if not ok or not np.isfinite(r) or abs(r - s0) > 0.1 * abs(s0):
                    continue
                near = [i for i, (q, _) in enumerate(members) if abs(r - q) <= 1e-7 * abs(q)]
                if near:
                    q, m = members[near[0]]
                    members[near[0]] = (q, m + 1)
                else:
                    members.append((complex(r), 1))
        if sum(m for _, m in members) != mult:
            continue
        pa.deflate_roots = []
        ends, used = [], list(taken)
        for r, m in members:
            end = follow(prob, p_a, p_to, r, used, mult=m, tol=tol)
            if end is None:
                end = follow(prob, p_a, p_to, r, used, max_move=0.02, h_min=1e-5, mult=m, tol=tol)
            if end is None:
                break
            ends.append((end, m))
            used.append(end)
        if len(ends) == len(members):
            return ends
    return None
