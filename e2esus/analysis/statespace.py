r"""Rational approximation, state space, digital filters and time-domain simulation.

From an exact (possibly transcendental) frequency response to something a
time-domain simulation can run at a fixed sample rate:

1. **Rational fit with common poles.**  All transfer functions
   ``H_j(s)`` (every output/input pair) are fitted together by relaxed
   vector fitting (Gustavsen's algorithm, the "fast" multi-output form):
   one set of poles ``p_k`` shared by every channel, one residue and direct
   term per channel, ``H_j(s) ~ d_j + sum_k R_kj/(s - p_k)`` (plus the
   conjugate term of every complex pole).  Each channel carries the weights
   ``1/|H_j|``, so what is controlled is the *relative* error of every
   entry, and the small parts of a response with a dynamic range of twenty
   decades are fitted as well as its resonance peaks.  The starting poles
   sit at the resonance peaks of every ``|H_j|`` and just above the band;
   in rounds, all poles are relocated (the per-channel residue unknowns are
   eliminated by a QR factorisation, so the pole relocation is one small
   least-squares problem however many channels there are), residues and
   direct terms follow from the same weighted least squares, and wherever
   the relative error still exceeds the tolerance a pole pair is added at
   its local maxima.  Poles are stable and come in conjugate pairs.  (Plain
   AAA, :class:`scipy.interpolate.AAA`, controls the error relative to the
   largest sample and misses the small resonances.)  For rational models
   (every wire with ``modes = K``) the fit recovers the exact response to
   rounding; for exact wires it is an approximation whose error is measured
   and reported.
2. **Sharp features sampled.**  A log grid does not resolve a mode of
   Q = 2e4 (its half-width is 1/40000 of its frequency, the grid spacing
   ~1/170), and a fitted pole off by a fraction of its bandwidth, or a zero
   of one entry (an anti-resonance) off by a fraction of its width, would
   go unseen while the relative error there is large.  So the exact
   response is also sampled at ``omega + {0, +-1, +-2} sigma`` of every
   fitted resonance ``-sigma + i omega`` in the band and of every in-band
   zero of any channel narrower than five grid spacings (the zeros from the
   generalised eigenvalues of the channel's realisation), the fit continues
   on the merged grid, and this repeats until no new feature appears.
3. **Reduction by pole removal (modal truncation with refit).**  Vector
   fitting leaves poles with negligible residues (pole/zero pairs that
   nearly cancel, typically next to a resonance or an anti-resonance) and,
   for a transcendental response, more poles above the band than needed.
   The weight of a pole is the largest relative contribution
   ``max_{j, f} |R_kj/(s - p_k) + c.c.| / |H_j(f)|`` of its term to any
   channel over the grid.  Poles are removed greedily, lightest first;
   after each removal the residues of all channels are refitted (and, if
   that is not enough, the remaining poles relocated by a few
   vector-fitting iterations, with their moved resonances and zeros
   sampled before the result is judged), and the removal is kept only if
   the largest relative error on the grid stays within the tolerance (or
   within the error of the unreduced fit, if that is larger).  Balanced
   truncation is *not* used: its bound ``2 sum(discarded Hankel singular
   values)`` is an absolute H-infinity bound, while these responses span
   many decades (for the simple pendulum's force channel ``|H|`` falls to
   ~1e-9 m/N at 400 Hz, whereas the smallest Hankel singular value of its
   fit is ~7e-7), so no state could be discarded under a relative
   tolerance; and with Q up to 1e5 the Gramians are nearly singular.
   Removing whole modes by their relative weight, with the error measured
   after every step, is the robust alternative.  No a-priori bound is
   stated; the error is measured (see 5.).
4. **Minimal state space (Gilbert's realisation).**  For every pole the
   residue matrix ``R_k`` (outputs x inputs) is factorised by its singular
   value decomposition, ``R_k = C_k B_k`` with ``rank(R_k)`` columns; a
   real pole gives ``rank(R_k)`` first-order states, a conjugate pair ``2
   rank(R_k)`` states in real 2x2 blocks ``[[sigma, omega], [-omega,
   sigma]]``.  With distinct poles this realisation is minimal
   (controllable and observable).  A simple mode of a suspension has a
   rank-one residue (mode shape times modal participation), while the
   fitted ``R_k`` is full rank by the fit's error; ranks are therefore
   reduced in the metric of the relative error (the SVD of ``R_k`` scaled
   by row and column factors matching the weights ``1/|H_oi|`` its entries
   carry), the factors refitted by linear least squares (``B_k`` for fixed
   ``C_k``, then ``C_k`` for the new ``B_k``), and as many triplets dropped
   as keep the error within the tolerance.  Every mode then costs two
   states however many channels see it — instead of two per channel pair
   when each pair is realised on its own.  (Poles above the band that
   stand for the tail of many violin modes keep higher ranks.)
   python-control's ``minreal``/``balred`` need slycot; nothing here does.
5. **Error report.**  The largest relative error is measured on the fit
   grid and on an independent check grid (``check_density`` points between
   consecutive fit points, plus points at ``omega + {+-0.5, +-1.5, +-3}
   sigma`` of every resonance and sharp zero of the final fit);
   :class:`StateSpaceFit` carries the order, both errors and the order
   before reduction, and prints them.
6. **Digital filter**: the same fitting run in ``z = exp(i 2 pi f/fs)``
   (poles inside the unit circle) on the continuous fit's response up to a
   chosen fraction of Nyquist gives parallel second-order sections that
   match the continuous response there to the fit tolerance — no bilinear
   frequency warping, whose error grows as ``(f/fs)^2`` and is already
   ~1e-3 at a twentieth of Nyquist for a pendulum chain.  Parallel sections
   stay well conditioned at any order (a cascade from polynomial roots does
   not).
7. **Simulation**: run the sections with :func:`scipy.signal.sosfilt` and
   sum.

Conventions follow python-control and scipy.signal: continuous systems in
rad/s, ``sos`` rows ``[b0, b1, b2, a0, a1, a2]`` with ``a0 = 1``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..errors import E2esusError, ModelError
from ..response import atomic_write

__all__ = ["PoleResidueFit", "StateSpaceFit", "fit_rational", "fit_statespace", "DigitalFilter"]


@dataclass
class PoleResidueFit:
    """``H(s) = d + sum_k r_k/(s - p_k)`` for one transfer function.

    Attributes
    ----------
    poles : ndarray
        Real poles and the upper member of every conjugate pair, rad/s.
    residues : ndarray
        Matching residues (conjugate pairs implied).
    d : float
        Direct term.
    """

    poles: np.ndarray
    residues: np.ndarray
    d: float

    def __call__(self, s):
        """Evaluate at Laplace points ``s`` (rad/s)."""
        s = np.asarray(s, dtype=complex)[..., None]
        p, r = self.poles, self.residues
        real = np.abs(p.imag) == 0
        out = self.d + np.sum(np.where(real, r / (s - p), r / (s - p) + np.conj(r) / (s - np.conj(p))), axis=-1)
        return out

    @property
    def order(self):
        """Number of states."""
        return _n_states(self.poles)


def _n_states(poles, ranks=None):
    """States of a pole set: 1 per real pole, 2 per conjugate pair (times the residue ranks)."""
    poles = np.asarray(poles, dtype=complex)
    per = np.where(poles.imag == 0, 1, 2)
    return int(np.sum(per if ranks is None else per * np.asarray(ranks, dtype=int)))


def _stabilise(z, domain):
    """Reflect unstable poles into the stable region (left half-plane, or unit disc for ``"z"``)."""
    z = np.asarray(z, dtype=complex)
    if domain == "s":
        return np.where(z.real > 0, -np.conj(z), z)
    mag = np.abs(z)
    return np.where(mag > 1, 1 / np.conj(np.where(mag > 0, z, 1)), z)


def _split_poles(poles, tol=1e-9, domain="s"):
    """Stable real poles and upper-half-plane members of conjugate pairs.

    In the Laplace domain every pole keeps a damping of at least ``1e-12 |p|``
    (``Q <= 5e11``): a pole exactly on the imaginary axis would make the basis
    infinite at a sample placed on it.
    """
    out = []
    for p in _stabilise(poles, domain):
        if not np.isfinite(p):
            continue
        scale = max(abs(p), 1e-300)
        if domain == "s":
            p = complex(min(p.real, -1e-12 * abs(p)), p.imag)
        if abs(p.imag) <= tol * scale:
            out.append(complex(p.real, 0.0))
        elif p.imag > 0:
            out.append(p)
    # merge duplicates (an eigenvalue solve returns both members of a pair; we keep one)
    out = sorted(out, key=lambda z: (abs(z), z.imag))
    merged = []
    for p in out:
        if merged and abs(p - merged[-1]) <= 1e-9 * max(abs(p), 1e-300):
            continue
        merged.append(p)
    return np.array(merged, dtype=complex)


def _basis(s, poles):
    """Real-coefficient partial-fraction basis: one column per real pole, two per conjugate pair.

    For a pair the columns are ``a + b`` and ``i (a - b)`` with ``a = 1/(s - p)``,
    ``b = 1/(s - conj(p))``: coefficients ``(x, y)`` stand for the residue ``x + i y``.
    """
    cols = []
    for p in poles:
        if p.imag == 0:
            cols.append(1.0 / (s - p))
        else:
            a, b = 1.0 / (s - p), 1.0 / (s - np.conj(p))
            cols.append(a + b)
            cols.append(1j * (a - b))
    return np.array(cols).T.reshape(len(s), -1)


def _columns(poles):
    """Slices of :func:`_basis` columns belonging to each pole."""
    out, k = [], 0
    for p in poles:
        n = 1 if p.imag == 0 else 2
        out.append(slice(k, k + n))
        k += n
    return out


def _coef_to_residues(poles, coef):
    """Complex residues ``(n_poles, ...)`` from real basis coefficients ``(n_columns, ...)``."""
    coef = np.asarray(coef, dtype=float)
    res = np.zeros((len(poles),) + coef.shape[1:], dtype=complex)
    for k, (p, sl) in enumerate(zip(poles, _columns(poles))):
        res[k] = coef[sl.start] if p.imag == 0 else coef[sl.start] + 1j * coef[sl.start + 1]
    return res


def _lstsq(Mr, rr):
    """Column-scaled real least squares (LAPACK gelsy: QR with column pivoting)."""
    from scipy.linalg import lstsq

    scale = np.linalg.norm(Mr, axis=0)
    scale[scale == 0] = 1.0
    x, *_ = lstsq(Mr / scale, rr, lapack_driver="gelsy", check_finite=False)
    return x / scale


def _lstsq_real(M, rhs):
    return _lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]))


def _realisation(poles, residues, ranks=None):
    """Real block-diagonal ``(A, B, C)`` of ``sum_k R_k/(s - p_k)`` (+ conjugates of complex poles).

    Gilbert's realisation: every residue matrix is factorised by its SVD,
    ``R_k = C_k B_k`` with ``r_k`` singular triplets (square roots of the
    singular values on both factors); a real pole gives ``r_k`` states
    ``A = p I``, a conjugate pair ``2 r_k`` states
    ``A = [[sigma I, omega I], [-omega I, sigma I]]``,
    ``B = [Re B_k; -Im B_k]``, ``C = [2 Re C_k, 2 Im C_k]``.  With distinct
    poles and ``r_k = rank(R_k)`` it is minimal.

    Parameters
    ----------
    poles : ndarray
        Real poles and upper members of conjugate pairs (rad/s, or ``z``).
    residues : ndarray
        ``(n_poles, n_outputs, n_inputs)`` complex residue matrices (real for real poles).
    ranks : array_like of int, optional
        Triplets kept per pole; default the numerical rank (singular values
        above ``1e-14`` of the largest; a zero residue gives no state).

    Returns
    -------
    A, B, C : ndarray
        ``(n, n)``, ``(n, n_inputs)``, ``(n_outputs, n)``.
    """
    poles = np.asarray(poles, dtype=complex)
    residues = np.asarray(residues, dtype=complex)
    no, ni = residues.shape[1:]
    As, Bs, Cs = [], [], []
    for k, p in enumerate(poles):
        R = residues[k].real if p.imag == 0 else residues[k]
        U, S, Vh = np.linalg.svd(R, full_matrices=False)
        if ranks is None:
            r = int(np.sum(S > 1e-14 * S[0])) if S.size and S[0] > 0 else 0
        else:
            r = int(ranks[k])
        if r == 0:
            continue
        root = np.sqrt(S[:r])
        c, b = U[:, :r] * root, root[:, None] * Vh[:r]
        eye = np.eye(r)
        if p.imag == 0:
            As.append(p.real * eye)
            Bs.append(b.real)
            Cs.append(c.real)
        else:
            As.append(np.block([[p.real * eye, p.imag * eye], [-p.imag * eye, p.real * eye]]))
            Bs.append(np.vstack([b.real, -b.imag]))
            Cs.append(np.hstack([2 * c.real, 2 * c.imag]))
    n = sum(a.shape[0] for a in As)
    A = np.zeros((n, n))
    k = 0
    for a in As:
        A[k:k + a.shape[0], k:k + a.shape[0]] = a
        k += a.shape[0]
    B = np.vstack(Bs) if Bs else np.zeros((0, ni))
    C = np.hstack(Cs) if Cs else np.zeros((no, 0))
    return A, B, C


def _weights(H):
    """Relative-error weights ``1/|H|`` (0 where ``H = 0``: those samples are not fitted)."""
    mag = np.abs(H)
    with np.errstate(divide="ignore"):
        return np.where(mag > 0, 1.0 / np.where(mag > 0, mag, 1.0), 0.0)


def _vf_step(s, H, W, poles, domain="s"):
    """One relaxed vector-fitting pole relocation with common poles (Gustavsen 2006).

    ``H`` and ``W`` are ``(n_points, n_channels)``.  Per channel the unknowns
    are the residues and direct term of ``sigma H`` and the coefficients of
    ``sigma``; the former are eliminated by a QR factorisation of the
    channel's block, and the ``sigma`` rows of all channels are stacked with
    the relaxation row ``Re sum_s sigma(s) = n_points``.
    """
    Phi = _basis(s, poles)
    N, n = Phi.shape
    Phi1 = np.hstack([Phi, np.ones((N, 1))])
    rows = []
    for j in range(H.shape[1]):
        w = W[:, j]
        if not np.any(w):
            continue
        M = np.hstack([Phi1 * w[:, None], -(H[:, j] * w)[:, None] * Phi1])
        Mr = np.vstack([M.real, M.imag])
        scale = np.linalg.norm(Mr, axis=0)
        scale[scale == 0] = 1.0
        R = np.linalg.qr(Mr / scale, mode="r")
        rows.append(R[n + 1:, n + 1:] * scale[n + 1:])
    wr = np.linalg.norm(W * H) / N
    relax = wr * np.concatenate([Phi.real.sum(axis=0), [N]])
    Mr = np.vstack(rows + [relax[None, :]])
    rr = np.zeros(Mr.shape[0])
    rr[-1] = wr * N
    x = _lstsq(Mr, rr)
    c_sig, d_sig = x[:n], x[n]
    if abs(d_sig) < 1e-8:
        d_sig = 1e-8 if d_sig >= 0 else -1e-8
    # zeros of sigma = eigenvalues of A - b c / d for a realisation of sigma - d (every pole kept)
    A, b, c = _realisation(poles, _coef_to_residues(poles, c_sig)[:, None, None], ranks=np.ones(len(poles)))
    z = np.linalg.eigvals(A - b @ c / d_sig)
    return _split_poles(z, domain=domain)


def _fit_coef(s, H, W, poles):
    """Direct terms and basis coefficients ``(1 + n_columns, n_channels)`` by weighted least squares."""
    Phi = _basis(s, poles)
    M1 = np.hstack([np.ones((len(s), 1)), Phi])
    X = np.zeros((M1.shape[1], H.shape[1]))
    for j in range(H.shape[1]):
        w = W[:, j]
        if np.any(w):
            X[:, j] = _lstsq_real(M1 * w[:, None], H[:, j] * w)
    return X


def _evaluate(s, poles, X):
    return X[0][None, :] + _basis(s, poles) @ X[1:]


def _max_error(s, H, W, poles, X):
    return float(np.max(np.abs(_evaluate(s, poles, X) - H) * W)) if H.size else 0.0


def _pole_weights(s, W, poles, X):
    """Largest relative contribution of every pole's term to any channel on the grid."""
    Phi = _basis(s, poles)
    return np.array([np.max(np.abs(Phi[:, sl] @ X[1 + sl.start:1 + sl.stop]) * W) for sl in _columns(poles)])


