"""Suspension thermal noise: closed forms, an independent dilution model, mpmath, backends, the breakdown."""

import math

import dilutionref
import mpmath
import numpy as np
import pytest
import stiffref
from hypothesis import given, settings
from hypothesis import strategies as st

import e2esus
from e2esus.errors import ChannelError, ModelError, ParameterError
from e2esus.loss import Loss, tau_round, thermoelastic_strength
from e2esus.modelfile import build_from_dict

KB = 1.380649e-23


def oscillator(m=2.0, k=300.0, phi=1e-3, c=0.0, temperature=None):
    spring = {"name": "spring", "type": "joint_spring", "carries": ["mass.p"], "stiffness": "k", "loss_angle": "phi",
              "damping": "c"}
    if temperature is not None:
        spring["temperature"] = temperature
    return build_from_dict({
        "model": {"name": "osc", "connect": [["ground.p", "mass.p"]]},
        "parameters": {"m": m, "k": k, "phi": phi, "c": c},
        "elements": [{"name": "ground", "type": "displacement"},
                     {"name": "mass", "type": "mass", "mass": "m", "force": "f"}, spring]})


FIBRE = dict(m=39.6, N=4, l=0.602, r=205e-6, E=72e9, rho=2200.0, g=9.81)


def fibre_pendulum(phi=4e-10, **kw):
    p = {**FIBRE, **kw}
    return build_from_dict({
        "model": {"name": "fibre_pendulum", "connect": [["fibre.top", "top"], ["fibre.bottom", "tm"]],
                  "outputs": ["tm.x"]},
        "parameters": {"m": p["m"], "l": p["l"], "r": p["r"], "phi": phi, "g": p["g"]},
        "elements": [{"name": "top", "type": "displacement"},
                     {"name": "fibre", "type": "wire", "transverse": "stiff", "count": p["N"], "length": "l",
                      "radius": "r", "density": p["rho"], "youngs_modulus": p["E"], "loss_angle": "phi"},
                     {"name": "tm", "type": "mass", "mass": "m", "force": "force_tm"}]})


# -- closed forms -------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(m=st.floats(0.1, 50), k=st.floats(1, 1e4), phi=st.floats(1e-9, 1e-1), f=st.floats(0.01, 100))
def test_structural_oscillator_against_closed_form(m, k, phi, f):
    model = oscillator(m, k, phi)
    w = 2 * math.pi * f
    closed = 4 * KB * 290 * k * phi / (w * ((k - m * w * w) ** 2 + k * k * phi * phi))
    n = model.thermal_noise([f], "mass.x", backend="numpy")
    assert n.total[0] ** 2 == pytest.approx(closed, rel=1e-11, abs=0)


@settings(max_examples=40, deadline=None)
@given(m=st.floats(0.1, 50), k=st.floats(1, 1e4), c=st.floats(1e-6, 10), f=st.floats(0.01, 100))
def test_viscous_oscillator_against_closed_form(m, k, c, f):
    model = oscillator(m, k, 0.0, c)
    w = 2 * math.pi * f
    closed = 4 * KB * 290 * c / ((k - m * w * w) ** 2 + (w * c) ** 2)
    n = model.thermal_noise([f], "mass.x", backend="numpy", temperature=290.0)
    assert n.total[0] ** 2 == pytest.approx(closed, rel=1e-11, abs=0)


