"""The evaluator a model's selection gets: the one place that chooses between the compiled designs.

Small models (a whole map of at most :data:`KERNEL_THRESHOLD` complex multiply-adds per point in the
unrolled elimination: the 1-D chains up to nine stages, ``los_mirror``, ``double_pendulum_3d``) keep
the unrolled design of :mod:`~e2esus.backends.compiled`, which builds there in under 4 s and runs 1.7
to 2.8 times faster per point; larger ones (``mirror_two_loops``, the 3-D quads, chains of more than about ten stages) get
the fixed kernel (:mod:`~e2esus.backends.kernel`): the structure's entries compile once in about a
second and every selection is a program of index arrays, where the unrolled build takes 4 s to
minutes (``benchmarks/kernel_crossover.py``, ``docs/img/kernel_crossover.png``,
``benchmarks/RESULTS.md``, "Where the kernel takes over").  The kernel's per-point time is within 2x
of the unrolled one above the threshold, within 1.4x from 3 000 and faster from about 30 000.
Sensitivities take the kernel at every size (their unrolled build is what a fit waits for).
``backend="casadi"``, explicit compiler ``flags`` or a missing compiler keep the unrolled design (its
CasADi fallback).
"""

from __future__ import annotations

import shutil

from . import compiled

__all__ = ["selection_evaluator", "worker_evaluator", "kernel_available", "KERNEL_THRESHOLD"]

#: whole-map cost (complex multiply-adds per point of the unrolled elimination,
#: :func:`~e2esus.backends.compiled.whole_map_cost`) above which a selection runs on the kernel: below it
#: the unrolled build takes under 4 s (3.6 s at 730, 2.9 s at 1 038), above it 4 s at 1 954, 9 s at 3 088
#: and 47 s at 17 700, while the kernel's stays at 0.5-2.5 s (``benchmarks/kernel_crossover.py``)
KERNEL_THRESHOLD = 1_500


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
            and compiled.whole_map_cost(assembly) > KERNEL_THRESHOLD):
        from .kernel import kernel_selection

        return kernel_selection(assembly, source=source, outputs=outputs, inputs=inputs, compiler=compiler,
                                cache_dir=options.get("cache_dir"))
    return compiled.selection_evaluator(assembly, backend, source=source, inputs=inputs, outputs=outputs, **options)


def worker_evaluator(assembly, backend="compiled", *, source="<model>", inputs=None, outputs=None):
    """The evaluator of one selection that travels to worker processes (pickled as data, rebuilt there).

    Above :data:`KERNEL_THRESHOLD` the kernel's selection (its entries' C source, pattern and program;
    bit-identical to :func:`selection_evaluator`'s), else the unrolled design's evaluator of just the
    selection (:func:`~e2esus.backends.compiled.build_evaluator`: its C source, compiled in the worker's
    cache once per machine).  The whole-map structure evaluators that :func:`selection_evaluator` gives
    small models in the client keep their libraries by index files and are not sent.

    Parameters
    ----------
    assembly : Assembly
        The numeric form.
    backend : {"compiled", "casadi"}
    source : str
        Model file name for messages.
    inputs, outputs : sequence of str or int, optional
        The selection; default all.

    Returns
    -------
    callable
        ``ev(f, p, threads=1)`` of shape ``(len(f), n_out, n_in)``.
    """
    if kernel_available(backend) and compiled.whole_map_cost(assembly) > KERNEL_THRESHOLD:
        from .kernel import kernel_selection

        return kernel_selection(assembly, source=source, outputs=outputs, inputs=inputs)
    return compiled.build_evaluator(assembly, backend, source=source, inputs=inputs, outputs=outputs)
