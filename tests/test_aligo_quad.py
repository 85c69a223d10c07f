"""The aLIGO quadruple suspension's longitudinal chain (models/aligo_quad.toml)."""

import math
import tomllib

import numpy as np
import pytest

import e2esus
import stiffref
from e2esus.modelfile import build_from_dict
from lumped import chain_modes

MODEL = "models/aligo_quad.toml"
DAMPING = ["phi_steel", "phi_silica"]
MASSES = [22.1, 21.8, 39.6, 39.6]
LENGTHS = [0.416, 0.277, 0.341, 0.602]
COUNTS = [2, 4, 4, 4]
RADII = [520e-6, 350e-6, 310e-6, 205e-6]
DENS = [7800.0] * 3 + [2200.0]
MODULI = [212e9] * 3 + [72e9]
PHIS = [2e-4] * 3 + [4.1e-10]
G = 9.81


@pytest.fixture(scope="module")
def quad():
    return e2esus.load_model(MODEL)


@pytest.fixture(scope="module")
def pendulum_modes(quad):
    return quad.modes(0.1, 10.0, damping=DAMPING)


def lumped_stiff_chain():
    """Point masses on massless clamped stiff wires: complex stiffness per stage (docs/stiff_wire.md)
    ``K = N T/(l - 2 d_c tanh(l/(2 d_c)))``, ``d_c = sqrt(E(1 + i phi) I/T)``; returns (f Hz, Q)."""
    rho = [dn * math.pi * r**2 for dn, r in zip(DENS, RADII)]
    wire_mass = [n * rh * ln for n, rh, ln in zip(COUNTS, rho, LENGTHS)]
    k = []
    for i in range(4):
        T = G * (sum(MASSES[i:]) + sum(wire_mass[i + 1:])) / COUNTS[i]
        dc = np.sqrt(MODULI[i] * (1 + 1j * PHIS[i]) * math.pi * RADII[i] ** 4 / 4 / T)
        k.append(COUNTS[i] * T / (LENGTHS[i] - 2 * dc * np.tanh(LENGTHS[i] / (2 * dc))))
    K = np.zeros((4, 4), complex)
    for i in range(4):
        K[i, i] += k[i]
        if i:
            K[i - 1, i - 1] += k[i]
            K[i - 1, i] -= k[i]
            K[i, i - 1] -= k[i]
    mh = np.diag(1 / np.sqrt(MASSES))
    w2 = np.linalg.eigvals(mh @ K @ mh)
    s = 1j * np.sqrt(w2)
    order = np.argsort(np.abs(s))
    s = s[order]
    return np.abs(s) / (2 * math.pi), np.abs(s) / (-2 * s.real)


def test_four_pendulum_modes_against_lumped_chains(quad, pendulum_modes):
    modes = pendulum_modes
    assert len(modes) == 4 and all(m.label.startswith("pendulum") for m in modes)
    f = np.array([m.frequency for m in modes])
    # the quoted lumped-chain values (massless ideal strings) ...
    ideal = chain_modes(MASSES, LENGTHS, g=G)
    np.testing.assert_allclose(ideal, [0.44, 0.99, 1.98, 3.38], atol=0.006)
    # ... which bending raises by about d/l per wire (at most 1.2 %)
    assert np.all(f > ideal) and np.all(f < 1.012 * ideal)
    # the same chain with the clamped stiff wires' static stiffness (complex: loss angle)
    f_ref, q_ref = lumped_stiff_chain()
    np.testing.assert_allclose(f, f_ref, rtol=5e-4)              # wire mass: ~1e-4
    np.testing.assert_allclose([m.q for m in modes], q_ref, rtol=2e-3)
    # dilution: the pendulum Q's exceed the steel's 1/phi = 5000 by ~ l/d ~ 100
    assert min(m.q for m in modes) > 80 / 2e-4


def test_ideal_string_chain_matches_lumped():
    with open(MODEL, "rb") as fh:
        data = tomllib.load(fh)
    for el in data["elements"]:
        for k in ("transverse", "youngs_modulus", "loss_angle"):
            el.pop(k, None)
    string = build_from_dict(data, "quad_string.toml")
    f = string.modes(0.1, 10.0).frequencies
    np.testing.assert_allclose(f, chain_modes(MASSES, LENGTHS, g=G), rtol=5e-4)


def test_test_mass_violin_mode(quad):
    modes = quad.modes(400.0, 560.0, damping=DAMPING)
    fibre = [m for m in modes if m.label == "violin 1 of fibre"]
    assert len(fibre) == 1
    f = fibre[0].frequency
    T = G * MASSES[3] / 4
    rho = DENS[3] * math.pi * RADII[3] ** 2
    EI = MODULI[3] * math.pi * RADII[3] ** 4 / 4
    fixed = float(stiffref.violin_frequency(1, T, EI, rho, LENGTHS[3]))
    assert f == pytest.approx(fixed, rel=1e-4)          # the masses barely move at 482 Hz
    assert f == pytest.approx(483.0, rel=5e-3)
    ideal = math.sqrt(T / rho) / (2 * LENGTHS[3])
    assert f / ideal - 1 == pytest.approx(2 * math.sqrt(EI / T) / LENGTHS[3], rel=0.02)
    # Q ~ 1/(phi (2d/l)(1 + pi^2 d/(2l))) ~ 7e11; Im s is ~1e-12 of |s|, so only a few digits
    x = math.sqrt(EI / T) / LENGTHS[3]
    assert fibre[0].q == pytest.approx(1 / (PHIS[3] * 2 * x * (1 + math.pi**2 * x / 2)), rel=0.05)


def _agree(quad, backend):
    f = np.logspace(-1, 3, 400)
    H0 = quad.frequency_response(f, backend="numpy")
    H1 = quad.frequency_response(f, backend=backend)
    # Both evaluate the conditioned form (Assembly.for_numerics), in which every wire's
    # end-to-end difference C_same - C_cross is an entry of its own, so the low-frequency
    # cancellation of the joint form (rounding amplified by ~(a/omega l)^2 ~ 1e6 at 0.1 Hz)
    # does not occur.  Measured normwise: 6e-14 below 10 Hz (at the pendulum resonances),
    # 4.6e-12 overall, at 362 Hz below the top wires' first violin mode (371 Hz); there the
    # CasADi evaluator is 4.6e-12 from 40 digits and numpy 1.3e-14, while rounding the
    # matrix entries to double alone moves H by 6e-13.  The tolerances are ~10x those.
    err = np.linalg.norm(H1 - H0, axis=(1, 2)) / np.linalg.norm(H0, axis=(1, 2))
    assert err.max() < 5e-11
    assert err[f < 10].max() < 6e-13


def test_backends_agree_casadi(quad):
    _agree(quad, "casadi")


@pytest.mark.compiler
def test_backends_agree_compiled(quad):
    _agree(quad, "compiled")
