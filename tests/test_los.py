"""The large-optic suspension model (note section IV, appendix D) against the
note's derived table, symmetry, an independent lumped model and reciprocity."""

import json
import math
import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

from e2esus.cli import main
from e2esus.modelfile import build_from_dict

import lumped3d
from conftest import MODELS

SEED_TABLE = {  # appendix D, as printed (value, half a unit of its last digit)
    "wire_length": (0.4326, 0.00005), "b": (0.0302, 0.0001), "d": (0.2426, 0.00005),
    "phi_deg": (14.0, 0.05), "rho_linear": (0.6e-3, 0.05e-3), "tension": (54.04, 0.005),
    "a_transverse": (302.97, 0.005), "Y_axial": (1.6e4, 0.05e4), "a_longitudinal": (5.15e3, 0.005e3),
}


@pytest.fixture(scope="module")
def los():
    """The LOS model with every output channel (attachment and force points too)."""
    path = MODELS / "los_mirror.toml"
    data = tomllib.loads(path.read_text())
    del data["model"]["outputs"]
    return build_from_dict(data, source=str(path))


def _det(model, f):
    ev = model._evaluator("numpy")
    T = ev.matrices(2j * np.pi * np.atleast_1d(f), model.parameter_vector())["T"]
    return np.linalg.det(T).real


def _roots(fun, grid):
    """Sign changes of ``fun`` on ``grid`` refined with brentq; poles (where |fun| grows) are dropped."""
    v = fun(grid)
    out = []
    for i in np.where(np.sign(v[1:]) != np.sign(v[:-1]))[0]:
        r = brentq(lambda x: fun(x)[0], grid[i], grid[i + 1], xtol=1e-13, rtol=1e-14)
        if abs(fun(r)[0]) < min(abs(v[i]), abs(v[i + 1])):
            out.append(r)
    return np.array(out)


def test_derived_table_matches_the_note(models_dir, capsys):
    assert main(["info", str(models_dir / "los_mirror.toml"), "--json"]) == 0
    derived = json.loads(capsys.readouterr().out)["derived"]
    for key, (value, tol) in SEED_TABLE.items():
        assert abs(derived[key] - value) <= tol * 1.01, (key, derived[key], value)
    # b printed as 3.02 cm: eq. (73) gives 3.0275 cm, a truncation of the last digit
    assert derived["b"] == pytest.approx(0.030275, abs=1e-6)


def test_statics_reproduce_eq79_and_the_wire_frames(los):
    derived, data = los.derived(), los.element_data()
    phi = derived["phi"]
    for w, sign in (("wire1", -1), ("wire2", 1)):
        assert data[w]["tension"] == pytest.approx(derived["tension"], rel=1e-12)     # eq. (79)
        assert data[w]["length"] == pytest.approx(derived["wire_length"], rel=1e-12)  # eq. (74)
        # eqs. (76)-(78): z' = (0, -/+ sin phi, cos phi)
        assert data[w]["direction"] == pytest.approx([0.0, sign * math.sin(phi), math.cos(phi)], abs=1e-14)
    sub = los._aux.all_values(los.parameter_values)
    R1 = np.array(los._by_name["wire1"].rotation.xreplace(sub), dtype=float)
    ref = np.array([[1, 0, 0], [0, math.cos(phi), math.sin(phi)], [0, -math.sin(phi), math.cos(phi)]])
    assert np.allclose(R1, ref, atol=1e-14)
    # D = diag(0, -M g b, +M g b) for tangent wires (docs/rigid_body.md)
    Mgb = 10.7 * 9.8 * derived["b"]
    assert np.allclose(data["mirror"]["restoring_matrix"], np.diag([0.0, -Mgb, Mgb]), atol=1e-12)


def test_common_x_drive(los):
    f = np.logspace(-3, 3, 301)
    outs = ["mirror.x", "mirror.y", "mirror.z", "mirror.roll", "mirror.pitch", "mirror.yaw"]
    H = los.drive_response(f, "common_x", outputs=outs, backend="numpy")
    Hd = los.drive_response(f, "differential_x", outputs=outs, backend="numpy")
    x, y, z, roll, pitch, yaw = H.T
    assert np.max(np.abs(y)) == 0 and np.max(np.abs(z)) == 0 and np.max(np.abs(roll)) == 0
    # yaw: rounding only (the wires' free-mass terms make T ill-conditioned at low f)
    assert np.max(np.abs(yaw)) < 1e-8 * np.max(np.abs(Hd[:, 5]))
    assert np.max(np.abs(pitch)) > 1e-3           # x couples to pitch (Fig. 24)
    assert abs(x[0] - 1) < 1e-5                   # low-frequency limit
    assert np.max(np.abs(H.imag)) < 1e-9 * np.max(np.abs(H))   # gamma = 0: real


