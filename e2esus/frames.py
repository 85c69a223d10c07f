r"""Frames: the global reference frame (GRF), preferred frames, rotations.

Conventions (note section III steps 1-5 and section IV)
-------------------------------------------------------
* The GRF is a fixed right-handed Cartesian frame.  As in the note's mirror
  model its ``z`` axis points **down**, along gravity, so a body hanging
  below its suspension points has the larger ``z``; gravity is ``(0, 0, +g)``.
* A rotation matrix ``R`` "from frame A to frame B" maps components:
  ``[v]_B = R [v]_A``.  Its rows are the axes of B written in A.
* Every element has a preferred frame where its Green's functions are
  simplest.  Forces are rotated into it (``R F``), accelerations rotated back
  (``R^T a``), so an element with the diagonal preferred-frame compliance
  ``C`` has the GRF accelerance ``s^2 R^T C R`` (note eqs. 81-83).
* The preferred frame of a wire has ``z'`` along the wire from its top end to
  its bottom end (the longitudinal coordinate of eqs. 45-53 runs from
  ``z = 0`` at the top to ``z = l`` at the bottom).  Its ``x'`` axis is the GRF
  ``x`` axis with its ``z'`` component removed (the GRF ``y`` axis if the wire
  is nearly along ``x``), and ``y' = z' \times x'``.  For the note's wires in
  the ``y``-``z`` plane this gives exactly its eqs. (76)-(77).
"""

from __future__ import annotations

import sympy as sp

__all__ = ["skew", "kardan", "wire_frame", "vector"]


def vector(values):
    """A 3x1 ``sympy.Matrix`` from three numbers or expressions."""
    vals = list(values)
    if len(vals) != 3:
        raise ValueError(f"a vector needs three components, got {len(vals)}")
    return sp.Matrix([sp.sympify(v) for v in vals])


def skew(v):
    r"""The antisymmetric matrix ``A(v)`` of note eq. (104): ``A(v) w = v \times w``.

    Parameters
    ----------
    v : sequence of 3 sympy expressions

    Returns
    -------
    sympy.Matrix
        3x3, same unit as ``v``.
    """
    x, y, z = list(v)
    return sp.Matrix([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def kardan(roll, pitch, yaw):
    r"""Rotation from the GRF to a frame turned by Kardan angles (note appendix B).

    The turned frame is reached by a rotation ``yaw`` about ``z``, then
    ``roll`` about the new ``x``, then ``pitch`` about the newest ``y``
    (note Fig. 22); the matrix is ``B(pitch) C(roll) D(yaw)`` of eqs.
    (B11)-(B13), i.e. ``R_b2s^T``.  To first order it is ``1 - epsilon`` with
    ``epsilon`` of eq. (56).

    Parameters
    ----------
    roll, pitch, yaw : sympy expressions
        Angles in rad.

    Returns
    -------
    sympy.Matrix
        3x3 rotation matrix, ``[v]_turned = R [v]_GRF``.
    """
    ct, st = sp.cos(roll), sp.sin(roll)
    ce, se = sp.cos(pitch), sp.sin(pitch)
    cp, sp_ = sp.cos(yaw), sp.sin(yaw)
    B = sp.Matrix([[ce, 0, -se], [0, 1, 0], [se, 0, ce]])
    C = sp.Matrix([[1, 0, 0], [0, ct, st], [0, -st, ct]])
    D = sp.Matrix([[cp, sp_, 0], [-sp_, cp, 0], [0, 0, 1]])
    return B * C * D


def wire_frame(top, bottom, numeric_direction=None):
    r"""Preferred frame of a straight wire from its equilibrium end positions.

    Parameters
    ----------
    top, bottom : sympy.Matrix
        GRF positions (m) of the wire's top (``z' = 0``) and bottom
        (``z' = l``) ends, 3x1, possibly symbolic.
    numeric_direction : sequence of 3 floats, optional
        The numeric value of the unit vector top -> bottom, used only to pick
        the reference axis for ``x'`` (GRF ``x``, or GRF ``y`` if the wire is
        within 25 degrees of ``x``).

    Returns
    -------
    R : sympy.Matrix
        3x3 rotation from the GRF to the wire's preferred frame (rows
        ``x'``, ``y'``, ``z'`` in GRF components).
    length : sympy expression
        ``|bottom - top|`` in m.
    u : sympy.Matrix
        Unit vector from top to bottom (GRF components).
    """
    delta = bottom - top
    length = sp.sqrt(sum(c**2 for c in delta))
    u = delta / length
    ref = sp.Matrix([1, 0, 0])
    if numeric_direction is not None and abs(float(numeric_direction[0])) > 0.9:
        ref = sp.Matrix([0, 1, 0])
    proj = ref - (ref.dot(u)) * u
    # |proj|^2 = 1 - (ref.u)^2
    ex = proj / sp.sqrt(1 - ref.dot(u) ** 2)
    ey = u.cross(ex)
    R = sp.Matrix.vstack(ex.T, ey.T, u.T)
    return R, length, u
