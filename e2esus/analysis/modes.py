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
import sympy as sp

from ..errors import ModelError
from .mode_precision import METHOD_RANK, RootInfo, damped_pole, det_error, merge_degenerate, pole_factor, root_error
from .mode_clusters import contour_roots, refine_groups
from .closed_loop_pencil import EDGE, gap_radius, closed_loop_roots, in_band, winding_adaptive
from .mode_problem import Problem, numeric_stamps, problem_data, rational_poles
from .mode_search import WINDOW, damped_window_roots, undamped_on_inertia
from .mode_shapes import Shapes, joint_map, label_mode, null_vectors, numeric_null_vectors

__all__ = ["Mode", "ModeTable", "RootInfo", "find_modes", "plant_resonances"]

_GUARD = 1e-11          # relative half-width of the cut around a pole of T's entries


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
        damped = any(m.damped for m in self)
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
        used = {m.method for m in self}
        for method in ("30-digit", "pole", "damped pole", "pencil", "window"):
            if method in used:
                lines.append(f"  {_HOW[method]}: {_HOW_NOTE[method]}")
        return "\n".join(lines)


def _q_text(m):
    """Q as printed: a lower bound ``>Q`` where the damping ``-Re s`` is within the root's error estimate."""
    if m.error > 0 and abs(m.s.real) <= m.error and (m.damped or m.s.real != 0):
        return f">{abs(m.s) / (2 * m.error):.3g}"
    return f"{m.q:.4g}" if m.damped else "inf"


_HOW = {"double": "dbl", "30-digit": "30d", "pole": "pole", "damped pole": "dpol", "pencil": "pen", "window": "wndw"}
_HOW_NOTE = {
    "window": "within 1e-7 of a pole of T's entries, where the secant on det T is rounding: the damped root "
              "from the unfolded pencil of T_n about the pole (docs/modes.md)",
    "pencil": "the continuation from the open loop failed: every root at once from the eigenvalues of the "
              "linearised (rational) numeric form, polished by the secant on D (docs/modes.md)",
    "30-digit": "next to a pole of T's entries, where double precision cannot resolve it: counted and refined "
                "in 30-digit arithmetic",
    "pole": "exactly at a pole of T's entries (wires vibrating between motionless ends): counted across it "
            "in 30 digits, err = the cut's half-width",
    "damped pole": "a mode at a wire's pole, carried to the damped wire's pole (z(s) = i n pi; the bodies do not "
                   "move in it)",
}




def _pole_modes(prob, p, jump, gap):
    """Mode shapes (joint-form reactions) of the modes exactly at the pole ``p`` (rad/s), or ``None``.

    Near the pole ``K(w) = -T(i w)/w^2 = K_reg - A A^T/(w - p)`` with ``A A^T``
    the (positive semi-definite) residue.  A mode ``K R = 0`` at ``w -> p``
    needs ``K_reg R + A q = 0`` and ``A^T R = 0`` (``q = -A^T R/(w - p)``):
    the null space of the bordered matrix ``[[K_reg, A], [A^T, 0]]``.  Its
    dimension is ``rank(A) - jump``, ``jump`` being the rise of the negative
    count across the pole; both are measured, and must agree.
    """
    delta = min(1e-6 * p, 0.25 * gap)
    w = np.array([p - delta, p + delta])
    T = prob.T(1j * w).real
    K = -T / (w**2)[:, None, None]
    K = 0.5 * (K + np.swapaxes(K, 1, 2))
    B = 0.5 * (K[0] - K[1]) * delta
    Kreg = 0.5 * (K[0] + K[1])
    lam, U = np.linalg.eigh(0.5 * (B + B.T))
    # B = A A^T - K_reg' delta^2: the regular part's slope (K_reg' >= 0, Foster) adds a negative part that can be
    # far larger than the residue (the end forces of nearly massless wires, 1/(rho l w^2)); the residue's rank is
    # counted above the rounding of the whole of B
    big = lam > 1e-8 * max(float(np.max(np.abs(lam))), 1e-300)
    rank = int(np.count_nonzero(big))
    count = rank - jump
    if count <= 0:
        return None
    A = U[:, big] * np.sqrt(lam[big])
    A *= np.linalg.norm(Kreg, 2) / max(np.linalg.norm(A, 2), 1e-300)
    n = Kreg.shape[0]
    M = np.block([[Kreg, A], [A.T, np.zeros((rank, rank))]])
    vh = np.linalg.svd(M)[2]
    return [vh[-1 - j][:n].astype(complex) for j in range(count)]




def _undamped(prob, w_lo, w_hi, n_grid, pole_grid=4000):
    """Resonances of an undamped problem: list of ``(omega, multiplicity)``.

    Sets on ``prob``: ``ranks`` (per hyperbolic argument, the largest jump of
    the count across its poles), ``pole_orders`` (``(p, k, n, jump)`` of
    every cut pole: the factor that removes it from ``det T``),
    ``pole_modes`` and ``root_info`` (``omega -> RootInfo``).
    """
    from scipy.optimize import brentq

    na = len(prob.args)
    poles = [(p, k) for p, k in prob.poles_on_axis(w_lo, w_hi) if w_lo < p < w_hi]
    poles += [(p, na) for p, _ in rational_poles(prob.model, prob.pvec, w_lo, w_hi, n_grid=pole_grid)]
    sub = {k: sp.Float(float(v)) for k, v in zip(prob.parameters, prob.pvec)}
    for el in prob.model.elements:
        poles += [(p, na) for p in el.axis_poles(sub, w_lo, w_hi)]
    poles.sort()
    merged, spread = [], {}
    for p, k in poles:   # coincident poles (e.g. two identical wires) are cut once
        if merged and p <= merged[-1][0] * (1 + 4 * _GUARD):
            spread[merged[-1][0]] = p - merged[-1][0]
            continue
        merged.append((p, k))
    poles = merged
    prob.pole_list = [p for p, _ in poles]
    edges = [(w_lo, None)]
    for p, k in poles:
        # (the cut covers every pole merged into it: four identical wires' poles differ by 1.6e-11 in the
        # 3-D tapered quad, the rounding of their tensions, and a count between them is a count at a pole)
        edges += [(p * (1 - _GUARD), k), ((p + spread.get(p, 0.0)) * (1 + _GUARD), k)]
    edges.append((w_hi, None))
    segments = [(edges[i][0], edges[i + 1][0]) for i in range(0, len(edges), 2)]
    # pole ranks (the jump of the negative count across each cut)
    rank_of = {}
    prob.pole_orders = []
    if poles:
        cut = np.array([e[0] for e in edges[1:-1]])
        nc = prob.neg(cut)
        for j, (p, k) in enumerate(poles):
            jump = int(nc[2 * j + 1] - nc[2 * j])
            rank_of.setdefault(k, []).append(jump)
            if k < na:
                prob.pole_orders.append((p, k, prob.harmonic(k, p), jump))
    prob.ranks = [max(rank_of[k]) if rank_of.get(k) else 1 for k in range(na)]
    # modes exactly at a pole (a wire vibrating between motionless ends, several wires in a collective
    # mode): the jump of the count across the pole is the rank of the pole's residue minus their number
    found, info = [], []
    prob.pole_modes = {}
    if poles:
        pw = [p for p, _ in poles]
        for j, (p, k) in enumerate(poles):
            others = [abs(q - p) for q in pw if q != p]
            at = _pole_modes(prob, p, int(nc[2 * j + 1] - nc[2 * j]), min(others) if others else p)
            if at is not None:
                prob.pole_modes[p] = at
                found.append((p, len(at)))
                info.append(RootInfo(_GUARD * p + spread.get(p, 0.0), "pole", len(at), p))

    span = math.log(w_hi / w_lo)
    widened = {}    # index in found -> the eigenvalue's root, of roots taken from a widened bracket
    near_pole = prob.NEAR_POLE

    def nearest_pole(x):
        return min(prob.pole_list, key=lambda q: abs(x - q)) if prob.pole_list else None

    def careful(a, b):
        """A simple root bracketed within NEAR_POLE of a pole: Brent on the 30-digit determinant."""
        xtol = 1e-15 * b
        _, ref = prob.mp_det(a)
        try:
            root = brentq(lambda x: prob.mp_det(x, ref)[0], a, b, xtol=xtol, rtol=4 * np.finfo(float).eps)
        except ValueError:      # the double count at an edge and the 30-digit sign there disagree: a root at it
            return 0.5 * (a + b), b - a
        return root, max(xtol, np.finfo(float).eps * root)

    def isolate(a, b, na, nb, lo, hi, depth=0):
        c = na - nb
        if c <= 0:
            return
        near = prob._near_pole(np.array([a, b]))
        if near[0] != near[1]:
            # a bracket reaching into the neighbourhood of a pole: split at its edge (counted in double)
            q = nearest_pole(b if near[1] else a)
            edge = q * (1 - near_pole * (1 + 1e-6)) if near[1] else q * (1 + near_pole * (1 + 1e-6))
            if a < edge < b and not prob._near_pole(np.array([edge]))[0]:
                ne = int(prob.neg([edge])[0])
                isolate(a, edge, na, ne, lo, hi, depth + 1)
                isolate(edge, b, ne, nb, lo, hi, depth + 1)
                return
            near[:] = True          # (from the edge itself) the near side decides
        if c == 1 and near[0]:
            root, err = careful(a, b)
            found.append((root, 1))
            info.append(RootInfo(err, "30-digit"))
            return
        if c == 1:
            k = na - 1
            fa, fb = prob.eig(a, k), prob.eig(b, k)
            if fa >= 0 or fb <= 0:
                x = a if fa >= 0 else b
                found.append((x, 1))
                info.append(RootInfo(max(b - a, root_error(prob, x, 1)), "double"))
                return
            # the eigenvalue brackets the root to 1e-9; the determinant polishes it to rounding
            root = brentq(lambda x: prob.eig(x, k), a, b, xtol=1e-9 * b, rtol=1e-9)
            polished = _polish(prob, a, b, root, lo, hi)
            on_det = polished != root and a <= polished <= b
            if not on_det:
                # no sign change of the determinant in the bracket: the eigenvalue refined, kept in case the
                # widened bracket's root turns out to be another mode's (checked once all are found)
                fallback = brentq(lambda x: prob.eig(x, k), a, b, xtol=1e-15 * b, rtol=1e-15)
                if polished == root:
                    polished = fallback
                else:
                    widened[len(found)] = fallback
            found.append((polished, 1))
            info.append(RootInfo(det_error(prob, polished) if on_det else root_error(prob, polished, 1),
                                 "double"))
            return
        if b - a <= 1e-13 * b or depth > 200:
            x = 0.5 * (a + b)
            found.append((x, c))
            info.append(RootInfo(max(b - a, root_error(prob, x, c)), "30-digit" if near.any() else "double"))
            return
        m = math.sqrt(a * b)
        if near[0]:
            # next to a pole: halve the distance to it geometrically while the two ends' distances differ
            q = nearest_pole(m)
            da, db = abs(a / q - 1), abs(b / q - 1)
            if (a - q) * (b - q) > 0 and max(da, db) > 2 * min(da, db) > 0:
                m = q * (1 + math.copysign(math.sqrt(da * db), a - q))
        nm = int(prob.neg([m])[0])
        isolate(a, m, na, nm, lo, hi, depth + 1)
        isolate(m, b, nm, nb, lo, hi, depth + 1)

    for a, b in segments:
        if b <= a:
            continue
        npts = max(3, int(round(n_grid * math.log(b / a) / span)))
        w = np.geomspace(a, b, npts)
        nw = prob.neg(w)
        if np.any(np.diff(nw) > 0):
            raise ModelError(prob.model.source, "modes",
                             "the flexibility matrix is not monotone in frequency (is the model lossless and reciprocal?)")
        for i in np.nonzero(nw[:-1] > nw[1:])[0]:
            isolate(w[i], w[i + 1], int(nw[i]), int(nw[i + 1]), a, b)
    # a widened bracket may reach the root of a neighbouring mode (two nearly degenerate violin modes whose
    # determinant has a double root): such a root found twice is replaced by the eigenvalue's roots
    twice = [i for i in widened if any(j != i and abs(found[i][0] / x - 1) < 1e-9 for j, (x, _) in enumerate(found))]
    for i in twice:
        found[i] = (widened[i], 1)
        info[i] = RootInfo(root_error(prob, widened[i], 1), "double")
    order = sorted(range(len(found)), key=lambda i: found[i][0])
    out, infos = merge_degenerate([found[i] for i in order], [info[i] for i in order])
    prob.root_info = dict(zip([w for w, _ in out], infos))
    return out


