"""The damped search of the mode finder: the undamped modes followed while the loss switches on.

A complex secant on the log-determinant, continuation in steps of the damping parameters, the modes at a
wire's pole carried to the damped wire's pole, and the near-degenerate groups (members closer than
:data:`CLUSTER`) solved together.  The derivation is in :mod:`e2esus.analysis.modes`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from .mode_clusters import refine_groups
from .mode_precision import METHOD_RANK, damped_pole, pole_factor
from .mode_search import WINDOW, damped_window_roots
from .mode_undamped import GUARD

#: largest argument of ``exp`` that a double holds
_LOG_MAX = float(np.log(np.finfo(float).max))

__all__ = ["CLUSTER", "damped_from", "damped_pole_root", "damped_roots", "damping_parameters", "follow", "is_real",
           "log_det", "log_det_many", "refine_damped_groups", "secant", "window_seeds"]


#: points per batch of :func:`log_det_many` (the matrices of a batch are held at once)
MANY_CHUNK = 64


def log_det(prob, s):
    """``log D(s)`` with ``D = det T * prod (sinh z / z)^r`` (or ``cosh z``), complex."""
    # the numeric form (bordered: no poles at the bodies' own frequencies; loops as polynomial rows), always
    # on the compiled kernel; the reference path keeps the joint form for the plant
    val = prob.logdet(s, numeric=getattr(prob, "det_numeric", False) or prob.factor is not None)
    if val.real == -np.inf and getattr(prob, "deflate", ()):
        # exactly on a root of a divided-out denominator (its loop's rows vanish): 0/0, evaluated beside it
        return log_det(prob, s * (1 + 1e-10))
    return _with_factors(prob, val, s, prob.z_at(s) if prob.args else ())


def log_det_many(prob, s):
    """:func:`log_det` at each of the points ``s`` (rad/s, complex array): ``log D``, complex array.

    On the reference path (numpy evaluators) the matrices of :data:`MANY_CHUNK` points are evaluated and
    factorised at once; on the compiled kernel, whose one-point determinant costs tens of microseconds, point
    by point.  A point where the batch is not finite is evaluated by :func:`log_det` (which steps beside a
    divided-out denominator's root).
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
    if prob.factor is not None or s.size < 4:
        return np.array([complex(log_det(prob, x)) for x in s], dtype=complex)
    val = prob.logdet_many(s, numeric=getattr(prob, "det_numeric", False), chunk=MANY_CHUNK)
    with np.errstate(all="ignore"):
        val = _with_factors(prob, val, s, prob.z(s) if prob.args else ())
    for i in np.nonzero(~np.isfinite(val))[0]:
        val[i] = log_det(prob, s[i])
    return val


def _with_factors(prob, val, s, z):
    """``val`` (``log det T`` at ``s``, a point or an array) times the wires' factors, over the divided roots.

    ``z``: the hyperbolic arguments at ``s`` (``(n_args,)`` or ``(n_args, len(s))``).
    """
    orders = getattr(prob, "pole_orders", None)
    if prob.args and orders is not None:
        # each cut pole removed to its own order (the jump of the count across it: coincident wires' poles
        # cut once, a harmonic's order may differ from another's), by a factor that follows it off the axis
        for _, k, n, jump in orders:
            if jump > 0:
                val = val + jump * np.log(pole_factor(z[k], prob.args[k][1], n))
    elif prob.args:
        for (name, kind, _), zk, r in zip(prob.args, z, prob.ranks):
            if r == 0:
                continue
            f = np.sinh(zk) / zk if kind == "sinh" else np.cosh(zk)
            val = val + r * np.log(f)
    for coeffs in getattr(prob, "deflate", ()):
        # an open loop's denominator is an exact factor of det T: divided out (its roots stay put)
        den = complex(coeffs(s)) if np.ndim(s) == 0 else np.array([complex(coeffs(x)) for x in s])
        val = val - np.log(den)
    for r, m in getattr(prob, "deflate_roots", ()):
        # roots found already (of a nearly degenerate group): divided out, so the secant finds the next one
        val = val - m * np.log(s - r)
    return val


def secant(prob, s0, tol=1e-13, maxit=80, steps=None, mult=1):
    """Complex secant iteration on ``D^(1/mult)``; returns ``(s, converged)`` (``steps``: a list the last
    step's size in rad/s is appended to).  ``mult``: the multiplicity of the root sought (a degenerate
    group: ``D`` vanishes as its ``mult``-th power there, and the root of ``D^(1/mult)`` is simple)."""
    s_prev, s = s0, s0 * (1 + 1e-7) + 1e-9 * abs(s0)
    l_prev, l_cur = log_det(prob, s_prev), log_det(prob, s)
    for _ in range(maxit):
        d = l_prev - l_cur
        if mult != 1:       # (componentwise: a complex division would turn an infinite log into NaN)
            d = complex(d.real / mult, d.imag / mult)
        if d.real > _LOG_MAX:
            # (D(s_prev) / D(s))^(1/mult) beyond the range of a double: stopped, as for an infinite ratio
            return s, False
        ratio = np.exp(d)          # (D(s_prev) / D(s))^(1/mult)
        den = 1.0 - ratio
        if den == 0 or not np.isfinite(den):
            return s, False
        step = (s - s_prev) / den
        s_prev, l_prev = s, l_cur
        s = s - step
        if not np.isfinite(s):
            return s_prev, False
        l_cur = log_det(prob, s)
        if abs(step) <= tol * abs(s) or l_cur.real == -np.inf:   # converged, or landed on an exact zero
            if steps is not None:
                steps.append(max(abs(step), np.finfo(float).eps * abs(s)))
            return s, True
    return s, False


def damping_parameters(model, damping):
    if damping is not None:
        names = [damping] if isinstance(damping, str) else list(damping)
        for n in names:
            if n not in model.symbols:
                raise ModelError(model.source, "modes.damping", f"unknown parameter {n!r}")
        return names
    declared = set(getattr(model, "loss_switches", {}).values())     # every element's losses, through its switch
    for el in model.elements:
        declared |= {str(x) for x in el.damping_symbols()}
    return [n for n in model.symbols if n in declared]


def is_real(prob, w_lo, w_hi):
    w = np.geomspace(w_lo, w_hi, 7)
    with np.errstate(all="ignore"):
        T = prob.numeric_matrices(1j * w)["T"]
    return float(np.max(np.abs(T.imag))) <= 1e-10 * float(np.max(np.abs(T.real)) or 1.0)


def follow(prob, p_from, p_to, s0, taken, max_move=0.1, h_min=1e-3, depth=0, mult=1, tol=1e-13):
    """Follow a root of ``D`` from parameters ``p_from`` to ``p_to``: predictor-corrector continuation.

    The parameters move along the straight line in adaptive steps; each
    step predicts the root by linear extrapolation of the last two and
    corrects it with the complex secant.  A step is accepted only if the
    corrected root lies within ``max_move * |s|`` of the prediction and the
    secant from it at the previous parameters returns to the previous root
    (so the path cannot jump to a neighbouring root's), otherwise it is
    halved.  Where a complex pair meets on the real axis (a mode becoming
    overdamped) the step cannot pass; the path continues from the two real
    roots just beyond.

    Returns the root, or ``None`` if the step falls below ``h_min`` or the
    end point is a root already in ``taken``.
    """
    def distinct(s):
        return all(abs(s - r) > 1e-9 * abs(s) and abs(s - r.conjugate()) > 1e-9 * abs(s) for r in taken)

    ended_taken = False

    # a repeated root (two equal filter poles) splits: its copies start a little apart (tried only when the
    # path from the root itself ends at a root found already)
    starts = [s0] + ([s0 + d * abs(s0) for d in (0.01j, -0.01j, 0.01, -0.01)] if depth == 0 else [])
    for k, start in enumerate(starts):
        if k == 1 and not ended_taken:
            break
        s, ok = secant(prob.with_pvec(p_from), start, tol=tol, mult=mult, maxit=400 if depth == 0 else 80)
        if not ok and k == 0:
            # a double root at the start (two equal filter poles, the gain at zero): the secant's last digits
            # are rounding there; the start is the root to its offset, and the reversible steps check the path
            s, ok = complex(start), True
        if not ok:
            continue
        # the first prediction is the start itself: from a multiple root, the side it was pushed to
        alpha, h, prev, first = 0.0, 0.25, None, complex(start)
        while alpha < 1.0:
            h = min(h, 1.0 - alpha)
            pred = (first if prev is None else s + (s - prev[1]) * h / prev[0])
            a_new = alpha + h if alpha + h < 1.0 - 1e-12 else 1.0
            s_new, ok = secant(prob.with_pvec(p_from + a_new * (p_to - p_from)), pred, tol=tol, mult=mult)
            if ok and np.isfinite(s_new) and abs(s_new - pred) <= max_move * abs(pred):
                # reversible: from the new root the secant at the old parameters returns to the old root
                # (a step that jumped to a neighbouring root's path would return to that path instead)
                back, ok = secant(prob.with_pvec(p_from + alpha * (p_to - p_from)), s_new, tol=tol, mult=mult)
                # (to well within the distance of any other root: 1e-4 relative, still far above the
                # secant's accuracy at a double root, about 1e-8)
                ok = ok and abs(back - s) <= min(0.1 * abs(s_new - s), 1e-4 * abs(s)) + (1e-12 if tol <= 1e-13 else 10 * tol) * abs(s)
            else:
                ok = False
            if ok:
                prev = (a_new - alpha, s)
                s, alpha = complex(s_new), a_new
                h *= 2.0
            else:
                h *= 0.5
                # the smallest step is relative to how far the path has come: from zero gain a loop of large
                # gain moves its roots at 1e-4 of the path as far as the rest does (the active platform's
                # seismometer loops), so the path starts in steps of 1e-6 of h_min and grows
                h_lo = h_min * min(1.0, max(100.0 * alpha, 1e-6))
                # near the real axis a shrinking step means a pair about to meet there: split it now
                if h < h_lo or (h < 30 * h_lo and abs(s.imag) < 0.1 * abs(s) and depth < 3):
                    break
        if alpha >= 1.0 and distinct(s):
            return complex(s)
        ended_taken = alpha >= 1.0
        if alpha < 1.0 and abs(s.imag) < 0.3 * abs(s) and depth < 3:
            # stuck where a pair meets on the real axis (the mode becomes overdamped): a little further
            # on, the pair is two real roots; follow each (a real root stays real) and keep a new one
            p_mid = p_from + min(1.0, alpha + 0.02) * (p_to - p_from)
            reals = []
            for d in (0.0, 0.02, -0.02, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2):
                r, ok = secant(prob.with_pvec(p_mid), complex(s.real * (1 + d), 0.0))
                if ok and np.isfinite(r) and abs(r.imag) <= 1e-9 * abs(r) and abs(r - s) < 0.5 * abs(s) \
                        and all(abs(r - q) > 1e-7 * abs(r) for q in reals):
                    reals.append(complex(r.real, 0.0))
            for r in reals:
                end = follow(prob, p_mid, p_to, r, taken, max_move, h_min, depth + 1)
                if end is not None:
                    return end
            return None
    return None


def damped_pole_root(prob, orders, p):
    """The damped root of the modes exactly at the undamped pole ``p`` (rad/s): the pole itself, moved.

    Those modes leave the bodies at rest (their wires' end forces cancel),
    so neither the bodies' losses nor the loops move them: they sit at the
    pole of their wires' entries at the damped parameters.  For a wire with
    a hyperbolic argument that is the root of ``z(s)^2 + (n pi)^2``
    (:func:`~e2esus.analysis.mode_precision.damped_pole`); for an element
    whose poles are found numerically (a stiff wire) it is the zero of
    ``1 / T_jj(s)`` for the diagonal entry ``j`` that blows up there
    (complex secant).  Returns ``(s, error)`` (rad/s) or ``None``.
    """
    for q, k, n, _ in orders:
        if abs(q / p - 1) <= 4 * GUARD:
            kind = prob.args[k][1]
            return damped_pole(lambda x: complex(prob.z([x])[k, 0]), kind, n, 1j * p)

    def T(x):
        with np.errstate(all="ignore"):
            return prob.T([x])[0]

    j = int(np.argmax(np.abs(np.diagonal(T(1j * p * (1 + 1e-7))))))

    def g(x):
        v = T(x)[j, j]
        return 1.0 / v if v != 0 and np.isfinite(v) else 0.0

    s0, s1 = 1j * p * (1 + 1e-7), 1j * p * (1 - 1e-7)
    g0, g1 = g(s0), g(s1)
    for _ in range(60):
        if g1 == g0:
            return None
        s2 = s1 - g1 * (s1 - s0) / (g1 - g0)
        if not np.isfinite(s2):
            return None
        s0, g0, s1, g1 = s1, g1, s2, g(s2)
        if abs(s1 - s0) <= 1e-14 * abs(s1) or g1 == 0:
            return s1, max(abs(s1 - s0), np.finfo(float).eps * abs(s1))
    return None


#: undamped roots closer than this (relative) form a group that a common loss moves as a whole (a violin group's
#: members 1e-9 to 1e-8 apart, moved by 1e-6): if its members cannot be followed one by one, it is one root
CLUSTER = 1e-7


def damped_from(prob, p0, pvec, w0, mult, tol, group, taken, max_move=0.5):
    """One root followed by the secant while the parameters go from ``p0`` to ``pvec`` (the losses switch on).

    ``w0``: the start, rad/s (real: the undamped root ``i w0``; complex:
    ``s`` itself), multiplicity ``mult``.  In 1, 4 or 16 steps of the
    parameters; the roots in ``group`` are divided out of ``D`` (those of
    the same group found already), the end must lie within ``max_move``
    relative of the start and differ from every root of ``taken``.  Returns
    ``(s, last step)`` (rad/s) or ``None``.
    """
    s0 = complex(w0) if isinstance(w0, complex) else 1j * w0
    w0 = abs(s0)
    for steps in (1, 4, 16):
        s, ok, last = s0, True, []
        for alpha in np.linspace(0, 1, steps + 1)[1:]:
            pa = prob.with_pvec(p0 + alpha * (pvec - p0))
            pa.deflate_roots = group
            # a degenerate root as one root of its multiplicity (secant on D^(1/m)), to its own spread; inside a
            # group of modes 1e-9 apart moved as a whole by 1e-6, it first converges linearly: a few hundred steps
            s, ok = secant(pa, s, steps=last, mult=mult, tol=tol, maxit=400)
            if not ok:
                break
        if ok and abs(s - s0) < max_move * w0 and all(abs(s - r) > 1e-9 * abs(s) for r in taken):
            # the rounding of D near the root: the secant once more from beside it
            again, ok2 = secant(pa, s * (1 + 1e-9), mult=mult, tol=tol, maxit=400)
            noise = abs(again - s) if ok2 else abs(s - s0)
            return s, max(last[-1] if last else 0.0, noise)
    return None


def window_seeds(prob, stages, seeds, info, poles):
    """The damped roots of the undamped modes beside a pole of the wires' entries, without following them.

    Within ``WINDOW`` of a pole ``q`` (rad/s; the wires' violin modes that move the bodies a little: the
    3-D quad's 2.3e-9 and 2.1e-8 above its steel wires' pole at 493.73 Hz) ``log D`` in double precision is
    rounding: ``det T_n`` there is ``e^{-r}`` times the roots' factor, and the cancellation leaves nothing of
    it at ``e < 1e-8``.  A secant followed on it from such a root converged to the root's start or to its
    neighbour, on one path or the other.  So these roots are taken at each parameter vector of ``stages``
    (the open loop, then the closed one) from the unfolded pencil of ``T_n`` about the pole there
    (:func:`~e2esus.analysis.mode_search.damped_window_roots`), which evaluates nothing closer to it than
    ``3e-6``, and matched stage to stage to the nearest (the losses and loops move them by far less than
    their spacing).  A window whose pencil does not find, at every stage, as many modes at the pole and
    beside it as the undamped search (the two steps of the pencil disagreeing, a merged line) is left to
    the secant.

    Parameters
    ----------
    prob : Problem
    stages : list of ndarray
        Parameter vectors, in order.
    seeds : list of (float, int)
        The undamped roots (rad/s) and their multiplicities.
    info : dict
        ``{omega: RootInfo}`` of the undamped roots.
    poles : list of float
        The undamped poles of the wires' entries (rad/s) whose orders are known (``pole_orders``).

    Returns
    -------
    dict
        ``{omega: ([root at each stage], error rad/s)}`` for the seeds taken here.
    """
    from scipy.optimize import linear_sum_assignment

    out = {}
    for q in sorted(set(poles)):
        beside = [(w, m) for w, m in seeds if not info[w].at_pole and 0 < abs(w / q - 1) <= WINDOW]
        if not beside or any(m != 1 for _, m in beside):
            continue
        mine = [(w, m) for w, m in seeds if info[w].at_pole and abs(info[w].pole / q - 1) <= 4 * GUARD]
        if any(m != info[w].at_pole for w, m in mine):
            continue        # (a root merged with the pole's modes goes with them)
        at = sum(m for _, m in mine)
        others = [abs(x - q) for x in poles if abs(x / q - 1) > 4 * GUARD]
        gap = min(others) if others else q
        prev = [1j * w for w, _ in beside]
        paths, errs = [[x] for x in prev], [0.0] * len(prev)
        for pv in stages:
            pr = prob.with_pvec(pv)
            hit = damped_pole_root(pr, prob.pole_orders, q)
            if hit is None:
                break
            center = hit[0].conjugate() if hit[0].imag < 0 else hit[0]
            res = damped_window_roots(pr, q, center, gap)
            if res is None or res[0] != at or len(res[1]) != len(prev):
                break
            cost = np.abs(np.subtract.outer(np.array(prev), np.array([r for r, _ in res[1]])))
            _, cols = linear_sum_assignment(cost)
            prev = [res[1][j][0] for j in cols]
            for i, j in enumerate(cols):
                paths[i].append(res[1][j][0])
                errs[i] = max(errs[i], res[1][j][1])
        else:
            for (w, _), path, err in zip(beside, paths, errs):
                out[w] = (path[1:], max(err, info[w].error))
    return out


def damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi):
    """The damped roots of a model without loops, from the undamped ``seeds`` (``(omega, multiplicity)``).

    Modes exactly at a wire's pole go to the damped pole
    (:func:`damped_pole_root`).  The others are followed by the secant on
    ``D`` (:func:`damped_from`), in groups of roots closer than
    :data:`CLUSTER`: the largest groups first, each member of a group with
    the members found before divided out.  A group whose members cannot be
    followed one by one (their secants wander between roots 1e-9 apart
    under a shift of 1e-6) is followed as one root of its whole
    multiplicity, its spread in the error estimate.

    Returns
    -------
    (list of (complex, int), dict)
        Roots with multiplicity, and ``{root: (error rad/s, method, undamped pole or None, modes at it)}``.
    """
    roots, meta, rest = [], {}, []
    for w0, mult in seeds:
        inf = prob0.root_info[w0]
        if inf.at_pole:
            # modes exactly at a wire's pole: the bodies at rest, only the wires' own loss moves them
            hit = damped_pole_root(prob, prob.pole_orders, inf.pole)
            if hit is None:
                raise ModelError(model.source, "modes", f"the damped pole of the wires' entries at "
                                 f"{inf.pole / (2 * math.pi):.6g} Hz (modes exactly at it) was not found")
            sp_, err = hit
            sp_ = sp_.conjugate() if sp_.imag < 0 else sp_
            # (roots merged with the pole, within the finder's resolution of it, go with it: D is not
            # evaluated at the pole itself)
            if w_lo <= abs(sp_) <= w_hi:
                roots.append((sp_, mult))
                meta[sp_] = (max(err, inf.error), "damped pole", inf.pole, inf.at_pole)
            mult = 0
        if mult > 0:
            rest.append((w0, mult, inf))
    window = window_seeds(prob, [pvec], seeds, prob0.root_info, [q for q, *_ in prob.pole_orders])
    for w0, (path, err) in window.items():
        s_ = path[-1]
        if w_lo <= abs(s_) <= w_hi:
            roots.append((s_, 1))
            meta[s_] = (err, "window", None, 0)
    rest = [t for t in rest if t[0] not in window]
    rest.sort(key=lambda t: t[0])
    clusters = []
    for item in rest:
        if clusters and item[0] - clusters[-1][-1][0] <= CLUSTER * item[0]:
            clusters[-1].append(item)
        else:
            clusters.append([item])

    def others(w0, extra=()):
        found = [(r, m) for r, m in roots + list(extra) if meta.get(r, (0, ""))[1] != "damped pole"]
        return [(r, m) for r, m in found if abs(r - 1j * w0) < 1e-3 * w0], [r for r, _ in found]

    for cl in sorted(clusters, key=lambda c: -sum(m for _, m, _ in c)):
        found = []
        for w0, mult, inf in sorted(cl, key=lambda t: -t[1]):
            group, taken = others(w0, [(r, m) for r, m, _ in found])
            hit = damped_from(prob, p0, pvec, w0, mult, max(1e-13, 2 * inf.error / w0), group, taken)
            if hit is None:
                found = None
                break
            err = max(hit[1], inf.error if mult > 1 else 0.0, np.finfo(float).eps * w0)
            found.append((hit[0], mult, (err, inf.method)))
        if found is None:
            w_first = cl[0][0]
            if len(cl) == 1:
                raise ModelError(model.source, "modes",
                                 f"damped search from the undamped mode at {w_first / (2 * math.pi):.6g} Hz did not converge")
            total = sum(m for _, m, _ in cl)
            wc = sum(w * m for w, m, _ in cl) / total
            spread = cl[-1][0] - w_first + max(inf.error for _, _, inf in cl)
            group, taken = others(wc)
            hit = damped_from(prob, p0, pvec, wc, total, max(1e-13, 2 * spread / wc), group, taken)
            if hit is None:
                raise ModelError(model.source, "modes", f"damped search from the undamped modes at "
                                 f"{w_first / (2 * math.pi):.6g} Hz (a group of {total}) did not converge")
            method = max((inf.method for _, _, inf in cl), key=METHOD_RANK.get)
            found = [(hit[0], total, (max(hit[1], spread), method))]
        for s_, mult, (err, method) in found:
            if w_lo <= abs(s_) <= w_hi:
                roots.append((s_, mult))
                meta[s_] = (err, method, None, 0)
    return roots, meta


