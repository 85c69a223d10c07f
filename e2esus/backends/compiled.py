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
* :mod:`~e2esus.backends.block_runner`: sweeps of block functions (chunks,
  threads, buffers, the Smith recompute) and the evaluators' call;
* :mod:`~e2esus.backends.evaluator`: :func:`build_evaluator`, one library
  per selection;
* :mod:`~e2esus.backends.structure_evaluator`: :class:`StructureEvaluator`
  (what :meth:`e2esus.model.Model.frequency_response` uses, through
  :func:`selection_evaluator`), one model structure compiled once and
  every selection sliced from it, bit-identical to :func:`build_evaluator`'s.
"""

from __future__ import annotations

from .block_runner import DEFAULT_BLOCK, DEFAULT_CHUNK  # noqa: F401  (re-exported)
from .cache_keys import code_generation_modules
from .codegen import LARGE_FUNCTION, c_ident, generate_code, large_function_flags  # noqa: F401  (re-exported)
from .evaluator import CasadiEvaluator, build_evaluator, evaluator_from_parts
from .library_cache import (COMPILE_FLAGS, STALE_BUILD_AGE, cache_directory, compile_all,  # noqa: F401
                            compile_code, compile_library)
from .point_function import PointFunctions, build_point_function, entries_of, select_channels
from .structure import (DIRECTIONS, WHOLE_MAP_LIMIT, StructureLayout, StructureParts,  # noqa: F401
                        build_structure_parts, solve_direction, whole_map_cost)
from .structure_evaluator import SelectionEvaluator, StructureEvaluator, selection_evaluator, structure_evaluator

__all__ = ["build_point_function", "build_evaluator", "CasadiEvaluator", "PointFunctions",
           "cache_directory", "COMPILE_FLAGS", "DIRECTIONS", "solve_direction", "build_structure_parts",
           "StructureLayout", "StructureParts", "StructureEvaluator", "SelectionEvaluator",
           "structure_evaluator", "selection_evaluator", "evaluator_from_parts", "compile_library",
           "select_channels", "entries_of", "c_ident", "code_generation_modules"]

