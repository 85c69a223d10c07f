"""Independent closed-form reference for the roll-sway (y, theta, delta_a) and
bounce (z, delta_s) stiffness of a rigid body hung on two symmetric wires,
with massless cantilever blades either on the body (case A), on the
structure (case B), or on the body with a GRF-fixed compliant axis (case C).

Everything here is derived by hand from the potential

    V = -m g z_cm + sum_w 0.5 k_w (|d_w| - l0)^2 + sum_b 0.5 k_b (delta - delta_0)^2

(see the accompanying derivation).  Only numpy is needed for the reference
itself; ``selfcheck()`` additionally uses mpmath (high-precision finite
differences of the literal potential) and, optionally, sympy (exact symbolic
Hessian of the literal potential).

Conventions
-----------
GRF: x along the beam, y transverse, z DOWN, gravity = +g e_z.
Roll theta is a right-handed rotation about +x:
    R(theta) (0, py, pz) = (0, py cos - pz sin, py sin + pz cos).
Wire +- : upper end (0, +-a, 0), lower end at body point p = (0, +-b, -c)
relative to the CM (c > 0: above the CM).
Equilibrium geometry:
    s  = sqrt(l^2 - (a - b)^2)        vertical extent of a wire
    h  = c + s                        CM depth below the suspension points
    n+ = (0, (b - a)/l, s/l)          unit vector upper -> lower end (wire +)
    n- = (0, (a - b)/l, s/l)          (wire -)
Static tension (vertical force balance 2 t s/l = m g):
    t  = m g l / (2 s)
Unstretched wire length l0 = l - t/k_w; blade preload |k_b delta_0| = m g / 2.

Coordinate order of the antisymmetric family: (y, theta, delta_a) with
delta_a = (delta_+ - delta_-)/2; symmetric family: (z, delta_s) with
delta_s = (delta_+ + delta_-)/2.  delta is measured along e = (0, 0, 1),
i.e. positive DOWN, from the loaded static equilibrium.

Closed form (tau = t/l, ny = (b-a)/l, nz = s/l; eps = +1 for A, C and
eps = -1 for B; [A] = 1 for case A, 0 otherwise):
    Hyy = k_w ny^2 + tau nz^2      Hzz = k_w nz^2 + tau ny^2
    Hyz = (k_w - tau) ny nz        (wire-+ Hessian, y-z block)
    K_yy = 2 Hyy
    K_yth = 2 (c Hyy + b Hyz)
    K_thth = 2 (c^2 Hyy + 2 b c Hyz + b^2 Hzz) + 2 tau (b (a - b) + s c)
    K_ya = 2 eps Hyz
    K_tha = 2 eps (c Hyz + b Hzz) + [A] 2 t (a - b)/l
    K_aa = 2 (Hzz + k_b)
    vertical: K_zz = 2 Hzz, K_zs = 2 eps Hzz, K_ss = 2 (Hzz + k_b)
K_B = D K_C D with D = diag(1, 1, -1): B and C have identical frequencies.
"""

from __future__ import annotations

import math

import numpy as np

CASES = ("A", "B", "C")
G_DEFAULT = 9.81


# --------------------------------------------------------------------------
# statics / geometry
# --------------------------------------------------------------------------
def _check_case(case):
    if case not in CASES:
        raise ValueError(f"case must be one of {CASES}, got {case!r}")


def equilibrium(m, a, b, c, l, g=G_DEFAULT, sqrt=math.sqrt):
    """Static equilibrium quantities.

    Returns dict with s (vertical extent of a wire), h (CM depth),
    ny, nz (direction cosines of wire +, upper -> lower end) and t (tension).
    ``t = m g l / (2 s)`` from the vertical force balance 2 t nz = m g; the
    horizontal components and the roll moments of the two tensions cancel by
    mirror symmetry.
    """
    s = sqrt(l**2 - (a - b) ** 2)
    return {
        "s": s,
        "h": c + s,
        "ny": (b - a) / l,
        "nz": s / l,
        "t": m * g * l / (2 * s),
    }


