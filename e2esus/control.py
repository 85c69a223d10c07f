r"""Sensors, actuators and feedback loops, closed inside the assembly.

A **sensor** is a named signal that is a linear combination of output
channels (displacements in m, rotations in rad) and of displacement inputs
or drives (the structure's motion), e.g. the top mass's longitudinal
position relative to the structure, ``top.x - ground_x``.  An **actuator**
is a named combination of force or torque inputs (N, N m).  A **loop**
feeds one sensor through a filter ``K(s)`` (N/m or N m/rad) to one
actuator; several loops may share a sensor or an actuator.

Closing the loops
-----------------
With the mechanical system ``T R = A X``, outputs ``o = C_R R + C_X X``,
the actuator matrix ``C_a`` (inputs x actuators) and the sensor weights
``W_o`` (sensors x outputs) and ``W_i`` (sensors x inputs), the measured
sensor signals are

.. math::  y = W_o C_R R + E X_{tot} + n_y,\qquad E = W_o C_X + W_i ,

where ``X_tot = X + C_a u`` is what the inputs actually carry and
``u = \sum_l v_l + n_u`` is every actuator's force: the sum of the outputs
``v_l`` of its loops and a force noise ``n_u``.  Each loop's filter
``K_l = g_l N_l(s)/D_l(s)`` is written as a polynomial row,
``D_l v_l - g_l N_l y_{s(l)} = 0``.  With ``L`` the incidence of loops on
actuators the closed loop is the bordered system

.. math::

    \begin{pmatrix} T & -A C_a L & 0\\ 0 & D & -g N S\\ -W_o C_R & -E C_a L & I \end{pmatrix}
    \begin{pmatrix} R\\ v\\ y \end{pmatrix}
    = \begin{pmatrix} A & A C_a & 0\\ 0 & 0 & 0\\ E & E C_a & I \end{pmatrix}
    \begin{pmatrix} X\\ n_u\\ n_y \end{pmatrix} ,

(``S`` selects each loop's sensor).  Eliminating ``y`` and ``v`` gives the
issue's form ``(T - A_u K C_R) R = (A + A_u K C_X) X`` with
``A_u = A C_a L``: the loops enter the same sparse solve and the same
compiled evaluator as the mechanics.  ``T`` is no longer symmetric.

Its determinant is ``det T * prod_l D_l * det(I - K P)`` with ``P`` the
plant from the loops' outputs to their sensors: the closed-loop poles are
the zeros of an analytic function that, at zero loop gains, reduces to the
mechanical modes and the filters' own poles (where the mode finder starts
its continuation, :mod:`e2esus.analysis.modes`).

Sign convention: ``u = K y`` (positive feedback as written); a loop's
open-loop gain is ``G = -K P`` so that the return difference is ``1 + G``
and the margins have their usual meaning (:mod:`e2esus.analysis.loops`).
A velocity damper on a force actuator therefore has ``K = -c s`` (N s/m).

Filters
-------
:func:`zpk` takes zeros and poles as frequencies in Hz, as the detector's
real-time control software does: a real root ``f`` is the factor
``(1 + s/(2 pi f))`` (a root at ``s = -2 pi f``); a pair ``{f, q}`` is
``(1 + s/(w q) + s^2/w^2)`` with ``w = 2 pi f``; a root at ``0`` is
``s/(2 pi)`` (rad/s per Hz).  The gain ``k`` is the filter's magnitude at
``norm_hz`` (``|K(2 pi i norm_hz)| = |k|``, with the sign of ``k``), or the
product's own scale if ``norm_hz`` is not given (the DC gain for filters
without roots at 0).  Every number (gain, root frequencies, Q) becomes a
parameter of the model, named ``LOOP_gain``, ``LOOP_zero0_hz``,
``LOOP_pole1_q`` ..., so a gain scan or a pole move never recompiles.

Loops that run at a sample rate (filter-file sections, discretised zpk
designs, the converters) are :mod:`e2esus.digital`; a model file's tables
are read by :mod:`e2esus.loop_tables`.

The derivation and its checks: :doc:`/control` (``docs/control.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .errors import ChannelError, ModelError

__all__ = ["Actuator", "Control", "Filter", "Loop", "Sensor", "close_loops", "zpk"]

_TWO_PI = 2 * sp.pi


@dataclass(frozen=True)
class Sensor:
    """A sensor signal: ``sum(weight * channel)`` over output channels and displacement inputs/drives.

    Parameters
    ----------
    name : str
        Sensor name; its signal is the output ``sensor.NAME`` and its noise
        the input ``sensor_noise.NAME`` (same unit).
    terms : dict
        ``{channel: weight}``; a channel is an output (``"top.x"``), an input
        (``"top.x"`` of a displacement source) or a drive (``"ground_x"``).
        Weights are numbers or sympy expressions of the parameters.
    unit : str, optional
        The signal's unit (``"m"`` or ``"rad"``); needed only when the
        terms' channels have different units (a rotation times a lever arm).
    """

    name: str
    terms: dict
    unit: str | None = None


@dataclass(frozen=True)
class Actuator:
    """An actuator: the force/torque combination ``sum(weight * input)``, driven by its loops.

    Parameters
    ----------
    name : str
        Actuator name; its force is the output ``actuator.NAME`` (N or N m)
        and its force noise the input ``actuator_noise.NAME``.
    terms : dict
        ``{input channel: weight}`` over force (N) or torque (N m) inputs.
    unit : str, optional
        The drive's unit (``"N"``, ``"N m"``, ``"A"`` ...); needed only when the
        terms mix forces and torques (a force at a point with its lever arm).
    """

    name: str
    terms: dict
    unit: str | None = None


@dataclass(frozen=True)
class Filter:
    """A loop filter ``K(s) = gain * scale * N(s) / D(s)``: rational, or entire ``N``, ``D`` for a digital one.

    Attributes
    ----------
    num, den : sympy.Expr
        Polynomials in :data:`s` (their coefficients may hold parameters);
        for a digital filter entire functions of ``s`` (:mod:`e2esus.digital`).
    gain : sympy.Expr
        The gain symbol or expression (``|K|`` at ``norm_hz`` when that is given).
    scale : sympy.Expr
        ``1/|N/D|`` at ``norm_hz`` (or 1).
    parameters : dict
        ``{Symbol: value}`` of the numbers the filter made into parameters.
    zeros, poles : tuple
        The roots as given (Hz; pairs as ``(f, q)``), for reports.
    norm_hz : float or None
        Normalisation frequency, Hz.
    roots : tuple
        ``(zeros, poles)`` as parsed by :func:`zpk` (``("real", f)``, ``("pair", f, q)``,
        ``("origin",)`` with parameter symbols), for discretising the design.
    digital : DigitalSpec or None
        What makes the filter digital (:class:`e2esus.digital.DigitalSpec`: sample
        rate, ``H(z)`` alone, its poles, delay and hold).
    converters : tuple of Filter
        The anti-aliasing and anti-imaging filters of a digital loop (their poles are the filter's too).
    """

    num: sp.Expr
    den: sp.Expr
    gain: sp.Expr
    scale: sp.Expr = sp.Integer(1)
    parameters: dict = field(default_factory=dict)
    zeros: tuple = ()
    poles: tuple = ()
    norm_hz: float | None = None
    roots: tuple = ()
    digital: object = None
    converters: tuple = ()

    @property
    def expr(self):
        """``K(s)`` as one sympy expression."""
        return self.gain * self.scale * self.num / self.den

    def __call__(self, f, values=None):
        """``K(2 pi i f)`` for frequencies ``f`` (Hz), parameters ``values`` ``{Symbol or name: value}``.

        Returns
        -------
        ndarray
            Complex, units of the loop (N/m, N m/rad ...).
        """
        from .assembly import S

        sub = {**{k: float(v) for k, v in self.parameters.items()}}
        for k, v in (values or {}).items():
            sub[k if isinstance(k, sp.Symbol) else sp.Symbol(str(k), positive=True)] = float(v)
        e = self.expr
        syms = sorted(e.free_symbols - {S}, key=str)
        byname = {str(k): v for k, v in sub.items()}
        missing = [str(x) for x in syms if str(x) not in byname]
        if missing:
            raise ModelError("<model>", "loops", f"filter needs values of {', '.join(missing)}")
        fn = sp.lambdify([S, *syms], e, modules="numpy")
        f = np.asarray(f, dtype=float)
        return np.asarray(fn(2j * np.pi * f, *[byname[str(x)] for x in syms]), dtype=complex) * np.ones(f.shape)

    def with_gain(self, gain):
        """The same filter with another gain symbol or expression."""
        return Filter(self.num, self.den, sp.sympify(gain), self.scale, dict(self.parameters), self.zeros,
                      self.poles, self.norm_hz, self.roots, self.digital, self.converters)

    def pole_values(self, values):
        """The filter's poles (roots of ``D``) in rad/s for parameter values ``{Symbol: value}``.

        A digital filter's (``digital`` set) are ``fs log z_k`` of its ``H(z)``
        (principal branch, :func:`e2esus.digital.discrete_poles`) and those of its
        anti-aliasing and anti-imaging filters.
        """
        from .assembly import S

        if self.digital is not None:
            out = self.digital.pole_values(values)
            for c in self.converters:
                out += c.pole_values(values)
            return out
        if self.roots:
            # from the roots as given: exact (a real pole exactly real), not the rounding of the expanded
            # polynomial's roots
            # (and those of the hardware joined after it: ``den`` is their product)
            out = [r for root in self.roots[1] for r in _root_values(root, values)]
            for c in self.converters:
                out += c.pole_values(values)
            return out
        d = sp.Poly(self.den.xreplace({k: sp.Float(float(v)) for k, v in values.items()}), S)
        return [complex(r) for r in np.roots([complex(c) for c in d.all_coeffs()])] if d.degree() > 0 else []

    def den_function(self, values):
        """``D(s)`` for parameter values ``{Symbol: value}``: a function of complex ``s`` (rad/s).

        Returns
        -------
        callable
            ``D(s) -> complex``; a polynomial for analog filters, an entire function for digital ones.
        """
        from .assembly import S

        d = self.den.xreplace({k: sp.Float(float(v)) for k, v in values.items()})
        if self.digital is None:
            coeffs = tuple(complex(c) for c in sp.Poly(d, S).all_coeffs())

            def horner(s):
                # (the secant's D divides several of these out at every point: Horner on Python complex numbers,
                # the same operations as np.polyval without its array conversion)
                s, v = complex(s), 0j
                for c in coeffs:
                    v = v * s + c
                return v

            return horner
        fn = sp.lambdify([S], d, modules="numpy")
        return lambda s: complex(fn(complex(s)))

    @classmethod
    def from_transfer_function(cls, tf, name="loop", norm_hz=None):
        """A filter from a SISO :class:`control.TransferFunction` (numerator/denominator in ``s``, rad/s).

        Its coefficients are fixed numbers; the gain becomes the parameter
        ``NAME_gain`` (default 1, or ``|tf|`` at ``norm_hz`` if that is given).
        """
        from .assembly import S

        num, den = tf.num[0][0] if hasattr(tf, "num") else tf[0], tf.den[0][0] if hasattr(tf, "den") else tf[1]
        num, den = np.atleast_1d(np.asarray(num, dtype=float)), np.atleast_1d(np.asarray(den, dtype=float))
        if getattr(tf, "ninputs", 1) != 1 or getattr(tf, "noutputs", 1) != 1:
            raise ModelError("<model>", f"loops.{name}", "a loop filter is a SISO transfer function")
        if not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)) or not np.any(den != 0):
            raise ModelError("<model>", f"loops.{name}", "transfer function coefficients must be finite, "
                             "with a non-zero denominator")
        c = float(np.max(np.abs(den)))
        N = sum(sp.Float(x / c) * S**k for k, x in enumerate(num[::-1]))
        D = sum(sp.Float(x / c) * S**k for k, x in enumerate(den[::-1]))
        g = sp.Symbol(f"{name}_gain", real=True)
        if norm_hz is not None:
            w = 2j * math.pi * float(norm_hz)
            mag = abs(np.polyval(num, w) / np.polyval(den, w))
            scale = sp.Float(1.0 / mag)
            return cls(N, D, g, scale, {g: mag}, norm_hz=float(norm_hz))
        return cls(N, D, g, sp.Integer(1), {g: 1.0})


def _root_values(root, values):
    """The roots (rad/s) of one factor of :func:`_root_factor` for parameter values ``{Symbol: value}``.

    ``("real", f)``: ``-2 pi f``; ``("pair", f, q)``: the roots of ``s^2 + (w/q) s + w^2``, ``w = 2 pi f``:
    ``w (-1/(2q) +- i sqrt(1 - 1/(4q^2)))`` for ``q > 1/2``, two real ones below (the smaller from the
    product ``w^2``, without cancellation); ``("origin",)``: ``0``.
    """
    if root[0] == "origin":
        return [0j]

    def num(x):
        return float(sp.sympify(x).xreplace({k: sp.Float(float(v)) for k, v in values.items()}))

    w = 2 * math.pi * num(root[1])
    if root[0] == "real":
        return [complex(-w, 0.0)]
    q = num(root[2])
    if 4 * q * q > 1:
        re, im = -w / (2 * q), w * math.sqrt(1 - 1 / (4 * q * q))
        return [complex(re, im), complex(re, -im)]
    big = -w / (2 * q) - w * math.sqrt(max(1 / (4 * q * q) - 1, 0.0))
    return [complex(big, 0.0), complex(w * w / big, 0.0)]


def _root_factor(root, s):
    """``(factor(s), |factor(i w_n)|(w_n))`` of one root; ``root`` is ``("origin",)``, ``("real", f)`` or ``("pair", f, q)``."""
    if root[0] == "origin":
        return s / _TWO_PI, lambda wn: wn / _TWO_PI
    if root[0] == "real":
        w = _TWO_PI * root[1]
        return 1 + s / w, lambda wn: sp.sqrt(1 + (wn / w) ** 2)
    w, q = _TWO_PI * root[1], root[2]
    return 1 + s / (w * q) + s**2 / w**2, lambda wn: sp.sqrt((1 - wn**2 / w**2) ** 2 + (wn / (w * q)) ** 2)


def zpk(zeros=(), poles=(), gain=1.0, norm_hz=None, name="loop", source="<model>"):
    """A filter from zeros and poles in Hz (the real-time control software's convention).

    Parameters
    ----------
    zeros, poles : sequence
        Roots as frequencies (Hz): a number ``f`` is a real root at
        ``s = -2 pi f`` (``0``: at the origin); ``(f, q)`` or ``{"f": f, "q": q}``
        a complex pair of natural frequency ``f`` (Hz) and quality factor
        ``q``.  Numbers may also be sympy expressions or Symbols (then they
        are used as given); plain numbers become parameters
        ``NAME_zero0_hz``, ``NAME_pole1_q`` ...
    gain : float or sympy.Expr
        The filter's magnitude at ``norm_hz`` (signed), or its scale
        without ``norm_hz``; units of the loop (N/m, N m/rad).  Becomes the
        parameter ``NAME_gain``.
    norm_hz : float, optional
        Frequency (Hz) where ``|K| = |gain|``.
    name : str
        The loop's name (prefix of the parameters).

    Returns
    -------
    Filter
    """
    from .assembly import S

    params = {}

    def number(v, pname, key, what, positive=True):
        if isinstance(v, sp.Basic):
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(source, key, f"{what} must be a finite number, got {v!r}")
        if positive and v <= 0:
            raise ModelError(source, key, f"{what} must be > 0, got {v!r}")
        sym = sp.Symbol(pname, positive=True) if positive else sp.Symbol(pname, real=True)
        params[sym] = float(v)
        return sym

    def roots(items, kind):
        out, given = [], []
        if not isinstance(items, (list, tuple)):
            raise ModelError(source, f"loops.{name}.{kind}s", f"must be a list of frequencies (Hz), got {items!r}")
        for k, r in enumerate(items):
            key = f"loops.{name}.{kind}s[{k}]"
            if isinstance(r, dict):
                extra = set(r) - {"f", "q"}
                if extra or "f" not in r or "q" not in r:
                    raise ModelError(source, key, f"a complex pair is {{f = Hz, q = Q}}, got {r!r}")
                r = (r["f"], r["q"])
            if isinstance(r, (list, tuple)):
                if len(r) != 2:
                    raise ModelError(source, key, f"a complex pair is (f, q), got {r!r}")
                f = number(r[0], f"{name}_{kind}{k}_hz", key, f"{kind} frequency (Hz)")
                q = number(r[1], f"{name}_{kind}{k}_q", key, f"{kind} quality factor")
                out.append(("pair", f, q))
                given.append((r[0], r[1]))
            elif isinstance(r, (int, float)) and not isinstance(r, bool) and r == 0:
                out.append(("origin",))
                given.append(0.0)
            else:
                out.append(("real", number(r, f"{name}_{kind}{k}_hz", key, f"{kind} frequency (Hz)")))
                given.append(r)
        return out, tuple(given)

    zs, zgiven = roots(zeros, "zero")
    ps, pgiven = roots(poles, "pole")
    num, den = sp.Integer(1), sp.Integer(1)
    mag = sp.Integer(1)
    if norm_hz is not None and (isinstance(norm_hz, bool) or not isinstance(norm_hz, (int, float))
                                or not math.isfinite(norm_hz) or norm_hz <= 0):
        raise ModelError(source, f"loops.{name}.norm_hz", f"must be a frequency > 0 (Hz), got {norm_hz!r}")
    wn = None if norm_hz is None else _TWO_PI * sp.Float(float(norm_hz))
    for r in zs:
        fac, m = _root_factor(r, S)
        num *= fac
        if wn is not None:
            mag *= m(wn)
    for r in ps:
        fac, m = _root_factor(r, S)
        den *= fac
        if wn is not None:
            mag /= m(wn)
    g = number(gain, f"{name}_gain", f"loops.{name}.gain", "loop gain", positive=False)
    return Filter(sp.expand(num), sp.expand(den), g, sp.Integer(1) / mag if wn is not None else sp.Integer(1),
                  params, zgiven, pgiven, None if norm_hz is None else float(norm_hz), (tuple(zs), tuple(ps)))


@dataclass(frozen=True)
class Loop:
    """One feedback loop: ``actuator += K(s) * sensor``.

    Parameters
    ----------
    name : str
        Loop name (prefix of its filter's parameters; ``LOOP_gain`` is its gain).
    sensor, actuator : str
        Names of a :class:`Sensor` and an :class:`Actuator` of the same :class:`Control`.
    filter : Filter
        ``K(s)``, actuator unit per sensor unit (N/m ...).
    """

    name: str
    sensor: str
    actuator: str
    filter: Filter

    @property
    def gain_symbol(self):
        """The parameter that scales the whole loop (``0`` opens it)."""
        return self.filter.gain


@dataclass(frozen=True)
class Control:
    """Sensors, actuators and loops of a model (immutable; edit with :meth:`with_loop` ...).

    Parameters
    ----------
    sensors : dict
        ``{name: Sensor}``.
    actuators : dict
        ``{name: Actuator}``.
    loops : dict
        ``{name: Loop}``.
    """

    sensors: dict = field(default_factory=dict)
    actuators: dict = field(default_factory=dict)
    loops: dict = field(default_factory=dict)

    @property
    def parameters(self):
        """``{Symbol: value}`` of every loop's own parameters (gains, root frequencies, Q)."""
        out = {}
        for lp in self.loops.values():
            out.update(lp.filter.parameters)
        return out

    def with_loop(self, loop):
        """A copy with ``loop`` added or replaced (same name)."""
        return Control(dict(self.sensors), dict(self.actuators), {**self.loops, loop.name: loop})

    def without_loop(self, name):
        """A copy without the loop ``name``."""
        return Control(dict(self.sensors), dict(self.actuators), {k: v for k, v in self.loops.items() if k != name})

    def with_sensor(self, sensor):
        """A copy with ``sensor`` added or replaced."""
        return Control({**self.sensors, sensor.name: sensor}, dict(self.actuators), dict(self.loops))

    def with_actuator(self, actuator):
        """A copy with ``actuator`` added or replaced."""
        return Control(dict(self.sensors), {**self.actuators, actuator.name: actuator}, dict(self.loops))

    def describe(self):
        """JSON-ready summary: every sensor's and actuator's terms and every loop's filter (as given).

        Returns
        -------
        dict
            ``{"sensors": {name: {channel: weight}}, "actuators": ..., "loops": {name: {...}}}``
            with weights as text.
        """
        loops = {}
        for n, lp in self.loops.items():
            f = lp.filter
            loops[n] = {"sensor": lp.sensor, "actuator": lp.actuator, "zeros_hz": [str(z) for z in f.zeros],
                        "poles_hz": [str(p) for p in f.poles], "gain": str(f.gain), "norm_hz": f.norm_hz,
                        "parameters": {str(k): v for k, v in f.parameters.items()}}
            if f.digital is not None:
                d = f.digital
                loops[n].update({"sample_rate": d.sample_rate, "delay": d.delay, "hold": d.hold,
                                 "discretisation": "prewarped bilinear" if d.kind == "bilinear" else "filter file"})
                if d.kind == "file":
                    loops[n].update({"file": d.file, "module": d.module, "sections": [x.index for x in d.sections]})
        return {"sensors": {n: {ch: str(w) for ch, w in s.terms.items()} for n, s in self.sensors.items()},
                "actuators": {n: {ch: str(w) for ch, w in a.terms.items()} for n, a in self.actuators.items()},
                "loops": loops}

    def structure_drives(self, outputs, inputs):
        """The drives the sensors read (terms that are neither outputs nor inputs), in order of first use.

        A sensor term naming a drive (``ground_x``) reads the structure's
        motion itself: the closed loop gets an input ``structure.NAME`` that
        feeds only the sensors, and the model's drive ``NAME`` moves it with
        weight 1 together with its mechanical inputs.  (The structure's
        rotation about an axis through every suspension point moves no
        mechanical input, but it moves a sensor mounted at a lever arm.)
        """
        out = []
        for sen in self.sensors.values():
            for ch in sen.terms:
                if ch not in outputs and ch not in inputs and ch not in out:
                    out.append(ch)
        return out

    def gain_names(self, loops=None):
        """Names of the gain parameters of ``loops`` (default all)."""
        names = self.loops if loops is None else loops
        out = []
        for n in names:
            if n not in self.loops:
                raise ChannelError("<model>", "loops", f"unknown loop {n!r} (known: {', '.join(self.loops) or 'none'})")
            g = self.loops[n].filter.gain
            if not isinstance(g, sp.Symbol):
                raise ModelError("<model>", f"loops.{n}.gain", f"the gain {g} is an expression, not one parameter")
            out.append(str(g))
        return out

    def check(self, source, outputs, inputs, input_units, output_units, drives):
        """Raise :class:`ModelError` for unknown channels, mixed units or loops naming unknown sensors/actuators.

        Returns
        -------
        (dict, dict)
            Units of the sensors and of the actuators.
        """
        s_units, a_units = {}, {}
        for sn, sen in self.sensors.items():
            if not sen.terms:
                raise ModelError(source, f"sensors.{sn}", "a sensor needs at least one channel")
            units = set()
            for ch in sen.terms:
                if ch in outputs:
                    units.add(output_units[outputs.index(ch)])
                elif ch in inputs and input_units[inputs.index(ch)] in ("m", "rad"):
                    units.add(input_units[inputs.index(ch)])
                elif ch in drives:
                    units.add(drives[ch])
                else:
                    raise ChannelError(source, f"sensors.{sn}.{ch}",
                                       "not an output channel, displacement input or drive of the model")
            if sen.unit is not None:
                if sen.unit not in ("m", "rad"):
                    raise ModelError(source, f"sensors.{sn}.unit", f"must be \"m\" or \"rad\", got {sen.unit!r}")
                s_units[sn] = sen.unit
                continue
            if len(units) > 1:
                raise ModelError(source, f"sensors.{sn}", f"mixes channels in {', '.join(sorted(units))} "
                                 "(weights with lever arms): say which unit the signal has, unit = \"m\"")
            s_units[sn] = units.pop()
        for an, act in self.actuators.items():
            if not act.terms:
                raise ModelError(source, f"actuators.{an}", "an actuator needs at least one input")
            units = set()
            for ch in act.terms:
                if ch not in inputs or input_units[inputs.index(ch)] not in ("N", "N m"):
                    raise ChannelError(source, f"actuators.{an}.{ch}", "not a force or torque input of the model")
                units.add(input_units[inputs.index(ch)])
            if act.unit is not None:
                a_units[an] = act.unit
                continue
            if len(units) > 1:
                raise ModelError(source, f"actuators.{an}", f"mixes units {', '.join(sorted(units))}")
            a_units[an] = units.pop()
        for ln, lp in self.loops.items():
            if lp.sensor not in self.sensors:
                raise ModelError(source, f"loops.{ln}.sensor", f"unknown sensor {lp.sensor!r} "
                                 f"(known: {', '.join(self.sensors) or 'none'})")
            if lp.actuator not in self.actuators:
                raise ModelError(source, f"loops.{ln}.actuator", f"unknown actuator {lp.actuator!r} "
                                 f"(known: {', '.join(self.actuators) or 'none'})")
        return s_units, a_units


def close_loops(mech, control, drives, source="<model>"):
    """The closed-loop :class:`~e2esus.assembly.Assembly` of a mechanical one (every numeric form too).

    Parameters
    ----------
    mech : Assembly
        The mechanical assembly (not changed).
    control : Control
        Sensors, actuators and loops.
    drives : dict
        ``{drive name: ({input: weight expression}, unit)}`` the sensors may use.
    source : str
        Model file for messages.

    Returns
    -------
    Assembly
        Unknowns ``R`` (as in ``mech``), then ``loop.NAME`` (each loop's
        output, N) and ``sensor.NAME``; inputs ``mech.inputs`` then
        ``actuator_noise.NAME``, ``sensor_noise.NAME`` and ``structure.DRIVE``
        (the structure's motion the sensors read, see
        :meth:`Control.structure_drives`); outputs
        ``mech.outputs`` then ``sensor.NAME`` and ``actuator.NAME``.
        Parameters: ``mech.parameters`` then the loops' own.
    """
    from .assembly import Assembly

    inputs, outputs = list(mech.inputs), list(mech.outputs)
    s_units, a_units = control.check(source, outputs, inputs, list(mech.input_units), list(mech.output_units),
                                     {k: u for k, (_, u) in drives.items()})
    sens, acts, loops = list(control.sensors), list(control.actuators), list(control.loops)
    m = len(inputs)
    # actuator matrix C_a (inputs x actuators), sensor weights on outputs and inputs
    Ca = sp.zeros(m, len(acts))
    for a, an in enumerate(acts):
        for ch, w in control.actuators[an].terms.items():
            Ca[inputs.index(ch), a] += w
    Wo = sp.zeros(len(sens), len(outputs))
    Wi = sp.zeros(len(sens), m)
    structure = control.structure_drives(outputs, inputs)     # drives the sensors read directly
    Ws = sp.zeros(len(sens), len(structure))
    for k, sn in enumerate(sens):
        for ch, w in control.sensors[sn].terms.items():
            if ch in outputs:
                Wo[k, outputs.index(ch)] += w
            elif ch in inputs:
                Wi[k, inputs.index(ch)] += w
            else:
                Ws[k, structure.index(ch)] += w
    Lmap = sp.zeros(len(acts), len(loops))
    Ssel = sp.zeros(len(loops), len(sens))
    for l, ln in enumerate(loops):
        lp = control.loops[ln]
        Lmap[acts.index(lp.actuator), l] = 1
        Ssel[l, sens.index(lp.sensor)] = 1
    params = tuple(mech.parameters) + tuple(p for p in control.parameters if p not in mech.parameters)

    def form(F):
        if F is None:
            return None
        n = F.T.rows
        nl, ns = len(loops), len(sens)
        AC = F.A * Ca                          # (n x actuators)
        E = Wo * F.C_X + Wi                    # (sensors x inputs)
        EC = E * Ca
        T = sp.zeros(n + nl + ns, n + nl + ns)
        T[:n, :n] = F.T
        T[:n, n:n + nl] = -AC * Lmap
        for l, ln in enumerate(loops):
            flt = control.loops[ln].filter
            T[n + l, n + l] = flt.den
            T[n + l, n + nl + sens.index(control.loops[ln].sensor)] = -flt.gain * flt.scale * flt.num
        T[n + nl:, :n] = -Wo * F.C_R
        T[n + nl:, n:n + nl] = -EC * Lmap
        T[n + nl:, n + nl:] = sp.eye(ns)
        na, nst = len(acts), len(structure)
        A = sp.zeros(n + nl + ns, m + na + ns + nst)
        A[:n, :m] = F.A
        A[:n, m:m + na] = AC
        A[n + nl:, :m] = E
        A[n + nl:, m:m + na] = EC
        A[n + nl:, m + na:m + na + ns] = sp.eye(ns)
        A[n + nl:, m + na + ns:] = Ws
        p = len(outputs)
        CR = sp.zeros(p + ns + na, n + nl + ns)
        CR[:p, :n] = F.C_R
        CR[:p, n:n + nl] = F.C_X * Ca * Lmap
        CR[p:p + ns, n + nl:] = sp.eye(ns)
        CR[p + ns:, n:n + nl] = Lmap
        CX = sp.zeros(p + ns + na, m + na + ns + nst)
        CX[:p, :m] = F.C_X
        CX[:p, m:m + na] = F.C_X * Ca
        CX[p + ns:, m:m + na] = sp.eye(na)
        new = Assembly(
            T=T, A=A, C_R=CR, C_X=CX, s=F.s, parameters=params,
            unknowns=tuple(F.unknowns) + tuple(f"loop.{ln}" for ln in loops) + tuple(f"sensor.{sn}" for sn in sens),
            inputs=tuple(inputs) + tuple(f"actuator_noise.{an}" for an in acts)
            + tuple(f"sensor_noise.{sn}" for sn in sens) + tuple(f"structure.{d}" for d in structure),
            outputs=tuple(outputs) + tuple(f"sensor.{sn}" for sn in sens) + tuple(f"actuator.{an}" for an in acts),
            blocks=F.blocks, output_units=tuple(F.output_units) + tuple(s_units[sn] for sn in sens)
            + tuple(a_units[an] for an in acts),
            input_units=tuple(F.input_units) + tuple(a_units[an] for an in acts) + tuple(s_units[sn] for sn in sens)
            + tuple(drives[d][1] for d in structure),
            functions=F.functions, stamps=F.stamps)
        new.joint_map = F.joint_map
        return new

    out = form(mech)
    out.conditioned = form(mech.conditioned)
    out.bordered = form(mech.bordered)
    return out
