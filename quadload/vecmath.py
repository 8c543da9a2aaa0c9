"""Branch-free vector maths: ``sin``, ``cos``, ``sincos``, ``asin``, ``atan2`` for lane kernels.

Why it exists
-------------
The lane kernel of the simulator runs a block of runs as structure of arrays with the
lane loop innermost; LLVM vectorises that loop only when every call in its body is inlined and
free of data-dependent branches. numba 0.68 has no SVML, so ``np.sin`` and friends inside the
loop are scalar libm calls and block vectorisation. The functions here are written so that they
do vectorise: range reduction and polynomials, with every per-element choice made by a *select*
(an LLVM ``select`` instruction, a blend once vectorised; checked by ``tests/test_vecmath.py``
on the compiled assembly), no table look-ups and no ``if`` on data.

Method
------
* ``sin``/``cos``/``sincos``: Cody-Waite reduction ``x = k pi/2 + r``, ``k = rint(2x/pi)``, with
  pi/2 split into three 33-bit parts and a tail (the constants of fdlibm's ``__ieee754_rem_pio2``):
  ``k * part`` is exact for ``|k| <= 2**20``, every subtraction is an exact two-sum, so ``r`` is
  known as a double-double ``(rh, rl)`` to about 2**-100 relative even where ``x`` is close to a
  multiple of pi/2. ``sin r`` and ``cos r`` on ``|r| <= pi/4`` are fdlibm's minimax kernels
  (``__kernel_sin``, ``__kernel_cos``, degree 13 and 14, with the low part ``rl``), and the
  quadrant ``k mod 4`` picks and signs them by selects. Beyond ``|x| <= SINCOS_MAX_ARG``
  (``2**19 pi``, about 1.65e6 rad) the products are no longer exact; the functions return NaN
  there instead of an inaccurate number (numpy's libm still answers: documented limit).
* ``asin``: for ``|x| < 1/2``, ``asin x = x + x t R(t)`` with ``t = x**2``; for ``|x| >= 1/2``,
  ``asin |x| = pi/2 - 2 asin s``, ``s = sqrt((1 - |x|)/2)`` (exact argument), with ``s`` and
  ``pi/2`` carried as double-doubles (Dekker product for the square root's residual) so that the
  cancellation near ``|x| = 1/2`` costs no accuracy. ``R`` is one degree-12 polynomial on
  ``[0, 1/4]`` for both branches.
* ``atan2``: ``n = min(|x|, |y|)``, ``d = max(|x|, |y|)``; ``atan(n/d)`` directly for
  ``n/d <= 1/2`` and as ``pi/4 + atan((n - d)/(n + d))`` above (``n - d`` exact there), one
  division either way; ``atan u = u + u s Q(s)``, ``s = u**2 <= 1/4``, degree-12 ``Q``. The
  octant is restored by adding a multiple ``j pi/4`` (``j`` in 0..4, ``pi/4`` as a double-double
  whose high part has 50 bits so ``j pi/4`` is exact) and the sign of ``y`` by ``copysign``.
  Zeros, infinities and NaN follow C99 / numpy.

``R`` and ``Q`` are Chebyshev interpolants of degree 12 of ``(asin sqrt t - sqrt t)/t**1.5`` and
``(atan sqrt t - sqrt t)/t**1.5`` on ``[0, 1/4]``, computed with mpmath at 60 digits and rounded
to double (their relative error is below 1.2e-16 and 6e-17 on the interval).

Floating-point contract
-----------------------
The steps whose exactness the accuracy rests on (products and differences of the reduction,
two-sums, Dekker splits), and the operation consuming each of their results, are emitted as
LLVM instructions carrying only a flag that has no effect on them (``arcp`` on add/sub/mul,
``contract`` on a division): numba's ``fastmath=True`` pass leaves flagged instructions alone,
so a fastmath caller may contract and reassociate the polynomials (changing the last bits) but
cannot fold the exact steps away. (The consumer must be strict too: LLVM rewrites
``(a - b) - c`` as ``a - (b + c)`` when only the outer subtraction allows
reassociation.) Under ``fastmath`` LLVM also assumes finite values, so the NaN
and infinity rules above hold only without ``fastmath``; with it, inputs must be finite and (for
``asin``) in ``[-1, 1]``.

Use
---
Each function is a numba kernel compiled with ``inline='always'`` (via
:func:`quadload._jit.kernel`): call it per element inside a compiled loop. ``.py_func`` is the
same code as plain Python/numpy; it accepts scalars or arrays (elementwise) and gives the same
bits as the compiled kernel in a caller without ``fastmath``. Measured errors, in ulp of the
correctly rounded result (mpmath), on the ranges the docstrings name, are asserted by
``tests/test_vecmath.py``; throughput figures are in ``benchmarks/README.md``.
"""

