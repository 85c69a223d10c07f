r"""Sparse complex linear solves in CasADi expressions.

Two ways of computing ``X = T^{-1} B`` from complex pair entries:

:func:`lu_solve`
    Gaussian elimination written out entry by entry in complex pairs on the
    sparsity pattern of ``T``, with a static (build-time) pivot order chosen
    by minimum degree among the rows with a structurally nonzero diagonal.
    ``T`` is complex symmetric for reciprocal models, and diagonal pivoting
    in a fill-reducing order is what LDL^T does for such matrices; for the
    banded chains the order is the natural one and there is no fill-in.  Only
    the structurally nonzero products appear in the generated code.

:func:`embedded_solve`
    The real block embedding ``[[Tr, -Ti], [Ti, Tr]] [Xr; Xi] = [Br; Bi]``
    solved with CasADi's ``solve`` (symbolic QR for ``SX``, or a ``Linsol``
    plugin for ``MX``).

A pivot that vanishes numerically (not structurally) is not detected by the
static order; it yields ``inf``/``nan`` in the result rather than a silently
wrong number.
"""

from __future__ import annotations

import casadi as ca

from ..errors import BackendError
from ..ordering import pivot_order
from . import casadi_complex as cc

__all__ = ["pivot_order", "lu_solve", "embedded_solve", "dense_parts"]


def lu_solve(T, n, B, ncols, order=None, flags=None, symmetric=False):
    """Solve ``T X = B`` in complex pairs by sparse Gaussian elimination.

    Parameters
    ----------
    T : dict {(i, j): CSX}
        Structurally nonzero entries of the ``n x n`` matrix.
    n : int
        Size of ``T``.
    B : dict {(i, c): CSX}
        Structurally nonzero entries of the ``n x ncols`` right-hand side.
    ncols : int
        Number of right-hand sides.
    order : list of int, optional
        Pivot order; default :func:`pivot_order` of ``T``'s pattern.
    flags : list, optional
        If given, pivots are inverted with
        :func:`~e2esus.backends.casadi_complex.recip_fast` and its range flags
        are appended to this list (a nonzero flag means: recompute with
        ``flags=None``, which uses Smith's algorithm throughout).
    symmetric : bool
        ``T`` is (complex) symmetric, ``T_ij = T_ji`` entry by entry: every
        Schur update is computed once for each pair ``(i, j)`` and stored
        for both, which halves the work of the elimination (the ``L D L^T``
        factorisation in the same diagonal pivot order).  The values are
        those of the full elimination, whose two updates of a pair are the
        same expressions.

    Returns
    -------
    dict {(i, c): CSX}
        Structurally nonzero entries of ``X``.
    """
    if order is None:
        order = pivot_order(set(T), n)
    rows = {i: {} for i in range(n)}
    for (i, j), v in T.items():
        rows[i][j] = v
    rhs = {i: {} for i in range(n)}
    for (i, c), v in B.items():
        rhs[i][c] = v
    done = set()
    inv, ys, ws = {}, {}, {}
    pos = {k: a for a, k in enumerate(order)}
    for k in order:
        piv = rows[k].get(k)
        if piv is None:
            raise BackendError(f"structurally zero pivot at row {k}")
        if flags is None:
            ik = inv[k] = cc.recip(piv)
        else:
            ik, bad = cc.recip_fast(piv)
            inv[k] = ik
            if not cc._is_zero(bad):
                flags.append(bad)
        done.add(k)
        upper = {j: v for j, v in rows[k].items() if j not in done}
        # y_k = b_k / p_k, multipliers l_ik = T_ik / p_k, Schur update T_ij -= l_ik T_kj
        # (forming T_ik T_kj first would shorten the chain of dependent pivots by a
        # multiplication, but it can overflow where this order does not)
        yk = ys[k] = {c: cc.mul(bkc, ik) for c, bkc in rhs[k].items()}
        for i in list(rows):
            if i in done or k not in rows[i]:
                continue
            tik = rows[i].pop(k)
            ri = rows[i]
            lik = cc.mul(tik, ik) if upper else None
            for j, ukj in upper.items():
                if symmetric and pos[j] < pos[i]:
                    continue          # stored when row j is updated (T_ij = T_ji)
                prod = cc.mul(lik, ukj)
                ri[j] = cc.sub(ri[j], prod) if j in ri else cc.neg(prod)
                if symmetric and j != i:
                    rows[j][i] = ri[j]
            for c, yc in yk.items():
                prod = cc.mul(tik, yc)
                rhs[i][c] = cc.sub(rhs[i][c], prod) if c in rhs[i] else cc.neg(prod)
        # back substitution uses U_kj / p_k
        ws[k] = {j: cc.mul(ukj, ik) for j, ukj in upper.items()}
        rows[k] = {}
    X = {}
    for k in reversed(order):
        for c in range(ncols):
            acc = ys[k].get(c)
            for j, wkj in ws[k].items():
                xj = X.get((j, c))
                if xj is None:
                    continue
                prod = cc.mul(wkj, xj)
                acc = cc.neg(prod) if acc is None else cc.sub(acc, prod)
            if acc is not None:
                X[(k, c)] = acc
    return X


def dense_parts(entries, shape):
    """Real and imaginary parts of a sparse complex-pair matrix as ``SX`` matrices.

    Parameters
    ----------
    entries : dict {(i, j): CSX}
        Structurally nonzero entries (dimensionless indices; the values keep
        whatever unit the matrix has).
    shape : (int, int)
        ``(rows, cols)`` of the matrix.

    Returns
    -------
    (casadi.SX, casadi.SX)
        ``(Re, Im)``, each of ``shape``; absent entries are structural zeros.
    """
    re = ca.SX(*shape)
    im = ca.SX(*shape)
    for (i, j), v in entries.items():
        re[i, j] = v.re
        im[i, j] = v.im
    return re, im


def embedded_solve(T, n, B, ncols, linsol=None):
    """Solve ``T X = B`` through the real block embedding.

    Parameters
    ----------
    T, n, B, ncols
        As for :func:`lu_solve`.
    linsol : str, optional
        ``None`` for ``casadi.solve`` on ``SX`` (symbolic QR); otherwise the
        name of a ``Linsol`` plugin (``"qr"``, ``"ldl"``) used on an ``MX``
        graph built around the ``SX`` entries.

    Returns
    -------
    dict {(i, c): CSX} or (Xr, Xi)
        For ``linsol=None`` the entries of ``X``; otherwise a function of the
        entries returning ``MX`` parts ``(Xr, Xi)`` (see the caller).
    """
    Tr, Ti = dense_parts(T, (n, n))
    Br, Bi = dense_parts(B, (n, ncols))
    M = ca.vertcat(ca.horzcat(Tr, -Ti), ca.horzcat(Ti, Tr))
    rhs = ca.vertcat(Br, Bi)
    if linsol is None:
        sol = ca.solve(M, rhs)
        X = {}
        for i in range(n):
            for c in range(ncols):
                X[(i, c)] = cc.CSX(sol[i, c], sol[n + i, c])
        return X
    return M, rhs
