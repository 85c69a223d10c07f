"""
Suspension thermal noise
========================

``aligo_quad_thermal`` is the 1-D quad (``aligo_quad``) with the wires made
of shipped materials: C70 steel above the penultimate mass and fused silica
fibres below it, each with its bulk, surface and thermoelastic loss.  The
thermal noise of the test mass follows from the fluctuation-dissipation
theorem applied to the exact responses (derivation and checks:
:doc:`/thermal_noise`):

.. math:: S_x(f) = \\frac{4 k_B T}{\\omega} \\left|\\operatorname{Im} H_{xF}(i\\omega)\\right|

with ``H_xF`` the driving-point compliance of the force conjugate to ``x``.
"""

# %%
# The model and its materials
# ---------------------------
# A ``material = "fused_silica"`` key makes every property of the material
# a parameter ``fused_silica_KEY`` (SI units), which can be varied like any
# other.
import numpy as np

import e2esus
from e2esus.plot import noise_budget_plot

model = e2esus.load_model("aligo_quad_thermal")
print(model.description)
print({k: v for k, v in model.parameter_values.items() if k.startswith("fused_silica_")})

# %%
# Total and breakdown
# -------------------
# :meth:`~e2esus.model.Model.thermal_noise` returns the total amplitude
# spectral density (m/sqrt(Hz)) and the contribution of every dissipative
# element with its losses alone (the others made lossless).  Away from
# resonances the contributions add up to the total to third order in the
# loss angles.
f = np.geomspace(1.0, 1000.0, 1000)
noise = model.thermal_noise(f, "test_mass.x", backend="numpy")
print(noise.summary())
noise_budget_plot(noise, title="aligo_quad_thermal: test-mass thermal noise")

# %%
# Above 10 Hz the fibres dominate: their loss (bulk, surface and
# thermoelastic) acts on the bending stiffness only, and gravity's much
# larger, lossless restoring force dilutes it.  At the violin modes the noise
# rises by orders of magnitude (the narrow peaks near 500 Hz).
for f0 in (10.0, 20.0, 50.0, 100.0):
    print(f"{f0:5.0f} Hz: {float(noise.at(f0)):.3e} m/sqrt(Hz)")

# %%
# As strain
# ---------
# Four test masses on 3995 m arms, incoherently: ``h = sqrt(4) x / L``.
strain = noise.to_strain(3995.0, 4)
print(f"strain at 20 Hz: {float(strain.at(20.0)):.3e} 1/sqrt(Hz)")

# %%
# What the fibres' loss is made of
# --------------------------------
# The material's properties are parameters of the same evaluator, so they
# can be varied without a rebuild.  Doubling the silica's bulk loss angle
# (and with it the surface loss, proportional to it at a fixed dissipation
# depth) changes the total by less than 4 %; switching the thermoelastic
# loss off (no thermal expansion, ``alpha = beta = 0``) divides it by four
# to seven: the fibres' thermoelastic loss, peaked near 10 Hz, dominates.
phi = model.parameter_values["fused_silica_loss_angle"]
variants = {
    "bulk loss x 2": {"fused_silica_loss_angle": 2 * phi},
    "no thermoelastic loss": {"fused_silica_alpha": 0.0, "fused_silica_beta": 0.0},
}
for label, params in variants.items():
    other = model.thermal_noise(f, "test_mass.x", backend="numpy", breakdown=False, params=params)
    ratios = ", ".join(f"{float(other.at(f0) / noise.at(f0)):.3f}" for f0 in (10.0, 20.0, 50.0, 100.0))
    print(f"{label:22s} ratio to the shipped model at 10, 20, 50, 100 Hz: {ratios}")
