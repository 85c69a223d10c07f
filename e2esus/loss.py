r"""Materials and frequency-dependent loss angles (structural, thermoelastic, surface).

A loss angle ``phi`` enters an element as a complex modulus
``E (1 + i phi(omega))``.  Like every loss angle in e2esus it is meant for
the imaginary axis ``s = i omega``, ``omega > 0``: the expressions below are
written in ``s`` so that they take the stated real values there, and they
are analytic continuations (not causal models) elsewhere.  The derivations
and the checks are in ``docs/thermal_noise.md``.

Terms
-----
structural
    A constant ``phi_0``: the material's bulk loss angle.
surface
    Loss in a surface layer of thickness ``h`` with its own loss angle
    ``phi_s``.  The energy lost per cycle is ``phi_0 U + phi_s h (dU/dV)|_S``
    summed over the surface; with the dissipation depth ``d_s = h phi_s / phi_0``
    and ``mu`` the ratio of the strain-energy density at the surface
    (averaged over it) to its mean over the volume,
    ``phi = phi_0 (1 + mu d_s S/V)`` (Gretarsson & Harry 1999).  A round
    fibre of diameter ``d`` in bending (strain ``kappa y``) has
    ``<y^2>_surface/<y^2>_area = (r^2/2)/(r^2/4) = 2`` and ``S/V = 4/d``:
    ``phi = phi_0 (1 + 8 d_s/d)``; in uniform extension ``mu = 1``:
    ``1 + 4 d_s/d``.  A plate of thickness ``h`` in bending has
    ``mu = (h/2)^2/(h^2/12) = 3`` and ``S/V = 2/h`` (wide plate): ``1 + 6 d_s/h``.
thermoelastic
    Zener's relaxation of the transverse temperature gradient of a bent
    member, ``phi_TE = Delta omega tau/(1 + omega^2 tau^2)``, with
    ``Delta = E T (alpha - beta sigma/E)^2/(rho C)`` (Cagnoli & Willems
    2002): ``sigma`` is the static stress along the member (its tension over
    the cross-section), ``beta = d ln E/d T``; the stress term cancels the
    expansion term at ``sigma = alpha E/beta``.  The relaxation time is
    ``tau = 0.0737 rho C d^2/K`` for a round fibre of diameter ``d``
    (Zener's ``d^2/(13.55 D)`` with the diffusivity ``D = K/(rho C)``, from
    the first zero of the cylinder's heat-flow problem) and ``tau = rho C h^2/(pi^2 K)`` for a plate
    of thickness ``h``.  Uniform extension has no transverse gradient: no
    thermoelastic term.  In ``s``:
    ``phi_TE(s) = Delta (-i s tau)/(1 - s^2 tau^2)``, which is
    ``Delta omega tau/(1 + omega^2 tau^2)`` at ``s = i omega``.
user expression
    Any expression of the parameters and of ``f`` (Hz); ``f`` is replaced
    by ``s/(2 pi i)``, real and positive on the imaginary axis.

The derivation and its checks: :doc:`/thermal_noise` (``docs/thermal_noise.md``).
"""

from __future__ import annotations

import math
import pathlib
import tomllib
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["MATERIAL_KEYS", "Material", "shipped_materials", "Loss", "FREQUENCY",
           "thermoelastic_strength", "tau_round", "tau_plate", "zener", "frequency_of",
           "BOLTZMANN", "DEFAULT_TEMPERATURE", "GEOMETRIES", "DEFORMATIONS"]

#: Boltzmann constant (J/K), exact in the SI
BOLTZMANN = 1.380649e-23
#: temperature (K) of an element with neither its own nor its material's temperature
DEFAULT_TEMPERATURE = 290.0
#: the frequency symbol (Hz) of loss-angle expressions: ``f`` in model files
FREQUENCY = sp.Symbol("f", positive=True)

#: material keys: name -> (unit, description, default or None if required)
MATERIAL_KEYS = {
    "density": ("kg/m^3", "density", None),
    "youngs_modulus": ("Pa", "Young's modulus", None),
    "loss_angle": ("rad", "bulk structural loss angle", 0.0),
    "alpha": ("1/K", "linear thermal expansion coefficient", 0.0),
    "beta": ("1/K", "temperature coefficient of Young's modulus, d ln E/dT", 0.0),
    "specific_heat": ("J/(kg K)", "specific heat capacity", 0.0),
    "conductivity": ("W/(m K)", "thermal conductivity", 0.0),
    "dissipation_depth": ("m", "surface-loss dissipation depth h phi_s/phi_bulk", 0.0),
    "temperature": ("K", "temperature", DEFAULT_TEMPERATURE),
}
#: keys that may be negative (beta of steel)
SIGNED_KEYS = frozenset({"beta", "alpha"})

