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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["Element", "Stamp", "ExtraOutput"]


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
    """

    Y: sp.Matrix
    B: sp.Matrix
    extra_outputs: list = field(default_factory=list)


class Element:
    """Base class of all elements.

    Parameters
    ----------
    name : str
        Unique name of the element within its model.
    """

    #: port names, in the order of the rows of :attr:`Stamp.Y`
    port_names: tuple = ("p",)
    #: displacement components carried by every port
    dofs: tuple = ("x",)
    #: short type name used in model files
    kind: str = "element"

    def __init__(self, name: str):
        self.name = str(name)

    # -- declarations -------------------------------------------------
    @property
    def ports(self) -> tuple:
        """Port names of this element."""
        return tuple(self.port_names)

    def inputs(self) -> list:
        """Global names of the input channels this element owns (one per component)."""
        return []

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

    # -- Step 1 and 2 -------------------------------------------------
    def stamp(self, s: sp.Symbol) -> Stamp:
        """Return the element's :class:`Stamp` in the Laplace variable ``s`` (rad/s)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
