"""Mode sensitivities df/dp and dQ/dp (e2esus.analysis.mode_sensitivity) against independent references.

The references are central finite differences of the mode finder's own frequencies and Q factors at
``p (1 +- h)`` and ``p (1 +- h/2)``, Richardson-extrapolated (truncation of order ``h^4``), and closed forms.
Agreement is asked to 1e-6 relative; for a parameter that hardly moves a mode (the wire's radius moves
the pendulum modes by 1e-5 of a relative change) the finder's rounding, divided by the step, is relatively
large, so the comparison is made in units of the relative sensitivity ``(p/f) df/dp``:
``|analytic - fd| <= 1e-6 max(|fd|, 1e-2 f/|p|)`` (relative 1e-6 wherever a 1 % change of ``p`` moves
``f`` by at least 1e-4 %).
"""

import json
import math
import pathlib

import numpy as np
import pytest

import e2esus
from e2esus.analysis.mode_sensitivity import mode_sensitivities
from e2esus.analysis.modes import Mode, ModeTable
from e2esus.cli import main
from e2esus.errors import BackendError, ParameterError

RTOL = 1e-6


def _fd(fun, x, rel=1e-4, richardson=True):
    """Central difference of ``fun`` (returning an array) at ``x``, Richardson-extrapolated."""
    h = rel * abs(x) if x != 0 else rel
    d1 = (fun(x + h) - fun(x - h)) / (2 * h)
    if not richardson:
        return d1
    d2 = (fun(x + h / 2) - fun(x - h / 2)) / h
    return (4 * d2 - d1) / 3


def _finder_fd(model, band, name, base, what="frequency", rel=1e-4, richardson=True):
    """Finite differences of the mode finder's frequencies (or Q) with respect to ``name``."""
    x = {**model.parameter_values, **base}[name]

    def fun(v):
        return np.array([getattr(m, what if what == "frequency" else "q")
                         for m in model.modes(*band, params={**base, name: v}, shapes=False)])

    return _fd(fun, x, rel, richardson), x


def _check(analytic, fd, f, p, rtol=RTOL):
    """Worst ``|analytic - fd| / max(|fd|, 1e-2 f/|p|)`` (see the module docstring); asserted below ``rtol``."""
    analytic, fd, f = np.asarray(analytic), np.asarray(fd), np.asarray(f)
    err = np.abs(analytic - fd) / np.maximum(np.abs(fd), 1e-2 * f / max(abs(p), 1e-300))
    assert np.all(np.isfinite(analytic))
    assert np.max(err) < rtol, (analytic, fd, err)
    return float(np.max(err))


# -- closed form ----------------------------------------------------------------------------------------------
def test_simple_pendulum_closed_form():
    """A 223 kg bob on a massless wire: f = sqrt(g/l)/(2 pi), df/dl = -f/(2l), df/dg = f/(2g), df/dm = 0."""
    model = e2esus.load_model("simple_pendulum")
    light = {"wire_density": 8e-6, "gamma_over_rho": 0.0}     # wire mass 1e-10 kg: 5e-13 of the bob's
    table = model.modes(0.1, 10, params=light)
    assert len(table) == 1
    sens = mode_sensitivities(model, table, ["length", "g", "mass"], params=light)
    m = sens[0]
    l, g = 1.0, 9.81
    f = math.sqrt(g / l) / (2 * math.pi)
    assert m.frequency == pytest.approx(f, rel=1e-10)
    assert m.df_dp["length"] == pytest.approx(-f / (2 * l), rel=1e-9)
    assert m.df_dp["g"] == pytest.approx(f / (2 * g), rel=1e-9)
    assert abs(m.relative["mass"]) < 1e-9
    assert m.relative["length"] == pytest.approx(-0.5, rel=1e-9)
    # undamped: Q infinite, dQ/dp undefined (NaN), d(1/Q)/dp defined (0 for these lossless parameters)
    assert not m.damped and all(math.isnan(m.dq_dp[n]) for n in sens.names)
    assert all(abs(m.dinvq_dp[n]) < 1e-12 for n in sens.names)
    assert m.degeneracy == 1 and m.reason == "" and m.accuracy < 1e-12


