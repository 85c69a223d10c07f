"""Independent closed forms of the simple pendulum (seed eqs. (21)-(22)): a bob on one damped wire.

Written without any of e2esus's machinery.  With ``rho`` the wire's linear
density, ``T = m g`` its tension, ``a = sqrt(T/rho)`` the wave speed and
``s'^2 = (s^2 + (gamma/rho) s)/a^2``, the characteristic function is
``D(s) = 1 + m s^2 tanh(l s')/(T s')``; its zeros are the poles of both
responses of eq. (21).  The functions take the model file's parameters by
name (SI units) and a module ``lib`` for the arithmetic: ``numpy``,
``mpmath`` or ``sympy`` (symbolic parameters).
"""

import math

import mpmath
import numpy as np


def wave(wire_radius, wire_density, mass, g, lib=np):
    """``(T, a)``: the wire's tension (N) and wave speed (m/s)."""
    rho = wire_density * lib.pi * wire_radius**2
    T = mass * g
    return T, lib.sqrt(T / rho)


def _wavenumber(s, mass, wire_radius, wire_density, gamma_over_rho, g, lib):
    T, a = wave(wire_radius, wire_density, mass, g, lib)
    return T, lib.sqrt(s**2 + gamma_over_rho * s) / a


def characteristic(s, mass, length, wire_radius, wire_density, gamma_over_rho, g, lib=mpmath):
    """``D(s) = 1 + m s^2 tanh(l s')/(T s')`` (dimensionless) at ``s`` (rad/s)."""
    T, k = _wavenumber(s, mass, wire_radius, wire_density, gamma_over_rho, g, lib)
    return 1 + mass * s**2 * lib.tanh(length * k) / (T * k)


def eq21(s, mass, length, wire_radius, wire_density, gamma_over_rho, g, lib=np):
    """Eq. (21) at ``s`` (rad/s): ``(X_b/X_s, X_b/F)``, dimensionless and m/N."""
    T, k = _wavenumber(s, mass, wire_radius, wire_density, gamma_over_rho, g, lib)
    den = characteristic(s, mass, length, wire_radius, wire_density, gamma_over_rho, g, lib)
    return 1 / lib.cosh(k * length) / den, lib.tanh(length * k) / (T * k) / den


def undamped_roots(v, n_max):
    """The first ``n_max + 1`` undamped poles as ``x = w l/a``, and ``a`` (m/s).

    On ``s = i w`` (``gamma = 0``) ``D = 0`` reads ``1 - (m w a/T) tan(w l/a) = 0``,
    written without poles as ``cos x - c x sin x = 0``, ``c = m a^2/(T l)``;
    root ``n`` lies in ``(n pi, n pi + pi/2)``.  Solved in 30-digit mpmath.
    ``v`` holds the parameters by name (SI units).
    """
    T, a = wave(v["wire_radius"], v["wire_density"], v["mass"], v["g"], math)
    c = v["mass"] * a**2 / (T * v["length"])
    out = []
    with mpmath.workdps(30):
        for n in range(n_max + 1):
            x0 = 0.05 if n == 0 else n * math.pi + 1 / (c * n * math.pi)
            out.append(float(mpmath.findroot(lambda x: mpmath.cos(x) - c * x * mpmath.sin(x), x0)))
    return out, a


def undamped_frequencies(v, n_max):
    """The first ``n_max + 1`` undamped pole frequencies (Hz) of :func:`undamped_roots`, and ``a`` (m/s)."""
    xs, a = undamped_roots(v, n_max)
    return [x * a / v["length"] / (2 * math.pi) for x in xs], a
