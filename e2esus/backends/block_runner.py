"""Sweeps of block functions: chunks, threads, buffers and the Smith recompute, for every evaluator.

A compiled (or VM) block function evaluates ``block`` frequency points per
call, ``(f[1 x block], p) -> H[, bad]``.  :class:`BlockRunner` keeps the
block functions of one map (the fast one and the one with Smith's
algorithm) and runs them over a sweep: in chunks of at most ``chunk``
points (bounded memory), through CasADi's zero-copy buffer interface,
optionally mapped over several threads, with one cached buffer per
(function, number of blocks, threads).  :meth:`BlockRunner.evaluate`
computes a selection of that map: the fast function at every point, then
the safe one at the points whose range flags it raised.
:class:`BlockEvaluator` is the call of every CasADi evaluator on top of it
(:class:`~e2esus.backends.evaluator.CasadiEvaluator`,
:class:`~e2esus.backends.structure_evaluator.SelectionEvaluator`).
"""

from __future__ import annotations

import threading

import numpy as np

from ..errors import ParameterError

__all__ = ["DEFAULT_BLOCK", "DEFAULT_CHUNK", "call_arguments", "BlockRunner", "BlockEvaluator"]

#: Points per compiled block (the generated code loops over a block).
DEFAULT_BLOCK = 64
#: Points per call into CasADi (bounds the temporary memory of a sweep).
DEFAULT_CHUNK = 4096


