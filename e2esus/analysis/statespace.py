r"""Rational approximation, state space, digital filters and time-domain simulation.

From an exact (possibly transcendental) frequency response to something a
time-domain simulation can run at a fixed sample rate:

1. **Rational fit** of every transfer function over a band by relaxed
   vector fitting (Gustavsen's algorithm) with weights ``1/|H|``: the
   starting poles sit at the resonance peaks of ``|H|`` and just above the
   band, all poles are relocated in rounds, and wherever the relative error
   still exceeds the tolerance a pole pair is added at its local maxima.
   Poles are stable and come in conjugate pairs; residues and the direct
   term come from the same *relative-error* weighted least squares, so that
   the small parts of a response with a dynamic range of twenty decades are
   fitted as well as its resonance peaks.  (Plain AAA,
   :class:`scipy.interpolate.AAA`, controls the error relative to the
   largest sample and misses the small resonances.)  For rational models
   (every wire with ``modes = K``) the fit recovers the exact response to
   rounding; for exact wires it is an approximation whose error is measured
   and reported.
2. **State space**: every real pole is a first-order block, every conjugate
   pair a real 2x2 block ``[[sigma, omega], [-omega, sigma]]``; the blocks of
   all channel pairs are stacked into one :class:`control.StateSpace`.
3. **Digital filter**: the same fitting run in ``z = exp(i 2 pi f/fs)``
   (poles inside the unit circle) on the continuous fit's response up to a
   chosen fraction of Nyquist gives parallel second-order sections that
   match the continuous response there to the fit tolerance — no bilinear
   frequency warping, whose error grows as ``(f/fs)^2`` and is already
   ~1e-3 at a twentieth of Nyquist for a pendulum chain.  Parallel sections
   stay well conditioned at any order (a cascade from polynomial roots does
   not).
4. **Simulation**: run the sections with :func:`scipy.signal.sosfilt` and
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
        return int(np.sum(np.where(self.poles.imag == 0, 1, 2)))


def _stabilise(z, domain):
    """Reflect unstable poles into the stable region (left half-plane, or unit disc for ``"z"``)."""
    z = np.asarray(z, dtype=complex)
    if domain == "s":
        return np.where(z.real > 0, -np.conj(z), z)
    mag = np.abs(z)
    return np.where(mag > 1, 1 / np.conj(np.where(mag > 0, z, 1)), z)


def _split_poles(poles, tol=1e-9, domain="s"):
    """Stable real poles and upper-half-plane members of conjugate pairs."""
    out = []
    for p in _stabilise(poles, domain):
        if not np.isfinite(p):
            continue
        scale = max(abs(p), 1e-300)
        if domain == "s":
            p = complex(min(p.real, 0.0), p.imag)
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
    """Real-coefficient partial-fraction basis: one column per real pole, two per conjugate pair."""
    cols = []
    for p in poles:
        if p.imag == 0:
            cols.append(1.0 / (s - p))
        else:
            a, b = 1.0 / (s - p), 1.0 / (s - np.conj(p))
            cols.append(a + b)
            cols.append(1j * (a - b))
    return np.array(cols).T.reshape(len(s), -1)


def _lstsq(Mr, rr):
    """Column-scaled real least squares (LAPACK gelsy: QR with column pivoting)."""
    from scipy.linalg import lstsq

    scale = np.linalg.norm(Mr, axis=0)
    scale[scale == 0] = 1.0
    x, *_ = lstsq(Mr / scale, rr, lapack_driver="gelsy", check_finite=False)
    return x / scale


def _lstsq_real(M, rhs):
    return _lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]))


def _realisation(poles, coef):
    """Block-diagonal ``(A, b, c)`` with ``c (sI - A)^-1 b`` = the basis expansion with ``coef``."""
    n = sum(1 if p.imag == 0 else 2 for p in poles)
    A = np.zeros((n, n))
    b = np.zeros(n)
    c = np.zeros(n)
    k = 0
    for p in poles:
        if p.imag == 0:
            A[k, k], b[k], c[k] = p.real, 1.0, coef[k]
            k += 1
        else:
            A[k:k + 2, k:k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
            b[k] = 1.0
            c[k:k + 2] = [2 * coef[k], 2 * coef[k + 1]]
            k += 2
    return A, b, c


def _vf_step(s, h, w, poles, domain="s"):
    """One relaxed vector-fitting pole relocation (Gustavsen 2006) with weights ``w``."""
    Phi = _basis(s, poles)
    n = Phi.shape[1]
    one = np.ones((len(s), 1))
    # unknowns: [c (n), d, c_sigma (n), d_sigma]
    M = np.hstack([Phi, one, -h[:, None] * Phi, -h[:, None] * one]) * w[:, None]
    rhs = np.zeros(len(s), dtype=complex)
    # relaxation: Re sum_k sigma(s_k) = len(s)  (keeps sigma from collapsing to zero)
    relax = np.concatenate([np.zeros(n + 1), Phi.real.sum(axis=0), [len(s)]])[None, :]
    wr = np.linalg.norm(w * h) / len(s)
    Mr = np.vstack([M.real, M.imag, wr * relax])
    rr = np.concatenate([rhs.real, rhs.imag, [wr * len(s)]])
    x = _lstsq(Mr, rr)
    c_sig, d_sig = x[n + 1:2 * n + 1], x[2 * n + 1]
    if abs(d_sig) < 1e-8:
        d_sig = 1e-8 if d_sig >= 0 else -1e-8
    A, b, c = _realisation(poles, c_sig)
    z = np.linalg.eigvals(A - np.outer(b, c) / d_sig)
    return _split_poles(z, domain=domain)


def _residues(s, h, w, poles):
    Phi = _basis(s, poles)
    M = np.hstack([np.ones((len(s), 1)), Phi]) * w[:, None]
    x = _lstsq_real(M, h * w)
    d = float(x[0])
    res, k = [], 1
    for p in poles:
        if p.imag == 0:
            res.append(complex(x[k]))
            k += 1
        else:
            res.append(complex(x[k], x[k + 1]))
            k += 2
    return PoleResidueFit(np.asarray(poles, dtype=complex), np.array(res, dtype=complex), d)


def fit_rational(s, h, tol=1e-6, max_order=400, vf_iterations=3, max_rounds=40, domain="s", initial_poles=None):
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

    Returns
    -------
    PoleResidueFit
    """
    from threadpoolctl import threadpool_limits

    # the least-squares problems are small: BLAS threads only contend
    with threadpool_limits(limits=1):
        return _fit_rational(s, h, tol, max_order, vf_iterations, max_rounds, domain, initial_poles)


