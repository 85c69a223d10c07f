"""Fitting a model's parameters to measured transfer functions.

Measured transfer functions (a CSV of complex values at frequencies, for one
or several output/input pairs of a model, read by :func:`read_measurements`)
are compared with the model's responses, and chosen parameters are adjusted
by weighted non-linear least squares (:func:`scipy.optimize.least_squares`)
with the exact Jacobian of the responses from
:meth:`e2esus.model.Model.sensitivity`.  The result (:class:`FitResult`)
holds the fitted values, their uncertainties from the covariance
``(J^T J)^-1``, the correlations, chi-square and the warnings worth reading
(a parameter on its bound, a degenerate combination of parameters, a
chi-square per degree of freedom far from one).

The format of the data, the weights and the residuals are described in
``docs/fitting.md``.

The derivation and its checks: :doc:`/fitting` (``docs/fitting.md``).
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import ChannelError, ModelError, NumericalError, ParameterError
from ..model import FREQUENCY_RANGE_HZ

__all__ = ["Measurements", "FitResult", "read_measurements", "fit", "parse_free", "check_free", "coherence_sigma",
           "RESIDUALS", "UNIFORM_RELATIVE_SIGMA", "RANK_RCOND"]

#: residual choices of :func:`fit`
RESIDUALS = ("complex", "magnitude_phase", "magnitude")
#: 1-sigma relative uncertainty assumed when the data give neither ``sigma`` nor ``coherence``
#: (``sigma = UNIFORM_RELATIVE_SIGMA * |H|``): chi-square is then the sum of squared relative residuals
UNIFORM_RELATIVE_SIGMA = 1.0
#: singular values of the weighted Jacobian below ``RANK_RCOND`` times the largest count as zero (a degenerate
#: combination of parameters: the parameters are scaled to their start values, so the columns compare)
RANK_RCOND = 1e-10

#: columns of the measurement CSV
_COLUMNS = ("f_hz", "output", "input", "re", "im", "mag", "phase_deg", "coherence", "sigma", "averages")


# -- weights --------------------------------------------------------------------------------------------------
def coherence_sigma(value, coherence, averages):
    r"""1-sigma uncertainty of a transfer-function estimate from its coherence.

    The normalised random error of the magnitude of a transfer-function
    estimate ``H = G_xy / G_xx`` from ``n`` averages of the spectra, with
    magnitude-squared coherence ``gamma^2``, is (J. S. Bendat and A. G.
    Piersol, *Random Data: Analysis and Measurement Procedures*, Wiley,
    chapter 9, the random errors of gain- and phase-factor estimates; p. 317
    of the 2nd edition, 1986; quoted for LIGO transfer functions in LHO aLOG
    10506, 2014)

    .. math:: \epsilon = \frac{\sigma(|\hat H|)}{|H|} = \sqrt{\frac{1 - \gamma^2}{2 n \gamma^2}},

    and the standard deviation of its phase (rad) is the same number.  The
    error of the complex value is then circular with ``|H| epsilon`` in the
    real and in the imaginary part each, which is what this returns.

    Parameters
    ----------
    value : array_like of complex
        The measured transfer function (any units).
    coherence : array_like of float
        Magnitude-squared coherence ``gamma^2`` (dimensionless), ``0 < gamma^2 <= 1``.
    averages : array_like of float
        Number of averages ``n`` (of independent segments) of the estimate, ``>= 1``.

    Returns
    -------
    ndarray of float
        ``|value| * sqrt((1 - gamma^2) / (2 n gamma^2))``, in the units of ``value``.
    """
    g2 = np.asarray(coherence, dtype=float)
    return np.abs(np.asarray(value)) * np.sqrt((1.0 - g2) / (2.0 * np.asarray(averages, dtype=float) * g2))


# -- measurements ---------------------------------------------------------------------------------------------
@dataclass
class Measurements:
    """Measured transfer functions: one complex value per row, with its 1-sigma uncertainty.

    Attributes
    ----------
    f : ndarray of float, shape (n,)
        Frequencies, Hz.
    output, input : ndarray of str, shape (n,)
        The model's output and input channel of each row.
    value : ndarray of complex, shape (n,)
        The measured transfer function (SI units of the pair: m/m, m/N, ...).
    sigma : ndarray of float, shape (n,)
        1-sigma uncertainty of the value, in its units, of the real and of
        the imaginary part each (so also of the magnitude; the phase's is
        ``sigma / |value|`` rad).
    source : str
        The file (or ``"<data>"``), for messages.
    weighting : {"sigma", "coherence", "uniform"}
        Where ``sigma`` came from: given, from the coherence
        (:func:`coherence_sigma`), or ``UNIFORM_RELATIVE_SIGMA * |value|``
        for want of either.
    rows : list of str
        Label of each row for messages: ``"row N"`` with ``N`` the line of
        the file.
    coherence, averages : ndarray of float or None
        The columns of that name, if given.
    """

    f: np.ndarray
    output: np.ndarray
    input: np.ndarray
    value: np.ndarray
    sigma: np.ndarray
    source: str = "<data>"
    weighting: str = "sigma"
    rows: list = field(default_factory=list)
    coherence: np.ndarray | None = None
    averages: np.ndarray | None = None

    def __len__(self):
        return len(self.f)

    def pairs(self):
        """The ``(output, input)`` pairs measured, in the order of their first row.

        Returns
        -------
        list of (str, str)
        """
        seen = {}
        for o, i in zip(self.output, self.input):
            seen.setdefault((str(o), str(i)), None)
        return list(seen)

    def select(self, output, input):
        """Row indices of one pair, by increasing frequency.

        Parameters
        ----------
        output, input : str
            Channel names.

        Returns
        -------
        ndarray of int
        """
        idx = np.nonzero((self.output == output) & (self.input == input))[0]
        return idx[np.argsort(self.f[idx], kind="stable")]

    @classmethod
    def from_arrays(cls, f, output, input, value, sigma=None, coherence=None, averages=None, source="<data>",
                    model=None):
        """Measurements from arrays, checked as :func:`read_measurements` checks a file.

        Parameters
        ----------
        f : array_like of float
            Frequencies, Hz (positive, finite, within 1e-6..1e9 Hz).
        output, input : str or array_like of str
            Channel names (one for every row, or one name for all).
        value : array_like of complex
            Measured transfer function (SI units of the pair).
        sigma : array_like of float, optional
            1-sigma uncertainty of the real and of the imaginary part each,
            units of ``value``, ``> 0``.
        coherence : array_like of float, optional
            Magnitude-squared coherence, ``0 < c <= 1``; gives ``sigma``
            through :func:`coherence_sigma` when ``sigma`` is not given.
        averages : array_like of float, optional
            Number of averages (``>= 1``), needed with ``coherence``.
        source : str
            Name for messages.
        model : e2esus.model.Model, optional
            If given, the channels are checked against its outputs and inputs.

        Returns
        -------
        Measurements

        Raises
        ------
        e2esus.errors.ModelError
            A value is not finite or out of range, a channel is unknown
            (:class:`~e2esus.errors.ChannelError`), or an uncertainty would
            be zero; the message names the row (``row K``, from 1) and column.
        """
        f = np.atleast_1d(np.asarray(f, dtype=float))
        n = len(f)

        def col(x, dtype):
            a = np.asarray(x, dtype=dtype)
            return np.full(n, a[()], dtype=dtype) if a.ndim == 0 else a.ravel()

        table = {"f_hz": f, "output": col(output, object), "input": col(input, object),
                 "re": np.real(col(value, complex)), "im": np.imag(col(value, complex))}
        for name, x in (("sigma", sigma), ("coherence", coherence), ("averages", averages)):
            if x is not None:
                table[name] = col(x, float)
        for name, a in table.items():
            if len(a) != n:
                raise ModelError(source, name, f"has {len(a)} rows, f_hz has {n}")
        return _build(table, [f"row {k + 1}" for k in range(n)], source, model)

    def to_csv(self, path_or_file, form="complex", sigma=None):
        """Write the measurements in the format :func:`read_measurements` reads.

        Parameters
        ----------
        path_or_file : str, os.PathLike or text file
            Where to write (a path is written atomically).
        form : {"complex", "mag_phase"}
            Columns ``re,im`` or ``mag,phase_deg`` (degrees).
        sigma : bool, optional
            Write the ``sigma`` column (units of the value).  Default: when
            the uncertainties were given (:attr:`weighting` ``"sigma"``);
            otherwise the reader derives them again from the ``coherence``
            and ``averages`` columns (written when known) or uses uniform
            weights.
        """
        if form not in ("complex", "mag_phase"):
            raise ValueError(f"form must be 'complex' or 'mag_phase', got {form!r}")
        with_sigma = self.weighting == "sigma" if sigma is None else bool(sigma)

        def write(fh):
            w = csv.writer(fh, lineterminator="\n")
            value_cols = ["re", "im"] if form == "complex" else ["mag", "phase_deg"]
            extra = (["sigma"] if with_sigma else []) + [c for c, a in (("coherence", self.coherence),
                                                                        ("averages", self.averages)) if a is not None]
            w.writerow(["f_hz", "output", "input", *value_cols, *extra])
            for k in range(len(self)):
                v = complex(self.value[k])
                vals = [v.real, v.imag] if form == "complex" else [abs(v), math.degrees(math.atan2(v.imag, v.real))]
                more = [float(getattr(self, c)[k]) for c in extra]
                w.writerow([repr(float(self.f[k])), self.output[k], self.input[k], *map(repr, vals),
                            *(str(int(x)) if c == "averages" else repr(x) for c, x in zip(extra, more))])

        if hasattr(path_or_file, "write"):
            write(path_or_file)
        else:
            from ..response import atomic_write

            atomic_write(path_or_file, write, newline="")


def _bad(source, row, column, message, cls=ModelError):
    return cls(source, f"{row}.{column}", message)


def _build(table, rows, source, model):
    """:class:`Measurements` from parsed columns (``{column: array}``), every value checked."""
    f = np.asarray(table["f_hz"], dtype=float)
    lo, hi = FREQUENCY_RANGE_HZ
    checks = {
        "f_hz": (lambda v: lo <= v <= hi, f"must be a positive frequency within {lo:g}-{hi:g} Hz"),
        "re": (None, ""), "im": (None, ""), "phase_deg": (None, ""),
        "mag": (lambda v: v >= 0, "must be >= 0 (a magnitude)"),
        "sigma": (lambda v: v > 0, "must be > 0 (a 1-sigma uncertainty)"),
        "coherence": (lambda v: 0 < v <= 1, "must be a magnitude-squared coherence, 0 < c <= 1"),
        "averages": (lambda v: v >= 1 and v == int(v), "must be a whole number of averages >= 1"),
    }
    for name, (ok, what) in checks.items():
        if name not in table:
            continue
        a = np.asarray(table[name], dtype=float)
        for k, v in enumerate(a.tolist()):
            if not math.isfinite(v):
                raise _bad(source, rows[k], name, f"value {v!r} is not finite")
            if ok is not None and not ok(v):
                raise _bad(source, rows[k], name, f"{what}, got {v!r}")
    out = np.array([str(x).strip() for x in table["output"]], dtype=object)
    inp = np.array([str(x).strip() for x in table["input"]], dtype=object)
    for name, a in (("output", out), ("input", inp)):
        known = None if model is None else (model.outputs if name == "output" else model.inputs)
        for k, ch in enumerate(a):
            if not ch:
                raise _bad(source, rows[k], name, "empty channel name")
            if known is not None and ch not in known:
                raise _bad(source, rows[k], name, f"unknown {name} channel {ch!r} of model {model.name} "
                                                  f"(known: {', '.join(known)})", ChannelError)
    if "re" in table:
        value = np.asarray(table["re"], dtype=float) + 1j * np.asarray(table["im"], dtype=float)
    else:
        value = np.asarray(table["mag"], dtype=float) * np.exp(1j * np.radians(np.asarray(table["phase_deg"], float)))
    coherence = np.asarray(table["coherence"], dtype=float) if "coherence" in table else None
    averages = np.asarray(table["averages"], dtype=float) if "averages" in table else None
    if "sigma" in table:
        sigma, weighting = np.asarray(table["sigma"], dtype=float), "sigma"
    elif coherence is not None:
        if averages is None:
            raise ModelError(source, f"{rows[0] if rows else 'row 1'}.averages",
                             "weights from the coherence need the number of averages: add an 'averages' column "
                             "(or give 'sigma')")
        sigma, weighting = coherence_sigma(value, coherence, averages), "coherence"
    else:
        sigma, weighting = UNIFORM_RELATIVE_SIGMA * np.abs(value), "uniform"
    bad = ~(sigma > 0) | ~np.isfinite(sigma)
    if np.any(bad):
        k = int(np.argmax(bad))
        if weighting == "coherence":
            why = (f"coherence {float(coherence[k])!r} and |H| = {float(abs(value[k]))!r} give a zero uncertainty; "
                   "give 'sigma' for this row")
        elif weighting == "uniform":
            why = f"|H| = {float(abs(value[k]))!r}: relative weights need a nonzero value; give 'sigma'"
        else:
            why = f"uncertainty {float(sigma[k])!r} is not positive"
        raise _bad(source, rows[k], "sigma" if weighting == "sigma" else "value", why)
    return Measurements(f=f, output=out, input=inp, value=value, sigma=np.asarray(sigma, dtype=float),
                        source=source, weighting=weighting, rows=list(rows), coherence=coherence, averages=averages)


def read_measurements(path, model=None):
    """Read measured transfer functions from a CSV file.

    The first line that is neither blank nor a comment (``#`` first) is the
    header; the columns, in any order, are

    ========== ========================================================================
    f_hz       frequency, Hz (positive)
    output     output channel of the model (e.g. ``test_mass.x``)
    input      input channel of the model (e.g. ``force_top.x``)
    re, im     the complex transfer function in SI units (m/m, m/N, rad/N, ...), or
    mag,       its magnitude (SI units, >= 0) and phase (degrees)
    phase_deg
    sigma      optional: 1-sigma uncertainty of the real and of the imaginary part each,
               in the units of the transfer function (so of the magnitude too)
    coherence  optional: magnitude-squared coherence ``0 < gamma^2 <= 1`` of the estimate
    averages   number of averages of the estimate (needed with ``coherence``)
    ========== ========================================================================

    Several pairs may share one file.  The weights: ``sigma`` if given;
    otherwise from the coherence, ``sigma = |H| sqrt((1 - gamma^2) /
    (2 n gamma^2))`` (Bendat & Piersol, see :func:`coherence_sigma`);
    otherwise uniform relative weights ``sigma = UNIFORM_RELATIVE_SIGMA *
    |H|`` (:attr:`Measurements.weighting` says which).

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    model : e2esus.model.Model, optional
        If given, the channels are checked against its outputs and inputs.

    Returns
    -------
    Measurements
        With ``rows`` labelled ``"row N"``, ``N`` the line of the file.

    Raises
    ------
    e2esus.errors.ModelError
        The file cannot be read or is empty, a column is missing, unknown or
        repeated, a row has the wrong number of fields, a value is not a
        number, not finite or out of range (negative frequency, coherence
        outside (0, 1], ...), a channel is unknown
        (:class:`~e2esus.errors.ChannelError`); one line naming the file,
        ``row N.column`` and the value.
    """
    source = os.fspath(path)
    try:
        with open(source, newline="", encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ModelError(source, "file", f"cannot read the measurements: {why}") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise ModelError(source, "row 1", "empty file: no header and no data (need columns f_hz,output,input,"
                                          "re,im or mag,phase_deg)")
    hline, head = lines[0]
    header = [h.strip() for h in next(csv.reader([head]))]
    for h in header:
        if h not in _COLUMNS:
            raise ModelError(source, f"row {hline}.{h or '<empty>'}",
                             f"unknown column {h!r} (columns: {', '.join(_COLUMNS)})")
        if header.count(h) > 1:
            raise ModelError(source, f"row {hline}.{h}", "column given twice")
    for need in ("f_hz", "output", "input"):
        if need not in header:
            raise ModelError(source, f"row {hline}.{need}", f"missing column {need!r} (header: {head.strip()!r})")
    complex_form = "re" in header or "im" in header
    polar_form = "mag" in header or "phase_deg" in header
    if complex_form and polar_form:
        raise ModelError(source, f"row {hline}.{'mag' if 'mag' in header else 'phase_deg'}",
                         "give the value either as re,im or as mag,phase_deg, not both")
    wanted = ("re", "im") if complex_form else ("mag", "phase_deg")
    for need in wanted:
        if need not in header:
            raise ModelError(source, f"row {hline}.{need}", f"missing column {need!r} (the value is re,im or "
                                                            f"mag,phase_deg; header: {head.strip()!r})")
    if len(lines) < 2:
        raise ModelError(source, f"row {hline + 1}", "no data rows after the header")
    table = {h: [] for h in header}
    rows = []
    for n, line in lines[1:]:
        fields = next(csv.reader([line]))
        row = f"row {n}"
        if len(fields) != len(header):
            raise ModelError(source, row, f"has {len(fields)} fields, the header {len(header)}: {line.strip()!r}")
        for h, v in zip(header, fields):
            v = v.strip()
            if h in ("output", "input"):
                table[h].append(v)
                continue
            try:
                table[h].append(float(v))
            except ValueError:
                raise ModelError(source, f"{row}.{h}", f"value {v!r} is not a number") from None
        rows.append(row)
    return _build(table, rows, source, model)


# -- free parameters --------------------------------------------------------------------------------------------
def parse_free(items, source="--free"):
    """Parse free parameters as the command line gives them: ``NAME`` or ``NAME=LO:HI``.

    Parameters
    ----------
    items : list of str
        ``NAME`` (unbounded) or ``NAME=LO:HI`` with the bounds in the SI unit
        of the parameter; either bound may be empty or ``inf`` (``m1=100:``,
        ``l1=:1.2``).
    source : str
        The model file, for messages.

    Returns
    -------
    dict
        ``{name: (lo, hi)}`` (floats, infinite where not bounded).

    Raises
    ------
    e2esus.errors.ParameterError
        An item is malformed, a bound is not a number, or a name is repeated.
        (Unknown names and ``lo >= hi`` are refused by :func:`fit`.)
    """
    out = {}
    for it in items or []:
        name, eq, rng = str(it).partition("=")
        name = name.strip()
        if not name:
            raise ParameterError(source, "--free", f"expected NAME or NAME=LO:HI, got {it!r}")
        if name in out:
            raise ParameterError(source, "--free", f"parameter {name!r} given twice")
        lo, hi = -math.inf, math.inf
        if eq:
            a, colon, b = rng.partition(":")
            if not colon:
                raise ParameterError(source, "--free", f"expected NAME=LO:HI (either bound may be empty), got {it!r}")
            try:
                lo = float(a) if a.strip() else -math.inf
                hi = float(b) if b.strip() else math.inf
            except ValueError:
                raise ParameterError(source, "--free", f"bounds of {name!r} are not numbers: {rng!r}") from None
            if math.isnan(lo) or math.isnan(hi):
                raise ParameterError(source, "--free", f"bounds of {name!r} are not numbers: {rng!r}")
        out[name] = (lo, hi)
    return out


def check_free(model, free, at=None, key="free"):
    """Check free parameters against a model: known names, bounds, start values.

    Parameters
    ----------
    model : e2esus.model.Model
        The model.
    free : list of str or dict
        As for :func:`fit`: names, or ``{name: (lo, hi)}`` (SI units; ``None``
        or infinite for no bound).
    at : dict, optional
        Parameter overrides ``{name: value}`` (SI units) giving start values.
    key : str
        The key of the messages: ``free.NAME`` for the default, ``key`` itself
        otherwise (``"--free"`` on the command line).

    Returns
    -------
    dict
        ``{name: (start, lo, hi)}`` (floats, SI units).

    Raises
    ------
    e2esus.errors.ParameterError
        No names, an unknown or repeated name, bounds that are not numbers or
        with ``lo >= hi``, a start value outside its bounds.
    """
    return {n: (s, lo, hi) for n, s, lo, hi in _free_table(model, free, at, model.source, key)}


def _free_table(model, free, at, source, key="free"):
    """``[(name, start, lo, hi)]`` of the free parameters, checked."""

    def where(name):
        return f"{key}.{name}" if key == "free" else key

    if isinstance(free, str):
        free = [free]
    if isinstance(free, dict):
        items = list(free.items())
    else:
        try:
            items = [(n, None) for n in free]
        except TypeError:
            raise ParameterError(source, key, f"must be a list of names or a dict {{name: (lo, hi)}}, got "
                                              f"{type(free).__name__}") from None
    if not items:
        raise ParameterError(source, key, "no free parameters given")
    known = model.parameter_names
    values = {**model.loss_switch_values, **model.parameter_values, **(at or {})}
    out, seen = [], set()
    for name, bounds in items:
        if not isinstance(name, str) or name not in known:
            raise ParameterError(source, where(name), f"unknown parameter {name!r} (known: {', '.join(known)})")
        if name in seen:
            raise ParameterError(source, where(name), f"{name!r} given twice")
        seen.add(name)
        if bounds is None:
            lo, hi = -math.inf, math.inf
        else:
            try:
                if len(bounds) != 2:
                    raise ValueError
                lo, hi = (-math.inf if bounds[0] is None else float(bounds[0]),
                          math.inf if bounds[1] is None else float(bounds[1]))
            except (TypeError, ValueError):
                raise ParameterError(source, where(name), f"bounds of {name!r} must be (lo, hi): numbers or "
                                                          f"None, got {bounds!r}") from None
        if math.isnan(lo) or math.isnan(hi) or lo == math.inf or hi == -math.inf:
            raise ParameterError(source, where(name), f"bounds of {name!r} must be numbers (or +-inf outward), "
                                                      f"got {lo!r}:{hi!r}")
        if not lo < hi:
            raise ParameterError(source, where(name), f"lower bound {lo!r} of {name!r} must be below the upper "
                                                      f"bound {hi!r}")
        start = float(values[name])
        if not lo <= start <= hi:
            raise ParameterError(source, where(name), f"start value {start!r} of {name!r} is outside the bounds "
                                                      f"[{lo!r}, {hi!r}] (set it with --set / at=)")
        out.append((name, start, lo, hi))
    return out


def _scale(start, lo, hi):
    """Typical size of a parameter: its start value, else the bounded range, else 1 (SI units)."""
    if start != 0:
        return abs(start)
    if math.isfinite(lo) and math.isfinite(hi):
        return hi - lo
    finite = [abs(b) for b in (lo, hi) if math.isfinite(b) and b != 0]
    return finite[0] if finite else 1.0


# -- evaluation ---------------------------------------------------------------------------------------------------
class _Plan:
    """How the rows are computed: groups of pairs sharing a frequency set, one model call per group.

    Each group is ``(f, outputs, inputs, rows, fi, oi, ii)``: the model is
    evaluated at the frequencies ``f`` for the channel selection
    ``outputs x inputs`` and row ``rows[k]`` is element ``[fi[k], oi[k], ii[k]]``.
    When one call at the union of everything costs no more (frequencies
    times channel pairs), that is the only group.
    """

    def __init__(self, data):
        by_fset = {}
        for pair in data.pairs():
            idx = np.nonzero((data.output == pair[0]) & (data.input == pair[1]))[0]
            by_fset.setdefault(tuple(np.unique(data.f[idx])), []).append(pair)
        groups = [[(pair, np.nonzero((data.output == pair[0]) & (data.input == pair[1]))[0]) for pair in pairs]
                  for pairs in by_fset.values()]

        def cost(gs):
            return sum(len(np.unique(np.concatenate([data.f[i] for _, i in g])))
                       * len({p[0] for p, _ in g}) * len({p[1] for p, _ in g}) for g in gs)

        everything = [[entry for g in groups for entry in g]]
        if cost(everything) <= cost(groups):
            groups = everything
        self.groups = []
        for g in groups:
            rows = np.concatenate([i for _, i in g])
            f = np.unique(data.f[rows])
            outs = list(dict.fromkeys(p[0] for p, _ in g))
            ins = list(dict.fromkeys(p[1] for p, _ in g))
            fi = np.searchsorted(f, data.f[rows])
            oi = np.array([outs.index(o) for o in data.output[rows]])
            ii = np.array([ins.index(i) for i in data.input[rows]])
            self.groups.append((f, outs, ins, rows, fi, oi, ii))
        self.n = len(data)

    def response(self, model, backend, at):
        """``H`` at every row (complex, shape ``(n,)``)."""
        H = np.empty(self.n, dtype=complex)
        for f, outs, ins, rows, fi, oi, ii in self.groups:
            H[rows] = model.frequency_response(f, outs, ins, backend=backend, params=at)[fi, oi, ii]
        return H

    def sensitivity(self, model, names, backend, at):
        """``H`` (shape ``(n,)``) and ``dH/dp`` (shape ``(n, len(names))``, per SI unit) at every row."""
        H = np.empty(self.n, dtype=complex)
        dH = np.empty((self.n, len(names)), dtype=complex)
        for f, outs, ins, rows, fi, oi, ii in self.groups:
            h, dh = model.sensitivity(f, list(names), outputs=outs, inputs=ins, backend=backend, at=at,
                                      with_response=True)
            H[rows] = h[fi, oi, ii]
            dH[rows] = dh[fi, oi, ii, :]
        return H, dH


def _residual_labels(residual):
    return {"complex": ("re", "im"), "magnitude_phase": ("mag", "phase"), "magnitude": ("mag",)}[residual]


def _normalised(residual, H, data):
    """Normalised residuals at every row, shape ``(n, k)`` (k = 2, 2, 1 for the three residual kinds)."""
    Hm, sig = data.value, data.sigma
    if residual == "complex":
        z = (H - Hm) / sig
        return np.stack([z.real, z.imag], axis=1)
    mag = (np.abs(H) - np.abs(Hm)) / sig
    if residual == "magnitude":
        return mag[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        phase = np.angle(H / Hm) / (sig / np.abs(Hm))         # wrapped to (-pi, pi]
    return np.stack([mag, phase], axis=1)


def _jacobian(residual, H, dH, data):
    """d(normalised residuals)/dp, shape ``(n, k, n_p)`` (per SI unit of each parameter)."""
    sig = data.sigma[:, None]
    if residual == "complex":
        z = dH / sig
        return np.stack([z.real, z.imag], axis=1)
    a = np.abs(H)[:, None]
    dmag = (np.conj(H)[:, None] * dH).real / a / sig
    if residual == "magnitude":
        return dmag[:, None, :]
    dphase = (dH / H[:, None]).imag / (sig / np.abs(data.value)[:, None])
    return np.stack([dmag, dphase], axis=1)


def _flat(r):
    """Residual array ``(n, k, ...)`` as the solver's vector: component-major (all first components, then ...)."""
    return np.concatenate([r[:, j] for j in range(r.shape[1])], axis=0)


# -- the result -------------------------------------------------------------------------------------------------
def _num(v):
    """A float for JSON: ``None`` for NaN and infinity."""
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass
class FitResult:
    """Result of :func:`fit`.

    Attributes
    ----------
    names : list of str
        The free parameters, in the order of the matrices.
    values, start, sigma : dict
        ``{name: value}``: fitted values, start values and 1-sigma
        uncertainties (SI units of each parameter; ``inf`` for a parameter of
        a degenerate combination).
    bounds : dict
        ``{name: (lo, hi)}`` (SI units, infinite where not bounded).
    covariance : ndarray, shape (n, n)
        Covariance of the fitted values (SI units), ``(J^T J)^-1`` of the
        weighted Jacobian at the optimum, times ``chi2 / dof`` if
        :attr:`scale_covariance`; NaN in the rows and columns of degenerate
        parameters.
    correlation : ndarray, shape (n, n)
        ``cov_ij / (sigma_i sigma_j)`` (dimensionless).
    chi2, chi2_start : float
        Sum of squared normalised residuals at the optimum and at the start.
    dof : int
        Residuals minus free parameters.
    reduced_chi2 : float
        ``chi2 / dof`` (NaN without degrees of freedom).
    nfev, njev : int
        Residual and Jacobian evaluations of the solver.
    model_calls : int
        Evaluations of the model (one :meth:`~e2esus.model.Model.sensitivity`
        call per row group each, serving both).
    success : bool
        The solver converged (:attr:`message` says by which criterion).
    message : str
        The solver's message.
    status : int
        The solver's status (see :func:`scipy.optimize.least_squares`).
    residual : str
        ``"complex"``, ``"magnitude_phase"`` or ``"magnitude"``.
    weighting : str
        Where the uncertainties of the data came from (see :class:`Measurements`).
    scale_covariance : bool
        Whether the covariance was scaled by ``chi2 / dof``.
    degenerate : list of str
        Parameters in a combination the data do not determine.
    at_bound : dict
        ``{name: "lower" | "upper"}`` of the parameters on a bound.
    warnings : list of str
        What to read before trusting the numbers.
    model : e2esus.model.Model
        The model at the optimum (``model.with_params(...)`` with the fixed
        overrides and the fitted values).
    data : Measurements
        The data fitted.
    H_start, H_fit : ndarray of complex, shape (n_rows,)
        The model at every data row at the start and at the optimum (units of the data).
    residuals_start, residuals_fit : ndarray, shape (n_rows, k)
        Normalised residuals at every row (components :attr:`residual_labels`).
    residual_labels : tuple of str
        ``("re", "im")``, ``("mag", "phase")`` or ``("mag",)``.
    backend : str
        The backend of the model evaluations.
    """

    names: list
    values: dict
    start: dict
    sigma: dict
    bounds: dict
    covariance: np.ndarray
    correlation: np.ndarray
    chi2: float
    chi2_start: float
    dof: int
    reduced_chi2: float
    nfev: int
    njev: int
    model_calls: int
    success: bool
    message: str
    status: int
    residual: str
    weighting: str
    scale_covariance: bool
    degenerate: list
    at_bound: dict
    warnings: list
    model: object
    data: Measurements
    H_start: np.ndarray
    H_fit: np.ndarray
    residuals_start: np.ndarray
    residuals_fit: np.ndarray
    residual_labels: tuple
    backend: str = "compiled"

    def unit(self, output, input):
        """Unit of a pair's transfer function, e.g. ``"m/N"``.

        Parameters
        ----------
        output, input : str
            Channel names.

        Returns
        -------
        str
        """
        asm = self.model.assembly
        return f"{asm.output_units[asm.outputs.index(output)]}/{asm.input_units[asm.inputs.index(input)]}"

    @property
    def start_model(self):
        """The model at the start: :attr:`model` with the free parameters at their start values."""
        return self.model.with_params(**self.start)

    def to_dict(self):
        """Every number of the result as plain Python types (NaN and infinity as ``None``).

        Returns
        -------
        dict
            ``model``, ``data`` (source, rows, pairs, weighting), ``residual``,
            ``parameters`` (per free parameter: start, value, sigma, bounds,
            ``at_bound``, ``degenerate``; SI units), ``covariance`` and
            ``correlation`` (lists of rows in the order of ``names``),
            ``chi2``, ``chi2_start``, ``dof``, ``reduced_chi2``, ``nfev``,
            ``njev``, ``model_calls``, ``success``, ``status``, ``message``,
            ``scale_covariance``, ``warnings``.
        """
        params = {}
        for n in self.names:
            lo, hi = self.bounds[n]
            params[n] = {"start": _num(self.start[n]), "value": _num(self.values[n]), "sigma": _num(self.sigma[n]),
                         "lower_bound": _num(lo), "upper_bound": _num(hi), "at_bound": self.at_bound.get(n),
                         "degenerate": n in self.degenerate}
        return {
            "model": self.model.name, "model_source": self.model.source,
            "data": {"source": self.data.source, "rows": len(self.data),
                     "pairs": [list(p) for p in self.data.pairs()], "weighting": self.data.weighting},
            "residual": self.residual, "backend": self.backend, "names": list(self.names), "parameters": params,
            "covariance": [[_num(v) for v in row] for row in self.covariance],
            "correlation": [[_num(v) for v in row] for row in self.correlation],
            "chi2": _num(self.chi2), "chi2_start": _num(self.chi2_start), "dof": int(self.dof),
            "reduced_chi2": _num(self.reduced_chi2), "nfev": int(self.nfev), "njev": int(self.njev),
            "model_calls": int(self.model_calls), "success": bool(self.success), "status": int(self.status),
            "message": self.message, "scale_covariance": bool(self.scale_covariance),
            "warnings": list(self.warnings),
        }

    def to_json(self, indent=1):
        """The result as JSON text (:meth:`to_dict`; standard JSON: NaN and infinity as ``null``).

        Parameters
        ----------
        indent : int or None
            Indentation of the JSON text.

        Returns
        -------
        str
        """
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def summary(self):
        """Plain-text table: per parameter start, fit, sigma, relative sigma, bounds; then chi-square,
        the correlations and the warnings.

        Returns
        -------
        str
        """
        w = max(9, *(len(n) for n in self.names))
        pairs = self.data.pairs()
        lines = [f"fit of {self.model.name} to {self.data.source}: {len(self.data)} points, {len(pairs)} "
                 f"pair{'s' if len(pairs) != 1 else ''}, residual {self.residual}, weights: {self.data.weighting}"
                 + (", covariance scaled by chi2/dof" if self.scale_covariance else ""),
                 f"{'parameter':<{w}}  {'start':>14}  {'fit':>16}  {'sigma':>11}  {'sigma/|fit|':>11}  bounds"]
        for n in self.names:
            v, s = self.values[n], self.sigma[n]
            rel = s / abs(v) if v != 0 and math.isfinite(s) else math.inf
            lo, hi = self.bounds[n]
            b = "" if (lo == -math.inf and hi == math.inf) else f"[{lo:g}, {hi:g}]"
            flag = f"  at {self.at_bound[n]} bound" if n in self.at_bound else ""
            flag += "  degenerate" if n in self.degenerate else ""
            lines.append(f"{n:<{w}}  {self.start[n]:14.8g}  {v:16.10g}  {s:11.4g}  {rel:11.3g}  {b}{flag}".rstrip())
        lines.append(f"chi2 = {self.chi2:.6g} (start {self.chi2_start:.6g}), dof = {self.dof}, "
                     f"chi2/dof = {self.reduced_chi2:.4g}; {self.nfev} evaluations, {self.njev} Jacobians; "
                     f"{'converged' if self.success else 'NOT converged'}: {self.message}")
        if len(self.names) > 1:
            cw = max(7, w)
            lines.append("correlation:")
            lines.append(" " * (w + 2) + "".join(f"{n[:cw]:>{cw + 1}}" for n in self.names))
            for i, n in enumerate(self.names):
                row = "".join(f"{c:>{cw + 1}.3f}" if math.isfinite(c) else f"{'-':>{cw + 1}}"
                              for c in self.correlation[i])
                lines.append(f"{n:<{w}}  {row}")
        if self.warnings:
            lines.append("warnings:")
            lines.extend(f"  {m}" for m in self.warnings)
        return "\n".join(lines)

    def write_csv(self, fh):
        """Write one line per data row: the measurement, the model at the start and at the fit, the residuals.

        Columns: ``f_hz, output, input, measured_re, measured_im, sigma,
        start_re, start_im, fit_re, fit_im`` (SI units of the pair) and the
        normalised residuals at the fit ``res_<component>`` (dimensionless;
        components :attr:`residual_labels`).

        Parameters
        ----------
        fh : text file
            Open for writing (with ``newline=""``).
        """
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["f_hz", "output", "input", "measured_re", "measured_im", "sigma", "start_re", "start_im",
                    "fit_re", "fit_im", *(f"res_{c}" for c in self.residual_labels)])
        d = self.data
        for k in range(len(d)):
            w.writerow([repr(float(d.f[k])), d.output[k], d.input[k], repr(float(d.value[k].real)),
                        repr(float(d.value[k].imag)), repr(float(d.sigma[k])), repr(float(self.H_start[k].real)),
                        repr(float(self.H_start[k].imag)), repr(float(self.H_fit[k].real)),
                        repr(float(self.H_fit[k].imag)), *(repr(float(r)) for r in self.residuals_fit[k])])

    def curves(self, points=400, pairs=None):
        """The model at the start and at the fit on a dense grid, for plots.

        Parameters
        ----------
        points : int
            Log-spaced frequencies over each pair's measured band (the
            measured frequencies are added).
        pairs : list of (str, str), optional
            Default: every measured pair.

        Returns
        -------
        dict
            ``{(output, input): (f, H_start, H_fit)}``: Hz and complex arrays
            in the units of the pair.
        """
        out = {}
        start = self.start_model
        for o, i in (pairs or self.data.pairs()):
            idx = self.data.select(o, i)
            fd = self.data.f[idx]
            f = np.unique(np.concatenate([np.geomspace(fd.min(), fd.max(), points) if fd.max() > fd.min() else [],
                                          fd]))
            out[(o, i)] = (f, start.frequency_response(f, [o], [i], backend=self.backend)[:, 0, 0],
                           self.model.frequency_response(f, [o], [i], backend=self.backend)[:, 0, 0])
        return out


