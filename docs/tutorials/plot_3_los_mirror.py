"""
The LOS mirror in 3-D
=====================

``los_mirror`` is the note's large-optic suspension (section IV, appendix
D): a 10.7 kg cylindrical mirror hung from two steel wires, each tangent
to the mirror's side.  The mirror is a rigid body with six degrees of
freedom, the wires are three-component wires (two transverse polarisations
and the longitudinal wave), and the tensions come from the 3-D statics.
"""

# %%
# Geometry from the ``[derived]`` table
# -------------------------------------
# The model file computes the note's derived table (eqs. 73-79) from the
# geometry: the wire length, the angle of the wires to the vertical and the
# tension they carry.
import numpy as np

import e2esus
from e2esus.plot import bode_plot, mark_modes

model = e2esus.load_model("los_mirror")
for name, value in model.derived().items():
    print(f"{name:15s} {value:.6g}")

# %%
# Outputs are the mirror's centre of mass ``mirror.x|y|z`` (m) and its
# rotations ``mirror.roll|pitch|yaw`` (rad); inputs the two suspension
# points' displacements (m) and four control forces (N) on the back face.
# The ``[drives]`` table names combinations of inputs.
print("outputs:", model.outputs)
print("inputs: ", model.inputs)
print("drives: ", model.drives)

# %%
# The modes
# ---------
# Six rigid-body modes, each dominated by one degree of freedom, then the
# violin modes of the two wires (four near each ``n a/(2 l)``: two
# polarisations of two wires).  ``gamma_over_rho = 0``: the model is
# undamped and the mode finder counts the eigenvalues of ``-T(i w)/w^2``.
modes = model.modes(0.1, 1000.0)
print(modes.format())

# %%
# The response to a common drive
# ------------------------------
# The drive ``common_x`` moves both suspension points along x together (the
# note's Fig. 23).  By symmetry it moves only x and pitch: the Bode plot
# draws those and lists the outputs that are zero to rounding in a note
# under the axes.  The numpy backend evaluates the 3-D model without
# compiling anything (the compiled backend's first build of this model takes
# about half a minute).
f = np.geomspace(0.1, 1000.0, 2000)
common = model.drive_sweep(f, "common_x", backend="numpy", grid="resonances")
plot = bode_plot(common, title="los_mirror: drive common_x (susp1.x + susp2.x)")
for ax in plot.magnitude_axes:
    mark_modes(ax, modes)
print("zero to rounding:", [o for o, _ in plot.zero])

# %%
# Driving the two points unequally (``x_1_minus_2``: ``susp1.x - 2 susp2.x``,
# Fig. 26) also turns the mirror in yaw.
unequal = model.drive_sweep(f, "x_1_minus_2", outputs=["mirror.x", "mirror.pitch", "mirror.yaw"],
                            backend="numpy", grid="resonances")
bode_plot(unequal, title="los_mirror: drive x_1_minus_2 (susp1.x - 2 susp2.x)")

# %%
# Point-by-point symmetry checks
# ------------------------------
# At 1 Hz, the common drive moves the centre of mass along x and pitches the
# mirror; the other four outputs vanish to rounding:
k = np.argmin(abs(common.f - 1.0))
for o in common.outputs:
    print(f"{o:13s} {abs(common[o, 'common_x'][k]):.3e} {common.unit(o, 'common_x')}")