def _eps(case):
    """Sign of the blade deflection in the wire vector d = r_low - r_up.

    A, C: the blade moves the LOWER end by +delta e_z  ->  eps = +1
    B   : the blade moves the UPPER end by +delta e_z  ->  eps = -1
    """
    return -1 if case == "B" else 1


def _entries(case, m, a, b, c, l, k_w, k_b, g=G_DEFAULT, sqrt=math.sqrt):
    """Closed-form Hessian entries (works with floats, mpmath or sympy)."""
    _check_case(case)
    e = equilibrium(m, a, b, c, l, g, sqrt)
    s, ny, nz, t = e["s"], e["ny"], e["nz"], e["t"]
    eps = _eps(case)
    tl = t / l
    # wire Hessian H = k_w n n^T + (t/l)(1 - n n^T), (y, z) block, wire +
    # (wire -: off-diagonal sign flips)
    Hyy = k_w * ny**2 + tl * nz**2
    Hzz = k_w * nz**2 + tl * ny**2
    Hyz = (k_w - tl) * ny * nz
    # geometric (tension x second derivative of the lever arm), per wire
    geo_tt = tl * (b * (a - b) + s * c)
    # turning blade axis (case A only): t n . dR/dtheta e, summed over wires
    blade_turn = 2 * t * (a - b) / l if case == "A" else 0

    K_yy = 2 * Hyy
    K_yt = 2 * (Hyy * c + Hyz * b)
    K_ya = 2 * eps * Hyz
    K_tt = 2 * (Hyy * c**2 + 2 * Hyz * b * c + Hzz * b**2) + 2 * geo_tt
    K_ta = 2 * eps * (Hyz * c + Hzz * b) + blade_turn
    K_aa = 2 * Hzz + 2 * k_b
    K_zz = 2 * Hzz
    K_zs = 2 * eps * Hzz
    K_ss = 2 * Hzz + 2 * k_b
    return {
        "anti": [[K_yy, K_yt, K_ya], [K_yt, K_tt, K_ta], [K_ya, K_ta, K_aa]],
        "sym": [[K_zz, K_zs], [K_zs, K_ss]],
    }


# --------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------
def stiffness(case, m, I, a, b, c, l, k_w, k_b, g=G_DEFAULT):
    """3x3 stiffness matrix of (y [m], theta [rad], delta_a [m]).

    ``I`` is accepted for a uniform signature and is not used.  The tension
    is computed from the statics, t = m g l / (2 sqrt(l^2 - (a-b)^2)).
    ``k_b`` may be ``np.inf`` (rigid blades), then K[2, 2] = inf.
    Units: [[N/m, N, N/m], [N, N m, N], [N/m, N, N/m]].
    """
    return np.array(_entries(case, m, a, b, c, l, k_w, k_b, g)["anti"], dtype=float)


def vertical_stiffness(case, m, I, a, b, c, l, k_w, k_b, g=G_DEFAULT):
    """2x2 stiffness matrix of (z [m], delta_s [m]) (units N/m)."""
    return np.array(_entries(case, m, a, b, c, l, k_w, k_b, g)["sym"], dtype=float)


def condense(K, n_keep):
    """Static (Guyan) condensation of the massless trailing coordinates."""
    K = np.asarray(K, dtype=float)
    Krr = K[:n_keep, :n_keep]
    Krb = K[:n_keep, n_keep:]
    Kbb = K[n_keep:, n_keep:]
    if not np.all(np.isfinite(Kbb)):  # rigid blades: delta = 0
        return Krr.copy()
    return Krr - Krb @ np.linalg.solve(Kbb, Krb.T)


def _freqs_from(Kc, masses):
    Minv_sqrt = np.diag(1.0 / np.sqrt(masses))
    lam = np.linalg.eigvalsh(Minv_sqrt @ Kc @ Minv_sqrt)
    # a negative eigenvalue (unstable) is flagged by a negative frequency
    return np.sort(np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi))


