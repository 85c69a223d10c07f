r"""Derived quantities and the statics of three-dimensional models.

Derived quantities
------------------
A model may name expressions of its parameters (the ``[derived]`` table of
a model file): a suspension designer gives ``h``, ``d_p`` and the mirror
radius, and the wire length, the attachment height ``b`` or the wire angle
follow (note eqs. 73-79).  Each derived name is a Symbol of its own in the
assembled matrices; its value is computed from the parameters whenever a
parameter vector is built, so changing a parameter never rebuilds anything
and the matrices contain no inverse trigonometric functions.

Statics (note section III, step 2)
----------------------------------
Every 3-D element joined to another takes its equilibrium position from the
element it is joined to: a displacement source or a point mass has a
``position``, a rigid body a CM ``position`` and its attachment points in its
body frame.  A three-component wire (:class:`~e2esus.elements.wire3d.Wire3D`)
spans the positions of its two ends; it can only pull along itself, so its
static force on the body at its bottom end is ``t u_up`` and on the body at
its top end ``-t u_up`` plus the wire's own weight (the weight of a wire is
carried by its top attachment, so ``t`` is the tension at the bottom end: the
convention of the 1-D chains, where a wire's tension is the weight hanging
below it).  Gravity is ``(0, 0, +g)``: the GRF ``z`` axis points down.

Force balance of every point mass and force and torque balance (about the
CM) of every rigid body give ``G t = W`` for the unknown tensions ``t``.
With two wires on a rigid body the system has more equations than unknowns
but is consistent for an equilibrium geometry; with more wires it can be
statically indeterminate, and the axial elasticity of the wires decides:
the tensions are those of a linear-elastic structure whose wires would be
just taut at the given geometry without load, i.e. the compatible solution
``t = K G^T lambda`` with ``(G K G^T) lambda = W`` and ``K = F^{-1}``,
``F = diag(l_w/Y_w) + sum_b C_b c_b c_b^T`` (equivalently the minimum of the
complementary energy ``sum t_w^2 l_w/(2 Y_w)`` plus that of the blades in
series with the wires, ``C_b (sum_w c_w t_w)^2/2``, under the balance
equations; :meth:`AuxParameters._spring_compliances`).  For a determinate
system this is the unique solution.  A geometry that is not an equilibrium
(residual of the balance) or that would need a wire to push is an error.

The tensions are Symbols (``<wire>_tension``) in the matrices, computed with
the derived quantities; a rigid body's equilibrium forces ``T_i`` (which give
its restoring-torque matrix ``D``) are built from them and the wire
directions.

Tensions of 1-D wires
---------------------
A 1-D wire whose tension is not given carries the weight hanging below it:
``g`` times the masses of every element reached from its bottom end without
passing through the wire itself (:func:`hanging_tensions`; each element
says through which ports a load continues, :meth:`Element.load_ports`:
wires entered at their top end are followed down).  If that sub-system is
also held by something else (another wire's bottom end or a displacement
source), the load split is statically indeterminate in 1-D and the tension
must be given.

Nothing here knows an element type: members, bodies and supports say what
they contribute through the hooks of :class:`~e2esus.elements.base.Element`
(:meth:`~Element.statics_member`, :meth:`~Element.statics_rows`,
:meth:`~Element.with_statics`, :meth:`~Element.port_position`), and every
resolved element is a new object.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .assembly import Joint
from .dag import lambdify_renamed
from .errors import ModelError, ParameterError

__all__ = ["AuxParameters", "StaticsSystem", "hanging_tensions", "independent_rows"]

_XYZ = ("x", "y", "z")


def _neighbours(joints):
    out = {}
    for j in joints:
        out.setdefault(j.a, []).append(j.b)
        out.setdefault(j.b, []).append(j.a)
    return out


def _check_supported(elements, joints, source):
    """Every connected part with a weight-carrying wire must hang from a support."""
    groups = _Groups([Joint((j.a[0],), (j.b[0],)) for j in joints]).members()
    part_of = {name[0]: root for root, names in groups.items() for name in names}
    needs, held = {}, set()
    for el in elements:
        root = part_of.get(el.name, el.name)
        if el.hanging_port() is not None:
            needs.setdefault(root, el.name)
        if el.holds_weight():
            held.add(root)
    for root, name in needs.items():
        if root not in held:
            raise ModelError(source, f"elements.{name}.tension",
                             f"nothing holds the weight below wire {name!r}: its part of the model hangs from no "
                             "support (a displacement source); add one, or give the tensions")


def hanging_tensions(elements, joints, g, gravity, source):
    """Resolve the tensions of elements that carry the weight hanging below them.

    Parameters
    ----------
    elements : sequence of Element
        The elements (not changed).
    joints : sequence of Joint
    g : sympy.Symbol or None
        The gravitational acceleration (m/s^2), ``None`` if the model has none.
    gravity : str
        Its parameter name (for messages).
    source : str
        Model file name for messages.

    Returns
    -------
    list of Element
        The elements, with new objects for the resolved ones.
    """
    by_name = {e.name: e for e in elements}
    neighbours = _neighbours(joints)
    _check_supported(elements, joints, source)
    out = []
    for w in elements:
        port = w.hanging_port()
        if port is None:
            out.append(w)
            continue
        if g is None:
            raise ModelError(source, f"elements.{w.name}.tension",
                             f"no tension given and no gravity parameter {gravity!r} to compute it")
        load = sp.Integer(0)
        seen = {w.name}
        stack = list(neighbours.get((w.name, port), []))
        while stack:
            el_name, entered = stack.pop()
            if el_name in seen:
                continue
            el = by_name[el_name]
            nxt = el.load_ports(entered)
            if nxt is None:
                raise ModelError(source, f"elements.{w.name}.tension",
                                 f"the load below wire {w.name!r} is also held by {el_name!r}: "
                                 "statically indeterminate, give the tension explicitly")
            seen.add(el_name)
            load = load + el.mass()
            for p in nxt:
                stack.extend(neighbours.get((el_name, p), []))
        if load == 0:
            raise ModelError(source, f"elements.{w.name}.tension",
                             "nothing hangs below this wire, so its tension cannot be computed: give it")
        out.append(w.with_hanging_weight(g * load))
    return out


def independent_rows(G, rtol=1e-10):
    """Indices of a maximal set of linearly independent rows of ``G``, taken in row order.

    Each row, scaled to unit length, is kept when its part orthogonal to the rows kept before it
    (modified Gram-Schmidt, twice) is longer than ``rtol``; zero rows are never kept.

    Parameters
    ----------
    G : array_like, shape (m, n)
        The matrix (e.g. the statics' ``G`` at the model's values).
    rtol : float
        Relative length below which a row counts as a combination of the rows before it.

    Returns
    -------
    list of int
    """
    G = np.asarray(G, dtype=float)
    basis, keep = [], []
    for i, row in enumerate(G):
        norm = float(np.linalg.norm(row))
        if not norm > 0:
            continue
        v = row / norm
        for _ in range(2):
            for q in basis:
                v = v - (q @ v) * q
        rest = float(np.linalg.norm(v))
        if rest > rtol:
            basis.append(v / rest)
            keep.append(i)
    return keep


@dataclass(frozen=True)
class StaticsSystem:
    """The 3-D statics of a model as sympy expressions (:meth:`AuxParameters.statics_system`).

    The compatible tensions ``t`` minimise ``t^T F t / 2`` under ``G t = W``, with
    ``F = diag(1 / K) + sum_b C_b c_b c_b^T``; the declared quantities follow from ``t``.

    Attributes
    ----------
    known : list of sympy.Symbol
        The parameters and derived quantities the expressions are written in (with :attr:`tensions`).
    tensions : list of sympy.Symbol
        The unknown tensions, in the order of the parameter vector.
    wires : list of str
        Their wires.
    labels : list of str
        The balance rows (``"force balance of 'top' (x)"``, ...).
    G : sympy.Matrix
        ``len(labels) x len(tensions)``: the rows' coefficients of the tensions.
    W : sympy.Matrix
        ``len(labels) x 1``: the rows' loads.
    stiffness : list of sympy.Expr
        ``K``: the wires' axial stiffnesses (N/m), one per tension.
    springs : list of (list of sympy.Expr, sympy.Expr)
        The compliant joints (blades): ``(c, C)``, the coefficients of the tensions in the load along
        the joint's axis and its compliance (m/N).
    declared : list of (sympy.Symbol, sympy.Expr)
        The quantities the bodies declare (restoring matrices, blade loads), in the order of the
        parameter vector, in :attr:`known` and :attr:`tensions`.
    rows : list of int
        Balance rows that are linearly independent at the values the system was asked for
        (:func:`independent_rows` of ``G`` there); the others are combinations of them.
    """

    known: list
    tensions: list
    wires: list
    labels: list
    G: object
    W: object
    stiffness: list
    springs: list
    declared: list
    rows: list


class _Groups:
    """Ports joined (directly or through chains of joints) share one point."""

    def __init__(self, joints):
        self.parent = {}
        for j in joints:
            self.union(j.a, j.b)

    def find(self, x):
        self.parent.setdefault(x, x)
        while self.parent[x] != x:
            self.parent[x] = self.parent[self.parent[x]]
            x = self.parent[x]
        return x

    def union(self, a, b):
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[ra] = rb

    def members(self):
        out = {}
        for x in list(self.parent):
            out.setdefault(self.find(x), []).append(x)
        return out


class AuxParameters:
    """Derived quantities and statics tensions of a model.

    Parameters
    ----------
    elements : sequence of Element
        The elements (not changed).
    joints : sequence of Joint
    symbols : dict
        ``{name: Symbol}`` of the parameters.
    values : dict
        ``{name: value}`` of the parameters (SI), used to choose the wire
        frames and to validate the statics.
    g : sympy.Symbol or None
        Gravitational acceleration (m/s^2).
    gravity : str
        Its parameter name.
    derived : dict
        ``{name: sympy expression}`` in the parameters and earlier names.
    source : str
        Model file name for messages.
    statics : bool
        Set up the 3-D statics (``False``: derived quantities only, for
        checking the parameter values first).

    Attributes
    ----------
    symbols : list of sympy.Symbol
        Derived names followed by the statics tensions and restoring
        matrices, in the order their values are appended to the parameter
        vector.
    elements : list of Element
        The resolved elements (new objects where the statics set something).
    """

    def __init__(self, elements, joints, symbols, values, g, gravity, derived, source, statics=True):
        self.source = source
        self.base = dict(symbols)
        self.derived = {}
        for name, expr in (derived or {}).items():
            if name in self.base:
                raise ModelError(self.source, f"derived.{name}", "a derived quantity cannot have a parameter's name")
            self.derived[name] = (sp.Symbol(name, real=True), sp.sympify(expr))
        self.symbols = [sym for sym, _ in self.derived.values()]
        self._known = list(self.base.values())
        self._derived_fns = []
        for name, (sym, expr) in self.derived.items():
            extra = sorted(str(x) for x in expr.free_symbols - set(self._known))
            if extra:
                raise ModelError(self.source, f"derived.{name}", f"unknown name(s) {', '.join(extra)}")
            self._derived_fns.append(lambdify_renamed(list(self._known), expr, modules="math"))
            self._known.append(sym)
        self.elements = list(elements)
        self.tension_symbols = {}
        self._statics = None
        if statics and any(el.statics_member() is not None for el in self.elements):
            self._setup_statics(joints, values, g, gravity)

    # -- values -------------------------------------------------------------
    def _derived_values(self, base_values):
        vals = [float(base_values[n]) for n in self.base]
        out = {}
        for (name, _), fn in zip(self.derived.items(), self._derived_fns):
            try:
                v = float(fn(*vals))
            except (ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
                raise ParameterError(self.source, f"derived.{name}", f"cannot be evaluated: {exc}") from None
            if not np.isfinite(v):
                raise ParameterError(self.source, f"derived.{name}", f"is not finite ({v!r})")
            vals.append(v)
            out[name] = v
        return vals, out

    def table(self, base_values):
        """Derived quantities ``{name: value}`` (SI units) for parameter values ``{name: value}``."""
        return self._derived_values(base_values)[1]

    def values(self, base_values):
        """Values of :attr:`symbols` for the parameter values ``{name: value}``.

        Raises
        ------
        ParameterError
            If a derived quantity cannot be evaluated or the geometry is not
            a statically admissible equilibrium.
        """
        vals, table = self._derived_values(base_values)
        out = [table[n] for n in self.derived]
        if self._statics is not None:
            tens = self._solve(vals)
            out.extend(tens)
            for fn in self._d_fns:
                out.extend(float(v) for v in fn(*vals, *tens))
        return out

    def derived_expressions(self):
        """``[(Symbol, expression)]`` of the derived quantities, in order (each in the parameters and earlier ones)."""
        return [(sym, expr) for sym, expr in self.derived.values()]

    def statics_system(self, base_values):
        """The 3-D statics as expressions, with its independent balance rows at ``base_values``.

        Parameters
        ----------
        base_values : dict
            ``{name: value}`` of the parameters (SI), at which the rows are chosen.

        Returns
        -------
        StaticsSystem or None
            ``None`` for a model without 3-D statics.
        """
        st = self._statics
        if st is None:
            return None
        ex = st["exprs"]
        rows = []
        if st["n_rows"] and st["wires"]:
            vals, _ = self._derived_values(base_values)
            rows = independent_rows(np.asarray(st["G"](*vals), dtype=float).reshape(st["n_rows"], len(st["wires"])))
        return StaticsSystem(known=list(self._known), tensions=list(ex["tensions"]), wires=list(st["wires"]),
                             labels=list(st["labels"]), G=ex["G"], W=ex["W"], stiffness=list(ex["K"]),
                             springs=[(list(c), C) for c, C in ex["springs"]], declared=list(ex["declared"]),
                             rows=rows)

    def all_values(self, base_values):
        """``{Symbol: value}`` for the parameters, derived quantities and tensions."""
        sub = {self.base[k]: float(v) for k, v in base_values.items() if k in self.base}
        sub.update(dict(zip(self.symbols, self.values(base_values))))
        return sub

    # -- statics --------------------------------------------------------------
    def _position(self, el, port, key):
        pos = el.port_position(port)
        if pos is None:
            raise ModelError(self.source, f"elements.{el.name}.position",
                             f"needs a position: it is joined to a 3-D wire ({key})")
        return pos

    def _declare(self, name, element):
        if name in self.base or name in self.derived or any(str(x) == name for x in self.symbols):
            raise ModelError(self.source, f"elements.{element}", f"the name {name!r} is already taken")

    def _setup_statics(self, joints, values, g, gravity):
        src = self.source
        by_name = {e.name: e for e in self.elements}
        if g is None:
            raise ModelError(src, "model.gravity", f"3-D statics needs the gravity parameter {gravity!r}")
        # a joint at a port whose compliant joint carries no static load (a six-axis spring taken unstrained)
        # is no load path: the ports on its two sides are separate nodes of the statics
        unloaded = {port for el in self.elements for port in el.unloaded_ports()}
        groups = _Groups([j for j in joints if j.a not in unloaded and j.b not in unloaded]).members()
        for port in unloaded:
            groups.setdefault(port, [port])
        node_of = {p: root for root, ports in groups.items() for p in ports}
        members = {el.name: el.statics_member() for el in self.elements if el.statics_member() is not None}
        # elements that hang their weight on the body they are joined to (a blade with mass)
        hung = {el.name: el.statics_weight() for el in self.elements if el.statics_weight() is not None}
        # the body (non-member element) and the member ends at every node
        body_of, member_ends = {}, {}
        for root, ports in groups.items():
            bodies = [p for p in ports if p[0] not in members and p[0] not in hung]
            if len(bodies) > 1:
                names = ", ".join(f"{a}.{b}" for a, b in bodies)
                raise ModelError(src, "model.connect",
                                 f"ports {names} are joined directly: the 3-D statics supports one body per joint")
            body_of[root] = bodies[0] if bodies else None
            member_ends[root] = [p for p in ports if p[0] in members]
        known_vals, _ = self._derived_values(dict(values))
        num = dict(zip(self._known, known_vals))

        def numeric(expr):
            return np.array([float(sp.sympify(c).xreplace(num)) for c in expr], dtype=float)

        # members: geometry from the positions of the bodies their ends are joined to; unknown tensions
        unknown = []
        for name, (top, bottom) in members.items():
            w = by_name[name]
            ends = {}
            for end in (top, bottom):
                body = body_of.get(node_of.get((name, end)))
                if body is None:
                    raise ModelError(src, f"elements.{name}.{end}",
                                     "a 3-D wire end must be joined to a body or a displacement source (its position)")
                ends[end] = self._position(by_name[body[0]], body[1], f"{name}.{end}")
            delta = numeric(ends[bottom] - ends[top])
            ln = float(np.linalg.norm(delta))
            if not ln > 0:
                raise ModelError(src, f"elements.{name}", "the wire's two ends are at the same position")
            w = w.with_geometry(ends[top], ends[bottom], numeric_direction=delta / ln)
            if w.tension is None:
                tname = f"{name}_tension"
                self._declare(tname, name)
                sym = sp.Symbol(tname, positive=True)
                self.tension_symbols[name] = sym
                w = w.replace(tension=sym)
                unknown.append(w)
            by_name[name] = w
        self.symbols = self.symbols + list(self.tension_symbols.values())

        # static loads of the members on the bodies they are joined to
        loads = {}      # body name -> {port: [(GRF position, force)]}
        for name in members:
            w = by_name[name]
            for end, force in w.end_loads(g).items():
                body = body_of[node_of[(name, end)]]
                el = by_name[body[0]]
                pos = self._position(el, body[1], f"{el.name}.{body[1]}")
                loads.setdefault(el.name, {}).setdefault(body[1], []).append((pos, force))
        own_loads = {}      # hung element -> {port: [(GRF position, force the body exerts on it)]}
        for name, weights in hung.items():
            for port, mass in weights.items():
                body = body_of.get(node_of.get((name, port)))
                if body is None:
                    raise ModelError(src, f"elements.{name}.{port}", "must be joined to a body or a displacement "
                                     "source, which holds its weight")
                el = by_name[body[0]]
                pos = self._position(el, body[1], f"{el.name}.{body[1]}")
                weight = sp.Matrix([0, 0, sp.sympify(mass) * g])
                loads.setdefault(el.name, {}).setdefault(body[1], []).append((pos, weight))
                own_loads.setdefault(name, {}).setdefault(port, []).append((pos, -weight))
        rows = []   # (label, symbolic residual)
        held = {e for el in self.elements for e, _ in el.statics_holds()}   # bodies a preloaded support balances
        for el in self.elements:
            if el.name in members or el.name in held:
                continue
            r = by_name[el.name].statics_rows(g, loads.get(el.name, {}))
            if r is None:
                if tuple(el.dofs) == _XYZ:
                    raise ModelError(src, f"elements.{el.name}", f"the 3-D statics does not know a {el.kind!r}")
                continue
            rows.extend(r)
        tsyms = [self.tension_symbols[w.name] for w in unknown]
        # quantities the bodies declare (restoring matrices), as Symbols of their own
        declared = []

        def declarer(owner):
            def declare(name, expr):
                self._declare(name, owner)
                sym = sp.Symbol(name, real=True)
                declared.append((sym, expr))
                return sym
            return declare

        # static loads at ports served by other elements (blades): the force the port's element exerts there
        member_force = {}
        for name in members:
            for end, force in by_name[name].end_loads(g).items():
                member_force[(name, end)] = force

        def served_loads(el):
            out = {}
            for e, p in el.served_ports():
                node = node_of.get((e, p))
                body = body_of.get(node)
                if (e, p) in member_force and body is not None:
                    pos = self._position(by_name[body[0]], body[1], f"{e}.{p}")
                    out[f"{e}.{p}"] = [(pos, member_force[(e, p)])]
                elif e in loads and p in loads[e]:
                    # a body's port: it exerts minus what its members exert on it
                    out[f"{e}.{p}"] = [(pos, -force) for pos, force in loads[e][p]]
            return out

        for el in self.elements:
            if el.name not in members:
                own = dict(loads.get(el.name, {}))
                own.update(own_loads.get(el.name, {}))
                own.update(served_loads(el))
                by_name[el.name] = by_name[el.name].with_statics(own, declarer(el.name))
        # the bodies that compliant joints (blades) are clamped to: the element each served port is joined to
        carried = {}
        for el in self.elements:
            for port in el.served_ports():
                body = body_of.get(node_of.get(port))
                if body is not None and body[0] != el.name:
                    carried.setdefault(body[0], []).append(port)
        for name, ports in carried.items():
            by_name[name] = by_name[name].with_carried(tuple(ports))
        for el in self.elements:       # compliant joints learn the frame of the body they are clamped to
            carriers = {body_of.get(node_of.get(port)) for port in el.served_ports()} - {None}
            names = {b[0] for b in carriers if b[0] != el.name}
            if len(names) == 1:
                by_name[el.name] = by_name[el.name].clamped_to(by_name[names.pop()])
        self.elements = [by_name[el.name] for el in self.elements]
        self._d_fns = []
        if declared:
            self._d_fns.append(lambdify_renamed(list(self._known) + tsyms, [e for _, e in declared], modules="numpy"))
            self.symbols = self.symbols + [sym for sym, _ in declared]
        # the balances are linear in the tensions: G t = W (one walk of each row, not one per tension)
        if tsyms and rows:
            G, W = sp.linear_eq_to_matrix([r for _, r in rows], tsyms)
        else:
            G, W = sp.zeros(len(rows), len(tsyms)), sp.Matrix([-r for _, r in rows])
        args = list(self._known)
        K = [1 / w.axial_compliance() for w in unknown]
        springs = self._spring_compliances(by_name, unknown, member_force)
        self._statics = {
            "labels": [lbl for lbl, _ in rows],
            "G": lambdify_renamed(args, G, modules="numpy"),
            "W": lambdify_renamed(args, W, modules="numpy"),
            "K": lambdify_renamed(args, K, modules="numpy"),
            "springs": [(lambdify_renamed(args, coeff, modules="numpy"),
                         lambdify_renamed(args, compliance, modules="numpy")) for coeff, compliance in springs],
            "wires": [w.name for w in unknown],
            "n_rows": len(rows),
            # the same quantities as expressions (statics_system)
            "exprs": dict(G=G, W=W, K=K, springs=springs, tensions=list(tsyms), declared=list(declared)),
        }
        # validate now, with the model's own values
        self._solve(known_vals)

    def _spring_compliances(self, by_name, unknown, member_force):
        r"""The compliant joints (blades) in the load sharing: ``(c, C)`` per joint, sympy expressions.

        A blade of static compliance ``C`` (m/N along its axis ``e``) holding
        wire ends ``w`` deflects by ``C sum_w t_w c_w`` with
        ``c_w = e . dF_w/dt_w`` (the end's static force per unit tension);
        its complementary energy ``C (sum_w c_w t_w)^2 / 2`` joins the wires'
        ``sum_w t_w^2 l_w / (2 E A_w)``, so the compatible tensions minimise
        ``t^T F t / 2`` with ``F = diag(l_w/(E A_w)) + sum_b C_b c_b c_b^T``.
        """
        index = {w.name: k for k, w in enumerate(unknown)}
        out = []
        for el in by_name.values():
            spec = el.statics_compliance()
            if spec is None:
                continue
            ports, axis, compliance = spec
            coeff = [sp.Integer(0)] * len(unknown)
            for e, p in ports:
                if e in index and (e, p) in member_force:
                    tsym = self.tension_symbols[e]
                    coeff[index[e]] += (sp.Matrix(axis).T * sp.diff(member_force[(e, p)], tsym))[0]
            if all(c == 0 for c in coeff):
                continue
            out.append((coeff, compliance))
        return out

    def _solve(self, known_vals):
        st = self._statics
        nt = len(st["wires"])
        if st["n_rows"] == 0:
            return [0.0] * nt
        G = np.asarray(st["G"](*known_vals), dtype=float).reshape(st["n_rows"], nt)
        W = np.asarray(st["W"](*known_vals), dtype=float).reshape(-1)
        if nt:
            F = np.diag(1.0 / np.asarray(st["K"](*known_vals), dtype=float).reshape(-1))
            for cfun, Cfun in st.get("springs", ()):
                c = np.asarray(cfun(*known_vals), dtype=float).reshape(-1)
                F += float(Cfun(*known_vals)) * np.outer(c, c)
            K = np.linalg.inv(F)
            lam = np.linalg.lstsq(G @ K @ G.T, W, rcond=1e-13)[0]
            t = K @ G.T @ lam
        else:
            t = np.zeros(0)
        res = G @ t - W
        scale = max(float(np.max(np.abs(W))), float(np.max(np.abs(G @ t))) if nt else 0.0, 1e-300)
        bad = int(np.argmax(np.abs(res)))
        if abs(res[bad]) > 1e-8 * scale:
            raise ParameterError(self.source, "statics",
                                 f"the geometry is not an equilibrium: {st['labels'][bad]} is off by {res[bad]:.3g}")
        for i, (name, tv) in enumerate(zip(st["wires"], t)):
            # a tension at the rounding of the balance (1e-13 N of a 20 N load, of either sign by the BLAS
            # kernel's last bits) is no tension: such a wire is slack
            if not tv > 1e-9 * scale:
                raise ParameterError(self.source, f"elements.{name}", self._push_message(name, tv, i, G, t, W, scale))
        return [float(v) for v in t]

    def _push_message(self, name, tv, i, G, t, W, scale):
        """Why wire ``name`` cannot hold: the net force and torque on the body it holds with the wire slack."""
        slack = t.copy()
        slack[i] = 0.0
        res = G @ slack - W
        net = {}
        for label, r in zip(self._statics["labels"], res):
            m = re.match(r"(force|torque) balance of '(.+)' \((.)\)", label)
            if m:
                net.setdefault(m.group(2), {"force": [0.0] * 3, "torque": [0.0] * 3})[m.group(1)]["xyz".index(m.group(3))] = r
        held = [b for b in net if any(abs(G[k, i]) > 0 for k, lbl in enumerate(self._statics["labels"])
                                      if f"'{b}'" in lbl)]
        if not held:
            return f"the wire would have to push (tension {tv:.3g} N) in this geometry"
        body = max(held, key=lambda b: max(map(abs, net[b]["force"] + net[b]["torque"])))
        f, n = net[body]["force"], net[body]["torque"]
        fmt = ", ".join
        if max(map(abs, f + n)) <= 1e-8 * scale:
            return (f"carries no load in this geometry (tension {tv:.3g} N): {body!r} is balanced without it, "
                    "and a slack wire cannot hold it; move the wire's ends or give its tension")
        return (f"{body!r} is not in equilibrium: with this wire slack the net static force on it is "
                f"[{fmt(f'{v:.3g}' for v in f)}] N and the torque [{fmt(f'{v:.3g}' for v in n)}] N m, "
                f"which the wire could only balance by pushing (tension {tv:.3g} N)")
