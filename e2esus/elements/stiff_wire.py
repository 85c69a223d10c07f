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

The derivation and its checks: :doc:`/stiff_wire` (``docs/stiff_wire.md``).
"""

from __future__ import annotations

import sympy as sp

from ..loss import Loss
from .table import Key
from .wire import Wire, string_compliances

__all__ = ["StiffWire", "complex_modulus", "axial_compliances", "END_CONDITIONS"]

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
    )
    own_keys_note = "(the ideal string has no bending stiffness)"

    @classmethod
    def from_wire_table(cls, ctx, name, table, common):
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


Wire.transverse_models["stiff"] = StiffWire
