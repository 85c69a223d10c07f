"""Fitting model parameters to measured transfer functions (e2esus.analysis.fit, e2esus fit).

Synthetic measurements of the double pendulum (CasADi backend: no C compiler
run) with perturbed masses and a perturbed length: the noiseless fit
recovers them to rounding, a small pull study checks the uncertainties
against the scatter of the fitted values, and the CSV reader and the command
line are checked on good and bad input.
"""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import e2esus
from e2esus.analysis.fit import Measurements, coherence_sigma, fit, parse_free, read_measurements
from e2esus.cli import main
from e2esus.errors import ChannelError, ModelError, ParameterError

BACKEND = "casadi"
PAIRS = [("mass1.x", "top.x"), ("mass2.x", "force1.x"), ("mass2.x", "top.x")]
#: the "measured" double pendulum: 1 % heavier top bob, 1 % lighter bottom bob, 7 mm shorter lower wire
TRUE = {"m1": 142.0 * 1.01, "m2": 898.0 * 0.99, "l2": 0.993}
REL = 0.01          # 1-sigma relative uncertainty of the synthetic data


@pytest.fixture(scope="module")
def model():
    return e2esus.load_model("double_pendulum")


def grid(model, n=40, fmin=0.1, fmax=10.0):
    """Log-spaced frequencies, without those within 3 % of a resonance of the design or the true model."""
    f = np.geomspace(fmin, fmax, n)
    modes = [m.frequency for p in (None, TRUE) for m in model.modes(0.05, 20.0, params=p, shapes=False)]
    return f[np.all(np.abs(np.log(f[:, None] / np.array(modes)[None, :])) > 0.03, axis=1)]


@pytest.fixture(scope="module")
def truth(model):
    """``(f, {pair: H_true})`` of the true model."""
    f = grid(model)
    outs = list(dict.fromkeys(o for o, _ in PAIRS))
    ins = list(dict.fromkeys(i for _, i in PAIRS))
    H = model.frequency_response(f, outs, ins, backend=BACKEND, params=TRUE)
    return f, {(o, i): H[:, outs.index(o), ins.index(i)] for o, i in PAIRS}


def measurements(model, truth, seed=None, rel=REL):
    """Synthetic data: the true responses, plus complex Gaussian noise of sigma = rel |H| when ``seed`` is given."""
    f, H = truth
    rng = None if seed is None else np.random.default_rng(seed)
    F, O, I, V, S = [], [], [], [], []
    for (o, i), h in H.items():
        sig = rel * np.abs(h)
        v = h if rng is None else h + sig * (rng.standard_normal(len(h)) + 1j * rng.standard_normal(len(h)))
        F.append(f), V.append(v), S.append(sig)
        O += [o] * len(f)
        I += [i] * len(f)
    return Measurements.from_arrays(np.concatenate(F), O, I, np.concatenate(V), sigma=np.concatenate(S),
                                    source="synthetic", model=model)


# -- recovery ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("residual", ["complex", "magnitude_phase", "magnitude"])
def test_noiseless_data_give_the_true_parameters(model, truth, residual):
    data = measurements(model, truth)
    r = fit(model, data, list(TRUE), residual=residual, backend=BACKEND)
    assert r.success, r.message
    for k, v in TRUE.items():
        assert r.values[k] == pytest.approx(v, rel=1e-8, abs=0), (k, residual)
        assert r.start[k] == model.parameter_values[k]
    assert r.chi2 < 1e-12 * r.chi2_start
    assert r.dof == (1 if residual == "magnitude" else 2) * len(data) - 3
    # the model at the optimum carries the fitted values; the fixed ones are the model's
    assert r.model.parameter_values["m1"] == r.values["m1"]
    assert r.model.parameter_values["l1"] == model.parameter_values["l1"]
    np.testing.assert_allclose(r.H_fit, data.value, rtol=1e-8)


def test_exact_and_finite_difference_jacobians_reach_the_same_optimum(model, truth):
    data = measurements(model, truth, seed=3)
    exact = fit(model, data, list(TRUE), backend=BACKEND)
    fd = fit(model, data, list(TRUE), backend=BACKEND, jac="2-point")
    for k in TRUE:
        assert fd.values[k] == pytest.approx(exact.values[k], abs=0.01 * exact.sigma[k])
        assert fd.sigma[k] == pytest.approx(exact.sigma[k], rel=1e-3)


