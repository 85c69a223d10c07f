r"""Stiff wire: tension plus bending stiffness, internal (loss-angle) damping.

This completes the wire of the note's section III A: the Green's function
of eq. (42) with the shear-force conditions (43)-(44) (case 2) and a
frequency-independent loss angle through a complex Young's modulus (case 5).
The full derivation, with the checks, is in ``docs/stiff_wire.md``; the
results are summarised here.

Equation of motion
------------------
The wire lies along ``z`` from its top ``z = 0`` to its bottom ``z = l``,
with tension ``T`` (N), linear density ``rho`` (kg/m), viscous damping
``gamma`` (kg m^-1 s^-1) and bending stiffness ``EI`` (N m^2; Young's modulus
``E`` in Pa times the second moment of area ``I = pi r^4/4`` in m^4):

.. math::  \rho\,\ddot u + \gamma\,\dot u - T u'' + EI\,u'''' = 0 .

(The note's eq. (42) prints ``EI/T`` in front of ``u''''`` once divided by
``rho``; the dimensions require ``EI/rho``.)  The transverse force that the
part below ``z`` exerts on the part above is ``V = T u' - EI u'''``, so with
the shear operator ``Q(u) = EI u''' - T u'`` the forces acting *on* the wire
at its ends are (eqs. 43-44)

.. math::  g = Q(u)(0),\qquad r = -Q(u)(l) ,

which reduce to the ideal string's ``-T u'(0) = g`` and ``T u'(l) = r``.  A
fourth-order equation needs a second condition per end: **clamped** ends
(``u' = 0``, the default: the wire leaves its clamps along ``z``) or
**pinned** ends (``u'' = 0``, no bending moment).

Roots
-----
In the Laplace domain ``U = e^{\lambda z}`` solves the equation when

.. math::  EI\,\lambda^4 - T\lambda^2 + P = 0,\qquad P = \rho s^2 + \gamma s .

With ``Delta = sqrt(T^2 - 4 EI P)`` (principal root, so ``Re Delta >= 0``)
the two roots in ``lambda^2`` are, written without cancellation,

.. math::

    \lambda_1^2 = \frac{T + \Delta}{2 EI},\qquad
    \lambda_2^2 = \frac{T - \Delta}{2 EI} = \frac{2P}{T + \Delta} .

On ``s = i omega`` (``gamma = 0``) ``lambda_1`` is real, of order ``1/d``
with the flexural length ``d = sqrt(EI/T)``: it describes the boundary
layers at the clamps; ``lambda_2`` is imaginary and tends to the string's
``s' = s sqrt(rho/T)`` as ``EI -> 0``.

End compliances
---------------
Splitting the load into its even (``g = r``) and odd (``g = -r``) parts
about the midpoint (half-length ``h = l/2``) gives for **clamped** ends

.. math::

    C_{even} = \frac{1}{\Delta}\Big[\frac{\coth\lambda_2 h}{\lambda_2}
               - \frac{\coth\lambda_1 h}{\lambda_1}\Big],\qquad
    C_{odd} = \frac{1}{\Delta}\Big[\frac{\tanh\lambda_2 h}{\lambda_2}
               - \frac{\tanh\lambda_1 h}{\lambda_1}\Big],

and with ``C_same = (C_even + C_odd)/2``, ``C_cross = (C_even - C_odd)/2``
and ``coth x + tanh x = 2 coth 2x``, ``coth x - tanh x = 2 csch 2x``:

.. math::

    C_{same} = \frac{1}{\Delta}\Big[\frac{\coth\lambda_2 l}{\lambda_2}
               - \frac{\coth\lambda_1 l}{\lambda_1}\Big],\qquad
    C_{cross} = \frac{1}{\Delta}\Big[\frac{\operatorname{csch}\lambda_2 l}{\lambda_2}
               - \frac{\operatorname{csch}\lambda_1 l}{\lambda_1}\Big]

(m/N): the difference of two "strings" of wavenumbers ``lambda_2`` and
``lambda_1``.  For **pinned** ends (using ``EI lambda^2 - T = -P/lambda^2``)

.. math::

    C_{even} = \frac{\Delta}{P\,X_e},\quad
    X_e = EI\Big[\lambda_1^2\frac{\tanh\lambda_2 h}{\lambda_2}
                 - \lambda_2^2\frac{\tanh\lambda_1 h}{\lambda_1}\Big],

and ``C_odd`` the same with ``coth`` in place of ``tanh``.  Every term is
even in each ``lambda`` (the branch of the square roots is irrelevant) and
invariant under ``lambda_1 <-> lambda_2`` with ``Delta -> -Delta``; as
``EI -> 0`` both reduce to the string's ``coth(s'l)/(T s')`` and
``csch(s'l)/(T s')``.

Conditioning.  The ``lambda_1`` functions are evaluated through
``e = exp(-lambda_1 l)``, ``|e| <= 1`` (``Re lambda_1 > 0`` on the principal
branch since ``Re(T + Delta) >= T``):
``coth(lambda_1 l) = (1 + e^2)/(1 - e^2)``, ``csch(lambda_1 l) = 2e/(1 - e^2)``,
``tanh(lambda_1 h) = (1 - e)/(1 + e)``.  Nothing grows like ``e^{lambda_1 l}``,
so the compliances stay accurate for any ``l/d`` (a plain ``e^{lambda z}``
basis overflows in double precision at ``lambda_1 l ~ 700``, i.e.
``l/d ~ 700``); the ``lambda_2`` functions are ordinary ``coth``/``csch``
whose poles (the free-free modes) the mode finder locates.  ``Delta = 0``
(``lambda_1 = lambda_2``, a removable singularity) happens only at
``P = T^2/(4 EI)``, far out on the real ``s`` axis.

Internal damping
----------------
A frequency-independent loss angle ``phi`` is the complex modulus
``E -> E (1 + i phi)`` in ``EI``.  This is the structural-damping model of
suspension design: it is meant for ``s = i omega`` with ``omega > 0`` and is
**not causal** off the imaginary axis (a constant ``i phi`` is not the
boundary value of a function analytic in the right half-plane; the poles
with ``Im s > 0`` are the physical ones, with ``Q = 1/phi_mode``).  For
Laplace-domain work keep the viscous ``gamma_over_rho``, which is causal.

The loss angle may also depend on the frequency: an expression of ``f`` (Hz)
given as ``loss_angle``, or a ``material``'s loss, ``phi_0 (1 + 8 d_s/d)``
(surface loss of a round wire in bending) plus the thermoelastic
``Delta omega tau/(1 + omega^2 tau^2)`` with the wire's static stress
``T/(pi r^2)`` in ``Delta`` (:mod:`e2esus.loss`, ``docs/thermal_noise.md``).
``E I`` then becomes ``E (1 + i phi(s)) I`` with ``phi`` written in ``s``.
:func:`axial_compliances` gives the longitudinal compliances with the same
complex modulus in the axial stiffness ``EA``.

Bundles
-------
``count`` identical wires in parallel multiply ``T``, ``rho``, ``gamma`` and
``EI`` by ``count``: ``lambda_1``, ``lambda_2`` are unchanged and the
compliances are divided by ``count``.

Wires made of segments
----------------------
:class:`SegmentedStiffWire` is a clamped stiff wire made of uniform
segments (:class:`Segment`: its own length, section and loss angle; one
tension): thick-ended and tapered fibres.  Each segment keeps the exact
solution above; the segments join by continuity of displacement, slope,
moment and shear, and the chain is evaluated through the normalised second
compound of the transfer matrices (:mod:`e2esus.elements.segments`), bounded
for any ``l/d``.  Model files give ``segments = [...]`` or the tapered-fibre
keys (:data:`TAPER_KEYS`).

The derivation and its checks: :doc:`/stiff_wire` (``docs/stiff_wire.md``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import sympy as sp

from ..loss import Loss
from . import segments as seg
from .base import Stamp, numeric_values
from .table import Key
from .wire import Wire, string_compliances

__all__ = ["StiffWire", "SegmentedStiffWire", "Segment", "SEGMENT_KEYS", "TAPER_KEYS", "complex_modulus",
           "axial_compliances", "END_CONDITIONS"]

#: the two end conditions, applied at both ends
END_CONDITIONS = ("clamped", "pinned")


def complex_modulus(youngs_modulus, loss_angle):
    """Complex Young's modulus ``E (1 + i phi)`` (Pa) of a structural loss angle ``phi`` (rad).

    Valid on ``s = i omega``, ``omega > 0`` (see the module notes: not causal).
    """
    return sp.sympify(youngs_modulus) * (1 + sp.I * sp.sympify(loss_angle))


def axial_compliances(s, axial_stiffness, linear_density, length, loss_angle=0, gamma_over_rho=0):
    """Longitudinal end compliances ``(C_same, C_cross)`` (m/N) of a rod with internal damping.

    The rod obeys ``rho u_tt + gamma u_t - EA (1 + i phi) u'' = 0``; it is the
    ideal string with ``T`` replaced by the complex axial stiffness:
    ``C_same = coth(k l)/(EA_c k)``, ``C_cross = csch(k l)/(EA_c k)``,
    ``k^2 = rho (s^2 + (gamma/rho) s)/EA_c``, ``EA_c = EA (1 + i phi)``.

    Parameters
    ----------
    s : sympy expression
        Laplace variable, rad/s.
    axial_stiffness : sympy expression
        ``E A`` in N (real).
    linear_density : sympy expression
        kg/m.
    length : sympy expression
        m.
    loss_angle : sympy expression
        Structural loss angle ``phi`` (rad, dimensionless).
    gamma_over_rho : sympy expression
        Viscous damping rate, 1/s.
    """
    ea = sp.sympify(axial_stiffness) * (1 + sp.I * sp.sympify(loss_angle))
    return string_compliances(s, ea, linear_density, gamma_over_rho, length)


#: keys of one table of a stiff wire's ``segments`` list
SEGMENT_KEYS = (
    Key("length", "m", "length", required=True, sign=">0"),
    Key("radius", "m", "radius", sign=">0"),
    Key("diameter", "m", "diameter", sign=">0"),
    Key("linear_density", "kg/m", "linear density", sign=">0"),
    Key("density", "kg/m^3", "density", sign=">0"),
    Key("second_moment", "m^4", "second moment of area", sign=">0"),
    Key("youngs_modulus", "Pa", "Young's modulus", sign=">0"),
    Key("material", "-", "material (shipped or [materials.NAME])"),
    Key("loss_angle", "rad", "loss angle of the bending stiffness (a number or an expression of the parameters "
        "and of f in Hz)", default=0, sign=">=0"),
)

#: the tapered-fibre shorthand of a stiff wire (``radius`` is the thin middle's)
TAPER_KEYS = (
    Key("end_radius", "m", "radius of the thick end pieces (tapered fibre; the wire's radius is the middle's)",
        sign=">0"),
    Key("end_length", "m", "length of the thick end pieces (tapered fibre)", sign=">0"),
    Key("taper_length", "m", "length of the linear tapers between the ends and the middle (tapered fibre)",
        default=0, sign=">=0"),
    Key("taper_segments", "", "uniform segments per taper (piecewise-constant approximation at the midpoint "
        "radii; tapered fibre)", default=1),
    Key("bottom_end_radius", "m", "radius of the bottom end piece (tapered fibre; default end_radius)", sign=">0"),
    Key("bottom_end_length", "m", "length of the bottom end piece (tapered fibre; default end_length)", sign=">0"),
    Key("bottom_taper_length", "m", "length of the bottom taper (tapered fibre; default taper_length)",
        sign=">=0"),
)


@dataclasses.dataclass(frozen=True)
class Segment:
    """One uniform piece of a stiff wire made of segments (one wire of a bundle).

    Attributes
    ----------
    length : sympy.Expr
        m.
    linear_density : sympy.Expr
        kg/m.
    youngs_modulus : sympy.Expr
        Pa (the real part of the complex modulus).
    second_moment : sympy.Expr
        m^4.
    loss : Loss
        Loss of the bending stiffness: ``EI = E (1 + i phi(s)) I``.
    radius : sympy.Expr or None
        m, when known (the static stress ``T/(pi r^2)`` of the thermoelastic loss).
    """

    length: sp.Expr
    linear_density: sp.Expr
    youngs_modulus: sp.Expr
    second_moment: sp.Expr
    loss: Loss = Loss()
    radius: sp.Expr | None = None

    def symbols(self):
        """Parameter Symbols of the segment."""
        out = set(self.loss.free_symbols())
        for e in (self.length, self.linear_density, self.youngs_modulus, self.second_moment, self.radius):
            if e is not None:
                out |= sp.sympify(e).free_symbols
        return out

    def stress(self, tension):
        """Static stress ``T/(pi r^2)`` (Pa) of one wire (0 if the radius is not known)."""
        if self.radius is None or tension is None:
            return sp.Integer(0)
        return tension / (sp.pi * self.radius**2)

    def bending_stiffness(self, tension, s=None, lossy=True):
        """``E I`` (N m^2) of one wire; complex ``E (1 + i phi(s)) I`` if ``lossy`` (``s`` in rad/s)."""
        EI = self.youngs_modulus * self.second_moment
        if not lossy or self.loss.is_zero:
            return EI
        phi = self.loss.angle(sp.I if s is None else s, self.stress(tension))
        return EI * (1 + sp.I * phi)


class StiffWire(Wire):
    """A tensioned wire with bending stiffness and a loss angle (one polarisation).

    Parameters
    ----------
    name : str
        Element name.
    length : sympy expression
        Length ``l`` in m.
    linear_density : sympy expression
        Mass per unit length ``rho`` of one wire, kg/m.
    youngs_modulus : sympy expression
        Young's modulus ``E`` in Pa (real part of the complex modulus).
    second_moment : sympy expression
        Second moment of area ``I`` of the cross-section, m^4
        (``pi r^4/4`` for a round wire of radius ``r``).
    loss_angle : sympy expression
        Structural loss angle ``phi`` of the material (dimensionless); the
        bending stiffness is ``E (1 + i phi) I``.
    gamma_over_rho : sympy expression
        Viscous damping rate ``gamma/rho``, 1/s.
    tension : sympy expression, optional
        Tension of one wire in N (``None``: weight hanging below, see
        :mod:`e2esus.model`).
    count : int
        Number of identical wires in parallel.
    ends : {"clamped", "pinned"}
        Second boundary condition at both ends: zero slope or zero moment.

    Notes
    -----
    Ports ``top`` (z = 0) and ``bottom`` (z = l), as for :class:`Wire`.
    """

    own_keys = (
        Key("ends", "-", 'boundary condition at both ends: "clamped" (zero slope) or "pinned" (zero moment)',
            default="clamped"),
        Key("youngs_modulus", "Pa", "Young's modulus", sign=">0"),
        Key("second_moment", "m^4", "second moment of area", sign=">0"),
        Key("loss_angle", "rad", "loss angle of the bending stiffness: a number or an expression of the "
            "parameters and of f (Hz); default the material's loss (bulk, surface and thermoelastic)",
            default=0, sign=">=0"),
        Key("segments", "-", "the wire as a list of uniform segments, top first: tables of length (m), radius "
            "or diameter (m) or linear_density (kg/m) with second_moment (m^4), and optionally material, "
            "density (kg/m^3), youngs_modulus (Pa), loss_angle (rad); the wire's own values are their defaults"),
        *TAPER_KEYS,
    )
    own_keys_note = "(the ideal string has no bending stiffness)"

    @classmethod
    def reads_own_section(cls, table):
        return SegmentedStiffWire.is_segmented(table)

    @classmethod
    def from_wire_table(cls, ctx, name, table, common):
        if SegmentedStiffWire.is_segmented(table):
            return SegmentedStiffWire.from_wire_table(ctx, name, table, common)
        radius = common.pop("radius")
        material = common.pop("material")
        ends = ctx.choice(table, "ends", END_CONDITIONS, "clamped")
        if "youngs_modulus" not in table and material is None:
            raise ctx.err("youngs_modulus", 'missing required key for transverse = "stiff" (Pa), or give a material')
        E = ctx.material_value(table, "youngs_modulus", material)
        if "second_moment" in table:
            inertia = ctx.value(table, "second_moment")
        elif radius is not None:
            inertia = sp.pi * radius**4 / 4
        else:
            raise ctx.err("second_moment",
                          "give second_moment (m^4) or radius/diameter for the bending stiffness of a stiff wire")
        loss = ctx.loss(table, material, "round" if radius is not None else None,
                        None if radius is None else 2 * radius)
        return cls(name, youngs_modulus=E, second_moment=inertia, loss_angle=loss, ends=ends, radius=radius,
                   **common)

    def info(self, num):
        out = super().info(num)
        out.update({
            "ends": self.ends,
            "youngs_modulus": num(self.youngs_modulus),
            "second_moment": num(self.second_moment),
            "flexural_length": num(self.flexural_length()),
            **self.flexure_info(num),
            "violin_estimate_hz": [num(self.violin_frequency(n)) for n in (1, 2, 3)],
            "violin_loss_estimate": [num(self.violin_loss_angle(n)) for n in (1, 2, 3)],
        })
        out.update(self.loss.describe(num, self.stress()))
        return out

    def __init__(self, name, length, linear_density, youngs_modulus, second_moment, loss_angle=0,
                 gamma_over_rho=0, tension=None, count=1, ends="clamped", radius=None, temperature=None):
        super().__init__(name, length, linear_density, gamma_over_rho, tension=tension, count=count,
                         temperature=temperature)
        if ends not in END_CONDITIONS:
            raise ValueError(f"ends must be one of {', '.join(END_CONDITIONS)}, got {ends!r}")
        self.ends = ends
        self.youngs_modulus = sp.sympify(youngs_modulus)
        self.second_moment = sp.sympify(second_moment)
        self.radius = None if radius is None else sp.sympify(radius)
        #: the loss of the bending stiffness (:class:`~e2esus.loss.Loss`)
        self.loss = Loss.of(loss_angle)

    @property
    def loss_angle(self):
        """The structural (or user-given) part of the loss angle, rad; see :attr:`loss` for the rest."""
        return self.loss.structural

    def damping_symbols(self):
        return super().damping_symbols() | self.loss.damping_symbols()

    def dissipative(self):
        return super().dissipative() or not self.loss.is_zero

    def with_loss_scale(self, scale):
        return self.replace(gamma_over_rho=self.gamma_over_rho * scale, loss=self.loss.scaled(scale))

    def loss_temperature(self):
        own = self.loss.loss_temperature()
        return own if own is not None else self.temperature

    def symbols(self):
        syms = super().symbols() | self.loss.free_symbols()
        for e in (self.youngs_modulus, self.second_moment, self.radius):
            if e is not None:
                syms |= e.free_symbols
        return syms

    # -- derived quantities ----------------------------------------------
    def stress(self):
        """Static stress ``T/(pi r^2)`` (Pa) along one wire (0 if the radius is not known)."""
        if self.radius is None or self.tension is None:
            return sp.Integer(0)
        return self.tension / (sp.pi * self.radius**2)

    def bending_stiffness(self, lossy=True, s=None):
        """Bending stiffness ``E I`` of one wire (N m^2); complex ``E (1 + i phi(s)) I`` if ``lossy``.

        ``s`` (rad/s) is needed when the loss depends on the frequency.
        """
        if not lossy or self.loss.is_zero:
            return self.youngs_modulus * self.second_moment
        if s is None:
            s = sp.I       # a constant loss does not depend on it; the structural estimate otherwise
        phi = self.loss.angle(s, self.stress())
        return self.youngs_modulus * (1 + sp.I * phi) * self.second_moment

    def flexural_length(self):
        """Flexural length ``d = sqrt(E I / T)`` in m (real modulus)."""
        self._need_tension()
        return sp.sqrt(self.bending_stiffness(lossy=False) / self.tension)

    def violin_frequency(self, n=1):
        """Estimated n-th violin frequency (Hz) of the wire with both ends held fixed.

        Clamped ends: González and Saulson's expansion
        ``f_n = (n a/2l) [1 + 2d/l + (4 + n^2 pi^2/2)(d/l)^2]``, error
        ``O((d/l)^3)``; pinned ends: the exact
        ``f_n = (n a/2l) sqrt(1 + (n pi d/l)^2)``.
        """
        f0 = n * self.wave_speed() / (2 * self.length)
        x = self.flexural_length() / self.length
        if self.ends == "pinned":
            return f0 * sp.sqrt(1 + (n * sp.pi * x) ** 2)
        return f0 * (1 + 2 * x + (4 + n**2 * sp.pi**2 / 2) * x**2)

    def flexure_points(self, num):
        """Heights (m) of the bending points from the top and bottom attachments (real modulus).

        Clamped ends: the exact static ``d tanh(l/(2d))`` at each end
        (:func:`segments.flexure_points`); pinned ends bend at the pins (0).

        Parameters
        ----------
        num : callable
            Evaluates an expression of the parameters to a float.
        """
        if self.ends == "pinned":
            return 0.0, 0.0
        self._need_tension()
        return seg.flexure_points(num(self.tension), [num(self.bending_stiffness(lossy=False))], [num(self.length)])

    def flexure_info(self, num):
        """``e2esus info``'s flexure points (m): from the top, from the bottom, and the length between them."""
        top, bottom = self.flexure_points(num)
        return {"flexure_point_top": top, "flexure_point_bottom": bottom,
                "length_between_flexure_points": num(self.length) - top - bottom}

    def violin_loss_angle(self, n=1):
        """Estimated loss angle of the n-th violin mode (clamped ends, González-Saulson).

        ``phi_n = phi (2d/l)(1 + n^2 pi^2 d/(2l))``: the material loss diluted
        by the ratio of bending to total elastic energy.
        """
        x = self.flexural_length() / self.length
        phi = sp.re(self.loss.angle(sp.I * 2 * sp.pi * self.violin_frequency(n), self.stress()))
        if self.ends == "pinned":
            return phi * (n * sp.pi * x) ** 2 / (1 + (n * sp.pi * x) ** 2)
        return phi * 2 * x * (1 + n**2 * sp.pi**2 * x / 2)

    # -- Green's function -------------------------------------------------
    def roots(self, s):
        """``(Delta, lambda_1, lambda_2)`` of one wire at ``s`` (N, 1/m, 1/m); see the module notes."""
        self._need_tension()
        T = self.tension
        EI = self.bending_stiffness(s=s)
        P = self.rho * (s**2 + self.gamma_over_rho * s)
        delta = sp.sqrt(T**2 - 4 * EI * P)
        lam1 = sp.sqrt((T + delta) / (2 * EI))
        lam2 = sp.sqrt(2 * P / (T + delta))
        return delta, lam1, lam2

    def even_odd_compliances(self, s):
        """``(C_even, C_odd)`` in m/N of the bundle: end displacement per end force
        for symmetric (``g = r``) and antisymmetric (``g = -r``) loading."""
        delta, l1, l2 = self.roots(s)
        h = self.length / 2
        e = sp.exp(-l1 * self.length)
        t1 = (1 - e) / (1 + e)               # tanh(lambda_1 h), bounded
        if self.ends == "clamped":
            ce = (sp.coth(l2 * h) / l2 - 1 / (t1 * l1)) / delta
            co = (sp.tanh(l2 * h) / l2 - t1 / l1) / delta
        else:
            EI = self.bending_stiffness(s=s)
            P = self.rho * (s**2 + self.gamma_over_rho * s)
            xe = EI * (l1**2 * sp.tanh(l2 * h) / l2 - l2**2 * t1 / l1)
            xo = EI * (l1**2 * sp.coth(l2 * h) / l2 - l2**2 / (t1 * l1))
            ce, co = delta / (P * xe), delta / (P * xo)
        return ce / self.count, co / self.count

    def conditioned_stamp(self, s):
        """``Q = [[1, 1], [0, -1]]``, ``Z = s^2 [[C_same, C_odd], [C_odd, 2 C_odd]]`` (see :class:`Wire`).

        Clamped ends write both entries through the same ``t_2 = tanh(lambda_2 l/2)``
        and ``t_1 = tanh(lambda_1 l/2)`` (``coth(2y) = (1 + t^2)/(2 t)``), so
        near a violin mode, where ``t_2`` has a pole, they stay consistent.
        """
        if self.ends != "clamped":
            return super().conditioned_stamp(s)
        delta, l1, l2 = self.roots(s)
        L = self.length
        e = sp.exp(-l1 * L)
        t1 = (1 - e) / (1 + e)
        t2 = sp.tanh(l2 * L / 2)
        nd = self.count * delta
        same = ((1 + t2**2) / (2 * t2 * l2) - (1 + t1**2) / (2 * t1 * l1)) / nd
        odd = (t2 / l2 - t1 / l1) / nd
        Z = s**2 * sp.Matrix([[same, odd], [odd, 2 * odd]])
        return sp.Matrix([[1, 1], [0, -1]]), Z

    def compliances(self, s):
        """End compliances ``(C_same, C_cross)`` in m/N of the whole bundle.

        ``C_same`` relates a force at one end to the displacement of the same
        end, ``C_cross`` to the other end.  Clamped ends use the direct forms
        ``[coth(lambda_2 l)/lambda_2 - coth(lambda_1 l)/lambda_1]/Delta`` and
        ``[csch(lambda_2 l)/lambda_2 - csch(lambda_1 l)/lambda_1]/Delta``
        (no cancellation between the even and odd parts).
        """
        if self.ends == "pinned":
            ce, co = self.even_odd_compliances(s)
            return (ce + co) / 2, (ce - co) / 2
        delta, l1, l2 = self.roots(s)
        L = self.length
        e = sp.exp(-l1 * L)
        coth1 = (1 + e**2) / (1 - e**2)
        csch1 = 2 * e / (1 - e**2)
        n = self.count
        same = (sp.coth(l2 * L) / l2 - coth1 / l1) / (n * delta)
        cross = (sp.csch(l2 * L) / l2 - csch1 / l1) / (n * delta)
        return same, cross


