"""Feedback loops closed inside the assembly, checked against independent models.

* closed-loop responses: against the double pendulum written separately in
  30-digit mpmath (``tests/dpref.py``, its own closed-loop equations), and
  against python-control's ``feedback`` applied pointwise to e2esus's own
  open-loop plant;
* closed-loop poles of the mode finder: against the zeros of the return
  difference ``1 - K P`` of the mpmath model (``mpmath.findroot``);
* numpy, CasADi VM and compiled backends on the closed loop;
* filters against ``scipy.signal.freqs_zpk``.
"""

import math

import control as ct
import mpmath
import numpy as np
import pytest
import scipy.signal
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dpref
from importlib.resources import files
from e2esus import load_model
from e2esus.control import Actuator, Control, Loop, Sensor, zpk
from e2esus.errors import ModelError

DAMPED = (files("e2esus") / "models" / "double_pendulum_damped.toml").read_text()

V = dict(dpref.DEFAULTS)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("ctl") / "dp_damped.toml"
    path.write_text(DAMPED)
    return load_model(str(path))


def K_ref(s):
    """The loop filter written out: -1000 * (s/2pi)/(1 + s/w)^2 normalised to |K(2 pi i)| = 1000, w = 2 pi 30."""
    w = 2 * mpmath.pi * 30
    wn = 2 * mpmath.pi
    norm = (wn / (2 * mpmath.pi)) / (1 + (wn / w) ** 2)
    return -1000 * (s / (2 * mpmath.pi)) / (1 + s / w) ** 2 / norm


F = np.geomspace(0.05, 400, 61)


def test_closed_loop_against_mpmath_model(model):
    H = model.frequency_response(F, ["mass1.x", "mass2.x"], ["top.x", "force1.x", "force2.x"], backend="numpy")
    worst = 0.0
    with mpmath.workdps(30):
        for k, f in enumerate(F):
            s = mpmath.mpc(0, 2 * mpmath.pi * f)
            R = dpref.closed_loop(s, V, K_ref)
            for i in range(2):
                for j in range(3):
                    ref = complex(R[i, j])
                    worst = max(worst, abs(H[k, i, j] - ref) / abs(ref))
    assert worst < 1e-10, worst


def test_closed_loop_equals_pointwise_feedback_of_open_plant(model):
    """H + H_u K (1 - H_yu K)^-1 H_y on the open-loop responses, and python-control's feedback on the SISO path."""
    outs = ["mass1.x", "mass2.x", "sensor.top_x"]
    ins = ["top.x", "force2.x", "actuator_noise.top_x"]
    P = model.frequency_response(F, outs, ins, backend="numpy", params=model.open_loop_params())
    Hcl = model.frequency_response(F, outs, ins, backend="numpy")
    with mpmath.workdps(20):
        Kv = np.array([complex(K_ref(mpmath.mpc(0, 2 * mpmath.pi * f))) for f in F])
    # generalised plant: z = P[:2, :2] w + P[:2, 2] u, y = P[2, :2] w + P[2, 2] u, u = K y
    Pzw, Pzu, Pyw, Pyu = P[:, :2, :2], P[:, :2, 2], P[:, 2, :2], P[:, 2, 2]
    ref = Pzw + (Pzu * (Kv / (1 - Pyu * Kv))[:, None])[:, :, None] * Pyw[:, None, :]
    got = Hcl[:, :2, :2]
    assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-10
    # the SISO path actuator -> sensor with python-control's FRD feedback: u = K y is negative feedback
    # through -K (FRD.feedback of python-control 0.10 ignores its `sign` argument, so it is not used)
    w = 2 * np.pi * F
    plant = ct.frd(Pyu, w)
    filt = ct.frd(-Kv, w)
    closed = ct.feedback(plant, filt)
    cl = np.squeeze(closed.frdata if hasattr(closed, "frdata") else closed.fresp)
    assert np.max(np.abs(Hcl[:, 2, 2] - cl) / np.abs(cl)) < 1e-10