def roll_sway_frequencies(case, m, I, a, b, c, l, k_w, k_b, g=G_DEFAULT):
    """The two roll-sway frequencies [Hz], sorted ascending.

    Generalised eigenproblem of the condensed 2x2 (y, theta) stiffness
    K_c = K_rr - k k^T / K_aa with mass matrix diag(m, I).
    """
    Kc = condense(stiffness(case, m, I, a, b, c, l, k_w, k_b, g), 2)
    return _freqs_from(Kc, np.array([m, I], dtype=float))


def vertical_frequency(case, m, I, a, b, c, l, k_w, k_b, g=G_DEFAULT):
    """Bounce frequency [Hz]: sqrt(K_eff/m)/(2 pi) with
    K_eff = 2 H_zz k_b / (H_zz + k_b)  (wire and blade in series, x2 wires)."""
    Kc = condense(vertical_stiffness(case, m, I, a, b, c, l, k_w, k_b, g), 1)
    return float(np.sqrt(Kc[0, 0] / m) / (2 * np.pi))


def sample_parameters(a=0.25, b=0.09):
    """Parameter set resembling a real suspension stage."""
    m = 22.0
    l = 0.445
    E, r = 2.2e11, 540e-6
    return {
        "m": m,
        "I": 0.45,
        "a": a,
        "b": b,
        "c": 0.001,
        "l": l,
        "k_w": E * math.pi * r**2 / l,
        "k_b": 0.5 * (2 * math.pi * 2.33) ** 2 * m,
    }


# --------------------------------------------------------------------------
# literal potential (for the self-check only)
# --------------------------------------------------------------------------
def potential(q, case, m, a, b, c, l, k_w, k_b, g=G_DEFAULT,
              cos=math.cos, sin=math.sin, sqrt=math.sqrt, blades=True):
    """Literal potential energy with exact rotation.

    q = (y, z, theta, delta_s, delta_a) (or (y, z, theta) if blades=False:
    wires attached directly, the plain two-wire pendulum).
    """
    _check_case(case)
    if blades:
        y, z, th, ds, da = q
    else:
        y, z, th = q[:3]
        ds = da = 0
    e = equilibrium(m, a, b, c, l, g, sqrt)
    s, h, t = e["s"], e["h"], e["t"]
    l0 = l - t / k_w
    # blade preload: dV/d delta = 0 at delta = 0  ->  k_b delta_0 = eps t s/l
    delta0 = _eps(case) * t * s / l / k_b if blades else 0
    C, S = cos(th), sin(th)
    V = -m * g * (h + z)
    for sig in (1, -1):
        dl = ds + sig * da
        # body-frame position of the wire's lower end
        py, pz = sig * b, -c
        if case == "A":  # blade axis e = (0,0,1) fixed in the body
            pz = pz + dl
        ry = y + C * py - S * pz
        rz = h + z + S * py + C * pz
        if case == "C":  # blade axis fixed in the GRF
            rz = rz + dl
        uy, uz = sig * a, 0
        if case == "B":  # blade on the structure moves the upper end
            uz = uz + dl
        L = sqrt((ry - uy) ** 2 + (rz - uz) ** 2)
        V = V + 0.5 * k_w * (L - l0) ** 2
        if blades:
            V = V + 0.5 * k_b * (dl - delta0) ** 2
    return V


