r"""Cantilever blade spring: a compliant joint between a body and the wires it holds.

Physics (see ``docs/blade.md`` for the full derivation)
-------------------------------------------------------
A blade is clamped to a body (or to the structure) and its tip holds one or
more wires, each at its own point of the tip.  The tip is rigid and moves
relative to the body only along the blade's axis ``e`` (the body's
vertical, GRF ``+z`` down by default): every attachment point ``w_k`` is
displaced from the body point it would otherwise occupy by the one
deflection ``delta e``, and horizontally it moves with the body.  For a
massless blade of stiffness ``k`` the deflection follows the total load
along ``e``,

.. math::  \delta = C\,e^T \sum_k f_k ,\qquad C = \frac{1}{k(1 + i\phi)} ,

``f_k`` being the force wire ``k`` exerts on the tip (GRF components, N)
and ``phi`` the loss angle (valid on the imaginary axis ``s = i omega``,
``omega > 0``, like every loss angle in e2esus).  In the joint equations
of ``T R = A X`` (port accelerations of the two sides of every joint are
equal) the joint between wire ``k``'s end and the body now reads
``a_wire - a_body = s^2 delta e``, which adds ``E^T (s^2 C e e^T ...) E`` to
``T``, ``E`` being the incidence of the served ports: the blade enters
exactly like an accelerance ``s^2 C_{kl}`` with
``C_{kl} = C e e^T`` (3 x 3, the same for every pair of its wires) at the
served ports (:class:`~e2esus.elements.base.JointCompliance`).  It is
symmetric (reciprocity) and, for ``phi = 0``, real on the imaginary axis.
A massless blade has no accelerance of its own and no ports.

Distributed blade
-----------------
Given ``length, width, thickness, youngs_modulus, density`` instead of
``stiffness``, the blade is a uniform Euler-Bernoulli beam clamped at its
root and free to rotate at the tip under the tip load.  Its tip receptance
with the root held is (``lambda^4 = -s^2 rho A / (E I (1 + i phi))``,
``I = w t^3/12``, ``A = w t``)

.. math::

    C(s) = \frac{\sin\lambda L\cosh\lambda L - \cos\lambda L\sinh\lambda L}
                {E I (1+i\phi)\,\lambda^3\,(1 + \cos\lambda L\cosh\lambda L)} ,

static limit ``L^3/(3 E I)``, poles at the clamped-free modes
(:mod:`~e2esus.elements.cantilever`).

Blades with mass
----------------
A distributed blade, or any blade with a ``tip_mass``, has mass of its own
(not counted in its body's) and so a port ``body``, joined to the carrying
body's point ``mass_at`` (the tip's rest position).  In the body point's
motion along the axis and the tip's deflection, ``(u_p, delta)``, the blade
is the symmetric two-port ``D'`` (:func:`~e2esus.elements.cantilever.two_port`):
the generalised forces are the force on the blade beyond the tip loads that
the served joints already pass to the body (the port's force), and the tip
load.  The port's row holds ``s^2 D'^{-1}_{pp}`` along the axis and
``1/m`` across it (the blade moves with its body there), the served rows,
like a joint compliance, ``s^2 D'^{-1}_{dd}``; the factored form keeps
``(a_port, s^2 delta)`` as coordinates with the mass ``D'/s^2``.  A
massless blade with a tip mass has ``D' = [[M s^2, M s^2], [M s^2, k + M s^2]]``.
The mass is put at ``mass_at``: the body's rotation moves it as that point
(the beam's own rotary inertia about its clamp is neglected), and the
rotation coupling of the static loads (:func:`rotation_coupling`) is taken
with the tip's stiffness at a held root, ``D'_dd``: both exact for the
symmetric modes, second order in the blade's mass otherwise.  The statics
hangs the blade's weight on its body and loads its tip with the tip mass
and ``3/8`` of the beam.  ``docs/blade.md`` derives it all.

Model file::

    [[elements]]
    name = "blade_left"
    type = "blade"
    carries = ["wire1.top", "wire2.top"]   # the wire ends the tip holds
    stiffness = "k_blade"                  # N/m, or the beam keys
    loss_angle = "phi_blade"               # optional; or material = "maraging_steel"
    thickness = 4.3e-3                     # optional with a material: its thermoelastic loss
    tip_mass = 0.1                         # optional, kg; with it (or the beam keys):
    mass_at = "top.blade_left_tip"         # the body point where the blade's mass acts

With a ``material`` and no ``loss_angle`` the loss is the material's bulk
loss with, given the thickness ``h``, the surface factor ``1 + 6 d_s/h`` and
the thermoelastic loss of a plate of that thickness (``tau = rho C h^2/(pi^2 K)``),
without the stress term: the static bending stress is antisymmetric through
the thickness, so no net axial stress shifts ``alpha`` (see
:mod:`e2esus.loss`).

The static load and deflection (``e2esus info``) come from the 3-D statics.

The derivation and its checks: :doc:`/blade` (``docs/blade.md``).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from ..loss import Loss
from .base import (Composite, Element, ExtraOutput, JointCompliance, LowRank, Stamp, numeric_values, register,
                   rotation_coupling)
from .cantilever import beam_roots, cantilever_receptance, clamped_free_roots, two_port
from .mass import XYZ
from .table import LOSS_KEYS, Key

__all__ = ["Blade", "cantilever_receptance"]

_BEAM = ("length", "width", "thickness", "youngs_modulus", "density")

#: static deflection (m) beyond which ``e2esus info`` remarks on a blade (:meth:`Blade.info_notes`): a sanity
#: bound, not a design rule (a cantilever blade deflecting this much under its static load is unusual)
PLAUSIBLE_DEFLECTION = 0.05


class Blade(Element):
    """A cantilever blade spring whose rigid tip holds the ends of one or more wires.

    Parameters
    ----------
    name : str
        Element name.
    carries : sequence of (str, str)
        ``(element, port)`` of the wire ends the tip holds.
    stiffness : sympy expression, optional
        Tip stiffness ``k`` along the axis, N/m (massless blade).
    loss_angle : sympy expression
        Loss angle ``phi`` (rad): stiffness ``k (1 + i phi)``.
    axis : sequence of 3 sympy expressions
        Unit vector (GRF) of the tip's motion; default ``(0, 0, 1)``, the
        vertical (GRF ``z`` points down).  It is used as given (not normalised).
    beam : dict, optional
        ``{length, width, thickness, youngs_modulus, density}`` (SI) of a
        distributed blade instead of ``stiffness``.
    """

    type_name = "blade"
    port_names = ()
    dofs = XYZ
    keys = (
        Key("carries", "", "wire ends the tip holds, e.g. [\"wire1.top\", \"wire2.top\"]", required=True,
            mirror="ports"),
        Key("stiffness", "N/m", "tip stiffness k of a massless blade", sign=">0"),
        Key("loss_angle", "rad", "loss angle phi: stiffness k (1 + i phi) on the imaginary axis; a number or an "
            "expression of the parameters and of f (Hz); default the material's loss", default=0, sign=">=0"),
        Key("axis", "", "unit vector [x, y, z] (GRF) of the tip's motion (default the vertical [0, 0, 1])",
            mirror="vector"),
        Key("length", "m", "length of a distributed blade (Euler-Bernoulli beam)", sign=">0"),
        Key("width", "m", "width of a distributed blade", sign=">0"),
        Key("thickness", "m", "thickness of a distributed blade (with stiffness: of a massless blade, for its "
            "material's thermoelastic and surface loss)", sign=">0"),
        Key("youngs_modulus", "Pa", "Young's modulus of a distributed blade", sign=">0"),
        Key("density", "kg/m^3", "density of a distributed blade", sign=">0"),
        Key("tip_mass", "kg", "rigid mass at the tip (its clamp): it moves with the tip along the axis and with "
            "the body across it; the blade's own mass and this one are not the body's", sign=">0"),
        Key("mass_at", "-", "port of the carrying body (\"body.point\", the tip's rest position) at which a "
            "distributed blade's or a tip mass's inertia acts; required with either", mirror="port"),
        *LOSS_KEYS,
    )

    @classmethod
    def from_table(cls, ctx, name, table):
        carries = table["carries"]
        if not (isinstance(carries, list) and carries and all(isinstance(c, str) and "." in c for c in carries)):
            raise ctx.err("carries", f"must be a list of wire ends \"element.port\", got {carries!r}")
        if len(set(carries)) != len(carries):
            raise ctx.err("carries", f"lists a wire end twice: {carries!r}")
        ports = tuple(tuple(c.rsplit(".", 1)) for c in carries)
        material = ctx.material(table)
        from_material = {"youngs_modulus", "density"} if material is not None else set()
        beam_keys = [k for k in _BEAM if k in table]
        # a massless blade may give its thickness: the cross-section of its surface and thermoelastic loss
        loss_thickness = ctx.value(table, "thickness") if "stiffness" in table and beam_keys == ["thickness"] else None
        if loss_thickness is not None:
            beam_keys = []
        if ("stiffness" in table) == bool(beam_keys):
            raise ctx.err("stiffness", "give either stiffness (N/m) or a distributed blade's "
                          + ", ".join(_BEAM))
        beam = None
        if beam_keys:
            missing = [k for k in _BEAM if k not in table and k not in from_material]
            if missing:
                raise ctx.err(missing[0], f"a distributed blade needs {', '.join(_BEAM)} (or a material)")
            beam = {k: ctx.material_value(table, k, material) for k in _BEAM}
        axis = ctx.vector("axis", table["axis"], f"axis of {name!r}") if "axis" in table else None
        size = beam["thickness"] if beam else loss_thickness
        loss = ctx.loss(table, material, "plate" if size is not None else None, size)
        tip_mass = ctx.value(table, "tip_mass") if "tip_mass" in table else None
        massive = beam is not None or tip_mass is not None
        mass_at = table.get("mass_at")
        if massive and mass_at is None:
            raise ctx.err("mass_at", "a distributed blade or a tip mass passes its inertia to the body it is clamped "
                          "to: give mass_at = \"body.point\" (the tip's rest position)")
        if mass_at is not None and not massive:
            raise ctx.err("mass_at", f"only a blade with mass (a distributed blade or a tip_mass) acts at a port, "
                          f"got {mass_at!r}")
        if mass_at is not None and not (isinstance(mass_at, str) and mass_at.strip()):
            raise ctx.err("mass_at", f"must be a port name \"body.point\", got {mass_at!r}")
        blade = cls(name, ports, stiffness=ctx.value(table, "stiffness") if "stiffness" in table else None,
                    loss_angle=loss, axis=axis, beam=beam, tip_mass=tip_mass)
        if not massive:
            return blade
        return Composite([blade], joints=[(f"{name}.body", mass_at)], joint_keys=[ctx.key("mass_at")])

    def __init__(self, name, carries, stiffness=None, loss_angle=0, axis=None, beam=None, tip_mass=None):
        super().__init__(name)
        self.carries = tuple((str(e), str(p)) for e, p in carries)
        if not self.carries:
            raise ValueError(f"blade {name!r} must carry at least one wire end")
        if (stiffness is None) == (beam is None):
            raise ValueError("give either stiffness or beam")
        self.stiffness = None if stiffness is None else sp.sympify(stiffness)
        self.beam = None if beam is None else {k: sp.sympify(beam[k]) for k in _BEAM}
        #: the loss of the blade's stiffness (:class:`~e2esus.loss.Loss`)
        self.loss = Loss.of(loss_angle)
        self.axis = sp.Matrix([0, 0, 1]) if axis is None else sp.Matrix([sp.sympify(c) for c in axis])
        #: rigid mass at the tip, kg (``None``: none)
        self.tip_mass = None if tip_mass is None else sp.sympify(tip_mass)
        #: a blade with mass has a port ``body``, joined to its body where its inertia acts
        self.port_names = ("body",) if self.massive else ()
        #: ``(carrier name, 3x3 rotation GRF -> carrier frame)`` once the statics knows it (``None`` before)
        self.carrier = None
        #: static load (N) along the axis, a Symbol set by the statics (``None`` before)
        self.load = None
        #: ``G_c = e x F`` (N, GRF; :func:`~e2esus.elements.base.rotation_coupling`) of the static load ``F`` on
        #: the tip, set by the statics as Symbols (``None`` before): the tip turns with the body it is clamped to
        self.coupling = None

    # -- declarations -----------------------------------------------------
    def served_ports(self):
        return self.carries

    @property
    def loss_angle(self):
        """The structural (or user-given) part of the loss angle, rad."""
        return self.loss.structural

    @property
    def massive(self):
        """True for a blade with mass (distributed, or with a tip mass): it has the port ``body``."""
        return self.beam is not None or self.tip_mass is not None

    def symbols(self):
        exprs = [*self.axis]
        exprs += [self.stiffness] if self.stiffness is not None else list(self.beam.values())
        if self.tip_mass is not None:
            exprs.append(self.tip_mass)
        if self.coupling is not None:
            exprs += list(self.coupling)
        out = set(self.loss.free_symbols())
        for e in exprs:
            out |= e.free_symbols
        return out

    def damping_symbols(self):
        return self.loss.damping_symbols()

    def dissipative(self):
        return not self.loss.is_zero

    def with_loss_scale(self, scale):
        return self.replace(loss=self.loss.scaled(scale))

    def loss_temperature(self):
        return self.loss.loss_temperature()

    def _phi(self, s):
        return self.loss.angle(s)

    def beam_mass(self):
        """Mass of the beam itself, kg (0 for a massless blade)."""
        if self.beam is None:
            return sp.Integer(0)
        b = self.beam
        return b["density"] * b["length"] * b["width"] * b["thickness"]

    def mass(self):
        """The blade's own mass and its tip mass, kg (not counted in the body it is clamped to)."""
        return self.beam_mass() + (self.tip_mass if self.tip_mass is not None else 0)

    def tip_share(self):
        """Static mass at the tip, kg: the tip mass and ``3/8`` of the beam (its self-weight deflects the tip
        as ``3/8`` of its weight at the tip would, ``q L^4 / (8 E I)``)."""
        return sp.Rational(3, 8) * self.beam_mass() + (self.tip_mass if self.tip_mass is not None else 0)

    def static_stiffness(self):
        """Static tip stiffness (N/m): ``k``, or ``3 E I / L^3`` for a distributed blade."""
        if self.beam is None:
            return self.stiffness
        b = self.beam
        return 3 * b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12 / b["length"] ** 3

    def compliance(self, s):
        """Tip compliance ``C(s)`` along the axis with the root held, m/N (no tip mass)."""
        if self.beam is None:
            return 1 / (self.stiffness * (1 + sp.I * self._phi(s))) if not self.loss.is_zero else 1 / self.stiffness
        return cantilever_receptance(s, *(self.beam[k] for k in _BEAM), loss_angle=self._phi(s))

    # -- statics ------------------------------------------------------------
    def statics_rows(self, g, loads):
        return []                # no balance of its own: it passes the wires' loads (and its weight) to its body

    def statics_weight(self):
        """``{"body": mass}``: a blade with mass hangs its weight on the body point it acts at."""
        return {"body": self.mass()} if self.massive else None

    def statics_compliance(self):
        """Its static compliance ``1/k`` (or ``L^3/(3 E I)``) along the axis, for the load sharing."""
        return self.carries, self.axis, 1 / self.static_stiffness()

    def with_statics(self, loads, declare):
        """A copy holding its static load (N along the axis) as the declared Symbol ``NAME_load``, and the
        static force on its tip at every carried port (they turn with the body it is clamped to).

        A blade with mass adds the weight of its tip share (:meth:`tip_share`); the statics passes its
        whole weight as the force its body exerts at ``body`` (``loads["body"]``)."""
        total = sp.zeros(3, 1)
        forces = []
        for e, p in self.carries:
            f = sp.zeros(3, 1)
            for _pos, force in loads.get(f"{e}.{p}", ()):
                f += force
            forces.append(f)
            total += f
        V = self._directions()
        Gc = rotation_coupling(V, forces)
        if self.massive and loads.get("body"):
            held = sum((force for _pos, force in loads["body"]), sp.zeros(3, 1))   # minus the blade's weight
            weight = -held * self.tip_share() / self.mass()
            total += weight
            Gc += rotation_coupling(V[:3, :], [weight])
        # the tip turns with the body the blade is clamped to: its rotation coupling (N), one Symbol per component
        coupling = sp.Matrix([0 if Gc[i, 0] == 0 else declare(f"{self.name}_G{'xyz'[i]}", Gc[i, 0]) for i in range(3)])
        return self.replace(load=declare(f"{self.name}_load", (self._unit().T * total)[0]), coupling=coupling)

    def clamped_to(self, carrier):
        """A copy that knows the element it is clamped to (its frame, for the deflection ``info`` reports)."""
        R = carrier.frame_rotation() if carrier is not None else None
        return self.replace(carrier=(carrier.name, sp.eye(3) if R is None else R))

    def info(self, num):
        k = num(self.static_stiffness())
        out = {"carries": [f"{e}.{p}" for e, p in self.carries], "stiffness": k, "axis": [num(c) for c in self.axis]}
        out.update(self.loss.describe(num))
        if self.load is not None:
            load = num(self.load)
            out["load"] = load
            out["deflection"] = load / k
            if self.carrier is not None:
                name, R = self.carrier
                vec = R * self._unit() * self.load / self.static_stiffness()
                out["clamped_to"] = name
                out["deflection_body_frame"] = [num(c) for c in vec]
        if self.massive:
            out["mass"] = num(self.mass())
        if self.tip_mass is not None:
            out["tip_mass"] = num(self.tip_mass)
        if self.beam is not None:
            b = {key: num(v) for key, v in self.beam.items()}
            EI = b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12
            rhoA = b["density"] * b["width"] * b["thickness"]
            out["beam_mass"] = rhoA * b["length"]
            out["internal_modes_hz"] = [(x / b["length"]) ** 2 * math.sqrt(EI / rhoA) / (2 * math.pi)
                                        for x in clamped_free_roots(12.0)]
        return out

    def info_notes(self, data):
        """A note when the static deflection exceeds :data:`PLAUSIBLE_DEFLECTION`: a stiffness set from an
        uncoupled frequency with less than the blade's load (``f_blade`` with its stage's mass, docs/blade.md)."""
        delta, load = data.get("deflection"), data.get("load")
        if delta is None or load is None or not abs(delta) > PLAUSIBLE_DEFLECTION:
            return []
        return [f"static deflection {100 * delta:.3g} cm under {load:.4g} N: more than the "
                f"{100 * PLAUSIBLE_DEFLECTION:g} cm of a real blade, which would need k >= "
                f"{abs(load) / PLAUSIBLE_DEFLECTION:.4g} N/m (this one {data['stiffness']:.4g}); a stiffness from an "
                f"uncoupled frequency is k = (2 pi f)^2 m with m the mass the blade holds (docs/blade.md)"]

    # -- modes ----------------------------------------------------------------
    def pole_arguments(self, s, stamp):
        return []

    def _beam_scale(self, sub):
        """``(numeric beam, omega per X^2 (rad/s), tip mass / beam mass)``."""
        b = {k: float(sp.sympify(v).xreplace(sub)) for k, v in self.beam.items()}
        scale = math.sqrt(b["youngs_modulus"] * b["thickness"] ** 2 / 12 / b["density"]) / b["length"] ** 2
        mu = 0.0
        if self.tip_mass is not None:
            mu = float(sp.sympify(self.tip_mass).xreplace(sub)) / (b["density"] * b["length"] * b["width"]
                                                                   * b["thickness"])
        return b, scale, mu

    def axis_poles(self, sub, w_lo, w_hi):
        """Poles (rad/s) on the imaginary axis of the blade's stamp entries.

        A massless blade's joint compliance ``C``: the clamped-free modes of a
        distributed blade.  A blade with mass: its accelerance has the modes of
        the beam floating in translation (``Sigma + 2 (M/m) X cosh X cos X = 0``)
        and its factored form the clamped-pinned ones (``Delta = 0``).
        """
        if self.beam is None:
            return []
        _b, scale, mu = self._beam_scale(sub)
        x_max = math.sqrt(w_hi / scale) * 1.01 + 1
        if not self.massive:
            roots = clamped_free_roots(x_max)
        else:
            roots = sorted(beam_roots(lambda x: (math.cosh(x) * math.sin(x) + math.sinh(x) * math.cos(x)
                                                 + 2 * mu * x * math.cosh(x) * math.cos(x)), x_max)
                           + beam_roots(lambda x: math.cosh(x) * math.sin(x) - math.sinh(x) * math.cos(x), x_max))
        return [x * x * scale for x in roots if w_lo < x * x * scale < w_hi]

    def mode_energy(self, sub, numeric_Y):
        """A blade with mass: its kinetic energy from the motion of its port and its tip's deflection ``delta``.

        ``F`` holds the forces on its port and on the ports it serves (the
        rows of its stamp); the energy is ``|s|^2 (m |x_h|^2 + u^H M_0 u)`` with
        ``u = (u_p, delta)`` along the axis and ``M_0`` the beam's static mass
        matrix ``[[m + M, 3m/8 + M], [3m/8 + M, 33m/140 + M]]`` (``m`` the beam,
        ``M`` the tip mass).  A massless blade has none.
        """
        if not self.massive:
            def nothing(s, F, y):
                return 0.0, {}
            return nothing
        mb = float(sp.sympify(self.beam_mass()).xreplace(sub))
        mt = float(sp.sympify(self.tip_mass).xreplace(sub)) if self.tip_mass is not None else 0.0
        n = np.array(numeric_values(self._unit(), sub))
        M0 = np.array([[mb + mt, 3 * mb / 8 + mt], [3 * mb / 8 + mt, 33 * mb / 140 + mt]])
        x_of = {}
        if self.beam is not None:
            _b, scale, _mu = self._beam_scale(sub)
            x_of["scale"] = scale

        def energy(s, F, y):
            Y = np.asarray(numeric_Y(s), dtype=complex)
            if len(F) != Y.shape[0]:
                return 0.0, {}
            x = (Y @ F) / s**2
            up, delta = n @ x[:3], -(n @ x[3:6])
            xh = x[:3] - up * n
            u = np.array([up, delta])
            E = abs(s) ** 2 * ((mb + mt) * float(np.sum(np.abs(xh) ** 2)) + float(np.real(np.conj(u) @ M0 @ u)))
            detail = {"delta": delta, "omega": abs(s)}
            if "scale" in x_of:
                detail["X"] = math.sqrt(abs(s) / x_of["scale"])
            return E, detail

        return energy

    def mode_label(self, detail, shape):
        """``"blade internal n (NAME)"``: a mode whose kinetic energy is mostly the beam's; ``"blade tip (NAME)"``
        for a tip mass on a massless blade.

        ``n`` is one more than the number of clamped-pinned roots (``Delta = 0``:
        ``lambda L = 3.927, 7.069, ...``) below the mode's ``lambda L``: the
        ``n``-th internal mode of a beam whose tip is held by anything between
        nothing and a pin lies below the ``n``-th of them (a tip held harder
        raises it towards the pinned beam's).
        """
        X = detail.get("X")
        if X is None:
            return f"blade tip ({self.name})", "blade", None
        pinned = beam_roots(lambda x: math.cosh(x) * math.sin(x) - math.sinh(x) * math.cos(x), X)
        n = 1 + len(pinned)
        return f"blade internal {n} ({self.name})", "blade", n

    # -- stamp ----------------------------------------------------------------
    def _unit(self):
        """The axis as a unit vector (GRF)."""
        e = self.axis
        norm2 = sp.nsimplify(sum(c * c for c in e)) if all(c.is_number for c in e) else sum(c * c for c in e)
        return e if norm2 == 1 else e / sp.sqrt(norm2)

    def _directions(self):
        """``V``: the axis once per carried port (the tip's one deflection moves them all alike)."""
        e = self._unit() if self.massive else self.axis
        return sp.Matrix.vstack(*([e] * len(self.carries)))

    def _two_port(self, s):
        """``(D', D'^{-1})`` of the blade in ``(u_p, delta)`` (N/m, m/N; :func:`~e2esus.elements.cantilever.two_port`)."""
        if self.beam is not None:
            tp = two_port(s, *(self.beam[k] for k in _BEAM), loss_angle=self._phi(s),
                          tip_mass=self.tip_mass if self.tip_mass is not None else 0)
            return tp["D"], tp["inv"]
        k = self.stiffness * (1 + sp.I * self._phi(s)) if not self.loss.is_zero else self.stiffness
        Ms2 = self.tip_mass * s**2
        return (Ms2, Ms2, k + Ms2), ((k + Ms2) / (Ms2 * k), -1 / k, 1 / k)

    def stamp(self, s):
        if self.massive:
            return self._massive_stamp(s)
        e = self.axis
        block = self.compliance(s) * (e * e.T)
        n = len(self.carries)
        C = sp.zeros(3 * n, 3 * n)
        for i in range(n):
            for k in range(n):
                C[3 * i:3 * i + 3, 3 * k:3 * k + 3] = block
        V = self._directions()
        K = sp.Matrix([[1 / self.compliance(s)]]) if self.beam is not None else \
            sp.Matrix([[self.stiffness * (1 + sp.I * self._phi(s)) if not self.loss.is_zero else self.stiffness]])
        jc = JointCompliance(self.carries, C, V=V, K=K, Gc=self.coupling)
        return Stamp(Y=sp.zeros(0, 0), B=sp.zeros(0, 0), joint_compliance=jc)

    def _massive_stamp(self, s):
        r"""A blade with mass: its port ``body`` and the served ports' rows (``docs/blade.md``).

        In ``(u_p, delta)`` (the body point's motion along the unit axis
        ``n`` and the tip's deflection) the blade is the two-port ``D'``;
        the port's force is the force on the blade beyond the tip loads the
        served joints already pass to the body.  Rows: the port
        ``a = (1 - n n^T) F / m_tot + s^2 D'^{-1}_{pp} n n^T F - ...``, the
        served ports, like an accelerance, minus the tip's relative motion.
        """
        n = self._unit()
        P = n * n.T
        D, inv = self._two_port(s)
        mtot = self.mass()
        nc = len(self.carries)
        rows = 3 * (1 + nc)
        Y = sp.zeros(rows, rows)
        Y[:3, :3] = (sp.eye(3) - P) / mtot + s**2 * inv[0] * P
        for k in range(nc):
            r = 3 + 3 * k
            Y[:3, r:r + 3] = -s**2 * inv[1] * P
            Y[r:r + 3, :3] = -s**2 * inv[1] * P
            for j in range(nc):
                c = 3 + 3 * j
                Y[r:r + 3, c:c + 3] = s**2 * inv[2] * P
        # factored: coordinates (a_x, a_y, a_z of the port, lam = s^2 delta); mass D'/s^2 along n
        G = sp.zeros(rows, 4)
        G[:3, :3] = sp.eye(3)
        for k in range(nc):
            G[3 + 3 * k:6 + 3 * k, 3] = -n
        Mq = sp.zeros(4, 4)
        Mq[:3, :3] = mtot * (sp.eye(3) - P) + D[0] / s**2 * P
        Mq[:3, 3] = D[1] / s**2 * n
        Mq[3, :3] = D[1] / s**2 * n.T
        Mq[3, 3] = D[2] / s**2
        # the output NAME.deflection (m): the tip's motion relative to its clamp, where that is the blade's
        # own (no static load across the axis; otherwise the carrier adds C G_c^T omega to the served rows)
        exact = self.coupling is None or sp.Matrix(self.coupling).is_zero_matrix
        outputs, extras = {}, []
        if exact:
            outputs[f"{self.name}.deflection"] = sp.Matrix([[0, 0, 0, 1 / s**2]])
            force_row = sp.Matrix.hstack(inv[1] * n.T, *([-inv[2] * n.T] * nc))
            extras.append(ExtraOutput("deflection", force_row, sp.zeros(1, 0), "m"))
        lr = LowRank(G=G, M=Mq, Bq=sp.zeros(4, 0), names=("ax", "ay", "az", "deflection"), outputs=outputs)
        # the carrier turns the axis: the rotation coupling and the stiffness with the root held (D'_dd)
        jc = JointCompliance(self.carries, None, V=self._directions(), K=sp.Matrix([[D[2]]]), Gc=self.coupling)
        return Stamp(Y=Y, B=sp.zeros(rows, 0), extra_outputs=extras, low_rank=lr, joint_compliance=jc,
                     served=self.carries)


register(Blade)

