r"""Complex arithmetic over CasADi's real scalar expressions.

CasADi's ``SX`` and ``MX`` are real: a complex number is carried here as a
pair ``(re, im)`` of ``SX`` scalars, the class :class:`CSX`.  Every function
works on the principal branch and is written to avoid overflow and
cancellation:

* division uses Smith's algorithm, written without branches (the larger of
  the two denominator components is selected with ``if_else`` and divided
  into the smaller), so ``|c|^2 + |d|^2`` is never formed;
* the principal square root computes the larger of its two components first,
  ``t = sqrt((|a| + |z|)/2)``, and the other one as ``|b|/(2t)``; the naive
  ``sqrt((|z| - a)/2)`` loses about ``|z|/|b|`` in relative accuracy when
  ``a > 0`` and ``b`` is small;
* the hyperbolic functions are evaluated on ``w = ±z`` with ``Re w >= 0``
  through ``q = 1 - exp(-2w)``, computed as ``-expm1(-2w)`` with a complex
  ``expm1`` free of cancellation for ``Re w >= 0``, and ``exp(-w)``:

  .. math::

     \tanh w = \frac{q}{2-q},\quad \coth w = \frac{2-q}{q},\quad
     \operatorname{csch} w = \frac{2e^{-w}}{q},\quad
     \operatorname{sech} w = \frac{2e^{-w}}{2-q},\quad
     \sinh w = \frac{q}{2e^{-w}},\quad \cosh w = \frac{2-q}{2e^{-w}} .

  These neither overflow for large ``Re w`` (``e^{-w}`` underflows to the
  correct limit) nor cancel for small ``|w|`` (``q`` is relatively accurate).

Structural zeros are kept: a real quantity is a pair whose imaginary part is
the ``SX`` constant zero, and CasADi's own simplification of ``0 * x`` and
``x + 0`` removes the corresponding operations from the generated code.
"""

from __future__ import annotations

import casadi as ca

__all__ = [
    "CSX", "as_csx", "add", "sub", "mul", "div", "recip", "recip_fast", "neg", "conj", "absval",
    "sqrt", "exp", "expm1", "log", "pow_int", "pow_real",
    "sinh", "cosh", "tanh", "coth", "csch", "sech", "sin", "cos", "tan",
    "hyperbolic_kernel", "HyperbolicKernel",
]


def _is_zero(x) -> bool:
    """True when ``x`` is the structural (constant) zero."""
    if isinstance(x, (int, float)):
        return x == 0
    return bool(x.is_zero())


def _sx(x):
    return x if isinstance(x, ca.SX) else ca.SX(float(x))


class CSX:
    """A complex scalar ``re + 1j*im`` with ``re``, ``im`` scalar ``casadi.SX``.

    Parameters
    ----------
    re, im : casadi.SX or float
        Real and imaginary parts (1x1).
    re_nonneg : bool
        Whether ``re >= 0`` is known (lets the hyperbolic functions skip
        their sign reduction).
    """

    __slots__ = ("re", "im", "re_nonneg")

    def __init__(self, re, im=0.0, re_nonneg=False):
        self.re = _sx(re)
        self.im = _sx(im)
        #: True when ``Re >= 0`` is known at build time (principal square roots,
        #: their products with nonnegative reals)
        self.re_nonneg = bool(re_nonneg)

    @property
    def is_real(self) -> bool:
        """True when the imaginary part is structurally zero."""
        return _is_zero(self.im)

    def __add__(self, other):
        return add(self, as_csx(other))

    __radd__ = __add__

    def __sub__(self, other):
        return sub(self, as_csx(other))

    def __rsub__(self, other):
        return sub(as_csx(other), self)

    def __mul__(self, other):
        return mul(self, as_csx(other))

    __rmul__ = __mul__

    def __truediv__(self, other):
        return div(self, as_csx(other))

    def __rtruediv__(self, other):
        return div(as_csx(other), self)

    def __neg__(self):
        return neg(self)

    def __repr__(self) -> str:
        return f"CSX({self.re}, {self.im})"