def refine_damped_groups(prob, roots, meta, origin):
    """The damped roots closer than :data:`~e2esus.analysis.mode_clusters.GROUP` solved together on the
    final ``D`` (:func:`~e2esus.analysis.mode_clusters.refine_groups`); ``meta`` and ``origin`` follow."""
    # (the modes at a wire's pole are no zeros of D; beside it, D is rounding: the pencil's roots stay)
    skip = [s for s, _ in roots if meta.get(s, (0.0, ""))[1] in ("damped pole", "window")]

    def secant_deflated(z, m, rest):
        prob.deflate_roots = rest
        steps = []
        try:
            s, ok = secant(prob, z, steps=steps, mult=m, tol=1e-13, maxit=200)
        finally:
            prob.deflate_roots = []
        return s, ok, steps[-1] if steps else abs(z)

    errors = {s: meta.get(s, (0.0,))[0] for s, _ in roots}
    new, changed = refine_groups(roots, errors, lambda s: log_det(prob, s), secant_deflated, skip)
    for s_new, (old, err) in changed.items():
        _, method, at, k = meta.get(old, (0.0, "double", None, 0))
        meta[s_new] = (err, method, at, k)
        if old in origin:
            origin[s_new] = origin[old]
    return sorted(new, key=lambda t: abs(t[0]))
