"""The command line: sweep output files, tf and info."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import e2esus


def run(args, cwd):
    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True)


def test_sweep_writes_csv_npz_png(tmp_path, models_dir):
    out = tmp_path / "out"
    r = run(["sweep", str(models_dir / "double_pendulum.toml"), "--out", str(out), "--points", "150", "--grid", "exact",
             "--fmin", "0.2", "--fmax", "500", "--backend", "numpy", "--set", "gamma_over_rho=0.3"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["double_pendulum_response.csv", "double_pendulum_response.npz",
                            "double_pendulum_bode_top_x.png", "double_pendulum_bode_force1_x.png",
                            "double_pendulum_bode_force2_x.png"])
    with open(out / "double_pendulum_response.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 150 * 2 * 3
    model = e2esus.load_model(models_dir / "double_pendulum.toml", params={"gamma_over_rho": 0.3})
    f = np.logspace(np.log10(0.2), np.log10(500), 150)
    H = model.frequency_response(f, backend="numpy")
    sel = [row for row in rows if row["output"] == "mass2.x" and row["input"] == "force1.x"]
    got = np.array([float(row["real"]) + 1j * float(row["imag"]) for row in sel])
    np.testing.assert_allclose(got, H[:, 1, 1], rtol=1e-15)
    assert all(row["unit"] == "m/N" for row in sel)
    np.testing.assert_allclose([float(row["magnitude"]) for row in sel], np.abs(H[:, 1, 1]), rtol=1e-15)
    data = np.load(out / "double_pendulum_response.npz")
    np.testing.assert_allclose(data["H"], H, rtol=1e-15)
    assert list(data["outputs"]) == ["mass1.x", "mass2.x"]
    png = (out / "double_pendulum_bode_top_x.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_tf_prints_closed_form(tmp_path, models_dir):
    import sympy as sp

    r = run(["tf", str(models_dir / "simple_pendulum.toml"), "--output", "mass1.x", "--input", "top.x",
             "--symbolic"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    model = e2esus.load_model(models_dir / "simple_pendulum.toml")
    expr = sp.sympify(r.stdout.strip(), locals={k: v for k, v in model.symbols.items()} | {"s": model.assembly.s})
    sub = {model.symbols[k]: v for k, v in model.parameter_values.items()}
    for f in (0.3, 7.0, 250.0):
        sub[model.assembly.s] = 2j * np.pi * f
        ref = model.frequency_response([f], backend="numpy")[0, 0, 0]
        assert complex(expr.evalf(subs=sub)) == pytest.approx(ref, rel=1e-10)
    r = run(["tf", str(models_dir / "simple_pendulum.toml"), "--output", "mass1.x", "--input", "force1.x",
             "--latex"], cwd=tmp_path)
    assert r.returncode == 0 and "\\" in r.stdout


def test_info_json(tmp_path, models_dir):
    r = run(["info", str(models_dir / "cella_chain.toml"), "--json"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["parameters"]["m9"] == 30.0
    assert info["inputs"][0] == "top.x" and len(info["outputs"]) == 9
    r2 = run(["info", str(models_dir / "cella_chain.toml")], cwd=tmp_path)
    assert r2.returncode == 0 and "violin" in r2.stdout


def test_info_of_the_3d_quad_lists_its_blades(tmp_path):
    """The blades' ``carries`` (wire names) are printed as names (they were formatted as numbers: a traceback)."""
    r = run(["info", "aligo_quad_3d"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "blade1_yp" in r.stdout and "Traceback" not in r.stderr


def test_tf_of_a_long_chain_prints_shared_subexpressions(tmp_path, models_dir):
    """The nine-stage closed form is printed as x_k = ... definitions and H = ...; evaluating them gives the sweep."""
    import sympy as sp

    r = run(["tf", str(models_dir / "cella_chain.toml"), "--output", "mass5.x", "--input", "force2.x"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[-1].startswith("H = ") and len(lines) > 10
    model = e2esus.load_model(models_dir / "cella_chain.toml")
    import mpmath

    parsed, names = [], ["s"]
    for line in lines:
        name, text = line.split(" = ", 1)
        expr = sp.sympify(text, locals={k: sp.Symbol(k) for k in names})
        parsed.append((name, sp.lambdify([sp.Symbol(k) for k in names], expr,
                                         modules=[{"coth": mpmath.coth, "csch": mpmath.csch}, "mpmath"])))
        names.append(name)
    for f in (0.37, 42.0):
        with mpmath.workdps(30):
            vals = [mpmath.mpc(0, 2 * mpmath.pi * f)]
            for _, fn in parsed:
                vals.append(fn(*vals))
            got = complex(vals[-1])
        ref = model.frequency_response([f], outputs=["mass5.x"], inputs=["force2.x"], backend="numpy")[0, 0, 0]
        assert got == pytest.approx(ref, rel=1e-9)
