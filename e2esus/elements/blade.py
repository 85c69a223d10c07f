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
is (``lambda^4 = -s^2 rho A / (E I (1 + i phi))``, ``I = w t^3/12``,
``A = w t``)

.. math::

    C(s) = \frac{\sin\lambda L\cosh\lambda L - \cos\lambda L\sinh\lambda L}
                {E I (1+i\phi)\,\lambda^3\,(1 + \cos\lambda L\cosh\lambda L)} ,

even in ``lambda -> i lambda`` (a function of ``lambda^4`` only, so the
branch of the fourth root does not matter).  Its static limit is
``L^3/(3 E I)`` (stiffness ``3 E I / L^3``) and its poles are the
clamped-free modes ``1 + cos(lambda L) cosh(lambda L) = 0``
(``lambda L = 1.8751, 4.6941, ...``).  The beam's own momentum acts on the
tip load but is not passed to the body: the root reaction is taken equal
to the tip load.  That is exact for the tip motion and neglects, in the
body's equations, the blade's inertial force (its mass over the body's
times ``(omega/omega_blade)^2``); ``docs/blade.md`` discusses it.

Model file::

    [[elements]]
    name = "blade_left"
    type = "blade"
    carries = ["wire1.top", "wire2.top"]   # the wire ends the tip holds
    stiffness = "k_blade"                  # N/m, or the beam keys
    loss_angle = "phi_blade"               # optional; or material = "maraging_steel"
    thickness = 4.3e-3                     # optional with a material: its thermoelastic loss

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

import sympy as sp

from ..loss import Loss
from .base import Element, JointCompliance, Stamp, register, rotation_coupling
from .mass import XYZ
from .table import LOSS_KEYS, Key

__all__ = ["Blade", "cantilever_receptance"]

_BEAM = ("length", "width", "thickness", "youngs_modulus", "density")


def cantilever_receptance(s, length, width, thickness, youngs_modulus, density, loss_angle=0):
    """Tip receptance (m/N) of a clamped-free uniform Euler-Bernoulli beam under a tip force.

    Parameters
    ----------
    s : sympy expression
        Laplace variable, rad/s.
    length, width, thickness : sympy expressions
        Beam dimensions, m (bending across the thickness).
    youngs_modulus : sympy expression
        Pa.
    density : sympy expression
        kg/m^3.
    loss_angle : sympy expression
        Structural loss angle (rad): modulus ``E (1 + i phi)``.

    Returns
    -------
    sympy expression
        ``C(s)``, written with hyperbolic functions only
        (``sin x = -i sinh(i x)``, ``cos x = cosh(i x)``).
    """
    L, w, t = (sp.sympify(v) for v in (length, width, thickness))
    EI = sp.sympify(youngs_modulus) * (1 + sp.I * sp.sympify(loss_angle)) * w * t**3 / 12
    rhoA = sp.sympify(density) * w * t
    lam = sp.sqrt(sp.sqrt(-s**2 * rhoA / EI))
    a, b = lam * L, sp.I * lam * L
    num = -sp.I * sp.sinh(b) * sp.cosh(a) - sp.cosh(b) * sp.sinh(a)
    return num / (EI * lam**3 * (1 + sp.cosh(b) * sp.cosh(a)))