# -- the fit ------------------------------------------------------------------------------------------------------
def fit(model, data, free, *, residual="complex", backend="compiled", at=None, max_nfev=None, x_scale="jac",
        scale_covariance=None, method="trf", jac="exact", ftol=1e-10, xtol=1e-10, gtol=1e-10):
    """Fit parameters of a model to measured transfer functions (weighted least squares).

    The normalised residuals ``(H_model - H_measured) / sigma`` of every
    data row (see ``residual``) are minimised by
    :func:`scipy.optimize.least_squares` over the free parameters, with the
    exact Jacobian ``dH/dp`` of :meth:`e2esus.model.Model.sensitivity` (one
    call per group of rows gives ``H`` and ``dH`` together).  Internally each
    parameter is divided by its typical size (its start value; the bounded
    range or 1 when that is zero), so the solver sees numbers of order one.

    Parameters
    ----------
    model : e2esus.model.Model
        The model; its parameter values (with ``at``) are the start point and
        the values of the parameters held fixed.
    data : Measurements or str or os.PathLike
        The measurements, or a CSV file of them (:func:`read_measurements`).
    free : list of str or dict
        Names of the parameters to fit, or ``{name: (lo, hi)}`` with bounds
        in the SI unit of each (``None`` or infinite: unbounded on that side).
    residual : {"complex", "magnitude_phase", "magnitude"}
        ``"complex"``: real and imaginary parts of ``(H - Hm) / sigma``;
        ``"magnitude_phase"``: ``(|H| - |Hm|) / sigma`` and
        ``(arg H - arg Hm) / (sigma / |Hm|)``, the phase difference wrapped to
        (-pi, pi]; ``"magnitude"``: the magnitude term alone (for data
        without a trustworthy phase).  ``"magnitude-phase"`` is accepted too.
    backend : {"compiled", "casadi"}
        Backend of :meth:`~e2esus.model.Model.sensitivity`.
    at : dict, optional
        Parameter overrides ``{name: value}`` (SI units): the start values of
        free parameters and the values of fixed ones.
    max_nfev : int, optional
        Most residual evaluations (default: scipy's, 100 per free parameter).
    x_scale : "jac" or array_like
        Passed to :func:`scipy.optimize.least_squares` (on top of the scaling
        by the start values).
    scale_covariance : bool, optional
        Multiply the covariance by ``chi2 / dof`` (the uncertainties then
        follow the scatter of the residuals instead of the stated sigma).
        Default: ``False`` when the data give their uncertainties (``sigma``
        or coherence), ``True`` for uniform relative weights, whose scale
        means nothing.
    method : {"trf", "lm"}
        Solver: trust-region reflective (bounds; a step to non-physical
        values, where the model refuses the parameters, is shortened) or
        Levenberg-Marquardt (no bounds).
    jac : {"exact", "2-point", "3-point"}
        ``"exact"``: from :meth:`~e2esus.model.Model.sensitivity`; the others:
        scipy's finite differences of the residuals (only
        :meth:`~e2esus.model.Model.frequency_response` is called; for
        comparison).
    ftol, xtol, gtol : float
        Termination tolerances of :func:`scipy.optimize.least_squares`
        (relative change of chi-square, of the scaled parameters, and
        gradient norm).

    Returns
    -------
    FitResult

    Raises
    ------
    e2esus.errors.ParameterError
        Unknown free parameter, repeated name, bounds not numbers or
        ``lo >= hi``, a start value outside its bounds, fewer residuals than
        free parameters, a bad option; or the model refuses the start values.
    e2esus.errors.ChannelError
        A data row names a channel the model does not have.
    e2esus.errors.ModelError
        A zero measured value with a phase residual (it has no phase).
    e2esus.errors.NumericalError
        The model's response at the start is not finite.
    """
    from scipy.optimize import least_squares

    residual = str(residual).replace("-", "_")
    if residual not in RESIDUALS:
        raise ParameterError(model.source, "residual", f"must be one of {', '.join(RESIDUALS)}, got {residual!r}")
    if method not in ("trf", "lm"):
        raise ParameterError(model.source, "method", f"must be 'trf' or 'lm', got {method!r}")
    if jac not in ("exact", "2-point", "3-point"):
        raise ParameterError(model.source, "jac", f"must be 'exact', '2-point' or '3-point', got {jac!r}")
    if max_nfev is not None and not (isinstance(max_nfev, (int, np.integer)) and max_nfev >= 1):
        raise ParameterError(model.source, "max_nfev", f"must be a whole number >= 1, got {max_nfev!r}")
    if not isinstance(data, Measurements):
        data = read_measurements(data, model)
    for name, chans, known in (("output", data.output, model.outputs), ("input", data.input, model.inputs)):
        for k, ch in enumerate(chans):
            if ch not in known:
                raise ChannelError(data.source, f"{data.rows[k]}.{name}",
                                   f"unknown {name} channel {ch!r} of model {model.name} (known: {', '.join(known)})")
    if residual != "complex":
        zero = np.abs(data.value) == 0
        if residual == "magnitude_phase" and np.any(zero):
            k = int(np.argmax(zero))
            raise ModelError(data.source, f"{data.rows[k]}.value",
                             "a zero measured value has no phase: use residual='complex' or drop the row")
    at = dict(at or {})
    model.parameter_vector(at)                       # unknown names, non-physical values: refused here, once
    table = _free_table(model, free, at, model.source)
    names = [t[0] for t in table]
    start = np.array([t[1] for t in table])
    lo = np.array([t[2] for t in table])
    hi = np.array([t[3] for t in table])
    scale = np.array([_scale(*t[1:]) for t in table])
    n_comp = len(_residual_labels(residual))
    m = n_comp * len(data)
    if m < len(names):
        raise ParameterError(data.source, "rows", f"{len(data)} rows give {m} residuals, fewer than the "
                                                  f"{len(names)} free parameters")
    bounded = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    if method == "lm" and bounded:
        raise ParameterError(model.source, "method", "'lm' takes no bounds; use 'trf'")
    if scale_covariance is None:
        scale_covariance = data.weighting == "uniform"
    plan = _Plan(data)
    state = {"calls": 0, "x": None, "H": None, "dH": None}

    def point(x):
        return {**at, **{n: float(v) for n, v in zip(names, x * scale)}}

    def evaluate(x, with_jac):
        if state["x"] is not None and np.array_equal(x, state["x"]) and (state["dH"] is not None or not with_jac):
            return state["H"], state["dH"]
        state["calls"] += 1
        if jac == "exact":
            H, dH = plan.sensitivity(model, names, backend, point(x))
        else:
            H, dH = plan.response(model, backend, point(x)), None
        state.update(x=np.array(x, copy=True), H=H, dH=dH)
        return H, dH

    def fun(x):
        try:
            H, _ = evaluate(x, jac == "exact")
        except (ParameterError, NumericalError):
            if method == "lm":
                raise
            return np.full(m, np.nan)             # a step to values the model refuses: trf shortens it
        return _flat(_normalised(residual, H, data))

    def jacobian(x):
        H, dH = evaluate(x, True)
        return _flat(_jacobian(residual, H, dH, data)) * scale[None, :]

    x0 = start / scale
    H0, _ = evaluate(x0, jac == "exact")
    if not np.all(np.isfinite(H0)):
        k = int(np.argmax(~np.isfinite(H0)))
        raise NumericalError(f"{model.source}: response at the start is not finite at {float(data.f[k])!r} Hz "
                             f"({data.output[k]} / {data.input[k]}, {data.rows[k]})")
    r0 = _normalised(residual, H0, data)
    kw = {"method": method, "x_scale": x_scale, "ftol": ftol, "xtol": xtol, "gtol": gtol, "max_nfev": max_nfev,
          "jac": jacobian if jac == "exact" else jac}
    if method == "trf":
        kw["bounds"] = (lo / scale, hi / scale)
    res = least_squares(fun, x0, **kw)
    x = res.x
    H, _ = evaluate(x, jac == "exact")
    r = _normalised(residual, H, data)
    J = jacobian(x) if jac == "exact" else np.asarray(res.jac)
    chi2 = float(np.sum(r**2))
    chi2_start = float(np.sum(r0**2))
    dof = m - len(names)
    reduced = chi2 / dof if dof > 0 else math.nan
    cov_x, degenerate_idx, rank = _covariance(J)
    cov = cov_x * scale[:, None] * scale[None, :]
    if scale_covariance and dof > 0:
        cov = cov * reduced
    n = len(names)
    sig = np.sqrt(np.where(np.isfinite(np.diag(cov)), np.maximum(np.diag(cov), 0.0), np.inf))
    for j in degenerate_idx:
        sig[j] = math.inf
        cov[j, :] = cov[:, j] = math.nan
        cov[j, j] = math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sig, sig)
    for j in range(n):
        corr[j, j] = 1.0 if math.isfinite(sig[j]) else math.nan
    corr[~np.isfinite(corr)] = math.nan
    values = x * scale
    warnings = []
    at_bound = {}
    for j, name in enumerate(names):
        side = None
        if method == "trf" and res.active_mask[j] != 0:
            side = "lower" if res.active_mask[j] < 0 else "upper"
        for s, b in (("lower", lo[j]), ("upper", hi[j])):
            if math.isfinite(b) and abs(values[j] - b) <= 1e-9 * max(abs(b), scale[j]):
                side = s
        if side is not None:
            at_bound[name] = side
            b = lo[j] if side == "lower" else hi[j]
            warnings.append(f"{name} is at its {side} bound {b:g}: the data pull it further "
                            f"{'down' if side == 'lower' else 'up'}; its uncertainty means little")
    degenerate = [names[j] for j in degenerate_idx]
    if degenerate:
        warnings.append(f"the Jacobian is rank-deficient (rank {rank} of {n}): the data do not determine "
                        f"{', '.join(degenerate)} separately (a combination of them is degenerate); "
                        "their uncertainties are infinite: fix one of them")
    if not res.success:
        warnings.append(f"the solver did not converge: {res.message}")
    if data.weighting == "uniform":
        warnings.append(f"the data give neither sigma nor coherence: uniform relative weights "
                        f"(sigma = {UNIFORM_RELATIVE_SIGMA:g} x |H|)"
                        + ("; the covariance is scaled by chi2/dof" if scale_covariance
                           else "; the uncertainties assume them (scale_covariance=False)"))
    elif dof > 0 and data.weighting != "uniform":
        # chi2/dof outside its 99.9 % band (normal approximation of the chi-square distribution)
        band = 3.3 * math.sqrt(2.0 / dof)
        if abs(reduced - 1.0) > band and not scale_covariance:
            warnings.append(f"chi2/dof = {reduced:.3g} is not 1 within {band:.2g} (99.9 %): the model does not "
                            "describe the data within their stated uncertainties, or those are wrong"
                            + (" (too large)" if reduced < 1 else ""))
    fitted = {nm: float(v) for nm, v in zip(names, values)}
    return FitResult(
        names=names, values=fitted, start={nm: float(v) for nm, v in zip(names, start)},
        sigma={nm: float(s) for nm, s in zip(names, sig)}, bounds={nm: (float(a), float(b)) for nm, a, b in
                                                                  zip(names, lo, hi)},
        covariance=cov, correlation=corr, chi2=chi2, chi2_start=chi2_start, dof=dof, reduced_chi2=reduced,
        nfev=int(res.nfev), njev=int(res.njev or 0), model_calls=state["calls"], success=bool(res.success),
        message=str(res.message), status=int(res.status), residual=residual, weighting=data.weighting,
        scale_covariance=bool(scale_covariance), degenerate=degenerate, at_bound=at_bound, warnings=warnings,
        model=model.with_params(**{**at, **fitted}), data=data, H_start=H0, H_fit=H, residuals_start=r0,
        residuals_fit=r, residual_labels=_residual_labels(residual), backend=backend)


def _covariance(J):
    """``(J^T J)^-1`` by singular values, the degenerate columns, the rank.

    Singular values below :data:`RANK_RCOND` times the largest count as
    zero; a parameter with a share of at least 0.1 in the right singular
    vector of such a value is degenerate.  The covariance is the
    pseudo-inverse (its entries for degenerate parameters are replaced by
    the caller).
    """
    n = J.shape[1]
    if not np.all(np.isfinite(J)):
        return np.full((n, n), math.nan), list(range(n)), 0
    _, s, vt = np.linalg.svd(J, full_matrices=False)
    if s.size == 0 or s[0] == 0:
        return np.full((n, n), math.inf), list(range(n)), 0
    keep = s > RANK_RCOND * s[0]
    rank = int(np.sum(keep))
    v = vt.T
    cov = (v[:, keep] / s[keep] ** 2) @ v[:, keep].T
    null = v[:, ~keep]
    degenerate = sorted({j for j in range(n) for k in range(null.shape[1]) if abs(null[j, k]) >= 0.1})
    return cov, degenerate, rank
