r"""Straight wire in three dimensions: two transverse polarisations and the
longitudinal mode, viscous damping per component (note section III A 3-4).

Derivation
----------
In the wire's preferred frame (``z'`` from the top end, ``z' = 0``, to the
bottom end, ``z' = l``; see :mod:`e2esus.frames`) the three displacement
components decouple in the small-deformation approximation (eqs. 45-53):

.. math::

    \rho\ddot u_k - T_k u_k'' + \gamma_k \dot u_k = 0,\qquad
    -T_k u_k'(0) = g_k,\qquad T_k u_k'(l) = r_k ,

with ``T_x = T_y = T`` the tension (N) for the two transverse polarisations
and ``T_z = Y = E A`` the axial stiffness (N) for the longitudinal one
(``E`` Young's modulus, ``A`` the cross-section).  For the longitudinal
wave the boundary conditions are the same force balances on the end
elements: the axial force increment ``Y u_z'`` pulls the top end towards
``+z'`` and the bottom end towards ``-z'``.  Each component is therefore the
1-D wire of :mod:`e2esus.elements.wire` with its own wave speed
``a_k^2 = T_k/rho`` (``a_z = sqrt(Y/rho)``) and damping rate
``gamma_k/rho`` (1/s):

.. math::

    C^{same}_k = \frac{\coth s_k' l}{T_k s_k'},\qquad
    C^{cross}_k = \frac{\operatorname{csch} s_k' l}{T_k s_k'},\qquad
    s_k'^2 = \frac{s^2 + (\gamma_k/\rho) s}{a_k^2}

(m/N).  Forces on the wire in GRF components are rotated into the
preferred frame, ``F' = R F``, and accelerations back, so the GRF stamp is

.. math::

    Y = s^2 \begin{pmatrix} R^T C^{same} R & R^T C^{cross} R\\
                            R^T C^{cross} R & R^T C^{same} R \end{pmatrix},

``C = diag(C_x, C_y, C_z)`` (note eqs. 81-83, where ``W_0`` is the cross and
``W_1`` the same-end block).  When the two transverse compliances are the
same expression, ``R^T C R = C_t (1 - u u^T) + C_z u u^T`` with ``u`` the
wire's unit vector, which is what is built (fewer terms, same value).

The wire's direction and length come from the equilibrium positions of the
ports it is joined to (set by :mod:`e2esus.statics`), its tension from the
statics of the whole model unless given.  Checks: for ``gamma = 0`` every
compliance is real on ``s = i omega``; the static stretch stiffness is
``Y/l`` and the transverse one ``T/l``; the transverse violin modes of a wire
clamped at both ends are at ``n a/(2 l)``.
"""

from __future__ import annotations

import sympy as sp

from ..frames import wire_frame
from .base import Element, Stamp
from .wire import string_compliances, string_conditioned

__all__ = ["Wire3D"]


