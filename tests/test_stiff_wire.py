"""Stiff wire (tension + bending, loss angle) against independent references.

References: a from-scratch mpmath solution of the boundary-value problem in
the plain exponential basis (``tests/stiffref.py``), González and Saulson's
expansions of the violin frequencies and losses, the exact pinned-pinned
spectrum, the ideal string, and the quasi-static pendulum derived in
``docs/stiff_wire.md``.
"""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus
import stiffref
from e2esus.backends.numpy_backend import _MODULES
from e2esus.elements.sources import DisplacementSource
from e2esus.elements.mass import PointMass
from e2esus.elements.stiff_wire import StiffWire, axial_compliances
from e2esus.elements.wire import Wire
from e2esus.errors import ModelError
from e2esus.modelfile import build_from_dict

S = sp.Symbol("s")

# aLIGO fused-silica fibre (l/d ~ 590) and a thin steel wire (l/d ~ 2400)
FIBRE = dict(T=39.6 * 9.81 / 4, rho=2200 * math.pi * 205e-6**2, E=72e9, I=math.pi * 205e-6**4 / 4, l=0.602)
THIN_STEEL = dict(T=10 * 9.81, rho=7800 * math.pi * 100e-6**2, E=212e9, I=math.pi * 100e-6**4 / 4, l=1.0)
STEEL = dict(T=603.8, rho=7800 * math.pi * 520e-6**2, E=212e9, I=math.pi * 520e-6**4 / 4, l=0.416)


def flex(p):
    return math.sqrt(p["E"] * p["I"] / p["T"])


def fixed_wire(vals, ends="clamped"):
    """A stiff wire held between two displacement sources (both ends fixed)."""
    sym = {k: sp.Symbol(k, positive=True) for k in ("T", "rho", "E", "I", "l")}
    sym["phi"] = sp.Symbol("phi", nonnegative=True)
    w = StiffWire("wire", sym["l"], sym["rho"], sym["E"], sym["I"], loss_angle=sym["phi"],
                  tension=sym["T"], ends=ends)
    params = {**{k: vals[k] for k in ("T", "rho", "E", "I", "l")}, "phi": vals.get("phi", 0.0)}
    return e2esus.Model([DisplacementSource("top"), w, DisplacementSource("bottom")],
                        [("wire.top", "top"), ("wire.bottom", "bottom")], params, symbols=sym)


def numeric(wire, which="compliances"):
    exprs = list(getattr(wire, which)(S))
    fn = sp.lambdify(S, exprs, modules=_MODULES)
    return lambda s: [complex(np.ravel(v)[0]) for v in fn(np.array([s], dtype=complex))]


# -- the Green's function ---------------------------------------------------------
@pytest.mark.parametrize("ends", ["clamped", "pinned"])
@pytest.mark.parametrize("p", [FIBRE, THIN_STEEL], ids=["fibre", "thin_steel"])
@pytest.mark.parametrize("phi,gamma", [(0.0, 0.0), (1e-3, 0.3)])
def test_compliances_match_mpmath_exp_basis(ends, p, phi, gamma):
    """C_same, C_cross agree with the 4x4 exp-basis solution at hundreds of digits (any l/d)."""
    w = StiffWire("w", p["l"], p["rho"], p["E"], p["I"], loss_angle=phi, gamma_over_rho=gamma,
                  tension=p["T"], ends=ends)
    fn = numeric(w)
    a = math.sqrt(p["T"] / p["rho"])
    f1 = a / (2 * p["l"])
    for s in (2j * math.pi * 0.01, 2j * math.pi * 0.9, 2j * math.pi * 0.37 * f1, -3 + 2j * math.pi * 1.001 * f1,
              2j * math.pi * 10.3 * f1, 20 + 300j):
        ref = stiffref.compliances(s, p["T"], p["E"] * (1 + 1j * phi) * p["I"], p["rho"], p["l"],
                                   gamma * p["rho"], ends)
        got = fn(s)
        for g, r in zip(got, ref):
            assert abs(g - r) <= 1e-11 * abs(r), (s, g, r)


