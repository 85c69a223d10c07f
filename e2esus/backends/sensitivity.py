r"""Exact parameter derivatives of ``H(f) = C_R T^{-1} A + C_X``, compiled like the responses.

The response evaluators (:mod:`e2esus.backends.compiled`) compute ``H`` from
the entries of ``T``, ``A``, ``C_R`` and ``C_X``, translated into complex
pairs over CasADi ``SX`` (:class:`~e2esus.backends.translate.Translator`),
with the parameter-only sub-expressions ``c(p)`` hoisted out of the
frequency loop.  This module differentiates those same expressions.

Derivation
----------
Let ``X = T^{-1} A`` (``n x k``) and ``Y^T = C_R T^{-1}`` (``p_out x n``).
Differentiating ``T X = A`` along a direction ``dp`` of the parameter
vector gives ``T dX = dA - dT X``, hence

.. math::

    dH = dC_R\,X + C_R\,dX + dC_X
       = dC_R\,X + Y^T (dA - dT\,X) + dC_X .

* **Entries.**  ``dT``, ``dA``, ``dC_R``, ``dC_X`` are the directional
  derivatives of the translated entries, by CasADi's forward-mode
  algorithmic differentiation (``jtimes``) with respect to the hoisted
  symbols ``c`` along ``dc/dp_i``; the sparse Jacobian ``dc/dp`` is itself
  computed exactly in the parameter-only function (once per parameter
  vector), and its sparsity is structural in the point function: a
  direction touches only the entries that depend on it.  The
  derivative of a hyperbolic function reuses its value (``d tanh z = (1 -
  tanh^2 z) dz``), so an entry's derivative costs a few multiplications.
* **Solve, two ways.**  *Forward*: ``dX_j = T^{-1}(dA_j - dT_j X)`` for every
  direction ``j``, ``k (1 + n_dir)`` right-hand sides.  *Reverse* (adjoint):
  one solve for ``Y`` (``p_out`` right-hand sides) and then only sparse
  products per direction, ``k + p_out`` right-hand sides.  ``mode="auto"``
  takes the one with fewer.  Both eliminations are built on the same
  pattern and pivot order as the response's; their common factorisation is
  one set of expressions after CasADi's common-subexpression elimination.

The directions are entries ``p_i`` of the parameter vector: those that the
model parameters ``theta`` asked for move (``D = d pvec / d theta``,
:meth:`e2esus.model.Model.parameter_jacobian`); ``dH/d theta = sum_i
dH/dp_i D_i``.  One compiled library serves every point of differentiation.

Function layout
---------------
``prep(p) -> c_ext`` with ``c_ext = [c; nonzeros of dc/dp]``;
``point(f, c_ext) -> out[, bad]`` with ``out = [H; dH]`` in complex pairs,
``H`` row-major ``(output, input)`` and ``dH`` row-major ``(output, input,
direction)``.

The derivation and its checks: :doc:`/sensitivity` (``docs/sensitivity.md``).
"""

from __future__ import annotations

import time

import casadi as ca

from ..errors import BackendError
from . import casadi_complex as cc
from . import lanes
from .compiled import COMPILE_FLAGS, DEFAULT_BLOCK, PointFunctions, evaluator_from_parts
from .compiled import entries_of as _entries
from .compiled import select_channels as _select
from .csolve import lu_solve, pivot_order
from .kernel_sensitivity import KernelSensitivity, kernel_sensitivity
from .route import kernel_available
from .translate import Translator

__all__ = ["build_sensitivity_parts", "SensitivityEvaluator", "sensitivity_evaluator", "solve_mode"]

_NAME = "e2esus_sens"


def solve_mode(n_out, n_in, n_dir):
    """``"forward"`` or ``"reverse"``: the elimination with fewer right-hand sides.

    Parameters
    ----------
    n_out, n_in : int
        Outputs and inputs of the selection.
    n_dir : int
        Number of parameter directions.

    Returns
    -------
    str
        ``"forward"`` if ``n_in (1 + n_dir) <= n_in + n_out``, else ``"reverse"``.
    """
    return "forward" if n_in * (1 + n_dir) <= n_in + n_out else "reverse"


def _sx(x):
    return x if isinstance(x, ca.SX) else ca.SX(float(x))


