"""Simple pendulum against the seed's closed forms eqs. (21)-(22), written independently in pendref.py."""

import random

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus
import pendref

MODEL = "models/simple_pendulum.toml"
#: the model's parameters, by name, as pendref takes them
NAMES = ["mass", "length", "wire_radius", "wire_density", "gamma_over_rho", "g"]


@pytest.fixture(scope="module")
def model():
    return e2esus.load_model(MODEL)


@pytest.fixture(scope="module")
def symbolic_tfs(model):
    return {inp: model.transfer_function("mass1.x", inp, symbolic=True) for inp in ("top.x", "force1.x")}


def test_symbolic_equals_eq21_at_random_points(model, symbolic_tfs):
    """Both transfer functions equal eq. (21) with symbolic parameters: 30-digit check at random points."""
    rng = random.Random(7)
    syms = {n: model.symbols[n] for n in NAMES}
    for _ in range(12):
        vals = {"mass": rng.uniform(1, 500), "length": rng.uniform(0.2, 3), "wire_radius": rng.uniform(1e-4, 3e-3),
                "wire_density": rng.uniform(2e3, 9e3), "gamma_over_rho": rng.uniform(0, 3), "g": rng.uniform(1, 20)}
        with mpmath.workdps(30):
            s = mpmath.mpc(rng.uniform(-2, 2), rng.uniform(-3000, 3000))
            ref = [complex(r) for r in pendref.eq21(s, **{n: mpmath.mpf(vals[n]) for n in NAMES}, lib=mpmath)]
            s_str = (str(s.real), str(s.imag))
        sub = {syms[n]: sp.Float(vals[n], 30) for n in NAMES}
        sub[model.assembly.s] = sp.Float(s_str[0], 30) + sp.I * sp.Float(s_str[1], 30)
        for inp, r in zip(("top.x", "force1.x"), ref):
            got = complex(symbolic_tfs[inp].evalf(30, subs=sub))
            assert abs(got - r) <= 1e-20 * abs(r) + 1e-300


def test_symbolic_difference_simplifies_to_zero(model, symbolic_tfs):
    """The symbolic drive response minus eq. (21) simplifies to zero exactly."""
    ref, _ = pendref.eq21(model.assembly.s, **{n: model.symbols[n] for n in NAMES}, lib=sp)
    diff = sp.simplify((symbolic_tfs["top.x"] - ref).rewrite(sp.exp))
    assert diff == 0


@pytest.mark.parametrize("gamma", [0.0, 0.01, 1.0])
def test_numeric_matches_eq21(model, gamma):
    f = np.logspace(-2, np.log10(3000), 800)
    vals = dict(model.parameter_values, gamma_over_rho=gamma)
    H = model.frequency_response(f, backend="numpy", params={"gamma_over_rho": gamma})
    ref_x, ref_f = pendref.eq21(2j * np.pi * f, **vals)
    for got, ref in ((H[:, 0, 0], ref_x), (H[:, 0, 1], ref_f)):
        err = np.abs(got - ref) / np.abs(ref)
        assert np.median(err) < 1e-12
        assert err.max() < 1e-8   # worst case: next to a violin resonance


def test_eq22_limit(model):
    """a -> infinity (massless wire) and gamma = 0 give 1/(1 - w^2 l/g)."""
    H = model.transfer_function("mass1.x", "top.x", symbolic=True)
    p = model.symbols
    eps = sp.Symbol("eps", positive=True)
    w = sp.Symbol("omega", positive=True)
    e = H.subs({p["gamma_over_rho"]: 0}).subs(p["wire_density"], eps).subs(model.assembly.s, sp.I * w)
    lim = sp.limit(e, eps, 0)
    assert sp.simplify(lim - 1 / (1 - w**2 * p["length"] / p["g"])) == 0


@pytest.mark.parametrize("density, rel", [(8.0e3, 2e-4), (1.0, 1e-7)])
def test_pendulum_pole_at_sqrt_g_over_l(density, rel):
    """The drive response has its pole at sqrt(g/l), lowered by the wire's mass.

    Expanding cos x - (m/(rho l)) x sin x = 0 (x = w l/a) to second order gives
    w^2 = (g/l)(1 - rho l/(3 m)): a third of the wire's mass rides with the bob.
    """
    m = e2esus.load_model(MODEL, params={"gamma_over_rho": 0.0, "wire_density": density})
    v = m.parameter_values
    f0 = np.sqrt(v["g"] / v["length"]) / (2 * np.pi)
    from scipy.optimize import brentq

    inv = lambda f: (1 / m.frequency_response([f], backend="numpy")[0, 0, 0]).real
    root = brentq(inv, 0.9 * f0, 1.1 * f0, xtol=1e-14)
    shift = density * np.pi * v["wire_radius"] ** 2 * v["length"] / (3 * v["mass"])
    assert root == pytest.approx(f0, rel=rel)
    assert root == pytest.approx(f0 * np.sqrt(1 - shift), rel=rel / 10)


def test_violin_modes_are_roots_of_characteristic_equation():
    """Poles of the undamped pendulum = roots of 1 + m s^2 tanh(l s')/(T s') = 0, s = i w."""
    m = e2esus.load_model(MODEL, params={"gamma_over_rho": 0.0})
    v = m.parameter_values
    from scipy.optimize import brentq

    inv = lambda f: (1 / m.frequency_response([f], backend="numpy")[0, 0, 0]).real
    roots, a = pendref.undamped_roots(v, 3)
    for n, x in enumerate(roots):
        # root n of cos x - c x sin x (x = w l/a) lies in (n pi, n pi + pi/2)
        lo, hi = (1e-6, np.pi / 2) if n == 0 else (n * np.pi + 1e-12, n * np.pi + np.pi / 2)
        assert lo < x < hi
        f_ref = x * a / v["length"] / (2 * np.pi)
        f_model = brentq(inv, f_ref * (1 - 1e-3), f_ref * (1 + 1e-3), xtol=1e-12)
        assert f_model == pytest.approx(f_ref, rel=1e-9)
