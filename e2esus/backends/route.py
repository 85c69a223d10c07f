"""The evaluator a model's selection gets: the one place that chooses between the compiled designs.

Small models (a whole map of at most :data:`~e2esus.backends.compiled.WHOLE_MAP_LIMIT` complex
multiply-adds per point) keep the unrolled elimination of :mod:`~e2esus.backends.compiled`, which
is the faster per point there; larger ones (the 3-D quads) get the fixed kernel
(:mod:`~e2esus.backends.kernel`): the structure's entries compile once and every selection is a
program of index arrays (``benchmarks/RESULTS.md``, "The fixed kernel").  ``backend="casadi"``,
explicit compiler ``flags`` or a missing compiler keep the unrolled design (its CasADi fallback).
"""

from __future__ import annotations

import shutil

from . import compiled

__all__ = ["selection_evaluator", "kernel_available"]


def kernel_available(backend="compiled", compiler="cc", flags=None):
    """Whether the fixed kernel can serve: the compiled backend, default compiler flags and a compiler on ``PATH``.

    Parameters
    ----------
    backend : str
        ``"compiled"`` (the kernel's) or another backend (never the kernel).
    compiler : str
        C compiler name or path.
    flags : sequence of str, optional
        Explicit compiler flags (the unrolled design's; they keep it).
    """
    return backend == "compiled" and not flags and shutil.which(compiler) is not None


def selection_evaluator(assembly, backend="compiled", *, source="<model>", inputs=None, outputs=None, **options):
    """The evaluator of one selection of ``assembly`` (its numeric form), ``ev(f, p, threads=1)``.

    Parameters
    ----------
    assembly : Assembly
        The numeric form (:meth:`~e2esus.assembly.Assembly.for_numerics`).
    backend : {"compiled", "casadi"}
        As for :func:`e2esus.backends.compiled.build_evaluator`.
    source : str
        Model file name for error messages.
    inputs, outputs : sequence of str or int, optional
        Columns and rows of ``H``; default all.
    **options
        Passed to :func:`e2esus.backends.compiled.selection_evaluator`.
    """
    compiler = options.get("compiler", "cc")
    if (kernel_available(backend, compiler, options.get("flags"))
            and compiled.whole_map_cost(assembly) > compiled.WHOLE_MAP_LIMIT):
        from .kernel import kernel_selection

        return kernel_selection(assembly, source=source, outputs=outputs, inputs=inputs, compiler=compiler,
                                cache_dir=options.get("cache_dir"))
    return compiled.selection_evaluator(assembly, backend, source=source, inputs=inputs, outputs=outputs, **options)
