r"""Numeric access to ``T(s)`` for the mode finder: one parameter vector, its evaluators and pole data.

:class:`Problem` evaluates the forms of ``T`` the finder reads:

* the numeric form ``T_n`` (:meth:`~e2esus.assembly.Assembly.for_numerics`: bordered with the rigid bodies'
  coordinates where that is cheaper), on the compiled kernel (:mod:`~e2esus.backends.kernel_factor`) when a C
  compiler is there, else on numpy; its pivots give the inertia counts and ``log det``;
* the conditioned joint form (``Q^T T Q``) and the joint form, on numpy (built when first needed): the
  reference path's counts, and the careful (30-digit) counts next to the poles of the wires' entries.

The hyperbolic functions' arguments of the element stamps (whose poles are poles of ``T``'s entries) and the
poles of rational stamps are found here too.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import sympy as sp

from .logdet import log_det, log_det_sparse, sparse_suits
from .mode_precision import dd_inertia_det, mp_inertia_det

__all__ = ["Problem", "hyperbolic_arguments", "mp_negative_count", "numeric_stamps", "rational_poles"]

def hyperbolic_arguments(model):
    """Arguments ``z(s)`` of the hyperbolic functions that make T's entries blow up.

    Returns a list of ``(element name, kind, expression)`` with kind
    ``"sinh"`` (poles at ``z = i n pi``) or ``"cosh"`` (poles at
    ``z = i (n + 1/2) pi``), as each element reports them
    (:meth:`~e2esus.elements.base.Element.pole_arguments`).
    """
    asm = model.assembly

    def build():
        out, seen = [], set()
        for el in model.elements:
            for kind, arg in el.pole_arguments(asm.s, asm.stamps[el.name]):
                key = (kind, sp.srepr(arg))
                if key not in seen:
                    seen.add(key)
                    out.append((el.name, kind, arg))
        return out

    return asm.cached("modes:pole-arguments", build)


#: Python-complex versions of the functions the hyperbolic arguments are made of
_CMATH = {name: getattr(cmath, name) for name in ("sqrt", "exp", "log", "sin", "cos", "tan", "sinh", "cosh", "tanh",
                                                  "asin", "acos", "atan", "asinh", "acosh", "atanh")}

_HYP = (sp.coth, sp.csch, sp.tanh, sp.sech, sp.sinh, sp.cosh)

def numeric_stamps(model, pvec, names=None):
    """Element name -> ``(Y(s) as a numpy function of s alone, rational?)``, parameters substituted.

    ``names``: only these elements (default all).  Kept on the assembly, per parameter vector (the last
    few); each element's function is built when first asked for.
    """
    asm = model.assembly
    cache = asm.cached("modes:numeric-stamps", dict)
    key = tuple(float(v) for v in pvec)
    out = cache.get(key)
    if out is None:
        if len(cache) > 32:
            cache.clear()
        out = cache[key] = {}
    wanted = [el for el in model.elements if (names is None or el.name in names)]
    missing = [el for el in wanted if el.name not in out]
    if missing:
        from .. import dag     # graph-aware walks: a segmented wire's stamp is a small graph but a large tree

        sub = {k: sp.Float(float(v)) for k, v in zip(asm.parameters, pvec)}
        for el in missing:
            Y = dag.xreplace(asm.stamps[el.name].Y, sub)
            rational = not dag.has_any(Y, _HYP)
            out[el.name] = (_matrix_function(asm.s, Y, asm.functions), rational and asm.s in dag.free_symbols(Y))
    return {el.name: out[el.name] for el in wanted}


def rational_elements(model):
    """Names of the elements whose stamps are rational functions of ``s`` (no hyperbolic functions), kept on
    the assembly."""
    asm = model.assembly

    def build():
        from .. import dag

        return tuple(el.name for el in model.elements
                     if not dag.has_any(asm.stamps[el.name].Y, _HYP) and asm.s in dag.free_symbols(asm.stamps[el.name].Y))

    return asm.cached("modes:rational-elements", build)


def _matrix_function(s, Y, functions):
    """``Y(s)`` (a sympy Matrix in ``s`` alone) as a numpy function returning a complex array of its shape."""
    from ..backends.numpy_backend import shared_lambdify

    rows, cols = Y.shape
    if rows * cols == 0:
        return lambda x: np.zeros((rows, cols), dtype=complex)
    fn = shared_lambdify([s], list(Y), functions)

    def evaluate(x):
        vals = fn(x)
        if np.ndim(x) == 0:
            return np.array(vals, dtype=complex).reshape(rows, cols)
        return np.array([np.broadcast_to(np.asarray(v, dtype=complex), np.shape(x)) for v in vals]).reshape(
            (rows, cols) + np.shape(x))

    return evaluate


# -- mode shapes ------------------------------------------------------------------


def rational_poles(model, pvec, w_lo, w_hi, n_grid=4000, skip=()):
    """Poles (rad/s) on the imaginary axis of the stamps that are rational in ``s`` (rigid bodies...).

    The diagonal of a lossless element's flexibility ``-Y(i w)/w^2`` increases
    with ``w`` between poles and jumps from ``+inf`` to ``-inf`` at each, so a
    decrease between neighbouring samples brackets a pole; it is refined as
    the zero of the reciprocal.  Returns a list of ``(omega, element name)``.
    The elements named in ``skip`` are left out (bordered ones, whose poles are not poles of ``T_n``).
    """
    from scipy.optimize import brentq

    out = []
    names = {name for name in rational_elements(model) if name not in set(skip)}
    for name, (fun, rational) in numeric_stamps(model, pvec, names).items():
        if not rational:
            continue
        w = np.geomspace(w_lo, w_hi, n_grid)

        def stamp_at(xi):
            try:
                return np.asarray(fun(1j * xi), dtype=complex)
            except ZeroDivisionError:       # exactly on a pole of a rational stamp
                return None

        def diag(x):
            x = np.atleast_1d(x)
            rows = []
            for xi in x:
                v = stamp_at(xi)
                rows.append(np.full(G_width, -np.inf) if v is None else -np.diag(v).real / xi**2)
            return np.array(rows)

        G_width = np.asarray(fun(1j * w[0]), dtype=complex).shape[0]

        G = diag(w)
        for j in range(G.shape[1]):
            g = G[:, j]
            for i in np.nonzero(g[1:] < g[:-1])[0]:
                stack = [(w[i], w[i + 1], g[i], g[i + 1], 0)]
                while stack:
                    a, b, ga, gb, depth = stack.pop()
                    if ga > 0 > gb:
                        p = brentq(lambda x: 1.0 / diag(x)[0, j], a, b, xtol=1e-15 * b, rtol=1e-15)
                        if not any(abs(p - q) <= 1e-9 * p for q, _ in out):
                            out.append((p, name))
                        continue
                    if depth > 40:
                        continue
                    m = math.sqrt(a * b)
                    gm = diag(m)[0, j]
                    if gm < ga:
                        stack.append((a, m, ga, gm, depth + 1))
                    if gb < gm:
                        stack.append((m, b, gm, gb, depth + 1))
    return sorted(out)


class ProblemData:
    """What the mode search needs of a model besides its parameters, without its symbolic assembly.

    Built once per model structure (:func:`problem_data`, kept on the assembly) and picklable: a study's
    workers receive it with the model and search modes on the compiled kernel without building the
    symbolic assembly (which only the reference path, the labels and the stamps of rational elements that
    are not bordered need).

    Attributes
    ----------
    parameters : tuple of sympy.Symbol
        The assembly's parameters, in the order of the parameter vector.
    n : int
        Number of joint unknowns.
    args : list of (str, str, sympy.Expr)
        The hyperbolic functions' arguments ``(element, kind, z(s))`` (:func:`hyperbolic_arguments`).
    bordered : frozenset of str
        Elements whose coordinates the numeric form keeps (their own frequencies are not poles of ``T_n``).
    rational : tuple of str
        Elements with rational stamps that are not bordered (their poles are poles of ``T_n``).
    factor : FactorEvaluator or None
        ``T_n(s)`` on the compiled kernel (``None``: the numpy reference).
    plant : ProblemData or None
        The plant's (the model without its loops), for a model with loops.
    """

    def __init__(self, parameters, n, args, bordered, rational, factor, plant=None):
        self.parameters, self.n, self.args = tuple(parameters), int(n), list(args)
        self.bordered, self.rational, self.factor, self.plant = frozenset(bordered), tuple(rational), factor, plant
        self._z = None
        #: results kept for this structure in this process (the plant's undamped modes of a gain scan)
        self.cache = {}

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_z"], state["cache"] = None, {}
        return state

    def z_functions(self):
        """``(z(s) on arrays, z(s) on one Python complex)`` of the hyperbolic arguments, built once per process:
        functions of ``(s, *parameter vector)``."""
        if self._z is None:
            if not self.args:
                self._z = (None, None)
            else:
                from .. import dag     # plain symbols for the parameters (their names need not be identifiers)
                from ..assembly import S

                plain = [sp.Symbol(f"_p{k}") for k in range(len(self.parameters))]
                z = dag.xreplace([a for _, _, a in self.args], {**dict(zip(self.parameters, plain)), S: sp.Symbol("_s")})
                args = [sp.Symbol("_s"), *plain]
                # one point at a time (the secant's): the same principal branches, on Python complex
                self._z = (dag.lambdify(args, z, modules="numpy"), dag.lambdify(args, z, modules=[_CMATH, "math"]))
        return self._z


def problem_data(model, compiled=None):
    """The :class:`ProblemData` of ``model`` (kept on its assembly, per kind).

    Parameters
    ----------
    model : Model
    compiled : bool, optional
        With the compiled kernel's ``T_n(s)`` (default: when a C compiler is there).
    """
    from ..backends.route import kernel_available

    if compiled is None:
        compiled = kernel_available()
    compiled = bool(compiled)
    if model.control is not None and not model.control.loops:
        model = model.plant          # sensors and actuators without loops: the plant's modes (find_modes)
    asm = model.assembly

    def build():
        num = asm.for_numerics()
        bordered = set()
        if asm.bordered is not None and num is asm.bordered:
            base = asm.conditioned if asm.conditioned is not None else asm
            bordered = {u.split(".", 1)[0] for u in num.unknowns[len(base.unknowns):]}
        factor = None
        # (tabulated elements are known on the imaginary axis only: the damped search leaves it)
        if compiled and len(asm.unknowns) and not num.functions:
            from ..backends.kernel_factor import factor_evaluator

            factor = factor_evaluator(num, model.source)
        plant = None
        if model.control is not None and model.control.loops:
            plant = problem_data(model.plant, compiled)
        return ProblemData(asm.parameters, len(asm.unknowns), hyperbolic_arguments(model), bordered,
                           [e for e in rational_elements(model) if e not in bordered], factor, plant)

    return asm.cached(("modes:problem-data", compiled), build)


class Problem:
    """Numeric access to ``T(s)`` and the pole factors for one parameter vector.

    Parameters
    ----------
    model : Model
    pvec : array_like
        Parameter vector (SI units).
    compiled : bool, optional
        Evaluate the numeric form on the compiled kernel (default: when a C compiler is there).  The
        numpy evaluators (the reference) are built only when first used.
    """

    def __init__(self, model, pvec, compiled=None, data=None):
        self.model = model
        self.pvec = np.asarray(pvec, dtype=float)
        if data is None:
            data = problem_data(model, compiled)
        #: what the search needs of the model (:class:`ProblemData`; shipped to a study's workers)
        self.data = data
        self.args = data.args
        self.parameters = data.parameters
        self.n = data.n
        self.factor = data.factor
        self._zfun, self._zscalar = data.z_functions()
        self.ranks = [1] * len(self.args)

    @property
    def asm(self):
        """The model's symbolic assembly (built on first use: the reference path, shapes and labels need it)."""
        return self.model.assembly

    @property
    def ev(self):
        """The numpy evaluator of the joint-space ``T`` (its rows and columns are the joint reactions)."""
        from ..backends.numpy_backend import NumpyEvaluator

        return self.asm.cached("evaluator:numpy-joints", lambda: NumpyEvaluator(self.asm))

    @property
    def ev_count(self):
        """The numpy evaluator of the conditioned form ``Q^T T Q`` the reference counts use.

        ``Q`` is real and constant, so by Sylvester's law of inertia it has the same number of negative
        eigenvalues as ``T``, and near the poles of ``T``'s entries (where they reach 1e8 and more) its small
        eigenvalues keep their signs.
        """
        from ..backends.numpy_backend import NumpyEvaluator

        counted = self.asm.conditioned if self.asm.conditioned is not None else self.asm
        return counted.cached("evaluator:numpy", lambda: NumpyEvaluator(counted))

    @property
    def ev_det(self):
        """The numpy evaluator of the numeric form ``T_n``."""
        return self.model.evaluator("numpy")

    def numeric_matrices(self, s):
        """``{"T", "C_R"}`` of the numeric form at the Laplace points ``s`` (rad/s): compiled, or numpy."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        if self.factor is not None:
            return self.factor.matrices(s, self.pvec)
        return self.ev_det.matrices(s, self.pvec)

    def numeric_T(self, w):
        """The real ``T_n(i w)`` (``w`` in rad/s, a scalar) of a lossless model."""
        return self.numeric_matrices(np.array([1j * w]))["T"][0].real

    #: points of a scan whose static-order counts are checked against ``eigvalsh`` (:meth:`counts_agree`)
    CHECKED_POINTS = 200

    #: points whose matrices are evaluated at once by :meth:`eig_count` (each is ``n x n`` complex, with the
    #: other matrices of the numeric form: 200 points of the 3-D quad at once made 100 MB of a study worker's
    #: 300 MB peak)
    EIG_CHUNK = 16

    def eig_count(self, w):
        """The count of :meth:`numeric_count` by ``eigvalsh`` of the compiled (or numpy) ``T_n(i w)``."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        out = np.zeros(len(w), dtype=int)
        for k in range(0, len(w), self.EIG_CHUNK):
            T = self.numeric_matrices(1j * w[k:k + self.EIG_CHUNK])["T"].real
            with np.errstate(all="ignore"):
                lam = np.linalg.eigvalsh(0.5 * (T + np.swapaxes(T, 1, 2)))
            out[k:k + self.EIG_CHUNK] = np.sum(lam > 0, axis=1)
        return out

    def counts_agree(self, w, counts):
        """Whether the static-order counts ``counts`` at ``w`` (rad/s) are ``eigvalsh``'s at up to
        :attr:`CHECKED_POINTS` of the points.

        The static pivot order has no numerical pivoting; for most models its inertia is exact to rounding,
        for some (a stage on blades, the passive stack on its pads) a pivot's sign is rounding at some
        frequencies.  The compiled search checks its first scan with this, and that every bracket of one root
        holds a sign change of ``det T_n``, and leaves the band to the reference path on any disagreement.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        k = np.unique(np.linspace(0, len(w) - 1, min(len(w), self.CHECKED_POINTS)).round().astype(int))
        return bool(np.array_equal(np.asarray(counts)[k], self.eig_count(w[k])))

    def numeric_count(self, w):
        """Number of positive eigenvalues of the real symmetric ``T_n(i w)`` (those of ``K_n = -T_n/w^2`` below
        zero) at every ``w`` (rad/s): the pivots' inertia on the compiled kernel (Sylvester), or ``eigvalsh``.

        The numeric form keeps the bodies' coordinates, so its entries have no poles at the bodies' own
        frequencies: between the poles of the wires' entries the count drops by one at every resonance.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        if self.factor is not None and self.factor.symmetric:
            return np.sum(self.factor.pivots(1j * w, self.pvec).real > 0, axis=1)
        return self.eig_count(w)

    def logdet(self, s, numeric=True):
        """``log det T(s)`` (complex, imaginary part in ``(-pi, pi]``) of the numeric form (or the joint form).

        On the compiled kernel from its static pivots; where one vanishes, from the pivoted factorisation of
        the same compiled ``T_n``.
        """
        if numeric and self.factor is not None:
            val = self.factor.logdet(s, self.pvec)
            if np.isfinite(val.real):
                return val
            T = self.factor.matrices(np.array([s], dtype=complex), self.pvec)["T"][0]
        else:
            ev = self.ev_det if numeric else self.ev
            if sparse_suits(ev.assembly.T.rows, ev.t_nonzeros):
                return log_det_sparse(ev.sparse_T(complex(s), self.pvec))     # a large sparse form
            T = ev.matrices(np.array([s], dtype=complex), self.pvec)["T"][0]
        return log_det(T)

    def logdet_many(self, s, numeric=True, chunk=64):
        """:meth:`logdet` of the numpy evaluators at each of the points ``s`` (complex array), ``chunk`` points'
        matrices evaluated and factorised at once: complex array."""
        ev = self.ev_det if numeric else self.ev
        s = np.asarray(s, dtype=complex).ravel()
        if sparse_suits(ev.assembly.T.rows, ev.t_nonzeros):
            return np.array([log_det_sparse(ev.sparse_T(x, self.pvec)) for x in s], dtype=complex)  # a point each
        out = np.empty(s.size, dtype=complex)
        for start in range(0, s.size, chunk):
            sl = slice(start, min(start + chunk, s.size))
            sign, logabs = np.linalg.slogdet(ev.matrices(s[sl], self.pvec)["T"])
            out[sl] = logabs + 1j * np.angle(sign)
        return out

    def harmonic(self, k, p):
        """The harmonic ``n`` of argument ``k``'s pole at ``p`` (rad/s): ``|Im z| = n pi`` (``(n + 1/2) pi``)."""
        kind = self.args[k][1]
        y = abs(self.z_at(1j * p)[k].imag) / math.pi - (0.5 if kind == "cosh" else 0.0)
        return int(round(y))

    def with_pvec(self, pvec):
        new = object.__new__(Problem)
        new.__dict__.update(self.__dict__)
        new.pvec = np.asarray(pvec, dtype=float)
        return new

    def matrices(self, s):
        return self.ev.matrices(np.atleast_1d(np.asarray(s, dtype=complex)), self.pvec)

    def T(self, s):
        return self.matrices(s)["T"]

    def z_at(self, s):
        """Hyperbolic arguments at one point ``s`` (rad/s): array ``(n_args,)``."""
        if self._zscalar is not None:
            if getattr(self, "_pfloats_of", None) is not self.pvec:
                self._pfloats, self._pfloats_of = [float(v) for v in self.pvec], self.pvec
            try:
                return np.array(self._zscalar(complex(s), *self._pfloats), dtype=complex)
            except (ValueError, ZeroDivisionError, OverflowError, TypeError, NameError):
                self._zscalar = None     # (a function cmath has not: numpy from now on)
        return self.z([s])[:, 0]

    def z(self, s):
        """Hyperbolic arguments at ``s``: array ``(n_args, len(s))``."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        if self._zfun is None:
            return np.zeros((0, s.size), dtype=complex)
        with np.errstate(all="ignore"):
            vals = self._zfun(s, *self.pvec)
        return np.array([np.broadcast_to(np.asarray(v, dtype=complex), s.shape) for v in vals])

    # -- undamped ------------------------------------------------------------
    def K(self, w):
        """``-Re T(i w) / w^2``, symmetrised: shape ``(len(w), n, n)``."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        T = self.ev_count.matrices(1j * w, self.pvec)["T"].real
        K = -T / (w**2)[:, None, None]
        return 0.5 * (K + np.swapaxes(K, 1, 2))

    def K_scaled(self, w):
        """``S K(w) S`` with ``S = diag(|K_ii|^{-1/2})``: the same inertia (Sylvester), better-resolved signs.

        A nearly massless wire keeps its end-force sum as an unknown whose
        diagonal entry ``1/(rho l w^2)`` reaches 1e10 while the modes live in
        eigenvalues of 1e-6; ``eigvalsh`` resolves eigenvalues to ``eps``
        times the largest, so unscaled their signs would be rounding.  The
        symmetric diagonal scaling brings every diagonal entry to one
        without changing the number of negative eigenvalues or the
        frequencies at which an eigenvalue crosses zero.
        """
        K = self.K(w)
        d = np.abs(np.diagonal(K, axis1=1, axis2=2))
        with np.errstate(divide="ignore"):
            sc = np.where(d > 0, 1.0 / np.sqrt(d), 1.0)
        return K * sc[:, :, None] * sc[:, None, :]

    #: within this relative distance of a pole of T's entries, counts use extended precision
    NEAR_POLE = 1e-7

    def _near_pole(self, w):
        poles = getattr(self, "pole_list", None)
        if not poles:
            return np.zeros(len(w), dtype=bool)
        p = np.asarray(poles)
        return np.min(np.abs(w[:, None] / p[None, :] - 1), axis=1) < self.NEAR_POLE

    def mp_T(self, s):
        """The conditioned joint form's ``T(s)`` at the Laplace point ``s`` (rad/s, complex) in 30-digit
        arithmetic: an ``mpmath.matrix`` (its numbers at 30 digits; evaluate under ``mpmath.workdps(30)``)."""
        import mpmath

        if getattr(self, "_mp_T", None) is None:
            from ..assembly import S

            asm = self.asm.conditioned if self.asm.conditioned is not None else self.asm
            mods = [{"coth": mpmath.coth, "csch": mpmath.csch, "sech": mpmath.sech}, "mpmath"]
            # plain symbols in place of the parameters (whose names need not be identifiers):
            # ``dummify=True`` walks the whole matrix once per argument, seconds on a 30 x 30 T
            from .. import dag     # graph-aware walks and sub-expressions (a segmented wire's T)

            plain = [sp.Symbol(f"_p{k}") for k in range(len(asm.parameters))]
            T = dag.xreplace(asm.T, dict(zip(asm.parameters, plain)))
            self._mp_T = dag.lambdify([S, *plain], T, modules=mods)
        with mpmath.workdps(30):
            pm = [mpmath.mpf(float(v)) for v in self.pvec]
            z = s if isinstance(s, mpmath.mpc) else mpmath.mpc(complex(s).real, complex(s).imag)
            return mpmath.matrix(self._mp_T(z, *pm))

    def _mp_K(self, w):
        """``K(w) = -Re(T + T^T)(i w) / (2 w^2)`` in 30-digit arithmetic (next to a pole the entries reach
        1e8 and more, and double precision no longer resolves the signs of the small eigenvalues)."""
        import mpmath

        with mpmath.workdps(30):
            ww = mpmath.mpf(float(w))
            T = self.mp_T(mpmath.mpc(0, ww))
            n = T.rows
            K = mpmath.matrix(n, n)
            for i in range(n):
                for j in range(n):
                    K[i, j] = -(mpmath.re(T[i, j]) + mpmath.re(T[j, i])) / (2 * ww**2)
            return K

    def _mp_eigs(self, w):
        """Sorted eigenvalues of ``K(w)`` in 30-digit arithmetic (:meth:`_mp_K`)."""
        import mpmath

        with mpmath.workdps(30):
            return sorted(mpmath.eigsy(self._mp_K(w), eigvals_only=True))

    def _dd_K(self, w):
        """``K(w)`` from the 30-digit ``T`` (:meth:`_mp_K`'s) as double-double parts ``(hi, lo)``, each ``(n, n)``."""
        import mpmath

        with mpmath.workdps(30):
            ww = mpmath.mpf(float(w))
            T = self.mp_T(mpmath.mpc(0, ww))
            n = T.rows
            hi, lo = np.zeros((n, n)), np.zeros((n, n))
            scale = -1 / (2 * ww**2)
            for i in range(n):
                for j in range(i, n):
                    k = (mpmath.re(T[i, j]) + mpmath.re(T[j, i])) * scale
                    h = float(k)
                    hi[i, j] = hi[j, i] = h
                    lo[i, j] = lo[j, i] = float(k - h)
        return hi, lo

    def _mp_negative(self, w):
        """Number of negative eigenvalues of ``K(w)`` from its 30-digit entries: their pivoted ``L D L^T``
        (Sylvester) in double-double arithmetic (:func:`~e2esus.analysis.mode_precision.dd_inertia_det`)."""
        self.careful_evaluations = getattr(self, "careful_evaluations", 0) + 1
        return dd_inertia_det(*self._dd_K(w))[0]

    def neg(self, w):
        """Number of negative eigenvalues of ``K(w)`` at every ``w``."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        with np.errstate(all="ignore"):
            lam = np.linalg.eigvalsh(self.K_scaled(w))
        out = np.sum(lam < 0, axis=1)
        near = np.nonzero(self._near_pole(w))[0]
        for i in near:
            # double precision resolves the small eigenvalues there only to eps / delta: 30 digits
            out[i] = self._mp_negative(w[i])
        return out

    def mp_det(self, w, ref=0.0):
        """``sign(det K(w)) exp(log|det K(w)| - ref)`` in 30-digit arithmetic, and ``log|det K|``.

        Changes sign at every simple resonance between two cuts; next to a
        pole it is resolved where the double-precision determinant is
        rounding (:mod:`~e2esus.analysis.mode_precision`).
        """
        _, sign, logabs = dd_inertia_det(*self._dd_K(w))
        self.careful_evaluations = getattr(self, "careful_evaluations", 0) + 1
        if sign == 0:
            return 0.0, logabs
        return float(sign * math.exp(max(-700.0, min(700.0, logabs - ref)))), logabs

    #: above this many unknowns :meth:`eig` next to a pole stays in double precision (30-digit
    #: eigenvalues cost n^3 in software arithmetic; the roots there are refined on :meth:`mp_det`)
    MP_MAX = 40

    def det_sign(self, w, ref=0.0):
        """``sign(det T_n(i w)) exp(log|det| - ref)`` of the numeric form (:meth:`Assembly.for_numerics`).

        Its zeros between two cuts are the resonances; in the bordered form
        a body's modes are zeros of its well-conditioned dynamic stiffness,
        so a root is refined to full precision even where the count's
        eigenvalue (reaction space, lever arms of millimetres) resolves it
        only to 1e-4.  Returns ``(value, log|det|)``.
        """
        if self.factor is not None:
            ld = self.logdet(1j * w)
            logabs = ld.real
            sign = 1.0 if abs(ld.imag) < 0.5 * math.pi else -1.0
        else:
            T = self.ev_det.matrices(np.array([1j * w]), self.pvec)["T"][0].real
            sign, logabs = np.linalg.slogdet(T)
        if not np.isfinite(logabs):         # an exactly singular T: the determinant is zero
            return 0.0, float(logabs)
        scale = ref if np.isfinite(ref) else 0.0
        return float(sign * math.exp(max(-700.0, min(700.0, logabs - scale)))), float(logabs)

    def eig(self, w, k):
        if self.n <= self.MP_MAX and self._near_pole(np.array([w]))[0]:
            return float(self._mp_eigs(w)[k])
        return np.linalg.eigvalsh(self.K_scaled([w])[0])[k]

    def pole_counts(self, w_lo, w_hi):
        """``{element: number of poles of its entries in (w_lo, w_hi)}`` from the hyperbolic functions'
        arguments at the two band edges (``|Im z|`` grows with ``omega``): a wire's violin modes, two
        evaluations whatever their number."""
        counts = {}
        if not self.args:
            return counts
        Z = self.z(1j * np.array([w_lo, w_hi]))
        for k, (name, kind, _) in enumerate(self.args):
            y = np.abs(Z[k].imag) / math.pi - (0.5 if kind == "cosh" else 0.0)
            if not np.all(np.isfinite(y)):
                counts[name] = counts.get(name, 0) + 10**12       # beyond any limit: refuse
                continue
            n = max(0, math.floor(max(y)) - math.floor(min(y)))
            counts[name] = counts.get(name, 0) + n
        return counts

    def poles_on_axis(self, w_lo, w_hi, n_grid=400):
        """Pole frequencies (rad/s) of T's entries on the imaginary axis in ``(w_lo, w_hi)``."""
        from scipy.optimize import brentq

        poles = []
        if not self.args:
            return poles
        w = np.geomspace(w_lo, w_hi, n_grid)
        Z = self.z(1j * w)
        for k, (_, kind, _) in enumerate(self.args):
            y = np.abs(Z[k].imag) / math.pi - (0.5 if kind == "cosh" else 0.0)

            def phi(x, k=k, kind=kind):
                return abs(self.z(1j * x)[k, 0].imag) / math.pi - (0.5 if kind == "cosh" else 0.0)

            lo_n = math.floor(y.min()) + 1
            hi_n = math.floor(y.max())
            for n in range(max(lo_n, 1 if kind == "sinh" else 0), hi_n + 1):
                idx = np.nonzero((y[:-1] - n) * (y[1:] - n) <= 0)[0]
                for i in idx:
                    a, b = w[i], w[i + 1]
                    if phi(a) == n:
                        poles.append((a, k))
                        continue
                    poles.append((brentq(lambda x: phi(x) - n, a, b, xtol=1e-15 * b, rtol=1e-15), k))
        poles.sort()
        return poles


def mp_negative_count(K):
    """Number of negative eigenvalues of the real symmetric mpmath matrix ``K`` (in the caller's precision):
    its Bunch-Parlett ``L D L^T`` (:func:`~e2esus.analysis.mode_precision.mp_inertia_det`)."""
    return mp_inertia_det(K)[0]