from __future__ import annotations

import numpy as np

from ._jit import HAVE_NUMBA, kernel

__all__ = ["SINCOS_MAX_ARG", "sin", "cos", "sincos", "asin", "atan2"]

#: Largest |x| for which ``sin``/``cos``/``sincos`` answer (2**19 pi: |k| <= 2**20 quarter
#: turns, so the Cody-Waite products are exact); beyond it they return NaN.
SINCOS_MAX_ARG = 2.0**19 * np.pi

# ---------------------------------------------------------------------------------------------
# Strict arithmetic and selects: plain Python/numpy here, inlined LLVM instructions in numba.
# ---------------------------------------------------------------------------------------------


def _add(a, b):
    """``a + b``, exempt from a caller's fastmath (see the module docstring)."""
    return a + b


def _sub(a, b):
    """``a - b``, exempt from a caller's fastmath."""
    return a - b


def _mul(a, b):
    """``a * b``, exempt from a caller's fastmath."""
    return a * b


def _div(a, b):
    """``a / b``, exempt from a caller's fastmath and from numba's division-by-zero check (the
    callers never divide by zero)."""
    return a / b


def _select(c, a, b):
    """``a`` where ``c`` else ``b`` (elementwise); a select instruction in compiled code."""
    return np.where(c, a, b)


if HAVE_NUMBA:  # pragma: no branch
    from numba import types
    from numba.extending import intrinsic, overload, register_jitable

    def _strict_intrinsic(opname, flag="arcp"):
        """An intrinsic emitting one float64 ``fadd``/``fsub``/``fmul``/``fdiv`` carrying one
        flag that means nothing to it (``arcp`` for add/sub/mul, ``contract`` for a lone
        division): numba's fastmath pass skips instructions that already carry flags, so the
        result is the IEEE operation, and a division gets no zero check."""

        @intrinsic
        def strict(typingctx, a, b):
            if not (isinstance(a, types.Float) and isinstance(b, types.Float)):
                return None

            def codegen(context, builder, sig, args):
                x = context.cast(builder, args[0], sig.args[0], types.float64)
                y = context.cast(builder, args[1], sig.args[1], types.float64)
                return getattr(builder, opname)(x, y, flags=(flag,))

            return types.float64(a, b), codegen

        return strict

    # The one-instruction overloads are compiled once per signature and inlined by LLVM
    # (numba-level inlining at every call site made the kernels 3 to 4 times slower to
    # compile, with the same machine code).
    _INLINE = "never"
    _fadd_strict = _strict_intrinsic("fadd")
    _fsub_strict = _strict_intrinsic("fsub")
    _fmul_strict = _strict_intrinsic("fmul")
    _fdiv_strict = _strict_intrinsic("fdiv", "contract")

    @overload(_add, inline=_INLINE)
    def _ov_add(a, b):
        return lambda a, b: _fadd_strict(a, b)

    @overload(_sub, inline=_INLINE)
    def _ov_sub(a, b):
        return lambda a, b: _fsub_strict(a, b)

    @overload(_mul, inline=_INLINE)
    def _ov_mul(a, b):
        return lambda a, b: _fmul_strict(a, b)

    @intrinsic
    def _select_instr(typingctx, c, a, b):
        """One LLVM ``select`` (a blend once vectorised) on float64 values."""
        if not (isinstance(c, types.Boolean) and isinstance(a, (types.Float, types.Integer))
                and isinstance(b, (types.Float, types.Integer))):
            return None

        def codegen(context, builder, sig, args):
            x = context.cast(builder, args[1], sig.args[1], types.float64)
            y = context.cast(builder, args[2], sig.args[2], types.float64)
            return builder.select(args[0], x, y)

        return types.float64(c, a, b), codegen

    @overload(_div, inline=_INLINE)
    def _ov_div(a, b):
        return lambda a, b: _fdiv_strict(a, b)

    @overload(_select, inline=_INLINE)
    def _ov_select(c, a, b):
        return lambda c, a, b: _select_instr(c, a, b)

    def _helper(fn):
        """Plain function in Python, inlined into compiled callers."""
        return register_jitable(inline="always")(fn)

