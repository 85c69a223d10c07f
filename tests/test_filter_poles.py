"""A filter's poles from its roots as given, against the roots of its expanded denominator in 40 digits.

The closed-loop mode finder places the fixed copies of a shared pair's poles at these values (error
``4 eps |s|``), and tells a real pole from a pair by its imaginary part being zero: the roots of the expanded
polynomial in double precision gave the active platform's real poles imaginary parts of -6e-16, so they
were taken for the lower member of a pair and left out.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus.assembly import S
from e2esus.control import zpk

freq = st.floats(min_value=1e-3, max_value=1e3)
pair = st.tuples(freq, st.floats(min_value=0.05, max_value=1e3))


def _reference(filt, values):
    """Roots of the expanded denominator, 40 digits (mpmath), rad/s."""
    d = sp.Poly(filt.den.xreplace({k: sp.Float(float(v), 50) for k, v in values.items()}), S)
    with mpmath.workdps(40):
        coeffs = [mpmath.mpf(str(sp.N(c, 50))) for c in d.all_coeffs()]
        return [complex(r) for r in mpmath.polyroots(coeffs, maxsteps=400, extraprec=400)]


def _check(filt):
    got = filt.pole_values(filt.parameters)
    ref = _reference(filt, filt.parameters)
    assert len(got) == len(ref)
    left = list(ref)
    for z in got:
        k = int(np.argmin([abs(z - r) for r in left]))
        assert abs(z - left[k]) <= 1e-12 * max(abs(z), 1e-300), (z, left[k])
        left.pop(k)
    return got


@settings(max_examples=40, deadline=None)
@given(st.lists(freq, min_size=1, max_size=4), st.lists(pair, max_size=2))
def test_poles_from_the_roots_as_given(reals, pairs):
    filt = zpk(zeros=[0], poles=list(reals) + [{"f": f, "q": q} for f, q in pairs], gain=1.0, norm_hz=1.0)
    got = _check(filt)
    # a real pole is exactly real, and its place is -2 pi f
    assert sum(z.imag == 0 for z in got) >= len(reals)
    for f in reals:
        assert any(z == complex(-2 * math.pi * f, 0.0) for z in got)


def test_overdamped_and_critically_damped_pairs_are_real():
    for q in (0.05, 0.3, 0.5):
        got = _check(zpk(poles=[{"f": 10.0, "q": q}], gain=1.0))
        assert all(z.imag == 0 for z in got)
        # the product of the two is w^2 (the smaller root without cancellation)
        assert abs(got[0] * got[1] / (2 * math.pi * 10.0) ** 2 - 1) < 1e-15
