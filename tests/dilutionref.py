"""Independent reference: dissipation dilution of a pendulum on stiff fibres.

Written without reference to the e2esus package; intended to test it.

Model
-----
A point mass m hangs from N identical vertical fibres (length l, circular
radius r, Young's modulus E, density rho).  Each fibre carries the tension
T = m g / N.  The fibre's OWN WEIGHT IS NEGLECTED (T is uniform along it).
Each fibre is an Euler-Bernoulli beam under tension, EI = E * pi r^4 / 4,
clamped at both ends:

    top    (z = 0): w = 0, w' = 0
    bottom (z = l): w = X, w' = 0   (the mass translates, does not rotate)

Quasi-static shape (solves EI w'''' - T w'' = 0), k = sqrt(T/EI),
h = k l / 2, s = z - l/2:

    w(z) = X/2 + B s + D sinh(k s),
    D = X / (2 (sinh h - h cosh h)),   B = -D k cosh h.

Equivalently, with D' = D cosh h = X / (2 (tanh h - h)),

    w(z) = X/2 - D' k s + D' sinh(k s)/cosh h

which is how it is evaluated (no overflow for large k l).

Closed forms that follow (used only as cross-checks, the energies are
computed by quadrature):

    k_eff = N T k / (2 (h - tanh h))          ( -> N T / (l - 2/k) )
    bending/total = (tanh h - h sech^2 h) / (2 (h - tanh h))
                  = 1/(k l - 2) + O(k l e^{-k l})
                  ~ 1/(k l)  = (2/(k l)) * 1/2     (leading order;
                    each clamped end contributes 1/(2 k l))

Sign of the end force: the horizontal force exerted by a fibre on the mass
is F_x = EI w'''(l) - T w'(l) (the tension pulls the mass along the fibre
towards the top, -T w'; the bending shear adds +EI w''').  It is negative
for X > 0 (restoring), so k_eff = -N F_x / X.

Dynamic problem (dynamic_loss): time convention exp(+i omega t), complex
modulus EI (1 + i phi).  A lossy mode then has Im(omega) > 0 (decays as
exp(-Im(omega) t)), and 1/Q = 2 Im(omega)/Re(omega).
"""

import math

import mpmath as mp
import numpy as np
from scipy.integrate import quad


# --------------------------------------------------------------------------
# basic parameters
# --------------------------------------------------------------------------
def fibre_params(m, N, l, r, E, g):
    """Return (T, EI, k) for one fibre; the fibre's own weight is neglected."""
    T = m * g / N
    I = math.pi * r**4 / 4.0
    EI = E * I
    k = math.sqrt(T / EI)
    return T, EI, k


# --------------------------------------------------------------------------
# 1. quasi-static shape
# --------------------------------------------------------------------------
def static_shape(z, X, T, EI, l, deriv=0):
    """Quasi-static deflection w(z) (or its `deriv`-th derivative, 0..3).

    Solves EI w'''' - T w'' = 0 with w(0)=0, w'(0)=0, w(l)=X, w'(l)=0:
        w = X/2 + B s + D sinh(k s),  s = z - l/2,  k = sqrt(T/EI), h = k l/2,
        D = X / (2 (sinh h - h cosh h)),  B = -D k cosh h.
    Evaluated with D' = D cosh h so that sinh(ks)/cosh(h) never overflows.
    """
    z = np.asarray(z, dtype=float)
    k = math.sqrt(T / EI)
    h = 0.5 * k * l
    Dp = X / (2.0 * (math.tanh(h) - h))           # D cosh h
    s = z - 0.5 * l
    den = 1.0 + math.exp(-2.0 * h)
    # sinh(ks)/cosh(h) and cosh(ks)/cosh(h), |ks| <= h, written with
    # e^{ks-h} = e^{-k(l-z)}, e^{-ks-h} = e^{-kz} (no cancellation)
    eb, et = np.exp(-k * (l - z)), np.exp(-k * z)
    sh = (eb - et) / den
    ch = (eb + et) / den
    if deriv == 0:
        return 0.5 * X - Dp * k * s + Dp * sh
    if deriv == 1:
        return Dp * k * (ch - 1.0)
    if deriv == 2:
        return Dp * k**2 * sh
    if deriv == 3:
        return Dp * k**3 * ch
    raise ValueError("deriv must be 0..3")


# --------------------------------------------------------------------------
# 2. energies
# --------------------------------------------------------------------------
def _integrate(f, l, k):
    """∫_0^l f dz split into the two boundary layers (width ~1/k) and bulk."""
    a = min(0.5 * l, 40.0 / k)
    if a >= 0.5 * l:
        pieces = [(0.0, 0.5 * l), (0.5 * l, l)]
    else:   # boundary layers first; the bulk gets an absolute tolerance
        pieces = [(0.0, a), (l - a, l), (a, l - a)]
    tot = 0.0
    for i, (lo, hi) in enumerate(pieces):
        eabs = 0.0 if i < 2 else 1e-14 * abs(tot)
        val, _ = quad(f, lo, hi, epsabs=eabs, epsrel=1e-12, limit=400)
        tot += val
    return tot


