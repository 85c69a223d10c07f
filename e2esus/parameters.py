"""A model's parameter values: overrides, checks, loss switches, the parameter vector and its Jacobian.

A :class:`~e2esus.model.Model` keeps its values as dicts (the model file's
parameters, the loss switches) next to its
:class:`~e2esus.statics.AuxParameters` (derived quantities, statics
tensions); these functions compute from them:

* :func:`merged_values`: the values with overrides ``{name: value}``, each
  name, number and switch sign checked;
* :func:`check_finite`, :func:`constraints_hold`, :func:`check_constraints`:
  the physical checks (a fast double-precision pass, then sympy naming the
  first violated constraint);
* :func:`add_loss_switch`: a switch parameter ``loss__NAME`` multiplying an
  element's losses;
* :func:`all_values`, :func:`switched_values`, :func:`parameter_vector`:
  ``{Symbol: value}`` of everything and the numeric vector the backends take;
* :func:`parameter_jacobian`: the vector's derivatives by the parameters;
* :func:`split_values`: a merged dict back into parameters and switches
  (:meth:`~e2esus.model.Model.with_params`).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .errors import ModelError, ParameterError

__all__ = ["LOSS_SWITCH", "merged_values", "split_values", "check_finite", "constraints_hold", "check_constraints",
           "add_loss_switch", "switched_values", "all_values", "parameter_vector", "parameter_jacobian"]

#: prefix of the loss switches: parameter ``loss__NAME`` multiplies every dissipation of element ``NAME``
LOSS_SWITCH = "loss__"


def merged_values(parameter_values, switch_values, symbols, params, source="<model>"):
    """The values ``{name: value}`` (SI units) with the overrides ``params``.

    Parameters
    ----------
    parameter_values : dict
        The model's parameter values.
    switch_values : dict
        Its loss switches' values.
    symbols : dict
        Its parameter names and symbols (the names an override may use).
    params : dict or None
        Overrides ``{name: value}``.
    source : str
        Model file for messages.

    Returns
    -------
    dict
        A new dict: the parameters, then the switches, overridden.

    Raises
    ------
    ParameterError
        ``params`` is not a dict, names an unknown parameter, gives a value
        that is not a number, or a negative loss switch.  (The physical checks
        are the caller's.)
    """
    vals = {**parameter_values, **switch_values}
    if params is not None and not isinstance(params, dict):
        raise ParameterError(source, "params", f"must be a dict {{name: value}}, got {type(params).__name__}")
    if params:
        for k, v in params.items():
            if k not in symbols:
                raise ParameterError(source, f"parameters.{k}", f"unknown parameter (known: {', '.join(symbols)})")
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ParameterError(source, f"parameters.{k}", f"value {v!r} is not a number") from None
            if k in switch_values and not v >= 0:
                raise ParameterError(source, f"parameters.{k}",
                                     f"a loss switch must be >= 0 (1 on, 0 off), got {v!r}")
            vals[k] = v
    return vals


def split_values(values, switch_values):
    """Merged values split into ``(parameter values, switch values)``.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of parameters and switches (:func:`merged_values`).
    switch_values : dict
        The switches (their names are taken).

    Returns
    -------
    (dict, dict)
    """
    return ({k: v for k, v in values.items() if k not in switch_values},
            {k: values[k] for k in switch_values})


def check_finite(values, source="<model>"):
    """Raise :class:`~e2esus.errors.ParameterError` for the first value that is not finite.

    Parameters
    ----------
    values : dict
        ``{name: value}``.
    source : str
        Model file for the message.
    """
    for k, v in values.items():
        if not math.isfinite(v):
            raise ParameterError(source, f"parameters.{k}", f"value {v!r} is not finite")


def constraints_hold(values, table, symbols, constraints, compiled):
    """Whether every constraint evaluates, in double precision, to a finite real value of its sign.

    ``False`` means "check exactly" (a violation, a complex or non-finite
    value, or an expression that does not compile), never an error by
    itself.  The constraints are compiled into one function per set of names.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of the parameters.
    table : dict
        ``{name: value}`` of the derived quantities (:meth:`AuxParameters.table
        <e2esus.statics.AuxParameters.table>`).
    symbols : dict
        Parameter name -> sympy Symbol.
    constraints : list of (str, str, sympy expression, str)
        ``(key, what, expression, relation)``.
    compiled : dict
        The compiled functions, kept by the caller between calls (filled here).

    Returns
    -------
    bool
    """
    if not constraints:
        return True
    key = (tuple(values), tuple(table), len(constraints))
    hit = compiled.get(key)
    if hit is None:
        args = [symbols[k] for k in values] + [sp.Symbol(k, real=True) for k in table]
        have = set(args)
        used = [(sp.sympify(expr), rel) for _, _, expr, rel in constraints]
        used = [(e, rel) for e, rel in used if e.free_symbols <= have]
        try:
            fn = sp.lambdify(args, [e for e, _ in used], modules="numpy") if used else None
        except (TypeError, ValueError, SyntaxError, NameError):
            fn = False
        hit = compiled[key] = (fn, np.array([r == ">0" for _, r in used]), np.array([r == ">=0" for _, r in used]))
    fn, pos, nonneg = hit
    if fn is None:
        return True
    if fn is False:
        return False
    try:
        with np.errstate(all="ignore"):
            c = np.asarray(fn(*(complex(v) for v in values.values()), *(complex(v) for v in table.values())),
                           dtype=complex)
    except (TypeError, ValueError, ZeroDivisionError, OverflowError, AttributeError, NameError):
        return False
    if c.shape != pos.shape or not np.all(np.isfinite(c)):
        return False
    if np.any(np.abs(c.imag) > 1e-12 * np.abs(c.real)):
        return False
    return bool(np.all(c.real[pos] > 0) and np.all(c.real[nonneg] >= 0))


def check_constraints(values, table, symbols, constraints, source="<model>"):
    """Evaluate the constraints one by one with sympy; raise for the first violated one.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of the parameters.
    table : dict
        ``{name: value}`` of the derived quantities.
    symbols : dict
        Parameter name -> sympy Symbol.
    constraints : list of (str, str, sympy expression, str)
        ``(key, what, expression, relation)``; relation ``">0"``, ``">=0"`` or ``"real"``.
    source : str
        Model file for the message.

    Raises
    ------
    ParameterError
        Naming the constraint's key: not evaluable, not finite, not real, or of the wrong sign.
    """
    sub = {symbols[k]: sp.Float(v) for k, v in values.items()}
    sub.update({sp.Symbol(k, real=True): sp.Float(v) for k, v in table.items()})
    for key, what, expr, rel in constraints:
        v = sp.sympify(expr).xreplace(sub)
        if v.free_symbols:
            continue
        try:
            c = complex(v)
        except (TypeError, ValueError):
            raise ParameterError(source, key, f"{what} cannot be evaluated ({v})") from None
        if not (math.isfinite(c.real) and math.isfinite(c.imag)):
            raise ParameterError(source, key, f"{what} is not finite ({v}) with these parameters")
        if c.imag != 0 and abs(c.imag) > 1e-12 * abs(c.real):
            raise ParameterError(source, key, f"{what} is not real ({c:.6g}) with these parameters")
        val = c.real
        if rel == "real":
            continue
        bad = (val <= 0) if rel == ">0" else (val < 0)
        if bad:
            raise ParameterError(source, key, f"{what} must be {'> 0' if rel == '>0' else '>= 0'}, got {val:g}")


def add_loss_switch(name, symbols, switch_values, loss_switches, source="<model>"):
    """Make the loss switch ``loss__NAME`` of element ``name`` (value 1) and record it.

    Parameters
    ----------
    name : str
        Element name.
    symbols : dict
        Parameter name -> Symbol; the switch's symbol is added.
    switch_values : dict
        Switch name -> value; the switch is added with 1.
    loss_switches : dict
        Element name -> switch name; the element is added.
    source : str
        Model file for the message.

    Returns
    -------
    sympy.Symbol
        The switch (nonnegative).

    Raises
    ------
    ModelError
        A parameter of the model already has the switch's name.
    """
    sname = f"{LOSS_SWITCH}{name}"
    if sname in symbols:
        raise ModelError(source, f"parameters.{sname}",
                         f"is the loss switch of element {name!r}; choose another parameter name")
    sym = sp.Symbol(sname, nonnegative=True)
    symbols[sname] = sym
    switch_values[sname] = 1.0
    loss_switches[name] = sname
    return sym


def switched_values(switched, values, sub):
    """Values of the switched loss parameters (``original * switch``).

    Parameters
    ----------
    switched : list of (sympy.Symbol, sympy.Symbol, str)
        ``(symbol, original symbol, switch name)`` (:attr:`Model.noise_view <e2esus.model.Model.noise_view>`).
    values : dict
        ``{name: value}`` of the parameters and switches.
    sub : dict
        ``{Symbol: value}`` of the originals.

    Returns
    -------
    list of float
    """
    return [float(sub[d]) * float(values[sw]) for _sym, d, sw in switched]


def all_values(values, aux, switched, symbols, loop_names):
    """``{Symbol: value}`` of every parameter, derived quantity, tension, switched loss and loop parameter.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of the parameters and switches.
    aux : AuxParameters
        The model's derived quantities and statics (:class:`~e2esus.statics.AuxParameters`).
    switched : list of (sympy.Symbol, sympy.Symbol, str)
        The switched loss parameters (:func:`switched_values`).
    symbols : dict
        Parameter name -> Symbol.
    loop_names : list of str
        The loops' parameters.

    Returns
    -------
    dict
    """
    sub = aux.all_values(values)
    sub.update(zip((s for s, _, _ in switched), switched_values(switched, values, sub)))
    sub.update({symbols[k]: float(values[k]) for k in loop_names})
    return sub


def parameter_vector(values, mech_names, aux, switched, loop_names):
    """The numeric parameter vector (SI units) in the order of the assembly's parameters.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of the parameters and switches.
    mech_names : list of str
        The mechanical parameters (and switches), first in the vector.
    aux : AuxParameters
        Then its derived quantities and statics tensions.
    switched : list of (sympy.Symbol, sympy.Symbol, str)
        Then the switched loss parameters.
    loop_names : list of str
        Then the loops' parameters.

    Returns
    -------
    ndarray of float
    """
    sw = switched_values(switched, values, aux.all_values(values)) if switched else []
    return np.array([values[k] for k in mech_names] + aux.values(values) + sw
                    + [values[k] for k in loop_names], dtype=float)


def parameter_jacobian(vector, names, values, params, order, symbols, n_mech, n_loop, source="<model>"):
    """Derivatives of the parameter vector by model parameters (:meth:`Model.parameter_jacobian
    <e2esus.model.Model.parameter_jacobian>`).

    The model parameters' own columns are unit vectors; the rows computed
    from them (derived quantities, statics, switched losses) are central
    differences with two Richardson steps (relative steps 1e-2, 5e-3,
    2.5e-3), one-sided for a parameter at zero.

    Parameters
    ----------
    vector : callable
        ``vector(params) -> ndarray``: the parameter vector at overrides ``params``.
    names : list of str
        The parameters to differentiate by.
    values : dict
        ``{name: value}`` at the point (:func:`merged_values` of ``params``).
    params : dict or None
        The overrides of the point.
    order : list of str
        The parameter names in the order of the vector (mechanical, then loops).
    symbols : dict
        Parameter name -> Symbol (the names that exist).
    n_mech, n_loop : int
        Mechanical and loop parameters at the start and end of the vector.
    source : str
        Model file for messages.

    Returns
    -------
    pvec : ndarray, shape (n_p,)
    J : ndarray, shape (n_p, len(names))

    Raises
    ------
    ParameterError
        An unknown name.
    """
    pvec = vector(params)
    J = np.zeros((len(pvec), len(names)))
    for j, name in enumerate(names):
        if name not in symbols or name not in order:
            raise ParameterError(source, f"parameters.{name}", f"unknown parameter (known: {', '.join(order)})")
        i = order.index(name)
        J[i if i < n_mech else len(pvec) - n_loop + (i - n_mech), j] = 1.0
        lo, hi = n_mech, len(pvec) - n_loop
        if hi <= lo:
            continue
        x = float(values[name])

        def mid(step):
            return vector({**(params or {}), name: x + step})[lo:hi]

        if x != 0:
            h = 1e-2 * abs(x)

            def central(step):
                return (mid(step) - mid(-step)) / (2 * step)

            J[lo:hi, j] = (64 * central(h / 4) - 20 * central(h / 2) + central(h)) / 45
        else:
            # a parameter at zero (a damping rate, which may not be negative): one-sided differences
            h, m0 = 1e-6, mid(0.0)
            J[lo:hi, j] = 2 * (mid(h / 2) - m0) / (h / 2) - (mid(h) - m0) / h
    return pvec, J