def test_pairs_on_different_frequencies(model):
    # every pair at its own frequencies: the rows are computed in groups, each group one call
    rows = {("mass1.x", "top.x"): np.geomspace(0.1, 0.3, 7), ("mass2.x", "force2.x"): np.geomspace(3.0, 8.0, 9),
            ("mass1.x", "force2.x"): np.geomspace(0.5, 1.5, 5)}
    F, O, I, V = [], [], [], []
    for (o, i), f in rows.items():
        F.append(f), V.append(model.frequency_response(f, [o], [i], backend=BACKEND, params=TRUE)[:, 0, 0])
        O += [o] * len(f)
        I += [i] * len(f)
    data = Measurements.from_arrays(np.concatenate(F), O, I, np.concatenate(V), model=model)
    assert data.weighting == "uniform"
    r = fit(model, data, ["m1", "l2"], backend=BACKEND, at={"m2": TRUE["m2"]})
    assert r.values["m1"] == pytest.approx(TRUE["m1"], rel=1e-8)
    assert r.values["l2"] == pytest.approx(TRUE["l2"], rel=1e-8)
    assert r.scale_covariance                       # uniform weights: the covariance follows the residuals
    assert any("uniform relative weights" in w for w in r.warnings)


def test_pull_study(model, truth):
    """25 noisy data sets: pulls ~ N(0, 1), sigma = scatter of the fits, chi2/dof ~ 1."""
    n = 25
    fits = [fit(model, measurements(model, truth, seed=s), list(TRUE), backend=BACKEND) for s in range(n)]
    assert all(r.success for r in fits)
    dof = fits[0].dof
    for k, v in TRUE.items():
        vals = np.array([r.values[k] for r in fits])
        sig = np.array([r.sigma[k] for r in fits])
        pulls = (vals - v) / sig
        assert abs(pulls.mean()) < 0.5, (k, pulls)
        assert 0.6 < pulls.std(ddof=1) < 1.5, (k, pulls)
        # the stated sigma is the scatter of the fitted values: the sample standard deviation of n values
        # has a relative standard error of 1/sqrt(2 (n - 1)) = 0.14; allow three of them
        ratio = vals.std(ddof=1) / np.mean(sig)
        assert abs(ratio - 1) < 3 / math.sqrt(2 * (n - 1)), (k, ratio)
        assert np.ptp(sig) < 0.05 * np.mean(sig)         # the same design every time: nearly the same sigma
    red = np.array([r.reduced_chi2 for r in fits])
    assert abs(red.mean() - 1) < 4 * math.sqrt(2 / dof) / math.sqrt(n), red
    # the covariance's correlations are those of the fitted values
    vals = np.array([[r.values[k] for k in TRUE] for r in fits])
    emp = np.corrcoef(vals.T)
    assert np.max(np.abs(emp - fits[0].correlation)) < 0.5


def test_scaled_covariance_follows_the_residuals(model, truth):
    data = measurements(model, truth, seed=5, rel=REL)
    # the data claim 2 % while the noise is 1 %: chi2/dof ~ 1/4, and the scaled sigma is half the unscaled
    wrong = Measurements.from_arrays(data.f, data.output, data.input, data.value, sigma=2 * data.sigma, model=model)
    plain = fit(model, wrong, list(TRUE), backend=BACKEND)
    scaled = fit(model, wrong, list(TRUE), backend=BACKEND, scale_covariance=True)
    assert plain.reduced_chi2 == pytest.approx(0.25, rel=0.25)
    assert any("chi2/dof" in w for w in plain.warnings)
    for k in TRUE:
        assert scaled.sigma[k] == pytest.approx(plain.sigma[k] * math.sqrt(plain.reduced_chi2), rel=1e-9)


# -- bounds, degeneracy, bad arguments ----------------------------------------------------------------------------------
def test_a_parameter_held_at_its_bound_is_reported(model, truth):
    data = measurements(model, truth)
    r = fit(model, data, {"m1": (100.0, 143.0), "m2": (None, None), "l2": (0.9, math.inf)}, backend=BACKEND)
    assert r.values["m1"] == pytest.approx(143.0, rel=1e-9)
    assert r.at_bound == {"m1": "upper"}
    assert any("m1 is at its upper bound" in w for w in r.warnings)
    assert "at upper bound" in r.summary()


