"""The lane transform with the lanes innermost (quadload.engine._innermost): every block kernel
equals its scalar source run lane by lane, bit for bit (the same machine, the same operations
in the same order; compiled here without fast-math contraction, which the engine allows and
which fuses a multiply and an add into one rounding), and a construct that would let lanes
share what they write is refused.

The kernels below are built to exercise each rule of the transform: loops and tests that do
not depend on the lane, a local that does (a per-lane accumulator), a test that does (a guard
with an else), a store through the lane index, and the step phases the lane engine runs
(RK4 stage combination, step end, log row, wind filter update).
"""

import numpy as np
import pytest

from quadload._jit import kernel
from quadload.engine import closed_loop
from quadload.engine._lanify import NotLanifiable, lane_block
from quadload.wind import filter_update

L = 8


@kernel
def _mixed(a, out, w, flag, b, n, scale):
    """A lane-invariant local, a per-lane accumulator, a lane-dependent test with an else, a
    store through the lane index."""
    m = n - 1
    acc = 0.0
    for i in range(n):
        acc += scale * a[i] * a[i]
        if a[i] > w:
            out[i] = a[i] - w
        else:
            out[i] = w - 2.0 * a[i]
    out[m] += acc
    flag[b, 0] = acc


@kernel
def _shared_store(a, total, n):
    for i in range(n):
        total[0] += a[i]


@kernel
def _lane_bound(a, k, n):
    for i in range(int(k)):
        a[i] = 0.0


@kernel
def _while(a, n):
    i = 0
    while i < n:
        a[i] = 1.0
        i += 1


def _cols(rng, n):
    return rng.normal(size=(n, L))


def _flat(x):
    return np.ascontiguousarray(x).reshape(-1)


def test_mixed_kernel_equals_scalar_per_lane():
    rng = np.random.default_rng(3)
    n = 13
    a = _cols(rng, n)
    w = rng.normal(size=L)
    blk = lane_block(_mixed, ["a", "out"], ["w"], lanes=L, innermost=True, lane_index=["b"],
                     cache=False, fastmath=False)
    out_b = np.zeros(n * L)
    flag_b = np.zeros((L, 1))
    blk(_flat(a), out_b, w, flag_b, 0, n, 0.7)
    out_b = out_b.reshape(n, L)
    for lane in range(L):
        out_s = np.zeros(n)
        flag_s = np.zeros((L, 1))
        _mixed(a[:, lane].copy(), out_s, w[lane], flag_s, lane, n, 0.7)
        assert np.array_equal(out_b[:, lane], out_s)
        assert flag_b[lane, 0] == flag_s[lane, 0]
    # both branches were taken somewhere (else the test would not test the guard)
    assert (a > w).any() and (a <= w).any()


@pytest.mark.parametrize("st", [0, 1, 2, 3])
def test_rk4_advance_in_lanes(st):
    rng = np.random.default_rng(st)
    n = 29
    s, kk, ksum = _cols(rng, n), _cols(rng, n), _cols(rng, n)
    blk = lane_block(closed_loop.rk4_advance, ["s", "kk", "ksum", "tmp"], lanes=L,
                     innermost=True, cache=False, fastmath=False)
    ks_b, tmp_b = _flat(ksum).copy(), np.zeros(n * L)
    blk(_flat(s), _flat(kk), ks_b, tmp_b, st, 1e-3, n)
    for lane in range(L):
        ks_s, tmp_s = ksum[:, lane].copy(), np.zeros(n)
        closed_loop.rk4_advance(s[:, lane].copy(), kk[:, lane].copy(), ks_s, tmp_s, st, 1e-3, n)
        assert np.array_equal(ks_b.reshape(n, L)[:, lane], ks_s)
        assert np.array_equal(tmp_b.reshape(n, L)[:, lane], tmp_s)


def test_rk4_stages_are_the_textbook_formula():
    """Four stages of rk4_advance on ds/dt = A s (constant slopes per stage from the state the
    previous stage wrote) equal classical RK4's closed form for a linear system, the degree-4
    Taylor polynomial of exp(A dt)."""
    rng = np.random.default_rng(0)
    n = 5
    A = rng.normal(size=(n, n))
    s = rng.normal(size=n)
    dt = 0.05
    ksum, tmp = np.zeros(n), s.copy()
    for st in range(4):
        kk = A @ tmp
        closed_loop.rk4_advance(s, kk, ksum, tmp, st, dt, n)
    M = np.eye(n)
    P = np.eye(n)
    for j in range(1, 5):
        P = P @ (A * dt) / j
        M = M + P
    np.testing.assert_allclose(tmp, M @ s, rtol=1e-13, atol=1e-14)


