r"""Resonances of a model: the zeros of :math:`\det T(s)`.

A free vibration is a non-zero set of reactions with no input, ``T(s) R = 0``;
the resonances are therefore the zeros of ``det T(s)`` (the poles of every
response ``C_R T^{-1} A + C_X`` that sees the mode).  Two regimes:

**Undamped models** (``T(i omega)`` real).  ``T = P^T Y P`` and every element
accelerance is ``Y = s^2 G`` with ``G`` a lossless dynamic flexibility, so
the matrix ``K(omega) = -T(i omega)/omega^2 = P^T G P`` is real symmetric and,
by Foster's reactance theorem, non-decreasing in ``omega`` between the poles
of its entries.  Its eigenvalues cross zero upwards exactly at the
resonances and jump from ``+inf`` to ``-inf`` at the entries' poles (for a
wire, its fixed-fixed frequencies ``s' l = i n pi``).  Hence, in any interval
free of such poles, the number of resonances equals the drop of the number
of negative eigenvalues of ``K`` (the Wittrick-Williams count in flexibility
form).  The band is cut at the poles (located from the arguments of the
hyperbolic functions in the element stamps) with a guard of 1e-11 relative,
resonances are isolated by bisection on that count and refined with Brent's
method on the crossing eigenvalue.  A violin mode a few millihertz from its
wire's fixed-fixed frequency is thus found however coarse the initial grid,
and exactly degenerate modes are reported with their multiplicity.

**Modes exactly at a pole.**  A wire can vibrate between motionless ends
at its fixed-fixed frequency; when several identical wires hang one body
(legs of wire loops), combinations of their modes that exert no net force
or torque on it leave it still, and those resonances sit exactly at the
pole of the wire entries, inside the cut.  Near a pole
``K(w) = K_reg - A A^T/(w - p)`` with a positive semi-definite residue; a
mode at ``p`` is a null vector of the bordered matrix
``[[K_reg, A], [A^T, 0]]`` (``q = -A^T R/(w - p)`` finite), and their number
is ``rank(A)`` minus the rise of the negative count across the cut.  Both
are measured (the residue from ``K`` at ``p (1 -+ 1e-6)``), the modes are
reported with that multiplicity at ``p`` and labelled from the bordered null
vectors.

**Damped models.**  The resonances are complex ``s = -sigma + i omega_d``.
Every pole of ``T``'s entries is removed by multiplying ``det T`` with
``(sinh z / z)^r`` (or ``cosh z``) for every hyperbolic argument ``z(s)`` of
the stamps, ``r`` being the pole order measured in the undamped problem; the
product ``D(s)`` is analytic near the imaginary axis.  The modes of the
model with its damping parameters set to zero are followed by a complex
secant iteration on ``D`` while the damping is switched on in steps.
``Q = |s| / (2 sigma)``.

Every resonance is labelled from its mode shape (the null vector of ``T``):
the reactions give each element's port forces, hence the displacements of
the masses and the transverse profile ``U(z)`` of every wire; the element
with the largest kinetic energy dominates: a wire gives ``"violin n of
wireK"`` (``n`` from ``|s' l| / pi``), a body gives its dominant degree of
freedom (``pendulum/x``, ``side/y``, ``vertical/z``, ``roll``, ``pitch``,
``yaw``).  Each element computes its own share and label
(:meth:`~e2esus.elements.base.Element.mode_energy`,
:meth:`~e2esus.elements.base.Element.mode_label`).  When other elements
with a mode of the same kind and order hold at least a quarter of the
dominant one's energy, the mode is collective and the label names them all
(``"violin 1, collective: leg1, leg2, leg3, leg4"``); degenerate modes are
labelled from the energies summed over their whole eigenspace.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError
from .mode_closed_loop import closed_loop_mode_roots
from .mode_damped import CLUSTER, damped_roots, damping_parameters, is_real, log_det, refine_damped_groups
from .mode_precision import CAREFUL_ABOVE, CAREFUL_MAX_ROWS, RootInfo, mp_polish, rounding_estimate
from .mode_problem import Problem, numeric_stamps, problem_data
from .mode_shapes import Shapes, joint_map, label_mode, null_vectors, numeric_null_vectors
from .mode_undamped import undamped_roots, undamped_search

__all__ = ["LABEL_CLUSTER", "Mode", "ModeTable", "RootInfo", "find_modes", "plant_resonances"]

#: lines closer than this (relative) are labelled as one near-degenerate group (``_labels``): the
#: damped search's group distance, far above the 1e-11-1e-8 splits of identical wires' modes
LABEL_CLUSTER = CLUSTER
#: relative distance beside a wire's pole at which the energies of the modes exactly at it are evaluated: ten times
#: :data:`LABEL_CLUSTER`, so that identical wires whose poles the rounding splits weigh alike (a wire's energy for
#: given end forces grows as the inverse square of the distance to its own pole)
POLE_OFFSET = 10 * CLUSTER


@dataclass
class Mode:
    """One resonance.

    Attributes
    ----------
    frequency : float
        Natural frequency ``|s| / (2 pi)`` in Hz.
    q : float
        Quality factor ``|s| / (2 sigma)``; ``inf`` when undamped.
    s : complex
        Root of ``det T`` in rad/s.
    label : str
        Dominant degree of freedom, e.g. ``"pendulum/x (mass1)"`` or ``"violin 2 of wire1"``.
    element : str
        Name of the element with the largest kinetic energy in the mode.
    dof : str
        Dominant component (``"x"``, ``"roll"`` ...) or ``"violin"``.
    order : int or None
        Violin order ``n`` (half-wavelengths on the wire), ``None`` for body modes.
    multiplicity : int
        Number of independent mode shapes at this frequency.
    shape : dict
        Output channel -> complex amplitude, scaled so that the largest is 1.
    energy : dict
        Element -> fraction of the kinetic energy of the mode.
    family : str
        The model's mode family (``[model] mode_families``, e.g.
        ``"longitudinal-pitch"``) holding most of the bodies' kinetic
        energy, ``""`` when the model declares none or no body moves.
    """

    frequency: float
    q: float
    s: complex
    label: str
    element: str
    dof: str
    order: int | None = None
    multiplicity: int = 1
    shape: dict = field(default_factory=dict)
    energy: dict = field(default_factory=dict)
    family: str = ""
    #: of a closed-loop mode: the same mode's frequency (Hz) and Q with the loops open (``None`` otherwise)
    open_frequency: float | None = None
    open_q: float | None = None
    #: estimated absolute error of ``s`` (rad/s): the root finder's last step and the conditioning
    error: float = 0.0
    #: how the root was resolved: ``"double"``, ``"30-digit"`` (next to a pole of T's entries, where double
    #: precision cannot resolve it) or ``"pole"`` (modes exactly at a pole, counted in 30 digits)
    method: str = "double"

    @property
    def damped(self) -> bool:
        """True when the mode has a finite Q."""
        return math.isfinite(self.q)

    @property
    def unstable(self) -> bool:
        """True when ``Re s > 0`` beyond the root's error estimate: a growing mode (``Q`` is then ``inf``;
        :attr:`growth_time` is its e-folding time)."""
        return self.s.real > self.error

    @property
    def growth_time(self) -> float:
        """E-folding time ``1 / Re s`` (s) of an :attr:`unstable` mode, ``inf`` otherwise."""
        return 1.0 / self.s.real if self.unstable else math.inf

    def as_dict(self):
        """JSON-ready dictionary (complex numbers as ``[re, im]``)."""
        return {
            "frequency_hz": self.frequency,
            "q": None if not math.isfinite(self.q) else self.q,
            "s": [self.s.real, self.s.imag],
            "label": self.label,
            "element": self.element,
            "dof": self.dof,
            "order": self.order,
            "multiplicity": self.multiplicity,
            "shape": {k: [v.real, v.imag] for k, v in self.shape.items()},
            "energy": self.energy,
            "family": self.family,
            "error_hz": self.error / (2 * math.pi),
            "method": self.method,
            **({} if not self.unstable else {"unstable": True, "growth_time_s": self.growth_time}),
            **({} if self.open_frequency is None else {
                "open_loop_frequency_hz": self.open_frequency,
                "open_loop_q": None if not math.isfinite(self.open_q) else self.open_q}),
        }


class ModeTable(list):
    """A list of :class:`Mode`, sorted by frequency, with the search band.

    Attributes
    ----------
    fmin, fmax : float
        Search band in Hz.
    model : str
        Model name.
    """

    def __init__(self, modes=(), fmin=None, fmax=None, model=""):
        super().__init__(sorted(modes, key=lambda m: m.frequency))
        self.fmin, self.fmax, self.model = fmin, fmax, model

    @property
    def frequencies(self):
        """Frequencies in Hz (with multiplicity), ndarray."""
        return np.array([m.frequency for m in self for _ in range(m.multiplicity)])

    def labelled(self, text):
        """Modes whose label contains ``text``."""
        return [m for m in self if text in m.label]

    def to_json(self, indent=2):
        """JSON text: ``{"model", "fmin_hz", "fmax_hz", "modes": [...]}``."""
        return json.dumps({"model": self.model, "fmin_hz": self.fmin, "fmax_hz": self.fmax,
                           "modes": [m.as_dict() for m in self]}, indent=indent)

    def format(self):
        """Plain-text table, one mode per line (closed-loop tables: open-loop f and Q as well).

        Every line has the root's estimated relative error (``err``) and how
        it was resolved (``how``: ``dbl``, ``30d`` or ``pole``, explained
        below the table when they occur); degenerate modes are one line with
        their multiplicity ``(xN)``.
        """
        damped = any(m.damped or m.unstable for m in self)
        loops = any(m.open_frequency is not None for m in self)
        head = f"{'#':>3}  {'f [Hz]':>16}" + (f"  {'Q':>10}" if damped else "")
        if loops:
            head = f"{'#':>3}  {'open f [Hz]':>14}  {'open Q':>10}  {'closed f [Hz]':>14}  {'closed Q':>10}"
        head += f"  {'err':>7}  {'how':<4}"
        lines = [head + "  mode"]
        for k, m in enumerate(self, 1):
            row = f"{k:>3}  {m.frequency:16.10g}"
            if loops:
                of = f"{m.open_frequency:14.8g}" if m.open_frequency is not None else f"{'-':>14}"
                oq = f"{m.open_q:10.4g}" if m.open_q is not None else f"{'-':>10}"
                row = f"{k:>3}  {of}  {oq}  {m.frequency:14.8g}  {_q_text(m):>10}"
            elif damped:
                row += f"  {_q_text(m):>10}"
            rel = m.error / abs(m.s) if abs(m.s) > 0 else math.inf
            row += f"  {rel:7.1e}  {_HOW.get(m.method, m.method):<4}"
            lab = m.label + (f"  (x{m.multiplicity})" if m.multiplicity > 1 else "")
            lines.append(row + "  " + lab)
        if len(self) == 0:
            lines.append("  (no resonance in the band)")
        grow = [m for m in self if m.unstable]
        if grow:
            lines.append(f"  Q < 0: {len(grow)} growing mode(s), Re s > 0 beyond the root's error estimate "
                         f"(e-folding times from {min(m.growth_time for m in grow):.3g} s)")
        used = {m.method for m in self}
        for method in ("30-digit", "pole", "damped pole", "pencil", "window"):
            if method in used:
                lines.append(f"  {_HOW[method]}: {_HOW_NOTE[method]}")
        return "\n".join(lines)


def _q_text(m):
    """Q as printed: a lower bound ``>Q`` where the damping ``-Re s`` is within the root's error estimate, and
    ``-|s| / (2 Re s)`` (negative) for a growing mode."""
    if m.unstable:
        return f"{-abs(m.s) / (2 * m.s.real):.4g}"
    if m.error > 0 and abs(m.s.real) <= m.error and (m.damped or m.s.real != 0):
        return f">{abs(m.s) / (2 * m.error):.3g}"
    return f"{m.q:.4g}" if m.damped else "inf"


_HOW = {"double": "dbl", "30-digit": "30d", "pole": "pole", "damped pole": "dpol", "pencil": "pen", "window": "wndw"}
_HOW_NOTE = {
    "window": "within 1e-7 of a pole of T's entries, where the secant on det T is rounding: the damped root "
              "from the unfolded pencil of T_n about the pole (docs/modes.md)",
    "pencil": "the continuation from the open loop failed: every root at once from the eigenvalues of the "
              "linearised (rational) numeric form, polished by the secant on D (docs/modes.md)",
    "30-digit": "where double precision cannot resolve it (next to a pole of T's entries; on the reference "
                "path, a damped root estimated above 1e-9): counted or refined in 30-digit arithmetic",
    "pole": "exactly at a pole of T's entries (wires vibrating between motionless ends): counted across it "
            "in 30 digits, err = the cut's half-width",
    "damped pole": "a mode at a wire's pole, carried to the damped wire's pole (z(s) = i n pi; the bodies do not "
                   "move in it)",
}


def plant_resonances(model, fmin, fmax, params=None, damping=None, n_grid=2000):
    """Frequencies (Hz) of the undamped plant's modes in ``(fmin, fmax)``, every loop open.

    The lossless plant of a model with loops (its damping parameters and
    every loop gain at zero) searched by the count (:func:`find_modes`'
    undamped path, in double precision throughout: next to a pole of the
    entries a root is placed to about 1e-8, enough for the sampling); kept
    on the plant's assembly.  The margins of the loops
    (:func:`~e2esus.analysis.loops.loop_reports`) sample the open-loop
    gains around these, where a lightly damped peak is narrower than any
    grid.  A model without loops gives its own undamped modes; ``[]`` when
    the plant stays complex with its damping parameters at zero.

    Parameters
    ----------
    model : Model
    fmin, fmax : float
        Band, Hz.
    params : dict, optional
        Parameter overrides (SI units); those of the loops are ignored.
    damping : str or list of str, optional
        Damping parameters set to zero (default: the elements' declared losses).
    n_grid : int
        Points of the initial scan.

    Returns
    -------
    list of float
        Hz, ascending, one entry per distinct frequency.
    """
    plant = model.plant if model.control is not None and model.control.loops else model
    mech = {k: v for k, v in (params or {}).items() if k in plant.symbols}
    names = damping_parameters(plant, damping)
    p_plant = plant.parameter_vector({**mech, **{n: 0.0 for n in names}})
    w_lo, w_hi = 2 * math.pi * float(fmin), 2 * math.pi * float(fmax)

    def search():
        prob0 = Problem(plant, p_plant)
        if not is_real(prob0, w_lo, w_hi):
            return []
        # the margins sample around each to offsets of 1e-10 and more: double precision's counts next to the
        # poles (a root there placed to ~1e-8, or listed twice) are enough, the 30-digit path is not needed
        prob0.NEAR_POLE = 0.0
        return [w / (2 * math.pi) for w, _ in undamped_search(prob0, w_lo, w_hi, n_grid)]

    key = ("modes:plant-resonances", tuple(float(x) for x in p_plant), w_lo, w_hi, n_grid)
    return list(plant.assembly.cached(key, search))


#: Default largest number of modes the mode finder looks for in one band (``max_modes``): the shipped models
#: have at most 46 poles in 0.1-1000 Hz, and a search costs some 35 ms a mode (500 modes: about 20 s)
MAX_MODES = 500


def _check_mode_count(model, prob, fmin, fmax, max_modes):
    """Refuse a band whose modes cannot be counted in reasonable time (the elements' poles, estimated)."""
    counts = prob.pole_counts(2 * math.pi * fmin, 2 * math.pi * fmax)
    total = sum(counts.values())
    if total <= max_modes:
        return
    worst = sorted(counts.items(), key=lambda t: -t[1])[:3]

    def fmt(n):
        return f"{n:,}" if n < 10**9 else f"{float(n):.2e}"
    which = ", ".join(f"{name}: {fmt(n)}" for name, n in worst)
    raise ModelError(model.source, "modes",
                     f"about {fmt(total)} modes (poles of the wires' entries) in {fmin:g}-{fmax:g} Hz ({which}), "
                     f"more than max_modes = {max_modes}: narrow the band (--fmax) or raise --max-modes")


def find_modes(model, fmin, fmax, params=None, damping=None, n_grid=2000, shapes=True, max_modes=MAX_MODES,
               backend="compiled", data=None):
    """Resonances of ``model`` between ``fmin`` and ``fmax``.

    Parameters
    ----------
    model : Model
        The model.
    fmin, fmax : float
        Search band in Hz, ``0 < fmin < fmax``.
    params : dict, optional
        Parameter overrides (SI units).
    damping : str or list of str, optional
        Parameters to set to zero for the undamped problem the damped search
        starts from; default the parameters the elements declare as losses
        (damping rates, loss angles: :meth:`Element.damping_symbols`) and any
        whose name contains ``gamma``.
    n_grid : int
        Points of the initial log-spaced scan (the count-based bisection
        does not depend on it for correctness, only for speed).
    shapes : bool
        Compute mode shapes and labels.
    max_modes : int
        Refuse a band in which the elements' entries have more poles than this (a wire's violin
        modes: estimated from the band's edges before any search), with a
        :class:`~e2esus.errors.ModelError` naming the wires and the count.
    backend : {"compiled", "numpy"}
        ``"compiled"``: ``T_n(s)`` on the compiled kernel, the counts from its pivots' inertia
        (:mod:`~e2esus.analysis.mode_search`), the reference path only next to the wires' poles where
        double precision cannot resolve the modes (without a C compiler, as ``"numpy"``).  ``"numpy"``:
        the reference path throughout (numpy evaluators, counts on the conditioned joint form).
    data : ProblemData, optional
        The model's :func:`~e2esus.analysis.mode_problem.problem_data` (of the compiled backend), prepared
        elsewhere: a study's workers search with it and without building the symbolic assembly unless the
        labels (``shapes``) or a careful window need it.

    Returns
    -------
    ModeTable
        Resonances sorted by frequency; frequencies refined to better than
        1e-9 relative.
    """
    if backend not in ("compiled", "numpy"):
        raise ModelError(model.source, "modes.backend", f"must be 'compiled' or 'numpy', got {backend!r}")
    try:
        fmin, fmax = float(fmin), float(fmax)
    except (TypeError, ValueError):
        raise ModelError(model.source, "modes", f"fmin and fmax must be numbers, got {fmin!r}, {fmax!r}") from None
    if not (0 < fmin < fmax) or not math.isfinite(fmax):
        raise ModelError(model.source, "modes", f"need 0 < fmin < fmax, got {fmin:g}, {fmax:g}")
    if model.control is not None and not model.control.loops:
        # sensors and actuators without loops add no dynamics: the modes are the plant's (whose T is symmetric)
        model = model.plant
    if data is None or backend == "numpy":
        data = problem_data(model, None if backend == "compiled" else False)
    if data.n == 0:
        return ModeTable([], fmin, fmax, model.name)
    pvec = model.parameter_vector(params)
    w_lo, w_hi = 2 * math.pi * fmin, 2 * math.pi * fmax
    if isinstance(max_modes, bool) or not isinstance(max_modes, (int, np.integer)) or max_modes < 1:
        raise ModelError(model.source, "modes.max_modes", f"must be a whole number >= 1, got {max_modes!r}")
    prob = Problem(model, pvec, data=data)
    _check_mode_count(model, prob, fmin, fmax, int(max_modes))
    asm = model.assembly if shapes else None
    origin, meta = {}, {}
    refine = True       # the damped roots: their near-degenerate groups solved together
    if model.control is not None and model.control.loops:
        roots, origin, meta = closed_loop_mode_roots(model, prob, params, damping, w_lo, w_hi, n_grid)
    elif is_real(prob, w_lo, w_hi):
        roots = [(1j * w, m) for w, m in undamped_search(prob, w_lo, w_hi, n_grid)]
        refine = False
        meta = {s: (prob.root_info[s.imag].error, prob.root_info[s.imag].method, None, 0) for s, _ in roots}
    else:
        names = damping_parameters(model, damping)
        p0 = model.parameter_vector({**(params or {}), **{n: 0.0 for n in names}})
        prob0 = prob.with_pvec(p0)
        if not names or not is_real(prob0, w_lo, w_hi):
            raise ModelError(model.source, "modes.damping",
                             "T(i omega) stays complex with the damping parameters set to zero; "
                             "name them with damping=[...]")
        # search a slightly wider band so that modes pushed in by damping are seen
        seeds = undamped_search(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
        prob.ranks = prob0.ranks
        prob.pole_orders = prob0.pole_orders
        try:
            if getattr(prob0, "on_reference", False):
                # the band's counts went to the reference path: its damped search too (below)
                raise ModelError(model.source, "modes", "the static pivot order's counts are rounding here")
            roots, meta = damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi)
        except ModelError:
            if prob.factor is None:
                raise
            # the continuation on the compiled numeric form can fail where the reference's converges (the
            # passive stack's degenerate pairs on lossy pads, whose static pivot order loses accuracy): this
            # search again on the reference path
            prob = Problem(model, pvec, data=problem_data(model, False))
            prob0 = prob.with_pvec(p0)
            seeds = undamped_roots(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
            prob.ranks, prob.pole_orders = prob0.ranks, prob0.pole_orders
            roots, meta = damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi)
    if refine:
        roots = refine_damped_groups(prob, roots, meta, origin)
    sh = Shapes(model, pvec, lambda name: numeric_stamps(model, pvec, {name})[name][0]) if shapes else None
    lines = []
    for key, mult in roots:
        err, method, damped_at, _ = meta.get(key, (0.0, "double", None, 0))
        s = complex(key)
        if abs(s.real) <= np.finfo(float).eps * abs(s) and damped_at is None:
            # a damping below the rounding of |s| (a mode no loss reaches, followed by the complex secant): the
            # sign of the rounding would make Q 1e23 or infinite at random; it is undamped
            s = complex(0.0, s.imag)
        if s.real == 0:
            s = complex(0.0, abs(s.imag))
        if refine and method in ("double", "pencil") and damped_at is None:
            # a damped root's last secant step (or the pencil's residual) says nothing of the rounding of D: the
            # rounding of log D beside it does
            err = max(err, rounding_estimate(lambda z: log_det(prob, z), s, mult,
                                             [complex(k) for k, _ in roots if k != key], getattr(prob, "pole_list", None)))
            if (prob.factor is None and err > CAREFUL_ABOVE * abs(s) and mult == 1 and abs(s.imag) > 1e-3 * abs(s)
                    and model.assembly.T.rows <= CAREFUL_MAX_ROWS):
                # the reference path: a root its double-precision D does not resolve to the finder's
                # resolution is refined on the 30-digit determinant (the careful path, for it alone).  Not a
                # root on or next to the real axis: the active platform's real roots at 0.10-0.11 Hz (estimates
                # 2e-7) went to complex points 2e-7 to 5e-7 off the axis there, pairs that double precision
                # does not tell from one real root
                hit = mp_polish(prob, s)
                if hit is not None and abs(hit[0] - s) <= 100 * err:
                    s, err, method = hit[0], max(hit[1], 4 * np.finfo(float).eps * abs(hit[0])), "30-digit"
        vectors = _shape_vectors(prob, s, mult, damped_at, asm) if sh is not None else None
        lines.append((s, mult, err, method, vectors, key))
    table = []
    for (s, mult, err, method, _, key), (label, el, dof, order, shape, frac, fam) in zip(lines, _labels(model, sh,
                                                                                                       asm, lines)):
        q = abs(s) / (-2 * s.real) if s.real < 0 else math.inf
        of, oq = None, None
        if origin:
            # (by the root as found: ``s`` may have had a damping below its rounding set to zero)
            s_open, loop = origin.get(complex(key), (None, None))
            if s_open is not None:
                of = abs(s_open) / (2 * math.pi)
                # a lossless plant: its roots are on the axis to rounding (|Re s| ~ 1e-24 |s|)
                oq = abs(s_open) / (-2 * s_open.real) if s_open.real < -1e-12 * abs(s_open) else math.inf
            if loop is not None:
                label, el, dof, order = f"filter pole of loop {loop}", loop, "filter", None
        table.append(Mode(frequency=abs(s) / (2 * math.pi), q=q, s=complex(s), label=label, element=el, dof=dof,
                          order=order, multiplicity=mult, shape=shape, energy=frac, family=fam,
                          open_frequency=of, open_q=oq, error=float(err), method=method))
    return ModeTable(table, fmin, fmax, model.name)


def _shape_vectors(prob, s, mult, damped_at, asm):
    """A root's shape vectors ``(s_eval, Rs, ys)``: the joint reactions spanning its null space and their
    outputs, at ``s_eval`` (just beside the pole where ``T`` is infinite at the root)."""
    at_pole = getattr(prob, "pole_modes", {}).get(abs(s.imag)) if s.real == 0 else None
    if damped_at is not None:
        # at the damped pole T is infinite: beside it, its smallest singular vectors are the modes' reactions
        s_eval = s * (1 + 1e-9)
        with np.errstate(all="ignore"):
            M = prob.matrices([s_eval])
        Rs, CR = null_vectors(M["T"][0], mult), M["C_R"][0]
        return s_eval, Rs, [CR @ R for R in Rs]
    if at_pole is not None:
        # T is infinite at the pole: shapes from the bordered null space, energies just beside it
        s_eval = complex(0.0, abs(s.imag) * (1 + POLE_OFFSET))
        if isinstance(at_pole, dict):         # over the numeric form's unknowns: the joint reactions
            Q = joint_map(prob)
            return s_eval, [Q @ v for v in at_pole["numeric"]], list(at_pole["outputs"])
        CR = prob.matrices([s_eval])["C_R"][0]
        return s_eval, list(at_pole), [CR @ R for R in at_pole]
    if asm.bordered is not None:
        Rs, ys = numeric_null_vectors(prob, s, mult)
        return s, Rs, ys
    with np.errstate(all="ignore"):
        M = prob.matrices([s])
    Rs, CR = null_vectors(M["T"][0], mult), M["C_R"][0]
    return s, Rs, [CR @ R for R in Rs]


def _clusters(values):
    """Runs of consecutive roots (sorted by modulus), each within :data:`LABEL_CLUSTER` (relative) of the one
    before: lists of indices."""
    groups = []
    for k, s in enumerate(values):
        if groups and abs(s - values[groups[-1][-1]]) <= LABEL_CLUSTER * abs(s):
            groups[-1].append(k)
        else:
            groups.append([k])
    return groups


def _labels(model, sh, asm, lines):
    """``(label, element, dof, order, shape, energy, family)`` of every line.

    Each line's shape is its own.  Lines closer than :data:`LABEL_CLUSTER` (relative) are one near-degenerate
    group (identical wires whose modes the rounding of their tensions splits by 1e-11-1e-8): their vectors
    are a basis of the group's eigenspace that this rounding sets, so each line gets the label, dominant
    element and energy shares of the whole eigenspace
    (:func:`~e2esus.analysis.mode_shapes.eigenspace_energies`), the same on either path.
    """
    if sh is None:
        return [("", "", "", None, {}, {}, "")] * len(lines)
    out = [label_mode(model, s_eval, Rs, sh, asm, None, ys) for (_, _, _, _, (s_eval, Rs, ys), _) in lines]
    for group in _clusters([ln[0] for ln in lines]):
        if len(group) < 2:
            continue
        s_eval = lines[group[0]][4][0]
        Rs = [R for k in group for R in lines[k][4][1]]
        ys = [y for k in group for y in lines[k][4][2]]
        label, el, dof, order, _, frac, fam = label_mode(model, s_eval, Rs, sh, asm, None, ys)
        for k in group:
            out[k] = (label, el, dof, order, out[k][4], frac, fam)
    return out