def _derivatives(mats, c, dc):
    """Directional derivatives of every entry of ``mats`` along the columns of ``dc``.

    Parameters
    ----------
    mats : list of dict {(i, j): CSX}
    c : casadi.SX
        The hoisted symbols the entries depend on.
    dc : casadi.SX
        ``len(c) x n_dir``: their derivatives along each direction.

    Returns
    -------
    list of list of dict {(i, j): CSX}
        ``out[m][d]``: the derivative of matrix ``m`` along direction ``d``.
    """
    n_dir = dc.size2()
    flat, where = [], []
    for m, M in enumerate(mats):
        for key, v in M.items():
            where.append((m, key))
            flat += [_sx(v.re), _sx(v.im)]
    out = [[{} for _ in range(n_dir)] for _ in mats]
    if not flat or c.numel() == 0 or n_dir == 0:
        return out
    J = ca.jtimes(ca.vertcat(*flat), c, dc)
    for a, (m, key) in enumerate(where):
        for d in range(n_dir):
            re, im = J[2 * a, d], J[2 * a + 1, d]
            if re.is_zero() and im.is_zero():
                continue
            out[m][d][key] = cc.CSX(re, im)
    return out


def _matmul(L, R):
    """Sparse complex-pair product ``L R`` of entry dicts."""
    by_row = {}
    for (r, b), v in R.items():
        by_row.setdefault(r, []).append((b, v))
    out = {}
    for (i, r), lv in L.items():
        for b, rv in by_row.get(r, ()):
            prod = cc.mul(lv, rv)
            out[(i, b)] = cc.add(out[(i, b)], prod) if (i, b) in out else prod
    return out


def _axpy(acc, M, sign=1):
    for key, v in M.items():
        if key in acc:
            acc[key] = cc.add(acc[key], v) if sign > 0 else cc.sub(acc[key], v)
        else:
            acc[key] = v if sign > 0 else cc.neg(v)
    return acc


