"""The lane engine's array phases as generated from the scalar kernels, against the loops the
lane step used to write by hand (not part of the tests).

Per block step of L = 8 lanes, a 30-entry state and 9 wind filter states: the RK4 stage
combination (four calls of ``rk4_advance`` in lanes against three stage loops and the weighted
sum of four stored slopes), the step's end (``settle`` in lanes against the masked copy of the
new state) and the wind filters' update (``filter_update`` in lanes against the hand-written
lane loop). CPU time of 1e5 steps, best of 3, each phase in its own compiled loop, the two forms
alternating in one process.

Usage::

    python benchmarks/bench_lane_phases.py
"""

from __future__ import annotations

import time

import numba
import numpy as np

from quadload.engine import closed_loop
from quadload.engine._lanify import DEFAULT_FASTMATH, lane_block
from quadload.wind import filter_update

L, N_STATE, NX = 8, 30, 9
FM = set(DEFAULT_FASTMATH)
RK = lane_block(closed_loop.rk4_advance, ["s", "kk", "ksum", "tmp"], lanes=L, innermost=True)
SETTLE = lane_block(closed_loop.settle, ["s", "tmp"], ["code"], lanes=L, innermost=True,
                    lane_index=["b"])
WIND = lane_block(filter_update, ["x", "nz", "xn"], lanes=L, innermost=True)


@numba.njit(fastmath=FM)
def generated(phase, steps, s, kk, ksum, tmp, st, t_end, last, code, Ad, Ld, x, nz, xn):
    n = N_STATE
    for _ in range(steps):
        if phase == 0:
            for stage in range(4):
                RK(s, kk, ksum, tmp, stage, 1e-3, n)
        elif phase == 1:
            SETTLE(st, t_end, last, s, tmp, 0, code, 1.0, n)
        else:
            WIND(Ad, Ld, x, nz, xn)


@numba.njit(fastmath=FM)
def by_hand(phase, steps, s, kk, ksum, tmp, st, t_end, last, code, Ad, Ld, x, nz, xn):
    n = N_STATE
    K = np.zeros((4, n * L))
    alive = np.ones(L)
    x2, nz2, xn2 = x.reshape(NX, L), nz.reshape(NX, L), xn.reshape(NX, L)
    dt = 1e-3
    for _ in range(steps):
        if phase == 0:
            for stage in range(3):
                kk_ = K[stage]
                hn = dt if stage == 2 else 0.5 * dt
                for i in range(n * L):
                    tmp[i] = s[i] + hn * kk_[i]
            c6 = dt / 6.0
            k1, k2, k3, k4 = K[0], K[1], K[2], K[3]
            for i in range(n * L):
                tmp[i] = s[i] + c6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        elif phase == 1:
            for i in range(n):
                for j in range(L):
                    s[i * L + j] = tmp[i * L + j] if alive[j] > 0.5 else s[i * L + j]
        else:
            for i in range(NX):
                for j in range(L):
                    xn2[i, j] = 0.0
                for m in range(NX):
                    a = Ad[i, m]
                    d = Ld[i, m]
                    for j in range(L):
                        xn2[i, j] += a * x2[m, j] + d * nz2[m, j]
            for i in range(NX):
                for j in range(L):
                    x2[i, j] = xn2[i, j]


def _arrays(rng):
    n = N_STATE * L
    return (rng.normal(size=n) * 1e-3, rng.normal(size=n) * 1e-3, np.zeros(n), np.zeros(n),
            np.zeros(L, np.int64), np.zeros(L), np.zeros((L, N_STATE)), np.zeros(L),
            rng.normal(size=(NX, NX)) * 0.1, rng.normal(size=(NX, NX)) * 0.1,
            rng.normal(size=NX * L), rng.normal(size=NX * L), np.zeros(NX * L))


def main(steps=100_000, rounds=3):
    rng = np.random.default_rng(0)
    a_gen, a_hand = _arrays(rng), _arrays(rng)
    for phase, name in enumerate(("RK4 combination", "step end", "wind update")):
        generated(phase, 10, *a_gen)
        by_hand(phase, 10, *a_hand)
        best = [np.inf, np.inf]
        for _ in range(rounds):
            for k, fn, a in ((0, generated, a_gen), (1, by_hand, a_hand)):
                t0 = time.process_time()
                fn(phase, steps, *a)
                best[k] = min(best[k], time.process_time() - t0)
        print(f"{name:16s} generated {best[0] / steps * 1e9:6.1f} ns/step   "
              f"by hand {best[1] / steps * 1e9:6.1f} ns/step   ratio {best[0] / best[1]:.2f}")


if __name__ == "__main__":
    main()