def test_violin_modes_of_the_simple_pendulum():
    """Violin modes (the wire's hyperbolic functions at s = i omega, next to their poles) against the finder.

    The derivatives' estimated rounding error (``accuracy``) bounds the measured difference."""
    model = e2esus.load_model("simple_pendulum")
    base = {"gamma_over_rho": 0.0}
    band = (60, 230)
    table = model.modes(*band, params=base, shapes=False)
    assert [m.label for m in model.modes(*band, params=base)] == [f"violin {n} of wire1" for n in (1, 2, 3)]
    sens = mode_sensitivities(model, table, ["length", "mass"], params=base)
    f = [m.frequency for m in sens]
    for name in ("length", "mass"):
        fd, x = _finder_fd(model, band, name, base)
        an = np.array([m.df_dp[name] for m in sens])
        err = np.abs(an - fd) / np.maximum(np.abs(fd), 1e-2 * np.array(f) / x)
        bound = np.maximum(RTOL, [m.accuracy for m in sens])
        assert np.all(err < bound), (err, bound)


# -- finite differences of the mode finder -------------------------------------------------------------------
DOUBLE = ["m1", "m2", "l1", "l2", "wire_radius", "wire_density", "g"]


def test_double_pendulum_every_parameter_undamped():
    model = e2esus.load_model("double_pendulum")
    base = {"gamma_over_rho": 0.0}
    band = (0.1, 10)
    table = model.modes(*band, params=base, shapes=False)
    sens = mode_sensitivities(model, table, DOUBLE, params=base)
    f = [m.frequency for m in sens]
    worst = 0.0
    for name in DOUBLE:
        fd, x = _finder_fd(model, band, name, base)
        worst = max(worst, _check([m.df_dp[name] for m in sens], fd, f, x))
    # every parameter moves both pendulum modes
    assert np.all(np.abs(sens.matrix("relative")) > 1e-6)


def test_double_pendulum_damped_wires():
    """Wire damping (gamma/rho = 200 1/s: Q about 200): f and Q, the loss parameter included.

    The finder's damped roots (a complex secant stopped at a 1e-13 step) carry some 1e-10 of rounding in
    Q, which a 1e-4 step would turn into 1e-6 in dQ/dp: the step is 1e-2 here (Richardson's truncation,
    h^4, stays below 1e-8; polishing the perturbed roots instead gives agreement to 1e-9 at any step)."""
    model = e2esus.load_model("double_pendulum")
    base = {"gamma_over_rho": 200.0}
    band = (0.1, 10)
    names = ["m1", "l2", "gamma_over_rho"]
    table = model.modes(*band, params=base, shapes=False)
    assert all(150 < m.q < 250 for m in table)
    sens = mode_sensitivities(model, table, names, params=base)
    f = [m.frequency for m in sens]
    q = [m.q for m in sens]
    for name in names:
        fd, x = _finder_fd(model, band, name, base, rel=1e-2)
        _check([m.df_dp[name] for m in sens], fd, f, x)
        fdq, _ = _finder_fd(model, band, name, base, what="q", rel=1e-2)
        _check([m.dq_dp[name] for m in sens], fdq, q, x)
    # Q = |s|/(2 sigma) with sigma proportional to gamma: (gamma/Q) dQ/dgamma = -1 to first order
    assert all(m.relative_q["gamma_over_rho"] == pytest.approx(-1.0, abs=1e-3) for m in sens)


def test_closed_loop_damping():
    """A velocity-damping loop (Q 57 and 11): f and Q against the finder, the loop gain among the parameters."""
    model = e2esus.load_model("double_pendulum_damped")
    band = (0.1, 10)
    names = ["m1", "l2", "damp_gain"]
    table = model.modes(*band, shapes=False)
    assert [round(m.q) for m in table] == [57, 11]
    sens = mode_sensitivities(model, table, names)
    f = [m.frequency for m in sens]
    q = [m.q for m in sens]
    for name in names:
        fd, x = _finder_fd(model, band, name, {})
        _check([m.df_dp[name] for m in sens], fd, f, x)
        fdq, _ = _finder_fd(model, band, name, {}, what="q")
        _check([m.dq_dp[name] for m in sens], fdq, q, x)


