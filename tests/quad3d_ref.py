r"""
Independent reference model: 3-D quadruple pendulum with cantilever blade springs.

This module is written from the physics alone (it does not import or mirror the
package under test).  It builds the *literal* potential energy of the chain with
exact finite rotations, derives its exact Hessian at the loaded equilibrium
analytically, condenses the massless blade-tip coordinates statically and
provides eigenfrequencies and ground-to-body transfer functions.

Frame and coordinates
---------------------
GRF: x along the beam, y transverse, z DOWN (gravity :math:`+g\,\hat e_z`).
Angles roll/pitch/yaw are right-handed about the GRF x/y/z axes.  A body (or
the structure) with angles :math:`\theta=(\alpha,\beta,\gamma)` has the exact
rotation matrix

.. math::  R(\theta) = R_z(\gamma)\,R_y(\beta)\,R_x(\alpha).

(Any parameterisation with the same Jacobian at :math:`\theta=0` gives the same
Hessian at equilibrium because the gradient with respect to the body
coordinates vanishes there; the structure--body block is also invariant since
it only involves first derivatives of the structure rotation.)

Generalised coordinates, 36 in total (``Q``):

* ``Q[0:24]``   bodies top, uim, pum, tm, each ``(x, y, z, roll, pitch, yaw)``
  (m, rad), displacements of the CM from equilibrium;
* ``Q[24:30]``  blade tip deflections ``delta`` (m) of blade1_+y, blade1_-y,
  blade2_+y, blade2_-y, blade3_+y, blade3_-y, from their loaded equilibrium;
* ``Q[30:36]``  structure ``(tx, ty, tz, ax, ay, az)``: a structure point
  :math:`p` goes to :math:`R(a)\,p + t`.

Kinematics of a wire end
------------------------
A wire end with body-frame point :math:`p` (point at loaded equilibrium,
measured from the carrier's CM, or from the GRF origin for the structure) on
carrier :math:`C` (centre :math:`c_C`, displacement :math:`u_C`, angles
:math:`\theta_C`) is at

.. math::  r = c_C + u_C + R(\theta_C)\,p                   \quad\text{(no blade)}

.. math::  r = c_C + u_C + R(\theta_C)\,(p + \delta\,e)      \quad\text{(blade, ``blade_frame="body"``)}

.. math::  r = c_C + u_C + R(\theta_C)\,p + \delta\,\hat e_z  \quad\text{(blade, ``blade_frame="ground"``)}

with :math:`e = \hat e_z = (0,0,1)` the blade's compliant axis, fixed in the
carrier in the "body" variant (it turns with the carrier; blade1 with the
structure) and fixed in the GRF in the simplified "ground" variant.

Derivatives at :math:`Q=0` (:math:`R=I`, :math:`\delta=0`):

.. math::
   \partial r/\partial u = I,\qquad
   \partial r/\partial\theta_i = \hat e_i\times p,\qquad
   \partial r/\partial\delta = e,

.. math::
   \partial^2 r/\partial\theta_i\partial\theta_j = [\hat e_j]_\times[\hat e_i]_\times\,p
   \quad (i\le j,\ \text{order } R_zR_yR_x),

.. math::
   \partial^2 r/\partial\theta_i\,\partial\delta =
   \partial R/\partial\theta_i\big|_0\, e = \hat e_i\times e
   \quad\text{("body")},\qquad = 0 \quad\text{("ground")}.

All other second derivatives vanish.

Potential
---------
.. math::
   V(Q) = -\sum_B m_B g\,(c_{Bz}+u_{Bz})
          + \sum_w \tfrac12 k_w (|w| - l_{0w})^2
          + \sum_b \tfrac12 k_b (\delta_b - \delta_{0b})^2,

with :math:`w = r_\text{lower} - r_\text{upper}`, :math:`k_w = E\pi r^2/l`,
:math:`l_{0w} = l_w - t_w/k_w`, static tension
:math:`t_k = g M_\text{below}/n_k \cdot l_k/\text{drop}_k`, and
:math:`\delta_{0b} = -\sum_{w\in b} t_w n_{wz}/k_b` (minus the static vertical
load over :math:`k_b`), so that :math:`\nabla V(0)` vanishes in all body and
blade coordinates (checked numerically in :func:`selfcheck`).

Hessian
-------
For one wire with unit vector :math:`n = w/L`, tension :math:`t = k(L-l_0)`
and :math:`G = \partial w/\partial Q` (3 x 36),

.. math::
   \partial^2 V_w = k\,G^T n n^T G + \frac{t}{L}\,G^T (I - n n^T)\,G
                    + t\, n\cdot\partial^2 w ,

the three terms being the axial (elastic) stiffness, the transverse
"string" stiffness of the pre-tensioned wire, and the curvature terms of the
kinematics.  Gravity is linear in :math:`Q` and contributes nothing; each
blade adds :math:`k_b` on its diagonal.

Blade/rotation cross term.  For a wire whose upper end sits on blade
:math:`b` carried by :math:`C`, :math:`\partial^2 w/\partial\theta_{Ci}\partial\delta_b
= -\hat e_i\times e`, hence

.. math::
   \frac{\partial^2 V}{\partial\theta_{Ci}\,\partial\delta_b} \ni
   -t\,n\cdot(\hat e_i\times e) = -t\,\hat e_i\cdot(e\times n).

With :math:`e=\hat e_z` and :math:`n=(0,n_y,n_z)` (wires inclined only in
y-z), :math:`e\times n = -n_y\hat e_x`, so the only non-zero entry is the
roll one, :math:`+t\,n_y` per wire: when the carrier rolls by
:math:`\alpha` the compliant axis tilts by :math:`\alpha` about x and the
static *transverse* component :math:`t n_y` of the wire pull acquires a
component :math:`\alpha\,t n_y` along the blade axis (a generalised force on
:math:`\delta` linear in :math:`\alpha`).  The +y and -y blades get opposite
signs, so the term couples the carrier's roll with the antisymmetric blade
motion :math:`\delta_+ - \delta_-`.  It vanishes when the static wire force is
along :math:`e` (vertical wires) and its effect after condensation is
:math:`O(1/k_b)` (rigid blades).  For blade1 the carrier is the structure, so
the term appears in the structure-roll coupling ``Kqg[:, 3]``.

Condensation
------------
Partition :math:`H` into bodies q (24), blades d (6), structure s (6):

.. math::
   K = H_{qq} - H_{qd}H_{dd}^{-1}H_{dq},\qquad
   K_{qg} = H_{qs} - H_{qd}H_{dd}^{-1}H_{ds},

:math:`M = \mathrm{diag}(m,m,m,I_{xx},I_{yy},I_{zz})` per body; modes from
:math:`K v = \omega^2 M v`, transfer from
:math:`(K-\omega^2 M)\,q = -K_{qg}\,g`.

Run ``python quad3d_blade_ref.py`` to execute :func:`selfcheck` and print the
frequencies and transfer functions.
"""