def test_element_temperature_and_frequency_dependent_loss():
    """An element's own temperature scales its PSD; a loss angle given as an expression of f is evaluated at f."""
    f = np.array([0.3, 3.0, 30.0])
    cold = oscillator(temperature=4.0).thermal_noise(f, "mass.x", backend="numpy")
    warm = oscillator().thermal_noise(f, "mass.x", backend="numpy")
    assert cold.temperatures == {"spring": 4.0}
    np.testing.assert_allclose(cold.total ** 2 / warm.total ** 2, 4.0 / 290.0, rtol=1e-12)
    model = build_from_dict({
        "model": {"name": "osc", "connect": [["ground.p", "mass.p"]]},
        "parameters": {"m": 2.0, "k": 300.0},
        "elements": [{"name": "ground", "type": "displacement"},
                     {"name": "mass", "type": "mass", "mass": "m", "force": "f"},
                     {"name": "spring", "type": "joint_spring", "carries": ["mass.p"], "stiffness": "k",
                      "loss_angle": "1e-4 * sqrt(f / 10) + 2e-5"}]})
    n = model.thermal_noise(f, "mass.x", backend="numpy")
    w, phi = 2 * np.pi * f, 1e-4 * np.sqrt(f / 10) + 2e-5
    closed = 4 * KB * 290 * 300 * phi / (w * ((300 - 2 * w * w) ** 2 + 300**2 * phi**2))
    np.testing.assert_allclose(n.total ** 2, closed, rtol=1e-11)
    # the compiled evaluator takes the same expression of s
    np.testing.assert_allclose(model.thermal_noise(f, "mass.x", backend="casadi").total, n.total, rtol=1e-12)


# -- thermoelastic constants ---------------------------------------------------------------
def test_thermoelastic_constants_of_a_silica_fibre():
    """Delta and the peak of a 200 um fused-silica fibre against the published forms.

    Zener's relaxation time of a cylinder, tau = d^2/(13.55 D) with the
    diffusivity D = K/(rho C) (A. S. Nowick and B. S. Berry, *Anelastic
    relaxation in crystalline solids*, 1972, sec. 17.3); the strength
    Delta = E T (alpha - sigma beta/E)^2/(rho C) of G. Cagnoli and P. Willems,
    Phys. Rev. B 65, 174111 (2002), eq. (11), which vanishes at
    sigma = alpha E/beta: with the silica constants of the aLIGO design
    (alpha = 3.9e-7/K, beta = 1.52e-4/K, E = 72 GPa) 185 MPa, near the
    195 MPa of the 800 um fibre necks that null it in aLIGO (A. V. Cumming
    et al., Class. Quantum Grav. 29, 035003 (2012)).
    """
    mats = e2esus.loss.shipped_materials()["fused_silica"]
    rho, C, K, E = mats["density"], mats["specific_heat"], mats["conductivity"], mats["youngs_modulus"]
    alpha, beta = mats["alpha"], mats["beta"]
    d = 200e-6
    D = K / (rho * C)
    f_peak_zener = 13.55 * D / (2 * math.pi * d**2)
    tau = float(tau_round(rho, C, d, K))
    assert 1 / (2 * math.pi * tau) == pytest.approx(f_peak_zener, rel=2e-3, abs=0)     # 0.0737 vs 1/13.55
    assert 1 / (2 * math.pi * tau) == pytest.approx(43.8, abs=0.1)              # Hz
    delta0 = float(thermoelastic_strength(E, 290.0, alpha, beta, 0.0, rho, C))
    assert delta0 == pytest.approx(E * alpha**2 * 290 / (rho * C), rel=1e-14, abs=0)
    assert delta0 == pytest.approx(1.87e-6, rel=5e-3, abs=0)
    sigma_null = alpha * E / beta
    assert float(thermoelastic_strength(E, 290.0, alpha, beta, sigma_null, rho, C)) < 1e-30
    assert sigma_null == pytest.approx(195e6, rel=0.06, abs=0)
    # the loss of the element: Delta omega tau/(1 + omega^2 tau^2) at s = i omega, peak Delta/2 at 1/(2 pi tau)
    import sympy as sp

    mat = e2esus.loss.Material("fs", {k: sp.Float(v) for k, v in mats.items()})
    loss = Loss(structural=sp.Float(0), material=mat, geometry="round", size=sp.Float(d))
    for f in (4.38, 43.8, 438.0):
        w = 2 * math.pi * f
        got = complex(loss.angle(sp.I * w, stress=0).evalf())
        assert got.real == pytest.approx(delta0 * w * tau / (1 + (w * tau) ** 2), rel=1e-12, abs=0)
        assert abs(got.imag) < 1e-25


