"""Parameter studies: sampling, reproducibility across workers, resume, failures, the CLI.

References are independent of the code under test: scipy.stats' distributions for
the samplers' moments, slices of one long draw for the batch independence, the
mode finder's own finite differences for the first-order propagation of the mass
tolerances of the double pendulum, and runs of the same study in a loop, on one
and on two Dask workers for the bit-identity.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

import e2esus
from e2esus.errors import ModelError, StudyError
from e2esus.studies import parse_spec, read_results, run_study, summarize

DP = e2esus.load_model("double_pendulum")


def _identical(a, b):
    """Same schema and the same bits in every column (NaN included; pyarrow's equals calls NaN unequal)."""
    if not a.schema.equals(b.schema) or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a.column(name).to_numpy(zero_copy_only=False), b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(np.int64), y.view(np.int64)):
                return False
        elif list(x) != list(y):
            return False
    return True


def _spec(**over):
    base = {"study": {"samples": 24, "seed": 11, "batch": 7},
            "parameters": {"m1": {"distribution": "normal", "rel_std": 0.01},
                           "l2": {"distribution": "uniform", "tolerance": 0.003}},
            "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 5.0},
                         {"kind": "response", "output": "mass2.x", "input": "top.x", "f": [0.7, 3.0],
                          "form": "complex"}]}
    for k, v in over.items():
        base[k] = v
    return base


# -- sampling ----------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(method=st.sampled_from(["random", "sobol"]), d=st.integers(1, 8), seed=st.integers(0, 2**32),
       a=st.integers(0, 200), n=st.integers(0, 60))
def test_uniforms_do_not_depend_on_the_split(method, d, seed, a, n):
    names = DP.parameter_names[:d]
    spec = parse_spec({"study": {"samples": 300, "seed": seed, "method": method},
                       "parameters": {k: {"distribution": "uniform", "min": 0.0, "max": 1.0} for k in names},
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}]}, DP)
    whole = spec.uniforms(0, a + n)
    part = spec.uniforms(a, a + n)
    assert part.shape == (n, spec.dimensions)
    assert np.array_equal(whole[a:], part)
    assert np.all((part > 0) & (part < 1))


def test_distributions_match_scipy():
    n = 40000
    spec = parse_spec({"study": {"samples": n, "seed": 5},
                       "parameters": {
                           "m1": {"distribution": "normal", "mean": 140.0, "std": 2.0},
                           "m2": {"distribution": "normal", "mean": 900.0, "std": 10.0, "min": 895.0, "max": 930.0},
                           "l1": {"distribution": "uniform", "min": 0.9, "max": 1.1},
                           "l2": {"distribution": "loguniform", "min": 0.1, "max": 10.0},
                           "g": {"distribution": "choice", "values": [9.80, 9.81, 9.82], "weights": [1, 2, 1]},
                           "wire_radius": {"distribution": "fixed", "value": 2e-3}},
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}]}, DP)
    x = spec.sample(0, n)
    refs = {"m1": stats.norm(140, 2), "m2": stats.truncnorm(-0.5, 3.0, loc=900, scale=10),
            "l1": stats.uniform(0.9, 0.2), "l2": stats.loguniform(0.1, 10.0)}
    for name, ref in refs.items():
        v = x[name]
        # standard errors of the mean and of the standard deviation (with the distribution's kurtosis)
        se_mean = ref.std() / math.sqrt(n)
        se_std = ref.std() * math.sqrt((float(ref.stats(moments="k")) + 2) / (4 * n))
        assert abs(v.mean() - ref.mean()) < 4.5 * se_mean, name
        assert abs(v.std() - ref.std()) < 4.5 * se_std, name
        # the whole distribution: Kolmogorov-Smirnov at the 1e-4 level
        assert stats.kstest(v, ref.cdf).pvalue > 1e-4, name
        v_mean, v_std = next(p for p in spec.varied if p.name == name).moments()
        assert v_mean == pytest.approx(ref.mean(), rel=1e-9) and v_std == pytest.approx(ref.std(), rel=1e-9)
    assert x["m2"].min() >= 895.0 and x["m2"].max() <= 930.0
    counts = np.array([np.count_nonzero(x["g"] == v) for v in (9.80, 9.81, 9.82)])
    assert counts.sum() == n
    assert np.all(np.abs(counts / n - [0.25, 0.5, 0.25]) < 4.5 * np.sqrt(0.25 * 0.75 / n))
    assert np.all(x["wire_radius"] == 2e-3)


