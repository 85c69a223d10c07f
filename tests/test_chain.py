"""Chains: pendulum modes against a lumped model, reciprocity, reality, passivity, T's structure."""

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

import e2esus
from e2esus.backends.numpy_backend import NumpyEvaluator

from lumped import chain_modes

CELLA = [142, 164, 135, 132, 128, 116, 163, 30, 30]


def det_zeros(model, fmax, n_grid=20000):
    """Zeros of det T(i 2 pi f) below fmax for an undamped model (det T is real there)."""
    ev = NumpyEvaluator(model.assembly)
    p = model.parameter_vector()

    def det(f):
        T = ev.matrices(np.atleast_1d(2j * np.pi * f), p)["T"]
        # scale rows so that the determinant stays in range
        T = T / np.abs(T).max(axis=2, keepdims=True)
        return np.linalg.det(T).real

    f = np.linspace(0.01, fmax, n_grid)
    d = det(f)
    idx = np.where(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    return np.array([brentq(lambda x: det(x)[0], f[i], f[i + 1], xtol=1e-12) for i in idx])


@pytest.mark.parametrize("name, masses", [("double_pendulum", [142, 898]), ("cella_chain", CELLA)])
def test_pendulum_modes_match_lumped_chain(name, masses):
    model = e2esus.load_model(f"models/{name}.toml", params={"gamma_over_rho": 0.0})
    ref = chain_modes(masses, [1.0] * len(masses), g=model.parameter_values["g"])
    got = det_zeros(model, fmax=1.5 * ref.max())
    assert len(got) == len(ref)
    np.testing.assert_allclose(np.sort(got), np.sort(ref), rtol=3e-3)


@pytest.mark.parametrize("gamma", [0.0, 1.0])
def test_maxwell_betti_reciprocity(gamma):
    model = e2esus.load_model("models/cella_chain.toml", params={"gamma_over_rho": gamma})
    f = np.logspace(-1, np.log10(2000), 300)
    forces = [f"force{k}.x" for k in range(1, 10)]
    H = model.frequency_response(f, inputs=forces, backend="numpy")   # (nf, 9 masses, 9 forces)
    asym = np.abs(H - np.swapaxes(H, 1, 2)).max(axis=(1, 2)) / np.abs(H).max(axis=(1, 2))
    assert asym.max() < 1e-9


def test_undamped_responses_are_real():
    """Figs. 6-10 plot |Im/Re| of the gamma = 0 responses: it must vanish to rounding."""
    model = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.0})
    f = np.logspace(-1, np.log10(2000), 2000)
    H = model.frequency_response(f, backend="numpy")
    ratio = np.abs(H.imag) / np.abs(H.real)
    assert np.nanmax(ratio) <= 1e-10


@pytest.mark.parametrize("name", ["simple_pendulum", "double_pendulum", "cella_chain"])
def test_damped_driving_points_are_passive(name):
    """Re of the driving-point mobility i w H_kk >= 0: a damped wire only absorbs power."""
    model = e2esus.load_model(f"models/{name}.toml", params={"gamma_over_rho": 0.5})
    f = np.logspace(-1, np.log10(2000), 1500)
    n = len(model.outputs)
    H = model.frequency_response(f, outputs=model.outputs, inputs=[f"force{k}.x" for k in range(1, n + 1)],
                                 backend="numpy")
    for k in range(n):
        mobility = 2j * np.pi * f * H[:, k, k]
        assert np.all(mobility.real >= -1e-12 * np.abs(mobility))


def test_low_frequency_limit_is_rigid():
    model = e2esus.load_model("models/cella_chain.toml")
    H = model.frequency_response([1e-3], inputs=["top.x"], backend="numpy")
    np.testing.assert_allclose(H[0, :, 0], 1.0, rtol=1e-3)


def test_T_is_symmetric_and_banded():
    model = e2esus.load_model("models/cella_chain.toml")
    T = model.assembly.T
    assert T.shape == (18, 18)
    assert sp.simplify(T - T.T) == sp.zeros(18, 18)
    for i in range(18):
        for k in range(18):
            if abs(i - k) > 1:
                assert T[i, k] == 0


def test_condensed_T_matches_seed_eqs_36_to_40():
    """Eliminating the drive reaction (eq. 16) from our T gives the seed's eqs. (36)-(40).

    The seed's rows are written here from eqs. (37)-(40) with the misprints
    of SEED_NOTES corrected (a_k^2 in eq. 39-40, the cross term W(l,0) in eq. 38/30).
    """
    model = e2esus.load_model("models/double_pendulum.toml")
    asm = model.assembly
    s = asm.s
    p = model.symbols
    T, A = asm.T, asm.A
    # Schur complement on the drive row/column (unknown 0 is the suspension-point force G)
    Tc = T[1:, 1:] - T[1:, 0] * T[0, 1:] / T[0, 0]
    Ac = A[1:, :] - T[1:, 0] * A[0, :] / T[0, 0]

    def W(k):  # (a^2/T) W(l,l) and (a^2/T) W(l,0) of wire k, eqs. (12)-(13)
        rho = p["wire_density"] * sp.pi * p["wire_radius"] ** 2
        Tk = p["g"] * (p["m1"] + p["m2"] + rho * p["l2"]) if k == 1 else p["g"] * p["m2"]
        spr = sp.sqrt((s**2 + p["gamma_over_rho"] * s) * rho / Tk)
        lk = p["l1"] if k == 1 else p["l2"]
        return 1 / (Tk * spr * sp.tanh(spr * lk)), 1 / (Tk * spr * sp.sinh(spr * lk))

    (w1ll, w1l0), (w2ll, w2l0) = W(1), W(2)
    m1, m2 = p["m1"], p["m2"]
    seed_T = sp.Matrix([
        [s**2 * (w1ll - w1l0**2 / w1ll) + 1 / m1, 1 / m1, 0],                 # eq. (37)
        [1 / m1, s**2 * w2ll + 1 / m1, s**2 * w2l0],                            # eq. (38), k = 1
        [0, s**2 * w2l0, s**2 * w2ll + 1 / m2],                                 # eq. (40), N = 2
    ])
    seed_A = sp.Matrix([                                                       # eq. (36), X = (X_s, F_1, F_2)
        [-s**2 * w1l0 / w1ll, 1 / m1, 0],
        [0, 1 / m1, 0],
        [0, 0, 1 / m2],
    ])
    rng = np.random.default_rng(3)
    for _ in range(5):
        sub = {p[k]: sp.Float(v) for k, v in model.parameter_values.items()}
        sub[s] = sp.Float(rng.uniform(-1, 1)) + sp.I * sp.Float(rng.uniform(1, 2000))
        for M1, M2 in ((Tc, seed_T), (Ac, seed_A)):
            a = np.array(M1.evalf(20, subs=sub), dtype=complex)
            b = np.array(M2.evalf(20, subs=sub), dtype=complex)
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_tensions_are_weight_below():
    model = e2esus.load_model("models/cella_chain.toml")
    v = model.parameter_values
    wire_mass = [v["wire_density"] * np.pi * (v[f"d{k}"] / 2) ** 2 * v[f"l{k}"] for k in range(1, 10)]
    for k in range(1, 10):
        below = sum(CELLA[k - 1:]) + sum(wire_mass[k:])
        got = _wire_tension(model, f"wire{k}")
        assert got == pytest.approx(v["g"] * below, rel=1e-14)


def _wire_tension(model, name):
    el = next(e for e in model.elements if e.name == name)
    sub = {model.symbols[k]: val for k, val in model.parameter_values.items()}
    return float(el.tension.xreplace(sub)) * el.count
