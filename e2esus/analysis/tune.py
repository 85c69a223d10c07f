r"""Damping-loop design: adjust filter parameters to minimise the largest closed-loop Q under a commissioner's bounds.

What is optimised
-----------------
A local damping loop reads a body against the structure and pushes it
back, ``u = K(s) y``.  Its purpose is to take the Q of the suspension's
resonances down, so that the test mass does not ring up after an
earthquake or a lock loss and the angular control sees a quiet plant.  The
figure of merit is the **largest closed-loop Q of the chosen modes**
(default: the mechanical modes the loops' sensors see, those in which the
sensed bodies hold at least :data:`SENSED_ENERGY` of the kinetic energy):

.. math::  \min_x\ \max_k Q_k(x) ,

``x = log(p / p_0)`` over the chosen filter parameters ``p`` (gains with
their sign kept, root frequencies, Qs), each kept within a factor
``span`` of its start.  The minimax is written with an epigraph variable
``t`` (``min t`` subject to ``t >= log Q_k``, the ``k``-th largest ``Q``
for a fixed number of ranks, so that the constraint count does not change
when a mode becomes overdamped) and solved by SLSQP.  The gradients of the
``Q_k`` are exact (:func:`~e2esus.analysis.mode_sensitivity.mode_sensitivities`,
``dQ/dx = p dQ/dp``); those of the other constraints are forward
differences in ``x`` (step :data:`FD_STEP`).

Why these constraints
---------------------
More damping gain is never free.  The sensor that measures the top mass
against the structure has its own noise ``n_y`` (and it reads the
structure's motion as well: the isolation the loop undoes), and the loop
writes ``K n_y`` onto the top mass as a force.  Below a few hertz that is
the price of the damping; at 10 Hz and above, where the interferometer
listens, it must stay below the seismic motion the passive chain leaves.
So a design has to keep

* **phase margins** (each tuned loop, the others open, every unity-gain
  crossing, default >= 30 deg): a loop with less rings and amplifies its
  sensor noise near its crossings, and a plant that drifts (a mass
  change, a blade temperature) can make it unstable;
* **closed-loop stability**: every closed-loop root in the mode band has
  ``Re s <= 0`` (the least damped root's ``-Re s/|s|`` is constrained to
  be non-negative);
* **sensor noise at the output** (:class:`NoiseBound`): ``|OUTPUT /
  sensor_noise.SENSOR|`` at chosen frequencies (m per m of sensor noise,
  or rad) below a bound;
* **isolation** (:class:`IsolationBound`): the closed-loop response of an
  output to a structure drive over the open-loop one, ``|H_closed| /
  |H_open|``, below a ratio at chosen frequencies (the loop's sensor reads
  the structure, so a loop with gain at 10 Hz puts ground motion back onto
  the chain).

These pull against the objective: damping the low modes needs gain and
phase lead from 0.3 to 3 Hz, the noise and isolation bounds need the
filter to fall steeply above a few hertz, and a steep fall costs phase
below its corner, which the phase margins limit.  The tuner finds the best
compromise the filter's structure allows; when the bounds cannot be met
together it says so (:attr:`TuneResult.feasible` is false and the
violated constraints are listed), it does not return a point that silently
violates them.

Each evaluation finds the closed-loop modes again (:meth:`Model.modes`)
between ``fmin`` and ``fmax``: roots outside that band are not checked for
stability.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ChannelError, E2esusError, ModelError, ParameterError

__all__ = ["ConstraintValue", "IsolationBound", "NoiseBound", "TuneResult", "default_names", "evaluate", "sensed_modes",
           "tune"]

#: a mechanical mode is "sensed" when the bodies the loops' sensors read hold at least this fraction of its kinetic
#: energy (the aLIGO quad's PUM vertical and roll modes, 5e-5 and 7e-7 on the top mass, are not)
SENSED_ENERGY = 1e-3
#: ... and one of the tuned loops' sensors moves in it by at least this fraction of the mode shape's largest entry
#: (in a symmetric model a sensor of another family reads rounding, 1e-16)
SENSED_AMPLITUDE = 1e-6
#: forward-difference step in ``log p`` for the constraints that have no exact gradient
FD_STEP = 1e-5
#: a constraint counts as met within this fraction of its bound (the optimiser's own tolerance is about 1e-6 of
#: the scaled constraints: a phase margin 0.003 deg short of 30 deg, or a response 1e-4 above its bound, is met)
FEASIBILITY_TOL = 1e-4
#: ranks of the largest Qs kept as epigraph constraints
RANKS = 6
#: margins grid: log-spaced points between the band's limits (plus points around every plant resonance)
MARGIN_POINTS = 400


@dataclass(frozen=True)
class NoiseBound:
    """``|OUTPUT / sensor_noise.SENSOR| <= bound`` at each frequency.

    Attributes
    ----------
    sensor : str
        Sensor name (its noise input ``sensor_noise.SENSOR``).
    output : str
        Output channel, e.g. ``"tm.x"``.
    freqs : tuple of float
        Frequencies, Hz.
    bound : float
        Largest response, output unit per sensor unit (m/m, m/rad ...).
    """

    sensor: str
    output: str
    freqs: tuple
    bound: float


@dataclass(frozen=True)
class IsolationBound:
    """``|H_closed / H_open| <= ratio`` of a drive to an output at each frequency.

    Attributes
    ----------
    drive : str
        A named drive (``ground_x`` ...) or an input channel.
    output : str
        Output channel.
    freqs : tuple of float
        Frequencies, Hz.
    ratio : float
        Largest closed-over-open ratio (dimensionless).
    """

    drive: str
    output: str
    freqs: tuple
    ratio: float


@dataclass
class ConstraintValue:
    """One constraint at a design point.

    Attributes
    ----------
    name : str
        What is constrained, e.g. ``"phase margin damp"``, ``"noise top_x->tm.x @ 10 Hz"``.
    value : float
        Its value (deg; m/m; ratio; ``-max Re s/|s|``).
    bound : float
        The bound (same unit).
    kind : str
        ``">="`` or ``"<="``.
    margin : float
        ``value - bound`` for ``>=``, ``bound - value`` for ``<=`` (same unit); negative: violated.
    """

    name: str
    value: float
    bound: float
    kind: str
    margin: float

    @property
    def met(self):
        """True when the constraint holds (within :data:`FEASIBILITY_TOL` of the bound, relative; 1e-12 for a zero bound)."""
        return self.margin >= -(FEASIBILITY_TOL * abs(self.bound) if self.bound else 1e-12)


@dataclass
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    model : str
        Model name.
    params : dict
        Tuned values of the chosen parameters (SI units).
    initial : dict
        Their starting values.
    objective : float
        Largest closed-loop Q of the chosen modes at :attr:`params`.
    initial_objective : float
        The same at the start.
    modes : list of (str, float, float)
        ``(label, frequency Hz, Q)`` of the chosen modes at :attr:`params`.
    constraints : list of ConstraintValue
        Every constraint at :attr:`params`.
    evaluations : int
        Mode searches (each with its sensitivities).
    response_evaluations : int
        Evaluations of the margins and responses (finite differences included).
    feasible : bool
        Every constraint met at :attr:`params`.
    success : bool
        Feasible and the optimiser converged.
    message : str
        The optimiser's message, and the violated constraints if any.
    """

    model: str
    params: dict
    initial: dict
    objective: float
    initial_objective: float
    modes: list
    constraints: list
    evaluations: int
    response_evaluations: int
    feasible: bool
    success: bool
    message: str = ""

    def table(self):
        """Plain-text table: parameters, objective, constraints (value, bound, margin), evaluations."""
        lines = [f"{self.model}: {'feasible' if self.feasible else 'INFEASIBLE'}; {self.message}",
                 f"{'parameter':<24} {'start':>12} {'tuned':>12}"]
        for n, v in self.params.items():
            lines.append(f"{n:<24} {self.initial[n]:>12.6g} {v:>12.6g}")
        lines.append(f"largest Q of the chosen modes: {self.initial_objective:.4g} -> {self.objective:.4g}")
        for label, f, q in self.modes:
            lines.append(f"  {f:9.4f} Hz  Q {q:10.4g}  {label}")
        lines.append(f"{'constraint':<44} {'value':>11} {'':2} {'bound':>10} {'margin':>11}  met")
        for c in self.constraints:
            lines.append(f"{c.name:<44} {c.value:>11.4g} {c.kind:2} {c.bound:>10.4g} {c.margin:>11.4g}  "
                         f"{'yes' if c.met else 'NO'}")
        lines.append(f"evaluations: {self.evaluations} mode searches, {self.response_evaluations} margin/response "
                     "evaluations")
        return "\n".join(lines)

    def toml(self):
        """The tuned parameters as a ``[parameters]`` TOML snippet (SI units)."""
        body = "\n".join(f"{n} = {v!r}" for n, v in self.params.items())
        return f"# tuned by e2esus tune: largest Q {self.objective:.4g}\n[parameters]\n{body}\n"