def call_arguments(f, param_values, threads, n_params, parameters, source):
    """Frequencies and parameter vector as contiguous float arrays, and a thread count >= 1.

    Parameters
    ----------
    f : array_like of float
        Frequencies in Hz (flattened).
    param_values : array_like of float
        Parameter vector (SI units).
    threads : int
        Requested threads.
    n_params : int
        Expected length of the parameter vector.
    parameters : sequence
        Names of its entries, for messages.
    source : str
        Model file name, for messages.

    Returns
    -------
    (ndarray, ndarray, int)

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


class BlockRunner:
    """The block functions of one map (fast and Smith) with their sweep buffers.

    Parameters
    ----------
    fast_fn : casadi.Function
        ``(f[1 x block], p) -> H[2*P*K, block][, bad[n_bad, block]]``.
    make_safe : callable
        ``make_safe() -> casadi.Function``: the function with Smith's
        algorithm throughout (``(f, p) -> H``), made on first use.
    shape : (int, int)
        ``(P, K)``: rows and columns of the map one point computes.
    block : int
        Points per block.
    n_bad : int
        Range-flag groups of ``fast_fn``'s output ``bad``; 0: it has none.
    library : pathlib.Path, optional
        The compiled library of ``fast_fn`` (``None`` for the VM).
    layout : StructureLayout, optional
        What a structure's map computes (:class:`~e2esus.backends.structure.StructureLayout`).

    Attributes
    ----------
    flagged : bool
        ``fast_fn`` flags points to recompute.
    width : int
        Doubles per point of ``H`` (``2*P*K``).

    Notes
    -----
    A runner must not be called from several Python threads at once (the
    buffers are shared); its ``threads=`` spreads one sweep over cores.
    """

    def __init__(self, fast_fn, make_safe, shape, block, n_bad, library=None, layout=None):
        self.shape = tuple(int(x) for x in shape)
        self.block = int(block)
        self.n_bad = int(n_bad)
        self.flagged = self.n_bad > 0
        self.library = library
        self.layout = layout
        pout, k = self.shape
        self.width = 2 * pout * k
        self._fns = {"fast": fast_fn}
        self._make_safe = make_safe
        self._calls = {}
        self._lock = threading.Lock()

    def function(self, which):
        """The block function ``which`` (``"fast"`` or ``"safe"``; the latter made on first use).

        Parameters
        ----------
        which : {"fast", "safe"}

        Returns
        -------
        casadi.Function
        """
        fn = self._fns.get(which)
        if fn is None:
            fn = self._fns[which] = self._make_safe()
        return fn

    def caller(self, which, nblocks, threads):
        """Buffer and runner of ``nblocks`` blocks (a multiple of ``threads``), made once and kept.

        Parameters
        ----------
        which : {"fast", "safe"}
            The function.
        nblocks : int
            Blocks per call.
        threads : int
            Threads, each running ``nblocks / threads`` blocks.

        Returns
        -------
        (casadi.FunctionBuffer, callable)
            ``Function.buffer()`` of the mapped function.
        """
        key = (which, nblocks, threads)
        with self._lock:
            hit = self._calls.get(key)
        if hit is None:
            base = self.function(which)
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

        A chunk holds at most ``chunk`` points rounded up to whole blocks
        (and to a multiple of ``threads`` blocks); a shorter tail is run in a
        power of two of blocks, padded with the last frequency, so that few
        distinct sweep functions are made.

        Parameters
        ----------
        which : {"fast", "safe"}
            The function.
        f : ndarray of float
            Frequencies in Hz (contiguous).
        pv : ndarray of float
            Parameter vector (SI units).
        threads : int
            Threads.
        chunk : int
            Points per call into CasADi.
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

    def evaluate(self, f, pv, threads, chunk, rows=None, cols=None, groups=None):
        """``H`` of a selection of the map at ``f``: the fast function, then Smith's where flagged.

        Parameters
        ----------
        f : ndarray of float
            Frequencies in Hz (contiguous, not empty).
        pv : ndarray of float
            Parameter vector (SI units).
        threads, chunk : int
            As for :meth:`sweep`.
        rows, cols : ndarray of int, optional
            Index arrays (``rows[:, None]``, ``cols[None, :]``) of the selected
            rows and columns of the map; ``None``: the whole map, written in
            place.
        groups : sequence of int, optional
            The flag groups the selection checks (default all); a point is
            recomputed when one of them is nonzero.

        Returns
        -------
        H : ndarray of complex, shape ``(len(f), n_out, n_in)``
        recomputed : int
            Points recomputed with Smith's algorithm.
        """
        P, K = self.shape
        whole = rows is None
        shape = (P, K) if whole else (rows.shape[0], cols.shape[1])
        groups = list(range(self.n_bad)) if groups is None else list(groups)
        H = np.empty((f.size,) + shape, dtype=complex)
        redo = np.zeros(f.size, dtype=bool) if self.flagged else None

        def sweep(which, fk, target):
            def sink(start, count, res, bad, in_place):
                if not in_place:
                    full = res[:count * self.width].view(complex).reshape(count, P, K)
                    target[start:start + count] = full if whole else full[:, rows, cols]
                if bad is not None and groups:
                    flags = bad[:count * self.n_bad].reshape(count, self.n_bad)[:, groups]
                    redo[start:start + count] = np.any(flags != 0, axis=1)

            direct = target.reshape(-1).view(float) if whole else None
            self.sweep(which, fk, pv, threads, chunk, sink, direct)

        sweep("fast", f, H)
        recomputed = 0
        if redo is not None:
            again = np.flatnonzero(redo)
            if again.size:
                Hs = np.empty((again.size,) + shape, dtype=complex)
                sweep("safe", np.ascontiguousarray(f[again]), Hs)
                H[again] = Hs
                recomputed = int(again.size)
        return H, recomputed


class BlockEvaluator:
    """The call of a CasADi evaluator: checked arguments, then :meth:`BlockRunner.evaluate`.

    A subclass sets :attr:`shape`, :attr:`n_params`, :attr:`parameters` and
    :attr:`source` and answers ``_selection()`` with the runner and the
    selection (``(runner, rows, cols, groups)``, as for
    :meth:`BlockRunner.evaluate`).

    Attributes
    ----------
    last_recomputed : int
        Points of the last call recomputed with Smith's algorithm.
    """

    last_recomputed = 0

    def _selection(self):
        raise NotImplementedError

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
            Points per call into CasADi; bounds the temporary memory (an
            evaluator of a structure's selection computes the whole map of a
            chunk before slicing it).

        Returns
        -------
        ndarray of complex, shape ``(len(f), n_out, n_in)``
            ``H[k, i, j]`` from input ``j`` to output ``i`` at ``f[k]``.
        """
        f, pv, threads = call_arguments(f, param_values, threads, self.n_params, self.parameters, self.source)
        pout, k = self.shape
        self.last_recomputed = 0
        if f.size == 0 or pout * k == 0:
            H = np.empty((f.size, pout, k), dtype=complex)
            H[...] = 0.0
            return H
        run, rows, cols, groups = self._selection()
        H, self.last_recomputed = run.evaluate(f, pv, threads, chunk, rows, cols, groups)
        return H