@pytest.mark.parametrize("backend", ["casadi", "compiled"])
def test_backends_agree_on_closed_loop(model, backend):
    ref = model.frequency_response(F, backend="numpy")
    H = model.frequency_response(F, backend=backend)
    scale = np.max(np.abs(ref), axis=0, keepdims=True)
    assert np.max(np.abs(H - ref) / np.where(scale > 0, scale, 1)) < 1e-11


def test_closed_loop_poles_are_zeros_of_the_return_difference(model):
    table = model.modes(0.1, 400)
    assert len(table) == 8
    pend = [m for m in table if m.label.startswith("pendulum")]
    filt = [m for m in table if m.dof == "filter"]
    assert len(pend) == 2 and len(filt) == 2
    with mpmath.workdps(30):
        for m in pend + filt:
            guess = mpmath.mpc(m.s.real, m.s.imag) * (1 + mpmath.mpf("1e-4"))
            root = mpmath.findroot(lambda s: dpref.closed_loop_char(s, V, K_ref), guess)
            assert abs(complex(root) - m.s) / abs(m.s) < 1e-8, (m.label, m.s, complex(root))
            assert m.s.real < 0
    # the loop damps both pendulum modes; the open-loop Q are those of the plant's own loss
    plant = model.plant.modes(0.1, 400)
    for m in pend:
        assert m.q < 100 and m.open_q > 1e4
        assert min(abs(p.frequency - m.open_frequency) for p in plant) < 1e-9 * m.open_frequency


def test_gain_scan_does_not_rebuild(model):
    from e2esus.backends import compiled

    ev = model._evaluator("compiled", [0], [0])
    calls = []
    orig = compiled.selection_evaluator

    def counting(*a, **k):
        calls.append(1)
        return orig(*a, **k)

    compiled.selection_evaluator = counting
    try:
        out = [model.frequency_response([1.0, 2.0], ["mass1.x"], ["top.x"], params={"damp_gain": g})[0, 0, 0]
               for g in np.linspace(-2000, 0, 5)]
    finally:
        compiled.selection_evaluator = orig
    assert calls == [] and model._evaluator("compiled", [0], [0]) is ev
    # the open-loop end of the scan is the plant
    P = model.plant.frequency_response([1.0], ["mass1.x"], ["top.x"])[0, 0, 0]
    assert abs(out[-1] - P) < 1e-12 * abs(P)


def test_with_control_keeps_mechanics(model):
    new_loop = Loop("damp", "top_x", "top_x", zpk([0], [10], gain=-300.0, norm_hz=1.0, name="damp"))
    m2 = model.with_control(model.control.with_loop(new_loop))
    assert m2.mechanical_assembly is model.mechanical_assembly
    assert m2.parameter_values["damp_gain"] == -300.0 and "damp_pole1_hz" not in m2.parameter_values
    H = m2.frequency_response([1.0], ["sensor.top_x"], ["actuator_noise.top_x"], backend="numpy")[0, 0, 0]
    P = model.frequency_response([1.0], ["sensor.top_x"], ["actuator_noise.top_x"], backend="numpy",
                                 params=model.open_loop_params())[0, 0, 0]
    Kv = -300.0 * (1j) / (1 + 1j / 10) / (1 / math.sqrt(1 + 0.01))
    assert abs(H - P / (1 - Kv * P)) < 1e-10 * abs(H)


