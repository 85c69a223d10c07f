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
``t = K G^T lambda`` with ``(G K G^T) lambda = W`` and ``K = diag(Y_w/l_w)``
(equivalently the minimum of the complementary energy
``sum t_w^2 l_w/(2 Y_w)`` under the balance equations).  For a determinate
system this is the unique solution.  A geometry that is not an equilibrium
(residual of the balance) or that would need a wire to push is an error.

The tensions are Symbols (``<wire>_tension``) in the matrices, computed with
the derived quantities; a rigid body's equilibrium forces ``T_i`` (which give
its restoring-torque matrix ``D``) are built from them and the wire
directions.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .elements.mass import PointMass
from .elements.rigid_body import RigidBody
from .elements.sources import DisplacementSource
from .elements.wire3d import Wire3D
from .errors import ModelError, ParameterError

__all__ = ["AuxParameters"]

_EZ = sp.Matrix([0, 0, 1])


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
    model : Model
        The model (its elements, joints, parameter symbols and values).
    derived : dict
        ``{name: sympy expression}`` in the parameters and earlier names.

    Attributes
    ----------
    symbols : list of sympy.Symbol
        Derived names followed by the statics tensions, in the order their
        values are appended to the parameter vector.
    """

    def __init__(self, model, derived):
        self.source = model.source
        self.base = dict(model.symbols)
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
            self._derived_fns.append(sp.lambdify(list(self._known), expr, modules="math"))
            self._known.append(sym)
        self.wires = [el for el in model.elements if isinstance(el, Wire3D)]
        self.tension_symbols = {}
        self._statics = None
        if self.wires:
            self._setup_statics(model)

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

    def all_values(self, base_values):
        """``{Symbol: value}`` for the parameters, derived quantities and tensions."""
        sub = {self.base[k]: float(v) for k, v in base_values.items()}
        sub.update(dict(zip(self.symbols, self.values(base_values))))
        return sub

    # -- statics --------------------------------------------------------------
    def _position(self, el, port, key):
        if isinstance(el, RigidBody):
            return el.port_position(port)
        pos = getattr(el, "position", None)
        if pos is None:
            raise ModelError(self.source, f"elements.{el.name}.position",
                             f"needs a position: it is joined to a 3-D wire ({key})")
        return pos

    def _setup_statics(self, model):
        src = self.source
        by_name = {e.name: e for e in model.elements}
        if model.gravity not in model.symbols:
            raise ModelError(src, "model.gravity", f"3-D statics needs the gravity parameter {model.gravity!r}")
        g = model.symbols[model.gravity]
        groups = _Groups(model.joints).members()
        node_of = {}
        for root, ports in groups.items():
            for p in ports:
                node_of[p] = root
        # the body (non-wire element) and the wire ends at every node
        body_of, wire_ends = {}, {}
        for root, ports in groups.items():
            bodies = [p for p in ports if not isinstance(by_name[p[0]], Wire3D)]
            if len(bodies) > 1:
                names = ", ".join(f"{a}.{b}" for a, b in bodies)
                raise ModelError(src, "model.connect",
                                 f"ports {names} are joined directly: the 3-D statics supports one body per joint")
            body_of[root] = bodies[0] if bodies else None
            wire_ends[root] = [p for p in ports if isinstance(by_name[p[0]], Wire3D)]
        # positions of the wire ends
        base_vals = dict(model.parameter_values)
        known_vals, _ = self._derived_values(base_vals)
        num = dict(zip(self._known, known_vals))

        def numeric(expr):
            return np.array([float(sp.sympify(c).xreplace(num)) for c in expr], dtype=float)

        for w in self.wires:
            ends = {}
            for end in ("top", "bottom"):
                root = node_of.get((w.name, end))
                body = body_of.get(root)
                if body is None:
                    raise ModelError(src, f"elements.{w.name}.{end}",
                                     "a 3-D wire end must be joined to a body or a displacement source (its position)")
                ends[end] = self._position(by_name[body[0]], body[1], f"{w.name}.{end}")
            delta = numeric(ends["bottom"] - ends["top"])
            ln = float(np.linalg.norm(delta))
            if not ln > 0:
                raise ModelError(src, f"elements.{w.name}", "the wire's two ends are at the same position")
            w.set_geometry(ends["top"], ends["bottom"], numeric_direction=delta / ln)
            if w.tension is None:
                name = f"{w.name}_tension"
                if name in self.base or name in self.derived:
                    raise ModelError(src, f"elements.{w.name}", f"the name {name!r} of its tension is already taken")
                sym = sp.Symbol(name, positive=True)
                self.tension_symbols[w.name] = sym
                w.tension = sym
        self.symbols = self.symbols + list(self.tension_symbols.values())

        # free bodies and their balance equations
        unknown = [w for w in self.wires if w.name in self.tension_symbols]
        bodies = []
        for el in model.elements:
            if isinstance(el, (PointMass, RigidBody)) and tuple(el.dofs) == ("x", "y", "z"):
                bodies.append(el)
            elif isinstance(el, DisplacementSource) or isinstance(el, Wire3D):
                continue
            elif tuple(el.dofs) == ("x", "y", "z"):
                raise ModelError(src, f"elements.{el.name}", f"the 3-D statics does not know a {el.kind!r}")
        # symbolic static force of every wire end on the body it is joined to
        end_force = {}
        for w in self.wires:
            up = -w.direction
            end_force[(w.name, "bottom")] = (w.tension * up, w)
            end_force[(w.name, "top")] = (-w.tension * up + w.mass() * g * _EZ, w)
        rows = []   # (label, symbolic residual: sum of static forces or torques)
        for b in bodies:
            forces = []   # (GRF point, symbolic force) of every wire end on the body
            for port in b.ports:
                root = node_of[(b.name, port)]
                pos = self._position(b, port, f"{b.name}.{port}")
                forces.extend((pos, end_force[we][0]) for we in wire_ends[root])
                if isinstance(b, RigidBody):
                    b.equilibrium_forces[port] = sum((end_force[we][0] for we in wire_ends[root]), sp.zeros(3, 1))
            total = b.mass() * g * _EZ + sum((fw for _, fw in forces), sp.zeros(3, 1))
            rows.extend((f"force balance of {b.name!r} ({'xyz'[d]})", total[d]) for d in range(3))
            if isinstance(b, RigidBody):
                torque = sum(((pos - b.position).cross(fw) for pos, fw in forces), sp.zeros(3, 1))
                rows.extend((f"torque balance of {b.name!r} ({'xyz'[d]})", torque[d]) for d in range(3))
        tsyms = [self.tension_symbols[w.name] for w in unknown]
        # the restoring-torque matrices of the rigid bodies, as Symbols of their own
        self._d_fns = []
        for b in bodies:
            if not isinstance(b, RigidBody):
                continue
            names = [f"{b.name}_D{i + 1}{k + 1}" for i in range(3) for k in range(3)]
            for n in names:
                if n in self.base or n in self.derived:
                    raise ModelError(src, f"elements.{b.name}", f"the name {n!r} of its restoring matrix is already taken")
            dsyms = [sp.Symbol(n, real=True) for n in names]
            self._d_fns.append(sp.lambdify(list(self._known) + tsyms, list(b.dead_load_matrix()), modules="numpy"))
            b.restoring_symbols = sp.Matrix(3, 3, dsyms)
            self.symbols = self.symbols + dsyms
        G = [[sp.diff(r, t) for t in tsyms] for _, r in rows]
        W = [-(r.xreplace({t: 0 for t in tsyms})) for _, r in rows]
        args = list(self._known)
        self._statics = {
            "labels": [lbl for lbl, _ in rows],
            "G": sp.lambdify(args, sp.Matrix(G) if tsyms else sp.zeros(len(rows), 0), modules="numpy"),
            "W": sp.lambdify(args, sp.Matrix(W), modules="numpy"),
            "K": sp.lambdify(args, [w.axial_stiffness / w.length for w in unknown], modules="numpy"),
            "wires": [w.name for w in unknown],
            "n_rows": len(rows),
        }
        # validate now, with the model's own values
        self._solve(known_vals)

    def _solve(self, known_vals):
        st = self._statics
        nt = len(st["wires"])
        if st["n_rows"] == 0:
            return [0.0] * nt
        G = np.asarray(st["G"](*known_vals), dtype=float).reshape(st["n_rows"], nt)
        W = np.asarray(st["W"](*known_vals), dtype=float).reshape(-1)
        if nt:
            K = np.diag(np.asarray(st["K"](*known_vals), dtype=float).reshape(-1))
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
        for name, tv in zip(st["wires"], t):
            if not tv > 0:
                raise ParameterError(self.source, f"elements.{name}",
                                     f"the wire would have to push (tension {tv:.3g} N) in this geometry")
        return [float(v) for v in t]
