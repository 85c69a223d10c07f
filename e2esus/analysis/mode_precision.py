r"""Accuracy of the mode finder's roots: 30-digit inertia and determinant, error estimates, damped poles.

Next to a pole ``p`` of ``T``'s entries (a wire's fixed-fixed frequency)
the flexibility ``K(w) = -T(i w)/w^2`` holds entries of size
``|A|^2 / |w - p|``; in double precision its small eigenvalues, the ones
whose signs count the modes, are then known only to ``eps / delta`` of
their natural size (``delta = |w/p - 1|``).  A mode closer to the pole
than about ``sqrt(eps) = 1.5e-8`` relative (the uncoupled members of a
violin group of identical wires sit exactly at it, the weakly coupled ones
within 1e-8) is therefore not resolved in double precision: counts there
come from :func:`mp_inertia_det` on ``K`` built in 30-digit arithmetic
(whose resolution is ``1e-30 / delta``; the elimination itself in
double-double arithmetic, :func:`dd_inertia_det`, about 32 digits at numpy
speed), and a simple root bracketed there is refined on the sign of that
determinant.

Every root carries an error estimate (:func:`conditioning_error`): the
root's last Brent step, and the distance over which rounding of the matrix
can move its smallest singular value through zero (``eps ||T|| / |d
sigma_min / d omega|``).

A mode exactly at a pole leaves both bodies at rest (its wires' end forces
cancel); damping of the bodies or the loops does not move it, only the
wires' own loss does, and it stays at the damped wire's pole, where the
hyperbolic argument is ``z(s) = +-i n pi`` (``+-i (n + 1/2) pi`` for a
``cosh`` pole).  :func:`damped_pole` solves that scalar equation.
"""

from __future__ import annotations

import math

from dataclasses import dataclass

import numpy as np

from .closed_loop_pencil import rounding_error

__all__ = ["CAREFUL_ABOVE", "CAREFUL_MAX_ROWS", "MERGE_FACTOR", "MERGE_MAX", "METHOD_RANK", "RootInfo",
           "conditioning_error", "damped_pole", "dd_inertia_det", "det_error", "merge_degenerate", "mp_inertia_det",
           "mp_polish", "pole_factor", "root_error", "rounding_estimate"]

EPS = float(np.finfo(float).eps)


def mp_inertia_det(K):
    """Negative count, determinant sign and ``log |det|`` of a real symmetric mpmath matrix.

    Symmetric elimination with Bunch-Parlett pivoting (the largest diagonal
    entry when it is at least ``alpha = (1 + sqrt 17)/8`` times the largest
    off-diagonal one, else the 2 x 2 block of that off-diagonal entry), in
    the caller's mpmath precision.  By Sylvester's law of inertia the
    negative eigenvalues of ``D`` are ``K``'s; ``det K = det D``.

    Parameters
    ----------
    K : mpmath.matrix
        Real symmetric, ``n x n``.

    Returns
    -------
    (int, int, float)
        Number of negative eigenvalues, sign of the determinant (0 for an
        exactly singular ``K``) and natural log of its magnitude
        (``-inf`` when singular).
    """
    import mpmath

    n = K.rows
    A = [[K[i, j] for j in range(n)] for i in range(n)]
    live = list(range(n))
    alpha = (1 + mpmath.sqrt(17)) / 8
    neg, sign, logabs = 0, 1, mpmath.mpf(0)
    while live:
        d, i = max((abs(A[k][k]), k) for k in live)
        off = max(((abs(A[a][b]), a, b) for a in live for b in live if a < b), default=(mpmath.mpf(0), -1, -1))
        if d >= alpha * off[0]:
            if d == 0:
                live.remove(i)       # an exact zero pivot: a zero eigenvalue, not negative
                sign = 0
                continue
            p = A[i][i]
            neg += p < 0
            sign *= -1 if p < 0 else 1
            logabs += mpmath.log(abs(p))
            live.remove(i)
            for a in live:
                f = A[a][i] / p
                if f:
                    row, ri = A[a], A[i]
                    for b in live:
                        row[b] -= f * ri[b]
            continue
        _, i, j = off
        a11, a12, a22 = A[i][i], A[i][j], A[j][j]
        det = a11 * a22 - a12 * a12
        neg += 1 if det < 0 else 2 * int(a11 + a22 < 0)
        sign *= -1 if det < 0 else 1
        logabs += mpmath.log(abs(det))
        live.remove(i)
        live.remove(j)
        for a in live:
            x, y = A[a][i], A[a][j]
            fi = (x * a22 - y * a12) / det        # [x y] inv([[a11, a12], [a12, a22]])
            fj = (y * a11 - x * a12) / det
            row, ri, rj = A[a], A[i], A[j]
            for b in live:
                row[b] -= fi * ri[b] + fj * rj[b]
    return int(neg), int(sign), (float(logabs) if sign != 0 else -math.inf)


