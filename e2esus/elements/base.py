"""The element contract ("Steps 1 and 2" of the formalism).

An element is a module that knows its own equations of motion and nothing of
the system it is part of.  It declares

* its **ports** (attachment points), each carrying the same tuple of
  displacement components ``dofs`` (``("x",)`` for the 1-D elements);
* its **inputs** (external forces or externally specified displacements),
  as global channel names;
* a :class:`Stamp`: the Laplace-domain accelerations of its ports as linear
  functions of the forces acting *on* it at its ports and of its inputs,

  .. math::  a = Y(s)\\,F + B(s)\\,u ,

  with ``Y`` the accelerance matrix (m s^-2 N^-1) and ``B`` the input map
  (units of acceleration per unit input), both ``sympy.Matrix`` in the
  Laplace variable ``s`` (rad/s) and the model's parameter Symbols;
* optionally, extra outputs (e.g. rotation angles) as linear maps of the same
  forces and inputs.

The assembler (:mod:`e2esus.assembly`) stamps every element into the global
matrices; it has no branch per element type.

Beyond its physics an element class owns everything the rest of the
package asks about its type, as methods with defaults here:

* **the model file**: :attr:`Element.type_name`, the declared
  :attr:`Element.keys` (:class:`~e2esus.elements.table.Key`: unit,
  default, sign assumption) and :meth:`Element.from_table`;
* **description**: :meth:`Element.info` (``e2esus info``) and
  :meth:`Element.input_units`;
* **statics**: the load path of 1-D tensions (:meth:`Element.hanging_port`,
  :meth:`Element.load_ports`, :meth:`Element.with_hanging_weight`) and the
  3-D equilibrium (:meth:`Element.port_position`,
  :meth:`Element.statics_member`, :meth:`Element.statics_rows`,
  :meth:`Element.with_statics`);
* **modes**: the poles of its stamp (:meth:`Element.pole_arguments`), its
  share of a mode's kinetic energy (:meth:`Element.mode_energy`) and the
  label it gives a mode it dominates (:meth:`Element.mode_label`).

Composites
----------
A model-file type may stand for several ordinary elements joined in a fixed
way (a wire loop is two legs, :mod:`e2esus.elements.wire_loop`): its
``from_table`` then returns a :class:`Composite` instead of one element.
The loader adds the composite's elements to the model (each under its own
name) and appends its joints to the model's ``connect`` list; nothing else
in e2esus sees the composite, only the elements it holds.

Resolution never changes an element: the statics returns new objects
(:meth:`Element.replace`), so one element list can serve several models.

Registry
--------
:func:`register` makes a class known to the model-file loader under its
``type_name``; the built-in types register themselves on import.  A user
element is one class (see :ref:`extending` in the documentation)::

    from e2esus.elements import Element, Key, Stamp, register

    @register
    class Spring(Element):
        type_name = "spring"
        keys = (Key("stiffness", "N/m", "stiffness", required=True, sign=">0"),)
        port_names = ("a", "b")
        ...
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass, field
from importlib.metadata import entry_points

import numpy as np
import sympy as sp

from .table import Key

__all__ = ["Element", "Stamp", "ExtraOutput", "LowRank", "JointCompliance", "CarriedCompliance", "rotation_coupling", "Composite", "register", "element_types", "element_type", "import_plugin",
           "DOF_WORDS", "hyperbolic_arguments", "numeric_values"]

#: entry-point group under which installed packages declare element classes
ENTRY_POINT_GROUP = "e2esus.elements"

#: words used in mode labels for the displacement and rotation components
DOF_WORDS = {"x": "pendulum/x", "y": "side/y", "z": "vertical/z", "roll": "roll", "pitch": "pitch", "yaw": "yaw"}

_REGISTRY = {}
_ENTRY_POINTS_LOADED = False


def register(cls):
    """Register an element class under its ``type_name`` for model files (usable as a decorator).

    Parameters
    ----------
    cls : type
        A subclass of :class:`Element` with a ``type_name`` and a
        ``from_table`` class method.  Registering a second class under the
        same name replaces the first (a user may override a built-in type).

    Returns
    -------
    type
        ``cls`` itself.
    """
    if not (isinstance(cls, type) and issubclass(cls, Element)):
        raise TypeError(f"register() needs an Element subclass, got {cls!r}")
    name = cls.type_name
    if not isinstance(name, str) or not name:
        raise TypeError(f"{cls.__name__} has no type_name")
    for k in cls.table_keys():
        if not isinstance(k, Key):
            raise TypeError(f"{cls.__name__}.keys must hold Key objects, got {k!r}")
    _REGISTRY[name] = cls
    return cls


def _load_entry_points():
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        cls = ep.load()
        if cls.type_name not in _REGISTRY:
            register(cls)


def element_types() -> dict:
    """The registered element types ``{type_name: class}``, in registration order.

    Includes the classes installed packages declare under the entry-point
    group ``e2esus.elements`` (loaded on first use).
    """
    _load_entry_points()
    return dict(_REGISTRY)


def element_type(name):
    """The class registered under ``name``, or ``None``."""
    return element_types().get(name)


def import_plugin(spec):
    """Import a module that registers element types.

    Parameters
    ----------
    spec : str
        A path to a Python file (``spring.py``) or an importable module
        name (``mypackage.elements``).

    Returns
    -------
    module

    Raises
    ------
    e2esus.errors.PluginError
        If the file or module cannot be found, or raises while it is imported ("plugin FILE raised ...";
        also an ``ImportError``).
    """
    from ..errors import PluginError

    spec = os.fspath(spec)
    if spec.endswith(".py") or os.sep in spec:
        path = os.path.abspath(spec)
        if not os.path.isfile(path):
            raise PluginError(f"no such plugin file: {spec}")
        name = "e2esus_plugin_" + os.path.splitext(os.path.basename(path))[0]
        if name in sys.modules and getattr(sys.modules[name], "__file__", None) == path:
            return sys.modules[name]
        mspec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(mspec)
        sys.modules[name] = module
        try:
            mspec.loader.exec_module(module)
        except Exception as exc:     # the plugin's own code: whatever it raises is reported as its failure
            sys.modules.pop(name, None)
            raise PluginError(f"plugin {spec} raised {type(exc).__name__}: {exc}") from exc
        return module
    try:
        return importlib.import_module(spec)
    except ModuleNotFoundError as exc:
        if exc.name == spec or spec.startswith(f"{exc.name}."):
            raise PluginError(f"no plugin module {spec!r}") from exc
        raise PluginError(f"plugin {spec} raised {type(exc).__name__}: {exc}") from exc
    except Exception as exc:
        raise PluginError(f"plugin {spec} raised {type(exc).__name__}: {exc}") from exc


def numeric_values(exprs, sub):
    """The expressions ``exprs`` at the parameter values ``sub``, as complex numbers.

    Parameters
    ----------
    exprs : iterable of sympy expressions or numbers
        In the model's parameter Symbols (any units: each keeps its own).
    sub : dict
        ``{Symbol: sympy.Float}``, the parameter values (SI units).

    Returns
    -------
    list of complex
    """
    return [complex(sp.sympify(e).xreplace(sub)) for e in exprs]


def hyperbolic_arguments(Y):
    """``(kind, z)`` of every hyperbolic function in the entries of ``Y`` that can make them infinite.

    ``kind`` is ``"sinh"`` (poles at ``z = i n pi``: ``coth``, ``csch``,
    ``1/sinh``, ``1/tanh``) or ``"cosh"`` (poles at ``z = i (n + 1/2) pi``:
    ``tanh``, ``sech``, ``1/cosh``); each argument once.
    """
    from .. import dag     # each node once: a segmented wire's stamp is a small graph but a large tree

    out, seen = [], set()
    for node in dag.nodes(Y):
        kind = arg = None
        if isinstance(node, (sp.coth, sp.csch)):
            kind, arg = "sinh", node.args[0]
        elif isinstance(node, (sp.tanh, sp.sech)):
            kind, arg = "cosh", node.args[0]
        elif isinstance(node, sp.Pow) and node.exp.is_negative:
            if isinstance(node.base, (sp.sinh, sp.tanh)):
                kind, arg = "sinh", node.base.args[0]
            elif isinstance(node.base, sp.cosh):
                kind, arg = "cosh", node.base.args[0]
        if kind is None or (kind, arg) in seen:
            continue
        seen.add((kind, arg))
        out.append((kind, arg))
    return out


@dataclass
class Composite:
    """Several ordinary elements and their joints, returned by a ``from_table`` that expands into them.

    Attributes
    ----------
    elements : list of Element
        The elements, with their own (unique) names.
    joints : list of (str, str)
        Joints as in the model's ``connect``: pairs of port names
        (``"element.port"``, or a bare element name for its single port),
        between the composite's elements or to ports elsewhere in the model.
    joint_keys : list of str, optional
        For every joint, the dotted key that named its ports
        (``ctx.key("tops")``, i.e. ``"elements.NAME.tops"``), so that a port
        that does not exist is reported under that key; empty: under
        ``model.connect``.
    """

    elements: list
    joints: list = field(default_factory=list)
    joint_keys: list = field(default_factory=list)


@dataclass
class ExtraOutput:
    """An element output that is not a port displacement.

    ``value = force_row * F + input_row * u`` where ``F`` are the port forces
    (ordered port-major, component-minor) and ``u`` the element inputs.
    """

    name: str
    force_row: sp.Matrix
    input_row: sp.Matrix
    unit: str = ""


@dataclass
class LowRank:
    r"""A factored stamp: ``Y = G M^{-1} G^T`` and ``B = G M^{-1} B_q``.

    A rigid body moves with six coordinates however many points it is
    held by, so its accelerance over ``n`` attachment points (``3n x 3n``)
    has rank six.  With generalised accelerations ``q`` (``r`` of them) the
    port accelerations are ``a = G q`` and ``M q = G^T F + B_q u``.  The
    assembler may then keep ``q`` as unknowns of their own (the bordered
    form of :mod:`e2esus.assembly`) instead of the dense ``Y``.

    Attributes
    ----------
    G : sympy.Matrix
        ``(n_ports * n_dofs, r)``: port accelerations per generalised acceleration.
    M : sympy.Matrix
        ``(r, r)`` generalised mass (symmetric for a reciprocal element).
    Bq : sympy.Matrix
        ``(r, n_inputs)`` generalised force per unit input.
    names : tuple of str
        Names of the ``r`` coordinates (for the unknowns of the bordered form).
    outputs : dict
        ``{output channel: (1, r) row}``: outputs of the element that are
        linear in ``q`` alone, ``y = row q`` (a CM displacement is
        ``a_cm / s^2``).  The bordered form reads them from ``q`` instead
        of from the port forces.
    """

    G: sp.Matrix
    M: sp.Matrix
    Bq: sp.Matrix
    names: tuple = ()
    outputs: dict = field(default_factory=dict)


def _substitute(v, mapping):
    if isinstance(v, (sp.Basic, sp.MatrixBase)):
        return v.xreplace(mapping)
    if isinstance(v, tuple):
        return tuple(_substitute(x, mapping) for x in v)
    if isinstance(v, list):
        return [_substitute(x, mapping) for x in v]
    if isinstance(v, dict):
        return {k: _substitute(x, mapping) for k, x in v.items()}
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return dataclasses.replace(v, **{f.name: _substitute(getattr(v, f.name), mapping)
                                         for f in dataclasses.fields(v) if f.init})
    return v


@dataclass
class JointCompliance:
    r"""A compliance an element puts into joints it serves (a blade, a flexure, a clamp).

    Port ``w_k`` of another element is displaced from the ports it is
    joined to by ``u_k = sum_l C_kl f_l``, ``f_l`` being the force the
    element owning ``w_l`` exerts there (m, N, GRF components).  For the
    joint rows of ``T R = A X`` this adds ``E^T (s^2 C) E`` with ``E`` the
    incidence of the served port components: exactly like an accelerance
    ``s^2 C`` at those ports (see :mod:`e2esus.assembly`).

    Attributes
    ----------
    ports : tuple of (str, str)
        ``(element, port)`` of every served port.
    C : sympy.Matrix or None
        ``(len(ports) * n_dofs, len(ports) * n_dofs)`` compliance, m/N, in
        the components of the served ports (port-major).  ``None``: the
        element's own stamp covers the served rows (:attr:`Stamp.served`; a
        blade with mass), and ``V``, ``K``, ``Gc`` only tell its carrier how
        the compliance turns with it.
    V, K : sympy.Matrix, optional
        A factorisation ``C = V K^{-1} V^T`` of low rank ``r``: ``V``
        (``len(ports) * n_dofs x r``, dimensionless) and the stiffness ``K``
        (``r x r``, N/m).  A blade's deflection is one coordinate: ``V``
        stacks its axis once per served port and ``K = k (1 + i phi)``.  The
        bordered form keeps the ``r`` loads ``s^2 K^{-1} V^T f`` as unknowns
        instead of coupling every pair of served ports.
    """

    ports: tuple
    C: sp.Matrix
    V: sp.Matrix | None = None
    K: sp.Matrix | None = None
    #: ``(3, r)`` rotation coupling (N, GRF components; :func:`rotation_coupling`), or ``None``: the compliance
    #: turns with the body it is clamped to (:meth:`Element.carry`)
    Gc: sp.Matrix | None = None


def rotation_coupling(V, loads):
    r"""``G_c`` (3 x r, N): the first-order coupling of a carrier's rotation to a compliance's coordinates.

    A compliant joint (a blade) is clamped to the body that carries it, so
    its directions ``V`` turn with that body.  A port held at
    ``x_body + R(omega) (p_k + V_k delta)`` under the static load ``F_k``
    gives the potential the term ``-sum_k F_k . (omega x V_k delta)``, i.e.
    ``-omega^T G_c delta`` with ``G_c[:, a] = sum_k V_k[:, a] x F_k`` (GRF
    components).  Condensing ``delta`` for a massless compliance of
    stiffness ``K``: ``delta = K^{-1} (V^T f + G_c^T omega)``, and the body
    receives the torque ``G_c delta`` (``docs/blade.md``).

    Parameters
    ----------
    V : sympy.Matrix
        ``(3 n, r)`` directions (dimensionless) of the compliance's ``r`` coordinates at its ``n`` ports.
    loads : sequence of sympy.Matrix
        Static force (N, GRF, 3x1) that each served port's element exerts on the compliance.

    Returns
    -------
    sympy.Matrix
        ``(3, r)``, N.
    """
    r = V.cols
    Gc = sp.zeros(3, r)
    for k, F in enumerate(loads):
        F = sp.Matrix(F)
        for a in range(r):
            Gc[:, a] += V[3 * k:3 * k + 3, a].cross(F)
    return Gc


@dataclass
class CarriedCompliance:
    """A compliant joint clamped to the element that carries it, as the carrier's :meth:`Element.carry` receives it.

    Attributes
    ----------
    element : str
        Name of the compliant element (a blade).
    ports : tuple of (str, str)
        The served ports (other elements' ports, GRF components ``x, y, z``).
    V : sympy.Matrix
        ``(3 len(ports), r)`` directions of the compliance's coordinates.
    K : sympy.Matrix
        ``(r, r)`` stiffness, N/m (may depend on ``s``).
    Gc : sympy.Matrix
        ``(3, r)`` rotation coupling (:func:`rotation_coupling`), N, GRF components.
    """

    element: str
    ports: tuple
    V: sp.Matrix
    K: sp.Matrix
    Gc: sp.Matrix

    def flexibility(self):
        """``K^{-1}`` (m/N; a 1 x 1 stiffness inverted without simplification)."""
        if self.K.shape == (1, 1):
            return sp.Matrix([[1 / self.K[0, 0]]])
        return self.K.inv()


@dataclass
class Stamp:
    """Port accelerations of one element, ``a = Y F + B u``.

    Attributes
    ----------
    Y : sympy.Matrix
        ``(n_ports * n_dofs, n_ports * n_dofs)`` accelerance, m s^-2 per N.
    B : sympy.Matrix
        ``(n_ports * n_dofs, n_inputs)`` acceleration per unit input.
    extra_outputs : list of ExtraOutput
        Outputs other than port displacements.
    low_rank : LowRank, optional
        The same ``Y`` and ``B`` in factored form, for elements whose
        accelerance has low rank (rigid bodies on many points).
    joint_compliance : JointCompliance, optional
        A compliance this element adds to joints between other elements'
        ports (a massless blade spring has no ports of its own).
    """

    Y: sp.Matrix
    B: sp.Matrix
    extra_outputs: list = field(default_factory=list)
    low_rank: LowRank | None = None
    joint_compliance: JointCompliance | None = None
    #: other elements' ports (``(element, port)``, components ``x, y, z``) whose rows follow the element's own
    #: in ``Y``, ``B`` and the output rows: the ports of compliant joints this element carries (:meth:`Element.carry`)
    served: tuple = ()


class Element:
    """Base class of all elements.

    Parameters
    ----------
    name : str
        Unique name of the element within its model.
    """

    #: port names, in the order of the rows of the stamp's ``Y`` (:class:`~e2esus.elements.base.Stamp`)
    port_names: tuple = ("p",)
    #: displacement components carried by every port
    dofs: tuple = ("x",)
    #: type name used in model files (``type = "..."``); ``None``: not loadable from files
    type_name: str | None = None
    #: the keys of the element's model-file table (:class:`~e2esus.elements.table.Key`)
    keys: tuple = ()
    #: equilibrium position in the GRF (m, 3x1 sympy matrix) of a single-point element, if it has one
    position = None

    def __init__(self, name: str):
        self.name = str(name)

    @property
    def kind(self) -> str:
        """Short type name (the model-file ``type`` where there is one)."""
        return self.type_name or type(self).__name__.lower()

    # -- model files ------------------------------------------------------
    @classmethod
    def table_keys(cls):
        """All keys a model-file table of this type accepts (default :attr:`keys`)."""
        return tuple(cls.keys)

    @classmethod
    def from_table(cls, ctx, name, table):
        """Build the element from its model-file table.

        Parameters
        ----------
        ctx : TableContext
            Reads values (expressions of the parameters, vectors, names) and
            reports problems as one-line :class:`~e2esus.errors.ModelError`.
            Unknown and missing required keys have been checked against
            :attr:`keys` before this is called.
        name : str
            Element name.
        table : dict
            The table as parsed from TOML (without ``name`` and ``type``).

        Returns
        -------
        Element
        """
        raise NotImplementedError(f"{cls.__name__} cannot be read from a model file")

    def substituted(self, mapping):
        """A copy with ``mapping`` (``{Symbol: expression}``) substituted in every sympy attribute.

        Generic over the element types: expressions, matrices and the
        tuples, lists, dicts and dataclasses (a :class:`~e2esus.loss.Loss`)
        holding them; other attributes are shared.  ``self`` is not changed.
        """
        new = copy.copy(self)
        for k, v in vars(self).items():
            setattr(new, k, _substitute(v, mapping))
        return new

    def replace(self, **attrs):
        """A shallow copy with the given attributes replaced; ``self`` is not changed."""
        new = copy.copy(self)
        for k, v in attrs.items():
            setattr(new, k, v)
        return new

    # -- declarations -------------------------------------------------
    @property
    def ports(self) -> tuple:
        """Port names of this element."""
        return tuple(self.port_names)

    def port_dofs(self, port) -> tuple:
        """Components of ``port`` (default :attr:`dofs`, the same for every port).

        An element whose ports differ overrides it: a rigid body's mounts
        carry ``x, y, z, roll, pitch, yaw`` (a point's displacement and the
        body's rotation; a force and a torque) beside its three-component
        points.  A joint joins two ports of the same components.
        """
        return tuple(self.dofs)

    def inputs(self) -> list:
        """Global names of the input channels this element owns (one per component)."""
        return []

    def input_units(self) -> list:
        """Unit of every input channel of :meth:`inputs` (``"N"`` for forces, ``"m"`` for displacements)."""
        return ["N"] * len(self.inputs())

    def port_outputs(self) -> dict:
        """Output channels reported by default: ``{channel: (port, dof)}``."""
        return {}

    def symbols(self) -> set:
        """Free parameter Symbols used by this element."""
        return set()

    def mass(self):
        """Total mass of the element (kg), used for the weight hanging on wires."""
        return sp.Integer(0)

    def damping_symbols(self) -> set:
        """Parameter Symbols that only add losses (damping rates, loss angles).

        The mode finder sets them to zero to find the undamped modes it
        starts its damped search from.
        """
        return set()

    # -- losses and thermal noise ------------------------------------------
    def dissipative(self) -> bool:
        """True if the element dissipates energy (a loss angle or damping rate not identically zero)."""
        return False

    def with_loss_scale(self, scale):
        """A copy whose every dissipation (loss angles, damping rates) is multiplied by ``scale``.

        The model gives each dissipative element a switch parameter
        ``loss__NAME`` (1 on, 0 off) through this hook; the thermal-noise
        breakdown (:mod:`e2esus.analysis.noise`) turns the elements' losses
        on one at a time with it.  Elements without losses return ``self``.
        """
        return self

    def loss_temperature(self):
        """Temperature (K, sympy expression) of the element's losses, or ``None`` for the default."""
        return None

    def conjugate_inputs(self) -> dict:
        """``{output channel: input channel}``: the generalised force input conjugate to each displacement output.

        The fluctuation-dissipation theorem drives an output's conjugate
        force to obtain its thermal noise.
        """
        return {}

    def info(self, num):
        """Derived quantities for ``e2esus info`` (SI units), or ``None`` for nothing to report.

        Parameters
        ----------
        num : callable
            Evaluates a sympy expression of the parameters to a float.

        Returns
        -------
        dict or None
        """
        return None

    def info_notes(self, data):
        """Sanity notes on the quantities :meth:`info` returned, for ``e2esus info``.

        Parameters
        ----------
        data : dict
            This element's :meth:`info` at the model's values (SI units).

        Returns
        -------
        list of str
            One line per quantity outside what a real element of this kind
            has (empty: nothing to remark).
        """
        return []

    # -- statics ----------------------------------------------------------
    def hanging_port(self):
        """Port below which hangs the weight that sets this element's tension, or ``None``.

        A 1-D wire without a given tension returns ``"bottom"``; the model
        then sums the masses reached from that port (:meth:`load_ports`) and
        calls :meth:`with_hanging_weight`.
        """
        return None

    def with_hanging_weight(self, weight):
        """A resolved copy of this element carrying ``weight`` (N) from :meth:`hanging_port`."""
        raise NotImplementedError

    def load_ports(self, entered):
        """Ports through which a hanging load continues when the search enters at port ``entered``.

        Returns a list of port names, or ``None`` if this element holds the
        load itself (a support, or a wire hanging it from above), which makes
        a 1-D tension statically indeterminate.  Default: every port (a body
        carries whatever is attached to it).
        """
        return list(self.ports)

    def holds_weight(self):
        """True for a support: an element that holds whatever hangs on it (a prescribed point).

        A model with gravity whose tensions come from hanging weights needs
        one in every connected part, or nothing would hold the weight.
        """
        return False

    def port_position(self, port):
        """Equilibrium GRF position (m, 3x1 sympy matrix) of ``port``, or ``None`` if not known."""
        return self.position

    def rigid_motion_inputs(self) -> dict:
        """Inputs that displace a point of the structure: ``{input: (GRF position, unit direction)}``.

        A displacement source at ``p`` returns its three inputs with the GRF
        axes, and the rotation inputs of its frame (where a blade is clamped
        to it) with position ``None`` and their axes.  A model's structure drives (``ground_x`` ... ``ground_yaw``)
        move all of them as one rigid body.  Default: none.
        """
        return {}

    def served_ports(self) -> tuple:
        """``(element, port)`` of other elements' ports this element acts on (see :class:`JointCompliance`).

        The 3-D statics passes the static loads at those ports to
        :meth:`with_statics`, keyed ``"element.port"``.  Default: none.
        """
        return ()

    def coincident_ports(self) -> tuple:
        """Served ports (``(element, port)``) that must be joined once, to a port at the same rest position.

        A six-axis spring has no length: its deflection is the relative
        motion of two mounts at one point, and the port it serves is its
        own.  The assembler checks both (where the positions are numbers).
        Default: none.
        """
        return ()

    def unloaded_ports(self) -> tuple:
        """Served ports (``(element, port)``) whose joints carry no static load (default none).

        A six-axis spring is taken unstrained at the equilibrium: the 3-D
        statics keeps the ports on the two sides of its joint apart (no load
        passes), so a body hung from wires may also be held by springs.
        """
        return ()

    def statics_holds(self) -> tuple:
        """Ports (``(element, port)``) of bodies this element holds in the 3-D statics (default none).

        A held body's force and moment balance is left out of the statics: the
        element takes whatever static load balances it (a preloaded support,
        ``spring6`` with ``preload = true``), while the loads of the wires
        joined to the body still make its restoring matrix.
        """
        return ()

    def statics_weight(self):
        """``{port: mass (kg)}`` of an element that hangs its weight on the bodies its ports are joined to
        (a blade with mass) and has no balance of its own, or ``None`` (default).

        The 3-D statics adds ``m g`` (GRF ``+z``) to the load of the body at
        the joint and passes minus it as this element's own load at the port.
        """
        return None

    def frame_rotation(self):
        """3x3 rotation from the GRF to this element's frame (a rigid body's), or ``None`` (the GRF)."""
        return None

    def clamped_to(self, carrier):
        """A copy that knows the element ``carrier`` its served ports are joined to (default ``self``).

        Called by the 3-D statics for every element with :meth:`served_ports`.
        """
        return self

    def statics_compliance(self):
        """``(served ports, axis (GRF 3-vector), static compliance (m/N))`` of a compliant joint in the
        load sharing of a statically indeterminate suspension, or ``None`` (default).

        The 3-D statics adds its complementary energy to the wires' (see
        :mod:`e2esus.statics`).
        """
        return None

    def statics_member(self):
        """``(top port, bottom port)`` if this element is a straight tension member of the 3-D statics.

        A member can only pull along itself; its direction and length come
        from the positions of the ports it is joined to
        (:meth:`with_geometry`), its static forces from :meth:`end_loads`.
        Default ``None``.
        """
        return None

    def statics_rows(self, g, loads):
        """Balance equations this element contributes to the 3-D statics.

        Parameters
        ----------
        g : sympy.Symbol
            Gravitational acceleration (m/s^2, along ``+z``).
        loads : dict
            ``{port: [(GRF position, static force (N) on this element), ...]}``
            of the members joined to each port.

        Returns
        -------
        list of (str, sympy.Expr) or None
            ``(label, residual)`` rows that must vanish; ``[]`` for elements
            that need no balance (supports, members); ``None`` (default) if
            the element does not take part in the 3-D statics.
        """
        return None

    def with_statics(self, loads, declare):
        """A resolved copy of this element after the 3-D statics (default: ``self``).

        Parameters
        ----------
        loads : dict
            As for :meth:`statics_rows`, with the tensions as Symbols.
        declare : callable
            ``declare(name, expr)`` returns a new parameter Symbol whose value
            the statics computes from ``expr`` (parameters and tensions).
        """
        return self

    # -- modes ------------------------------------------------------------
    def pole_arguments(self, s, stamp):
        """``(kind, z)`` of the hyperbolic functions whose poles are poles of the stamp entries.

        Default: read from ``stamp.Y`` (:func:`~e2esus.elements.base.hyperbolic_arguments`).
        """
        return hyperbolic_arguments(stamp.Y)

    def axis_poles(self, sub, w_lo, w_hi):
        """Poles (rad/s) in ``(w_lo, w_hi)`` on the imaginary axis of stamp entries that
        :meth:`pole_arguments` does not describe (e.g. a beam's clamped-free modes); default none.

        Parameters
        ----------
        sub : dict
            ``{Symbol: value}`` of all parameters.
        w_lo, w_hi : float
            Band, rad/s.
        """
        return []

    def mode_energy(self, sub, numeric_Y):
        """Kinetic energy of this element in a mode, for labelling.

        Parameters
        ----------
        sub : dict
            ``{Symbol: value}`` of all parameters.
        numeric_Y : callable
            ``Y(s)`` of the stamp as a numpy function of ``s`` alone.

        Returns
        -------
        callable
            ``energy(s, F, y) -> (E, detail)`` with ``F`` the complex forces
            on the element at its ports (port-major), ``y`` the mode's output
            amplitudes ``{channel: complex}``; ``E`` on a common arbitrary
            scale, ``detail`` passed to :meth:`mode_label`.  Default: the
            element's mass times the mean squared port displacement.
        """
        try:
            m = float(sp.sympify(self.mass()).xreplace(sub))
        except (TypeError, ValueError):
            m = 0.0
        nports = max(len(self.ports), 1)

        def energy(s, F, y):
            Y = np.asarray(numeric_Y(s), dtype=complex)
            Y = Y[:len(F), :len(F)]      # its own ports (a carrier's stamp has the served ports' rows after them)
            x = (Y @ F) / s**2 if Y.size else np.zeros(0)
            return abs(s) ** 2 * m * float(np.sum(np.abs(x) ** 2)) / nports, {"x": x}

        return energy

    def mode_label(self, detail, shape):
        """Label of a mode this element dominates.

        Parameters
        ----------
        detail : dict
            What :meth:`mode_energy` returned with the energy.
        shape : dict
            ``{output channel: complex amplitude}``, normalised.

        Returns
        -------
        (str, str, int or None)
            Label text, dominant component, and mode order (violin ``n``)
            where it applies.
        """
        own = [(o, abs(v)) for o, v in shape.items() if o.startswith(self.name + ".")]
        if own:
            dof = max(own, key=lambda t: t[1])[0][len(self.name) + 1:]
        else:
            x = detail.get("x", np.zeros(0))
            dof = self.dofs[int(np.argmax(np.abs(x)))] if len(x) else self.dofs[0]
        return f"{DOF_WORDS.get(dof, dof)} ({self.name})", dof, None

    # -- numerics ---------------------------------------------------------
    def conditioned_stamp(self, s):
        """Optional well-conditioned form ``Z = Q^T Y Q`` of the stamp.

        Returns ``None`` (default) or ``(Q, Z)``: a constant (``s``-free)
        invertible matrix ``Q`` and the matrix ``Z = Q^T Y Q`` with every
        entry in a closed form of its own, evaluated to full precision.
        Numeric backends use it to keep nearly equal accelerances apart
        (see :func:`e2esus.assembly._conditioned`).
        """
        return None

    def numeric_functions(self) -> dict:
        """Numeric implementations of undefined sympy functions in the stamp.

        ``{name: callable}``; each callable takes Laplace points ``s``
        (rad/s, complex array) and returns complex values.  Empty for
        elements given in closed form.
        """
        return {}

    # -- compliant joints clamped to this element ------------------------------
    def with_carried(self, ports):
        """A copy prepared to carry compliant joints at the served ``ports`` (default ``self``).

        Called by the 3-D statics for every element a compliant joint (a
        blade) is clamped to, with the served ports ``(element, port)`` it
        carries.  A prescribed structure point uses it to declare the inputs
        of its frame's rotation.
        """
        return self

    def carry(self, s, stamp, carried):
        """This element's stamp with the compliant joints clamped to it (default: ``stamp`` unchanged).

        A compliance clamped to a body turns with it: its coordinates
        ``delta = K^{-1} (V^T f + G_c^T omega)`` follow the body's rotation
        ``omega`` and exert the torque ``G_c delta`` on it
        (:func:`rotation_coupling`).  An element that rotates
        returns a :class:`Stamp` whose :attr:`Stamp.served` rows (the served
        ports, after its own) hold the served ports' accelerations
        ``s^2 V K^{-1} G_c^T omega`` and whose own rows include the torques.
        An element that does not rotate (a point mass) keeps its stamp.

        Parameters
        ----------
        s : sympy.Symbol
            Laplace variable, rad/s.
        stamp : Stamp
            The element's own stamp.
        carried : list of CarriedCompliance
            The compliant joints clamped to it.
        """
        return stamp

    # -- Step 1 and 2 -------------------------------------------------
    def stamp(self, s: sp.Symbol) -> Stamp:
        """Return the element's :class:`Stamp` in the Laplace variable ``s`` (rad/s)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
