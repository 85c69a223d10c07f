"""Model files (TOML): loading and validation.

The format is documented in the README ("Model files").  Every problem is
reported as a :class:`~e2esus.errors.ModelError` naming the file, the key
and the offending value.
"""

from __future__ import annotations

import math
import os
import re
import tomllib

import sympy as sp

from .elements.mass import PointMass
from .elements.measured import MeasuredElement
from .elements.rigid_body import RigidBody, cylinder_inertia
from .elements.wire3d import Wire3D
from .frames import kardan
from .elements.sources import DisplacementSource
from .elements.wire import Wire
from .errors import ModelError, ParameterError

__all__ = ["load_model", "ELEMENT_TYPES"]

_EXPR_OK = re.compile(r"^[A-Za-z0-9_+\-*/(). \t]*$")
_FUNCS = {"pi": sp.pi, "sqrt": sp.sqrt, "cos": sp.cos, "sin": sp.sin, "tan": sp.tan,
          "acos": sp.acos, "asin": sp.asin, "atan": sp.atan, "exp": sp.exp}

#: element type -> (required keys, optional keys)
ELEMENT_TYPES = {
    "mass": ({"mass"}, {"force", "position"}),
    "wire": ({"length"}, {"radius", "diameter", "density", "linear_density", "gamma_over_rho", "tension", "count", "modes",
              "transverse", "ends", "youngs_modulus", "second_moment", "loss_angle"}),
    "displacement": (set(), {"position"}),
    "wire3d": (set(), {"radius", "diameter", "density", "linear_density", "youngs_modulus", "axial_stiffness",
                       "gamma_over_rho", "gamma_over_rho_x", "gamma_over_rho_y", "gamma_over_rho_z", "tension"}),
    "rigid_body": ({"mass", "position", "points"}, {"inertia", "radius", "length", "forces", "orientation"}),
    "measured": ({"file", "ports"}, {"mass"}),
}

_TOP_KEYS = {"model", "parameters", "derived", "elements", "drives"}
_MODEL_KEYS = {"name", "description", "connect", "outputs", "gravity"}


class _Ctx:
    def __init__(self, source, symbols):
        self.source = source
        self.symbols = symbols
        self.constraints = []

    def err(self, key, msg):
        return ModelError(self.source, key, msg)

    def expr(self, key, value, what, rel=">0"):
        """Parse a numeric or string value into a sympy expression and record its constraint."""
        if isinstance(value, bool):
            raise self.err(key, f"{what} must be a number or an expression of parameters, got {value!r}")
        if isinstance(value, (int, float)):
            if not math.isfinite(value):
                raise self.err(key, f"{what} must be finite, got {value!r}")
            e = sp.Float(value) if isinstance(value, float) else sp.Integer(value)
        elif isinstance(value, str):
            text = value.strip()
            if not text or not _EXPR_OK.match(text) or "__" in text:
                raise self.err(key, f"{what}: cannot read {value!r} as an expression of parameters")
            try:
                e = sp.sympify(text, locals={**_FUNCS, **self.symbols})
            except (sp.SympifyError, SyntaxError, TypeError, ValueError, AttributeError):
                raise self.err(key, f"{what}: cannot read {value!r} as an expression of parameters") from None
            if not isinstance(e, sp.Expr):
                raise self.err(key, f"{what}: {value!r} is not a numeric expression")
            unknown = sorted(str(x) for x in e.free_symbols if str(x) not in self.symbols)
            if unknown:
                raise ParameterError(self.source, key, f"unknown parameter {', '.join(repr(u) for u in unknown)} "
                                     f"in {value!r} (declared: {', '.join(self.symbols) or 'none'})")
        else:
            raise self.err(key, f"{what} must be a number or an expression of parameters, got {value!r}")
        if rel:
            ckey = f"parameters.{e}" if isinstance(e, sp.Symbol) else key
            self.constraints.append((ckey, what, e, rel))
        return e