import numpy as np
import scipy.linalg as sla

__all__ = ["params", "QuadRef", "selfcheck", "BODIES", "DOFS", "DRIVES",
           "COORD_NAMES", "BLADES"]

BODIES = ("top", "uim", "pum", "tm")
DOFS = ("x", "y", "z", "roll", "pitch", "yaw")
COORD_NAMES = tuple(f"{b}.{d}" for b in BODIES for d in DOFS)
BLADES = ("blade1_+y", "blade1_-y", "blade2_+y", "blade2_-y",
          "blade3_+y", "blade3_-y")
DRIVES = ("ground_x", "ground_y", "ground_z",
          "ground_roll", "ground_pitch", "ground_yaw")

_NQ, _ND, _NS = 24, 6, 6
_N = _NQ + _ND + _NS
_IB = _NQ           # first blade index in Q
_IS = _NQ + _ND     # first structure index in Q
_STRUCT = -1        # carrier id of the structure


# ----------------------------------------------------------------------------
# parameters
# ----------------------------------------------------------------------------
def params():
    """Default parameters (SI units), as a flat dict.

    Returns
    -------
    dict
        Keys and units:

        * ``m_top, m_uim, m_pum, m_tm`` : masses (kg)
        * ``Ixx_<b>, Iyy_<b>, Izz_<b>`` : principal inertias (kg m^2) for
          ``<b>`` in top, uim, pum, tm.  pum/tm values are the solid
          cylinder (axis x) values from ``R_<b>``, ``L_<b>``; if a caller
          overrides the mass or cylinder size of pum/tm but none of its
          inertias, :class:`QuadRef` recomputes them.
        * ``R_pum, L_pum, R_tm, L_tm`` : cylinder radius and thickness (m)
        * ``l1..l4`` : loaded wire lengths (m)
        * ``r1..r4`` : wire radii (m); ``E1..E4`` : Young's moduli (Pa)
        * ``y1u, y1l, ..., y4u, y4l`` : half separations in y of upper/lower
          wire ends (m)
        * ``x2, x3, x4`` : half separations in x (m) (stage 1 has x = 0)
        * ``d`` : vertical offset of wire ends from the CMs (m)
        * ``g`` : gravitational acceleration (m/s^2)
        * ``f_blade1..3`` : blade characteristic frequencies (Hz), stiffness
          ``k_b = 0.5 (2 pi f)^2 m`` with m = m_top, m_uim, m_pum.
    """
    m_pum = m_tm = 39.6
    R, L = 0.17, 0.20
    p = dict(
        m_top=22.11, m_uim=22.011, m_pum=m_pum, m_tm=m_tm,
        Ixx_top=0.4558, Iyy_top=0.0712, Izz_top=0.4547,
        Ixx_uim=0.5174, Iyy_uim=0.0598, Izz_uim=0.5205,
        R_pum=R, L_pum=L, R_tm=R, L_tm=L,
        l1=0.445, l2=0.3085, l3=0.341, l4=0.60,
        r1=540e-6, r2=350e-6, r3=310e-6, r4=200e-6,
        E1=2.2e11, E2=2.2e11, E3=2.2e11, E4=7.0e10,
        y1u=0.25, y1l=0.09, y2u=0.20, y2l=0.06,
        y3u=0.14, y3l=0.1762, y4u=0.1712, y4l=0.1712,
        x2=0.003, x3=0.003, x4=0.015,
        d=0.001, g=9.81,
        f_blade1=2.33, f_blade2=2.48, f_blade3=1.78,
    )
    for b in ("pum", "tm"):
        p.update(_cyl_inertia(p[f"m_{b}"], p[f"R_{b}"], p[f"L_{b}"], b))
    return p


