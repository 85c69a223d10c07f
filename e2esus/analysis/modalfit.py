r"""A state space from the model's modes: exact poles in the band, a fitted remainder outside it.

The default construction of :func:`e2esus.analysis.statespace.fit_statespace`.

**Poles.**  Every resonance in the band is a root of ``det T(s)``; the mode
finder (:meth:`e2esus.model.Model.modes`) returns them to far better than
their bandwidth, so they are taken as they are and never moved: each costs
two states per independent mode shape (``multiplicity``, at most
``min(n_outputs, n_inputs)``), and every in-band eigenvalue of ``A`` is a
physical mode.  A mode the channels do not see (the sway modes in the
vertical response of a symmetric chain) costs nothing: see
:func:`_visible`.  What lies outside the band — the violin modes above it,
in a model with exact wires infinitely many — is seen inside the band only
as a function with no pole there.  It is represented by the direct term
``D`` and ``n`` fitted pole pairs above the band; ``n`` is the smallest of
``0 ... max_pairs`` whose fit is within the tolerance.  So the order is
``2 x (modes seen) + 2 n`` states for one output or one input.

**Why this order.**  Near the top of the band the remainder is dominated
by the first mode above it (for the simple pendulum over 0.05-400 Hz the
violin mode at 442.5 Hz, 1.1 times the band edge), and the rest of the
violin series, from 516 Hz on, is a smooth function of ``omega^2`` that
rational functions approximate with an error falling geometrically with
the number of pole pairs.  For that pendulum (largest relative error of
any entry, ``gamma/rho = 1``) ``D`` alone leaves 0.2, one pair 4e-4, two
pairs 1.5e-6, three 2e-8: at ``tol = 1e-6`` the order is ``2 x 6 + 2 x 3 =
18`` states.  At ``gamma/rho = 0.01`` (Q up to 2e6) three pairs are within
5.5e-7 of the pendulum's closed form (eq. (21) in 30-digit arithmetic);
the double-precision response the fit is measured against is itself off
by up to 1.2e-6 at the peaks there, at most half of what the tolerance
allows (below).

**Sixteen states (two pairs) are not within 1e-6.**  Two pairs give 1.5e-6
at either damping (against the closed form: 1.47e-6 at ``gamma/rho = 1``,
1.54e-6 at 0.01; 16 states at ``tol = 2e-6`` or with ``pairs = 2``).  The
error is that of a best approximation, not of the search: it sits in the
real part of the suspension-point channel (its imaginary part is below 1% of
it, so the damping plays no role: the two pairs end at 443.08 and 489.33 Hz
for both dampings) and equioscillates at more than 15 points across the
whole band, from the static response at 0.05 Hz (``|H| = 1``) to between the
violin modes (``|H|`` down to 3e-5).  Measured at ``gamma/rho = 0.01`` on
the fit grid, in units of ``tol`` plus twice the rounding: the fit as made
1.52-1.65 (by its start); 300 Lawson rounds for its poles 1.467; the poles
then moved by a direct search on the minimax error 1.44 (1.44 at
``gamma/rho = 1`` too); some 200 starting pairs, also below the band's top
(from 0.02 of it) and heavily damped, 1.46-1.48 or worse local minima
(105, 145); a pair and two real poles (44 starts) 105 or worse, four real
poles 2e4; the two pairs at the physical modes 442.5 and 516 Hz 69.  The
in-band residues are refitted with the remainder already, and letting the
in-band poles move (to first order: a double-pole column for every mode)
gives nothing (1.50, moves of 2e-6 of a bandwidth).  No error allowance is
at stake: where the two-pair error is largest the response's relative
rounding is below 1e-9.

**Fit.**  Variable projection: for given out-of-band poles the residues
and direct terms of every channel follow by weighted linear least squares
(weights ``1/|H|``: the relative error; basis ``1/(s - p)`` in the
frequency scaled by the band's top, columns scaled to unit norm), and the
out-of-band poles — ``p = omega_e e^b (-e^a + i)`` with ``b >= 0`` (at or
above the band's top ``omega_e``) and a damping ratio ``e^a`` not below the
lightest in-band mode's — minimise the weighted residual
(:func:`scipy.optimize.least_squares`), starting from the first modes
above the band.  :data:`LAWSON_ROUNDS` Lawson rounds (the weights of the
squared residuals multiplied by the error in units of what each sample
allows) turn the least squares into a near-minimax fit, the measure the
tolerance is stated in.  The fit's sharp zeros (anti-resonances narrower
than five grid spacings) are sampled and the fit repeated there.

**Decisions.**  The allowed error at a sample is ``tol`` plus twice the
exact response's own rounding there (its change when the frequency moves
by one unit in the last place: ~1e-6 at a mode of Q ~ 1e6, where no fit
can do better than the reference).  Every count is fixed; what depends on
a comparison — ``n``, and which modes are seen — is decided with margins
of decades in the shipped models (the score of the chosen ``n`` is ~0.02
for the pendulum, that of ``n - 1`` ~1.5; a mode seen and one not differ
by nine decades), not by the last bits of the least squares.

**Ranks.**  With several outputs and inputs the residue matrix of a simple
mode is rank one (mode shape times participation).  In-band residues are
truncated to their mode's multiplicity in the metric of the relative error
and refitted by alternating linear least squares (right factors, then left
factors and ``D``), inside the fit of the out-of-band poles; out-of-band
pairs keep the full rank ``min(n_outputs, n_inputs)`` (they stand for many
modes).  This is correct but slow (minutes for 2 x 3 channels), so
:func:`~e2esus.analysis.statespace.fit_statespace` uses vector fitting
for several outputs and several inputs.

**Below the band.**  No search is made below ``fmin``: a response with
poles below the band (a free body) is not what this construction is for,
and :func:`~e2esus.analysis.statespace.fit_statespace` falls back to vector
fitting when the modal fit misses the tolerance.
"""