# -- dilution of the fibre loss by gravity -----------------------------------------------------
def test_pendulum_loss_is_diluted_by_the_energy_ratio():
    """phi_pendulum = phi * bending/total energy (independent quasi-static and dynamic fibre model)."""
    phi = 4.1e-10
    model = fibre_pendulum(phi)
    args = (FIBRE["m"], FIBRE["N"], FIBRE["l"], FIBRE["r"], FIBRE["E"], FIBRE["g"])
    f0 = dilutionref.pendulum_frequency(*args)
    H = model.frequency_response([f0 / 3, f0], outputs=["tm.x"], inputs=["force_tm.x"], backend="numpy")[:, 0, 0]
    w = 2 * math.pi * np.array([f0 / 3, f0])
    inv = 1 / H
    k_eff = inv.real + FIBRE["m"] * w**2          # 1/H = k (1 + i phi_p) - m w^2 (force on the mass)
    phi_p = inv.imag / k_eff
    ref = dilutionref.dilution_loss(phi, *args)
    _f_dyn, q_inv = dilutionref.dynamic_loss(phi, *args[:5], FIBRE["rho"], FIBRE["g"])
    assert abs(phi_p[1]) == pytest.approx(float(q_inv), rel=2e-5, abs=0)
    assert abs(phi_p[0]) == pytest.approx(ref, rel=2e-5, abs=0)                # quasi-static, (f/f_violin)^2 ~ 2e-7
    assert abs(k_eff[0]) == pytest.approx(dilutionref.k_eff_closed(*args), rel=1e-5, abs=0)
    # and the thermal noise at f0/3 is the FDT of that oscillator
    n = model.thermal_noise([f0 / 3], "tm.x", backend="numpy")
    assert n.total[0] ** 2 == pytest.approx(4 * KB * 290 * abs(H[0].imag) / w[0], rel=1e-13, abs=0)


# -- cancellation-sensitive Im H: mpmath and the backends ----------------------------------------
def _mp_pendulum(f, phi):
    p = FIBRE
    with mpmath.workdps(40):
        T = mpmath.mpf(p["m"]) * mpmath.mpf(p["g"]) / p["N"]
        r = mpmath.mpf(p["r"])
        EI = mpmath.mpf(p["E"]) * (1 + 1j * mpmath.mpf(phi)) * mpmath.pi * r**4 / 4
        rho = mpmath.mpf(p["rho"]) * mpmath.pi * r**2
        s = 2j * mpmath.pi * mpmath.mpf(f)
        cs, cc = stiffref.compliances(s, T, EI, rho, mpmath.mpf(p["l"]))
        cb = (cs - cc**2 / cs) / p["N"]          # bottom end, top held
        return complex(1 / (1 / cb - p["m"] * (2 * mpmath.pi * mpmath.mpf(f)) ** 2))   # m x'' = F - x/cb


def test_im_h_at_a_silica_loss_angle_against_mpmath_and_across_backends():
    f = np.array([0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0])
    model = fibre_pendulum(4e-10)
    H = {b: model.frequency_response(f, outputs=["tm.x"], inputs=["force_tm.x"], backend=b)[:, 0, 0]
         for b in ("numpy", "casadi", "compiled")}
    ref = np.array([_mp_pendulum(fk, 4e-10) for fk in f])
    np.testing.assert_allclose(H["numpy"].imag, ref.imag, rtol=1e-9)
    np.testing.assert_allclose(H["compiled"].imag, H["numpy"].imag, rtol=1e-8)
    np.testing.assert_allclose(H["casadi"].imag, H["numpy"].imag, rtol=1e-8)


def test_quad_fibre_im_h_across_backends():
    """The 1-D quad's test-mass compliance with only the fibre's 4.1e-10 loss on: Im H numpy vs compiled.

    The loss angles of aligo_quad are parameters shared by three wires: the noise view switches them per
    element."""
    model = e2esus.load_model("aligo_quad").noise_view
    off = {p: 0.0 for e, p in model.loss_switches.items() if e != "fibre"}
    assert len(off) == 3
    f = np.geomspace(1, 1000, 25)
    h = {b: model.frequency_response(f, outputs=["test_mass.x"], inputs=["force_tm.x"], backend=b,
                                     params=off)[:, 0, 0] for b in ("numpy", "compiled")}
    np.testing.assert_allclose(h["compiled"].imag, h["numpy"].imag, rtol=1e-8)