def _cyl_inertia(m, R, L, b):
    """Solid cylinder with axis along x: (Ixx, Iyy, Izz) in kg m^2."""
    return {f"Ixx_{b}": m * R**2 / 2.0,
            f"Iyy_{b}": m * (3 * R**2 + L**2) / 12.0,
            f"Izz_{b}": m * (3 * R**2 + L**2) / 12.0}


def _resolve(overrides):
    p = params()
    ov = dict(overrides or {})
    unknown = set(ov) - set(p)
    if unknown:
        raise KeyError(f"unknown parameter(s): {sorted(unknown)}")
    p.update(ov)
    for b in ("pum", "tm"):
        geo = {f"m_{b}", f"R_{b}", f"L_{b}"} & set(ov)
        inert = {f"Ixx_{b}", f"Iyy_{b}", f"Izz_{b}"} & set(ov)
        if geo and not inert:
            p.update(_cyl_inertia(p[f"m_{b}"], p[f"R_{b}"], p[f"L_{b}"], b))
    return p


# ----------------------------------------------------------------------------
# rotations (exact, complex-safe for complex-step differentiation)
# ----------------------------------------------------------------------------
def _skew(v):
    return np.array([[0.0, -v[2], v[1]],
                     [v[2], 0.0, -v[0]],
                     [-v[1], v[0], 0.0]])


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.result_type(a, float))


def _ry(b):
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.result_type(b, float))


def _rz(g):
    c, s = np.cos(g), np.sin(g)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.result_type(g, float))


def _drx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[0, 0, 0], [0, -s, -c], [0, c, -s]], dtype=np.result_type(a, float))


def _dry(b):
    c, s = np.cos(b), np.sin(b)
    return np.array([[-s, 0, c], [0, 0, 0], [-c, 0, -s]], dtype=np.result_type(b, float))


def _drz(g):
    c, s = np.cos(g), np.sin(g)
    return np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0]], dtype=np.result_type(g, float))


def rot(th):
    """Exact rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll).

    Parameters
    ----------
    th : array_like, shape (3,)
        (roll, pitch, yaw) in rad; may be complex (complex-step use).
    """
    a, b, g = th
    return _rz(g) @ _ry(b) @ _rx(a)


def drot(th):
    """Partial derivatives [dR/droll, dR/dpitch, dR/dyaw] of :func:`rot`."""
    a, b, g = th
    Rx, Ry, Rz = _rx(a), _ry(b), _rz(g)
    return [Rz @ Ry @ _drx(a), Rz @ _dry(b) @ Rx, _drz(g) @ Ry @ Rx]


_E = np.eye(3)
_SK = [_skew(_E[i]) for i in range(3)]


def _d2rot0(i, j):
    """Second derivative of R = Rz Ry Rx at 0 w.r.t. angles i, j."""
    lo, hi = min(i, j), max(i, j)
    return _SK[hi] @ _SK[lo]