else:  # pragma: no cover

    def _helper(fn):
        return fn


# ---------------------------------------------------------------------------------------------
# Error-free transformations (Knuth's two-sum, Dekker's split and product)
# ---------------------------------------------------------------------------------------------


@_helper
def _two_sum(a, b):
    """``(s, e)`` with ``s = fl(a + b)`` and ``s + e = a + b`` exactly (6 operations, no
    condition on the magnitudes)."""
    s = _add(a, b)
    bb = _sub(s, a)
    e = _add(_sub(a, _sub(s, bb)), _sub(b, bb))
    return s, e


@_helper
def _two_prod(a, b):
    """``(p, e)`` with ``p = fl(a b)`` and ``p + e = a b`` exactly (Dekker, no FMA; |a|, |b| <
    2**996)."""
    p = _mul(a, b)
    ca = _mul(134217729.0, a)  # 2**27 + 1
    ah = _sub(ca, _sub(ca, a))
    al = _sub(a, ah)
    cb = _mul(134217729.0, b)
    bh = _sub(cb, _sub(cb, b))
    bl = _sub(b, bh)
    e = _add(_add(_add(_sub(_mul(ah, bh), p), _mul(ah, bl)), _mul(al, bh)), _mul(al, bl))
    return p, e


# ---------------------------------------------------------------------------------------------
# sin, cos
# ---------------------------------------------------------------------------------------------

_TWO_OVER_PI = float.fromhex("0x1.45f306dc9c883p-1")
# pi/2 = _PIO2_1 + _PIO2_2 + _PIO2_3 + _PIO2_3T (+ ~2**-160): three 33-bit parts and a tail
_PIO2_1 = float.fromhex("0x1.921fb544p+0")
_PIO2_2 = float.fromhex("0x1.0b4611a6p-34")
_PIO2_3 = float.fromhex("0x1.3198a2ep-69")
_PIO2_3T = float.fromhex("0x1.b839a252049c1p-104")

# fdlibm __kernel_sin / __kernel_cos minimax coefficients on [-pi/4, pi/4]
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@_helper
def _reduce_pio2(x):
    """``(k, rh, rl)`` with ``x = k pi/2 + rh + rl``, ``|rh| <~ pi/4``, ``rh = fl(rh + rl)``;
    exact to ~2**-100 relative for ``|k| <= 2**20``."""
    k = np.rint(x * _TWO_OVER_PI)
    r1 = _sub(x, _mul(k, _PIO2_1))  # exact: k * _PIO2_1 exact, result on x's grid
    a, ea = _two_sum(r1, -_mul(k, _PIO2_2))
    b, eb = _two_sum(a, -_mul(k, _PIO2_3))
    lo = _sub(_add(ea, eb), _mul(k, _PIO2_3T))
    rh, rl = _two_sum(b, lo)
    return k, rh, rl


@_helper
def _sin_kernel(x, y):
    """sin(x + y) for |x| <= ~pi/4, |y| <= ulp(x)/2 (fdlibm ``__kernel_sin``)."""
    z = x * x
    v = z * x
    r = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    return _sub(x, _sub(_sub(z * (0.5 * y - v * r), y), v * _S1))