def conditioning_error(matrix, w, step=0.0, h=1e-7):
    """Error estimate (rad/s) of a root ``w`` of ``det M(w)`` from its last step and the conditioning.

    The smallest singular value of ``M`` passes through zero at the root
    with slope ``|d sigma_min / d omega|``; rounding the matrix moves it
    by about ``eps ||M||_2``, hence the root by their ratio.  The larger of
    that and ``step`` (the root finder's last step or final bracket) is
    returned.

    Parameters
    ----------
    matrix : callable
        ``matrix(w)`` -> the real square matrix at ``w`` (rad/s).
    w : float
        Root, rad/s.
    step : float
        Last step of the root finder, rad/s.
    h : float
        Relative step of the slope's central difference.

    Returns
    -------
    float
        Estimated absolute error of ``w``, rad/s (``inf`` if it cannot be estimated).
    """
    try:
        sv = [np.linalg.svd(matrix(x), compute_uv=False) for x in (w * (1 - h), w, w * (1 + h))]
    except (ValueError, np.linalg.LinAlgError):
        return math.inf
    if not all(np.all(np.isfinite(v)) for v in sv):
        return math.inf
    # |sigma_min| is V-shaped at a simple root: the slope from the two sides' values
    slope = (sv[0][-1] + sv[2][-1]) / (2 * h * w)
    if slope <= 0:
        return math.inf
    return float(max(step, EPS * sv[1][0] / slope, EPS * w))


def mp_polish(prob, s, rel=1e-9):
    """A simple root ``s`` (rad/s) of ``det T`` refined in 30-digit arithmetic: the secant on the
    determinant of the conditioned joint form's 30-digit ``T(s)`` (:meth:`Problem.mp_T`), from ``s`` and
    ``s + rel |s| (1 + i)``.

    For a root known in double precision to ``e`` (relative), each secant step leaves about the product of
    the last two errors: ``e rel``, then ``e^2 rel``; from ``e`` = 1e-8 the third determinant is the last.

    Parameters
    ----------
    prob : Problem
    s : complex
        The root in double precision, rad/s.
    rel : float
        Relative offset of the second start.

    Returns
    -------
    (complex, float) or None
        The root (rad/s) and its last step (rad/s), or ``None`` if the determinant did not change between
        two points or the steps did not fall below 1e-12 of ``|s|`` within four.
    """
    import mpmath

    with mpmath.workdps(30):
        def det(z):
            return mpmath.det(prob.mp_T(z))

        z0 = mpmath.mpc(complex(s).real, complex(s).imag)
        z1 = z0 + rel * abs(z0) * mpmath.mpc(1, 1)
        f0, f1 = det(z0), det(z1)
        step = mpmath.mpf(0)
        for _ in range(4):
            if f1 == f0:
                return None
            z2 = z1 - f1 * (z1 - z0) / (f1 - f0)
            step = abs(z2 - z1)
            z0, f0, z1 = z1, f1, z2
            if step <= mpmath.mpf("1e-12") * abs(z2):
                # (the next step would be below 1e-20 of |s|: z2 is the root to far below a double)
                return complex(z1), float(step)
            f1 = det(z1)
    # no superlinear convergence: a double root, or two closer than the starts (the active platform's real
    # roots at 0.10-0.11 Hz, 2e-7 from their neighbours, where four steps left the secant 1e-6 away)
    return None