def clamped_free_roots(x_max):
    """Roots ``x_n`` of ``1 + cos x cosh x = 0`` below ``x_max`` (one in every ``((n-1) pi, n pi)``)."""
    from scipy.optimize import brentq

    def f(x):
        return 1.0 + math.cos(x) * math.cosh(x)

    out, n = [], 1
    while (n - 1) * math.pi < x_max:
        a, b = (n - 1) * math.pi, n * math.pi
        # 1 + cos x cosh x changes sign once in every interval; scale to keep it finite
        x = brentq(lambda x: f(x) / math.cosh(x), a, b, xtol=1e-15, rtol=1e-15)
        if x < x_max:
            out.append(x)
        n += 1
    return out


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
        Key("carries", "", "wire ends the tip holds, e.g. [\"wire1.top\", \"wire2.top\"]", required=True),
        Key("stiffness", "N/m", "tip stiffness k of a massless blade", sign=">0"),
        Key("loss_angle", "rad", "loss angle phi: stiffness k (1 + i phi) on the imaginary axis; a number or an "
            "expression of the parameters and of f (Hz); default the material's loss", default=0, sign=">=0"),
        Key("axis", "", "unit vector [x, y, z] (GRF) of the tip's motion (default the vertical [0, 0, 1])"),
        Key("length", "m", "length of a distributed blade (Euler-Bernoulli beam)", sign=">0"),
        Key("width", "m", "width of a distributed blade", sign=">0"),
        Key("thickness", "m", "thickness of a distributed blade (with stiffness: of a massless blade, for its "
            "material's thermoelastic and surface loss)", sign=">0"),
        Key("youngs_modulus", "Pa", "Young's modulus of a distributed blade", sign=">0"),
        Key("density", "kg/m^3", "density of a distributed blade", sign=">0"),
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
        return cls(name, ports, stiffness=ctx.value(table, "stiffness") if "stiffness" in table else None,
                   loss_angle=loss, axis=axis, beam=beam)

    def __init__(self, name, carries, stiffness=None, loss_angle=0, axis=None, beam=None):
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

    def symbols(self):
        exprs = [*self.axis]
        exprs += [self.stiffness] if self.stiffness is not None else list(self.beam.values())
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

    def mass(self):
        if self.beam is None:
            return sp.Integer(0)
        b = self.beam
        return b["density"] * b["length"] * b["width"] * b["thickness"]

    def static_stiffness(self):
        """Static tip stiffness (N/m): ``k``, or ``3 E I / L^3`` for a distributed blade."""
        if self.beam is None:
            return self.stiffness
        b = self.beam
        return 3 * b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12 / b["length"] ** 3

    def compliance(self, s):
        """Tip compliance ``C(s)`` along the axis, m/N."""
        if self.beam is None:
            return 1 / (self.stiffness * (1 + sp.I * self._phi(s))) if not self.loss.is_zero else 1 / self.stiffness
        return cantilever_receptance(s, *(self.beam[k] for k in _BEAM), loss_angle=self._phi(s))

    # -- statics ------------------------------------------------------------
    def statics_rows(self, g, loads):
        return []                # no balance of its own: it passes the wires' loads to its body

    def statics_compliance(self):
        """Its static compliance ``1/k`` (or ``L^3/(3 E I)``) along the axis, for the load sharing."""
        return self.carries, self.axis, 1 / self.static_stiffness()

    def with_statics(self, loads, declare):
        """A copy holding its static load (N along the axis) as the declared Symbol ``NAME_load``, and the
        static force on its tip at every carried port (they turn with the body it is clamped to)."""
        total = sp.zeros(3, 1)
        forces = []
        for e, p in self.carries:
            f = sp.zeros(3, 1)
            for _pos, force in loads.get(f"{e}.{p}", ()):
                f += force
            forces.append(f)
            total += f
        # the tip turns with the body the blade is clamped to: its rotation coupling (N), one Symbol per component
        Gc = rotation_coupling(self._directions(), forces)
        coupling = sp.Matrix([0 if Gc[i, 0] == 0 else declare(f"{self.name}_G{'xyz'[i]}", Gc[i, 0]) for i in range(3)])
        return self.replace(load=declare(f"{self.name}_load", (self.axis.T * total)[0]), coupling=coupling)

    def info(self, num):
        k = num(self.static_stiffness())
        out = {"carries": [f"{e}.{p}" for e, p in self.carries], "stiffness": k, "axis": [num(c) for c in self.axis]}
        out.update(self.loss.describe(num))
        if self.load is not None:
            load = num(self.load)
            out["load"] = load
            out["deflection"] = load / k
        if self.beam is not None:
            b = {key: num(v) for key, v in self.beam.items()}
            EI = b["youngs_modulus"] * b["width"] * b["thickness"] ** 3 / 12
            rhoA = b["density"] * b["width"] * b["thickness"]
            out["mass"] = rhoA * b["length"]
            out["internal_modes_hz"] = [(x / b["length"]) ** 2 * math.sqrt(EI / rhoA) / (2 * math.pi)
                                        for x in clamped_free_roots(12.0)]
        return out

    # -- modes ----------------------------------------------------------------
    def pole_arguments(self, s, stamp):
        return []

    def axis_poles(self, sub, w_lo, w_hi):
        """Poles (rad/s) of the compliance on the imaginary axis: the clamped-free modes of a distributed blade."""
        if self.beam is None:
            return []
        b = {k: float(sp.sympify(v).xreplace(sub)) for k, v in self.beam.items()}
        scale = math.sqrt(b["youngs_modulus"] * b["thickness"] ** 2 / 12 / b["density"]) / b["length"] ** 2
        roots = clamped_free_roots(math.sqrt(w_hi / scale) * 1.01 + 1)
        return [x * x * scale for x in roots if w_lo < x * x * scale < w_hi]

    def mode_energy(self, sub, numeric_Y):
        def energy(s, F, y):
            return 0.0, {}
        return energy

    def mode_label(self, detail, shape):
        return f"blade ({self.name})", "blade", None

    # -- stamp ----------------------------------------------------------------
    def _directions(self):
        """``V``: the axis once per carried port (the tip's one deflection moves them all alike)."""
        return sp.Matrix.vstack(*([self.axis] * len(self.carries)))

    def stamp(self, s):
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


register(Blade)