def test_python_control_filter(model):
    c = 50.0
    tf = ct.tf([-c, 0], [1 / (2 * np.pi * 40), 1])        # -c s / (1 + s/w)
    loop = Loop("damp", "top_x", "top_x", __import__("e2esus.control", fromlist=["Filter"]).Filter
                .from_transfer_function(tf, name="damp"))
    m2 = model.with_control(model.control.with_loop(loop))
    f = np.array([0.3, 3.0])
    H = m2.frequency_response(f, ["sensor.top_x"], ["actuator_noise.top_x"], backend="numpy")[:, 0, 0]
    P = model.frequency_response(f, ["sensor.top_x"], ["actuator_noise.top_x"], backend="numpy",
                                 params=model.open_loop_params())[:, 0, 0]
    Kv = np.squeeze(tf(2j * np.pi * f))
    assert np.max(np.abs(H - P / (1 - Kv * P)) / np.abs(H)) < 1e-10


roots = st.one_of(st.floats(0.05, 300.0),
                  st.tuples(st.floats(0.05, 300.0), st.floats(0.3, 50.0)))


@settings(max_examples=40, deadline=None)
@given(zs=st.lists(roots, max_size=3), ps=st.lists(roots, max_size=3), gain=st.floats(-1e4, 1e4),
       fn=st.floats(0.1, 100.0), f=st.floats(0.01, 1000.0))
def test_zpk_against_scipy(zs, ps, gain, fn, f):
    def s_roots(items):
        out = []
        for r in items:
            if isinstance(r, tuple):
                w, q = 2 * np.pi * r[0], r[1]
                out += list(np.roots([1 / w**2, 1 / (w * q), 1]))
            else:
                out.append(-2 * np.pi * r)
        return out

    flt = zpk(zs, ps, gain, norm_hz=fn, name="k")
    z, p = s_roots(zs), s_roots(ps)
    _, hn = scipy.signal.freqs_zpk(z, p, 1.0, worN=[2 * np.pi * fn])
    _, hf = scipy.signal.freqs_zpk(z, p, 1.0, worN=[2 * np.pi * f])
    ref = gain * hf[0] / abs(hn[0])
    got = complex(flt(f))
    assert abs(got - ref) <= 1e-11 * abs(ref) + 1e-300


@pytest.mark.parametrize("text,key", [
    ('[sensors]\ntop_x = { "mass9.x" = 1 }', "sensors.top_x.mass9.x"),
    ('[actuators]\ntop_x = { "mass1.x" = 1 }', "actuators.top_x.mass1.x"),
    ('[[loops]]\nname = "l"\nsensor = "nope"\nactuator = "top_x"\ngain = 1.0', "loops.l.sensor"),
    ('[[loops]]\nname = "l"\nsensor = "top_x"\nactuator = "top_x"\ngain = 1.0\npoles = [-3.0]', "loops.l.poles[0]"),
    ('[[loops]]\nname = "l"\nsensor = "top_x"\nactuator = "top_x"\ngain = 1.0\npoles = [{f = 3.0}]',
     "loops.l.poles[0]"),
    ('[[loops]]\nname = "l"\nsensor = "top_x"\nactuator = "top_x"\ngain = 1.0\nwhat = 2', "loops.l.what"),
])
def test_bad_loop_tables(tmp_path, text, key):
    base = ('[model]\nextends = "double_pendulum"\n[sensors]\ntop_x = { "mass1.x" = 1 }\n'
            '[actuators]\ntop_x = { "force1.x" = 1 }\n')
    if text.startswith("[sensors]"):
        base = base.replace('[sensors]\ntop_x = { "mass1.x" = 1 }\n', "")
    if text.startswith("[actuators]"):
        base = base.replace('[actuators]\ntop_x = { "force1.x" = 1 }\n', "")
    p = tmp_path / "bad.toml"
    p.write_text(base + text + "\n")
    with pytest.raises(ModelError) as exc:
        load_model(str(p))
    assert exc.value.key == key and "\n" not in str(exc.value)