def as_csx(x) -> CSX:
    """Convert a number, ``SX`` scalar or :class:`CSX` to :class:`CSX`."""
    if isinstance(x, CSX):
        return x
    if isinstance(x, complex):
        return CSX(x.real, x.imag)
    return CSX(x, 0.0)


def add(a: CSX, b: CSX) -> CSX:
    """``a + b``."""
    return CSX(a.re + b.re, a.im + b.im)


def sub(a: CSX, b: CSX) -> CSX:
    """``a - b``."""
    return CSX(a.re - b.re, a.im - b.im)


def neg(a: CSX) -> CSX:
    """``-a``."""
    return CSX(-a.re, -a.im)


def conj(a: CSX) -> CSX:
    """Complex conjugate of ``a``."""
    return CSX(a.re, -a.im)


def mul(a: CSX, b: CSX) -> CSX:
    """``a * b`` (four real products, fewer when a part is structurally zero)."""
    if a.is_real and b.is_real:
        return CSX(a.re * b.re, 0.0)
    if b.is_real:
        return CSX(a.re * b.re, a.im * b.re)
    if a.is_real:
        return CSX(a.re * b.re, a.re * b.im)
    return CSX(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re)


def scale(a: CSX, r, r_nonneg=False) -> CSX:
    """``a * r`` for a real ``r`` (``r_nonneg``: ``r >= 0`` is known)."""
    return CSX(a.re * r, a.im * r, re_nonneg=a.re_nonneg and r_nonneg)


def div(a: CSX, b: CSX) -> CSX:
    """``a / b`` by Smith's algorithm (no overflow of ``|b|^2``).

    With ``p`` the denominator component of larger modulus and ``q`` the
    other, ``r = q/p`` and ``den = p + q r``; both branches of Smith's
    algorithm then share one formula up to a swap of the numerator's parts,
    which is done with selections rather than branches.
    """
    if b.is_real:
        if a.is_real:
            return CSX(a.re / b.re, 0.0)
        t2 = 2.0 / b.re  # see recip_fast: keeps one division
        return CSX((0.5 * a.re) * t2, (0.5 * a.im) * t2)
    if _is_zero(b.re):
        # a / (i d) = (a_im - i a_re) / d
        t2 = 2.0 / b.im
        return CSX((0.5 * a.im) * t2, (-0.5 * a.re) * t2)
    c, d = b.re, b.im
    big = ca.fabs(c) >= ca.fabs(d)
    p = ca.if_else(big, c, d)
    q = ca.if_else(big, d, c)
    r = q / p
    inv2 = 2.0 / (p + q * r)  # twice 1/den (see recip_fast: one division, not two)
    # branch |c|>=|d|: re = (a + b r)/den, im = (b - a r)/den
    # branch |c|< |d|: re = (b + a r)/den, im = -(a - b r)/den
    if a.is_real:
        u = ca.if_else(big, a.re, 0.0)
        v = ca.if_else(big, 0.0, a.re)
    else:
        u = ca.if_else(big, a.re, a.im)
        v = ca.if_else(big, a.im, a.re)
    sgn = ca.if_else(big, 0.5, -0.5)
    return CSX((0.5 * (u + v * r)) * inv2, (sgn * (v - u * r)) * inv2)


def recip(b: CSX) -> CSX:
    """``1 / b`` by Smith's algorithm.

    With ``big = |c| >= |d|`` (``b = c + i d``), ``r = d/c`` or ``c/d`` and
    ``inv = 1/(c + d r)`` or ``1/(c r + d)``, the result is ``(inv, -r inv)``
    or ``(r inv, -inv)``.
    """
    if b.is_real:
        return CSX(1.0 / b.re, 0.0)
    if _is_zero(b.re):
        return CSX(0.0, -1.0 / b.im)
    c, d = b.re, b.im
    big = ca.fabs(c) >= ca.fabs(d)
    p = ca.if_else(big, c, d)
    q = ca.if_else(big, d, c)
    r = q / p
    inv2 = 2.0 / (p + q * r)  # twice 1/den (see recip_fast: one division, not two)
    inv = 0.5 * inv2
    t = (0.5 * r) * inv2
    return CSX(ca.if_else(big, inv, t), -ca.if_else(big, t, inv))


