"""Frequency grids that resolve every resonance in a band.

A log grid of 2000 points from 0.1 Hz to 1 kHz has a relative spacing of
0.46 %; a resonance of quality factor ``Q`` is ``1/Q`` wide (2.5e-5 for
``Q = 4e4``), so such a grid usually steps over the peak and a plot shows a
fraction of its height, or nothing.  :func:`resonance_grid` adds points
around each resonance found by the mode finder: spread over
``+-max(30/Q, 3e-4)`` relative, denser towards the peak, with a linear
cluster over ``+-3/Q`` and the resonance frequency ``|s|/(2 pi)`` itself
(the peak of a mode with ``Q >> 1``) for damped modes; undamped modes
(infinitely sharp) get points down to ``rel_min`` relative of the resonance
frequency.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import ModelError

__all__ = ["resonance_grid", "refine_around_resonances"]


#: modes of larger Q are sampled as undamped ones (their half width is below 1e3 ulp of their frequency)
MAX_RESOLVED_Q = 1e12


def resonance_grid(fmin, fmax, n, modes=(), n_local=120, rel_min=1e-6, base=None):
    """Log-spaced frequencies refined around resonances.

    Parameters
    ----------
    fmin, fmax : float
        Band, Hz.
    n : int
        Points of the base log grid (ignored when ``base`` is given).
    modes : iterable of Mode
        Resonances (``frequency`` in Hz, ``q``); around each, ``n_local``
        extra points are spread over ``+-max(30/Q, 3e-4)`` relative, denser
        towards the resonance (down to ``rel_min`` relative for undamped
        modes, which would otherwise be infinitely sharp).
    n_local : int
        Extra points per resonance.
    rel_min : float
        Closest relative distance of an added point to an undamped resonance.
    base : array_like, optional
        The user's grid (Hz), kept exactly; default ``geomspace(fmin, fmax, n)``.

    Returns
    -------
    ndarray
        Sorted unique frequencies, Hz.
    """
    parts = [np.geomspace(fmin, fmax, n) if base is None else np.asarray(base, dtype=float)]
    for m in modes:
        f0 = m.frequency
        if not (fmin < f0 < fmax):
            continue
        # a peak narrower than double precision resolves (1/Q below 1e3 ulp of its frequency) is sampled as an
        # undamped one: at its frequency the response is a rounding away from infinite
        damped = math.isfinite(m.q) and m.q < MAX_RESOLVED_Q
        width = max(30.0 / m.q, 3e-4) if damped else 3e-4
        inner = max(min(0.05 / m.q, width / 10), rel_min) if damped else rel_min
        off = np.geomspace(inner, width, n_local // 2)
        if damped:
            parts.append(np.array([f0]))       # the peak itself (an undamped one would be infinite)
        parts.append(f0 * (1 + off))
        parts.append(f0 * (1 - off))
        if damped:
            parts.append(f0 * (1 + np.linspace(-3 / m.q, 3 / m.q, n_local // 2)))
    f = np.unique(np.concatenate(parts))
    return f[(f >= fmin) & (f <= fmax)]


def refine_around_resonances(model, f, params=None, n_local=120):
    """The grid ``f`` plus points around every resonance of ``model`` inside it.

    Parameters
    ----------
    model : Model
        The model (its mode finder locates the resonances).
    f : array_like
        The user's frequencies, Hz (kept exactly).
    params : dict, optional
        Parameter overrides (SI units).
    n_local : int
        Extra points per resonance.

    Returns
    -------
    f_all : ndarray
        Sorted frequencies (Hz): ``f`` and the added ones.
    added : ndarray of bool
        True for the frequencies that were not in ``f``.
    modes : ModeTable or None
        The resonances used (``None`` if the mode finder could not run on
        this model, in which case ``f`` is returned unchanged with a warning).
    """
    f = np.unique(np.asarray(f, dtype=float))
    try:
        modes = model.modes(float(f[0]), float(f[-1]), params=params, shapes=False)
    except ModelError as exc:
        warnings.warn(f"resonance points not added (the mode finder failed: {exc})", stacklevel=2)
        return f, np.zeros(f.size, dtype=bool), None
    full = resonance_grid(float(f[0]), float(f[-1]), 0, modes, n_local=n_local, base=f)
    return full, ~np.isin(full, f), modes
