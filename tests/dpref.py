"""Independent reference: 1-D (horizontal x) double pendulum with exact
damped-string wires (no lumping), in the Laplace domain, using mpmath.

Geometry: suspension point (displacement X0, prescribed) -- wire 1 (length
l1, tension T1) -- point mass m1 (position x1, force F1) -- wire 2 (length l2,
tension T2) -- point mass m2 (position x2, force F2).

Wire model
----------
Each wire is a taut string with linear density rho = wire_density*pi*r^2,
tension T and viscous loss gamma (gamma/rho = gamma_over_rho):

    rho u_tt + gamma u_t = T u_zz,     z = 0 (top) ... l (bottom).

Laplace transform (zero initial conditions): U'' = k^2 U with

    k^2 = (s^2 + gamma_over_rho*s) * rho / T.

With end displacements U(0) = a (top body) and U(l) = b (bottom body):

    U(z)  = [a sinh(k(l-z)) + b sinh(kz)] / sinh(kl)
    U'(z) = k [-a cosh(k(l-z)) + b cosh(kz)] / sinh(kl)
    U'(0) = k (b - a cosh(kl)) / sinh(kl)
    U'(l) = k (b cosh(kl) - a) / sinh(kl)

Signs of the end forces.  The string tension acts along the string.  On the
body at the BOTTOM end it pulls upward, i.e. along -(dz, du) = -(1, U'(l)), so
the horizontal force on the bottom body is

    F_bottom = -T U'(l) = -(T k / sinh(kl)) (b cosh(kl) - a).

On the body at the TOP end it pulls downward, along +(1, U'(0)):

    F_top = +T U'(0) = (T k / sinh(kl)) (b - a cosh(kl)).

Static check (k -> 0): F_bottom = -T (b - a)/l (pulls the bottom back under the
top), F_top = +T (b - a)/l (pulls the top toward the bottom): the usual
pendulum spring T/l.  Both expressions are even in k, so the branch of the
square root is irrelevant.

Tensions: T2 = m2 g, T1 = (m1 + m2 + rho2 l2) g.

Equations of motion.  With D_i = T_i k_i / sinh(k_i l_i), C_i = cosh(k_i l_i):

    m1 s^2 x1 = -D1 (C1 x1 - X0) + D2 (x2 - C2 x1) + F1
    m2 s^2 x2 = -D2 (C2 x2 - x1) + F2

i.e.  A [x1, x2]^T = B [X0, F1, F2]^T with

    A = [[m1 s^2 + D1 C1 + D2 C2, -D2], [-D2, m2 s^2 + D2 C2]]   (symmetric)
    B = [[D1, 1, 0], [0, 0, 1]].

Closed loop with F1 = F1_ext + K (x1 - X0): A00 -> A00 - K, B00 -> D1 - K.
Since P = x1/F1 = A^-1[0,0] = A11/det A, det(A_cl) = det(A) (1 - K P).

Run ``python dpref.py`` to execute the sanity checks.
"""
import mpmath as mp

__all__ = ["plant", "closed_loop_char", "closed_loop", "undamped_modes",
           "wire_rho", "tensions"]


def wire_rho(v):
    """Linear density of the wires (kg/m)."""
    return mp.mpf(v["wire_density"]) * mp.pi * mp.mpf(v["wire_radius"]) ** 2


def tensions(v):
    """(T1, T2) in N."""
    rho = wire_rho(v)
    g = mp.mpf(v["g"])
    T2 = mp.mpf(v["m2"]) * g
    T1 = (mp.mpf(v["m1"]) + mp.mpf(v["m2"]) + rho * mp.mpf(v["l2"])) * g
    return T1, T2


def _string_DC(s, T, rho, l, gor):
    """Return (D, D*C) with D = T k / sinh(k l), C = cosh(k l)."""
    k2 = (s * s + gor * s) * rho / T
    k = mp.sqrt(k2)
    if k == 0:
        D = T / l
        return D, D
    sh = mp.sinh(k * l)
    D = T * k / sh
    return D, D * mp.cosh(k * l)


def _AB(s, v, gor=None):
    s = mp.mpc(s)
    rho = wire_rho(v)
    T1, T2 = tensions(v)
    if gor is None:
        gor = v["gamma_over_rho"]
    gor = mp.mpf(gor)
    l1, l2 = mp.mpf(v["l1"]), mp.mpf(v["l2"])
    m1, m2 = mp.mpf(v["m1"]), mp.mpf(v["m2"])
    D1, D1C1 = _string_DC(s, T1, rho, l1, gor)
    D2, D2C2 = _string_DC(s, T2, rho, l2, gor)
    A = mp.matrix([[m1 * s**2 + D1C1 + D2C2, -D2],
                   [-D2, m2 * s**2 + D2C2]])
    B = mp.matrix([[D1, 1, 0], [0, 0, 1]])
    return A, B


