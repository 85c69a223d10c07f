"""Closed forms (e2esus.closedform): exact numbers, no longer than the raw solution, reproducing the sweeps.

The numeric closed forms are checked against the numpy and compiled
backends (independent code: conditioned matrices, LU in floating point) and
against a 40-digit evaluation of the exact unsimplified solution.
"""

import pathlib
import random

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus
from e2esus.closedform import closed_form, exact_value, tidy
from e2esus.errors import ChannelError


def numeric_closed_form(model, output, input, **kw):
    """The numeric closed form under test.

    The one place to change when ``Model.transfer_function`` calls
    :func:`closed_form` itself (then: ``model.transfer_function(output, input, **kw)``).
    """
    if "max_tidy_reactions" in kw:
        return closed_form(model.assembly, output, input, values=model._aux.all_values(model.parameter_values), **kw)
    return model.transfer_function(output, input, **kw)


# (model file, output, input, gamma_over_rho override): the undamped cases are the
# ones where today's closed form shows sqrt(s**2)
CASES = [
    ("triple_pendulum.toml", "mass3.x", "top.x", None),
    ("triple_pendulum.toml", "mass3.x", "top.x", 0.0),
    ("triple_pendulum.toml", "mass3.x", "force3.x", None),
    ("double_pendulum.toml", "mass2.x", "top.x", None),
    ("double_pendulum.toml", "mass2.x", "top.x", 0.0),
    ("double_pendulum.toml", "mass1.x", "force1.x", None),
]
IDS = [f"{c[0].split('_')[0]}-{c[1]}-{c[2]}" + ("-undamped" if c[3] == 0 else "") for c in CASES]
F = np.logspace(-1, 3, 50)
MODELS = pathlib.Path(__file__).resolve().parents[1] / "models"


def _model(models_dir, name, gamma):
    m = e2esus.load_model(models_dir / name)
    return m if gamma is None else m.with_params(gamma_over_rho=gamma)


@pytest.fixture(scope="module")
def forms():
    """``{case: (model, tidied, raw)}``, each closed form computed once."""
    out = {}
    for case in CASES:
        name, o, i, gamma = case
        m = _model(MODELS, name, gamma)
        out[case] = (m, numeric_closed_form(m, o, i), numeric_closed_form(m, o, i, simplify=False))
    return out


@pytest.fixture(scope="module")
def mode_frequencies():
    """Resonance frequencies (Hz) of every case's model up to 1.2 kHz (a mode just above 1 kHz counts)."""
    cache = {}

    def get(model):
        key = (model.name, tuple(sorted(model.parameter_values.items())))
        if key not in cache:
            cache[key] = np.array([md.frequency for md in model.modes(0.1, 1200.0, shapes=False)])
        return cache[key]

    return get


def _printed(model, expr):
    """The closed form as printed and read back (what a user pastes elsewhere)."""
    s = model.assembly.s
    return sp.sympify(sp.sstr(expr), locals={"s": s})


def _evaluate(model, expr, f):
    fn = sp.lambdify(model.assembly.s, expr, "numpy")
    return np.asarray(fn(2j * np.pi * np.asarray(f)), dtype=complex) * np.ones(len(f))


