"""Vectorised numpy evaluation of ``H(s) = C_R T^{-1} A + C_X``.

This is the correctness reference of the package: every nonzero entry of the
assembled matrices is turned into a numpy function with
:func:`sympy.lambdify` (with common sub-expressions shared), evaluated on a
whole chunk of frequencies at once, and the linear systems are solved with a
batched :func:`numpy.linalg.solve` (LAPACK ``gesv``, partial pivoting).  At
one point (the mode searches' secant and polish) the entries are evaluated as
numpy scalars and placed by index: the same values to the rounding of each
matrix's largest entry, several times faster than arrays of one point.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = ["NumpyEvaluator", "coth", "csch", "sech"]

_BIG = 350.0  # beyond |Re z| = _BIG, sinh/cosh are evaluated through exp(-|z|)


def coth(z):
    """Hyperbolic cotangent, complex, without overflow (``1/tanh``)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return 1.0 / np.tanh(z)


def csch(z):
    """Hyperbolic cosecant, complex, without overflow for large ``|Re z|``."""
    z = np.asarray(z, dtype=complex)
    sign = np.where(z.real >= 0, 1.0, -1.0)
    w = z * sign  # Re w >= 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        small = 1.0 / np.sinh(np.where(w.real < _BIG, w, 0.0))
        e = np.exp(-np.where(w.real >= _BIG, w, _BIG))
        large = 2.0 * e / (1.0 - e * e)
    return sign * np.where(w.real < _BIG, small, large)


def sech(z):
    """Hyperbolic secant, complex, without overflow for large ``|Re z|``."""
    z = np.asarray(z, dtype=complex)
    w = np.where(z.real >= 0, z, -z)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        small = 1.0 / np.cosh(np.where(w.real < _BIG, w, 0.0))
        e = np.exp(-np.where(w.real >= _BIG, w, _BIG))
        large = 2.0 * e / (1.0 + e * e)
    return np.where(w.real < _BIG, small, large)


_MODULES = [{"coth": coth, "csch": csch, "sech": sech}, "numpy"]
#: ``sympy.lambdify`` modules of numpy with the reciprocal hyperbolic functions
LAMBDIFY_MODULES = _MODULES


def shared_lambdify(args, exprs, functions=None):
    """A numpy function of ``args`` returning the list ``exprs``, common sub-expressions computed once.

    The same function :func:`sympy.lambdify` with ``cse=True`` writes, made
    from the expressions' common sub-expressions directly: ``lambdify``
    first walks every expression as a tree (``_imp_namespace``, dummify),
    and the entries of a rigid body's accelerance share a 3 x 3 inverse
    whose tree is thousands of times larger than its graph (100 s for the
    3-D quadruple suspension, against a few here).  The sub-expressions are
    ``sympy.cse``'s: it orders the arguments of every sum and product by
    tree-walking node counts (1.6 s for the 3-segment fibres of
    ``aligo_quad_tapered``, a tree of 1.4e6 nodes and a graph of 900, against
    0.1 s for :func:`e2esus.dag.cse`), and its regrouped sums cancel more of a
    symmetric structure's contributions: the LOS mirror's yaw from a common
    longitudinal drive, zero by symmetry, reaches 4.6e-7 of its largest pitch
    next to the violin poles with them and 1.3e-6 without, which the plots'
    rounding test no longer recognises as zero (``tests/test_plot.py``).
    The reference keeps them.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        Arguments (the Laplace variable and the parameters).
    exprs : sequence of sympy expressions
        Results.
    functions : dict, optional
        Numeric implementations of undefined functions ``{name: callable}``.

    Returns
    -------
    callable
        ``f(*values) -> list`` of numpy values.
    """
    from sympy.printing.numpy import NumPyPrinter

    class _Printer(NumPyPrinter):
        # every Symbol gets a prefix: parameter names never meet numpy's
        def _print_Symbol(self, expr):
            return f"_v_{expr.name}"

    reps, reduced = sp.cse([sp.sympify(e) for e in exprs], symbols=sp.numbered_symbols("_x"), optimizations=None)
    printer = _Printer({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True})
    lines = [f"def _f({', '.join(printer.doprint(a) for a in args)}):"]
    lines += [f"    {printer.doprint(sym)} = {printer.doprint(val)}" for sym, val in reps]
    lines.append("    return [" + ", ".join(printer.doprint(e) for e in reduced) + "]")
    namespace = {}
    exec("from numpy import *", namespace)
    namespace.update({"coth": coth, "csch": csch, "sech": sech, "numpy": np})
    namespace.update(functions or {})
    exec("\n".join(lines), namespace)
    return namespace["_f"]