def _solve2(A, B):
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    inv = mp.matrix([[A[1, 1], -A[0, 1]], [-A[1, 0], A[0, 0]]]) / det
    return inv * B


def plant(s, v):
    """2x3 mpmath matrix: rows [x1, x2], columns [X0 (m/m), F1 (m/N), F2 (m/N)]."""
    A, B = _AB(s, v)
    return _solve2(A, B)


def closed_loop_char(s, v, K):
    """Return difference 1 - K(s) P(s), P = x1/F1 (open loop)."""
    P = plant(s, v)[0, 1]
    return 1 - K(s) * P


def closed_loop(s, v, K):
    """2x3 closed-loop matrix [x1, x2] <- [X0, F1_ext, F2], with
    F1_total = F1_ext + K(s) (x1 - X0).  Solved directly from the modified
    equations of motion (not via plant())."""
    A, B = _AB(s, v)
    Ks = K(s)
    A[0, 0] = A[0, 0] - Ks
    B[0, 0] = B[0, 0] - Ks
    return _solve2(A, B)


def closed_loop_via_plant(s, v, K):
    """Pointwise feedback formula built from plant() (for cross-checking)."""
    H = plant(s, v)
    Ks = K(s)
    den = 1 - Ks * H[0, 1]
    x1 = [(H[0, 0] - Ks * H[0, 1]) / den, H[0, 1] / den, H[0, 2] / den]
    x2 = [H[1, 0] + H[1, 1] * Ks * (x1[0] - 1),
          H[1, 1] * (1 + Ks * x1[1]),
          H[1, 2] + H[1, 1] * Ks * x1[2]]
    return mp.matrix([x1, x2])


def _char_real(f, v):
    """Entire, real-valued characteristic function on s = i 2 pi f, with
    gamma = 0: det(A) * sinh(k1 l1) * sinh(k2 l2), which removes the poles of
    D1, D2 (clamped-string frequencies) without adding roots."""
    s = mp.mpc(0, 2 * mp.pi * f)
    A, _ = _AB(s, v, gor=0)
    rho = wire_rho(v)
    T1, T2 = tensions(v)
    k1 = mp.sqrt(s * s * rho / T1)
    k2 = mp.sqrt(s * s * rho / T2)
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    val = det * mp.sinh(k1 * mp.mpf(v["l1"])) * mp.sinh(k2 * mp.mpf(v["l2"]))
    return mp.re(val)


def undamped_modes(v, fmax_hz, fmin_hz=1e-3, n_per_decade=400, df_lin=0.05):
    """Mode frequencies (Hz) of the open-loop system with gamma_over_rho = 0,
    below fmax_hz: sign changes of the characteristic function on the
    imaginary axis, refined with mpmath.findroot."""
    fmin, fmax = mp.mpf(fmin_hz), mp.mpf(fmax_hz)
    grid = []
    # log grid up to 10 Hz (pendulum modes), then linear (violin modes)
    f = fmin
    ratio = mp.mpf(10) ** (mp.mpf(1) / n_per_decade)
    ftop = min(fmax, mp.mpf(10))
    while f < ftop:
        grid.append(f)
        f *= ratio
    f = ftop
    while f < fmax:
        grid.append(f)
        f += mp.mpf(df_lin)
    grid.append(fmax)
    roots = []
    fa, va = grid[0], _char_real(grid[0], v)
    for fb in grid[1:]:
        vb = _char_real(fb, v)
        if va == 0:
            roots.append(fa)
        elif va * vb < 0:
            r = mp.findroot(lambda x: _char_real(x, v), (fa, fb),
                            solver="anderson")
            roots.append(r)
        fa, va = fb, vb
    return roots


DEFAULTS = dict(m1=142, m2=898, l1=1, l2=1, wire_radius=1.75e-3,
                wire_density=8e3, gamma_over_rho=1.0, g=9.81)


def _lumped(s, v):
    g = mp.mpf(v["g"])
    m1, m2 = mp.mpf(v["m1"]), mp.mpf(v["m2"])
    l1, l2 = mp.mpf(v["l1"]), mp.mpf(v["l2"])
    k1 = (m1 + m2) * g / l1
    k2 = m2 * g / l2
    A = mp.matrix([[m1 * s**2 + k1 + k2, -k2], [-k2, m2 * s**2 + k2]])
    B = mp.matrix([[k1, 1, 0], [0, 0, 1]])
    return _solve2(A, B)


def _maxrel(M, N):
    e = 0
    for i in range(M.rows):
        for j in range(M.cols):
            e = max(e, abs(M[i, j] - N[i, j]) / abs(N[i, j]))
    return e


