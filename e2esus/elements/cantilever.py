r"""The uniform Euler-Bernoulli cantilever of a distributed blade: its tip receptance and its two-port.

A beam of length ``L``, bending stiffness ``E I (1 + i phi)`` and mass per
length ``rho A`` carries ``w(x) e^{st}`` with ``E I w'''' + rho A s^2 w = 0``.
With ``lambda^4 = -s^2 rho A / (E I)`` (``rho A omega^2 / (E I)`` on the
imaginary axis), ``X = lambda L`` and

.. math::

    \Delta = \cosh X \sin X - \sinh X \cos X ,\qquad
    \Sigma = \cosh X \sin X + \sinh X \cos X ,\qquad
    \kappa = E I \lambda^3 ,

the beam clamped in slope at its root (``w'(0) = 0``) and free of moment at
its tip (``w''(L) = 0``) has, between the root and tip displacements
``(u_r, u_t)`` and the transverse forces ``(f_r, f_t)`` applied there, the
symmetric dynamic stiffness (derived in ``docs/blade.md``)

.. math::

    D = \frac{\kappa}{\Delta}\begin{pmatrix} 2 \cosh X\cos X & -(\cosh X + \cos X)\\
                                          -(\cosh X + \cos X) & 1 + \cosh X \cos X \end{pmatrix} ,
    \qquad \det D = -\frac{\kappa^2 \Sigma}{\Delta} .

Every entry is unchanged under ``X -> i X`` (``kappa`` and ``Delta`` both
change by ``-i``, ``Sigma`` by ``i``): a function of ``lambda^4`` only, so
the branch of the fourth root does not matter.  Limits: ``D -> (3 E I/L^3)
[[1, -1], [-1, 1]]`` for ``X -> 0``, and ``D_tt = 1/C`` is the tip stiffness
with the root held, ``C`` the clamped-free receptance below.  Poles of
``D``: ``Delta = 0`` (clamped-pinned, ``X = 3.9266, 7.0686, ...``); zeros
of ``det D``: ``Sigma = 0`` (guided-free, ``X = 2.3650, 5.4978, ...``).

The functions below return sympy expressions in hyperbolic functions only
(``sin x = -i sinh(i x)``, ``cos x = cosh(i x)``).
"""

from __future__ import annotations

import math

import sympy as sp

__all__ = ["beam_functions", "cantilever_receptance", "clamped_free_roots", "beam_roots", "two_port"]


def beam_functions(s, length, width, thickness, youngs_modulus, density, loss_angle=0):
    """``(kappa, ch, c, sh, sn)`` of the beam at ``s``: ``E I lambda^3`` and ``cosh X, cos X, sinh X, sin X``.

    Parameters
    ----------
    s : sympy expression
        Laplace variable, rad/s.
    length, width, thickness : sympy expressions
        m (bending across the thickness).
    youngs_modulus : sympy expression
        Pa.
    density : sympy expression
        kg/m^3.
    loss_angle : sympy expression
        Structural loss angle (rad): modulus ``E (1 + i phi)``.
    """
    L, w, t = (sp.sympify(v) for v in (length, width, thickness))
    EI = sp.sympify(youngs_modulus) * (1 + sp.I * sp.sympify(loss_angle)) * w * t**3 / 12
    rhoA = sp.sympify(density) * w * t
    lam = sp.sqrt(sp.sqrt(-s**2 * rhoA / EI))
    a, b = lam * L, sp.I * lam * L
    return EI * lam**3, sp.cosh(a), sp.cosh(b), sp.sinh(a), -sp.I * sp.sinh(b)


def cantilever_receptance(s, length, width, thickness, youngs_modulus, density, loss_angle=0):
    """Tip receptance (m/N) of a clamped-free uniform Euler-Bernoulli beam under a tip force.

    ``C(s) = Delta / (kappa (1 + cosh X cos X))`` (module notes); parameters
    as for :func:`beam_functions`.

    Returns
    -------
    sympy expression
        ``C(s)``, m/N; static limit ``L^3 / (3 E I)``.
    """
    kappa, ch, c, sh, sn = beam_functions(s, length, width, thickness, youngs_modulus, density, loss_angle)
    return (ch * sn - sh * c) / (kappa * (1 + ch * c))