# -- selection ---------------------------------------------------------------------------------------------
def _loops(model, loops):
    if model.control is None or not model.control.loops:
        raise ModelError(model.source, "loops", "the model has no loops ([[loops]] tables)")
    if isinstance(loops, str):
        loops = [x.strip() for x in loops.split(",") if x.strip()]
    loops = list(dict.fromkeys(loops or model.control.loops))
    for n in loops:
        if n not in model.control.loops:
            raise ChannelError(model.source, "--loops", f"unknown loop {n!r} (known: {', '.join(model.control.loops)})")
    return loops


def _loop_params(model, loop):
    return [str(k) for k in model.control.loops[loop].filter.parameters]


def default_names(model, loops):
    """The parameters :func:`tune` adjusts by default: each loop's gain and its non-zero pole and zero frequencies.

    Parameters
    ----------
    model : Model
    loops : list of str

    Returns
    -------
    list of str
    """
    values = model.parameter_values
    out = []
    for n in _loops(model, loops):
        for p in _loop_params(model, n):
            if (p.endswith("_gain") or p.endswith("_hz")) and float(values.get(p, 0.0)) != 0.0:
                out.append(p)
    return out


def sensed_modes(model, table, loops=None):
    """The mechanical roots of ``table`` the loops' sensors see.

    Parameters
    ----------
    model : Model
    table : ModeTable
        Closed-loop modes.
    loops : list of str, optional
        Loops whose sensors count (default all).

    Returns
    -------
    list of Mode
        Roots with an open-loop counterpart (not filter poles) in which the
        bodies read by the sensors hold at least :data:`SENSED_ENERGY` of the
        kinetic energy and one of the loops' sensors reads at least
        :data:`SENSED_AMPLITUDE` of the mode shape's largest entry (a mode
        of another symmetry family is not seen).
    """
    bodies, sensors = set(), []
    for n in _loops(model, loops):
        sensor = model.control.loops[n].sensor
        sensors.append(f"sensor.{sensor}")
        for ch in model.control.sensors[sensor].terms:
            bodies.add(str(ch).rpartition(".")[0])

    def seen(m):
        if not m.shape:
            return True
        top = max(abs(v) for v in m.shape.values())
        return any(abs(m.shape.get(s, 0.0)) >= SENSED_AMPLITUDE * top for s in sensors)

    return [m for m in table if m.open_frequency is not None
            and sum(v for k, v in m.energy.items() if k in bodies) >= SENSED_ENERGY and seen(m)]