#: cross-sections a loss knows: a round fibre (diameter), a plate (thickness), or none
GEOMETRIES = ("round", "plate", None)
#: how the member deforms: bending (thermoelastic and surface terms) or uniform extension
DEFORMATIONS = ("bending", "extension")


def shipped_materials():
    """The materials shipped with e2esus: ``{name: {key: value}}`` (SI units, see :data:`MATERIAL_KEYS`)."""
    path = pathlib.Path(__file__).with_name("materials.toml")
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    return {name: {k: float(v) for k, v in tab.items()} for name, tab in data.items()}


@dataclass(frozen=True)
class Material:
    """A material whose properties are sympy expressions (usually the model's parameters ``NAME_KEY``).

    Attributes
    ----------
    name : str
    props : dict
        ``{key: sympy.Expr}`` for every key of :data:`MATERIAL_KEYS` (SI units).
    """

    name: str
    props: dict = field(default_factory=dict)

    def __getitem__(self, key):
        return self.props[key]

    def has_thermoelastic(self):
        """True unless both ``alpha`` and ``beta`` are identically zero."""
        return not (self.props["alpha"] == 0 and self.props["beta"] == 0)


def frequency_of(s):
    """The frequency ``f = s/(2 pi i)`` (Hz) as an expression of ``s``: real and positive at ``s = i omega``."""
    return -sp.I * s / (2 * sp.pi)


def thermoelastic_strength(youngs_modulus, temperature, alpha, beta, stress, density, specific_heat):
    """Relaxation strength ``Delta = E T (alpha - beta sigma/E)^2/(rho C)`` (dimensionless).

    Parameters
    ----------
    youngs_modulus : Pa
    temperature : K
    alpha : 1/K
        Linear thermal expansion coefficient.
    beta : 1/K
        ``d ln E/d T``.
    stress : Pa
        Static stress ``sigma`` along the member (tension over the cross-section).
    density : kg/m^3
    specific_heat : J/(kg K)
    """
    E = youngs_modulus
    return E * temperature * (alpha - beta * stress / E) ** 2 / (density * specific_heat)


def tau_round(density, specific_heat, diameter, conductivity):
    """Thermoelastic relaxation time ``0.0737 rho C d^2/K`` (s) of a round fibre of diameter ``d`` (m)."""
    return sp.Float(0.0737) * density * specific_heat * diameter**2 / conductivity


def tau_plate(density, specific_heat, thickness, conductivity):
    """Thermoelastic relaxation time ``rho C h^2/(pi^2 K)`` (s) of a plate of thickness ``h`` (m)."""
    return density * specific_heat * thickness**2 / (sp.pi**2 * conductivity)


def zener(s, strength, tau):
    """Zener loss ``Delta (-i s tau)/(1 - s^2 tau^2)``: ``Delta omega tau/(1 + omega^2 tau^2)`` at ``s = i omega``."""
    return strength * (-sp.I * s * tau) / (1 - s**2 * tau**2)