# -- the breakdown -----------------------------------------------------------------------------
def test_breakdown_sums_to_the_total():
    """Each element alone: the sum equals the total up to terms of third order in the loss angles.

    On the imaginary axis the lossless response is real, so a product of two
    losses i phi_a i phi_b is real: Im H has no second-order cross terms and
    sum_e S_e = S (1 + O(phi^2)) away from resonances.
    """
    model = e2esus.load_model("aligo_quad")
    f = np.geomspace(5, 300, 30)
    f = f[(np.abs(f - 430) > 50)]
    n = model.thermal_noise(f, "test_mass.x", backend="numpy")
    rel = np.abs(n.sum_of_contributions**2 / n.total**2 - 1)
    # phi_steel^2 = 4e-8 times the resonances' enhancement nearby; measured 2.5e-11 at 5 Hz, 1e-15 at 300 Hz
    assert np.max(rel) < 1e-10
    assert np.max(rel) > 1e-13                # it is not exact: the test can tell the two apart
    # with one dissipative element the contribution is the total exactly
    one = oscillator().thermal_noise(f, "mass.x", backend="numpy")
    np.testing.assert_allclose(one.contributions["spring"], one.total, rtol=1e-14)


def test_strain_and_files(tmp_path):
    model = oscillator()
    n = model.thermal_noise(np.geomspace(1, 10, 5), "mass.x", backend="numpy")
    h = n.to_strain(4000.0, 4)
    np.testing.assert_allclose(h.total, n.total * 2 / 4000.0, rtol=1e-15)
    n.save_csv(tmp_path / "n.csv")
    data = np.loadtxt(tmp_path / "n.csv", delimiter=",", skiprows=3)
    np.testing.assert_allclose(data[:, 1], n.total, rtol=1e-9)
    n.save_npz(tmp_path / "n.npz")
    z = np.load(tmp_path / "n.npz")
    np.testing.assert_allclose(z["contribution_spring"], n.contributions["spring"])
    with pytest.raises(ParameterError, match="arm length"):
        n.to_strain(-1.0)


def test_bad_noise_requests():
    model = oscillator()
    with pytest.raises(ChannelError, match="unknown output channel"):
        model.thermal_noise([1.0], "mass.y")
    with pytest.raises(ParameterError, match="temperature"):
        model.thermal_noise([1.0], "mass.x", temperature=-1.0)
    lossless = build_from_dict({
        "model": {"name": "lossless", "connect": [["ground.p", "mass.p"]]},
        "parameters": {"m": 1.0, "k": 1.0},
        "elements": [{"name": "ground", "type": "displacement"},
                     {"name": "mass", "type": "mass", "mass": "m", "force": "f"},
                     {"name": "spring", "type": "joint_spring", "carries": ["mass.p"], "stiffness": "k"}]})
    with pytest.raises(ModelError, match="no dissipative element"):
        lossless.thermal_noise([1.0], "mass.x")
    nof = build_from_dict({
        "model": {"name": "nof", "connect": [["ground.p", "mass.p"]]},
        "parameters": {"m": 1.0, "k": 1.0},
        "elements": [{"name": "ground", "type": "displacement"}, {"name": "mass", "type": "mass", "mass": "m"},
                     {"name": "spring", "type": "joint_spring", "carries": ["mass.p"], "stiffness": "k",
                      "loss_angle": 1e-3}]})
    with pytest.raises(ChannelError, match="no conjugate force"):
        nof.thermal_noise([1.0], "mass.x")


