r"""CasADi evaluators of ``H(f) = C_R T^{-1} A + C_X``: in-process VM or compiled C.

The assembled sympy matrices are translated once into a CasADi ``SX``
function of one frequency ``f`` (Hz) and the parameter vector ``p`` (in the
order of ``Assembly.parameters``):

.. code-block:: text

    point(f[1], p[n_p]) -> H[2*n_out*n_in]   (Re, Im interleaved, row-major (output, input))

Parameters are inputs, so one evaluator (and one compiled library) serves
every parameter value.  The linear solve is a sparse elimination in complex
pairs on the pattern of ``T`` with a static pivot order
(:mod:`e2esus.backends.csolve`); only the requested output rows and input
columns are computed, solving for whichever of the two sets is smaller.

Complex reciprocals of frequency-dependent quantities (the pivots, ``1/q``
of the hyperbolic functions) are computed as ``conj(z)/|z|^2`` with one
division, which is as accurate as Smith's algorithm wherever ``|z|^2`` does
not over- or underflow; the generated function flags the points where it
does, and those are recomputed by a second function that uses Smith's
algorithm throughout (``fast_pivots=False`` uses only the latter).

``backend="compiled"`` generates C for a block of ``block`` points with
CasADi's ``CodeGenerator``, compiles it with the system C compiler
(``cc -O3 -shared -fPIC``) into the user cache directory
(``$XDG_CACHE_HOME/e2esus`` or ``~/.cache/e2esus``) under a name derived from
a hash of the code, the compiler and the flags, and loads it with
``casadi.external``; another process with the same model finds the library
there.  Each library is compiled in a ``.build-*`` directory of the cache,
renamed into place atomically, and followed by ``<library>.sha256`` (the
sha256 of its bytes, also written atomically); a library is opened only
once its checksum is verified, and its functions must have the signature
they were generated with, else it is rebuilt (once).  ``.build-*``
directories older than ``STALE_BUILD_AGE`` (left by killed compiles) are
removed at the start of a build.  ``backend="casadi"`` evaluates the same
function in CasADi's virtual machine; it is also the fallback, with one
warning, when there is no working C compiler or a library cannot be built or
loaded.  When the cache directory cannot be written the libraries go to a
temporary directory of the process (removed at exit), also with one warning.  Sweeps run in chunks through CasADi's zero-copy buffer interface,
optionally over several threads.

In the compiled library each block evaluates its points eight at a time
with the instructions of the eight points interleaved and vectorised
(:mod:`e2esus.backends.lanes`); the values are bit-identical to those of
CasADi's one-point code (``lockstep=False``).

:func:`build_evaluator` compiles one library per channel selection.
:class:`StructureEvaluator` (what :meth:`e2esus.model.Model.frequency_response`
uses, through :func:`selection_evaluator`) compiles one model structure
once: one library per solve direction computes every output and input
(:func:`build_structure_parts`), and each selection is sliced from the map
of the direction it is solved in (:func:`solve_direction`).  Entry
``(i, j)`` of that map is the same expression as in a selection's own
function, so the values are bit-identical to :func:`build_evaluator`'s for
the selection; the points it would recompute with Smith's algorithm are
found from range flags kept per row, column and entry
(:class:`StructureLayout`).  A new process finds the libraries through
index files keyed by everything the code depends on, without translating
the model again.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from ..atomic import atomic_write
from ..errors import BackendError, ParameterError
from . import casadi_complex as cc
from . import lanes
from .csolve import dense_parts, embedded_solve, lu_solve, pivot_order
from .translate import Translator

__all__ = ["build_point_function", "build_evaluator", "CasadiEvaluator", "PointFunctions",
           "cache_directory", "COMPILE_FLAGS", "DIRECTIONS", "solve_direction", "build_structure_parts",
           "StructureLayout", "StructureParts", "StructureEvaluator", "SelectionEvaluator",
           "structure_evaluator", "selection_evaluator", "evaluator_from_parts", "compile_library",
           "select_channels", "entries_of", "c_ident", "code_generation_modules"]

#: Flags of the shared-library build (``-fno-math-errno`` lets the compiler
#: inline ``sqrt``; IEEE results are unchanged).
COMPILE_FLAGS = ("-O3", "-fno-math-errno", "-fno-semantic-interposition", "-shared", "-fPIC")

#: Points per compiled block (the generated code loops over a block).
DEFAULT_BLOCK = 64
#: Points per call into CasADi (bounds the temporary memory of a sweep).
DEFAULT_CHUNK = 4096

_FUNC_NAME = "e2esus_point"
_BLOCK_NAME = "e2esus_block"


# ----------------------------------------------------------------------------
# symbolic construction
# ----------------------------------------------------------------------------
def select_channels(names, wanted, what, source):
    """Indices of ``wanted`` (names or indices) in ``names``; ``None``: all.  Unknown names raise
    :class:`~e2esus.errors.ChannelError` naming ``what``."""
    return _select(names, wanted, what, source)


def _select(names, wanted, what, source):
    if wanted is None:
        return list(range(len(names)))
    out = []
    for w in wanted:
        if isinstance(w, (int, np.integer)):
            if not 0 <= int(w) < len(names):
                raise BackendError(f"{what} index {w} out of range (0..{len(names) - 1})")
            out.append(int(w))
        elif w in names:
            out.append(names.index(w))
        else:
            from ..errors import ChannelError
            raise ChannelError(source, what, f"unknown channel {w!r} (known: {', '.join(names)})")
    return out


def entries_of(M, tr, rows=None, cols=None):
    """Structurally nonzero entries of the sympy matrix ``M`` (optionally of some ``rows``/``cols``),
    translated by ``tr`` (:class:`~e2esus.backends.translate.Translator`): ``{(i, j): CSX}``."""
    return _entries(M, tr, rows, cols)


def _entries(M, tr, rows=None, cols=None):
    """Structurally nonzero entries of a sympy matrix, translated: ``{(i, j): CSX}``."""
    rows = range(M.rows) if rows is None else rows
    cols = range(M.cols) if cols is None else cols
    out = {}
    for a, i in enumerate(rows):
        for b, j in enumerate(cols):
            e = M[i, j]
            if e != 0:
                out[(a, b)] = tr(e)
    return out


class PointFunctions:
    """The two CasADi functions of one frequency point.

    Attributes
    ----------
    prep : casadi.Function
        ``prep(p) -> c``: the parameter-only sub-expressions (computed once per
        parameter vector).
    point : casadi.Function
        ``point(f, c) -> H`` at one frequency ``f`` (Hz).
    shape : (int, int)
        ``(n_out, n_in)``.
    """

    def __init__(self, prep, point, shape):
        self.prep = prep
        self.point = point
        self.shape = tuple(shape)
        #: ``(inner function name, point function, points)`` of the last lockstep :meth:`block`
        self.lockstep = None

    def composed(self, name=_FUNC_NAME):
        """``(f, p) -> H`` as one ``MX`` function."""
        f = ca.MX.sym("f")
        p = ca.MX.sym("p", self.prep.size1_in(0))
        outs = self.point(f, self.prep(p))
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        return ca.Function(name, [f, p], list(outs), ["f", "p"], self.point.name_out())

    def block(self, size, name=_BLOCK_NAME, lockstep=1):
        """``(f[1 x size], p) -> H[:, size]``: ``size`` points sharing one ``prep``.

        Parameters
        ----------
        size : int
            Points per block.
        name : str
            Function name.
        lockstep : int
            Points evaluated together by one inner function (a divisor of
            ``size``); that function, named ``{name}_x{lockstep}``, is the
            one ``_generate_code`` rewrites in lockstep form
            (:data:`~e2esus.backends.lanes.POINTS` points).
        """
        f = ca.MX.sym("f", 1, size)
        p = ca.MX.sym("p", self.prep.size1_in(0))
        n = int(lockstep)
        if n > 1:
            if size % n:
                raise BackendError(f"block size {size} is not a multiple of lockstep {n}")
            inner = self.point.map(f"{name}_x{n}", "serial", n, [1], [])
            mapped = inner.map(f"{name}_map", "serial", int(size) // n, [1], [])
            self.lockstep = (inner.name(), self.point, n)
        else:
            mapped = self.point.map(f"{name}_map", "serial", int(size), [1], [])
        outs = mapped(f, self.prep(p))
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        return ca.Function(name, [f, p], list(outs), ["f", "p"], self.point.name_out())


def _lu_products(T, n, A, k, CR, pout, H, transposed, flags, symmetric=False):
    """Add ``C_R T^{-1} A`` to ``H`` by sparse elimination (:func:`~e2esus.backends.csolve.lu_solve`).

    Parameters
    ----------
    T, A, CR : dict {(int, int): CSX}
        Structurally nonzero entries of ``T`` (``n x n``), ``A`` (``n x k``)
        and ``C_R`` (``pout x n``).
    n, k, pout : int
        Sizes.
    H : dict {(int, int): CSX}
        Entries of ``H`` (seeded with ``C_X``), updated in place.
    transposed : bool
        Solve ``T^T Y = C_R^T`` (``pout`` right-hand sides) and form
        ``Y^T A``; otherwise solve ``T X = A`` (``k`` right-hand sides) and
        form ``C_R X``.  Entry ``(i, b)`` of ``H`` then depends only on row
        ``i`` of ``C_R``, column ``b`` of ``A``, ``T`` and the direction,
        whichever other rows and columns are computed with it.
    flags : list or None
        Range flags of the pivots (see :func:`~e2esus.backends.csolve.lu_solve`).
    symmetric : bool
        ``T`` is symmetric entry by entry (:meth:`~e2esus.assembly.Assembly.is_symmetric`):
        the elimination computes each pair of Schur updates once.
    """
    def accumulate(i, j, v):
        H[(i, j)] = cc.add(H[(i, j)], v) if (i, j) in H else v

    if transposed:
        # H_R = (T^-T C_R^T)^T A : solve with the output rows as right-hand sides
        TT = {(j, i): v for (i, j), v in T.items()}
        Y = lu_solve(TT, n, {(j, i): v for (i, j), v in CR.items()}, pout,
                     order=pivot_order(set(TT), n), flags=flags, symmetric=symmetric)
        by_row = {}
        for (r, b), v in A.items():
            by_row.setdefault(r, []).append((b, v))
        for (r, i), y in Y.items():
            for b, a in by_row.get(r, ()):
                accumulate(i, b, cc.mul(y, a))
    else:
        X = lu_solve(T, n, A, k, flags=flags, symmetric=symmetric)
        by_col = {}
        for (i, r), v in CR.items():
            by_col.setdefault(r, []).append((i, v))
        for (r, b), x in X.items():
            for i, cval in by_col.get(r, ()):
                accumulate(i, b, cc.mul(cval, x))


def build_point_function(assembly, *, source="<model>", inputs=None, outputs=None, solver="lu",
                         name=_FUNC_NAME, split=False, parts=False, fast=False, symmetric=False):
    """The CasADi function of one frequency point.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    source : str
        Model file name for error messages.
    inputs, outputs : sequence of str or int, optional
        Input columns and output rows to compute (names or indices); default all.
    solver : {"lu", "embed-sx", "embed-qr", "embed-ldl"}
        Complex-pair sparse elimination, or the real block embedding solved by
        ``casadi.solve`` on ``SX`` or by the ``qr``/``ldl`` ``Linsol`` on ``MX``.
    name : str
        Function name.
    split : bool
        If True the function has two outputs ``H_re`` and ``H_im``, vectors of
        length ``n_out*n_in`` in row-major (output, input) order; otherwise one vector ``H`` of length
        ``2*n_out*n_in`` with Re and Im interleaved, row-major (output, input).
    parts : bool
        Return the :class:`PointFunctions` (parameter-only part separated)
        instead of one function.
    fast : bool
        Compute the complex reciprocals (pivots of the ``"lu"`` elimination,
        ``1/q`` of the hyperbolic functions, complex denominators) with one
        division (:func:`~e2esus.backends.casadi_complex.recip_fast`) and add
        a last output ``bad``, nonzero where some ``|z|^2`` left the safe range
        and the point must be recomputed with ``fast=False`` (Smith's
        algorithm).
    symmetric : bool
        Use the symmetric elimination (:func:`~e2esus.backends.csolve.lu_solve`)
        when ``T`` is symmetric: half the Schur updates, but GCC compiles
        the result of a large model several times slower (each shared
        update is used far from where it is computed), so it is off by
        default (see ``benchmarks/RESULTS.md``).

    Returns
    -------
    casadi.Function or PointFunctions
        ``(f [Hz], p) -> H``.
    """
    assembly.check_symbols(source)
    in_idx = _select(list(assembly.inputs), inputs, "inputs", source)
    out_idx = _select(list(assembly.outputs), outputs, "outputs", source)
    n = assembly.T.rows
    k, pout = len(in_idx), len(out_idx)
    f = ca.SX.sym("f")
    p = ca.SX.sym("p", len(assembly.parameters))
    flags = [] if fast else None
    tr = Translator(assembly.s, assembly.parameters, f, p, source, hoist=True, flags=flags,
                    tables=getattr(assembly, "functions", None))

    T = _entries(assembly.T, tr)
    A = _entries(assembly.A, tr, cols=in_idx)
    CR = _entries(assembly.C_R, tr, rows=out_idx)
    CX = _entries(assembly.C_X, tr, rows=out_idx, cols=in_idx)
    c = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    prep_out = ca.vertcat(*tr.hoisted_values) if tr.hoisted_values else ca.SX(0, 1)
    prep = ca.Function(f"{name}_prep", [p], [ca.cse(ca.densify(prep_out))], ["p"], ["c"])

    H = {key: v for key, v in CX.items()}

    def accumulate(i, j, v):
        H[(i, j)] = cc.add(H[(i, j)], v) if (i, j) in H else v

    point = None
    if n and CR and A:
        if solver == "lu":
            _lu_products(T, n, A, k, CR, pout, H, pout < k, flags, symmetric and assembly.is_symmetric())
        elif solver == "embed-sx":
            X = embedded_solve(T, n, A, k)
            for (r, b), x in X.items():
                for (i, rr), cval in CR.items():
                    if rr == r:
                        accumulate(i, b, cc.mul(cval, x))
        elif solver in ("embed-qr", "embed-ldl"):
            if fast:
                raise BackendError("fast=True needs solver='lu'")
            point = _embedded_mx_function(T, n, A, k, CR, CX, pout, f, c, solver[6:], name, split)
        else:
            raise BackendError(f"unknown solver {solver!r} (use 'lu', 'embed-sx', 'embed-qr' or 'embed-ldl')")

    if point is None:
        zero = ca.SX(0.0)
        re, im, flat = [], [], []
        for i in range(pout):
            for b in range(k):
                v = H.get((i, b))
                r_, i_ = (v.re, v.im) if v is not None else (zero, zero)
                re.append(r_)
                im.append(i_)
                flat += [r_, i_]
        extra, extra_names = [], []
        if fast:
            extra, extra_names = [cc.range_flag(flags or [])], ["bad"]
        if split:
            # row-major (output, input) vectors
            outs = ca.cse([ca.densify(ca.vertcat(*re)) if re else ca.SX(0, 1),
                           ca.densify(ca.vertcat(*im)) if im else ca.SX(0, 1)] + extra)
            point = ca.Function(name, [f, c], outs, ["f", "c"], ["H_re", "H_im"] + extra_names)
        else:
            outs = ca.cse([ca.densify(ca.vertcat(*flat)) if flat else ca.SX(0, 1)] + extra)
            point = ca.Function(name, [f, c], outs, ["f", "c"], ["H"] + extra_names)
    pf = PointFunctions(prep, point, (pout, k))
    return pf if parts else pf.composed(name)


def _embedded_mx_function(T, n, A, k, CR, CX, pout, f, p, plugin, name, split):
    M, rhs = embedded_solve(T, n, A, k, linsol=plugin)
    CRr, CRi = dense_parts(CR, (pout, n))
    CXr, CXi = dense_parts(CX, (pout, k))
    g = ca.Function("entries", [f, p], [M, rhs, CRr, CRi, CXr, CXi])
    fm = ca.MX.sym("f")
    pm = ca.MX.sym("c", p.numel())
    Mm, rm, crr, cri, cxr, cxi = g(fm, pm)
    sol = ca.solve(Mm, rm, plugin)
    xr, xi = sol[:n, :], sol[n:, :]
    hr = ca.mtimes(crr, xr) - ca.mtimes(cri, xi) + cxr
    hi = ca.mtimes(crr, xi) + ca.mtimes(cri, xr) + cxi
    if split:
        return ca.Function(name, [fm, pm], [ca.densify(ca.reshape(hr.T, -1, 1)), ca.densify(ca.reshape(hi.T, -1, 1))],
                           ["f", "c"], ["H_re", "H_im"])
    inter = ca.reshape(ca.vertcat(ca.reshape(hr.T, 1, -1), ca.reshape(hi.T, 1, -1)), -1, 1)
    return ca.Function(name, [fm, pm], [ca.densify(inter)], ["f", "c"], ["H"])


# ----------------------------------------------------------------------------
# compilation and cache
# ----------------------------------------------------------------------------
def cache_directory() -> Path:
    """The directory of compiled libraries: ``$XDG_CACHE_HOME/e2esus`` or ``~/.cache/e2esus``."""
    base = os.environ.get("XDG_CACHE_HOME")
    root = Path(base) if base else Path.home() / ".cache"
    return root / "e2esus"


_COMPILER_IDS = {}


def _compiler_id(cc_path):
    hit = _COMPILER_IDS.get(cc_path)
    if hit is None:
        try:
            res = subprocess.run([cc_path, "--version"], check=True, capture_output=True, text=True)
            hit = res.stdout.strip().splitlines()[0] if res.stdout.strip() else cc_path
        except (OSError, subprocess.CalledProcessError) as err:
            raise BackendError(f"C compiler {cc_path} does not run: {err}") from err
        _COMPILER_IDS[cc_path] = hit
    return hit


def _library_path(code, cc_path, cache_dir, flags):
    """Where the library of ``code`` is cached: a hash of the code, the compiler, the flags and CasADi."""
    ident = _compiler_id(cc_path)
    key = hashlib.sha256("\0".join([code, cc_path, ident, *flags, ca.__version__]).encode()).hexdigest()[:24]
    return Path(cache_dir) / f"e2esus_{key}.so"


#: Age in seconds after which a ``.build-*`` directory (or ``.tmp-*``/``.index-*`` file) left in the
#: cache by a killed compile is removed; this is done at the start of every build.
STALE_BUILD_AGE = 3600.0
#: Seconds a reader waits for the checksum of a library another process has just renamed into place.
_CHECKSUM_WAIT = 5.0
#: A library modified less than this many seconds ago without a checksum may be mid-install.
_FRESH_AGE = 60.0


def _checksum_path(lib):
    """The checksum file of ``lib``: ``<lib>.sha256`` (the sha256 of the library's bytes, in hex)."""
    lib = Path(lib)
    return lib.with_name(lib.name + ".sha256")


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_atomic(path, text):
    """Write ``text`` to ``path`` through a temporary file and a rename (:func:`e2esus.atomic.atomic_write`)."""
    atomic_write(path, lambda fh: fh.write(text))


def _verified(lib, wait=_CHECKSUM_WAIT):
    """Whether ``lib`` exists and its checksum file holds the sha256 of its bytes.

    A library renamed into place less than :data:`_FRESH_AGE` seconds ago
    without a checksum file yet (another process is between its rename and
    writing the checksum) is waited for, up to ``wait`` seconds.
    """
    lib = Path(lib)
    deadline = time.monotonic() + wait
    while True:
        try:
            want = _checksum_path(lib).read_text().strip()
        except (OSError, ValueError):
            want = None
        if want is not None:
            try:
                return _sha256(lib) == want
            except OSError:
                return False
        try:
            fresh = time.time() - lib.stat().st_mtime < _FRESH_AGE
        except OSError:
            return False
        if not fresh or time.monotonic() >= deadline:
            return False
        time.sleep(0.05)


def _signature(fn):
    """``[[input sizes], [output sizes]]`` of a CasADi function (as lists, for JSON)."""
    return [[list(fn.size_in(i)) for i in range(fn.n_in())], [list(fn.size_out(i)) for i in range(fn.n_out())]]


def _load(lib, names, signatures):
    """The functions ``names`` of ``lib``, or ``None`` if it fails its checksum, does not load or differs.

    The library is opened only once its checksum is verified; each function
    loaded must have the ``signatures`` (:func:`_signature`) of the
    functions it was generated from.
    """
    if not _verified(lib):
        return None
    fns = []
    try:
        for name, sig in zip(names, signatures):
            fn = ca.external(name, str(lib))
            if _signature(fn) != sig:
                return None
            fns.append(fn)
    except RuntimeError:
        return None
    return fns


def _clean_stale(cache_dir, age=STALE_BUILD_AGE):
    """Remove ``.build-*`` directories and ``.tmp-*``/``.index-*`` files older than ``age`` seconds."""
    now = time.time()
    try:
        entries = list(Path(cache_dir).iterdir())
    except OSError:
        return
    for entry in entries:
        if not entry.name.startswith((".build-", ".tmp-", ".index-")):
            continue
        try:
            if now - entry.lstat().st_mtime < age:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink()
        except OSError:
            pass


_TEMP_CACHE = []


def _temporary_cache():
    """A per-process temporary cache directory (made once, removed at exit)."""
    if not _TEMP_CACHE:
        import atexit
        path = Path(tempfile.mkdtemp(prefix="e2esus-cache-"))
        atexit.register(shutil.rmtree, path, ignore_errors=True)
        _TEMP_CACHE.append(path)
    return _TEMP_CACHE[0]


def _build_libraries(todo, cc_path, cache_dir, jobs=2):
    """Compile ``{lib: code}`` into ``cache_dir``, ``jobs`` compilers at once.

    Each library is compiled in its own ``.build-*`` directory (with
    relative file names, so that every process makes the same bytes),
    renamed into place atomically, and then its checksum is written
    (atomically).  Raises ``OSError`` if the cache directory cannot be
    written, :class:`BackendError` if the compiler fails.
    """
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    _clean_stale(cache_dir)
    with tempfile.TemporaryDirectory(dir=cache_dir, prefix=".build-") as tmp:
        running = []

        def finish():
            proc, lib, out, cmd = running.pop(0)
            _, err = proc.communicate()
            if proc.returncode != 0:
                raise BackendError(f"compiling the evaluator failed ({' '.join(cmd)}):\n{err}")
            digest = _sha256(out)
            os.replace(out, lib)  # atomic within the cache directory
            _write_atomic(_checksum_path(lib), digest + "\n")

        try:
            for lib, (code, flags) in todo.items():
                src = Path(tmp) / f"{lib.stem}.c"
                src.write_text(code)
                out = Path(tmp) / lib.name
                cmd = [cc_path, *flags, src.name, "-o", out.name, "-lm"]
                if len(running) >= max(1, int(jobs)):
                    finish()
                try:
                    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp)
                except OSError as err:
                    raise BackendError(f"C compiler {cc_path} does not run: {err}") from err
                running.append((proc, lib, out, cmd))
            while running:
                finish()
        finally:
            for proc, *_ in running:   # after a failure: stop the others
                proc.kill()
                proc.communicate()


