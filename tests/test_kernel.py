"""The fixed elimination kernel over generated entries (``e2esus.backends.kernel``).

Against a 30-digit mpmath solve of the same matrices (the numpy path is held to the same standard:
the kernel must be as accurate as it, within 2x of its error, at every point), against numpy on the
shipped models, and its own promises: a new selection compiles nothing, a selection is the slice of
the whole map solved in the same direction bit for bit, threads do not change a bit, and the
symmetric elimination agrees with the full one.
"""

import shutil
import sys
from pathlib import Path

import mpmath
import numpy as np
import pytest

import e2esus
from e2esus.backends.kernel import KernelStructure
from e2esus.backends.kernel_program import build_program

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_compiled import mpmath_reference, normwise, numpy_reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on PATH")]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("kernel-cache")


def _structure(name, cache):
    model = e2esus.load_model(str(ROOT / "models" / f"{name}.toml"))
    num = model.assembly.for_numerics()
    return model, num, KernelStructure(num, source=name, cache_dir=cache)


@pytest.fixture(scope="module")
def cella(cache):
    return _structure("cella_chain", cache)


@pytest.mark.parametrize("name", ["cella_chain", "los_mirror", "mirror_two_loops", "double_pendulum_3d"])
def test_kernel_matches_numpy_on_the_shipped_models(name, cache):
    model, num, ks = _structure(name, cache)
    f = np.geomspace(0.1, 2000.0, 150)
    pv = np.asarray(model.parameter_vector(), dtype=float)
    H = ks.evaluator()(f, pv)
    R = numpy_reference(num, f, pv)
    err = normwise(H, R)
    # measured: at most 6e-11 (cella_chain near its violin modes); the two solves round differently
    assert np.max(err) < 1e-9, (f[np.argmax(err)], np.max(err))


def test_kernel_is_as_accurate_as_numpy_against_30_digits(cella):
    """At points over the band, resonances included: the kernel's error from the exact H within 2x of
    numpy's own (or below 1e-10 normwise where the conditioning allows it)."""
    model, num, ks = cella
    pv = np.asarray(model.parameter_vector(), dtype=float)
    f = np.array([0.1, 0.63, 1.7, 4.2, 18.0, 95.0, 331.0, 845.88, 1500.0])
    H = ks.evaluator()(f, pv)
    R = numpy_reference(num, f, pv)
    cols = list(range(num.A.cols))
    for k, fk in enumerate(f):
        exact = mpmath_reference(num, fk, pv, cols)
        with mpmath.workdps(30):
            E = np.array([[complex(exact[i, j]) for j in range(exact.cols)] for i in range(exact.rows)])
        e_kernel, e_numpy = normwise(H[k], E), normwise(R[k], E)
        assert e_kernel <= max(2 * e_numpy, 1e-10), (fk, e_kernel, e_numpy)


def test_a_new_selection_compiles_nothing(cella, cache):
    model, num, ks = cella
    before = sorted(p.name for p in Path(cache).iterdir())
    pv = np.asarray(model.parameter_vector(), dtype=float)
    for outs, ins in [([0], [0]), ([3, 5], None), (None, [1])]:
        ks.evaluator(outs, ins)(np.array([1.0, 10.0]), pv)
    assert sorted(p.name for p in Path(cache).iterdir()) == before
    again = KernelStructure(num, source="cella_chain", cache_dir=cache)
    assert not again.compiled          # the entries library is found in the cache


@pytest.mark.parametrize("transposed", [False, True])
def test_a_selection_is_the_slice_of_the_whole_map_bit_for_bit(cella, transposed):
    model, num, ks = cella
    pv = np.asarray(model.parameter_vector(), dtype=float)
    f = np.geomspace(0.1, 1000.0, 37)
    whole = ks.evaluator(transposed=transposed)(f, pv)
    outs, ins = [2, 7], [0, 4]
    part = ks.evaluator(outs, ins, transposed=transposed)(f, pv)
    assert np.array_equal(part, whole[:, outs][:, :, ins])


def test_threads_change_no_bit_and_symmetric_agrees(cella):
    model, num, ks = cella
    pv = np.asarray(model.parameter_vector(), dtype=float)
    f = np.geomspace(0.1, 1000.0, 20000)
    ev = ks.evaluator()
    one = ev(f, pv)
    assert np.array_equal(ev(f, pv, threads=2), one)
    assert num.is_symmetric()
    full = ks.evaluator(symmetric=False)(f, pv)
    sym = ks.evaluator(symmetric=True)(f, pv)
    assert np.max(normwise(sym, full)) < 1e-10
    # and the symmetric program does fewer operations
    assert (build_program(ks.pattern, symmetric=True).n_ops < build_program(ks.pattern).n_ops)


def test_a_pickled_selection_is_bit_identical_and_compiles_from_its_source(cache, tmp_path):
    """A kernel selection travels as data (C source, pattern, program, serialised parameter-only
    functions): unpickled in a fresh process with an empty cache it compiles the source and gives the
    same bits."""
    import pickle
    import subprocess

    from e2esus.backends.kernel import KernelSelection

    model, num, ks = _structure("double_pendulum_3d", cache)
    ev = ks.evaluator([0, 3], [1])
    sel = KernelSelection(ev, [num.outputs[0], num.outputs[3]], [num.inputs[1]])
    f = np.geomspace(0.1, 300.0, 37)
    pv = np.asarray(model.parameter_vector(), dtype=float)
    want = sel(f, pv)
    blob = tmp_path / "sel.pkl"
    blob.write_bytes(pickle.dumps((sel, f, pv)))
    code = ("import pickle, sys, numpy as np\n"
            "sel, f, pv = pickle.loads(open(sys.argv[1], 'rb').read())\n"
            "np.save(sys.argv[2], sel(f, pv))\n")
    env = {**__import__("os").environ, "XDG_CACHE_HOME": str(tmp_path / "fresh")}
    subprocess.run([sys.executable, "-c", code, str(blob), str(tmp_path / "got.npy")], check=True, env=env)
    got = np.load(tmp_path / "got.npy")
    assert got.tobytes() == want.tobytes()
    assert list((tmp_path / "fresh" / "e2esus").glob("*.so"))      # compiled there from the source
