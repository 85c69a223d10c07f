r"""CasADi evaluators of ``H(f) = C_R T^{-1} A + C_X``: in-process VM or compiled C.

The assembled sympy matrices are translated once into a CasADi ``SX``
function of one frequency ``f`` (Hz) and the parameter vector ``p`` (in the
order of :attr:`Assembly.parameters`):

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
there.  ``backend="casadi"`` evaluates the same function in CasADi's virtual
machine; it is also the fallback, with one warning, when there is no C
compiler.  Sweeps run in chunks through CasADi's zero-copy buffer interface,
optionally over several threads.

In the compiled library each block evaluates its points eight at a time
with the instructions of the eight points interleaved and vectorised
(:mod:`e2esus.backends.lanes`); the values are bit-identical to those of
CasADi's one-point code (``lockstep=False``).
"""

from __future__ import annotations

import hashlib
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

from ..errors import BackendError, ParameterError
from . import casadi_complex as cc
from . import lanes
from .csolve import dense_parts, embedded_solve, lu_solve, pivot_order
from .translate import Translator

__all__ = ["build_point_function", "build_evaluator", "CasadiEvaluator", "PointFunctions",
           "cache_directory", "COMPILE_FLAGS"]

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
            one :func:`_generate_code` rewrites in lockstep form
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


def build_point_function(assembly, *, source="<model>", inputs=None, outputs=None, solver="lu",
                         name=_FUNC_NAME, split=False, parts=False, fast=False):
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
            if pout < k:
                # H_R = (T^-T C_R^T)^T A : solve with the output rows as right-hand sides
                TT = {(j, i): v for (i, j), v in T.items()}
                Y = lu_solve(TT, n, {(j, i): v for (i, j), v in CR.items()}, pout,
                             order=pivot_order(set(TT), n), flags=flags)
                by_row = {}
                for (r, b), v in A.items():
                    by_row.setdefault(r, []).append((b, v))
                for (r, i), y in Y.items():
                    for b, a in by_row.get(r, ()):
                        accumulate(i, b, cc.mul(y, a))
            else:
                X = lu_solve(T, n, A, k, flags=flags)
                by_col = {}
                for (i, r), v in CR.items():
                    by_col.setdefault(r, []).append((i, v))
                for (r, b), x in X.items():
                    for i, cval in by_col.get(r, ()):
                        accumulate(i, b, cc.mul(cval, x))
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
            bad = ca.SX(0.0)
            for fl in flags or []:
                bad = bad + fl
            extra, extra_names = [ca.densify(bad)], ["bad"]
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


def _compile(code, cc_path, cache_dir, flags=COMPILE_FLAGS):
    """Compile ``code`` into the cache (if not there yet); return the library path."""
    ident = _compiler_id(cc_path)
    key = hashlib.sha256("\0".join([code, cc_path, ident, *flags, ca.__version__]).encode()).hexdigest()[:24]
    cache_dir = Path(cache_dir)
    lib = cache_dir / f"e2esus_{key}.so"
    if lib.exists():
        return lib, False
    cache_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache_dir, prefix=".build-") as tmp:
        src = Path(tmp) / f"e2esus_{key}.c"
        src.write_text(code)
        out = Path(tmp) / f"e2esus_{key}.so"
        try:
            subprocess.run([cc_path, *flags, str(src), "-o", str(out), "-lm"],
                           check=True, capture_output=True, text=True)
        except subprocess.CalledProcessError as err:
            raise BackendError(f"compiling the evaluator failed ({' '.join(err.cmd)}):\n{err.stderr}") from err
        os.replace(out, lib)  # atomic within the cache directory
    return lib, True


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
        defs = lanes.lockstep_function(point, ident) if n == lanes.POINTS else None
        if defs is not None:
            code = _replace_body(code, name, f"  (void)iw; (void)w; (void)mem;\n  return {ident}(arg, res);\n", defs)
    return code


def _replace_body(code, name, body, defs):
    """``code`` with the body of the function commented ``/* name:(...) */`` replaced, ``defs`` before it."""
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
    out = lines[:marks[0]] + [defs] + lines[marks[0]:head + 1] + [body.rstrip("\n")] + lines[end:]
    return "\n".join(out)


# ----------------------------------------------------------------------------
# the evaluator
# ----------------------------------------------------------------------------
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
        f = np.ascontiguousarray(np.asarray(f, dtype=float).ravel())
        pv = np.ascontiguousarray(np.asarray(param_values, dtype=float).ravel())
        if pv.size != self.n_params:
            raise ParameterError(self.source, "parameters",
                                 f"expected {self.n_params} parameter values "
                                 f"({', '.join(map(str, self.parameters))}), got {pv.size}")
        if not np.all(np.isfinite(pv)):
            bad = [str(s) for s, v in zip(self.parameters, pv) if not np.isfinite(v)]
            raise ParameterError(self.source, "parameters", f"non-finite value of {', '.join(bad)}")
        threads = max(1, int(threads))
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
        An expression cannot be translated, or compilation fails.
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
    cc_path = shutil.which(compiler) if backend == "compiled" else None
    if backend == "compiled" and cc_path is None:
        warnings.warn(f"no C compiler ({compiler!r}) found: using the CasADi virtual machine "
                      "(backend='casadi'), which is slower", RuntimeWarning, stacklevel=2)
        backend = "casadi"
    lib = None
    fresh = False
    fn, safe_fn = blk, safe_blk
    if backend == "compiled":
        code = _generate_code([blk] + ([safe_blk] if safe_blk is not None else []),
                              [parts.lockstep] if parts.lockstep else [])
        lib, fresh = _compile(code, cc_path, cache_dir if cache_dir is not None else cache_directory(),
                              tuple(flags))
        fn = ca.external(_BLOCK_NAME, str(lib))
        if safe_blk is not None:
            safe_fn = ca.external(_BLOCK_NAME + "_safe", str(lib))
    ev = CasadiEvaluator(fn, block, len(assembly.parameters), (len(out_idx), len(in_idx)), backend,
                         [assembly.inputs[i] for i in in_idx], [assembly.outputs[i] for i in out_idx],
                         assembly.parameters, time.perf_counter() - t0, lib, point, source, safe_fn)
    ev.freshly_compiled = fresh
    return ev