def test_closed_loop_real_roots_keep_q_one_half():
    """The loop filter's poles become two real roots (Q = 1/2 whatever the parameters): dQ/dp = 0."""
    model = e2esus.load_model("double_pendulum_damped")
    table = model.modes(20, 40, shapes=False)
    real = [m for m in table if m.q == pytest.approx(0.5)]
    assert len(real) == 2
    sens = mode_sensitivities(model, real, ["damp_gain", "damp_pole0_hz"])
    for m in sens:
        assert m.reason == ""
        assert all(abs(m.dq_dp[n]) * abs(sens.values[n]) < 1e-9 for n in sens.names)
        assert abs(m.relative["damp_pole0_hz"]) > 0.1


def test_triple_pendulum_masses_and_lengths():
    """Undamped: the finder's roots are then refined on the determinant to rounding."""
    model = e2esus.load_model("triple_pendulum")
    base = {"gamma_over_rho": 0.0}
    band = (0.1, 10)
    names = ["m1", "m3", "l1", "l3"]
    table = model.modes(*band, params=base, shapes=False)
    sens = mode_sensitivities(model, table, names, params=base)
    f = [m.frequency for m in sens]
    for name in names:
        fd, x = _finder_fd(model, band, name, base)
        _check([m.df_dp[name] for m in sens], fd, f, x)


def test_aligo_quad_stiff_wires_with_loss_angles():
    """Stiff wires with complex moduli (loss angles): f of the pendulum modes against the finder.

    Plain central differences (truncation ``h^2/6``, 1e-9 here) keep the finder's calls to two.  In this
    band the few samples of ``T`` the finder looks at seem real to it, and it reports the modes on the
    imaginary axis; the polish moves them to the damped roots, whose derivatives are those found from
    the damped table of a wider band."""
    model = e2esus.load_model("aligo_quad")
    band = (0.3, 2.5)
    table = model.modes(*band, shapes=False)
    assert len(table) == 3
    names = ["l_tm", "m_tm"]
    sens = mode_sensitivities(model, table, names)
    assert all(5e4 < m.q < 5e6 for m in sens)          # the damped roots, whatever the table says
    fd, x = _finder_fd(model, band, "l_tm", {}, richardson=False)
    _check([m.df_dp["l_tm"] for m in sens], fd, [m.frequency for m in sens], x)
    wide = model.modes(0.1, 10, shapes=False)
    assert all(m.damped for m in wide)
    ref = mode_sensitivities(model, wide[:3], names)
    np.testing.assert_allclose([m.frequency for m in sens], [m.frequency for m in ref], rtol=1e-11)
    np.testing.assert_allclose(sens.matrix("df_dp"), ref.matrix("df_dp"), rtol=1e-9)
    np.testing.assert_allclose(sens.matrix("dq_dp"), ref.matrix("dq_dp"), rtol=1e-6)


def test_quad_3d_bodies_blades_and_d():
    """The 3-D quad: rigid bodies, stiff 3-D wires, blades, the bordered form, and ``d`` (the height of
    the lowest wires' break-off above the test mass's centre) moving the pitch stiffness through the
    statics.  A full mode search costs tens of seconds per call here, so the roots, nominal and perturbed,
    come from the mode finder's own final refinement: Brent's method on the sign of ``det T(i omega)``
    of the numpy evaluator (it agrees with a full search to 2e-16), bracketed by a scan of the band."""
    from scipy.optimize import brentq

    model = e2esus.load_model("aligo_quad_3d")
    ev = model._evaluator("numpy")

    def sign(w, pv):
        return np.linalg.slogdet(ev.matrices(np.array([1j * w]), pv)["T"][0].real)[0]

    def refine(a, b, params=None):
        pv = model.parameter_vector(params)
        return brentq(lambda w: sign(w, pv), a, b, xtol=1e-15 * b, rtol=1e-15)

    pv0 = model.parameter_vector()
    w = 2 * math.pi * np.geomspace(0.43, 0.48, 60)
    sg = np.array([sign(x, pv0) for x in w])
    roots = [refine(w[i], w[i + 1]) for i in np.nonzero(sg[1:] != sg[:-1])[0]]
    assert len(roots) == 2                      # longitudinal-pitch modes at 0.4398 and 0.4694 Hz
    table = ModeTable([Mode(frequency=r / (2 * math.pi), q=math.inf, s=1j * r, label="", element="", dof="")
                       for r in roots], 0.43, 0.48, model.name)
    names = ["l1", "m_tm", "d"]
    sens = mode_sensitivities(model, table, names)
    for name in names:
        x = model.parameter_values[name]
        fd = _fd(lambda v, name=name: np.array([refine(r * (1 - 2e-3), r * (1 + 2e-3), {name: v})
                                                for r in roots]) / (2 * math.pi), x)
        _check([m.df_dp[name] for m in sens], fd, [m.frequency for m in sens], x)