def energies(m, N, l, r, E, g, X=1.0):
    """Strain energies of the quasi-static pendulum displacement X.

    bending = N * 1/2 EI ∫ w''^2 dz,  tension = N * 1/2 T ∫ w'^2 dz
    (the latter is the gravitational restoring energy carried by the
    tension), total = bending + tension, k_eff = 2 total / X^2.
    k_force = -N (EI w'''(l) - T w'(l)) / X is the end-force stiffness; it is
    checked against k_eff (relative 1e-8) and returned too.
    """
    T, EI, k = fibre_params(m, N, l, r, E, g)
    w1 = lambda z: static_shape(z, X, T, EI, l, 1)
    w2 = lambda z: static_shape(z, X, T, EI, l, 2)
    Ib = _integrate(lambda z: float(w2(z)) ** 2, l, k)
    It = _integrate(lambda z: float(w1(z)) ** 2, l, k)
    bending = N * 0.5 * EI * Ib
    tension = N * 0.5 * T * It
    total = bending + tension
    k_eff = 2.0 * total / X**2
    Fx = EI * float(static_shape(l, X, T, EI, l, 3)) \
        - T * float(static_shape(l, X, T, EI, l, 1))
    k_force = -N * Fx / X
    if abs(k_force / k_eff - 1.0) > 1e-8:
        raise AssertionError(f"k_eff {k_eff} != end-force stiffness {k_force}")
    return dict(bending=bending, tension=tension, total=total,
                k_eff=k_eff, k_force=k_force, T=T, EI=EI, k=k)


def bending_fraction_closed(m, N, l, r, E, g):
    """Exact closed form (tanh h - h sech^2 h) / (2 (h - tanh h)), h = k l/2."""
    _, _, k = fibre_params(m, N, l, r, E, g)
    h = 0.5 * k * l
    t = math.tanh(h)
    sech2 = 1.0 / math.cosh(h) ** 2 if h < 350 else 0.0
    return (t - h * sech2) / (2.0 * (h - t))


def bending_fraction_asymptotic(kl, order=1):
    """k l >> 1: order 0 -> 1/(k l) [= (2/(k l)) * 1/2]; order 1 -> 1/(k l - 2)
    (the latter is exact up to exponentially small terms)."""
    return 1.0 / kl if order == 0 else 1.0 / (kl - 2.0)


def k_eff_closed(m, N, l, r, E, g):
    T, EI, k = fibre_params(m, N, l, r, E, g)
    h = 0.5 * k * l
    return N * T * k / (2.0 * (h - math.tanh(h)))


# --------------------------------------------------------------------------
# 3./4. dilution and quasi-static frequency
# --------------------------------------------------------------------------
def dilution_loss(phi, m, N, l, r, E, g):
    """phi_pendulum = phi * bending/total (loss only on the bending stiffness)."""
    e = energies(m, N, l, r, E, g)
    return phi * e["bending"] / e["total"]


def pendulum_frequency(m, N, l, r, E, g):
    """Quasi-static pendulum frequency sqrt(k_eff/m)/(2 pi) in Hz.
    Neglects the fibres' mass (and weight)."""
    e = energies(m, N, l, r, E, g)
    return math.sqrt(e["k_eff"] / m) / (2.0 * math.pi)


def violin_frequency(m, N, l, r, rho, g):
    """Taut-string first violin mode (1/(2l)) sqrt(T/(rho A)), for orders."""
    T = m * g / N
    return math.sqrt(T / (rho * math.pi * r**2)) / (2.0 * l)


