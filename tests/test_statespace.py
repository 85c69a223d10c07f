"""Chosen modes, state space, digital filters and time-domain simulation."""

import subprocess
import sys

import mpmath
import numpy as np
import pytest

import e2esus
import pendref
from e2esus.analysis.statespace import fit_statespace, seismic_demo

SIMPLE = "models/simple_pendulum.toml"


def modal_model(path, K, tmp_path, params=None):
    text = open(path).read().replace('gamma_over_rho = "gamma_over_rho"\n',
                                     f'gamma_over_rho = "gamma_over_rho"\nmodes = {K}\n')
    p = tmp_path / f"modal{K}.toml"
    p.write_text(text)
    return e2esus.load_model(str(p), params=params)


def test_truncated_modes_converge_below_next_violin_mode(tmp_path):
    """Below the second violin mode, keeping K >= 1 modes converges to the exact wire as K grows.

    (Over a band that grows with K the error does not shrink: the bob pins the
    wire's end, so the system's violin modes sit at zeros of the free-free
    modal sum, where the truncation error is relatively largest.)
    """
    exact = e2esus.load_model(SIMPLE, params={"gamma_over_rho": 1.0})
    el = next(e for e in exact.elements if e.name == "wire1")
    sub = {exact.symbols[k]: val for k, val in exact.parameter_values.items()}
    f = np.logspace(-1, np.log10(1.7 * float(el.violin_frequency(1).xreplace(sub))), 600)
    He = exact.frequency_response(f, backend="numpy")
    errors = []
    for K in (1, 2, 4, 8, 16, 32):
        Hm = modal_model(SIMPLE, K, tmp_path, params={"gamma_over_rho": 1.0}).frequency_response(f, backend="numpy")
        errors.append(np.max(np.linalg.norm((Hm - He).reshape(len(f), -1), axis=1)
                             / np.linalg.norm(He.reshape(len(f), -1), axis=1)))
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 2e-3
    assert errors[-2] / errors[-1] > 4          # faster than 1/K^2
    # and exact at low frequency: the static residual keeps the quasi-static limit
    m = modal_model(SIMPLE, 1, tmp_path)
    f = np.array([1e-3, 1e-2])
    np.testing.assert_allclose(m.frequency_response(f, backend="numpy"), exact.frequency_response(f, backend="numpy"),
                               rtol=1e-6)


def test_rational_model_state_space_is_exact(tmp_path):
    m = modal_model("models/double_pendulum.toml", 3, tmp_path, params={"gamma_over_rho": 0.3})
    fit = fit_statespace(m, 0.05, 800, inputs=["top.x", "force2.x"], tol=1e-9)
    assert fit.error < 1e-7
    ss = fit.statespace()
    import control

    assert isinstance(ss, control.StateSpace)
    assert np.all(np.linalg.eigvals(ss.A).real <= 0)
    rng = np.random.default_rng(0)
    f = np.sort(10 ** rng.uniform(np.log10(0.05), np.log10(800), 60))
    H = m.frequency_response(f, inputs=["top.x", "force2.x"], backend="numpy")
    Hss = np.array([ss(2j * np.pi * fk) for fk in f])             # python-control's own evaluation
    err = np.linalg.norm((Hss - H).reshape(len(f), -1), axis=1) / np.linalg.norm(H.reshape(len(f), -1), axis=1)
    assert err.max() <= 2 * fit.error + 1e-12


def test_exact_wire_state_space_within_reported_error():
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.3})
    fit = fit_statespace(m, 0.05, 600, inputs=["top.x"], tol=1e-5)
    assert fit.error < 1e-4
    rng = np.random.default_rng(1)
    f = np.sort(10 ** rng.uniform(np.log10(0.05), np.log10(600), 80))
    H = m.frequency_response(f, inputs=["top.x"], backend="numpy")
    Hf = fit.frequency_response(f)
    err = np.linalg.norm((Hf - H).reshape(len(f), -1), axis=1) / np.linalg.norm(H.reshape(len(f), -1), axis=1)
    assert err.max() <= 2 * fit.error


def _realised_response(fit, f):
    """``C (sI - A)^-1 B + D`` of the delivered matrices (independent of the fit's own evaluation)."""
    A, B, C, D = fit.matrices()
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(2j * np.pi * fk * np.eye(n) - A, B) + D for fk in f])