def test_compliances_symmetry_and_units():
    """Each end sees the same compliance; static limits: rigid mass and the bending-shortened stretch."""
    p = FIBRE
    w = StiffWire("w", p["l"], p["rho"], p["E"], p["I"], tension=p["T"])
    same, cross = numeric(w)(2j * math.pi * 1e-3)
    mass = p["rho"] * p["l"]
    w0 = 2 * math.pi * 1e-3
    assert same == pytest.approx(-1 / (mass * w0**2), rel=1e-9, abs=0)   # free rigid wire, m/N
    d, L = flex(p), p["l"]
    # static odd compliance (l/2 - d tanh(l/2d))/T: the stretch shortened by the two boundary layers
    ce, co = numeric(w, "even_odd_compliances")(2j * math.pi * 1e-3)
    assert co.real == pytest.approx((L / 2 - d * math.tanh(L / (2 * d))) / p["T"], rel=1e-6, abs=0)
    # same - cross = C_odd (compared where the rigid-body terms do not swamp the difference)
    same, cross = numeric(w)(2j * math.pi * 1.0)
    ce, co = numeric(w, "even_odd_compliances")(2j * math.pi * 1.0)
    assert same - cross == pytest.approx(co, rel=1e-9, abs=0)
    assert same + cross == pytest.approx(ce, rel=1e-12, abs=0)


@pytest.mark.parametrize("ends", ["clamped", "pinned"])
def test_ideal_string_limit(ends):
    """EI -> 0: the stiff wire's compliances tend to coth(s'l)/(Ts') and csch(s'l)/(Ts'), error O(d/l)."""
    p = STEEL
    string = numeric(Wire("w", p["l"], p["rho"], 0.5, tension=p["T"]))
    for scale in (1e-6, 1e-10):
        w = StiffWire("w", p["l"], p["rho"], p["E"] * scale, p["I"], gamma_over_rho=0.5, tension=p["T"], ends=ends)
        d_over_l = math.sqrt(scale) * flex(p) / p["l"]
        stiff = numeric(w)
        for s in (2j * math.pi * 0.5, 2j * math.pi * 123.0, -2 + 2j * math.pi * 800, 5 + 10j):
            for a, b in zip(stiff(s), string(s)):
                assert abs(a - b) <= 40 * d_over_l * abs(b) + 1e-300


def test_string_limit_of_whole_quad():
    """The quad with moduli scaled by 1e-14 responds like the same chain of ideal strings."""
    import tomllib

    with open("models/aligo_quad.toml", "rb") as fh:
        data = tomllib.load(fh)
    stiff = build_from_dict(data, "aligo_quad.toml",
                            params={"steel_modulus": 212e9 * 1e-14, "silica_modulus": 72e9 * 1e-14})
    for el in data["elements"]:
        for k in ("transverse", "youngs_modulus", "loss_angle"):
            el.pop(k, None)
    string = build_from_dict(data, "quad_string.toml")
    f = np.logspace(-1, 3, 300)
    Hs = stiff.frequency_response(f, backend="numpy")
    Hr = string.frequency_response(f, backend="numpy")
    assert np.max(np.abs(Hs - Hr) / np.abs(Hr)) < 1e-5


# -- violin modes -------------------------------------------------------------------
def gonzalez_saulson(n, p):
    x = flex(p) / p["l"]
    return n / (2 * p["l"]) * math.sqrt(p["T"] / p["rho"]) * (1 + 2 * x + (4 + n**2 * math.pi**2 / 2) * x**2)


@pytest.mark.parametrize("p", [FIBRE, STEEL], ids=["fibre", "steel"])
def test_violin_frequencies(p):
    """Mode finder on a fixed-fixed stiff wire = 50+-digit exp-basis roots; = González-Saulson to O((d/l)^3)."""
    n_modes = 5
    f1 = gonzalez_saulson(1, p)
    table = fixed_wire(p).modes(0.5 * f1, (n_modes + 0.5) * f1)
    assert len(table) == n_modes
    x = flex(p) / p["l"]
    for n, mode in enumerate(table, 1):
        assert mode.label == f"violin {n} of wire"
        ref = float(stiffref.violin_frequency(n, p["T"], p["E"] * p["I"], p["rho"], p["l"]))
        assert mode.frequency == pytest.approx(ref, rel=1e-11)
        gs = gonzalez_saulson(n, p)
        assert abs(gs - ref) / ref <= 2 * (8 + 1.25 * n**2 * math.pi**2) * x**3
        # the string alone is off by ~2d/l: the bending correction is really being tested
        assert abs(n * math.sqrt(p["T"] / p["rho"]) / (2 * p["l"]) - ref) / ref > 1.5 * x


