"""Mode finder against independent references: closed forms, mpmath roots, lumped models, sweeps."""

import json
import math

import mpmath
import numpy as np
import pytest

import e2esus
import lumped
import pendref
from chainmodels import CELLA_MASSES
from e2esus.cli import main

PEND = "models/simple_pendulum.toml"
CHAIN = "models/cella_chain.toml"
LOS = "models/los_mirror.toml"


def test_simple_pendulum_table_matches_closed_forms():
    m = e2esus.load_model(PEND, params={"gamma_over_rho": 0.0})
    v = m.parameter_values
    table = m.modes(0.05, 300.0)
    refs, a = pendref.undamped_frequencies(v, 4)
    assert len(table) == 5
    for mode, ref in zip(table, refs):
        assert mode.frequency == pytest.approx(ref, rel=1e-10)
        assert not mode.damped
    f0 = math.sqrt(v["g"] / v["length"]) / (2 * math.pi)
    shift = v["wire_density"] * math.pi * v["wire_radius"] ** 2 * v["length"] / (3 * v["mass"])
    assert table[0].frequency == pytest.approx(f0, rel=1e-3)
    assert table[0].frequency == pytest.approx(f0 * math.sqrt(1 - shift), rel=1e-6)
    assert table[0].label.startswith("pendulum/x") and table[0].element == "mass1"
    for n, mode in enumerate(table[1:], 1):
        assert mode.label == f"violin {n} of wire1" and mode.order == n
        # the violin mode sits just above the fixed-fixed frequency n a / (2 l), which is a zero of F -> X_b
        assert 0 < mode.frequency - n * a / (2 * v["length"]) < 0.01


def test_damped_pendulum_roots_match_mpmath():
    m = e2esus.load_model(PEND, params={"gamma_over_rho": 1.0})
    v = m.parameter_values
    undamped, _ = pendref.undamped_frequencies(dict(v, gamma_over_rho=0.0), 3)
    table = m.modes(0.05, 230.0)
    assert len(table) == 4
    for mode, f_u in zip(table, undamped):
        with mpmath.workdps(30):
            ref = complex(mpmath.findroot(lambda s: pendref.characteristic(s, **v),
                                          mpmath.mpc(-0.5 if f_u > 1 else -1e-4, 2 * math.pi * f_u)))
        assert abs(mode.s - ref) < 1e-9 * abs(ref)
        assert mode.q == pytest.approx(abs(ref) / (-2 * ref.real), rel=1e-6)


def test_violin_pole_zero_pairs_are_not_missed_on_a_coarse_grid():
    """A heavy bob puts each violin mode about a millihertz (5e-6 relative) above its wire's fixed-fixed
    frequency, a zero of the force response; a 12-point initial scan still finds every one."""
    from e2esus.analysis.modes import find_modes

    m = e2esus.load_model(PEND, params={"gamma_over_rho": 0.0, "mass": 2.0e3})
    v = m.parameter_values
    refs, a = pendref.undamped_frequencies(v, 8)
    ff = a / (2 * v["length"])
    fmax = 8.5 * ff
    table = find_modes(m, 0.05, fmax, n_grid=12)
    assert len(table) == 9
    for n, (mode, ref) in enumerate(zip(table, refs)):
        assert mode.frequency == pytest.approx(ref, rel=1e-9)
        if n:
            assert 0 < mode.frequency - n * ff < 2e-3


@pytest.mark.parametrize("density, rel", [(1.0, 1e-6), (8.0e3, 1e-3)])
def test_chain_pendulum_modes_match_lumped_chain(density, rel):
    m = e2esus.load_model(CHAIN, params={"gamma_over_rho": 0.0, "wire_density": density})
    table = m.modes(0.1, 5.0)
    ref = lumped.chain_modes(CELLA_MASSES, [1.0] * 9)
    assert len(table) == 9
    assert np.allclose(table.frequencies, ref, rtol=rel)
    assert all(md.label.startswith("pendulum/x") for md in table)


def test_chain_table_agrees_with_sweep_peaks():
    """Damped chain: every resonance is a peak of the swept response of the bob that moves most in it."""
    m = e2esus.load_model(CHAIN)
    table = m.modes(0.1, 200.0)
    assert len(table) == 9 + 8          # nine pendulum modes, first violin modes of wires 1-8 (wire 9: 542 Hz)
    assert len(table.labelled("violin 1")) == 8
    for mode in table:
        width = mode.frequency / mode.q
        out = max(mode.shape, key=lambda o: abs(mode.shape[o]))
        f = mode.frequency + np.linspace(-4 * width, 4 * width, 801)
        mag = np.abs(m.frequency_response(f, outputs=[out], inputs=["top.x"], backend="numpy")[:, 0, 0])
        inner = np.abs(f - mode.frequency) < width
        i = np.argmax(np.where(inner, mag, 0))
        # a violin mode's neighbouring anti-resonance (within a line width) pulls the apparent peak
        assert abs(f[i] - mode.frequency) < (0.05 if mode.dof == "x" else 1.0) * width
        if mode.dof == "x":
            assert mag[i] > 3 * max(mag[0], mag[-1])