#: ``c^2 + d^2`` must lie in ``[_DEN_MIN, _DEN_MAX]`` for :func:`recip_fast`'s result to be valid
_DEN_MIN = 2.0 ** -1020
_DEN_MAX = 2.0 ** 1020


def recip_fast(b: CSX):
    """``1 / b = conj(b) / |b|^2`` with one division, and a range flag.

    Where ``|b|^2`` neither overflows nor underflows this is as accurate as
    Smith's algorithm (a sum of two nonnegative squares does not cancel); the
    returned flag is 1 where ``|b|^2`` is outside ``[2^-1020, 2^1020]``, so
    that the caller can recompute those points with :func:`recip`.  It keeps a
    single division on the chain of dependent pivots of an elimination.

    Returns
    -------
    (CSX, casadi.SX)
        The reciprocal and the flag (0 or 1; constant 0 when ``b`` is
        structurally real or imaginary, which needs no check).
    """
    if b.is_real:
        return CSX(1.0 / b.re, 0.0), ca.SX(0.0)
    if _is_zero(b.re):
        return CSX(0.0, -1.0 / b.im), ca.SX(0.0)
    c, d = b.re, b.im
    den = c * c + d * d
    # CasADi rewrites x * (1/y) as x / y, which would turn one division into
    # two; (x/2) * (2/y) is bit-identical and keeps a single division
    t2 = 2.0 / den
    bad = (den < _DEN_MIN) + (den > _DEN_MAX)
    return CSX((0.5 * c) * t2, (-0.5 * d) * t2), bad


def range_flag(flags):
    """The sum of the range flags of :func:`recip_fast` (``SX``, densified): nonzero where any was raised."""
    bad = ca.SX(0.0)
    for fl in flags:
        bad = bad + fl
    return ca.densify(bad)


def absval(a: CSX):
    """``|a|`` as a real ``SX`` (``hypot``, no overflow)."""
    if a.is_real:
        return ca.fabs(a.re)
    if _is_zero(a.re):
        return ca.fabs(a.im)
    return ca.hypot(a.re, a.im)


def sqrt(a: CSX) -> CSX:
    """Principal square root (``Re >= 0``; ``Im`` has the sign of ``Im a``).

    The larger component ``t = sqrt((|a_re| + |a|)/2)`` is computed first, the
    other as ``|a_im| / (2t)``.  A zero imaginary part is treated as ``+0``
    (the negative real axis maps to the positive imaginary axis).
    """
    if a.is_real:
        x = a.re
        t = ca.sqrt(ca.fabs(x))
        nonneg = x >= 0
        return CSX(ca.if_else(nonneg, t, 0.0), ca.if_else(nonneg, 0.0, t), re_nonneg=True)
    x, y = a.re, a.im
    t = ca.sqrt((ca.fabs(x) + absval(a)) * 0.5)
    # |y| and copysign(t, y) as products with sgn = copysign(1, y): the same values bit for bit, and a derivative
    # that is right on the negative real axis too (an undamped wire's s'^2 at zero damping, approached from
    # Im > 0), where d|y|/dy = sign(0) = 0 would drop the first-order change
    sgn = ca.copysign(1.0, y)
    # t == 0 only for a == 0, where the other component is 0 as well
    other = (y * sgn) / (2.0 * ca.if_else(t > 0, t, 1.0))
    nonneg = x >= 0
    re = ca.if_else(nonneg, t, other)
    im = ca.if_else(nonneg, other, t)
    return CSX(re, im * sgn, re_nonneg=True)


