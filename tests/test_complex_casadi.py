"""Complex-pair arithmetic over CasADi and the sympy translator, against mpmath."""

import math

import casadi as ca
import mpmath
import pytest
import sympy as sp

from e2esus.assembly import Assembly
from e2esus.backends import casadi_complex as cc
from e2esus.backends.compiled import build_point_function
from e2esus.backends.translate import Translator
from e2esus.errors import BackendError, ModelError


@pytest.fixture(autouse=True)
def _forty_digits():
    """The mpmath references of this module at 40 digits, without changing the global precision."""
    with mpmath.workdps(40):
        yield


def _unary(fn):
    """A CasADi function (zr, zi) -> (wr, wi) of one complex function."""
    zr, zi = ca.SX.sym("zr"), ca.SX.sym("zi")
    w = fn(cc.CSX(zr, zi))
    return ca.Function("u", [zr, zi], [w.re, w.im])


def _binary(fn):
    ar, ai, br, bi = (ca.SX.sym(n) for n in ("ar", "ai", "br", "bi"))
    w = fn(cc.CSX(ar, ai), cc.CSX(br, bi))
    return ca.Function("b", [ar, ai, br, bi], [w.re, w.im])


def _eval(F, *zs):
    args = []
    for z in zs:
        args += [z.real, z.imag]
    re, im = F(*args)
    return complex(float(re), float(im))


def _relerr(got, ref):
    ref = mpmath.mpc(ref)
    if abs(ref) < 2.3e-308:  # below the normal double range: expect an underflow to ~0
        return 0.0 if abs(got) < 1e-300 else 1.0
    return float(abs(mpmath.mpc(got) - ref) / abs(ref))


HARD_SMALL = [1e-9 + 3e-10j, 2e-17 - 1e-16j, 1e-300 + 1e-300j, 3e-5j, -4e-8 + 1e-12j, 1e-3 + 2e-3j]
HARD_LARGE = [800.0 + 3.0j, -750.0 + 0.4j, 40.0 - 1e5j, 1e4 + 1e4j, -2e3 - 7.0j]
MODERATE = [0.3 + 0.7j, -1.2 + 2.5j, 2.0 - 0.1j, 0.5 + math.pi / 2 * 1j, 1.0 + 1e-9j]


@pytest.mark.parametrize("name,mp_fn,points", [
    ("coth", mpmath.coth, HARD_SMALL + HARD_LARGE + MODERATE),
    ("csch", mpmath.csch, HARD_SMALL + HARD_LARGE + MODERATE),
    ("tanh", mpmath.tanh, HARD_SMALL + HARD_LARGE + MODERATE),
    ("sech", mpmath.sech, HARD_SMALL + HARD_LARGE + MODERATE),
    ("sinh", mpmath.sinh, HARD_SMALL + MODERATE + [300.0 + 2.0j, -700.0 + 1.0j]),
    ("cosh", mpmath.cosh, HARD_SMALL + MODERATE + [300.0 + 2.0j, -700.0 + 1.0j]),
    ("exp", mpmath.exp, MODERATE + [-700.0 + 3.0j, 1e-300 + 0j]),
    ("expm1", mpmath.expm1, HARD_SMALL[:2] + HARD_SMALL[3:] + MODERATE + [-3.0 + 1e-8j]),
    ("sin", mpmath.sin, HARD_SMALL + MODERATE + [3.0 + 300.0j]),
    ("cos", mpmath.cos, HARD_SMALL + MODERATE + [3.0 - 300.0j]),
    ("tan", mpmath.tan, HARD_SMALL + MODERATE + [3.0 + 300.0j]),
])
def test_functions_against_mpmath(name, mp_fn, points):
    F = _unary(getattr(cc, name))
    for z in points:
        got = _eval(F, z)
        ref = mp_fn(mpmath.mpc(z))
        assert _relerr(got, ref) < 4e-15, (name, z, got, complex(ref))


@pytest.mark.parametrize("z", [
    -1.0 + 1e-300j, -1.0 - 1e-300j, -4.0 + 0j, 1e-20 - 1.0j, -1e10 + 1e-6j, 2.0 + 0j,
    # a damped wire at 2 kHz: s'^2 ~ -w^2 + i (gamma/rho) w
    -(2 * math.pi * 2000) ** 2 + 1j * 0.1 * 2 * math.pi * 2000,
    -(2 * math.pi * 0.1) ** 2 + 1j * 0.1 * 2 * math.pi * 0.1,
    1e300 + 1e300j, 1e-300 + 1e-300j, 3.0 - 4.0j,
])
def test_sqrt_principal_branch_and_accuracy(z):
    F = _unary(cc.sqrt)
    got = _eval(F, z)
    ref = mpmath.sqrt(mpmath.mpc(z))
    # normwise and also componentwise (the small component is the delicate one)
    assert _relerr(got, ref) < 3e-16
    for part_got, part_ref in ((got.real, ref.real), (got.imag, ref.imag)):
        if part_ref != 0:
            assert abs(part_got - float(part_ref)) <= 4e-16 * abs(float(part_ref)) + 1e-320
    assert got.real >= 0


