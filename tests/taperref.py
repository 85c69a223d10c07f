"""Independent reference: violin and pendulum modes of a fibre of varying radius.

Written from the physics alone, without reference to the e2esus package;
intended to test it.

Model
-----
A fibre hangs vertically, z = 0 (top) ... L (bottom), z pointing down.  Its
radius r(z) varies along the length, so

    rho(z) = density(z) * pi r(z)^2            (linear density, kg/m)
    EI(z)  = E(z) * pi r(z)^4 / 4              (bending stiffness, N m^2)

The tension T (N) is UNIFORM: the fibre's own weight is neglected in it.
Small transverse motion u(z, t) obeys the tensioned Euler-Bernoulli equation
with variable coefficients

    rho u_tt - (T u_z)_z + (EI u_zz)_zz = 0,

with the boundary conditions

    z = 0 (clamp to ground):        u = 0,  u_z = 0
    z = L (clamp to point mass M):  u_z = 0  (the mass translates, does not
                                    rotate), and Newton's law for the mass
                                    M u_tt = -[T u_z - (EI u_zz)_z]   at z = L

(the horizontal force of the fibre on the mass: the tension pulls it back
along the fibre, -T u_z, the bending shear adds +(EI u_zz)_z).  Sign check:
for EI = 0 and a massless fibre, u = X z / L and M omega^2 X = T X / L, the
pendulum omega^2 = T / (M L).

Weak form.  Multiplying by a test function v with v(0) = v_z(0) = v_z(L) = 0
and integrating by parts, every boundary term is either zero or is the mass
term, so the clamp at the mass and Newton's law are natural conditions:

    int rho u_tt v + M u_tt(L) v(L) + int T u_z v_z + int EI u_zz v_zz = 0.

Modes u = U(z) e^{i omega t} give the generalised symmetric-definite problem
(K_EI + K_T) x = omega^2 (M_rho + M e_L e_L^T) x.

Energies.  For a mode shape U,

    E_bend = 1/2 int EI U''^2 dz,     E_tens = 1/2 int T U'^2 dz,

and ``energy_ratio`` = E_bend / E_tens (the inverse of the dissipation
dilution factor).  In the discrete problem x^T K_EI x / x^T K_T x equals
(EI d lambda_h/dEI) / (T d lambda_h/dT) (Hellmann-Feynman: K_EI is linear
in EI, K_T in T, the mass matrix depends on neither), so the ratio converges
at the same rate as the eigenvalues.

Discretisation
--------------
Hermite-cubic beam elements (nodal DOFs u, u'), exactly C^1.  Element
matrices are integrated with 6-point Gauss-Legendre quadrature of the
element's own EI(z), rho(z):

    K_EI = int EI N''^T N'',   K_T = T int N'^T N',   M_rho = int rho N^T N.

This is exact for piecewise-constant and for linearly tapered radius (r^4
times a quadratic is degree 6, r^2 times a sextic is degree 8, both < 12),
i.e. the classical closed-form element matrices for a constant section.
For a general smooth r(z) the quadrature error is O(h^12), negligible.

Mesh.  The flexural boundary-layer length d = sqrt(EI/T) is ~1 mm for a
200 um silica fibre at ~100 N.  Every feature point (both clamps and every
breakpoint of the profile, i.e. every radius discontinuity or kink) gets a
graded mesh: first element h0 = h0_over_d * d (d the smaller of the two
sides), sizes growing linearly with the distance, h ~ h0 + (growth-1) s,
capped by hmax.  hmax is chosen per piece from the local wavenumber of the
highest requested mode (``elems_per_wavelength`` elements per wavelength).
Element boundaries coincide with every breakpoint, so each element has a
smooth profile.

Eigen-solution: sparse shift-invert Lanczos (scipy ``eigsh``, sigma = 0,
tol = 0) on the banded matrices, then the Rayleigh quotient of the returned
vector with the energies computed element by element from the local
curvature.  Round-off: near the mass the displacement is large while the
elements are ~1e-5 m long, so the assembled K x of a nearly rigid element
loses digits (error ~ eps EI/h^3 |u|), which spoilt the pendulum energy ratio
at the 1e-6 level on fine meshes.  The solves with K inside the Lanczos
iteration are therefore iteratively refined with a residual computed element
by element from the local deformation (u'_i - (u_2 - u_1)/h), which is
accurate relative to the element forces; with it the round-off is ~1e-14 in
the frequencies and ~1e-12 in the energy ratio.

Convergence and error estimate.  The base mesh is refined by splitting every
element into ``levels`` equal parts (default 1, 2, 4, i.e. two halvings).
Hermite cubics give O(h^4) errors in the eigenvalues (and, see above, in the
energy ratio); the code reports the observed order (``observed_order``) and
Richardson-extrapolates with p = 4 over each pair of consecutive meshes:

    R_{k} = q_k + (q_k - q_{k-1}) / (rho^4 - 1),   rho = level_k / level_{k-1}.

The returned value is R from the two finest meshes; ``err_estimate`` is
|R_fine - R_coarse| (the change of the extrapolate itself between the last
two pairs), plus a round-off floor.  This is a conservative estimate of the
error of the returned value (checked against the exact uniform solution in
the self-check tests).

Exact uniform solution (the independent check)
----------------------------------------------
For constant EI, rho the mode shape is

    U = A e^{-a z} + B e^{-a (L - z)} + C cos(b z) + D sin(b z) / b,
    a^2 = (s + T) / (2 EI),  b^2 = 2 rho omega^2 / (s + T),
    s = sqrt(T^2 + 4 EI rho omega^2)

(the roots of EI k^4 - T k^2 - rho omega^2 = 0, written with decaying
exponentials so that nothing overflows for a L ~ 600, and sin(bz)/b so that
omega = 0 is not a trivial root).  The four boundary conditions give a 4x4
determinant F(omega^2) whose roots are found with mpmath at 30 digits: a
scan for sign changes (no initial guess from the FE code), then bracketed
refinement.  The energy ratio is computed by mpmath quadrature over the
exact mode shape, and cross-checked by the Hellmann-Feynman form
(EI dF/dEI) / (T dF/dT) at the root.

Closed-form asymptotics (uniform fibre, heavy mass, d << L):

    omega_p^2 ~ T / ((M + m/3) (L - 2 d)),      E_bend/E_tens ~ d / (L - 3 d)

(the fibre bends over a length d at each clamp: the outer straight line
extrapolates to zero a distance d inside each clamp; the boundary layer
u' = theta (1 - e^{-s/d}) stores EI theta^2 / (4 d) of bending energy and
removes 3 d / 2 from the effective tension length per end; m = rho L).
For the violin modes, E -> 0 (d -> 0) gives the string with an end mass:
u = sin(k z), x tan x = m / M with x = k L, omega = x sqrt(T/rho) / L; the
clamps shorten the effective length to L - 2 d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import mpmath
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "Profile",
    "tapered_profile",
    "fibre_modes",
    "uniform_exact_modes",
    "uniform_pendulum_closed_form",
    "string_with_mass_freqs",
]

# 6-point Gauss-Legendre on [0, 1]
_gx, _gw = np.polynomial.legendre.leggauss(6)
_XI = 0.5 * (_gx + 1.0)
_W = 0.5 * _gw


# --------------------------------------------------------------------------
# profile
# --------------------------------------------------------------------------

def _as_zfunc(v) -> Callable[[np.ndarray], np.ndarray]:
    """Turn a constant or a callable of z into a vectorised callable."""
    if callable(v):
        def f(z, _v=v):
            z = np.asarray(z, dtype=float)
            try:
                out = np.asarray(_v(z), dtype=float)
                if out.shape != z.shape:
                    out = np.broadcast_to(out, z.shape).astype(float)
            except (TypeError, ValueError):
                out = np.array([float(_v(float(zz))) for zz in z.ravel()]).reshape(z.shape)
            return out
        return f
    c = float(v)
    return lambda z, _c=c: np.full(np.shape(z), _c, dtype=float)


@dataclass
class _Piece:
    z0: float
    z1: float
    radius: Callable
    E: Callable
    density: Callable

    def EI(self, z):
        return self.E(z) * math.pi * self.radius(z) ** 4 / 4.0

    def rho(self, z):
        return self.density(z) * math.pi * self.radius(z) ** 2


class Profile:
    """Radius (and material) along the fibre as smooth pieces between breakpoints."""

    def __init__(self, pieces: Sequence[_Piece]):
        self.pieces = list(pieces)
        for p in self.pieces:
            if not p.z1 > p.z0:
                raise ValueError("pieces must have positive length")
        for p, q in zip(self.pieces, self.pieces[1:]):
            if abs(p.z1 - q.z0) > 1e-12 * max(1.0, abs(q.z0)):
                raise ValueError("pieces must be contiguous")
        if abs(self.pieces[0].z0) > 0:
            raise ValueError("profile must start at z = 0")

    @property
    def L(self) -> float:
        return self.pieces[-1].z1

    @property
    def breakpoints(self) -> np.ndarray:
        return np.array([p.z0 for p in self.pieces] + [self.L])

    @classmethod
    def from_segments(cls, segments, E=None, density=None) -> "Profile":
        """Piecewise-constant segments, top to bottom.

        Each segment is ``(length, radius)`` (then E and density are the
        defaults given here) or ``(length, radius, E, density)``.
        """
        pieces = []
        z = 0.0
        for seg in segments:
            if len(seg) == 2:
                ln, r = seg
                e, dn = E, density
            elif len(seg) == 4:
                ln, r, e, dn = seg
            else:
                raise ValueError("segment must be (length, radius) or (length, radius, E, density)")
            if e is None or dn is None:
                raise ValueError("E and density needed")
            ln, r = float(ln), float(r)
            if ln <= 0 or r <= 0:
                raise ValueError("segment length and radius must be positive")
            pieces.append(_Piece(z, z + ln, _as_zfunc(r), _as_zfunc(e), _as_zfunc(dn)))
            z += ln
        return cls(pieces)

    @classmethod
    def from_function(cls, radius, L, breakpoints=(), E=None, density=None) -> "Profile":
        """General radius r(z) on [0, L], smooth between ``breakpoints``.

        E and density may be constants or callables of z.
        """
        if E is None or density is None:
            raise ValueError("E and density needed")
        L = float(L)
        bps = sorted(set([0.0, L] + [float(b) for b in breakpoints if 0.0 < float(b) < L]))
        rf, ef, df = _as_zfunc(radius), _as_zfunc(E), _as_zfunc(density)
        return cls([_Piece(a, b, rf, ef, df) for a, b in zip(bps[:-1], bps[1:])])


def tapered_profile(L, r_thin, r_end, l_end, l_taper=0.0, *, r_end_bottom=None,
                    l_end_bottom=None, l_taper_bottom=None, E=None, density=None) -> Profile:
    """Thick ends (radius r_end, length l_end), linear tapers (l_taper) to r_thin.

    The bottom end defaults to the same geometry as the top.  Returns a
    piecewise-constant Profile when both tapers are zero.
    """
    rb = r_end if r_end_bottom is None else r_end_bottom
    lb = l_end if l_end_bottom is None else l_end_bottom
    tb = l_taper if l_taper_bottom is None else l_taper_bottom
    lt = l_taper
    lmid = L - l_end - lt - lb - tb
    if lmid <= 0:
        raise ValueError("ends and tapers longer than the fibre")
    if lt == 0 and tb == 0:
        return Profile.from_segments([(l_end, r_end), (lmid, r_thin), (lb, rb)], E, density)
    z1, z2 = l_end, l_end + lt
    z3, z4 = L - lb - tb, L - lb

    def r(z):
        z = np.asarray(z, dtype=float)
        out = np.full(z.shape, float(r_thin))
        out = np.where(z <= z1, r_end, out)
        if lt > 0:
            m = (z > z1) & (z < z2)
            out = np.where(m, r_end + (r_thin - r_end) * (z - z1) / lt, out)
        if tb > 0:
            m = (z > z3) & (z < z4)
            out = np.where(m, r_thin + (rb - r_thin) * (z - z3) / tb, out)
        out = np.where(z >= z4, rb, out)
        return out

    return Profile.from_function(r, L, [z1, z2, z3, z4], E, density)


def _coerce_profile(profile, E, density, L, breakpoints) -> Profile:
    if isinstance(profile, Profile):
        return profile
    if callable(profile):
        if L is None:
            raise ValueError("a callable radius profile needs L")
        return Profile.from_function(profile, L, breakpoints or (), E, density)
    return Profile.from_segments(profile, E, density)


# --------------------------------------------------------------------------
# mesh
# --------------------------------------------------------------------------

def _inside(p: _Piece, at_start: bool) -> float:
    eps = 1e-9 * (p.z1 - p.z0)
    return p.z0 + eps if at_start else p.z1 - eps


def _graded_interval(a, b, ha, hb, hmax, g):
    """Nodes on [a, b] following h(z) = min(hmax, ha + g (z-a), hb + g (b-z))."""
    ln = b - a
    ha, hb = min(ha, hmax), min(hb, hmax)
    hmin = min(ha, hb)
    geo = np.geomspace(hmin * 1e-2, ln, 3000)
    grid = np.unique(np.concatenate([a + geo, b - geo, np.linspace(a, b, 3000), [a, b]]))
    grid = grid[(grid >= a) & (grid <= b)]
    h = np.minimum(np.minimum(hmax, ha + g * (grid - a)), hb + g * (b - grid))
    inv = 1.0 / h
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(grid))])
    n = max(1, int(math.ceil(phi[-1])))
    z = np.interp(np.linspace(0.0, phi[-1], n + 1), phi, grid)
    z[0], z[-1] = a, b
    return z


def _local_wavenumber(EI, rho, T, omega):
    """The oscillating root b of EI k^4 - T k^2 - rho omega^2 = 0."""
    s = np.sqrt(T * T + 4.0 * EI * rho * omega * omega)
    return np.sqrt(2.0 * rho * omega * omega / (s + T))


def _base_mesh(prof: Profile, T, n_modes, h0_over_d, growth, elems_per_wavelength):
    L = prof.L
    # WKB estimate of the highest requested violin frequency (string travel time)
    tt = 0.0
    for p in prof.pieces:
        zp = np.linspace(p.z0, p.z1, 201)
        tt += np.trapezoid(np.sqrt(p.rho(zp) / T), zp)
    n_violin = max(n_modes - 1, 1)
    omega_max = 1.3 * n_violin * math.pi / tt
    g = growth - 1.0
    # d at every breakpoint: the smaller of the two sides
    nb = len(prof.pieces) + 1
    dmin = np.full(nb, np.inf)
    for i, p in enumerate(prof.pieces):
        for j, at_start in ((i, True), (i + 1, False)):
            z = np.array([_inside(p, at_start)])
            dmin[j] = min(dmin[j], float(np.sqrt(p.EI(z) / T)[0]))
    nodes = [np.array([0.0])]
    piece_of = []
    for i, p in enumerate(prof.pieces):
        zp = np.linspace(p.z0, p.z1, 201)
        zp[0], zp[-1] = _inside(p, True), _inside(p, False)
        k = _local_wavenumber(p.EI(zp), p.rho(zp), T, omega_max).max()
        hmax = min(L / 20.0, 2.0 * math.pi / (k * elems_per_wavelength))
        z = _graded_interval(p.z0, p.z1, h0_over_d * dmin[i], h0_over_d * dmin[i + 1], hmax, g)
        nodes.append(z[1:])
        piece_of.append(np.full(len(z) - 1, i))
    return np.concatenate(nodes), np.concatenate(piece_of), dmin


def _refine(nodes, piece_of, m):
    if m == 1:
        return nodes, piece_of
    h = np.diff(nodes)
    t = np.arange(m) / m
    new = (nodes[:-1, None] + h[:, None] * t[None, :]).ravel()
    return np.concatenate([new, nodes[-1:]]), np.repeat(piece_of, m)


# --------------------------------------------------------------------------
# finite elements
# --------------------------------------------------------------------------

def _shape(h):
    """Hermite cubic N, N', N'' at the Gauss points; arrays (ne, nq, 4)."""
    x = _XI[None, :]
    hh = h[:, None]
    one = np.ones_like(hh)
    N = np.stack([(1 - 3 * x**2 + 2 * x**3) * one, hh * (x - 2 * x**2 + x**3),
                  (3 * x**2 - 2 * x**3) * one, hh * (-x**2 + x**3)], axis=-1)
    N1 = np.stack([(-6 * x + 6 * x**2) / hh, (1 - 4 * x + 3 * x**2) * one,
                   (6 * x - 6 * x**2) / hh, (-2 * x + 3 * x**2) * one], axis=-1)
    N2 = np.stack([(-6 + 12 * x) / hh**2, (-4 + 6 * x) / hh,
                   (6 - 12 * x) / hh**2, (-2 + 6 * x) / hh], axis=-1)
    return N, N1, N2