def test_degenerate_pair_moving_as_one():
    """The x and y pendulum modes of the symmetric 3-D double pendulum are degenerate: a symmetric
    parameter moves the pair as one, at the rate of the 1-D model's mode."""
    base = {"gamma_over_rho": 0.0}
    names = ["m1", "l1"]
    m3 = e2esus.load_model("double_pendulum_3d", params=base)
    pairs = m3.modes(0.1, 3, shapes=False)
    # each degenerate pair is one line of multiplicity 2 (merged on its error estimate, not on the last bits)
    assert [m.multiplicity for m in pairs] == [2, 2]
    s3 = mode_sensitivities(m3, pairs, names)
    m1 = e2esus.load_model("double_pendulum", params=base)
    s1 = mode_sensitivities(m1, m1.modes(0.1, 3, shapes=False), names)
    for k, m in enumerate(s3):
        assert m.degeneracy == 2 and m.reason == "" and not m.branches
        ref = s1[k]
        for n in names:
            assert m.df_dp[n] == pytest.approx(ref.df_dp[n], rel=1e-8)


# -- errors, output -----------------------------------------------------------------------------------------
def test_unknown_parameter():
    model = e2esus.load_model("double_pendulum")
    table = model.modes(0.1, 3, shapes=False)
    with pytest.raises(ParameterError, match="bogus"):
        mode_sensitivities(model, table, ["m1", "bogus"])


def test_tabulated_element_has_no_ds_derivative(tmp_path):
    from e2esus.elements.measured import tabulate_compliance

    orig = e2esus.load_model("double_pendulum")
    tabulate_compliance(orig, "wire2", np.logspace(-1, 1, 60), path=tmp_path / "wire2.csv")
    src = pathlib.Path(orig.source).read_text()
    start = src.index('[[elements]]\nname = "wire2"')
    end = src.index("[[elements]]", start + 5)
    src = src[:start] + ('[[elements]]\nname = "wire2"\ntype = "measured"\nfile = "wire2.csv"\n'
                         'ports = ["top", "bottom"]\nmass = "pi*wire_radius**2*wire_density*l2"\n\n') + src[end:]
    (tmp_path / "measured.toml").write_text(src)
    meas = e2esus.load_model(tmp_path / "measured.toml")
    fake = ModeTable([Mode(frequency=0.36, q=math.inf, s=2j * math.pi * 0.36, label="", element="", dof="")])
    with pytest.raises(BackendError, match="tabulated"):
        mode_sensitivities(meas, fake, ["m1"])


def test_json_and_format():
    model = e2esus.load_model("double_pendulum")
    sens = mode_sensitivities(model, model.modes(0.1, 3, shapes=False), "m1, l2")
    assert sens.names == ["m1", "l2"]
    data = json.loads(sens.to_json())
    assert data["parameters"] == {"m1": 142.0, "l2": 1.0}
    mode = data["modes"][0]
    assert mode["df_dp_hz_per_unit"]["l2"] == pytest.approx(sens[0].df_dp["l2"])
    assert mode["df_per_percent_hz"]["l2"] == pytest.approx(0.01 * sens[0].df_dp["l2"])
    text = sens.format()
    assert "df/dp [Hz/unit]" in text and "dQ/dp" in text and "l2" in text


def test_cli_sensitivity(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["modes", "double_pendulum", "--fmin", "0.1", "--fmax", "3", "--sensitivity", "m1,l2",
                 "--set", "m2=900", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "2 resonance(s)" in out and "mode sensitivities" in out and "df per +1% [Hz]" in out
    assert main(["modes", "double_pendulum", "--fmin", "0.1", "--fmax", "3", "--sensitivity", "l2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["modes"]) == 2 and len(data["sensitivity"]["modes"]) == 2
    assert data["sensitivity"]["modes"][0]["relative_df"]["l2"] == pytest.approx(-0.25, abs=1e-3)


def test_cli_unknown_sensitivity_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["modes", "double_pendulum", "--fmin", "0.1", "--fmax", "3", "--sensitivity", "m1,bogus"]) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and "--sensitivity" in lines[0] and "bogus" in lines[0]
    assert cap.out == ""