#: on the reference path a damped root whose error estimate is above this (relative) is refined on the
#: 30-digit determinant (:func:`~e2esus.analysis.mode_precision.mp_polish`) ...
CAREFUL_ABOVE = 1e-9
#: ... where the joint form has at most this many rows (its determinant costs ``n^3 / 3`` operations in
#: software arithmetic: about 1 s at 84 rows).  (On the compiled path the same roots, whose estimates are
#: the secant's restarts, were 1e-15 and 2.4e-14 from the 30-digit roots on the tapered and thermal 3-D
#: quads; refining them there cost 8 s a model, and 80-100 s on the damped quad and the active platform.)
CAREFUL_MAX_ROWS = 100

#: relative radius of the circle on which the rounding of ``log D`` beside a damped root is measured ...
ROUNDING_CIRCLE = 1e-7
#: ... or this fraction of the distance to the nearest other root or pole, if less: that root's terms
#: ``(rho / d)^k / k`` alias into the 16 samples' negative orders from ``k = 9`` on, below 1e-16 here
ROUNDING_CLEAR = 0.02


def rounding_estimate(logd, s, mult, others=(), poles=None):
    """The error (rad/s) of a damped root ``s`` of ``D`` from the rounding of ``log D`` on a small circle about
    it (:func:`~e2esus.analysis.closed_loop_pencil.rounding_error`).

    The circle's radius is :data:`ROUNDING_CIRCLE` of ``|s|``, or less, so that it encloses no other line
    and no pole of the wires' entries: at most :data:`ROUNDING_CLEAR` of the distance to the nearest.  (A first-order bound
    from ``T``'s conditioning, ``eps ||T||_F / |y^H T' x|``, was tried first; on the 3-D quad's violin lines
    beside the wires' poles it gave 1e-7 to 1.5e-3 (relative), where the two paths' roots agree to 1e-15:
    the rounding of the large entries there moves the poles, and the roots with them.)

    Parameters
    ----------
    logd : callable
        ``z -> log D(z)``, complex, ``z`` in rad/s.
    s : complex
        The root, rad/s.
    mult : int
        Its multiplicity.
    others : sequence of complex
        The other roots (rad/s).
    poles : sequence of float, optional
        Poles of the wires' entries on the axis, rad/s.

    Returns
    -------
    float
        The estimate, rad/s; 0 where it cannot be made (a neighbour closer than 1e-13 relative, or
        ``log D`` not finite on the circle).
    """
    near = [abs(s - q) for q in others] + [abs(abs(s) - p) for p in (poles or [])]
    rel = min([ROUNDING_CIRCLE] + [ROUNDING_CLEAR * d / abs(s) for d in near if d > 0])
    if rel < 1e-13:
        return 0.0
    err = rounding_error(logd, s, rel=rel, mult=mult)
    return err if math.isfinite(err) else 0.0


def pole_factor(z, kind, n):
    """``(z^2 + c^2) / c^2`` with ``c = n pi`` (``sinh``) or ``(n + 1/2) pi`` (``cosh``): one harmonic's zero.

    Analytic, with simple zeros at ``z = +-i c`` only: multiplied into
    ``det T`` to the pole's order it removes that pole of the entries (and
    follows it off the axis when the wire's argument becomes complex).
    """
    c = (n + (0.5 if kind == "cosh" else 0.0)) * math.pi
    return (z * z + c * c) / (c * c)


def damped_pole(zfun, kind, n, s0, tol=1e-15, maxit=60):
    """The damped pole of a wire's entries: the root of ``z(s)^2 + c^2`` near ``s0`` (Newton, complex).

    Parameters
    ----------
    zfun : callable
        ``zfun(s)`` -> the hyperbolic argument ``z`` at the complex ``s`` (rad/s).
    kind : {"sinh", "cosh"}
    n : int
        Harmonic: the pole is at ``z = +-i n pi`` (``sinh``) or ``+-i (n + 1/2) pi`` (``cosh``).
    s0 : complex
        Start, rad/s: the undamped pole ``i p``.
    tol : float
        Relative size of the last step at which the iteration stops.

    Returns
    -------
    (complex, float) or None
        The root and its last step (rad/s), or ``None`` if Newton does not converge.
    """
    s = complex(s0)
    for _ in range(maxit):
        h = 1e-7 * abs(s)
        g = pole_factor(zfun(s), kind, n)
        dg = (pole_factor(zfun(s + h), kind, n) - pole_factor(zfun(s - h), kind, n)) / (2 * h)
        if not (np.isfinite(g) and np.isfinite(dg)) or dg == 0:
            return None
        step = g / dg
        s -= step
        if abs(step) <= tol * abs(s):
            return s, max(abs(step), EPS * abs(s))
    return None


