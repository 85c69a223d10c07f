"""An independent lumped model of the large-optic suspension.

A rigid cylinder on two *massless* elastic wires, written without any of
e2esus's machinery: the geometry from the tangent construction (not from the
note's closed forms), the stiffness matrix as the Hessian of the potential
energy (gravity plus two linear springs of axial stiffness ``E A / l``
pre-stretched to carry the weight), the mass matrix of the rigid body, and
the normal modes from the generalised eigenproblem.  Coordinates
``(x, y, z, roll, pitch, yaw)``: CM displacement (GRF, z down) and small
rotations about x, y, z.
"""

import numpy as np
import sympy as sp

NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


def los_geometry(h, d_p, radius):
    """Suspension points, CM and tangent attachment points (GRF, m) of the two wires."""
    centre = np.array([0.0, 0.0, d_p])
    tops, points = [], []
    for side in (-1.0, 1.0):
        top = np.array([0.0, side * h / 2, 0.0])
        v = top - centre
        dist = np.linalg.norm(v)
        alpha = np.arccos(radius / dist)
        best = None
        for sgn in (-1.0, 1.0):
            c, s = np.cos(sgn * alpha), np.sin(sgn * alpha)
            # rotate v/dist in the y-z plane
            e = np.array([0.0, c * v[1] - s * v[2], s * v[1] + c * v[2]]) / dist
            q = centre + radius * e
            if best is None or side * q[1] > side * best[1]:   # the outer tangent
                best = q
        tops.append(top)
        points.append(best)
    return tops, centre, points


def los_modes(mass, radius, length, h, d_p, axial_stiffness, g):
    """Normal modes of the lumped model.

    Returns
    -------
    freqs : ndarray
        Frequencies in Hz, ascending.
    labels : list of str
        Dominant coordinate of each mode (largest share of kinetic energy).
    extras : dict
        ``tension`` (N), ``wire_length`` (m), ``b`` (m), ``d`` (m), ``K`` and ``M``.
    """
    tops, centre, points = los_geometry(h, d_p, radius)
    I1 = mass * radius**2 / 2
    I2 = I3 = mass * (3 * radius**2 + length**2) / 12
    q = sp.symbols("x y z th et ph", real=True)
    x, y, z, th, et, ph = q
    Rx = sp.Matrix([[1, 0, 0], [0, sp.cos(th), -sp.sin(th)], [0, sp.sin(th), sp.cos(th)]])
    Ry = sp.Matrix([[sp.cos(et), 0, sp.sin(et)], [0, 1, 0], [-sp.sin(et), 0, sp.cos(et)]])
    Rz = sp.Matrix([[sp.cos(ph), -sp.sin(ph), 0], [sp.sin(ph), sp.cos(ph), 0], [0, 0, 1]])
    Rot = Rz * Ry * Rx
    cm = sp.Matrix(centre) + sp.Matrix([x, y, z])
    lengths = [float(np.linalg.norm(p - t)) for p, t in zip(points, tops)]
    # tension from the vertical balance of the symmetric pair
    uz = [(p - t)[2] / L for p, t, L in zip(points, tops, lengths)]
    tension = mass * g / (uz[0] + uz[1])
    V = -mass * g * cm[2]
    for p, t, L in zip(points, tops, lengths):
        k = axial_stiffness / L
        L0 = L - tension / k
        att = cm + Rot * sp.Matrix(p - centre)
        Lq = sp.sqrt(sum((att[i] - t[i]) ** 2 for i in range(3)))
        V += k / 2 * (Lq - L0) ** 2
    zero = {v: 0 for v in q}
    grad = np.array([float(sp.diff(V, v).subs(zero)) for v in q])
    assert np.max(np.abs(grad)) < 1e-9 * mass * g, grad
    K = np.array([[float(sp.diff(V, a, b).subs(zero)) for b in q] for a in q])
    Mm = np.diag([mass, mass, mass, I1, I2, I3])
    Mh = np.diag(1 / np.sqrt(np.diag(Mm)))
    w2, vec = np.linalg.eigh(Mh @ K @ Mh)
    freqs = np.sqrt(w2) / (2 * np.pi)
    labels = [NAMES[int(np.argmax(vec[:, k] ** 2))] for k in range(6)]
    b = centre[2] - points[0][2]
    d = points[1][1] - points[0][1]
    return freqs, labels, {"tension": tension, "wire_length": lengths[0], "b": b, "d": d, "K": K, "M": Mm}