# -- evaluation --------------------------------------------------------------------------------------------
def _response(model, f, output, source, params):
    """``|output / source|`` at ``f`` (a drive or an input)."""
    f = np.asarray(f, dtype=float)
    if source in model.inputs:
        return np.abs(model.frequency_response(f, [output], [source], params=params)[:, 0, 0])
    return np.abs(np.asarray(model.drive_response(f, [source], [output], params=params)).reshape(len(f), -1)[:, 0])


def _phase_margin(model, loop, params, band, resonances):
    from .loops import margins, open_loop_gain

    f = np.geomspace(band[0], band[1], MARGIN_POINTS)
    m = margins(lambda x: open_loop_gain(model, loop, x, "open", params, "compiled"), f, resonances=resonances)
    return min(m["phase_margins"], default=180.0)


def _check_bounds(model, noise, isolation):
    for b in noise:
        if f"sensor_noise.{b.sensor}" not in model.inputs:
            raise ChannelError(model.source, "--noise", f"unknown sensor {b.sensor!r}")
        if b.output not in model.outputs:
            raise ChannelError(model.source, "--noise", f"unknown output {b.output!r}")
        if not (b.bound > 0 and math.isfinite(b.bound)) or not b.freqs or min(b.freqs) <= 0:
            raise ModelError(model.source, "--noise", f"need frequencies > 0 and a bound > 0, got {b!r}")
    for b in isolation:
        if b.drive not in model.inputs and b.drive not in getattr(model, "drives", {}):
            raise ChannelError(model.source, "--isolation", f"unknown drive or input {b.drive!r}")
        if b.output not in model.outputs:
            raise ChannelError(model.source, "--isolation", f"unknown output {b.output!r}")
        if not (b.ratio > 0 and math.isfinite(b.ratio)) or not b.freqs or min(b.freqs) <= 0:
            raise ModelError(model.source, "--isolation", f"need frequencies > 0 and a ratio > 0, got {b!r}")