def _start_poles(s, H, domain):
    from scipy.signal import argrelmax

    if domain == "s":
        wmax = abs(s[-1])
        extra = [complex(-1.5 * wmax / 100.0, 1.5 * wmax), complex(-abs(s[0]), 0.0)]
    else:
        extra = [0.5 + 0j, 0.999 * s[-1]]
    peaks = sorted({int(k) for j in range(H.shape[1]) for k in argrelmax(np.abs(H[:, j]))[0]})
    return _split_poles(np.array([_new_pole(s[k], domain) for k in peaks] + extra), domain=domain)


def _new_pole(x, domain):
    """A lightly damped starting pole at the sample point ``x``."""
    return complex(-abs(x) / 1000.0, abs(x)) if domain == "s" else 0.999 * x


_VF_PATIENCE = 2       # vector-fitting rounds without a new best fit before the search stops


def _vector_fit(s, H, W, tol, max_order, vf_iterations, max_rounds, domain, initial_poles):
    """Common-pole vector fitting of all channels; the best ``(error, poles, X)`` found.

    At most ``max_rounds`` rounds of ``vf_iterations`` relocations each, and
    the search stops after :data:`_VF_PATIENCE` consecutive rounds that do
    not improve on the best error by a factor of 0.9: with very sharp
    resonances (Q ~ 1e6) the relocation can wander around the tolerance
    while every round adds poles, and each round costs more than the last
    (the least squares grow as ``n_points x n_poles^2``).
    """
    from scipy.signal import argrelmax

    best = None
    stale = 0
    if initial_poles is not None:
        poles = _split_poles(np.asarray(initial_poles, dtype=complex), domain=domain)
        X = _fit_coef(s, H, W, poles)
        best = (_max_error(s, H, W, poles, X), poles, X)
        if best[0] <= tol:
            return best
    else:
        poles = _start_poles(s, H, domain)
    for _ in range(max_rounds):
        for _ in range(vf_iterations):
            poles = _vf_step(s, H, W, poles, domain=domain)
        X = _fit_coef(s, H, W, poles)
        E = (np.abs(_evaluate(s, poles, X) - H) * W).max(axis=1)
        if best is None or E.max() < 0.9 * best[0]:
            stale = 0
        else:
            stale += 1
        if best is None or E.max() < best[0]:
            best = (float(E.max()), poles, X)
        order = _n_states(poles)
        if E.max() <= tol or order + 2 > max_order or stale >= _VF_PATIENCE:
            break
        bad = [k for k in argrelmax(np.concatenate([[0], E, [0]]))[0] - 1 if E[k] > tol]
        bad = sorted(bad, key=lambda k: -E[k])[: max(1, (max_order - order) // 2)][:8]
        poles = np.concatenate([poles, [_new_pole(s[k], domain) for k in bad]])
    return best


def _peak_points(poles, offsets, band):
    """Frequencies (Hz) ``(omega + k sigma)/(2 pi)``, ``k`` in ``offsets``, of every resonance in ``band``."""
    pts = [(p.imag + k * p.real) / (2 * np.pi) for p in poles if p.imag > 0 for k in offsets]
    pts = np.asarray(pts, dtype=float)
    return np.unique(pts[(pts >= band[0]) & (pts <= band[1])])


_FIT_OFFSETS = (-2.0, -1.0, 0.0, 1.0, 2.0)            # resonance samples added to the fit, in units of sigma
_CHECK_OFFSETS = (-3.0, -1.5, -0.5, 0.5, 1.5, 3.0)    # and on the check grid


def _zeros(poles, coef, d):
    """Finite zeros of one channel ``d + basis(s) @ coef`` (generalised eigenvalues of its realisation)."""
    from scipy.linalg import eigvals

    A, b, c = _realisation(poles, _coef_to_residues(poles, coef)[:, None, None], ranks=np.ones(len(poles)))
    n = A.shape[0]
    M = np.block([[A, b], [c, np.array([[d]])]])
    E = np.zeros((n + 1, n + 1))
    E[:n, :n] = np.eye(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = eigvals(M, E)
    return z[np.isfinite(z)]


class _Grid:
    """Fit samples ``s`` (increasing), ``H (n, n_channels)``, weights ``W``; refined at sharp features.

    With ``sample`` (a function of frequencies in Hz returning the exact
    ``(n, n_channels)`` response; Laplace domain only), :meth:`refine` adds
    samples at ``(omega + k sigma)/(2 pi)``, ``k`` in :data:`_FIT_OFFSETS`,
    for every in-band resonance ``-sigma + i omega`` of a fit, and for every
    in-band zero of any channel narrower than five grid spacings (an
    anti-resonance): a log grid resolves neither, and a pole or zero off by
    a fraction of its width would go unseen — the relative error is
    largest there.
    """

    def __init__(self, s, H, sample=None):
        self.s, self.H, self.W = s, H, _weights(H)
        self.sample = sample
        self.band = (abs(s[0]) / (2 * np.pi), abs(s[-1]) / (2 * np.pi))
        self.spacing = float(np.log(abs(s[-1]) / abs(s[0])) / max(len(s) - 1, 1))
        self.sampled = np.zeros(0, complex)

    def features(self, poles, X=None):
        """In-band resonances of ``poles`` and sharp zeros of the channels of ``(poles, X)``, as ``-sigma + i omega``."""
        out = [p for p in poles if p.imag > 0]
        if X is not None and len(poles):
            for j in range(X.shape[1]):
                if not np.any(self.W[:, j]):
                    continue
                z = _zeros(poles, X[1:, j], X[0, j])
                z = z[(z.imag > 0) & (np.abs(z.real) < 5 * self.spacing * np.abs(z.imag))]
                out += [complex(-abs(x.real), x.imag) for x in z]
        lo, hi = 2 * np.pi * self.band[0], 2 * np.pi * self.band[1]
        return [p for p in out if lo <= p.imag <= hi]

    def refine(self, poles, X=None):
        """Sample the unsampled features of a fit (see :meth:`features`); return whether the grid grew."""
        if self.sample is None:
            return False
        new = [p for p in self.features(poles, X)
               if not np.any(np.abs(self.sampled - p) < 0.25 * np.abs(self.sampled.real))]
        fa = _peak_points(new, _FIT_OFFSETS, self.band)
        fa = fa[~np.isin(fa, np.abs(self.s) / (2 * np.pi))]
        self.sampled = np.concatenate([self.sampled, new])
        if not fa.size:
            return False
        Ha = self.sample(fa)
        finite = np.all(np.isfinite(Ha), axis=1)        # not on an undamped pole
        order = np.argsort(np.concatenate([np.abs(self.s), 2 * np.pi * fa[finite]]))
        self.s = np.concatenate([self.s, 2j * np.pi * fa[finite]])[order]
        self.H = np.concatenate([self.H, Ha[finite]])[order]
        self.W = _weights(self.H)
        return True

    def coef(self, poles):
        return _fit_coef(self.s, self.H, self.W, poles)

    def error(self, poles, X):
        return _max_error(self.s, self.H, self.W, poles, X)


_PRUNE_REFINES = 3         # grid refinements during pole removal
_PRUNE_RELOCATIONS = 4     # removal trials that may relocate the remaining poles


def _prune(grid, poles, X, target, domain, relocate=5, tries=4):
    """Remove poles, lightest first, while the error on the grid stays within ``target``.

    After each tentative removal the residues and direct terms of all
    channels are refitted with the remaining poles.  If that misses
    ``target`` and the grid can be refined (``grid.sample``), up to
    ``relocate`` vector-fitting relocations of the remaining poles are
    tried; the moved resonances are sampled before the result is judged
    (relocating on a grid that does not resolve a high-Q resonance can move
    a physical pole by a fraction of its bandwidth unseen), and the current
    fit is refitted on the new samples too.  Of the
    ``tries`` lightest poles the first whose removal keeps the error within
    ``target`` goes, and the search repeats until none can.

    Returns
    -------
    poles, X, error
    """
    err = grid.error(poles, X)
    # bounds: at most _PRUNE_REFINES grid refinements and _PRUNE_RELOCATIONS relocated trials in all
    # (each refinement of a relocated trial can bring new samples, and the next relocation new features:
    # near a response whose own rounding error is ~tol, e.g. Q ~ 1e5-1e6, that never settles)
    refines, relocations = 0, 0
    while len(poles):
        accepted = False
        for k in np.argsort(_pole_weights(grid.s, grid.W, poles, X))[:tries]:
            trial = np.delete(poles, k)
            Xt = grid.coef(trial)
            et = grid.error(trial, Xt)
            moved = trial
            if et > target and grid.sample is not None and relocations < _PRUNE_RELOCATIONS:
                relocations += 1
                n_relocate = relocate
            else:
                n_relocate = 0
            for _ in range(n_relocate):
                moved = _vf_step(grid.s, grid.H, grid.W, moved, domain=domain)
                if _n_states(moved) > _n_states(trial):
                    break
                Xm = grid.coef(moved)
                grew = refines < _PRUNE_REFINES and grid.refine(moved, Xm)
                refines += grew
                if grew:                        # new samples: refit the current fit and the trial on them
                    X = grid.coef(poles)
                    err = grid.error(poles, X)
                    Xm = grid.coef(moved)
                em = grid.error(moved, Xm)
                if em <= target:
                    trial, Xt, et = moved, Xm, em
                    break
            if et <= target:
                poles, X, err, accepted = trial, Xt, et, True
                break
        if not accepted:
            break
    return poles, X, err


#: a fit that cannot meet its tolerance (the reference's own rounding, at Q ~ 1e6) is pruned within this factor of
#: the best error it reached: poles that only chase that rounding go
_FLOOR_MARGIN = 1.5


def _fit(s, H, tol, max_order, vf_iterations, max_rounds, domain, initial_poles, reduce, sample=None,
         prune_tol=None):
    """Fit ``H (n_points, n_channels)`` at ``s``.

    With ``sample`` (see :class:`_Grid`) the vector fit continues on the
    grid refined at its resonances and sharp zeros until no new one appears
    (at most four times).  With ``reduce`` poles are then removed
    (:func:`_prune`) within ``max(prune_tol, error)`` (``prune_tol``
    default ``tol``; a MIMO fit keeps part of ``tol`` for its rank reduction).

    Returns
    -------
    poles, X, error : the (reduced) fit and its largest relative error on the grid
    unreduced : ``(poles, X, error)`` before pole removal
    grid : :class:`_Grid`, the (refined) grid
    """
    from threadpoolctl import threadpool_limits

    grid = _Grid(np.asarray(s, dtype=complex), np.asarray(H, dtype=complex), sample if domain == "s" else None)
    if not np.any(grid.W):
        empty = (np.zeros(0, complex), np.zeros((1, grid.H.shape[1])), 0.0)
        return empty + (empty, grid)
    # the least-squares problems are small: BLAS threads only contend
    with threadpool_limits(limits=1):
        args = (tol, max_order, vf_iterations, max_rounds, domain)
        err, poles, X = _vector_fit(grid.s, grid.H, grid.W, *args, initial_poles)
        for _ in range(4):
            if not grid.refine(poles, X):
                break
            err, poles, X = _vector_fit(grid.s, grid.H, grid.W, *args, poles)
        unreduced = (poles, X, err)
        if reduce:
            poles, X, err = _prune(grid, poles, X, max(tol if prune_tol is None else prune_tol, _FLOOR_MARGIN * err),
                                   domain)
    return poles, X, err, unreduced, grid


def fit_rational(s, h, tol=1e-6, max_order=400, vf_iterations=3, max_rounds=40, domain="s", initial_poles=None,
                 reduce=False):
    """Fit ``h(s)`` on the imaginary axis by a real, stable rational function.

    The relative error ``|fit - h|/|h|`` is what is controlled.  Starting
    poles sit at the local maxima of ``|h|`` (the resonances) and just above
    the band; then, in rounds, all poles are relocated by relaxed vector
    fitting with weights ``1/|h|`` (Gustavsen's algorithm), residues and the
    direct term are fitted by the same weighted least squares, and wherever
    the relative error still exceeds ``tol`` a pole pair is added at the
    local maxima of the error.  The best fit found is returned.

    Parameters
    ----------
    s : ndarray
        Laplace points ``i 2 pi f`` (rad/s), on the positive imaginary axis,
        increasing.
    h : ndarray
        Complex samples of the transfer function there.
    tol : float
        Target for the largest relative error on the samples.
    max_order : int
        Largest number of states.
    vf_iterations : int
        Vector-fitting relocations per round.
    max_rounds : int
        Largest number of rounds.
    domain : {"s", "z"}
        ``"s"``: ``s`` are Laplace points, poles in the left half-plane;
        ``"z"``: ``s`` are points ``exp(i 2 pi f/fs)`` on the unit circle,
        poles inside it (a digital filter).
    initial_poles : array_like, optional
        Starting poles (upper half-plane members of pairs and real poles);
        if the residue fit with them alone meets ``tol``, they are kept
        unchanged.
    reduce : bool
        Then remove poles, lightest first, while the largest relative error
        stays within ``tol`` (see the module docstring, step 2).

    Returns
    -------
    PoleResidueFit
    """
    h = np.asarray(h, dtype=complex)
    poles, X, _, _, _ = _fit(s, h[:, None], tol, max_order, vf_iterations, max_rounds, domain, initial_poles, reduce)
    return PoleResidueFit(poles, _coef_to_residues(poles, X[1:, 0]), float(X[0, 0]))


def _numerical_ranks(poles, residues):
    """Rank of every residue matrix (singular values above 1e-14 of the largest)."""
    out = []
    for p, R in zip(poles, residues):
        S = np.linalg.svd(R.real if p.imag == 0 else R, compute_uv=False)
        out.append(int(np.sum(S > 1e-14 * S[0])) if S.size and S[0] > 0 else 0)
    return np.array(out, dtype=int)


def _fit_left(s, H, W, poles, right):
    """Left factors ``C_k`` and direct terms for fixed right factors ``B_k`` (weighted least squares).

    ``H``, ``W`` are ``(n_points, n_outputs, n_inputs)``; ``right[k]`` is
    ``(r_k, n_inputs)``.  Each output row is one linear problem in the
    entries of the ``C_k`` rows (complex for a conjugate pair, real for a
    real pole) and its direct terms.  Fitting ``B`` for fixed ``C`` is the
    same problem on the transposed channels.

    Returns
    -------
    left : list of ndarray
        ``C_k``, ``(n_outputs, r_k)``.
    D : ndarray
        ``(n_outputs, n_inputs)``.
    """
    N, no, ni = H.shape
    ga = 1.0 / (s[:, None] - poles[None, :])
    gb = 1.0 / (s[:, None] - np.conj(poles)[None, :])
    cols, keys = [np.broadcast_to(np.eye(ni)[None, :, :], (N, ni, ni)).astype(complex)], []
    for k, p in enumerate(poles):
        b = right[k]                                                 # (r, ni)
        if p.imag == 0:
            cols.append(ga[:, k, None, None] * b.real.T[None])       # (N, ni, r)
            keys += [(k, r, 1.0) for r in range(b.shape[0])]
        else:
            u = ga[:, k, None, None] * b.T[None]
            v = gb[:, k, None, None] * np.conj(b).T[None]
            cols += [u + v, 1j * (u - v)]
            keys += [(k, r, 1.0) for r in range(b.shape[0])] + [(k, r, 1j) for r in range(b.shape[0])]
    M = np.concatenate(cols, axis=2)                                 # (N, ni, ni + n_unknowns)
    left = [np.zeros((no, b.shape[0]), dtype=complex) for b in right]
    D = np.zeros((no, ni))
    for o in range(no):
        w = W[:, o, :]
        if not np.any(w):
            continue
        x = _lstsq_real((M * w[:, :, None]).reshape(N * ni, -1), (H[:, o, :] * w).reshape(-1))
        D[o] = x[:ni]
        for (k, r, unit), val in zip(keys, x[ni:]):
            left[k][o, r] += unit * val
    return left, D


def _reduce_ranks(grid, poles, X, target, shape):
    """Low-rank residue matrices within the error ``target`` (Gilbert realisation of few states).

    A simple pole of a suspension's response has a rank-one residue (mode
    shape times modal participation); the fitted residues are full rank
    only by the fit's error.  The rank is judged in the metric of the
    relative error: every residue matrix is scaled by row and column
    factors ``u_o v_i`` that best match (in log, least squares) the largest
    weight ``max_f |1/(s - p_k)| / |H_oi(f)|`` its entries carry, and
    factorised by the SVD of the scaled matrix.  Singular triplets beyond
    the first are dropped, smallest scaled singular value first; after
    truncation the right factors ``B_k`` and then the left ``C_k`` (with the
    direct terms) are refitted by linear least squares, the better of the
    two kept.  The largest prefix of triplets whose removal keeps the
    error on the grid within ``target`` is found by bisection.

    Returns
    -------
    residues : ndarray
        ``(n_poles,) + shape``, of rank ``ranks``.
    D : ndarray
    ranks : ndarray of int
    error : float
        Largest relative error on the grid.
    """
    no, ni = shape
    s = grid.s
    H3, W3 = grid.H.reshape((-1,) + shape), grid.W.reshape((-1,) + shape)
    res = _coef_to_residues(poles, X[1:]).reshape((len(poles),) + shape)
    D = X[0].reshape(shape)
    ranks = _numerical_ranks(poles, res)
    if min(no, ni) == 1 or not len(poles):
        return res, D, ranks, grid.error(poles, X)

    def error(R, Dm):
        return _max_error(s, grid.H, grid.W, poles, np.vstack([Dm.reshape(1, -1), _residues_to_coef(poles, R)]))

    # scaled SVD of every residue matrix
    ga = np.abs(1.0 / (s[:, None] - poles[None, :]))
    design = np.hstack([np.kron(np.eye(no), np.ones((ni, 1))), np.kron(np.ones((no, 1)), np.eye(ni))])
    svds, cand = [], []
    for k, p in enumerate(poles):
        weight = np.max(ga[:, k, None, None] * W3, axis=0)
        logw = np.log(np.where(weight > 0, weight, 1.0))
        uv = np.exp(np.linalg.lstsq(design, logw.reshape(-1), rcond=None)[0])
        u, v = uv[:no], uv[no:]
        R = res[k].real if p.imag == 0 else res[k]
        U, S, Vh = np.linalg.svd(u[:, None] * R * v[None, :], full_matrices=False)
        svds.append((u, v, U, S, Vh))
        cand += [(S[i], k) for i in range(1, ranks[k])]
    cand = [k for _, k in sorted(cand)]

    def attempt(m):
        """Drop the ``m`` smallest triplets, refit; ``(error, residues, D, ranks)``."""
        rk = ranks.copy()
        for k in cand[:m]:
            rk[k] -= 1
        left, right = [], []
        for k, (u, v, U, S, Vh) in enumerate(svds):
            root = np.sqrt(S[:rk[k]])
            left.append((U[:, :rk[k]] * root) / u[:, None])
            right.append((root[:, None] * Vh[:rk[k]]) / v[None, :])
        tH, tW = H3.transpose(0, 2, 1), W3.transpose(0, 2, 1)
        rightT, DT = _fit_left(s, tH, tW, poles, [c.T for c in left])       # B for the truncated C
        right = [b.T for b in rightT]
        left2, D2 = _fit_left(s, H3, W3, poles, right)                      # then C for that B
        best = None
        for lf, Dm in ((left, DT.T), (left2, D2)):
            R = np.array([c @ b for c, b in zip(lf, right)]).reshape(res.shape)
            e = error(R, Dm)
            if best is None or e < best[0]:
                best = (e, R, Dm, rk)
        return best

    lo, hi = 0, len(cand)
    best = (error(res, D), res, D, ranks)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        trial = attempt(mid)
        if trial[0] <= target:
            lo, best = mid, trial
        else:
            hi = mid - 1
    e, R, Dm, rk = best
    return R, Dm, rk, e


def _residues_to_coef(poles, residues):
    """Real basis coefficients ``(n_columns, n_channels)`` from residues ``(n_poles, ...)``."""
    res = np.asarray(residues).reshape(len(poles), -1)
    coef = np.zeros((_n_states(poles), res.shape[1]))
    for p, r, sl in zip(poles, res, _columns(poles)):
        coef[sl] = [r.real] if p.imag == 0 else [r.real, r.imag]
    return coef


@dataclass(repr=False)
class StateSpaceFit:
    """A continuous state-space model fitted to a model's exact response.

    ``H(s) = D + sum_k R_k/(s - p_k)`` (plus the conjugate term of every
    complex pole) with poles common to all channels, realised minimally by
    :meth:`matrices`.

    Attributes
    ----------
    poles : ndarray
        Real poles and upper members of conjugate pairs, rad/s.
    residues : ndarray
        ``(n_poles, n_outputs, n_inputs)`` complex residue matrices (m/m,
        m/N, rad/m ... per second, as the channels).
    D : ndarray
        ``(n_outputs, n_inputs)`` direct terms.
    ranks : ndarray of int
        States per pole and per member of a pair: the rank of its residue matrix.
    outputs, inputs : list of str
        Channel names (order of the rows of ``C`` and columns of ``B``).
    band : (float, float)
        Frequency band of the fit, Hz.
    tol : float
        Tolerance the fit was asked for (largest relative error of every entry on the fit grid).
    fit_error : float
        Largest relative error ``|dH_oi|/|H_oi|`` of any entry on the fit grid.
    error : float
        Largest normwise relative error ``||dH(f)|| / ||H(f)||`` on the
        check grid (``check_density`` points between consecutive fit
        points, plus points across every resonance and sharp zero of the
        fit in the band; ``check_points`` in all).
    check_error : float
        Largest relative error ``|dH_oi|/|H_oi|`` of any entry on the check grid (``>= error``).
    pair_errors : dict
        ``{(output, input): largest relative error of that entry on the check grid}``.
    unreduced_order : int
        States of the vector fit before poles were removed (realised the same way).
    fit_points, check_points : int
        Sizes of the two grids (the fit grid: ``points`` log-spaced
        frequencies and the samples at the fitted resonances).
    """

    poles: np.ndarray
    residues: np.ndarray
    D: np.ndarray
    ranks: np.ndarray
    outputs: list
    inputs: list
    band: tuple
    tol: float = float("nan")
    fit_error: float = float("nan")
    error: float = float("nan")
    check_error: float = float("nan")
    pair_errors: dict = field(default_factory=dict)
    unreduced_order: int = 0
    fit_points: int = 0
    check_points: int = 0

    @property
    def order(self):
        """Total number of states (of :meth:`matrices`)."""
        return _n_states(self.poles, self.ranks)

    @property
    def fits(self):
        """``{(output, input): PoleResidueFit}``: every entry on its own (poles with a non-zero residue there)."""
        out = {}
        for oi, o in enumerate(self.outputs):
            for ii, i in enumerate(self.inputs):
                r = self.residues[:, oi, ii]
                keep = r != 0
                out[(o, i)] = PoleResidueFit(self.poles[keep], r[keep], float(self.D[oi, ii]))
        return out

    def matrices(self):
        """Real ``(A, B, C, D)`` of the minimal (Gilbert) realisation, rad/s."""
        A, B, C = _realisation(self.poles, self.residues, self.ranks)
        return A, B, C, np.array(self.D, dtype=float)

    def statespace(self):
        """The fitted model as a :class:`control.StateSpace` (continuous, rad/s).

        python-control does not allow ``.`` in signal names: ``top.x`` becomes ``top_x``.
        """
        import control

        A, B, C, D = self.matrices()
        return control.StateSpace(A, B, C, D, inputs=[n.replace(".", "_") for n in self.inputs],
                                  outputs=[n.replace(".", "_") for n in self.outputs])

    def frequency_response(self, f):
        """Fitted response at ``f`` (Hz): complex array ``(len(f), n_outputs, n_inputs)``."""
        s = 2j * np.pi * np.asarray(f, dtype=float).reshape(-1)
        no, ni = self.D.shape
        # the basis form the residues were fitted in (the same rounding as the fit)
        H = self.D.reshape(1, -1) + _basis(s, self.poles) @ _residues_to_coef(self.poles, self.residues)
        return H.reshape(s.size, no, ni)

    def summary(self):
        """One paragraph: order, band, errors and tolerance."""
        lo, hi = self.band
        return (f"{self.order} states ({self.unreduced_order} before reduction), "
                f"{len(self.outputs)} output(s) x {len(self.inputs)} input(s), {lo:g}-{hi:g} Hz; "
                f"max relative error of an entry {self.fit_error:.2e} on {self.fit_points} fit points, "
                f"{self.check_error:.2e} on {self.check_points} check points (normwise {self.error:.2e}; "
                f"tolerance {self.tol:.0e})")

    def __repr__(self):
        return f"StateSpaceFit({self.summary()})"

    def discretize(self, fs, fmax=None, points=1500, tol=None):
        """Digital filters at sample rate ``fs`` (Hz) matching this fit up to ``fmax``.

        The filters are fitted directly in ``z = exp(i 2 pi f/fs)`` (vector
        fitting with poles inside the unit circle) to this continuous model's
        response from the low edge of its band to ``fmax`` (default: the
        smaller of the band's top and 0.8 of Nyquist), so they match it there
        to the fit tolerance, with no bilinear frequency warping.

        Parameters
        ----------
        fs : float
            Sample rate, Hz.
        fmax : float, optional
            Highest frequency to match, Hz (< fs/2).
        points : int
            Number of fit frequencies (log-spaced).
        tol : float, optional
            Target relative error (default: 10 times this fit's error, at least 1e-6).

        Returns
        -------
        DigitalFilter
        """
        fs = float(fs)
        fmax = min(self.band[1], 0.8 * fs / 2) if fmax is None else float(fmax)
        if not (self.band[0] < fmax < fs / 2):
            raise ModelError("<discretize>", "fmax", f"need {self.band[0]:g} < fmax < fs/2 = {fs / 2:g}, got {fmax:g}")
        tol = max(10 * self.error, 1e-6) if tol is None else float(tol)
        f = np.logspace(np.log10(self.band[0]), np.log10(fmax), points)
        z = np.exp(2j * np.pi * f / fs)
        H = self.frequency_response(f)
        fits = {}
        theta = 2 * np.pi * fmax / fs
        # near the band's top the sampled response is not rational in the mapped poles alone:
        # a few poles between the band edge and Nyquist absorb the difference
        edge = [0.9 * np.exp(1j * (theta + (np.pi - theta) * k / 3)) for k in (1, 2)] + [-0.5 + 0j]
        for (o, i), cont in self.fits.items():
            matched = np.exp(cont.poles / fs)            # the continuous poles, mapped exactly
            fits[(o, i)] = fit_rational(z, H[:, self.outputs.index(o), self.inputs.index(i)], tol=tol, domain="z",
                                        initial_poles=np.concatenate([matched, edge]), max_rounds=8, reduce=True)
        dig = DigitalFilter.from_pole_residue(fits, fs, self.outputs, self.inputs)
        fv = np.sqrt(f[1:] * f[:-1])
        Hv = self.frequency_response(fv)
        Hd = dig.frequency_response(fv)
        dig.band = (self.band[0], fmax)
        dig.error = float(np.max(np.linalg.norm((Hd - Hv).reshape(len(fv), -1), axis=1)
                                 / np.linalg.norm(Hv.reshape(len(fv), -1), axis=1))) + self.error
        return dig


def _check_grid(f, density, features, band):
    """``density`` log-spaced points inside every interval of ``f`` (Hz), plus the points
    ``(omega + k sigma)/(2 pi)``, ``k`` in :data:`_CHECK_OFFSETS`, of every feature ``-sigma + i omega``
    (resonances and sharp zeros of the fit) in ``band``."""
    t = np.arange(1, density + 1) / (density + 1)
    lf = np.log(f)
    inner = np.exp(lf[:-1, None] + np.diff(lf)[:, None] * t[None, :]).reshape(-1)
    out = np.unique(np.concatenate([inner, _peak_points(features, _CHECK_OFFSETS, band)]))
    return out[(out >= band[0]) & (out <= band[1])]


def fit_statespace(model, fmin, fmax, outputs=None, inputs=None, points=1500, tol=1e-6, backend="numpy",
                   params=None, max_order=400, reduce=True, check_density=2):
    """Fit a minimal state-space model to a model's exact response over a band.

    All channels are fitted with common poles (vector fitting, relative
    error), poles are removed while the error stays within ``tol``
    (``reduce``), and the result is realised minimally (see the module
    docstring).

    Parameters
    ----------
    model : Model
        The model.
    fmin, fmax : float
        Band of the fit, Hz.
    outputs, inputs : list of str, optional
        Channel subsets.
    points : int
        Number of log-spaced fit frequencies (the fit grid also gets the peak
        and half-power points of every fitted resonance in the band).
    tol : float
        Target relative error of every entry on the fit grid.
    backend : str
        Backend for the exact response.
    params : dict, optional
        Parameter overrides.
    max_order : int
        Largest number of poles' states of the common vector fit (one
        channel's order; the realisation multiplies by the residue ranks).
    reduce : bool
        Remove poles while the error stays within ``tol`` (default); with
        ``False`` the vector fit is returned as found (still with common
        poles and a minimal realisation).
    check_density : int
        Check points between consecutive fit points (the check grid also
        holds the peak and half-power points of every fitted resonance in
        the band).

    Returns
    -------
    StateSpaceFit
        With its errors on the fit and check grids measured.
    """
    from threadpoolctl import threadpool_limits

    if not (0 < fmin < fmax):
        raise ModelError(model.source, "band", f"need 0 < fmin < fmax, got {fmin:g}, {fmax:g}")
    f = np.logspace(np.log10(fmin), np.log10(fmax), points)
    outs = model.outputs if outputs is None else list(outputs)
    ins = model.inputs if inputs is None else list(inputs)
    H = model.frequency_response(f, outputs=outs, inputs=ins, backend=backend, params=params)
    if not np.all(np.isfinite(H)):
        raise E2esusError("the exact response is not finite on the fit grid (an undamped pole on a grid point)")
    shape = H.shape[1:]

    def sample(fa):
        return model.frequency_response(fa, outputs=outs, inputs=ins, backend=backend, params=params).reshape(len(fa), -1)

    # removing poles may use half the tolerance: the other half is the rank reduction's (a pole pruned to
    # the very edge of tol leaves no error to spend on dropping the residues' rounding-level singular values)
    mimo = min(shape) > 1
    poles, X, err, (poles0, X0, _), grid = _fit(2j * np.pi * f, H.reshape(len(f), -1), tol, max_order, 3, 40,
                                                "s", None, reduce, sample=sample,
                                                prune_tol=tol / 2 if mimo else None)
    target = max(tol, err)
    with threadpool_limits(limits=1):
        for _ in range(4):
            residues, D, ranks, err = _reduce_ranks(grid, poles, X, target, shape)
            # the reduced fit's own resonances and anti-resonances sampled too?
            if not grid.refine(poles, np.vstack([D.reshape(1, -1), _residues_to_coef(poles, residues)])):
                break
            X = grid.coef(poles)
            target = max(target, grid.error(poles, X))
    s, Hc = grid.s, grid.H
    keep = ranks > 0
    poles, residues, ranks = poles[keep], residues[keep], ranks[keep]
    unreduced = _n_states(poles0, _numerical_ranks(poles0, _coef_to_residues(poles0, X0[1:]).reshape((-1,) + shape)))
    fit = StateSpaceFit(poles=poles, residues=residues, D=D, ranks=ranks, outputs=list(outs),
                        inputs=list(ins), band=(float(fmin), float(fmax)), tol=float(tol), unreduced_order=unreduced,
                        fit_points=len(s))
    Hf = fit.frequency_response(np.abs(s) / (2 * np.pi)).reshape(Hc.shape)
    ok = np.abs(Hc) > 0
    fit.fit_error = float(np.max(np.abs(Hf - Hc)[ok] / np.abs(Hc)[ok])) if ok.any() else 0.0
    # validate on an independent, denser grid
    features = grid.features(poles, np.vstack([D.reshape(1, -1), _residues_to_coef(poles, residues)]))
    fv = _check_grid(f, check_density, features, fit.band)
    Hv = model.frequency_response(fv, outputs=outs, inputs=ins, backend=backend, params=params)
    finite = np.all(np.isfinite(Hv.reshape(len(fv), -1)), axis=1)
    fv, Hv = fv[finite], Hv[finite]
    fit.check_points = len(fv)
    Hf = fit.frequency_response(fv)
    num = np.linalg.norm((Hf - Hv).reshape(len(fv), -1), axis=1)
    den = np.linalg.norm(Hv.reshape(len(fv), -1), axis=1)
    fit.error = float(np.max(num / den))
    for oi, o in enumerate(outs):
        for ii, i in enumerate(ins):
            ref = Hv[:, oi, ii]
            ok = np.abs(ref) > 0
            fit.pair_errors[(o, i)] = float(np.max(np.abs(Hf[ok, oi, ii] - ref[ok]) / np.abs(ref[ok]))) if ok.any() else 0.0
    fit.check_error = max(fit.pair_errors.values())
    return fit


@dataclass
class DigitalFilter:
    """Parallel second-order sections at a fixed sample rate.

    For every ``(output, input)`` pair: ``y = d u + sum_k sosfilt(section_k, u)``.

    Attributes
    ----------
    fs : float
        Sample rate, Hz.
    outputs, inputs : list of str
    sections : dict
        ``{(output, input): ndarray (n_sections, 6)}``, rows ``[b0, b1, b2, 1, a1, a2]``.
    direct : dict
        ``{(output, input): float}``, the direct terms.
    """

    fs: float
    outputs: list
    inputs: list
    sections: dict
    direct: dict
    band: tuple = (0.0, 0.0)
    error: float = float("nan")

    @classmethod
    def from_pole_residue(cls, fits, fs, outputs, inputs):
        """Parallel sections from z-domain pole-residue fits ``{(output, input): PoleResidueFit}``."""
        sections, direct = {}, {}
        for key, pr in fits.items():
            rows = []
            for p, r in zip(pr.poles, pr.residues):
                if p.imag == 0:
                    # r/(z - p) = r z^-1 / (1 - p z^-1)
                    rows.append([0.0, r.real, 0.0, 1.0, -p.real, 0.0])
                else:
                    # r/(z-p) + r*/(z-p*) = (2 Re r z^-1 - 2 Re(r p*) z^-2) / (1 - 2 Re p z^-1 + |p|^2 z^-2)
                    rows.append([0.0, 2 * r.real, -2 * (r * np.conj(p)).real, 1.0, -2 * p.real, abs(p) ** 2])
            sections[key] = np.array(rows, dtype=float).reshape(-1, 6)
            direct[key] = pr.d
        return cls(fs=float(fs), outputs=list(outputs), inputs=list(inputs), sections=sections, direct=direct)

    def frequency_response(self, f):
        """Response of the digital filters at ``f`` (Hz), ``(len(f), n_outputs, n_inputs)``."""
        zinv = np.exp(-2j * np.pi * np.asarray(f, dtype=float) / self.fs)[:, None]
        H = np.zeros((zinv.shape[0], len(self.outputs), len(self.inputs)), dtype=complex)
        for (o, i), sos in self.sections.items():
            num = sos[:, 0] + sos[:, 1] * zinv + sos[:, 2] * zinv**2
            den = sos[:, 3] + sos[:, 4] * zinv + sos[:, 5] * zinv**2
            H[:, self.outputs.index(o), self.inputs.index(i)] = self.direct[(o, i)] + np.sum(num / den, axis=1)
        return H

    def simulate(self, inputs):
        """Filter input time series.

        Parameters
        ----------
        inputs : dict
            ``{input channel: 1-D array}`` sampled at :attr:`fs` (m or N);
            missing inputs are zero.

        Returns
        -------
        dict
            ``{output channel: 1-D array}`` (m or rad).
        """
        from scipy.signal import sosfilt

        n = None
        for k, v in inputs.items():
            if k not in self.inputs:
                raise ModelError("<simulate>", "input", f"unknown input channel {k!r} (known: {', '.join(self.inputs)})")
            n = len(v) if n is None else n
            if len(v) != n:
                raise ModelError("<simulate>", "input", "input series have different lengths")
        out = {o: np.zeros(n or 0) for o in self.outputs}
        for (o, i), sos in self.sections.items():
            if i not in inputs:
                continue
            u = np.asarray(inputs[i], dtype=float)
            y = self.direct[(o, i)] * u
            for row in sos:
                y = y + sosfilt(row[None, :], u)
            out[o] += y
        return out

    def to_json(self, path):
        """Write the filters as JSON (format: :ref:`digital-filters` in the documentation)."""
        doc = {
            "format": "e2esus-parallel-sos-1",
            "fs_hz": self.fs,
            "convention": "y[n] = direct*u[n] + sum over sections of sosfilt([b0,b1,b2,1,a1,a2], u)[n]",
            "filters": [
                {"output": o, "input": i, "direct": self.direct[(o, i)], "sections": self.sections[(o, i)].tolist()}
                for (o, i) in self.sections
            ],
        }
        atomic_write(path, lambda fh: json.dump(doc, fh, indent=1))

    @classmethod
    def from_json(cls, path):
        """Read filters written by :meth:`to_json`."""
        with open(path) as fh:
            doc = json.load(fh)
        sections, direct, outs, ins = {}, {}, [], []
        for flt in doc["filters"]:
            key = (flt["output"], flt["input"])
            sections[key] = np.array(flt["sections"], dtype=float).reshape(-1, 6)
            direct[key] = float(flt["direct"])
            if key[0] not in outs:
                outs.append(key[0])
            if key[1] not in ins:
                ins.append(key[1])
        return cls(fs=float(doc["fs_hz"]), outputs=outs, inputs=ins, sections=sections, direct=direct)


def seismic_demo(duration, fs, seed=0):
    """A synthetic ground-displacement record (m) for demonstrations.

    Gaussian noise with amplitude spectral density
    ``1e-9 (1 Hz/f)^2 (1 + 30 exp(-(ln(f/0.15)/0.35)^2))`` m/sqrt(Hz)
    (a secondary-microseism peak at 0.15 Hz on a 1/f^2 background),
    flattened below 0.05 Hz.

    Parameters
    ----------
    duration : float
        Length, s.
    fs : float
        Sample rate, Hz.
    seed : int
        Random seed.

    Returns
    -------
    ndarray
        Displacement samples, m.
    """
    n = int(round(duration * fs))
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1 / fs)
    fc = np.maximum(f, 0.05)
    asd = 1e-9 / fc**2 * (1 + 30 * np.exp(-(np.log(fc / 0.15) / 0.35) ** 2))
    spec = (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) * asd * np.sqrt(fs * n / 4)
    spec[0] = 0
    return np.fft.irfft(spec, n)


def read_series(path, fs, key="--input"):
    """Read an input time series sampled at ``fs`` (Hz).

    One value per line, or two columns ``t, value`` (comma or whitespace
    separated, ``#`` comments) with uniform spacing ``1/fs``.
    """
    import io

    try:
        with open(path) as fh:
            text = fh.read()
    except OSError as exc:
        raise ModelError(path, key, f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ModelError(path, key, "not a text file (cannot be decoded as text)") from None
    try:
        data = np.loadtxt(io.StringIO(text.replace(",", " ")), ndmin=2)
    except ValueError as exc:
        raise ModelError(path, key, f"not a numeric time series: {exc}") from None
    if data.size == 0:
        raise ModelError(path, key, "no samples")
    if data.shape[1] == 1:
        x = data[:, 0]
    elif data.shape[1] == 2:
        t, x = data[:, 0], data[:, 1]
        dt = np.diff(t)
        if len(t) > 1 and not np.allclose(dt, 1 / fs, rtol=1e-6, atol=0):
            raise ModelError(path, key, f"time column is not uniformly spaced at 1/rate = {1 / fs:g} s")
    else:
        raise ModelError(path, key, f"expected one or two columns, got {data.shape[1]}")
    if not np.all(np.isfinite(x)):
        raise ModelError(path, key, "non-finite sample")
    return x