def test_settle_in_lanes_freezes_stopped_lanes():
    rng = np.random.default_rng(5)
    n = 7
    s, tmp = _cols(rng, n), _cols(rng, n)
    status = np.array([0, 0, 0, 2, 0, 3, 1, 0], dtype=np.int64)
    code = np.array([0, 2, 3, 0, 0, 2, 0, 1], dtype=float)
    t_end = np.full(L, -1.0)
    last = np.full((L, n), -7.0)
    blk = lane_block(closed_loop.settle, ["s", "tmp"], ["code"], lanes=L, innermost=True,
                     lane_index=["b"], cache=False, fastmath=False)
    s_b = _flat(s).copy()
    st_b, te_b, last_b = status.copy(), t_end.copy(), last.copy()
    blk(st_b, te_b, last_b, s_b, _flat(tmp), 0, code, 2.5, n)
    for lane in range(L):
        st_s, te_s, last_s, s_s = status.copy(), t_end.copy(), last.copy(), s[:, lane].copy()
        closed_loop.settle(st_s, te_s, last_s, s_s, tmp[:, lane].copy(), lane,
                           int(code[lane]), 2.5, n)
        assert st_b[lane] == st_s[lane]
        assert te_b[lane] == te_s[lane]
        assert np.array_equal(last_b[lane], last_s[lane])
        assert np.array_equal(s_b.reshape(n, L)[:, lane], s_s)
    # the rule, independently: running + code 0 advances; running + code stops with the
    # state it had; a stopped lane changes nothing
    sb = s_b.reshape(n, L)
    assert np.array_equal(sb[:, 0], tmp[:, 0]) and np.array_equal(sb[:, 4], tmp[:, 4])
    assert list(st_b) == [0, 2, 3, 2, 0, 3, 1, 1]
    assert np.array_equal(last_b[1], s[:, 1]) and te_b[1] == 2.5
    for lane in (3, 5, 6):
        assert np.array_equal(sb[:, lane], s[:, lane]) and te_b[lane] == -1.0


def test_log_row_and_wind_update_in_lanes():
    rng = np.random.default_rng(9)
    n, n_aux, nf, ng, nref = 21, 8, closed_loop._NF, closed_loop._NG, 12
    width = 16 + n_aux + 1 + nf + ng + nref + (n - 16)
    arrs = {k: _cols(rng, m) for k, m in
            (("s", n), ("aux", n_aux), ("fw", nf), ("gust", ng), ("ref", nref))}
    m_l = rng.normal(size=L)
    alive = np.array([1, 1, 0, 1, 0, 1, 1, 1], float)
    blk = lane_block(closed_loop._log_row, ["s", "aux", "fw", "gust", "ref"], ["m_l", "alive"],
                     lanes=L, innermost=True, lane_index=["b"], cache=False, fastmath=False)
    logs_b = np.full((L, 3, width), np.nan)
    blk(logs_b, 0, 1, *(_flat(arrs[k]) for k in ("s", "aux")), m_l,
        *(_flat(arrs[k]) for k in ("fw", "gust", "ref")), alive)
    logs_s = np.full((L, 3, width), np.nan)
    for lane in range(L):
        col = {k: v[:, lane].copy() for k, v in arrs.items()}
        closed_loop._log_row(logs_s, lane, 1, col["s"], col["aux"], m_l[lane], col["fw"],
                             col["gust"], col["ref"], alive[lane])
    assert np.array_equal(logs_b, logs_s, equal_nan=True)
    assert np.isnan(logs_b[2]).all() and not np.isnan(logs_b[0, 1]).any()

    nx = 9
    Ad, Ld = rng.normal(size=(nx, nx)), rng.normal(size=(nx, nx))
    x, nz = _cols(rng, nx), _cols(rng, nx)
    wblk = lane_block(filter_update, ["x", "nz", "xn"], lanes=L, innermost=True, cache=False,
                      fastmath=False)
    xb = _flat(x).copy()
    wblk(Ad, Ld, xb, _flat(nz), np.zeros(nx * L))
    for lane in range(L):
        xs = x[:, lane].copy()
        filter_update(Ad, Ld, xs, nz[:, lane].copy(), np.zeros(nx))
        assert np.array_equal(xb.reshape(nx, L)[:, lane], xs)
        np.testing.assert_allclose(xs, Ad @ x[:, lane] + Ld @ nz[:, lane], rtol=1e-12,
                                   atol=1e-12)


@pytest.mark.parametrize("fn, arrays, why", [
    (_shared_store, ["a"], "no lane owns"),
    (_lane_bound, ["a"], "bounds depend on the lane"),
    (_while, ["a"], "while"),
])
def test_refused(fn, arrays, why):
    scalars = ["k"] if fn is _lane_bound else []
    with pytest.raises(NotLanifiable, match=why):
        lane_block(fn, arrays, scalars, lanes=L, innermost=True, cache=False, fastmath=False)
