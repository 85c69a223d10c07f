"""Displacement-driven point (note eq. 16, generalised).

The note eliminates the unknown force ``G(s)`` at a wire's suspension point
with eq. (16) so that the point follows a given displacement ``X_s(s)``.
Here the same constraint is an element of its own: a point whose
acceleration is ``s^2 X_s(s)`` whatever force acts on it (an infinitely heavy
body moved by hand).  Its accelerance is zero and its input map is ``s^2``.
A joint between it and a wire end then carries exactly the note's ``G(s)``
as an ordinary reaction; solving ``T R = A X`` with that reaction included is
algebraically identical to eliminating it with eq. (16) (the note's eq. 37 is
the Schur complement of our ``T`` on the drive row), and it works for any
element attached to the driven point, not only wires.
"""

from __future__ import annotations

import sympy as sp

from .base import Element, Stamp, register
from .mass import XYZ
from .table import Key

__all__ = ["DisplacementSource"]


class DisplacementSource(Element):
    """A point with a prescribed displacement.

    Parameters
    ----------
    name : str
        Element name; input channels are ``name.<dof>`` (m).
    dofs : tuple of str
        Displacement components.
    position : sequence of 3 sympy expressions, optional
        Equilibrium position in the GRF (m), needed when a 3-D wire hangs
        from the point (see :mod:`e2esus.statics`).
    """

    type_name = "displacement"
    port_names = ("p",)
    keys = (Key("position", "m", "equilibrium position [x, y, z] in the GRF: makes the point three-dimensional"),)

    @classmethod
    def from_table(cls, ctx, name, table):
        if "position" in table:
            return cls(name, dofs=XYZ, position=ctx.vector("position", table["position"], f"position of {name!r}"))
        return cls(name)

    def __init__(self, name, dofs=("x",), position=None):
        super().__init__(name)
        self.position = None if position is None else sp.Matrix([sp.sympify(v) for v in position])
        self.dofs = tuple(dofs)

    def inputs(self):
        return [f"{self.name}.{d}" for d in self.dofs]

    def input_units(self):
        return ["m"] * len(self.dofs)

    def holds_weight(self):
        return True

    def rigid_motion_inputs(self):
        if self.position is None or tuple(self.dofs) != XYZ:
            return {}
        axes = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
        return {f"{self.name}.{d}": (self.position, axes[d]) for d in self.dofs}

    def load_ports(self, entered):
        return None          # a prescribed point holds whatever hangs on it

    def statics_rows(self, g, loads):
        return []            # held: no balance of its own

    def symbols(self):
        return set() if self.position is None else set(self.position.free_symbols)

    def stamp(self, s):
        n = len(self.dofs)
        return Stamp(Y=sp.zeros(n, n), B=s**2 * sp.eye(n))


register(DisplacementSource)