def _coeffs(prof: Profile, nodes, piece_of):
    h = np.diff(nodes)
    zq = nodes[:-1, None] + h[:, None] * _XI[None, :]
    EIq = np.empty_like(zq)
    rhoq = np.empty_like(zq)
    for i, p in enumerate(prof.pieces):
        m = piece_of == i
        if m.any():
            EIq[m] = p.EI(zq[m])
            rhoq[m] = p.rho(zq[m])
    return h, EIq, rhoq


class _FE:
    def __init__(self, prof: Profile, T, M, nodes, piece_of):
        self.nodes = nodes
        self.T = float(T)
        self.M = float(M)
        h, EIq, rhoq = _coeffs(prof, nodes, piece_of)
        self.h, self.EIq, self.rhoq = h, EIq, rhoq
        N, N1, N2 = _shape(h)
        wq = _W[None, :] * h[:, None]
        ke = np.einsum("eq,eqi,eqj->eij", wq * EIq, N2, N2)
        kt = self.T * np.einsum("eq,eqi,eqj->eij", wq, N1, N1)
        me = np.einsum("eq,eqi,eqj->eij", wq * rhoq, N, N)
        ne = len(h)
        ndof = 2 * (ne + 1)
        dofs = 2 * np.arange(ne)[:, None] + np.arange(4)[None, :]
        rows = np.repeat(dofs, 4, axis=1).ravel()
        cols = np.tile(dofs, (1, 4)).ravel()

        def asm(e):
            return sp.csr_matrix((e.ravel(), (rows, cols)), shape=(ndof, ndof))

        KE, KT, MM = asm(ke), asm(kt), asm(me)
        MM = MM + sp.csr_matrix(([self.M], ([2 * ne], [2 * ne])), shape=(ndof, ndof))
        # clamps: u(0) = u'(0) = 0, u'(L) = 0
        self.free = np.setdiff1d(np.arange(ndof), [0, 1, 2 * ne + 1])
        f = self.free
        self.KE, self.KT, self.MM = KE[f][:, f].tocsc(), KT[f][:, f].tocsc(), MM[f][:, f].tocsc()
        self.ndof = ndof
        self.ne = ne

    def full(self, x):
        X = np.zeros(self.ndof)
        X[self.free] = x
        return X

    def energies(self, X):
        """(2 E_bend, 2 E_tens, 2 E_kin / omega^2) from the local curvature."""
        u1, t1, u2, t2 = X[0:-2:2], X[1:-2:2], X[2::2], X[3::2]
        h = self.h
        dl = (u2 - u1) / h
        a, b = t1 - dl, t2 - dl
        x = _XI[None, :]
        # u'' = [(-4+6x) (t1 - dl) + (-2+6x) (t2 - dl)] / h
        upp = ((-4 + 6 * x) * a[:, None] + (-2 + 6 * x) * b[:, None]) / h[:, None]
        # u' = dl + (1-4x+3x^2) a + (-2x+3x^2) b
        up = dl[:, None] + (1 - 4 * x + 3 * x**2) * a[:, None] + (-2 * x + 3 * x**2) * b[:, None]
        u = (u1[:, None] * (1 - 3 * x**2 + 2 * x**3) + h[:, None] * t1[:, None] * (x - 2 * x**2 + x**3)
             + u2[:, None] * (3 * x**2 - 2 * x**3) + h[:, None] * t2[:, None] * (-x**2 + x**3))
        wq = _W[None, :] * h[:, None]
        eb = np.sum(wq * self.EIq * upp**2)
        et = self.T * np.sum(wq * up**2)
        ek = np.sum(wq * self.rhoq * u**2) + self.M * X[2 * self.ne] ** 2
        return eb, et, ek

    def kmatvec(self, xf):
        """(K_EI + K_T) x on the free DOFs, element by element from the local
        deformation (a, b) = (u'_1 - du/h, u'_2 - du/h) and the slope u'.

        For a nearly rigid element with a large displacement the assembled
        product K x loses digits (eps * EI/h^3 * |u| for h << d); this form
        is accurate relative to the element forces themselves.  It is used for
        the residual of the iterative refinement of the linear solves.
        """
        X = self.full(xf)
        u1, t1, u2, t2 = X[0:-2:2], X[1:-2:2], X[2::2], X[3::2]
        h = self.h
        hc = h[:, None]
        x = _XI[None, :]
        dl = (u2 - u1) / h
        a, b = t1 - dl, t2 - dl
        ga, gb = (-4 + 6 * x), (-2 + 6 * x)
        upp = (ga * a[:, None] + gb * b[:, None]) / hc
        wq = _W[None, :] * hc
        s = wq * self.EIq * upp / hc
        fa, fb = np.sum(s * ga, axis=1), np.sum(s * gb, axis=1)
        f = np.empty((len(h), 4))
        f[:, 0] = (fa + fb) / h
        f[:, 1] = fa
        f[:, 2] = -(fa + fb) / h
        f[:, 3] = fb
        up = dl[:, None] + (1 - 4 * x + 3 * x**2) * a[:, None] + (-2 * x + 3 * x**2) * b[:, None]
        st = self.T * wq * up
        f[:, 0] += np.sum(st * (-6 * x + 6 * x**2), axis=1) / h
        f[:, 1] += np.sum(st * (1 - 4 * x + 3 * x**2), axis=1)
        f[:, 2] += np.sum(st * (6 * x - 6 * x**2), axis=1) / h
        f[:, 3] += np.sum(st * (-2 * x + 3 * x**2), axis=1)
        Y = np.zeros(self.ndof)
        idx = 2 * np.arange(len(h))
        for k in range(4):
            Y[idx + k] += f[:, k]
        return Y[self.free]

    def solve(self, n_modes):
        K = (self.KE + self.KT).tocsc()
        lu = spla.splu(K)

        def kinv(rhs):
            # LU solve + iterative refinement with the accurate residual
            xs = lu.solve(rhs)
            for _ in range(6):
                dx = lu.solve(rhs - self.kmatvec(xs))
                xs = xs + dx
                if np.max(np.abs(dx)) <= 1e-15 * np.max(np.abs(xs)):
                    break
            return xs

        op = spla.LinearOperator(K.shape, matvec=kinv, dtype=float)
        lam, V = spla.eigsh(K, k=n_modes, M=self.MM, sigma=0.0, which="LM", OPinv=op, tol=0.0)
        order = np.argsort(lam)
        lam, V = lam[order], V[:, order]
        out_lam, ratio, shapes = [], [], []
        for j in range(n_modes):
            X = self.full(V[:, j])
            eb, et, ek = self.energies(X)
            out_lam.append((eb + et) / ek)  # Rayleigh quotient, accurate energies
            ratio.append(eb / et)
            shapes.append(X)
        return np.array(out_lam), np.array(ratio), np.array(shapes), lam