def evaluate(model, params, loops, phase_margin=30.0, noise=(), isolation=(), fmin=0.1, fmax=30.0, modes="sensed",
             margin_band=(0.01, 100.0)):
    """The objective and every constraint at one design point, computed directly (no optimiser).

    Parameters
    ----------
    model : Model
    params : dict
        Parameter overrides (SI units).
    loops : list of str
        Loops whose phase margins are constrained and whose sensors define the sensed modes.
    phase_margin : float
        Smallest phase margin, deg.
    noise, isolation : sequence of NoiseBound, IsolationBound
    fmin, fmax : float
        Band of the mode search, Hz.
    modes : "sensed", "all" or callable
        The modes whose largest Q is the objective: the sensed mechanical
        modes, all mechanical roots, or ``modes(table) -> list of Mode``.
    margin_band : (float, float)
        Band of the unity-gain search, Hz.

    Returns
    -------
    (float, list of Mode, list of ConstraintValue, ModeTable)
        Largest Q of the chosen modes, the chosen modes, the constraints, the whole table.
    """
    from .modes import plant_resonances

    loops = _loops(model, loops)
    table = model.modes(fmin, fmax, params=params)
    chosen = _choose(model, table, loops, modes)
    qs = [m.q if m.s.real < 0 else math.inf for m in chosen]
    res = list(plant_resonances(model, margin_band[0], margin_band[1], params))
    out = [ConstraintValue(f"phase margin {n}", pm, phase_margin, ">=", pm - phase_margin)
           for n in loops for pm in [_phase_margin(model, n, params, margin_band, res)]]
    stab = min((-m.s.real / abs(m.s) for m in table), default=1.0)
    out.append(ConstraintValue("stability: min -Re s/|s|", stab, 0.0, ">=", stab))
    out += _response_constraints(model, params, noise, isolation)
    # no chosen mode (none sensed, or none traced to its open-loop mode): no finite largest Q to report
    return max(qs, default=math.inf), chosen, out, table


def _response_constraints(model, params, noise, isolation):
    out = []
    for b in noise:
        h = _response(model, b.freqs, b.output, f"sensor_noise.{b.sensor}", params)
        out += [ConstraintValue(f"noise {b.sensor}->{b.output} @ {f:g} Hz", float(v), b.bound, "<=", b.bound - float(v))
                for f, v in zip(b.freqs, h)]
    opened = model.open_loop_params(True, params)
    for b in isolation:
        r = _response(model, b.freqs, b.output, b.drive, params) / _response(model, b.freqs, b.output, b.drive, opened)
        out += [ConstraintValue(f"isolation {b.drive}->{b.output} @ {f:g} Hz", float(v), b.ratio, "<=", b.ratio - float(v))
                for f, v in zip(b.freqs, r)]
    return out