if __name__ == "__main__":
    mp.mp.dps = 30
    v = dict(DEFAULTS)
    print("rho =", mp.nstr(wire_rho(v), 8), "kg/m;  T1, T2 =",
          [mp.nstr(t, 10) for t in tensions(v)])

    # (1) thin wire vs lumped massless double pendulum
    vt = dict(v, wire_radius=1e-6)
    e1 = 0
    for f in [0.01, 0.1, 0.3, 0.5, 1.0, 2.0, 5.0]:
        s = mp.mpc(0, 2 * mp.pi * f)
        e = _maxrel(plant(s, vt), _lumped(s, vt))
        e1 = max(e1, e)
        print("(1) f=%5.2f Hz  max rel diff thin-wire vs lumped = %s" % (f, mp.nstr(e, 3)))
    # lumped modes
    m1, m2, g = v["m1"], v["m2"], v["g"]

    # (2) reciprocity
    e2 = 0
    for s in [mp.mpc(0, 2 * mp.pi * 0.7), mp.mpc(-0.3, 2 * mp.pi * 3.1),
              mp.mpc(0, 2 * mp.pi * 150), mp.mpc(0.5, 2 * mp.pi * 400)]:
        H = plant(s, v)
        e = abs(H[0, 2] - H[1, 1]) / abs(H[1, 1])
        e2 = max(e2, e)
    print("(2) reciprocity max |x1/F2 - x2/F1|/|x2/F1| =", mp.nstr(e2, 3))

    # (3) closed loop with K = 0, and closed_loop vs pointwise formula
    K0 = lambda s: mp.mpc(0)
    c = mp.mpf(1000)
    Kd = lambda s: -c * s
    Kx = lambda s: mp.mpf(3e4) * (1 + 1 / (s + 2)) - 50 * s
    e3 = e3b = 0
    for s in [mp.mpc(0, 2 * mp.pi * 0.7), mp.mpc(-0.3, 2 * mp.pi * 3.1),
              mp.mpc(0, 2 * mp.pi * 170)]:
        e3 = max(e3, _maxrel(closed_loop(s, v, K0), plant(s, v)))
        for K in (Kd, Kx):
            e3b = max(e3b, _maxrel(closed_loop(s, v, K), closed_loop_via_plant(s, v, K)))
    print("(3) K=0 closed_loop vs plant max rel diff =", mp.nstr(e3, 3))
    print("(3b) closed_loop vs pointwise feedback formula max rel diff =", mp.nstr(e3b, 3))

    # undamped modes
    modes = undamped_modes(v, 400)
    print("undamped modes (Hz) below 400 Hz:", [mp.nstr(f, 10) for f in modes])
    vl = dict(v, wire_radius=1e-6)
    lm = undamped_modes(vl, 5)
    print("thin-wire modes (Hz):", [mp.nstr(f, 10) for f in lm])
    # closed form lumped modes
    import math
    k1 = (m1 + m2) * g / v["l1"]; k2 = m2 * g / v["l2"]
    a, b, cc = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = sorted([(-b - s_ * math.sqrt(b * b - 4 * a * cc)) / (2 * a) for s_ in (1, -1)])
    print("lumped closed-form modes (Hz):", [math.sqrt(x) / (2 * math.pi) for x in w2])

    # (4) viscous damper on m1 relative to suspension point, K = -c s
    for gor in (1.0, 0.0):
        vv = dict(v, gamma_over_rho=gor)
        for f0 in modes[:2]:
            s0 = mp.mpc(-0.01, 2 * mp.pi * f0)
            # closed-loop poles: zeros of det(A)(1-KP); use closed_loop_char
            # times det(A) (entire near the mode) for robust findroot
            def fun(s):
                A, _ = _AB(s, vv)
                det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
                return det * closed_loop_char(s, vv, Kd)
            r = mp.findroot(fun, s0)
            rc = closed_loop_char(r, vv, Kd)
            # also locate open-loop pole (K=0) for comparison
            def fun0(s):
                A, _ = _AB(s, vv)
                return A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
            r0 = mp.findroot(fun0, s0)
            print("(4) gamma/rho=%g c=%g  mode %.6f Hz: open-loop pole %s ; "
                  "closed-loop pole %s  (f=%s Hz, Q=%s, |1-KP| at pole=%s)"
                  % (gor, c, f0, mp.nstr(r0, 8), mp.nstr(r, 8),
                     mp.nstr(mp.im(r) / (2 * mp.pi), 8),
                     mp.nstr(abs(r) / (-2 * mp.re(r)), 6), mp.nstr(abs(rc), 3)))
            assert mp.re(r) < 0
