"""Self-checks of the independent tapered-fibre reference (tests/taperref.py).

The finite-element model is checked against an exact solution derived
separately (mpmath roots of the uniform tensioned-beam characteristic
equation, the string-with-mass roots, the clamped boundary-layer
asymptotics), never against numbers produced by the code under test.
"""

import math

import numpy as np
import pytest

import taperref as tr

G = 9.81
E_SILICA = 7.2e10
RHO_SILICA = 2200.0

# (L, radius, M): the nominal fibre share, and a short thick fibre with a
# light mass (larger d/L, larger fibre-to-mass ratio)
CASES = {
    "nominal": (0.6, 200e-6, 10.0),
    "short_thick_light": (0.3, 300e-6, 2.0),
}


def _f(xs):
    return np.array([float(x) for x in xs])


def _uniform_params(L, r, M):
    T = M * G
    EI = E_SILICA * math.pi * r**4 / 4
    rho = RHO_SILICA * math.pi * r**2
    d = math.sqrt(EI / T)
    mu = rho * L / M
    return T, EI, rho, d, mu


@pytest.fixture(scope="module", params=list(CASES))
def uniform_case(request):
    L, r, M = CASES[request.param]
    T, EI, rho, d, mu = _uniform_params(L, r, M)
    fe = tr.fibre_modes([(L, r)], T, M, E_SILICA, RHO_SILICA, n_modes=6)
    ex = tr.uniform_exact_modes(L, r, T, M, E_SILICA, RHO_SILICA, n_modes=6)
    return dict(L=L, r=r, M=M, T=T, d=d, mu=mu, rho=rho, fe=fe, ex=ex)


# ---------------------------------------------------------------- 1. uniform

def test_uniform_fe_matches_exact_characteristic_equation(uniform_case):
    fe, ex = uniform_case["fe"], uniform_case["ex"]
    f_ex = _f(ex["freq_hz"])
    q_ex = _f(ex["energy_ratio"])
    rel_f = np.abs(fe["freq_hz"] / f_ex - 1)
    rel_q = np.abs(fe["energy_ratio"] / q_ex - 1)
    assert np.all(rel_f < 1e-8), rel_f
    assert np.all(rel_q < 1e-6), rel_q
    # the stated error estimate bounds the true error
    assert np.all(np.abs(fe["freq_hz"] - f_ex) <= fe["err_estimate"]["freq_hz"])
    assert np.all(np.abs(fe["energy_ratio"] - q_ex) <= fe["err_estimate"]["energy_ratio"])
    # pendulum first, then violin modes near n/(2L) sqrt(T/rho)
    f1 = math.sqrt(uniform_case["T"] / uniform_case["rho"]) / (2 * uniform_case["L"])
    assert fe["freq_hz"][0] < 0.1 * f1
    n = np.arange(1, 6)
    assert np.all(np.abs(fe["freq_hz"][1:] / (n * f1) - 1) < 0.1)


def test_uniform_mesh_resolves_boundary_layers(uniform_case):
    fe, d = uniform_case["fe"], uniform_case["d"]
    assert fe["d_min"] == pytest.approx(d, rel=1e-9)
    assert fe["h_min"] < d / 10


def test_exact_energy_ratio_two_routes_agree(uniform_case):
    # quadrature over the exact mode shape vs Hellmann-Feynman on the determinant
    ex = uniform_case["ex"]
    for q, qh in zip(ex["energy_ratio"], ex["energy_ratio_hf"]):
        assert abs(q / qh - 1) < 1e-15


def test_exact_pendulum_vs_closed_form_asymptotics(uniform_case):
    c = uniform_case
    f_cf, q_cf = tr.uniform_pendulum_closed_form(c["L"], c["r"], c["T"], c["M"], E_SILICA, RHO_SILICA)
    f_ex = float(c["ex"]["freq_hz"][0])
    q_ex = float(c["ex"]["energy_ratio"][0])
    eps = c["d"] / c["L"]
    tol = 10 * (eps**2 + c["mu"] * eps + c["mu"] ** 2)
    assert abs(f_ex / f_cf - 1) < tol
    assert abs(q_ex / q_cf - 1) < tol
    # and the bare pendulum sqrt(T/(M L)) is off by the first-order d/L term
    f0 = math.sqrt(c["T"] / (c["M"] * c["L"])) / (2 * math.pi)
    assert abs(f_ex / f0 - 1) > 0.5 * eps


# ---------------------------------------------------------------- 2. string limit