def test_chain_undamped_table_matches_sign_changes_of_the_response():
    """Undamped: every pendulum mode is a pole of the responses, where Re H changes sign."""
    m = e2esus.load_model(CHAIN, params={"gamma_over_rho": 0.0})
    table = m.modes(0.1, 5.0)
    assert len(table) == 9
    for mode in table:
        f = mode.frequency * (1 + np.array([-1e-7, 1e-7]))
        H = m.frequency_response(f, backend="numpy")[:, :, 0]
        k = int(np.argmax(np.abs(H[0])))
        assert np.sign(H[0, k].real) != np.sign(H[1, k].real)
        assert abs(H[0, k]) > 1e3 * abs(m.frequency_response([mode.frequency * 1.01], backend="numpy")[0, k, 0])


@pytest.fixture(scope="module")
def los():
    import pathlib

    if not pathlib.Path(LOS).exists():
        pytest.skip("no LOS model")
    return e2esus.load_model(LOS)


def test_los_table_matches_rigid_body_modes(los):
    import lumped3d

    p = los.parameter_values
    ref, labels, _ = lumped3d.los_modes(p["mirror_mass"], p["mirror_radius"], p["mirror_length"], p["h"],
                                        p["d_p"], los.derived()["Y_axial"], p["g"])
    table = los.modes(0.1, 100.0)
    assert len(table) == 6
    assert sorted(md.dof for md in table) == sorted(labels)
    for md in table:
        assert md.frequency == pytest.approx(ref[labels.index(md.dof)], rel=2e-4)
    assert {md.label for md in table} == {f"{w} (mirror)" for w in ("pendulum/x", "side/y", "vertical/z", "roll",
                                                                     "pitch", "yaw")}


def test_los_violin_modes_near_a_over_2l(los):
    d = los.element_data()["wire1"] if hasattr(los, "element_data") else None
    f1 = d["violin_estimate_hz"][0] if d else 350.2
    table = los.modes(0.9 * f1, 1.1 * f1)
    assert len(table) >= 4        # two wires, two transverse polarisations
    # the two identical wires share every violin mode equally: each is collective
    assert all(md.label == "violin 1, collective: wire1, wire2" for md in table)
    assert all(md.energy["wire1"] == pytest.approx(0.5, abs=1e-3) for md in table)
    assert all(abs(md.frequency / f1 - 1) < 1e-3 for md in table)


def test_cli_modes(capsys):
    assert main(["modes", PEND, "--fmax", "100", "--json", "--set", "gamma_over_rho=0"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [md["label"] for md in data["modes"]] == ["pendulum/x (mass1)", "violin 1 of wire1"]
    assert main(["modes", PEND, "--fmax", "100"]) == 0
    out = capsys.readouterr().out
    assert "violin 1 of wire1" in out and "Q" in out
    assert main(["modes", PEND, "--fmin", "10", "--fmax", "1"]) == 2
    assert "fmin" in capsys.readouterr().err


# -- degenerate modes: decided from the roots' error estimates, not from the last bits -----------------------
@pytest.mark.parametrize("ulps", [0, 1, -2, 3, -5, 8])
def test_degenerate_pairs_survive_ulp_perturbations(ulps):
    """The symmetric 3-D double pendulum has two x/y pairs below 3 Hz (the 1-D model's two modes, each
    twice); a few ulps on every parameter change the bisection's last bits but not the table."""
    base = e2esus.load_model("double_pendulum_3d", params={"gamma_over_rho": 0.0})
    params = {}
    for j, (k, v) in enumerate(sorted(base.parameter_values.items())):
        x = np.float64(v)
        for _ in range(abs(ulps) + j % 3 if ulps and v != 0 else 0):   # a different number of ulps on each
            x = np.nextafter(x, np.inf if ulps > 0 else -np.inf)
        params[k] = float(x)
    table = base.modes(0.1, 3, params=params, shapes=False)
    assert [m.multiplicity for m in table] == [2, 2]
    one_d = e2esus.load_model("double_pendulum", params={"gamma_over_rho": 0.0}).modes(0.1, 3, shapes=False)
    for m, r in zip(table, one_d):
        assert m.frequency == pytest.approx(r.frequency, rel=1e-9)
    # the point-mass double pendulum (massless wires: the wires' 0.08 kg against 142 and 898 kg)
    m1, m2, g = 142.0, 898.0, 9.81
    K = g * np.array([[(m1 + m2) + m2, -m2], [-m2, m2]])
    lam = np.linalg.eigvals(np.linalg.solve(np.diag([m1, m2]), K))
    assert [m.frequency for m in table] == pytest.approx(np.sort(np.sqrt(lam.real)) / (2 * math.pi), rel=2e-3)


def test_double_pendulum_3d_damped_table_as_shipped():
    """The shipped (damped) 3-D double pendulum: every degenerate pair followed into the damped plane once."""
    table = e2esus.load_model("double_pendulum_3d").modes(0.1, 50)
    one_d = e2esus.load_model("double_pendulum").modes(0.1, 50, shapes=False)
    pend = [m for m in table if m.multiplicity == 2]
    assert len(pend) == 2
    for m, r in zip(pend, one_d):
        assert m.frequency == pytest.approx(r.frequency, rel=1e-9)
        assert m.q == pytest.approx(r.q, rel=1e-6)