def test_correlated_normals_have_their_covariance():
    n = 30000
    cov = [[4e-6, -1.2e-6], [-1.2e-6, 1e-6]]
    spec = parse_spec({"study": {"samples": n, "seed": 9},
                       "correlated": [{"parameters": ["l1", "l2"], "covariance": cov}],
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}]}, DP)
    x = spec.sample(0, n)
    c = np.cov(np.vstack([x["l1"], x["l2"]]))
    # sampling error of a covariance entry: sqrt((s_ij^2 + s_ii s_jj) / n)
    s = np.asarray(cov)
    err = np.sqrt((s ** 2 + np.outer(np.diag(s), np.diag(s))) / n)
    assert np.all(np.abs(c - s) < 4.5 * err)
    assert abs(x["l1"].mean() - 1.0) < 4.5 * 2e-3 / math.sqrt(n)
    # std and correlation give the same group
    spec2 = parse_spec({"study": {"samples": 50, "seed": 9},
                        "correlated": {"parameters": ["l1", "l2"], "std": [2e-3, 1e-3],
                                       "correlation": [[1, -0.6], [-0.6, 1]]},
                        "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}]}, DP)
    np.testing.assert_allclose(np.asarray(spec2.correlated[0].covariance), s, rtol=1e-12)


def test_grid_with_random_samples_per_point():
    spec = parse_spec({"study": {"samples": 3, "seed": 1},
                       "grid": {"l1": [0.9, 1.0], "l2": {"min": 0.5, "max": 1.5, "n": 3}},
                       "parameters": {"m1": {"distribution": "normal", "std": 1.0}},
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}]}, DP)
    assert spec.total == 18 and spec.parameter_columns == ["l1", "l2", "m1"]
    x = spec.sample(0, 18)
    assert list(x["grid_index"]) == [k // 3 for k in range(18)]
    assert list(x["l1"]) == [0.9] * 9 + [1.0] * 9                 # C order: the last axis fastest
    assert list(x["l2"][::3]) == [0.5, 1.0, 1.5] * 2
    assert len(set(x["m1"])) == 18


# -- running -----------------------------------------------------------------------------------
def _halves(model):
    """A user function (shipped to the workers by value): half the bottom mass and a failure for light tops."""
    if model.parameter_values["m1"] < 140.0:
        raise RuntimeError("top mass below 140 kg")
    return {"half": model.parameter_values["m2"] / 2, "ratio": model.parameter_values["m2"] / model.parameter_values["m1"]}


def test_loop_one_and_two_workers_and_batch_size_give_identical_results(tmp_path):
    spec = _spec(quantity=_spec()["quantity"] + [{"kind": "python", "name": "fn", "function": _halves,
                                                   "outputs": ["half", "ratio"]}])
    loop = run_study(DP, parse_spec(spec, DP), tmp_path / "loop", workers=0)
    ref = read_results(loop.directory)
    assert ref.num_rows == 24 and ref.column_names[:3] == ["sample", "m1", "l2"]
    assert list(ref.column("sample").to_pylist()) == list(range(24))
    st_ = ref.column("status").to_pylist()
    light = np.asarray(ref.column("m1")) < 140.0
    assert 0 < light.sum() < 24
    assert all(s == ("partial" if li else "ok") for s, li in zip(st_, light))
    msgs = ref.column("message").to_pylist()
    assert all(("top mass below 140 kg" in m) == li for m, li in zip(msgs, light))
    assert np.all(np.isnan(np.asarray(ref.column("fn.half"))[light]))
    for workers in (1, 2):
        res = run_study(DP, parse_spec(spec, DP), tmp_path / f"w{workers}", workers=workers)
        assert res.manifest["last_run"]["workers"] == workers
        assert _identical(read_results(res.directory), ref), workers
    # another batch size: other tasks, the same samples and values
    other = dict(spec, study={**spec["study"], "batch": 24})
    res = run_study(DP, parse_spec(other, DP), tmp_path / "b24", workers=0)
    assert _identical(read_results(res.directory), ref)
    # the values are the model's own
    row = ref.slice(5, 1).to_pylist()[0]
    h = DP.frequency_response([0.7], ["mass2.x"], ["top.x"], params={"m1": row["m1"], "l2": row["l2"]})[0, 0, 0]
    assert row["response.re@0.7Hz"] == h.real and row["response.im@0.7Hz"] == h.imag
    f = DP.modes(0.1, 5.0, params={"m1": row["m1"], "l2": row["l2"]}, shapes=False).frequencies
    assert [row["modes.f1"], row["modes.f2"]] == list(f)


def test_resume_equals_an_uninterrupted_run(tmp_path):
    spec = parse_spec(_spec(), DP)
    full = run_study(DP, spec, tmp_path / "full", workers=0)
    part = run_study(DP, spec, tmp_path / "part", workers=0, max_batches=2)
    assert part.manifest["state"] == "incomplete" and part.manifest["batches_done"] == 2
    assert read_results(part.directory).num_rows == 14
    # a damaged batch file is computed again
    bad = sorted((tmp_path / "part" / "samples").glob("part-*.parquet"))[1]
    bad.write_bytes(b"not parquet")
    again = run_study(DP, spec, tmp_path / "part", workers=0)
    assert again.computed == spec.batches - 1 and again.manifest["state"] == "complete"
    assert _identical(read_results(again.directory), read_results(full.directory))
    # another spec in the same directory is refused, unless overwritten
    other = parse_spec(_spec(study={"samples": 24, "seed": 12, "batch": 7}), DP)
    with pytest.raises(StudyError, match="different study"):
        run_study(DP, other, tmp_path / "part", workers=0)
    res = run_study(DP, other, tmp_path / "part", workers=0, overwrite=True)
    assert not _identical(read_results(res.directory), read_results(full.directory))


def test_killed_cli_run_resumes_to_the_same_results(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text("""
[study]
samples = 60
seed = 4
batch = 5
[parameters.m2]
distribution = "normal"
rel_std = 0.02
[[quantity]]
kind = "modes"
fmin = 0.1
fmax = 5.0
""")
    cmd = [sys.executable, "-m", "e2esus.cli", "study", "double_pendulum", "--spec", str(spec), "--workers", "0",
           "--no-plot", "--quiet"]
    proc = subprocess.Popen(cmd + ["--out", str(tmp_path / "killed")], cwd=tmp_path)
    parts = tmp_path / "killed" / "samples"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(list(parts.glob("part-*.parquet"))) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(list(parts.glob("part-*.parquet")))
    assert 3 <= n_before < 12
    assert subprocess.run(cmd + ["--out", str(tmp_path / "killed")], cwd=tmp_path).returncode == 0
    assert subprocess.run(cmd + ["--out", str(tmp_path / "whole")], cwd=tmp_path).returncode == 0
    assert _identical(read_results(tmp_path / "killed"), read_results(tmp_path / "whole"))
    man = json.loads((tmp_path / "killed" / "study.json").read_text())
    assert man["state"] == "complete" and man["last_run"]["batches"] == 12 - n_before


def test_failing_samples_are_recorded(tmp_path):
    spec = parse_spec({"study": {"samples": 30, "seed": 2, "batch": 10},
                       "parameters": {"m1": {"distribution": "normal", "mean": 10.0, "std": 15.0}},
                       "quantity": [{"kind": "response", "output": "mass1.x", "input": "top.x", "f": 1.0}]}, DP)
    res = run_study(DP, spec, tmp_path / "f", workers=0)
    t = read_results(res.directory)
    neg = np.asarray(t.column("m1")) <= 0
    assert 0 < neg.sum() < 30
    status = np.array(t.column("status").to_pylist())
    assert np.all((status == "failed") == neg)
    assert all("m1" in m for m, n in zip(t.column("message").to_pylist(), neg) if n)
    assert np.all(np.isnan(np.asarray(t.column("response.mag@1Hz"))[neg]))
    s = summarize(res.directory)
    assert s.status == {"ok": int((~neg).sum()), "failed": int(neg.sum())}
    row = next(r for r in s.rows if r["column"] == "response.mag@1Hz")
    assert row["n"] == int((~neg).sum())
    good = np.asarray(t.column("response.mag@1Hz"))[~neg]
    assert row["p50"] == pytest.approx(np.percentile(good, 50), rel=1e-15)
    assert "failures:" in s.format()


def test_mode_frequency_spread_follows_first_order_propagation(tmp_path):
    """Normal masses (1 %): mean and std of the two pendulum modes against sigma_f^2 = sum (df/dp)^2 sigma_p^2.

    The derivatives are central differences of the mode finder at the nominal
    masses; the mean is compared with f(nominal) plus the second-order shift
    ``(1/2) sum f_pp sigma_p^2`` (also by differences).  The 1e4-sample version
    is benchmarks/study_propagation.py.
    """
    n = 600
    sig = {"m1": 0.01 * 142.0, "m2": 0.01 * 898.0}
    spec = parse_spec({"study": {"samples": n, "seed": 21, "batch": 100},
                       "parameters": {k: {"distribution": "normal", "std": v} for k, v in sig.items()},
                       "quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 5.0, "count": 2}]}, DP)
    t = read_results(run_study(DP, spec, tmp_path / "p", workers=0).directory)
    f0 = DP.modes(0.1, 5.0, shapes=False).frequencies
    var, shift = np.zeros(2), np.zeros(2)
    for k, s in sig.items():
        x = DP.parameter_values[k]
        h = 1e-3 * x
        fp = DP.modes(0.1, 5.0, params={k: x + h}, shapes=False).frequencies
        fm = DP.modes(0.1, 5.0, params={k: x - h}, shapes=False).frequencies
        var += ((fp - fm) / (2 * h)) ** 2 * s ** 2
        shift += 0.5 * (fp - 2 * f0 + fm) / h ** 2 * s ** 2
    sd = np.sqrt(var)
    for j in range(2):
        v = np.asarray(t.column(f"modes.f{j + 1}"))
        assert abs(v.mean() - (f0[j] + shift[j])) < 4 * sd[j] / math.sqrt(n), j
        assert abs(v.std(ddof=1) - sd[j]) < 4 * sd[j] / math.sqrt(2 * (n - 1)), j


# -- shipping ----------------------------------------------------------------------------------
@pytest.mark.compiler
def test_compiled_evaluator_pickles_as_source_and_compiles_elsewhere(tmp_path):
    """A pickled evaluator, loaded in a process with an empty cache (no shared files), gives the same values."""
    from e2esus.backends.compiled import build_evaluator

    asm = DP.assembly.for_numerics()
    ev = build_evaluator(asm, "compiled", inputs=[0], outputs=[1])
    f = np.array([0.3, 1.0, 17.0])
    pv = DP.parameter_vector({"m2": 901.0})
    blob = tmp_path / "ev.pkl"
    blob.write_bytes(pickle.dumps((ev, f, pv)))
    script = ("import pickle, sys, numpy as np\n"
              "ev, f, pv = pickle.loads(open(sys.argv[1], 'rb').read())\n"
              "np.save(sys.argv[2], ev(f, pv))\n"
              "print(ev.backend, ev.freshly_compiled, ev.library)\n")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", script, str(blob), str(tmp_path / "h.npy")], env=env,
                         capture_output=True, text=True, check=True)
    backend, fresh, lib = out.stdout.split()
    assert backend == "compiled" and fresh == "True" and lib.startswith(str(tmp_path / "cache"))
    assert np.array_equal(np.load(tmp_path / "h.npy"), ev(f, pv))
    # without a C compiler: the serialised CasADi functions, one warning
    env["PATH"] = str(tmp_path / "nothing")
    out = subprocess.run([sys.executable, "-c", script, str(blob), str(tmp_path / "h2.npy")], env=env,
                         capture_output=True, text=True, check=True)
    assert out.stdout.split()[0] == "casadi" and "virtual machine" in out.stderr
    np.testing.assert_allclose(np.load(tmp_path / "h2.npy"), ev(f, pv), rtol=1e-13)


def test_models_pickle_without_their_caches():
    m = e2esus.load_model("aligo_quad_thermal")
    m.frequency_response([1.0], backend="casadi")
    m2 = pickle.loads(pickle.dumps(m))
    assert m2._assembly is None and m._assembly is not None
    np.testing.assert_array_equal(m2.frequency_response([1.0, 10.0], backend="casadi"),
                                  m.frequency_response([1.0, 10.0], backend="casadi"))


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("change, key", [
    ({"study": {"samples": 0}}, "study.samples"),
    ({"study": {"samples": 5, "method": "lhs"}}, "study.method"),
    ({"study": {"samples": 5, "sed": 1}}, "study.sed"),
    ({"parameters": {"mass": {"distribution": "normal", "std": 1}}}, "parameters.mass"),
    ({"parameters": {"m1": {"distribution": "gauss", "std": 1}}}, "parameters.m1.distribution"),
    ({"parameters": {"m1": {"distribution": "normal"}}}, "parameters.m1"),
    ({"parameters": {"m1": {"distribution": "uniform", "min": 2.0, "max": 1.0}}}, "parameters.m1"),
    ({"parameters": {"m1": {"distribution": "loguniform", "min": -1.0, "max": 1.0}}}, "parameters.m1.min"),
    ({"parameters": {"m1": {"distribution": "choice", "values": []}}}, "parameters.m1.values"),
    ({"correlated": [{"parameters": ["l1", "l2"], "covariance": [[1, 2], [2, 1]]}]}, "correlated[0].covariance"),
    ({"correlated": [{"parameters": ["m1", "l2"], "std": [1, 1]}]}, "correlated[0]"),
    ({"grid": {"l1": {"min": 1, "max": 2}}}, "grid.l1.n"),
    ({"quantity": []}, "quantity"),
    ({"quantity": [{"kind": "eigen"}]}, "quantity[0].kind"),
    ({"quantity": [{"kind": "modes", "fmin": 1.0}]}, "quantity[0].fmax"),
    ({"quantity": [{"kind": "response", "output": "mass3.x", "input": "top.x", "f": 1}]}, "quantity[0].output"),
    ({"quantity": [{"kind": "response", "output": "mass2.x", "input": "top.x", "f": [-1]}]}, "quantity[0].f[0]"),
    ({"quantity": [{"kind": "python", "function": "no_such_module_xyz:f"}]}, "quantity[0].function"),
    ({"quantity": [{"kind": "modes", "fmin": 0.1, "fmax": 1}, {"kind": "modes", "fmin": 0.1, "fmax": 2}]},
     "quantity[1].name"),
])
def test_bad_specs_name_the_key(change, key):
    spec = _spec(**change)
    with pytest.raises(ModelError) as err:
        from e2esus.studies.quantities import make_quantities
        make_quantities(parse_spec(spec, DP), DP)
    text = str(err.value)
    assert f": {key}: " in text and "\n" not in text


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "e2esus.cli", "study", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_runs_summarises_and_plots(tmp_path):
    (tmp_path / "s.toml").write_text("""
[study]
samples = 20
seed = 3
batch = 10
[parameters.l1]
distribution = "normal"
rel_std = 0.005
[[quantity]]
kind = "response"
name = "iso"
output = "mass2.x"
input = "top.x"
f = [1.0, 10.0]
""")
    r = _cli("double_pendulum", "--spec", "s.toml", "--out", "o", "--workers", "0", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "20 samples in 2 batches" in r.stdout and "iso.mag@10Hz" in r.stdout
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["corner.png", "histograms.png", "samples",
                                                                   "study.json"]
    assert pq.read_metadata(tmp_path / "o" / "samples" / "part-000000.parquet").num_rows == 10
    r = _cli("--summary", "o", "--json", cwd=tmp_path)
    data = json.loads(r.stdout)
    assert data["computed"] == 20 and data["status"] == {"ok": 20}
    col = next(c for c in data["columns"] if c["column"] == "l1")
    vals = np.asarray(read_results(tmp_path / "o").column("l1"))
    assert col["mean"] == pytest.approx(vals.mean(), rel=1e-14) and col["p95"] == pytest.approx(np.percentile(vals, 95))
    r = _cli("--summary", "o", "--plot", "iso.mag@1Hz", "--corner", "l1,iso.mag@1Hz", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip().endswith("corner.png")
    for args, text in [(("--summary", "nowhere"), "no study here"),
                       (("--summary", "o", "--plot", "nope"), "no column 'nope'"),
                       (("double_pendulum", "--spec", "missing.toml", "--out", "x"), "cannot read"),
                       (("double_pendulum", "--spec", "s.toml", "--out", "o", "--workers", "-1"), "--workers"),
                       (("double_pendulum", "--spec", "s.toml", "--out", "o", "--set", "m1=2", "--workers", "0"),
                        "different study")]:
        r = _cli(*args, cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and text in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_readme_study_example_runs(tmp_path, monkeypatch):
    """The README's study example, as printed, on the default local cluster."""
    import re

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = re.search(r"### Parameter studies\n.*?```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(code, "README.md", "exec"), ns)
    res = ns["res"]
    assert res.manifest["state"] == "complete" and res.manifest["last_run"]["mode"] == "dask"
    t = read_results(tmp_path / "tol")
    assert t.num_rows == 200 and set(t.column("status").to_pylist()) == {"ok"}
    # the same study in a loop: the same bits
    loop = run_study(DP, parse_spec(json.loads(json.dumps(res.manifest["spec"])), DP), tmp_path / "loop", workers=0)
    assert _identical(read_results(loop.directory), t)


def test_an_existing_scheduler_and_an_unreachable_one(tmp_path):
    """--scheduler ADDRESS: the same results as the loop; a dead address is one clear error."""
    import logging

    from dask.distributed import LocalCluster

    spec = parse_spec(_spec(study={"samples": 8, "seed": 5, "batch": 3}), DP)
    ref = read_results(run_study(DP, spec, tmp_path / "loop", workers=0).directory)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        res = run_study(DP, spec, tmp_path / "remote", scheduler=cluster.scheduler_address)
    assert res.manifest["last_run"]["scheduler"] == cluster.scheduler_address
    assert _identical(read_results(res.directory), ref)
    (tmp_path / "s.toml").write_text('[study]\nsamples = 2\n[[quantity]]\nkind = "modes"\nfmin = 0.1\nfmax = 1.0\n')
    r = _cli("double_pendulum", "--spec", "s.toml", "--out", "o", "--scheduler", "tcp://127.0.0.1:9", cwd=tmp_path)
    assert r.returncode == 2 and "cannot reach the Dask scheduler" in r.stderr and r.stderr.count("\n") == 1


def test_response_to_a_drive_equals_drive_response(tmp_path):
    """An input that names a drive: the weighted sum of its inputs, as Model.drive_response computes it."""
    m = e2esus.load_model("los_mirror")
    drive = "x_1_minus_2"
    out = m.outputs[0]
    spec = parse_spec({"study": {"samples": 4, "seed": 1, "backend": "casadi"},
                       "parameters": {m.parameter_names[0]: {"distribution": "normal", "rel_std": 0.01}},
                       "quantity": [{"kind": "response", "output": out, "input": drive, "f": [0.8, 5.0],
                                     "form": "complex"}]}, m)
    t = read_results(run_study(m, spec, tmp_path / "d", workers=0).directory)
    for row in t.to_pylist():
        h = m.drive_response([0.8, 5.0], drive, [out], backend="casadi",
                             params={m.parameter_names[0]: row[m.parameter_names[0]]})[:, 0]
        got = np.array([row["response.re@0.8Hz"] + 1j * row["response.im@0.8Hz"],
                        row["response.re@5Hz"] + 1j * row["response.im@5Hz"]])
        np.testing.assert_allclose(got, h, rtol=1e-13, atol=0)


def test_identical_tables_compares_bits():
    import pyarrow as pa

    from e2esus.studies.results import identical_tables

    a = pa.table({"x": [1.0, math.nan, 0.0], "s": ["a", "", "b"]})
    assert identical_tables(a, pa.table({"x": [1.0, math.nan, 0.0], "s": ["a", "", "b"]}))
    assert not a.equals(a)                                          # pyarrow: NaN != NaN
    assert not identical_tables(a, pa.table({"x": [1.0, math.nan, -0.0], "s": ["a", "", "b"]}))
    assert not identical_tables(a, pa.table({"x": [1.0, math.nan, 0.0], "s": ["a", "", "c"]}))
    assert not identical_tables(a, pa.table({"x": [1.0, math.nan, 5e-324], "s": ["a", "", "b"]}))
    assert not identical_tables(a, a.slice(0, 2))


def test_a_response_study_of_the_3d_quad_runs_on_the_kernel_in_a_worker(tmp_path):
    """The 3-D quad's response quantity takes the kernel (route.worker_evaluator), travels to a Dask
    worker process as data and gives the client's values bit for bit."""
    from e2esus.backends.kernel import KernelSelection

    m = e2esus.load_model("aligo_quad_3d")
    spec = parse_spec({"study": {"samples": 3, "seed": 2},
                       "parameters": {"m_tm": {"distribution": "normal", "rel_std": 0.01}},
                       "quantity": [{"kind": "response", "output": "tm.pitch", "input": "top.x", "f": [0.5, 3.0],
                                     "form": "complex"}]}, m)
    from e2esus.backends.route import worker_evaluator

    assert isinstance(worker_evaluator(m.assembly.for_numerics(), outputs=["tm.pitch"], inputs=["top.x"]),
                      KernelSelection)
    t = read_results(run_study(m, spec, tmp_path / "q", workers=1).directory)
    for row in t.to_pylist():
        h = m.frequency_response([0.5, 3.0], ["tm.pitch"], ["top.x"], params={"m_tm": row["m_tm"]})[:, 0, 0]
        assert [row["response.re@0.5Hz"], row["response.im@0.5Hz"], row["response.re@3Hz"],
                row["response.im@3Hz"]] == [h[0].real, h[0].imag, h[1].real, h[1].imag]