@_helper
def _cos_kernel(x, y):
    """cos(x + y) for |x| <= ~pi/4, |y| <= ulp(x)/2 (fdlibm ``__kernel_cos``)."""
    z = x * x
    r = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = _sub(1.0, hz)
    return _add(w, _add(_sub(_sub(1.0, w), hz), z * r - x * y))


@_helper
def _quadrant(k, s, c):
    """sin(k pi/2 + r) from ``s = sin r``, ``c = cos r`` and the integer-valued ``k``."""
    k4 = k - 4.0 * np.floor(k * 0.25)  # k mod 4, in {0, 1, 2, 3}
    half = np.floor(k4 * 0.5)  # 0, 0, 1, 1: negate
    odd = k4 - 2.0 * half  # 0, 1, 0, 1: cos r instead of sin r
    return _select(odd > 0.5, c, s) * (1.0 - 2.0 * half)


@_helper
def _in_range(x, v):
    """``v`` where ``|x| <= SINCOS_MAX_ARG``, NaN elsewhere (and for inf and NaN)."""
    return _select(abs(x) <= SINCOS_MAX_ARG, v, np.nan)


@kernel(inline=True)
def sin(x):
    """Sine, branch-free (vectorises inside a compiled loop).

    Parameters
    ----------
    x : float
        Angle [rad]; answered for ``|x| <= SINCOS_MAX_ARG`` (about 1.65e6).

    Returns
    -------
    float
        ``sin(x)``; ``-0.0`` for ``-0.0``; NaN for inf, NaN and ``|x| > SINCOS_MAX_ARG``.
        Measured error: at most 0.76 ulp of the correctly rounded value (mpmath) on 1e5
        points: uniform on ``|x| <= 1e5``, log-uniform magnitudes 1e-300 to 1e5, within 3 ulp
        of multiples of pi/2 up to 1e5, uniform up to ``SINCOS_MAX_ARG``; within 1 ulp of
        numpy on 2e5 such points (``tests/test_vecmath.py``).

    Example
    -------
    >>> from quadload.vecmath import sin
    >>> float(sin.py_func(0.5)) == float(sin(0.5))
    True
    """
    k, rh, rl = _reduce_pio2(x)
    v = _in_range(x, _quadrant(k, _sin_kernel(rh, rl), _cos_kernel(rh, rl)))
    return _select(x == 0.0, x, v)


@kernel(inline=True)
def cos(x):
    """Cosine, branch-free (vectorises inside a compiled loop).

    Parameters
    ----------
    x : float
        Angle [rad]; answered for ``|x| <= SINCOS_MAX_ARG`` (about 1.65e6).

    Returns
    -------
    float
        ``cos(x)``; NaN for inf, NaN and ``|x| > SINCOS_MAX_ARG``. Measured error: at most
        0.74 ulp of the correctly rounded value on the 1e5 points :func:`sin` names.

    Example
    -------
    >>> from quadload.vecmath import cos
    >>> float(cos(0.0))
    1.0
    """
    k, rh, rl = _reduce_pio2(x)
    return _in_range(x, _quadrant(k + 1.0, _sin_kernel(rh, rl), _cos_kernel(rh, rl)))


@kernel(inline=True)
def sincos(x):
    """Sine and cosine with one shared range reduction.

    Parameters
    ----------
    x : float
        Angle [rad]; answered for ``|x| <= SINCOS_MAX_ARG`` (about 1.65e6).

    Returns
    -------
    s, c : float
        The same bits as :func:`sin` and :func:`cos` of ``x``.

    Example
    -------
    >>> from quadload.vecmath import sincos
    >>> s, c = sincos(1.0)
    >>> abs(s * s + c * c - 1.0) < 1e-15
    True
    """
    k, rh, rl = _reduce_pio2(x)
    sr = _sin_kernel(rh, rl)
    cr = _cos_kernel(rh, rl)
    s = _select(x == 0.0, x, _in_range(x, _quadrant(k, sr, cr)))
    return s, _in_range(x, _quadrant(k + 1.0, sr, cr))


# ---------------------------------------------------------------------------------------------
# asin
# ---------------------------------------------------------------------------------------------