def _mp_derivs(case, pars, g, blades=True, dps=60, step="1e-12"):
    """Gradient and Hessian of the literal potential at q = 0 by central
    finite differences in mpmath (dps digits).  Truncation error ~ (step/l)^2
    relative, round-off ~ |V| 10^-dps / step^2: both far below 1e-20."""
    import mpmath as mp

    with mp.workdps(dps):
        P = {k: mp.mpf(repr(v)) if not isinstance(v, str) else v
             for k, v in pars.items() if k != "I"}
        gg = mp.mpf(repr(g))
        n = 5 if blades else 3
        hstep = mp.mpf(step)

        def V(q):
            return potential(q, case, P["m"], P["a"], P["b"], P["c"], P["l"],
                             P["k_w"], P["k_b"], gg, mp.cos, mp.sin, mp.sqrt,
                             blades=blades)

        def at(*pairs):
            q = [mp.mpf(0)] * n
            for i, d in pairs:
                q[i] += d
            return V(q)

        V0 = at()
        grad = [(at((i, hstep)) - at((i, -hstep))) / (2 * hstep) for i in range(n)]
        H = [[None] * n for _ in range(n)]
        for i in range(n):
            H[i][i] = (at((i, hstep)) - 2 * V0 + at((i, -hstep))) / hstep**2
            for j in range(i + 1, n):
                H[i][j] = H[j][i] = (
                    at((i, hstep), (j, hstep)) - at((i, hstep), (j, -hstep))
                    - at((i, -hstep), (j, hstep)) + at((i, -hstep), (j, -hstep))
                ) / (4 * hstep**2)
        return (np.array([float(x) for x in grad]),
                np.array([[float(x) for x in row] for row in H]))


def _scaled_err(K_ref, K_num):
    """max_ij |K_ref - K_num| / sqrt(|K_ii K_jj|)  (unit-free)."""
    d = np.sqrt(np.abs(np.diag(K_ref)))
    return float(np.max(np.abs(K_ref - K_num) / np.outer(d, d)))


def _symbolic_check():
    """Exact check with sympy: Hessian of the literal potential (symbolic
    parameters, exact rotation) minus the closed form, simplified to 0."""
    import sympy as sp

    m, g, a, b, c, s, kw, kb = sp.symbols("m g a b c s k_w k_b", positive=True)
    l = sp.sqrt(s**2 + (a - b) ** 2)  # so that sqrt(l^2-(a-b)^2) = s exactly
    q = sp.symbols("y z theta delta_s delta_a", real=True)
    out = {}
    for case in CASES:
        V = potential(q, case, m, a, b, c, l, kw, kb, g,
                      sp.cos, sp.sin, sp.sqrt)
        z0 = {qi: 0 for qi in q}
        grad = [sp.simplify(sp.diff(V, qi).subs(z0)) for qi in q]
        Hs = sp.Matrix(5, 5, lambda i, j: sp.diff(V, q[i], q[j]).subs(z0))
        E = _entries(case, m, a, b, c, l, kw, kb, g, sp.sqrt)
        anti, sym = E["anti"], E["sym"]
        idx_a = [0, 2, 4]
        idx_s = [1, 3]
        res = []
        for I_, J_ in [(i, j) for i in range(3) for j in range(i, 3)]:
            res.append(Hs[idx_a[I_], idx_a[J_]] - anti[I_][J_])
        for I_, J_ in [(0, 0), (0, 1), (1, 1)]:
            res.append(Hs[idx_s[I_], idx_s[J_]] - sym[I_][J_])
        for i in idx_a:
            for j in idx_s:
                res.append(Hs[i, j])
        ok = all(sp.simplify(r) == 0 for r in res) and all(x == 0 for x in grad)
        out[case] = ok
    return out