@dataclass
class RootInfo:
    """How an undamped root was found and how well it is known.

    Attributes
    ----------
    error : float
        Estimated absolute error of the angular frequency, rad/s.
    method : str
        ``"double"`` (count and determinant in double precision),
        ``"30-digit"`` (bracketed next to a pole of T's entries, where
        double precision cannot resolve it: counts and determinant in 30
        digits) or ``"pole"`` (modes exactly at a pole, counted across it in
        30 digits: their error is the cut's half-width and the spread of the
        coincident poles).
    at_pole : int
        How many of the root's multiplicity are modes exactly at a pole.
    pole : float or None
        That pole (rad/s).
    """

    error: float
    method: str
    at_pole: int = 0
    pole: float | None = None


METHOD_RANK = {"double": 0, "30-digit": 1, "pole": 2}


#: two roots closer than this many times their estimated rounding errors are one degenerate mode ...
MERGE_FACTOR = 100.0
#: ... but never if farther apart than this (relative): an error estimate that large says the estimate
#: failed (a singular value that stays near zero across the root), not that the modes coincide
MERGE_CAP = 1e-6
#: roots closer than this (relative) are one mode whatever their estimates: the finder's stated resolution
MERGE_MAX = 1e-9


def root_error(prob, w, mult):
    """Estimated rounding error (rad/s) of a root ``w`` of the count's eigenvalue(s).

    ``eigvalsh`` returns the eigenvalues of ``K`` to ``eps ||K||_2``; a root
    moves by that over the eigenvalue's slope ``|d lambda / d omega|``.  The
    ``mult`` eigenvalues nearest zero at ``w`` are the crossing ones; the
    largest of their errors is returned.
    """
    h = 1e-6
    with np.errstate(all="ignore"):
        lam = np.linalg.eigvalsh(prob.K_scaled([w * (1 - h), w, w * (1 + h)]))
    if not np.all(np.isfinite(lam)):
        return MERGE_MAX * w
    idx = np.argsort(np.abs(lam[1]))[:max(1, mult)]
    slope = np.abs(lam[2, idx] - lam[0, idx]) / (2 * h * w)
    norm = float(np.max(np.abs(lam[1])))
    if np.any(slope == 0):
        return MERGE_MAX * w
    return float(max(np.max(np.finfo(float).eps * norm / slope), np.finfo(float).eps * w))


def det_error(prob, w):
    """Error estimate (rad/s) of a root polished on the numeric form's determinant: its last Brent
    step (1e-15 relative) and the conditioning of ``T_n`` (:func:`~e2esus.analysis.mode_precision.conditioning_error`)."""
    err = conditioning_error(prob.numeric_T, w, step=1e-15 * w)
    if math.isfinite(err) and err <= MERGE_CAP * w:
        return err
    # the smallest singular value did not cross zero at the root (a second one stays near zero there:
    # a structurally nearly singular T_n), so its slope says nothing; the count's eigenvalue does
    return min(err, root_error(prob, w, 1))


