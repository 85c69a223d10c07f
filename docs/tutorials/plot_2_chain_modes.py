"""
A chain and its modes
=====================

``aligo_quad`` is the longitudinal chain of the Advanced LIGO quadruple
suspension: four masses (top mass, upper intermediate mass, penultimate
mass, test mass) on steel wires and silica fibres with bending stiffness
and loss angles.  We find its resonances with the mode finder, look at the
mode shapes, and mark the modes on the isolation from the suspension point
to the test mass.
"""

# %%
# The model
# ---------
import matplotlib.pyplot as plt
import numpy as np

import e2esus
from e2esus.plot import bode_plot, mark_modes

model = e2esus.load_model("aligo_quad")
print(model.description)
print("inputs: ", model.inputs)
print("outputs:", model.outputs)

# %%
# Every element reports what it resolved.  For each stage's wires: how many
# hang in parallel, the tension of each (the weight hanging below shared
# between them, N) and the estimate ``a/(2 l)`` of the first violin mode.
for name, data in model.element_data().items():
    if "tension" in data:
        print(f"{name:6s} {data['count']} wires, {data['tension']:7.2f} N each, "
              f"first violin mode near {data['violin_estimate_hz'][0]:6.1f} Hz")

# %%
# The modes
# ---------
# :meth:`~e2esus.model.Model.modes` finds the zeros of ``det T(s)`` in a band:
# the four pendulum modes of the chain and, above, the wires' violin modes.
# The losses make every mode damped, so each has a Q.
modes = model.modes(0.3, 500.0)
print(modes.format())

# %%
# Each :class:`~e2esus.analysis.modes.Mode` carries its frequency (Hz), Q,
# label and shape: the complex amplitudes of the outputs, normalised to the
# largest.  The four pendulum modes are the chain's normal modes: in the
# lowest all masses move together; in the highest neighbours move against
# each other.
stages = model.outputs
fig, axes = plt.subplots(1, 4, figsize=(10, 3), sharey=True, constrained_layout=True)
for ax, mode in zip(axes, modes[:4]):
    amp = np.array([mode.shape[o].real for o in stages])
    ax.barh(range(len(stages)), amp, color="C0")
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_title(f"{mode.frequency:.3f} Hz")
    ax.set_xlim(-1.1, 1.1)
axes[0].set_yticks(range(len(stages)), [s.split(".")[0] for s in stages])
axes[0].invert_yaxis()
fig.suptitle("aligo_quad: shapes of the pendulum modes (x of each stage)")

# %%
# Isolation with the modes marked
# -------------------------------
# The response from the suspension point to the test mass falls as
# ``f^-8`` above the pendulum modes.  ``grid="resonances"`` adds points
# around every resonance (found by the same mode finder) so the peaks of Q
# around 1e6 are resolved.  The numpy backend needs no compilation; the
# default ``backend="compiled"`` gives the same numbers faster once compiled.
f = np.geomspace(0.1, 500.0, 2000)
resp = model.sweep(f, outputs=["test_mass.x"], inputs=["top.x"], backend="numpy", grid="resonances")
plot = bode_plot(resp, title="aligo_quad: top.x -> test_mass.x")
mark_modes(plot.magnitude_axes[0], modes)
print(f"{resp.f.size} frequencies ({int(resp.added.sum())} added around resonances)")
print(f"|H| at 10 Hz: {abs(resp.H[np.argmin(abs(resp.f - 10)), 0, 0]):.2e} m/m")