def _read(path):
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ModelError(path, "file", "no such file") from None
    except IsADirectoryError:
        raise ModelError(path, "file", "is a directory, not a model file") from None
    except OSError as exc:
        raise ModelError(path, "file", f"cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ModelError(path, "file", "not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(path, "toml", f"invalid TOML: {exc}") from None


def _parameters(path, data):
    params = data.get("parameters", {})
    if not isinstance(params, dict):
        raise ModelError(path, "parameters", "must be a table of name = number")
    values = {}
    for k, v in params.items():
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", k):
            raise ParameterError(path, f"parameters.{k}", "parameter names must be identifiers")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(path, f"parameters.{k}", f"value {v!r} is not a number")
        if not math.isfinite(v):
            raise ParameterError(path, f"parameters.{k}", f"value {v!r} is not finite")
        values[k] = float(v)
    return values


def _assumptions(data, path, values):
    """Sign assumptions for the parameter Symbols, from how the elements use them.

    A parameter used directly as a mass, length, radius, density or tension is
    declared positive, one used directly as a damping rate non-negative; the
    value checks enforce the same, so the assumptions are never false and they
    let sympy keep closed forms tidy (``sqrt(m g)`` rather than ``Abs``).
    """
    out = {}
    for raw in data.get("elements", []) if isinstance(data.get("elements"), list) else []:
        if not isinstance(raw, dict):
            continue
        for k, v in raw.items():
            if isinstance(v, str) and v.strip() in values:
                if k in ("mass", "length", "radius", "diameter", "density", "linear_density", "tension",
                         "youngs_modulus", "second_moment"):
                    out.setdefault(v.strip(), {"positive": True})
                elif k in ("gamma_over_rho", "loss_angle"):
                    out.setdefault(v.strip(), {"nonnegative": True})
    model = data.get("model", {})
    g = model.get("gravity", "g") if isinstance(model, dict) else "g"
    if isinstance(g, str) and g in values:
        out[g] = {"positive": True}
    # a parameter used both as positive and non-negative is positive
    return out


_STIFF_KEYS = ("ends", "youngs_modulus", "second_moment", "loss_angle")


def _string_only(ctx, key, raw):
    """Check that an ideal-string wire carries none of the stiff-wire keys."""
    for k in _STIFF_KEYS:
        if k in raw:
            raise ctx.err(f"{key}.{k}", f'{k} needs transverse = "stiff" (the ideal string has no bending stiffness)')


def _stiff_wire(ctx, key, name, raw, length, rho, gr, tension, count, radius):
    """A :class:`~e2esus.elements.stiff_wire.StiffWire` from a ``transverse = "stiff"`` wire table."""
    from .elements.stiff_wire import END_CONDITIONS, StiffWire

    model = raw.get("transverse")
    if model != "stiff":
        raise ctx.err(f"{key}.transverse", f'transverse must be "string" or "stiff", got {model!r}')
    if "modes" in raw:
        raise ctx.err(f"{key}.modes", 'modes (truncated modal wire) is available for transverse = "string" only')
    ends = raw.get("ends", "clamped")
    if ends not in END_CONDITIONS:
        raise ctx.err(f"{key}.ends", f"ends must be one of {', '.join(repr(e) for e in END_CONDITIONS)}, got {ends!r}")
    if "youngs_modulus" not in raw:
        raise ctx.err(f"{key}.youngs_modulus", 'missing required key for transverse = "stiff" (Pa)')
    E = ctx.expr(f"{key}.youngs_modulus", raw["youngs_modulus"], f"Young's modulus of {name!r}")
    if "second_moment" in raw:
        inertia = ctx.expr(f"{key}.second_moment", raw["second_moment"], f"second moment of area of {name!r}")
    elif radius is not None:
        inertia = sp.pi * radius**4 / 4
    else:
        raise ctx.err(f"{key}.second_moment",
                      "give second_moment (m^4) or radius/diameter for the bending stiffness of a stiff wire")
    phi = ctx.expr(f"{key}.loss_angle", raw.get("loss_angle", 0), f"loss angle of {name!r}", rel=">=0")
    return StiffWire(name, length, rho, E, inertia, loss_angle=phi, gamma_over_rho=gr, tension=tension,
                     count=count, ends=ends)


_XYZ = ("x", "y", "z")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _derived(path, data, ctx):
    """The ``[derived]`` table: named expressions of the parameters, in order."""
    raw = data.get("derived", {})
    if not isinstance(raw, dict):
        raise ModelError(path, "derived", "must be a table of name = expression")
    out = {}
    for k, v in raw.items():
        if not _IDENT.match(k):
            raise ModelError(path, f"derived.{k}", "derived names must be identifiers")
        if k in ctx.symbols:
            raise ModelError(path, f"derived.{k}", "already a parameter (or an earlier derived name)")
        out[k] = ctx.expr(f"derived.{k}", v, f"derived quantity {k!r}", rel=None)
        ctx.symbols[k] = sp.Symbol(k, real=True)
    return out


def _vector(ctx, key, value, what):
    if not (isinstance(value, list) and len(value) == 3):
        raise ctx.err(key, f"{what} must be a list of three numbers or expressions [x, y, z] (m), got {value!r}")
    return [ctx.expr(f"{key}[{i}]", v, f"{what} ({'xyz'[i]})", rel=None) for i, v in enumerate(value)]


def _points(ctx, key, value, what):
    if not isinstance(value, dict) or not value:
        raise ctx.err(key, f"{what} must be a table of name = [x, y, z] (m, body frame), got {value!r}")
    out = {}
    for k, v in value.items():
        if not _IDENT.match(k):
            raise ctx.err(f"{key}.{k}", f"point names must be identifiers, got {k!r}")
        out[k] = _vector(ctx, f"{key}.{k}", v, f"{what} {k!r}")
    return out


def _wire3d(ctx, name, raw):
    key = f"elements.{name}"
    if "linear_density" in raw:
        if "density" in raw:
            raise ctx.err(f"{key}.linear_density", "give either linear_density or density (with radius or diameter)")
        rho = ctx.expr(f"{key}.linear_density", raw["linear_density"], f"linear density of {name!r}")
    elif "density" not in raw:
        raise ctx.err(f"{key}.density", "missing: give density (kg/m^3) with radius or diameter, or linear_density (kg/m)")
    if ("radius" in raw) and ("diameter" in raw):
        raise ctx.err(f"{key}.radius", "give radius or diameter, not both")
    area = None
    if "radius" in raw:
        area = sp.pi * ctx.expr(f"{key}.radius", raw["radius"], f"radius of {name!r}") ** 2
    elif "diameter" in raw:
        area = sp.pi * (ctx.expr(f"{key}.diameter", raw["diameter"], f"diameter of {name!r}") / 2) ** 2
    if "linear_density" not in raw:
        if area is None:
            raise ctx.err(f"{key}.radius", "give radius or diameter with density")
        rho = area * ctx.expr(f"{key}.density", raw["density"], f"density of {name!r}")
    if ("youngs_modulus" in raw) == ("axial_stiffness" in raw):
        raise ctx.err(f"{key}.axial_stiffness", "give exactly one of axial_stiffness (E*A, N) or youngs_modulus (Pa)")
    if "axial_stiffness" in raw:
        Y = ctx.expr(f"{key}.axial_stiffness", raw["axial_stiffness"], f"axial stiffness of {name!r}")
    else:
        if area is None:
            raise ctx.err(f"{key}.youngs_modulus", "youngs_modulus needs the wire's radius or diameter")
        Y = area * ctx.expr(f"{key}.youngs_modulus", raw["youngs_modulus"], f"Young's modulus of {name!r}")
    g0 = raw.get("gamma_over_rho", 0)
    gammas = [ctx.expr(f"{key}.gamma_over_rho_{c}", raw.get(f"gamma_over_rho_{c}", g0),
                       f"gamma_over_rho_{c} of {name!r}", rel=">=0") for c in "xyz"]
    tension = None
    if "tension" in raw:
        tension = ctx.expr(f"{key}.tension", raw["tension"], f"tension of {name!r}")
    return Wire3D(name, rho, Y, gammas, tension=tension)


def _rigid_body(ctx, name, raw):
    key = f"elements.{name}"
    mass = ctx.expr(f"{key}.mass", raw["mass"], f"mass of {name!r}")
    if "inertia" in raw:
        if "radius" in raw or "length" in raw:
            raise ctx.err(f"{key}.inertia", "give either inertia or a cylinder's radius and length")
        val = raw["inertia"]
        if not (isinstance(val, list) and len(val) == 3):
            raise ctx.err(f"{key}.inertia", f"must be the three principal moments [I1, I2, I3] (kg m^2), got {val!r}")
        inertia = [ctx.expr(f"{key}.inertia[{i}]", v, f"principal moment {i + 1} of {name!r}") for i, v in enumerate(val)]
    else:
        if "radius" not in raw or "length" not in raw:
            raise ctx.err(f"{key}.inertia", "give inertia = [I1, I2, I3] or a cylinder's radius and length")
        r = ctx.expr(f"{key}.radius", raw["radius"], f"radius of {name!r}")
        L = ctx.expr(f"{key}.length", raw["length"], f"length of {name!r}")
        inertia = list(cylinder_inertia(mass, r, L))
    pos = _vector(ctx, f"{key}.position", raw["position"], f"position of {name!r}")
    points = _points(ctx, f"{key}.points", raw["points"], "attachment point")
    forces = _points(ctx, f"{key}.forces", raw["forces"], "force point") if "forces" in raw else {}
    for f in forces:
        if f in points:
            raise ctx.err(f"{key}.forces.{f}", "a force point cannot have an attachment point's name")
    rotation = None
    if "orientation" in raw:
        ang = _vector(ctx, f"{key}.orientation", raw["orientation"], f"orientation [roll, pitch, yaw] (rad) of {name!r}")
        rotation = kardan(*ang)
    return RigidBody(name, mass, inertia, pos, points, forces=forces, rotation=rotation)


def build_from_dict(data, source="<model>", params=None):
    """Build a :class:`~e2esus.model.Model` from a parsed model-file dictionary.

    Parameters
    ----------
    data : dict
        The parsed TOML document.
    source : str
        Name used in error messages.
    params : dict, optional
        Parameter overrides ``{name: value}`` (SI units).

    Returns
    -------
    Model
    """
    from .model import Model

    path = source
    if not isinstance(data, dict):
        raise ModelError(path, "file", "not a TOML table")
    for k in data:
        if k not in _TOP_KEYS:
            raise ModelError(path, k, f"unknown top-level key (known: {', '.join(sorted(_TOP_KEYS))})")
    model = data.get("model", {})
    if not isinstance(model, dict):
        raise ModelError(path, "model", "must be a table")
    for k in model:
        if k not in _MODEL_KEYS:
            raise ModelError(path, f"model.{k}", f"unknown key (known: {', '.join(sorted(_MODEL_KEYS))})")
    values = _parameters(path, data)
    assumptions = _assumptions(data, path, values)
    symbols = {k: sp.Symbol(k, **assumptions.get(k, {"real": True})) for k in values}
    ctx = _Ctx(path, dict(symbols))
    derived = _derived(path, data, ctx)

    elements_raw = data.get("elements", [])
    if not isinstance(elements_raw, list) or not elements_raw:
        raise ModelError(path, "elements", "the model has no elements ([[elements]] tables)")
    elements, names = [], set()
    for idx, raw in enumerate(elements_raw):
        if not isinstance(raw, dict):
            raise ModelError(path, f"elements[{idx}]", "must be a table")
        name = raw.get("name")
        if not isinstance(name, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise ModelError(path, f"elements[{idx}].name", f"missing or invalid element name {name!r}")
        if name in names:
            raise ModelError(path, f"elements[{idx}].name", f"duplicate element name {name!r}")
        names.add(name)
        etype = raw.get("type")
        if etype not in ELEMENT_TYPES:
            raise ModelError(path, f"elements.{name}.type",
                             f"unknown element type {etype!r} (known: {', '.join(ELEMENT_TYPES)})")
        req, opt = ELEMENT_TYPES[etype]
        for k in raw:
            if k not in req | opt | {"name", "type"}:
                raise ModelError(path, f"elements.{name}.{k}",
                                 f"unknown key for a {etype} (known: {', '.join(sorted(req | opt))})")
        for k in sorted(req):
            if k not in raw:
                raise ModelError(path, f"elements.{name}.{k}", f"missing required key for a {etype}")
        key = f"elements.{name}"
        if etype == "measured":
            ports = raw["ports"]
            if (not isinstance(ports, list) or not ports or len(set(ports)) != len(ports)
                    or not all(isinstance(p, str) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", p) for p in ports)):
                raise ModelError(path, f"{key}.ports", f"must be a list of distinct port names, got {ports!r}")
            if not isinstance(raw["file"], str):
                raise ModelError(path, f"{key}.file", f"must be a file name, got {raw['file']!r}")
            mass = ctx.expr(f"{key}.mass", raw["mass"], f"mass of {name!r}", rel=">=0") if "mass" in raw else 0
            elements.append(MeasuredElement.from_file(name, raw["file"], ports, mass=mass, model_file=path))
            continue
        if etype == "mass":
            force = raw.get("force")
            if force is not None and (not isinstance(force, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", force)):
                raise ModelError(path, f"{key}.force", f"force name must be an identifier, got {force!r}")
            mass = ctx.expr(f"{key}.mass", raw["mass"], f"mass of {name!r}")
            if "position" in raw:
                pos = _vector(ctx, f"{key}.position", raw["position"], f"position of {name!r}")
                elements.append(PointMass(name, mass, force=force, dofs=_XYZ, position=pos))
            else:
                elements.append(PointMass(name, mass, force=force))
        elif etype == "displacement":
            if "position" in raw:
                pos = _vector(ctx, f"{key}.position", raw["position"], f"position of {name!r}")
                elements.append(DisplacementSource(name, dofs=_XYZ, position=pos))
            else:
                elements.append(DisplacementSource(name))
        elif etype == "wire3d":
            elements.append(_wire3d(ctx, name, raw))
        elif etype == "rigid_body":
            elements.append(_rigid_body(ctx, name, raw))
        elif etype == "wire":
            length = ctx.expr(f"{key}.length", raw["length"], f"length of {name!r}")
            if "linear_density" in raw:
                if any(k in raw for k in ("radius", "diameter", "density")):
                    raise ModelError(path, f"{key}.linear_density", "give either linear_density or radius/diameter and density")
                rho = ctx.expr(f"{key}.linear_density", raw["linear_density"], f"linear density of {name!r}")
                r = None
            else:
                if ("radius" in raw) == ("diameter" in raw):
                    raise ModelError(path, f"{key}.radius", "give exactly one of radius or diameter (or linear_density)")
                if "density" not in raw:
                    raise ModelError(path, f"{key}.density", "missing required key (material density, kg/m^3)")
                if "radius" in raw:
                    r = ctx.expr(f"{key}.radius", raw["radius"], f"radius of {name!r}")
                else:
                    r = ctx.expr(f"{key}.diameter", raw["diameter"], f"diameter of {name!r}") / 2
                dens = ctx.expr(f"{key}.density", raw["density"], f"density of {name!r}")
                rho = sp.pi * r**2 * dens
            gr = ctx.expr(f"{key}.gamma_over_rho", raw.get("gamma_over_rho", 0), f"gamma_over_rho of {name!r}", rel=">=0")
            tension = None
            if "tension" in raw:
                tension = ctx.expr(f"{key}.tension", raw["tension"], f"tension of {name!r}")
            count = raw.get("count", 1)
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                raise ModelError(path, f"{key}.count", f"count must be a positive integer, got {count!r}")
            modes = raw.get("modes")
            if modes is not None and (isinstance(modes, bool) or not isinstance(modes, int) or modes < 1):
                raise ModelError(path, f"{key}.modes", f"modes must be a positive integer, got {modes!r}")
            if raw.get("transverse", "string") == "string":
                _string_only(ctx, key, raw)
                elements.append(Wire(name, length, rho, gr, tension=tension, count=count, modes=modes))
            else:
                elements.append(_stiff_wire(ctx, key, name, raw, length, rho, gr, tension, count, r))

    connect = model.get("connect")
    if not isinstance(connect, list) or not connect:
        raise ModelError(path, "model.connect", "missing or empty list of joints [[a, b], ...]")
    joints = []
    for k, j in enumerate(connect):
        if not (isinstance(j, list) and len(j) == 2 and all(isinstance(x, str) for x in j)):
            raise ModelError(path, f"model.connect[{k}]", f"a joint is a pair of port names, got {j!r}")
        joints.append(tuple(j))

    gravity = model.get("gravity", "g")
    if not isinstance(gravity, str):
        raise ModelError(path, "model.gravity", f"must be a parameter name, got {gravity!r}")
    if gravity in symbols:
        ctx.constraints.append((f"parameters.{gravity}", "gravitational acceleration", symbols[gravity], ">0"))
    outputs = model.get("outputs")
    if outputs is not None and not (isinstance(outputs, list) and all(isinstance(o, str) for o in outputs)):
        raise ModelError(path, "model.outputs", f"must be a list of channel names, got {outputs!r}")

    drives = data.get("drives", {})
    if not isinstance(drives, dict):
        raise ModelError(path, "drives", "must be a table of name = {input = weight}")
    for dn, combo in drives.items():
        if not isinstance(combo, dict) or not combo:
            raise ModelError(path, f"drives.{dn}", "must be a table of input channel = weight")
        for ch, wgt in combo.items():
            if isinstance(wgt, bool) or not isinstance(wgt, (int, float)):
                raise ModelError(path, f"drives.{dn}.{ch}", f"weight must be a number, got {wgt!r}")

    name = model.get("name", os.path.splitext(os.path.basename(str(path)))[0])
    m = Model(elements, joints, values, symbols=symbols, outputs=outputs, name=str(name),
              description=str(model.get("description", "")), source=path, gravity=gravity,
              constraints=ctx.constraints, drives=drives, derived=derived)
    for dn, combo in drives.items():
        for ch in combo:
            if ch not in m.inputs:
                raise ModelError(path, f"drives.{dn}.{ch}", f"unknown input channel (known: {', '.join(m.inputs)})")
    if params:
        m = m.with_params(**params)
    return m


def load_model(path, params=None):
    """Load a model file.

    Parameters
    ----------
    path : str or Path
        TOML model file (format in the README).
    params : dict, optional
        Parameter overrides ``{name: value}`` in SI units.

    Returns
    -------
    Model

    Raises
    ------
    ModelError
        For any problem with the file, naming the file, key and value.
    """
    path = os.fspath(path)
    data = _read(path)
    m = build_from_dict(data, source=path, params=params)
    _ = m.assembly  # validate the topology now (unconnected ports, channels)
    return m