def test_control_from_python(model):
    plant = model.plant
    ctl = Control({"s": Sensor("s", {"mass1.x": 1, "top.x": -1})}, {"a": Actuator("a", {"force1.x": 1})},
                  {"v": Loop("v", "s", "a", zpk([0], [30, 30], -1000.0, norm_hz=1.0, name="v"))})
    m2 = plant.with_control(ctl)
    a = m2.frequency_response(F, ["mass2.x"], ["top.x"], backend="numpy")
    b = model.frequency_response(F, ["mass2.x"], ["top.x"], backend="numpy")
    assert np.max(np.abs(a - b) / np.abs(b)) < 1e-13
    assert sp.Symbol("v_gain", real=True) in m2.assembly.parameters


def test_margins_against_python_control():
    from e2esus.analysis.loops import margins

    L = ct.tf([40.0], [1.0, 6.0, 11.0, 6.0]) * ct.tf([1.0, 0.5], [1.0, 0.0])
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(L, returnall=False)

    def fun(f):
        return np.squeeze(L(2j * np.pi * np.asarray(f)))

    m = margins(fun, np.geomspace(1e-3, 100, 400))
    assert len(m["ugf"]) == 1 and abs(m["ugf"][0] - wgc / (2 * np.pi)) < 1e-9 * m["ugf"][0]
    assert abs(m["phase_margins"][0] - pm) < 1e-7
    assert len(m["phase_crossovers"]) == 1 and abs(m["phase_crossovers"][0] - wpc / (2 * np.pi)) < 1e-9
    assert abs(m["gain_margins"][0] - 20 * np.log10(gm)) < 1e-7


def test_loop_gain_and_return_difference_against_mpmath(model):
    from e2esus.analysis.loops import loop_reports, open_loop_gain, return_difference

    f = np.array([0.2, 0.5, 1.0, 3.0, 30.0])
    G = open_loop_gain(model, "damp", f, backend="numpy")
    D = return_difference(model, f, backend="numpy")
    with mpmath.workdps(30):
        for k, fk in enumerate(f):
            s = mpmath.mpc(0, 2 * mpmath.pi * fk)
            ref = complex(-K_ref(s) * dpref.plant(s, V)[0, 1])
            assert abs(G[k] - ref) < 1e-10 * abs(ref)
            assert abs(D[k] - (1 + ref)) < 1e-10 * abs(1 + ref)
    rep = loop_reports(model, 0.05, 100, 800)[0]
    assert len(rep.ugf) == 4                      # twice around each pendulum resonance
    for u in rep.ugf:
        assert abs(abs(open_loop_gain(model, "damp", [u], backend="numpy")[0]) - 1) < 1e-9
    assert all(0 < p <= 180 for p in rep.phase_margins)
    # one phase crossover, near the two 30 Hz poles: G real and negative there in the mpmath model
    assert len(rep.phase_crossovers) == 1 and abs(rep.phase_crossovers[0] - 30.0) < 0.1
    with mpmath.workdps(30):
        s = mpmath.mpc(0, 2 * mpmath.pi * rep.phase_crossovers[0])
        ref = complex(-K_ref(s) * dpref.plant(s, V)[0, 1])
    assert ref.real < 0 and abs(ref.imag) < 1e-9 * abs(ref)
    assert abs(rep.gain_margins[0] + 20 * np.log10(abs(ref))) < 1e-8


def test_closed_loop_statespace(model):
    from e2esus.analysis.loops import closed_loop_statespace

    outs, ins = ["mass2.x", "sensor.top_x"], ["top.x", "sensor_noise.top_x"]
    ss, fit = closed_loop_statespace(model, 0.05, 50.0, outs, ins, tol=1e-6, points=600)
    f = np.geomspace(0.05, 50.0, 97)
    exact = model.frequency_response(f, outs, ins, backend="numpy")
    got = np.moveaxis(np.asarray(ss(2j * np.pi * f)), -1, 0)
    assert np.max(np.abs(got - exact) / np.abs(exact)) < 3e-6
    # minimal: in the band, two states per pendulum mode and one per filter pole, at the mode finder's
    # poles (the rest, above the band, stand for the violin modes' tail)
    p = np.sort_complex(ss.poles())
    inband = p[np.abs(p) < 2 * np.pi * 50.0]
    assert len(inband) == 6 and ss.nstates <= 12
    table = model.modes(0.05, 50.0)
    for m in table:
        # resonances are pinned by the fit to 1e-11 (measured 3e-12, 4e-11); the filter's real poles, broad
        # features of Q = 1/2 that a 1e-6 response error hardly constrains, to 1e-4 (measured 5e-5, 1.1e-4)
        tol = 1e-9 if m.dof != "filter" else 3e-4
        assert np.min(np.abs(p - m.s)) < tol * abs(m.s), (m.label, m.s)


