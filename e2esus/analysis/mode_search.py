r"""The undamped mode search on the numeric form's inertia: double precision away from the wires' poles.

The reference search (:func:`e2esus.analysis.mode_undamped.undamped_roots`) counts on the conditioned joint form,
whose entries have poles at the wires' fixed-end frequencies and at the rigid bodies' own frequencies
(a body held by the tilted wires' gravity stiffness), and resolves every count near them in 30-digit
arithmetic.  This search counts on the numeric form ``T_n`` (:meth:`~e2esus.assembly.Assembly.for_numerics`)
instead:

* **No poles at the bodies' frequencies.**  The numeric form keeps a bordered body's generalised
  coordinates as unknowns (``[[T_0, E^T G], [G^T E, -M(s)]]``), so its entries are polynomial in the body
  and the inertia of ``T_n(i omega)`` is continuous there.  Between the poles of the wires' entries the
  number of positive eigenvalues of ``T_n(i omega)`` (the negative ones of ``K_n = -T_n / omega^2``)
  drops by one at every resonance and never rises (the Wittrick-Williams count of the stiffness form,
  its ``J_0`` zero for the bodies).  It is read from the pivots of the static-order ``L D L^T`` on the
  compiled kernel (Sylvester's law of inertia), some 4 us a point on the 3-D quad.
* **Windows around the wires' poles.**  Next to a pole ``p`` of the wires' entries,
  ``K_n(omega) = K_reg - A A^T / (omega - p)``, and double precision resolves the small eigenvalues only to
  ``eps / |omega / p - 1|``.  The counts are therefore taken no closer than ``h = 1e-7`` relative to a pole.
  Across the window ``(p (1 - h), p (1 + h))`` the count rises by the rank ``r`` of the residue ``A A^T``
  and drops by one for every mode inside, so the window holds ``c = n(p (1 - h)) - n(p (1 + h)) + r`` modes.
  ``r`` and the modes exactly at ``p`` (wires vibrating between motionless ends: null vectors of the
  bordered ``[[K_reg, A], [A^T, 0]]``) are measured from ``T_n`` at ``p (1 +- 1e-6)``.  When all ``c`` modes
  are at ``p`` the window is done; otherwise (modes within ``1e-7`` of the pole, or an unclear null space)
  that window alone is searched by the reference path, in 30-digit arithmetic, and its modes say so.
* **Damped roots beside a pole.**  :func:`damped_window_roots` takes the same pencil on the complex ``T_n``
  (losses, closed loops) about the pole at those parameters: the mode finder's damped and closed-loop
  roots within ``WINDOW`` of a pole of a wire's hyperbolic functions, on either path, where the secant on
  ``log det T_n`` is rounding.
* **Roots.**  A bracket whose count drops by one holds one simple root, where ``det T_n`` changes sign
  (no pole of the entries inside): Brent's method on the sign and scaled modulus of ``det T_n`` refines it
  to 1e-15.  A bracket whose count drops by more is bisected until its members separate or it is
  narrower than 1e-13 (a degenerate group, reported once with its multiplicity).

The static pivot order has no numerical pivoting.  For most models its inertia is exact to rounding; for
some (a stage on blades, the passive stack on its pads) a pivot's sign is rounding at some frequencies.  So
the first scan is checked against ``eigvalsh`` at 200 points and every bracket whose count drops by one
must hold a sign change of ``det T_n``; a count that rises between two samples (an uncut pole, a model that is not lossless) or any disagreement
sends the whole band to the reference path.
"""

from __future__ import annotations

import math

import numpy as np

from .mode_precision import RootInfo, conditioning_error, merge_degenerate
from .mode_problem import rational_poles

__all__ = ["damped_window_roots", "segment_grid", "undamped_on_inertia", "WINDOW"]

#: relative half-width of the window around a pole of the wires' entries within which nothing is counted
WINDOW = 1e-7


def segment_grid(a, b, n_grid, span):
    """The count grid of the segment ``[a, b]`` (rad/s): its share of ``n_grid`` points over a band of
    ``log`` width ``span``, at least 3, geometric."""
    return np.geomspace(a, b, max(3, int(round(n_grid * math.log(b / a) / span))))