def selfcheck(verbose=True, symbolic=True):
    """Run all checks; raise AssertionError on failure; return a results dict."""
    results = {}
    pr = print if verbose else (lambda *a_, **k_: None)
    g = G_DEFAULT

    def mats(pars, case, kb=None):
        p = dict(pars)
        if kb is not None:
            p["k_b"] = kb
        K = stiffness(case, g=g, **p)
        Kv = vertical_stiffness(case, g=g, **p)
        return K, Kv

    idx_a, idx_s = [0, 2, 4], [1, 3]
    for label, pars in [("a=0.25,b=0.09", sample_parameters()),
                        ("a=b=0.09", sample_parameters(a=0.09)),
                        ("a=0.12,b=0.2,c=0.02", dict(sample_parameters(a=0.12, b=0.2), c=0.02))]:
        for case in CASES:
            K, Kv = mats(pars, case)
            grad, H = _mp_derivs(case, pars, g)
            e_a = _scaled_err(K, H[np.ix_(idx_a, idx_a)])
            e_s = _scaled_err(Kv, H[np.ix_(idx_s, idx_s)])
            dn = np.sqrt(np.abs(np.diag(H)))
            e_x = float(np.max(np.abs(H[np.ix_(idx_a, idx_s)]) / np.outer(dn[idx_a], dn[idx_s])))
            g_max = float(np.max(np.abs(grad)))
            sym = float(np.max(np.abs(K - K.T)))
            results[("hessian", label, case)] = (e_a, e_s, e_x, g_max)
            pr(f"[{label:20s}] case {case}: |K-Hnum| anti {e_a:.1e}, sym {e_s:.1e}, "
               f"cross {e_x:.1e}, |grad V| {g_max:.1e}, |K-K^T| {sym:.0e}")
            assert e_a < 1e-12 and e_s < 1e-12 and e_x < 1e-12, "Hessian mismatch"
            assert g_max < 1e-9, "not an equilibrium"
            assert sym == 0.0

    # B and C: K_B = D K_C D, D = diag(1, 1, -1)  -> identical frequencies
    pars = sample_parameters()
    D = np.diag([1.0, 1.0, -1.0])
    e_bc = float(np.max(np.abs(stiffness("B", **pars) - D @ stiffness("C", **pars) @ D)))
    results["B=DCD"] = e_bc
    pr(f"K_B - D K_C D: {e_bc:.1e}")
    assert e_bc == 0.0

    # a = b: cases A and C agree exactly
    for pa in [sample_parameters(a=0.09), dict(sample_parameters(a=0.15, b=0.15), c=0.01)]:
        dAC = float(np.max(np.abs(stiffness("A", **pa) - stiffness("C", **pa))))
        results.setdefault("a=b A-C", []).append(dAC)
        pr(f"a=b={pa['a']}: max|K_A - K_C| = {dAC:.1e}")
        assert dAC == 0.0

    # k_b -> infinity: all cases -> two-wire pendulum (literal no-blade potential)
    for label, pa in [("a=0.25,b=0.09", sample_parameters()), ("a=b=0.09", sample_parameters(a=0.09))]:
        _, Hp = _mp_derivs("A", pa, g, blades=False)
        Kp = Hp[np.ix_([0, 2], [0, 2])]
        fp = _freqs_from(Kp, np.array([pa["m"], pa["I"]]))
        Kvp = Hp[1, 1]
        for case in CASES:
            Kinf = condense(stiffness(case, **dict(pa, k_b=np.inf)), 2)
            e_inf = _scaled_err(Kp, Kinf)
            errs = []
            for kb in (1e8, 1e11, 1e14):
                Kc = condense(stiffness(case, **dict(pa, k_b=kb)), 2)
                errs.append(_scaled_err(Kp, Kc))
            fv = vertical_frequency(case, **dict(pa, k_b=1e12))
            fvp = math.sqrt(Kvp / pa["m"]) / (2 * math.pi)
            results[("kb_inf", label, case)] = (e_inf, errs)
            pr(f"[{label}] k_b->inf case {case}: |Kc(inf)-K_pend| {e_inf:.1e}; "
               f"k_b=1e8,1e11,1e14: " + ", ".join(f"{x:.1e}" for x in errs)
               + f"; f_vert(1e12)-f_pend {fv - fvp:.1e} Hz")
            # the deviation is O(k_w/k_b): each factor 1000 in k_b -> /1000
            assert e_inf < 1e-12 and errs[-1] < 1e-7
            assert 500 < errs[0] / errs[1] < 2000 and 500 < errs[1] / errs[2] < 2000
        pr(f"[{label}] two-wire pendulum frequencies {fp[0]:.6f}, {fp[1]:.6f} Hz")

    # textbook vertical-wire pendulum (a = b, no blades)
    pa = sample_parameters(a=0.09)
    m, l, c, b, kw = pa["m"], pa["l"], pa["c"], pa["b"], pa["k_w"]
    Kt = np.array([[m * g / l, m * g * c / l],
                   [m * g * c / l, 2 * kw * b**2 + m * g * c + m * g * c**2 / l]])
    e_t = _scaled_err(Kt, condense(stiffness("A", **dict(pa, k_b=np.inf)), 2))
    results["textbook a=b"] = e_t
    pr(f"a=b textbook pendulum [[mg/l, mgc/l],[mgc/l, 2k_w b^2+mgc+mgc^2/l]]: {e_t:.1e}")
    assert e_t < 1e-14
    # a = b with blades: roll stiffness 2 b^2 (k_w k_b/(k_w+k_b)) + mgc + mgc^2/l
    kb = pa["k_b"]
    Kc = condense(stiffness("A", **pa), 2)
    ks = kw * kb / (kw + kb)
    Kt2 = np.array([[m * g / l, m * g * c / l],
                    [m * g * c / l, 2 * ks * b**2 + m * g * c + m * g * c**2 / l]])
    e_t2 = _scaled_err(Kt2, Kc)
    results["textbook a=b blades"] = e_t2
    pr(f"a=b with blades, series spring k_w k_b/(k_w+k_b): {e_t2:.1e}")
    assert e_t2 < 1e-12

    # condensation vs. small blade mass
    pa = sample_parameters()
    for case in CASES:
        # a small blade mass mu shifts the two low modes by O(mu); below
        # ~1e-5 kg float64 round-off (K_aa/mu vs. m w^2) takes over.
        K = stiffness(case, **pa)
        f = roll_sway_frequencies(case, **pa)
        e_mu = []
        for mu in (1e-3, 1e-4):
            w = _freqs_from(K, np.array([pa["m"], pa["I"], mu]))[:2]
            e_mu.append(float(np.max(np.abs(w - f) / f)))
        results[("blade_mass", case)] = e_mu
        pr(f"case {case}: 3x3 with blade mass 1e-3, 1e-4 kg vs condensed: rel "
           f"{e_mu[0]:.1e}, {e_mu[1]:.1e}")
        assert e_mu[0] < 5e-5 and e_mu[1] < 5e-6 and e_mu[0] / e_mu[1] > 5

    if symbolic:
        try:
            out = _symbolic_check()
        except ImportError:
            out = None
        results["symbolic"] = out
        pr(f"sympy exact Hessian of literal potential == closed form: {out}")
        if out is not None:
            assert all(out.values())
    return results