def test_string_limit_with_end_mass():
    L, r, M = 0.6, 200e-6, 10.0
    T = M * G
    E = E_SILICA * 1e-6  # d/L ~ 1.6e-6
    EI = E * math.pi * r**4 / 4
    rho = RHO_SILICA * math.pi * r**2
    d = math.sqrt(EI / T)
    eps = d / L
    mu = rho * L / M
    fe = tr.fibre_modes([(L, r)], T, M, E, RHO_SILICA, n_modes=6)
    fs = _f(tr.string_with_mass_freqs(L, T, rho, M, 6))
    # the string-with-mass roots x tan x = mu (x = kL) lie above n/(2L) sqrt(T/rho)
    # by the end-mass correction mu/(n pi)^2, and the pendulum root is
    # sqrt(T/(M L))/(2 pi) (1 - mu/6 + ...)
    n = np.arange(1, 6)
    shift = fs[1:] / (n / (2 * L) * math.sqrt(T / rho)) - 1
    assert np.all(np.abs(shift / (mu / (n * math.pi) ** 2) - 1) < 1e-3)
    assert fs[0] / (math.sqrt(T / (M * L)) / (2 * math.pi)) - 1 == pytest.approx(-mu / 6, rel=1e-3)
    # approach: first-order d/L correction, 2 d/L for violin modes (clamps
    # shorten the string by d at each end), d/L for the pendulum
    # (omega^2 ~ T/(M (L - 2d)))
    c = (fe["freq_hz"] / fs - 1) / eps
    assert np.all(fe["freq_hz"] > fs)
    assert c[0] == pytest.approx(1.0, abs=1e-3)
    assert np.all(np.abs(c[1:] - 2.0) < 1e-3)
    # sharper: the string with mass on the effective length L - 2 d
    fs2 = _f(tr.string_with_mass_freqs(L - 2 * d, T, rho, M, 6))
    nn = np.arange(6)
    tol = 2 * (4 + nn**2 * math.pi**2 / 2) * eps**2 + 10 * mu * eps + 1e-10
    assert np.all(np.abs(fe["freq_hz"] / fs2 - 1) < tol)
    # energy ratio -> d/L (pendulum), 2 d/L (violin)
    q = fe["energy_ratio"] / eps
    assert q[0] == pytest.approx(1.0, abs=1e-3)
    assert np.all(np.abs(q[1:] - 2.0) < 1e-3)


# ---------------------------------------------------------------- 3. piecewise == uniform

def test_three_equal_segments_equal_uniform():
    L, r, M = 0.6, 200e-6, 10.0
    T = M * G
    uni = tr.fibre_modes([(L, r)], T, M, E_SILICA, RHO_SILICA, n_modes=6)
    three = tr.fibre_modes([(L / 3, r)] * 3, T, M, E_SILICA, RHO_SILICA, n_modes=6)
    # per-segment material given explicitly, form (a) with 4-tuples
    three4 = tr.fibre_modes([(L / 3, r, E_SILICA, RHO_SILICA)] * 3, T, M, n_modes=6)
    # the extra breakpoints change the mesh, so this compares two discretisations
    assert three["n_elements"] != uni["n_elements"]
    for res in (three, three4):
        assert np.all(np.abs(res["freq_hz"] / uni["freq_hz"] - 1) < 1e-9)
        assert np.all(np.abs(res["energy_ratio"] / uni["energy_ratio"] - 1) < 1e-9)


def test_callable_profile_equals_segments():
    # form (b): a step function r(z) with its breakpoints == form (a)
    L, M = 0.6, 10.0
    T = M * G
    segs = [(0.02, 400e-6), (0.56, 200e-6), (0.02, 400e-6)]

    def r(z):
        z = np.asarray(z)
        return np.where((z < 0.02) | (z > 0.58), 400e-6, 200e-6)

    a = tr.fibre_modes(segs, T, M, E_SILICA, RHO_SILICA, n_modes=4)
    b = tr.fibre_modes(r, T, M, E_SILICA, RHO_SILICA, n_modes=4, L=L, breakpoints=[0.02, 0.58])
    assert np.all(np.abs(a["freq_hz"] / b["freq_hz"] - 1) < 1e-12)
    assert np.all(np.abs(a["energy_ratio"] / b["energy_ratio"] - 1) < 1e-10)
    # and the thick ends matter (so the comparison above can fail)
    uni = tr.fibre_modes([(L, 200e-6)], T, M, E_SILICA, RHO_SILICA, n_modes=4)
    assert np.all(np.abs(a["energy_ratio"] / uni["energy_ratio"] - 1) > 0.5)


# ---------------------------------------------------------------- 4. convergence

PROFILES = {
    "step_20mm": [(0.02, 400e-6), (0.56, 200e-6), (0.02, 400e-6)],
    "taper_5mm_3mm": tr.tapered_profile(0.6, 200e-6, 800e-6, 0.005, 0.003,
                                        E=E_SILICA, density=RHO_SILICA),
}


@pytest.mark.parametrize("name", list(PROFILES))
def test_halving_mesh_changes_less_than_error_estimate(name):
    M = 10.0
    T = M * G
    prof = PROFILES[name]
    base = tr.fibre_modes(prof, T, M, E_SILICA, RHO_SILICA, n_modes=4, levels=(1, 2, 4))
    fine = tr.fibre_modes(prof, T, M, E_SILICA, RHO_SILICA, n_modes=4, levels=(2, 4, 8))
    for key in ("freq_hz", "energy_ratio"):
        assert np.all(np.abs(fine[key] - base[key]) <= base["err_estimate"][key]), key
        # the estimate shrinks with refinement
        assert np.all(fine["err_estimate"][key] <= base["err_estimate"][key]), key
    # the accuracy targets are met
    assert np.all(base["err_estimate"]["freq_hz"] / base["freq_hz"] < 1e-8)
    assert np.all(base["err_estimate"]["energy_ratio"] / base["energy_ratio"] < 1e-6)
    # raw FE converges at the Hermite-cubic rate h^4
    assert np.all((fine["observed_order"] > 3.5) & (fine["observed_order"] < 5.0))
    lv = fine["energy_ratio_levels"]
    q_order = np.log2(np.abs((lv[0] - lv[1]) / (lv[1] - lv[2])))
    assert np.all((q_order > 3.5) & (q_order < 5.0))
