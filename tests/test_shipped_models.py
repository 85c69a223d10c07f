"""Models travel with the package: loadable by name from anywhere, listed by ``e2esus models``."""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import e2esus
from e2esus.modelfile import shipped_models

ROOT = Path(__file__).resolve().parents[1]


def run(args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True, env=env)


def test_every_repository_model_is_shipped():
    files = sorted(p.stem for p in (ROOT / "e2esus" / "models").glob("*.toml"))
    assert files and sorted(shipped_models()) == files
    for name, (path, desc) in shipped_models().items():
        assert Path(path).is_file()
        assert desc == " ".join(tomllib.loads(Path(path).read_text())["model"]["description"].split())


def test_load_by_name_from_another_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    quad = e2esus.load_model("aligo_quad")
    same = e2esus.load_model(ROOT / "e2esus" / "models" / "aligo_quad.toml")
    f = np.array([0.5, 5.0, 50.0])
    np.testing.assert_array_equal(quad.frequency_response(f, backend="numpy"), same.frequency_response(f, backend="numpy"))
    assert e2esus.load_model("aligo_quad.toml").name == quad.name


def test_a_local_file_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "e2esus" / "models" / "simple_pendulum.toml").read_text().replace("mass = 223.0", "mass = 100.0")
    (tmp_path / "simple_pendulum.toml").write_text(text)
    assert e2esus.load_model("simple_pendulum.toml").parameter_values["mass"] == 100.0


def test_cli_sweep_by_name_outside_the_checkout(tmp_path):
    r = run(["sweep", "double_pendulum", "--out", "out", "--backend", "numpy", "--points", "50"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "double_pendulum_response.csv").is_file()


def test_cli_models_lists_names_and_descriptions(tmp_path):
    r = run(["models"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    for name, (_, desc) in shipped_models().items():
        assert any(line.split()[0] == name and desc in line for line in lines), name


def test_unknown_name_is_one_line(tmp_path):
    r = run(["info", "no_such_model"], cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "no shipped model of that name" in r.stderr and "aligo_quad" in r.stderr


def test_figures_run_outside_the_checkout(tmp_path):
    pytest.importorskip("matplotlib")
    r = run(["figures", "--out", "figs", "--only", "2", "--backend", "numpy", "--quiet"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert any((tmp_path / "figs").glob("*.png"))