def _undamped_search(prob, w_lo, w_hi, n_grid):
    """Resonances of an undamped problem, ``[(omega, multiplicity)]``: on the numeric form's inertia
    (:func:`~e2esus.analysis.mode_search.undamped_on_inertia`) with the compiled kernel, the reference
    search (:func:`_undamped`) for the windows next to the wires' poles it cannot resolve, or throughout
    without the kernel."""
    if prob.factor is None:
        return _undamped(prob, w_lo, w_hi, n_grid)

    def reference(pr, lo, hi):
        # the reference path throughout (its determinant too: the compiled one next to a pole is the rounding
        # the careful path is there to avoid), its results set on ``pr``
        whole = (lo, hi) == (w_lo, w_hi)
        ref = Problem(pr.model, pr.pvec, data=problem_data(pr.model, False))
        ref.NEAR_POLE = pr.NEAR_POLE
        out = _undamped(ref, lo, hi, n_grid if whole else 3, pole_grid=4000 if whole else 16)
        for name in ("ranks", "pole_orders", "pole_modes", "root_info", "pole_list"):
            setattr(pr, name, getattr(ref, name))
        return out

    return undamped_on_inertia(prob, w_lo, w_hi, n_grid, reference)


def _polish(prob, a, b, root, lo=None, hi=None, reach=0.02):
    """A simple root bracketed near ``(a, b)`` refined on ``det T`` of the numeric form (:meth:`Problem.det_sign`).

    The count's eigenvalue brackets the root but, for modes whose reactions
    differ by lever arms of millimetres (pitch of a body hung 1 mm above its
    centre of mass), places it only to about 1e-3: the sign change of the
    count can fall one grid interval away from the resonance.  The
    determinant of the bordered form changes sign at the resonance and
    resolves it to rounding.  Without a sign change in ``(a, b)`` the bracket
    is widened step by step (doubling, within the segment ``(lo, hi)``
    between pole cuts and at most ``reach`` relative on either side); the
    first sign change found, on the side nearer ``root``, is refined.
    ``root`` is kept if there is none (no bordered form, or a double root).

    Parameters
    ----------
    prob : Problem
    a, b : float
        Bracket of the count's sign change, rad/s.
    root : float
        Zero of the count's eigenvalue in ``(a, b)``, rad/s.
    lo, hi : float, optional
        Segment between pole cuts (rad/s) the widened bracket stays in.
    reach : float
        Largest relative widening on either side.
    """
    from scipy.optimize import brentq

    lo = a if lo is None else lo
    hi = b if hi is None else hi
    try:
        fa, ref = prob.det_sign(a)
        fb, _ = prob.det_sign(b, ref)

        def sign(x):
            return prob.det_sign(x, ref)[0]

        def changes(fx, fy):
            return fx != 0 and fy != 0 and (fx > 0) != (fy > 0)

        bracket = None
        if changes(fa, fb):
            bracket = (a, b)
        else:
            step = max(b / a - 1.0, 1e-6)
            la, lf, ra, rf = a, fa, b, fb
            while bracket is None and step <= 2 * reach:
                na_ = max(lo, a / (1 + step), root / (1 + reach))
                nb_ = min(hi, b * (1 + step), root * (1 + reach))
                sides = []
                if na_ < la:
                    fna = sign(na_)
                    if changes(fna, lf):
                        sides.append((root - la, (na_, la)))
                    la, lf = na_, fna
                if nb_ > ra:
                    fnb = sign(nb_)
                    if changes(rf, fnb):
                        sides.append((ra - root, (ra, nb_)))
                    ra, rf = nb_, fnb
                if sides:
                    bracket = min(sides)[1]
                step *= 2
        if bracket is None:
            return root
        return brentq(sign, bracket[0], bracket[1], xtol=1e-15 * bracket[1], rtol=1e-15)
    except (ValueError, np.linalg.LinAlgError):
        return root


def _logD(prob, s):
    """``log D(s)`` with ``D = det T * prod (sinh z / z)^r`` (or ``cosh z``), complex."""
    # the numeric form (bordered: no poles at the bodies' own frequencies; loops as polynomial rows), always
    # on the compiled kernel; the reference path keeps the joint form for the plant
    val = prob.logdet(s, numeric=getattr(prob, "det_numeric", False) or prob.factor is not None)
    if val.real == -np.inf and getattr(prob, "deflate", ()):
        # exactly on a root of a divided-out denominator (its loop's rows vanish): 0/0, evaluated beside it
        return _logD(prob, s * (1 + 1e-10))
    orders = getattr(prob, "pole_orders", None)
    if prob.args and orders is not None:
        # each cut pole removed to its own order (the jump of the count across it: coincident wires' poles
        # cut once, a harmonic's order may differ from another's), by a factor that follows it off the axis
        z = prob.z_at(s)
        for _, k, n, jump in orders:
            if jump > 0:
                val += jump * np.log(pole_factor(z[k], prob.args[k][1], n))
    elif prob.args:
        z = prob.z_at(s)
        for (name, kind, _), zk, r in zip(prob.args, z, prob.ranks):
            if r == 0:
                continue
            f = np.sinh(zk) / zk if kind == "sinh" else np.cosh(zk)
            val += r * np.log(f)
    for coeffs in getattr(prob, "deflate", ()):
        # an open loop's denominator is an exact factor of det T: divided out (its roots stay put)
        val -= np.log(complex(coeffs(s)))
    for r, m in getattr(prob, "deflate_roots", ()):
        # roots found already (of a nearly degenerate group): divided out, so the secant finds the next one
        val -= m * np.log(complex(s - r))
    return val