def _choose(model, table, loops, modes):
    if callable(modes):
        return list(modes(table))
    if modes == "all":
        return [m for m in table if m.open_frequency is not None]
    if modes == "sensed":
        return sensed_modes(model, table, loops)
    raise ModelError(model.source, "modes", f"must be 'sensed', 'all' or a function, got {modes!r}")


# -- the optimiser -----------------------------------------------------------------------------------------
class _Problem:
    """Cached evaluations of the scaled problem in ``z = (x, t)``."""

    def __init__(self, model, loops, names, base, p0, phase_margin, noise, isolation, fmin, fmax, modes, band,
                 progress=None):
        from .modes import plant_resonances

        self.model, self.loops, self.names, self.base, self.p0 = model, loops, names, base, p0
        self.pm, self.noise, self.isolation = phase_margin, noise, isolation
        self.fmin, self.fmax, self.modes, self.band = fmin, fmax, modes, band
        self.owner = {n: next((lp for lp in loops if n in _loop_params(model, lp)), None) for n in names}
        self.res = list(plant_resonances(model, band[0], band[1], base))
        self.cache = {}
        self.evaluations = 0
        self.responses = 0
        self.ranks = None
        self.progress = progress

    def params(self, x):
        return {**self.base, **{n: p * math.exp(xi) for n, p, xi in zip(self.names, self.p0, x)}}

    def _smooth(self, x, moved=None, at=None):
        """Phase margins (deg) and log10 response constraints (decades), as one vector.

        With ``moved`` (a parameter) and ``at`` (the vector at the unmoved point), only the margin of the loop
        that owns the parameter is computed again: with the other loops open, a loop's margins depend on its
        own filter only.
        """
        p = self.params(x)
        self.responses += 1
        v = [(_phase_margin(self.model, n, p, self.band, self.res) - self.pm)
             if moved is None or self.owner[moved] in (None, n) else at[i] for i, n in enumerate(self.loops)]
        v += [math.log10(c.bound) - math.log10(max(c.value, 1e-300))
              for c in _response_constraints(self.model, p, self.noise, self.isolation)]
        return np.array(v)

    def point(self, x):
        from .mode_sensitivity import mode_sensitivities

        key = tuple(np.round(x, 14))
        if key in self.cache:
            return self.cache[key]
        p = self.params(x)
        n = len(self.names)
        self.evaluations += 1
        try:
            table = self.model.modes(self.fmin, self.fmax, params=p)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sens = mode_sensitivities(self.model, table, self.names, p)
        except E2esusError:
            # the mode search did not converge here: a point to step away from
            out = dict(logq=np.full(self.ranks or 1, 30.0), dlogq=np.zeros((self.ranks or 1, n)), stab=-1.0,
                       dstab=np.zeros(n), table=None)
            self.cache[key] = out
            return out
        chosen = {id(m) for m in _choose(self.model, table, self.loops, self.modes)}
        scale = np.asarray([p[nm] for nm in self.names])      # dp/dx = p
        logq, dlogq = [], []
        stab, dstab = math.inf, np.zeros(n)
        for m, s in zip(table, sens):
            ds = np.array([s.ds_dp[nm] for nm in self.names], dtype=complex) * scale
            ds = np.where(np.isfinite(ds), ds, 0.0)
            a = abs(m.s)
            v = -m.s.real / a
            if v < stab:
                # d(-Re s/|s|) = -Re ds/|s| + Re s Re(conj(s) ds)/|s|^3
                stab, dstab = v, -ds.real / a + m.s.real * (np.conj(m.s) * ds).real / a ** 3
            if id(m) in chosen:
                if m.s.real >= 0:
                    logq.append(30.0)
                    dlogq.append(np.zeros(n))
                    continue
                # log Q = log|s| - log(-2 Re s)
                dlogq.append((np.conj(m.s) * ds).real / a ** 2 - ds.real / m.s.real)
                logq.append(math.log(a / (-2 * m.s.real)))
        if not logq:
            # no chosen mode identified (a closed-loop root without its open-loop origin): not a Q of 1, but a
            # point to step away from, as a search that failed
            logq, dlogq = [30.0], [np.zeros(n)]
        order = np.argsort(logq)[::-1]
        if self.ranks is None:
            self.ranks = max(1, min(RANKS, len(order)))
        idx = [order[min(i, len(order) - 1)] for i in range(self.ranks)] if len(order) else []
        out = dict(logq=np.array([logq[i] for i in idx]) if idx else np.zeros(self.ranks),
                   dlogq=np.array([dlogq[i] for i in idx]) if idx else np.zeros((self.ranks, n)),
                   stab=stab, dstab=dstab, table=table)
        smooth = self._smooth(x)
        jac = np.empty((smooth.size, n))
        for j, nm in enumerate(self.names):
            xj = np.array(x, dtype=float)
            xj[j] += FD_STEP
            jac[:, j] = (self._smooth(xj, nm, smooth) - smooth) / FD_STEP
        out.update(smooth=smooth, dsmooth=jac)
        self.cache[key] = out
        if self.progress is not None:
            worst = min(float(np.min(smooth, initial=np.inf)), 1e3 * float(out["stab"]))
            self.progress(self.evaluations, float(np.exp(np.max(out["logq"]))), worst,
                          dict(zip(self.names, (p[nm] for nm in self.names))))
        return out

    def constraints(self, z):
        x, t = z[:-1], z[-1]
        pt = self.point(x)
        smooth = pt.get("smooth", np.full(len(self.loops), -1.0))
        return np.concatenate([t - pt["logq"], [1e3 * pt["stab"]], smooth])

    def jacobian(self, z):
        x = z[:-1]
        pt = self.point(x)
        n = len(self.names)
        rows = [np.hstack([-pt["dlogq"], np.ones((len(pt["logq"]), 1))]),
                np.hstack([1e3 * pt["dstab"], [0.0]])[None, :]]
        ds = pt.get("dsmooth", np.zeros((len(self.loops), n)))
        rows.append(np.hstack([ds, np.zeros((ds.shape[0], 1))]))
        return np.vstack(rows)