from __future__ import annotations

import numpy as np

from ..errors import E2esusError
from .vectorfit import (FIT_OFFSETS, Grid, coef_to_residues, evaluate, fit_coef, fit_left, max_error, peak_points,
                        residues_to_coef, scaled_residue_svds, truncated_factors)

__all__ = ["ModalFit", "fit_modal"]

#: Lawson rounds turning the weighted least squares into a near-minimax fit
LAWSON_ROUNDS = 10
#: starting frequencies of the out-of-band pairs, in units of the band's top
_START = (1.1, 1.3, 1.7, 2.5, 4.0, 8.0)
#: the error allowed at a sample beyond ``tol``, in units of the reference's own rounding there (the change of the
#: exact response when the frequency moves by one unit in the last place)
_NOISE = 2.0
#: with two pairs or more an error above this multiple of the tolerance stops the search
_HOPELESS = 1e3
#: grid refinements at the fits' sharp zeros
_REFINES = 3
#: smallest Lawson weight, relative to the largest
_LAM_FLOOR = 1e-3
#: most evaluations of the residual per nonlinear solve
_MAX_NFEV = 60


class ModalFit:
    """Result of :func:`fit_modal`.

    Attributes
    ----------
    poles : ndarray
        In-band modes then out-of-band pairs (upper members; real poles real), rad/s.
    residues : ndarray
        ``(n_poles, n_outputs, n_inputs)`` complex residue matrices.
    D : ndarray
        ``(n_outputs, n_inputs)`` direct terms.
    ranks : ndarray of int
        States per pole (per member of a pair).
    n_modes : int
        Number of in-band modes the channels see (the first ``n_modes`` poles).
    hidden : int
        In-band modes the channels do not see (no states).
    pairs : int
        Number of fitted out-of-band pole pairs.
    error : float
        Largest relative error of any entry on the fit grid.
    errors : dict
        ``{pairs: error}`` for every number of pairs tried.
    met : bool
        Whether every entry at every sample is within ``tol`` plus twice the reference's own rounding
        there (see :func:`_score`).
    scores : dict
        ``{pairs: score}`` (``<= 1``: met).
    s, H : ndarray
        The fit grid (rad/s) and the exact response there ``(n_points, n_channels)``.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _free_poles(x, w_edge):
    """Out-of-band poles ``w_edge e^b (-e^a + i)`` from parameters ``x = (a_1, b_1, a_2, b_2, ...)``."""
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    return w_edge * np.exp(x[:, 1]) * (-np.exp(x[:, 0]) + 1j)


def _modal_coef(s, H, W, poles):
    """Direct terms and basis coefficients of every channel, frequencies scaled by ``|s[-1]|``."""
    scale = abs(s[-1])
    X = fit_coef(s / scale, H, W, poles / scale)
    X[1:] *= scale                       # residues scale with the frequency unit
    return X


def _ranked_coef(s, H, W, poles, ranks=None, shape=None):
    """Direct terms and basis coefficients, the residues at ``ranks`` (``None``: full) for the channels' ``shape``."""
    X = _modal_coef(s, H, W, poles)
    if ranks is None:
        return X
    res, D = _fixed_rank(s, H.reshape((-1,) + shape), W.reshape((-1,) + shape), poles, X, ranks)
    return np.vstack([D.reshape(1, -1), residues_to_coef(poles, res)])