def _far_from_modes(f, modes, distance):
    return np.min(np.abs(f[:, None] / modes[None, :] - 1), axis=1) > distance


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_tidied_form_is_not_longer_than_the_raw_solution(forms, case):
    _, tidied, raw = forms[case]
    assert len(sp.sstr(tidied)) <= len(sp.sstr(raw))
    # the tidy was kept here: one fraction in sinh/cosh/tanh, no coth/csch of the raw stamps
    assert not tidied.has(sp.coth, sp.csch)
    assert len(sp.sstr(tidied)) < 0.8 * len(sp.sstr(raw))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_no_spurious_near_zero_terms(forms, case):
    """Every term of the expanded numerator and denominator matters somewhere in 0.1 Hz - 1 kHz.

    A coefficient that should be exactly zero but carries float round-off
    (``-9.3e-10 s^4``) is below 1e-9 of the sum of the terms' magnitudes at
    every frequency.
    """
    model, tidied, _ = forms[case]
    s = model.assembly.s
    f = np.logspace(-1, 3, 40)
    for part in tidied.as_numer_denom():
        terms = sp.Add.make_args(sp.expand(part))
        mags = np.array([np.abs(_evaluate(model, t, f)) for t in terms])
        share = (mags / mags.sum(axis=0)).max(axis=1)
        worst = int(np.argmin(share))
        assert share[worst] > 1e-9, f"term {terms[worst]} is at most {share[worst]:.1e} of the sum"
    assert s in tidied.free_symbols


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_no_sqrt_of_s_squared(forms, case):
    model, tidied, raw = forms[case]
    s = model.assembly.s
    for expr in (tidied, raw):
        assert not expr.has(sp.Abs, sp.sign)
        for p in expr.atoms(sp.Pow):
            if p.exp.is_Rational and not p.exp.is_Integer:
                assert p.base.as_powers_dict().get(s, 0) < 2, f"{p} in the closed form"


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_numbers_are_evaluated(forms, case):
    """No ``pi``, no ``sqrt(0.000351*pi + 13.0)``: every numeric sub-expression is one Float."""
    _, tidied, raw = forms[case]
    for expr in (tidied, raw):
        assert not expr.atoms(sp.NumberSymbol)
        assert not [p for p in expr.atoms(sp.Pow) if p.base.is_number]
        assert not [g for g in expr.atoms(sp.Function) if g.is_number]
        assert not [r for r in expr.atoms(sp.Rational) if not r.is_Integer and r not in {sp.S.Half, -sp.S.Half}]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_printed_form_reproduces_the_backends(forms, mode_frequencies, case):
    """The printed closed form equals the numpy and compiled sweeps to 1e-13 away from the resonances.

    Within a few per cent of a resonance the backends themselves lose digits
    (up to 7e-13 at 1 % here); the next test shows the closed form does not.
    """
    model, tidied, _ = forms[case]
    _, o, i, _ = case
    far = _far_from_modes(F, mode_frequencies(model), 0.05)
    assert far.sum() >= 25
    f = F[far]
    got = _evaluate(model, _printed(model, tidied), f)
    for backend in ("numpy", "compiled"):
        ref = model.frequency_response(f, outputs=[o], inputs=[i], backend=backend)[:, 0, 0]
        err = np.abs(got - ref) / np.abs(ref)
        assert err.max() < 1e-13, (backend, f[np.argmax(err)], err.max())


@pytest.mark.parametrize("case", [c for c in CASES if c[0].startswith("triple")], ids=[
    i for c, i in zip(CASES, IDS) if c[0].startswith("triple")])
def test_printed_form_is_exact_to_working_precision(forms, mode_frequencies, case):
    """Against the exact unsimplified solution in 40 digits: 1e-13 down to 1 % from a resonance."""
    model, tidied, _ = forms[case]
    _, o, i, _ = case
    asm = model.assembly
    s = asm.s
    sub = {k: sp.Rational(repr(float(v))) for k, v in model._aux.all_values(model.parameter_values).items()}
    oi, ii = asm.outputs.index(o), asm.inputs.index(i)
    T, A, CR = asm.T.xreplace(sub), asm.A[:, ii].xreplace(sub), asm.C_R[oi, :].xreplace(sub)
    exact = (CR * T.LUsolve(A))[0, 0] + asm.C_X[oi, ii].xreplace(sub)
    fn = sp.lambdify(s, exact, "mpmath")
    f = F[_far_from_modes(F, mode_frequencies(model), 0.01)]
    with mpmath.workdps(40):
        ref = np.array([complex(fn(mpmath.mpc(0, 2 * mpmath.pi * mpmath.mpf(float(fi))))) for fi in f])
    got = _evaluate(model, _printed(model, tidied), f)
    err = np.abs(got - ref) / np.abs(ref)
    assert err.max() < 1e-13, (f[np.argmax(err)], err.max())