def _check_grid(modes, fmin, fmax, seed, n=4000):
    """Random log-uniform frequencies plus every mode's peak and flanks (from the model's mode finder)."""
    rng = np.random.default_rng(seed)
    f = [10 ** rng.uniform(np.log10(fmin), np.log10(fmax), n)]
    f += [md.frequency * (1 + np.array([-4.0, -1.0, -0.3, 0.0, 0.3, 1.0, 4.0]) / (2 * md.q)) for md in modes]
    f = np.sort(np.concatenate(f))
    return f[(f >= fmin) & (f <= fmax)]


def _in_band_poles(A, fmin, fmax):
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    return lam[(np.abs(lam) >= 2 * np.pi * fmin) & (np.abs(lam) <= 2 * np.pi * fmax)]


@pytest.fixture(scope="module")
def simple_fit():
    m = e2esus.load_model(SIMPLE)
    return m, m.modes(0.05, 400), fit_statespace(m, 0.05, 400, tol=1e-6)


def test_simple_pendulum_state_space_has_two_states_per_mode(simple_fit):
    """User report: 52-56 states and poles at no resonance for the simple pendulum over 0.05-400 Hz."""
    m, modes, fit = simple_fit
    assert len(modes) == 6                       # pendulum and violin modes 1-5 (the 6th is at 442 Hz)
    A, B, C, _ = fit.matrices()
    assert A.shape == (fit.order, fit.order) and B.shape == (fit.order, 2) and C.shape == (1, fit.order)
    # 2 states per mode in the band, and 3 fitted pole pairs for the violin modes above it (442, 516 Hz ...):
    # two leave 1.5e-6 (see test_order_decided_with_margin), three 2e-8
    assert fit.method == "modes" and fit.pairs == 3 and fit.modes_in_band == 6
    assert fit.order == 2 * len(modes) + 6, fit
    # every in-band eigenvalue of A is a physical mode (the mode finder's root of det T), one each
    lam = _in_band_poles(A, 0.05, 400)
    ms = np.array([md.s for md in modes])
    assert len(lam) == len(modes), np.sort(np.abs(lam)) / (2 * np.pi)
    dist = np.abs(lam[:, None] - ms[None, :]) / np.abs(ms)[None, :]
    assert np.all(dist.min(axis=1) < 1e-9), dist.min(axis=1)
    assert sorted(dist.argmin(axis=1)) == list(range(len(modes)))


def test_simple_pendulum_state_space_error_on_independent_grid(simple_fit):
    m, modes, fit = simple_fit
    f = _check_grid(modes, 0.05, 400, seed=4)
    H = m.frequency_response(f, backend="numpy")
    Hss = _realised_response(fit, f)
    rel = np.abs(Hss - H) / np.abs(H)
    assert rel.max() <= fit.tol == 1e-6
    # the reported errors are what holds, and are shown
    assert fit.error <= fit.check_error <= fit.tol and fit.fit_error <= fit.tol
    assert rel.max() <= 1.5 * max(fit.fit_error, fit.check_error)
    assert fit.check_points > 2 * 1500
    text = repr(fit)
    assert f"{fit.order} states" in text and f"{fit.check_error:.2e}" in text and f"{fit.fit_error:.2e}" in text


def _band_error(m, fit, modes, fmin, fmax, seed, inputs=None, n=2000):
    """Largest relative error of any entry of the delivered matrices against the exact response."""
    f = _check_grid(modes, fmin, fmax, seed=seed, n=n)
    H = m.frequency_response(f, inputs=inputs, backend="numpy")
    Hss = _realised_response(fit, f)
    zero = H == 0                                   # entries the symmetry makes exactly zero: zero in the fit too
    assert np.all(np.abs(Hss[zero]) <= 1e-12 * np.abs(H).max())
    return float(np.max(np.abs(Hss - H)[~zero] / np.abs(H)[~zero]))


def _pendulum_exact(m, f):
    """The simple pendulum's eq. (21) in 30-digit mpmath (tests/pendref.py), ``(n, 1, 2)``.

    The double-precision response is off by up to ~1e-6 at the peaks of a mode of Q ~ 1e5 (its own rounding);
    this reference is not, so an error measured against it is the fit's.
    """
    v = {n: mpmath.mpf(m.parameter_values[n])
         for n in ("mass", "length", "wire_radius", "wire_density", "gamma_over_rho", "g")}
    with mpmath.workdps(30):
        H = [[complex(r) for r in pendref.eq21(2j * mpmath.pi * mpmath.mpf(float(x)), **v, lib=mpmath)] for x in f]
    return np.array(H)[:, None, :]