def test_material_errors():
    base = {"model": {"name": "w", "connect": [["w.top", "top"], ["w.bottom", "m"]]},
            "parameters": {"g": 9.81},
            "elements": [{"name": "top", "type": "displacement"},
                         {"name": "w", "type": "wire", "transverse": "stiff", "length": 0.5, "radius": 1e-4,
                          "material": "unobtainium"},
                         {"name": "m", "type": "mass", "mass": 1.0, "force": "f"}]}
    with pytest.raises(ModelError, match="unknown material 'unobtainium'"):
        build_from_dict(base)
    bad = {**base, "materials": {"fused_silica": {"density": -1.0}}}
    bad["elements"] = [dict(e, material="fused_silica") if e["name"] == "w" else e for e in base["elements"]]
    with pytest.raises(ModelError, match=r"materials\.fused_silica\.density"):
        build_from_dict(bad)
    new = {**base, "materials": {"mine": {"density": 8000.0, "youngs_modulus": 2e11, "alpha": 1e-5}}}
    new["elements"] = [dict(e, material="mine") if e["name"] == "w" else e for e in base["elements"]]
    with pytest.raises(ModelError, match="specific_heat"):
        build_from_dict(new)
    ok = dict(bad, materials={"fused_silica": {"loss_angle": 1e-7}})
    m = build_from_dict(ok)
    assert m.parameter_values["fused_silica_loss_angle"] == 1e-7
    assert m.parameter_values["fused_silica_density"] == 2200.0


def test_stiff_3d_wire_equals_the_1d_stiff_wire_and_carries_the_axial_loss():
    """A 3-D fibre pendulum with transverse = "stiff": its x and y responses are the 1-D stiff pendulum's;
    its vertical (bounce) loss is the extension loss angle with the surface factor 1 + 4 d_s/d."""
    p = FIBRE
    data = {"model": {"name": "fibre3d", "connect": [["fibre.top", "top"], ["fibre.bottom", "tm"]]},
            "parameters": {"m": p["m"], "l": p["l"], "r": p["r"], "phi": 4e-10, "g": p["g"]},
            "elements": [{"name": "top", "type": "displacement", "position": [0, 0, 0]},
                         {"name": "fibre", "type": "wire3d", "transverse": "stiff", "count": p["N"],
                          "radius": "r", "density": p["rho"], "youngs_modulus": p["E"], "loss_angle": "phi"},
                         {"name": "tm", "type": "mass", "mass": "m", "force": "force_tm", "position": [0, 0, "l"]}]}
    m3 = build_from_dict(data)
    f = np.array([0.3, 3.0, 30.0, 300.0])
    h3 = m3.frequency_response(f, outputs=["tm.x", "tm.y"], inputs=["force_tm.x", "force_tm.y"], backend="numpy")
    # the 1-D chain's wire length is the 3-D one's stretched length: compare at the same length
    length = float(m3.element_data()["fibre"]["length"])
    h1 = fibre_pendulum(4e-10, l=length).frequency_response(f, outputs=["tm.x"], inputs=["force_tm.x"],
                                                             backend="numpy")[:, 0, 0]
    np.testing.assert_allclose(h3[:, 0, 0], h1, rtol=1e-9)
    np.testing.assert_allclose(h3[:, 1, 1], h1, rtol=1e-9)
    np.testing.assert_allclose(h3[:, 0, 0].imag, h1.imag, rtol=1e-7)
    np.testing.assert_allclose(h3[:, 1, 1], h3[:, 0, 0], rtol=1e-13)
    # the compiled evaluator agrees on the small imaginary part
    hc = m3.frequency_response(f, outputs=["tm.x", "tm.z"], inputs=["force_tm.x", "force_tm.z"], backend="casadi")
    np.testing.assert_allclose(hc[:, 0, 0].imag, h3[:, 0, 0].imag, rtol=1e-8)
    # vertical: a massless-spring limit below the longitudinal modes, k = N E A/l (1 + i phi_ext)
    hz = hc[:, 1, 1]
    k = p["N"] * p["E"] * math.pi * p["r"] ** 2 / length
    w = 2 * np.pi * f[:2]
    np.testing.assert_allclose(hz[:2], 1 / (k * (1 + 4e-10j) - p["m"] * w**2), rtol=2e-4)
    phi_eff = (1 / hz[:2]).imag / k
    np.testing.assert_allclose(phi_eff, 4e-10, rtol=1e-3)