_PIO2_HI = float.fromhex("0x1.921fb54442d18p+0")  # fl(pi/2)
_PIO2_LO = float.fromhex("0x1.1a62633145c07p-54")  # pi/2 - _PIO2_HI

# (asin(sqrt t) - sqrt t) / t**1.5 on [0, 1/4]: Chebyshev interpolant of degree 12 (mpmath)
_R0 = 0.16666666666666669
_R1 = 0.07499999999998433
_R2 = 0.04464285714635543
_R3 = 0.030381944138531247
_R4 = 0.02237217294214989
_R5 = 0.017352392720869973
_R6 = 0.013971212973552933
_R7 = 0.011479177415184906
_R8 = 0.01032281435018578
_R9 = 0.005457506718640358
_R10 = 0.01740087944269402
_R11 = -0.014851887071247204
_R12 = 0.028757851367421566


@_helper
def _asin_r(t):
    """``R(t) = (asin(sqrt t) - sqrt t) / t**1.5`` for ``0 <= t <= 1/4``."""
    return _R0 + t * (_R1 + t * (_R2 + t * (_R3 + t * (_R4 + t * (_R5 + t * (_R6 + t * (
        _R7 + t * (_R8 + t * (_R9 + t * (_R10 + t * (_R11 + t * _R12)))))))))))


@kernel(inline=True)
def asin(x):
    """Arcsine, branch-free (vectorises inside a compiled loop; one ``sqrt``, one division).

    Parameters
    ----------
    x : float
        Sine of the angle, in ``[-1, 1]``.

    Returns
    -------
    float
        ``asin(x)`` in ``[-pi/2, pi/2]`` [rad]; ``-0.0`` for ``-0.0``; exactly ``+-fl(pi/2)``
        at ``+-1``; NaN outside ``[-1, 1]`` and for NaN. Measured error: at most 0.63 ulp of
        the correctly rounded value (mpmath) on 1e5 points: uniform on ``[-1, 1]``, within
        1e-16 to 0.1 of ``+-1``, within 1e-3 of ``+-1/2`` (the branch seam), magnitudes down
        to 1e-300 (``tests/test_vecmath.py``).

    Example
    -------
    >>> from quadload.vecmath import asin
    >>> float(asin(1.0)) == 1.5707963267948966
    True
    """
    a = abs(x)
    t = x * x
    small = x + x * (t * _asin_r(t))  # |x| < 1/2
    z = _mul(_sub(1.0, a), 0.5)  # exact for 1/2 <= a <= 1
    sh = np.sqrt(z)
    p, e = _two_prod(sh, sh)
    sl = _div(_sub(_sub(z, p), e), _select(z > 0.0, sh + sh, 1.0))  # sqrt(z) = sh + sl
    u = sh * (z * _asin_r(z))  # asin(sqrt z) = sqrt z + u
    hi, lo = _two_sum(_PIO2_HI, -2.0 * sh)  # asin a = pi/2 - 2 (sh + sl + u)
    big = _add(hi, _add(lo, _sub(_PIO2_LO, 2.0 * (sl + u))))
    return _select(a < 0.5, small, _select(x < 0.0, -big, big))


# ---------------------------------------------------------------------------------------------
# atan2
# ---------------------------------------------------------------------------------------------

_PIO4_HI = float.fromhex("0x1.921fb54442d18p-1")  # fl(pi/4): 50 bits, so j * _PIO4_HI exact
_PIO4_LO = float.fromhex("0x1.1a62633145c07p-55")  # pi/4 - _PIO4_HI

# (atan(sqrt s) - sqrt s) / s**1.5 on [0, 1/4]: Chebyshev interpolant of degree 12 (mpmath)
_Q0 = -0.3333333333333333
_Q1 = 0.19999999999999488
_Q2 = -0.14285714285599188
_Q3 = 0.11111111100917376
_Q4 = -0.09090908620322523
_Q5 = 0.07692294712540285
_Q6 = -0.06666435677235948
_Q7 = 0.05879578429582425
_Q8 = -0.05240099507994713
_Q9 = 0.04628024868570153
_Q10 = -0.03806653672057366
_Q11 = 0.025006503566489507
_Q12 = -0.009215792047089858