def test_other_drives_of_the_figures(los):
    # a drive combines per-input responses, so "zero" means cancellation of
    # O(1) terms computed from an ill-conditioned T: rounding is ~1e-7 here
    f = np.array([0.01, 0.3, 3.0, 30.0])
    outs = ["mirror.x", "mirror.y", "mirror.z", "mirror.roll", "mirror.pitch", "mirror.yaw"]
    tol = 1e-6
    H = los.drive_response(f, "differential_y", outputs=outs, backend="numpy")    # Fig. 30: only Z
    assert np.max(np.abs(H[:, [0, 1, 3, 4, 5]])) < tol * np.max(np.abs(H[:, 2]))
    H = los.drive_response(f, "differential_z", outputs=outs, backend="numpy")    # Figs. 28-29: Y and roll
    assert np.max(np.abs(H[:, [0, 2, 4, 5]])) < tol * np.max(np.abs(H[:, [1, 3]]))
    assert np.min(np.abs(H[:, 1])) > 1e-6 and np.min(np.abs(H[:, 3])) > 1e-6
    H = los.drive_response(f, "common_z", outputs=outs, backend="numpy")          # Fig. 27: only Z, level 1
    assert abs(H[0, 2] - 1) < 1e-5 and np.max(np.abs(H[:, [0, 1, 3, 4, 5]])) < tol
    H = los.drive_response(f, "x_1_minus_2", outputs=outs, backend="numpy")       # Fig. 26: level -1/2, yaw
    assert abs(H[0, 0] + 0.5) < 1e-3 and np.min(np.abs(H[:, 5])) > 1e-3


def test_resonances_agree_with_the_lumped_model(los):
    p = los.parameter_values
    ref, labels, extra = lumped3d.los_modes(p["mirror_mass"], p["mirror_radius"], p["mirror_length"], p["h"],
                                            p["d_p"], los.derived()["Y_axial"], p["g"])
    assert extra["tension"] == pytest.approx(los.derived()["tension"], rel=1e-12)
    assert extra["b"] == pytest.approx(los.derived()["b"], rel=1e-12)
    assert sorted(labels) == sorted(["x", "y", "z", "roll", "pitch", "yaw"])
    found = _roots(lambda f: _det(los, f), np.logspace(np.log10(0.2), np.log10(100.0), 6000))
    assert len(found) == 6, found
    assert np.allclose(found, ref, rtol=5e-3)
    assert np.allclose(found, ref, rtol=2e-4)     # massless-wire model: differences ~ wire mass / M
    named = dict(zip(labels, found))
    # the note's reference design (wire standoffs, other lengths): see docs/los_model.md
    assert named["yaw"] == pytest.approx(0.497, rel=0.01)
    assert named["x"] == pytest.approx(0.74, rel=0.02)
    assert named["z"] == pytest.approx(12.63, rel=0.01)
    assert named["pitch"] > 2 * 0.6


def test_violin_modes_near_a_over_2l(los):
    data = los.element_data()["wire1"]
    length, a = data["length"], data["wave_speed_transverse"]
    f0 = a / (2 * length)

    def pole_free(f):   # det T times sin(k l)^2 per wire and transverse polarisation
        f = np.atleast_1d(f)
        return _det(los, f) * np.sin(2 * np.pi * f * length / a) ** 4

    found = _roots(pole_free, np.linspace(0.999 * f0, 1.001 * f0, 8001))
    assert len(found) == 4, found      # two wires x two polarisations
    assert np.all(found > f0) and np.all(found < f0 * (1 + 1e-4))
    assert f0 == pytest.approx(350.17, abs=0.01)


def test_force_reciprocity(los):
    f = np.array([0.05, 0.6, 5.0, 40.0, 500.0])
    names = [f"force{k}.{c}" for k in range(1, 5) for c in "xyz"]
    outs = [f"mirror.{n}" for n in names]
    H = los.frequency_response(f, outs, names, backend="numpy")
    for Hk in H:   # cond(T) ~ 1e8 at 0.05 Hz
        assert np.max(np.abs(Hk - Hk.T)) < 1e-9 * np.max(np.abs(Hk))
    # the matrix T itself is symmetric
    T = los._evaluator("numpy").matrices(2j * np.pi * f, los.parameter_vector())["T"]
    assert np.allclose(T, np.transpose(T, (0, 2, 1)), rtol=1e-12, atol=0)


def test_cli_sweep_drive(models_dir, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(models_dir / "los_mirror.toml"), "--drive", "common_x", "--drive", "common_z",
                 "--points", "5", "--grid", "exact", "--backend", "numpy", "--out", str(out), "--quiet"]) == 0
    assert (out / "los_mirror_drives.npz").exists() and (out / "los_mirror_bode_common_x.png").exists()
    z = np.load(out / "los_mirror_drives.npz")
    assert z["H"].shape == (5, 6, 2)
    assert main(["sweep", str(models_dir / "los_mirror.toml"), "--drive", "nope", "--points", "5",
                 "--backend", "numpy", "--out", str(out)]) == 2