def test_a_degenerate_pair_gets_infinite_sigma(model, truth):
    # the wires' radius and density enter only through their linear density
    data = measurements(model, truth, seed=1)
    r = fit(model, data, ["wire_radius", "wire_density", "m1"], backend=BACKEND, at={"m2": TRUE["m2"], "l2": TRUE["l2"]})
    assert sorted(r.degenerate) == ["wire_density", "wire_radius"]
    assert math.isinf(r.sigma["wire_radius"]) and math.isinf(r.sigma["wire_density"])
    assert math.isfinite(r.sigma["m1"])
    assert any("rank-deficient (rank 2 of 3)" in w and "wire_radius" in w for w in r.warnings)
    doc = json.loads(r.to_json())
    assert doc["parameters"]["wire_radius"]["sigma"] is None and doc["parameters"]["wire_radius"]["degenerate"]
    assert doc["parameters"]["m1"]["sigma"] == pytest.approx(r.sigma["m1"])


@pytest.mark.parametrize("free, what", [
    (["m1", "nosuch"], "unknown parameter 'nosuch'"),
    ({"m1": (150.0, 100.0)}, "lower bound 150.0 of 'm1' must be below the upper bound 100.0"),
    ({"m1": (142.0, 142.0)}, "must be below"),
    ({"m1": (150.0, 200.0)}, "start value 142.0 of 'm1' is outside the bounds"),
    ({"m1": (float("nan"), 200.0)}, "bounds of 'm1' must be numbers"),
    ({"m1": (1, 2, 3)}, "bounds of 'm1' must be (lo, hi)"),
    ([], "no free parameters"),
])
def test_bad_free_parameters_raise(model, truth, free, what):
    data = measurements(model, truth)
    with pytest.raises(ParameterError) as exc:
        fit(model, data, free, backend=BACKEND)
    assert what in str(exc.value)
    assert "\n" not in str(exc.value)


def test_bad_options_raise(model, truth):
    data = measurements(model, truth)
    with pytest.raises(ParameterError, match="residual"):
        fit(model, data, ["m1"], residual="phase", backend=BACKEND)
    with pytest.raises(ParameterError, match="takes no bounds"):
        fit(model, data, {"m1": (100, 200)}, method="lm", backend=BACKEND)
    with pytest.raises(ParameterError, match="max_nfev"):
        fit(model, data, ["m1"], max_nfev=0, backend=BACKEND)
    with pytest.raises(ParameterError, match="nosuch"):
        fit(model, data, ["m1"], at={"nosuch": 1.0}, backend=BACKEND)
    other = Measurements.from_arrays([1.0], "mass3.x", "top.x", [1.0 + 0j], sigma=[0.1], source="other")
    with pytest.raises(ChannelError, match="other: row 1.output: unknown output channel 'mass3.x'"):
        fit(model, other, ["m1"], backend=BACKEND)


@settings(max_examples=30, deadline=None)
@given(st.text(alphabet="m12=:.-e5inf ,x", max_size=12))
def test_parse_free_refuses_or_parses(text):
    try:
        out = parse_free([text], "model.toml")
    except ParameterError as exc:
        assert str(exc).startswith("model.toml: --free: ")
        return
    (name, (lo, hi)), = out.items()
    assert name == text.partition("=")[0].strip() and not math.isnan(lo) and not math.isnan(hi)


def test_parse_free_forms():
    assert parse_free(["m1", "l2=0.9:1.1", "m2=800:", "g=:10"]) == {
        "m1": (-math.inf, math.inf), "l2": (0.9, 1.1), "m2": (800.0, math.inf), "g": (-math.inf, 10.0)}
    for bad in ("m1=5", "=1:2", "m1=a:b"):
        with pytest.raises(ParameterError):
            parse_free([bad])
    with pytest.raises(ParameterError, match="given twice"):
        parse_free(["m1", "m1=1:2"])