def _exact_error(m, fit, modes, fmin, fmax, seed, n=2000):
    """Largest relative error of any entry of the delivered matrices against :func:`_pendulum_exact`."""
    f = _check_grid(modes, fmin, fmax, seed=seed, n=n)
    H = _pendulum_exact(m, f)
    return float(np.max(np.abs(_realised_response(fit, f) - H) / np.abs(H)))


def _decision(m, fmin, fmax, tol, inputs=None):
    from e2esus.analysis.modalfit import fit_modal

    f = np.logspace(np.log10(fmin), np.log10(fmax), 1500)
    return fit_modal(m, f, m.outputs, m.inputs if inputs is None else inputs, tol)


def test_order_decided_with_margin():
    """The number of pole pairs above the band is not decided by the last bits of a float.

    Scores are the largest error over ``tol`` plus twice the reference's rounding: the chosen count
    is far inside 1, the one before far outside (the simple pendulum, gamma/rho = 1 and 0.01).
    """
    m = e2esus.load_model(SIMPLE)
    r = _decision(m, 0.05, 400, 1e-6)
    assert r.pairs == 3 and r.met and r.hidden == 0
    assert r.scores[2] > 1.3 and r.scores[3] < 0.1, r.scores          # measured 1.46, 0.017
    m = e2esus.load_model(SIMPLE, params={"gamma_over_rho": 0.01})
    r = _decision(m, 0.05, 400, 1e-6)
    assert r.pairs == 3 and r.met
    assert r.scores[2] > 1.3 and r.scores[3] < 0.8, r.scores          # measured 1.52, 0.61 (Q up to 2e6)


def test_user_case_high_q_pendulum():
    """The report's model: simple pendulum, gamma/rho = 0.01 (Q 5e4-2e6), 0.05-400 Hz; 20-22 states before."""
    m = e2esus.load_model(SIMPLE, params={"gamma_over_rho": 0.01})
    modes = m.modes(0.05, 400)
    fit = fit_statespace(m, 0.05, 400)
    assert fit.order == 2 * len(modes) + 6 == 18, fit
    lam = _in_band_poles(fit.matrices()[0], 0.05, 400)
    ms = np.array([md.s for md in modes])
    assert len(lam) == len(modes) and np.all((np.abs(lam[:, None] - ms[None, :]) / np.abs(ms)).min(axis=1) < 1e-9)
    # the exact response itself moves by ~1e-6 at these peaks when f moves by one ulp (measured 1.39e-6, at
    # 73.758 Hz, the flank of the 74 Hz mode, in the force channel) ...
    assert _band_error(m, fit, modes, 0.05, 400, seed=7) <= 1.5e-6
    # ... and the excess over 1e-6 is that reference's rounding: against eq. (21) in 30 digits
    assert _exact_error(m, fit, modes, 0.05, 400, seed=7) <= 1e-6     # measured 5.5e-7


@pytest.mark.parametrize("gamma", [1.0, 0.01])
def test_two_pairs_above_the_band_give_sixteen_states(gamma):
    """2 states per mode plus 2 pole pairs: 16 states, 1.5e-6 (the floor of two pairs, at either damping: not 1e-6).

    Measured against eq. (21) in 30 digits, so that the floor is the fit's and not the reference's rounding
    (see the module docstring of e2esus.analysis.modalfit for what was tried).
    """
    m = e2esus.load_model(SIMPLE, params={"gamma_over_rho": gamma})
    modes = m.modes(0.05, 400)
    fixed = fit_statespace(m, 0.05, 400, pairs=2)
    chosen = fit_statespace(m, 0.05, 400, tol=2e-6)                    # the search stops there too
    for fit in (fixed, chosen):
        assert fit.order == 2 * len(modes) + 4 == 16 and fit.pairs == 2, fit
        assert _exact_error(m, fit, modes, 0.05, 400, seed=8) <= 2e-6  # measured 1.47-1.54e-6
    assert _exact_error(m, fixed, modes, 0.05, 400, seed=8) > 1.2e-6   # measured 1.47e-6 (1), 1.54e-6 (0.01)


