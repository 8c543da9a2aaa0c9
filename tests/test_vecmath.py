"""Accuracy and vectorisation of the branch-free maths in :mod:`quadload.vecmath`.

References: mpmath at 160 bits, rounded to a double-double (hi, lo), so the error of a result
``f`` is ``((f - hi) - lo) / ulp(hi)`` in fractions of an ulp of the correctly rounded value;
numpy's libm on the larger samples (the brief's target: within 2 ulp of numpy). Every sample is
evaluated by the compiled kernels (small njit loops, with and without fastmath) and by
``.py_func`` (numpy, elementwise); compiled without fastmath and ``.py_func`` must agree bit for
bit.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from quadload import vecmath as vm
from quadload._jit import HAVE_NUMBA

try:
    import mpmath as mp
except ImportError:  # pragma: no cover - sympy (a test dependency) ships it
    mp = None

N_NUMPY = 200_000  # points per function against numpy
N_MPMATH = 8_000  # points per function against mpmath (1 to 5 s each)
EPS = np.finfo(float).eps

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
needs_mpmath = pytest.mark.skipif(mp is None, reason="mpmath not installed")


# --------------------------------------------------------------------------------------------
# compiled wrappers: one element per iteration, as the lane kernel calls them
# --------------------------------------------------------------------------------------------

def _loops(fastmath):
    import numba

    jit = numba.njit(fastmath=fastmath)

    @jit
    def sin_loop(x, out):
        for i in range(x.size):
            out[i] = vm.sin(x[i])

    @jit
    def cos_loop(x, out):
        for i in range(x.size):
            out[i] = vm.cos(x[i])

    @jit
    def sincos_loop(x, s, c):
        for i in range(x.size):
            s[i], c[i] = vm.sincos(x[i])

    @jit
    def asin_loop(x, out):
        for i in range(x.size):
            out[i] = vm.asin(x[i])

    @jit
    def atan2_loop(y, x, out):
        for i in range(x.size):
            out[i] = vm.atan2(y[i], x[i])

    return {"sin": sin_loop, "cos": cos_loop, "sincos": sincos_loop, "asin": asin_loop,
            "atan2": atan2_loop}


_CACHE = {}


def compiled(name, *args, fastmath=False):
    """Evaluate the compiled kernel ``name`` elementwise on float64 arrays."""
    if fastmath not in _CACHE:
        _CACHE[fastmath] = _loops(fastmath)
    f = _CACHE[fastmath][name]
    args = [np.ascontiguousarray(a, dtype=float) for a in args]
    if name == "sincos":
        s, c = np.empty_like(args[0]), np.empty_like(args[0])
        f(args[0], s, c)
        return s, c
    out = np.empty_like(args[0])
    f(*args, out)
    return out


def python(name, *args):
    with np.errstate(all="ignore"):
        return getattr(vm, name).py_func(*[np.asarray(a, dtype=float) for a in args])


def exact(name, *args):
    """Correctly rounded value and the rounding remainder, from mpmath at 160 bits."""
    fn = getattr(mp, name)
    hi = np.empty(len(args[0]))
    lo = np.empty(len(args[0]))
    with mp.workprec(160):
        for i, a in enumerate(zip(*args)):
            v = fn(*[mp.mpf(float(t)) for t in a])
            hi[i] = float(v)
            lo[i] = float(v - mp.mpf(hi[i]))
    return hi, lo


def ulp_error(f, hi, lo):
    """|f - exact| in ulp of the correctly rounded value ``hi``."""
    return np.abs((f - hi) - lo) / np.spacing(np.abs(hi))


def ulp_diff(f, ref):
    return np.abs(f - ref) / np.spacing(np.abs(ref))


# --------------------------------------------------------------------------------------------
# samples (fixed seeds)
# --------------------------------------------------------------------------------------------

def sample(name, n, seed=17):
    rng = np.random.default_rng(seed)
    m = n // 4
    if name in ("sin", "cos", "sincos"):
        k = rng.integers(-60_000, 60_000, m)  # close to multiples of pi/2 (|x| < 1e5)
        near = k * (np.pi / 2) + rng.integers(-3, 4, m) * np.spacing(np.abs(k * np.pi / 2))
        x = np.concatenate([
            rng.uniform(-1e5, 1e5, n - 3 * m),
            rng.choice([-1, 1], m) * 10.0 ** rng.uniform(-300, 5, m),  # every magnitude
            near,
            rng.uniform(-vm.SINCOS_MAX_ARG, vm.SINCOS_MAX_ARG, m),
        ])
        return (x,)
    if name == "asin":
        x = np.concatenate([
            rng.uniform(-1, 1, n - 3 * m),
            rng.choice([-1, 1], m) * (1 - 10.0 ** rng.uniform(-16, -1, m)),  # near +-1
            rng.choice([-1, 1], m) * (0.5 + rng.uniform(-1e-3, 1e-3, m)),  # branch seam
            rng.choice([-1, 1], m) * 10.0 ** rng.uniform(-300, -1, m),
        ])
        return (np.clip(x, -1.0, 1.0),)
    if name == "atan2":
        mag = 10.0 ** rng.uniform(-30, 30, (2, n))
        yx = rng.standard_normal((2, n)) * mag
        k = n // 8  # ratios near the seams 1/2 and 1 of the reduction
        r = rng.choice([0.5, 1.0, 2.0], k) * (1 + rng.uniform(-1e-6, 1e-6, k))
        yx[0, :k] = yx[1, :k] * r
        return yx[0], yx[1]
    raise KeyError(name)


NAMES = ["sin", "cos", "asin", "atan2"]
NP_FUNCS = {"sin": np.sin, "cos": np.cos, "asin": np.arcsin, "atan2": np.arctan2}


# --------------------------------------------------------------------------------------------
# constants
# --------------------------------------------------------------------------------------------

def _bits(v):
    """Significant bits of a double (position of the lowest set bit of the mantissa)."""
    m, _ = np.frexp(v)
    i = int(m * 2**53)
    return 53 - (i & -i).bit_length() + 1


@needs_mpmath
def test_reduction_constants_are_pi_over_2_in_exact_parts():
    with mp.workprec(300):
        parts = [mp.mpf(p) for p in (vm._PIO2_1, vm._PIO2_2, vm._PIO2_3, vm._PIO2_3T)]
        assert abs(sum(parts) - mp.pi / 2) < mp.mpf(2) ** -150
        assert abs(mp.mpf(vm._TWO_OVER_PI) - 2 / mp.pi) <= mp.mpf(2) ** -54
        assert abs(mp.mpf(vm._PIO2_HI) + mp.mpf(vm._PIO2_LO) - mp.pi / 2) < mp.mpf(2) ** -105
        assert abs(mp.mpf(vm._PIO4_HI) + mp.mpf(vm._PIO4_LO) - mp.pi / 4) < mp.mpf(2) ** -106
    # 33-bit parts: k * part exact for |k| <= 2**20; j * pi/4 exact for j <= 4
    assert all(_bits(p) <= 33 for p in (vm._PIO2_1, vm._PIO2_2, vm._PIO2_3))
    assert _bits(vm._PIO4_HI) <= 51
    assert vm.SINCOS_MAX_ARG * vm._TWO_OVER_PI <= 2**20


# --------------------------------------------------------------------------------------------
# accuracy
# --------------------------------------------------------------------------------------------

# in ulp of the correctly rounded value; measured maxima on 1e5 points (seed 11): sin 0.76,
# cos 0.74, asin 0.63, atan2 0.75 (compiled with fastmath: 0.76, 0.74, 0.60, 0.68)
MAX_ULP = {"sin": 0.8, "cos": 0.8, "asin": 0.7, "atan2": 0.8}


@needs_mpmath
@pytest.mark.parametrize("name", NAMES)
def test_error_against_mpmath(name):
    args = sample(name, N_MPMATH, seed=3)
    hi, lo = exact(name, *args)
    py = python(name, *args)
    err = ulp_error(py, hi, lo)
    assert np.isfinite(err).all()
    assert err.max() <= MAX_ULP[name], (name, err.max(), [a[err.argmax()] for a in args])
    if HAVE_NUMBA:
        c = compiled(name, *args)
        assert np.array_equal(c.view(np.int64), py.view(np.int64))
        f = compiled(name, *args, fastmath=True)
        assert ulp_error(f, hi, lo).max() <= MAX_ULP[name]


@pytest.mark.parametrize("name", NAMES)
def test_within_2_ulp_of_numpy_on_dense_samples_and_compiled_equals_python(name):
    args = sample(name, N_NUMPY)
    ref = NP_FUNCS[name](*args)
    py = python(name, *args)
    assert ulp_diff(py, ref).max() <= 2.0
    if HAVE_NUMBA:
        c = compiled(name, *args)
        assert np.array_equal(c.view(np.int64), py.view(np.int64))
        assert ulp_diff(compiled(name, *args, fastmath=True), ref).max() <= 2.0


@needs_numba
def test_sincos_is_sin_and_cos_bit_for_bit():
    (x,) = sample("sin", N_NUMPY)
    s, c = compiled("sincos", x)
    assert np.array_equal(s.view(np.int64), compiled("sin", x).view(np.int64))
    assert np.array_equal(c.view(np.int64), compiled("cos", x).view(np.int64))
    sp, cp = python("sincos", x)
    assert np.array_equal(s.view(np.int64), sp.view(np.int64))
    assert np.array_equal(c.view(np.int64), cp.view(np.int64))


# --------------------------------------------------------------------------------------------
# special points: same value and sign as numpy
# --------------------------------------------------------------------------------------------

TINY = 5e-324
HUGE = 1.7976931348623157e308
INF = np.inf
NAN = np.nan
SIN_POINTS = [0.0, -0.0, TINY, -TINY, 1e-300, 2.2e-308, 1e-8, -1e-8, 0.5, -0.5, np.pi / 4,
              np.pi / 2, -np.pi / 2, np.pi, -np.pi, 3 * np.pi / 2, 2 * np.pi, 1e5 * np.pi / 2,
              1e5, -1e5, 1e6, vm.SINCOS_MAX_ARG]
ASIN_POINTS = [0.0, -0.0, TINY, -TINY, 1e-300, 1e-8, 0.5, -0.5, np.nextafter(0.5, 0),
               np.nextafter(0.5, 1), 0.9999999999999999, -0.9999999999999999, 1.0, -1.0]
AXES = [0.0, -0.0, 1.0, -1.0, INF, -INF, TINY, -TINY, HUGE, -HUGE, 3.0, -2.5]


def _same(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    both_nan = np.isnan(a) & np.isnan(b)
    return both_nan | ((a == b) & (np.signbit(a) == np.signbit(b)))


def _check_points(name, args, ref, max_ulp=1.0):
    got = [python(name, *args)]
    if HAVE_NUMBA:
        got.append(compiled(name, *args))
    for g in got:
        exact_ok = _same(g, ref)
        with np.errstate(all="ignore"):
            close = np.isfinite(ref) & (ulp_diff(g, ref) <= max_ulp) & (
                np.signbit(g) == np.signbit(ref))
        bad = ~(exact_ok | close)
        assert not bad.any(), [(tuple(a[bad]), g[bad], ref[bad]) for a in [args]]


def test_sin_cos_special_points():
    x = np.array(SIN_POINTS)
    _check_points("sin", (x,), np.sin(x))
    _check_points("cos", (x,), np.cos(x))
    # exact where the answer is: sign of zero kept, cos 0 = 1
    assert np.signbit(python("sin", np.array([-0.0])))[0]
    assert python("cos", np.array([0.0, -0.0])).tolist() == [1.0, 1.0]


def test_sin_cos_give_nan_for_non_finite_and_beyond_the_range():
    x = np.array([INF, -INF, NAN, np.nextafter(vm.SINCOS_MAX_ARG, INF), 1e7, -1e300, HUGE])
    for name in ("sin", "cos"):
        assert np.isnan(python(name, x)).all()
        if HAVE_NUMBA:
            assert np.isnan(compiled(name, x)).all()


def test_asin_special_points():
    x = np.array(ASIN_POINTS)
    _check_points("asin", (x,), np.arcsin(x))
    # exact at +-1 and a signed zero at -0
    assert python("asin", np.array([1.0, -1.0])).tolist() == [np.pi / 2, -np.pi / 2]
    assert np.signbit(python("asin", np.array([-0.0])))[0]
    bad = np.array([np.nextafter(1.0, 2.0), -np.nextafter(1.0, 2.0), 2.0, -7.0, INF, -INF, NAN])
    assert np.isnan(python("asin", bad)).all()
    if HAVE_NUMBA:
        assert np.isnan(compiled("asin", bad)).all()


def test_atan2_axes_zeros_infinities_nan_like_numpy():
    y, x = (a.ravel() for a in np.meshgrid(np.array(AXES + [NAN]), np.array(AXES + [NAN])))
    with np.errstate(all="ignore"):
        ref = np.arctan2(y, x)
    _check_points("atan2", (y, x), ref)
    # a few values spelled out (C99 Annex F)
    yy = np.array([0.0, -0.0, 0.0, -0.0, INF, INF, -INF, 1.0, -1.0])
    xx = np.array([0.0, 0.0, -0.0, -0.0, INF, -INF, -INF, -INF, INF])
    want = [0.0, -0.0, np.pi, -np.pi, np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4, np.pi, -0.0]
    assert _same(python("atan2", yy, xx), want).all()


# --------------------------------------------------------------------------------------------
# identities (a second check, independent of any reference library)
# --------------------------------------------------------------------------------------------

def test_pythagoras():
    (x,) = sample("sin", N_NUMPY, seed=5)
    s, c = python("sincos", x)
    assert np.abs(s * s + c * c - 1.0).max() <= 1e-15


def test_asin_inverts_sin():
    t = np.random.default_rng(7).uniform(-np.pi / 2, np.pi / 2, N_NUMPY)
    s = python("sin", t)
    back = python("asin", s)
    # rounding sin t (half an ulp) moves the angle by that over cos t
    tol = 2 * np.spacing(np.abs(t)) + np.spacing(np.abs(s)) / np.cos(t)
    assert (np.abs(back - t) <= tol).all()


def test_atan2_inverts_polar_coordinates():
    rng = np.random.default_rng(9)
    t = rng.uniform(-np.pi, np.pi, N_NUMPY)
    r = 10.0 ** rng.uniform(-100, 100, N_NUMPY)
    s, c = python("sincos", t)
    back = python("atan2", r * s, r * c)
    assert (np.abs(back - t) <= 4 * EPS * np.abs(t) + EPS).all()


# --------------------------------------------------------------------------------------------
# vectorisation: the kernels compile to packed code, no calls to libm
# --------------------------------------------------------------------------------------------

def _host_has(feature):
    from conftest import target_has

    return target_has(feature)


@needs_numba
@pytest.mark.parametrize("name", ["sin", "cos", "sincos", "asin", "atan2"])
def test_fastmath_loop_compiles_to_vector_code(name):
    args = sample("atan2", 64) if name == "atan2" else (np.linspace(-0.9, 0.9, 64),)
    compiled(name, *args, fastmath=True)
    f = _CACHE[True][name]
    asm = f.inspect_asm(f.signatures[0])
    # the registers the host can use: LLVM picks the width per CPU (xmm with SSE only, ymm with
    # AVX2, ymm or zmm with AVX-512 by the CPU's preferred vector width), so accept any of the
    # host's widest classes, and none it does not have
    wide = [r for r, f in (("zmm", "+avx512f"), ("ymm", "+avx2")) if _host_has(f)] or ["xmm"]
    op = r"\bv?(?:fmadd|fmsub|fnmadd|fnmsub|mul|add|sub)\w*pd\s+.*%"
    packed = {r: len(re.findall(op + r, asm)) for r in ("xmm", "ymm", "zmm")}
    assert max(packed[r] for r in wide) >= 20, f"{name}: packed double instructions {packed}"
    for r in {"ymm", "zmm"} - set(wide):
        assert packed[r] == 0, f"{name}: {r} code on a host without it: {packed}"
    if _host_has("+fma"):
        assert any(re.search(r"\bvfn?m(?:add|sub)\w*pd\s+.*%" + r, asm) for r in wide)
    calls = [ln for ln in asm.splitlines() if re.search(r"\bcall", ln)
             and re.search(r"sin|cos|atan|asin|rint|floor", ln)]
    assert not calls, calls
