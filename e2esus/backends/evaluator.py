"""The evaluator of one selection of outputs and inputs: its own library (or CasADi's virtual machine).

:func:`build_evaluator` translates a selection's point function
(:func:`~e2esus.backends.point_function.build_point_function`), maps it
over blocks of points (in lockstep, :mod:`e2esus.backends.lanes`), and
:func:`evaluator_from_parts` compiles the block functions (the fast one and
the one with Smith's algorithm, two libraries built at once), caches and
loads them (:mod:`e2esus.backends.library_cache`), or keeps them on the
VM.  :class:`CasadiEvaluator` sweeps them (:class:`~e2esus.backends.block_runner.BlockEvaluator`)
and pickles as its C source, compiled once per machine.
"""

from __future__ import annotations

import time
import warnings

import casadi as ca

from ..errors import BackendError
from . import lanes, library_cache
from .block_runner import DEFAULT_BLOCK, BlockEvaluator, BlockRunner
from .codegen import generate_code, large_function_flags
from .library_cache import COMPILE_FLAGS, cache_directory, signature, usable_compiler
from .point_function import BLOCK_NAME, POINT_NAME, build_point_function, select_channels

__all__ = ["CasadiEvaluator", "build_evaluator", "evaluator_from_parts"]


class CasadiEvaluator(BlockEvaluator):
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
        self._runner = self._block_runner(block_fn, safe_fn)

    def _block_runner(self, block_fn, safe_fn):
        """The :class:`~e2esus.backends.block_runner.BlockRunner` of the fast and safe block functions."""
        safe = safe_fn if safe_fn is not None else block_fn
        return BlockRunner(block_fn, lambda: safe, self.shape, self.block, 1 if self._flagged else 0)

    def _selection(self):
        return self._runner, None, None, None

    #: attributes that are rebuilt, not pickled
    _TRANSIENT = ("_runner", "point_function", "library", "freshly_compiled")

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
        self._runner = self._block_runner(fns[0], fns[1] if len(fns) > 1 else None)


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
        Directory of compiled libraries; default :func:`~e2esus.backends.library_cache.cache_directory`.
    inputs, outputs : sequence of str or int, optional
        Columns (input channels) and rows (output channels) of ``H``; default all.
    solver : str
        Linear solve, see :func:`~e2esus.backends.point_function.build_point_function`.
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