# -- the CSV reader ----------------------------------------------------------------------------------------------------
def test_complex_and_polar_forms_read_the_same(model, truth, tmp_path):
    data = measurements(model, truth, seed=2)
    a, b = tmp_path / "complex.csv", tmp_path / "polar.csv"
    data.to_csv(a, form="complex")
    data.to_csv(b, form="mag_phase")
    ra, rb = read_measurements(a, model), read_measurements(b, model)
    np.testing.assert_array_equal(ra.value, data.value)           # repr round trip: exact
    np.testing.assert_allclose(rb.value, ra.value, rtol=1e-14)
    np.testing.assert_array_equal(ra.sigma, data.sigma)
    np.testing.assert_array_equal(rb.sigma, data.sigma)
    assert ra.weighting == rb.weighting == "sigma"
    assert ra.pairs() == PAIRS and list(ra.output) == list(data.output) and list(ra.f) == list(data.f)
    assert ra.rows[0] == "row 2" and ra.source == str(a)


def test_coherence_weights_are_bendat_piersol(tmp_path):
    path = tmp_path / "coh.csv"
    path.write_text("# a comment line\n"
                    "f_hz,output,input,mag,phase_deg,coherence,averages\n"
                    "1.0,mass1.x,top.x,2.0,30,0.99,10\n"
                    "\n"
                    "2.0,mass1.x,top.x,0.5,-120,0.6,25\n"
                    "3.0,mass2.x,top.x,1e-3,180,1.0e-2,1\n")
    d = read_measurements(path)
    g2, n, mag = np.array([0.99, 0.6, 1e-2]), np.array([10, 25, 1]), np.array([2.0, 0.5, 1e-3])
    expected = mag * np.sqrt((1 - g2) / (2 * n * g2))          # Bendat & Piersol: sigma(|H|)/|H|
    np.testing.assert_allclose(d.sigma, expected, rtol=1e-15)
    np.testing.assert_allclose(coherence_sigma(d.value, g2, n), expected, rtol=1e-15)
    assert d.weighting == "coherence" and d.rows == ["row 3", "row 5", "row 6"]
    np.testing.assert_allclose(d.value[0], 2.0 * np.exp(1j * np.pi / 6), rtol=1e-15)
    # sigma wins over the coherence
    path.write_text("f_hz,output,input,re,im,coherence,averages,sigma\n1,mass1.x,top.x,1,0,0.5,3,0.25\n")
    d = read_measurements(path)
    assert d.weighting == "sigma" and d.sigma[0] == 0.25


HEADER = "f_hz,output,input,re,im,sigma"
GOOD = "1.0,mass1.x,top.x,1.0,0.5,0.1"