@_helper
def _atan_q(s):
    """``Q(s) = (atan(sqrt s) - sqrt s) / s**1.5`` for ``0 <= s <= 1/4``."""
    return _Q0 + s * (_Q1 + s * (_Q2 + s * (_Q3 + s * (_Q4 + s * (_Q5 + s * (_Q6 + s * (
        _Q7 + s * (_Q8 + s * (_Q9 + s * (_Q10 + s * (_Q11 + s * _Q12)))))))))))


@kernel(inline=True)
def atan2(y, x):
    """Four-quadrant arctangent of ``y / x``, branch-free (two divisions).

    Parameters
    ----------
    y, x : float
        Coordinates (any finite or infinite values; only their ratio and signs matter).

    Returns
    -------
    float
        The angle of ``(x, y)`` in ``[-pi, pi]`` [rad], with numpy's (C99's) rules for signed
        zeros, infinities (``atan2(inf, -inf) = 3 pi/4`` ...) and NaN. Measured error: at most
        0.75 ulp of the correctly rounded value (mpmath) on 1e5 points over all quadrants,
        magnitudes 1e-30 to 1e30, an eighth of them with ``|y/x|`` within 1e-6 of 1/2, 1 or
        2 (the seams of the reduction) (``tests/test_vecmath.py``).

    Example
    -------
    >>> from quadload.vecmath import atan2
    >>> float(atan2(1.0, -1.0)) == 2.356194490192345
    True
    """
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    n = _select(swap, ax, ay)  # min(|x|, |y|)
    d = _select(swap, ay, ax)  # max(|x|, |y|)
    both_inf = n == np.inf  # (inf, inf): ratio 1
    degenerate = (d == np.inf) | (d == 0.0)  # (finite, inf): ratio 0; (0, 0): ratio 0
    n = _select(both_inf, 1.0, _select(degenerate, 0.0, n))
    d = _select(degenerate, 1.0, d)
    # scale by a power of two so that Dekker's product below neither overflows nor underflows
    # (when n is scaled to a subnormal, n/d underflows to 0 either way)
    scale = _select(d > 2.0**990, 2.0**-60, _select(d < 2.0**-900, 2.0**600, 1.0))
    n = n * scale
    d = d * scale
    # u = num/den with num = n, den = d (n <= d/2) or num = n - d (exact), den = n + d as a
    # double-double: then atan(n/d) = pi/4 + atan(u)
    upper = n > 0.5 * d
    num = _select(upper, _sub(n, d), n)
    sh, sl = _two_sum(n, d)
    den = _select(upper, sh, d)
    den_lo = _select(upper, sl, 0.0)
    u = _div(num, den)
    ph, pl = _two_prod(u, den)
    u_lo = _div(_sub(_sub(_sub(num, ph), pl), u * den_lo), den)  # num/(den + den_lo) = u + u_lo
    s = u * u
    # atan(u + u_lo) = atan(u) + u_lo / (1 + s) + O(u_lo**2), 1/(1 + s) = 1 - s + O(s**2)
    corr = u * (s * _atan_q(s)) + u_lo * (1.0 - s)  # atan(u + u_lo) - u
    # result = j pi/4 + sgn atan(u): j = 0 or 1 (upper), mirrored about pi/4 when swapped, about
    # pi/2 when x < 0 (including -0)
    j = _select(upper, 1.0, 0.0)
    j = _select(swap, 2.0 - j, j)
    sgn = _select(swap, -1.0, 1.0)
    xneg = np.copysign(1.0, x) < 0.0
    j = _select(xneg, 4.0 - j, j)
    sgn = _select(xneg, -sgn, sgn)
    hi, lo = _two_sum(j * _PIO4_HI, sgn * u)
    res = _add(hi, _add(lo, _add(sgn * corr, j * _PIO4_LO)))
    res = _select((x != x) | (y != y), x + y, res)
    return np.copysign(res, y)
