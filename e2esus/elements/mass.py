"""Point mass.

Newton's law for a point mass ``m`` with port forces ``F_k`` (from the joints)
and an optional external force ``f`` (seed eqs. 9 and 25):

.. math::  s^2 X(s) = \\frac{1}{m}\\Big(f(s) + \\sum_k F_k(s)\\Big)

so every component's accelerance is ``1/m`` and the external force enters
with ``1/m`` as well.  All joints attached to the mass share its single port
``p``: a mass hung below one wire and above another has two joints on ``p``.
"""

from __future__ import annotations

import sympy as sp

from .base import Element, Stamp

__all__ = ["PointMass"]


class PointMass(Element):
    """A point mass with one port ``p``.

    Parameters
    ----------
    name : str
        Element name; the displacement output channels are ``name.<dof>``.
    mass : sympy expression
        Mass in kg (may contain parameter Symbols).
    force : str, optional
        Name of the external force acting on the mass; it creates input
        channels ``force.<dof>`` (N).
    dofs : tuple of str
        Displacement components, ``("x",)`` for 1-D models.
    position : sequence of 3 sympy expressions, optional
        Equilibrium position in the GRF (m), needed when the mass hangs on
        3-D wires (see :mod:`e2esus.statics`).
    """

    kind = "mass"
    port_names = ("p",)

    def __init__(self, name, mass, force=None, dofs=("x",), position=None):
        super().__init__(name)
        self.position = None if position is None else sp.Matrix([sp.sympify(v) for v in position])
        self.m = sp.sympify(mass)
        self.force = force
        self.dofs = tuple(dofs)

    def inputs(self):
        if self.force is None:
            return []
        return [f"{self.force}.{d}" for d in self.dofs]

    def port_outputs(self):
        return {f"{self.name}.{d}": ("p", d) for d in self.dofs}

    def symbols(self):
        syms = set(self.m.free_symbols)
        if self.position is not None:
            syms |= self.position.free_symbols
        return syms

    def mass(self):
        return self.m

    def stamp(self, s):
        n = len(self.dofs)
        Y = sp.eye(n) / self.m
        B = sp.eye(n) / self.m if self.force is not None else sp.zeros(n, 0)
        return Stamp(Y=Y, B=B)
