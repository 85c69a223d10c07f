"""Internal consistency of the independent dilution reference (dilutionref)."""

import math

import pytest

import dilutionref as d

P = d.ALIGO
Q = {k: P[k] for k in ("m", "N", "l", "r", "E", "g")}


def test_shape_boundary_conditions_and_ode():
    T, EI, k = d.fibre_params(**Q)
    l, X = P["l"], 1e-3
    w = lambda z, n=0: float(d.static_shape(z, X, T, EI, l, n))
    assert abs(w(0.0)) < 1e-15 and abs(w(0.0, 1)) < 1e-15
    assert w(l) == pytest.approx(X, rel=1e-13) and abs(w(l, 1)) < 1e-15
    # EI w'''' - T w'' = 0  <=>  EI (w''')' = T w'' ; check by finite diff.
    z, dz = 0.3 * l / 590 + 1e-3, 1e-7
    w4 = (w(z + dz, 3) - w(z - dz, 3)) / (2 * dz)
    assert EI * w4 == pytest.approx(T * w(z, 2), rel=1e-6)
    # derivatives consistent with the shape
    zz = 0.5 * l + 0.3 / k
    assert (w(zz + dz) - w(zz - dz)) / (2 * dz) == pytest.approx(w(zz, 1), rel=1e-6)


@pytest.mark.parametrize("r", [20e-6, 205e-6, 2e-3])
def test_force_vs_energy_and_closed_forms(r):
    q = dict(Q, r=r)
    e = d.energies(**q)          # raises itself if k_eff != end force
    assert e["k_force"] == pytest.approx(e["k_eff"], rel=1e-10)
    assert e["k_eff"] == pytest.approx(d.k_eff_closed(**q), rel=1e-10)
    assert e["bending"] / e["total"] == pytest.approx(
        d.bending_fraction_closed(**q), rel=1e-10)
    assert e["total"] == pytest.approx(e["bending"] + e["tension"], rel=1e-15)
    # energy scales as X^2
    assert d.energies(**q, X=1e-3)["k_eff"] == pytest.approx(e["k_eff"], rel=1e-10)


def test_asymptotic_limit():
    for r, m in [(205e-6, 39.6), (50e-6, 39.6), (20e-6, 100.0)]:
        q = dict(Q, r=r, m=m)
        e = d.energies(**q)
        kl = e["k"] * P["l"]
        frac = e["bending"] / e["total"]
        assert frac == pytest.approx(1.0 / (kl - 2.0), rel=1e-10)   # exp. small
        assert abs(frac * kl - 1.0) == pytest.approx(2.0 / kl, rel=5.0 / kl)
    # k_eff -> N T/(l - 2/k): effective length shortened by 1/k at each end
    e = d.energies(**Q)
    assert e["k_eff"] == pytest.approx(
        P["m"] * P["g"] / (P["l"] - 2 / e["k"]), rel=1e-12)


def test_soft_limit_is_simple_pendulum():
    q = dict(Q, r=1e-6)
    assert d.pendulum_frequency(**q) == pytest.approx(
        math.sqrt(P["g"] / P["l"]) / (2 * math.pi), rel=1e-4)


def test_aligo_numbers():
    frac = d.dilution_loss(1.0, **Q)
    assert frac == pytest.approx(0.00169019154446, rel=1e-9)
    assert d.pendulum_frequency(**Q) == pytest.approx(0.643560221793, rel=1e-10)


def test_dynamic_vs_quasistatic():
    phi = d.ALIGO_PHI
    f_qs = d.pendulum_frequency(**Q)
    phi_p = d.dilution_loss(phi, **Q)
    f_dyn, invQ = d.dynamic_loss(phi, **P)
    eps = (f_qs / d.violin_frequency(P["m"], P["N"], P["l"], P["r"],
                                     P["rho"], P["g"])) ** 2   # ~1.8e-6
    assert invQ > 0
    assert abs(f_dyn / f_qs - 1) < 5 * eps
    assert abs(invQ / phi_p - 1) < 5 * eps
    # leading mass correction: fibre mass adds ~1/3 of itself -> df/f = -mu/6
    mu = P["N"] * P["rho"] * math.pi * P["r"] ** 2 * P["l"] / P["m"]
    assert f_dyn / f_qs - 1 == pytest.approx(-mu / 6, rel=0.05)
    # larger loss and a thick fibre: still linear in phi, still consistent
    f2, invQ2 = d.dynamic_loss(1e-3, **P)
    assert invQ2 == pytest.approx(d.dilution_loss(1e-3, **Q), rel=1e-5)
    p3 = dict(P, r=2e-3)
    q3 = {k: p3[k] for k in Q}
    f3, invQ3 = d.dynamic_loss(1e-4, **p3)
    eps3 = (d.pendulum_frequency(**q3) / d.violin_frequency(
        p3["m"], p3["N"], p3["l"], p3["r"], p3["rho"], p3["g"])) ** 2
    assert abs(invQ3 / d.dilution_loss(1e-4, **q3) - 1) < 20 * eps3
    assert abs(f3 / d.pendulum_frequency(**q3) - 1) < 20 * eps3