def test_naive_sqrt_would_fail_here():
    """Sanity check of the test above: the textbook formula loses digits at this point."""
    z = complex(-(2 * math.pi * 2000) ** 2, 0.1 * 2 * math.pi * 2000)
    naive_re = math.sqrt((abs(z) + z.real) / 2)
    ref = mpmath.sqrt(mpmath.mpc(z)).real
    assert abs(naive_re - float(ref)) / float(ref) > 1e-10
    got = _eval(_unary(cc.sqrt), z)
    assert abs(got.real - float(ref)) / float(ref) < 4e-16


def test_sqrt_of_structurally_real_argument():
    x = ca.SX.sym("x")
    w = cc.sqrt(cc.CSX(x, 0.0))
    F = ca.Function("r", [x], [w.re, w.im])
    assert [float(v) for v in F(-9.0)] == [0.0, 3.0]
    assert [float(v) for v in F(16.0)] == [4.0, 0.0]


@pytest.mark.parametrize("a,b", [
    (1 + 2j, 3 - 4j), (1e300 + 1e300j, 1e300 + 1e300j), (1 + 1j, 1e-300 + 1e-300j),
    (2.0 + 0j, 1e-160 + 1e-160j), (1e-200 + 1e-200j, 1e200 - 1e100j), (3 + 0j, 0 + 2j),
    (5 - 1j, 1e-3 + 1e3j),
])
def test_division_without_overflow(a, b):
    F = _binary(cc.div)
    got = _eval(F, a, b)
    ref = mpmath.mpc(a) / mpmath.mpc(b)
    assert _relerr(got, ref) < 4e-16 * 4


@pytest.mark.parametrize("b", [3 - 4j, 1e300 + 1e299j, 1e-300 - 1e-299j, 1e-3 + 1e3j, -2.5 + 0.1j])
def test_reciprocal(b):
    F = _unary(cc.recip)
    assert _relerr(_eval(F, b), 1 / mpmath.mpc(b)) < 1e-15


@pytest.mark.parametrize("n", [-3, -1, 0, 1, 2, 5, 8])
def test_integer_powers(n):
    F = _unary(lambda z: cc.pow_int(z, n))
    z = 0.7 - 1.3j
    assert _relerr(_eval(F, z), mpmath.mpc(z) ** n) < 2e-15


@pytest.mark.parametrize("z", [-1.0 + 1e-20j, -1.0 - 1e-20j, 1e-300 + 0.5j, 2.0 - 3.0j])
def test_log_principal_branch(z):
    got = _eval(_unary(cc.log), z)
    ref = mpmath.log(mpmath.mpc(z))
    assert abs(got - complex(ref)) <= 4e-16 * abs(complex(ref)) + 1e-300


def test_real_power():
    got = _eval(_unary(lambda z: cc.pow_real(z, 1.0 / 3.0)), -8.0 + 1e-3j)
    assert _relerr(got, mpmath.mpc(-8.0, 1e-3) ** (mpmath.mpf(1) / 3)) < 1e-15


# -- translator ----------------------------------------------------------------
S = sp.Symbol("s")
A, B = sp.symbols("a b", positive=True)
C = sp.Symbol("c", real=True)  # sign unknown


def _translate(expr, params, f, values):
    fs, ps = ca.SX.sym("f"), ca.SX.sym("p", len(params))
    tr = Translator(S, params, fs, ps, hoist=True)
    z = tr(expr)
    prep = ca.Function("prep", [ps], [ca.vertcat(*tr.hoisted_values)] if tr.hoisted_values else [ca.SX(0, 1)])
    csym = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    F = ca.Function("t", [fs, csym], [z.re, z.im])
    re, im = F(f, prep(values))
    return complex(float(re), float(im))


def _mp_value(expr, params, f, values):
    sub = {S: 2j * mpmath.pi * mpmath.mpf(f)}
    sub.update({p: mpmath.mpf(v) for p, v in zip(params, values)})
    fn = sp.lambdify([S, *params], expr, modules="mpmath")
    return fn(sub[S], *[sub[p] for p in params])