def two_port(s, length, width, thickness, youngs_modulus, density, loss_angle=0, tip_mass=0):
    r"""The beam with a rigid tip mass ``M`` in the coordinates ``(u_r, delta = u_t - u_r)``: ``D'`` and its inverse.

    ``D_M = D + diag(0, M s^2)`` (module notes) seen in the root
    displacement and the tip's deflection relative to it,
    ``D' = T^T D_M T`` with ``T = [[1, 0], [1, 1]]`` (the generalised forces
    are the total force on the blade and the tip force), is, with
    ``P = (1 - cosh X)(1 - cos X)``, ``Q = 1 + 3 cosh X cos X - 2 (cosh X + cos X)``
    and ``R = 1 + cosh X cos X``,

    .. math::

        D' = \frac{\kappa}{\Delta}\begin{pmatrix} Q & P\\ P & R\end{pmatrix} + M s^2 \begin{pmatrix}1&1\\1&1\end{pmatrix},
        \qquad \det D' = \det D_M = \frac{\kappa N}{\Delta},\quad N = 2 M s^2 \cosh X\cos X - \kappa\Sigma .

    Its inverse is written from the adjugate with the common factor
    ``Delta`` cancelled, so that only ``N`` (the guided-free modes) is a
    pole.  ``P`` is computed as ``4 sinh^2(X/2) sinh^2(iX/2)`` and ``Q`` as
    ``2P - (1 - cosh X cos X)`` with ``1 - cosh X cos X = -sinh^2((1+i)X/2) -
    sinh^2((1-i)X/2)``: the static limits ``D'/s^2 -> [[m, 3m/8], [3m/8, k/s^2]]``
    (``m = rho A L``, ``k = 3 E I / L^3``) lose only ``O(X^2)`` digits.

    Returns
    -------
    dict
        ``"D"``: ``(pp, pd, dd)`` entries of ``D'`` (N/m), ``"inv"``: ``(pp, pd, dd)`` of ``D'^{-1}`` (m/N),
        ``"delta"``, ``"N"``, ``"kappa"``: the factors above.
    """
    L, w, t = (sp.sympify(v) for v in (length, width, thickness))
    EI = sp.sympify(youngs_modulus) * (1 + sp.I * sp.sympify(loss_angle)) * w * t**3 / 12
    rhoA = sp.sympify(density) * w * t
    lam = sp.sqrt(sp.sqrt(-s**2 * rhoA / EI))
    a, b = lam * L, sp.I * lam * L
    kappa = EI * lam**3
    ch, c, sh, sn = sp.cosh(a), sp.cosh(b), sp.sinh(a), -sp.I * sp.sinh(b)
    M = sp.sympify(tip_mass)
    delta = ch * sn - sh * c
    sigma = ch * sn + sh * c
    P = 4 * sp.sinh(a / 2)**2 * sp.sinh(b / 2)**2
    Q = 2 * P + sp.sinh((a + b) / 2)**2 + sp.sinh((a - b) / 2)**2
    R = 1 + ch * c
    N = 2 * M * s**2 * ch * c - kappa * sigma
    Ms2 = M * s**2
    D = (kappa * Q / delta + Ms2, kappa * P / delta + Ms2, kappa * R / delta + Ms2)
    inv = ((kappa * R + Ms2 * delta) / (kappa * N), -(kappa * P + Ms2 * delta) / (kappa * N),
           (kappa * Q + Ms2 * delta) / (kappa * N))
    return {"D": D, "inv": inv, "delta": delta, "N": N, "kappa": kappa}


def beam_roots(f, x_max):
    """Roots ``x`` of ``f(x) / cosh(x)`` in ``(0, x_max)``, one in every ``((n-1) pi, n pi)`` bracket that changes sign."""
    from scipy.optimize import brentq

    def g(x):
        return f(x) / math.cosh(x)

    out, n = [], 1
    while (n - 1) * math.pi < x_max:
        a, b = max((n - 1) * math.pi, 1e-9), n * math.pi
        if g(a) * g(b) < 0:
            x = brentq(g, a, b, xtol=1e-15, rtol=1e-15)
            if x < x_max:
                out.append(x)
        n += 1
    return out


def clamped_free_roots(x_max):
    """Roots ``x_n`` of ``1 + cos x cosh x = 0`` below ``x_max`` (one in every ``((n-1) pi, n pi)``)."""
    return beam_roots(lambda x: 1.0 + math.cos(x) * math.cosh(x), x_max)