def merge_degenerate(found, infos):
    """Roots closer than their error estimates merged into one mode of the summed multiplicity.

    Exactly degenerate modes (the x and y pendulum modes of a symmetric
    chain, the uncoupled members of a violin group) come out of the search
    as one root of multiplicity several or as roots a few rounding errors
    apart, depending on the last bits of the arithmetic.  The decision is
    taken here from each root's error estimate (:class:`RootInfo`): roots
    within ``MERGE_FACTOR`` times the sum of their errors (and within ``MERGE_CAP``
    relative of the group's lowest), or within
    ``MERGE_MAX`` relative of the group's lowest (the finder's stated
    resolution: the uncoupled members of a group of identical wires, split
    by 1e-10 where the wires' statics differ in the last digits), are one
    mode (at their mean; at the pole when one of them is a pole's), whose
    error estimate includes the group's spread.

    The modes exactly at a pole of the wires' entries are merged with a
    root beside them only within ``MERGE_MAX``, never by the error
    estimates.  Their place is the pole itself and their number is
    structural (the combinations of the wires' fixed-end modes whose end
    forces cancel on every body: the null space of the bordered residue, or
    the jump of the 30-digit count across the pole); the estimate such a
    line carries is the resolution with which the window told its modes
    from the ones beside it (the unfolded pencil's rounding, 1e-11 of
    ``p``), not an uncertainty of where they are.  ``MERGE_FACTOR`` times
    that reached 2e-9 of the pole and took in, or not, depending on the
    last bits of the pencil, the mode 2.3e-9 above the steel wires' pole
    at 493.73 Hz of the 3-D quad (one of the six of eight violin modes
    that move the bodies; docs/modes.md).

    Returns
    -------
    (list of (float, int), list of RootInfo)
    """
    out, errs, first, own = [], [], None, 0.0
    for (w, m), inf in zip(found, infos):
        if out:
            w0, m0 = out[-1]
            prev = errs[-1]
            # (the members' own estimates: a group's error includes its spread, which would let the next root
            # join because the group is wide, and the next after it, step by step)
            # (a pole's modes: by the finder's resolution alone, see above)
            by_error = (not prev.at_pole and not inf.at_pole and w - w0 <= MERGE_FACTOR * (inf.error + own)
                        and w - first <= MERGE_CAP * w)
            if by_error or w - first <= MERGE_MAX * w:
                pole = prev.pole if prev.pole is not None else inf.pole
                w_new = pole if pole is not None else (w0 * m0 + w * m) / (m0 + m)
                method = max(prev.method, inf.method, key=METHOD_RANK.get)
                out[-1] = (w_new, m0 + m)
                errs[-1] = RootInfo(max(prev.error, inf.error, w - first), method,
                                    prev.at_pole + inf.at_pole, pole)
                own = max(own, inf.error)
                continue
        out.append((w, m))
        errs.append(inf)
        first, own = w, inf.error
    return out, errs


# -- double-double arithmetic (about 32 digits) on numpy arrays: the 30-digit count at compiled speed --------
_SPLIT = 134217729.0        # 2^27 + 1


def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _quick(s, e):
    h = s + e
    return h, e - (h - s)


def _split(a):
    c = _SPLIT * a
    h = c - (c - a)
    return h, a - h


def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _dd_add(xh, xl, yh, yl):
    s, e = _two_sum(xh, yh)
    return _quick(s, e + (xl + yl))


def _dd_mul(xh, xl, yh, yl):
    p, e = _two_prod(xh, yh)
    return _quick(p, e + (xh * yl + xl * yh))


def _dd_div(xh, xl, yh, yl):
    q1 = xh / yh
    ph, pl = _dd_mul(q1, 0.0 * q1, yh, yl)
    rh, rl = _dd_add(xh, xl, -ph, -pl)
    q2 = rh / yh
    ph, pl = _dd_mul(q2, 0.0 * q2, yh, yl)
    rh, rl = _dd_add(rh, rl, -ph, -pl)
    q3 = rh / yh
    h, e = _quick(q1, q2)
    return _dd_add(h, e, q3, 0.0 * q3)