def _richardson(vals, levels, p=4.0):
    """Extrapolates of consecutive pairs of a (nlev, nmodes) array."""
    R = []
    for k in range(1, len(levels)):
        q = levels[k] / levels[k - 1]
        R.append(vals[k] + (vals[k] - vals[k - 1]) / (q**p - 1.0))
    return np.array(R)


def fibre_modes(profile, T, M, E=None, density=None, n_modes=4, *, L=None, breakpoints=None,
                levels=(1, 2, 4), h0_over_d=0.125, growth=1.15, elems_per_wavelength=12,
                return_shapes=True):
    """Natural frequencies and E_bend/E_tens of a fibre of varying radius with an end mass.

    Parameters
    ----------
    profile : list of segments, callable or Profile
        (a) ``[(length, radius), ...]`` or ``[(length, radius, E, density), ...]``
        top to bottom, piecewise constant; (b) a callable r(z) on [0, L] (give
        ``L`` and the ``breakpoints`` where r is not smooth); or a Profile.
    T : float
        Uniform tension, N.
    M : float
        End mass, kg (translates horizontally, does not rotate).
    E, density : float (or callable of z in form (b))
        Young's modulus (Pa) and density (kg/m^3), defaults for segments.
    n_modes : int
        Number of modes: the pendulum mode, then n_modes - 1 violin modes.
    levels : sequence of int
        Subdivisions of the base mesh (each element split into that many);
        at least two; the last two are Richardson-extrapolated, the third from
        last is used for the error estimate.
    h0_over_d, growth, elems_per_wavelength :
        Base-mesh grading (first element / d at each feature, size growth,
        elements per local wavelength of the highest mode).

    Returns
    -------
    dict with
        ``freq_hz`` (n_modes,) Richardson-extrapolated frequencies, Hz;
        ``energy_ratio`` (n_modes,) E_bend / E_tens, extrapolated;
        ``dilution`` = 1 / energy_ratio;
        ``err_estimate`` dict ``freq_hz`` and ``energy_ratio``: absolute
        error estimates of the returned values;
        ``freq_hz_levels``, ``energy_ratio_levels`` (nlev, n_modes) raw FE
        results per mesh; ``observed_order`` (n_modes,) for the frequencies
        (needs three levels); ``n_elements`` per level; ``d_min`` smallest
        boundary-layer length at the features;
        ``z``, ``shapes`` (n_modes, nnodes), ``slopes`` mode shapes (u, u')
        at the nodes of the finest mesh, normalised to max |u| = 1.
    """
    prof = _coerce_profile(profile, E, density, L, breakpoints)
    T = float(T)
    M = float(M)
    if T <= 0 or M <= 0:
        raise ValueError("T and M must be positive")
    levels = tuple(int(l) for l in levels)
    if len(levels) < 2:
        raise ValueError("need at least two mesh levels")
    nodes0, piece0, dmin = _base_mesh(prof, T, n_modes, h0_over_d, growth, elems_per_wavelength)
    F, Q, NE = [], [], []
    shapes = None
    for lev in levels:
        nodes, piece_of = _refine(nodes0, piece0, lev)
        fe = _FE(prof, T, M, nodes, piece_of)
        lam, ratio, X, _ = fe.solve(n_modes)
        F.append(np.sqrt(lam) / (2 * math.pi))
        Q.append(ratio)
        NE.append(fe.ne)
        if lev == levels[-1]:
            shapes = (nodes, X)
    F, Q = np.array(F), np.array(Q)
    RF, RQ = _richardson(F, levels), _richardson(Q, levels)
    # round-off floor (relative); the observed round-off is ~1e-14 (frequencies)
    # and ~1e-12 (energy ratio) with the refined solves
    floor_f, floor_q = 2e-13, 2e-11
    if len(levels) >= 3:
        ef = np.abs(RF[-1] - RF[-2]) + floor_f * np.abs(RF[-1])
        eq = np.abs(RQ[-1] - RQ[-2]) + floor_q * np.abs(RQ[-1])
        with np.errstate(divide="ignore", invalid="ignore"):
            order = np.log(np.abs((F[-3] - F[-2]) / (F[-2] - F[-1]))) / np.log(levels[-1] / levels[-2])
    else:
        ef = np.abs(RF[-1] - F[-1]) + floor_f * np.abs(RF[-1])
        eq = np.abs(RQ[-1] - Q[-1]) + floor_q * np.abs(RQ[-1])
        order = np.full(n_modes, np.nan)
    out = {
        "freq_hz": RF[-1],
        "energy_ratio": RQ[-1],
        "dilution": 1.0 / RQ[-1],
        "err_estimate": {"freq_hz": ef, "energy_ratio": eq},
        "freq_hz_levels": F,
        "energy_ratio_levels": Q,
        "observed_order": order,
        "levels": levels,
        "n_elements": NE,
        "d_min": float(np.min(dmin)),
        "h_min": float(np.min(np.diff(shapes[0]))),
    }
    if return_shapes:
        nodes, X = shapes
        u, up = X[:, 0::2], X[:, 1::2]
        scale = []
        for j in range(n_modes):
            i = np.argmax(np.abs(u[j]))
            scale.append(u[j, i])
        scale = np.array(scale)[:, None]
        out.update(z=nodes, shapes=u / scale, slopes=up / scale)
    return out


