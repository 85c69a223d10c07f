"""Measured modules: an element replaced by its own tabulated compliance reproduces the sweep."""

import subprocess
import sys
import numpy as np
import pytest

import e2esus
from e2esus.elements.measured import read_compliance_table, tabulate_compliance
from e2esus.errors import ModelError

F_TABLE = np.logspace(-1, 3, 2500)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("measured")
    orig = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.3})
    tabulate_compliance(orig, "wire2", F_TABLE, path=tmp / "wire2.csv")
    text = open("models/double_pendulum.toml").read()
    start = text.index('[[elements]]\nname = "wire2"')
    end = text.index("[[elements]]", start + 5)
    text = text[:start] + ('[[elements]]\nname = "wire2"\ntype = "measured"\nfile = "wire2.csv"\n'
                           'ports = ["top", "bottom"]\nmass = "pi*wire_radius**2*wire_density*l2"\n\n') + text[end:]
    (tmp / "measured.toml").write_text(text)
    meas = e2esus.load_model(tmp / "measured.toml", params={"gamma_over_rho": 0.3})
    return orig, meas, tmp


def test_table_round_trip(models):
    orig, meas, tmp = models
    f, C = read_compliance_table(str(tmp / "wire2.csv"), ["top", "bottom"])
    np.testing.assert_array_equal(f, F_TABLE)
    np.testing.assert_allclose(C[:, 0, 1], C[:, 1, 0], rtol=1e-14)       # reciprocity of the table


def test_reproduces_original_sweep_at_table_points(models):
    orig, meas, _ = models
    f = F_TABLE[::7]
    H0 = orig.frequency_response(f, backend="numpy")
    H1 = meas.frequency_response(f, backend="numpy")
    err = np.linalg.norm((H1 - H0).reshape(len(f), -1), axis=1) / np.linalg.norm(H0.reshape(len(f), -1), axis=1)
    assert err.max() < 1e-9


def test_between_table_points_interpolation_is_close(models):
    orig, meas, _ = models
    f = np.sqrt(F_TABLE[1:] * F_TABLE[:-1])
    H0 = orig.frequency_response(f, backend="numpy")
    H1 = meas.frequency_response(f, backend="numpy")
    err = np.linalg.norm((H1 - H0).reshape(len(f), -1), axis=1) / np.linalg.norm(H0.reshape(len(f), -1), axis=1)
    assert np.median(err) < 1e-6
    assert np.percentile(err, 95) < 1e-3     # worst near the wire's own sharp resonances


def test_sweep_outside_the_band_is_an_error(models):
    _, meas, tmp = models
    with pytest.raises(ModelError, match=r"outside the table's band 0.1-1000 Hz"):
        meas.frequency_response([0.05, 1.0], backend="numpy")
    with pytest.raises(ModelError, match="wire2"):
        meas.frequency_response([2000.0], backend="numpy")


@pytest.mark.parametrize("backend", ["casadi", pytest.param("compiled", marks=pytest.mark.compiler)])
def test_casadi_backends_interpolate_the_same_table(models, backend):
    """CasADi's bspline interpolant is the same not-a-knot cubic as scipy's CubicSpline."""
    import shutil

    if backend == "compiled" and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    _, meas, _ = models
    f = np.sqrt(F_TABLE[1:] * F_TABLE[:-1])[::9]
    H0 = meas.frequency_response(f, backend="numpy")
    H1 = meas.frequency_response(f, backend=backend)
    err = np.linalg.norm((H1 - H0).reshape(len(f), -1), axis=1) / np.linalg.norm(H0.reshape(len(f), -1), axis=1)
    assert np.median(err) < 1e-12
    assert err.max() < 1e-8                  # next to the sharp resonances, where 1e-14 differences grow
    with pytest.raises(ModelError, match="outside the table's band"):
        meas.frequency_response([1500.0], backend=backend)


def test_cli_sweep_and_bad_table(models, tmp_path):
    _, _, tmp = models
    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "sweep", str(tmp / "measured.toml"), "--fmin", "0.2",
                        "--fmax", "500", "--points", "100", "--out", str(tmp_path / "o"), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "sweep", str(tmp / "measured.toml"), "--fmin", "0.01",
                        "--out", str(tmp_path / "o2")], capture_output=True, text=True)
    assert r.returncode == 2 and "outside the table's band" in r.stderr and "Traceback" not in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text((tmp / "measured.toml").read_text().replace('file = "wire2.csv"', 'file = "nope.csv"'))
    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "info", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "nope.csv" in r.stderr and len(r.stderr.strip().splitlines()) == 1
