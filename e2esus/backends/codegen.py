"""C text of CasADi functions: CasADi's code generator, with the lockstep bodies put in.

:func:`generate_code` writes the C source of block functions with
``casadi.CodeGenerator`` and replaces the body of each lockstep inner
function by a call of the interleaved C of
:func:`~e2esus.backends.lanes.lockstep_function` (the same values, bit for
bit).  A point function of more than :data:`LARGE_FUNCTION` instructions
gets only the wide (AVX2) variant and ``-O1`` instead of ``-O3``
(:func:`large_function_flags`).
"""

from __future__ import annotations

import casadi as ca

from . import lanes
from .library_cache import COMPILE_FLAGS
from .point_function import BLOCK_NAME

__all__ = ["LARGE_FUNCTION", "c_ident", "generate_code", "large_function_flags"]

#: Point functions of more than this many instructions are compiled with ``-O1`` instead of ``-O3``.
LARGE_FUNCTION = 20_000


def c_ident(name):
    """``name`` made a C identifier (other characters become ``_``; ``m_`` before a leading digit).

    Parameters
    ----------
    name : str

    Returns
    -------
    str
    """
    out = "".join(ch if (ch.isalnum() or ch == "_") else "_" for ch in str(name))
    if not out or out[0].isdigit():
        out = "m_" + out
    return out


def generate_code(fns, lockstep=()):
    """C source of the functions ``fns``.

    ``lockstep`` lists ``(name, point, n)``: the body of the generated
    function ``name`` (``point`` mapped over ``n`` points) is replaced by a
    call of :func:`~e2esus.backends.lanes.lockstep_function` of ``point``,
    which computes the same values with the ``n`` points' instructions
    interleaved.  Where that translation does not apply, CasADi's code is
    kept.

    Parameters
    ----------
    fns : sequence of casadi.Function
        The functions, in one C file.
    lockstep : sequence of (str, casadi.Function, int)
        The inner functions to rewrite (:attr:`PointFunctions.lockstep
        <e2esus.backends.point_function.PointFunctions.lockstep>` of their blocks).

    Returns
    -------
    str
    """
    cg = ca.CodeGenerator(f"{BLOCK_NAME}.c", {"with_header": False, "verbose": False})
    for fn in fns:
        cg.add(fn)
    code = cg.dump()
    for name, point, n in lockstep:
        ident = f"e2_lockstep_{c_ident(name)}"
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


def large_function_flags(flags, n_instructions):
    """The compiler flags for a point function of ``n_instructions`` (default flags only).

    GCC's optimisation of one straight-line function grows much faster than
    its length: for the 3-D quadruple suspension (79 000 instructions, the
    lockstep variants twice that each) ``-O3`` takes about ten minutes and
    ``-O1`` one to two, for code that runs 1.7 times slower (measured in
    ``benchmarks/RESULTS.md``).  Such a function also gets only the wide
    (AVX2) lockstep variant; without AVX2 CasADi's own scalar code runs.  Above :data:`LARGE_FUNCTION` instructions
    the default ``-O3`` becomes ``-O1``; flags chosen by the caller are kept.

    Parameters
    ----------
    flags : sequence of str
        Compiler flags.
    n_instructions : int
        Instructions of the point function (``casadi.Function.n_instructions``).

    Returns
    -------
    tuple of str
    """
    flags = tuple(flags)
    if flags != COMPILE_FLAGS or int(n_instructions) <= LARGE_FUNCTION:
        return flags
    return tuple("-O1" if f == "-O3" else f for f in flags)
