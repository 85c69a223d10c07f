r"""Closed-form transfer functions ``H(s) = C_R T^{-1} A + C_X`` of an assembly.

:func:`closed_form` solves the assembled system of one output and one input
in sympy.  With numeric parameter values the result is meant to be read (and
pasted elsewhere), so it is computed in a way that makes it *exactly* right
before any number is rounded:

1. Every value is substituted as an exact rational (``0.00175 -> 7/4000``)
   and numeric constants such as ``sqrt(pi)`` or ``sqrt(49 pi/2000 + 1040)``
   stay exact, so terms that vanish identically cancel exactly instead of
   leaving float round-off (``-9.3e-10 s^4``) behind.
2. ``s`` is a positive Dummy while the solution is built, so ``sqrt(s**2)``
   is ``s``.  This picks a branch of the square roots of ``s``; it is
   immaterial because the wire compliances are even in their wavenumber
   ``s'`` (see :mod:`e2esus.elements.wire`).
3. The tidied form (:func:`_exact_tidy`) treats ``s``, the square roots in
   ``s``, the ``sinh``/``cosh`` of every wire argument and every irrational
   constant as independent generators of a polynomial ring.  The solution
   is written over one denominator as a ratio of two determinants
   (computed fraction-free, exactly), and numerator and denominator are
   reduced modulo the known relations (``cosh^2 = 1 + sinh^2``,
   ``q^2 = s^2 + (gamma/rho) s`` for ``q = sqrt(s^2 + (gamma/rho) s)``,
   ``sqrt(pi)^2 = pi``, ``sqrt(5)^2 = 5``, ...).  The normal form is unique,
   so a coefficient that is zero is exactly zero.
4. Only then is every coefficient evaluated, once, from its exact value,
   to 17 significant digits.  Of the written forms (in ``sinh``/``cosh`` or
   in ``tanh`` times ``cosh`` powers; flat or nested) the shortest is
   taken, and it is kept only if it prints shorter than the raw solution.

Symbolic solutions (no values) use :func:`tidy`, the cheap identities of the
hyperbolic functions.
"""

from __future__ import annotations

import sympy as sp
from sympy.polys.matrices import DomainMatrix
from sympy.polys.rings import PolyRing

from .errors import ChannelError

__all__ = ["TIDY_MAX_REACTIONS", "closed_form", "evaluate_numbers", "exact_value", "tidy"]

#: :func:`closed_form` tidies systems with at most this many reactions (beyond,
#: putting the nested solution over one denominator grows without bound)
TIDY_MAX_REACTIONS = 6

#: significant digits of the numbers in a numeric closed form
DIGITS = 17

_HYPERBOLIC = {sp.sinh: "S", sp.cosh: "C", sp.tanh: "S/C", sp.coth: "C/S", sp.csch: "1/S", sp.sech: "1/C"}
_TRIG = {sp.sin: "S", sp.cos: "C", sp.tan: "S/C", sp.cot: "C/S", sp.csc: "1/S", sp.sec: "1/C"}


def tidy(expr):
    """Cheap exact simplification of a transfer function built from wires.

    ``coth`` and ``csch`` are rewritten as ``cosh/sinh`` and ``1/sinh``, the
    result is put over a common denominator, even powers of ``cosh`` are
    replaced with the identity ``cosh^2 = 1 + sinh^2`` and common factors
    are cancelled.  Every step is an identity, so the result equals the input.

    Parameters
    ----------
    expr : sympy.Expr
        Expression in the Laplace variable ``s`` (rad/s).

    Returns
    -------
    sympy.Expr
        The same function of ``s``.
    """
    e = expr.replace(sp.coth, lambda x: sp.cosh(x) / sp.sinh(x))
    e = e.replace(sp.csch, lambda x: 1 / sp.sinh(x)).replace(sp.sech, lambda x: 1 / sp.cosh(x))
    e = sp.cancel(sp.together(e))
    e = e.replace(lambda x: x.is_Pow and isinstance(x.base, sp.cosh) and x.exp.is_Integer and x.exp >= 2,
                  lambda x: sp.cosh(x.base.args[0]) ** (x.exp % 2) * (1 + sp.sinh(x.base.args[0]) ** 2) ** (x.exp // 2))
    return sp.factor_terms(sp.cancel(sp.together(e)))


def exact_value(v):
    """The exact sympy number of a parameter value.

    A Python or sympy float becomes the rational of its shortest decimal
    representation (``0.00175 -> 7/4000``, ``9.81 -> 981/100``), which is the
    value the user wrote; integers and exact sympy numbers are kept.

    Parameters
    ----------
    v : float, int or sympy number
        Value in SI units.

    Returns
    -------
    sympy.Expr
        An exact number (``Rational`` unless ``v`` was already exact).
    """
    if isinstance(v, sp.Float):
        return sp.Rational(repr(float(v))) if v._prec <= 53 else sp.Rational(str(v))
    if isinstance(v, sp.Basic):
        return v
    if isinstance(v, bool):
        raise TypeError(f"value {v!r} is not a number")
    if isinstance(v, int):
        return sp.Integer(v)
    return sp.Rational(repr(float(v)))


def _rationalize_floats(expr):
    """``expr`` with every Float literal replaced by :func:`exact_value` of it."""
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: exact_value(f) for f in floats}) if floats else expr