@pytest.mark.parametrize("text, key, what", [
    ("", "row 1", "empty file"),
    ("# only a comment\n\n", "row 1", "empty file"),
    (HEADER + "\n", "row 2", "no data rows"),
    ("output,input,re,im\nmass1.x,top.x,1,0\n", "row 1.f_hz", "missing column 'f_hz'"),
    ("f_hz,output,input,re\n1,mass1.x,top.x,1\n", "row 1.im", "missing column 'im'"),
    ("f_hz,output,re,im\n1,mass1.x,1,0\n", "row 1.input", "missing column 'input'"),
    ("f_hz,output,input,re,im,mag,phase_deg\n1,mass1.x,top.x,1,0,1,0\n", "row 1.mag", "not both"),
    ("f_hz,output,input,re,im,sigm\n1,mass1.x,top.x,1,0,1\n", "row 1.sigm", "unknown column 'sigm'"),
    ("f_hz,output,input,re,im,re\n1,mass1.x,top.x,1,0,1\n", "row 1.re", "column given twice"),
    (HEADER + "\n" + GOOD + "\n2.0,mass1.x,top.x,abc,0,0.1\n", "row 3.re", "value 'abc' is not a number"),
    (HEADER + "\n1.0,mass1.x,top.x,1.0,nan,0.1\n", "row 2.im", "value nan is not finite"),
    (HEADER + "\n1.0,mass1.x,top.x,inf,0,0.1\n", "row 2.re", "value inf is not finite"),
    (HEADER + "\n-1.0,mass1.x,top.x,1,0,0.1\n", "row 2.f_hz", "positive frequency within 1e-06-1e+09 Hz, got -1.0"),
    (HEADER + "\n0,mass1.x,top.x,1,0,0.1\n", "row 2.f_hz", "got 0.0"),
    (HEADER + "\n1,mass9.x,top.x,1,0,0.1\n", "row 2.output", "unknown output channel 'mass9.x'"),
    (HEADER + "\n1,mass1.x,mass1.x,1,0,0.1\n", "row 2.input", "unknown input channel 'mass1.x'"),
    (HEADER + "\n1,,top.x,1,0,0.1\n", "row 2.output", "empty channel name"),
    (HEADER + "\n1,mass1.x,top.x,1,0,0\n", "row 2.sigma", "must be > 0 (a 1-sigma uncertainty), got 0.0"),
    (HEADER + "\n" + GOOD + "\n1,mass1.x,top.x,1,0\n", "row 3", "has 5 fields, the header 6"),
    ("f_hz,output,input,mag,phase_deg\n1,mass1.x,top.x,-1,0\n", "row 2.mag", "must be >= 0"),
    ("f_hz,output,input,re,im,coherence,averages\n1,mass1.x,top.x,1,0,0,5\n", "row 2.coherence", "got 0.0"),
    ("f_hz,output,input,re,im,coherence,averages\n1,mass1.x,top.x,1,0,1.5,5\n", "row 2.coherence",
     "0 < c <= 1, got 1.5"),
    ("f_hz,output,input,re,im,coherence,averages\n1,mass1.x,top.x,1,0,1.0,5\n", "row 2.value",
     "zero uncertainty"),
    ("f_hz,output,input,re,im,coherence\n1,mass1.x,top.x,1,0,0.9\n", "row 2.averages", "number of averages"),
    ("f_hz,output,input,re,im,coherence,averages\n1,mass1.x,top.x,1,0,0.9,2.5\n", "row 2.averages",
     "whole number of averages >= 1, got 2.5"),
    ("f_hz,output,input,re,im\n1,mass1.x,top.x,0,0\n", "row 2.value", "relative weights need a nonzero value"),
])
def test_bad_csv_names_file_row_and_column(model, tmp_path, text, key, what):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        read_measurements(path, model)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: {key}: "), msg
    assert what in msg and "\n" not in msg