# --------------------------------------------------------------------------
# exact uniform fibre (mpmath)
# --------------------------------------------------------------------------

def _uniform_matrix(lam, L, EI, rho, T, M):
    """4x4 boundary-condition matrix at omega^2 = lam (mpmath)."""
    mp = mpmath.mp
    s = mp.sqrt(T * T + 4 * EI * rho * lam)
    a = mp.sqrt((s + T) / (2 * EI))
    b = mp.sqrt(2 * rho * lam / (s + T))
    e = mp.exp(-a * L)
    c, sn = mp.cos(b * L), mp.sin(b * L)
    sinc = sn / b if b != 0 else L
    # basis: e^{-az}, e^{-a(L-z)}, cos bz, sin(bz)/b
    phiL = [e, 1, c, sinc]
    d1L = [-a * e, a, -b * sn, c]
    d3L = [-a**3 * e, a**3, b**3 * sn, -b * b * c]
    row4 = [(M * lam * phiL[k] - T * d1L[k] + EI * d3L[k]) / (T * a) for k in range(4)]
    A = mp.matrix([
        [1, e, 1, 0],
        [-1, e, 0, 1 / a],
        [-e, 1, -b * sn / a, c / a],
        row4,
    ])
    return A, a, b


def _uniform_det(lam, L, EI, rho, T, M):
    A, _, _ = _uniform_matrix(lam, L, EI, rho, T, M)
    return mpmath.det(A)


