r"""C of a model's parameter vector: the derived quantities and the 3-D statics, for the standalone C.

:func:`parameter_vector_code` writes the C function
``int NAME_parameter_vector(const double *params, double *x)`` of
:mod:`~e2esus.backends.standalone_c`: from the model's independent
parameters ``params`` it fills the full parameter vector ``x`` (the order of
:meth:`e2esus.model.Model.parameter_vector`) as
:meth:`~e2esus.statics.AuxParameters.values` does in Python:

1. the independent parameters go to their places;
2. the ``[derived]`` quantities, in order, each from the parameters and the
   ones before it (a value that is not finite is an error);
3. the 3-D statics (where the model has one): ``G``, ``W``, the wires' axial
   stiffnesses ``K`` and the blades' terms ``(c, C)`` at these values
   (:meth:`~e2esus.statics.AuxParameters.statics_system`, sympy's common
   subexpressions shared), then the compatible tensions: the ``t`` that
   minimises ``t^T F t / 2`` with ``F = diag(1/K) + sum_b C_b c_b c_b^T``
   under the balance.  The balance rows that are combinations of the others
   at the model's values (:func:`~e2esus.statics.independent_rows`) are
   dropped when the C is generated, so the KKT system
   ``[[a F, G_R^T], [G_R, 0]] [t; y] = [0; W_R]`` (``a = 1 / max F_ii``, a
   scaling of ``y`` alone) is square and nonsingular; it is solved by
   Gaussian elimination with partial pivoting.  Then, as in Python, every
   row's residual ``G t - W`` (the dropped ones too) must be within
   ``1e-8`` of the loads' scale and every tension above ``1e-9`` of it;
4. the quantities the bodies declare (restoring matrices, blade loads) from
   the parameters and the tensions.

The result equals Python's to rounding (the tensions come from another
solve than numpy's ``lstsq``), not bit for bit.  A model without 3-D
statics (a 1-D chain) gets steps 1 and 2 only.
"""

from __future__ import annotations

import math

import sympy as sp
from sympy.printing.c import C99CodePrinter

from ..errors import MAX_LINE, BackendError, shorten

__all__ = ["parameter_vector_code", "check_layout", "STATUS_CODES"]

#: The statuses ``NAME_parameter_vector`` (and every entry point taking the independent parameters)
#: returns besides 0, with their macro suffix and message (negative: CasADi's functions return >= 0).
STATUS_CODES = (
    (-1, "ERR_DERIVED", "a derived quantity is not finite at these parameter values"),
    (-2, "ERR_SINGULAR", "the statics system is singular at these parameter values"),
    (-3, "ERR_EQUILIBRIUM", "the geometry is not an equilibrium at these parameter values"),
    (-4, "ERR_SLACK", "a wire would have to push (or is slack) at these parameter values"),
    (-5, "ERR_MEMORY", "out of memory"),
)


