r"""Straight wire in three dimensions: two transverse polarisations and the
longitudinal mode, viscous damping per component (note section III A 3-4).

Derivation
----------
In the wire's preferred frame (``z'`` from the top end, ``z' = 0``, to the
bottom end, ``z' = l``; see :mod:`e2esus.frames`) the three displacement
components decouple in the small-deformation approximation (eqs. 45-53):

.. math::

    \rho\ddot u_k - T_k u_k'' + \gamma_k \dot u_k = 0,\qquad
    -T_k u_k'(0) = g_k,\qquad T_k u_k'(l) = r_k ,

with ``T_x = T_y = T`` the tension (N) for the two transverse polarisations
and ``T_z = Y = E A`` the axial stiffness (N) for the longitudinal one
(``E`` Young's modulus, ``A`` the cross-section).  For the longitudinal
wave the boundary conditions are the same force balances on the end
elements: the axial force increment ``Y u_z'`` pulls the top end towards
``+z'`` and the bottom end towards ``-z'``.  Each component is therefore the
1-D wire of :mod:`e2esus.elements.wire` with its own wave speed
``a_k^2 = T_k/rho`` (``a_z = sqrt(Y/rho)``) and damping rate
``gamma_k/rho`` (1/s):

.. math::

    C^{same}_k = \frac{\coth s_k' l}{T_k s_k'},\qquad
    C^{cross}_k = \frac{\operatorname{csch} s_k' l}{T_k s_k'},\qquad
    s_k'^2 = \frac{s^2 + (\gamma_k/\rho) s}{a_k^2}

(m/N).  Forces on the wire in GRF components are rotated into the
preferred frame, ``F' = R F``, and accelerations back, so the GRF stamp is

.. math::

    Y = s^2 \begin{pmatrix} R^T C^{same} R & R^T C^{cross} R\\
                            R^T C^{cross} R & R^T C^{same} R \end{pmatrix},

``C = diag(C_x, C_y, C_z)`` (note eqs. 81-83, where ``W_0`` is the cross and
``W_1`` the same-end block).  When the two transverse compliances are the
same expression, ``R^T C R = C_t (1 - u u^T) + C_z u u^T`` with ``u`` the
wire's unit vector, which is what is built (fewer terms, same value).

The wire's direction and length come from the equilibrium positions of the
ports it is joined to (set by :mod:`e2esus.statics`), its tension from the
statics of the whole model unless given.  Checks: for ``gamma = 0`` every
compliance is real on ``s = i omega``; the static stretch stiffness is
``Y/l`` and the transverse one ``T/l``; the transverse violin modes of a wire
clamped at both ends are at ``n a/(2 l)``.

Length and axial stiffness
--------------------------
``l`` is the distance between the wire's two end positions in the
equilibrium geometry, i.e. the *stretched* length under the static tension:
the model gives positions at equilibrium, and the linearised dynamics is
about that state.  The longitudinal compliance uses ``Y = E A`` with the
cross-section as given (unstrained), so the static stretch stiffness is
``E A / l``.  Referring it to the unstretched length ``l_0 = l/(1 + t/(E A))``
instead would change it by the static strain ``t/(E A)`` (1e-3 for the LOS
wire, 3e-3 for a silica fibre), an effect of second order in the
linearisation, like the change of ``A`` under strain; the code keeps the
first-order, consistent convention.

Losses and bending
------------------
``loss_angle`` (or a ``material``'s loss, :mod:`e2esus.loss`) makes the axial
stiffness ``E A (1 + i phi(s))``: uniform extension, with the surface factor
``1 + 4 d_s/d`` and no thermoelastic term.  ``transverse = "stiff"`` gives
both transverse polarisations the clamped stiff wire of
:mod:`e2esus.elements.stiff_wire` (``E I = E pi r^4/4`` with the bending loss,
the dilution of the pendulum loss by gravity); the wire ends translate with
the bodies' attachment points and keep their slope (no rotation of the
clamp with the body), the same approximation as the 1-D chain's.

``count`` identical wires in parallel (a bundle at one attachment) act as
one member with ``count`` times the tension, linear density and axial
stiffness; wave speeds are unchanged, and :attr:`tension` stays the
tension of one wire.

Wires made of segments
----------------------
With ``transverse = "stiff"`` a wire may be made of uniform segments
(``segments = [...]`` or the tapered-fibre keys, read as for the 1-D stiff
wire: :class:`~e2esus.elements.stiff_wire.SegmentedStiffWire`).  A round
section bends alike in ``x'`` and ``y'``, so each transverse axis is the 1-D
segmented wire of the same segments (exact in every segment, continuity of
displacement, slope, moment and shear at the joints:
:mod:`e2esus.elements.segments`); its two ends differ, and the stamp is
``s^2 [[R^T C_tt R, R^T C_tb R], [R^T C_tb R, R^T C_bb R]]``.  Along the wire
it is one uniform rod of the segments' mass and of their axial compliances
in series, ``E A = l / sum l_k/(E_k A_k (1 + i phi_k))`` (the static stretch
exact).  The tapered fibre's middle takes the rest of the wire's length in
the geometry; a list of segments is scaled to it.  There is no torsion
(translational ports), as for a uniform wire.  ``docs/stiff_wire.md``
(section 8, "In three dimensions") has the derivation and the checks.

The derivation and its checks: :doc:`/los_model` (``docs/los_model.md``).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import sympy as sp

from ..frames import wire_frame
from ..loss import Loss
from . import segments as seg
from .base import Element, Stamp, hyperbolic_arguments, numeric_values, register
from .mass import EZ
from .stiff_wire import SEGMENT_KEYS, TAPER_KEYS, SegmentedStiffWire
from .table import LOSS_KEYS, Key
from .wire import WIRE_KEYS, string_compliances, string_conditioned, string_profile

__all__ = ["Wire3D"]


class Wire3D(Element):
    """A tensioned, axially elastic wire with three displacement components.

    Parameters
    ----------
    name : str
        Element name.
    linear_density : sympy expression
        Mass per unit length ``rho``, kg/m.
    axial_stiffness : sympy expression
        ``Y = E A`` in N (Young's modulus times cross-section).
    gamma_over_rho : sympy expression or sequence of 3
        Viscous damping rate(s) ``gamma_k/rho`` in 1/s for the ``x'``, ``y'``
        (transverse) and ``z'`` (longitudinal) components; one value is used
        for all three.
    tension : sympy expression, optional
        Tension of one wire in N; default: from the statics of the model.
    count : int
        Number of identical wires in parallel.
    loss_angle : Loss or sympy expression
        Loss of the elastic moduli (rad): extension in ``E A``, bending in ``E I``.
    bending : (sympy expression, sympy expression), optional
        ``(E I, radius)`` of one wire (N m^2, m) for clamped bending; ``None``: a string.
    segments : sequence of Segment, optional
        A wire made of uniform segments (top first; each with its radius): then
        ``linear_density``, ``axial_stiffness``, ``loss_angle`` and ``bending``
        are not given (``None``, ``None``, 0, ``None``) but follow from them.
    middle : int, optional
        Index of the segment that takes the rest of the wire's length (a tapered
        fibre's middle); ``None``: the segments' lengths are scaled to it.
    profile : str, optional
        How the segments were given (for ``e2esus info``).

    Notes
    -----
    Ports ``top`` (``z' = 0``) and ``bottom`` (``z' = l``), each with GRF
    components ``x, y, z``.  The geometry (:meth:`set_geometry`) is given by
    the model from the positions of the joined ports.
    """

    type_name = "wire3d"
    port_names = ("top", "bottom")
    dofs = ("x", "y", "z")
    keys = (
        *WIRE_KEYS,
        Key("youngs_modulus", "Pa", "Young's modulus", sign=">0"),
        Key("axial_stiffness", "N", "axial stiffness", sign=">0"),
        Key("count", "", "number of identical wires in parallel", default=1),
        Key("gamma_over_rho", "1/s", "gamma_over_rho (all three components)", default=0, sign=">=0"),
        Key("gamma_over_rho_x", "1/s", "gamma_over_rho_x", sign=">=0"),
        Key("gamma_over_rho_y", "1/s", "gamma_over_rho_y", sign=">=0"),
        Key("gamma_over_rho_z", "1/s", "gamma_over_rho_z (longitudinal)", sign=">=0"),
        Key("transverse", "-", 'transverse model: "string" (ideal) or "stiff" (bending, clamped ends: the '
            "dilution of the loss angle)", default="string"),
        Key("loss_angle", "rad", "loss angle of the elastic moduli: a number or an expression of the parameters and "
            "of f (Hz); default the material's loss (bulk, surface and, in bending, thermoelastic)",
            default=0, sign=">=0"),
        *LOSS_KEYS,
        Key("segments", "-", 'the wire as a list of uniform segments, top first (transverse = "stiff"): tables of '
            "length (m), radius or diameter (m), and optionally material, density (kg/m^3), youngs_modulus (Pa), "
            "loss_angle (rad); the lengths are scaled to the wire's length in the geometry"),
        *TAPER_KEYS,
    )

    @classmethod
    def from_table(cls, ctx, name, table):
        material = ctx.material(table)
        if SegmentedStiffWire.is_segmented(table):
            return cls._from_segments(ctx, name, table, material)
        rho, radius = ctx.section(table, material=material)
        area = None if radius is None else sp.pi * radius**2
        if "youngs_modulus" in table and "axial_stiffness" in table or \
                not ("youngs_modulus" in table or "axial_stiffness" in table or material is not None):
            raise ctx.err("axial_stiffness", "give exactly one of axial_stiffness (E*A, N) or youngs_modulus (Pa)"
                          " (or a material)")
        E = None
        if "axial_stiffness" in table:
            Y = ctx.value(table, "axial_stiffness")
        else:
            if area is None:
                raise ctx.err("youngs_modulus", "youngs_modulus needs the wire's radius or diameter")
            E = ctx.material_value(table, "youngs_modulus", material)
            Y = area * E
        transverse = ctx.choice(table, "transverse", ("string", "stiff"), "string")
        if transverse == "stiff" and (E is None or radius is None):
            raise ctx.err("transverse", 'transverse = "stiff" needs youngs_modulus (or a material) and the radius '
                          "or diameter for the bending stiffness")
        g0 = table.get("gamma_over_rho", 0)
        gammas = [ctx.value(table, f"gamma_over_rho_{c}", default=g0) for c in "xyz"]
        loss = ctx.loss(table, material, "round" if radius is not None else None,
                        None if radius is None else 2 * radius)
        return cls(name, rho, Y, gammas, tension=ctx.value(table, "tension"),
                   count=ctx.integer(table, "count", default=1, what="count"), loss_angle=loss,
                   bending=None if transverse == "string" else (E * sp.pi * radius**4 / 4, radius))

    @classmethod
    def _from_segments(cls, ctx, name, table, material):
        """A wire of segments: ``segments = [...]`` or the tapered-fibre keys (read as for the 1-D stiff wire)."""
        given = "segments" if "segments" in table else next(k.name for k in TAPER_KEYS if k.name in table)
        if ctx.choice(table, "transverse", ("string", "stiff"), "string") != "stiff":
            raise ctx.err(given, 'a wire of segments bends: it needs transverse = "stiff"')
        if "axial_stiffness" in table:
            raise ctx.err("axial_stiffness", "a wire of segments takes its axial stiffness from the segments' "
                          "E A (give youngs_modulus or a material)")
        temperature = ctx.value(table, "temperature") if "temperature" in table else None
        if "segments" in table:
            taper = [k.name for k in TAPER_KEYS if k.name in table]
            if taper:
                raise ctx.err(taper[0], "give either segments or the tapered-fibre keys, not both")
            for k in ("radius", "diameter", "linear_density"):
                if k in table:
                    raise ctx.err(k, "the segments give their own sections; give the radius per segment")
            segments = SegmentedStiffWire._read_segments(ctx, name, table, material, temperature)
            for i, sg in enumerate(segments):
                if sg.radius is None:
                    raise ctx.scoped(f"{name}.segments[{i}]", SEGMENT_KEYS).err(
                        "radius", "a 3-D wire's segment needs radius or diameter (m): its axial stiffness is E A")
            profile, middle = f"{len(segments)} segments", None
        else:
            if "linear_density" in table:
                raise ctx.err("linear_density", "a tapered fibre takes the middle's radius with density or a material")
            segments, profile, middle = SegmentedStiffWire._read_taper(ctx, name, table, material, temperature,
                                                                     None, rest=True)
        g0 = table.get("gamma_over_rho", 0)
        gammas = [ctx.value(table, f"gamma_over_rho_{c}", default=g0) for c in "xyz"]
        out = cls(name, None, None, gammas, tension=ctx.value(table, "tension"),
                  count=ctx.integer(table, "count", default=1, what="count"),
                  segments=segments, middle=middle, profile=profile)
        key = "segments" if middle is None else "end_length"
        out.where = (ctx.source, ctx.key(key), table[key])
        return out

    def __init__(self, name, linear_density, axial_stiffness, gamma_over_rho=0, tension=None, count=1,
                 loss_angle=0, bending=None, segments=None, middle=None, profile=None):
        super().__init__(name)
        #: the segments (:class:`~e2esus.elements.stiff_wire.Segment`, top first) of a wire of segments, or ``None``;
        #: as given: :attr:`pieces` are the ones at the wire's length
        self.segments = None if segments is None else tuple(segments)
        #: index of the segment that takes the rest of the length (the tapered fibre's middle), or ``None``:
        #: all lengths scaled to the wire's
        self.middle = middle
        self.profile = profile
        #: where a length the geometry cannot hold is reported: (model file, dotted key, the key's value)
        self.where = None
        self.pieces = None
        if self.segments is not None:
            if not self.segments or len(self.segments) > seg.MAX_SEGMENTS:
                raise ValueError(f"a wire of segments needs 1 to {seg.MAX_SEGMENTS} segments, got "
                                 f"{len(self.segments)}")
            if bending is not None or loss_angle != 0:
                raise ValueError("a wire of segments takes its bending and losses from the segments")
            linear_density = axial_stiffness = 0     # set with the geometry (set_geometry)
        #: the loss of the elastic moduli (:class:`~e2esus.loss.Loss`): extension in ``E A``, bending in ``E I``
        self.loss = Loss.of(loss_angle)
        #: ``(E I, radius)`` of one wire for clamped bending (``transverse = "stiff"``), or ``None`` (a string)
        self.bending = None if bending is None else (sp.sympify(bending[0]), sp.sympify(bending[1]))
        if isinstance(count, bool) or int(count) != count or count < 1:
            raise ValueError(f"count must be a positive integer, got {count!r}")
        self.count = int(count)
        self.rho = sp.sympify(linear_density)
        self.axial_stiffness = sp.sympify(axial_stiffness)
        if isinstance(gamma_over_rho, (list, tuple)):
            if len(gamma_over_rho) != 3:
                raise ValueError("gamma_over_rho needs 1 or 3 values")
            self.gammas = tuple(sp.sympify(g) for g in gamma_over_rho)
        else:
            self.gammas = (sp.sympify(gamma_over_rho),) * 3
        self.tension = None if tension is None else sp.sympify(tension)
        self.top = self.bottom = None
        self.length = self.rotation = self.direction = None

    # -- geometry ---------------------------------------------------------
    def with_geometry(self, top, bottom, numeric_direction=None):
        """A copy with its equilibrium end positions set (see :meth:`set_geometry`); ``self`` is unchanged."""
        new = self.replace()
        new.set_geometry(top, bottom, numeric_direction)
        return new

    def set_geometry(self, top, bottom, numeric_direction=None):
        """Set the equilibrium end positions (GRF, m, 3x1 sympy matrices).

        Parameters
        ----------
        top, bottom : sympy.Matrix
            Positions of the top and bottom ends.
        numeric_direction : sequence of float, optional
            Numeric unit vector top -> bottom (chooses the ``x'`` reference).
        """
        self.top, self.bottom = top, bottom
        self.rotation, self.length, self.direction = wire_frame(top, bottom, numeric_direction)
        if self.segments is not None:
            self._set_pieces()

    def _set_pieces(self):
        """The segments at the wire's length, its mean linear density and its series axial stiffness.

        The tapered fibre's middle takes the rest of the length; a list of
        segments is scaled to it (unchanged when their lengths sum to it).
        Mean ``rho = sum rho_k l_k / l`` (kg/m: the wire's mass), axial
        stiffness ``E A = l / sum l_k/(E_k A_k)`` (N: the static stretch of
        the segments in series).
        """
        segs = list(self.segments)
        if self.middle is not None:
            rest = self.length - sp.Add(*[sg.length for i, sg in enumerate(segs) if i != self.middle])
            if rest.is_number and not rest > 0:
                raise self._length_error(f"the ends and tapers ({float(self.length - rest):.6g} m) leave no "
                                         f"middle in the wire's length {float(self.length):.6g} m (the distance "
                                         "between its ends)")
            segs[self.middle] = dataclasses.replace(segs[self.middle], length=rest)
        else:
            total = sp.Add(*[sg.length for sg in segs])
            scale = self.length / total
            if sp.simplify(scale - 1) != 0:
                segs = [dataclasses.replace(sg, length=sg.length * scale) for sg in segs]
        self.pieces = tuple(segs)
        self.rho = sp.Add(*[sg.linear_density * sg.length for sg in segs]) / self.length
        self.axial_stiffness = self.length / self._axial_series(None)

    def _length_error(self, message):
        """A one-line :class:`~e2esus.errors.ModelError` naming the file and the key that set the segments."""
        from ..errors import ModelError

        if self.where is None:
            return ModelError("<model>", f"elements.{self.name}", message)
        source, key, value = self.where
        return ModelError(source, key, f"{value!r}: {message}")

    def _axial_series(self, s):
        """``sum l_k/(E_k A_k (1 + i phi_k(s)))`` (m/N) of one wire, the loss in extension (``s = None``: lossless)."""
        out = []
        for sg in self.pieces:
            EA = sg.youngs_modulus * sp.pi * sg.radius**2
            if s is not None and not sg.loss.is_zero:
                EA = EA * (1 + sp.I * sg.loss.angle(s, deformation="extension"))
            out.append(sg.length / EA)
        return sp.Add(*out)

    def _need(self):
        if self.length is None:
            raise ValueError(f"wire {self.name!r} has no geometry yet")
        if self.tension is None:
            raise ValueError(f"wire {self.name!r} has no tension yet")

    def symbols(self):
        syms = set()
        exprs = [self.rho, self.axial_stiffness, *self.gammas, *(self.bending or ())]
        syms |= self.loss.free_symbols()
        for sg in (self.pieces or self.segments or ()):
            syms |= sg.symbols()
        if self.tension is not None:
            exprs.append(self.tension)
        if self.length is not None:
            exprs.extend(list(self.rotation) + [self.length])
        for e in exprs:
            syms |= e.free_symbols
        return syms

    def mass(self):
        if self.length is None:
            raise ValueError(f"wire {self.name!r} has no geometry yet")
        return self.count * self.rho * self.length

    # -- statics: a tension member ------------------------------------------------
    def statics_member(self):
        return ("top", "bottom")

    def statics_rows(self, g, loads):
        return []

    def end_loads(self, g):
        """Static forces (N, GRF) of this member on the bodies at its ``top`` and ``bottom`` ports.

        It pulls the bottom body up along itself with its tension ``t``; the
        top body carries ``t`` plus the member's own weight.
        """
        up = -self.direction
        t = self.count * self.tension
        return {"bottom": t * up, "top": -t * up + self.mass() * g * EZ}

    def axial_compliance(self):
        """Static stretch compliance ``l / (E A)`` (m/N), for statically indeterminate load sharing."""
        return self.length / (self.count * self.axial_stiffness)

    # -- description ------------------------------------------------------------------
    def info(self, num):
        at, al = (num(v) for v in self.wave_speeds())
        length = num(self.length)
        if self.pieces is not None:
            out = self._axis_wire(0).info(num)
            out.pop("gamma_over_rho", None)
            out.update({"direction": [num(c) for c in self.direction], "linear_density": num(self.rho),
                        "axial_stiffness": num(self.axial_stiffness), "wave_speed_longitudinal": al,
                        "gamma_over_rho": [num(g) for g in self.gammas]})
            return out
        return {
            "length": length,
            "count": self.count,
            "direction": [num(c) for c in self.direction],
            "tension": num(self.tension),
            "linear_density": num(self.rho),
            "axial_stiffness": num(self.axial_stiffness),
            "wave_speed_transverse": at,
            "wave_speed_longitudinal": al,
            "gamma_over_rho": [num(g) for g in self.gammas],
            "violin_estimate_hz": [n * at / (2 * length) for n in (1, 2, 3)],
            **self._flexure_info(num, length),
            **self._loss_info(num),
        }

    def _flexure_info(self, num, length):
        """A stiff wire's flexure points (m): the exact clamped-clamped static ``d tanh(l/(2d))`` from each end
        (:func:`e2esus.elements.segments.flexure_points`); none for a string."""
        if self.bending is None or self.tension is None:
            return {}
        from .segments import flexure_points

        top, bottom = flexure_points(num(self.tension), [num(self.bending[0])], [length])
        return {"flexure_point_top": top, "flexure_point_bottom": bottom,
                "length_between_flexure_points": length - top - bottom}

    def _loss_info(self, num):
        if self.loss.is_zero:
            return {}
        out = {"transverse": "stiff" if self.bending is not None else "string"}
        ext = self.loss.describe(num, deformation="extension")
        out["loss_angle"] = ext.pop("loss_angle")
        out.update({f"extension_{k}": v for k, v in ext.items()})
        if self.bending is not None:
            stress = self.tension / (sp.pi * self.bending[1] ** 2)
            bend = self.loss.describe(num, stress, deformation="bending")
            bend.pop("loss_angle")
            out.update({f"bending_{k}": v for k, v in bend.items()})
            out["flexural_length"] = num(sp.sqrt(self.bending[0] / self.tension))
        return out

    # -- modes --------------------------------------------------------------------------
    def mode_energy(self, sub, numeric_Y):
        if self.pieces is not None:
            return self._segmented_energy(sub)
        n = self.count
        stiff = (n * self.tension, n * self.tension, n * self.axial_stiffness)
        # s' = sqrt((s^2 + gamma s) n rho / k) per axis: only s varies, the rest is evaluated once
        v = numeric_values(list(self.gammas) + [n * self.rho / k for k in stiff] + list(stiff)
                     + [n * self.rho, self.length] + list(self.rotation), sub)
        gam, coef, stiff = v[0:3], v[3:6], v[6:9]
        rho, length = v[9].real, v[10].real
        Rot = np.array(v[11:20]).reshape(3, 3).real

        def energy(s, F, y):
            sps = [np.sqrt((s * s + g * s) * c) for g, c in zip(gam, coef)]
            Ft, Fb = Rot @ F[:3], Rot @ F[3:6]
            parts = []
            for k in range(3):
                z, U = string_profile(Ft[k], Fb[k], sps[k], stiff[k], length)
                parts.append(abs(s) ** 2 * rho * float(np.trapezoid(np.abs(U) ** 2, z)))
            k = int(np.argmax(parts))
            return sum(parts), {"z": sps[k] * length, "component": ("x'", "y'", "z'")[k], "parts": parts}

        return energy

    def _segmented_energy(self, sub):
        """Kinetic energy of a wire of segments: the segments' profiles across, the equivalent rod along."""
        n = self.count
        axes = [self._axis_wire(k).numeric_segments(sub) for k in range(2)]
        g, coef, stiff, rho_n, length, *rot = numeric_values([self.gammas[2], self.rho / self.axial_stiffness,
                                                              n * self.axial_stiffness, n * self.rho, self.length,
                                                              *self.rotation], sub)
        Rot = np.array(rot).reshape(3, 3).real
        rho_n, length = rho_n.real, length.real

        def energy(s, F, y):
            sp_ = np.sqrt((s * s + g * s) * coef)
            Ft, Fb = Rot @ F[:3], Rot @ F[3:6]
            parts, phases = [], []
            for k, segs in enumerate(axes):
                e = 0.0
                for z, U, rho in seg.numeric_profile(s, segs, Ft[k] / n, Fb[k] / n):
                    e += n * rho * float(np.trapezoid(np.abs(U) ** 2, z))
                parts.append(abs(s) ** 2 * e)
                phases.append(sum(np.sqrt(complex(r) * (s * s + b * s) / T) * L for T, _EI, r, b, L in segs))
            z, U = string_profile(Ft[2], Fb[2], sp_, stiff, length)
            parts.append(abs(s) ** 2 * rho_n * float(np.trapezoid(np.abs(U) ** 2, z)))
            phases.append(sp_ * length)
            k = int(np.argmax(parts))
            return sum(parts), {"z": phases[k], "component": ("x'", "y'", "z'")[k], "parts": parts}

        return energy

    def pole_arguments(self, s, stamp):
        """The equivalent rod's ``coth``/``csch`` for a wire of segments (its bending poles: :meth:`axis_poles`)."""
        if self.pieces is None:
            return hyperbolic_arguments(stamp.Y)
        n = self.count
        return hyperbolic_arguments(sp.Matrix(string_compliances(s, n * self._axial(s), n * self.rho,
                                                                 self.gammas[2], self.length)))

    def axis_poles(self, sub, w_lo, w_hi):
        """A wire of segments: the free bending modes (rad/s) of its segments (both transverse axes, once)."""
        if self.pieces is None:
            return []
        return sorted(set(self._axis_wire(0).axis_poles(sub, w_lo, w_hi)) |
                      set(self._axis_wire(1).axis_poles(sub, w_lo, w_hi)))

    def mode_label(self, detail, shape):
        n = max(1, int(round(abs(detail["z"]) / np.pi)))
        comp = detail["component"]
        if comp == "z'":
            return f"longitudinal {n} of {self.name}", "longitudinal", n
        return f"violin {n} of {self.name} ({comp})", "violin", n

    def wave_speeds(self):
        """``(a_transverse, a_longitudinal)`` in m/s."""
        self._need()
        return sp.sqrt(self.tension / self.rho), sp.sqrt(self.axial_stiffness / self.rho)

    def compliances(self, s):
        """Preferred-frame end compliances, m/N.

        Returns
        -------
        same, cross : list of 3 sympy expressions
            ``C^same_k`` and ``C^cross_k`` for ``k = x', y', z'``.

        A uniform wire's (its two ends alike); a wire of segments has :meth:`end_compliances`.
        """
        if self.pieces is not None:
            raise TypeError(f"wire {self.name!r} is made of segments: its ends differ, see end_compliances")
        return self._per_axis(string_compliances, s)

    def _axial(self, s):
        """Axial stiffness ``E A (1 + i phi(s))`` of one wire (N), the loss in extension (a wire of segments:
        ``l / sum l_k/(E_k A_k (1 + i phi_k(s)))``)."""
        if self.pieces is not None:
            if all(sg.loss.is_zero for sg in self.pieces):
                return self.axial_stiffness
            return self.length / self._axial_series(s)
        if self.loss.is_zero:
            return self.axial_stiffness
        return self.axial_stiffness * (1 + sp.I * self.loss.angle(s, deformation="extension"))

    def _stiff(self, k):
        """The 1-D clamped stiff wire of transverse axis ``k`` (its bending and loss)."""
        from .stiff_wire import StiffWire

        EI, radius = self.bending
        w = StiffWire(f"{self.name}.{'xy'[k]}", self.length, self.rho, EI / (sp.pi * radius**4 / 4),
                      sp.pi * radius**4 / 4, loss_angle=self.loss, gamma_over_rho=self.gammas[k],
                      tension=self.tension, count=self.count, radius=radius)
        return w

    def _axis_wire(self, k):
        """The 1-D wire of segments of transverse axis ``k`` (its damping rate), kept with its compliances."""
        self._need()
        key = (self.pieces, self.gammas[k], self.tension, self.count)
        cache = self.__dict__.setdefault("_axis_wires", {})
        hit = cache.get(k)
        if hit is None or hit[0] != key:
            same = cache.get(1 - k)
            if same is not None and same[0] == key:
                hit = same
            else:
                hit = (key, SegmentedStiffWire(f"{self.name}.{'xy'[k]}", self.pieces, gamma_over_rho=self.gammas[k],
                                               tension=self.tension, count=self.count, profile=self.profile))
            cache[k] = hit
        return hit[1]

    def end_compliances(self, s):
        """Preferred-frame end compliances of the bundle, m/N, per axis ``x', y', z'``.

        Returns
        -------
        tt, tb, bb, z12, z22 : lists of 3 sympy expressions
            Top, cross (reciprocal) and bottom compliances, and the
            differences ``C_tt - C_tb`` and ``C_tt - 2 C_tb + C_bb`` each in a
            closed form of its own.  A wire of segments bends on its segments
            (:func:`~e2esus.elements.segments.chain_compliances`); its axial
            compliances are the equivalent uniform rod's (stiffness
            :meth:`_axial`, the mean linear density).
        """
        self._need()
        if self.pieces is None:
            same, cross = self.compliances(s)
            _same, odd = self._per_axis(string_conditioned, s)
            return same, cross, list(same), odd, [2 * o for o in odd]
        cols = [self._axis_wire(k).end_compliances(s) for k in range(2)]
        n = self.count
        args = (s, n * self._axial(s), n * self.rho, self.gammas[2], self.length)
        same, cross = string_compliances(*args)
        _same, odd = string_conditioned(*args)
        cols.append((same, cross, same, odd, 2 * odd))
        return tuple(list(c) for c in zip(*cols))

    def _per_axis(self, pair, s):
        """``pair(s, K, rho, gamma/rho, l)`` for the axes ``x', y'`` (``K = T``) and ``z'`` (``K = E A``):
        the two lists of its two results (the clamped stiff wire's for ``x', y'`` if it bends)."""
        self._need()
        n = self.count
        stiff = (n * self.tension, n * self.tension, n * self._axial(s))
        out = []
        for k in range(3):
            if k < 2 and self.bending is not None:
                w = self._stiff(k)
                if pair is string_compliances:
                    out.append(w.compliances(s))
                else:
                    _Q, Z = w.conditioned_stamp(s)
                    out.append((Z[0, 0] / s**2, Z[0, 1] / s**2))
            else:
                out.append(pair(s, stiff[k], n * self.rho, self.gammas[k], self.length))
        first, second = zip(*out)
        return list(first), list(second)

    def conditioned_stamp(self, s):
        """``Q = [[R^T, R^T], [0, -R^T]]``, ``Z = Q^T Y Q = s^2 [[C, O], [O, 2 O]]`` in the wire frame.

        ``R`` rotates GRF components into the wire's preferred frame;
        ``C = diag(C_same)`` and ``O = diag(C_same - C_cross)`` per axis, the
        latter computed directly as ``tanh(s'l/2)/(K s')`` (``K`` the
        tension or the axial stiffness), never as a difference of nearly
        equal terms.
        """
        Rt = self.rotation.T
        Q = sp.Matrix(sp.BlockMatrix([[Rt, Rt], [sp.zeros(3, 3), -Rt]]))
        if self.pieces is not None:
            # top and bottom differ: Q^T Y Q = s^2 [[C_tt, C_tt - C_tb], [C_tt - C_tb, C_tt - 2 C_tb + C_bb]]
            tt, _tb, _bb, z12, z22 = self.end_compliances(s)
            C, O, O2 = sp.diag(*tt), sp.diag(*z12), sp.diag(*z22)
            return Q, s**2 * sp.Matrix(sp.BlockMatrix([[C, O], [O, O2]]))
        same, odd = self._per_axis(string_conditioned, s)
        C, O = sp.diag(*same), sp.diag(*odd)
        Z = s**2 * sp.Matrix(sp.BlockMatrix([[C, O], [O, 2 * O]]))
        return Q, Z

    def damping_symbols(self):
        out = self.loss.damping_symbols()
        for g in self.gammas:
            out |= g.free_symbols
        for sg in (self.pieces or self.segments or ()):
            out |= sg.loss.damping_symbols()
        return out

    def dissipative(self):
        return (any(g != 0 for g in self.gammas) or not self.loss.is_zero
                or any(not sg.loss.is_zero for sg in (self.segments or ())))

    def with_loss_scale(self, scale):
        def scaled(segs):
            return None if segs is None else tuple(dataclasses.replace(sg, loss=sg.loss.scaled(scale)) for sg in segs)

        return self.replace(gammas=tuple(g * scale for g in self.gammas), loss=self.loss.scaled(scale),
                            segments=scaled(self.segments), pieces=scaled(self.pieces))

    def loss_temperature(self):
        for sg in (self.segments or ()):
            t = sg.loss.loss_temperature()
            if t is not None:
                return t
        return self.loss.loss_temperature()

    def replace(self, **attrs):
        new = super().replace(**attrs)
        new.__dict__.pop("_axis_wires", None)
        return new

    def substituted(self, mapping):
        new = copy.copy(self)
        new.__dict__.pop("_axis_wires", None)
        return Element.substituted(new, mapping)

    def __getstate__(self):
        """Pickled without the 1-D wires it built (a model goes to a study's workers as its elements)."""
        state = dict(self.__dict__)
        state.pop("_axis_wires", None)
        return state

    def _grf(self, c):
        if c[0] == c[1]:
            u = self.direction
            uu = u * u.T
            return c[0] * (sp.eye(3) - uu) + c[2] * uu
        R = self.rotation
        return R.T * sp.diag(*c) * R

    def stamp(self, s):
        if self.pieces is not None:
            tt, tb, bb, _z12, _z22 = self.end_compliances(s)
            Yt, Yc, Yb = self._grf(tt), self._grf(tb), self._grf(bb)
            return Stamp(Y=s**2 * sp.Matrix(sp.BlockMatrix([[Yt, Yc], [Yc, Yb]])), B=sp.zeros(6, 0))
        same, cross = self.compliances(s)
        Ys, Yc = self._grf(same), self._grf(cross)
        Y = s**2 * sp.Matrix(sp.BlockMatrix([[Ys, Yc], [Yc, Ys]]))
        return Stamp(Y=Y, B=sp.zeros(6, 0))


register(Wire3D)
