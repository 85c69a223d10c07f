"""Compiled and VM CasADi evaluators against numpy and 30-digit mpmath references.

Accuracy is normwise per frequency, ``||H - H_ref|| / ||H_ref||`` over all
channel pairs.  Near the lowest frequencies the chains are ill-conditioned
in double precision (see ``benchmarks/RESULTS.md``): every wire's two
compliances ``coth(s'l)/(T s')`` and ``csch(s'l)/(T s')`` agree to a relative
``(s'l)^2/2`` (about 1e-7 at 0.1 Hz) and the pendulum dynamics live in their
difference, so merely rounding the entries of ``T`` to double already
perturbs ``H`` by up to 1e-11.  The mpmath test measures that floor at every
sample point and checks the evaluator against it.
"""

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy as sp

import e2esus
from e2esus.backends import compiled as compiled_mod
from e2esus.backends.compiled import build_evaluator
from e2esus.errors import ChannelError, ParameterError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from chainmodels import chain_assembly, chain_values  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
needs_cc = [pytest.mark.compiler,
            pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")]
GRID = np.logspace(-1, np.log10(2000.0), 400)


def _modules():
    return [{"coth": lambda z: 1 / np.tanh(z), "csch": lambda z: 1 / np.sinh(z),
             "sech": lambda z: 1 / np.cosh(z)}, "numpy"]


def numpy_reference(asm, f, values, cols=None):
    """Plain numpy: ``C_R @ solve(T, A) + C_X`` per frequency, entries by lambdify."""
    cols = list(range(asm.A.cols)) if cols is None else cols
    args = [asm.s, *asm.parameters]
    fns = [sp.lambdify(args, M, modules=_modules()) for M in (asm.T, asm.A[:, cols], asm.C_R, asm.C_X[:, cols])]
    out = []
    with np.errstate(all="ignore"):
        for fk in np.atleast_1d(f):
            T, A, CR, CX = (np.array(fn(2j * np.pi * fk, *values), dtype=complex) for fn in fns)
            out.append(CR @ np.linalg.solve(T, A) + CX)
    return np.array(out)


def mpmath_reference(asm, fk, values, cols, dps=30, round_entries=False):
    """30-digit evaluation of the same ``T, A, C_R, C_X`` (optionally with entries rounded to double)."""
    with mpmath.workdps(dps):
        args = [asm.s, *asm.parameters]
        s = 2j * mpmath.pi * mpmath.mpf(float(fk))
        vals = [mpmath.mpf(float(v)) for v in values]
        mats = []
        for M in (asm.T, asm.A[:, cols], asm.C_R, asm.C_X[:, cols]):
            m = mpmath.matrix(sp.lambdify(args, M, modules="mpmath")(s, *vals))
            if round_entries:
                m = m.apply(lambda z: mpmath.mpc(complex(z)))
            mats.append(m)
        T, A, CR, CX = mats
        X = mpmath.matrix(T.rows, A.cols)
        for j in range(A.cols):  # lu_solve takes one right-hand side at a time
            x = mpmath.lu_solve(T, A.column(j))
            for i in range(T.rows):
                X[i, j] = x[i]
        return CR * X + CX


def _to_np(H):
    return np.array([[complex(H[i, j]) for j in range(H.cols)] for i in range(H.rows)])


def rounding_floor(asm, fk, values, cols, exact=None):
    """Normwise change of ``H`` caused by rounding the exact entries of the matrices to double."""
    exact = mpmath_reference(asm, fk, values, cols) if exact is None else exact
    rounded = mpmath_reference(asm, fk, values, cols, round_entries=True)
    with mpmath.workdps(30):
        return float(mpmath.norm(rounded - exact) / mpmath.norm(exact))


def check_against_numpy(H, R, asm, f, values, cols=None, tol=1e-9, max_bad=5):
    """``normwise(H, R) <= tol`` at every frequency, except where conditioning forbids it.

    Next to a lightly damped pole the conditioning of ``T`` limits any
    double-precision solve to about ``tol``; at the (few) frequencies where
    the two differ by more, a 30-digit evaluation must show ``H`` within
    ``tol`` of the exact value, or within 10x of the error that merely
    rounding the matrices' entries to double causes there.
    """
    cols = list(range(asm.A.cols)) if cols is None else cols
    err = normwise(H, R)
    bad = np.flatnonzero(err > tol)
    assert bad.size <= max_bad, (f[bad], err[bad])
    for k in bad:
        exact = mpmath_reference(asm, f[k], values, cols)
        e = normwise(H[k], _to_np(exact))
        if e > tol:
            floor = rounding_floor(asm, f[k], values, cols, exact)
            assert e <= 10 * floor, (f[k], e, floor)
    return err


def normwise(H, R):
    H, R = np.asarray(H), np.asarray(R)
    axes = tuple(range(H.ndim - 2, H.ndim))
    return np.linalg.norm(H - R, axis=axes) / np.linalg.norm(R, axis=axes)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.getbasetemp() / "xdg-cache" / "e2esus"


@pytest.fixture(scope="module")
def chain3():
    asm, _ = chain_assembly(3)
    return asm, chain_values(3, gamma_over_rho=5.0)


@pytest.fixture(scope="module")
def cella():
    model = e2esus.load_model(str(ROOT / "models" / "cella_chain.toml"))
    return model.assembly, np.asarray(model.parameter_vector(), dtype=float)


@pytest.fixture(scope="module")
def chain3_compiled(chain3, cache):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    return build_evaluator(chain3[0], "compiled", cache_dir=cache)


@pytest.fixture(scope="module")
def cella_compiled(cella, cache):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    return build_evaluator(cella[0], "compiled", cache_dir=cache, inputs=["top.x"])


def test_vm_matches_numpy_reference_all_channels(chain3):
    asm, values = chain3
    ev = build_evaluator(asm, "casadi")
    H = ev(GRID, values)
    R = numpy_reference(asm, GRID, values)
    assert H.shape == (GRID.size, len(asm.outputs), len(asm.inputs))
    err = normwise(H, R)
    assert err.max() <= 1e-9, (err.max(), GRID[err.argmax()])


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_compiled_matches_vm_and_numpy(chain3, chain3_compiled):
    asm, values = chain3
    vm = build_evaluator(asm, "casadi")
    Hc = chain3_compiled(GRID, values)
    Hv = vm(GRID, values)
    assert chain3_compiled.backend == "compiled" and chain3_compiled.library.exists()
    assert normwise(Hc, Hv).max() <= 1e-13
    err = normwise(Hc, numpy_reference(asm, GRID, values))
    assert err.max() <= 1e-9, (err.max(), GRID[err.argmax()])


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_cella_chain_against_numpy_grid(cella, cella_compiled):
    """Nine stages, top input: 1e-9 against numpy, except where numpy itself is off (checked with mpmath).

    The wire damping hardly damps the pendulum modes (Q ~ 1e4), so next to them
    the conditioning of ``T`` limits any double-precision solve to ~1e-9; where
    the two backends differ by more, a 30-digit evaluation must show the
    compiled result to be within 1e-9 of the exact one.
    """
    asm, values = cella
    col = [asm.inputs.index("top.x")]
    H = cella_compiled(GRID, values)
    R = numpy_reference(asm, GRID, values, cols=col)
    check_against_numpy(H, R, asm, GRID, values, col)


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_cella_chain_against_mpmath(cella, cella_compiled):
    """<= 1e-11 against 30 digits, or within 10x of the double-rounding floor of T where that is larger.

    ``floor`` is the error caused by nothing but rounding the exact entries of
    T, A, C_R, C_X to double and solving exactly; no double-precision
    evaluation of these matrices can be expected to beat it.  At and above
    2 Hz the plain 1e-11 bound must hold.
    """
    asm, values = cella
    col = [asm.inputs.index("top.x")]
    fs = np.array([0.1, 0.17, 0.3, 0.7, 1.3, 2.5, 11.0, 60.0, 333.0, 2000.0])
    H = cella_compiled(fs, values)
    report = []
    for k, fk in enumerate(fs):
        exact = mpmath_reference(asm, fk, values, col)
        err = normwise(H[k], _to_np(exact))
        if err <= 1e-11:
            report.append((fk, err, None))
            continue
        assert fk < 2.0, (fk, err)
        floor = rounding_floor(asm, fk, values, col, exact)
        report.append((fk, err, floor))
        assert err <= 10 * floor, (fk, err, floor)
    print("\n".join(f"f={fk:8.3f} Hz err={e:.2e} floor={fl}" for fk, e, fl in report))


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_parameters_are_inputs_no_recompile(chain3, chain3_compiled, cache):
    asm, values = chain3
    before = sorted(p.name for p in cache.iterdir())
    new = list(values)
    new[0] *= 1.7          # m1
    new[4] *= 0.6          # l2
    new[-1] = 40.0         # gamma_over_rho
    H = chain3_compiled(GRID[::8], new)
    assert normwise(H, numpy_reference(asm, GRID[::8], new)).max() <= 1e-9
    assert normwise(H, chain3_compiled(GRID[::8], values)).min() > 1e-6  # it did change
    again = build_evaluator(asm, "compiled", cache_dir=cache)
    assert not again.freshly_compiled and again.library == chain3_compiled.library
    assert sorted(p.name for p in cache.iterdir()) == before


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_second_process_reuses_cache(chain3_compiled, cache):
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from chainmodels import chain_assembly;"
        "from e2esus.backends.compiled import build_evaluator;"
        "ev = build_evaluator(chain_assembly(3)[0], 'compiled', cache_dir=sys.argv[2]);"
        "print(ev.library, ev.freshly_compiled)"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "tests"), str(cache)],
                         check=True, capture_output=True, text=True, env=env).stdout.split()
    assert out == [str(chain3_compiled.library), "False"]


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_default_cache_directory_from_environment(chain3, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled_mod.cache_directory() == tmp_path / "xdg" / "e2esus"
    ev = build_evaluator(chain3[0], "compiled", outputs=["mass3.x"], inputs=["top.x"])
    assert ev.library.parent == tmp_path / "xdg" / "e2esus"
    assert not list((tmp_path / "xdg" / "e2esus").glob(".build-*"))  # no temporary left behind
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert compiled_mod.cache_directory() == tmp_path / "home" / ".cache" / "e2esus"


def test_fallback_without_compiler_warns_once(chain3, monkeypatch):
    asm, values = chain3
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        ev = build_evaluator(asm, "compiled", inputs=[0], outputs=[2])
        H = ev(GRID[:50], values)
    assert len(rec) == 1 and issubclass(rec[0].category, RuntimeWarning)
    assert "compiler" in str(rec[0].message)
    assert ev.backend == "casadi" and ev.library is None
    assert normwise(H, numpy_reference(asm, GRID[:50], values)[:, [2]][:, :, [0]]).max() <= 1e-9


@pytest.mark.compiler
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")
def test_chunks_and_threads_give_identical_results(chain3, chain3_compiled):
    asm, values = chain3
    rng = np.random.default_rng(1)
    f = rng.uniform(0.1, 2000.0, 1003)   # not a multiple of the block
    ref = chain3_compiled(f, values, chunk=1 << 20)
    for threads, chunk in ((1, 1), (1, 100), (2, 100), (2, 5000), (3, 64)):
        got = chain3_compiled(f, values, threads=threads, chunk=chunk)
        assert np.array_equal(got, ref), (threads, chunk)
    assert chain3_compiled(np.array([]), values).shape == (0, len(asm.outputs), len(asm.inputs))
    one = chain3_compiled(7.5, values)
    assert one.shape == (1, len(asm.outputs), len(asm.inputs))


def test_channel_selection(chain3):
    asm, values = chain3
    full = build_evaluator(asm, "casadi")(GRID[::40], values)
    sub = build_evaluator(asm, "casadi", outputs=["mass3.x", 0], inputs=["force2.x", "top.x"])
    assert sub.outputs == ("mass3.x", "mass1.x") and sub.inputs == ("force2.x", "top.x")
    got = sub(GRID[::40], values)
    np.testing.assert_allclose(got, full[:, [2, 0]][:, :, [2, 0]], rtol=1e-12, atol=0)
    with pytest.raises(ChannelError, match="nope"):
        build_evaluator(asm, "casadi", outputs=["nope"])


def test_bad_parameter_vectors(chain3):
    asm, values = chain3
    ev = build_evaluator(asm, "casadi", inputs=[0], outputs=[0])
    with pytest.raises(ParameterError, match="expected"):
        ev(GRID[:3], values[:-1])
    bad = list(values)
    bad[1] = float("nan")
    with pytest.raises(ParameterError, match="m2"):
        ev(GRID[:3], bad)


@pytest.mark.parametrize("solver", ["embed-sx", "embed-qr"])
def test_real_embedding_solvers_agree(chain3, solver):
    asm, values = chain3
    lu = build_evaluator(asm, "casadi", inputs=[0])(GRID[::10], values)
    other = build_evaluator(asm, "casadi", inputs=[0], solver=solver)(GRID[::10], values)
    assert normwise(other, lu).max() <= 1e-9


def _scaled_assembly():
    """``T = K [[2+s, 1], [1, 3+s]]``, ``A = K [1, 0]^T``: ``H = C_R T^-1 A`` does not depend on ``K``."""
    from e2esus.assembly import Assembly

    s = sp.Symbol("s")
    K = sp.Symbol("K", positive=True)
    w = sp.Symbol("w", positive=True)
    T = K * sp.Matrix([[2 + s / w, 1], [1, 3 + s / w]])
    A = K * sp.Matrix([[1], [0]])
    return Assembly(T=T, A=A, C_R=sp.Matrix([[1, 1]]), C_X=sp.zeros(1, 1), s=s, parameters=(K, w),
                    unknowns=("r1", "r2"), inputs=("u",), outputs=("y",))


@pytest.mark.parametrize("backend", ["casadi", pytest.param("compiled", marks=needs_cc)])
def test_pivots_out_of_range_are_recomputed_with_smith(backend, cache):
    asm = _scaled_assembly()
    ev = build_evaluator(asm, backend, cache_dir=cache)
    f = np.logspace(-1, 3, 40)
    ref = ev(f, [1.0, 10.0])
    assert ev.last_recomputed == 0
    exact = np.array([(2 + 2j * np.pi * fk / 10) / ((2 + 2j * np.pi * fk / 10) * (3 + 2j * np.pi * fk / 10) - 1)
                      for fk in f])
    assert normwise(ref[:, :, 0:1], exact[:, None, None]).max() <= 1e-15
    for K in (1e160, 1e-160, 1e300):
        got = ev(f, [K, 10.0])
        assert ev.last_recomputed == f.size, K   # |pivot|^2 over- or underflows: all redone
        assert normwise(got, ref).max() <= 1e-15, K