class Wire3D(Element):
    """A tensioned, axially elastic wire with three displacement components.

    Parameters
    ----------
    name : str
        Element name.
    linear_density : sympy expression
        Mass per unit length ``rho``, kg/m.
    axial_stiffness : sympy expression
        ``Y = E A`` in N (Young's modulus times cross-section).
    gamma_over_rho : sympy expression or sequence of 3
        Viscous damping rate(s) ``gamma_k/rho`` in 1/s for the ``x'``, ``y'``
        (transverse) and ``z'`` (longitudinal) components; one value is used
        for all three.
    tension : sympy expression, optional
        Tension in N; default: from the statics of the model.

    Notes
    -----
    Ports ``top`` (``z' = 0``) and ``bottom`` (``z' = l``), each with GRF
    components ``x, y, z``.  The geometry (:meth:`set_geometry`) is given by
    the model from the positions of the joined ports.
    """

    kind = "wire3d"
    port_names = ("top", "bottom")
    dofs = ("x", "y", "z")

    def __init__(self, name, linear_density, axial_stiffness, gamma_over_rho=0, tension=None):
        super().__init__(name)
        self.rho = sp.sympify(linear_density)
        self.axial_stiffness = sp.sympify(axial_stiffness)
        if isinstance(gamma_over_rho, (list, tuple)):
            if len(gamma_over_rho) != 3:
                raise ValueError("gamma_over_rho needs 1 or 3 values")
            self.gammas = tuple(sp.sympify(g) for g in gamma_over_rho)
        else:
            self.gammas = (sp.sympify(gamma_over_rho),) * 3
        self.tension = None if tension is None else sp.sympify(tension)
        self.top = self.bottom = None
        self.length = self.rotation = self.direction = None

    # -- geometry ---------------------------------------------------------
    def set_geometry(self, top, bottom, numeric_direction=None):
        """Set the equilibrium end positions (GRF, m, 3x1 sympy matrices).

        Parameters
        ----------
        top, bottom : sympy.Matrix
            Positions of the top and bottom ends.
        numeric_direction : sequence of float, optional
            Numeric unit vector top -> bottom (chooses the ``x'`` reference).
        """
        self.top, self.bottom = top, bottom
        self.rotation, self.length, self.direction = wire_frame(top, bottom, numeric_direction)

    def _need(self):
        if self.length is None:
            raise ValueError(f"wire {self.name!r} has no geometry yet")
        if self.tension is None:
            raise ValueError(f"wire {self.name!r} has no tension yet")

    def symbols(self):
        syms = set()
        exprs = [self.rho, self.axial_stiffness, *self.gammas]
        if self.tension is not None:
            exprs.append(self.tension)
        if self.length is not None:
            exprs.extend(list(self.rotation) + [self.length])
        for e in exprs:
            syms |= e.free_symbols
        return syms

    def mass(self):
        if self.length is None:
            raise ValueError(f"wire {self.name!r} has no geometry yet")
        return self.rho * self.length

    def wave_speeds(self):
        """``(a_transverse, a_longitudinal)`` in m/s."""
        self._need()
        return sp.sqrt(self.tension / self.rho), sp.sqrt(self.axial_stiffness / self.rho)

    def compliances(self, s):
        """Preferred-frame end compliances, m/N.

        Returns
        -------
        same, cross : list of 3 sympy expressions
            ``C^same_k`` and ``C^cross_k`` for ``k = x', y', z'``.
        """
        return self._per_axis(string_compliances, s)

    def _per_axis(self, pair, s):
        """``pair(s, K, rho, gamma/rho, l)`` for the axes ``x', y'`` (``K = T``) and ``z'`` (``K = E A``):
        the two lists of its two results."""
        self._need()
        stiff = (self.tension, self.tension, self.axial_stiffness)
        first, second = zip(*(pair(s, stiff[k], self.rho, self.gammas[k], self.length) for k in range(3)))
        return list(first), list(second)

    def conditioned_stamp(self, s):
        """``Q = [[R^T, R^T], [0, -R^T]]``, ``Z = Q^T Y Q = s^2 [[C, O], [O, 2 O]]`` in the wire frame.

        ``R`` rotates GRF components into the wire's preferred frame;
        ``C = diag(C_same)`` and ``O = diag(C_same - C_cross)`` per axis, the
        latter computed directly as ``tanh(s'l/2)/(K s')`` (``K`` the
        tension or the axial stiffness), never as a difference of nearly
        equal terms.
        """
        same, odd = self._per_axis(string_conditioned, s)
        C, O = sp.diag(*same), sp.diag(*odd)
        Rt = self.rotation.T
        Q = sp.Matrix(sp.BlockMatrix([[Rt, Rt], [sp.zeros(3, 3), -Rt]]))
        Z = s**2 * sp.Matrix(sp.BlockMatrix([[C, O], [O, 2 * O]]))
        return Q, Z

    def damping_symbols(self):
        out = set()
        for g in self.gammas:
            out |= g.free_symbols
        return out

    def _grf(self, c):
        if c[0] == c[1]:
            u = self.direction
            uu = u * u.T
            return c[0] * (sp.eye(3) - uu) + c[2] * uu
        R = self.rotation
        return R.T * sp.diag(*c) * R

    def stamp(self, s):
        same, cross = self.compliances(s)
        Ys, Yc = self._grf(same), self._grf(cross)
        Y = s**2 * sp.Matrix(sp.BlockMatrix([[Ys, Yc], [Yc, Ys]]))
        return Stamp(Y=Y, B=sp.zeros(6, 0))
