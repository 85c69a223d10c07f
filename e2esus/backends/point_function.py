r"""A selection's point function: ``H`` at one frequency, translated into CasADi complex pairs.

The assembled sympy matrices ``T``, ``A``, ``C_R``, ``C_X`` are translated
(:class:`~e2esus.backends.translate.Translator`) into CasADi ``SX``
expressions on (re, im) pairs, and ``T R = A X`` is solved by a sparse
elimination on the pattern of ``T`` with a static pivot order
(:mod:`e2esus.backends.csolve`); only the requested output rows and input
columns are computed, solving for whichever of the two sets is smaller:

.. code-block:: text

    prep(p[n_p]) -> c               (the parameter-only sub-expressions)
    point(f[1], c) -> H[2*n_out*n_in][, bad]   (Re, Im interleaved, row-major (output, input))

With ``fast=True`` the complex reciprocals are computed with one division
and ``bad`` flags the points where some ``|z|^2`` left the safe range
(recomputed by the function built with ``fast=False``, Smith's algorithm).
:class:`PointFunctions` maps the point function over blocks of points,
optionally in lockstep (:mod:`e2esus.backends.lanes`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import BackendError, ChannelError
from . import casadi_complex as cc
from .csolve import dense_parts, embedded_solve, lu_solve, pivot_order
from .translate import Translator

__all__ = ["POINT_NAME", "BLOCK_NAME", "select_channels", "entries_of", "PointFunctions", "lu_products",
           "build_point_function"]

#: Default name of the point function (and the prefix of its ``prep``).
POINT_NAME = "e2esus_point"
#: Default name of the block function (and of the generated C file).
BLOCK_NAME = "e2esus_block"


def select_channels(names, wanted, what, source):
    """Indices of ``wanted`` (names or indices) in ``names``.

    Parameters
    ----------
    names : sequence of str
        All channel names.
    wanted : sequence of str or int, or None
        Names or indices; ``None``: all.
    what : str
        ``"inputs"`` or ``"outputs"``, for messages.
    source : str
        Model file name, for messages.

    Returns
    -------
    list of int

    Raises
    ------
    ChannelError
        An unknown name, naming ``what``.
    BackendError
        An index out of range.
    """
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
            raise ChannelError(source, what, f"unknown channel {w!r} (known: {', '.join(names)})")
    return out


def entries_of(M, tr, rows=None, cols=None):
    """Structurally nonzero entries of a sympy matrix, translated.

    Parameters
    ----------
    M : sympy.Matrix
        The matrix.
    tr : Translator
        :class:`~e2esus.backends.translate.Translator` of its expressions.
    rows, cols : sequence of int, optional
        The rows and columns to take (default all); the keys count positions in them.

    Returns
    -------
    dict {(int, int): CSX}
    """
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

    def composed(self, name=POINT_NAME):
        """``(f, p) -> H`` as one ``MX`` function."""
        f = ca.MX.sym("f")
        p = ca.MX.sym("p", self.prep.size1_in(0))
        outs = self.point(f, self.prep(p))
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        return ca.Function(name, [f, p], list(outs), ["f", "p"], self.point.name_out())

    def block(self, size, name=BLOCK_NAME, lockstep=1):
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
            one :func:`~e2esus.backends.codegen.generate_code` rewrites in lockstep form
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


def lu_products(T, n, A, k, CR, pout, H, transposed, flags, symmetric=False):
    """Add ``C_R T^{-1} A`` to ``H`` by sparse elimination (:func:`~e2esus.backends.csolve.lu_solve`).

    Parameters
    ----------
    T, A, CR : dict {(int, int): CSX}
        Structurally nonzero entries of ``T`` (``n x n``), ``A`` (``n x k``)
        and ``C_R`` (``pout x n``).
    n, k, pout : int
        Sizes.
    H : dict {(int, int): CSX}
        Entries of ``H`` (seeded with ``C_X``), updated in place.
    transposed : bool
        Solve ``T^T Y = C_R^T`` (``pout`` right-hand sides) and form
        ``Y^T A``; otherwise solve ``T X = A`` (``k`` right-hand sides) and
        form ``C_R X``.  Entry ``(i, b)`` of ``H`` then depends only on row
        ``i`` of ``C_R``, column ``b`` of ``A``, ``T`` and the direction,
        whichever other rows and columns are computed with it.
    flags : list or None
        Range flags of the pivots (see :func:`~e2esus.backends.csolve.lu_solve`).
    symmetric : bool
        ``T`` is symmetric entry by entry (:meth:`~e2esus.assembly.Assembly.is_symmetric`):
        the elimination computes each pair of Schur updates once.
    """
    def accumulate(i, j, v):
        H[(i, j)] = cc.add(H[(i, j)], v) if (i, j) in H else v

    if transposed:
        # H_R = (T^-T C_R^T)^T A : solve with the output rows as right-hand sides
        TT = {(j, i): v for (i, j), v in T.items()}
        Y = lu_solve(TT, n, {(j, i): v for (i, j), v in CR.items()}, pout,
                     order=pivot_order(set(TT), n), flags=flags, symmetric=symmetric)
        by_row = {}
        for (r, b), v in A.items():
            by_row.setdefault(r, []).append((b, v))
        for (r, i), y in Y.items():
            for b, a in by_row.get(r, ()):
                accumulate(i, b, cc.mul(y, a))
    else:
        X = lu_solve(T, n, A, k, flags=flags, symmetric=symmetric)
        by_col = {}
        for (i, r), v in CR.items():
            by_col.setdefault(r, []).append((i, v))
        for (r, b), x in X.items():
            for i, cval in by_col.get(r, ()):
                accumulate(i, b, cc.mul(cval, x))


def build_point_function(assembly, *, source="<model>", inputs=None, outputs=None, solver="lu",
                         name=POINT_NAME, split=False, parts=False, fast=False, symmetric=False):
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
    symmetric : bool
        Use the symmetric elimination (:func:`~e2esus.backends.csolve.lu_solve`)
        when ``T`` is symmetric: half the Schur updates, but GCC compiles
        the result of a large model several times slower (each shared
        update is used far from where it is computed), so it is off by
        default (see ``benchmarks/RESULTS.md``).

    Returns
    -------
    casadi.Function or PointFunctions
        ``(f [Hz], p) -> H``.
    """
    assembly.check_symbols(source)
    in_idx = select_channels(list(assembly.inputs), inputs, "inputs", source)
    out_idx = select_channels(list(assembly.outputs), outputs, "outputs", source)
    n = assembly.T.rows
    k, pout = len(in_idx), len(out_idx)
    f = ca.SX.sym("f")
    p = ca.SX.sym("p", len(assembly.parameters))
    flags = [] if fast else None
    tr = Translator(assembly.s, assembly.parameters, f, p, source, hoist=True, flags=flags,
                    tables=getattr(assembly, "functions", None))

    T = entries_of(assembly.T, tr)
    A = entries_of(assembly.A, tr, cols=in_idx)
    CR = entries_of(assembly.C_R, tr, rows=out_idx)
    CX = entries_of(assembly.C_X, tr, rows=out_idx, cols=in_idx)
    c = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    prep_out = ca.vertcat(*tr.hoisted_values) if tr.hoisted_values else ca.SX(0, 1)
    prep = ca.Function(f"{name}_prep", [p], [ca.cse(ca.densify(prep_out))], ["p"], ["c"])

    H = {key: v for key, v in CX.items()}

    def accumulate(i, j, v):
        H[(i, j)] = cc.add(H[(i, j)], v) if (i, j) in H else v

    point = None
    if n and CR and A:
        if solver == "lu":
            lu_products(T, n, A, k, CR, pout, H, pout < k, flags, symmetric and assembly.is_symmetric())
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
            extra, extra_names = [cc.range_flag(flags or [])], ["bad"]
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