class _Printer(C99CodePrinter):
    """sympy's C99 printer with every symbol an element of the parameter vector ``x`` (or a local name) and
    every constant a double literal that reads back to the same double (no ``M_PI``: not C99)."""

    def __init__(self, names, source="<model>"):
        super().__init__({"strict": True})
        self.names = names
        self.source = source
        #: ``{Symbol: C name}`` of the common subexpressions (Symbols of their own, whatever their names)
        self.temps = {}

    def _print_Symbol(self, expr):
        if expr in self.temps:
            return self.temps[expr]
        name = self.names.get(str(expr))
        if name is None:
            raise BackendError(f"{self.source}: standalone C: the parameter code uses an unknown name "
                               f"{str(expr)!r}")
        return name

    def _print_Float(self, expr):
        return _literal(float(expr))

    def _print_NumberSymbol(self, expr):
        return _literal(float(expr))

    _print_Pi = _print_Exp1 = _print_EulerGamma = _print_GoldenRatio = _print_Catalan = _print_NumberSymbol

    def expression(self, expr):
        """The C of ``expr`` (a BackendError where sympy's printer does not support it)."""
        expr = sp.sympify(expr)
        try:
            text = self.doprint(expr)
        except (TypeError, ValueError, NotImplementedError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise BackendError(shorten(f"{self.source}: standalone C: cannot write {expr} in C ({why})", MAX_LINE)) \
                from None
        return " ".join(text.split())


def _literal(v):
    """A C double literal of ``v`` (finite) that reads back to ``v``."""
    if not math.isfinite(v):
        raise BackendError(f"standalone C: a constant of the parameter code is not finite ({v!r})")
    text = repr(float(v))
    return text if any(c in text for c in ".e") else text + ".0"


def _comment(text):
    """``text`` as the inside of a C comment."""
    return str(text).replace("*/", "* /")


def _assignments(printer, targets, exprs, indent, prefix, labels=None):
    """C lines ``target = expr;`` for every pair, sympy's common subexpressions as ``const double`` locals."""
    exprs = [sp.sympify(e) for e in exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(f"{prefix}_"), order="none")
    lines = []
    for sym, e in temps:
        printer.temps[sym] = str(sym)
        lines.append(f"{indent}const double {sym} = {printer.expression(e)};")
    for k, (target, e) in enumerate(zip(targets, reduced)):
        note = f"   /* {_comment(labels[k])} */" if labels else ""
        lines.append(f"{indent}{target} = {printer.expression(e)};{note}")
    return lines


def _initializer(values, per_line=16, indent="    "):
    vals = [str(int(v)) for v in values] or ["0"]
    return ",\n".join(indent + ", ".join(vals[a:a + per_line]) for a in range(0, len(vals), per_line))


#: The solve of the compatible tensions (a :class:`string.Template`; the sizes are substituted).
TENSIONS_C = """
/* LU factors with partial pivoting of the n x n matrix M (row-major, overwritten by L below the diagonal and
   U on and above it; the row exchanges in piv).  Returns 0, or 1 where a pivot column is zero or not finite. */
static int ${name}_lu(int n, double *M, int *piv)
{
  int i, j, k;
  for (k = 0; k < n; ++k) {
    int p = k;
    double big = fabs(M[k * n + k]);
    for (i = k + 1; i < n; ++i)
      if (fabs(M[i * n + k]) > big) { big = fabs(M[i * n + k]); p = i; }
    if (!(big > 0.0) || !isfinite(big)) return 1;
    piv[k] = p;
    if (p != k)
      for (j = 0; j < n; ++j) { const double tmp = M[k * n + j]; M[k * n + j] = M[p * n + j]; M[p * n + j] = tmp; }
    for (i = k + 1; i < n; ++i) {
      const double l = M[i * n + k] / M[k * n + k];
      M[i * n + k] = l;
      if (l != 0.0)
        for (j = k + 1; j < n; ++j) M[i * n + j] -= l * M[k * n + j];
    }
  }
  return 0;
}

/* b overwritten by the solution z of M z = b with the factors of ${name}_lu */
static void ${name}_lu_solve(int n, const double *LU, const int *piv, double *b)
{
  int i, j;
  for (i = 0; i < n; ++i) {
    if (piv[i] != i) { const double tmp = b[i]; b[i] = b[piv[i]]; b[piv[i]] = tmp; }
    for (j = 0; j < i; ++j) b[i] -= LU[i * n + j] * b[j];
  }
  for (i = n - 1; i >= 0; --i) {
    double s = b[i];
    for (j = i + 1; j < n; ++j) s -= LU[i * n + j] * b[j];
    b[i] = s / LU[i * n + i];
  }
}

/* The compatible tensions t[${nt}] of the balance G t = W (${n_rows} rows, G row-major) with the wires' axial
   stiffnesses K and the blades' terms (c: ${n_springs} rows of ${nt}, C: ${n_springs} compliances): t minimises
   t^T F t / 2, F = diag(1/K) + sum_b C_b c_b c_b^T, under the ${n_ind} rows ${name}_rows (the others are
   combinations of them at the model's values, chosen when this file was generated): the KKT system
   [[a F, G_R^T], [G_R, 0]] [t; y] = [0; W_R], a = 1 / max F_ii, by LU factors with partial pivoting and one
   step of iterative refinement.  Then every row's residual must be within
   1e-8 of the scale max(|W|, |G t|) and every tension above 1e-9 of it, as in e2esus. */
static int ${name}_tensions(const double *G, const double *W, const double *K, const double *c, const double *C,
                            double *t)
{
  static const int rows[${n_ind_1}] = {
${rows}
  };
  const int nt = ${nt}, nr = ${n_rows}, nq = ${n_ind}, n = ${nt} + ${n_ind};
  double *M, *LU, *z, *r, big = 0.0, a, scale = 1e-300;
  int *piv;
  int i, j, k, st;
  (void)rows; (void)c; (void)C; (void)K;
  if (nr == 0) {
    for (j = 0; j < nt; ++j) t[j] = 0.0;
    return 0;
  }
  if (nt > 0) {
    M = (double *)malloc(sizeof(double) * (size_t)(2 * n * n + 2 * n) + sizeof(int) * (size_t)n);
    if (!M) return ${err_memory};
    LU = M + n * n;
    z = LU + n * n;
    r = z + n;
    piv = (int *)(r + n);
    for (i = 0; i < n * n; ++i) M[i] = 0.0;
    for (j = 0; j < nt; ++j) M[j * n + j] = 1.0 / K[j];
    for (k = 0; k < ${n_springs}; ++k)
      for (i = 0; i < nt; ++i)
        for (j = 0; j < nt; ++j) M[i * n + j] += C[k] * (c[k * nt + i] * c[k * nt + j]);
    for (j = 0; j < nt; ++j) if (fabs(M[j * n + j]) > big) big = fabs(M[j * n + j]);
    a = big > 0.0 && isfinite(big) ? 1.0 / big : 1.0;
    for (i = 0; i < nt; ++i)
      for (j = 0; j < nt; ++j) M[i * n + j] *= a;
    for (i = 0; i < n; ++i) z[i] = 0.0;
    for (k = 0; k < nq; ++k) {
      for (j = 0; j < nt; ++j) {
        M[(nt + k) * n + j] = G[rows[k] * nt + j];
        M[j * n + nt + k] = G[rows[k] * nt + j];
      }
      z[nt + k] = W[rows[k]];
    }
    for (i = 0; i < n * n; ++i) LU[i] = M[i];
    st = ${name}_lu(n, LU, piv);
    if (!st) {
      ${name}_lu_solve(n, LU, piv, z);
      /* one step of iterative refinement: z += M^-1 (b - M z) */
      for (i = 0; i < n; ++i) {
        double s = i < nt ? 0.0 : W[rows[i - nt]];
        for (j = 0; j < n; ++j) s -= M[i * n + j] * z[j];
        r[i] = s;
      }
      ${name}_lu_solve(n, LU, piv, r);
      for (i = 0; i < n; ++i) z[i] += r[i];
    }
    for (j = 0; j < nt; ++j) t[j] = z[j];
    free(M);
    if (st) return ${err_singular};
  }
  for (i = 0; i < nr; ++i) {
    double gt = 0.0;
    for (j = 0; j < nt; ++j) gt += G[i * nt + j] * t[j];
    if (fabs(W[i]) > scale) scale = fabs(W[i]);
    if (fabs(gt) > scale) scale = fabs(gt);
  }
  for (i = 0; i < nr; ++i) {
    double res = -W[i];
    for (j = 0; j < nt; ++j) res += G[i * nt + j] * t[j];
    if (!(fabs(res) <= 1e-8 * scale)) return ${err_equilibrium};
  }
  for (j = 0; j < nt; ++j)
    if (!(t[j] > 1e-9 * scale)) return ${err_slack};
  return 0;
}
"""


def parameter_vector_code(name, full_names, independent, derived, statics, source="<model>"):
    """The C of ``int NAME_parameter_vector(const double *params, double *x)`` (and its helpers).

    Parameters
    ----------
    name : str
        The prefix of the C symbols.
    full_names : list of str
        The parameter vector's names, in its order (the assembly's parameters).
    independent : list of str
        The names of ``params``, in its order; each is one of ``full_names``.
    derived : list of (sympy.Symbol, sympy.Expr)
        The derived quantities in order (:meth:`~e2esus.statics.AuxParameters.derived_expressions`).
    statics : StaticsSystem or None
        The 3-D statics (:meth:`~e2esus.statics.AuxParameters.statics_system`, its independent rows chosen
        at the model's values), or ``None``.
    source : str
        Model file name for error messages.

    Returns
    -------
    str
        C text: static helpers and the function, which returns 0 or a negative status of
        :data:`STATUS_CODES`.

    Raises
    ------
    BackendError
        An expression uses a name that is not in the vector, or cannot be written in C.
    """
    from string import Template

    pos = {n: k for k, n in enumerate(full_names)}
    printer = _Printer({n: f"x[{k}]" for n, k in pos.items()}, source)
    err = {suffix: code for code, suffix, _ in STATUS_CODES}
    out = []
    body = ["  /* the independent parameters */"]
    for i, n in enumerate(independent):
        body.append(f"  x[{pos[n]}] = params[{i}];   /* {_comment(n)} */")
    if derived:
        body.append("  /* the derived quantities, in order */")
    for sym, expr in derived:
        k = pos[str(sym)]
        body.append(f"  x[{k}] = {printer.expression(expr)};   /* {_comment(sym)} */")
        body.append(f"  if (!isfinite(x[{k}])) return {err['ERR_DERIVED']};")
    if statics is not None:
        nt, nr, ns = len(statics.tensions), len(statics.labels), len(statics.springs)
        G, W = statics.G, statics.W
        targets, exprs = [], []
        for i in range(nr):
            for j in range(nt):
                if G[i, j] != 0:
                    targets.append(f"G[{i * nt + j}]")
                    exprs.append(G[i, j])
            if W[i] != 0:
                targets.append(f"W[{i}]")
                exprs.append(W[i])
        for j, e in enumerate(statics.stiffness):
            targets.append(f"K[{j}]")
            exprs.append(e)
        for k, (coeff, compliance) in enumerate(statics.springs):
            for j, e in enumerate(coeff):
                if sp.sympify(e) != 0:
                    targets.append(f"c[{k * nt + j}]")
                    exprs.append(e)
            targets.append(f"C[{k}]")
            exprs.append(compliance)
        out.append(Template(TENSIONS_C).substitute(
            name=name, nt=nt, n_rows=nr, n_springs=ns, n_ind=len(statics.rows), n_ind_1=max(len(statics.rows), 1),
            rows=_initializer(statics.rows), err_memory=err["ERR_MEMORY"], err_singular=err["ERR_SINGULAR"],
            err_equilibrium=err["ERR_EQUILIBRIUM"], err_slack=err["ERR_SLACK"]))
        body.append(f"  {{ /* the statics: {nr} balance rows, {nt} tensions, {ns} blades */")
        body.append(f"    double G[{max(nr * nt, 1)}] = {{0}}, W[{max(nr, 1)}] = {{0}}, K[{max(nt, 1)}] = {{0}};")
        body.append(f"    double c[{max(ns * nt, 1)}] = {{0}}, C[{max(ns, 1)}] = {{0}}, t[{max(nt, 1)}] = {{0}};")
        body.append("    int st;")
        body += _assignments(printer, targets, exprs, "    ", "s")
        body.append(f"    st = {name}_tensions(G, W, K, c, C, t);")
        body.append("    if (st) return st;")
        for j, sym in enumerate(statics.tensions):
            body.append(f"    x[{pos[str(sym)]}] = t[{j}];   /* {_comment(sym)} */")
        body.append("  }")
        if statics.declared:
            body.append("  { /* the quantities the bodies declare (restoring matrices, blade loads) */")
            body += _assignments(printer, [f"x[{pos[str(s)]}]" for s, _ in statics.declared],
                                 [e for _, e in statics.declared], "    ", "q", [s for s, _ in statics.declared])
            body.append("  }")
    out.append(f"""
/* The full parameter vector x[] from the independent parameters params[] (see the header): derived
   quantities and statics computed here.  Returns 0 or a negative ERR_ status. */
int {name}_parameter_vector(const double *params, double *x)
{{
""" + "\n".join(body) + "\n  return 0;\n}\n")
    return "".join(out)


def check_layout(full_names, independent, aux_names, source="<model>"):
    """Check that every name of the vector is an independent parameter or a quantity computed from them.

    Parameters
    ----------
    full_names, independent, aux_names : list of str
        The vector's names, the independent parameters and the computed quantities (derived, tensions,
        declared).
    source : str
        Model file name for the message.

    Raises
    ------
    BackendError
        A name of the vector is neither, or an independent parameter is not in the vector.
    """
    known = set(independent) | set(aux_names)
    missing = [n for n in full_names if n not in known]
    if missing:
        raise BackendError(f"{source}: standalone C: the parameter vector holds {', '.join(missing[:5])}, which is "
                           "neither a parameter of the model nor computed from them")
    extra = [n for n in independent if n not in set(full_names)]
    if extra:
        raise BackendError(f"{source}: standalone C: parameters {', '.join(extra[:5])} are not in the vector")
