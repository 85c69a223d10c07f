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
there.  ``backend="casadi"`` evaluates the same function in CasADi's
virtual machine; it is also the fallback, with one warning, when there is
no working C compiler or a library cannot be built or loaded.  Sweeps run
in chunks through CasADi's zero-copy buffer interface, optionally over
several threads.  In the compiled library each block evaluates its points
eight at a time with the instructions of the eight points interleaved and
vectorised (:mod:`e2esus.backends.lanes`); the values are bit-identical to
those of CasADi's one-point code (``lockstep=False``).

This module is the entry point of the compiled backend; its names are
defined in one module per job:

* :mod:`~e2esus.backends.point_function`: a selection's point function
  (translation of the entries, the elimination, blocks of points);
* :mod:`~e2esus.backends.structure`: the point functions of the whole map
  per solve direction, their range-flag layout, the whole map's cost;
* :mod:`~e2esus.backends.codegen`: the C text (CasADi's code with the
  lockstep bodies), the flags of large functions;
* :mod:`~e2esus.backends.library_cache`: the on-disk cache (compile,
  checksums, stale builds, loading, the fallbacks, index files);
* :mod:`~e2esus.backends.cache_keys`: the hashes that name libraries and
  index files;

and the evaluators are here: :func:`build_evaluator` (one library per
selection) and :class:`StructureEvaluator` (what
:meth:`e2esus.model.Model.frequency_response` uses, through
:func:`selection_evaluator`: one model structure compiled once and every
selection sliced from it, bit-identical to :func:`build_evaluator`'s).
"""

from __future__ import annotations

import threading
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import BackendError, ParameterError
from . import lanes, library_cache
from .cache_keys import INDEX_VERSION, code_generation_modules, compiler_id, structure_key
from .codegen import LARGE_FUNCTION, c_ident, generate_code, large_function_flags  # noqa: F401  (re-exported)
from .library_cache import (COMPILE_FLAGS, STALE_BUILD_AGE, cache_directory, compile_all,  # noqa: F401
                            compile_code, compile_library, load_functions, read_index, signature, usable_compiler,
                            write_index)
from .point_function import (BLOCK_NAME, POINT_NAME, PointFunctions, build_point_function, entries_of,
                             select_channels)
from .structure import (DIRECTIONS, WHOLE_MAP_LIMIT, StructureLayout, StructureParts,  # noqa: F401
                        build_structure_parts, solve_direction, whole_map_cost)

__all__ = ["build_point_function", "build_evaluator", "CasadiEvaluator", "PointFunctions",
           "cache_directory", "COMPILE_FLAGS", "DIRECTIONS", "solve_direction", "build_structure_parts",
           "StructureLayout", "StructureParts", "StructureEvaluator", "SelectionEvaluator",
           "structure_evaluator", "selection_evaluator", "evaluator_from_parts", "compile_library",
           "select_channels", "entries_of", "c_ident", "code_generation_modules"]

#: Points per compiled block (the generated code loops over a block).
DEFAULT_BLOCK = 64
#: Points per call into CasADi (bounds the temporary memory of a sweep).
DEFAULT_CHUNK = 4096

# the steps under their private names, for the benchmarks and tests that drive them one by one
_select = select_channels
_generate_code = generate_code
_compile = compile_code
_compile_all = compile_all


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
    the local cache (:func:`~e2esus.backends.library_cache.cache_directory`), or finds it there, so each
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
            cc_path = usable_compiler(recipe["compiler"], stacklevel=3)
            res = None
            if cc_path is not None:
                res, _, message = library_cache.load_or_fallback(library_cache.compile_all, recipe["codes"],
                                                                 recipe["specs"], cc_path, cache_directory(),
                                                                 tuple(recipe["flags"]))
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
    in_idx = select_channels(list(assembly.inputs), inputs, "inputs", source)
    out_idx = select_channels(list(assembly.outputs), outputs, "outputs", source)
    fast = solver == "lu" and fast_pivots
    parts = build_point_function(assembly, source=source, inputs=in_idx, outputs=out_idx, solver=solver,
                                 parts=True, fast=fast)
    # the interleaved code only pays in C; it needs blocks of whole lockstep groups
    n_lock = lanes.POINTS if lockstep and backend == "compiled" and int(block) % lanes.POINTS == 0 else 1
    blk = parts.block(int(block), lockstep=n_lock)
    safe_blk = None
    if fast:
        safe_parts = build_point_function(assembly, source=source, inputs=in_idx, outputs=out_idx,
                                          solver=solver, parts=True, name=POINT_NAME + "_safe")
        safe_blk = safe_parts.block(int(block), name=BLOCK_NAME + "_safe")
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
    cc_path = usable_compiler(compiler, stacklevel=4) if backend == "compiled" else None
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
        codes = [generate_code(g, [parts.lockstep] if parts.lockstep and k == 0 else []) for k, g in enumerate(groups)]
        specs = [([f.name() for f in g], [signature(f) for f in g]) for g in groups]
        res, _, message = library_cache.load_or_fallback(
            library_cache.compile_all, codes, specs, cc_path,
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
    keyed by everything the code depends on (:func:`~e2esus.backends.cache_keys.structure_key`), so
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
            self._cc = usable_compiler(compiler, stacklevel=3)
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
        return POINT_NAME + tag, BLOCK_NAME + tag

    def _index_path(self, direction, kind):
        key = self._recipes.get((direction, kind))
        if key is None:
            options = (self.block, self._n_lock, self._fast if kind == "main" else False, self._flags,
                       self._cc, compiler_id(self._cc))
            key = self._recipes[(direction, kind)] = structure_key(self._asm, direction, kind, options)
        return self.cache_dir / f"e2esus_{key}.json"

    def _generate(self, direction, kind):
        """``(layout, block function, C code or None)`` of a direction's main or Smith function."""
        fast = self._fast and kind == "main"
        point_name, block_name = self._names(direction, kind)
        parts = build_structure_parts(self._asm, direction, source=self.source, fast=fast, name=point_name)
        blk = parts.block(self.block, name=block_name, lockstep=self._n_lock if kind == "main" else 1)
        code = None
        if self.backend == "compiled":
            code = generate_code([blk], [parts.lockstep] if parts.lockstep else [])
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
                idx = read_index(self._index_path(*job))
                if idx is not None:
                    try:
                        layout = StructureLayout.from_json(idx["layout"])
                        fns = load_functions(idx["library"], [idx["function"]], [idx["signature"]])
                    except (KeyError, TypeError, ValueError):
                        fns = None
                    if fns is not None:
                        out[job] = (layout, fns[0], idx["library"])
                        continue
            missing.append(job)
        made = {job: self._generate(*job) for job in missing}
        if self.backend == "compiled" and missing:
            specs = [([made[job][1].name()], [signature(made[job][1])]) for job in missing]
            res, used, message = library_cache.load_or_fallback(
                library_cache.compile_all, [made[job][2] for job in missing], specs, self._cc, self.cache_dir,
                self._flags)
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
                        write_index(self._index_path(*job),
                                    {"version": INDEX_VERSION, "library": lib.name, "function": blk.name(),
                                     "signature": signature(blk), "layout": layout.to_json()})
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
        out_idx = tuple(select_channels(list(self.outputs), outputs, "outputs", self.source))
        in_idx = tuple(select_channels(list(self.inputs), inputs, "inputs", self.source))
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
