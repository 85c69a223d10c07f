"""Independent high-precision reference for the stiff wire, written from scratch.

The transverse displacement of a wire with tension ``T``, bending stiffness
``EI`` (complex for a loss angle), linear density ``rho`` and viscous
damping ``gamma`` obeys ``EI u'''' - T u'' + (rho s^2 + gamma s) u = 0``.  It is
expanded in the plain exponential basis ``exp(k_j z)`` over the four roots
``k_j`` of ``EI k^4 - T k^2 + P = 0``; the boundary conditions are solved as a
4x4 linear system in mpmath with enough digits to absorb the basis'
``exp(k l)`` dynamic range (which overflows double precision).
Nothing of e2esus is used.
"""

import mpmath


def _digits(k1l):
    # exp(|Re k1| l) spans ~ |Re k1| l / ln 10 decades; keep 40 more
    return int(40 + 2 * abs(mpmath.re(k1l)) / mpmath.log(10))


def _roots(s, T, EI, rho, gamma):
    P = rho * s**2 + gamma * s
    r = mpmath.sqrt(T**2 - 4 * EI * P)
    k1 = mpmath.sqrt((T + r) / (2 * EI))
    k2 = mpmath.sqrt((T - r) / (2 * EI))
    return [k1, -k1, k2, -k2]


def compliances(s, T, EI, rho, length, gamma=0, ends="clamped"):
    """``(u(0), u(l))`` per unit force at the top, forces ``g = Q(0) = 1``, ``r = -Q(l) = 0`` (m/N)."""
    with mpmath.workdps(30):
        k1l = _roots(mpmath.mpc(s), T, EI, rho, gamma)[0] * length
        dps = _digits(k1l)
    with mpmath.workdps(dps):
        s, T, EI, rho, length, gamma = (mpmath.mpmathify(x) for x in (s, T, EI, rho, length, gamma))
        ks = _roots(s, T, EI, rho, gamma)
        M = mpmath.matrix(4, 4)
        rhs = mpmath.matrix([1, 0, 0, 0])
        for j, k in enumerate(ks):
            el = mpmath.exp(k * length)
            q = EI * k**3 - T * k                        # shear operator on exp(kz)
            M[0, j] = q                                  # Q(0) = g
            M[1, j] = -q * el                            # -Q(l) = r
            second = k if ends == "clamped" else k**2    # u' or u''
            M[2, j] = second
            M[3, j] = second * el
        c = mpmath.lu_solve(M, rhs)
        u0 = sum(c[j] for j in range(4))
        ul = sum(c[j] * mpmath.exp(ks[j] * length) for j in range(4))
        return complex(u0), complex(ul)


def fixed_fixed_det(omega, T, EI, rho, length, ends="clamped"):
    """Real 4x4 determinant whose zeros in ``omega`` (rad/s) are the violin modes with both ends fixed.

    Undamped; basis ``exp(a z), exp(-a z), cos(b z), sin(b z)`` with
    ``EI a^4 - T a^2 - rho w^2 = 0`` and ``EI b^4 + T b^2 - rho w^2 = 0``.
    The exponential columns are scaled by ``exp(-a l)`` and ``1`` (a constant
    column factor does not move the zeros).
    """
    disc = mpmath.sqrt(T**2 + 4 * EI * rho * omega**2)
    a = mpmath.sqrt((T + disc) / (2 * EI))
    b = mpmath.sqrt((disc - T) / (2 * EI))
    L = length
    if ends == "clamped":
        rows = [
            [1, 1, 1, 0],
            [a, -a, 0, b],
            [mpmath.exp(a * L), mpmath.exp(-a * L), mpmath.cos(b * L), mpmath.sin(b * L)],
            [a * mpmath.exp(a * L), -a * mpmath.exp(-a * L), -b * mpmath.sin(b * L), b * mpmath.cos(b * L)],
        ]
    else:
        rows = [
            [1, 1, 1, 0],
            [a**2, a**2, -b**2, 0],
            [mpmath.exp(a * L), mpmath.exp(-a * L), mpmath.cos(b * L), mpmath.sin(b * L)],
            [a**2 * mpmath.exp(a * L), a**2 * mpmath.exp(-a * L), -b**2 * mpmath.cos(b * L), -b**2 * mpmath.sin(b * L)],
        ]
    scale = mpmath.exp(-a * L)
    for r in rows:
        r[0] = r[0] * scale
    return mpmath.det(mpmath.matrix(rows))


def violin_frequency(n, T, EI, rho, length, ends="clamped", dps=None):
    """n-th fixed-fixed violin frequency (Hz) by root finding on :func:`fixed_fixed_det`."""
    with mpmath.workdps(30):
        a0 = mpmath.sqrt(mpmath.mpf(T) / EI) * length
    digits = dps or _digits(a0)
    with mpmath.workdps(digits):
        T, EI, rho, length = (mpmath.mpmathify(x) for x in (T, EI, rho, length))
        d = mpmath.sqrt(EI / T)
        f0 = n / (2 * length) * mpmath.sqrt(T / rho) * (1 + 2 * d / length)
        w = mpmath.findroot(lambda x: fixed_fixed_det(x, T, EI, rho, length, ends), 2 * mpmath.pi * f0,
                            solver="secant", tol=mpmath.mpf(10) ** (10 - digits))
        return w / (2 * mpmath.pi)