def _cli(args, cwd):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "e2esus.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_cli_loops_and_modes(tmp_path):
    import json

    (tmp_path / "dp.toml").write_text(DAMPED)
    r = _cli(["loops", "dp.toml", "--out", "out", "--fmin", "0.05", "--fmax", "100", "--points", "400"], tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "out" / "double_pendulum_damped_loops.json").read_text())
    assert data["loops"][0]["loop"] == "damp" and len(data["loops"][0]["ugf_hz"]) == 4
    assert {"double_pendulum_damped_loop_gains.png", "double_pendulum_damped_closed_vs_open.png",
            "double_pendulum_damped_loop_gains.csv"} <= \
        set(p.name for p in (tmp_path / "out").iterdir())
    r = _cli(["modes", "dp.toml", "--fmax", "100", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "open Q" in r.stdout and "phase margin" in r.stdout and "closed loop stable" in r.stdout
    # a model without loops, a bad pair: one line, exit 2, nothing written
    r = _cli(["loops", "double_pendulum", "--out", "none"], tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no loops" in r.stderr
    r = _cli(["loops", "dp.toml", "--out", "bad", "--pair", "nothing:mass1.x", "--points", "50"], tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--pair" in r.stderr
    assert not (tmp_path / "bad").exists() or not list((tmp_path / "bad").iterdir())


def test_margins_bracket_both_flanks_of_a_sharp_resonance():
    """A velocity damper on one resonance of Q 1e5: a 40-point grid steps over its 1e-5-wide peak."""
    from e2esus.analysis.loops import margins

    w0, q, c = 2 * np.pi * 1.0, 1e5, 0.05

    def G(f):
        s = 2j * np.pi * np.asarray(f)
        return c * s / (s**2 + w0 / q * s + w0**2) * w0       # -K P with K = -c s, P = w0/(s^2 + ...)

    m = margins(G, np.geomspace(0.1, 10.0, 40))
    # |G| = 1 where c w0 w = |w0^2 - w^2 + i w0 w/q|: w^2 -+ c w0 w - w0^2 = 0 (the 1/q term is negligible)
    ref = sorted(((np.sqrt(c**2 * w0**2 + 4 * w0**2) + sg * c * w0) / 2) / (2 * np.pi) for sg in (-1, 1))
    assert len(m["ugf"]) == 2
    assert np.allclose(m["ugf"], ref, rtol=1e-8)
    assert all(abs(p - 90.0) < 2.0 for p in m["phase_margins"])


def test_loop_reports_with_the_plant_resonances(model):
    """A 20-point grid misses the lossless-like peaks; the plant's mode frequencies bring their crossings back."""
    from e2esus.analysis.loops import loop_reports

    coarse = loop_reports(model, 0.05, 100, 20)[0]
    table = model.modes(0.05, 100)
    helped = loop_reports(model, 0.05, 100, 20, resonances=[m.open_frequency for m in table])[0]
    fine = loop_reports(model, 0.05, 100, 800)[0]
    assert len(helped.ugf) == len(fine.ugf) == 4 and len(coarse.ugf) <= 4
    assert np.allclose(helped.ugf, fine.ugf, rtol=1e-10)