def _compile(code, cc_path, cache_dir, flags=COMPILE_FLAGS, rebuild=False):
    """Compile ``code`` into the cache (unless a verified library is there, or ``rebuild``).

    Returns ``(library path, whether this call compiled it)``.
    """
    lib = _library_path(code, cc_path, cache_dir, flags)
    if not rebuild and _verified(lib):
        return lib, False
    _build_libraries({lib: (code, tuple(flags))}, cc_path, cache_dir)
    return lib, True


def compile_library(code, compiler="cc", cache_dir=None, flags=COMPILE_FLAGS, rebuild=False):
    """Compile C ``code`` into a shared library in the cache (unless a verified one is there).

    Parameters
    ----------
    code : str
        C source.
    compiler : str
        C compiler (name on ``PATH`` or path).
    cache_dir : path, optional
        Default :func:`cache_directory`.
    flags : sequence of str
        Compiler flags (part of the library's key).
    rebuild : bool
        Compile even if the library is cached.

    Returns
    -------
    (pathlib.Path, bool)
        The library and whether this call compiled it.
    """
    cc_path = shutil.which(compiler)
    if cc_path is None:
        raise BackendError(f"no C compiler ({compiler!r}) found")
    return _compile(code, cc_path, cache_dir or cache_directory(), tuple(flags), rebuild=rebuild)