def _secant(prob, s0, tol=1e-13, maxit=80, steps=None, mult=1):
    """Complex secant iteration on ``D^(1/mult)``; returns ``(s, converged)`` (``steps``: a list the last
    step's size in rad/s is appended to).  ``mult``: the multiplicity of the root sought (a degenerate
    group: ``D`` vanishes as its ``mult``-th power there, and the root of ``D^(1/mult)`` is simple)."""
    s_prev, s = s0, s0 * (1 + 1e-7) + 1e-9 * abs(s0)
    l_prev, l_cur = _logD(prob, s_prev), _logD(prob, s)
    for _ in range(maxit):
        d = l_prev - l_cur
        if mult != 1:       # (componentwise: a complex division would turn an infinite log into NaN)
            d = complex(d.real / mult, d.imag / mult)
        ratio = np.exp(d)          # (D(s_prev) / D(s))^(1/mult)
        den = 1.0 - ratio
        if den == 0 or not np.isfinite(den):
            return s, False
        step = (s - s_prev) / den
        s_prev, l_prev = s, l_cur
        s = s - step
        if not np.isfinite(s):
            return s_prev, False
        l_cur = _logD(prob, s)
        if abs(step) <= tol * abs(s) or l_cur.real == -np.inf:   # converged, or landed on an exact zero
            if steps is not None:
                steps.append(max(abs(step), np.finfo(float).eps * abs(s)))
            return s, True
    return s, False


def _damping_parameters(model, damping):
    if damping is not None:
        names = [damping] if isinstance(damping, str) else list(damping)
        for n in names:
            if n not in model.symbols:
                raise ModelError(model.source, "modes.damping", f"unknown parameter {n!r}")
        return names
    declared = set(getattr(model, "loss_switches", {}).values())     # every element's losses, through its switch
    for el in model.elements:
        declared |= {str(x) for x in el.damping_symbols()}
    return [n for n in model.symbols if n in declared]


def _is_real(prob, w_lo, w_hi):
    w = np.geomspace(w_lo, w_hi, 7)
    with np.errstate(all="ignore"):
        T = prob.numeric_matrices(1j * w)["T"]
    return float(np.max(np.abs(T.imag))) <= 1e-10 * float(np.max(np.abs(T.real)) or 1.0)


def _follow(prob, p_from, p_to, s0, taken, max_move=0.1, h_min=1e-3, depth=0, mult=1, tol=1e-13):
    """Follow a root of ``D`` from parameters ``p_from`` to ``p_to``: predictor-corrector continuation.

    The parameters move along the straight line in adaptive steps; each
    step predicts the root by linear extrapolation of the last two and
    corrects it with the complex secant.  A step is accepted only if the
    corrected root lies within ``max_move * |s|`` of the prediction and the
    secant from it at the previous parameters returns to the previous root
    (so the path cannot jump to a neighbouring root's), otherwise it is
    halved.  Where a complex pair meets on the real axis (a mode becoming
    overdamped) the step cannot pass; the path continues from the two real
    roots just beyond.

    Returns the root, or ``None`` if the step falls below ``h_min`` or the
    end point is a root already in ``taken``.
    """
    def distinct(s):
        return all(abs(s - r) > 1e-9 * abs(s) and abs(s - r.conjugate()) > 1e-9 * abs(s) for r in taken)

    ended_taken = False

    # a repeated root (two equal filter poles) splits: its copies start a little apart (tried only when the
    # path from the root itself ends at a root found already)
    starts = [s0] + ([s0 + d * abs(s0) for d in (0.01j, -0.01j, 0.01, -0.01)] if depth == 0 else [])
    for k, start in enumerate(starts):
        if k == 1 and not ended_taken:
            break
        s, ok = _secant(prob.with_pvec(p_from), start, tol=tol, mult=mult, maxit=400 if depth == 0 else 80)
        if not ok and k == 0:
            # a double root at the start (two equal filter poles, the gain at zero): the secant's last digits
            # are rounding there; the start is the root to its offset, and the reversible steps check the path
            s, ok = complex(start), True
        if not ok:
            continue
        # the first prediction is the start itself: from a multiple root, the side it was pushed to
        alpha, h, prev, first = 0.0, 0.25, None, complex(start)
        while alpha < 1.0:
            h = min(h, 1.0 - alpha)
            pred = (first if prev is None else s + (s - prev[1]) * h / prev[0])
            a_new = alpha + h if alpha + h < 1.0 - 1e-12 else 1.0
            s_new, ok = _secant(prob.with_pvec(p_from + a_new * (p_to - p_from)), pred, tol=tol, mult=mult)
            if ok and np.isfinite(s_new) and abs(s_new - pred) <= max_move * abs(pred):
                # reversible: from the new root the secant at the old parameters returns to the old root
                # (a step that jumped to a neighbouring root's path would return to that path instead)
                back, ok = _secant(prob.with_pvec(p_from + alpha * (p_to - p_from)), s_new, tol=tol, mult=mult)
                # (to well within the distance of any other root: 1e-4 relative, still far above the
                # secant's accuracy at a double root, about 1e-8)
                ok = ok and abs(back - s) <= min(0.1 * abs(s_new - s), 1e-4 * abs(s)) + (1e-12 if tol <= 1e-13 else 10 * tol) * abs(s)
            else:
                ok = False
            if ok:
                prev = (a_new - alpha, s)
                s, alpha = complex(s_new), a_new
                h *= 2.0
            else:
                h *= 0.5
                # the smallest step is relative to how far the path has come: from zero gain a loop of large
                # gain moves its roots at 1e-4 of the path as far as the rest does (the active platform's
                # seismometer loops), so the path starts in steps of 1e-6 of h_min and grows
                h_lo = h_min * min(1.0, max(100.0 * alpha, 1e-6))
                # near the real axis a shrinking step means a pair about to meet there: split it now
                if h < h_lo or (h < 30 * h_lo and abs(s.imag) < 0.1 * abs(s) and depth < 3):
                    break
        if alpha >= 1.0 and distinct(s):
            return complex(s)
        ended_taken = alpha >= 1.0
        if alpha < 1.0 and abs(s.imag) < 0.3 * abs(s) and depth < 3:
            # stuck where a pair meets on the real axis (the mode becomes overdamped): a little further
            # on, the pair is two real roots; follow each (a real root stays real) and keep a new one
            p_mid = p_from + min(1.0, alpha + 0.02) * (p_to - p_from)
            reals = []
            for d in (0.0, 0.02, -0.02, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2):
                r, ok = _secant(prob.with_pvec(p_mid), complex(s.real * (1 + d), 0.0))
                if ok and np.isfinite(r) and abs(r.imag) <= 1e-9 * abs(r) and abs(r - s) < 0.5 * abs(s) \
                        and all(abs(r - q) > 1e-7 * abs(r) for q in reals):
                    reals.append(complex(r.real, 0.0))
            for r in reals:
                end = _follow(prob, p_mid, p_to, r, taken, max_move, h_min, depth + 1)
                if end is not None:
                    return end
            return None
    return None


def _damped_pole_root(prob, orders, p):
    """The damped root of the modes exactly at the undamped pole ``p`` (rad/s): the pole itself, moved.

    Those modes leave the bodies at rest (their wires' end forces cancel),
    so neither the bodies' losses nor the loops move them: they sit at the
    pole of their wires' entries at the damped parameters.  For a wire with
    a hyperbolic argument that is the root of ``z(s)^2 + (n pi)^2``
    (:func:`~e2esus.analysis.mode_precision.damped_pole`); for an element
    whose poles are found numerically (a stiff wire) it is the zero of
    ``1 / T_jj(s)`` for the diagonal entry ``j`` that blows up there
    (complex secant).  Returns ``(s, error)`` (rad/s) or ``None``.
    """
    for q, k, n, _ in orders:
        if abs(q / p - 1) <= 4 * _GUARD:
            kind = prob.args[k][1]
            return damped_pole(lambda x: complex(prob.z([x])[k, 0]), kind, n, 1j * p)

    def T(x):
        with np.errstate(all="ignore"):
            return prob.T([x])[0]

    j = int(np.argmax(np.abs(np.diagonal(T(1j * p * (1 + 1e-7))))))

    def g(x):
        v = T(x)[j, j]
        return 1.0 / v if v != 0 and np.isfinite(v) else 0.0

    s0, s1 = 1j * p * (1 + 1e-7), 1j * p * (1 - 1e-7)
    g0, g1 = g(s0), g(s1)
    for _ in range(60):
        if g1 == g0:
            return None
        s2 = s1 - g1 * (s1 - s0) / (g1 - g0)
        if not np.isfinite(s2):
            return None
        s0, g0, s1, g1 = s1, g1, s2, g(s2)
        if abs(s1 - s0) <= 1e-14 * abs(s1) or g1 == 0:
            return s1, max(abs(s1 - s0), np.finfo(float).eps * abs(s1))
    return None


