"""Named drives: weighted combinations of a model's inputs, and the responses to them.

A drive ``{input: weight}`` (the model file's ``[drives]`` table) moves
every listed input with its weight at once; a weight is a number or an
expression of the parameters, evaluated with the values of each call
(:func:`drive_weight`).  A model with ``ground_reference`` also gets the six
drives that move every structure point together as one rigid body
(:func:`ground_drives`).  :func:`drive_response` and :func:`drive_sweep` are
:meth:`Model.drive_response <e2esus.model.Model.drive_response>` and
:meth:`Model.drive_sweep <e2esus.model.Model.drive_sweep>`, through the
model's public methods.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .errors import ChannelError, ModelError
from .evaluation import channel_indices, frequency_grid
from .response import FrequencyResponse

__all__ = ["GROUND_DRIVES", "ground_drives", "drive_unit", "weight_substitution", "drive_weight", "drive_response",
           "drive_sweep"]

#: the structure drives made by :func:`ground_drives` (units m for the first three, rad for the rest)
GROUND_DRIVES = ("ground_x", "ground_y", "ground_z", "ground_roll", "ground_pitch", "ground_yaw")


def ground_drives(elements, ground_reference, drives, source="<model>"):
    r"""Drives that move every structure point together as one rigid body.

    Every input that displaces a point ``p`` of the structure along a
    unit vector ``e`` (:meth:`~e2esus.elements.base.Element.rigid_motion_inputs`,
    the displacement sources) takes the weight ``e . t`` for a
    translation ``t`` (``ground_x|y|z``, m) and ``e . (a x (p - p_0))``
    for a small rotation about the GRF axis ``a`` through the reference
    point ``p_0`` (``ground_roll|pitch|yaw``, rad; right-handed about
    the GRF ``x, y, z``, ``z`` down).  Weights that depend on
    parameters are evaluated with the model's values at every call.

    Parameters
    ----------
    elements : list of Element
        The resolved elements.
    ground_reference : list of sympy expression
        ``p_0`` (m).
    drives : dict
        The model's drives (a name of :data:`GROUND_DRIVES` among them is an error).
    source : str
        Model file for messages.

    Returns
    -------
    (dict, dict)
        ``{name: {input: weight}}`` and ``{name: unit}`` of the six drives.

    Raises
    ------
    ModelError
        No displacement source with a position, or a drive already named like one of these.
    """
    points = {}
    for el in elements:
        points.update(el.rigid_motion_inputs())
    if not points:
        raise ModelError(source, "model.ground_reference",
                         "the model has no displacement sources with positions to move")
    p0 = sp.Matrix(ground_reference)
    axes = [sp.Matrix(a) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    combos, units = {}, {}
    for k, name in enumerate(GROUND_DRIVES):
        if name in drives:
            raise ModelError(source, f"drives.{name}", "is made by model.ground_reference; choose another name")
        combo = {}
        for ch, (pos, e) in points.items():
            e = sp.Matrix(e)
            if pos is None:     # a frame's rotation about e (rad): turned by the structure's rotation alone
                w = 0 if k < 3 else axes[k - 3].dot(e)
            else:
                w = axes[k].dot(e) if k < 3 else e.dot(axes[k - 3].cross(sp.Matrix(pos) - p0))
            w = sp.nsimplify(w) if not sp.sympify(w).free_symbols else w
            if w != 0:
                combo[ch] = w
        combos[name] = combo
        units[name] = "m" if k < 3 else "rad"
    return combos, units


def drive_unit(name, drives, units, mech, source="<model>"):
    """Unit of a drive's amplitude: that of its inputs, or ``"mixed"``.

    Parameters
    ----------
    name : str
        Drive name.
    drives : dict
        ``{name: {input: weight}}``.
    units : dict
        Units fixed by the drive's making (:func:`ground_drives`), which win.
    mech : Assembly
        The mechanical assembly (its inputs and their units).
    source : str
        Model file for messages.

    Returns
    -------
    str

    Raises
    ------
    ModelError
        An input of the drive is not an input channel (``structure.*`` entries aside).
    """
    if name in units:
        return units[name]
    known = dict(zip(mech.inputs, mech.input_units))
    for ch in drives[name]:
        if ch not in known and not ch.startswith("structure."):
            raise ModelError(source, f"drives.{name}.{ch}", f"unknown input channel (known: {', '.join(mech.inputs)})")
    u = {known[ch] for ch in drives[name] if not ch.startswith("structure.")}
    return u.pop() if len(u) == 1 else "mixed"


def weight_substitution(symbols, values, table):
    """``{Symbol: sympy.Float}`` that evaluates a drive weight.

    Parameters
    ----------
    symbols : dict
        Parameter name -> Symbol.
    values : dict
        ``{name: value}`` of the parameters (SI units).
    table : dict
        ``{name: value}`` of the derived quantities (symbols ``real=True`` of those names).

    Returns
    -------
    dict
    """
    sub = {symbols[k]: sp.Float(v) for k, v in values.items()}
    sub.update({sp.Symbol(k, real=True): sp.Float(v) for k, v in table.items()})
    return sub


def drive_weight(w, substitution):
    """A drive weight as a float.

    Parameters
    ----------
    w : number, str or sympy expression
        The weight (dimensionless, or m/rad for a structure rotation).
    substitution : callable
        ``substitution() -> {Symbol: value}`` (:func:`weight_substitution`), called only for a weight
        with free symbols.

    Returns
    -------
    float
    """
    if isinstance(w, (int, float)):
        return float(w)
    w = sp.sympify(w)
    if not w.free_symbols:
        return float(w)
    return float(w.xreplace(substitution()))


def drive_response(model, f, drives, outputs=None, backend="compiled", params=None, threads=1):
    """Response to named drives (:meth:`Model.drive_response <e2esus.model.Model.drive_response>`).

    Parameters
    ----------
    model : Model
        The model (its public methods only).
    f : array_like
        Frequencies in Hz.
    drives : str or list of str
        Drive names.
    outputs : list of str, optional
        Output channels (default all).
    backend : {"compiled", "casadi", "numpy"}
        As for :meth:`~e2esus.model.Model.frequency_response`.
    params : dict, optional
        Parameter overrides ``{name: value}`` (SI units).
    threads : int
        Worker threads of the compiled backends.

    Returns
    -------
    ndarray
        Complex, ``(len(f), n_outputs)`` for one drive name, ``(len(f), n_outputs, n_drives)`` for a list.
    """
    single = isinstance(drives, str)
    names = [drives] if single else list(drives)
    for d in names:
        if d not in model.drives:
            raise ChannelError(model.source, "drives",
                               f"unknown drive {d!r} (known: {', '.join(model.drives) or 'none'})")
    used = sorted({ch for d in names for ch in model.drives[d]}, key=model.inputs.index)
    H = model.frequency_response(f, outputs, used, backend=backend, params=params, threads=threads)
    Wm = np.zeros((len(used), len(names)))
    for k, d in enumerate(names):
        for ch, w in model.drives[d].items():
            Wm[used.index(ch), k] = model.drive_weight(w, params)
    out = H @ Wm
    return out[:, :, 0] if single else out


def drive_sweep(model, f, drives, outputs=None, backend="compiled", params=None, threads=1, grid="exact"):
    """:func:`drive_response` as a :class:`~e2esus.response.FrequencyResponse` whose inputs are the drives.

    Parameters
    ----------
    model : Model
        The model.
    f : array_like
        Frequencies, Hz.
    drives : str or list of str
        Drive names.
    outputs : list of str, optional
        Output channels (default all).
    backend : {"compiled", "casadi", "numpy"}
        As for :meth:`~e2esus.model.Model.frequency_response`.
    params : dict, optional
        Parameter overrides ``{name: value}`` (SI units).
    threads : int
        Worker threads of the compiled backends.
    grid : {"exact", "resonances"}
        As for :meth:`~e2esus.model.Model.sweep` (:func:`~e2esus.evaluation.frequency_grid`).

    Returns
    -------
    FrequencyResponse
    """
    names = [drives] if isinstance(drives, str) else list(drives)
    f, added = frequency_grid(model, f, grid, params)
    H = model.drive_response(f, names, outputs, backend=backend, params=params, threads=threads)
    outs = [model.outputs[i] for i in channel_indices(outputs, "output", model.outputs, model.source)]
    asm = model.assembly
    units = [model.drive_unit(d) for d in names]
    return FrequencyResponse(
        f=np.asarray(f, dtype=float), H=H, outputs=outs, inputs=names,
        output_units=[asm.output_units[asm.outputs.index(o)] for o in outs],
        input_units=units, parameters=model.parameter_values_for(params), model=model.name, added=added,
    )
