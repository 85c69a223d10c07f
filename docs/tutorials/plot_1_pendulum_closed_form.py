"""
A single pendulum: closed form to Bode plot
===========================================

The shipped model ``simple_pendulum`` is the note's section II A: a 223 kg
bob on a 1 m steel wire whose top is driven in displacement.  For a system
this small e2esus gives the transfer function in closed form (sympy), with
the wire's violin modes in it.  We look at the expression, evaluate it on a
frequency grid, check it against the numeric evaluator and draw its Bode
plot.
"""

# %%
# The model and its channels
# --------------------------
# :func:`e2esus.load_model` takes a path or the name of a shipped model.
# Inputs are the suspension point's displacement ``top.x`` (m) and the force
# on the bob ``force1.x`` (N); the output is the bob's displacement.
import numpy as np
import sympy as sp

import e2esus
from e2esus.plot import bode_plot

model = e2esus.load_model("simple_pendulum")
print("inputs: ", model.inputs)
print("outputs:", model.outputs)
print("parameters:", model.parameter_values)

# %%
# The closed form
# ---------------
# ``symbolic=True`` keeps the parameters as sympy Symbols named as in the
# model file; the Laplace variable ``s`` is in rad/s.
H = model.transfer_function("mass1.x", "top.x", symbolic=True)
H

# %%
# It is the note's eq. (21).  With the wire's tension ``T = m g`` (the weight
# below it), its linear density ``rho = pi r^2 rho_wire`` and
# ``s'^2 = s (s + gamma/rho) rho / T`` (the wire's wave number), the
# expression is ``T s' / (T s' cosh(s' l) + m s^2 sinh(s' l))``.  We check
# that identity symbolically:
s = sp.Symbol("s")
sym = {str(x): x for x in H.free_symbols}
m, l, g = sym["mass"], sym["length"], sym["g"]
gamma, r, rho_wire = sym["gamma_over_rho"], sym["wire_radius"], sym["wire_density"]
T = m * g
rho = sp.pi * r**2 * rho_wire
sp_ = sp.sqrt(s * (s + gamma) * rho / T)
eq21 = T * sp_ / (T * sp_ * sp.cosh(sp_ * l) + m * s**2 * sp.sinh(sp_ * l))
print("H - eq. (21) at random parameter values:",
      complex(sp.N((H - eq21).subs({m: 3.1, l: 0.7, g: 9.8, gamma: 0.3, r: 1e-3, rho_wire: 7e3, s: 2 + 5j}))))

# %%
# At low frequency ``sinh(s'l)/(T s') -> l/T`` and the response tends to the
# rigid pendulum's ``1 / (1 + s^2 l/g)``: a resonance at
# ``sqrt(g/l)/(2 pi)``.  The wire's violin modes come in where
# ``s' l = i n pi``, at about ``n a/(2 l)`` with ``a = sqrt(T/rho)``.
values = model.parameter_values
f_pendulum = np.sqrt(values["g"] / values["length"]) / (2 * np.pi)
a = np.sqrt(values["mass"] * values["g"] / (np.pi * values["wire_radius"] ** 2 * values["wire_density"]))
print(f"pendulum: {f_pendulum:.4f} Hz; first violin mode near {a / (2 * values['length']):.1f} Hz")
print(model.modes(0.1, 200.0).format())

# %%
# From the closed form to numbers
# -------------------------------
# ``sympy.lambdify`` turns the expression (numbers substituted) into a numpy
# function of ``s``; on the imaginary axis ``s = 2 pi i f``.
H_num = model.transfer_function("mass1.x", "top.x")      # the model's values substituted
h_closed = sp.lambdify(s, H_num, modules="numpy")

f = np.geomspace(0.1, 1000.0, 4000)                      # Hz
h = h_closed(2j * np.pi * f)

# The numeric evaluator of the assembled T R = A X gives the same numbers
# (the numpy backend needs no compilation).
h_ref = model.frequency_response(f, outputs=["mass1.x"], inputs=["top.x"], backend="numpy")[:, 0, 0]
rel = np.abs(h - h_ref) / np.abs(h_ref)
k = int(np.argmax(rel))
print(f"relative difference: median {np.median(rel):.1e}, largest {rel[k]:.1e} at {f[k]:.2f} Hz")

# %%
# The two agree to rounding; the largest difference sits on a sharp violin
# resonance, where any evaluation's rounding is amplified by the peak.

# %%
# The Bode plot
# -------------
# Plots take a :class:`~e2esus.response.FrequencyResponse` (they never
# recompute).  We wrap the closed form's values in one; ``model.sweep``
# returns the same kind of object from the numeric evaluators.
resp = e2esus.FrequencyResponse(f=f, H=h[:, None, None], outputs=["mass1.x"], inputs=["top.x"],
                                output_units=["m"], input_units=["m"], model=model.name)
plot = bode_plot(resp, title="simple_pendulum: closed form, top.x -> mass1.x")
for ax in plot.magnitude_axes:
    ax.axvline(f_pendulum, color="0.5", ls=":", lw=0.8)

# %%
# The damping ``gamma_over_rho = 1/s`` makes the violin peaks low.  A
# parameter change needs no rebuild: ``params=`` (or
# :meth:`~e2esus.model.Model.with_params`) sets new values, here a
# hundred times less damping.  ``grid="resonances"`` adds points around
# each resonance so that the sharp peaks are resolved.
light = model.sweep(f, inputs=["top.x"], backend="numpy", params={"gamma_over_rho": 0.01}, grid="resonances")
bode_plot(light, title="simple_pendulum, gamma/rho = 0.01 1/s")