def _mode_coeffs(lam, L, EI, rho, T, M):
    mp = mpmath.mp
    A, a, b = _uniform_matrix(lam, L, EI, rho, T, M)
    # null vector from the cofactors of the row with the largest ones
    best = None
    for i in range(4):
        cof = []
        for j in range(4):
            rows = [r for r in range(4) if r != i]
            cols = [k for k in range(4) if k != j]
            sub = mp.matrix([[A[r, k] for k in cols] for r in rows])
            cof.append((-1) ** (i + j) * mp.det(sub))
        nrm = max(abs(x) for x in cof)
        if best is None or nrm > best[0]:
            best = (nrm, cof)
    cof = best[1]
    return [x / best[0] for x in cof], a, b


def _uniform_energy_ratio(lam, L, EI, rho, T, M):
    """E_bend / E_tens by quadrature over the exact mode shape."""
    mp = mpmath.mp
    (A, B, C, D), a, b = _mode_coeffs(lam, L, EI, rho, T, M)

    def up(z):
        return (-a * A * mp.exp(-a * z) + a * B * mp.exp(-a * (L - z))
                - b * C * mp.sin(b * z) + D * mp.cos(b * z))

    def upp(z):
        return (a * a * A * mp.exp(-a * z) + a * a * B * mp.exp(-a * (L - z))
                - b * b * C * mp.cos(b * z) - b * D * mp.sin(b * z))

    pts = [mp.mpf(0)]
    for k in (1, 4, 16, 64):
        if k / a < L / 2:
            pts.append(k / a)
    inner = pts[:]
    pts = inner + [L / 2] + [L - p for p in reversed(inner)]
    # split the middle into pieces no longer than a quarter of the wavelength
    fine = []
    for p, q in zip(pts[:-1], pts[1:]):
        n = int(mp.ceil((q - p) * b / (mp.pi / 2))) if b > 0 else 1
        n = max(n, 1)
        fine += [p + (q - p) * k / n for k in range(n)]
    fine.append(pts[-1])
    # 20 digits are ample for the quadrature (the ratio is needed to ~1e-12)
    with mpmath.workdps(20):
        ib = mp.quad(lambda z: upp(z) ** 2, fine, method="gauss-legendre")
        it = mp.quad(lambda z: up(z) ** 2, fine, method="gauss-legendre")
    return EI * ib / (T * it)