def test_blade_thermoelastic_loss_against_pygwinc_numbers():
    """A 4.3 mm maraging-steel blade: pygwinc's bladeTELoss gives 1.86e-4, 1.29e-4, 1.09e-4 at 10, 30, 100 Hz
    (bulk 1e-4 plus Delta omega tau/(1 + omega^2 tau^2), tau = rho C t^2/(pi^2 K), no stress term), the
    aLIGO top-mass blade of gwinc 0.6.2 (an independent implementation)."""
    model = build_from_dict({
        "model": {"name": "bladed", "connect": [["w.top", "top"], ["w.bottom", "m"]]},
        "parameters": {"g": 9.81},
        "elements": [{"name": "top", "type": "displacement", "position": [0, 0, 0]},
                     {"name": "w", "type": "wire3d", "radius": 3e-4, "material": "c70_steel"},
                     {"name": "m", "type": "mass", "mass": 20.0, "force": "f", "position": [0, 0, 0.5]},
                     {"name": "b", "type": "blade", "carries": ["w.top"], "stiffness": 3400.0,
                      "material": "maraging_steel", "thickness": 4.3e-3}]})
    blade = next(e for e in model.elements if e.name == "b")
    import sympy as sp

    sub = model._all_values(model._merged(None))
    for f, ref in ((10.0, 1.86e-4), (30.0, 1.29e-4), (100.0, 1.09e-4)):
        phi = complex(blade.loss.angle(sp.I * 2 * sp.pi * f).xreplace(sub).evalf())
        assert phi.real == pytest.approx(ref, abs=6e-7)          # pygwinc's numbers have three digits
    info = model.element_data()["b"]
    assert info["thermoelastic_peak_hz"] == pytest.approx(0.4735, rel=1e-3, abs=0)


OSC_TOML = """
[model]
name = "osc"
connect = [["ground.p", "mass.p"]]
[parameters]
m = 2.0
k = 300.0
phi = 1e-3
[[elements]]
name = "ground"
type = "displacement"
[[elements]]
name = "mass"
type = "mass"
mass = "m"
force = "f"
[[elements]]
name = "spring"
type = "joint_spring"
carries = ["mass.p"]
stiffness = "k"
loss_angle = "phi"
"""


def _cli(args, cwd):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True,
                          check=False)


