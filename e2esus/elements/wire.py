r"""Straight wire: one transverse polarisation, viscous damping (note III A 1).

Derivation
----------
The wire lies along ``z`` from its top ``z = 0`` to its bottom ``z = l``, with
tension ``T`` (N), linear density ``rho`` (kg/m) and viscous damping
``gamma`` (kg m^-1 s^-1).  Seed eqs. (1)-(2):

.. math::

    \rho\,\ddot u - T u'' + \gamma\,\dot u = 0,\qquad
    -T u'(0) = g(t),\qquad T u'(l) = r(t),

where ``g`` and ``r`` are the transverse forces acting *on the wire* at its
top and bottom.  With zero initial conditions the Laplace transform gives
``U'' = s'^2 U`` with

.. math::  s'^2 = \frac{s^2 + (\gamma/\rho)\,s}{a^2},\qquad a^2 = T/\rho .

This is what the PDE gives; the note's eq. (14) prints
``s'^2 = (s^2 + 2 s \gamma/\rho)/a^2``, which would correspond to a PDE with
``2\gamma`` in place of ``\gamma``.  We follow the PDE, so the parameter
``gamma_over_rho`` (1/s) is exactly the coefficient of ``\dot u`` in eq. (1).

Writing ``U = c_1\cosh s'z + c_2\sinh s'z`` and imposing the two force
conditions gives the end displacements

.. math::

    U(0) = \frac{\coth(s'l)}{T s'}\,G + \frac{\operatorname{csch}(s'l)}{T s'}\,R,\qquad
    U(l) = \frac{\operatorname{csch}(s'l)}{T s'}\,G + \frac{\coth(s'l)}{T s'}\,R ,

i.e. ``(a^2/T) W(l,l,s) = coth(s'l)/(T s')`` and
``(a^2/T) W(l,0,s) = csch(s'l)/(T s')``, the note's eqs. (12)-(13); the
symmetry ``W(0,l) = W(l,0)`` and ``W(0,0) = W(l,l)`` (eqs. 17-18) is manifest.
Both compliances are even in ``s'``, so the branch of the square root is
irrelevant.  Checks: the units are m/N; as ``s -> 0`` (``gamma = 0``) both
tend to ``1/(rho l s^2)``, the free rigid wire of mass ``rho l``; their
difference ``tanh(s'l/2)/(T s') -> l/(2T)`` is the static stretch
compliance of a string under tension.

The port accelerations are ``s^2`` times the displacements, so the stamp is

.. math::  Y = \frac{s^2}{T s'}\begin{pmatrix}\coth s'l & \operatorname{csch} s'l\\
                                              \operatorname{csch} s'l & \coth s'l\end{pmatrix} .

``count`` identical wires in parallel share the load equally; they are the
same element with ``T`` and ``rho`` multiplied by ``count`` (the wave speed
is unchanged).

Chosen modes
------------
With ``x = s'l`` the Mittag-Leffler expansions

.. math::

    \frac{\coth x}{x} = \frac{1}{x^2} + \sum_{n\ge1}\frac{2}{x^2 + n^2\pi^2},\qquad
    \frac{\operatorname{csch} x}{x} = \frac{1}{x^2} + \sum_{n\ge1}\frac{2(-1)^n}{x^2 + n^2\pi^2}

write the compliances ``(l/T) coth(x)/x`` and ``(l/T) csch(x)/x`` as a sum
over the free-free modes of the wire: the rigid mode ``1/x^2`` and the
violin modes ``x^2 + n^2 pi^2 = 0``, i.e. ``s^2 + (gamma/rho) s + (n pi a/l)^2 = 0``.
``modes = K`` keeps the first ``K`` and replaces the rest by their value at
``x = 0`` (the static, residual-flexibility term), using
``sum_{n>K} 2/(n pi)^2 = 1/3 - (2/pi^2) sum_{n<=K} 1/n^2`` and
``sum_{n>K} 2(-1)^n/(n pi)^2 = -1/6 - (2/pi^2) sum_{n<=K} (-1)^n/n^2``.
The truncated compliance is then rational in ``s``, exact at ``s = 0`` and
in error by ``O(x^2/K^3)`` below the ``(K+1)``-th mode.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .base import Element, Stamp, register
from .table import LOSS_KEYS, Key

__all__ = ["Wire", "string_compliances", "string_conditioned", "string_profile", "WIRE_KEYS", "MAX_MODES"]

#: most violin modes a truncated modal wire keeps: every mode adds a rational term to each entry of the
#: stamp (build time and generated code grow linearly), while the exact wire costs one hyperbolic function
MAX_MODES = 200

#: model-file keys shared by the wire-like members
WIRE_KEYS = (
    Key("radius", "m", "radius", sign=">0"),
    Key("diameter", "m", "diameter", sign=">0"),
    Key("density", "kg/m^3", "density", sign=">0"),
    Key("linear_density", "kg/m", "linear density", sign=">0"),
    Key("tension", "N", "tension", sign=">0"),
)


def string_profile(G, Rb, sprime, stiffness, length, n=401):
    """Profile ``U(z)`` (m) of a uniform string-like member from its end forces.

    Parameters
    ----------
    G, Rb : complex
        Forces on the member at ``z = 0`` and ``z = l`` (N).
    sprime : complex
        ``s'`` (1/m).
    stiffness : complex
        Tension or axial stiffness (N).
    length : float
        Length (m).
    n : int
        Number of sample points.

    Returns
    -------
    z, U : ndarray
        Positions (m) and displacements solving ``U'' = s'^2 U``,
        ``-K U'(0) = G``, ``K U'(l) = Rb``.
    """
    z = np.linspace(0.0, length, n)
    c2 = -G / (stiffness * sprime)
    c1 = (Rb / (stiffness * sprime) + G * np.cosh(sprime * length) / (stiffness * sprime)) / np.sinh(sprime * length)
    return z, c1 * np.cosh(sprime * z) + c2 * np.sinh(sprime * z)


def string_compliances(s, stiffness, linear_density, gamma_over_rho, length):
    """End compliances of a string-like member (transverse string or longitudinal rod), m/N.

    ``C_same = coth(k l)/(K k)`` and ``C_cross = csch(k l)/(K k)`` with
    ``k^2 = rho (s^2 + (gamma/rho) s)/K``, ``K`` the tension or the axial
    stiffness (N), ``rho`` in kg/m, ``l`` in m, ``s`` in rad/s.
    """
    k = sp.sqrt((s**2 + gamma_over_rho * s) * linear_density / stiffness)
    x = k * length
    return sp.coth(x) / (stiffness * k), sp.csch(x) / (stiffness * k)


def string_conditioned(s, stiffness, linear_density, gamma_over_rho, length):
    """``(C_same, C_same - C_cross)`` of a string-like member through one ``t = tanh(k l/2)``, m/N.

    ``C_same - C_cross = t/(K k)`` is computed directly (at low frequency
    the two compliances agree to ``(k l)^2/2``), and ``C_same`` as
    ``(1 + t^2)/(2 t K k)`` from the same ``t`` (``coth(2y) = (1 + t^2)/(2 t)``),
    so the two stay consistent next to a pole of ``t``.
    """
    k = sp.sqrt((s**2 + gamma_over_rho * s) * linear_density / stiffness)
    tt = sp.tanh(k * length / 2)
    Kk = stiffness * k
    return (1 + tt**2) / (2 * tt * Kk), tt / Kk


class Wire(Element):
    """An ideal (tensioned, flexible) wire with viscous damping.

    Parameters
    ----------
    name : str
        Element name.
    length : sympy expression
        Length ``l`` in m.
    linear_density : sympy expression
        Mass per unit length ``rho`` of one wire, kg/m.
    gamma_over_rho : sympy expression
        Viscous damping rate ``gamma/rho`` of eq. (1), 1/s (0 for no damping).
    tension : sympy expression, optional
        Tension of one wire in N.  ``None`` lets the model compute it as the
        weight hanging below the wire (see :mod:`e2esus.model`).
    count : int
        Number of identical wires in parallel.
    modes : int, optional
        Keep only the first ``modes`` violin modes (plus the rigid mode and
        the static residual): a rational Green's function.  ``None``: exact.

    Notes
    -----
    Ports: ``top`` (z = 0) and ``bottom`` (z = l).
    """

    type_name = "wire"
    port_names = ("top", "bottom")
    #: transverse models a wire table can choose (``transverse = "..."``) -> class; others add themselves
    transverse_models = {}
    keys = (
        Key("length", "m", "length", sign=">0"),      # required but for a stiff wire made of segments (from_table)
        *WIRE_KEYS,
        Key("gamma_over_rho", "1/s", "gamma_over_rho", default=0, sign=">=0"),
        Key("count", "", "number of identical wires in parallel", default=1),
        Key("transverse", "-", 'transverse model: "string" (ideal) or "stiff" (bending)', default="string"),
        *LOSS_KEYS,
    )

    @classmethod
    def table_keys(cls):
        """The keys of a wire table: the shared ones and those of every transverse model."""
        out = list(cls.keys)
        for impl in cls.transverse_models.values():
            out.extend(k for k in impl.own_keys if k.name not in {x.name for x in out})
        return tuple(out)

    @classmethod
    def from_table(cls, ctx, name, table):
        model = table.get("transverse", "string")
        impl = cls.transverse_models.get(model)
        if impl is None:
            raise ctx.err("transverse", f"transverse must be one of "
                          f"{', '.join(repr(k) for k in cls.transverse_models)}, got {model!r}")
        mine = {k.name for k in impl.own_keys}
        for other, other_cls in cls.transverse_models.items():
            for k in other_cls.own_keys:
                if k.name in table and k.name not in mine:
                    raise ctx.err(k.name, f'{k.name} needs transverse = "{other}" {other_cls.own_keys_note}')
        own_section = impl.reads_own_section(table)
        if "length" not in table and not own_section:
            raise ctx.err("length", "missing required key for a wire")
        length = ctx.value(table, "length")
        material = ctx.material(table)
        rho, radius = (None, None) if own_section else ctx.section(table, material=material)
        common = dict(length=length, linear_density=rho, radius=radius,
                      gamma_over_rho=ctx.value(table, "gamma_over_rho"),
                      tension=ctx.value(table, "tension"),
                      count=ctx.integer(table, "count", default=1, what="count"),
                      temperature=ctx.material_value(table, "temperature", material) if
                      ("temperature" in table or material is not None) else None)
        common["material"] = material
        return impl.from_wire_table(ctx, name, table, common)

    @classmethod
    def reads_own_section(cls, table):
        """True if this transverse model reads the table's length and cross-section itself (a wire of segments).

        :meth:`from_table` then neither requires ``length`` nor reads the
        section keys; ``common`` holds ``length`` (``None`` if absent) and no
        linear density.
        """
        return False

    #: keys only this transverse model understands, and why (for messages)
    own_keys = (Key("modes", "", "number of violin modes kept (truncated modal wire); default exact"),)
    own_keys_note = "(the truncated modal wire is an ideal string)"

    @classmethod
    def from_wire_table(cls, ctx, name, table, common):
        """Build a wire of this transverse model from the keys shared by all (``common``)."""
        modes = ctx.integer(table, "modes", what="modes")
        if modes is not None and modes > MAX_MODES:
            raise ctx.err("modes", f"modes must be at most {MAX_MODES}, got {modes}: beyond that the truncated sum "
                          "costs more than the exact wire (omit modes) and is no more useful")
        common.pop("radius")
        common.pop("material")
        return cls(name, modes=modes, **common)

    def __init__(self, name, length, linear_density, gamma_over_rho=0, tension=None, count=1, modes=None,
                 temperature=None):
        super().__init__(name)
        self.temperature = None if temperature is None else sp.sympify(temperature)
        self.modes = None if modes is None else int(modes)
        self.length = sp.sympify(length)
        self.rho = sp.sympify(linear_density)
        self.gamma_over_rho = sp.sympify(gamma_over_rho)
        self.tension = None if tension is None else sp.sympify(tension)
        self.count = int(count)

    def symbols(self):
        syms = set()
        for e in (self.length, self.rho, self.gamma_over_rho, self.tension, self.temperature):
            if e is not None:
                syms |= e.free_symbols
        return syms

    def mass(self):
        return self.count * self.rho * self.length

    # -- statics --------------------------------------------------------------
    def hanging_port(self):
        return "bottom" if self.tension is None else None

    def with_hanging_weight(self, weight):
        return self.replace(tension=sp.sympify(weight) / self.count)

    def load_ports(self, entered):
        # a wire entered at its top end passes the load on below; one entered at its bottom holds it from above
        return ["bottom"] if entered == "top" else None

    # -- description -------------------------------------------------------------
    def info(self, num):
        a = num(self.wave_speed())
        return {
            "length": num(self.length),
            "count": self.count,
            "tension": num(self.tension),
            "linear_density": num(self.rho),
            "wave_speed": a,
            "gamma_over_rho": num(self.gamma_over_rho),
            "violin_estimate_hz": [n * a / (2 * num(self.length)) for n in (1, 2, 3)],
        }

    # -- modes -------------------------------------------------------------------
    def pole_arguments(self, s, stamp):
        if self.modes is not None:
            # truncated modal wire: rational poles where (s' l)^2 = -(n pi)^2
            return [("sinh", self.s_prime(s) * self.length)]
        return super().pole_arguments(s, stamp)

    def mode_energy(self, sub, numeric_Y):
        S = sp.Dummy("s")
        vals = [self.s_prime(S), self.count * self.tension, self.count * self.rho, self.length]
        fun = sp.lambdify(S, [sp.sympify(v).xreplace(sub) for v in vals], modules="numpy")

        def energy(s, F, y):
            sp_, Ttot, rho, length = (complex(v) for v in fun(s))
            z, U = string_profile(F[0], F[1], sp_, Ttot, length.real)
            return abs(s) ** 2 * rho.real * float(np.trapezoid(np.abs(U) ** 2, z)), {"z": sp_ * length}

        return energy

    def mode_label(self, detail, shape):
        n = max(1, int(round(abs(detail["z"]) / math.pi)))
        return f"violin {n} of {self.name}", "violin", n

    def damping_symbols(self):
        return set(self.gamma_over_rho.free_symbols)

    def dissipative(self):
        return self.gamma_over_rho != 0

    def with_loss_scale(self, scale):
        return self.replace(gamma_over_rho=self.gamma_over_rho * scale)

    def loss_temperature(self):
        return self.temperature

    def wave_speed(self):
        """Transverse wave speed ``a = sqrt(T/rho)`` in m/s."""
        self._need_tension()
        return sp.sqrt(self.tension / self.rho)

    def violin_frequency(self, n=1):
        """Estimated n-th violin frequency ``n a / (2 l)`` of the clamped string, Hz."""
        return n * self.wave_speed() / (2 * self.length)

    def _need_tension(self):
        if self.tension is None:
            raise ValueError(f"wire {self.name!r} has no tension yet")

    def s_prime(self, s):
        """``s'`` of the wire (1/m), principal square root."""
        self._need_tension()
        return sp.sqrt((s**2 + self.gamma_over_rho * s) * self.rho / self.tension)

    def compliances(self, s):
        """End compliances ``(C_same, C_cross)`` in m/N of the whole wire bundle.

        ``C_same = coth(s'l)/(T s')`` relates a force at one end to the
        displacement of the same end, ``C_cross = csch(s'l)/(T s')`` to the
        other end (note eqs. 12-13 times ``a^2/T``).
        """
        Ttot = self.count * self.tension
        if self.modes is not None:
            return self._modal_compliances(s, Ttot)
        return string_compliances(s, Ttot, self.count * self.rho, self.gamma_over_rho, self.length)

    def even_odd_compliances(self, s):
        """``(C_even, C_odd) = (C_same + C_cross, C_same - C_cross)`` in m/N, each in a closed form of its own.

        Exact wire: ``coth(s'l/2)/(T s')`` and ``tanh(s'l/2)/(T s')`` (no
        cancellation at low frequency, where ``C_same`` and ``C_cross``
        agree to ``(s'l)^2/2``); with chosen modes, the even and odd modes
        of the expansion.
        """
        Ttot = self.count * self.tension
        if self.modes is not None:
            K = self.modes
            x2 = self.length**2 * (s**2 + self.gamma_over_rho * s) * self.rho / self.tension
            odd = [n for n in range(1, K + 1) if n % 2]
            even = [n for n in range(1, K + 1) if not n % 2]
            # residuals: sum_{n>K} 4/(n pi)^2 over even n, and over odd n
            res_even = sp.Rational(1, 6) - 4 / sp.pi**2 * sum(sp.Rational(1, n**2) for n in even)
            res_odd = sp.Rational(1, 2) - 4 / sp.pi**2 * sum(sp.Rational(1, n**2) for n in odd)
            ce = 2 / x2 + res_even + sum(4 / (x2 + n**2 * sp.pi**2) for n in even)
            co = res_odd + sum(4 / (x2 + n**2 * sp.pi**2) for n in odd)
            return self.length / Ttot * ce, self.length / Ttot * co
        sprime = self.s_prime(s)
        x = sprime * self.length / 2
        return sp.coth(x) / (Ttot * sprime), sp.tanh(x) / (Ttot * sprime)

    def conditioned_stamp(self, s):
        """``Q = [[1, 1], [0, -1]]`` and ``Z = Q^T Y Q = s^2 [[C_same, C_odd], [C_odd, 2 C_odd]]``.

        ``C_odd = C_same - C_cross`` comes from :meth:`even_odd_compliances`,
        so the end-to-end difference that carries the pendulum physics is
        never formed from two nearly equal numbers.
        """
        if type(self) is Wire and self.modes is None:
            same, odd = string_conditioned(s, self.count * self.tension, self.count * self.rho,
                                           self.gamma_over_rho, self.length)
        else:
            same = self.compliances(s)[0]
            odd = self.even_odd_compliances(s)[1]
        Z = s**2 * sp.Matrix([[same, odd], [odd, 2 * odd]])
        return sp.Matrix([[1, 1], [0, -1]]), Z

    def _modal_compliances(self, s, Ttot):
        """Truncated modal expansion of the compliances (see the module notes)."""
        K = self.modes
        x2 = self.length**2 * (s**2 + self.gamma_over_rho * s) * self.rho / self.tension
        res_same = sp.Rational(1, 3) - 2 / sp.pi**2 * sum(sp.Rational(1, n**2) for n in range(1, K + 1))
        res_cross = -sp.Rational(1, 6) - 2 / sp.pi**2 * sum(sp.Rational((-1) ** n, n**2) for n in range(1, K + 1))
        same = 1 / x2 + res_same + sum(2 / (x2 + n**2 * sp.pi**2) for n in range(1, K + 1))
        cross = 1 / x2 + res_cross + sum(2 * (-1) ** n / (x2 + n**2 * sp.pi**2) for n in range(1, K + 1))
        scale = self.length / Ttot
        return scale * same, scale * cross

    def stamp(self, s):
        same, cross = self.compliances(s)
        Y = s**2 * sp.Matrix([[same, cross], [cross, same]])
        return Stamp(Y=Y, B=sp.zeros(2, 0))


Wire.transverse_models["string"] = Wire
register(Wire)
