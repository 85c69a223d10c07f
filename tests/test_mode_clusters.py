"""Near-degenerate damped roots solved together (:mod:`e2esus.analysis.mode_clusters`).

The contour solver against functions whose zeros are known by construction (written here: products of
``(s - a)^m`` times an analytic factor without zeros, with rounding-like noise added to ``log D``), and the
thermal quad's group of four fibre modes at 503.74 Hz, which the one-at-a-time secant placed differently
in different bands.
"""


import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import e2esus
from e2esus.analysis.mode_clusters import contour_roots, refine_groups, winding


def _logd(roots, noise=0.0, seed=0):
    """log of prod (s - a)^m * exp(0.3 s / |a|) * (s + 3 |a|): zeros exactly the roots given."""
    rng = np.random.default_rng(seed)
    scale = abs(roots[0][0])

    def f(s):
        with np.errstate(divide="ignore", invalid="ignore"):      # (the polish may land exactly on a zero)
            val = sum(m * np.log(s - a) for a, m in roots) + 0.3 * s / scale + np.log(s + 3 * scale)
        return val + noise * complex(rng.standard_normal(), rng.standard_normal())
    return f


def _secant_on(logd):
    """A plain complex secant on D^(1/m) with roots divided out (the polish refine_groups expects)."""
    def secant(z, m, rest):
        def L(s):
            return logd(s) - sum(k * np.log(s - q) for q, k in rest)
        s0, s1 = z, z * (1 + 1e-9)
        l0, l1 = L(s0), L(s1)
        for _ in range(100):
            if not np.isfinite(l1):
                return s1, True, 0.0
            ratio = np.exp(complex((l0 - l1).real / m, (l0 - l1).imag / m))
            step = (s1 - s0) / (1 - ratio)
            s0, l0 = s1, l1
            s1 = s1 - step
            with np.errstate(all="ignore"):
                l1 = L(s1)
            if abs(step) <= 1e-14 * abs(s1) or not np.isfinite(l1):     # (or exactly on the root)
                return s1, True, abs(step)
        return s1, False, abs(step)
    return secant


def test_contour_recovers_a_double_root_beside_two_simple_ones():
    """The thermal quad's pattern: x2, then x1 2.3e-9 above, x1 2.1e-8 above, Q 1e5; noise 1e-7 on log D."""
    w = 3165.09
    base = complex(-w / 2e5, w)
    true = [(base, 2), (base + 2.3e-9j * w, 1), (base + 2.1e-8j * w, 1)]
    logd = _logd(true, noise=1e-7)
    centre = sum(a * m for a, m in true) / 4
    assert winding(logd, centre, 4e-8 * w) == 4
    assert winding(logd, centre, 1e-9 * w) < 4
    got = refine_groups([(a + 1e-10 * w, m) for a, m in true], {}, logd, _secant_on(logd))[0]
    got = sorted(got, key=lambda t: t[0].imag)
    assert [m for _, m in got] == [2, 1, 1]
    for (s, _), (a, _) in zip(got, true):
        assert abs(s - a) <= 1e-11 * w, (s, a)          # the double root's split from noise: ~2e-11 w


def test_a_group_found_as_one_root_is_split():
    """A group reported as one root x4 (the followed-as-a-whole fallback) comes out as its members."""
    w = 3000.0
    base = complex(-0.01, w)
    true = [(base, 2), (base + 7e-6j, 1), (base + 6e-5j, 1)]
    logd = _logd(true, noise=1e-9, seed=3)
    got = refine_groups([(base + 2e-5j, 4)], {}, logd, _secant_on(logd))[0]
    got = sorted(got, key=lambda t: t[0].imag)
    assert [m for _, m in got] == [2, 1, 1]
    assert max(abs(s - a) for (s, _), (a, _) in zip(got, true)) <= 1e-9 * w


def test_a_root_outside_the_group_is_not_taken():
    """A neighbour 1e-6 away is outside every circle tried (a third of the gap): the group stays two roots."""
    w = 1000.0
    true = [(complex(-1e-3, w), 1), (complex(-1e-3, w * (1 + 2e-8)), 1), (complex(-1e-3, w * (1 + 1e-6)), 1)]
    logd = _logd(true, seed=5)
    found = [(a + 1e-11j * w, m) for a, m in true]
    got, changed = refine_groups(found, {}, logd, _secant_on(logd))
    assert len(got) == 3 and len(changed) == 2
    assert sorted(abs(s - a) for (s, _), (a, _) in zip(sorted(got, key=lambda t: t[0].imag), true))[-1] < 1e-10 * w


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.integers(1, 2)), min_size=1, max_size=4),
       st.floats(0.3, 3.0))
def test_contour_roots_of_random_clusters(pts, radius):
    """Any roots inside the circle (at least 0.05 of it apart) come back to 1e-8 of the radius."""
    pts = [(complex(x, y) * 0.6, m) for x, y, m in pts]
    assume_apart = all(abs(a - b) > 0.05 for i, (a, _) in enumerate(pts) for b, _ in pts[i + 1:])
    if not assume_apart:
        return
    centre = complex(0.0, 50.0)
    roots = [(centre + radius * a, m) for a, m in pts]
    n = sum(m for _, m in roots)
    got = contour_roots(_logd(roots), centre, radius, n)
    assert got is not None
    zs, noise = got
    for a, m in roots:
        close = sorted(abs(zs - a))[:m]
        # a double root of the polynomial whose coefficients carry the power sums' noise e moves by
        # sqrt(e / prod |a - b|^m_b) (in units of the radius, the other roots b): 1.0e-6 for two doubles at 0.45
        # and 0.6 of the radius beside two single roots, 5.4e-6 for three doubles; a single root by e / prod
        prod = np.prod([abs(a - b) ** mb / radius ** mb for b, mb in roots if b != a])
        bound = 1e-8 if m == 1 else max(1e-6, 3 * np.sqrt(noise / prod))
        assert max(close) <= bound * radius


@pytest.mark.compiler
def test_thermal_quad_fibre_group_same_in_every_band():
    """The group at 503.74 Hz: x2, x1, x1 (the undamped multiplicities), the same in two bands, each root
    moved from its undamped one by the same loss shift (the four fibres' losses are equal)."""
    m = e2esus.load_model("models/aligo_quad_3d_thermal.toml")
    tabs = [[md for md in m.modes(*band, shapes=False) if 503.7 < md.frequency < 503.75]
            for band in ((480, 560), (500, 510))]
    assert [md.multiplicity for md in tabs[0]] == [2, 1, 1] == [md.multiplicity for md in tabs[1]]
    for a, b in zip(*tabs):
        # the same roots to within their error estimates (rad/s), which are 1e-11 of |s| or less; the double
        # root is known to ~ sqrt(the rounding of D) (4e-8 rad/s: its Q to ~1e-6), the single ones far better
        assert abs(a.s - b.s) <= a.error + b.error and a.error < 2e-11 * abs(a.s)
        assert abs(a.frequency / b.frequency - 1) < 1e-12
        if a.multiplicity == 1:
            assert abs(a.q / b.q - 1) < 1e-9
    names = [n for n in m.symbols if "phi" in n or "loss" in n or "gamma" in n]
    und = [md for md in m.modes(500, 510, shapes=False, params={n: 0.0 for n in names})
           if 503.7 < md.frequency < 503.75]
    assert [md.multiplicity for md in und] == [2, 1, 1]
    shifts = [a.frequency - u.frequency for a, u in zip(tabs[0], und)]
    assert max(shifts) - min(shifts) < 0.02 * abs(shifts[0])
