"""Sweeps resolve every resonance: points are added around the modes in the band (``--grid exact`` keeps the grid)."""

import csv
from types import SimpleNamespace

import numpy as np
import pytest

import e2esus
from e2esus.analysis import grid as grid_mod
from e2esus.cli import main


@pytest.fixture(scope="module")
def quad():
    return e2esus.load_model("aligo_quad")


def test_refined_sweep_reaches_every_peak(quad):
    f = np.geomspace(0.1, 1000.0, 2000)
    modes = quad.modes(0.1, 1000.0, shapes=False)
    assert len(modes) == 11 and min(m.q for m in modes) > 1e5
    exact = quad.sweep(f, outputs=["test_mass.x"], inputs=["top.x"], backend="numpy")
    fine = quad.sweep(f, outputs=["test_mass.x"], inputs=["top.x"], backend="numpy", grid="resonances")
    assert np.all(np.isin(f, fine.f)) and fine.added.sum() == fine.f.size - f.size
    assert np.all(np.diff(fine.f) > 0)
    for m in modes:
        peak = abs(quad.frequency_response([m.frequency], ["test_mass.x"], ["top.x"], backend="numpy")[0, 0, 0])
        band = (fine.f > m.frequency * (1 - 1e-3)) & (fine.f < m.frequency * (1 + 1e-3))
        got = np.max(np.abs(fine.H[band, 0, 0]))
        # the resonance frequency itself is on the grid: the peak is reached (to the accuracy of the mode
        # frequency, which even the fibre's violin modes, 7e-13 wide, resolve)
        assert got >= 0.999 * peak, (m.frequency, got / peak)
        # the user's grid alone misses every peak by more than a factor of ten
        near = (f > m.frequency * (1 - 1e-2)) & (f < m.frequency * (1 + 1e-2))
        assert np.max(np.abs(exact.H[near, 0, 0])) < 0.1 * peak


def test_cli_marks_the_added_rows(tmp_path, models_dir):
    out = tmp_path / "o"
    assert main(["sweep", "simple_pendulum", "--points", "100", "--backend", "numpy", "--out", str(out), "--quiet"]) == 0
    with open(out / "simple_pendulum_response.csv") as fh:
        rows = list(csv.DictReader(fh))
    grid = np.logspace(-1, 3, 100)
    f = np.array([float(r["f_hz"]) for r in rows])
    added = np.array([r["added"] == "1" for r in rows])
    assert added.any() and not added.all()
    assert np.all(np.isin(f[~added], grid)) and not np.any(np.isin(f[added], grid))
    npz = np.load(out / "simple_pendulum_response.npz")
    assert npz["added"].sum() == len(set(f[added]))
    exact = tmp_path / "e"
    assert main(["sweep", "simple_pendulum", "--points", "100", "--backend", "numpy", "--out", str(exact), "--quiet",
                 "--grid", "exact"]) == 0
    with open(exact / "simple_pendulum_response.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert all(r["added"] == "0" for r in rows) and len(rows) == 100 * len({(r["output"], r["input"]) for r in rows})


def test_a_peak_double_precision_resolves_is_sampled_at_its_frequency():
    f0 = 493.72853929830282
    f = grid_mod.resonance_grid(100.0, 1000.0, 50, [SimpleNamespace(frequency=f0, q=1e9)])
    assert np.any(f == f0)
    # half width 2.5e-10 of f0: the linear cluster over +-3/Q is resolved
    assert np.sum(np.abs(f / f0 - 1) <= 3e-9) > 10


def test_a_peak_narrower_than_double_precision_is_sampled_as_an_undamped_one():
    """Q 2e14 (the damped quad's w2 mode beside its pole): at f0 the response is a rounding from infinite, so
    the grid keeps 1e-6 of f0 away from it, as for Q = inf."""
    f0 = 493.72853929830282
    for q in (2.3e14, np.inf):
        f = grid_mod.resonance_grid(100.0, 1000.0, 50, [SimpleNamespace(frequency=f0, q=q)])
        assert np.min(np.abs(f / f0 - 1)) >= 1e-6 * (1 - 1e-9)