#: roots of the unfolded pencil within this (relative) of the pole are modes exactly at it
POLE_RESOLUTION = 1e-10
#: the smallest relative error claimed for a root next to a pole (the pencil's rounding)
POLE_FLOOR = 1e-13
#: relative step of the samples next to a pole (at most a hundredth of the distance to the next one)
RESIDUE_STEP = 3e-6
#: the residue's eigenvalues above this fraction of the largest make its rank ...
RANK_CUT = 1e-3
#: ... and the next one must be below this fraction (a clear gap), or the window goes to the careful path
RANK_GAP = 1e-4
_GUARD = 1e-11


def _poles(prob, w_lo, w_hi):
    """``[(p, k)]`` of the poles of ``T_n``'s entries in the band (``k``: the hyperbolic argument, or ``na``)."""
    import sympy as sp

    na = len(prob.args)
    poles = [(p, k) for p, k in prob.poles_on_axis(w_lo, w_hi) if w_lo < p < w_hi]
    if prob.data.rational:      # (their stamps: the symbolic assembly; bordered bodies have none here)
        poles += [(p, na) for p, _ in rational_poles(prob.model, prob.pvec, w_lo, w_hi, skip=prob.data.bordered)]
    sub = {k: sp.Float(float(v)) for k, v in zip(prob.parameters, prob.pvec)}
    for el in prob.model.elements:
        poles += [(p, na) for p in el.axis_poles(sub, w_lo, w_hi)]
    poles.sort()
    merged = []
    for p, k in poles:       # coincident poles (identical wires) are one window
        if merged and p <= merged[-1][0] * (1 + 4 * _GUARD):
            continue
        merged.append((p, k))
    return merged


def _windows(poles, w_lo, w_hi):
    """Windows ``[lo, hi, [(p, k), ...]]`` around the poles, overlapping ones joined, clipped to the band."""
    out = []
    for p, k in poles:
        lo, hi = max(w_lo, p * (1 - WINDOW)), min(w_hi, p * (1 + WINDOW))
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
            out[-1][2].append((p, k))
        else:
            out.append([lo, hi, [(p, k)]])
    return out


def _unfolded(prob, p, d):
    r"""The modes within ``WINDOW`` of the pole ``p`` (rad/s) from ``K_n`` at ``p (1 + e)``, ``e = +-d, +-2 d``.


    With ``e = omega / p - 1``, ``K_n = K_0 + e K_1 - B / e`` near the pole (``B = A A^T``, positive
    semi-definite, of the rank ``r`` of the residue).  The four samples give

    .. math::

        K_0 = \frac{4 S_1 - S_2}{6},\quad K_1 = \frac{2 D_2 - D_1}{6 d},\quad B = \frac{(D_2 - 2 D_1) d}{3}

    (``S_k``, ``D_k`` the sums and differences of the samples at ``+-k d``; the pole terms cancel exactly, the
    others are exact to ``O(d^4)``).  ``K_n(e) R = 0`` is the linear pencil of the unfolded matrix

    .. math::

        \left(\begin{pmatrix} K_0 & A\\ A^T & 0\end{pmatrix}
        + e \begin{pmatrix} K_1 & 0\\ 0 & I\end{pmatrix}\right) \begin{pmatrix} R\\ q\end{pmatrix} = 0,
        \quad q = -A^T R / e,

    whose Schur complement is ``K_n(e)``: its eigenvalues ``e`` near zero are the modes next to the pole,
    without evaluating anything closer than ``d``; ``e = 0`` are the modes exactly at it (wires vibrating
    between motionless ends, ``A^T R = 0``).  The rank is taken at the largest gap of ``B``'s spectrum.

    Returns ``(r, [(e, R)], ok)``: the eigenvalues within ``WINDOW`` with their vectors over ``T_n``'s
    unknowns, and whether ``B`` had a clear gap.
    """
    import scipy.linalg as sl

    e = np.array([-2 * d, -d, d, 2 * d])
    w = p * (1 + e)
    T = prob.numeric_matrices(1j * w)["T"].real
    K = -T / (w**2)[:, None, None]
    K = 0.5 * (K + np.swapaxes(K, 1, 2))
    S1, S2 = K[2] + K[1], K[3] + K[0]
    D1, D2 = K[2] - K[1], K[3] - K[0]
    K0 = (4 * S1 - S2) / 6
    K1 = (2 * D2 - D1) / (6 * d)
    B = (D2 - 2 * D1) * d / 3
    lam, U = np.linalg.eigh(0.5 * (B + B.T))
    lam, U = lam[::-1], U[:, ::-1]
    pos = lam[lam > 0]
    if pos.size == 0:
        return 0, [], True
    # the rank: the eigenvalues of the order of the largest (identical wires' residues), far above what the
    # truncation leaves of the neighbouring poles' residues (O((d / gap)^4)) and the rounding
    r = int(np.count_nonzero(pos > RANK_CUT * pos[0]))
    ok = r == pos.size or pos[r] < RANK_GAP * pos[0]
    A = U[:, :r] * np.sqrt(lam[:r])
    alpha = np.linalg.norm(K0, 2) / max(np.linalg.norm(A, 2), 1e-300)
    n = K0.shape[0]
    N0 = np.block([[K0, alpha * A], [alpha * A.T, np.zeros((r, r))]])
    N1 = np.block([[K1, np.zeros((n, r))], [np.zeros((r, n)), alpha**2 * np.eye(r)]])
    vals, vecs = sl.eig(N0, -N1)
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(vals) & (np.abs(vals) <= WINDOW)
    out = sorted(((float(vals[i].real), vecs[:n, i].real.astype(complex)) for i in np.flatnonzero(keep)),
                 key=lambda t: t[0])
    ok = ok and bool(np.all(np.abs(vals[keep].imag) <= 1e-3 * WINDOW))
    return r, out, ok