# ----------------------------------------------------------------------------
# the model
# ----------------------------------------------------------------------------
class QuadRef:
    """Reference linear model of the 3-D blade-spring quadruple pendulum.

    Parameters
    ----------
    overrides : dict, optional
        Parameter overrides (keys of :func:`params`), e.g.
        ``{"f_blade1": 3000, "f_blade2": 3000, "f_blade3": 3000}``.
    blade_frame : {"body", "ground"}
        "body": each blade's compliant axis is fixed in its carrier (the
        physical model).  "ground": simplified variant, the axis stays the
        GRF vertical.

    Attributes
    ----------
    p : dict
        Resolved parameters.
    K : ndarray, shape (24, 24)
        Condensed stiffness (N/m, N/rad, N m/m, N m/rad) over the body
        coordinates ``COORD_NAMES``.
    M : ndarray, shape (24, 24)
        Mass matrix diag(m, m, m, Ixx, Iyy, Izz) per body (kg, kg m^2).
    Kqg : ndarray, shape (24, 6)
        Condensed coupling of body coordinates to the structure coordinates
        (tx, ty, tz, ax, ay, az) (N/m, N/rad, N m/m, N m/rad).
    H : ndarray, shape (36, 36)
        Full analytic Hessian of V at equilibrium (bodies, blades, structure).
    z_cm : ndarray, shape (4,)
        Equilibrium CM depths below the suspension points (m).
    wires : list of dict
        Wire data (carriers, points, blade, k, t, l, l0).
    k_blade, delta0 : ndarray, shape (6,)
        Blade stiffness (N/m) and unloaded tip offset (m) per blade.
    """

    def __init__(self, overrides=None, blade_frame="body"):
        if blade_frame not in ("body", "ground"):
            raise ValueError("blade_frame must be 'body' or 'ground'")
        self.blade_frame = blade_frame
        self.p = _resolve(overrides)
        self._geometry()
        self.H = self._hessian0()
        self._condense()

    # ---------------------------------------------------------------- setup
    def _geometry(self):
        p = self.p
        d = p["d"]
        g = p["g"]
        self.masses = np.array([p[f"m_{b}"] for b in BODIES])
        self.inertias = np.array([[p[f"I{a}_{b}"] for a in ("xx", "yy", "zz")]
                                  for b in BODIES])
        drop = np.array([np.sqrt(p[f"l{k}"]**2 - (p[f"y{k}u"] - p[f"y{k}l"])**2)
                         for k in (1, 2, 3, 4)])
        self.drop = drop
        z = np.zeros(4)
        z[0] = drop[0] + d
        for i in (1, 2, 3):
            z[i] = z[i - 1] + d + drop[i] + d
        self.z_cm = z
        self.centres = [np.array([0.0, 0.0, zi]) for zi in z]

        m_below = [self.masses[k:].sum() for k in range(4)]
        fb = [p["f_blade1"], p["f_blade2"], p["f_blade3"]]
        mb = [p["m_top"], p["m_uim"], p["m_pum"]]
        kb = [0.5 * (2 * np.pi * f)**2 * m for f, m in zip(fb, mb)]
        self.k_blade = np.repeat(kb, 2).astype(float)

        wires = []
        for k in (1, 2, 3, 4):
            l = p[f"l{k}"]
            kw = p[f"E{k}"] * np.pi * p[f"r{k}"]**2 / l
            yu, yl = p[f"y{k}u"], p[f"y{k}l"]
            if k == 1:
                xs, zu = (0.0,), 0.0
            else:
                xk = p[f"x{k}"]
                xs, zu = (xk, -xk), d
            n_k = 2 * len(xs)
            t = g * m_below[k - 1] / n_k * l / drop[k - 1]
            upper = _STRUCT if k == 1 else k - 2
            lower = k - 1
            for sy in (+1, -1):
                blade = None if k == 4 else 2 * (k - 1) + (0 if sy > 0 else 1)
                for x in xs:
                    wires.append(dict(
                        stage=k, upper=upper, lower=lower, blade=blade,
                        p_up=np.array([x, sy * yu, zu]),
                        p_low=np.array([x, sy * yl, -d]),
                        k=kw, t=t, l=l, l0=l - t / kw))
        self.wires = wires
        # static blade loads and unloaded offsets (from the equilibrium geometry)
        load = np.zeros(6)
        for w in wires:
            if w["blade"] is not None:
                r_up = self._pos0(w["upper"], w["p_up"])
                r_lo = self._pos0(w["lower"], w["p_low"])
                v = r_lo - r_up
                load[w["blade"]] += w["t"] * v[2] / np.sqrt(v @ v)
        self._load = load
        self.delta0 = -load / self.k_blade

    def _pos0(self, carrier, pt):
        return pt.copy() if carrier == _STRUCT else self.centres[carrier] + pt

    @staticmethod
    def _idx(carrier):
        """(translation indices, rotation indices) of a carrier in Q."""
        base = _IS if carrier == _STRUCT else 6 * carrier
        return np.arange(base, base + 3), np.arange(base + 3, base + 6)

    # ------------------------------------------------- literal potential (any Q)
    def _end(self, Q, carrier, pt, blade):
        """Exact position r(Q) of a wire end and its Jacobian (3 x 36)."""
        ti, ri = self._idx(carrier)
        c = np.zeros(3) if carrier == _STRUCT else self.centres[carrier]
        th = Q[ri]
        R = rot(th)
        dR = drot(th)
        J = np.zeros((3, _N), dtype=Q.dtype)
        J[:, ti] = np.eye(3)
        ez = _E[2]
        pp = pt.astype(Q.dtype)
        extra = np.zeros(3, dtype=Q.dtype)
        if blade is not None:
            dl = Q[_IB + blade]
            if self.blade_frame == "body":
                pp = pp + dl * ez
                J[:, _IB + blade] = R @ ez
            else:
                extra = dl * ez
                J[:, _IB + blade] = ez
        r = c + Q[ti] + R @ pp + extra
        for j in range(3):
            J[:, ri[j]] = dR[j] @ pp
        return r, J

    def potential(self, Q):
        """Literal potential V(Q) (J) with exact rotations.

        Parameters
        ----------
        Q : ndarray, shape (36,)
            Bodies (24), blade deflections (6), structure (6); see module doc.
        """
        Q = np.asarray(Q)
        g = self.p["g"]
        V = 0.0
        for b in range(4):
            V = V - self.masses[b] * g * (self.centres[b][2] + Q[6 * b + 2])
        for w in self.wires:
            ru, _ = self._end(Q, w["upper"], w["p_up"], w["blade"])
            rl, _ = self._end(Q, w["lower"], w["p_low"], None)
            v = rl - ru
            L = np.sqrt(v @ v)
            V = V + 0.5 * w["k"] * (L - w["l0"])**2
        dl = Q[_IB:_IS]
        V = V + 0.5 * np.sum(self.k_blade * (dl - self.delta0)**2)
        return V

    def gradient(self, Q):
        """Analytic gradient dV/dQ (36,) of :meth:`potential` at any Q.

        Complex-analytic (no abs/conj), so it can be complex-step
        differentiated.  Units: N for translations/blades, N m for angles.
        """
        Q = np.asarray(Q)
        g = self.p["g"]
        G = np.zeros(_N, dtype=Q.dtype)
        for b in range(4):
            G[6 * b + 2] -= self.masses[b] * g
        for w in self.wires:
            ru, Ju = self._end(Q, w["upper"], w["p_up"], w["blade"])
            rl, Jl = self._end(Q, w["lower"], w["p_low"], None)
            v = rl - ru
            L = np.sqrt(v @ v)
            t = w["k"] * (L - w["l0"])
            G = G + t * ((v / L) @ (Jl - Ju))
        G[_IB:_IS] += self.k_blade * (Q[_IB:_IS] - self.delta0)
        return G

    # ------------------------------------------------ analytic Hessian at Q = 0
    def _end_derivs0(self, carrier, pt, blade):
        """Jacobian (3 x 36) and list of second derivatives ((a, b), vec3)
        of a wire end at Q = 0."""
        ti, ri = self._idx(carrier)
        J = np.zeros((3, _N))
        J[:, ti] = np.eye(3)
        for j in range(3):
            J[:, ri[j]] = np.cross(_E[j], pt)
        sec = []
        for i in range(3):
            for j in range(i, 3):
                sec.append(((ri[i], ri[j]), _d2rot0(i, j) @ pt))
        if blade is not None:
            e = _E[2]
            J[:, _IB + blade] = e
            if self.blade_frame == "body":
                for i in range(3):
                    sec.append(((ri[i], _IB + blade), np.cross(_E[i], e)))
        return J, sec

    def _hessian0(self):
        H = np.zeros((_N, _N))
        I3 = np.eye(3)
        for w in self.wires:
            Ju, su = self._end_derivs0(w["upper"], w["p_up"], w["blade"])
            Jl, sl = self._end_derivs0(w["lower"], w["p_low"], None)
            v = self._pos0(w["lower"], w["p_low"]) - self._pos0(w["upper"], w["p_up"])
            L = np.sqrt(v @ v)
            n = v / L
            t = w["k"] * (L - w["l0"])
            Gm = Jl - Ju
            P = I3 - np.outer(n, n)
            H += w["k"] * np.outer(n @ Gm, n @ Gm) + (t / L) * Gm.T @ P @ Gm
            for sign, sec in ((+1.0, sl), (-1.0, su)):
                for (a, b), vec in sec:
                    val = sign * t * (n @ vec)
                    H[a, b] += val
                    if a != b:
                        H[b, a] += val
        H[_IB:_IS, _IB:_IS] += np.diag(self.k_blade)
        return H

    def _condense(self):
        H = self.H
        q, dd, s = slice(0, _NQ), slice(_IB, _IS), slice(_IS, _N)
        X = sla.solve(H[dd, dd], np.hstack([H[dd, q], H[dd, s]]), assume_a="sym")
        self.K = H[q, q] - H[q, dd] @ X[:, :_NQ]
        self.Kqg = H[q, s] - H[q, dd] @ X[:, _NQ:]
        self.M = np.diag(np.concatenate([[m, m, m, *I]
                                         for m, I in zip(self.masses, self.inertias)]))

    # ------------------------------------------------------------- results
    def modes(self):
        """Eigen-analysis of K v = w^2 M v.

        Returns
        -------
        f : ndarray, shape (24,)
            Eigenfrequencies (Hz), sorted ascending.
        V : ndarray, shape (24, 24)
            Mass-normalised mode shapes (columns), V.T M V = I.
        dominant : list of str
            Coordinate name with the largest kinetic-energy fraction
            M_ii V_ij^2 for each mode.
        """
        K = self.K
        asym = np.max(np.abs(K - K.T)) / np.max(np.abs(K))
        assert asym < 1e-12, f"K not symmetric (rel. asymmetry {asym:.2e})"
        Ks = 0.5 * (K + K.T)
        w2, V = sla.eigh(Ks, self.M)
        order = np.argsort(w2)
        w2, V = w2[order], V[:, order]
        f = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
        frac = np.diag(self.M)[:, None] * V**2
        dom = [COORD_NAMES[i] for i in np.argmax(frac, axis=0)]
        return f, V, dom

    def frequencies(self):
        """The 24 eigenfrequencies (Hz), sorted ascending.

        A negative value would flag a negative eigenvalue w^2 (instability)
        as -sqrt(|w^2|)/(2 pi).
        """
        return self.modes()[0]

    def transfer(self, f, drive):
        """Undamped response of all body coordinates to a unit ground drive.

        Parameters
        ----------
        f : array_like
            Frequencies (Hz).
        drive : str
            One of ``DRIVES``: "ground_x", "ground_y", "ground_z" (unit
            structure translation, m), "ground_roll", "ground_pitch",
            "ground_yaw" (unit structure rotation about the GRF x/y/z axes
            through the GRF origin, rad).

        Returns
        -------
        ndarray, complex, shape (len(f), 24)
            Body coordinates (m or rad) per unit drive (m or rad), solving
            (K - w^2 M) q = -Kqg g, w = 2 pi f.

        Notes
        -----
        With the nominal geometry "ground_pitch" gives an identically zero
        response: the stage-1 wire tops (0, +-y1u, 0) lie on the rotation
        axis and the static wire forces have no x component, so neither the
        tip positions nor (to first order) the tilted blade1 axis act on the
        chain.
        """
        if drive not in DRIVES:
            raise ValueError(f"drive must be one of {DRIVES}")
        j = DRIVES.index(drive)
        rhs = -self.Kqg[:, j].astype(complex)
        f = np.atleast_1d(np.asarray(f, dtype=float))
        out = np.empty((f.size, _NQ), dtype=complex)
        for i, fi in enumerate(f):
            w = 2 * np.pi * fi
            out[i] = np.linalg.solve(self.K - w**2 * self.M, rhs)
        return out

    def blade_static_loads(self):
        """Static vertical load carried by each blade (N).

        Returns
        -------
        dict
            ``{blade name: load}``; equals g times the mass hanging below the
            blade, divided by 2 (two blades per stage).
        """
        return dict(zip(BLADES, self._load.tolist()))