# --------------------------------------------------------------------------
# 5. full dynamic problem (mpmath, 30 digits)
# --------------------------------------------------------------------------
def _residual_factory(phi, m, N, l, r, E, rho, g):
    m_, N_, l_ = mp.mpf(m), mp.mpf(N), mp.mpf(l)
    r_, E_, rho_, g_ = mp.mpf(r), mp.mpf(E), mp.mpf(rho), mp.mpf(g)
    T = m_ * g_ / N_
    EIc = E_ * mp.pi * r_**4 / 4 * (1 + 1j * mp.mpf(phi))
    rA = rho_ * mp.pi * r_**2

    def residual(om):
        # EIc w'''' - T w'' - rhoA om^2 w = 0, w ~ e^{mu z}:
        #   mu^2 = lam^2 = (T + sq)/(2 EIc)   or   mu^2 = -kap^2,
        #   kap^2 = 2 rhoA om^2 / (T + sq)    (cancellation-free form)
        sq = mp.sqrt(T**2 + 4 * EIc * rA * om**2)
        lam = mp.sqrt((T + sq) / (2 * EIc))
        kap = mp.sqrt(2 * rA * om**2 / (T + sq))
        # w = a e^{-lam z} + b e^{lam (z-l)} + c cos(kap z) + d sin(kap z)
        Ex = mp.exp(-lam * l_)
        q = kap / lam
        cs, sn = mp.cos(kap * l_), mp.sin(kap * l_)
        M = mp.matrix([[1, Ex, 1, 0],            # w(0) = 0
                       [-1, Ex, 0, q],           # w'(0)/lam = 0
                       [Ex, 1, cs, sn],          # w(l) = X = 1
                       [-Ex, 1, -q * sn, q * cs]])  # w'(l)/lam = 0
        a, b, c, d = mp.lu_solve(M, mp.matrix([0, 0, 1, 0]))
        w3 = -lam**3 * a * Ex + lam**3 * b + kap**3 * c * sn - kap**3 * d * cs
        w1 = -lam * a * Ex + lam * b - kap * c * sn + kap * d * cs   # = 0
        Fx = EIc * w3 - T * w1          # force of one fibre on the mass
        # mass: -m om^2 X = N Fx  ->  residual 1 + N Fx / (m om^2) = 0
        return 1 + N_ * Fx / (m_ * om**2)

    return residual


def dynamic_loss(phi, m, N, l, r, E, rho, g, dps=30):
    """Complex pendulum eigenfrequency with the fibre mass included.

    Convention exp(+i omega t), EI -> EI (1 + i phi): Im(omega) > 0 for a
    decaying mode.  Returns (f_hz, invQ) with f = Re(omega)/(2 pi) and
    1/Q = 2 Im(omega)/Re(omega).
    """
    with mp.workdps(dps):
        res = _residual_factory(phi, m, N, l, r, E, rho, g)
        om0 = 2 * mp.pi * mp.mpf(pendulum_frequency(m, N, l, r, E, g))
        ph0 = mp.mpf(dilution_loss(phi, m, N, l, r, E, g))
        x0 = mp.mpc(om0, om0 * ph0 / 2)
        om = mp.findroot(res, (x0, x0 * (1 + mp.mpf("1e-7"))),
                         solver="secant", tol=mp.mpf(10) ** (-2 * dps + 6),
                         maxsteps=200)
        f = mp.re(om) / (2 * mp.pi)
        invQ = 2 * mp.im(om) / mp.re(om)
        return float(f), float(invQ)


ALIGO = dict(m=39.6, N=4, l=0.602, r=205e-6, E=72e9, rho=2200.0, g=9.81)
ALIGO_PHI = 4.1e-10


if __name__ == "__main__":
    p = ALIGO
    q = {k_: p[k_] for k_ in ("m", "N", "l", "r", "E", "g")}
    e = energies(**q)
    kl = e["k"] * p["l"]
    frac = e["bending"] / e["total"]
    phi_p = dilution_loss(ALIGO_PHI, **q)
    f_qs = pendulum_frequency(**q)
    f_dyn, invQ = dynamic_loss(ALIGO_PHI, **p)
    f_v = violin_frequency(p["m"], p["N"], p["l"], p["r"], p["rho"], p["g"])
    print(f"T = {e['T']:.6g} N, EI = {e['EI']:.6g} N m^2, k = {e['k']:.6g} 1/m,"
          f" k l = {kl:.6g}")
    print(f"k_eff (energy) = {e['k_eff']:.12g} N/m, (end force) = "
          f"{e['k_force']:.12g}, (closed) = {k_eff_closed(**q):.12g}")
    print(f"bending/total (quadrature)   = {frac:.12g}")
    print(f"bending/total (closed form)  = {bending_fraction_closed(**q):.12g}")
    print(f"asymptotic 1/(kl)            = {bending_fraction_asymptotic(kl, 0):.12g}")
    print(f"asymptotic 1/(kl-2)          = {bending_fraction_asymptotic(kl, 1):.12g}")
    print(f"dilution factor total/bending = {1 / frac:.8g}")
    print(f"phi_pendulum = {phi_p:.8g}")
    print(f"f quasi-static = {f_qs:.12g} Hz")
    print(f"f dynamic      = {f_dyn:.12g} Hz  (rel diff {f_dyn / f_qs - 1:.3g})")
    print(f"1/Q dynamic    = {invQ:.8g}  (rel diff vs phi_pend "
          f"{invQ / phi_p - 1:.3g})")
    print(f"(f/f_violin)^2 = {(f_qs / f_v) ** 2:.3g}, f_violin(string) = "
          f"{f_v:.6g} Hz")