def tune(model, loops=None, names=None, phase_margin=30.0, noise=(), isolation=(), fmin=0.1, fmax=30.0,
         modes="sensed", params=None, span=10.0, bounds=None, max_iter=40, margin_band=(0.01, 100.0), progress=None):
    """Adjust filter parameters of ``loops`` to minimise the largest closed-loop Q under the bounds.

    Parameters
    ----------
    model : Model
        A model with loops.
    loops : str or list of str, optional
        The loops (default all; a string is split at commas).  Their
        sensors define the sensed modes and their phase margins are kept.
    names : list of str, optional
        Parameters to adjust (default :func:`default_names`).  Each must be
        non-zero; its sign is kept.
    phase_margin : float
        Smallest phase margin of every tuned loop, deg.
    noise : sequence of NoiseBound
        Sensor-noise bounds (output unit per sensor unit).
    isolation : sequence of IsolationBound
        Closed-over-open bounds of drives to outputs.
    fmin, fmax : float
        Band of the mode search, Hz (stability is checked on its roots).
    modes : "sensed", "all" or callable
        As for :func:`evaluate`.
    params : dict, optional
        Other parameter overrides (SI units), the starting point.
    span : float
        Each parameter stays within ``[p0/span, p0*span]``.
    bounds : dict, optional
        ``{name: (lo, hi)}``: other limits for some parameters (same sign as
        the start, ``|lo| < |p0| < |hi|``; SI units).
    max_iter : int
        SLSQP iterations; 0 evaluates the starting design only (its objective and constraints).
    margin_band : (float, float)
        Band of the unity-gain search, Hz.
    progress : callable, optional
        Called after every mode search as ``progress(evaluations, largest_q, worst, params)``: ``worst`` is the
        smallest margin of the phase-margin (deg), response (decades) and stability (1e3 times the least damped
        root's ``-Re s/|s|``) constraints there.

    Returns
    -------
    TuneResult

    Raises
    ------
    ModelError
        No loops, an unknown loop, channel or parameter, a zero parameter, a bad bound.
    """
    from scipy.optimize import minimize

    loops = _loops(model, loops)
    names = list(dict.fromkeys(default_names(model, loops) if names is None else
                               ([n.strip() for n in names.split(",") if n.strip()] if isinstance(names, str) else names)))
    if not names:
        raise ParameterError(model.source, "--params", "no parameter to tune")
    base = dict(params or {})
    values = {**model.parameter_values, **base}
    for n in names:
        if n not in model.parameter_names:
            raise ParameterError(model.source, "--params", f"unknown parameter {n!r}")
        if not (math.isfinite(float(values[n])) and float(values[n]) != 0.0):
            raise ParameterError(model.source, f"--params {n}", f"must be finite and non-zero to tune, got {values[n]!r}")
    if not (span > 1 and math.isfinite(span)):
        raise ModelError(model.source, "span", f"must be > 1, got {span!r}")
    if not (math.isfinite(phase_margin) and 0 <= phase_margin < 180):
        raise ModelError(model.source, "--phase-margin", f"must be within 0-180 deg, got {phase_margin!r}")
    noise, isolation = tuple(noise), tuple(isolation)
    _check_bounds(model, noise, isolation)
    p0 = [float(values[n]) for n in names]
    box = []
    for n, p in zip(names, p0):
        lo, hi = (bounds or {}).get(n, (p / span, p * span))
        if not (lo / p > 0 and hi / p > 0 and abs(lo) <= abs(p) <= abs(hi)):
            raise ParameterError(model.source, f"bounds {n}", f"need |lo| <= |start| <= |hi| with the start's sign, "
                                 f"got ({lo!r}, {hi!r}) around {p!r}")
        box.append((math.log(lo / p), math.log(hi / p)))
    prob = _Problem(model, loops, names, base, p0, phase_margin, noise, isolation, fmin, fmax, modes, margin_band,
                    progress)
    x0 = np.zeros(len(names))
    start = prob.point(x0)
    if start["table"] is None:
        raise ModelError(model.source, "modes", "the closed-loop mode search fails at the starting point")
    z0 = np.append(x0, float(np.max(start["logq"])) + 1e-3)
    zbox = box + [(-5.0, 35.0)]
    if int(max_iter) <= 0:
        # no optimisation: the design as it is, checked
        x, converged, msg = x0, True, "evaluated at the start (no optimisation)"
    else:
        sol = minimize(lambda z: (z[-1], np.eye(len(z))[-1]), z0, jac=True, method="SLSQP", bounds=zbox,
                       constraints=[{"type": "ineq", "fun": prob.constraints, "jac": prob.jacobian}],
                       options={"maxiter": int(max_iter), "ftol": 1e-6})
        x, converged, msg = np.clip(sol.x[:-1], [b[0] for b in box], [b[1] for b in box]), bool(sol.success), \
            str(sol.message)
    initial = dict(zip(names, p0))
    final = prob.params(x)
    q0, _, _, _ = evaluate(model, {**base, **initial}, loops, phase_margin, noise, isolation, fmin, fmax, modes,
                           margin_band)
    q, chosen, cons, _ = evaluate(model, final, loops, phase_margin, noise, isolation, fmin, fmax, modes, margin_band)
    feasible = all(c.met for c in cons)
    if not feasible:
        msg += "; violated: " + ", ".join(f"{c.name} ({c.value:.4g} {c.kind} {c.bound:.4g})" for c in cons if not c.met)
    return TuneResult(model=model.name, params={n: final[n] for n in names}, initial=initial, objective=q,
                      initial_objective=q0, modes=[(m.label, m.frequency, m.q) for m in chosen], constraints=cons,
                      evaluations=prob.evaluations + 2, response_evaluations=prob.responses, feasible=feasible,
                      success=converged and feasible, message=msg)