def _residual(x, s, H, W, lam, fixed, w_edge, ranks=None, shape=None):
    """Weighted residual of the best residues for the out-of-band poles ``x`` (at ``ranks``, if given)."""
    poles = np.concatenate([fixed, _free_poles(x, w_edge)])
    Wl = W * lam
    r = (evaluate(s, poles, _ranked_coef(s, H, Wl, poles, ranks, shape)) - H) * Wl
    return np.concatenate([r.real.ravel(), r.imag.ravel()])


def _fit_pairs(s, H, W, fixed, x0, w_edge, zeta_min, allowed, ranks=None, shape=None):
    """Out-of-band pole parameters by variable projection with Lawson rounds; ``(x, lam)``."""
    from scipy.optimize import least_squares

    x = np.asarray(x0, dtype=float)
    lam = np.ones_like(W)
    if not x.size:
        return x, lam
    n = x.size // 2
    lo = np.tile([np.log(zeta_min), 0.0], n)
    hi = np.tile([np.log(10.0), np.log(1e3)], n)
    x = np.clip(x, lo + 1e-12, hi - 1e-12)
    for _ in range(LAWSON_ROUNDS):
        sol = least_squares(_residual, x, args=(s, H, W, lam, fixed, w_edge, ranks, shape), bounds=(lo, hi), method="trf",
                            x_scale=1.0, xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=_MAX_NFEV)
        x = sol.x
        poles = np.concatenate([fixed, _free_poles(x, w_edge)])
        # errors in units of what each sample allows (tol plus the reference's rounding there)
        E = np.abs(evaluate(s, poles, _ranked_coef(s, H, W * lam, poles, ranks, shape)) - H) * W / allowed
        top = E.max()
        if not np.isfinite(top) or top == 0:
            break
        # Lawson: the weights of the squared residuals grow with the error
        # (bounded below: no sample is dropped from the fit)
        lam = lam * np.sqrt(E / top)
        lam = np.maximum(lam / lam.max(), _LAM_FLOOR)
    return x, lam


def _fixed_rank(s, H3, W3, poles, X, ranks):
    """Residues truncated to ``ranks`` (scaled SVD) and refitted: right factors, then left factors and ``D``."""
    no, ni = H3.shape[1:]
    res = coef_to_residues(poles, X[1:]).reshape((len(poles), no, ni))
    D = X[0].reshape(no, ni)
    if min(no, ni) == 1:
        return res, D
    left, right = truncated_factors(scaled_residue_svds(s, W3, poles, res), ranks)
    rightT, _ = fit_left(s, H3.transpose(0, 2, 1), W3.transpose(0, 2, 1), poles, [c.T for c in left])
    right = [b.T for b in rightT]
    left, D = fit_left(s, H3, W3, poles, right)
    res = np.array([c @ b for c, b in zip(left, right)]).reshape(res.shape)
    return res, D