def _print_frequencies():
    for label, pa in [("a=0.25, b=0.09", sample_parameters()),
                      ("a=b=0.09", sample_parameters(a=0.09))]:
        e = equilibrium(pa["m"], pa["a"], pa["b"], pa["c"], pa["l"])
        print(f"\n{label}: k_w = {pa['k_w']:.6g} N/m, k_b = {pa['k_b']:.6g} N/m, "
              f"t = {e['t']:.6g} N, h = {e['h']:.6g} m")
        for case in CASES:
            f = roll_sway_frequencies(case, **pa)
            fv = vertical_frequency(case, **pa)
            print(f"  case {case}: roll-sway {f[0]:.6f} Hz, {f[1]:.6f} Hz; "
                  f"vertical {fv:.6f} Hz")
        f = roll_sway_frequencies("A", **dict(pa, k_b=np.inf))
        fv = vertical_frequency("A", **dict(pa, k_b=np.inf))
        print(f"  no blades : roll-sway {f[0]:.6f} Hz, {f[1]:.6f} Hz; vertical {fv:.6f} Hz")


if __name__ == "__main__":
    np.set_printoptions(precision=10, linewidth=140)
    selfcheck()
    for case in CASES:
        print(f"\nK_{case} (a=0.25, b=0.09) =\n{stiffness(case, **sample_parameters())}")
    _print_frequencies()
