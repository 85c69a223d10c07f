r"""Walks of sympy expressions that visit every distinct sub-expression once.

A wire made of segments has end compliances whose expressions share their
sub-expressions heavily: the chain's products refer to every entry of their
factors, so the *tree* of the aLIGO quad's ``T`` with three-segment fibres
has about 1e6 nodes while its *graph* (distinct sub-expressions) has under
a thousand.  sympy's ``xreplace``, ``atoms``, ``has`` and ``lambdify``
walk trees: each visit of a shared node walks it again.  The functions here
keep a table of the nodes already done, so their cost is the size of the
graph:

* :func:`xreplace`: ``expr.xreplace(mapping)``, each distinct node rebuilt
  once;
* :func:`free_symbols` and :func:`has_any`;
* :func:`cse`: every non-atomic node with more than one parent (over all the
  expressions together) becomes a named sub-expression, in an order where
  each refers only to earlier ones; the arithmetic is that of the
  expressions themselves (nothing regrouped), and the signature is that of
  ``sympy.cse`` as ``lambdify(..., cse=...)`` takes it;
* :func:`lambdify`: ``sympy.lambdify`` of the reduced expressions with
  those sub-expressions (its own walks then see the small reduced forms);
* :func:`lambdify_renamed`: the same for arguments whose names are no
  identifiers (``sympy.lambdify(..., dummify=True)`` walks the tree once
  per argument; here one walk of the graph renames them all);
* :func:`tree_size` and :func:`graph_size`: the two counts.

Results equal sympy's: ``xreplace`` builds the same expressions (the same
constructor calls on the same arguments), ``cse`` returns sub-expressions
that substitute back to the inputs exactly.
"""

from __future__ import annotations

import sympy as sp

__all__ = ["xreplace", "nodes", "free_symbols", "has_any", "cse", "lambdify", "lambdify_renamed", "tree_size",
           "graph_size"]


def _flat(expr):
    """``(list of expressions, rebuild)`` of a Matrix, a sequence or one expression."""
    if isinstance(expr, sp.MatrixBase):
        shape, cls = expr.shape, type(expr)
        return list(expr), lambda xs: cls(shape[0], shape[1], list(xs))
    if isinstance(expr, (list, tuple)):
        kind = type(expr)
        return [sp.sympify(e) for e in expr], lambda xs: kind(xs)
    return [sp.sympify(expr)], lambda xs: xs[0]


def _postorder(roots):
    """The distinct nodes under ``roots``, every node after its arguments (iterative)."""
    done, order = set(), []
    for root in roots:
        if root in done:
            continue
        stack = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            if node in done:
                continue
            if expanded or not node.args:
                done.add(node)
                order.append(node)
                continue
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in done)
    return order


def xreplace(expr, mapping):
    """``expr.xreplace(mapping)`` with every distinct sub-expression rebuilt once.

    Parameters
    ----------
    expr : sympy expression, Matrix, list or tuple
    mapping : dict
        ``{old: new}``; as for ``xreplace``, a node found in it is replaced
        whole and not entered.

    Returns
    -------
    The same kind as ``expr``.
    """
    items, rebuild = _flat(expr)
    if not mapping:
        return rebuild(items)
    memo = {}
    done, order = set(), []
    for root in items:                  # the post-order, not entering replaced nodes
        stack = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            if node in done:
                continue
            if node in mapping or expanded or not node.args:
                done.add(node)
                order.append(node)
                continue
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in done)
    for node in order:
        if node in mapping:
            memo[node] = mapping[node]
        elif not node.args:
            memo[node] = node
        else:
            args = tuple(memo[a] for a in node.args)
            memo[node] = node if all(a is b for a, b in zip(args, node.args)) else node.func(*args)
    return rebuild([memo[e] for e in items])


def nodes(expr):
    """The distinct nodes of ``expr`` (an expression, Matrix or sequence), each after its arguments."""
    items, _ = _flat(expr)
    return _postorder(items)


def free_symbols(expr):
    """The set of Symbols in ``expr`` (an expression, Matrix or sequence), each node visited once."""
    items, _ = _flat(expr)
    return {n for n in _postorder(items) if n.is_Symbol}