def _solve_chunk(M):
    """``C_R T^{-1} A + C_X`` for a batch; an exactly singular ``T`` (an
    undamped system evaluated on a pole) gives an infinite response there."""
    try:
        return M["C_R"] @ np.linalg.solve(M["T"], M["A"]) + M["C_X"]
    except np.linalg.LinAlgError:
        out = np.empty(M["C_X"].shape, dtype=complex)
        for k in range(out.shape[0]):
            try:
                out[k] = M["C_R"][k] @ np.linalg.solve(M["T"][k], M["A"][k]) + M["C_X"][k]
            except np.linalg.LinAlgError:
                out[k] = np.inf
        return out


class NumpyEvaluator:
    """Batched numpy evaluator of an :class:`~e2esus.assembly.Assembly`.

    Parameters
    ----------
    assembly : Assembly
        The assembled symbolic system.
    chunk : int
        Number of frequencies evaluated per batch (bounds memory).
    """

    def __init__(self, assembly, chunk=4096):
        self.assembly = assembly
        self.chunk = int(chunk)
        mats = {"T": assembly.T, "A": assembly.A, "C_R": assembly.C_R, "C_X": assembly.C_X}
        self._shapes = {k: M.shape for k, M in mats.items()}
        self._slots = []   # (matrix name, i, k)
        exprs = []
        for key, M in mats.items():
            for i in range(M.rows):
                for k in range(M.cols):
                    if M[i, k] != 0:
                        self._slots.append((key, i, k))
                        exprs.append(M[i, k])
        args = [assembly.s, *assembly.parameters]
        self._fn = shared_lambdify(args, exprs, getattr(assembly, "functions", {})) if exprs else None
        # per matrix: the rows, columns and positions in the function's results of its entries (one point)
        by_key = {}
        for j, (key, i, k) in enumerate(self._slots):
            by_key.setdefault(key, []).append((i, k, j))
        self._index = {key: tuple(np.array(c, dtype=np.intp) for c in zip(*v)) for key, v in by_key.items()}
        self._csc = None

    @property
    def t_nonzeros(self):
        """Number of structural nonzeros of ``T``."""
        return int(self._index["T"][0].size) if "T" in self._index else 0

    def sparse_T(self, s, param_values):
        """``T`` at one Laplace point ``s`` (rad/s) as a :class:`scipy.sparse.csc_matrix` of its structural
        nonzeros (the entries the assembly does not make zero), without forming the dense matrix.

        Parameters
        ----------
        s : complex
            Laplace point, rad/s.
        param_values : array_like
            Parameter vector (SI units).

        Returns
        -------
        scipy.sparse.csc_matrix
            Complex, of the shape of ``T``.
        """
        import scipy.sparse

        n = self._shapes["T"]
        if self._csc is None:
            i, k, j = self._index.get("T", (np.zeros(0, np.intp),) * 3)
            order = np.lexsort((i, k))                       # by column, then row
            indptr = np.concatenate([[0], np.cumsum(np.bincount(k, minlength=n[1]))]).astype(np.intp)
            self._csc = (j[order], i[order], indptr)
        j, rows, indptr = self._csc
        data = np.zeros(j.size, dtype=complex)
        if self._fn is not None and j.size:
            pars = [np.float64(v) for v in param_values]
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                vals = np.array(self._fn(np.complex128(s), *pars), dtype=complex)
            data = vals[j]
        return scipy.sparse.csc_matrix((data, rows, indptr), shape=n)

    def matrices(self, s, param_values):
        """Evaluate ``T, A, C_R, C_X`` at the Laplace points ``s`` (rad/s, complex array).

        Returns
        -------
        dict of ndarray
            Each of shape ``(len(s),) + matrix shape``, complex.
        """
        s = np.asarray(s, dtype=complex).ravel()
        out = {k: np.zeros((s.size,) + shp, dtype=complex) for k, shp in self._shapes.items()}
        if self._fn is None:
            return out
        pars = [np.float64(v) for v in param_values]     # numpy scalars: overflow gives inf
        if s.size == 1:
            # one point (the secant's, the polish's): the entries as numpy scalars, a tenth of the time of
            # arrays of one point, and placed by index
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                vals = np.array(self._fn(np.complex128(s[0]), *pars), dtype=complex)
            for key, (i, k, j) in self._index.items():
                out[key][0, i, k] = vals[j]
            return out
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            vals = self._fn(s, *pars)
        for (key, i, k), v in zip(self._slots, vals):
            out[key][:, i, k] = v
        return out

    def __call__(self, f, param_values):
        """Frequency response at ``f`` (Hz): complex array ``(len(f), p, m)``."""
        f = np.asarray(f, dtype=float).ravel()
        p, m = self._shapes["C_X"]
        H = np.empty((f.size, p, m), dtype=complex)
        for start in range(0, f.size, self.chunk):
            sl = slice(start, min(start + self.chunk, f.size))
            M = self.matrices(2j * np.pi * f[sl], param_values)
            if M["T"].shape[1] == 0:
                H[sl] = M["C_X"]
                continue
            H[sl] = _solve_chunk(M)
        return H
