"""The error estimate of a damped root from the rounding of ``log D`` beside it (``mode_precision.rounding_estimate``),
on determinants with known roots and rounding of a known size added."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.analysis.mode_precision import rounding_estimate


def noisy_logd(roots, mults, delta, seed):
    """``log D`` of ``D(s) = prod (s - r_k)^m_k`` with a relative complex rounding of r.m.s. size ``delta``
    (independent at every point: a hash of the point seeds it)."""
    def logd(z):
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        out = np.zeros(z.shape, dtype=complex)
        for r, m in zip(roots, mults):
            out += m * np.log(z - r)
        rng = np.random.default_rng([seed, *np.abs(np.round(z.view(float) * 1e6)).astype(np.int64) % (2**31)])
        noise = (rng.standard_normal(z.shape) + 1j * rng.standard_normal(z.shape)) * delta / math.sqrt(2)
        return out + np.log1p(noise)
    return lambda z: complex(logd(z)[0]) if np.ndim(z) == 0 else logd(z)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**31), st.integers(1, 3), st.floats(-12.0, -6.0), st.floats(-9.0, -4.0))
def test_estimate_is_the_rounding_times_the_radius(seed, mult, log_delta, log_gap):
    """A root of multiplicity ``mult`` at ``r`` with a neighbour ``gap`` (relative) away: the estimate is
    ``delta rho`` within a factor 3, ``rho`` the circle's radius (1e-7 |r|, or 0.02 of the gap), above the
    rounding of the circle's points (``eps |r|``)."""
    rng = np.random.default_rng(seed)
    r = complex(-rng.uniform(1e-4, 1.0), rng.uniform(10.0, 1e4))
    gap = 10.0**log_gap * abs(r)
    other = r + gap * np.exp(1j * rng.uniform(0, 2 * np.pi))
    far = [complex(-1.0, 0.3 * abs(r)), complex(-2.0, 3 * abs(r))]
    delta = 10.0**log_delta
    logd = noisy_logd([r, other, *far], [mult, 1, 1, 2], delta, seed)
    est = rounding_estimate(logd, r, mult, others=[other, *far])
    rho = min(1e-7 * abs(r), 0.02 * gap)
    floor = np.finfo(float).eps * abs(r)       # the rounding of the sample points themselves, about r
    assert delta * rho / 3 <= est <= 3 * (delta * rho + floor)


def test_a_pole_of_the_entries_shrinks_the_circle():
    """A pole of the wires' entries 1e-9 (relative) from the root keeps the circle inside 0.02 of that."""
    r = complex(-1e-3, 3000.0)
    pole = 3000.0 * (1 + 1e-9)
    logd = noisy_logd([r], [1], 1e-10, 7)
    est = rounding_estimate(logd, r, 1, others=[], poles=[pole])
    assert est <= 3 * (1e-10 * 0.02 * abs(abs(r) - pole) + np.finfo(float).eps * abs(r))
    # a neighbour closer than 1e-13 relative: no estimate (0), not the neighbour's distance
    assert rounding_estimate(logd, r, 1, others=[r * (1 + 1e-14)]) == 0.0