def dd_inertia_det(hi, lo):
    """Negative count, determinant sign and ``log |det|`` of a real symmetric matrix in double-double arithmetic.

    The same Bunch-Parlett elimination as :func:`mp_inertia_det`, each entry
    held as an unevaluated sum ``hi + lo`` of two doubles (about 32
    significant digits), the updates vectorised over the remaining block:
    the 30-digit count next to a pole for a fraction of the cost of
    software floating point.

    Parameters
    ----------
    hi, lo : ndarray
        ``(n, n)`` leading and trailing parts of the matrix (``hi + lo``, ``|lo| <= ulp(hi)/2``).

    Returns
    -------
    (int, int, float)
        As :func:`mp_inertia_det`.
    """
    Ah = np.array(hi, dtype=float)
    Al = np.array(lo, dtype=float)
    n = Ah.shape[0]
    live = np.ones(n, dtype=bool)
    alpha = (1 + math.sqrt(17)) / 8
    neg, sign, logabs = 0, 1, 0.0
    while live.any():
        idx = np.nonzero(live)[0]
        d = np.abs(np.diagonal(Ah)[idx])
        i = int(idx[int(np.argmax(d))])
        sub = np.abs(Ah[np.ix_(idx, idx)])
        np.fill_diagonal(sub, 0.0)
        k = int(np.argmax(sub)) if len(idx) > 1 else 0
        off = float(sub.flat[k]) if len(idx) > 1 else 0.0
        if float(np.max(d)) >= alpha * off:
            ph, pl = Ah[i, i], Al[i, i]
            live[i] = False
            if ph == 0:
                sign = 0
                continue
            neg += ph < 0
            sign *= -1 if ph < 0 else 1
            logabs += math.log(abs(ph)) + math.log1p(pl / ph)
            rest = np.nonzero(live)[0]
            if len(rest) == 0:
                continue
            fh, fl = _dd_div(Ah[rest, i], Al[rest, i], np.full(len(rest), ph), np.full(len(rest), pl))
            rh, rl = Ah[i, rest], Al[i, rest]
            uh, ul = _dd_mul(fh[:, None], fl[:, None], rh[None, :], rl[None, :])
            blk = np.ix_(rest, rest)
            Ah[blk], Al[blk] = _dd_add(Ah[blk], Al[blk], -uh, -ul)
            continue
        a, b = int(idx[k // len(idx)]), int(idx[k % len(idx)])
        h11, l11, h12, l12, h22, l22 = Ah[a, a], Al[a, a], Ah[a, b], Al[a, b], Ah[b, b], Al[b, b]
        xh, xl = _dd_mul(h11, l11, h22, l22)
        yh, yl = _dd_mul(h12, l12, h12, l12)
        dh, dl = _dd_add(xh, xl, -yh, -yl)
        neg += 1 if dh < 0 else 2 * int(h11 + h22 < 0)
        sign *= -1 if dh < 0 else 1
        if dh == 0:
            return neg, 0, -math.inf
        logabs += math.log(abs(dh)) + math.log1p(dl / dh)
        live[a] = live[b] = False
        rest = np.nonzero(live)[0]
        if len(rest) == 0:
            continue
        xh_, xl_ = Ah[rest, a], Al[rest, a]
        yh_, yl_ = Ah[rest, b], Al[rest, b]
        m = len(rest)
        D = (np.full(m, dh), np.full(m, dl))
        # [fi fj] = [x y] inv([[a11, a12], [a12, a22]])
        t1 = _dd_mul(xh_, xl_, np.full(m, h22), np.full(m, l22))
        t2 = _dd_mul(yh_, yl_, np.full(m, h12), np.full(m, l12))
        fih, fil = _dd_div(*_dd_add(t1[0], t1[1], -t2[0], -t2[1]), *D)
        t1 = _dd_mul(yh_, yl_, np.full(m, h11), np.full(m, l11))
        t2 = _dd_mul(xh_, xl_, np.full(m, h12), np.full(m, l12))
        fjh, fjl = _dd_div(*_dd_add(t1[0], t1[1], -t2[0], -t2[1]), *D)
        blk = np.ix_(rest, rest)
        u1 = _dd_mul(fih[:, None], fil[:, None], Ah[a, rest][None, :], Al[a, rest][None, :])
        u2 = _dd_mul(fjh[:, None], fjl[:, None], Ah[b, rest][None, :], Al[b, rest][None, :])
        uh, ul = _dd_add(u1[0], u1[1], u2[0], u2[1])
        Ah[blk], Al[blk] = _dd_add(Ah[blk], Al[blk], -uh, -ul)
    return int(neg), int(sign), (float(logabs) if sign != 0 else -math.inf)