def exp(a: CSX) -> CSX:
    """``exp(a)``."""
    if a.is_real:
        return CSX(ca.exp(a.re), 0.0)
    m = ca.exp(a.re)
    return CSX(m * ca.cos(a.im), m * ca.sin(a.im))


def expm1(a: CSX) -> CSX:
    r"""``exp(a) - 1``, accurate for small ``|a|``.

    ``Re = expm1(x) cos y - 2 sin^2(y/2)``, ``Im = e^x sin y`` (with
    ``sin y = 2 sin(y/2) cos(y/2)``); for ``x <= 0`` both terms of the real
    part are of one sign when ``cos y >= 0`` and the sum is ``<= -1`` otherwise,
    so nothing cancels.  (For ``x > 0`` the real part can cancel near
    ``expm1(x) cos y = 2 sin^2(y/2)``; the absolute error stays ``O(eps |a|)``.)
    """
    if a.is_real:
        return CSX(ca.expm1(a.re), 0.0)
    x, y = a.re, a.im
    em1 = ca.expm1(x)
    sh = ca.sin(0.5 * y)
    ch = ca.cos(0.5 * y)
    two_s2 = 2.0 * sh * sh
    cos_y = 1.0 - two_s2
    sin_y = 2.0 * sh * ch
    return CSX(em1 * cos_y - two_s2, (1.0 + em1) * sin_y)


def log(a: CSX) -> CSX:
    """Principal logarithm, ``Im`` in ``(-pi, pi]``."""
    return CSX(ca.log(absval(a)), ca.atan2(a.im, a.re))


def pow_int(a: CSX, n: int) -> CSX:
    """``a**n`` for an integer ``n`` (binary powering; one reciprocal if ``n < 0``)."""
    n = int(n)
    if n == 0:
        return CSX(1.0, 0.0)
    if n < 0:
        return recip(pow_int(a, -n))
    result = None
    base = a
    while n:
        if n & 1:
            result = base if result is None else mul(result, base)
        n >>= 1
        if n:
            base = mul(base, base)
    return result


def pow_real(a: CSX, e: float) -> CSX:
    """Principal ``a**e`` for a real exponent ``e``, ``exp(e log a)``."""
    lg = log(a)
    return exp(CSX(lg.re * e, lg.im * e))


def hyperbolic_kernel(z: CSX):
    """Common parts of the hyperbolic functions of ``z``.

    Returns
    -------
    HyperbolicKernel
        ``(sgn, q, e1)`` with ``sgn = +1`` if ``Re z >= 0`` else ``-1``
        (``w = sgn z`` has ``Re w >= 0``), ``q = 1 - exp(-2w)`` (relatively
        accurate for small ``|w|``) and ``e1 = exp(-w)``; the reciprocals of
        ``q`` and ``2 - q`` are computed on first use and shared.
    """
    if z.is_real:
        x = z.re
        if z.re_nonneg:
            sgn, a = ca.SX(1.0), x
        else:
            sgn = ca.if_else(x >= 0, 1.0, -1.0)
            a = sgn * x         # |x|, with the derivative sgn also at x = 0 (fabs's is 0 there)
        return HyperbolicKernel(sgn, CSX(-ca.expm1(-2.0 * a), 0.0), CSX(ca.exp(-a), 0.0))
    if _is_zero(z.re):
        # w = i y (sign of Re is +0): q = 1 - exp(-2iy) = 2 sin y (sin y + i cos y)
        y = z.im
        sy, cy = ca.sin(y), ca.cos(y)
        return HyperbolicKernel(ca.SX(1.0), CSX(2.0 * sy * sy, 2.0 * sy * cy), CSX(cy, -sy))
    if z.re_nonneg:
        sgn, a, b = ca.SX(1.0), z.re, z.im
    else:
        sgn = ca.if_else(z.re >= 0, 1.0, -1.0)
        # |Re z| as sgn Re z: the derivative is sgn also at Re z = 0 (a lossless wire at s = i w), where fabs's
        # derivative is 0 and an exact sensitivity to a damping rate would lose its first-order term
        a = sgn * z.re
        b = sgn * z.im
    # exp(-w) = e (cos b - i sin b) with e = exp(-a) (relatively accurate for any a);
    # 1 - exp(-2w) = -expm1(-2a - 2ib) with expm1(-2a) for small a
    e = ca.exp(-a)
    em2 = ca.expm1(-2.0 * a)
    sb, cb = ca.sin(b), ca.cos(b)
    two_s2 = 2.0 * sb * sb                # 1 - cos 2b
    # expm1(-2a - 2ib) = em2 cos 2b - 2 sin^2 b  - i exp(-2a) sin 2b
    q_re = two_s2 - em2 * (1.0 - two_s2)
    q_im = (e * e) * (2.0 * sb * cb)
    return HyperbolicKernel(sgn, CSX(q_re, q_im), CSX(e * cb, -e * sb), z=(a, e, em2, sb, cb))