def build_sensitivity_parts(assembly, directions, *, source="<model>", inputs=None, outputs=None, fast=False,
                            mode="auto", name=_NAME):
    """The CasADi functions of ``H`` and ``dH/dp`` along ``n_dir`` directions at one frequency.

    Parameters
    ----------
    assembly : Assembly
        Assembled model (its numeric form).
    directions : sequence of int
        Entries of the parameter vector to differentiate by.
    source : str
        Model file name for error messages.
    inputs, outputs : sequence of str or int, optional
        Channel selection; default all.
    fast : bool
        One-division pivots with range flags (see
        :func:`~e2esus.backends.compiled.build_point_function`); adds the
        output ``bad``.
    mode : {"auto", "forward", "reverse"}
        Elimination of the derivative (module docstring).
    name : str
        Function name.

    Returns
    -------
    PointFunctions
        ``prep(p) -> c_ext`` and ``point(f [Hz], c_ext) -> out[, bad]``
        with ``shape = (n_out, n_in * (1 + n_dir))``.
    """
    assembly.check_symbols(source)
    in_idx = _select(list(assembly.inputs), inputs, "inputs", source)
    out_idx = _select(list(assembly.outputs), outputs, "outputs", source)
    n, k, pout = assembly.T.rows, len(in_idx), len(out_idx)
    directions = [int(i) for i in directions]
    n_p, n_dir = len(assembly.parameters), len(directions)
    if mode == "auto":
        mode = solve_mode(pout, k, n_dir)
    if mode not in ("forward", "reverse"):
        raise BackendError(f"unknown sensitivity mode {mode!r} (use 'auto', 'forward' or 'reverse')")
    f = ca.SX.sym("f")
    p = ca.SX.sym("p", n_p)
    flags = [] if fast else None
    tr = Translator(assembly.s, assembly.parameters, f, p, source, hoist=True, flags=flags,
                    tables=getattr(assembly, "functions", None))
    T = _entries(assembly.T, tr)
    A = _entries(assembly.A, tr, cols=in_idx)
    CR = _entries(assembly.C_R, tr, rows=out_idx)
    CX = _entries(assembly.C_X, tr, rows=out_idx, cols=in_idx)
    c = ca.vertcat(*tr.hoisted_symbols) if tr.hoisted_symbols else ca.SX(0, 1)
    cval = ca.vertcat(*tr.hoisted_values) if tr.hoisted_values else ca.SX(0, 1)
    n_c = c.numel()

    # parameter-only part: c and its derivatives by the parameter-vector entries ``directions`` (exact, sparse)
    sel = ca.vertcat(*[p[i] for i in directions]) if n_dir else ca.SX(0, 1)
    Jc = ca.jacobian(cval, sel) if n_c and n_dir else ca.SX(n_c, n_dir)
    nz = Jc.nonzeros()
    prep = ca.Function(f"{name}_prep", [p], [ca.cse(ca.densify(ca.vertcat(cval, *nz)))], ["p"], ["c"])
    # dc: the Jacobian's sparsity, its nonzeros symbols of their own (inputs after c)
    w = ca.SX.sym("dc", len(nz))
    dc = ca.SX(Jc.sparsity())
    if nz:
        dc.nz[:] = w
    dT, dA, dCR, dCX = _derivatives([T, A, CR, CX], c, dc)

    sym = assembly.is_symmetric()
    H = dict(CX)
    dH = [dict(d) for d in dCX]
    if n and A and CR:
        X = lu_solve(T, n, A, k, flags=flags, symmetric=sym)
        _axpy(H, _matmul(CR, X))
        for d in range(n_dir):
            _axpy(dH[d], _matmul(dCR[d], X))
        if mode == "forward":
            # dX_d = T^-1 (dA_d - dT_d X), every direction's columns in one elimination on T's pattern
            rhs = {}
            for d in range(n_dir):
                r = _axpy(dict(dA[d]), _matmul(dT[d], X), sign=-1)
                for (i, b), v in r.items():
                    rhs[(i, d * k + b)] = v
            dX = lu_solve(T, n, rhs, k * n_dir, flags=flags, symmetric=sym) if rhs else {}
            for d in range(n_dir):
                part = {(i, b - d * k): v for (i, b), v in dX.items() if d * k <= b < (d + 1) * k}
                _axpy(dH[d], _matmul(CR, part))
        else:
            # Y = T^-T C_R^T: the adjoint, then dH_d += Y^T (dA_d - dT_d X)
            TT = {(j, i): v for (i, j), v in T.items()}
            Y = lu_solve(TT, n, {(j, i): v for (i, j), v in CR.items()}, pout,
                         order=pivot_order(set(T), n) if sym else pivot_order(set(TT), n), flags=flags,
                         symmetric=sym)
            Yt = {(i, r): v for (r, i), v in Y.items()}
            for d in range(n_dir):
                r = _axpy(dict(dA[d]), _matmul(dT[d], X), sign=-1)
                _axpy(dH[d], _matmul(Yt, r))

    zero = ca.SX(0.0)
    flat = []
    for i in range(pout):
        for b in range(k):
            v = H.get((i, b))
            flat += [v.re, v.im] if v is not None else [zero, zero]
    for i in range(pout):
        for b in range(k):
            for d in range(n_dir):
                v = dH[d].get((i, b))
                flat += [v.re, v.im] if v is not None else [zero, zero]
    flat = [_sx(x) for x in flat]
    outs = [ca.densify(ca.vertcat(*flat))]
    names = ["out"]
    if fast:
        outs.append(cc.range_flag(flags))
        names.append("bad")
    point = ca.Function(name, [f, ca.vertcat(c, w)], ca.cse(outs), ["f", "c"], names)
    return PointFunctions(prep, point, (pout, k * (1 + n_dir)))


class SensitivityEvaluator:
    """``(H, dH/dp_i)`` at many frequencies for one channel selection and set of directions.

    Not constructed directly; see :func:`sensitivity_evaluator`.

    Attributes
    ----------
    backend : str
        ``"compiled"`` or ``"casadi"``.
    mode : str
        ``"forward"`` or ``"reverse"``.
    directions : tuple of int
        The parameter-vector entries differentiated by.
    shape : (int, int)
        ``(n_out, n_in)``.
    build_time : float
        Seconds of translation, differentiation and compilation.
    """

    def __init__(self, ev, shape, directions, mode, build_time=None):
        self._ev = ev
        self.shape = tuple(shape)
        self.directions = tuple(directions)
        self.mode = mode
        self.backend = ev.backend
        self.build_time = ev.build_time if build_time is None else build_time
        self.library = getattr(ev, "library", None)
        self._split = not isinstance(ev, KernelSensitivity)

    def __call__(self, f, pvec, *, threads=1):
        """Responses and their derivatives.

        Parameters
        ----------
        f : array_like
            Frequencies, Hz.
        pvec : array_like, shape (n_params,)
            Parameter vector (SI units).
        threads : int
            Worker threads of the compiled backend.

        Returns
        -------
        H : ndarray, complex, shape (len(f), n_out, n_in)
        dH : ndarray, complex, shape (len(f), n_out, n_in, len(directions))
            ``dH/dp_i`` in response units per unit of ``p_i``.
        """
        if not self._split:
            return self._ev(f, pvec, threads=threads)
        out = self._ev(f, pvec, threads=threads)
        out = out.reshape(out.shape[0], -1)
        pout, k = self.shape
        H = out[:, :pout * k].reshape(-1, pout, k)
        dH = out[:, pout * k:].reshape(-1, pout, k, len(self.directions))
        return H, dH