def test_pinned_violin_frequencies_exact():
    """Pinned ends: zeros of C_even, C_odd at f_n = (n a/2l) sqrt(1 + (n pi d/l)^2) exactly."""
    from scipy.optimize import brentq

    p = STEEL
    w = StiffWire("w", p["l"], p["rho"], p["E"], p["I"], tension=p["T"], ends="pinned")
    fn = numeric(w, "even_odd_compliances")
    a, d, L = math.sqrt(p["T"] / p["rho"]), flex(p), p["l"]
    for n in range(1, 6):
        exact = n * a / (2 * L) * math.sqrt(1 + (n * math.pi * d / L) ** 2)
        k = 0 if n % 2 else 1    # odd n: even (symmetric) shape; even n: odd shape
        root = brentq(lambda f: fn(2j * math.pi * f)[k].real, exact * (1 - 1e-3), exact * (1 + 1e-3), xtol=1e-13)
        assert root == pytest.approx(exact, rel=1e-12)
        assert float(w.violin_frequency(n)) == pytest.approx(exact, rel=1e-14)


def _first_order_loss(n, p, phi):
    """phi_n = phi * EI d(omega_n^2)/d(EI) / omega_n^2 from the mpmath roots (exact to first order in phi)."""
    eps = mpmath.mpf("1e-12")
    with mpmath.workdps(80):
        EI = mpmath.mpf(p["E"]) * p["I"]
        fp = stiffref.violin_frequency(n, p["T"], EI * (1 + eps), p["rho"], p["l"], dps=300)
        fm = stiffref.violin_frequency(n, p["T"], EI * (1 - eps), p["rho"], p["l"], dps=300)
        return float(phi * (mpmath.log(fp**2) - mpmath.log(fm**2)) / (2 * eps))


@pytest.mark.parametrize("p,phi", [(STEEL, 2e-4), (FIBRE, 1e-6)], ids=["steel", "fibre"])
def test_violin_loss_dilution(p, phi):
    """1/Q of the violin modes = first-order energy ratio (mpmath) and González-Saulson to O(d/l)."""
    f1 = gonzalez_saulson(1, p)
    table = fixed_wire(dict(p, phi=phi)).modes(0.5 * f1, 4.5 * f1, damping=["phi"])
    assert len(table) == 4
    x = flex(p) / p["l"]
    for n, mode in enumerate(table, 1):
        loss = 1 / mode.q
        assert loss == pytest.approx(_first_order_loss(n, p, phi), rel=1e-4)
        gs = phi * 2 * x * (1 + n**2 * math.pi**2 * x / 2)
        assert loss == pytest.approx(gs, rel=2 * x)


def test_pendulum_dilution():
    """Point mass on a clamped stiff wire: omega^2 = Re K/m, 1/Q = Im K/Re K with
    K = T/(l - 2 d_c tanh(l/(2 d_c))), d_c = sqrt(E(1+i phi)I/T) (docs/stiff_wire.md); ~ phi d/(l - 2d)."""
    p = dict(FIBRE)
    m, g, phi = 39.6, 9.81, 1e-3
    sym = {k: sp.Symbol(k, positive=True) for k in ("m", "g", "rho", "E", "I", "l")}
    sym["phi"] = sp.Symbol("phi", nonnegative=True)
    w = StiffWire("wire", sym["l"], sym["rho"], sym["E"], sym["I"], loss_angle=sym["phi"], count=4)
    model = e2esus.Model([DisplacementSource("top"), w, PointMass("bob", sym["m"])],
                         [("wire.top", "top"), ("wire.bottom", "bob")],
                         dict(m=m, g=g, rho=p["rho"], E=p["E"], I=p["I"], l=p["l"], phi=phi), symbols=sym)
    mode = model.modes(0.2, 2.0, damping=["phi"])
    assert len(mode) == 1 and mode[0].label.startswith("pendulum")
    T = (m + 4 * p["rho"] * p["l"]) * g / 4
    dc = np.sqrt(p["E"] * (1 + 1j * phi) * p["I"] / T)
    K = 4 * T / (p["l"] - 2 * dc * np.tanh(p["l"] / (2 * dc)))
    wire_mass = 4 * p["rho"] * p["l"]
    assert mode[0].frequency == pytest.approx(math.sqrt(K.real / m) / (2 * math.pi), rel=wire_mass / m)
    assert 1 / mode[0].q == pytest.approx(K.imag / K.real, rel=10 * wire_mass / m, abs=0)
    d = flex(dict(p, T=T))
    assert 1 / mode[0].q == pytest.approx(phi * d / (p["l"] - 2 * d), rel=1e-3, abs=0)
    # the undiluted loss would be phi: the dilution factor (l - 2d)/d is ~ 300
    assert mode[0].q * phi > 250