def _mp_uniform_params(L, radius, T, M, E, density):
    mp = mpmath.mp
    L, r, T, M = mp.mpf(L), mp.mpf(radius), mp.mpf(T), mp.mpf(M)
    EI = mp.mpf(E) * mp.pi * r**4 / 4
    rho = mp.mpf(density) * mp.pi * r**2
    return L, EI, rho, T, M


def uniform_exact_modes(L, radius, T, M, E, density, n_modes=6, dps=30):
    """Exact modes of the uniform fibre from the characteristic equation (mpmath).

    Returns dict with ``omega`` and ``freq_hz`` (lists of mpf), ``energy_ratio``
    (quadrature over the exact mode shape), ``energy_ratio_hf`` (Hellmann-Feynman
    from the derivatives of the determinant), as mpf lists, and ``d`` = sqrt(EI/T).
    """
    with mpmath.workdps(dps + 10):
        mp = mpmath.mp
        Lm, EI, rho, Tm, Mm = _mp_uniform_params(L, radius, T, M, E, density)

        def F(w):
            return _uniform_det(w * w, Lm, EI, rho, Tm, Mm)

        # scan for sign changes; spacing well below the string mode spacing
        c = mp.sqrt(Tm / rho)
        ws = mp.pi * c / Lm
        # (the pendulum root lies below the first string root ws; the violin
        # roots are spaced by about ws, more with bending stiffness)
        lo = [ws * mp.mpf(10) ** (-6 + 5 * mp.mpf(k) / 80) for k in range(80)]
        step = ws / 12
        grid = lo + [ws / 10 + step * k for k in range(12 * (n_modes + 2))]
        roots = []
        prev_w, prev_f = grid[0], F(grid[0])
        for w in grid[1:]:
            if w <= prev_w:
                continue
            fw = F(w)
            if fw == 0 or (fw > 0) != (prev_f > 0):
                r = mp.findroot(F, (prev_w, w), solver="anderson")
                if not (prev_w <= r <= w):
                    r = mp.findroot(F, (prev_w, w), solver="bisect")
                roots.append(r)
                if len(roots) >= n_modes:
                    break
            prev_w, prev_f = w, fw
        if len(roots) < n_modes:
            raise RuntimeError("not enough roots found")
        ratio, ratio_hf = [], []
        for w in roots:
            lam = w * w
            ratio.append(_uniform_energy_ratio(lam, Lm, EI, rho, Tm, Mm))
            dEI = mp.diff(lambda x: _uniform_det(lam, Lm, x, rho, Tm, Mm), EI)
            dT = mp.diff(lambda x: _uniform_det(lam, Lm, EI, rho, x, Mm), Tm)
            ratio_hf.append(EI * dEI / (Tm * dT))
        return {
            "omega": [+w for w in roots],
            "freq_hz": [w / (2 * mp.pi) for w in roots],
            "energy_ratio": ratio,
            "energy_ratio_hf": ratio_hf,
            "d": mp.sqrt(EI / Tm),
        }