# ----------------------------------------------------------------------------
# self-check
# ----------------------------------------------------------------------------
def _fd_hessians(model, h_cd=1e-6, h_cs=1e-30):
    """Hessian of the literal potential at 0 by (i) complex-step and
    (ii) central differences of the literal analytic gradient."""
    Hcs = np.zeros((_N, _N))
    Hcd = np.zeros((_N, _N))
    for j in range(_N):
        e = np.zeros(_N)
        e[j] = 1.0
        Hcs[:, j] = np.imag(model.gradient(1j * h_cs * e)) / h_cs
        Hcd[:, j] = (model.gradient(h_cd * e) - model.gradient(-h_cd * e)) / (2 * h_cd)
    return Hcs, Hcd


def _condensed(H):
    q, dd, s = slice(0, _NQ), slice(_IB, _IS), slice(_IS, _N)
    X = np.linalg.solve(H[dd, dd], np.hstack([H[dd, q], H[dd, s]]))
    return H[q, q] - H[q, dd] @ X[:, :_NQ], H[q, s] - H[q, dd] @ X[:, _NQ:]


def match_modes(a, b):
    """Pair the modes of two models by maximum MAC (assignment problem).

    Parameters
    ----------
    a, b : QuadRef
        Models with the same mass matrix.

    Returns
    -------
    fa, fb : ndarray, shape (24,)
        Frequencies (Hz) of ``a`` (sorted) and of the matched modes of ``b``.
    mac : ndarray, shape (24,)
        Modal assurance criterion of each pair, |va^T M vb|^2 (mass-normalised).
    dom_a, dom_b : list of str
        Dominant coordinates of the paired modes.
    """
    from scipy.optimize import linear_sum_assignment
    fa, Va, da = a.modes()
    fb, Vb, db = b.modes()
    mac = np.abs(Va.T @ a.M @ Vb)**2
    _, col = linear_sum_assignment(-mac)
    return fa, fb[col], mac[np.arange(_NQ), col], da, [db[c] for c in col]