def _visible(model, poles, outputs, inputs, tol, backend, params):
    """Which in-band modes the channels see: the fourth difference of ``H`` across the resonance.

    At ``omega + k sigma``, ``k = -2 ... 2``, the fourth difference of a mode's term ``r/(s - p)`` is 2.4
    times its peak ``r/sigma`` and that of a smooth background ``(sigma/omega)^4`` of it; a mode whose
    peak contribution, so measured, is below a tenth of ``tol`` plus 16 times the reference's rounding
    there (the difference's gain on noise) is not seen — a mode of bodies the channels' inputs do not
    move, e.g. the sway modes in the vertical response of a symmetric chain — and costs no states.
    """
    if not len(poles):
        return np.zeros(0, dtype=bool)
    k = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    fz = ((np.abs(poles.imag)[:, None] + k[None, :] * np.abs(poles.real)[:, None]) / (2 * np.pi)).reshape(-1)
    fz = np.where(fz > 0, fz, np.abs(poles.imag).repeat(5) / (2 * np.pi))
    H = model.frequency_response(fz, outputs=outputs, inputs=inputs, backend=backend, params=params)
    H1 = model.frequency_response(np.nextafter(fz, np.inf), outputs=outputs, inputs=inputs, backend=backend,
                                  params=params)
    H, H1 = H.reshape(len(poles), 5, -1), H1.reshape(len(poles), 5, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.abs(H[:, 2])
        d4 = np.abs(H[:, 0] - 4 * H[:, 1] + 6 * H[:, 2] - 4 * H[:, 3] + H[:, 4]) / 2.4
        rel = np.where(mag > 0, d4 / mag, 0.0)
        noise = np.where(np.abs(H) > 0, np.abs(H1 - H) / np.abs(H), 0.0).max(axis=1)
    ok = np.isfinite(rel) & np.isfinite(noise)
    return np.any(ok & (rel > 0.1 * tol + 16 * np.where(ok, noise, 0.0)), axis=1) | ~np.all(np.isfinite(H), axis=(1, 2))


def _allowed(grid, tol, noise):
    """``tol + _NOISE x rounding`` at every sample and entry of the grid.

    ``rounding`` is the relative change of the exact response when the frequency moves by one unit in the
    last place (``noise``: a cache by grid size); at a mode of Q ~ 1e6 it is ~1e-6 itself, and no fit can
    do better than the reference there.
    """
    key = len(grid.s)
    if key not in noise:
        f = np.abs(grid.s) / (2 * np.pi)
        H1 = grid.sample(np.nextafter(f, np.inf))
        mag = np.abs(grid.H)
        with np.errstate(divide="ignore", invalid="ignore"):
            noise[key] = np.where(mag > 0, np.abs(H1 - grid.H) / np.where(mag > 0, mag, 1.0), 0.0)
    return tol + _NOISE * noise[key]


def _score(grid, fit, tol, noise):
    """Largest ``|error| / (tol + _NOISE x rounding)`` of any entry on the grid: within the tolerance if ``<= 1``."""
    s, H = grid.s, grid.H
    poles, res, D, _ = fit
    X = np.vstack([D.reshape(1, -1), residues_to_coef(poles, res)])
    E = np.abs(evaluate(s, poles, X) - H) * grid.W
    return float(np.max(E / _allowed(grid, tol, noise)))


def _error(s, H, W, poles, res, D):
    X = np.vstack([D.reshape(1, -1), residues_to_coef(poles, res)])
    return max_error(s, H, W, poles, X)


def fit_modal(model, f, outputs, inputs, tol, backend="numpy", params=None, max_pairs=3, pairs=None):
    """State space from the model's in-band modes plus ``n`` fitted pole pairs above the band.

    Parameters
    ----------
    model : Model
        The model.
    f : ndarray
        Log-spaced fit frequencies, Hz (the band is ``f[0] ... f[-1]``).
    outputs, inputs : list of str
        Channels.
    tol : float
        Target for the largest relative error of every entry on the fit grid.
    backend : str
        Backend of the exact response.
    params : dict, optional
        Parameter overrides.
    max_pairs : int
        Most out-of-band pole pairs tried.
    pairs : int, optional
        Use exactly this many out-of-band pairs (no search).

    Returns
    -------
    ModalFit
    """
    fmin, fmax = float(f[0]), float(f[-1])
    modes = model.modes(fmin, fmax, params=params, shapes=False)
    no, ni = len(outputs), len(inputs)
    fixed = np.array([complex(md.s.real, abs(md.s.imag)) for md in modes], dtype=complex)
    mult = np.array([min(int(md.multiplicity), no, ni) for md in modes], dtype=int)
    seen = _visible(model, fixed, outputs, inputs, tol, backend, params)
    fixed, mult = fixed[seen], mult[seen]
    # the grid: log-spaced points plus the peak and flanks of every mode; later the sharp zeros of the fits
    fa = peak_points(fixed, FIT_OFFSETS, (fmin, fmax))
    fg = np.unique(np.concatenate([np.asarray(f, dtype=float), fa]))
    H = model.frequency_response(fg, outputs=outputs, inputs=inputs, backend=backend, params=params)
    H = H.reshape(len(fg), -1)
    ok = np.all(np.isfinite(H), axis=1)

    def sample(fz):
        return model.frequency_response(fz, outputs=outputs, inputs=inputs, backend=backend,
                                        params=params).reshape(len(fz), -1)

    grid = Grid(2j * np.pi * fg[ok], H[ok], sample)
    grid.sampled = fixed.copy()                   # the modes' peaks are on the grid already
    w_edge = 2 * np.pi * fmax
    zetas = [-p.real / abs(p) for p in fixed if p.imag > 0]
    zeta_min = max(min(zetas) if zetas else 1e-6, 1e-9)
    tries = range(max_pairs + 1) if pairs is None else [int(pairs)]
    # starting pairs: the first modes above the band (found in up to twice its top), then standard places
    z0 = np.log(max(1e-3, 2 * zeta_min))
    n_seed = max(tries) if len(tries) else 0
    try:
        above = sorted(model.modes(fmax, 2 * fmax, params=params, shapes=False), key=lambda md: md.frequency)
    except E2esusError:             # too many to search: the standard places
        above = []
    seeds = [[np.log(max(-md.s.real / abs(md.s), 1.01 * zeta_min)), np.log(max(abs(md.s.imag) / w_edge, 1.001))]
             for md in above[:n_seed]]
    errors, results, scores, noise = {}, {}, {}, {}
    chosen, met = None, False
    x = np.zeros(0)
    refines = 0

    def solve(n, starts):
        s, H, W = grid.s, grid.H, grid.W
        H3, W3 = H.reshape(-1, no, ni), W.reshape(-1, no, ni)
        best = None
        for x0 in starts:
            ranks = np.concatenate([mult, np.full(n, min(no, ni), dtype=int)])
            # with several outputs and inputs the out-of-band poles are fitted with the residues at their ranks
            xt, lam = _fit_pairs(s, H, W, fixed, x0, w_edge, zeta_min, _allowed(grid, tol, noise),
                                 *((ranks, (no, ni)) if min(no, ni) > 1 else ()))
            poles = np.concatenate([fixed, _free_poles(xt, w_edge)])
            X = _modal_coef(s, H, W * lam, poles)
            # the residues at the ranks, refitted with the Lawson weights and without (the better kept: with
            # several outputs and inputs the rank constraint can undo what the weights did)
            for Wr in ((W3 * lam.reshape(W3.shape), W3) if min(no, ni) > 1 else (None,)):
                res, D = _fixed_rank(s, H3, Wr, poles, X, ranks)
                e = _error(s, H, W, poles, res, D)
                if best is None or e < best[0]:
                    best = (e, xt, (poles, res, D, ranks))
        return best

    for n in tries:
        # two starts: the pairs of the previous fit and one more; all pairs at their standard starts
        cold = np.array([seeds[k] if k < len(seeds) else [z0, np.log(_START[min(k, len(_START) - 1)])]
                         for k in range(n)]).reshape(-1)
        warm = np.concatenate([x, cold[len(x):]])
        best = solve(n, [cold] if n < 2 else [warm])
        # the fit's anti-resonances sampled (the log grid does not resolve them), and the fit repeated there
        while refines < _REFINES:
            poles, res, D, _ = best[2]
            if not grid.refine(poles, np.vstack([D.reshape(1, -1), residues_to_coef(poles, res)])):
                break
            refines += 1
            best = solve(n, [best[1]])
        errors[n], x, results[n] = best
        scores[n] = _score(grid, best[2], tol, noise)
        if scores[n] <= 1.0:
            chosen, met = n, True
            break
        if n >= 2 and errors[n] > _HOPELESS * tol:
            break
    if chosen is None:              # not met: the fit with the smallest score (the caller may fall back)
        chosen = min(scores, key=scores.get)
    poles, res, D, ranks = results[chosen]
    n = chosen
    return ModalFit(poles=poles, residues=res, D=D, ranks=ranks, n_modes=len(fixed), hidden=int(np.sum(~seen)), pairs=n, error=errors[n],
                    errors=errors, scores=scores, met=met, s=grid.s, H=grid.H)