#: undamped roots closer than this (relative) form a group that a common loss moves as a whole (a violin group's
#: members 1e-9 to 1e-8 apart, moved by 1e-6): if its members cannot be followed one by one, it is one root
CLUSTER = 1e-7


def _damped_from(prob, p0, pvec, w0, mult, tol, group, taken, max_move=0.5):
    """One root followed by the secant while the parameters go from ``p0`` to ``pvec`` (the losses switch on).

    ``w0``: the start, rad/s (real: the undamped root ``i w0``; complex:
    ``s`` itself), multiplicity ``mult``.  In 1, 4 or 16 steps of the
    parameters; the roots in ``group`` are divided out of ``D`` (those of
    the same group found already), the end must lie within ``max_move``
    relative of the start and differ from every root of ``taken``.  Returns
    ``(s, last step)`` (rad/s) or ``None``.
    """
    s0 = complex(w0) if isinstance(w0, complex) else 1j * w0
    w0 = abs(s0)
    for steps in (1, 4, 16):
        s, ok, last = s0, True, []
        for alpha in np.linspace(0, 1, steps + 1)[1:]:
            pa = prob.with_pvec(p0 + alpha * (pvec - p0))
            pa.deflate_roots = group
            # a degenerate root as one root of its multiplicity (secant on D^(1/m)), to its own spread; inside a
            # group of modes 1e-9 apart moved as a whole by 1e-6, it first converges linearly: a few hundred steps
            s, ok = _secant(pa, s, steps=last, mult=mult, tol=tol, maxit=400)
            if not ok:
                break
        if ok and abs(s - s0) < max_move * w0 and all(abs(s - r) > 1e-9 * abs(s) for r in taken):
            # the rounding of D near the root: the secant once more from beside it
            again, ok2 = _secant(pa, s * (1 + 1e-9), mult=mult, tol=tol, maxit=400)
            noise = abs(again - s) if ok2 else abs(s - s0)
            return s, max(last[-1] if last else 0.0, noise)
    return None


def _window_seeds(prob, stages, seeds, info, poles):
    """The damped roots of the undamped modes beside a pole of the wires' entries, without following them.

    Within ``WINDOW`` of a pole ``q`` (rad/s; the wires' violin modes that move the bodies a little: the
    3-D quad's 2.3e-9 and 2.1e-8 above its steel wires' pole at 493.73 Hz) ``log D`` in double precision is
    rounding: ``det T_n`` there is ``e^{-r}`` times the roots' factor, and the cancellation leaves nothing of
    it at ``e < 1e-8``.  A secant followed on it from such a root converged to the root's start or to its
    neighbour, on one path or the other.  So these roots are taken at each parameter vector of ``stages``
    (the open loop, then the closed one) from the unfolded pencil of ``T_n`` about the pole there
    (:func:`~e2esus.analysis.mode_search.damped_window_roots`), which evaluates nothing closer to it than
    ``3e-6``, and matched stage to stage to the nearest (the losses and loops move them by far less than
    their spacing).  A window whose pencil does not find, at every stage, as many modes at the pole and
    beside it as the undamped search (the two steps of the pencil disagreeing, a merged line) is left to
    the secant.

    Parameters
    ----------
    prob : Problem
    stages : list of ndarray
        Parameter vectors, in order.
    seeds : list of (float, int)
        The undamped roots (rad/s) and their multiplicities.
    info : dict
        ``{omega: RootInfo}`` of the undamped roots.
    poles : list of float
        The undamped poles of the wires' entries (rad/s) whose orders are known (``pole_orders``).

    Returns
    -------
    dict
        ``{omega: ([root at each stage], error rad/s)}`` for the seeds taken here.
    """
    from scipy.optimize import linear_sum_assignment

    out = {}
    for q in sorted(set(poles)):
        beside = [(w, m) for w, m in seeds if not info[w].at_pole and 0 < abs(w / q - 1) <= WINDOW]
        if not beside or any(m != 1 for _, m in beside):
            continue
        mine = [(w, m) for w, m in seeds if info[w].at_pole and abs(info[w].pole / q - 1) <= 4 * _GUARD]
        if any(m != info[w].at_pole for w, m in mine):
            continue        # (a root merged with the pole's modes goes with them)
        at = sum(m for _, m in mine)
        others = [abs(x - q) for x in poles if abs(x / q - 1) > 4 * _GUARD]
        gap = min(others) if others else q
        prev = [1j * w for w, _ in beside]
        paths, errs = [[x] for x in prev], [0.0] * len(prev)
        for pv in stages:
            pr = prob.with_pvec(pv)
            hit = _damped_pole_root(pr, prob.pole_orders, q)
            if hit is None:
                break
            center = hit[0].conjugate() if hit[0].imag < 0 else hit[0]
            res = damped_window_roots(pr, q, center, gap)
            if res is None or res[0] != at or len(res[1]) != len(prev):
                break
            cost = np.abs(np.subtract.outer(np.array(prev), np.array([r for r, _ in res[1]])))
            _, cols = linear_sum_assignment(cost)
            prev = [res[1][j][0] for j in cols]
            for i, j in enumerate(cols):
                paths[i].append(res[1][j][0])
                errs[i] = max(errs[i], res[1][j][1])
        else:
            for (w, _), path, err in zip(beside, paths, errs):
                out[w] = (path[1:], max(err, info[w].error))
    return out


def _damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi):
    """The damped roots of a model without loops, from the undamped ``seeds`` (``(omega, multiplicity)``).

    Modes exactly at a wire's pole go to the damped pole
    (:func:`_damped_pole_root`).  The others are followed by the secant on
    ``D`` (:func:`_damped_from`), in groups of roots closer than
    :data:`CLUSTER`: the largest groups first, each member of a group with
    the members found before divided out.  A group whose members cannot be
    followed one by one (their secants wander between roots 1e-9 apart
    under a shift of 1e-6) is followed as one root of its whole
    multiplicity, its spread in the error estimate.

    Returns
    -------
    (list of (complex, int), dict)
        Roots with multiplicity, and ``{root: (error rad/s, method, undamped pole or None, modes at it)}``.
    """
    roots, meta, rest = [], {}, []
    for w0, mult in seeds:
        inf = prob0.root_info[w0]
        if inf.at_pole:
            # modes exactly at a wire's pole: the bodies at rest, only the wires' own loss moves them
            hit = _damped_pole_root(prob, prob.pole_orders, inf.pole)
            if hit is None:
                raise ModelError(model.source, "modes", f"the damped pole of the wires' entries at "
                                 f"{inf.pole / (2 * math.pi):.6g} Hz (modes exactly at it) was not found")
            sp_, err = hit
            sp_ = sp_.conjugate() if sp_.imag < 0 else sp_
            # (roots merged with the pole, within the finder's resolution of it, go with it: D is not
            # evaluated at the pole itself)
            if w_lo <= abs(sp_) <= w_hi:
                roots.append((sp_, mult))
                meta[sp_] = (max(err, inf.error), "damped pole", inf.pole, mult)
            mult = 0
        if mult > 0:
            rest.append((w0, mult, inf))
    window = _window_seeds(prob, [pvec], seeds, prob0.root_info, [q for q, *_ in prob.pole_orders])
    for w0, (path, err) in window.items():
        s_ = path[-1]
        if w_lo <= abs(s_) <= w_hi:
            roots.append((s_, 1))
            meta[s_] = (err, "window", None, 0)
    rest = [t for t in rest if t[0] not in window]
    rest.sort(key=lambda t: t[0])
    clusters = []
    for item in rest:
        if clusters and item[0] - clusters[-1][-1][0] <= CLUSTER * item[0]:
            clusters[-1].append(item)
        else:
            clusters.append([item])

    def others(w0, extra=()):
        found = [(r, m) for r, m in roots + list(extra) if meta.get(r, (0, ""))[1] != "damped pole"]
        return [(r, m) for r, m in found if abs(r - 1j * w0) < 1e-3 * w0], [r for r, _ in found]

    for cl in sorted(clusters, key=lambda c: -sum(m for _, m, _ in c)):
        found = []
        for w0, mult, inf in sorted(cl, key=lambda t: -t[1]):
            group, taken = others(w0, [(r, m) for r, m, _ in found])
            hit = _damped_from(prob, p0, pvec, w0, mult, max(1e-13, 2 * inf.error / w0), group, taken)
            if hit is None:
                found = None
                break
            err = max(hit[1], inf.error if mult > 1 else 0.0, np.finfo(float).eps * w0)
            found.append((hit[0], mult, (err, inf.method)))
        if found is None:
            w_first = cl[0][0]
            if len(cl) == 1:
                raise ModelError(model.source, "modes",
                                 f"damped search from the undamped mode at {w_first / (2 * math.pi):.6g} Hz did not converge")
            total = sum(m for _, m, _ in cl)
            wc = sum(w * m for w, m, _ in cl) / total
            spread = cl[-1][0] - w_first + max(inf.error for _, _, inf in cl)
            group, taken = others(wc)
            hit = _damped_from(prob, p0, pvec, wc, total, max(1e-13, 2 * spread / wc), group, taken)
            if hit is None:
                raise ModelError(model.source, "modes", f"damped search from the undamped modes at "
                                 f"{w_first / (2 * math.pi):.6g} Hz (a group of {total}) did not converge")
            method = max((inf.method for _, _, inf in cl), key=METHOD_RANK.get)
            found = [(hit[0], total, (max(hit[1], spread), method))]
        for s_, mult, (err, method) in found:
            if w_lo <= abs(s_) <= w_hi:
                roots.append((s_, mult))
                meta[s_] = (err, method, None, 0)
    return roots, meta


