"""
The 3-D quadruple suspension and its mode table
===============================================

``aligo_quad_3d`` is the Advanced LIGO quadruple suspension in all six
degrees of freedom of its four bodies: fourteen three-component wires, six
blade springs, force and torque inputs on every body and the structure
drives ``ground_x`` ... ``ground_yaw``.  Its 24 rigid-body modes lie below
15 Hz; the wires' violin modes start above 300 Hz.  We find the rigid-body
modes in a narrow band, sort them into the model's symmetry families, draw
one mode shape and the ground-to-test-mass isolation.

Loading resolves the 3-D statics (a few seconds); the mode table takes
10-20 s on a two-core machine.
"""

# %%
# The model
# ---------
import time
from collections import Counter

import numpy as np

import e2esus
from e2esus.plot import bode_plot, mark_modes, mode_shape_plot

t0 = time.perf_counter()
model = e2esus.load_model("aligo_quad_3d")
print(model.description)
print(f"{len(model.elements)} elements, {len(model.inputs)} inputs, {len(model.outputs)} outputs, "
      f"loaded in {time.perf_counter() - t0:.1f} s")
print("structure drives:", list(model.drives))
print("mode families:   ", model.mode_families)

# %%
# The mode table
# --------------
# A narrow band, 0.1-20 Hz, holds exactly the rigid-body modes.  The mode
# finder labels each one with the family (``[model] mode_families``) that
# holds most of its kinetic energy and with its dominant body and degree of
# freedom.  (``shapes=False`` skips the shapes and the labels; with the
# numeric stamps to build first it saves little time here.)
t0 = time.perf_counter()
modes = model.modes(0.1, 20.0)
print(f"{len(modes)} modes in {time.perf_counter() - t0:.1f} s")
print(modes.format())

# %%
# Each family is a symmetry class of the suspension: longitudinal motion
# and pitch couple, as do transverse motion and roll; vertical and yaw are
# on their own.  Four bodies with two coupled degrees of freedom each give
# eight modes in each of the first two families and four in each of the
# others:
print(Counter(m.family for m in modes))

# %%
# A mode shape
# ------------
# The shape holds the amplitude of every output (every body's ``x|y|z`` in m
# and ``roll|pitch|yaw`` in rad), normalised to the largest.  The lowest
# mode is the test mass pitching with the chain above it.
mode_shape_plot(modes[0], bodies=["top", "uim", "pum", "tm"])

# %%
# Isolation from the ground
# -------------------------
# The structure drive ``ground_x`` moves both suspension points together;
# the response of the test mass along the beam (``tm.x``) and in pitch
# (``tm.pitch``) shows the longitudinal-pitch family's modes.  The numpy
# backend evaluates this model with no compilation (the compiled evaluator
# of the 3-D quad takes about 1.5 minutes to build once).
f = np.geomspace(0.1, 20.0, 1500)
resp = model.drive_sweep(f, "ground_x", outputs=["tm.x", "tm.pitch"], backend="numpy")
plot = bode_plot(resp, title="aligo_quad_3d: ground_x -> test mass x and pitch")
lp = [m for m in modes if m.family == "longitudinal-pitch"]
for ax in plot.magnitude_axes:
    mark_modes(ax, lp)
