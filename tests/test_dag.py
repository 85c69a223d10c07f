"""Graph-aware walks (``e2esus.dag``) against sympy's own tree walks, on random and on heavily shared expressions."""

from __future__ import annotations

import math
import time

import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from e2esus import dag

X, Y, Z, S = sp.symbols("x y z s")
LEAVES = [X, Y, Z, S, sp.Integer(2), sp.Rational(1, 3), sp.Float(0.25), sp.I]


@st.composite
def expressions(draw, depth=4):
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(LEAVES))
    op = draw(st.sampled_from(["add", "mul", "pow", "sqrt", "coth", "exp"]))
    a = draw(expressions(depth - 1))
    if op in ("sqrt", "coth", "exp"):
        return getattr(sp, op)(a)
    b = draw(expressions(depth - 1))
    if op == "pow":
        return a ** draw(st.sampled_from([2, -1, sp.Rational(1, 2)]))
    return a + b if op == "add" else a * b


def shared_chain(n):
    """Products of 2 x 2 matrices: every entry refers to every entry of its factors (tree ~ 4^n, graph ~ n)."""
    M = sp.Matrix([[sp.cosh(S * X), sp.sinh(S * X) / S], [S * sp.sinh(S * X), sp.cosh(S * X)]])
    P = M
    for k in range(n - 1):
        P = (M.subs(X, X + k) * P).applyfunc(lambda e: e)
    return P


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(expressions(), min_size=1, max_size=4))
def test_against_sympy_on_random_expressions(exprs):
    mapping = {X: Y + 1, S: sp.Integer(3)}
    assert dag.xreplace(exprs, mapping) == [e.xreplace(mapping) for e in exprs]
    assert dag.free_symbols(exprs) == set().union(*(e.free_symbols for e in exprs))
    assert dag.has_any(exprs, [sp.coth]) == any(e.has(sp.coth) for e in exprs)
    assert dag.tree_size(exprs) == sum(sum(1 for _ in sp.preorder_traversal(e)) for e in exprs)
    reps, reduced = dag.cse(exprs)
    back = list(reduced)
    for sym, val in reversed(reps):
        back = [b.xreplace({sym: val}) for b in back]
    # rebuilt, sympy evaluates again (sqrt(sqrt(e) e) becomes sqrt(e^(3/2))): the same values, 30 digits
    point = {X: sp.Rational(3, 7), Y: sp.Rational(-5, 11), Z: sp.Rational(13, 17), S: sp.Rational(2, 9)}
    for b, e in zip(back, exprs):
        if b == e:
            continue
        vb, ve = (complex(sp.N(v.xreplace(point), 30)) for v in (b, e))
        assert abs(vb - ve) <= 1e-25 * max(1.0, abs(ve)), (b, e)
    # every named sub-expression is used at least twice: in the others or in the results
    for sym, _ in reps:
        uses = sum(v.count(sym) for _, v in reps) + sum(r.count(sym) for r in reduced)
        assert uses >= 2


def test_shared_products_walk_the_graph():
    P = shared_chain(13)
    tree, graph = dag.tree_size(P), dag.graph_size(P)
    assert graph < 400 and tree > 1e5            # the tree is the graph unfolded
    t = time.perf_counter()
    Q = dag.xreplace(P, {X: Y})
    assert time.perf_counter() - t < 1.0
    assert Q == P.xreplace({X: Y})
    assert dag.free_symbols(Q) == {S, Y}


def test_lambdify_values_equal_the_expressions():
    """Numbers through the named sub-expressions equal the plain expressions' (same operations, numpy)."""
    P = shared_chain(6)
    f = dag.lambdify([S, X], P, modules="numpy")
    g = sp.lambdify([S, X], P, modules="numpy")
    for s, x in [(0.3 + 0.1j, 0.2), (2.0j, -0.7)]:
        np.testing.assert_allclose(np.array(f(s, x), dtype=complex), np.array(g(s, x), dtype=complex), rtol=1e-13)
    # against 30-digit mpmath
    import mpmath

    h = dag.lambdify([S, X], P, modules="mpmath")
    with mpmath.workdps(30):
        ref = mpmath.matrix(sp.lambdify([S, X], P, modules="mpmath")(mpmath.mpc("0.3", "0.1"), mpmath.mpf("0.2")))
        got = mpmath.matrix(h(mpmath.mpc("0.3", "0.1"), mpmath.mpf("0.2")))
        assert max(abs(got[i, j] - ref[i, j]) / abs(ref[i, j]) for i in range(2) for j in range(2)) < 1e-28


def test_matrix_and_scalar_shapes():
    M = sp.Matrix([[X + Y, (X + Y) ** 2], [0, sp.sqrt(X + Y)]])
    reps, reduced = dag.cse(M)
    assert isinstance(reduced, sp.MatrixBase) and reduced.shape == (2, 2)
    assert len(reps) == 1 and reps[0][1] == X + Y
    assert dag.xreplace(X + Y, {Y: Z}) == X + Z
    assert dag.xreplace(M, {}) == M
    assert math.isclose(float(dag.lambdify([X, Y], (X + Y) ** 2 + (X + Y))(1.0, 2.0)), 12.0)


def test_lambdify_renamed_takes_names_that_are_no_identifiers():
    """Parameters named like ``tm.m`` or ``w1.T``: the renamed function equals sympy's dummified one, for an
    expression, a list, a matrix and an empty matrix."""
    a, b, c = sp.symbols("tm.m w1.T blade-k", positive=True)
    e = sp.sqrt(a * b) / (c + a) ** 2 + sp.cosh(b / c)
    args = [a, b, c]
    vals = (2.5, 0.3, 1.7)
    for expr in (e, [e, a + b, c], sp.Matrix([[e, a], [b * c, e ** 2]])):
        got = dag.lambdify_renamed(args, expr, modules="numpy")(*vals)
        ref = sp.lambdify(args, expr, modules="numpy", dummify=True)(*vals)
        np.testing.assert_allclose(np.array(got, dtype=float), np.array(ref, dtype=float), rtol=1e-15)
    assert math.isclose(dag.lambdify_renamed(args, e, modules="math")(*vals),
                        math.sqrt(2.5 * 0.3) / (1.7 + 2.5) ** 2 + math.cosh(0.3 / 1.7), rel_tol=1e-14)
    assert np.array(dag.lambdify_renamed(args, sp.zeros(3, 0), modules="numpy")(*vals)).size == 0