def test_cli_noise_writes_csv_npz_and_plot(tmp_path):
    (tmp_path / "osc.toml").write_text(OSC_TOML)
    r = _cli(["noise", "osc.toml", "--output", "mass.x", "--out", "out", "--points", "50", "--backend", "numpy"],
             tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == ["osc_noise.csv", "osc_noise.npz", "osc_noise.png"]
    z = np.load(tmp_path / "out" / "osc_noise.npz")
    w = 2 * np.pi * z["f_hz"]
    closed = 4 * KB * 290 * 300 * 1e-3 / (w * ((300 - 2 * w**2) ** 2 + 300**2 * 1e-6))
    np.testing.assert_allclose(z["total"] ** 2, closed, rtol=1e-11)
    r = _cli(["noise", "osc.toml", "--output", "mass.x", "--out", "out", "--points", "20", "--backend", "numpy",
              "--strain", "4000", "--count", "4", "--quiet"], tmp_path)
    assert r.returncode == 0 and r.stdout == ""
    h = np.load(tmp_path / "out" / "osc_noise_strain.npz")
    assert str(h["unit"]) == "1/sqrt(Hz)"


@pytest.mark.parametrize("args,message", [
    (["--output", "mass.y"], "unknown output channel 'mass.y'"),
    (["--output", "mass.x", "--temperature", "-4"], "noise.temperature"),
    (["--output", "mass.x", "--strain", "0"], "noise.strain"),
    (["--output", "mass.x", "--count", "4"], "--count: needs --strain"),
    (["--output", "mass.x", "--tilt", "1e-3"], "unknown output channel 'mass.z'"),
    (["--output", "mass.x", "--set", "phi=-1"], "phi"),
])
def test_cli_noise_bad_input_is_one_line_with_status_2(tmp_path, args, message):
    (tmp_path / "osc.toml").write_text(OSC_TOML)
    r = _cli(["noise", "osc.toml", *args, "--out", "out", "--backend", "numpy"], tmp_path)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_noise_view_keeps_the_model_and_switches_every_element():
    """Parametric losses stay in the model (same expressions); the view switches each element on its own."""
    model = e2esus.load_model("aligo_quad")
    assert model.loss_switches == {}
    view = model.noise_view
    assert view is model.noise_view and set(view.loss_switches) == {"wire1", "wire2", "wire3", "fibre"}
    f = np.array([0.5, 5.0, 50.0])
    args = dict(outputs=["test_mass.x"], inputs=["force_tm.x"], backend="numpy")
    hv, hm = view.frequency_response(f, **args), model.frequency_response(f, **args)
    np.testing.assert_allclose(hv.real, hm.real, rtol=1e-13)
    np.testing.assert_allclose(hv.imag, hm.imag, rtol=1e-13)
    # turning wire1..wire3 off in the view is phi_steel = 0 in the model
    off = {"loss__wire1": 0.0, "loss__wire2": 0.0, "loss__wire3": 0.0}
    np.testing.assert_allclose(view.frequency_response(f, params=off, **args),
                               model.frequency_response(f, params={"phi_steel": 0.0}, **args), rtol=1e-14)
    # materials' losses carry their switch in the model itself (the mode finder's undamped start)
    thermal = e2esus.load_model("aligo_quad_thermal")
    assert set(thermal.loss_switches) == {"wire1", "wire2", "wire3", "fibre"} and thermal.noise_view is thermal


def test_uniform_temperature_sets_the_materials_temperatures():
    """temperature=T replaces the FDT temperature and every material temperature (the thermoelastic Delta ~ T)."""
    model = e2esus.load_model("aligo_quad_thermal")
    f = np.array([10.0, 100.0])
    cold = model.thermal_noise(f, "test_mass.x", temperature=145.0, backend="numpy")
    same = model.thermal_noise(f, "test_mass.x", backend="numpy",
                               params={"fused_silica_temperature": 145.0, "c70_steel_temperature": 145.0})
    assert set(cold.temperatures.values()) == {145.0} and set(same.temperatures.values()) == {145.0}
    np.testing.assert_allclose(cold.total, same.total, rtol=1e-13)
    warm = model.thermal_noise(f, "test_mass.x", backend="numpy")
    # the FDT factor halves the PSD; the thermoelastic part of the loss halves too: between 1/4 and 1/2
    ratio = cold.total**2 / warm.total**2
    assert np.all((ratio > 0.25) & (ratio < 0.5))


def test_fibre_loss_angle_of_the_thermal_quad_from_its_terms():
    """aligo_quad_thermal's fibre: phi(f) = phi_0 (1 + 8 d_s/d) + Delta(sigma) w tau/(1 + w^2 tau^2), written here
    from the constants (Gretarsson & Harry's surface factor, Cagnoli & Willems's Delta with the stress term)."""
    import sympy as sp

    model = e2esus.load_model("aligo_quad_thermal")
    mats = e2esus.loss.shipped_materials()["fused_silica"]
    d = 2 * 205e-6
    T = 39.6 * 9.81 / 4                        # tension of one fibre (N), the test mass's weight over four
    sigma = T / (math.pi * (d / 2) ** 2)
    E, rho, C, K = mats["youngs_modulus"], mats["density"], mats["specific_heat"], mats["conductivity"]
    delta = E * 290 * (mats["alpha"] - mats["beta"] * sigma / E) ** 2 / (rho * C)
    tau = 0.0737 * rho * C * d**2 / K
    surface = 1 + 8 * mats["dissipation_depth"] / d
    fibre = next(e for e in model.elements if e.name == "fibre")
    sub = model._all_values(model._merged(None))
    for f in (1.0, 10.0, 100.0):
        w = 2 * math.pi * f
        want = mats["loss_angle"] * surface + delta * w * tau / (1 + (w * tau) ** 2)
        got = complex(fibre.loss.angle(sp.I * w, fibre.stress()).xreplace(sub).evalf(20))
        assert got.real == pytest.approx(want, rel=1e-6, abs=0)      # g = 9.81 vs the statics' own tension
    info = model.element_data()["fibre"]
    assert info["surface_factor"] == pytest.approx(surface, rel=1e-12, abs=0)
    assert info["thermoelastic_delta"] == pytest.approx(delta, rel=1e-6, abs=0)