def _load_built(compile_step, codes, specs, cc_path, cache_dir, flags):
    """Compile (as needed), verify and load ``codes``; what does not load is rebuilt once.

    ``compile_step(codes, cc_path, cache_dir, flags, rebuild=...)`` returns
    ``[(lib, fresh)]``; ``specs`` gives per code ``(names, signatures)``.
    Returns per code ``(lib, fresh, functions)``.  Raises ``OSError`` (the
    cache cannot be written) or :class:`BackendError` (compilation fails,
    or a rebuilt library still does not load).
    """
    out = [None] * len(codes)
    for attempt in range(2):
        todo = [t for t, o in enumerate(out) if o is None]
        if not todo:
            break
        made = compile_step([codes[t] for t in todo], cc_path, cache_dir, flags, rebuild=attempt > 0)
        for t, (lib, fresh) in zip(todo, made):
            fns = _load(lib, *specs[t])
            if fns is not None:
                out[t] = (lib, fresh, fns)
    if any(o is None for o in out):
        bad = [str(_library_path(codes[t], cc_path, cache_dir, flags)) for t, o in enumerate(out) if o is None]
        raise BackendError(f"the compiled library {', '.join(bad)} does not load, even rebuilt")
    return out


def _load_or_fallback(compile_step, codes, specs, cc_path, cache_dir, flags):
    """:func:`_load_built` into ``cache_dir``, else into a temporary directory; ``None`` if neither works.

    Returns ``(results or None, cache directory used, warning message or None)``.
    """
    try:
        return _load_built(compile_step, codes, specs, cc_path, cache_dir, flags), cache_dir, None
    except BackendError as err:
        return None, cache_dir, (f"the compiled evaluator could not be built ({err}): using the CasADi "
                                 "virtual machine (backend='casadi'), which is slower")
    except OSError as err:
        first = err
    try:
        tmp = _temporary_cache()
        res = _load_built(compile_step, codes, specs, cc_path, tmp, flags)
    except (OSError, BackendError) as err:
        return None, cache_dir, (f"the cache directory {cache_dir} cannot be written ({first}) and no temporary "
                                 f"one works ({err}): using the CasADi virtual machine (backend='casadi'), "
                                 "which is slower")
    return res, tmp, (f"the cache directory {cache_dir} cannot be written ({first}): the compiled libraries "
                      f"are kept in the temporary directory {tmp} for this process only")


def c_ident(name):
    """``name`` made a C identifier (other characters become ``_``; ``m_`` before a leading digit)."""
    return _c_ident(name)


def _c_ident(name):
    """``name`` made a C identifier (other characters become ``_``; ``m_`` before a leading digit)."""
    out = "".join(ch if (ch.isalnum() or ch == "_") else "_" for ch in str(name))
    if not out or out[0].isdigit():
        out = "m_" + out
    return out


def _generate_code(fns, lockstep=()):
    """C source of the functions ``fns``.

    ``lockstep`` lists ``(name, point, n)``: the body of the generated
    function ``name`` (``point`` mapped over ``n`` points) is replaced by a
    call of :func:`~e2esus.backends.lanes.lockstep_function` of ``point``,
    which computes the same values with the ``n`` points' instructions
    interleaved.  Where that translation does not apply, CasADi's code is
    kept.
    """
    cg = ca.CodeGenerator(f"{_BLOCK_NAME}.c", {"with_header": False, "verbose": False})
    for fn in fns:
        cg.add(fn)
    code = cg.dump()
    for name, point, n in lockstep:
        ident = f"e2_lockstep_{_c_ident(name)}"
        large = point.n_instructions() > LARGE_FUNCTION
        defs = lanes.lockstep_function(point, ident, base=not large) if n == lanes.POINTS else None
        if defs is not None and not large:
            code = _replace_body(code, name, f"  (void)iw; (void)w; (void)mem;\n  return {ident}(arg, res);\n", defs)
        elif defs is not None:
            # only the wide variant: without it, CasADi's own code of the block runs
            code = _replace_body(code, name, f"  if ({ident}(arg, res) == 0) return 0;\n", defs, keep=True)
    return code


def _replace_body(code, name, body, defs, keep=False):
    """``code`` with the body of the function commented ``/* name:(...) */`` replaced, ``defs`` before it.

    With ``keep`` the new statements go before the old body instead of replacing it.
    """
    lines = code.split("\n")
    marks = [a for a, ln in enumerate(lines) if ln.startswith(f"/* {name}:(")]
    if len(marks) != 1:
        return code
    head = marks[0] + 1
    if not (head < len(lines) and lines[head].startswith("static int casadi_f") and lines[head].endswith("{")):
        return code
    try:
        end = lines.index("}", head + 1)
    except ValueError:
        return code
    rest = lines[head + 1:] if keep else lines[end:]
    out = lines[:marks[0]] + [defs] + lines[marks[0]:head + 1] + [body.rstrip("\n")] + rest
    return "\n".join(out)


# ----------------------------------------------------------------------------
# the evaluator
# ----------------------------------------------------------------------------
def _call_arguments(f, param_values, threads, n_params, parameters, source):
    """Frequencies and parameter vector as contiguous float arrays, and a thread count >= 1.

    Raises
    ------
    ParameterError
        Wrong number of parameter values, or a non-finite one.
    """
    f = np.ascontiguousarray(np.asarray(f, dtype=float).ravel())
    pv = np.ascontiguousarray(np.asarray(param_values, dtype=float).ravel())
    if pv.size != n_params:
        raise ParameterError(source, "parameters",
                             f"expected {n_params} parameter values ({', '.join(map(str, parameters))}), got {pv.size}")
    if not np.all(np.isfinite(pv)):
        bad = [str(p) for p, v in zip(parameters, pv) if not np.isfinite(v)]
        raise ParameterError(source, "parameters", f"non-finite value of {', '.join(bad)}")
    return f, pv, max(1, int(threads))