def has_any(expr, kinds):
    """True if a node of ``expr`` is an instance of one of the classes ``kinds`` (each node visited once)."""
    items, _ = _flat(expr)
    kinds = tuple(kinds)
    return any(isinstance(n, kinds) or (isinstance(n, sp.Basic) and n.func in kinds) for n in _postorder(items))


def tree_size(expr):
    """Nodes of ``expr`` counted as a tree (a shared sub-expression once per use); exact, in graph time."""
    items, _ = _flat(expr)
    size = {}
    for n in _postorder(items):
        size[n] = 1 + sum(size[a] for a in n.args)
    return sum(size[e] for e in items)


def graph_size(expr):
    """Distinct nodes of ``expr`` (an expression, Matrix or sequence)."""
    items, _ = _flat(expr)
    return len(_postorder(items))


def cse(exprs, symbols=None):
    """Common sub-expressions of a graph: ``(replacements, reduced)`` as ``sympy.cse`` returns them.

    Every non-atomic node used by more than one parent (or by more than one
    of ``exprs``) is named; nothing is regrouped, so the arithmetic is that
    of the expressions.

    Parameters
    ----------
    exprs : sympy expression, Matrix, list or tuple
    symbols : iterator of sympy.Symbol, optional
        Names of the sub-expressions (default ``x0, x1, ...`` not clashing
        with the expressions' symbols).

    Returns
    -------
    list of (Symbol, expression), and ``exprs`` reduced (the same kind)
    """
    items, rebuild = _flat(exprs)
    order = _postorder(items)
    uses = {}
    for n in order:
        for a in n.args:
            uses[a] = uses.get(a, 0) + 1
    for e in items:
        uses[e] = uses.get(e, 0) + 1
    if symbols is None:
        taken = {n.name for n in order if n.is_Symbol}
        symbols = (sp.Symbol(f"x{k}") for k in _count() if f"x{k}" not in taken)
    memo, reps = {}, []
    for n in order:
        if not n.args:
            memo[n] = n
            continue
        args = tuple(memo[a] for a in n.args)
        new = n if all(a is b for a, b in zip(args, n.args)) else n.func(*args)
        if uses.get(n, 0) > 1:
            sym = next(symbols)
            reps.append((sym, new))
            memo[n] = sym
        else:
            memo[n] = new
    return reps, rebuild([memo[e] for e in items])


def _count():
    k = 0
    while True:
        yield k
        k += 1


def lambdify(args, expr, modules=None, **kwargs):
    """``sympy.lambdify(args, expr, modules)`` through :func:`cse`: the generated code and every walk are
    linear in the graph of ``expr``.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        Plain symbols with identifier names (no dummification is needed).
    expr : sympy expression, Matrix, list or tuple
    modules : as for ``sympy.lambdify``
    **kwargs
        Passed to ``sympy.lambdify`` (not ``cse``).

    Returns
    -------
    callable
    """
    reps, reduced = cse(expr)
    return sp.lambdify(args, reduced, modules=modules, cse=lambda e: (reps, e), **kwargs)


def lambdify_renamed(args, expr, modules=None):
    """``sympy.lambdify(args, expr, modules, dummify=True)``: the arguments renamed to identifiers in one walk
    of the graph (:func:`xreplace`), then :func:`lambdify`.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        Any names (model parameters such as ``tm.m``).
    expr : sympy expression, Matrix, list or tuple
    modules : as for ``sympy.lambdify``

    Returns
    -------
    callable
        Of the values of ``args``, positionally.
    """
    args = list(args)
    # plain symbols with identifier names no other symbol of ``expr`` has (sympy's lambdify dummifies every
    # argument when one of them is a Dummy)
    taken = {str(x) for x in free_symbols(expr)}
    names, k = [], 0
    for _ in args:
        while f"_a{k}" in taken:
            k += 1
        names.append(f"_a{k}")
        k += 1
    plain = [sp.Symbol(n) for n in names]
    return lambdify(plain, xreplace(expr, dict(zip(args, plain))), modules=modules)