@pytest.mark.parametrize("path, params, fmax, inputs, vector_order, order", [
    ("models/double_pendulum.toml", {"gamma_over_rho": 0.3}, 600, ["top.x"], 26, 22),
    ("models/double_pendulum_3d.toml", {}, 300, ["top.x"], 18, 14),
    ("models/double_pendulum_3d.toml", {}, 300, ["top.z"], 6, 6),   # the sway modes unseen: no states
])
def test_other_models_not_worse(path, params, fmax, inputs, vector_order, order):
    """Fewer or as many states as the vector fit (its order measured before the modal fit), within tol."""
    m = e2esus.load_model(path, params=params)
    modes = m.modes(0.05, fmax)
    fit = fit_statespace(m, 0.05, fmax, inputs=inputs, tol=1e-6)
    assert fit.method == "modes" and fit.order == order <= vector_order, fit
    seen = [md for md in modes if any(np.abs(fit.poles - md.s) < 1e-9 * abs(md.s))]
    assert fit.order == 2 * len(seen) + 2 * fit.pairs                   # one input: every residue is rank one
    assert _band_error(m, fit, modes, 0.05, fmax, seed=9, inputs=inputs, n=1500) <= 1e-6


def test_independent_channel_groups_fitted_apart():
    """3-D double pendulum, 6 x 9: x, y and z channels are independent groups; between them the response is
    exactly zero, and so is the delivered model (one fit of all 54 entries put up to 8e18 there, in 64 states)."""
    m = e2esus.load_model("models/double_pendulum_3d.toml")
    modes = m.modes(0.05, 300)
    fit = fit_statespace(m, 0.05, 300, tol=1e-6)
    assert fit.groups == 3 and fit.order <= 64, fit                 # measured 54
    assert fit.error <= 1e-6 and fit.check_error <= 1e-6, fit
    assert _band_error(m, fit, modes, 0.05, 300, seed=10, n=400) <= 1e-6


def test_bad_method_and_pairs_are_one_line_errors():
    from e2esus.errors import ModelError

    m = e2esus.load_model(SIMPLE)
    with pytest.raises(ModelError, match="method"):
        fit_statespace(m, 0.05, 400, method="balanced")
    for bad in ({"pairs": -1}, {"pairs": 1.5}, {"max_pairs": "2"}):
        with pytest.raises(ModelError, match="pairs") as exc:
            fit_statespace(m, 0.05, 400, **bad)
        assert "\n" not in str(exc.value)


def test_shared_poles_give_one_realisation_for_all_channels():
    """Two outputs seeing the same modes: one set of states, not one per channel pair."""
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.3})
    modes = m.modes(0.05, 600)
    joint = fit_statespace(m, 0.05, 600, inputs=["top.x"], tol=1e-6)
    singles = [fit_statespace(m, 0.05, 600, inputs=["top.x"], outputs=[o], tol=1e-6) for o in m.outputs]
    assert joint.order < sum(s.order for s in singles)
    assert joint.order <= max(s.order for s in singles) + 4, (joint, singles)
    A, B, C, _ = joint.matrices()
    assert B.shape == (joint.order, 1) and C.shape == (2, joint.order)
    lam = _in_band_poles(A, 0.05, 600)                   # each mode once, seen by both outputs
    ms = np.array([md.s for md in modes])
    assert len(lam) == len(modes) == 8
    assert np.all((np.abs(lam[:, None] - ms[None, :]) / np.abs(ms)).min(axis=1) < 1e-9)
    f = _check_grid(modes, 0.05, 600, seed=5, n=2000)
    H = m.frequency_response(f, inputs=["top.x"], backend="numpy")
    rel = np.abs(_realised_response(joint, f) - H) / np.abs(H)
    assert rel.max() <= 1e-6


def test_mimo_modes_cost_two_states_for_six_channels():
    """2 outputs x 3 inputs: a mode's residue matrix is (mode shape) x (participation), rank one.

    (Fitting the six entries separately takes 68 states; stacked as before, 130.)
    """
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.3})
    modes = m.modes(0.05, 300)
    fit = fit_statespace(m, 0.05, 300, tol=1e-6)
    in_band = np.abs(fit.poles) <= 2 * np.pi * 300
    assert np.all(fit.ranks[in_band] == 1), fit.ranks
    # rank-two poles above the band stand for the violin tail; how many the rank reduction keeps depends on the
    # last bits of the least squares: 22-26 states over OpenBLAS's SkylakeX, Sandybridge, Haswell and Zen kernels
    assert fit.order <= 2 * len(modes) + 18, fit
    A, B, C, _ = fit.matrices()
    assert B.shape == (fit.order, 3) and C.shape == (2, fit.order)
    lam = _in_band_poles(A, 0.05, 300)
    ms = np.array([md.s for md in modes])
    assert len(lam) == len(modes) == 4
    assert np.all((np.abs(lam[:, None] - ms[None, :]) / np.abs(ms)).min(axis=1) < 1e-9)
    f = _check_grid(modes, 0.05, 300, seed=6, n=2000)
    H = m.frequency_response(f, backend="numpy")
    assert np.max(np.abs(_realised_response(fit, f) - H) / np.abs(H)) <= 1e-6