class SegmentedStiffWire(Wire):
    """A stiff wire made of uniform segments: a thick-ended or tapered fibre, or any stepped wire.

    One transverse polarisation, clamped ends (zero slope), one tension
    ``T`` along the whole wire; every segment has its own length, section
    (linear density and bending stiffness) and loss angle.  The end
    compliances are exact (the uniform stiff wire's solution in every
    segment, continuity of displacement, slope, moment and shear at the
    joints) and evaluated through the normalised second compound of the
    transfer matrices (:mod:`e2esus.elements.segments`), bounded for any
    ``l/d``.  ``docs/stiff_wire.md`` ("Segmented wires") has the derivation.

    Parameters
    ----------
    name : str
        Element name.
    segments : sequence of Segment
        Top first (one wire of the bundle).
    gamma_over_rho : sympy expression
        Viscous damping rate ``gamma/rho`` (1/s), the same in every segment.
    tension : sympy expression, optional
        Tension of one wire (N); ``None``: the weight hanging below.
    count : int
        Number of identical wires in parallel.
    temperature : sympy expression, optional
        Temperature of the losses (K).
    profile : str, optional
        How the segments were given (for ``e2esus info``).

    Notes
    -----
    Ports ``top`` (z = 0) and ``bottom`` (z = l), as for :class:`Wire`.
    Unlike a uniform wire the two ends differ: the stamp is
    ``s^2 [[C_tt, C_tb], [C_tb, C_bb]]`` (reciprocal: one cross compliance).
    """

    #: the second boundary condition at both ends (the only one offered for segmented wires)
    ends = "clamped"

    @staticmethod
    def is_segmented(table):
        """True if a wire table describes a wire of segments (``segments`` or the tapered-fibre keys)."""
        return "segments" in table or any(k.name in table for k in TAPER_KEYS)

    # -- model files --------------------------------------------------------------
    @classmethod
    def from_wire_table(cls, ctx, name, table, common):
        length = common.pop("length")
        for k in ("linear_density", "radius"):
            common.pop(k)
        material = common.pop("material")
        if ctx.choice(table, "ends", END_CONDITIONS, "clamped") != "clamped":
            raise ctx.err("ends", 'a stiff wire made of segments has clamped ends, got "pinned"')
        if "second_moment" in table:
            raise ctx.err("second_moment", "a stiff wire made of segments takes second_moment per segment")
        temperature = ctx.value(table, "temperature") if "temperature" in table else None
        if "segments" in table:
            taper = [k.name for k in TAPER_KEYS if k.name in table]
            if taper:
                raise ctx.err(taper[0], "give either segments or the tapered-fibre keys, not both")
            for k in ("radius", "diameter", "linear_density"):
                if k in table:
                    raise ctx.err(k, "the segments give their own sections; give the radius per segment")
            segments = cls._read_segments(ctx, name, table, material, temperature)
            total = sp.Add(*[sg.length for sg in segments])
            if length is not None:
                cls._check_total(ctx, total, length, table)
            profile = f"{len(segments)} segments"
        else:
            segments, profile, _middle = cls._read_taper(ctx, name, table, material, temperature, length)
        return cls(name, segments, profile=profile, **common)

    @staticmethod
    def _check_total(ctx, total, length, table):
        diff = sp.simplify(total - length)
        if diff == 0:
            return
        if diff.is_number and total.is_number and abs(float(diff)) <= 1e-9 * abs(float(length)):
            return
        if total.is_number and length.is_number:
            raise ctx.err("segments", f"the segment lengths sum to {float(total):.9g} m, not length = "
                          f"{float(length):.9g} m (omit length, or make them agree)")
        shown = f"{float(total):.9g} m" if total.is_number else str(total)
        raise ctx.err("segments", f"cannot show that the segment lengths ({shown}) sum to length = "
                      f"{table['length']!r}: omit length, or give it as their sum")

    @classmethod
    def _read_segments(cls, ctx, name, table, material, temperature):
        raw = table["segments"]
        if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
            raise ctx.err("segments", f"must be a non-empty list of tables [{{length = ..., radius = ...}}, ...], "
                          f"got {raw!r}")
        if len(raw) > seg.MAX_SEGMENTS:
            raise ctx.err("segments", f"at most {seg.MAX_SEGMENTS} segments, got {len(raw)} (see docs/stiff_wire.md, "
                          "'Segmented wires': the exact expressions grow like N^3.6)")
        # the wire's own values, read (and reported) under the wire's keys, are the segments' defaults
        wire = {"material": material,
                "youngs_modulus": ctx.value(table, "youngs_modulus") if "youngs_modulus" in table else None,
                "density": ctx.value(table, "density") if "density" in table else None,
                "loss": ctx.loss(table) if "loss_angle" in table else None}
        known = {k.name for k in SEGMENT_KEYS}
        out = []
        for i, st in enumerate(raw):
            sc = ctx.scoped(f"{name}.segments[{i}]", SEGMENT_KEYS)
            for k in st:
                if k not in known:
                    raise sc.err(k, f"unknown key for a segment (known: {', '.join(sorted(known))})")
            if "length" not in st:
                raise sc.err("length", "missing required key for a segment")
            seg_ = cls._segment(sc, st, wire)
            if temperature is not None:
                seg_ = dataclasses.replace(seg_, loss=dataclasses.replace(seg_.loss, temperature=temperature))
            out.append(seg_)
        return out

    @staticmethod
    def _segment(sc, st, wire):
        """One :class:`Segment` from its table ``st``.

        A value the segment does not give comes from its own ``material``,
        then from the wire's key, then from the wire's material.
        """
        mat = sc.material(st) if "material" in st else None
        if "radius" in st and "diameter" in st:
            raise sc.err("radius", "give exactly one of radius or diameter (or linear_density)")
        radius = sc.value(st, "radius") if "radius" in st else (
            sc.value(st, "diameter") / 2 if "diameter" in st else None)
        if "linear_density" in st:
            if "density" in st:
                raise sc.err("linear_density", "give either linear_density or radius/diameter and density")
            rho = sc.value(st, "linear_density")
        else:
            if radius is None:
                raise sc.err("radius", "give radius or diameter (m), or linear_density (kg/m) with second_moment")
            if "density" in st:
                density = sc.value(st, "density")
            elif mat is not None:
                density = mat["density"]
            elif wire["density"] is not None:
                density = wire["density"]
            elif wire["material"] is not None:
                density = wire["material"]["density"]
            else:
                raise sc.err("density", "missing: give density (kg/m^3) or a material, for the segment or the "
                             "whole wire")
            rho = sp.pi * radius**2 * density
        if "youngs_modulus" in st:
            E = sc.value(st, "youngs_modulus")
        elif mat is not None:
            E = mat["youngs_modulus"]
        elif wire["youngs_modulus"] is not None:
            E = wire["youngs_modulus"]
        elif wire["material"] is not None:
            E = wire["material"]["youngs_modulus"]
        else:
            raise sc.err("youngs_modulus", "missing: give youngs_modulus (Pa) or a material, for the segment or "
                         "the whole wire")
        if "second_moment" in st:
            inertia = sc.value(st, "second_moment")
        elif radius is not None:
            inertia = sp.pi * radius**4 / 4
        else:
            raise sc.err("second_moment", "give second_moment (m^4) or radius/diameter for the bending stiffness")
        geometry, size = ("round", 2 * radius) if radius is not None else (None, None)
        if "loss_angle" in st:
            loss = sc.loss(st)
        elif mat is not None:
            loss = sc.loss({}, mat, geometry, size)
        elif wire["loss"] is not None:
            loss = wire["loss"]
        else:
            loss = sc.loss({}, wire["material"], geometry, size)
        return Segment(sc.value(st, "length"), rho, E, inertia, loss, radius)

    @classmethod
    def _read_taper(cls, ctx, name, table, material, temperature, length, rest=False):
        """The segments of the tapered-fibre shorthand: ``(segments, profile, middle)``.

        ``middle`` is the index of the thin middle segment.  With ``rest`` the
        wire's length is not known yet (a 3-D wire's comes from its geometry):
        the middle's length is left 0, to be set to the rest of the length.
        """
        for k in ("end_radius", "end_length"):
            if k not in table:
                raise ctx.err(k, "missing: a tapered fibre needs end_radius and end_length (m) "
                              "(or give segments)")
        if not rest and length is None:
            raise ctx.err("length", "missing required key for a tapered fibre")
        if "linear_density" in table or ("radius" not in table and "diameter" not in table):
            raise ctx.err("radius", "a tapered fibre needs the middle's radius (or diameter) with density or "
                          "a material")
        r_mid = ctx.value(table, "radius") if "radius" in table else ctx.value(table, "diameter") / 2
        r_top, l_top = ctx.value(table, "end_radius"), ctx.value(table, "end_length")
        t_top = ctx.value(table, "taper_length")
        r_bot = ctx.value(table, "bottom_end_radius") if "bottom_end_radius" in table else r_top
        l_bot = ctx.value(table, "bottom_end_length") if "bottom_end_length" in table else l_top
        t_bot = ctx.value(table, "bottom_taper_length") if "bottom_taper_length" in table else t_top
        n = ctx.integer(table, "taper_segments", default=1, what="taper_segments")
        tapers = [t for t in (t_top, t_bot) if not t.is_zero]
        total = 3 + n * len(tapers)
        if total > seg.MAX_SEGMENTS:
            raise ctx.err("taper_segments", f"{total} segments (ends, middle and {n} per taper) exceed the "
                          f"{seg.MAX_SEGMENTS} a stiff wire may have (see docs/stiff_wire.md, 'Segmented wires')")
        # with rest, the middle is set and checked when the 3-D wire gets its length
        l_mid = sp.Integer(0) if rest else length - l_top - t_top - l_bot - t_bot
        if rest:
            l_mid = sp.Integer(0)
        elif l_mid.is_number and not l_mid > 0:
            raise ctx.err("length", f"the ends and tapers ({float(length - l_mid):.6g} m) leave no middle in "
                          f"length = {float(length):.6g} m")
        elif not l_mid.is_number:
            ctx.constraints.append((ctx.key("length"), f"middle length (length minus the ends and tapers) of "
                                    f"{name!r}", l_mid, ">0"))
        pieces = [(l_top, r_top)]
        if not t_top.is_zero:
            pieces += [(t_top / n, r_top + (r_mid - r_top) * sp.Rational(2 * k + 1, 2 * n)) for k in range(n)]
        middle = len(pieces)
        pieces.append((l_mid, r_mid))
        if not t_bot.is_zero:
            pieces += [(t_bot / n, r_mid + (r_bot - r_mid) * sp.Rational(2 * k + 1, 2 * n)) for k in range(n)]
        pieces.append((l_bot, r_bot))
        if "density" not in table and material is None:
            raise ctx.err("density", "missing required key (material density, kg/m^3) of a tapered fibre")
        density = ctx.value(table, "density") if "density" in table else material["density"]
        if "youngs_modulus" not in table and material is None:
            raise ctx.err("youngs_modulus", 'missing required key for transverse = "stiff" (Pa), or give a material')
        E = ctx.material_value(table, "youngs_modulus", material)
        segments = []
        for L, r in pieces:
            loss = ctx.loss(table, material, "round", 2 * r)
            if temperature is not None:
                loss = dataclasses.replace(loss, temperature=temperature)
            segments.append(Segment(L, sp.pi * r**2 * density, E, sp.pi * r**4 / 4, loss, r))
        profile = (f"tapered fibre: {len(pieces)} segments ({n} per taper)" if tapers else
                   "thick-ended fibre: 3 segments")
        return segments, profile, middle

    # -- construction -------------------------------------------------------------
    def __init__(self, name, segments, gamma_over_rho=0, tension=None, count=1, temperature=None, profile=None):
        segments = tuple(segments)
        if not segments:
            raise ValueError("a segmented stiff wire needs at least one segment")
        if len(segments) > seg.MAX_SEGMENTS:
            raise ValueError(f"at most {seg.MAX_SEGMENTS} segments, got {len(segments)}")
        length = sp.Add(*[s.length for s in segments])
        mass = sp.Add(*[s.linear_density * s.length for s in segments])
        super().__init__(name, length, mass / length, gamma_over_rho, tension=tension, count=count,
                         temperature=temperature)
        self.segments = segments
        self.profile = profile or f"{len(segments)} segments"

    def substituted(self, mapping):
        new = super().substituted(mapping)
        new.__dict__.pop("_compliance_cache", None)
        return new

    def __getstate__(self):
        """Pickled without the compliances it built (a model goes to a study's workers as its elements)."""
        state = dict(self.__dict__)
        state.pop("_compliance_cache", None)
        return state

    def symbols(self):
        out = super().symbols()
        for s in self.segments:
            out |= s.symbols()
        return out

    def mass(self):
        return self.count * sp.Add(*[s.linear_density * s.length for s in self.segments])

    # -- losses -----------------------------------------------------------------------
    def damping_symbols(self):
        out = super().damping_symbols()
        for s in self.segments:
            out |= s.loss.damping_symbols()
        return out

    def dissipative(self):
        return super().dissipative() or any(not s.loss.is_zero for s in self.segments)

    def with_loss_scale(self, scale):
        segs = tuple(dataclasses.replace(s, loss=s.loss.scaled(scale)) for s in self.segments)
        return self.replace(gamma_over_rho=self.gamma_over_rho * scale, segments=segs)

    def loss_temperature(self):
        for s in self.segments:
            t = s.loss.loss_temperature()
            if t is not None:
                return t
        return self.temperature

    # -- description --------------------------------------------------------------------
    def flexural_lengths(self):
        """Flexural lengths ``d_i = sqrt(E_i I_i/T)`` (m) of the segments (real moduli), top first."""
        self._need_tension()
        return [sp.sqrt(s.bending_stiffness(self.tension, lossy=False) / self.tension) for s in self.segments]

    def flexure_points(self, num):
        """Heights (m) of the bending points from the top and bottom attachments (real moduli).

        The exact static solution of the segments, both ends clamped
        (:func:`segments.flexure_points`): a thick end moves the bending
        point from the thin middle's ``d`` towards the end's own.

        Parameters
        ----------
        num : callable
            Evaluates an expression of the parameters to a float.
        """
        self._need_tension()
        return seg.flexure_points(num(self.tension), [num(s.youngs_modulus * s.second_moment) for s in self.segments],
                                  [num(s.length) for s in self.segments])

    flexure_info = StiffWire.flexure_info

    def violin_frequency(self, n=1):
        """Estimated n-th violin frequency (Hz) with both ends held fixed.

        The string's ``n/(2 tau)`` with the travel time ``tau = sum l_i/a_i``
        (``a_i = sqrt(T/rho_i)``) shortened by one flexural length of the end
        segment at each clamp (the boundary layers): for a uniform wire the
        first-order term ``1 + 2d/l`` of González and Saulson's expansion.
        A travel time: good when every segment is long against the
        wavelength; a thick end much shorter than it sits near a node and
        lowers the modes far less (``e2esus info`` gives the exact
        ``violin_fixed_ends_hz`` next to it, :meth:`fixed_end_violin`).
        """
        self._need_tension()
        T = self.tension
        speed = [sp.sqrt(T / s.linear_density) for s in self.segments]
        d = self.flexural_lengths()
        tau = sp.Add(*[s.length / a for s, a in zip(self.segments, speed)])
        return n / (2 * (tau - d[0] / speed[0] - d[-1] / speed[-1]))

    def info(self, num):
        out = {
            "length": num(self.length),
            "count": self.count,
            "tension": num(self.tension),
            "mass": num(self.mass()),
            "ends": self.ends,
            "segments": self.profile,
            "segment_length": [num(s.length) for s in self.segments],
        }
        if all(s.radius is not None for s in self.segments):
            out["segment_radius"] = [num(s.radius) for s in self.segments]
        out.update({
            "segment_linear_density": [num(s.linear_density) for s in self.segments],
            "segment_bending_stiffness": [num(s.youngs_modulus * s.second_moment) for s in self.segments],
            "segment_flexural_length": [num(d) for d in self.flexural_lengths()],
            **self.flexure_info(num),
            "segment_loss_angle_at_100hz": [num(sp.re(s.loss.angle(sp.I * 2 * sp.pi * 100, s.stress(self.tension))))
                                   if not s.loss.is_zero else 0.0 for s in self.segments],
            "gamma_over_rho": num(self.gamma_over_rho),
            "violin_estimate_hz": [num(self.violin_frequency(n)) for n in (1, 2, 3)],
            "violin_fixed_ends_hz": self.fixed_end_violin(num),
        })
        return out

    def fixed_end_violin(self, num, n=3):
        """The first ``n`` violin modes (Hz) of one lossless wire between immobile clamps: exact.

        :func:`segments.fixed_end_frequencies`; ``num`` evaluates an expression to a float.
        """
        self._need_tension()
        T = num(self.tension)
        segs = [(T, num(s.youngs_modulus * s.second_moment), num(s.linear_density), 0.0, num(s.length))
                for s in self.segments]
        return seg.fixed_end_frequencies(segs, n)

    # -- Green's function --------------------------------------------------------------
    def end_compliances(self, s):
        """``(C_tt, C_tb, C_bb, Z12, Z22)`` of the bundle (m/N) at ``s``: see :func:`segments.chain_compliances`."""
        self._need_tension()
        key = (s, self.tension, self.count, self.gamma_over_rho, self.segments)
        hit = self.__dict__.get("_compliance_cache")
        if hit is not None and hit[0] == key:
            return hit[1]
        T = self.tension
        leaves = [seg.leaf_blocks(seg.segment_atoms(s, T, sg.bending_stiffness(T, s), sg.linear_density,
                                                    self.gamma_over_rho, sg.length)) for sg in self.segments]
        out = tuple(x / self.count for x in seg.chain_compliances(leaves))
        self.__dict__["_compliance_cache"] = (key, out)
        return out

    def compliances(self, s):
        """End compliances ``(C_tt, C_tb, C_bb)`` (m/N) of the bundle: top, cross (reciprocal) and bottom."""
        return self.end_compliances(s)[:3]

    def stamp(self, s):
        ctt, ctb, cbb, _z12, _z22 = self.end_compliances(s)
        Y = s**2 * sp.Matrix([[ctt, ctb], [ctb, cbb]])
        return Stamp(Y=Y, B=sp.zeros(2, 0))

    def conditioned_stamp(self, s):
        """``Q = [[1, 1], [0, -1]]``, ``Z = s^2 [[C_tt, C_tt - C_tb], [C_tt - C_tb, C_tt - 2 C_tb + C_bb]]``,
        the differences each in a closed form of its own (:func:`segments.chain_compliances`)."""
        ctt, _ctb, _cbb, z12, z22 = self.end_compliances(s)
        return sp.Matrix([[1, 1], [0, -1]]), s**2 * sp.Matrix([[ctt, z12], [z12, z22]])

    # -- numbers -------------------------------------------------------------------------
    def numeric_segments(self, sub, lossy=False, s=None):
        """``[(T, EI, rho, gamma_over_rho, l)]`` of one wire as numbers (``sub``: ``{Symbol: value}``), top first.

        ``lossy``: the complex bending stiffness at the point ``s`` (rad/s).
        """
        def num(e):
            return numeric_values([e], sub)[0]

        T = num(self.tension).real
        beta = num(self.gamma_over_rho)
        out = []
        for sg in self.segments:
            EI = num(sg.bending_stiffness(self.tension, s=sp.sympify(s) if s is not None else None, lossy=lossy))
            out.append((T, EI if lossy else EI.real, num(sg.linear_density).real, beta, num(sg.length).real))
        return out

    # -- modes ---------------------------------------------------------------------------
    def pole_arguments(self, s, stamp):
        """None: the poles (free modes) are zeros of ``D``, found by :meth:`axis_poles`."""
        return []

    def axis_poles(self, sub, w_lo, w_hi):
        """Free modes (rad/s) of the lossless wire in ``(w_lo, w_hi)``: the zeros of ``D(i omega)``.

        ``D`` (the normalised free-mode determinant of :mod:`e2esus.elements.segments`)
        is real on the axis without losses; it is sampled at a twentieth of
        the string's mode spacing ``pi/tau`` and its sign changes refined
        with Brent's method.
        """
        from scipy.optimize import brentq

        segs = self.numeric_segments(sub)
        tau = sum(L * math.sqrt(rho / T) for T, _EI, rho, _b, L in segs)
        step = math.pi / tau / 20
        n = int(min(max((w_hi - w_lo) / step, 16), 200000)) + 1
        w = np.linspace(w_lo, w_hi, n)

        def D(x):
            return seg.numeric_determinant(1j * np.atleast_1d(x), segs).real

        d = D(w)
        out = []
        for i in np.nonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)[0]:
            out.append(brentq(lambda x: float(D(x)[0]), w[i], w[i + 1], xtol=1e-14 * w[i + 1], rtol=1e-15))
        return out

    def mode_energy(self, sub, numeric_Y):
        """Kinetic energy of the wire from its displacement profile (:func:`segments.numeric_profile`)."""
        segs = self.numeric_segments(sub)
        count = self.count

        def energy(s, F, y):
            e = 0.0
            for z, U, rho in seg.numeric_profile(s, segs, F[0] / count, F[1] / count):
                e += count * rho * float(np.trapezoid(np.abs(U) ** 2, z))
            phase = sum(np.sqrt(complex(r) * (s * s + b * s) / T) * L for T, _EI, r, b, L in segs)
            return abs(s) ** 2 * e, {"z": phase}

        return energy


Wire.transverse_models["stiff"] = StiffWire