def _fit_rational(s, h, tol, max_order, vf_iterations, max_rounds, domain, initial_poles):
    from scipy.signal import argrelmax

    s = np.asarray(s, dtype=complex)
    h = np.asarray(h, dtype=complex)
    if np.all(h == 0):
        return PoleResidueFit(np.zeros(0, complex), np.zeros(0, complex), 0.0)
    ok = np.abs(h) > 0
    s, h = s[ok], h[ok]
    w = 1.0 / np.abs(h)
    if domain == "s":
        start = lambda x: complex(-abs(x) / 1000.0, abs(x))          # noqa: E731
        wmax = abs(s[-1])
        extra = [complex(-1.5 * wmax / 100.0, 1.5 * wmax), complex(-abs(s[0]), 0.0)]
    else:
        start = lambda x: 0.999 * x                                  # noqa: E731
        extra = [0.5 + 0j, 0.999 * s[-1]]
    best = None
    if initial_poles is not None:
        poles = _split_poles(np.asarray(initial_poles, dtype=complex), domain=domain)
        fit = _residues(s, h, w, poles)
        err = np.abs(fit(s) - h) * w
        best = (err.max(), fit)
        if err.max() <= tol:
            return fit
    else:
        peaks = argrelmax(np.abs(h))[0]
        poles = _split_poles(np.array([start(s[k]) for k in peaks] + extra), domain=domain)
    for _ in range(max_rounds):
        for _ in range(vf_iterations):
            poles = _vf_step(s, h, w, poles, domain=domain)
        fit = _residues(s, h, w, poles)
        err = np.abs(fit(s) - h) * w
        if best is None or err.max() < best[0]:
            best = (err.max(), fit)
        if err.max() <= tol or fit.order + 2 > max_order:
            break
        bad = [k for k in argrelmax(np.concatenate([[0], err, [0]]))[0] - 1 if err[k] > tol]
        bad = sorted(bad, key=lambda k: -err[k])[: max(1, (max_order - fit.order) // 2)][:8]
        poles = np.concatenate([poles, [start(s[k]) for k in bad]])
    return best[1]


@dataclass
class StateSpaceFit:
    """A continuous state-space model fitted to a model's exact response.

    Attributes
    ----------
    fits : dict
        ``{(output, input): PoleResidueFit}``.
    outputs, inputs : list of str
        Channel names (order of the rows of ``C`` and columns of ``B``).
    band : (float, float)
        Frequency band of the fit, Hz.
    error : float
        Largest normwise relative error ``||dH(f)|| / ||H(f)||`` over a
        validation grid (twice as dense as the fit grid, interleaved), in
        the band.
    pair_errors : dict
        ``{(output, input): largest relative error of that entry}``.
    """

    fits: dict
    outputs: list
    inputs: list
    band: tuple
    error: float = float("nan")
    pair_errors: dict = field(default_factory=dict)

    @property
    def order(self):
        """Total number of states."""
        return sum(f.order for f in self.fits.values())

    def matrices(self):
        """Real ``(A, B, C, D)`` of the stacked realisation (rad/s)."""
        n = self.order
        no, ni = len(self.outputs), len(self.inputs)
        A = np.zeros((n, n))
        B = np.zeros((n, ni))
        C = np.zeros((no, n))
        D = np.zeros((no, ni))
        k = 0
        for (o, i), fit in self.fits.items():
            oi, ii = self.outputs.index(o), self.inputs.index(i)
            D[oi, ii] = fit.d
            for p, r in zip(fit.poles, fit.residues):
                if p.imag == 0:
                    A[k, k] = p.real
                    B[k, ii] = 1.0
                    C[oi, k] = r.real
                    k += 1
                else:
                    A[k:k + 2, k:k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
                    B[k, ii] = 1.0
                    C[oi, k:k + 2] = [2 * r.real, 2 * r.imag]
                    k += 2
        return A, B, C, D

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
        s = 2j * np.pi * np.asarray(f, dtype=float)
        H = np.zeros((s.size, len(self.outputs), len(self.inputs)), dtype=complex)
        for (o, i), fit in self.fits.items():
            H[:, self.outputs.index(o), self.inputs.index(i)] = fit(s)
        return H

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
                                        initial_poles=np.concatenate([matched, edge]), max_rounds=8)
        dig = DigitalFilter.from_pole_residue(fits, fs, self.outputs, self.inputs)
        fv = np.sqrt(f[1:] * f[:-1])
        Hv = self.frequency_response(fv)
        Hd = dig.frequency_response(fv)
        dig.band = (self.band[0], fmax)
        dig.error = float(np.max(np.linalg.norm((Hd - Hv).reshape(len(fv), -1), axis=1)
                                 / np.linalg.norm(Hv.reshape(len(fv), -1), axis=1))) + self.error
        return dig


def fit_statespace(model, fmin, fmax, outputs=None, inputs=None, points=1500, tol=1e-6, backend="numpy",
                   params=None, max_order=400):
    """Fit a state-space model to a model's exact response over a band.

    Parameters
    ----------
    model : Model
        The model.
    fmin, fmax : float
        Band of the fit, Hz.
    outputs, inputs : list of str, optional
        Channel subsets.
    points : int
        Number of log-spaced fit frequencies.
    tol : float
        Target relative error of every entry on the fit grid.
    backend : str
        Backend for the exact response.
    params : dict, optional
        Parameter overrides.

    Returns
    -------
    StateSpaceFit
        With its validation error measured.
    """
    if not (0 < fmin < fmax):
        raise ModelError(model.source, "band", f"need 0 < fmin < fmax, got {fmin:g}, {fmax:g}")
    f = np.logspace(np.log10(fmin), np.log10(fmax), points)
    outs = model.outputs if outputs is None else list(outputs)
    ins = model.inputs if inputs is None else list(inputs)
    H = model.frequency_response(f, outputs=outs, inputs=ins, backend=backend, params=params)
    if not np.all(np.isfinite(H)):
        raise E2esusError("the exact response is not finite on the fit grid (an undamped pole on a grid point)")
    s = 2j * np.pi * f
    fits = {}
    for oi, o in enumerate(outs):
        for ii, i in enumerate(ins):
            fits[(o, i)] = fit_rational(s, H[:, oi, ii], tol=tol, max_order=max_order)
    fit = StateSpaceFit(fits=fits, outputs=list(outs), inputs=list(ins), band=(float(fmin), float(fmax)))
    # validate between the fit points
    fv = np.sqrt(f[1:] * f[:-1])
    Hv = model.frequency_response(fv, outputs=outs, inputs=ins, backend=backend, params=params)
    Hf = fit.frequency_response(fv)
    num = np.linalg.norm((Hf - Hv).reshape(len(fv), -1), axis=1)
    den = np.linalg.norm(Hv.reshape(len(fv), -1), axis=1)
    fit.error = float(np.max(num / den))
    for oi, o in enumerate(outs):
        for ii, i in enumerate(ins):
            ref = Hv[:, oi, ii]
            ok = np.abs(ref) > 0
            fit.pair_errors[(o, i)] = float(np.max(np.abs(Hf[ok, oi, ii] - ref[ok]) / np.abs(ref[ok]))) if ok.any() else 0.0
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
        """Write the filters as JSON (format: see the README, "Digital filters")."""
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