def uniform_pendulum_closed_form(L, radius, T, M, E, density):
    """Leading-order closed form for the pendulum mode of a uniform fibre.

    omega^2 = T / ((M + m/3) (L - 2 d)),  E_bend/E_tens = d / (L - 3 d),
    d = sqrt(EI / T), m = rho L.  Relative errors O((d/L)^2, (m/M) d/L, (m/M)^2).
    Returns (freq_hz, energy_ratio).
    """
    EI = E * math.pi * radius**4 / 4
    rho = density * math.pi * radius**2
    d = math.sqrt(EI / T)
    m = rho * L
    w2 = T / ((M + m / 3.0) * (L - 2 * d))
    return math.sqrt(w2) / (2 * math.pi), d / (L - 3 * d)


def string_with_mass_freqs(L, T, rho, M, n_modes, dps=30):
    """Exact modes of a string (no bending) fixed at z=0 with a point mass M at z=L.

    u = sin(k z); M omega^2 u(L) = T u'(L)  ->  x tan x = rho L / M,  x = k L,
    omega = x sqrt(T / rho) / L.  Root n (n = 0 pendulum) lies in
    (n pi, n pi + pi/2).  Returns a list of mpf frequencies (Hz).
    """
    with mpmath.workdps(dps + 10):
        mp = mpmath.mp
        mu = mp.mpf(rho) * mp.mpf(L) / mp.mpf(M)
        f = lambda x: x * mp.sin(x) - mu * mp.cos(x)
        out = []
        c = mp.sqrt(mp.mpf(T) / mp.mpf(rho))
        for n in range(n_modes):
            lo, hi = n * mp.pi, n * mp.pi + mp.pi / 2
            if n == 0:
                lo = mp.mpf(10) ** (-dps)
            x = mp.findroot(f, (lo, hi), solver="anderson")
            if not (lo <= x <= hi):
                x = mp.findroot(f, (lo, hi), solver="bisect")
            out.append(x * c / mp.mpf(L) / (2 * mp.pi))
        return out
