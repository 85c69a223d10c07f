"""
A damping loop: open-loop gain and closed-loop response
=======================================================

``double_pendulum_damped`` extends the note's double pendulum with one
feedback loop: a sensor reads the upper mass relative to the suspension
point, a force actuator pushes on the upper mass, and the filter is a
velocity damper rolled off above 30 Hz.  The loop closes inside the
assembly (its filter is a polynomial row of the same sparse system), so
responses, the mode finder and the compiled evaluators all see the closed
loop.  The design of the six loops of the 3-D quad is in :doc:`/control`.
"""

# %%
# The model file
# --------------
# The file adds three tables to ``double_pendulum`` (``[model] extends``)::
#
#     [sensors]
#     top_x = { "mass1.x" = 1, "top.x" = -1 }     # m: relative sensing is a difference
#     [actuators]
#     top_x = { "force1.x" = 1 }                   # N
#     [[loops]]
#     name = "damp"
#     sensor = "top_x"
#     actuator = "top_x"
#     zeros = [0]                                  # Hz; 0 is s/(2 pi)
#     poles = [30, 30]                             # two real poles at 30 Hz
#     gain = -1000.0                               # |K| at norm_hz, N/m; u = K y: negative damps
#     norm_hz = 1.0
import numpy as np

import e2esus
from e2esus.analysis.loops import filter_response, loop_reports, margins_text, stability
from e2esus.plot import closed_open_plot, loop_gain_plot

model = e2esus.load_model("double_pendulum_damped")
print("inputs: ", model.inputs)
print("outputs:", model.outputs)

# %%
# The loop adds the outputs ``sensor.top_x`` (the measured signal) and
# ``actuator.top_x`` (the force it applies) and the inputs
# ``sensor_noise.top_x`` and ``actuator_noise.top_x``.  Every number of the
# filter is a model parameter, so a gain change never rebuilds anything:
print({k: v for k, v in model.parameter_values.items() if k.startswith("damp_")})
K = filter_response(model, "damp", np.array([0.1, 1.0, 10.0, 100.0]))
print("|K| at 0.1, 1, 10, 100 Hz [N/m]:", np.round(abs(K), 2))

# %%
# The open-loop gain and its margins
# ----------------------------------
# The loop sees the plant ``P = sensor.top_x / actuator_noise.top_x`` with
# itself open; its open-loop gain is ``G = -K P`` (so the sensitivity is
# ``1/(1 + G)``).  A velocity damper on the two pendulum modes crosses unity
# gain on either side of the resonances it damps, with ``arg G`` near +-90
# degrees: phase margins near 90 degrees.
reports = loop_reports(model, fmin=0.01, fmax=100.0)
print(margins_text(reports))
loop_gain_plot(reports, title="double_pendulum_damped: open-loop gain of loop damp")

# %%
# The closed loop
# ---------------
# ``model.open_loop_params()`` gives the parameter values with every loop's
# gain set to zero: the same evaluator then computes the open loop.  The
# closed loop flattens the two pendulum resonances of the isolation from
# the suspension point to the lower mass.  (``model.plant`` is the bare
# mechanics as a model of its own.)
f = np.geomspace(0.05, 50.0, 3000)
pairs = [("mass2.x", "top.x")]
closed = model.sweep(f, outputs=["mass2.x"], inputs=["top.x"], backend="numpy")
opened = model.sweep(f, outputs=["mass2.x"], inputs=["top.x"], backend="numpy", params=model.open_loop_params())
closed_open_plot(closed, opened, pairs=pairs, title="double_pendulum_damped: top.x -> mass2.x")

# %%
# The mode finder follows every mode as the losses and then the gains
# switch on: the closed-loop table gives each mode's frequency and Q beside
# the open-loop ones, and the loop's own poles (its roll-off) appear as
# modes too.
modes = model.modes(0.05, 50.0)
print(modes.format())
ok, growing = stability(modes)
print("every closed-loop pole damped:", ok)

# %%
# A gain scan evaluates the same function with new parameter values: the
# peak of the isolation at the lower pendulum mode (open-loop Q 4e4) falls as
# the gain rises.
band = np.linspace(0.3, 0.42, 1201)
for gain in (-100.0, -300.0, -1000.0, -3000.0):
    h = model.frequency_response(band, outputs=["mass2.x"], inputs=["top.x"], backend="numpy",
                                 params={"damp_gain": gain})[:, 0, 0]
    print(f"damp_gain = {gain:7.0f} N/m: peak |H| = {abs(h).max():9.2f} at {band[abs(h).argmax()]:.4f} Hz")
