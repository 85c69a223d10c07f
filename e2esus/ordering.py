"""Static pivot orders of sparse matrices, and what an elimination in that order costs.

Pure Python on sparsity patterns (sets of ``(row, column)``): the
assembler uses the cost to choose between equivalent forms of ``T``, the
compiled backend the order to write its elimination out.
"""

from __future__ import annotations

from .errors import BackendError

__all__ = ["elimination_cost", "pivot_order", "solve_cost"]


def pivot_order(pattern, n, cost=False):
    """Minimum-degree diagonal pivot order of an ``n x n`` sparsity pattern.

    Parameters
    ----------
    pattern : set of (int, int)
        Structurally nonzero entries ``(row, col)``.
    n : int
        Matrix size.

    cost : bool or "factors"
        Also return the number of multiply-adds of the elimination
        (Schur updates of the remaining rows, fill included), and with
        ``"factors"`` the number of entries of the triangular factors.

    Returns
    -------
    list of int or (list of int, int)
        The rows (and columns) in elimination order, and the cost if asked.

    Raises
    ------
    BackendError
        If at some step no remaining row has a structurally nonzero diagonal.
    """
    rows = {i: set() for i in range(n)}
    cols = {j: set() for j in range(n)}
    for i, j in pattern:
        rows[i].add(j)
        cols[j].add(i)
    left = set(range(n))
    order = []
    updates = 0
    factors = 0
    while left:
        cands = [k for k in left if k in rows[k]]
        if not cands:
            raise BackendError(
                "the linear system has no structurally nonzero diagonal pivot left "
                f"(rows {sorted(left)[:10]}); a static diagonal pivot order does not exist")
        # least fill-in first, ties by index (a band is eliminated top to bottom;
        # eliminating it from both ends at once measured slower)
        k = min(cands, key=lambda c: ((len(rows[c]) - 1) * (len(cols[c]) - 1), c))
        order.append(k)
        left.discard(k)
        r_k = rows[k] & left
        c_k = cols[k] & left
        updates += len(r_k) * len(c_k) + len(c_k)
        factors += len(r_k) + len(c_k) + 1
        for i in c_k:
            rows[i].discard(k)
            rows[i] |= r_k
            for j in r_k:
                cols[j].add(i)
        for j in r_k:
            cols[j].discard(k)
        rows[k] = set()
        cols[k] = set()
    if cost == "factors":
        return order, updates, factors
    return (order, updates) if cost else order


def elimination_cost(pattern, n):
    """Multiply-adds of the minimum-degree elimination of an ``n x n`` pattern (see :func:`pivot_order`).

    Returns ``None`` when no static diagonal pivot order exists.
    """
    try:
        return pivot_order(pattern, n, cost=True)[1]
    except BackendError:
        return None


def solve_cost(pattern, n, n_rhs):
    """Multiply-adds of factoring an ``n x n`` pattern and solving ``n_rhs`` right-hand sides.

    The elimination of :func:`pivot_order` plus one forward and one back
    substitution per right-hand side over the factors' entries (dense
    right-hand sides: an upper bound).  ``None`` when no static diagonal
    pivot order exists.
    """
    try:
        _, updates, factors = pivot_order(pattern, n, cost="factors")
    except BackendError:
        return None
    return updates + int(n_rhs) * factors
