r"""Independent lumped reference model of a quadruple pendulum (24 DOF).

This module is deliberately self-contained (numpy only, sympy/mpmath only for
the optional cross-checks).  It does not use any code of the package under
test.

Model
-----
Frame (GRF): x along the beam, y transverse, z DOWN; gravity ``+g e_z`` with
``g = 9.81 m/s^2``.  Four rigid bodies (top, uim, pum, tm) hang in a chain.
Their principal axes coincide with the GRF axes at equilibrium.

Coordinates (24): for every body the CM displacement ``x, y, z`` [m] and the
small rotation angles ``roll, pitch, yaw`` [rad] about the GRF x, y, z axes
through its CM.  A body-fixed point with offset ``p`` (from the CM, in the
equilibrium orientation) is at

.. math::  r(q) = c_0 + u + R(\phi, \theta, \psi)\, p,
           \qquad R = R_z(\psi) R_y(\theta) R_x(\phi),

with exact finite rotations (linearisation ``R p ~ p + omega x p``).

Auxiliary coordinates: one vertical tip deflection ``delta`` [m] per blade
(6 blades: 2 each at the structure, the top and the uim), and the
displacements of the two structure points (6 ground coordinates, ordered
``[p_plus_y.x, .y, .z, p_minus_y.x, .y, .z]``).

Potential energy

.. math::
   V = \sum_b -m_b g z_b
       + \sum_w \tfrac12 k_w (|d_w| - l_{0,w})^2
       + \sum_j \tfrac12 k_j (\delta_j - \delta_{0,j})^2 ,

* wires: ``d_w = r_lower - r_upper``, axial stiffness
  ``k_w = E pi a^2 / l`` (``a`` wire radius, ``l`` equilibrium length) and
  rest length ``l_0 = l - t/k_w`` with the static tension ``t``;
* a wire whose upper end sits on a blade has its upper end at
  ``r_upper = (body or structure point) + delta_j e_z`` (the tip moves with
  the body horizontally and along the GRF vertical by ``delta_j``);
* blade stiffness ``k_j = 0.5 (2 pi f_c)^2 m`` per blade, rest deflection
  ``delta_0 = -(sum of vertical wire-force components on the tip)/k_j`` so
  that ``delta = 0`` is the loaded equilibrium (z down: the unloaded tip is
  above, ``delta_0 < 0``).

Statics: by symmetry all wires of a stage carry the same tension.  The
vertical component of each wire of a stage carries ``g * (mass below)/n``,
so ``t = g M_below / n * l / h`` with ``h`` the vertical extent of the wire.
The code checks that the gradient of ``V`` (= minus the net generalised
force on each body, blade and including the torques) vanishes.

Stiffness (exact Hessian at equilibrium)
----------------------------------------
With ``f(d) = 1/2 k (|d| - l_0)^2``,  ``grad f = t n`` and
``Hess f = k n n^T + (t/l) (1 - n n^T)`` at equilibrium (``n = d/l``).  The
chain rule gives, for every wire,

.. math::  H_w = J_d^T\, \mathrm{Hess} f\, J_d + \sum_k t n_k\,
           \partial^2 d_k/\partial X\partial X ,

where ``J_d`` is the Jacobian of ``d`` (columns ``e_i`` for translations,
``e_i x p`` for rotations, ``e_z`` for blade deflections, ``e_i`` for
ground displacements) and the only non-zero second derivatives are those of
``R p`` w.r.t. the angles.  From
``R = (1 + psi Lz + psi^2 Lz^2/2)(1 + theta Ly + ...)(1 + phi Lx + ...)``
(``L_i p = e_i x p``):

.. math::  \partial^2 (Rp)/\partial a_i^2 = L_i^2 p, \qquad
           \partial^2 (Rp)/\partial a_i \partial a_j = L_j L_i p \quad (i<j)

(angle order roll, pitch, yaw).  Gravity is linear in the coordinates and
the blade energies are quadratic in ``delta``.  Because the gradient
vanishes at equilibrium the resulting Hessian is independent of the choice
of the angle parametrisation.  The test file cross-checks this analytic
Hessian against a symbolic (sympy) Hessian of the literal ``V`` with exact
rotations.

The massless blade deflections are condensed statically (Schur complement),

.. math::  \tilde K = K_{aa} - K_{a\delta} K_{\delta\delta}^{-1} K_{\delta a},

``a`` = (24 body coordinates, 6 ground coordinates).  The returned ``K`` is
the 24x24 body block and ``K_qg`` the 24x6 body/ground block.  The mass
matrix is ``diag(m, m, m, Ixx, Iyy, Izz)`` per body.

Equation of motion (undamped): ``(K - w^2 M) q = -K_qg u_g + Q``.

Ground drives are defined per unit (1 m or 1 rad); a rotation ``omega``
of the structure about the GRF origin moves a structure point ``p`` by
``omega x p``.  Because both structure points lie on the y axis
(``p = (0, +-0.25, 0)``), ``ground_pitch`` moves neither point and its
transfer functions are identically zero in this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

BODY_NAMES = ("top", "uim", "pum", "tm")
DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
COORD_NAMES = [f"{b}.{d}" for b in BODY_NAMES for d in DOF_NAMES]
GROUND_NAMES = ["p_plus_y.x", "p_plus_y.y", "p_plus_y.z",
                "p_minus_y.x", "p_minus_y.y", "p_minus_y.z"]

_NG = 6           # ground coordinates (2 structure points x 3)

# Skew generators: L[i] @ p == e_i x p
_L = np.array([
    [[0, 0, 0], [0, 0, -1], [0, 1, 0]],
    [[0, 0, 1], [0, 0, 0], [-1, 0, 0]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 0]],
], dtype=float)
_EZ = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------
def _cylinder_inertia(m, r, t):
    """Principal inertias [kg m^2] of a solid cylinder with its axis along x.

    Parameters
    ----------
    m : float   mass [kg]
    r : float   radius [m]
    t : float   thickness (length along x) [m]
    """
    return (0.5 * m * r ** 2,
            m * (r ** 2 / 4.0 + t ** 2 / 12.0),
            m * (r ** 2 / 4.0 + t ** 2 / 12.0))


def quad_parameters():
    """Default parameters of the quadruple pendulum.

    Returns
    -------
    dict
        ``g`` [m/s^2]; ``bodies``: list (top to bottom) of dicts with
        ``name``, ``mass`` [kg], ``inertia`` (Ixx, Iyy, Izz) [kg m^2];
        ``stages``: list (top to bottom) of dicts describing each wire stage:

        ``length`` [m] equilibrium wire length, ``radius`` [m], ``E`` [Pa],
        ``upper_x``, ``upper_y`` [m] magnitudes of the upper attachment
        offsets (all sign combinations; an offset 0 gives one value),
        ``upper_dz`` [m] GRF-z offset of the upper ends relative to the CM of
        the upper body (for the first stage: absolute z of the structure
        points), ``lower_x``, ``lower_y``, ``lower_dz`` likewise for the lower
        body (negative = above the CM, since z is down),
        ``blade_fc`` [Hz] or None, ``blade_mass`` [kg] (mass used in
        ``k = 0.5 (2 pi f_c)^2 m``).  One blade per y side carries all wires
        of that side.
    """
    m_top, m_uim, m_pum, m_tm = 22.11, 22.011, 39.6, 39.6
    cyl = _cylinder_inertia(39.6, 0.17, 0.20)
    bodies = [
        dict(name="top", mass=m_top, inertia=(0.4558, 0.0712, 0.4547)),
        dict(name="uim", mass=m_uim, inertia=(0.5174, 0.0598, 0.5205)),
        dict(name="pum", mass=m_pum, inertia=cyl),
        dict(name="tm", mass=m_tm, inertia=cyl),
    ]
    stages = [
        dict(name="structure-top", length=0.445, radius=540e-6, E=2.2e11,
             upper_x=0.0, upper_y=0.25, upper_dz=0.0,
             lower_x=0.0, lower_y=0.09, lower_dz=-0.001,
             blade_fc=2.33, blade_mass=m_top),
        dict(name="top-uim", length=0.3085, radius=350e-6, E=2.2e11,
             upper_x=0.003, upper_y=0.20, upper_dz=0.001,
             lower_x=0.003, lower_y=0.06, lower_dz=-0.001,
             blade_fc=2.48, blade_mass=m_uim),
        dict(name="uim-pum", length=0.341, radius=310e-6, E=2.2e11,
             upper_x=0.003, upper_y=0.14, upper_dz=0.001,
             lower_x=0.003, lower_y=0.1762, lower_dz=-0.001,
             blade_fc=1.78, blade_mass=m_pum),
        dict(name="pum-tm", length=0.60, radius=200e-6, E=7e10,
             upper_x=0.015, upper_y=0.1712, upper_dz=0.001,
             lower_x=0.015, lower_y=0.1712, lower_dz=-0.001,
             blade_fc=None, blade_mass=None),
    ]
    return dict(g=9.81, bodies=bodies, stages=stages)


# ---------------------------------------------------------------------------
# geometry / statics
# ---------------------------------------------------------------------------
@dataclass
class Wire:
    """One massless wire (equilibrium data).

    ``upper_body`` is a body index or -1 (structure); ``upper_point`` is the
    offset from the upper body CM [m] (for the structure: absolute position
    of the structure point); ``ground`` the structure-point index (0: +y,
    1: -y) or None; ``blade`` the blade index or None.
    """
    stage: int
    upper_body: int
    upper_point: np.ndarray
    lower_body: int
    lower_point: np.ndarray
    k_ax: float
    length: float
    tension: float
    blade: int | None
    ground: int | None

    @property
    def rest_length(self):
        return self.length - self.tension / self.k_ax


@dataclass
class Blade:
    """Massless blade: vertical stiffness ``k`` [N/m], rest deflection
    ``delta0`` [m] and the indices of the wires hanging from its tip."""
    stage: int
    k: float
    delta0: float = 0.0
    wires: list = field(default_factory=list)


@dataclass
class QuadSystem:
    """Linearised model.  ``M``, ``K`` 24x24 [kg, kg m^2; N/m, N m/rad ...],
    ``K_qg`` 24x6 coupling to the ground coordinates ``ground_names``
    (structure-point displacements [m]); ``K_full`` the (36x36) Hessian
    before condensation over [24 q, n_blade delta, 6 ground]; ``grad`` the
    gradient of V at equilibrium (should vanish on q and delta)."""
    M: np.ndarray
    K: np.ndarray
    K_qg: np.ndarray
    names: list
    ground_names: list
    K_full: np.ndarray
    grad: np.ndarray
    cm: np.ndarray
    wires: list
    blades: list
    structure_points: np.ndarray
    params: dict
    g: float
    masses: np.ndarray

    @property
    def nq(self):
        """Number of body coordinates (24 for the quad)."""
        return 6 * len(self.masses)


def _signs(a, b):
    return (1.0, -1.0) if (a != 0.0 or b != 0.0) else (1.0,)


def _build_geometry(params):
    """CM positions, wires and blades of the equilibrium configuration."""
    g = params["g"]
    bodies = params["bodies"]
    nbody = len(bodies)
    masses = np.array([b["mass"] for b in bodies], float)
    cm = np.zeros((nbody, 3))
    wires, blades = [], []
    struct_pts = []
    z_upper_end = params["stages"][0]["upper_dz"]
    for s, st in enumerate(params["stages"]):
        upper = s - 1          # -1 = structure
        lower = s
        dx = st["lower_x"] - st["upper_x"]
        dy = st["lower_y"] - st["upper_y"]
        h = math.sqrt(st["length"] ** 2 - dx ** 2 - dy ** 2)
        if upper >= 0:
            z_upper_end = cm[upper, 2] + st["upper_dz"]
        cm[lower, 2] = z_upper_end + h - st["lower_dz"]
        sx_list = _signs(st["upper_x"], st["lower_x"])
        sy_list = (1.0, -1.0)
        n = len(sx_list) * len(sy_list)
        load = g * masses[lower:].sum() / n       # vertical component
        tension = load * st["length"] / h
        k_ax = st["E"] * math.pi * st["radius"] ** 2 / st["length"]
        blade_of_side = {}
        if st["blade_fc"] is not None:
            kb = 0.5 * (2 * math.pi * st["blade_fc"]) ** 2 * st["blade_mass"]
            for sy in sy_list:
                blade_of_side[sy] = len(blades)
                blades.append(Blade(stage=s, k=kb))
        for sy in sy_list:
            for sx in sx_list:
                up = np.array([sx * st["upper_x"], sy * st["upper_y"],
                               st["upper_dz"]])
                lo = np.array([sx * st["lower_x"], sy * st["lower_y"],
                               st["lower_dz"]])
                ground = None
                if upper < 0:
                    ground = 0 if sy > 0 else 1
                    if len(struct_pts) <= ground:
                        struct_pts.append(up.copy())
                bl = blade_of_side.get(sy)
                w = Wire(stage=s, upper_body=upper, upper_point=up,
                         lower_body=lower, lower_point=lo, k_ax=k_ax,
                         length=st["length"], tension=tension, blade=bl,
                         ground=ground)
                if bl is not None:
                    blades[bl].wires.append(len(wires))
                wires.append(w)
    # blade rest deflections: loaded equilibrium at delta = 0
    for bl in blades:
        vert = 0.0
        for iw in bl.wires:
            w = wires[iw]
            vert += w.tension * _wire_vector(w, cm)[2] / w.length
        bl.delta0 = -vert / bl.k
    return cm, wires, blades, np.array(struct_pts), masses


def _end_position(w, cm, which):
    if which == "upper":
        if w.upper_body < 0:
            return w.upper_point.copy()
        return cm[w.upper_body] + w.upper_point
    return cm[w.lower_body] + w.lower_point


def _wire_vector(w, cm):
    return _end_position(w, cm, "lower") - _end_position(w, cm, "upper")


# ---------------------------------------------------------------------------
# analytic gradient and Hessian
# ---------------------------------------------------------------------------
def _index_layout(nq, nblade):
    iq = np.arange(nq)
    idel = nq + np.arange(nblade)
    ig = nq + nblade + np.arange(_NG)
    return iq, idel, ig


def _end_jacobians(w, which, nvar, nq, nblade):
    """Jacobian (3 x nvar) and second-derivative tensor (3 x nvar x nvar)
    of a wire end position w.r.t. all variables at equilibrium."""
    J = np.zeros((3, nvar))
    D2 = np.zeros((3, nvar, nvar))
    if which == "upper":
        body, p = w.upper_body, w.upper_point
    else:
        body, p = w.lower_body, w.lower_point
    if body >= 0:
        i0 = 6 * body
        J[:, i0:i0 + 3] = np.eye(3)
        for i in range(3):
            J[:, i0 + 3 + i] = _L[i] @ p
        for i in range(3):
            for j in range(3):
                a, b = (i, j) if i <= j else (j, i)
                S = _L[b] @ _L[a]            # i==j: L_i^2 ; i<j: L_j L_i
                D2[:, i0 + 3 + i, i0 + 3 + j] = S @ p
    else:
        ig = nq + nblade + 3 * w.ground
        J[:, ig:ig + 3] = np.eye(3)
    if which == "upper" and w.blade is not None:
        J[:, nq + w.blade] = _EZ
    return J, D2


def _assemble(params):
    cm, wires, blades, spts, masses = _build_geometry(params)
    nblade = len(blades)
    nq = 6 * len(masses)
    nvar = nq + nblade + _NG
    H = np.zeros((nvar, nvar))
    grad = np.zeros(nvar)
    g = params["g"]
    for b in range(len(masses)):
        grad[6 * b + 2] += -masses[b] * g
    for w in wires:
        d = _wire_vector(w, cm)
        l = np.linalg.norm(d)
        if abs(l - w.length) > 1e-12 * w.length:
            raise RuntimeError("geometry inconsistent with wire length")
        n = d / l
        # t == k_ax (l - l0) by construction of l0; use the tension itself
        # (avoids the cancellation in l - l0 for very stiff wires)
        t = w.tension
        gf = t * n
        Hf = w.k_ax * np.outer(n, n) + (t / l) * (np.eye(3) - np.outer(n, n))
        Ju, D2u = _end_jacobians(w, "upper", nvar, nq, nblade)
        Jl, D2l = _end_jacobians(w, "lower", nvar, nq, nblade)
        Jd = Jl - Ju
        D2d = D2l - D2u
        grad += Jd.T @ gf
        H += Jd.T @ Hf @ Jd + np.einsum("k,kij->ij", gf, D2d)
    for j, bl in enumerate(blades):
        grad[nq + j] += bl.k * (0.0 - bl.delta0)
        H[nq + j, nq + j] += bl.k
    return H, grad, cm, wires, blades, spts, masses


def _mass_matrix(params):
    m = []
    for b in params["bodies"]:
        m += [b["mass"]] * 3 + list(b["inertia"])
    return np.diag(np.array(m, float))


_CACHE = {}


def quad_system(params=None):
    """Build the linearised 24-DOF model.

    Parameters
    ----------
    params : dict, optional
        As returned by :func:`quad_parameters` (default values if None).

    Returns
    -------
    QuadSystem
        Attributes ``M`` (24x24, kg and kg m^2), ``K`` (24x24, SI units:
        N/m, N/rad, N m/rad), ``K_qg`` (24x6, coupling to the structure-point
        displacements ordered ``GROUND_NAMES`` = [p_plus_y.x, .y, .z,
        p_minus_y.x, .y, .z], in N/m or N), ``names`` (24 coordinate names
        ``"top.x" ... "tm.yaw"``), ``grad`` (gradient of V at equilibrium,
        full variable set), ``K_full`` (Hessian before blade condensation),
        ``cm`` (equilibrium CM positions [m]).
    """
    if params is None:
        if "default" not in _CACHE:
            _CACHE["default"] = quad_system(quad_parameters())
        return _CACHE["default"]
    H, grad, cm, wires, blades, spts, masses = _assemble(params)
    nblade = len(blades)
    nq = 6 * len(masses)
    iq, idel, ig = _index_layout(nq, nblade)
    ia = np.concatenate([iq, ig])
    Haa = H[np.ix_(ia, ia)]
    Had = H[np.ix_(ia, idel)]
    Hdd = H[np.ix_(idel, idel)]
    Kc = Haa - Had @ np.linalg.solve(Hdd, Had.T)
    Kc = 0.5 * (Kc + Kc.T)
    K = Kc[:nq, :nq]
    Kqg = Kc[:nq, nq:]
    names = [f"{b['name']}.{d}" for b in params["bodies"] for d in DOF_NAMES]
    return QuadSystem(M=_mass_matrix(params), K=K, K_qg=Kqg,
                      names=names, ground_names=list(GROUND_NAMES),
                      K_full=H, grad=grad, cm=cm, wires=wires, blades=blades,
                      structure_points=spts, params=params, g=params["g"],
                      masses=masses)


def equilibrium_residual(params=None):
    """Gradient of V at the equilibrium restricted to body and blade
    coordinates (= minus the net force [N] / torque [N m] on each body and
    the net vertical force on each blade tip).  Should be ~1e-13."""
    sysm = quad_system(params)
    return sysm.grad[:sysm.nq + len(sysm.blades)]


# ---------------------------------------------------------------------------
# literal potential (for cross-checks with exact finite rotations)
# ---------------------------------------------------------------------------
def _rot(phi, theta, psi, cos, sin):
    cx, sx = cos(phi), sin(phi)
    cy, sy = cos(theta), sin(theta)
    cz, sz = cos(psi), sin(psi)
    Rx = [[1, 0, 0], [0, cx, -sx], [0, sx, cx]]
    Ry = [[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]
    Rz = [[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]

    def mm(A, B):
        return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)]
                for i in range(3)]
    return mm(Rz, mm(Ry, Rx))


def wire_energy_literal(w, X, cm, nq, cos, sin, sqrt):
    """Literal energy 0.5 k (|d| - l0)^2 [J] of one wire for the variable
    vector ``X`` (sequence of numbers or symbols over [nq body coordinates,
    blade deflections, 6 ground]), exact finite rotations.  ``cos, sin,
    sqrt`` select the backend (math, sympy, mpmath)."""
    nblade = len(X) - nq - _NG

    def pos(body, p, ground, blade):
        if body >= 0:
            q = X[6 * body:6 * body + 6]
            R = _rot(q[3], q[4], q[5], cos, sin)
            r = [cm[body][i] + q[i] + sum(R[i][k] * p[k] for k in range(3))
                 for i in range(3)]
        else:
            ig = nq + nblade + 3 * ground
            r = [p[i] + X[ig + i] for i in range(3)]
        if blade is not None:
            r[2] = r[2] + X[nq + blade]
        return r
    ru = pos(w.upper_body, [float(v) for v in w.upper_point], w.ground,
             w.blade)
    rl = pos(w.lower_body, [float(v) for v in w.lower_point], None, None)
    d = [rl[i] - ru[i] for i in range(3)]
    ln = sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    return 0.5 * w.k_ax * (ln - w.rest_length) ** 2


def potential_literal(X, sysm, cos=math.cos, sin=math.sin, sqrt=math.sqrt):
    """Total potential energy V(X) [J] (gravity + wires + blades) with exact
    rotations; ``X`` over [24 q, n_blade delta, 6 ground]."""
    V = 0
    for b, m in enumerate(sysm.masses):
        V = V - m * sysm.g * (sysm.cm[b][2] + X[6 * b + 2])
    for w in sysm.wires:
        V = V + wire_energy_literal(w, X, sysm.cm, sysm.nq, cos, sin, sqrt)
    for j, bl in enumerate(sysm.blades):
        V = V + 0.5 * bl.k * (X[sysm.nq + j] - bl.delta0) ** 2
    return V


def hessian_sympy(sysm):
    """Hessian and gradient of the literal V at equilibrium, obtained by
    symbolic differentiation (sympy) wire by wire.  Independent of the
    analytic chain-rule assembly (slow cross-check: about a minute).

    Returns
    -------
    H : ndarray (nvar x nvar), grad : ndarray (nvar)
    """
    import sympy as sp
    nq = sysm.nq
    nvar = nq + len(sysm.blades) + _NG
    X = sp.symbols(f"X0:{nvar}")
    H = np.zeros((nvar, nvar))
    grad = np.zeros(nvar)
    zero = {s: sp.Integer(0) for s in X}
    for w in sysm.wires:
        e = wire_energy_literal(w, X, sysm.cm, nq, sp.cos, sp.sin, sp.sqrt)
        vs = sorted(e.free_symbols, key=lambda s: X.index(s))
        idx = [X.index(s) for s in vs]
        for a, sa in enumerate(vs):
            da = sp.diff(e, sa)
            grad[idx[a]] += float(da.xreplace(zero))
            for b in range(a, len(vs)):
                val = float(sp.diff(da, vs[b]).xreplace(zero))
                H[idx[a], idx[b]] += val
                if b != a:
                    H[idx[b], idx[a]] += val
    for b, m in enumerate(sysm.masses):
        grad[6 * b + 2] += -m * sysm.g
    for j, bl in enumerate(sysm.blades):
        H[nq + j, nq + j] += bl.k
        grad[nq + j] += -bl.k * bl.delta0
    return H, grad


def _wire_variables(w, nq, nblade):
    idx = []
    for body in (w.upper_body, w.lower_body):
        if body >= 0:
            idx += list(range(6 * body, 6 * body + 6))
    if w.blade is not None:
        idx.append(nq + w.blade)
    if w.ground is not None:
        ig = nq + nblade + 3 * w.ground
        idx += [ig, ig + 1, ig + 2]
    return sorted(idx)


def hessian_mpmath(sysm, dps=40, h=1e-12):
    """Hessian and gradient of the literal V at equilibrium by central
    differences in high-precision arithmetic (mpmath, ``dps`` digits, step
    ``h``).  Truncation error ~h^2 ~1e-24 and rounding ~10^-dps/h^2 ~1e-16
    (relative), i.e. exact to double precision.  Independent of the
    analytic chain-rule assembly; ~2 s.

    Returns
    -------
    H : ndarray (nvar x nvar), grad : ndarray (nvar)
    """
    import mpmath as mp
    nblade = len(sysm.blades)
    nq = sysm.nq
    nvar = nq + nblade + _NG
    H = np.zeros((nvar, nvar))
    grad = np.zeros(nvar)
    with mp.workdps(dps):
        hh = mp.mpf(h)
        cm = [[mp.mpf(float(c)) for c in row] for row in sysm.cm]
        for w in sysm.wires:
            idx = _wire_variables(w, nq, nblade)

            def E(shift):
                X = [mp.mpf(0)] * nvar
                for i, s in shift:
                    X[i] += s
                return wire_energy_literal(w, X, cm, nq, mp.cos, mp.sin,
                                           mp.sqrt)
            e0 = E([])
            for a, ia in enumerate(idx):
                ep, em = E([(ia, hh)]), E([(ia, -hh)])
                grad[ia] += float((ep - em) / (2 * hh))
                H[ia, ia] += float((ep - 2 * e0 + em) / hh ** 2)
                for ib in idx[a + 1:]:
                    v = (E([(ia, hh), (ib, hh)]) - E([(ia, hh), (ib, -hh)])
                         - E([(ia, -hh), (ib, hh)])
                         + E([(ia, -hh), (ib, -hh)])) / (4 * hh ** 2)
                    H[ia, ib] += float(v)
                    H[ib, ia] += float(v)
    for b, m in enumerate(sysm.masses):
        grad[6 * b + 2] += -m * sysm.g
    for j, bl in enumerate(sysm.blades):
        H[nq + j, nq + j] += bl.k
        grad[nq + j] += -bl.k * bl.delta0
    return H, grad


# ---------------------------------------------------------------------------
# modes and responses
# ---------------------------------------------------------------------------
def _generalised_eig(K, M):
    mdiag = np.diag(M)
    s = 1.0 / np.sqrt(mdiag)
    A = (K * s[:, None]) * s[None, :]
    A = 0.5 * (A + A.T)
    w2, U = np.linalg.eigh(A)
    V = U * s[:, None]          # mass-normalised: V^T M V = 1
    return w2, V


def quad_modes(params=None):
    """Normal modes of the undamped model, ``K v = w^2 M v``.

    Returns
    -------
    list of (float, str, ndarray)
        Sorted by frequency: (frequency [Hz], dominant coordinate name,
        mass-normalised eigenvector (24,)).  The dominant coordinate is the
        one with the largest share of modal kinetic energy ``M_ii v_i^2``.
    """
    sysm = quad_system(params)
    w2, V = _generalised_eig(sysm.K, sysm.M)
    out = []
    mdiag = np.diag(sysm.M)
    for k in range(len(w2)):
        v = V[:, k]
        i = int(np.argmax(mdiag * v ** 2))
        if v[i] < 0:
            v = -v
        out.append((math.sqrt(max(w2[k], 0.0)) / (2 * math.pi),
                    sysm.names[i], v))
    out.sort(key=lambda r: r[0])
    return out


_FORCE_DOF = {"fx": "x", "fy": "y", "fz": "z",
              "troll": "roll", "tpitch": "pitch", "tyaw": "yaw"}


def drive_vectors(drive, params=None):
    """Ground displacement vector (6,) [m] and generalised force (24,)
    [N, N m] of a unit drive.

    Drives: ``ground_x|y|z`` (both structure points move 1 m along the GRF
    axis), ``ground_roll|pitch|yaw`` (structure rotates 1 rad about the GRF
    axis through the origin: ``u = omega x p``), ``<body>.fx|fy|fz`` (1 N at
    the CM), ``<body>.troll|tpitch|tyaw`` (1 N m about the GRF axis through
    the CM).
    """
    sysm = quad_system(params)
    ug = np.zeros(_NG)
    Q = np.zeros(sysm.nq)
    axes = {"x": 0, "y": 1, "z": 2, "roll": 0, "pitch": 1, "yaw": 2}
    if drive.startswith("ground_"):
        key = drive[len("ground_"):]
        if key not in axes:
            raise ValueError(f"unknown drive {drive!r}")
        e = np.zeros(3)
        e[axes[key]] = 1.0
        for s, p in enumerate(sysm.structure_points):
            u = e if key in ("x", "y", "z") else np.cross(e, p)
            ug[3 * s:3 * s + 3] = u
    else:
        body, _, comp = drive.partition(".")
        name = f"{body}.{_FORCE_DOF.get(comp, '?')}"
        if name not in sysm.names:
            raise ValueError(f"unknown drive {drive!r}")
        Q[sysm.names.index(name)] = 1.0
    return ug, Q


def quad_response(f, drive, output, params=None):
    """Undamped transfer function from a unit drive to one coordinate.

    Solves ``(K - w^2 M) q = -K_qg u_g + Q`` at each frequency.

    Parameters
    ----------
    f : float or array_like
        Frequencies [Hz].
    drive : str
        See :func:`drive_vectors`.
    output : str
        Coordinate name, e.g. ``"tm.x"`` [m] or ``"tm.yaw"`` [rad].

    Returns
    -------
    ndarray of complex
        Transfer function (m/m, rad/m, m/rad, rad/rad, m/N, rad/(N m), ...)
        with the shape of ``np.atleast_1d(f)``.
    """
    sysm = quad_system(params)
    ug, Q = drive_vectors(drive, params)
    rhs = -sysm.K_qg @ ug + Q
    io = sysm.names.index(output)
    fa = np.atleast_1d(np.asarray(f, float))
    out = np.empty(fa.shape, complex)
    for k, fk in np.ndenumerate(fa):
        w = 2 * math.pi * fk
        q = np.linalg.solve(sysm.K - w ** 2 * sysm.M, rhs)
        out[k] = q[io]
    return out


if __name__ == "__main__":        # pragma: no cover
    for fr, name, _ in quad_modes():
        print(f"{fr:12.6f} Hz  {name}")
    for drv, outp in [("ground_x", "tm.x"), ("ground_y", "tm.y"),
                      ("ground_z", "tm.z"), ("ground_yaw", "tm.yaw"),
                      ("tm.fx", "tm.x")]:
        h = quad_response([1.0, 10.0, 100.0], drv, outp)
        print(drv, "->", outp, " ".join(f"{abs(v):.6e}" for v in h))