def _window_modes(prob, p, gap):
    """The modes in the window around the pole ``p`` (rad/s) by :func:`_unfolded` at two steps ``d`` and ``d/2``:
    ``(rank, [(omega, multiplicity, error, vectors)], agree)``; the two steps' results agree or the window is
    left to the careful path.

    Roots within ``POLE_RESOLUTION`` relative of the pole are one entry (the modes at the pole); the others
    one mode each.  The two steps must place every root within ``POLE_RESOLUTION`` of each other.  ``error``: half the difference between the two steps' roots (rad/s;
    rounding, which grows as ``1 / d``, dominates it: the root at ``d / 2`` is off by about twice the root at
    ``d``), for a root beside the pole at least the rounding scale ``eps / d`` of ``p``.
    """
    d = min(RESIDUE_STEP, gap / p / 100)
    r1, m1, ok1 = _unfolded(prob, p, d)
    r2, m2, ok2 = _unfolded(prob, p, d / 2)
    if not (ok1 and ok2) or r1 != r2 or len(m1) != len(m2):
        return r1, [], False
    out = []
    pairs = [(e, e2, v) for (e, v), (e2, _) in zip(m1, m2)]
    if any(abs(e - e2) > POLE_RESOLUTION or (abs(e) <= POLE_RESOLUTION) != (abs(e2) <= POLE_RESOLUTION)
           for e, e2, _ in pairs):
        # the two steps place a root differently (a neighbouring pole's or mode's terms the expansion does
        # not hold): not resolved here
        return r1, [], False
    at = [(e, e2, v) for e, e2, v in pairs if abs(e) <= POLE_RESOLUTION]
    if at:
        # (their distance from the pole is the pencil's rounding, the same as the steps' disagreement)
        err = max(max(0.5 * abs(e - e2) for e, e2, _ in at), POLE_FLOOR) * p
        V = np.linalg.qr(np.array([v for _, _, v in at]).T.real)[0].astype(complex)
        out.append((p, len(at), err, [V[:, j] for j in range(V.shape[1])]))
    for e, e2, v in pairs:
        if abs(e) > POLE_RESOLUTION:
            # at least the rounding scale eps / d, as beside a damped pole (damped_window_roots): the two
            # steps can agree by chance (the HSTS-like triple's root 1.7e-9 above its w3 pole: the steps 7.8e-13
            # apart, the root 1.45e-11 from where the 30-digit counts place it)
            out.append((p * (1 + e), 1, max(0.5 * abs(e - e2), np.finfo(float).eps / d, POLE_FLOOR) * p, [v]))
    return r1, out, True