def _freqs_of(K, M):
    w2 = sla.eigh(0.5 * (K + K.T), M, eigvals_only=True)
    return np.sort(np.sqrt(np.abs(w2)) / (2 * np.pi))


def selfcheck(verbose=True):
    """Verify the reference model.

    Checks
    ------
    (a) zero gradient of the literal potential at equilibrium, in all body
        and blade coordinates (forces N, torques N m, blade forces N);
        gradient code checked against central differences of V;
    (b) analytic Hessian vs complex-step and central-difference Hessians of
        the literal potential (exact rotations), both blade_frame variants;
        stated accuracy: complex-step max|dH|/max|H| < 1e-11, central
        differences < 1e-7; condensed K/Kqg and frequencies likewise;
    (c) physical limits: rigid blades and all-vertical wires make the two
        blade_frame variants agree: vertical wires to rounding (< 1e-12);
        rigid blades to O(1/k_b): < 1e-6 at f_blade = 3000 Hz (measured
        ~2e-7), < 1e-8 at 30000 Hz, with ratio ~100 between the two; K symmetric, all (in particular the
        6 lowest) frequencies positive, and static ground translations / yaw
        give a rigid-body response.

    Returns
    -------
    dict
        Numbers from each check.
    """
    res = {}
    say = print if verbose else (lambda *a, **k: None)
    for bf in ("body", "ground"):
        m = QuadRef(blade_frame=bf)
        g0 = m.gradient(np.zeros(_N))
        scale = m.masses.sum() * m.p["g"]
        gmax = np.max(np.abs(g0[:_IS]))
        res[f"grad0_{bf}"] = gmax
        say(f"[a] {bf:6s}: max|dV/dQ| at equilibrium over bodies+blades = {gmax:.3e} "
            f"(scale m_tot g = {scale:.1f} N) -> rel {gmax / scale:.2e}")
        assert gmax / scale < 1e-12
        # gradient code vs central differences of the literal V at a random Q
        rng = np.random.default_rng(1)
        Qr = 1e-3 * rng.standard_normal(_N)
        gr = m.gradient(Qr)
        h = 1e-6
        gfd = np.array([(m.potential(Qr + h * e) - m.potential(Qr - h * e)) / (2 * h)
                        for e in np.eye(_N)])
        egr = np.max(np.abs(gr - gfd)) / np.max(np.abs(gr))
        res[f"grad_vs_fdV_{bf}"] = egr
        say(f"[a] {bf:6s}: gradient vs central diff. of V at random Q: rel {egr:.2e}")
        assert egr < 1e-6

        Hcs, Hcd = _fd_hessians(m)
        Hn = np.max(np.abs(m.H))
        ecs = np.max(np.abs(m.H - Hcs)) / Hn
        ecd = np.max(np.abs(m.H - Hcd)) / Hn
        Kcs, Gcs = _condensed(Hcs)
        eK = np.max(np.abs(m.K - Kcs)) / np.max(np.abs(m.K))
        eG = np.max(np.abs(m.Kqg - Gcs)) / np.max(np.abs(m.Kqg))
        # relative, entry-wise on the nonzero pattern of K (small entries too)
        mask = np.abs(Kcs) > 1e-9 * np.max(np.abs(Kcs))
        eKrel = np.max(np.abs(m.K - Kcs)[mask] / np.abs(Kcs)[mask])
        ef = np.max(np.abs(m.frequencies() / _freqs_of(Kcs, m.M) - 1))
        ef_cd = np.max(np.abs(m.frequencies() / _freqs_of(_condensed(Hcd)[0], m.M) - 1))
        res.update({f"H_cs_{bf}": ecs, f"H_cd_{bf}": ecd, f"K_cs_{bf}": eK,
                    f"K_cs_entrywise_{bf}": eKrel, f"Kqg_cs_{bf}": eG,
                    f"freq_cs_{bf}": ef, f"freq_cd_{bf}": ef_cd})
        say(f"[b] {bf:6s}: analytic H vs complex-step H: max|dH|/max|H| = {ecs:.2e}; "
            f"vs central diff.: {ecd:.2e}")
        say(f"[b] {bf:6s}: condensed K vs complex-step: {eK:.2e} (entry-wise {eKrel:.2e}), "
            f"Kqg: {eG:.2e}; freq rel diff: cs {ef:.2e}, cd {ef_cd:.2e}")
        assert ecs < 1e-11 and ecd < 1e-7 and eK < 1e-11 and eG < 1e-11 and ef < 1e-11

        # symmetric K, positive frequencies
        asym = np.max(np.abs(m.K - m.K.T)) / np.max(np.abs(m.K))
        f = m.frequencies()
        res[f"K_asym_{bf}"] = asym
        res[f"fmin_{bf}"] = f[0]
        say(f"[c] {bf:6s}: K asymmetry {asym:.1e}; 6 lowest f = {np.round(f[:6], 5)} Hz")
        assert asym < 1e-13 and np.all(f[:6] > 0) and np.all(f > 0)

        # static rigid-body responses
        dc = {}
        for drv, expect in (("ground_x", "x"), ("ground_y", "y"), ("ground_z", "z"),
                            ("ground_yaw", "yaw")):
            q = np.linalg.solve(m.K, -m.Kqg[:, DRIVES.index(drv)])
            ref = np.array([1.0 if n.endswith("." + expect) else 0.0 for n in COORD_NAMES])
            dc[drv] = np.max(np.abs(q - ref))
        res[f"dc_rigid_{bf}"] = max(dc.values())
        say(f"[c] {bf:6s}: static response to ground x/y/z/yaw vs rigid body: "
            + ", ".join(f"{k} {v:.1e}" for k, v in dc.items()))
        assert max(dc.values()) < 1e-9

    # variant comparisons in physical limits
    def vdiff(ov):
        fb, fg, _, _, _ = match_modes(QuadRef(ov, "body"), QuadRef(ov, "ground"))
        fs = QuadRef(ov, "ground").frequencies()  # plain sorted order, too
        return max(np.max(np.abs(fb / fg - 1)), np.max(np.abs(fb / fs - 1))
                   if ov is not None else 0.0)

    rigid = {"f_blade1": 3000.0, "f_blade2": 3000.0, "f_blade3": 3000.0}
    rigid10 = {k: 10 * v for k, v in rigid.items()}
    vert = {"y1u": 0.09, "y2u": 0.06, "y3u": 0.1762, "y4u": 0.1712, "y4l": 0.1712}
    d_nom = vdiff(None)
    d_rig = vdiff(rigid)
    d_rig10 = vdiff(rigid10)
    d_ver = vdiff(vert)
    res.update(variant_diff_nominal=d_nom, variant_diff_rigid3000=d_rig,
               variant_diff_rigid30000=d_rig10, variant_diff_vertical=d_ver)
    say(f"[c] max rel. freq. difference body vs ground: nominal {d_nom:.3e}; "
        f"rigid blades 3000 Hz {d_rig:.3e}; 30000 Hz {d_rig10:.3e} "
        f"(ratio {d_rig / d_rig10:.1f}, expect ~100 for O(1/k_b)); vertical wires {d_ver:.3e}")
    # The variants differ by the blade/rotation cross term C ~ t n_y, whose
    # effect on the condensed K is first order in C / k_b (see module doc):
    # ~2e-7 at 3000 Hz, ~2e-9 at 30000 Hz.  A 1e-8 agreement therefore
    # needs f_blade >~ 1.5e4 Hz; at 3000 Hz we check < 1e-6 and the 1/k_b law.
    assert d_rig < 1e-6, f"rigid-blade (3000 Hz) variant difference {d_rig:.2e}"
    assert d_rig10 < 1e-8, f"rigid-blade (30000 Hz) variant difference {d_rig10:.2e}"
    assert 90 < d_rig / max(d_rig10, 1e-300) < 110
    assert d_ver < 1e-12
    say("selfcheck passed")
    return res


