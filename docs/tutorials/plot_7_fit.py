"""
Fitting a model to measured transfer functions
==============================================

A built suspension differs from its design by a few per cent in masses and
lengths; its measured transfer functions tell by how much.  Here the
"measurement" is synthetic: ``aligo_quad`` with four parameters off their
design values, three transfer functions "measured" as a swept sine would,
with the noise their coherence implies.  :func:`e2esus.fit` recovers the
four parameters with their uncertainties, using the exact derivatives of
the responses.  Data format, weights and the statistics: :doc:`/fitting`
(the same example, made by ``docs/examples/make_fit_data.py``).
"""

# %%
# The "measured" suspension
# -------------------------
import tempfile
from pathlib import Path

import numpy as np

import e2esus
from e2esus.analysis.fit import Measurements, coherence_sigma, read_measurements
from e2esus.plot import fit_plot

model = e2esus.load_model("aligo_quad")
TRUE = {"m_top": 22.3, "m_uim": 21.65, "l_top": 0.4185, "l_uim": 0.2755}    # kg, kg, m, m
for k, v in TRUE.items():
    print(f"{k}: design {model.parameter_values[k]:g}, true {v:g}")

# %%
# A swept-sine measurement
# ------------------------
# Three pairs: the top-mass actuator to the top mass and to the test mass,
# and the suspension point to the test mass; 150 log-spaced frequencies
# from 0.2 to 6 Hz, 10 averages each.  The coherence follows a
# signal-to-noise ratio that grows as the square root of the response, and
# each point gets complex Gaussian noise of the size the coherence implies
# (Bendat and Piersol, :func:`~e2esus.analysis.fit.coherence_sigma`).
# Points of low coherence are dropped, and so are points within 1.5 % of a
# resonance, where an undamped quad's peaks (Q ~ 1e6) make the model
# infinitely sensitive.
pairs = [("top_mass.x", "force_top.x"), ("test_mass.x", "force_top.x"), ("test_mass.x", "top.x")]
averages = 10
rng = np.random.default_rng(1)
f = np.geomspace(0.2, 6.0, 150)
modes = [m.frequency for p in (None, TRUE) for m in model.modes(0.05, 12.0, params=p, shapes=False)]
f = f[np.all(np.abs(np.log(f[:, None] / np.array(modes)[None, :])) > np.log(1.015), axis=1)]
outs, ins = ["top_mass.x", "test_mass.x"], ["force_top.x", "top.x"]
H = model.frequency_response(f, outs, ins, backend="numpy", params=TRUE)
rows = {"f": [], "o": [], "i": [], "v": [], "c": []}
for o, i in pairs:
    h = H[:, outs.index(o), ins.index(i)]
    snr = 30.0 * np.sqrt(np.abs(h) / np.exp(np.mean(np.log(np.abs(h)))))
    coherence = snr**2 / (1 + snr**2)
    sigma = coherence_sigma(h, coherence, averages)
    noisy = h + sigma * (rng.standard_normal(h.size) + 1j * rng.standard_normal(h.size))
    keep = coherence >= 0.5
    rows["f"] += list(f[keep])
    rows["o"] += [o] * int(keep.sum())
    rows["i"] += [i] * int(keep.sum())
    rows["v"] += list(noisy[keep])
    rows["c"] += list(coherence[keep])
measured = Measurements.from_arrays(rows["f"], rows["o"], rows["i"], np.array(rows["v"]),
                                    coherence=rows["c"], averages=averages, source="synthetic", model=model)
print(len(measured), "points:", list(measured.pairs()))

# %%
# The data file
# -------------
# Measurements are read from CSV: one row per frequency and pair, with the
# complex value (``re, im`` or ``mag, phase_deg``) and its weight
# (``coherence`` and ``averages``, or ``sigma``).  A round trip through a
# file (``docs/examples/make_fit_data.py`` writes the same one):
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "measured.csv"
    with open(path, "w", newline="") as fh:
        measured.to_csv(fh)
    print("\n".join(path.read_text().splitlines()[:4]))
    data = read_measurements(path, model)     # checks the channels against the model
print(len(data), "rows read")

# %%
# The fit
# -------
# Four free parameters (``l_top`` with bounds, SI units), started from the
# design values.  The CasADi backend needs no compilation; the default
# ``backend="compiled"`` compiles the derivatives once (tens of seconds for
# this model) and is faster for many fits.
result = e2esus.fit(model, data, {"m_top": None, "m_uim": None, "l_top": (0.40, 0.43), "l_uim": None},
                    backend="casadi")
print(result.summary())

# %%
# Every parameter is recovered within about one standard deviation of the
# truth, and chi-square per degree of freedom is close to one: the stated
# uncertainties describe the scatter.
for k in result.names:
    pull = (result.values[k] - TRUE[k]) / result.sigma[k]
    print(f"{k}: {result.values[k]:.6g} +- {result.sigma[k]:.2g} (true {TRUE[k]:g}; {pull:+.2f} sigma)")

# %%
# The plot shows each pair's data with 1-sigma error bars, the model at the
# start (dashed) and at the fit, and the normalised residuals.
fit_plot(result, curves=result.curves())