def sensitivity_evaluator(assembly, directions, backend="compiled", *, source="<model>", inputs=None,
                          outputs=None, mode="auto", cache_dir=None, block=DEFAULT_BLOCK, compiler="cc",
                          flags=COMPILE_FLAGS, lockstep=True):
    """Build a :class:`SensitivityEvaluator` (cached on ``assembly`` per selection, directions and mode).

    With the compiled backend, a compiler and the default flags, ``mode`` ``"auto"`` and ``"forward"``
    run on the fixed kernel (:mod:`~e2esus.backends.kernel_sensitivity`: the entries and their
    derivatives compile once per structure and directions, in seconds); ``"reverse"``, explicit flags or
    the ``"casadi"`` backend build the unrolled design of this module.

    Parameters
    ----------
    assembly : Assembly
        The numeric form of the model's assembly.
    directions : sequence of int
        Entries of the parameter vector to differentiate by.
    backend : {"compiled", "casadi"}
        Generated C (compiled once, cached on disk like the responses) or
        CasADi's virtual machine.
    source : str
        Model file name for messages.
    inputs, outputs : sequence of str or int, optional
        Channel selection.
    mode : {"auto", "forward", "reverse"}
        See :func:`build_sensitivity_parts`.
    cache_dir, block, compiler, flags, lockstep
        As for :func:`~e2esus.backends.compiled.build_evaluator`.

    Returns
    -------
    SensitivityEvaluator
    """
    if backend not in ("compiled", "casadi"):
        raise BackendError(f"unknown sensitivity backend {backend!r} (use 'compiled' or 'casadi')")
    in_idx = _select(list(assembly.inputs), inputs, "inputs", source)
    out_idx = _select(list(assembly.outputs), outputs, "outputs", source)
    directions = tuple(int(i) for i in directions)
    if mode in ("auto", "forward") and flags == COMPILE_FLAGS and kernel_available(backend, compiler):
        # the fixed kernel: entries and their derivatives compile in seconds, one elimination serves H and dH
        t0 = time.perf_counter()
        ks = kernel_sensitivity(assembly, directions, source=source, outputs=out_idx, inputs=in_idx,
                                compiler=compiler, cache_dir=cache_dir)
        return SensitivityEvaluator(ks, ks.shape, directions, "forward", build_time=time.perf_counter() - t0)
    if mode == "auto":
        mode = solve_mode(len(out_idx), len(in_idx), len(directions))
    key = ("sensitivity", backend, tuple(out_idx), tuple(in_idx), directions, mode)

    def build():
        t0 = time.perf_counter()
        opts = dict(source=source, inputs=in_idx, outputs=out_idx, mode=mode)
        parts = build_sensitivity_parts(assembly, directions, fast=True, **opts)
        n_lock = lanes.POINTS if lockstep and backend == "compiled" and int(block) % lanes.POINTS == 0 else 1
        blk = parts.block(int(block), name=_NAME + "_block", lockstep=n_lock)
        safe = build_sensitivity_parts(assembly, directions, fast=False, name=_NAME + "_safe", **opts)
        safe_blk = safe.block(int(block), name=_NAME + "_block_safe")
        ev = evaluator_from_parts(parts, blk, safe_blk, safe.composed(_NAME + "_one"), backend, block=block,
                                  compiler=compiler, cache_dir=cache_dir, flags=flags, shape=parts.shape,
                                  n_params=len(assembly.parameters), parameters=assembly.parameters,
                                  inputs=[assembly.inputs[i] for i in in_idx],
                                  outputs=[assembly.outputs[i] for i in out_idx], source=source, t0=t0)
        return SensitivityEvaluator(ev, (len(out_idx), len(in_idx)), directions, mode)

    return assembly.cached(key, build)