def _main():
    np.set_printoptions(linewidth=160)
    selfcheck()
    mb, mg = QuadRef(blade_frame="body"), QuadRef(blade_frame="ground")
    fb, fg, mac, domb, domg = match_modes(mb, mg)
    fgs = mg.frequencies()
    print("\nblade static loads (N):",
          {k: round(v, 3) for k, v in mb.blade_static_loads().items()})
    print("\nmodes of 'body' paired with 'ground' modes by maximum MAC")
    print(f"{'#':>2} {'f_body (Hz)':>13} {'f_ground (Hz)':>13} {'rel diff':>11} {'MAC':>8}"
          f"  {'dominant(body)':<14} {'dominant(ground)':<16} {'ground sorted':>13}")
    for i in range(24):
        print(f"{i:2d} {fb[i]:13.8f} {fg[i]:13.8f} {fb[i] / fg[i] - 1:11.3e} {mac[i]:8.5f}"
              f"  {domb[i]:<14} {domg[i]:<16} {fgs[i]:13.8f}")
    rel = fb / fg - 1
    for i in np.argsort(-np.abs(rel))[:6]:
        print(f"  |rel diff| {abs(rel[i]):.3e}: mode {i} ({domb[i]}) "
              f"{fb[i]:.5f} Hz (body) vs {fg[i]:.5f} Hz (ground)")
    fr = np.array([0.05, 0.3, 2.0, 7.0])
    cols = [COORD_NAMES.index(f"tm.{d}") for d in DOFS]
    print("\ntransfer functions (blade_frame='body'), ground drive -> tm coordinates"
          "\n(real parts shown; undamped, the imaginary parts are exactly zero)")
    for drv in DRIVES:
        T = mb.transfer(fr, drv)[:, cols]
        print(f"\n{drv}:")
        print(f"{'f (Hz)':>7} " + " ".join(f"{'tm.' + d:>12}" for d in DOFS))
        for k, fk in enumerate(fr):
            print(f"{fk:7.2f} " + " ".join(f"{T[k, c].real:12.4e}" for c in range(6)))


if __name__ == "__main__":
    _main()
