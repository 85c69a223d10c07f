r"""Suspension thermal noise from the fluctuation-dissipation theorem.

A degree of freedom ``x`` (an output channel, or a weighted combination
``x = sum_i w_i x_i`` of outputs) has the one-sided displacement power
spectral density

.. math::  S_x(f) = \frac{4 k_B T}{\omega}\,\bigl|\operatorname{Im} H_{xF}(i\omega)\bigr| ,

where ``H_xF = w^T H w`` is the driving-point compliance (m/N) of the force
conjugate to ``x``: the same combination ``F = sum_i w_i F_i`` of the
forces conjugate to the outputs (:meth:`Element.conjugate_inputs
<e2esus.elements.base.Element.conjugate_inputs>`).  ``H`` is e2esus's exact
response, so the dilution of a fibre's loss by gravity, the violin modes and
the blades' vertical resonances are all in it; nothing is approximated by a
lumped chain.

Breakdown by element
--------------------
Every dissipative element has a loss switch ``loss__NAME`` (a parameter,
1 on, 0 off) in the model's :attr:`~e2esus.model.Model.noise_view`: losses
that are not parameters (a material's) carry it in the model itself, and an
element's own loss parameters (``gamma``, ``phi``) are replaced in the view,
in that element alone, by ``gamma__NAME = gamma * loss__NAME``.  The
contribution of element ``e`` is the noise with *its* losses alone, the
others lossless:

.. math::  S_e = \frac{4 k_B T_e}{\omega}\,\bigl|\operatorname{Im} H^{(e)}_{xF}\bigr| ,

at the element's own temperature ``T_e``.  On the imaginary axis the
lossless compliance is real; expanding ``H`` in the ``i phi_e``, a product of
two of them is real, so ``Im H`` has first-order terms, one per element, and
then terms of third order: ``sum_e S_e = S_x (1 + O(phi^2))`` away from
resonances (2.5e-11 at 5 Hz for the 1-D quad's 2e-4 steel wires, measured in
``tests/test_thermal_noise.py``).  At a resonance shared by
several elements the alone-contributions do not add up (each alone has the
resonance's peak with a smaller width); the total is then the exact FDT
figure.  With different temperatures the total is the sum of the
contributions (the FDT with one temperature does not apply to the whole).

The loss switches and the temperatures are parameters of the compiled
evaluator: the breakdown of a model with ``n`` dissipative elements costs
``n + 1`` response sweeps of one evaluator (the view's, built once; for a
model whose losses are all materials' the model's own).

Closed loops
------------
The noise is that of the mechanics, loops open (:attr:`Model.plant
<e2esus.model.Model.plant>`): an active damping loop does not add thermal
noise but shapes it, and the fluctuation-dissipation theorem does not hold
for the closed loop's response.

The derivation and its checks: :doc:`/thermal_noise` (``docs/thermal_noise.md``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..errors import ChannelError, ModelError, ParameterError
from ..loss import BOLTZMANN, DEFAULT_TEMPERATURE

__all__ = ["ThermalNoise", "thermal_noise", "parse_output"]


def parse_output(model, output):
    """``{output channel: weight}`` of ``output`` (a channel name, or a dict of weights).

    Raises :class:`~e2esus.errors.ChannelError` for an unknown channel and
    for one without a conjugate force input.
    """
    if isinstance(output, str):
        weights = {output: 1.0}
    elif isinstance(output, dict) and output:
        weights = {}
        for k, v in output.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ChannelError(model.source, "noise.output", f"weight of {k!r} must be a finite number, got {v!r}")
            weights[str(k)] = float(v)
    else:
        raise ChannelError(model.source, "noise.output", f"give an output channel or {{channel: weight}}, "
                           f"got {output!r}")
    conj = {}
    for el in model.elements:
        conj.update(el.conjugate_inputs())
    plant = model.plant
    for ch in weights:
        if ch not in plant.outputs:
            raise ChannelError(model.source, "noise.output", f"unknown output channel {ch!r} "
                               f"(known: {', '.join(plant.outputs)})")
        if ch not in conj or conj[ch] not in plant.inputs:
            raise ChannelError(model.source, "noise.output", f"{ch!r} has no conjugate force input: give its "
                               "mass a force (force = \"NAME\") or its rigid body actuators = true")
    return weights, [conj[ch] for ch in weights]


@dataclass
class ThermalNoise:
    """Thermal noise of one degree of freedom: the total and every element's contribution.

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz.
    total : ndarray
        Amplitude spectral density of the total (``unit``, e.g. m/sqrt(Hz)).
    contributions : dict
        ``{element: ASD}`` of every dissipative element's losses alone.
    output : dict
        ``{channel: weight}`` of the degree of freedom.
    temperatures : dict
        ``{element: K}`` used in the fluctuation-dissipation theorem.
    uniform : bool
        All temperatures are equal (the total is then the exact FDT figure).
    unit : str
        ``"m/sqrt(Hz)"`` (displacement) or ``"1/sqrt(Hz)"`` (strain).
    model : str
        The model's name.
    """

    f: np.ndarray
    total: np.ndarray
    contributions: dict
    output: dict
    temperatures: dict
    uniform: bool
    unit: str = "m/sqrt(Hz)"
    model: str = ""
    notes: list = field(default_factory=list)

    @property
    def sum_of_contributions(self):
        """ASD of the incoherent sum of the contributions (``unit``)."""
        if not self.contributions:
            return np.zeros_like(self.f)
        return np.sqrt(sum(c**2 for c in self.contributions.values()))

    def to_strain(self, length, count=1):
        """The noise as strain for ``count`` incoherent test masses on arms of ``length`` (m).

        ``h = sqrt(count) x / L``: 4 for a Michelson with Fabry-Perot arms
        (two test masses per arm).
        """
        if not (isinstance(length, (int, float)) and length > 0 and math.isfinite(length)):
            raise ParameterError(self.model, "noise.strain", f"arm length must be a positive number (m), got {length!r}")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ParameterError(self.model, "noise.count", f"test-mass count must be a positive integer, got {count!r}")
        if self.unit != "m/sqrt(Hz)":
            raise ParameterError(self.model, "noise.strain", "the noise is already a strain")
        k = math.sqrt(count) / length
        return ThermalNoise(self.f, self.total * k, {e: c * k for e, c in self.contributions.items()},
                            dict(self.output), dict(self.temperatures), self.uniform, "1/sqrt(Hz)", self.model,
                            [*self.notes, f"strain: {count} test masses, arm length {length:g} m"])

    def grouped(self, by="prefix"):
        """The contributions summed (incoherently, as PSDs) into groups.

        Parameters
        ----------
        by : "prefix" or dict
            ``"prefix"``: elements whose names agree up to the first ``_``
            form one group (``w4_xp_yp``, ``w4_xm_yp`` ... -> ``w4``); a dict
            ``{label: [element, ...]}`` names the groups, the elements it
            does not list keep their own.

        Returns
        -------
        ThermalNoise
            Same total, fewer contributions.
        """
        if by == "prefix":
            label = {e: e.split("_", 1)[0] for e in self.contributions}
        elif isinstance(by, dict):
            label = {e: e for e in self.contributions}
            for g, members in by.items():
                for e in members:
                    if e not in self.contributions:
                        raise ChannelError(self.model, "noise.group", f"no contribution of element {e!r}")
                    label[e] = str(g)
        else:
            raise ChannelError(self.model, "noise.group", f"group by 'prefix' or {{label: [element, ...]}}, got {by!r}")
        groups = {}
        for e, asd in self.contributions.items():
            groups[label[e]] = groups.get(label[e], 0) + asd**2
        return ThermalNoise(self.f, self.total, {g: np.sqrt(p) for g, p in groups.items()}, dict(self.output),
                            dict(self.temperatures), self.uniform, self.unit, self.model, list(self.notes))

    def at(self, f):
        """Total ASD interpolated (log-log) at ``f`` (Hz)."""
        return np.exp(np.interp(np.log(f), np.log(self.f), np.log(self.total)))

    def columns(self):
        """``(names, 2-D array)``: ``f_hz``, ``total``, then one column per contribution."""
        names = ["f_hz", "total", *self.contributions]
        data = np.column_stack([self.f, self.total, *self.contributions.values()])
        return names, data

    def write_csv(self, fh):
        """Write ``f_hz, total, <element>...`` (ASD in :attr:`unit`) with a commented header to the text file ``fh``."""
        names, data = self.columns()
        fh.write(f"# thermal noise of {self._dof()} ({self.model}), amplitude spectral density in {self.unit}\n")
        fh.write("# temperatures (K): " + ", ".join(f"{e}={t:g}" for e, t in self.temperatures.items()) + "\n")
        wr = csv.writer(fh)
        wr.writerow(names)
        for row in data:
            wr.writerow([f"{v:.10e}" for v in row])

    def save_csv(self, path):
        """Write :meth:`write_csv` to the file ``path``."""
        with open(path, "w", newline="") as fh:
            self.write_csv(fh)

    def save_npz(self, path):
        """Write an NPZ: ``f_hz``, ``total``, ``contribution_<name>`` (ASD), ``contributions`` (their names),
        ``temperature_elements`` and ``temperatures_k`` (every dissipative element's temperature), ``unit``."""
        np.savez(path, f_hz=self.f, total=self.total, contributions=np.array(list(self.contributions)),
                 temperature_elements=np.array(list(self.temperatures)),
                 temperatures_k=np.array(list(self.temperatures.values()), dtype=float),
                 unit=np.array(self.unit), output=np.array(self._dof()),
                 **{f"contribution_{e}": c for e, c in self.contributions.items()})

    def _dof(self):
        return " + ".join(ch if w == 1 else f"{w:g} {ch}" for ch, w in self.output.items())

    def summary(self, freqs=(10.0, 20.0, 50.0, 100.0)):
        """Text table of the total and the contributions (largest first) at ``freqs`` (Hz), interpolated
        log-log on :attr:`f` (exact where ``freqs`` are grid points)."""
        freqs = [f for f in freqs if self.f[0] <= f <= self.f[-1]]
        lines = [f"thermal noise of {self._dof()} ({self.unit})",
                 f"{'':24s}" + "".join(f"{f:>11g} Hz" for f in freqs)]

        def at(asd):
            return np.exp(np.interp(np.log(freqs), np.log(self.f), np.log(np.maximum(asd, 1e-300))))

        def row(label, vals):
            return f"{label:24s}" + "".join(f"{v:14.3e}" for v in vals)

        lines.append(row("total", at(self.total)))
        parts = {e: at(c) for e, c in self.contributions.items()}
        for e, vals in sorted(parts.items(), key=lambda kv: -float(np.max(kv[1]))):
            lines.append(row(f"  {e}", vals))
        return "\n".join(lines)


def _temperature_of(el, sub, override):
    expr = el.loss_temperature()
    if override is not None:
        return float(override)
    if expr is None:
        return DEFAULT_TEMPERATURE
    return float(sp.sympify(expr).xreplace(sub))


def thermal_noise(model, f, output, temperature=None, params=None, backend="compiled", breakdown=True):
    """Thermal displacement noise of ``output`` from the fluctuation-dissipation theorem.

    Parameters
    ----------
    model : Model
    f : array_like
        Frequencies, Hz.
    output : str or dict
        An output channel (``"test_mass.x"``) or a weighted combination
        ``{"tm.x": 1, "tm.z": 6.3e-4}`` (the beam's tilt to the local
        vertical couples vertical motion into the beam's direction).
    temperature : float, optional
        One temperature (K) for every element: it replaces the FDT
        temperature of every element and every material temperature
        parameter (which sets the thermoelastic strength).  Default: each
        element's own temperature, else its material's, else 290 K.
    params : dict, optional
        Parameter overrides (SI units).
    backend : {"compiled", "casadi", "numpy"}
    breakdown : bool
        Also compute each dissipative element's contribution.

    Returns
    -------
    ThermalNoise
        Amplitude spectral densities, m/sqrt(Hz).
    """
    if temperature is not None:
        if isinstance(temperature, bool) or not isinstance(temperature, (int, float)) or not temperature > 0 \
                or not math.isfinite(temperature):
            raise ParameterError(model.source, "noise.temperature", f"must be a positive number (K), got {temperature!r}")
    model = model.noise_view            # a loss switch on every dissipative element
    plant = model.plant
    weights, forces = parse_output(model, output)
    switches = dict(model.loss_switches)
    if not switches:
        raise ModelError(model.source, "noise", "the model has no dissipative element (no loss angle or damping): "
                         "its thermal noise is zero")
    vals = dict(params or {})
    sub = model.symbol_values(params)
    temps = {}
    for el in model.elements:
        if el.name in switches:
            temps[el.name] = _temperature_of(el, sub, temperature)
            texpr = el.loss_temperature()
            if temperature is not None and isinstance(texpr, sp.Symbol) and texpr.name in model.symbols:
                vals[texpr.name] = float(temperature)
    w = np.array(list(weights.values()))
    chans = list(weights)

    def im_h(extra):
        H = plant.frequency_response(f, outputs=chans, inputs=forces, backend=backend, params={**vals, **extra})
        return np.einsum("i,kij,j->k", w, H, w).imag

    im_total = im_h({})              # checks the frequencies (FrequencyError) before anything else uses them
    f = np.asarray(f, dtype=float).reshape(-1)
    omega = 2 * np.pi * f

    def psd(im, temp):
        return 4 * BOLTZMANN * temp * np.abs(im) / omega

    contributions = {}
    if breakdown:
        off = {p: 0.0 for p in switches.values()}
        for name, p in switches.items():
            contributions[name] = np.sqrt(psd(im_h({**off, p: 1.0}), temps[name]))
    uniform = len(set(temps.values())) <= 1
    if uniform:
        total = np.sqrt(psd(im_total, next(iter(temps.values()))))
    elif breakdown:
        total = np.sqrt(sum(c**2 for c in contributions.values()))
    else:
        raise ModelError(model.source, "noise", "elements at different temperatures: the total is the sum of the "
                         "breakdown (breakdown=True)")
    if not np.any(total > 0):
        known = set(model.parameter_names)
        losses = sorted({str(s) for el in model.elements for s in el.damping_symbols()
                         if str(s) in known and "__" not in str(s)})
        hint = f" (set {', '.join(losses[:4])})" if losses else ""
        raise ModelError(model.source, "noise", "the model has no loss at these parameter values, so its thermal "
                         f"noise is zero: give its elements a loss angle or a damping rate{hint}")
    notes = [] if model.control is None else ["the mechanics with the loops open (Model.plant)"]
    return ThermalNoise(f, total, contributions, weights, temps, uniform, "m/sqrt(Hz)", model.name, notes)