def test_exact_numbers_from_floats():
    assert exact_value(0.00175) == sp.Rational(7, 4000)
    assert exact_value(9.81) == sp.Rational(981, 100)
    assert exact_value(3) == 3 and exact_value(sp.pi) is sp.pi


def test_raw_solution_of_a_large_system(models_dir):
    """Beyond ``max_tidy_reactions`` the raw solution is returned, numbers evaluated, and it is right."""
    model = e2esus.load_model(models_dir / "double_pendulum.toml")
    raw = numeric_closed_form(model, "mass2.x", "force1.x", max_tidy_reactions=2)
    assert raw.has(sp.coth) and not raw.atoms(sp.NumberSymbol)
    f = np.array([0.2, 3.0, 40.0, 300.0])
    ref = model.frequency_response(f, outputs=["mass2.x"], inputs=["force1.x"], backend="numpy")[:, 0, 0]
    assert np.allclose(_evaluate(model, raw, f), ref, rtol=1e-10, atol=0)


# -- symbolic closed forms ---------------------------------------------------------

@pytest.fixture(scope="module")
def pendulum():
    return e2esus.load_model(MODELS / "simple_pendulum.toml")


@pytest.mark.parametrize("inp", ["top.x", "force1.x"])
def test_symbolic_closed_form_equals_the_numeric_one(pendulum, inp):
    """Symbols kept, then random values substituted: the numeric closed form for those values (30 digits)."""
    asm = pendulum.assembly
    s = asm.s
    sym = closed_form(asm, "mass1.x", inp)
    assert sym.free_symbols <= set(asm.parameters) | {s}
    assert len(sp.sstr(sym)) <= len(sp.sstr(closed_form(asm, "mass1.x", inp, simplify=False)))
    rng = random.Random(3)
    names = ["mass", "length", "wire_radius", "wire_density", "gamma_over_rho", "g"]
    for _ in range(3):
        vals = {"mass": rng.uniform(1, 500), "length": rng.uniform(0.2, 3), "wire_radius": rng.uniform(1e-4, 3e-3),
                "wire_density": rng.uniform(2e3, 9e3), "gamma_over_rho": rng.uniform(0.1, 3), "g": rng.uniform(1, 20)}
        values = {pendulum.symbols[n]: vals[n] for n in names}
        num = closed_form(asm, "mass1.x", inp, values=values)
        point = complex(rng.uniform(-2, 2), rng.uniform(-3000, 3000))
        sub = {pendulum.symbols[n]: sp.Float(vals[n], 30) for n in names}
        sub[s] = sp.Float(point.real, 30) + sp.I * sp.Float(point.imag, 30)
        want = complex(sym.evalf(30, subs=sub))
        got = complex(num.evalf(30, subs={s: sub[s]}))
        assert abs(got - want) <= 1e-13 * abs(want)


def test_tidy_is_an_identity(pendulum):
    asm = pendulum.assembly
    raw = closed_form(asm, "mass1.x", "top.x", simplify=False)
    tidied = tidy(raw)
    assert tidied.has(sp.sinh) and not tidied.has(sp.coth)
    sub = {x: sp.Rational(k + 2, 3) for k, x in enumerate(sorted(raw.free_symbols - {asm.s}, key=str))}
    sub[asm.s] = sp.Rational(1, 7) + 5 * sp.I
    a, b = complex(raw.evalf(30, subs=sub)), complex(tidied.evalf(30, subs=sub))
    assert abs(a - b) <= 1e-25 * abs(a)


def test_unknown_channel_and_missing_values(pendulum):
    asm = pendulum.assembly
    with pytest.raises(ChannelError):
        closed_form(asm, "mass9.x", "top.x")
    with pytest.raises(ChannelError):
        closed_form(asm, "mass1.x", "force9.x")
    values = pendulum._aux.all_values(pendulum.parameter_values)
    values.pop(pendulum.symbols["g"])
    with pytest.raises(ValueError, match="g"):
        closed_form(asm, "mass1.x", "top.x", values=values)