def _componentwise(k, which, fallback):
    """``which`` of the kernel's argument from :meth:`HyperbolicKernel.parts` where ``|Re z| <= 20``, else ``fallback()``."""
    if k.z is None:
        return fallback()
    sa, ch, sb, cb, small = k.parts()
    if which == "tanh":
        num, den = (sa * ch, sb * cb), sa * sa + cb * cb
    elif which == "coth":
        num, den = (sa * ch, -(sb * cb)), sa * sa + sb * sb
    elif which == "csch":
        num, den = (sa * cb, -(ch * sb)), sa * sa + sb * sb
    elif which == "sech":
        num, den = (ch * cb, -(sa * sb)), sa * sa + cb * cb
    elif which == "sinh":
        num, den = (sa * cb, ch * sb), None
    else:
        num, den = (ch * cb, sa * sb), None
    if den is not None:
        inv = 1.0 / den
        num = (num[0] * inv, num[1] * inv)
        small = ca.logic_and(small, den >= 1e-280)      # |z| ~ 1e-150 and below: the kernel's expm1 is exact
    far = fallback()
    if which in ("tanh", "coth", "csch", "sinh"):
        num = (k.sgn * num[0], k.sgn * num[1])      # odd: f(z) = sgn f(w)
    return CSX(ca.if_else(small, num[0], far.re), ca.if_else(small, num[1], far.im))


def _odd(sgn, v: CSX) -> CSX:
    if isinstance(sgn, ca.SX) and sgn.is_constant() and float(sgn) == 1.0:
        return v
    return CSX(sgn * v.re, sgn * v.im)