@dataclass(frozen=True)
class Loss:
    """The loss angle of one element: a structural part and, from a material, surface and thermoelastic terms.

    Parameters
    ----------
    structural : sympy.Expr
        Constant or user loss angle (rad); may contain :data:`FREQUENCY` (Hz).
    material : Material, optional
        Supplies the thermoelastic and surface terms (its ``loss_angle`` is
        the bulk loss that ``structural`` then holds).
    geometry : {"round", "plate", None}
        Cross-section for the thermoelastic time and the surface-to-volume ratio.
    size : sympy.Expr, optional
        Diameter (round) or thickness (plate), m.
    temperature : sympy.Expr, optional
        Temperature (K) in the thermoelastic strength (default the material's).
    scale : sympy.Expr
        Multiplies the whole loss: the element's loss switch (1 on, 0 off).
    """

    structural: sp.Expr = sp.Integer(0)
    material: Material | None = None
    geometry: str | None = None
    size: sp.Expr | None = None
    temperature: sp.Expr | None = None
    scale: sp.Expr = sp.Integer(1)

    @classmethod
    def of(cls, value):
        """A :class:`Loss` from a loss angle expression (or a :class:`Loss`, returned as is)."""
        if isinstance(value, Loss):
            return value
        return cls(structural=sp.sympify(value))

    @property
    def is_zero(self):
        """True if the element is lossless whatever the parameters."""
        if self.scale == 0:
            return True
        return self.structural == 0 and (self.material is None or self.size is None
                                         or not self.material.has_thermoelastic())

    def scaled(self, factor):
        """This loss multiplied by ``factor`` (a copy)."""
        return Loss(self.structural, self.material, self.geometry, self.size, self.temperature,
                    self.scale * sp.sympify(factor))

    def free_symbols(self):
        """Parameter Symbols the loss depends on (not the frequency)."""
        out = set(self.structural.free_symbols) - {FREQUENCY}
        for e in (self.size, self.temperature, self.scale):
            if e is not None:
                out |= sp.sympify(e).free_symbols
        if self.material is not None and not self.is_zero:
            for e in self.material.props.values():
                out |= sp.sympify(e).free_symbols
        return out

    def damping_symbols(self):
        """Symbols that only scale this loss: the switch, and an explicit loss angle's own parameters.

        A material's properties (density, modulus, alpha ...) are not among
        them: setting those to zero would change more than the loss.
        """
        out = self.switch_symbols()
        if self.material is None:
            out |= set(self.structural.free_symbols) - {FREQUENCY}
        return out

    def loss_temperature(self):
        """The temperature (K, sympy expression) of the loss: its own, else its material's, else ``None``."""
        if self.temperature is not None:
            return self.temperature
        return self.material["temperature"] if self.material is not None else None

    def switch_symbols(self):
        """Symbols of the switch alone (the element's loss scale)."""
        return set(sp.sympify(self.scale).free_symbols)

    def _surface_factor(self, deformation):
        if self.material is None or self.size is None or self.geometry is None:
            return sp.Integer(1)
        ds = self.material["dissipation_depth"]
        if ds == 0:
            return sp.Integer(1)
        if self.geometry == "round":
            mu_sv = 8 if deformation == "bending" else 4
        else:
            mu_sv = 6 if deformation == "bending" else 2
        return 1 + mu_sv * ds / self.size

    def thermoelastic(self, s, stress=0):
        """The Zener term ``phi_TE(s)`` (0 without a material, its geometry, or alpha and beta)."""
        m = self.material
        if m is None or self.size is None or self.geometry is None or not m.has_thermoelastic():
            return sp.Integer(0)
        T = self.temperature if self.temperature is not None else m["temperature"]
        delta = thermoelastic_strength(m["youngs_modulus"], T, m["alpha"], m["beta"], sp.sympify(stress),
                                       m["density"], m["specific_heat"])
        tau_fn = tau_round if self.geometry == "round" else tau_plate
        tau = tau_fn(m["density"], m["specific_heat"], self.size, m["conductivity"])
        return zener(s, delta, tau)

    def angle(self, s, stress=0, deformation="bending"):
        """The loss angle as an expression of ``s`` (rad; real at ``s = i omega``).

        Parameters
        ----------
        s : sympy expression
            Laplace variable (rad/s).
        stress : sympy expression
            Static stress along the member (Pa), for the thermoelastic strength.
        deformation : {"bending", "extension"}
            Bending has the thermoelastic term and the bending surface factor;
            uniform extension only the extension surface factor.
        """
        if deformation not in DEFORMATIONS:
            raise ValueError(f"deformation must be one of {DEFORMATIONS}, got {deformation!r}")
        if self.scale == 0:
            return sp.Integer(0)
        phi = self.structural.xreplace({FREQUENCY: frequency_of(s)}) * self._surface_factor(deformation)
        if deformation == "bending":
            phi = phi + self.thermoelastic(s, stress)
        return self.scale * phi

    def describe(self, num, stress=0, deformation="bending"):
        """Numbers for ``e2esus info``: the structural part, Delta, tau (s), peak (Hz), surface factor."""
        out = {}
        struct = self.structural
        out["loss_angle"] = str(struct) if FREQUENCY in struct.free_symbols else num(struct)
        sf = self._surface_factor(deformation)
        if sf != 1:
            out["surface_factor"] = num(sf)
        m = self.material
        if deformation == "bending" and m is not None and self.size is not None and m.has_thermoelastic():
            T = self.temperature if self.temperature is not None else m["temperature"]
            delta = num(thermoelastic_strength(m["youngs_modulus"], T, m["alpha"], m["beta"], sp.sympify(stress),
                                               m["density"], m["specific_heat"]))
            tau_fn = tau_round if self.geometry == "round" else tau_plate
            tau = num(tau_fn(m["density"], m["specific_heat"], self.size, m["conductivity"]))
            out.update({"thermoelastic_delta": delta, "thermoelastic_tau": tau,
                        "thermoelastic_peak_hz": 1.0 / (2 * math.pi * tau) if tau > 0 else float("inf")})
        return out