@pytest.fixture(scope="module")
def pendulum_filter():
    m = e2esus.load_model("models/double_pendulum.toml", params={"gamma_over_rho": 0.3})
    fit = fit_statespace(m, 0.05, 300, inputs=["top.x", "force2.x"], tol=1e-6)
    return m, fit, fit.discretize(1024.0)


def test_digital_filter_matches_up_to_stated_fraction_of_nyquist(pendulum_filter):
    m, fit, dig = pendulum_filter
    assert dig.band[1] == pytest.approx(300.0)           # 0.59 of Nyquist at 1024 Hz
    assert dig.error < 1e-5
    rng = np.random.default_rng(2)
    f = np.sort(10 ** rng.uniform(np.log10(0.05), np.log10(300), 80))
    H = m.frequency_response(f, inputs=["top.x", "force2.x"], backend="numpy")
    Hd = dig.frequency_response(f)
    err = np.linalg.norm((Hd - H).reshape(len(f), -1), axis=1) / np.linalg.norm(H.reshape(len(f), -1), axis=1)
    assert err.max() <= 2 * dig.error
    for sos in dig.sections.values():                    # stable sections
        for row in sos:
            assert np.all(np.abs(np.roots(row[3:])) < 1)


def test_time_domain_white_noise_matches_frequency_response(pendulum_filter):
    from scipy.signal import csd, welch

    m, fit, dig = pendulum_filter
    fs = dig.fs
    rng = np.random.default_rng(3)
    u = rng.standard_normal(2**18)
    y = dig.simulate({"force2.x": u})["mass2.x"]
    f, Puu = welch(u, fs, nperseg=2**13)
    _, Puy = csd(u, y, fs, nperseg=2**13)
    H1 = Puy / Puu                                       # scipy's csd(x, y) = E[conj(X) Y]
    sel = (f > 2) & (f < 150)
    ref = m.frequency_response(f[sel], outputs=["mass2.x"], inputs=["force2.x"], backend="numpy")[:, 0, 0]
    rel = np.abs(H1[sel] - ref) / np.abs(ref)
    assert np.median(rel) < 0.01
    assert np.percentile(rel, 90) < 0.05


def test_filters_round_trip_json(pendulum_filter, tmp_path):
    from e2esus.analysis.statespace import DigitalFilter

    _, _, dig = pendulum_filter
    dig.to_json(tmp_path / "f.json")
    back = DigitalFilter.from_json(tmp_path / "f.json")
    f = np.logspace(0, 2, 20)
    np.testing.assert_allclose(back.frequency_response(f), dig.frequency_response(f), rtol=1e-14)


def test_simulate_cli(tmp_path, models_dir):
    series = tmp_path / "x.txt"
    np.savetxt(series, seismic_demo(20.0, 256.0))
    r = subprocess.run([sys.executable, "-m", "e2esus.cli", "simulate", str(models_dir / "simple_pendulum.toml"),
                        "--input", f"top.x={series}", "--rate", "256", "--fmin", "0.05", "--fmax", "100",
                        "--out", str(tmp_path / "sim")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    data = np.loadtxt(tmp_path / "sim" / "simple_pendulum_simulation.csv", delimiter=",", skiprows=1)
    assert data.shape == (20 * 256, 3)
    bad = subprocess.run([sys.executable, "-m", "e2esus.cli", "simulate", str(models_dir / "simple_pendulum.toml"),
                          "--input", f"top.x={tmp_path / 'missing.txt'}", "--rate", "256", "--out", str(tmp_path / "s2")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "missing.txt" in bad.stderr and "Traceback" not in bad.stderr


def test_readme_example_high_q_fit_terminates():
    """Regression: with gamma_over_rho = 0.01 (Q ~ 5e4-2e6) the fit of the README example hung.

    Time-independent check: it returns, with a small order.  At these Q the exact response itself
    carries about 1e-6 of rounding at the peaks (a 2e-16 relative shift of f moves H by 1.1e-6 at
    221 Hz), so the error is held to what the reference allows (measured 1.8e-6), not to tol = 1e-6.
    """
    m = e2esus.load_model("simple_pendulum", params={"gamma_over_rho": 0.01})
    modes = m.modes(0.05, 500)
    fit = fit_statespace(m, 0.05, 500)
    assert fit.order <= 2 * len(modes) + 6, fit      # measured 20: 7 modes in band, 3 pairs above (24 before)
    assert fit.error <= 3e-6, fit