def _equilibration(A, sweeps=8):
    """Row and column scalings ``(dr, dc)`` that bring the largest entry of every row and column of
    ``dr A dc`` near one (Ruiz's iteration)."""
    n = A.shape[0]
    dr, dc = np.ones(n), np.ones(n)
    for _ in range(sweeps):
        X = np.abs(A * dr[:, None] * dc[None, :])
        rn, cn = X.max(axis=1), X.max(axis=0)
        dr /= np.sqrt(np.where(rn > 0, rn, 1.0))
        dc /= np.sqrt(np.where(cn > 0, cn, 1.0))
    return dr, dc


def _unfolded_complex(prob, center, d):
    r"""The roots of ``det T_n`` within ``WINDOW`` of a pole at ``center`` (rad/s, complex) at ``prob``'s
    parameters: the unfolded pencil of :func:`_unfolded` on the complex (lossy, closed-loop) ``T_n``.

    With ``e = s / center - 1``, ``T_n = K_0 + e K_1 - B / e + O(e^2)`` (``center`` the pole of the wires'
    entries at these parameters: the undamped pole for lossless wires, the damped one otherwise); the same
    four samples ``e = +-d, +-2 d`` give ``K_0``, ``K_1`` and ``B``.  ``B = L R`` from its singular values
    (the rank at the gap, as in :func:`_unfolded`), and ``T_n(e) x = 0`` is the pencil

    .. math::

        \left(\begin{pmatrix} K_0 & -\alpha L\\ \alpha R & 0\end{pmatrix}
        + e \begin{pmatrix} K_1 & 0\\ 0 & -\alpha^2 I\end{pmatrix}\right)
        \begin{pmatrix} x\\ q\end{pmatrix} = 0,\quad q = R x / (\alpha e).

    Nothing is evaluated closer to the pole than ``d``: ``det T_n`` there, which the secant would need, is
    ``e^{-r}`` times the roots' factor, and in double precision the cancellation leaves nothing of that
    factor within about 1e-8 of the pole (its relative rounding ``eps / e^2``).

    Returns ``(r, [e], ok)``: the rank, the eigenvalues within ``WINDOW`` (complex), and whether ``B`` had a
    clear gap.
    """
    import scipy.linalg as sl

    e = np.array([-2 * d, -d, d, 2 * d])
    K = prob.numeric_matrices(center * (1 + e))["T"]
    S1, S2 = K[2] + K[1], K[3] + K[0]
    D1, D2 = K[2] - K[1], K[3] - K[0]
    K0 = (4 * S1 - S2) / 6
    K1 = (2 * D2 - D1) / (6 * d)
    B = (D2 - 2 * D1) * d / 3
    # rows and columns equilibrated on K_0 (a closed loop's rows hold gains of 1e3 and more beside entries of
    # 1e-4: unbalanced, the pencil places the roots 1e-9 off); a constant scaling moves no root
    dr, dc = _equilibration(K0)
    K0, K1, B = (dr[:, None] * X * dc[None, :] for X in (K0, K1, B))
    U, sv, Vh = np.linalg.svd(B)
    if sv.size == 0 or sv[0] == 0:
        return 0, [], True
    r = int(np.count_nonzero(sv > RANK_CUT * sv[0]))
    ok = r == sv.size or sv[r] < RANK_GAP * sv[0]
    L = U[:, :r] * np.sqrt(sv[:r])
    R = np.sqrt(sv[:r])[:, None] * Vh[:r]
    alpha = np.linalg.norm(K0, 2) / max(float(np.sqrt(sv[0])), 1e-300)
    n = K0.shape[0]
    N0 = np.block([[K0, -alpha * L], [alpha * R, np.zeros((r, r))]])
    N1 = np.block([[K1, np.zeros((n, r))], [np.zeros((r, n)), -alpha**2 * np.eye(r)]])
    vals = sl.eig(N0, -N1, right=False)
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(vals) & (np.abs(vals) <= WINDOW)
    return r, sorted((complex(v) for v in vals[keep]), key=lambda z: (z.real, z.imag)), ok