class HyperbolicKernel:
    """``(sgn, q, e1)`` of :func:`hyperbolic_kernel`, with shared reciprocals."""

    __slots__ = ("sgn", "q", "e1", "_inv_q", "_inv_p", "_inv_e1", "reciprocal", "z", "_parts")

    def __init__(self, sgn, q, e1, z=None):
        self.sgn, self.q, self.e1 = sgn, q, e1
        #: ``(a, exp(-a), expm1(-2a), sin b, cos b)`` of a general complex argument ``w = a + i b`` (see :meth:`parts`)
        self.z = z
        self._parts = None
        self._inv_q = self._inv_p = self._inv_e1 = None
        #: the reciprocal used for ``1/q`` etc. (replaceable, e.g. by a range-checked one)
        self.reciprocal = recip

    def __iter__(self):
        return iter((self.sgn, self.q, self.e1))

    @property
    def p(self) -> CSX:
        """``2 - q = 1 + exp(-2w)``."""
        return sub(CSX(2.0), self.q)

    @property
    def inv_q(self) -> CSX:
        """``1/q``."""
        if self._inv_q is None:
            self._inv_q = self.reciprocal(self.q)
        return self._inv_q

    @property
    def inv_p(self) -> CSX:
        """``1/(2 - q)``."""
        if self._inv_p is None:
            self._inv_p = self.reciprocal(self.p)
        return self._inv_p

    def parts(self):
        """``(sinh a, cosh a, sin b, cos b, small)`` of ``w = sgn z = a + i b`` (``a >= 0``).

        The component formulas built from them, e.g.
        ``tanh w = (sinh a cosh a + i sin b cos b)/(sinh^2 a + cos^2 b)``,
        give each component to its own relative accuracy: the denominators
        are sums of squares.  The quotient ``q/(2 - q)`` of the kernel
        instead forms ``Re tanh z`` as ``(1 - |exp(-2 z)|^2)/|2 - q|^2``, a
        difference of numbers near 1 that loses ``1/|a|`` in relative
        accuracy when ``|a| << 1`` -- exactly the small dissipative part of
        a lightly damped wire's ``tanh(s' l/2)``, which the
        fluctuation-dissipation theorem needs.  ``small`` is ``|a| <= 20``:
        beyond it the kernel is used (``exp(-2|a|)`` is below 1e-17 there).
        """
        if self._parts is None:
            # of w = sgn z (Re w = a >= 0), from the kernel's own exp(-a), expm1(-2a), sin b, cos b
            a, e, em2, sb, cb = self.z
            inv_2e = 1.0 / (2.0 * e)
            self._parts = (-em2 * inv_2e, (2.0 + em2) * inv_2e, sb, cb, a <= 20.0)
        return self._parts

    @property
    def inv_2e1(self) -> CSX:
        """``1/(2 exp(-w))``."""
        if self._inv_e1 is None:
            self._inv_e1 = self.reciprocal(scale(self.e1, 2.0))
        return self._inv_e1


def tanh(z: CSX, kernel=None) -> CSX:
    """Hyperbolic tangent, ``q/(2-q)``."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "tanh", lambda: _odd(k.sgn, mul(k.q, k.inv_p)))


def coth(z: CSX, kernel=None) -> CSX:
    """Hyperbolic cotangent, ``(2-q)/q``."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "coth", lambda: _odd(k.sgn, mul(k.p, k.inv_q)))


def csch(z: CSX, kernel=None) -> CSX:
    """Hyperbolic cosecant, ``2 exp(-w)/q``."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "csch", lambda: _odd(k.sgn, mul(scale(k.e1, 2.0), k.inv_q)))


def sech(z: CSX, kernel=None) -> CSX:
    """Hyperbolic secant, ``2 exp(-w)/(2-q)``."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "sech", lambda: mul(scale(k.e1, 2.0), k.inv_p))


def sinh(z: CSX, kernel=None) -> CSX:
    """Hyperbolic sine, ``q/(2 exp(-w))`` (overflows only where ``sinh`` does)."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "sinh", lambda: _odd(k.sgn, mul(k.q, k.inv_2e1)))


def cosh(z: CSX, kernel=None) -> CSX:
    """Hyperbolic cosine, ``(2-q)/(2 exp(-w))``."""
    k = kernel or hyperbolic_kernel(z)
    return _componentwise(k, "cosh", lambda: mul(k.p, k.inv_2e1))


def _times_i(z: CSX) -> CSX:
    return CSX(-z.im, z.re)


def _times_minus_i(z: CSX) -> CSX:
    return CSX(z.im, -z.re)


def sin(z: CSX) -> CSX:
    """Sine, ``-i sinh(i z)``."""
    if z.is_real:
        return CSX(ca.sin(z.re), 0.0)
    return _times_minus_i(sinh(_times_i(z)))


def cos(z: CSX) -> CSX:
    """Cosine, ``cosh(i z)``."""
    if z.is_real:
        return CSX(ca.cos(z.re), 0.0)
    return cosh(_times_i(z))


def tan(z: CSX) -> CSX:
    """Tangent, ``-i tanh(i z)``."""
    if z.is_real:
        return CSX(ca.tan(z.re), 0.0)
    return _times_minus_i(tanh(_times_i(z)))

