"""One model structure compiled once, every selection of outputs and inputs served from it.

:class:`StructureEvaluator` (what :meth:`e2esus.model.Model.frequency_response`
uses, through :func:`selection_evaluator` and :mod:`e2esus.backends.route`)
compiles, per solve direction, one library of the whole map
(:func:`~e2esus.backends.structure.build_structure_parts`); each selection
(:class:`SelectionEvaluator`) is sliced from the map of the direction it is
solved in, with the values, bit for bit, of
:func:`~e2esus.backends.evaluator.build_evaluator` for the selection.  A new
process finds the libraries through index files keyed by everything the
code depends on (:func:`~e2esus.backends.cache_keys.structure_key`),
without translating the model again.
"""

from __future__ import annotations

import threading
import time
import warnings
from pathlib import Path

import numpy as np

from ..errors import BackendError
from . import lanes, library_cache
from .block_runner import DEFAULT_BLOCK, DEFAULT_CHUNK, BlockEvaluator, BlockRunner
from .cache_keys import INDEX_VERSION, compiler_id, structure_key
from .codegen import generate_code
from .evaluator import build_evaluator
from .library_cache import COMPILE_FLAGS, cache_directory, load_functions, read_index, signature, write_index
from .point_function import BLOCK_NAME, POINT_NAME, select_channels
from .structure import DIRECTIONS, WHOLE_MAP_LIMIT, StructureLayout, build_structure_parts, solve_direction, \
    whole_map_cost

__all__ = ["StructureEvaluator", "SelectionEvaluator", "structure_evaluator", "selection_evaluator"]


class StructureEvaluator:
    """``H(f)`` of every output and input of one assembly, serving any channel selection.

    Not constructed directly in the package; see :func:`structure_evaluator`.
    For each solve direction (:func:`~e2esus.backends.structure.solve_direction`) one library computes
    every output and input (:func:`~e2esus.backends.structure.build_structure_parts`); a selection is
    served by slicing the map of its direction, with the values, bit for
    bit, of :func:`~e2esus.backends.evaluator.build_evaluator` for that selection (which solves in the
    same direction, and whose every entry is the same expression).  So a
    model structure is compiled once, in at most two libraries (built
    together by :meth:`prepare`), whatever selections are asked for later;
    the Smith-algorithm libraries that recompute points whose pivots left
    the safe range are compiled the first time such a point occurs.

    The libraries are cached in the cache directory under the code's hash,
    as :func:`~e2esus.backends.evaluator.build_evaluator`'s, and found again through small index files
    keyed by everything the code depends on (:func:`~e2esus.backends.cache_keys.structure_key`), so
    that a new process loads them without translating the model again.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    backend : {"compiled", "casadi"}
        As for :func:`~e2esus.backends.evaluator.build_evaluator` (``"compiled"`` falls back to
        ``"casadi"``, with a warning, without a C compiler).
    source : str
        Model file name for error messages.
    cache_dir : str or path, optional
        Directory of compiled libraries; default :func:`~e2esus.backends.library_cache.cache_directory`.
    block, compiler, flags, fast_pivots, lockstep
        As for :func:`~e2esus.backends.evaluator.build_evaluator`.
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
    Like :class:`~e2esus.backends.evaluator.CasadiEvaluator`, a selection's evaluator must not be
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
            self._cc = library_cache.usable_compiler(compiler, stacklevel=3)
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
            Solve directions (:data:`~e2esus.backends.structure.DIRECTIONS`); those not loaded yet are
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
                self._runners[d] = BlockRunner(fn, (lambda d=d: self._safe(d)), layout.shape, self.block,
                                               len(layout.groups) if self._fast else 0, library=lib, layout=layout)
            self.build_time += time.perf_counter() - t0
        return self

    def _safe(self, direction):
        with self._lock:
            t0 = time.perf_counter()
            _, fn, _ = self._build([(direction, "safe")])[(direction, "safe")]
            self.build_time += time.perf_counter() - t0
        return fn

    def runner(self, direction):
        """The :class:`~e2esus.backends.block_runner.BlockRunner` of ``direction``, built on first use.

        Parameters
        ----------
        direction : {"forward", "transposed"}
            Solve direction; with ``together`` the other one is built with it.

        Returns
        -------
        BlockRunner
            Its ``layout`` is the map's :class:`~e2esus.backends.structure.StructureLayout`.
        """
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


class SelectionEvaluator(BlockEvaluator):
    """Evaluator of one selection of outputs and inputs, served by a :class:`StructureEvaluator`.

    Called like :class:`~e2esus.backends.evaluator.CasadiEvaluator` (the same
    :class:`~e2esus.backends.block_runner.BlockEvaluator` call); made by
    :meth:`StructureEvaluator.select`.

    Attributes
    ----------
    structure : StructureEvaluator
        The evaluator of every channel this one slices.
    inputs, outputs : tuple of str
        Channel names of the columns and rows of ``H``.
    input_indices, output_indices : tuple of int
        Their positions in the assembly's inputs and outputs.
    direction : str
        Solve direction (:func:`~e2esus.backends.structure.solve_direction`).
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

    def _selection(self):
        run = self.structure.runner(self.direction)
        if self._groups is None:
            self._groups = run.layout.group_indices(self.output_indices, self.input_indices)
        if self._whole:
            return run, None, None, self._groups
        return run, np.asarray(self.output_indices)[:, None], np.asarray(self.input_indices)[None, :], self._groups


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
        As for :func:`~e2esus.backends.evaluator.build_evaluator`.
    source : str
        Model file name for error messages.
    cache_dir : str or path, optional
        Directory of compiled libraries; default :func:`~e2esus.backends.library_cache.cache_directory`.
    together : bool
        See :class:`StructureEvaluator`.  Default ``False``: only the
        direction a selection is solved in is built (half the first build;
        a later selection in the other direction builds it once).
    block, compiler, flags, fast_pivots, lockstep
        As for :func:`~e2esus.backends.evaluator.build_evaluator`.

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
    :func:`~e2esus.backends.evaluator.build_evaluator` of the selection itself (its own library,
    cached like every other); :func:`e2esus.backends.route.selection_evaluator`,
    the models' route, gives such a model the fixed kernel instead.

    Parameters
    ----------
    assembly : Assembly
        Assembled model.
    backend : {"compiled", "casadi"}
        As for :func:`~e2esus.backends.evaluator.build_evaluator`.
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