def damped_window_roots(prob, p, center, gap):
    """The roots beside a pole of the wires' entries at ``prob``'s (damped, closed-loop) parameters.

    Within ``WINDOW`` of a pole the secant on ``det T_n`` is rounding (:func:`_unfolded_complex`), so the
    roots there are the unfolded pencil's eigenvalues, from two steps ``d`` and ``d / 2`` that must agree to
    ``POLE_RESOLUTION``.  The modes exactly at the pole (the wires vibrating between motionless ends) are its
    eigenvalues within ``POLE_RESOLUTION`` of zero: the bodies do not move in them, so neither the bodies'
    losses nor the loops move them from ``center``.

    Parameters
    ----------
    prob : Problem
        At the damped (or closed-loop) parameters.
    p : float
        The undamped pole, rad/s.
    center : complex
        The pole at these parameters, rad/s (``1j * p`` for lossless wires).
    gap : float
        Distance to the nearest other pole, rad/s.

    Returns
    -------
    (int, list of (complex, float)) or None
        The number of modes at the pole and the roots beside it with their error estimates (rad/s: half the
        two steps' difference, at least the rounding scale ``eps / d`` of ``|s|``, 7e-11 at ``d = 3e-6``);
        ``None`` when the two steps disagree in rank, in number or by more than ``POLE_RESOLUTION``, or the
        residue's rank is unclear.
    """
    d = min(RESIDUE_STEP, gap / p / 100)
    r1, m1, ok1 = _unfolded_complex(prob, center, d)
    r2, m2, ok2 = _unfolded_complex(prob, center, d / 2)
    if not (ok1 and ok2) or r1 != r2 or len(m1) != len(m2):
        return None
    at1 = [e for e in m1 if abs(e) <= POLE_RESOLUTION]
    at2 = [e for e in m2 if abs(e) <= POLE_RESOLUTION]
    off1 = [e for e in m1 if abs(e) > POLE_RESOLUTION]
    off2 = [e for e in m2 if abs(e) > POLE_RESOLUTION]
    if len(at1) != len(at2) or len(off1) != len(off2):
        return None
    out, left = [], list(off2)
    for e in off1:
        j = int(np.argmin([abs(e - x) for x in left]))
        e2 = left.pop(j)
        if abs(e - e2) > POLE_RESOLUTION:
            return None
        s = center * (1 + e)
        # (the two steps can agree by chance: over last-bit changes of the pole the roots beside the 3-D
        # quad's w2 pole move by up to 1.6e-11, five times less than the rounding scale eps / d)
        out.append((complex(s), max(0.5 * abs(e - e2), np.finfo(float).eps / d) * abs(s)))
    return len(at1), out


def _root(prob, a, b):
    """The simple root in ``(a, b)`` (rad/s) of ``det T_n(i w)``, and its error estimate; ``None`` without a
    sign change."""
    from scipy.optimize import brentq

    fa, ref = prob.det_sign(a)
    fb, _ = prob.det_sign(b, ref)
    if fa == 0:
        return a, math.ulp(a)
    if fb == 0:
        return b, math.ulp(b)
    if (fa > 0) == (fb > 0):
        return None
    root, res = brentq(lambda x: prob.det_sign(x, ref)[0], a, b, xtol=1e-15 * b, rtol=1e-15, full_output=True)
    return root, conditioning_error(prob.numeric_T, root, step=1e-15 * b)