def test_unreadable_file(tmp_path):
    with pytest.raises(ModelError, match="cannot read the measurements"):
        read_measurements(tmp_path / "missing.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(ModelError, match="bin.csv: file: cannot read"):
        read_measurements(tmp_path / "bin.csv")


@settings(max_examples=30, deadline=None)
@given(cell=st.text(alphabet="0123456789.-+eEnaif x", max_size=8), column=st.sampled_from(["f_hz", "re", "im", "sigma"]))
def test_any_cell_is_read_or_refused_with_its_row_and_column(tmp_path_factory, cell, column):
    values = {"f_hz": "1.0", "output": "mass1.x", "input": "top.x", "re": "1.0", "im": "0.5", "sigma": "0.1"}
    values[column] = cell
    path = tmp_path_factory.mktemp("cells") / "cell.csv"
    path.write_text(HEADER + "\n" + GOOD + "\n" + ",".join(values[c] for c in HEADER.split(",")) + "\n")
    try:
        d = read_measurements(path)
    except ModelError as exc:
        assert str(exc).startswith(f"{path}: row 3.{column}: "), str(exc)
        return
    assert len(d) == 2 and np.all(np.isfinite(d.value)) and np.all(d.sigma > 0) and np.all(d.f > 0)


def test_fit_plot_draws_every_pair(model, truth):
    from e2esus.plot import close_figure, fit_plot

    data = measurements(model, truth, seed=4)
    r = fit(model, data, list(TRUE), backend=BACKEND)
    plot = fit_plot(r, curves=r.curves(points=50, pairs=PAIRS[:2]))
    try:
        assert set(plot.axes) == set(PAIRS)
        am, _, ar = plot.axes[PAIRS[0]]
        labels = [line.get_label() for line in am.get_lines()]
        assert "start" in labels and "fit" in labels
        assert am.get_yscale() == "log" and am.get_xscale() == "log"
        assert [t.get_text() for t in ar.get_legend().get_texts()] == ["±1", "Re", "Im"]
        assert "χ²/dof" in plot.figure._suptitle.get_text()
        assert len(am.get_lines()[-1].get_xdata()) > len(data.select(*PAIRS[0]))      # the dense curve
    finally:
        close_figure(plot.figure)


# -- the command line ---------------------------------------------------------------------------------------------------
def test_cli_end_to_end(model, truth, tmp_path, capsys):
    data = measurements(model, truth, seed=11)
    csv_path = tmp_path / "measured.csv"
    data.to_csv(csv_path)
    out = tmp_path / "out"
    rc = main(["fit", "double_pendulum", "--data", str(csv_path), "--free", "m1=100:200", "--free", "m2",
               "--free", "l2=0.5:", "--backend", BACKEND, "--out", str(out), "--set", "gamma_over_rho=1.0"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert sorted(p.name for p in out.iterdir()) == ["double_pendulum_fit.csv", "double_pendulum_fit.json",
                                                     "double_pendulum_fit_bode.png"]
    assert "chi2/dof" in cap.out and "m1" in cap.out
    doc = json.loads((out / "double_pendulum_fit.json").read_text())
    ref = fit(model, data, {"m1": (100, 200), "m2": None, "l2": (0.5, None)}, backend=BACKEND)
    for k, true in TRUE.items():
        assert doc["parameters"][k]["value"] == pytest.approx(ref.values[k], rel=1e-12)
        assert doc["parameters"][k]["sigma"] == pytest.approx(ref.sigma[k], rel=1e-9)
        assert doc["parameters"][k]["value"] == pytest.approx(true, abs=5 * ref.sigma[k])
    assert doc["parameters"]["m1"]["lower_bound"] == 100 and doc["parameters"]["m2"]["upper_bound"] is None
    assert doc["dof"] == 2 * len(data) - 3 and doc["success"] and doc["data"]["weighting"] == "sigma"
    assert len(doc["correlation"]) == 3 and doc["correlation"][0][0] == 1.0
    lines = (out / "double_pendulum_fit.csv").read_text().splitlines()
    assert lines[0] == ("f_hz,output,input,measured_re,measured_im,sigma,start_re,start_im,fit_re,fit_im,"
                        "res_re,res_im")
    assert len(lines) == len(data) + 1
    assert (out / "double_pendulum_fit_bode.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # magnitude-phase residuals, quietly
    rc = main(["fit", "double_pendulum", "--data", str(csv_path), "--free", "l2", "--residual", "magnitude-phase",
               "--backend", BACKEND, "--out", str(out), "--quiet", "--set", f"m1={TRUE['m1']}",
               "--set", f"m2={TRUE['m2']}"])
    cap = capsys.readouterr()
    assert rc == 0 and cap.out == ""
    doc = json.loads((out / "double_pendulum_fit.json").read_text())
    assert doc["residual"] == "magnitude_phase" and doc["names"] == ["l2"]


@pytest.mark.parametrize("free, what", [
    ("nosuch", "double_pendulum.toml: --free: unknown parameter 'nosuch'"),
    ("m1=200:100", "--free: lower bound 200.0 of 'm1' must be below the upper bound 100.0"),
    ("m1=1:2", "--free: start value 142.0 of 'm1' is outside the bounds"),
    ("m1=nan:2", "--free: bounds of 'm1' are not numbers"),
    ("m1=a:2", "bounds of 'm1' are not numbers"),
])
def test_cli_bad_free_exits_2_with_one_line(model, truth, tmp_path, capsys, free, what):
    csv_path = tmp_path / "measured.csv"
    measurements(model, truth).to_csv(csv_path)
    out = tmp_path / "out"
    rc = main(["fit", "double_pendulum", "--data", str(csv_path), "--free", free, "--backend", BACKEND,
               "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.err.count("\n") == 1 and cap.err.startswith("e2esus: error: ") and what in cap.err, cap.err
    assert "Traceback" not in cap.err and not out.exists()


def test_cli_bad_data_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "\n1.0,mass1.x,top.x,1.0,0.5,-1\n")
    rc = main(["fit", "double_pendulum", "--data", str(bad), "--free", "m1", "--out", str(tmp_path / "o")])
    cap = capsys.readouterr()
    assert rc == 2 and cap.err.count("\n") == 1 and f"{bad}: row 2.sigma:" in cap.err