# -- the polynomial ring of a numeric closed form ---------------------------------

class _Ring:
    """Generators of the closed form of one assembly, with their relations.

    ``conv`` maps an exact expression in the positive Dummy ``s`` to a
    rational function with rational coefficients in plain Dummy generators:
    ``s`` itself, roots ``b^(1/q)`` (of constants or of polynomials in
    ``s``), ``sinh``/``cosh`` (``sin``/``cos``) pairs of every argument,
    constants (``pi``, ``I``, roots of primes, ...) and opaque atoms
    (anything else, e.g. tabulated functions of ``s``).  Relations
    ``g^q = rhs`` (rhs in generators made earlier) are collected on the way;
    reducing with them in reverse order of creation gives a normal form.
    """

    def __init__(self, s, s_out=None):
        self.s = s
        self.s_out = s if s_out is None else s_out
        self.gens = [s]                 # in order of creation
        self.const = {}                 # constant generator -> exact value
        self.back = {}                  # variable generator -> function of the (abstract) args
        self.relations = {}             # generator -> (q, rhs)
        self._keys = {}
        self._cache = {}
        self._backs = {}
        self.pairs = []                 # (S, C, "hyp" or "trig", abstract argument)
        self._rings = {}

    # -- generators ---------------------------------------------------------
    def _gen(self, key, value=None, back=None, relation=None, positive=False, listed=True):
        """The generator of ``key``, made on first use: a constant (``value``) or a function of ``s``
        (``back``), with an optional relation ``(q, rhs)``; ``listed=False`` keeps it out of :attr:`gens`."""
        if key in self._keys:
            return self._keys[key]
        g = sp.Dummy(f"g{len(self._keys) + 1}", positive=True) if positive else sp.Dummy(f"g{len(self._keys) + 1}")
        self._keys[key] = g
        if listed:
            self.gens.append(g)
        if value is not None:
            self.const[g] = value
        if back is not None:
            self.back[g] = back
        if relation is not None:
            self.relations[g] = relation
        return g

    def is_constant(self, e):
        """True if the abstract expression ``e`` involves constant generators only."""
        return not (e.free_symbols - set(self.const))

    def _prime_root(self, p, q):
        """Generator ``p^(1/q)`` of a prime (or unfactored) positive integer ``p``."""
        if q == 1:
            return sp.Integer(p)
        return self._gen(("root", sp.Integer(p), q), value=sp.Integer(p) ** sp.Rational(1, q),
                         relation=(q, sp.Integer(p)), positive=True)

    def _rational_power(self, b, x):
        """``b^x`` for a positive Rational ``b`` and a Rational ``x``, through prime roots."""
        out = sp.Integer(1)
        for p, k in sp.factorint(b.p, limit=10**7).items():
            out *= self._prime_power(p, k * x)
        for p, k in sp.factorint(b.q, limit=10**7).items():
            out *= self._prime_power(p, -k * x)
        return out

    def _prime_power(self, p, x):
        whole = sp.floor(x)
        frac = x - whole
        return sp.Integer(p) ** whole * (self._prime_root(p, frac.q) ** frac.p if frac else 1)

    def _root(self, base, x):
        """``base^x`` for an abstract ``base`` and a non-integer Rational ``x``."""
        num, den = sp.fraction(sp.together(base))
        if den.free_symbols:                         # a root of a quotient: an atom without relation
            g = self._gen(("rootq", base, x.q), back=("root", base, x.q))
            return g ** x.p
        c, prim = sp.Poly(num, *self.gens).primitive()
        c = sp.Rational(c) / den                     # base = c * prim with c > 0, so base^x = c^x prim^x
        if c < 0:
            c, prim = -c, -prim
        out = self._rational_power(c, x) if c != 1 else sp.Integer(1)
        pe = prim.as_expr()
        if pe == 1:
            return out
        rel = (x.q, pe)
        if self.is_constant(pe):
            g = self._gen(("root", pe, x.q), value=self._exact(pe) ** sp.Rational(1, x.q), relation=rel)
        else:
            g = self._gen(("root", pe, x.q), back=("root", pe, x.q), relation=rel)
        return out * g ** x.p

    def _exact(self, e):
        """Exact value of an abstract constant expression."""
        return e.xreplace(self.const)

    def _pair(self, kind, arg):
        """``(S, C)`` generators of ``sinh, cosh`` (``kind == "hyp"``) or ``sin, cos`` of ``arg``."""
        sign = -1 if arg.could_extract_minus_sign() else 1
        a = -arg if sign < 0 else arg
        rhs_sign = 1 if kind == "hyp" else -1
        fs, fc = (sp.sinh, sp.cosh) if kind == "hyp" else (sp.sin, sp.cos)
        if self.is_constant(a):
            S = self._gen((kind, "S", a), value=fs(self._exact(a)))
            C = self._gen((kind, "C", a), value=fc(self._exact(a)), relation=(2, 1 + rhs_sign * S**2))
        else:
            S = self._gen((kind, "S", a), back=(fs, a))
            C = self._gen((kind, "C", a), back=(fc, a), relation=(2, 1 + rhs_sign * S**2))
            if (S, C, kind, a) not in self.pairs:
                self.pairs.append((S, C, kind, a))
        return sign * S, C

    # -- conversion -----------------------------------------------------------
    def conv(self, e):
        """Abstract form of the exact expression ``e``: a rational function of the generators."""
        if e in self._cache:
            return self._cache[e]
        out = self._conv(e)
        self._cache[e] = out
        return out

    def _conv(self, e):
        if e.is_Rational:
            return e
        if e.is_Float:
            return exact_value(e)
        if e == self.s:
            return e
        if e is sp.I:
            return self._gen("I", value=sp.I, relation=(2, sp.Integer(-1)))
        if e.is_Add:
            return sp.Add(*[self.conv(a) for a in e.args])
        if e.is_Mul:
            return sp.Mul(*[self.conv(a) for a in e.args])
        if e.is_Pow:
            b, x = e.args
            if x.is_Integer:
                return self.conv(b) ** x
            if x.is_Rational:
                if b.is_Rational and b > 0:
                    return self._rational_power(b, x)
                return self._root(self.conv(b), x)
            return self._atom(e)
        if e.is_NumberSymbol:
            return self._gen(("num", e), value=e, positive=bool(e.is_positive))
        func = type(e)
        if func in _HYPERBOLIC or func in _TRIG:
            kind = "hyp" if func in _HYPERBOLIC else "trig"
            S, C = self._pair(kind, self.canonical(self.conv(e.args[0])))
            form = (_HYPERBOLIC if kind == "hyp" else _TRIG)[func]
            return {"S": S, "C": C, "S/C": S / C, "C/S": C / S, "1/S": 1 / S, "1/C": 1 / C}[form]
        if func is sp.exp:
            a = self.canonical(self.conv(e.args[0]))
            if a.could_extract_minus_sign():
                return 1 / self._exp(-a)
            return self._exp(a)
        return self._atom(e)

    def _exp(self, a):
        if self.is_constant(a):
            return self._gen(("exp", a), value=sp.exp(self._exact(a)))
        return self._gen(("exp", a), back=(sp.exp, a))

    def _atom(self, e):
        """Anything else: an opaque generator (its arguments converted where they are expressions)."""
        if not (e.free_symbols - {self.s}) and self.s not in e.free_symbols:
            return self._gen(("const", e), value=e)
        if isinstance(e, sp.Function):
            args = tuple(self.conv(a) for a in e.args)
            return self._gen(("fn", type(e), args), back=(type(e), args))
        return self._gen(("opaque", e), back=("expr", e))

    # -- normal forms --------------------------------------------------------------
    def ring(self, gens=None):
        """The sparse polynomial ring over QQ of ``gens`` (default: :attr:`gens`), one object per tuple."""
        gens = tuple(self.gens if gens is None else gens)
        if gens not in self._rings:
            self._rings[gens] = PolyRing(gens, sp.QQ)
        return self._rings[gens]

    def canonical(self, expr):
        """One written form of an abstract rational function (keys of function arguments)."""
        num, den = sp.fraction(sp.cancel(sp.together(expr)))
        R = self.ring()
        return self.reduce(R.from_expr(num)).as_expr() / self.reduce(R.from_expr(den)).as_expr()

    def reduce(self, P):
        """Normal form modulo the relations of a polynomial ``P`` in :meth:`ring` (an element of it).

        The relations ``g^q = rhs`` are used from the last generator made to
        the first; ``rhs`` only involves earlier generators, so one pass
        leaves every exponent of a related generator below its ``q``.
        """
        R = P.ring
        gens = list(R.symbols)
        for k in range(len(gens) - 1, -1, -1):
            g = gens[k]
            if g not in self.relations:
                continue
            q, rhs = self.relations[g]
            if all(m[k] < q for m in P):
                continue
            groups = {}
            for m, c in P.items():
                mm = m[:k] + (m[k] % q,) + m[k + 1:]
                groups.setdefault(m[k] // q, {})[mm] = c
            rhs = R.from_expr(rhs)
            P = R.zero
            for j, d in groups.items():
                P += R.from_dict(d) * rhs**j
        return P

    def variable_gens(self):
        """The generators that are functions of ``s`` (``s`` itself included)."""
        return [g for g in self.gens if g not in self.const]

    def split(self, P):
        """``({monomial in the variable generators: exact coefficient}, variable generators)`` of ``P``.

        The coefficients are sums of rationals times monomials in the
        constant generators (sympy expressions, exact).
        """
        gens = P.ring.symbols
        vidx = [k for k, g in enumerate(gens) if g not in self.const]
        cidx = [k for k, g in enumerate(gens) if g in self.const]
        out = {}
        for m, c in P.items():
            key = tuple(m[k] for k in vidx)
            term = sp.QQ.to_sympy(c) * sp.Mul(*[gens[k] ** m[k] for k in cidx if m[k]])
            out[key] = out.get(key, 0) + term
        return {k: v for k, v in out.items() if v != 0}, [gens[k] for k in vidx]

    # -- back to numbers -------------------------------------------------------------------
    def number(self, exact, digits=DIGITS):
        """Float of an exact constant expression in the constant generators (an Integer stays exact)."""
        exact = self._exact(exact)
        if exact.is_Integer:
            return exact
        return sp.N(exact, digits)

    def numeric(self, expr, digits=DIGITS):
        """Back-substituted ``expr`` (a function argument or a root's base), term by term."""
        num, den = sp.fraction(sp.together(expr))
        R = self.ring()
        (tn, vg), (td, _) = self.split(R.from_expr(num)), self.split(R.from_expr(den))
        if len(td) == 1 and not any(next(iter(td))):
            scale = 1 / next(iter(td.values()))
            return self._sum({m: c * scale for m, c in tn.items()}, vg, digits)
        return self._sum(tn, vg, digits) / self._sum(td, vg, digits)

    def fraction(self, num, den, digits=DIGITS):
        """The shortest written form of ``num/den`` (elements of :meth:`ring`), every number evaluated once.

        Candidates: in ``sinh``/``cosh`` or, where numerator and denominator
        are homogeneous in every pair, in ``tanh`` (both divided by the
        ``cosh`` powers); each flat (terms grouped by their functions of
        ``s``) or nested (``c1 + sinh(x) (c2 + ...)``).  Numerator and
        denominator are divided by the coefficient that occurs most often.
        """
        forms = [(num, den, sp.Integer(1))]
        th = self._tanh_form(num, den)
        if th is not None:
            forms.append(th)
        candidates = []
        for n, d, factor in forms:
            (tn, gens), (td, _) = self.split(n), self.split(d)
            scale = 1 / _most_common(list(tn.values()) + list(td.values()))
            tn = {m: c * scale for m, c in tn.items()}
            td = {m: c * scale for m, c in td.items()}
            fidx = [k for k, g in enumerate(gens) if not self._s_like(g)]
            for write in (self._grouped, self._nested):
                candidates.append(factor * write(tn, gens, fidx, digits) / write(td, gens, fidx, digits))
        return min(candidates, key=lambda e: len(sp.sstr(e)))

    def _s_like(self, g):
        return g == self.s or (g in self.back and self.back[g][0] == "root")

    def _tanh_form(self, num, den):
        """``(num_t, den_t, factor)`` with ``num/den = factor num_t/den_t`` in ``tanh`` (``tan``), or None.

        A polynomial homogeneous of degree ``d`` in a pair ``(sinh x, cosh x)``
        (after multiplying its terms of lower degree by
        ``(cosh^2 - sinh^2)^j = 1``) is ``cosh(x)^d`` times a polynomial in
        ``tanh x``; a pair whose degrees differ in parity is left alone.
        """
        polys = [num, den]
        factor = sp.Integer(1)
        changed = False
        for S, C, kind, arg in self.pairs:
            R = polys[0].ring
            gens = list(R.symbols)
            if C not in gens or S not in gens:
                continue
            iS, iC = gens.index(S), gens.index(C)
            degrees = [{m[iS] + m[iC] for m in P} for P in polys]
            if not any(e for ds in degrees for e in ds):
                continue
            tops = [max(ds) if ds else 0 for ds in degrees]
            if any((top - e) % 2 for ds, top in zip(degrees, tops) for e in ds):
                continue
            unity = R.from_expr(C**2 - S**2 if kind == "hyp" else C**2 + S**2)
            tgen = self._gen((kind, "T", arg), back=(sp.tanh if kind == "hyp" else sp.tan, arg), listed=False)
            Rt = self.ring(gens + [tgen])
            new = []
            for P, top in zip(polys, tops):
                acc = {}
                for m, c in P.items():
                    j = (top - m[iS] - m[iC]) // 2
                    items = (R.from_dict({m: c}) * unity**j).items() if j else [(m, c)]
                    for mm, cc in items:
                        key = tuple(0 if k in (iS, iC) else e for k, e in enumerate(mm)) + (mm[iS],)
                        acc[key] = acc.get(key, 0) + cc
                new.append(Rt.from_dict({k: v for k, v in acc.items() if v}))
            polys = new
            factor *= self._back(C) ** (tops[0] - tops[1])
            changed = True
        return (polys[0], polys[1], factor) if changed else None

    def _sum(self, terms, gens, digits):
        """``sum c m`` term by term."""
        return sp.Add(*[self.number(c, digits) * self._monomial(m, gens) for m, c in terms.items()])

    def _grouped(self, terms, gens, fidx, digits):
        """Terms with the same monomial in the functions of ``s`` written together (see :meth:`_leaf`)."""
        if not terms:
            return sp.Integer(0)
        low = tuple(min(m[k] for m in terms) for k in range(len(gens)))
        groups = {}
        for m, c in terms.items():
            key = tuple(e - lo if k in fidx else 0 for k, (e, lo) in enumerate(zip(m, low)))
            rest = tuple(0 if k in fidx else e - lo for k, (e, lo) in enumerate(zip(m, low)))
            groups.setdefault(key, {})[rest] = c
        parts = [self._monomial(key, gens) * self._leaf(items, gens, digits) for key, items in groups.items()]
        return _times(self._monomial(low, gens), sp.Add(*parts))

    def _nested(self, terms, gens, fidx, digits):
        """``p0 + g (p1 + ...)`` by the function of ``s`` in the most terms, recursively."""
        if not terms:
            return sp.Integer(0)
        low = tuple(min(m[k] for m in terms) if k in fidx else 0 for k in range(len(gens)))
        if any(low):
            terms = {tuple(e - lo for e, lo in zip(m, low)): c for m, c in terms.items()}
        present = [k for k in fidx if any(m[k] for m in terms)]
        if not present:
            body = self._leaf(terms, gens, digits)
        else:
            k = max(present, key=lambda k: (sum(1 for m in terms if m[k]), -k))
            parts = {}
            for m, c in terms.items():
                parts.setdefault(m[k], {})[tuple(0 if i == k else e for i, e in enumerate(m))] = c
            g = self._back(gens[k])
            body = sp.Add(*[_times(g**e, self._nested(p, gens, fidx, digits)) for e, p in sorted(parts.items())])
        return _times(self._monomial(low, gens), body)

    def _leaf(self, terms, gens, digits):
        """A polynomial in ``s`` (and its roots): common monomial and, per class of coefficients with
        rational ratios, a common number taken out: ``c s^2 (s + 1)`` rather than ``c s^3 + c s^2``."""
        low = tuple(min(m[k] for m in terms) for k in range(len(gens)))
        out = []
        for cls in _proportional(list(terms.items())):
            c0 = cls[0][1]
            if len(cls) == 1:
                out.append(self.number(c0, digits) * self._monomial(tuple(e - lo for e, lo in zip(cls[0][0], low)), gens))
                continue
            sub = tuple(min(m[k] for m, _ in cls) for k in range(len(gens)))
            poly = sp.Add(*[self.number(sp.cancel(c / c0), digits)
                            * self._monomial(tuple(e - lo for e, lo in zip(m, sub)), gens) for m, c in cls])
            head = self.number(c0, digits) * self._monomial(tuple(a - b for a, b in zip(sub, low)), gens)
            out.append(_times(head, poly))
        return _times(self._monomial(low, gens), sp.Add(*out))

    def _monomial(self, m, gens):
        return sp.Mul(*[self._back(g) ** k for g, k in zip(gens, m) if k])

    def _back(self, g):
        """The written form of a variable generator (numbers evaluated)."""
        if g == self.s:
            return self.s_out
        if g not in self._backs:
            info = self.back[g]
            if info[0] == "root":
                out = self.numeric(info[1]) ** sp.Rational(1, info[2])
            elif info[0] == "expr":
                out = evaluate_numbers(info[1], digits=DIGITS, variables={self.s}).xreplace({self.s: self.s_out})
            else:
                func, args = info
                out = func(*[self.numeric(a) for a in args]) if isinstance(args, tuple) else func(self.numeric(args))
            self._backs[g] = out
        return self._backs[g]


def _times(a, b):
    """``a * b`` without distributing a lone number over a sum."""
    if a == 1:
        return b
    if a.is_Number and b.is_Add:
        return sp.Mul(a, b, evaluate=False)
    return a * b


def _proportional(items):
    """Partition ``[(monomial, coefficient)]`` into classes of coefficients with rational ratios."""
    classes = []
    for m, c in items:
        for cls in classes:
            if sp.cancel(c / cls[0][1]).is_Rational:
                cls.append((m, c))
                break
        else:
            classes.append([(m, c)])
    return classes


def _most_common(coefficients):
    """The exact coefficient that occurs most often (dividing by it makes those ones)."""
    count, first = {}, {}
    for c in coefficients:
        count[c] = count.get(c, 0) + 1
        first.setdefault(c, len(first))
    return max(count, key=lambda c: (count[c], -first[c]))


# -- numbers at the end -----------------------------------------------------------

def evaluate_numbers(expr, digits=DIGITS, variables=None):
    """``expr`` with every numeric sub-expression evaluated once to ``digits`` digits.

    The numeric factors of a product and the numeric terms of a sum are
    evaluated together from their exact values (``sqrt(49 pi/2000 + 1040)/2289``
    becomes one Float); integers and rational exponents are kept.  The tree
    is walked once per distinct node, so shared sub-expressions of a large
    raw solution cost nothing extra.

    Parameters
    ----------
    expr : sympy.Expr
        Exact expression.
    digits : int
        Significant digits.
    variables : set of sympy.Symbol, optional
        Symbols that are not numbers (default: all free symbols).

    Returns
    -------
    sympy.Expr
    """
    return _rebuild(expr, {}, digits, variables)


def _rebuild(expr, replace, digits=DIGITS, variables=None):
    """``expr.xreplace(replace)`` with numbers evaluated (see :func:`evaluate_numbers`), once per distinct node."""
    cache, var = {}, {}

    def has_var(e):
        if e not in var:
            if e.is_Symbol:
                var[e] = e in replace or variables is None or e in variables
            else:
                var[e] = any(has_var(a) for a in e.args)
        return var[e]

    def number(e):
        return e if e.is_Integer else sp.N(e, digits)

    def ev(e):
        if e in cache:
            return cache[e]
        if e in replace:
            out = replace[e]
        elif e.is_Integer or (e.is_Symbol and not e in replace):
            out = e
        elif not has_var(e):
            out = number(e)
        elif e.is_Pow:
            out = sp.Pow(ev(e.base), e.exp if e.exp.is_Rational else ev(e.exp))
        elif e.is_Add or e.is_Mul:
            nums = [a for a in e.args if not has_var(a)]
            rest = [ev(a) for a in e.args if has_var(a)]
            out = e.func(*(([number(e.func(*nums))] if nums else []) + rest))
        elif e.args:
            out = e.func(*[ev(a) for a in e.args])
        else:
            out = e
        cache[e] = out
        return out

    return ev(expr)


def _channel(names, name, kind):
    """Index of channel ``name`` (a name or an index) in ``names``."""
    if isinstance(name, int):
        if not 0 <= name < len(names):
            raise ChannelError("<assembly>", f"{kind}s", f"{kind} index {name} out of range (0..{len(names) - 1})")
        return name
    if name not in names:
        raise ChannelError("<assembly>", f"{kind}s", f"unknown {kind} channel {name!r} (known: {', '.join(names)})")
    return list(names).index(name)


def _solve(T, A, CR, CX):
    """``C_R T^{-1} A + C_X`` of one output row and input column (no simplification)."""
    if T.rows == 0:
        return CX
    r = T.LUsolve(A)
    return (CR * r)[0, 0] + CX


def _raw_solution(T, A, CR, CX, numeric, s, s_out):
    """The unsimplified solution, with every distinct matrix entry solved for as a symbol of its own.

    Eliminating with plain symbols is fast and exact; the entries (with
    their numbers evaluated if ``numeric``, and ``s`` renamed ``s_out``)
    are put back once per node of the result.
    """
    entries = {}

    def sym(e):
        if e.is_Number:
            return e
        if e not in entries:
            entries[e] = sp.Dummy("t")
        return entries[e]

    Ts, As, CRs = (M.applyfunc(sym) for M in (T, A, CR))
    e = _solve(Ts, As, CRs, sym(CX))
    values = {d: (evaluate_numbers(v, variables={s}) if numeric else v).xreplace({s: s_out})
              for v, d in entries.items()}
    if numeric:
        return _rebuild(e, values, variables={s_out})
    return _rebuild_exact(e, values)


def _rebuild_exact(expr, replace):
    """``expr.xreplace(replace)``, once per distinct node."""
    cache = {}

    def ev(e):
        if e not in cache:
            cache[e] = replace[e] if e in replace else (e.func(*[ev(a) for a in e.args]) if e.args else e)
        return cache[e]

    return ev(expr)


def _exact_tidy(ring, T, A, CR, CX):
    """Tidied numeric closed form: one fraction, normal forms of numerator and denominator.

    With ``M = [[T, A], [C_R, 0]]``, ``C_R T^{-1} A = -det M / det T``
    (Schur complement), so ``H = (C_X det T - det M) / det T``.  Every row
    of ``[T | A]`` and the output row ``[C_R | C_X]`` is first multiplied by
    the least common multiple of its denominators (a row factor of ``T``
    scales both determinants alike), so both determinants are polynomials,
    computed fraction-free in a sparse ring; no gcd of large polynomials is
    needed.  Common factors are then cancelled by trial division with the
    factors of the row multipliers and of the root relations.
    """
    n = T.rows
    Ta, Aa, CRa = (M.applyfunc(ring.conv) for M in (T, A, CR))
    CXa = ring.conv(CX)
    R = ring.ring()
    rows, factors = [], []
    for i in range(n):
        row, d = _polynomial_row(R, list(Ta.row(i)) + [Aa[i]])
        rows.append(row)
        factors.append(d)
    out_row, d_out = _polynomial_row(R, list(CRa) + [CXa])
    factors.append(d_out)
    domain = R.to_domain()

    def det(matrix):
        if not matrix:
            return R.one
        return DomainMatrix(matrix, (len(matrix), len(matrix)), domain).det()

    det_T = det([r[:n] for r in rows])
    det_M = det(rows + [out_row[:n] + [R.zero]])
    num = ring.reduce(out_row[n] * det_T - det_M)
    den = ring.reduce(d_out * det_T)
    if not num:
        return sp.Integer(0)
    num, den = _cancel_known_factors(ring, num, den, factors)
    return ring.fraction(num, den)


def _polynomial_row(R, entries):
    """``(polys, d)``: the entries times ``d``, the lcm of their denominators, as elements of ``R``."""
    parts = [sp.fraction(sp.together(e)) for e in entries]
    nums = [R.from_expr(a) for a, _ in parts]
    dens = [R.from_expr(b) for _, b in parts]
    if all(len(q) == 1 for q in dens):              # monomials: the lcm has the largest exponents
        top = tuple(max(e) for e in zip(*[next(iter(q.keys())) for q in dens]))
        d = R.from_dict({top: sp.QQ(1)})
    else:
        d = R.one
        for q in dens:
            d = d.lcm(q)
    return [a * d.exquo(q) for a, q in zip(nums, dens)], d


def _cancel_known_factors(ring, num, den, factors):
    """``num/den`` with common monomials and common candidate factors divided out.

    Candidates are the irreducible factors of the row multipliers and of the
    right-hand sides of the root relations of ``s`` (``s + gamma/rho`` of
    ``q^2 = s (s + gamma/rho)``); dividing reduced polynomials keeps them reduced.
    """
    R = num.ring
    low = tuple(min(e) for e in zip(*(list(num.keys()) + list(den.keys()))))
    if any(low):
        mono = R.from_dict({low: sp.QQ(1)})
        num, den = num.exquo(mono), den.exquo(mono)
    candidates = []
    polys = list(factors) + [R.from_expr(rhs) for g, (q, rhs) in ring.relations.items() if g in ring.back]
    for P in polys:
        if P.is_ground:
            continue
        for f, _ in P.factor_list()[1]:
            if len(f) > 1 and f not in candidates:
                candidates.append(f)
    for f in candidates:
        while True:
            qn, rn = num.div(f)
            if rn:
                break
            qd, rd = den.div(f)
            if rd:
                break
            num, den = qn, qd
    return num, den


def closed_form(assembly, output, input, values=None, simplify=True, max_tidy_reactions=TIDY_MAX_REACTIONS,
                fixed=None):
    """Closed-form transfer function from ``input`` to ``output`` of an assembly.

    Parameters
    ----------
    assembly : e2esus.assembly.Assembly
        The assembled system ``T R = A X``, ``y = C_R R + C_X X`` (its
        symbolic form, not :meth:`~e2esus.assembly.Assembly.for_numerics`).
    output, input : str or int
        Channel names (or indices) of ``assembly.outputs`` and ``assembly.inputs``.
    values : dict, optional
        ``{Symbol: value}`` for every parameter, derived and tension symbol
        in the matrices (SI units), e.g. ``model._aux.all_values(params)``.
        Values are used exactly (a float as the rational of its shortest
        decimal form) and every number of the result is evaluated once, at
        the end, to 17 significant digits.  ``None``: keep the symbols.
    simplify : bool or "full"
        ``True``: tidy the solution (with values: the normal form over one
        denominator of the module notes; symbolic: :func:`tidy`) and keep the
        tidied form only if it prints shorter than the raw solution;
        ``"full"``: try :func:`sympy.simplify` on the result as well (slow
        beyond a few reactions); ``False``: the raw solution (eliminated
        with every matrix entry as a symbol, then the entries put back).
    max_tidy_reactions : int
        Systems with more reactions (rows of ``T``) get the raw solution,
        whose tree repeats sub-expressions: print it with :func:`sympy.cse`
        (``str`` of it expands the repeats and can be very long).

    Returns
    -------
    sympy.Expr
        Expression in the Laplace variable ``assembly.s`` (rad/s); m/m for
        displacement inputs, m/N for forces (rad/... for angle outputs).
        Square roots of ``s`` take the branch of positive ``s``
        (``sqrt(s**2) = s``), immaterial for the wire stamps, which are even
        in their wavenumbers.

    Raises
    ------
    ChannelError
        Unknown channel name or index out of range.
    ValueError
        ``values`` misses a symbol of the matrices.

    ``fixed`` (``{Symbol: exact value}``) is substituted also in a symbolic
    solution (the models' loss switches, 1).
    """
    oi = _channel(assembly.outputs, output, "output")
    ii = _channel(assembly.inputs, input, "input")
    s = assembly.s
    sd = sp.Dummy("s", positive=True)
    numeric = values is not None
    sub = {s: sd}
    sub.update(fixed or {})
    if numeric:
        sub.update({k: exact_value(v) for k, v in values.items()})
    T, A, CR = (M.xreplace(sub) for M in (assembly.T, assembly.A[:, ii], assembly.C_R[oi, :]))
    CX = assembly.C_X[oi, ii].xreplace(sub)
    if numeric:
        T, A, CR, CX = (_rationalize_floats(M) for M in (T, A, CR, CX))
        extra = (T.free_symbols | A.free_symbols | CR.free_symbols | CX.free_symbols) - {sd}
        if extra:
            raise ValueError(f"no value for {', '.join(sorted(map(str, extra)))}")
    expr = _raw_solution(T, A, CR, CX, numeric=numeric, s=sd, s_out=s)
    if simplify and T.rows <= max_tidy_reactions:
        tidied = _exact_tidy(_Ring(sd, s_out=s), T, A, CR, CX) if numeric else tidy(expr)
        expr = _shorter(tidied, expr)
    if simplify == "full":
        expr = _shorter(sp.simplify(expr), expr)
    return expr


def _shorter(candidate, reference):
    """``candidate`` if it prints shorter than ``reference``, else ``reference``."""
    return candidate if len(sp.sstr(candidate)) < len(sp.sstr(reference)) else reference