def undamped_on_inertia(prob, w_lo, w_hi, n_grid, reference):
    """Resonances (rad/s) of a lossless problem, ``[(omega, multiplicity)]``, from the inertia of ``T_n``.

    Sets on ``prob`` what the reference search sets (``ranks``, ``pole_orders``, ``pole_modes``,
    ``root_info``, ``pole_list``).

    Parameters
    ----------
    prob : Problem
        With the compiled kernel (:attr:`Problem.factor`) or not (the counts then use ``eigvalsh``).
    w_lo, w_hi : float
        Band, rad/s.
    n_grid : int
        Points of the first scan over the band.
    reference : callable
        ``reference(prob, lo, hi)``: the reference search of a band (the careful path), returning what
        this function returns and setting the same attributes on the ``prob`` it is given.
    """
    na = len(prob.args)
    poles = _poles(prob, w_lo, w_hi)
    prob.pole_list = [p for p, _ in poles]
    windows = _windows(poles, w_lo, w_hi)
    found, info = [], []
    prob.pole_orders, prob.pole_modes = [], {}
    rank_of = {}
    # the segments between the windows, and the counts at their ends
    cuts = [w_lo] + [x for lo, hi, _ in windows for x in (lo, hi)] + [w_hi]
    segments = [(cuts[i], cuts[i + 1]) for i in range(0, len(cuts), 2)]
    span = math.log(w_hi / w_lo)
    checked = False
    try:
        for a, b in segments:
            if b <= a:
                continue
            w = segment_grid(a, b, n_grid, span)
            nw = prob.numeric_count(w)
            if np.any(np.diff(nw) > 0) or (not checked and not prob.counts_agree(w, nw)):
                raise _Inconsistent
            checked = True
            for i in np.nonzero(nw[:-1] > nw[1:])[0]:
                _isolate(prob, w[i], w[i + 1], int(nw[i]), int(nw[i + 1]), found, info)
    except _Inconsistent:
        # the static pivot order's inertia is rounding somewhere in the band (a count that rises, disagrees
        # with eigvalsh, or drops by one where det T_n keeps its sign): the reference path, for the band
        prob.on_reference = True
        return reference(prob, w_lo, w_hi)
    for lo, hi, members in windows:
        n_lo, n_hi = (int(x) for x in prob.numeric_count([lo, hi]))
        ps = [p for p, _ in members]
        gap = min([abs(q - ps[0]) for q in prob.pole_list if q not in ps] + [ps[0]])
        done = len(members) == 1 and lo < ps[0] < hi
        if done:
            p, k = members[0]
            rank, modes, done = _window_modes(prob, p, gap)
            c = n_lo - n_hi + rank
            done = done and c == sum(m for _, m, _, _ in modes)
        if not done:
            # modes the unfolded pencil does not resolve (several poles in the window, an unclear residue):
            # the careful path, in this window only
            sub = prob.with_pvec(prob.pvec)
            out = reference(sub, lo, hi)
            for (x, m), inf in zip(out, [sub.root_info[x] for x, _ in out]):
                found.append((x, m))
                info.append(inf)
            prob.pole_orders += sub.pole_orders
            prob.pole_modes.update(sub.pole_modes)
            for q, kk, _n, jump in sub.pole_orders:
                rank_of.setdefault(kk, []).append(jump)
            continue
        at_pole = sum(m for x, m, _, _ in modes if x == p)
        jump = rank - at_pole
        rank_of.setdefault(k, []).append(jump)
        if k < na:
            prob.pole_orders.append((p, k, prob.harmonic(k, p), jump))
        for x, m, err, vecs in modes:
            if x == p:
                C_R = prob.numeric_matrices(np.array([1j * p * (1 + 1e-9)]))["C_R"][0]
                # over the numeric form's unknowns: the joint reactions (for the labels) made when asked for
                prob.pole_modes[p] = {"numeric": vecs, "outputs": [C_R @ v for v in vecs]}
                info.append(RootInfo(err, "pole", m, p))
            else:
                info.append(RootInfo(err, "double"))
            found.append((x, m))
    prob.ranks = [max(rank_of[k]) if rank_of.get(k) else 1 for k in range(na)]
    order = sorted(range(len(found)), key=lambda i: found[i][0])
    out, infos = merge_degenerate([found[i] for i in order], [info[i] for i in order])
    prob.root_info = dict(zip([w for w, _ in out], infos))
    return out


class _Inconsistent(Exception):
    """The static-order counts and ``det T_n`` disagree in the band: it goes to the reference path."""


def _isolate(prob, a, b, na, nb, found, info, depth=0):
    """The roots in ``(a, b)`` (rad/s) where the count drops from ``na`` to ``nb``, appended to ``found``."""
    stack = [(a, b, na, nb, depth)]
    while stack:
        a, b, na, nb, depth = stack.pop()
        c = na - nb
        if c <= 0:
            continue
        if c == 1:
            hit = _root(prob, a, b)
            if hit is None:
                raise _Inconsistent
            found.append((hit[0], 1))
            info.append(RootInfo(max(hit[1], math.ulp(hit[0])), "double"))
            continue
        if b - a <= 1e-13 * b or depth > 200:
            x = 0.5 * (a + b)
            found.append((x, c))
            info.append(RootInfo(max(b - a, math.ulp(x)), "double"))
            continue
        m = math.sqrt(a * b)
        nm = int(prob.numeric_count([m])[0])
        stack.append((m, b, nm, nb, depth + 1))
        stack.append((a, m, na, nm, depth + 1))