class CasadiEvaluator:
    """Evaluator of ``H(f)`` for all parameter values.

    Not constructed directly; see :func:`build_evaluator`.

    Attributes
    ----------
    backend : str
        ``"compiled"`` or ``"casadi"``.
    inputs, outputs : tuple of str
        Channel names of the columns and rows of ``H``.
    parameters : tuple of sympy.Symbol
        Order of the parameter vector.
    build_time : float
        Seconds spent in translation, code generation and compilation.
    library : pathlib.Path or None
        The compiled library (``None`` for the VM).
    freshly_compiled : bool
        False when the library was found in the cache.
    last_recomputed : int
        Points of the last call recomputed with Smith's algorithm.

    Notes
    -----
    One evaluator must not be called from several Python threads at once
    (its CasADi buffers are shared); use ``threads=`` instead.

    An evaluator pickles as what rebuilds it on any machine, without a
    shared file system: the generated C source (and the serialised CasADi
    functions).  Unpickling a compiled evaluator compiles that source into
    the local cache (:func:`cache_directory`), or finds it there, so each
    machine compiles it once; the values are those of the original bit for
    bit (same source, compiler and flags).  Without a working compiler it
    falls back to the serialised functions on CasADi's virtual machine,
    with one warning.
    """

    def __init__(self, block_fn, block, n_params, shape, backend, inputs, outputs, parameters,
                 build_time, library=None, point_fn=None, source="<model>", safe_fn=None):
        self._fns = {"fast": block_fn, "safe": safe_fn if safe_fn is not None else block_fn}
        self._flagged = safe_fn is not None
        self.block = int(block)
        self.n_params = int(n_params)
        self.shape = tuple(shape)
        self.backend = backend
        self.inputs = tuple(inputs)
        self.outputs = tuple(outputs)
        self.parameters = tuple(parameters)
        self.build_time = build_time
        self.library = library
        self.freshly_compiled = False
        self.point_function = point_fn
        self.source = source
        #: number of points recomputed with Smith's algorithm in the last call
        self.last_recomputed = 0
        self._calls = {}
        self._lock = threading.Lock()

    #: attributes that are rebuilt, not pickled
    _TRANSIENT = ("_fns", "_calls", "_lock", "point_function", "library", "freshly_compiled")

    def __getstate__(self):
        recipe = getattr(self, "_recipe", None)
        if recipe is None:
            raise BackendError("this evaluator was not built by build_evaluator: it cannot be pickled")
        return {k: v for k, v in self.__dict__.items() if k not in self._TRANSIENT}

    def __setstate__(self, state):
        self.__dict__.update(state)
        recipe = self._recipe
        # the one-point function is kept serialised (nothing evaluates it): None here
        self.point_function = None
        self.library, self.freshly_compiled = None, False
        fns = None
        if self.backend == "compiled":
            cc_path = _usable_compiler(recipe["compiler"], stacklevel=3)
            res = None
            if cc_path is not None:
                res, _, message = _load_or_fallback(_compile_all, recipe["codes"], recipe["specs"], cc_path,
                                                    cache_directory(), tuple(recipe["flags"]))
                if message is not None:
                    warnings.warn(message, RuntimeWarning, stacklevel=2)
            if res is None:
                self.backend = "casadi"
            else:
                self.library, self.freshly_compiled = res[0][0], any(r[1] for r in res)
                fns = [f for r in res for f in r[2]]
        if fns is None:          # the virtual machine: the serialised block functions
            fns = [ca.Function.deserialize(text) for text in recipe["vm"]]
        self._fns = {"fast": fns[0], "safe": fns[1] if len(fns) > 1 else fns[0]}
        self._calls = {}
        self._lock = threading.Lock()

    def _caller(self, which, nblocks, threads):
        """Buffer and runner for ``nblocks`` blocks (a multiple of ``threads``)."""
        key = (which, nblocks, threads)
        with self._lock:
            hit = self._calls.get(key)
            if hit is None:
                base = self._fns[which]
                per = nblocks // threads
                fn = base if per == 1 else base.map(f"sweep_{which}_{per}", "serial", per, [1], [])
                if threads > 1:
                    # one thread per share of the blocks (not one per block)
                    fn = fn.map(f"sweep_{which}_{per}_t{threads}", "thread", threads, [1], [],
                                {"max_num_threads": threads})
                hit = self._calls[key] = fn.buffer()
        return hit

    def __call__(self, f, param_values, *, threads=1, chunk=DEFAULT_CHUNK):
        """Frequency response at the frequencies ``f``.

        Parameters
        ----------
        f : array_like of float
            Frequencies in Hz (any shape; flattened).
        param_values : array_like of float
            Parameter vector in the order of :attr:`parameters` (SI units).
        threads : int
            Number of threads evaluating blocks concurrently.
        chunk : int
            Points per call into CasADi; bounds the temporary memory.

        Returns
        -------
        ndarray of complex, shape ``(len(f), n_out, n_in)``
            ``H[k, i, j]`` from input ``j`` to output ``i`` at ``f[k]``.
        """
        f, pv, threads = _call_arguments(f, param_values, threads, self.n_params, self.parameters, self.source)
        pout, k = self.shape
        H = np.empty((f.size, pout, k), dtype=complex)
        if f.size == 0 or pout * k == 0:
            H[...] = 0.0
            return H
        flags = np.zeros(f.size) if self._flagged else None
        self._sweep("fast", f, pv, H, flags, threads, chunk)
        self.last_recomputed = 0
        if flags is not None:
            redo = np.flatnonzero(flags)
            if redo.size:
                Hs = np.empty((redo.size, pout, k), dtype=complex)
                self._sweep("safe", np.ascontiguousarray(f[redo]), pv, Hs, None, threads, chunk)
                H[redo] = Hs
                self.last_recomputed = int(redo.size)
        return H

    def _sweep(self, which, f, pv, H, flags, threads, chunk):
        pout, k = self.shape
        B = self.block
        nfull = max(1, -(-max(1, int(chunk)) // B))
        if threads > 1:
            nfull = -(-nfull // threads) * threads
        width = 2 * pout * k
        flat = H.reshape(-1).view(float)  # point-major, (Re, Im) interleaved
        pv_view = memoryview(pv)
        start = 0
        while start < f.size:
            todo = f.size - start
            nb = -(-todo // B)
            if nb < nfull:
                # a power of two: few distinct (cached) sweep functions for the tails
                nb = min(nfull, 1 << (nb - 1).bit_length())
            nb = -(-min(nb, nfull) // threads) * threads
            npts = nb * B
            buf, run = self._caller(which, nb, threads)
            if todo >= npts:
                fin = f[start:start + npts]
                res = flat[start * width:(start + npts) * width]
                fl = flags[start:start + npts] if flags is not None else None
            else:
                fin = np.full(npts, f[-1])
                fin[:todo] = f[start:]
                res = np.empty(npts * width)
                fl = np.empty(npts) if flags is not None else None
            buf.set_arg(0, memoryview(fin))
            buf.set_arg(1, pv_view)
            buf.set_res(0, memoryview(res))
            if fl is not None:
                buf.set_res(1, memoryview(fl))
            run()
            if todo < npts:
                flat[start * width:] = res[:todo * width]
                if flags is not None:
                    flags[start:] = fl[:todo]
            start += npts


def _usable_compiler(compiler, stacklevel=2):
    """The path of ``compiler`` if it is found and runs; else ``None``, with one warning."""
    cc_path = shutil.which(compiler)
    if cc_path is None:
        warnings.warn(f"no C compiler ({compiler!r}) found: using the CasADi virtual machine "
                      "(backend='casadi'), which is slower", RuntimeWarning, stacklevel=stacklevel + 1)
        return None
    try:
        _compiler_id(cc_path)
    except BackendError as err:
        warnings.warn(f"the C compiler ({compiler!r}) does not work ({err}): using the CasADi virtual machine "
                      "(backend='casadi'), which is slower", RuntimeWarning, stacklevel=stacklevel + 1)
        return None
    return cc_path


def build_evaluator(assembly, backend="compiled", *, source="<model>", cache_dir=None, inputs=None,
                    outputs=None, solver="lu", block=DEFAULT_BLOCK, compiler="cc", flags=COMPILE_FLAGS,
                    fast_pivots=True, lockstep=True):
    """Build a CasADi evaluator of ``H(f) = C_R T^{-1} A + C_X``.

    Parameters
    ----------
    assembly : Assembly
        Assembled model (sympy ``T``, ``A``, ``C_R``, ``C_X`` in ``s`` and the parameters).
    backend : {"compiled", "casadi"}
        Generated C compiled and loaded (default), or CasADi's virtual machine.
        Without a C compiler ``"compiled"`` falls back to ``"casadi"`` with a warning.
    source : str
        Model file name for error messages.
    cache_dir : str or path, optional
        Directory of compiled libraries; default :func:`cache_directory`.
    inputs, outputs : sequence of str or int, optional
        Columns (input channels) and rows (output channels) of ``H``; default all.
    solver : str
        Linear solve, see :func:`build_point_function`.
    block : int
        Points per compiled block.
    compiler : str
        C compiler command.
    flags : sequence of str
        Compiler flags of the shared library.
    fast_pivots : bool
        Invert the elimination's pivots with one division, recomputing (with
        Smith's algorithm) the points where a pivot's ``|p|^2`` over- or
        underflows; ``False`` uses Smith's algorithm everywhere (slower).
    lockstep : bool
        Compile the point function as C that evaluates
        :data:`~e2esus.backends.lanes.POINTS` points at once with their
        instructions interleaved (:mod:`e2esus.backends.lanes`; same values
        bit for bit, faster); used when ``block`` is a multiple of it.

    Returns
    -------
    CasadiEvaluator
        Callable ``ev(f, param_values, *, threads=1, chunk=4096)`` returning a
        complex array ``(len(f), n_out, n_in)``; ``f`` in Hz.

    Raises
    ------
    ModelError
        A free symbol of the matrices is neither ``s`` nor a parameter.
    BackendError
        An expression cannot be translated.  (If compilation or loading
        fails, the evaluator falls back to the CasADi VM with one warning.)
    """
    if backend not in ("compiled", "casadi"):
        raise BackendError(f"unknown backend {backend!r} (use 'compiled' or 'casadi')")
    t0 = time.perf_counter()
    in_idx = _select(list(assembly.inputs), inputs, "inputs", source)
    out_idx = _select(list(assembly.outputs), outputs, "outputs", source)
    fast = solver == "lu" and fast_pivots
    parts = build_point_function(assembly, source=source, inputs=in_idx, outputs=out_idx, solver=solver,
                                 parts=True, fast=fast)
    # the interleaved code only pays in C; it needs blocks of whole lockstep groups
    n_lock = lanes.POINTS if lockstep and backend == "compiled" and int(block) % lanes.POINTS == 0 else 1
    blk = parts.block(int(block), lockstep=n_lock)
    safe_blk = None
    if fast:
        safe_parts = build_point_function(assembly, source=source, inputs=in_idx, outputs=out_idx,
                                          solver=solver, parts=True, name=_FUNC_NAME + "_safe")
        safe_blk = safe_parts.block(int(block), name=_BLOCK_NAME + "_safe")
        point = safe_parts.composed()
    else:
        point = parts.composed()
    return evaluator_from_parts(parts, blk, safe_blk, point, backend, block=block, compiler=compiler,
                                cache_dir=cache_dir, flags=flags, shape=(len(out_idx), len(in_idx)),
                                n_params=len(assembly.parameters), parameters=assembly.parameters,
                                inputs=[assembly.inputs[i] for i in in_idx],
                                outputs=[assembly.outputs[i] for i in out_idx], source=source, t0=t0)


def evaluator_from_parts(parts, blk, safe_blk, point, backend, *, block, compiler, cache_dir, flags, shape,
                         n_params, parameters, inputs, outputs, source, t0):
    """A :class:`CasadiEvaluator` of block functions: compiled, cached and loaded, or on the VM.

    Parameters
    ----------
    parts : PointFunctions
        The point functions ``blk`` was made from (its lockstep variant, instruction count).
    blk, safe_blk : casadi.Function
        Block functions ``(f[1 x block], q) -> out[, bad]``; ``safe_blk`` (or
        ``None``) recomputes flagged points.
    point : casadi.Function
        One point, kept on the evaluator.
    backend : {"compiled", "casadi"}
    block : int
    compiler : str
    cache_dir : path or None
    flags : sequence of str
        Compiler flags.
    shape : (int, int)
        ``(rows, columns)`` of one point's complex output.
    n_params : int
        Length of the vector ``q``.
    parameters : sequence
        Names of ``q``'s entries, for error messages.
    inputs, outputs : sequence of str
        Channel names.
    source : str
    t0 : float
        ``time.perf_counter()`` at the start of the build.

    Returns
    -------
    CasadiEvaluator
    """
    cc_path = _usable_compiler(compiler, stacklevel=4) if backend == "compiled" else None
    if cc_path is None:
        backend = "casadi"
    flags = large_function_flags(flags, parts.point.n_instructions())
    lib = None
    fresh = False
    fn, safe_fn = blk, safe_blk
    if backend == "compiled":
        # the fast function (with its lockstep variant) and the safe one in libraries of their own: the two
        # compile at once on two cores
        groups = [[blk]] + ([[safe_blk]] if safe_blk is not None else [])
        codes = [_generate_code(g, [parts.lockstep] if parts.lockstep and k == 0 else []) for k, g in enumerate(groups)]
        specs = [([f.name() for f in g], [_signature(f) for f in g]) for g in groups]
        res, _, message = _load_or_fallback(_compile_all, codes, specs, cc_path,
                                            cache_dir if cache_dir is not None else cache_directory(), tuple(flags))
        if message is not None:
            warnings.warn(message, RuntimeWarning, stacklevel=3)
        if res is None:
            backend = "casadi"
        else:
            lib, fresh, loaded = res[0]
            fn = loaded[0]
            if safe_blk is not None:
                safe_fn = res[1][2][0]
                fresh = fresh or res[1][1]
    ev = CasadiEvaluator(fn, block, n_params, shape, backend, inputs, outputs, parameters,
                         time.perf_counter() - t0, lib, point, source, safe_fn)
    ev.freshly_compiled = fresh
    # what rebuilds the evaluator in another process or on another machine (see CasadiEvaluator.__getstate__)
    ev._recipe = {"vm": [f.serialize() for f in [blk] + ([safe_blk] if safe_blk is not None else [])],
                  "point": point.serialize()}
    if backend == "compiled":
        ev._recipe.update(codes=codes, specs=specs, flags=tuple(flags), compiler=compiler)
    return ev


#: Point functions of more than this many instructions are compiled with ``-O1`` instead of ``-O3``.
LARGE_FUNCTION = 20_000


def large_function_flags(flags, n_instructions):
    """The compiler flags for a point function of ``n_instructions`` (default flags only).

    GCC's optimisation of one straight-line function grows much faster than
    its length: for the 3-D quadruple suspension (79 000 instructions, the
    lockstep variants twice that each) ``-O3`` takes about ten minutes and
    ``-O1`` one to two, for code that runs 1.7 times slower (measured in
    ``benchmarks/RESULTS.md``).  Such a function also gets only the wide
    (AVX2) lockstep variant; without AVX2 CasADi's own scalar code runs.  Above :data:`LARGE_FUNCTION` instructions
    the default ``-O3`` becomes ``-O1``; flags chosen by the caller are kept.
    """
    flags = tuple(flags)
    if flags != COMPILE_FLAGS or int(n_instructions) <= LARGE_FUNCTION:
        return flags
    return tuple("-O1" if f == "-O3" else f for f in flags)


# ----------------------------------------------------------------------------
# one structure, every selection
# ----------------------------------------------------------------------------
#: Solve directions of the elimination: ``C_R (T^{-1} A)`` and ``(T^{-T} C_R^T)^T A``.
DIRECTIONS = ("forward", "transposed")

#: Version of the layout of the structure libraries' index files (part of their key).
_INDEX_VERSION = 2


def solve_direction(n_out, n_in):
    """Direction in which a selection of ``n_out`` outputs and ``n_in`` inputs is solved.

    :func:`build_point_function` solves for the smaller of the two sets:
    ``"transposed"`` (the output rows are the right-hand sides) when
    ``n_out < n_in``, else ``"forward"``.
    """
    return "transposed" if int(n_out) < int(n_in) else "forward"


class StructureLayout:
    """What a structure library computes, beyond its code: shape and flag groups.

    Attributes
    ----------
    direction : str
        ``"forward"`` or ``"transposed"``.
    shape : (int, int)
        ``(n_out, n_in)`` of the whole map.
    groups : tuple of tuple
        Flag groups in the order of the output ``bad`` (empty without range
        flags): ``("T",)`` (translation of ``T``), ``("pivots",)`` (pivots of
        the elimination), ``("in", j)`` (column ``j`` of ``A``), ``("out", i)``
        (row ``i`` of ``C_R``) and ``("cx", i, j)`` (entry of ``C_X``).
    a_cols, cr_rows : frozenset of int
        Columns of ``A`` and rows of ``C_R`` with a structurally nonzero entry.
    """

    def __init__(self, direction, shape, groups, a_cols, cr_rows):
        self.direction = direction
        self.shape = tuple(int(x) for x in shape)
        self.groups = tuple(tuple(g) for g in groups)
        self.a_cols = frozenset(int(j) for j in a_cols)
        self.cr_rows = frozenset(int(i) for i in cr_rows)

    def group_indices(self, out_idx, in_idx):
        """Positions in ``bad`` of the flag groups a selection checks.

        They hold exactly the flags :func:`build_point_function` sums into
        ``bad`` for the selection ``out_idx x in_idx``: those of ``T``, of the
        pivots if that function eliminates at all (some selected row of
        ``C_R`` and column of ``A`` are structurally nonzero), and those of
        the selected columns of ``A``, rows of ``C_R`` and entries of ``C_X``.
        """
        outs, ins = set(out_idx), set(in_idx)
        solves = bool(outs & self.cr_rows) and bool(ins & self.a_cols)
        keep = []
        for g, key in enumerate(self.groups):
            kind = key[0]
            if (kind == "T" or (kind == "pivots" and solves) or (kind == "in" and key[1] in ins)
                    or (kind == "out" and key[1] in outs)
                    or (kind == "cx" and key[1] in outs and key[2] in ins)):
                keep.append(g)
        return keep

    def to_json(self):
        """A JSON-able dict (see :meth:`from_json`)."""
        return {"direction": self.direction, "shape": list(self.shape), "groups": [list(g) for g in self.groups],
                "a_cols": sorted(self.a_cols), "cr_rows": sorted(self.cr_rows)}

    @classmethod
    def from_json(cls, data):
        """The layout :meth:`to_json` wrote."""
        return cls(data["direction"], data["shape"], data["groups"], data["a_cols"], data["cr_rows"])


class StructureParts(PointFunctions):
    """:class:`PointFunctions` of every output and input in one solve direction.

    ``point(f, c) -> H[, bad]`` computes all ``n_out x n_in`` entries as
    :func:`build_point_function` computes a selection solved in the same
    direction: entry ``(i, j)`` is the same expression, hence the same value
    bit for bit, whichever rows and columns a selection keeps.  With range
    flags, ``bad`` has one entry per flag group of ``layout``, the
    number of that group's flags raised at the point.

    Attributes
    ----------
    layout : StructureLayout
        Direction, shape and flag groups.
    """

    def __init__(self, prep, point, layout):
        super().__init__(prep, point, layout.shape)
        self.layout = layout


def _reciprocal_users(made, groups, f, c):
    """Which of the reciprocals ``made`` the expressions of each group use.

    Parameters
    ----------
    made : list of CSX
        Reciprocals (their ``re`` and ``im`` nodes are looked for).
    groups : list of list of casadi.SX
        Scalar expressions of each group.
    f, c : casadi.SX
        The symbols the expressions depend on.

    Returns
    -------
    list of int
        Per group, a bit set (bit ``m`` for ``made[m]``).
    """
    seeds = []
    for z in made:
        seeds += [z.re, z.im]
    outs = [ca.densify(ca.SX(x)) for x in seeds] + [ca.densify(ca.vertcat(*g)) if g else ca.SX(0, 1)
                                                   for g in groups]
    fn = ca.Function("e2esus_users", [f, c], outs)
    n_seed = len(seeds)
    n_instr = fn.n_instructions()
    ops = [fn.instruction_id(k) for k in range(n_instr)]
    ins = [fn.instruction_input(k) for k in range(n_instr)]
    res = [fn.instruction_output(k) for k in range(n_instr)]
    # pass 1: the instruction computing each seed (the last one writing the
    # work variable that the seed's output instruction reads)
    writer, seed_of = {}, {}
    for k in range(n_instr):
        if ops[k] == ca.OP_OUTPUT:
            if res[k][0] < n_seed and ins[k][0] in writer:
                w = writer[ins[k][0]]
                seed_of[w] = seed_of.get(w, 0) | (1 << (res[k][0] // 2))
        else:
            for w in res[k]:
                writer[w] = k
    # pass 2: propagate the bits in evaluation order
    bits = {}
    used = [0] * len(groups)
    for k in range(n_instr):
        op = ops[k]
        if op == ca.OP_OUTPUT:
            if res[k][0] >= n_seed:
                used[res[k][0] - n_seed] |= bits.get(ins[k][0], 0)
            continue
        acc = seed_of.get(k, 0)
        if op not in (ca.OP_INPUT, ca.OP_CONST):
            for w in ins[k]:
                if w >= 0:
                    acc |= bits.get(w, 0)
        for w in res[k]:
            bits[w] = acc
    return used


def build_structure_parts(assembly, direction, *, source="<model>", fast=False, name=_FUNC_NAME):
    """The point functions of every output and input, in one solve direction.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    direction : {"forward", "transposed"}
        See :func:`solve_direction`.
    source : str
        Model file name for error messages.
    fast : bool
        As for :func:`build_point_function`; the range flags are summed per
        group (:class:`StructureLayout`).  A flag belongs to every group whose
        expressions use its reciprocal, and to the group whose translation
        made it.
    name : str
        Function name.

    Returns
    -------
    StructureParts
        ``point(f [Hz], c) -> H[2*n_out*n_in][, bad[n_groups]]``, ``H`` with Re
        and Im interleaved, row-major (output, input).
    """
    if direction not in DIRECTIONS:
        raise BackendError(f"unknown solve direction {direction!r} (use {' or '.join(DIRECTIONS)})")
    assembly.check_symbols(source)
    n = assembly.T.rows
    pout, k = len(assembly.outputs), len(assembly.inputs)
    f = ca.SX.sym("f")
    p = ca.SX.sym("p", len(assembly.parameters))
    flags = [] if fast else None
    tr = Translator(assembly.s, assembly.parameters, f, p, source, hoist=True, flags=flags,
                    tables=getattr(assembly, "functions", None))
    made, made_flags, created = [], [], {}
    current = [None]      # the group being translated
    if fast:
        # every range flag of a translation comes from Translator.reciprocal:
        # keep each reciprocal with its flags and the group that made it
        plain = tr.reciprocal

        def reciprocal(value):
            before = len(flags)
            out = plain(value)
            if len(flags) > before:
                created.setdefault(current[0], []).append(len(made))
                made.append(out)
                made_flags.append(flags[before:])
            return out

        tr.reciprocal = reciprocal

    def entries(M, group_of):
        out = {}
        for i in range(M.rows):
            for j in range(M.cols):
                e = M[i, j]
                if e != 0:
                    current[0] = group_of(i, j)
                    out[(i, j)] = tr(e)
        return out

    T = entries(assembly.T, lambda i, j: ("T",))
    A = entries(assembly.A, lambda i, j: ("in", j))
    CR = entries(assembly.C_R, lambda i, j: ("out", i))
    CX = entries(assembly.C_X, lambda i, j: ("cx", i, j))
    if fast and sum(len(fl) for fl in made_flags) != len(flags):
        raise BackendError("a range flag of the translation did not come from Translator.reciprocal")
    c = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    prep_out = ca.vertcat(*tr.hoisted_values) if tr.hoisted_values else ca.SX(0, 1)
    prep = ca.Function(f"{name}_prep", [p], [ca.cse(ca.densify(prep_out))], ["p"], ["c"])

    H = {key: v for key, v in CX.items()}
    pivots = [] if fast else None
    if n and CR and A:
        _lu_products(T, n, A, k, CR, pout, H, direction == "transposed", pivots, False)

    zero = ca.SX(0.0)
    flat = []
    for i in range(pout):
        for b in range(k):
            v = H.get((i, b))
            flat += [v.re, v.im] if v is not None else [zero, zero]
    outs = [ca.densify(ca.vertcat(*flat)) if flat else ca.SX(0, 1)]
    names = ["H"]
    groups = []
    if fast:
        keys = [("T",)] + [("in", j) for j in range(k)] + [("out", i) for i in range(pout)]
        keys += [("cx", i, j) for (i, j) in CX]
        members = {("T",): [x for v in T.values() for x in (v.re, v.im)]}
        for (_, j), v in A.items():
            members.setdefault(("in", j), []).extend((v.re, v.im))
        for (i, _), v in CR.items():
            members.setdefault(("out", i), []).extend((v.re, v.im))
        for key, v in CX.items():
            members[("cx",) + key] = [v.re, v.im]
        used = (_reciprocal_users(made, [members.get(key, []) for key in keys], f, c) if made
                else [0] * len(keys))
        bad = {}
        for key, bitset in zip(keys, used):
            for m in created.get(key, ()):
                bitset |= 1 << m
            fl = [x for m in range(len(made)) if bitset >> m & 1 for x in made_flags[m]]
            if fl or key == ("T",):
                bad[key] = fl
        bad[("pivots",)] = pivots
        groups = [key for key in [("T",), ("pivots",)] + keys[1:] if key in bad]
        sums = []
        for key in groups:
            acc = ca.SX(0.0)
            for x in bad[key]:
                acc = acc + x
            sums.append(acc)
        outs.append(ca.densify(ca.vertcat(*sums)))
        names.append("bad")
    point = ca.Function(name, [f, c], ca.cse(outs), ["f", "c"], names)
    layout = StructureLayout(direction, (pout, k), groups, {j for (_, j) in A}, {i for (i, _) in CR})
    return StructureParts(prep, point, layout)


# -- the cache of structure libraries ----------------------------------------------
_SOURCE_DIGEST = []


def code_generation_modules():
    """The package's source files the code generation depends on: this module's import closure.

    Every ``import`` and ``from ... import`` of the package (at module level or inside functions,
    relative or absolute) is followed from ``compiled.py``; package ``__init__`` files count when a
    name is imported from the package itself.  The structure libraries' key hashes these files, so
    a change to any of them (``ordering.py``, which decides the pivot order, included) builds anew.

    Returns
    -------
    list of pathlib.Path
        Sorted.
    """
    import ast

    root = Path(__file__).resolve().parents[1]          # the e2esus package directory

    def module_file(dotted):
        parts = dotted.split(".")
        if parts[0] != root.name:
            return None
        base = root.joinpath(*parts[1:])
        if base.with_suffix(".py").is_file():
            return base.with_suffix(".py")
        if (base / "__init__.py").is_file():
            return base / "__init__.py"
        return None

    def package_of(path):
        # e2esus/backends/compiled.py and e2esus/backends/__init__.py are both in e2esus.backends
        return ".".join(path.relative_to(root.parent).with_suffix("").parts[:-1])

    seen, todo = set(), [Path(__file__).resolve()]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        pkg = package_of(path)
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[:len(pkg.split(".")) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            for name in targets:
                f = module_file(name)
                if f is not None and f not in seen:
                    todo.append(f.resolve())
    return sorted(seen)


def _source_digest():
    """Digest of the code that generates a structure library (:func:`code_generation_modules`)."""
    if not _SOURCE_DIGEST:
        h = hashlib.sha256()
        for path in code_generation_modules():
            h.update(str(path.name).encode())
            h.update(path.read_bytes())
        _SOURCE_DIGEST.append(h.hexdigest())
    return _SOURCE_DIGEST[0]


def _expr_digests(exprs):
    """Digests of sympy expressions that do not depend on the process (shared sub-trees hashed once)."""
    import sympy as sp

    memo = {}
    keep = []  # ids stay valid while the nodes are alive

    def digest(root):
        stack = [(root, False)]
        while stack:
            e, ready = stack.pop()
            if id(e) in memo:
                continue
            if not e.args:
                text = sp.srepr(e)
            elif not ready:
                stack.append((e, True))
                stack.extend((a, False) for a in e.args if id(a) not in memo)
                continue
            else:
                text = type(e).__name__ + "(" + ",".join(memo[id(a)] for a in e.args) + ")"
            memo[id(e)] = hashlib.blake2b(text.encode(), digest_size=16).hexdigest()
            keep.append(e)
        return memo[id(root)]

    return [digest(sp.sympify(e)) for e in exprs]


def _structure_recipe(assembly, direction, kind, options):
    """Key of a structure library: everything its generated code depends on.

    The assembly's matrices, symbols, channels and tabulated functions, the
    direction, ``kind`` (``"main"`` or ``"safe"``), the build ``options``, the
    compiler, the CasADi and sympy versions and the source of the generating
    modules; a change in any of them gives another key.
    """
    import sympy as sp

    h = hashlib.sha256()

    def put(x):
        b = x if isinstance(x, bytes) else str(x).encode()
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)

    for x in ("e2esus-structure", _INDEX_VERSION, direction, kind, repr(options), ca.__version__, sp.__version__,
              _source_digest(), repr((lanes.POINTS, lanes._BASE, lanes._WIDE))):
        put(x)
    put(repr(list(assembly.inputs)))
    put(repr(list(assembly.outputs)))
    for M in (assembly.T, assembly.A, assembly.C_R, assembly.C_X):
        put(repr(M.shape))
        for d in _expr_digests(list(M)):
            put(d)
    for d in _expr_digests([assembly.s, *assembly.parameters]):
        put(d)
    for name, tab in sorted((getattr(assembly, "functions", None) or {}).items()):
        put(name)
        for attr in ("logf", "re_values", "im_values"):
            v = getattr(tab, attr, None)
            put(np.ascontiguousarray(np.asarray(v, dtype=float)).tobytes() if v is not None else "-")
    return h.hexdigest()[:24]


def _compile_all(codes, cc_path, cache_dir, flags=COMPILE_FLAGS, jobs=2, rebuild=False):
    """Compile the sources not in the cache yet (or all, if ``rebuild``), up to ``jobs`` compilers at once.

    A library counts as in the cache only if its checksum is verified (:func:`_verified`).

    Parameters
    ----------
    codes : list of str
        C sources.
    cc_path : str
        The C compiler.
    cache_dir : str or path
        Cache directory (see :func:`_compile`).
    flags : sequence of str
        Compiler flags.
    jobs : int
        Compiler processes running concurrently.
    rebuild : bool
        Compile even the libraries found in the cache.

    Returns
    -------
    list of (pathlib.Path, bool)
        Per source, the library and whether this call compiled it.
    """
    libs = [_library_path(code, cc_path, cache_dir, flags) for code in codes]
    todo = {}
    for lib, code in zip(libs, codes):
        if lib not in todo and (rebuild or not _verified(lib)):
            todo[lib] = (code, tuple(flags))
    if todo:
        _build_libraries(todo, cc_path, cache_dir, jobs)
    first = {}
    for t, lib in enumerate(libs):
        first.setdefault(lib, t)
    return [(lib, lib in todo and first[lib] == t) for t, lib in enumerate(libs)]


def _read_index(path):
    """The index ``path`` (a dict), or ``None`` if it is missing, unreadable or its library is gone."""
    try:
        data = json.loads(Path(path).read_text())
        lib = Path(path).parent / data["library"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if data.get("version") != _INDEX_VERSION or not lib.exists():
        return None
    data["library"] = lib
    return data


def _write_index(path, data):
    """Write the index ``path`` atomically."""
    atomic_write(path, lambda fh: json.dump(data, fh))


# -- evaluation ------------------------------------------------------------------------
class _Runner:
    """The block functions of one solve direction (fast and Smith) with their sweep buffers."""

    def __init__(self, layout, main_fn, block, flagged, safe_fn, library=None):
        self.layout = layout
        self.flagged = bool(flagged)
        self.block = int(block)
        self.library = library
        self._fns = {"fast": main_fn}
        self._make_safe = safe_fn        # returns the Smith function (made on first use)
        pout, k = layout.shape
        self.width = 2 * pout * k
        self.n_bad = len(layout.groups) if self.flagged else 0
        self._calls = {}
        self._lock = threading.Lock()

    def _fn(self, which):
        fn = self._fns.get(which)
        if fn is None:   # the Smith function, made on first use
            fn = self._fns[which] = self._make_safe()
        return fn

    def caller(self, which, nblocks, threads):
        """Buffer and runner for ``nblocks`` blocks (as :meth:`CasadiEvaluator._caller`)."""
        key = (which, nblocks, threads)
        with self._lock:
            hit = self._calls.get(key)
        if hit is None:
            base = self._fn(which)
            per = nblocks // threads
            fn = base if per == 1 else base.map(f"sweep_{which}_{per}", "serial", per, [1], [])
            if threads > 1:
                # one thread per share of the blocks (not one per block)
                fn = fn.map(f"sweep_{which}_{per}_t{threads}", "thread", threads, [1], [],
                            {"max_num_threads": threads})
            with self._lock:
                hit = self._calls.setdefault(key, fn.buffer())
        return hit

    def sweep(self, which, f, pv, threads, chunk, sink, direct=None):
        """Evaluate ``which`` (``"fast"`` or ``"safe"``) at ``f``, chunk by chunk.

        Parameters
        ----------
        which : {"fast", "safe"}
            The function.
        f : ndarray of float
            Frequencies in Hz (contiguous).
        pv : ndarray of float
            Parameter vector (SI units).
        threads, chunk : int
            As for :meth:`CasadiEvaluator.__call__`; chunks, blocks and threads
            are chosen as there.
        sink : callable
            ``sink(start, count, res, bad, in_place)`` receives each chunk:
            ``res`` holds ``count`` points of :attr:`width` doubles, ``bad``
            ``count`` points of :attr:`n_bad` group flags (``None`` for
            ``"safe"`` or without flags); ``in_place`` is True when ``res``
            is the chunk's part of ``direct``.
        direct : ndarray of float, optional
            ``len(f) * width`` doubles the results are written into where a
            chunk is whole (no copy).
        """
        B = self.block
        nfull = max(1, -(-max(1, int(chunk)) // B))
        if threads > 1:
            nfull = -(-nfull // threads) * threads
        flagged = which == "fast" and self.flagged
        pv_view = memoryview(pv)
        width = self.width
        start = 0
        while start < f.size:
            todo = f.size - start
            nb = -(-todo // B)
            if nb < nfull:
                # a power of two: few distinct (cached) sweep functions for the tails
                nb = min(nfull, 1 << (nb - 1).bit_length())
            nb = -(-min(nb, nfull) // threads) * threads
            npts = nb * B
            buf, run = self.caller(which, nb, threads)
            whole = todo >= npts
            if whole:
                fin = f[start:start + npts]
            else:
                fin = np.full(npts, f[-1])
                fin[:todo] = f[start:]
            in_place = whole and direct is not None
            res = direct[start * width:(start + npts) * width] if in_place else np.empty(npts * width)
            fl = np.empty(npts * self.n_bad) if flagged else None
            buf.set_arg(0, memoryview(fin))
            buf.set_arg(1, pv_view)
            buf.set_res(0, memoryview(res))
            if fl is not None:
                buf.set_res(1, memoryview(fl))
            run()
            sink(start, min(todo, npts), res, fl, in_place)
            start += npts


class StructureEvaluator:
    """``H(f)`` of every output and input of one assembly, serving any channel selection.

    Not constructed directly in the package; see :func:`structure_evaluator`.
    For each solve direction (:func:`solve_direction`) one library computes
    every output and input (:func:`build_structure_parts`); a selection is
    served by slicing the map of its direction, with the values, bit for
    bit, of :func:`build_evaluator` for that selection (which solves in the
    same direction, and whose every entry is the same expression).  So a
    model structure is compiled once, in at most two libraries (built
    together by :meth:`prepare`), whatever selections are asked for later;
    the Smith-algorithm libraries that recompute points whose pivots left
    the safe range are compiled the first time such a point occurs.

    The libraries are cached in the cache directory under the code's hash,
    as :func:`build_evaluator`'s, and found again through small index files
    keyed by everything the code depends on (``_structure_recipe``), so
    that a new process loads them without translating the model again.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    backend : {"compiled", "casadi"}
        As for :func:`build_evaluator` (``"compiled"`` falls back to
        ``"casadi"``, with a warning, without a C compiler).
    source : str
        Model file name for error messages.
    cache_dir : str or path, optional
        Directory of compiled libraries; default :func:`cache_directory`.
    block, compiler, flags, fast_pivots, lockstep
        As for :func:`build_evaluator`.
    together : bool
        Build both directions at the first request (default), so that no
        later selection builds anything; otherwise each direction when a
        selection first needs it.

    Attributes
    ----------
    backend : str
        ``"compiled"`` or ``"casadi"``.
    inputs, outputs : tuple of str
        All channel names.
    parameters : tuple of sympy.Symbol
        Order of the parameter vector.
    builds : int
        Libraries this evaluator compiled (0 when all were in the cache).
    generated : int
        Functions it generated from the model (0 when all came from the cache).
    build_time : float
        Seconds spent generating, compiling and loading, in all.

    Notes
    -----
    Like :class:`CasadiEvaluator`, a selection's evaluator must not be
    called from several Python threads at once; use ``threads=`` instead.
    """

    def __init__(self, assembly, backend="compiled", *, source="<model>", cache_dir=None, block=DEFAULT_BLOCK,
                 compiler="cc", flags=COMPILE_FLAGS, fast_pivots=True, lockstep=True, together=True):
        if backend not in ("compiled", "casadi"):
            raise BackendError(f"unknown backend {backend!r} (use 'compiled' or 'casadi')")
        self._asm = assembly
        self.together = bool(together)
        self.source = source
        self.inputs = tuple(assembly.inputs)
        self.outputs = tuple(assembly.outputs)
        self.parameters = tuple(assembly.parameters)
        self.n_params = len(self.parameters)
        self.block = int(block)
        self._cache_dir = cache_dir
        self._flags = tuple(flags)
        self._fast = bool(fast_pivots)
        self.builds = 0
        self.generated = 0
        self.build_time = 0.0
        self.backend = backend
        self._cc = None
        self._temp_dir = None      # the temporary cache used when the cache directory cannot be written
        if backend == "compiled":
            self._cc = _usable_compiler(compiler, stacklevel=3)
            if self._cc is None:
                self.backend = "casadi"
        self._n_lock = (lanes.POINTS if lockstep and self.backend == "compiled" and self.block % lanes.POINTS == 0
                        else 1)
        self._runners = {}
        self._selections = {}
        self._recipes = {}
        self._lock = threading.RLock()

    # -- building -------------------------------------------------------------
    @property
    def cache_dir(self):
        """The directory of the compiled libraries (``None`` for the VM)."""
        if self.backend != "compiled":
            return None
        if self._temp_dir is not None:
            return self._temp_dir
        return Path(self._cache_dir) if self._cache_dir is not None else cache_directory()

    def _names(self, direction, kind):
        tag = ("" if direction == "forward" else "_T") + ("" if kind == "main" else "_safe")
        return _FUNC_NAME + tag, _BLOCK_NAME + tag

    def _index_path(self, direction, kind):
        key = self._recipes.get((direction, kind))
        if key is None:
            options = (self.block, self._n_lock, self._fast if kind == "main" else False, self._flags,
                       self._cc, _compiler_id(self._cc))
            key = self._recipes[(direction, kind)] = _structure_recipe(self._asm, direction, kind, options)
        return self.cache_dir / f"e2esus_{key}.json"

    def _generate(self, direction, kind):
        """``(layout, block function, C code or None)`` of a direction's main or Smith function."""
        fast = self._fast and kind == "main"
        point_name, block_name = self._names(direction, kind)
        parts = build_structure_parts(self._asm, direction, source=self.source, fast=fast, name=point_name)
        blk = parts.block(self.block, name=block_name, lockstep=self._n_lock if kind == "main" else 1)
        code = None
        if self.backend == "compiled":
            code = _generate_code([blk], [parts.lockstep] if parts.lockstep else [])
        self.generated += 1
        return parts.layout, blk, code

    def _build(self, jobs):
        """Generate, compile and load ``jobs`` (list of ``(direction, kind)``); return ``{job: (layout, fn, lib)}``.

        A library is loaded only if its checksum and its function's signature
        check out; otherwise it is rebuilt (once).  If the cache directory
        cannot be written the libraries go to a temporary directory; if
        nothing can be compiled (or loaded) the functions run in the CasADi
        virtual machine.  Either is said in one warning, after which this
        evaluator stays with its choice.
        """
        out, missing = {}, []
        for job in jobs:
            if self.backend == "compiled":
                idx = _read_index(self._index_path(*job))
                if idx is not None:
                    try:
                        layout = StructureLayout.from_json(idx["layout"])
                        fns = _load(idx["library"], [idx["function"]], [idx["signature"]])
                    except (KeyError, TypeError, ValueError):
                        fns = None
                    if fns is not None:
                        out[job] = (layout, fns[0], idx["library"])
                        continue
            missing.append(job)
        made = {job: self._generate(*job) for job in missing}
        if self.backend == "compiled" and missing:
            specs = [([made[job][1].name()], [_signature(made[job][1])]) for job in missing]
            res, used, message = _load_or_fallback(_compile_all, [made[job][2] for job in missing], specs,
                                                   self._cc, self.cache_dir, self._flags)
            if message is not None:
                warnings.warn(message, RuntimeWarning, stacklevel=4)
            if res is None:
                self.backend = "casadi"
            else:
                if used != self.cache_dir:
                    self._temp_dir = Path(used)
                for job, (lib, fresh, fns) in zip(missing, res):
                    layout, blk, _ = made[job]
                    self.builds += int(fresh)
                    try:
                        _write_index(self._index_path(*job),
                                     {"version": _INDEX_VERSION, "library": lib.name, "function": blk.name(),
                                      "signature": _signature(blk), "layout": layout.to_json()})
                    except OSError:
                        pass    # the index only saves the next process the translation
                    out[job] = (layout, fns[0], lib)
                return out
        return {**out, **{job: (m[0], m[1], None) for job, m in made.items()}}

    def prepare(self, directions=DIRECTIONS):
        """Build (or load from the cache) the main libraries of ``directions`` now.

        Parameters
        ----------
        directions : iterable of str
            Solve directions (:data:`DIRECTIONS`); those not loaded yet are
            generated and compiled together (two compiler processes).

        Returns
        -------
        StructureEvaluator
            ``self``.
        """
        directions = list(dict.fromkeys(directions))
        for d in directions:
            if d not in DIRECTIONS:
                raise BackendError(f"unknown solve direction {d!r} (use {' or '.join(DIRECTIONS)})")
        with self._lock:
            want = [d for d in directions if d not in self._runners]
            if not want:
                return self
            t0 = time.perf_counter()
            built = self._build([(d, "main") for d in want])
            for d in want:
                layout, fn, lib = built[(d, "main")]
                self._runners[d] = _Runner(layout, fn, self.block, self._fast,
                                           safe_fn=(lambda d=d: self._safe(d)), library=lib)
            self.build_time += time.perf_counter() - t0
        return self

    def _safe(self, direction):
        with self._lock:
            t0 = time.perf_counter()
            _, fn, _ = self._build([(direction, "safe")])[(direction, "safe")]
            self.build_time += time.perf_counter() - t0
        return fn

    def runner(self, direction):
        """The ``_Runner`` of ``direction``, built on first use (with the other one if ``together``)."""
        hit = self._runners.get(direction)
        if hit is None:
            self.prepare(DIRECTIONS if self.together else [direction])
            hit = self._runners[direction]
        return hit

    @property
    def libraries(self):
        """``{direction: path}`` of the main libraries loaded so far (``None`` for the VM)."""
        return {d: r.library for d, r in self._runners.items()}

    # -- selections ---------------------------------------------------------
    def select(self, outputs=None, inputs=None):
        """The evaluator of one selection (made once per selection, then kept here).

        Parameters
        ----------
        outputs, inputs : sequence of str or int, optional
            Output rows and input columns (names or indices); default all.

        Returns
        -------
        SelectionEvaluator
        """
        out_idx = tuple(_select(list(self.outputs), outputs, "outputs", self.source))
        in_idx = tuple(_select(list(self.inputs), inputs, "inputs", self.source))
        key = (out_idx, in_idx)
        with self._lock:
            hit = self._selections.get(key)
            if hit is None:
                hit = self._selections[key] = SelectionEvaluator(self, out_idx, in_idx)
        return hit

    def __call__(self, f, param_values, *, outputs=None, inputs=None, threads=1, chunk=DEFAULT_CHUNK):
        """``select(outputs, inputs)(f, param_values, threads=threads, chunk=chunk)``."""
        return self.select(outputs, inputs)(f, param_values, threads=threads, chunk=chunk)


class SelectionEvaluator:
    """Evaluator of one selection of outputs and inputs, served by a :class:`StructureEvaluator`.

    Called like :class:`CasadiEvaluator`; made by :meth:`StructureEvaluator.select`.

    Attributes
    ----------
    structure : StructureEvaluator
        The evaluator of every channel this one slices.
    inputs, outputs : tuple of str
        Channel names of the columns and rows of ``H``.
    input_indices, output_indices : tuple of int
        Their positions in the assembly's inputs and outputs.
    direction : str
        Solve direction (:func:`solve_direction`).
    shape : (int, int)
        ``(n_out, n_in)``.
    parameters : tuple of sympy.Symbol
        Order of the parameter vector.
    last_recomputed : int
        Points of the last call recomputed with Smith's algorithm.
    """

    def __init__(self, structure, out_idx, in_idx):
        self.structure = structure
        self.output_indices = tuple(out_idx)
        self.input_indices = tuple(in_idx)
        self.outputs = tuple(structure.outputs[i] for i in out_idx)
        self.inputs = tuple(structure.inputs[j] for j in in_idx)
        self.parameters = structure.parameters
        self.n_params = structure.n_params
        self.shape = (len(out_idx), len(in_idx))
        self.direction = solve_direction(*self.shape)
        self.source = structure.source
        self.last_recomputed = 0
        self._groups = None
        self._whole = (self.output_indices == tuple(range(len(structure.outputs)))
                       and self.input_indices == tuple(range(len(structure.inputs))))

    @property
    def backend(self):
        """``"compiled"`` or ``"casadi"``."""
        return self.structure.backend

    @property
    def library(self):
        """The compiled library serving this selection (``None`` for the VM)."""
        return self.structure.runner(self.direction).library

    def __call__(self, f, param_values, *, threads=1, chunk=DEFAULT_CHUNK):
        """Frequency response at the frequencies ``f``.

        Parameters
        ----------
        f : array_like of float
            Frequencies in Hz (any shape; flattened).
        param_values : array_like of float
            Parameter vector in the order of :attr:`parameters` (SI units).
        threads : int
            Number of threads evaluating blocks concurrently.
        chunk : int
            Points per call into CasADi; bounds the temporary memory (the
            whole map of a chunk is computed before it is sliced).

        Returns
        -------
        ndarray of complex, shape ``(len(f), n_out, n_in)``
            ``H[k, i, j]`` from input ``j`` to output ``i`` at ``f[k]``.
        """
        f, pv, threads = _call_arguments(f, param_values, threads, self.n_params, self.parameters, self.source)
        pout, k = self.shape
        H = np.empty((f.size, pout, k), dtype=complex)
        self.last_recomputed = 0
        if f.size == 0 or pout * k == 0:
            H[...] = 0.0
            return H
        run = self.structure.runner(self.direction)
        if self._groups is None:
            self._groups = run.layout.group_indices(self.output_indices, self.input_indices)
        P, K = run.layout.shape
        rows = np.asarray(self.output_indices)[:, None]
        cols = np.asarray(self.input_indices)[None, :]
        redo = np.zeros(f.size, dtype=bool) if run.flagged else None

        def sweep(which, fk, target):
            def sink(start, count, res, bad, in_place):
                if not in_place:
                    full = res[:count * run.width].view(complex).reshape(count, P, K)
                    target[start:start + count] = full if self._whole else full[:, rows, cols]
                if bad is not None and self._groups:
                    groups = bad[:count * run.n_bad].reshape(count, run.n_bad)[:, self._groups]
                    redo[start:start + count] = np.any(groups != 0, axis=1)

            direct = target.reshape(-1).view(float) if self._whole else None
            run.sweep(which, fk, pv, threads, chunk, sink, direct)

        sweep("fast", f, H)
        if redo is not None:
            again = np.flatnonzero(redo)
            if again.size:
                Hs = np.empty((again.size, pout, k), dtype=complex)
                sweep("safe", np.ascontiguousarray(f[again]), Hs)
                H[again] = Hs
                self.last_recomputed = int(again.size)
        return H


def structure_evaluator(assembly, backend="compiled", *, source="<model>", cache_dir=None, together=False,
                        block=DEFAULT_BLOCK, compiler="cc", flags=COMPILE_FLAGS, fast_pivots=True, lockstep=True):
    """The :class:`StructureEvaluator` of an assembly, kept on it.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.  If it has ``cached`` (:meth:`Assembly.cached`) the
        evaluator is kept there under ``("evaluator", backend, "structure",
        options)``, so that every selection of every model built on it shares
        one evaluator and its libraries.
    backend : {"compiled", "casadi"}
        As for :func:`build_evaluator`.
    source : str
        Model file name for error messages.
    cache_dir : str or path, optional
        Directory of compiled libraries; default :func:`cache_directory`.
    together : bool
        See :class:`StructureEvaluator`.  Default ``False``: only the
        direction a selection is solved in is built (half the first build;
        a later selection in the other direction builds it once).
    block, compiler, flags, fast_pivots, lockstep
        As for :func:`build_evaluator`.

    Returns
    -------
    StructureEvaluator
        Nothing is built before a selection is first evaluated (or
        :meth:`StructureEvaluator.prepare` is called).
    """
    def build():
        return StructureEvaluator(assembly, backend, source=source, cache_dir=cache_dir, block=block,
                                  compiler=compiler, flags=flags, fast_pivots=fast_pivots, lockstep=lockstep,
                                  together=together)

    cached = getattr(assembly, "cached", None)
    if cached is None:
        ev = build()
    else:
        key = ("evaluator", backend, "structure", None if cache_dir is None else str(cache_dir), int(block),
               compiler, tuple(flags), bool(fast_pivots), bool(lockstep), bool(together))
        ev = cached(key, build)
    return ev


def selection_evaluator(assembly, backend="compiled", *, source="<model>", inputs=None, outputs=None, **options):
    """Evaluator of one selection, served by the assembly's :func:`structure_evaluator`.

    Same values, bit for bit, as ``build_evaluator(assembly, backend,
    inputs=inputs, outputs=outputs)``, but every selection of one assembly
    is served by the same two libraries, built at the first evaluation: a
    second selection compiles nothing.  For a large model whose whole map
    costs more than ``WHOLE_MAP_LIMIT`` per point it is
    :func:`build_evaluator` of the selection itself (its own library,
    cached like every other); :func:`e2esus.backends.route.selection_evaluator`,
    the models' route, gives such a model the fixed kernel instead.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    backend : {"compiled", "casadi"}
        As for :func:`build_evaluator`.
    source : str
        Model file name for error messages.
    inputs, outputs : sequence of str or int, optional
        Columns and rows of ``H``; default all.
    **options
        Passed to :func:`structure_evaluator`.

    Returns
    -------
    SelectionEvaluator
    """
    if whole_map_cost(assembly) > WHOLE_MAP_LIMIT:
        keep = {k: v for k, v in options.items() if k in ("cache_dir", "block", "compiler", "flags", "fast_pivots",
                                                          "lockstep")}
        return build_evaluator(assembly, backend, source=source, inputs=inputs, outputs=outputs, **keep)
    return structure_evaluator(assembly, backend, source=source, **options).select(outputs, inputs)


#: Above this many complex multiply-adds per point (:func:`whole_map_cost`), a selection gets a library of its own
#: instead of a slice of the whole map: compiling every input and output of a large model costs more than
#: compiling each selection it is asked for.
WHOLE_MAP_LIMIT = 40_000


def whole_map_cost(assembly):
    """Complex multiply-adds per point of the whole map ``H`` of an assembly's numeric form.

    The elimination of ``T`` (:func:`~e2esus.ordering.solve_cost`) with the
    smaller of the input and output sets as right-hand sides, plus the
    products with the other set.  Kept on the assembly.
    """
    from ..ordering import solve_cost

    def build():
        asm = assembly.for_numerics()
        n = asm.T.rows
        pattern = {(i, j) for i in range(n) for j in range(n) if asm.T[i, j] != 0}
        k, p = len(asm.inputs), len(asm.outputs)
        cost = solve_cost(pattern, n, min(k, p))
        return (cost or n**3) + k * p * max(1, n // 4)

    return assembly.cached("compiled:whole-map-cost", build)