def _refine_groups(prob, roots, meta, origin):
    """The damped roots closer than :data:`~e2esus.analysis.mode_clusters.GROUP` solved together on the
    final ``D`` (:func:`~e2esus.analysis.mode_clusters.refine_groups`); ``meta`` and ``origin`` follow."""
    # (the modes at a wire's pole are no zeros of D; beside it, D is rounding: the pencil's roots stay)
    skip = [s for s, _ in roots if meta.get(s, (0.0, ""))[1] in ("damped pole", "window")]

    def secant(z, m, rest):
        prob.deflate_roots = rest
        steps = []
        try:
            s, ok = _secant(prob, z, steps=steps, mult=m, tol=1e-13, maxit=200)
        finally:
            prob.deflate_roots = []
        return s, ok, steps[-1] if steps else abs(z)

    errors = {s: meta.get(s, (0.0,))[0] for s, _ in roots}
    new, changed = refine_groups(roots, errors, lambda s: _logD(prob, s), secant, skip)
    for s_new, (old, err) in changed.items():
        _, method, at, k = meta.get(old, (0.0, "double", None, 0))
        meta[s_new] = (err, method, at, k)
        if old in origin:
            origin[s_new] = origin[old]
    return sorted(new, key=lambda t: abs(t[0]))


def _closed_loop_roots(model, prob, params, damping, w_lo, w_hi, n_grid):
    r"""Closed-loop poles: the undamped mechanical modes and the filters' poles, followed as loss and gain switch on.

    The determinant of the closed-loop numeric form is
    ``det T * prod_l D_l(s) * det(I - K P)`` (:mod:`e2esus.control`); with
    the loop gains and the mechanical losses at zero its zeros are the
    undamped modes of the plant (found by the count) and the roots of the
    filters' denominators.  Each is followed by the complex secant on the
    pole-free ``D(s)`` first while the mechanical losses switch on (the
    open-loop modes, reported as ``open_frequency``/``open_q``), then while
    the loop gains go from zero to their values.

    The modes exactly at a pole of the wires' entries (wires vibrating
    between motionless ends) are invisible to ``D`` and to the loops: they
    are placed at the damped wires' pole (:func:`_damped_pole_root`).

    Where a path does not get through (the active platform: loops of gain
    2e10 that share their denominators in pairs, so that dozens of roots
    crowd the blend's 0.07-0.2 Hz and meet at branch points; docs/modes.md)
    and the numeric form is a matrix polynomial, every root is found at
    once instead (:func:`_pencil_closed_loop_roots`, without open-loop
    origins); otherwise the failure is a :class:`~e2esus.errors.ModelError`.
    Two loops into one actuator through the same poles
    (:func:`_shared_denominators`) make such double roots by construction:
    that model tries every root at once first.  Where that does not apply
    on the whole band (the wires' violin poles), every root at once below
    the first pole (:func:`_pencil_below_poles`) and the continuation above
    the split; the continuation of such a model divides the later loop's
    denominator of each shared pair out of ``D`` at every stage (an exact
    factor at every gain: the copy of the poles that no gain moves), places
    those copies at the poles' values, and its roots are checked against the
    argument principle on its band (:func:`_check_band_count`).

    Returns
    -------
    (list of (complex, int), dict, dict)
        The roots with their multiplicity, ``{root: (open-loop root or
        None, loop name or None)}`` (a loop name marks a filter's pole) and
        ``{root: (error in rad/s, method, undamped pole or None, modes at it)}``.
    """
    plant = model.plant
    params = dict(params or {})
    mech_params = {k: v for k, v in params.items() if k in plant.symbols}
    names = _damping_parameters(plant, damping)
    gains = model.control.gain_names()
    pvec = model.parameter_vector(params)
    p_lossless = model.parameter_vector({**params, **{n: 0.0 for n in names}, **{g: 0.0 for g in gains}})
    p_open = model.parameter_vector({**params, **{g: 0.0 for g in gains}})
    p_plant = plant.parameter_vector({**mech_params, **{n: 0.0 for n in names}})

    compiled = prob.factor is not None
    pdata = prob.data.plant

    def plant_modes():
        prob0 = Problem(plant, p_plant, compiled=compiled, data=pdata)
        if not _is_real(prob0, w_lo, w_hi):
            raise ModelError(model.source, "modes.damping",
                             "T(i omega) of the plant stays complex with the damping parameters set to zero; "
                             "name them with damping=[...]")
        found = _undamped_search(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
        # the pole orders by the plant's argument expressions (the closed loop numbers its own)
        orders = [(q, prob0.args[k][0], prob0.args[k][1], sp.srepr(prob0.args[k][2]), n, jump)
                  for q, k, n, jump in prob0.pole_orders]
        return found, prob0.ranks, orders, dict(prob0.root_info)

    # the plant's undamped modes do not depend on the loops: kept on its assembly (a gain scan finds them once)
    key = ("modes:plant-undamped", tuple(float(x) for x in p_plant), w_lo, w_hi, n_grid, compiled)
    if pdata is not None:
        if key not in pdata.cache:
            pdata.cache[key] = plant_modes()
        undamped, ranks, plant_orders, info = pdata.cache[key]
    else:
        undamped, ranks, plant_orders, info = plant.assembly.cached(key, plant_modes)
    index = {(name, kind, sp.srepr(arg)): k for k, (name, kind, arg) in enumerate(prob.args)}
    prob.pole_orders = [(q, index[(name, kind, rep)], n, jump) for q, name, kind, rep, n, jump in plant_orders
                        if (name, kind, rep) in index]
    meta, seed_error = {}, {}
    seeds = []
    for w, m in undamped:
        inf = info[w]
        if inf.at_pole:
            # modes at a wire's pole: the bodies stay at rest, the loops do not see them (open = closed)
            hit = _damped_pole_root(prob.with_pvec(p_open), prob.pole_orders, inf.pole)
            if hit is None:
                raise ModelError(model.source, "modes", f"the damped pole of the wires' entries at "
                                 f"{inf.pole / (2 * math.pi):.6g} Hz (modes exactly at it) was not found")
            sp_, err = hit
            if sp_.imag < 0:
                sp_ = sp_.conjugate()
            if in_band(sp_, w_lo, w_hi):
                # (roots merged with the pole, within the finder's resolution of it, go with it)
                meta[sp_] = (max(err, inf.error), "damped pole", inf.pole, m)
                seeds.append((sp_, m, "pole"))
            continue
        seeds.append((1j * w, m, None))
        seed_error[1j * w] = inf.error if m > 1 else 0.0
    sub = {sym: float(v) for sym, v in zip(prob.parameters, pvec)}
    for ln, lp in model.control.loops.items():
        for r in lp.filter.pole_values(sub):
            if r.imag >= 0 and w_lo * 0.98 <= abs(r) <= w_hi * 1.02:
                # off the real axis a little, so that two real roots may meet and become a pair
                seeds.append((complex(r.real, max(r.imag, 1e-6 * abs(r))), 1, ln))
    prob.ranks = ranks
    prob.det_numeric = True
    order = list(model.control.loops)
    shared = _shared_loops(model, sub)
    low = None
    if shared:
        # two loops into one actuator through the same poles: at zero gain a double root at each, which the
        # continuation cannot follow through the branch points (docs/modes.md); every root at once, where
        # the numeric form is a matrix polynomial on the band (else the continuation, as for any model)
        found = _pencil_closed_loop_roots(prob.with_pvec(pvec), w_lo, w_hi)
        if found is not None:
            return found
        # not on the whole band (the wires' violin poles): every root at once below the first pole, where it
        # applies, and the continuation above, with the shared denominators divided out
        low = _pencil_below_poles(prob.with_pvec(pvec), w_lo, w_hi, [q for q, *_ in prob.pole_orders])
        if low is not None:
            w_lo = low[3]
            seeds = [sd for sd in seeds if abs(sd[0]) >= 0.98 * w_lo]
    roots, origin = [], {}

    pnames = [str(x) for x in prob.parameters]
    gidx = [pnames.index(g) for g in gains]
    dens = [model.control.loops[ln].filter.den_function(sub) for ln in order]
    later = {order.index(ln) for ln in shared}
    # the copies of the shared poles that no gain moves: exact factors of D at every stage, divided out
    fixed = prob
    if later:
        fixed = prob.with_pvec(pvec)
        fixed.deflate = [dens[k] for k in sorted(later)]

    at_stage = [[] for _ in order]       # the roots found at the end of each stage, for distinctness
    lost = []                            # where a path stopped

    def staged(i, s, mult=1, tol=1e-13, p_start=None):
        """Follow a root while the loops switch on one after the other, from loop ``i``.

        The denominators of the loops still open are divided out, so that
        equal filters in several loops (a root of multiplicity several at
        zero gain) do not mix; and modes that only one loop moves (those of
        another symmetry family) stay put while the others switch on, so a
        path never has to pass close to a root of an unrelated family.
        A mechanical mode starts at loop 0, a filter's pole at its own loop
        (before, it does not move).
        """
        p_cur = (p_open if p_start is None else p_start).copy()    # (p_start: loops before i closed)
        for j in range(i):
            p_cur[gidx[j]] = pvec[gidx[j]]
        for j in range(i, len(order)):
            p_next = p_cur.copy()
            p_next[gidx[j]] = pvec[gidx[j]]
            stage = prob.with_pvec(p_cur)
            stage.deflate = [dens[k] for k in range(len(order)) if k > j or k in later]
            if mult > 1:
                # a degenerate root: the loop may split it (its members found a little along the path, each
                # followed on through the later loops), or move it whole
                parts = _split_follow(stage, p_cur, p_next, s, mult, tol, at_stage[j])
                if parts is not None and (len(parts) > 1 or parts[0][1] != mult):
                    out = []
                    for r, m in parts:
                        at_stage[j].append(r)
                        rest = [(r, m)] if j + 1 == len(order) else staged(j + 1, r, m, tol, p_next)
                        if rest is None:
                            return None
                        out += rest
                    return out
                nxt = parts[0][0] if parts is not None else None
            else:
                nxt = None
            if nxt is None:
                nxt = _follow(stage, p_cur, p_next, s, at_stage[j], mult=mult, tol=tol)
            if nxt is None:         # once more with finer steps (a path through a crowded region)
                nxt = _follow(stage, p_cur, p_next, s, at_stage[j], max_move=0.02, h_min=1e-5, mult=mult, tol=tol)
            if nxt is None:
                # a root the loop hardly moves (a violin mode): its motion is below the secant's rounding, which
                # the path's reversibility test cannot tell from a jump; the stepped secant, within 1e-6
                hit = _damped_from(stage, p_cur, p_next, s, mult, tol, [], at_stage[j], max_move=1e-6)
                nxt = None if hit is None else hit[0]
            if nxt is None:
                lost.append(s)
                return None
            at_stage[j].append(nxt)
            s, p_cur = nxt, p_next
        return [(s, mult)]


    window = _window_seeds(prob, [p_open, pvec], [(w, m) for w, m in undamped], info,
                           [q for q, *_ in prob.pole_orders])
    for w0, ((s_open, s_closed), err) in window.items():
        if w_lo <= abs(s_closed) <= w_hi:
            roots.append((s_closed, 1))
            origin[s_closed] = (s_open, None)
            meta[s_closed] = (err, "window", None, 0)
    copies = []
    for ln in shared:
        # a pole of a loop whose denominator an earlier loop into the same actuator repeats: a root of D at
        # every gain (the copy the sum of the two filters does not need), at the pole's value
        for r in model.control.loops[ln].filter.pole_values(sub):
            r = complex(r)
            if r.imag >= 0 and in_band(r, w_lo, w_hi):
                copies.append((r, 1))
                origin[r] = (None, ln)
                meta[r] = (4 * np.finfo(float).eps * abs(r), "double", None, 0)
    for s0, mult, loop in seeds:
        if loop in shared:
            continue
        if loop == "pole":
            roots.append((s0, mult))
            origin[s0] = (s0, None)
            continue
        if loop is None and s0.imag in window:
            continue
        tol = max(1e-13, 2 * seed_error.get(s0, 0.0) / abs(s0))
        s_open = s0 if loop is not None else _follow(prob, p_lossless, p_open, s0, [], mult=mult, tol=tol)
        if s_open is None and loop is None:
            # a mode the losses hardly move (a violin mode damped by the blades alone): the stepped secant
            hit = _damped_from(prob, p_lossless, p_open, s0, mult, tol, [], [], max_move=1e-4)
            s_open = None if hit is None else hit[0]
        if s_open is None:
            raise ModelError(model.source, "modes", f"open-loop search from the undamped mode at "
                             f"{abs(s0) / (2 * math.pi):.6g} Hz did not converge")
        paths = staged(0 if loop is None else order.index(loop), s_open, mult, tol)
        if paths is None:
            message = (f"closed-loop search from the open-loop mode at {abs(s_open) / (2 * math.pi):.6g} Hz "
                       + ("" if loop is None else f"(a pole of loop {loop}'s filter) ") + "did not converge")
            # every root at once from the linearised numeric form, where it is a matrix polynomial on the band's
            # circles (a rational model; wires far below their first violin pole, to rounding): else None
            found = _pencil_closed_loop_roots(prob.with_pvec(pvec), w_lo, w_hi)
            if found is not None:
                return found
            if shared:
                continue        # the root is sought where its path stopped, by the argument principle (below)
            raise ModelError(model.source, "modes", message)
        for s, m in paths:
            _closed_root(fixed, s, m, s0, s_open, loop, pvec, p_open, tol, w_lo, w_hi, roots, origin, meta,
                         seed_error)
    if shared:
        roots += [(s, m) for s, m in _missing_roots(fixed, roots, meta, w_lo, w_hi) if in_band(s, w_lo, w_hi)]
    roots += copies
    if shared:
        # no eigenpairs to count against here: the argument principle on the band the continuation covered
        _check_band_count(model, prob.with_pvec(pvec), roots, meta, w_lo, w_hi)
    if low is not None:
        roots = low[0] + roots
        meta.update(low[2])
    return roots, origin, meta


def _shared_denominators(model, values):
    """Whether two of ``model``'s loops drive one actuator through filters with the same poles (to 1e-12).

    Their pair's ``det`` holds one copy of those poles that no gain moves, next to the one that moves (a
    blended seismometer and displacement sensor: the active platform, docs/modes.md).
    """
    return bool(_shared_loops(model, values))


def _shared_loops(model, values):
    """The loops (in ``model.control.loops``' order) whose filter has the poles (to 1e-12) of an earlier loop
    into the same actuator: ``D`` holds their denominators as exact factors at every gain (docs/modes.md)."""
    def same(p, q):
        rest = list(q)
        for z in p:
            k = next((i for i, y in enumerate(rest) if abs(z - y) <= 1e-12 * max(abs(z), 1e-300)), None)
            if k is None:
                return False
            rest.pop(k)
        return not rest

    by_actuator, out = {}, []
    for ln, lp in model.control.loops.items():
        poles = lp.filter.pole_values(values)
        if poles and any(same(poles, other) for other in by_actuator.get(lp.actuator, [])):
            out.append(ln)
            continue
        by_actuator.setdefault(lp.actuator, []).append(poles)
    return out


def _deflated_logD(prob, z, divided):
    """``log D(z)`` with the simple roots ``divided`` (rad/s) divided out."""
    prob.deflate_roots = [(r, 1) for r in divided]
    try:
        return _logD(prob, z)
    finally:
        prob.deflate_roots = []


def _deflated_secant(prob, s0, divided):
    """The secant on ``D`` from ``s0`` (rad/s) with the roots ``divided`` divided out: ``(root, error)`` or ``None``.

    The error is the last step, or the rounding of ``D`` near the root (the secant once more from beside it),
    whichever is larger.
    """
    prob.deflate_roots = [(r, 1) for r in divided]
    try:
        r, ok = _secant(prob, s0, tol=1e-13, maxit=400)
        if not ok or not np.isfinite(r):
            return None
        steps = []
        again, ok2 = _secant(prob, r * (1 + 1e-9), steps=steps, tol=1e-13, maxit=400)
    finally:
        prob.deflate_roots = []
    noise = abs(again - r) if ok2 else 1e-9 * abs(r)
    return complex(r), max(steps[0] if steps else abs(r) * 1e-13, noise)


def _pencil_closed_loop_roots(prob, w_lo, w_hi, split=False):
    """The closed-loop roots of a model whose numeric form is a matrix polynomial on the band, all at once.

    Used when the continuation of :func:`_closed_loop_roots` fails (its docstring says why on the active
    platform): :func:`~e2esus.analysis.closed_loop_pencil.closed_loop_roots` on ``D`` (this model's
    :func:`_logD`, polished by :func:`_secant`).  A root is kept once, in the upper half plane (of a pair
    ``s``, ``conj(s)`` of the real form; with a loss angle the lower member of a pair is the upper's image to
    ``O(phi)`` and is dropped, a root near the real axis without such an image is kept), if it is in the band
    (:func:`~e2esus.analysis.closed_loop_pencil.in_band`).

    With ``split``, the band's top is moved down into the widest gap (in ``log``) of the moduli of the roots
    found within 15 % below ``w_hi``, and returned with the roots.

    Returns
    -------
    (list of (complex, int), dict, dict) or None
        As :func:`_closed_loop_roots` (no open-loop origins), or ``None`` when the numeric form is not a
        matrix polynomial or the roots found are not those the argument principle counts; with ``split``,
        the band's new top (rad/s) as a fourth member.
    """
    def logd(z, divided):
        return _deflated_logD(prob, z, divided)

    def polish(s0, divided):
        return _deflated_secant(prob, s0, divided)

    found = closed_loop_roots(lambda x: prob.numeric_matrices(x)["T"], logd, polish, w_lo, w_hi)
    if found is None:
        return None
    error = dict(found)
    upper = [r for r in error if r.imag > 0]
    keep = list(upper)
    for r in error:
        if r.imag <= 0 and not any(abs(r.conjugate() - u) < 0.5 * abs(r.imag) for u in upper):
            keep.append(r)
    if split:
        w_hi = gap_radius([abs(r) for r in error], w_hi / 1.15, w_hi)
    roots, meta = [], {}
    for r in sorted(keep, key=abs):
        s = r.conjugate() if r.imag < 0 else r
        if in_band(s, w_lo, w_hi):
            roots.append((s, 1))
            meta[s] = (error[r], "pencil", None, 0)
    return (roots, {}, meta, w_hi) if split else (roots, {}, meta)


def _pencil_below_poles(prob, w_lo, w_hi, poles):
    """Every closed-loop root at once below a band's first pole of the wires' entries, and where to split.

    The numeric form is a matrix polynomial to rounding on circles well inside the first pole ``w_p``
    (:mod:`~e2esus.analysis.mode_pencil`): :func:`_pencil_closed_loop_roots` is tried on ``[w_lo, w_p / 2^k)``,
    ``k = 2, 3, 4, 5``, the first that applies and counts.  The split is then moved into the widest gap
    (in ``log``) of the roots' moduli in the top 15 % of that band (every root there is found and counted,
    the count's circles lying outside it), so that no root lies near it.

    Parameters
    ----------
    prob : Problem
        The closed loop at its parameters.
    w_lo, w_hi : float
        The band, rad/s.
    poles : list of float
        The poles of the wires' entries in the band, rad/s.

    Returns
    -------
    (list of (complex, int), dict, dict, float) or None
        The roots below the split as :func:`_pencil_closed_loop_roots` and the split (rad/s); ``None`` when
        the band has no pole or no such band applies.
    """
    if not poles:
        return None
    first = min(poles)
    for k in (2, 3, 4, 5):
        top = first / 2 ** k
        if not 4 * w_lo < top < w_hi:
            continue
        got = _pencil_closed_loop_roots(prob, w_lo, top, split=True)
        if got is not None:
            return got
    return None


def _missing_roots(prob, roots, meta, w_lo, w_hi, ratio=1.2):
    """The roots of ``D`` in ``[w_lo, w_hi)`` (rad/s) that the continuation did not reach, by the argument principle.

    A path may stop (on the quad on the platform each seismometer loop's lead pole, 120-146 Hz, moves to the
    negative real axis at 23-25 Hz, next to the others'), and roots carried into the band from below the
    seeds are never followed (the platform's closed-loop rigid-body modes).  With the roots found divided
    out of ``D`` of ``prob`` (the shared denominators divided out: the roots followed, and their images
    below the real axis, each polished by the secant from the conjugate; not the modes at the wires' poles,
    which are no zeros of ``D``), the winding of the quotient along a circle ``|s| = R`` is the number of
    roots missing inside it (:func:`~e2esus.analysis.closed_loop_pencil.winding_adaptive`).  The band is cut
    into rings of ratio ``ratio``; a ring that misses roots is covered by discs (radius ``0.75`` of its width,
    centres on its middle circle ``1.1`` widths apart), each disc's missing roots found from the quotient
    (:func:`~e2esus.analysis.mode_clusters.contour_roots`) and polished by the secant.  The band's count
    (:func:`_check_band_count`) then checks the whole.

    Returns
    -------
    list of (complex, int)
        The new roots (upper half plane and real axis), recorded in ``meta`` with their error estimates
        (rad/s).
    """
    known = []
    for r, m in roots:
        if meta.get(r, (0.0, "double"))[1] == "damped pole":
            continue
        known += [r] * m
        if abs(r.imag) > 1e-9 * abs(r):
            img, ok = _secant(prob, r.conjugate(), tol=1e-13, maxit=200)
            known += [img if ok and abs(img - r.conjugate()) < 1e-6 * abs(r) else r.conjugate()] * m

    def logq(z):
        return _deflated_logD(prob, z, known)

    def polish(z):
        return _deflated_secant(prob, complex(z), known)

    new = []
    k = max(1, int(math.ceil(math.log(w_hi / w_lo) / math.log(ratio))))
    edges = np.geomspace(w_lo * (1 - EDGE), w_hi * (1 - EDGE), k + 1)
    inner = winding_adaptive(logq, 0.0, edges[0])
    for a, b in zip(edges[:-1], edges[1:]):
        outer = winding_adaptive(logq, 0.0, b)
        if inner is None or outer is None:
            return [(s, 1) for s in new]
        if outer - inner > 0:
            mid, width = math.sqrt(a * b), b - a
            rho, step = 0.75 * width, 1.1 * width
            n_disc = int(math.ceil(2 * math.pi * mid / step))
            for j in range(n_disc):
                c = mid * np.exp(1j * 2 * math.pi * j / n_disc)
                count = winding_adaptive(logq, c, rho)
                if not count or count < 0:
                    continue
                got = contour_roots(logq, c, rho, count)
                if got is None:
                    continue
                for z in got[0]:
                    hit = polish(z)
                    if hit is None or abs(hit[0] - z) > 0.5 * rho \
                            or any(abs(hit[0] - q) <= 1e-9 * abs(hit[0]) for q in known):
                        continue
                    r, err = hit
                    known.append(r)
                    if r.imag < -1e-9 * abs(r):
                        continue        # a lower member: its upper image is found (or was) on its own
                    s = complex(r.real, 0.0) if abs(r.imag) <= 1e-9 * abs(r) else r
                    new.append(s)
                    meta[s] = (err, "double", None, 0)
            # the ring again, with what was found divided out
            outer = winding_adaptive(logq, 0.0, b)
        inner = outer
    return [(s, 1) for s in new]


def _check_band_count(model, prob, roots, meta, w_lo, w_hi):
    """Check the continuation's roots in ``[w_lo, w_hi)`` (rad/s) against the argument principle.

    The zeros of ``D`` (:func:`_logD`) between the circles ``|s| = w_lo (1 - EDGE)`` and ``w_hi (1 - EDGE)``
    are the windings of ``log D`` along them
    (:func:`~e2esus.analysis.closed_loop_pencil.winding_adaptive`); a root off the real axis (relative
    imaginary part above 1e-9) stands for itself and its lower image, a real one for itself, each with its
    multiplicity; the modes at a pole of the wires' entries are not zeros of ``D``.  A difference is a
    :class:`~e2esus.errors.ModelError`.
    """
    def logd(z):
        return _logD(prob, z)

    counts = [winding_adaptive(logd, 0.0, w * (1 - EDGE)) for w in (w_lo, w_hi)]
    if None in counts:
        raise ModelError(model.source, "modes", f"the count of closed-loop roots between "
                         f"{w_lo / (2 * math.pi):.6g} and {w_hi / (2 * math.pi):.6g} Hz did not converge")
    want = counts[1] - counts[0]
    have = sum(m * (1 if abs(s.imag) <= 1e-9 * abs(s) else 2) for s, m in roots
               if meta.get(s, (0.0, "double"))[1] != "damped pole")
    if want != have:
        at_poles = sum(m for s, m in roots if meta.get(s, (0.0, "double"))[1] == "damped pole")
        raise ModelError(model.source, "modes", f"{have} closed-loop roots found between "
                         f"{w_lo / (2 * math.pi):.6g} and {w_hi / (2 * math.pi):.6g} Hz (with their images "
                         f"below the real axis; {at_poles} modes at the wires' poles left out), where the "
                         f"argument principle counts {want}")


def _closed_root(prob, s, mult, s0, s_open, loop, pvec, p_open, tol, w_lo, w_hi, roots, origin, meta, seed_error):
    """Record a closed-loop root ``s`` (and the other real root of a pair that became overdamped) with its
    error estimate, in ``roots``, ``origin`` and ``meta``."""
    if s.imag < 0:
        s = s.conjugate()
    found = [s]
    if loop is None and abs(s.imag) <= 1e-9 * abs(s) and abs(s_open.imag) > 1e-9 * abs(s_open):
        # an overdamped mode: the pair became two real roots; the conjugate's path ends at the other
        other = _follow(prob, p_open, pvec, s_open.conjugate(), [r for r, _ in roots] + [s])
        if other is not None and abs(other.imag) <= 1e-9 * abs(other):
            found.append(complex(other.real, 0.0))
    for s in found:
        if in_band(s, w_lo, w_hi):
            roots.append((s, mult))
            origin[s] = (s_open if loop is None else None, loop)
            steps = []
            # the last step, and the rounding of D near the root: the secant once more from beside it
            again, ok2 = _secant(prob, s * (1 + 1e-9), steps=steps, mult=mult, tol=tol, maxit=400)
            noise = abs(again - s) if ok2 else 1e-9 * abs(s)
            meta[s] = (max(steps[0] if steps else abs(s) * 1e-13, noise, seed_error.get(s0, 0.0)), "double",
                       None, 0)


def _split_follow(prob, p_from, p_to, s0, mult, tol, taken):
    """The members of a degenerate root ``s0`` that the parameters' path from ``p_from`` to ``p_to`` splits,
    followed to its end: ``[(root, multiplicity)]`` or ``None``.

    A little along the path (``alpha`` of it, 1e-2 first: the members then lie far apart compared with the
    secant's accuracy at a multiple root, about 1e-8) they have separated by ``O(alpha)``: the complex
    secant from points on rings around ``s0`` finds them one at a time, each found one divided out of ``D``
    (``deflate_roots``), so that the next converges to another; a member found again after it was divided
    out is a multiple one (the members no loop moves stay together).  Each is then followed on.
    """
    for alpha in (1e-2, 1e-3, 1e-4):
        p_a = p_from + alpha * (p_to - p_from)
        pa = prob.with_pvec(p_a)
        members = []
        for rho in (1e-9, 1e-7, 1e-5, 1e-3, 1e-2):
            for k in range(8):
                if sum(m for _, m in members) >= mult:
                    break
                pa.deflate_roots = [(r, m) for r, m in members]
                start = s0 * (1 + rho * np.exp(1j * (2 * math.pi * k / 8 + 0.3)))
                r, ok = _secant(pa, start, tol=tol, maxit=200)
                if not ok or not np.isfinite(r) or abs(r - s0) > 0.1 * abs(s0):
                    continue
                near = [i for i, (q, _) in enumerate(members) if abs(r - q) <= 1e-7 * abs(q)]
                if near:
                    q, m = members[near[0]]
                    members[near[0]] = (q, m + 1)
                else:
                    members.append((complex(r), 1))
        if sum(m for _, m in members) != mult:
            continue
        pa.deflate_roots = []
        ends, used = [], list(taken)
        for r, m in members:
            end = _follow(prob, p_a, p_to, r, used, mult=m, tol=tol)
            if end is None:
                end = _follow(prob, p_a, p_to, r, used, max_move=0.02, h_min=1e-5, mult=m, tol=tol)
            if end is None:
                break
            ends.append((end, m))
            used.append(end)
        if len(ends) == len(members):
            return ends
    return None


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
    names = _damping_parameters(plant, damping)
    p_plant = plant.parameter_vector({**mech, **{n: 0.0 for n in names}})
    w_lo, w_hi = 2 * math.pi * float(fmin), 2 * math.pi * float(fmax)

    def search():
        prob0 = Problem(plant, p_plant)
        if not _is_real(prob0, w_lo, w_hi):
            return []
        # the margins sample around each to offsets of 1e-10 and more: double precision's counts next to the
        # poles (a root there placed to ~1e-8, or listed twice) are enough, the 30-digit path is not needed
        prob0.NEAR_POLE = 0.0
        return [w / (2 * math.pi) for w, _ in _undamped_search(prob0, w_lo, w_hi, n_grid)]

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
        roots, origin, meta = _closed_loop_roots(model, prob, params, damping, w_lo, w_hi, n_grid)
    elif _is_real(prob, w_lo, w_hi):
        roots = [(1j * w, m) for w, m in _undamped_search(prob, w_lo, w_hi, n_grid)]
        refine = False
        meta = {s: (prob.root_info[s.imag].error, prob.root_info[s.imag].method, None, 0) for s, _ in roots}
    else:
        names = _damping_parameters(model, damping)
        p0 = model.parameter_vector({**(params or {}), **{n: 0.0 for n in names}})
        prob0 = prob.with_pvec(p0)
        if not names or not _is_real(prob0, w_lo, w_hi):
            raise ModelError(model.source, "modes.damping",
                             "T(i omega) stays complex with the damping parameters set to zero; "
                             "name them with damping=[...]")
        # search a slightly wider band so that modes pushed in by damping are seen
        seeds = _undamped_search(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
        prob.ranks = prob0.ranks
        prob.pole_orders = prob0.pole_orders
        try:
            if getattr(prob0, "on_reference", False):
                # the band's counts went to the reference path: its damped search too (below)
                raise ModelError(model.source, "modes", "the static pivot order's counts are rounding here")
            roots, meta = _damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi)
        except ModelError:
            if prob.factor is None:
                raise
            # the continuation on the compiled numeric form can fail where the reference's converges (the
            # passive stack's degenerate pairs on lossy pads, whose static pivot order loses accuracy): this
            # search again on the reference path
            prob = Problem(model, pvec, data=problem_data(model, False))
            prob0 = prob.with_pvec(p0)
            seeds = _undamped(prob0, w_lo * 0.98, w_hi * 1.02, n_grid)
            prob.ranks, prob.pole_orders = prob0.ranks, prob0.pole_orders
            roots, meta = _damped_roots(model, prob, prob0, p0, pvec, seeds, w_lo, w_hi)
    if refine:
        roots = _refine_groups(prob, roots, meta, origin)
    table = []
    sh = Shapes(model, pvec, lambda name: numeric_stamps(model, pvec, {name})[name][0]) if shapes else None
    for s, mult in roots:
        err, method, damped_at, _ = meta.get(s, (0.0, "double", None, 0))
        s = complex(s)
        if abs(s.real) <= np.finfo(float).eps * abs(s) and damped_at is None:
            # a damping below the rounding of |s| (a mode no loss reaches, followed by the complex secant): the
            # sign of the rounding would make Q 1e23 or infinite at random; it is undamped
            s = complex(0.0, s.imag)
        if s.real == 0:
            s = complex(0.0, abs(s.imag))
        q = abs(s) / (-2 * s.real) if s.real < 0 else math.inf
        at_pole = getattr(prob, "pole_modes", {}).get(abs(s.imag)) if s.real == 0 else None
        if sh is not None and damped_at is not None:
            # at the damped pole T is infinite: beside it, its smallest singular vectors are the modes' reactions
            s_off = s * (1 + 1e-9)
            with np.errstate(all="ignore"):
                Mo = prob.matrices([s_off])
            label, el, dof, order, shape, frac, fam = label_mode(model, s_off, null_vectors(Mo["T"][0], mult), sh,
                                                             asm, Mo["C_R"][0])
        elif sh is not None and at_pole is not None:
            # T is infinite at the pole: shapes from the bordered null space, energies just beside it
            s_off = complex(0.0, abs(s.imag) * (1 + 1e-9))
            if isinstance(at_pole, dict):         # over the numeric form's unknowns: the joint reactions
                Q = joint_map(prob)
                Rs, ys = [Q @ v for v in at_pole["numeric"]], at_pole["outputs"]
            else:
                Rs, ys = at_pole, None
            CR = prob.matrices([s_off])["C_R"][0] if ys is None else None
            label, el, dof, order, shape, frac, fam = label_mode(model, s_off, Rs, sh, asm, CR, ys)
        elif sh is not None and asm.bordered is not None:
            Rs, ys = numeric_null_vectors(prob, s, mult)
            label, el, dof, order, shape, frac, fam = label_mode(model, s, Rs, sh, asm, None, ys)
        elif sh is not None:
            with np.errstate(all="ignore"):
                M = prob.matrices([s])
            label, el, dof, order, shape, frac, fam = label_mode(model, s, null_vectors(M["T"][0], mult), sh, asm,
                                                             M["C_R"][0])
        else:
            label, el, dof, order, shape, frac, fam = "", "", "", None, {}, {}, ""
        of, oq = None, None
        if origin:
            s_open, loop = origin.get(complex(s), (None, None))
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
