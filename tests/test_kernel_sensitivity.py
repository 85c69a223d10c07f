"""Exact response derivatives on the fixed kernel (``e2esus.backends.kernel_sensitivity``).

Two independent references: central finite differences of the numpy reference path (lambdified
sympy, numpy's dense solve: no code shared with the kernel), and the unrolled design's adjoint
("reverse") elimination, a different elimination of the same derivation.  Models: a symmetric
chain, a model with feedback loops (``T`` not symmetric), and the 3-D quad (bordered, symmetric).
"""

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import e2esus
from e2esus.backends.kernel_sensitivity import kernel_sensitivity
from e2esus.backends.sensitivity import sensitivity_evaluator

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_compiled import numpy_reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")]

CASES = {
    "cella_chain": (["m1", "l2", "d9"], ["top.x"]),
    "mirror_two_loops": (None, None),
    "aligo_quad_3d": (["m_tm", "m_pum"], ["susp_yp.x", "susp_yp.pitch"]),
}


def _setup(name, cache):
    model = e2esus.load_model(str(ROOT / "models" / f"{name}.toml"))
    num = model.assembly.for_numerics()
    names = [str(p) for p in num.parameters]
    params, ins = CASES[name]
    d = [names.index(p) for p in params] if params else [0, 1, 2]
    ii = [list(num.inputs).index(i) for i in ins] if ins else None
    ks = kernel_sensitivity(num, d, inputs=ii, cache_dir=cache)
    return model, num, d, ii, ks


@pytest.mark.parametrize("name", sorted(CASES))
def test_kernel_derivatives_equal_finite_differences_of_numpy(name, tmp_path):
    model, num, d, ii, ks = _setup(name, tmp_path)
    pv = np.asarray(model.parameter_vector(), dtype=float)
    # away from resonances, where a central difference of step 1e-5 is good to about 1e-9
    f = np.array([0.037, 3.3, 27.0, 133.0])
    H, dH = ks(f, pv)
    ref = numpy_reference(num, f, pv)
    cols = slice(None) if ii is None else ii
    assert np.max(np.abs(H - ref[:, :, cols])) <= 1e-9 * np.max(np.abs(ref[:, :, cols]))
    for j, i in enumerate(d):
        h = 1e-5 * abs(pv[i])
        up, dn = pv.copy(), pv.copy()
        up[i] += h
        dn[i] -= h
        fd = (numpy_reference(num, f, up) - numpy_reference(num, f, dn))[:, :, cols] / (2 * h)
        for k in range(len(f)):
            # truncation (relative 1e-10 at this step) and the rounding of the difference, eps |H| / h
            tol = 1e-6 * np.max(np.abs(fd[k])) + 20 * np.finfo(float).eps * np.max(np.abs(ref[k])) / h
            assert np.max(np.abs(dH[k, ..., j] - fd[k])) <= tol, (name, num.parameters[i], f[k])


@pytest.mark.parametrize("name", ["cella_chain", "mirror_two_loops"])
def test_kernel_derivatives_equal_the_unrolled_adjoint(name, tmp_path):
    model, num, d, ii, ks = _setup(name, tmp_path)
    pv = np.asarray(model.parameter_vector(), dtype=float)
    f = np.geomspace(0.1, 1000.0, 60)
    H, dH = ks(f, pv)
    H0, dH0 = sensitivity_evaluator(num, d, inputs=ii, mode="reverse", cache_dir=tmp_path)(f, pv)
    # normwise per frequency and direction; measured: at most 3e-13 (near the violin modes of cella_chain)
    assert np.max(np.abs(H - H0) / np.max(np.abs(H0), axis=(1, 2), keepdims=True)) < 1e-10
    for j in range(len(d)):
        err = np.abs(dH[..., j] - dH0[..., j]) / np.max(np.abs(dH0[..., j]), axis=(1, 2), keepdims=True)
        assert np.max(err) < 1e-10, (name, j)


def test_model_sensitivity_takes_the_kernel_and_compiles_per_structure(tmp_path, monkeypatch):
    """``Model.sensitivity`` (mode auto) runs on the kernel; a second selection of the same directions
    compiles nothing."""
    from e2esus.backends import library_cache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    model = e2esus.load_model(str(ROOT / "models" / "cella_chain.toml"))
    f = np.geomspace(0.5, 50.0, 7)
    n0 = library_cache.compiled_count()
    a = model.sensitivity(f, ["m1", "l2"], inputs=["top.x"])
    n1 = library_cache.compiled_count()
    b = model.sensitivity(f, ["m1", "l2"], inputs=["force1.x"], outputs=["mass1.x"])
    # the first compiles the structure's entries and their derivatives (and the kernel, once per machine)
    assert 1 <= n1 - n0 <= 3 and library_cache.compiled_count() == n1
    assert a.shape == (7, len(model.outputs), 1, 2) and b.shape == (7, 1, 1, 2)
