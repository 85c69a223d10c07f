"""Study specifications: what is varied, how it is sampled and what is computed per sample.

A specification is a TOML file (or the same structure as a dict)::

    [study]
    samples = 10000          # per grid point when there is a [grid]
    seed = 1
    method = "random"        # or "sobol" (scrambled Sobol points)
    batch = 500              # samples per task (a performance knob only)
    backend = "compiled"     # of the response quantities

    [parameters.m1]          # independent parameters
    distribution = "normal"  # normal | uniform | loguniform | choice | fixed
    rel_std = 0.01           # or std (SI units); mean defaults to the model's value; min/max truncate

    [[correlated]]           # correlated normal parameters
    parameters = ["l1", "l2"]
    std = [1e-3, 1e-3]       # with correlation = [[1, r], [r, 1]], or covariance = [[...]]

    [grid]                   # a Cartesian grid; every grid point gets `samples` random samples
    f_blade = { min = 2.0, max = 3.0, n = 5 }
    m_tm = [39.6, 40.0]

    [[quantity]]
    kind = "modes"           # modes | response | noise | python
    fmin = 0.1
    fmax = 5.0

Sampling is reproducible and independent of how the samples are split
into batches or over workers: every random sample ``i`` takes its ``d``
uniform variates from a counter-based Philox stream (key from ``seed``) at
the position ``i * ceil(d/4)`` of its counter (or point ``i`` of the
scrambled Sobol sequence), and maps them through inverse distribution
functions: the normal quantile for ``normal`` (truncated by ``min``/``max``
through the normal CDF), ``lo + u (hi - lo)`` for ``uniform``,
``exp(log lo + u log(hi/lo))`` for ``loguniform``, ``values[floor(u n)]``
(or the weights' cumulative sums) for ``choice``, and ``mean + L z`` with
``L`` the Cholesky factor of the covariance for a correlated group.  A grid
point's index is ``i // samples``, in C order (the last grid parameter
varies fastest).
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import ndtr, ndtri

from ..errors import ModelError

__all__ = ["StudySpec", "Varied", "Correlated", "GridAxis", "load_spec", "parse_spec", "DISTRIBUTIONS", "METHODS"]

#: distributions of independent parameters and their keys (besides ``distribution``)
DISTRIBUTIONS = {
    "normal": ("mean", "std", "rel_std", "min", "max"),
    "uniform": ("min", "max", "center", "tolerance", "rel_tolerance"),
    "loguniform": ("min", "max"),
    "choice": ("values", "weights"),
    "fixed": ("value",),
}
#: sampling methods of the random parameters
METHODS = ("random", "sobol")
_STUDY_KEYS = ("samples", "seed", "method", "batch", "backend", "params", "description")
_BACKENDS = ("compiled", "casadi", "numpy")
#: default samples per batch
DEFAULT_BATCH = 250
#: the open interval of the uniform variates (no infinite normal quantiles)
_U_EPS = 2.0 ** -53


def _err(source, key, message):
    return ModelError(source, key, message)


def _number(source, key, v, positive=False, nonnegative=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(source, key, f"must be a finite number, got {v!r}")
    v = float(v)
    if positive and not v > 0:
        raise _err(source, key, f"must be > 0, got {v!r}")
    if nonnegative and v < 0:
        raise _err(source, key, f"must be >= 0, got {v!r}")
    return v


def _integer(source, key, v, minimum):
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise _err(source, key, f"must be an integer >= {minimum}, got {v!r}")
    return int(v)


def _numbers(source, key, v, n=None):
    if not isinstance(v, (list, tuple)) or not v:
        raise _err(source, key, f"must be a non-empty list of numbers, got {v!r}")
    out = [_number(source, f"{key}[{i}]", x) for i, x in enumerate(v)]
    if n is not None and len(out) != n:
        raise _err(source, key, f"must have {n} entries, got {len(out)}")
    return out


def _unknown(source, prefix, table, known):
    for k in table:
        if k not in known:
            raise _err(source, f"{prefix}.{k}", f"unknown key (known: {', '.join(known)})")


@dataclass(frozen=True)
class Varied:
    """One independently sampled parameter.

    Attributes
    ----------
    name : str
        Model parameter name.
    distribution : str
        One of :data:`DISTRIBUTIONS`.
    args : dict
        The distribution's resolved arguments (SI units of the parameter):
        ``mean, std, lo, hi`` (normal; ``lo``/``hi`` may be infinite),
        ``lo, hi`` (uniform, loguniform), ``values, cdf`` (choice),
        ``value`` (fixed).
    """

    name: str
    distribution: str
    args: dict

    @property
    def dimensions(self):
        """Uniform variates per sample (0 for a fixed value)."""
        return 0 if self.distribution == "fixed" else 1

    def from_uniform(self, u):
        """Values of the parameter for uniform variates ``u`` in (0, 1) (ndarray, SI units)."""
        a = self.args
        if self.distribution == "normal":
            if math.isinf(a["lo"]) and math.isinf(a["hi"]):
                return a["mean"] + a["std"] * ndtri(u)
            plo, phi = ndtr((a["lo"] - a["mean"]) / a["std"]), ndtr((a["hi"] - a["mean"]) / a["std"])
            return np.clip(a["mean"] + a["std"] * ndtri(plo + u * (phi - plo)), a["lo"], a["hi"])
        if self.distribution == "uniform":
            return a["lo"] + u * (a["hi"] - a["lo"])
        if self.distribution == "loguniform":
            return np.exp(math.log(a["lo"]) + u * math.log(a["hi"] / a["lo"]))
        if self.distribution == "choice":
            idx = np.searchsorted(np.asarray(a["cdf"]), u, side="right")
            return np.asarray(a["values"])[np.minimum(idx, len(a["values"]) - 1)]
        raise AssertionError(self.distribution)

    def moments(self):
        """``(mean, standard deviation)`` of the distribution (SI units)."""
        a = self.args
        if self.distribution == "fixed":
            return a["value"], 0.0
        if self.distribution == "normal":
            if math.isinf(a["lo"]) and math.isinf(a["hi"]):
                return a["mean"], a["std"]
            from scipy.stats import truncnorm
            d = truncnorm((a["lo"] - a["mean"]) / a["std"], (a["hi"] - a["mean"]) / a["std"],
                          loc=a["mean"], scale=a["std"])
            return float(d.mean()), float(d.std())
        if self.distribution == "uniform":
            return 0.5 * (a["lo"] + a["hi"]), (a["hi"] - a["lo"]) / math.sqrt(12)
        if self.distribution == "loguniform":
            lo, hi = a["lo"], a["hi"]
            r = math.log(hi / lo)
            mean = (hi - lo) / r
            return mean, math.sqrt(max((hi ** 2 - lo ** 2) / (2 * r) - mean ** 2, 0.0))
        p = np.diff(np.concatenate([[0.0], a["cdf"]]))
        v = np.asarray(a["values"])
        mean = float(p @ v)
        return mean, float(math.sqrt(max(p @ (v - mean) ** 2, 0.0)))


@dataclass(frozen=True)
class Correlated:
    """A group of jointly normal parameters.

    Attributes
    ----------
    names : tuple of str
    mean : tuple of float
        SI units.
    covariance : tuple of tuple of float
        SI units squared.
    """

    names: tuple
    mean: tuple
    covariance: tuple

    @property
    def dimensions(self):
        return len(self.names)

    def from_uniform(self, u):
        """Values ``(n, k)`` for uniform variates ``u`` of shape ``(n, k)``."""
        L = np.linalg.cholesky(np.asarray(self.covariance))
        return np.asarray(self.mean) + ndtri(u) @ L.T


@dataclass(frozen=True)
class GridAxis:
    """One parameter of the grid: its values (SI units)."""

    name: str
    values: tuple


@dataclass(frozen=True)
class StudySpec:
    """A parsed, validated study specification.

    Attributes
    ----------
    samples : int
        Random samples (per grid point when there is a grid).
    seed : int
    method : str
        ``"random"`` or ``"sobol"``.
    batch : int
        Samples per task; the results do not depend on it.
    backend : str
        Backend of the response and noise quantities.
    varied : tuple of Varied
    correlated : tuple of Correlated
    grid : tuple of GridAxis
    quantities : tuple of dict
        The ``[[quantity]]`` tables (checked against the model by
        :func:`e2esus.studies.quantities.make_quantities`).
    params : dict
        Fixed parameter overrides of the whole study.
    source : str
        File the spec came from.
    base_dir : str
        Directory relative to which the spec's file names are read.
    raw : dict
        The specification as read (for the results' manifest).
    """

    samples: int
    seed: int
    method: str
    batch: int
    backend: str
    varied: tuple
    correlated: tuple
    grid: tuple
    quantities: tuple
    params: dict = field(default_factory=dict)
    source: str = "<spec>"
    base_dir: str = "."
    raw: dict = field(default_factory=dict)

    # -- sizes -------------------------------------------------------------------
    @property
    def grid_points(self):
        """Number of grid points (1 without a grid)."""
        return int(np.prod([len(a.values) for a in self.grid])) if self.grid else 1

    @property
    def total(self):
        """Total number of samples: grid points times random samples."""
        return self.grid_points * self.samples

    @property
    def dimensions(self):
        """Uniform variates per random sample."""
        return sum(v.dimensions for v in self.varied) + sum(c.dimensions for c in self.correlated)

    @property
    def parameter_columns(self):
        """Names of the sampled parameters, in column order (grid, independent, correlated)."""
        return ([a.name for a in self.grid] + [v.name for v in self.varied]
                + [n for c in self.correlated for n in c.names])

    @property
    def batches(self):
        """Number of batches."""
        return -(-self.total // self.batch)

    def batch_range(self, b):
        """``(start, stop)`` sample indices of batch ``b``."""
        start = b * self.batch
        return start, min(start + self.batch, self.total)

    def fingerprint(self, model_id=""):
        """A hex digest of everything that determines the results (the spec and the model's identity)."""
        body = {"samples": self.samples, "seed": self.seed, "method": self.method, "batch": self.batch,
                "backend": self.backend, "params": self.params,
                "varied": [[v.name, v.distribution, _jsonable(v.args)] for v in self.varied],
                "correlated": [[list(c.names), list(c.mean), [list(r) for r in c.covariance]]
                               for c in self.correlated],
                "grid": [[a.name, list(a.values)] for a in self.grid],
                "quantities": [_jsonable(q) for q in self.quantities], "model": model_id}
        return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:32]

    # -- sampling ------------------------------------------------------------------
    def uniforms(self, start, stop):
        """Uniform variates in (0, 1) of samples ``start .. stop-1``, shape ``(n, dimensions)``.

        Independent of how the samples are grouped: sample ``i`` always gets
        the same numbers.
        """
        n, d = stop - start, self.dimensions
        if d == 0 or n <= 0:
            return np.empty((max(n, 0), d))
        if self.method == "sobol":
            from scipy.stats import qmc

            eng = qmc.Sobol(d, scramble=True, seed=np.random.default_rng(np.random.SeedSequence(self.seed)))
            if start:
                eng.fast_forward(start)
            with warnings.catch_warnings():
                # balance needs powers of 2 of the whole study, not of each batch
                warnings.filterwarnings("ignore", message="The balance properties of Sobol")
                u = eng.random(n)
            return np.clip(u, _U_EPS, 1 - _U_EPS)
        key = np.random.SeedSequence(self.seed).generate_state(2, np.uint64)
        words = 4 * -(-d // 4)
        bg = np.random.Philox(key=key)
        if start:
            bg.advance(start * (words // 4))
        raw = bg.random_raw(n * words).reshape(n, words)[:, :d]
        return ((raw >> np.uint64(11)).astype(float) + 0.5) * 2.0 ** -53

    def sample(self, start, stop):
        """Parameter values of samples ``start .. stop-1``.

        Returns
        -------
        dict
            ``{name: ndarray}`` of every sampled parameter (SI units), plus
            ``"grid_index"`` when there is a grid.
        """
        idx = np.arange(start, stop)
        out = {}
        if self.grid:
            g = idx // self.samples
            sub = np.unravel_index(g, [len(a.values) for a in self.grid])
            for a, k in zip(self.grid, sub):
                out[a.name] = np.asarray(a.values, dtype=float)[k]
            out["grid_index"] = g.astype(np.int64)
        u = self.uniforms(start, stop)
        col = 0
        for v in self.varied:
            if v.distribution == "fixed":
                out[v.name] = np.full(idx.size, v.args["value"])
                continue
            out[v.name] = np.asarray(v.from_uniform(u[:, col]), dtype=float)
            col += 1
        for c in self.correlated:
            x = c.from_uniform(u[:, col:col + c.dimensions])
            for j, n in enumerate(c.names):
                out[n] = np.ascontiguousarray(x[:, j])
            col += c.dimensions
        return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    if callable(obj):
        return f"{getattr(obj, '__module__', '')}:{getattr(obj, '__qualname__', repr(obj))}"
    return repr(obj)


def load_spec(path, model):
    """Read and check a study specification file (TOML).

    Parameters
    ----------
    path : str or path
    model : Model
        The model the study varies (parameter names and default values).

    Returns
    -------
    StudySpec

    Raises
    ------
    ModelError
        The file cannot be read, or a key or value is wrong (one line naming the file, key and value).
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ModelError(str(path), "spec", f"cannot read the study specification: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(str(path), "spec", f"not valid TOML: {exc}") from None
    return parse_spec(data, model, source=str(path), base_dir=str(path.parent))


def parse_spec(data, model, source="<spec>", base_dir="."):
    """Check a study specification given as a dict (the structure of the TOML file).

    Parameters
    ----------
    data : dict
    model : Model
    source : str
        Name for error messages.
    base_dir : str
        Directory of relative file names (``python`` quantities).

    Returns
    -------
    StudySpec

    Raises
    ------
    ModelError
        A key or value is wrong.
    """
    if not isinstance(data, dict):
        raise _err(source, "spec", f"must be a table, got {type(data).__name__}")
    _unknown(source, "spec", data, ("study", "parameters", "correlated", "grid", "quantity"))
    study = data.get("study", {})
    if not isinstance(study, dict):
        raise _err(source, "study", "must be a table")
    _unknown(source, "study", study, _STUDY_KEYS)
    names = model.parameter_names
    values = dict(model.parameter_values)
    params = {}
    for k, v in dict(study.get("params", {})).items():
        if k not in names:
            raise _err(source, f"study.params.{k}", f"unknown parameter (known: {', '.join(names)})")
        params[k] = _number(source, f"study.params.{k}", v)
    values.update(params)
    grid = _grid(source, data.get("grid", {}), names)
    if "samples" not in study and not grid:
        raise _err(source, "study.samples", "missing (the number of random samples)")
    samples = _integer(source, "study.samples", study.get("samples", 1), 1)
    seed = _integer(source, "study.seed", study.get("seed", 0), 0)
    method = study.get("method", "random")
    if method not in METHODS:
        raise _err(source, "study.method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    batch = _integer(source, "study.batch", study.get("batch", DEFAULT_BATCH), 1)
    backend = study.get("backend", "compiled")
    if backend not in _BACKENDS:
        raise _err(source, "study.backend", f"must be one of {', '.join(_BACKENDS)}, got {backend!r}")
    table = data.get("parameters", {})
    if not isinstance(table, dict):
        raise _err(source, "parameters", "must be a table of parameter tables")
    varied = tuple(_varied(source, n, t, names, values) for n, t in table.items())
    groups = data.get("correlated", [])
    if isinstance(groups, dict):
        groups = [groups]
    if not isinstance(groups, list):
        raise _err(source, "correlated", "must be an array of tables [[correlated]]")
    correlated = tuple(_correlated(source, f"correlated[{i}]", g, names, values) for i, g in enumerate(groups))
    seen = {}
    for key, n in ([(f"grid.{a.name}", a.name) for a in grid] + [(f"parameters.{v.name}", v.name) for v in varied]
                   + [(f"correlated[{i}]", n) for i, c in enumerate(correlated) for n in c.names]):
        if n in seen:
            raise _err(source, key, f"parameter {n!r} is varied twice (also in {seen[n]})")
        seen[n] = key
        if n in params:
            raise _err(source, key, f"parameter {n!r} is both varied and fixed in study.params")
    quantities = data.get("quantity", [])
    if isinstance(quantities, dict):
        quantities = [quantities]
    if not isinstance(quantities, list) or not quantities:
        raise _err(source, "quantity", "at least one [[quantity]] table is needed (what to compute per sample)")
    for i, q in enumerate(quantities):
        if not isinstance(q, dict):
            raise _err(source, f"quantity[{i}]", "must be a table")
    return StudySpec(samples=samples, seed=seed, method=method, batch=batch, backend=backend, varied=varied,
                     correlated=correlated, grid=grid, quantities=tuple(dict(q) for q in quantities),
                     params=params, source=source, base_dir=str(base_dir), raw=_jsonable(data))


def _grid(source, table, names):
    if not isinstance(table, dict):
        raise _err(source, "grid", "must be a table {parameter = [values] or {min, max, n, scale}}")
    out = []
    for n, v in table.items():
        key = f"grid.{n}"
        if n not in names:
            raise _err(source, key, f"unknown parameter (known: {', '.join(names)})")
        if isinstance(v, dict):
            _unknown(source, key, v, ("values", "min", "max", "n", "scale"))
            if "values" in v:
                vals = _numbers(source, f"{key}.values", v["values"])
            else:
                for k in ("min", "max", "n"):
                    if k not in v:
                        raise _err(source, f"{key}.{k}", "missing (a grid axis needs values, or min, max and n)")
                lo, hi = _number(source, f"{key}.min", v["min"]), _number(source, f"{key}.max", v["max"])
                cnt = _integer(source, f"{key}.n", v["n"], 1)
                scale = v.get("scale", "linear")
                if scale == "linear":
                    vals = list(np.linspace(lo, hi, cnt))
                elif scale == "log":
                    if not (lo > 0 and hi > 0):
                        raise _err(source, f"{key}.min", f"a log grid needs min, max > 0, got {lo!r}, {hi!r}")
                    vals = list(np.geomspace(lo, hi, cnt))
                else:
                    raise _err(source, f"{key}.scale", f"must be 'linear' or 'log', got {scale!r}")
        else:
            vals = _numbers(source, key, v)
        out.append(GridAxis(n, tuple(float(x) for x in vals)))
    return tuple(out)


def _varied(source, name, t, names, values):
    key = f"parameters.{name}"
    if name not in names:
        raise _err(source, key, f"unknown parameter (known: {', '.join(names)})")
    if not isinstance(t, dict):
        raise _err(source, key, "must be a table with a distribution")
    dist = t.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise _err(source, f"{key}.distribution", f"must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    _unknown(source, key, t, ("distribution",) + DISTRIBUTIONS[dist])
    nominal = values[name]

    def num(k, **kw):
        return _number(source, f"{key}.{k}", t[k], **kw)

    if dist == "normal":
        mean = num("mean") if "mean" in t else nominal
        if ("std" in t) == ("rel_std" in t):
            raise _err(source, key, "give exactly one of std (SI units) and rel_std (a fraction of the mean)")
        std = num("std", positive=True) if "std" in t else num("rel_std", positive=True) * abs(mean)
        if not std > 0:
            raise _err(source, f"{key}.rel_std", f"gives std 0 (the mean is {mean!r})")
        lo = num("min") if "min" in t else -math.inf
        hi = num("max") if "max" in t else math.inf
        if not lo < hi or not (lo < mean + 8 * std and hi > mean - 8 * std):
            raise _err(source, key, f"truncation [{lo!r}, {hi!r}] leaves no probability (mean {mean!r}, std {std!r})")
        args = {"mean": mean, "std": std, "lo": lo, "hi": hi}
    elif dist == "uniform":
        if "min" in t or "max" in t:
            if "min" not in t or "max" not in t or {"tolerance", "rel_tolerance", "center"} & set(t):
                raise _err(source, key, "give min and max, or a tolerance (or rel_tolerance) about the center")
            lo, hi = num("min"), num("max")
        else:
            center = num("center") if "center" in t else nominal
            if ("tolerance" in t) == ("rel_tolerance" in t):
                raise _err(source, key, "give min and max, or exactly one of tolerance and rel_tolerance")
            half = num("tolerance", positive=True) if "tolerance" in t else num("rel_tolerance", positive=True) * abs(center)
            lo, hi = center - half, center + half
        if not lo < hi:
            raise _err(source, key, f"min must be < max, got {lo!r}, {hi!r}")
        args = {"lo": lo, "hi": hi}
    elif dist == "loguniform":
        for k in ("min", "max"):
            if k not in t:
                raise _err(source, f"{key}.{k}", "missing (loguniform needs min and max)")
        lo, hi = num("min", positive=True), num("max", positive=True)
        if not lo < hi:
            raise _err(source, key, f"min must be < max, got {lo!r}, {hi!r}")
        args = {"lo": lo, "hi": hi}
    elif dist == "choice":
        if "values" not in t:
            raise _err(source, f"{key}.values", "missing (choice needs a list of values)")
        vals = _numbers(source, f"{key}.values", t["values"])
        w = _numbers(source, f"{key}.weights", t["weights"], len(vals)) if "weights" in t else [1.0] * len(vals)
        if any(x < 0 for x in w) or not sum(w) > 0:
            raise _err(source, f"{key}.weights", f"must be >= 0 with a positive sum, got {t.get('weights')!r}")
        cdf = np.cumsum(w) / sum(w)
        cdf[-1] = 1.0
        args = {"values": tuple(vals), "cdf": tuple(float(c) for c in cdf)}
    else:
        if "value" not in t:
            raise _err(source, f"{key}.value", "missing (fixed needs a value)")
        args = {"value": num("value")}
    return Varied(name, dist, args)


def _correlated(source, key, g, names, values):
    if not isinstance(g, dict):
        raise _err(source, key, "must be a table")
    _unknown(source, key, g, ("parameters", "mean", "std", "correlation", "covariance"))
    ps = g.get("parameters")
    if not isinstance(ps, list) or not ps or not all(isinstance(p, str) for p in ps):
        raise _err(source, f"{key}.parameters", f"must be a list of parameter names, got {ps!r}")
    for p in ps:
        if p not in names:
            raise _err(source, f"{key}.parameters", f"unknown parameter {p!r} (known: {', '.join(names)})")
    if len(set(ps)) != len(ps):
        raise _err(source, f"{key}.parameters", f"a parameter is listed twice: {ps!r}")
    k = len(ps)
    mean = _numbers(source, f"{key}.mean", g["mean"], k) if "mean" in g else [values[p] for p in ps]

    def matrix(name):
        m = g[name]
        if not isinstance(m, list) or len(m) != k:
            raise _err(source, f"{key}.{name}", f"must be a {k} x {k} list of lists")
        return np.array([_numbers(source, f"{key}.{name}[{i}]", r, k) for i, r in enumerate(m)])

    if "covariance" in g:
        if "std" in g or "correlation" in g:
            raise _err(source, key, "give covariance, or std and correlation, not both")
        cov = matrix("covariance")
    else:
        if "std" not in g:
            raise _err(source, f"{key}.std", "missing (give covariance, or std and correlation)")
        std = np.array(_numbers(source, f"{key}.std", g["std"], k))
        if np.any(std <= 0):
            raise _err(source, f"{key}.std", f"must be > 0, got {g['std']!r}")
        corr = matrix("correlation") if "correlation" in g else np.eye(k)
        if not np.allclose(np.diag(corr), 1.0, rtol=0, atol=1e-12):
            raise _err(source, f"{key}.correlation", "must have ones on the diagonal")
        cov = corr * np.outer(std, std)
    if not np.allclose(cov, cov.T, rtol=1e-12, atol=0):
        raise _err(source, f"{key}.covariance", "must be symmetric")
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise _err(source, f"{key}.covariance", "must be positive definite") from None
    return Correlated(tuple(ps), tuple(float(x) for x in mean), tuple(tuple(float(x) for x in r) for r in cov))