@pytest.mark.parametrize("expr", [
    S**2 + A * S + 3,
    S**2 * sp.coth(sp.sqrt(A * S + S**2) * B) / (B * sp.sqrt(A * S + S**2)),
    S**2 * sp.csch(sp.sqrt(A * S + S**2) * B) / (B * sp.sqrt(A * S + S**2)),
    sp.sinh(S / 7) + sp.cosh(S * B / 5) - sp.tanh(A * S) + sp.sech(S / 3),
    sp.exp(-S / 10) * sp.log(A + S) + sp.sin(S / 9) - sp.cos(S * C) + sp.tan(S / 11),
    sp.Rational(3, 7) * sp.pi * sp.E * sp.I * S + sp.Float(2.5) / S**3,
    (A * S + 1) ** sp.Rational(3, 2) + (S + B) ** sp.Rational(-1, 2) + sp.sqrt(C),
    A ** sp.Rational(1, 3) * (S + 1) ** sp.Rational(1, 3) + (S + A) ** 0.25,
    sp.Pow(S + A, B) + 1 / (A * B * S),
    sp.Abs(C) * S + sp.Abs(S + A) + sp.re(S + C) * sp.im(S * B) + sp.conjugate(S) * A,
])
def test_translator_node_types(expr):
    params = [A, B, C]
    values = [0.3, 1.7, -0.4]
    for f in (0.01, 0.37, 2.0):
        got = _translate(expr, params, f, values)
        ref = _mp_value(expr, params, f, values)
        assert _relerr(got, ref) < 1e-14, (expr, f, got, complex(ref))


def test_translator_names_unsupported_node():
    with pytest.raises(BackendError, match="besselj"):
        _translate(sp.besselj(0, S * A), [A], 1.0, [1.0])


def test_translator_names_undeclared_symbol():
    D = sp.Symbol("undeclared_D")
    with pytest.raises(ModelError, match="undeclared_D") as info:
        _translate(S * D + A, [A], 1.0, [1.0])
    assert info.value.key == "parameters"
    asm = Assembly(T=sp.Matrix([[S * D]]), A=sp.Matrix([[A]]), C_R=sp.Matrix([[1]]), C_X=sp.Matrix([[0]]), s=S,
                   parameters=(A,), unknowns=("r",), inputs=("u",), outputs=("y",))
    with pytest.raises(ModelError, match="undeclared_D") as info:
        asm.check_symbols(source="m.toml")
    assert info.value.key == "parameters" and "m.toml" in str(info.value)
    with pytest.raises(ModelError, match="undeclared_D"):     # the backends check before translating
        build_point_function(asm, source="m.toml")


def test_translator_shares_subexpressions():
    """A wire's s' and its exponential appear once in the generated code."""
    sq = sp.sqrt(A * S + S**2)
    exprs = [S**2 * sp.coth(B * sq) / sq, S**2 * sp.csch(B * sq) / sq]
    fs, ps = ca.SX.sym("f"), ca.SX.sym("p", 2)
    tr = Translator(S, [A, B], fs, ps, hoist=True)
    outs = []
    for e in exprs:
        z = tr(e)
        outs += [z.re, z.im]
    F = ca.Function("w", [fs, ca.vertcat(*tr.hoisted_symbols)], outs)
    ops = [F.instruction_id(k) for k in range(F.n_instructions())]
    assert ops.count(ca.OP_EXPM1) == 1
    assert ops.count(ca.OP_SIN) == 1 and ops.count(ca.OP_COS) == 1
    assert ops.count(ca.OP_SQRT) == 1


@pytest.mark.parametrize("b,flag", [
    (3 - 4j, 0), (1e150 + 1e150j, 0), (1e-150 - 1e-151j, 0), (2.5e-7 + 1e3j, 0),
    (1e160 + 1j, 1), (1e-160 + 1e-161j, 1), (1e300 - 1e300j, 1),
])
def test_fast_reciprocal_accuracy_and_range_flag(b, flag):
    zr, zi = ca.SX.sym("zr"), ca.SX.sym("zi")
    w, bad = cc.recip_fast(cc.CSX(zr, zi))
    F = ca.Function("r", [zr, zi], [w.re, w.im, bad])
    re, im, got_flag = (float(v) for v in F(b.real, b.imag))
    assert got_flag == flag
    if not flag:
        assert _relerr(complex(re, im), 1 / mpmath.mpc(b)) < 1e-15


def test_translator_collects_range_flags():
    fs, ps = ca.SX.sym("f"), ca.SX.sym("p", 1)
    flags = []
    tr = Translator(S, [A], fs, ps, hoist=True, flags=flags)
    z = tr(sp.coth(A * sp.sqrt(S)) / sp.sqrt(S + A))
    assert len(flags) >= 2          # 1/q of coth and the complex denominator
    F = ca.Function("t", [fs, ca.vertcat(*tr.hoisted_symbols)], [z.re, z.im, sum(flags[1:], flags[0])])
    exact = mpmath.coth(mpmath.mpf(0.3) * mpmath.sqrt(2j * mpmath.pi * 5)) / mpmath.sqrt(2j * mpmath.pi * 5 + 0.3)
    c = ca.Function("prep", [ps], [ca.vertcat(*tr.hoisted_values)])(0.3)
    re, im, bad = (float(v) for v in F(5.0, c))
    assert bad == 0 and _relerr(complex(re, im), exact) < 1e-14