def test_axial_compliances_with_loss_angle():
    """Longitudinal rod: rigid-mass limit and the static stretch with the complex modulus EA (1 + i phi); m/N."""
    EA, rho, L, phi = 72e9 * math.pi * 205e-6**2, 2200 * math.pi * 205e-6**2, 0.6, 1e-3
    same, cross = axial_compliances(S, EA, rho, L, loss_angle=phi)
    fn = sp.lambdify(S, [same, cross], modules=_MODULES)
    w = 2 * math.pi * 1e-2
    a, b = (complex(np.ravel(v)[0]) for v in fn(np.array([1j * w])))
    assert a == pytest.approx(-1 / (rho * L * w**2), rel=1e-9, abs=0)
    # same - cross = tanh(kl/2)/(EA_c k) -> l/(2 EA_c), EA_c = EA (1 + i phi)
    w = 2 * math.pi * 10.0
    a, b = (complex(np.ravel(v)[0]) for v in fn(np.array([1j * w])))
    eac = EA * (1 + 1j * phi)
    k = 1j * w * np.sqrt(rho / eac)
    assert a - b == pytest.approx(np.tanh(k * L / 2) / (eac * k), rel=1e-9, abs=0)
    assert a - b == pytest.approx(L / (2 * eac), rel=1e-4, abs=0)


# -- model files --------------------------------------------------------------------
def _stiff_pendulum(**wire):
    base = {"name": "w", "type": "wire", "length": "l", "radius": "r", "density": 7800.0,
            "transverse": "stiff", "youngs_modulus": "E_wire", "loss_angle": "phi"}
    base.update(wire)
    for k in [k for k, v in base.items() if v is None]:
        del base[k]
    return {"model": {"connect": [["w.top", "top"], ["w.bottom", "bob"]]},
            "parameters": {"l": 1.0, "r": 2e-4, "E_wire": 2e11, "phi": 1e-4, "m": 10.0, "g": 9.81},
            "elements": [{"name": "top", "type": "displacement"}, base,
                         {"name": "bob", "type": "mass", "mass": "m", "force": "f"}]}


def test_model_file_keys():
    m = build_from_dict(_stiff_pendulum(), "p.toml")
    w = m._by_name["w"]
    assert isinstance(w, StiffWire) and w.ends == "clamped"
    assert m.symbols["E_wire"].is_positive and m.symbols["phi"].is_nonnegative
    assert sp.simplify(w.second_moment - sp.pi * m.symbols["r"] ** 4 / 4) == 0
    m2 = build_from_dict(_stiff_pendulum(ends="pinned", second_moment=1e-15, radius=None, density=None,
                                         linear_density=1e-3), "p.toml")
    assert m2._by_name["w"].ends == "pinned" and float(m2._by_name["w"].second_moment) == 1e-15


@pytest.mark.parametrize("change,key,text", [
    (dict(transverse="bendy"), "elements.w.transverse", "string"),
    (dict(ends="free"), "elements.w.ends", "clamped"),
    (dict(youngs_modulus=None), "elements.w.youngs_modulus", "missing"),
    (dict(radius=None, density=None, linear_density=1e-3), "elements.w.second_moment", "second_moment"),
    (dict(modes=3), "elements.w.modes", "string"),
    (dict(transverse=None), "elements.w.youngs_modulus", "stiff"),
    (dict(loss_angle=-1e-3), "elements.w.loss_angle", ">= 0"),
    (dict(youngs_modulus=0.0), "elements.w.youngs_modulus", "> 0"),
])
def test_model_file_errors(change, key, text):
    with pytest.raises(ModelError) as exc:
        m = build_from_dict(_stiff_pendulum(**change), "p.toml")
        _ = m.assembly
    assert exc.value.key == key and text in exc.value.message and "\n" not in str(exc.value)


def test_negative_loss_angle_parameter_rejected():
    with pytest.raises(ModelError) as exc:
        build_from_dict(_stiff_pendulum(), "p.toml", params={"phi": -1.0})
    assert exc.value.key == "parameters.phi"
