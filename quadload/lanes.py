"""The lane engine: blocks of L runs of one controller advanced together as structure of arrays.

Each state variable of a block is an array of L (``S[n_state, L]``), every loop over lanes is
innermost, and the closed-loop right-hand side is the scalar path's own :func:`_rhs
<quadload.simulate._rhs>` (with the controller's law, the reference and the plant) turned into a
lane kernel by :func:`quadload._lanify.lanify` -- one source for each equation. The lane loop
``for l in range(L): rhs_lane(..., l)`` is straight-line code LLVM can vectorise when the maths
is branch-free (:mod:`quadload._lanemath`).

Semantics are the scalar path's (:func:`quadload.simulate._advance`): RK4 with wind force and
payload mass held over a step, metrics and logs of the stage-1 quantities, a run that diverges
(status 2: non-finite state, 3: angle limit) stops at ``t + dt`` with its last finite state. In a
block a diverged lane is *frozen* by a mask: its state stops changing and it no longer
contributes to metrics or logs, while the other lanes go on; the block stops when no lane is
running.

Runs are grouped into blocks of one controller kernel and one set of mode codes (the packed
slots a law reads through ``int()``, e.g. the observer and mass law of the paper's law); the last
block of a group is padded with copies of its first run (same parameters, same noise), whose
results are discarded, so every run takes the same code path and its numbers do not depend on
the batch, its position in a block, the block size or the thread count.

Vector width: numba compiles for the host CPU (or the one ``NUMBA_CPU_NAME`` /
``NUMBA_CPU_FEATURES`` name), and LLVM's cost model picks the vector width (256-bit ymm on AVX2
machines; on AVX-512 machines it usually still prefers 256 bits). Set ``QUADLOAD_LANES_ZMM=1``
(before ``quadload.simulate`` is imported: it is read then) to force 8-double (512-bit) vectors
in the vectorised loops (LLVM's ``-force-vector-width=8``, process-wide): it takes effect only
when numba's target CPU has AVX-512F (``ZMM_ACTIVE``, :func:`target_has_avx512f`); elsewhere it
is ignored, with no change to the code or the numbers. Compiled for Skylake-SP (never run: this
machine, an AMD Zen 1, has no AVX-512) the designed controller's block right-hand side has 610
packed zmm instructions with the switch, 610 ymm ones without it; ``tests/test_lanes.py``
checks the same for the open loop's (272 and 272).

Compiled kernels are cached on disk (:mod:`quadload._gencache`): the first lane call of a
controller and set of mode codes on a machine compiles (about 30 s here), later processes load
it (under 2 s). Not when the law reads a value the digest cannot fix (a user's object) or the
cache folder cannot be written: that kernel is compiled once per process.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import types
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ._jit import HAVE_NUMBA, numba, prange
from ._lanify import DEFAULT_FASTMATH, NotLanifiable, lane_block, uniform_plan
from .dynamics import N_PLANT_STATES, STATE_LAYOUT
from .trajectory import REF_LAYOUT, REF_SIZE
from .wind import draw_noise

__all__ = ["lane_kernels", "block_rhs", "target_has_avx512f", "advance_group",
           "simulate_group", "plan_for", "NotLanifiable", "DEFAULT_LANES", "advance_lanes",
           "advance_block"]

DEFAULT_LANES = 8
WIDE_VECTORS = os.environ.get("QUADLOAD_LANES_ZMM", "") not in ("", "0")


def target_has_avx512f() -> bool:
    """Whether the CPU numba compiles for has AVX-512F: numba's CPU feature string
    (``NUMBA_CPU_FEATURES``, set with ``NUMBA_CPU_NAME`` to compile for another CPU), else the
    host's features."""
    if not HAVE_NUMBA:
        return False
    if numba.config.CPU_FEATURES is not None:
        feats = [f.strip() for f in numba.config.CPU_FEATURES.split(",")]
        return "+avx512f" in feats
    import llvmlite.binding as llvm

    return bool(llvm.get_host_cpu_features().get("avx512f", False))


def _wide_vectors() -> bool:
    """Apply ``QUADLOAD_LANES_ZMM`` when the target CPU has AVX-512F; False otherwise."""
    if not WIDE_VECTORS or not target_has_avx512f():
        return False
    import llvmlite.binding as llvm

    llvm.set_option("quadload", "-force-vector-width=8")
    from . import _gencache

    _gencache.note_llvm_option("-force-vector-width=8")
    return True


@contextlib.contextmanager
def _quiet_llvm_remarks(active):
    """Drop LLVM's "loop not vectorized" remarks from the standard error while a kernel
    compiles (``active``): ``-force-vector-width`` makes LLVM report every loop it leaves
    scalar, hundreds of lines that say nothing to a user. Other output passes through. The
    remarks are written by LLVM's C++ code to file descriptor 2, so the descriptor itself is
    redirected (``QUADLOAD_LLVM_REMARKS=1`` keeps them)."""
    if not active or os.environ.get("QUADLOAD_LLVM_REMARKS", "") not in ("", "0"):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            kept = [ln for ln in tmp.read().decode(errors="replace").splitlines(keepends=True)
                    if "remark:" not in ln and "loop not vectorized" not in ln]
            if kept:
                sys.stderr.write("".join(kept))


#: 512-bit vectors in use (``QUADLOAD_LANES_ZMM=1`` on a CPU with AVX-512F).
ZMM_ACTIVE = _wide_vectors()
#: Compile a block group's mode codes into its kernel as constants (one kernel per set of
#: codes: faster code, a compile per set) or read them from lane 0 (one kernel per law).
SPECIALISE = os.environ.get("QUADLOAD_LANES_SPECIALISE", "1") not in ("", "0")

_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at
_NPS = N_PLANT_STATES

# names the template reads (rebound per controller); set below from quadload.simulate
RHS_BLOCK = None
METRICS_BLOCK = None
_advance_block = None
_LANES = DEFAULT_LANES  # rebound per compiled kernel (its block width)
drag_force = None
_NF = 8
_NG = 6
_G = None


def advance_lanes(S, WX, P, TRAJ, PL, SCHED_T, SCHED_M, NOISE, Ad, Ld, C, ymean, cdir, sdir,
                  lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every, LOGS,
                  STATUS, T_END, LAST, METRICS, win0, win1, angle_limit, n_aux, sat_index):
    """Advance every block by up to ``nsteps`` steps from step ``k0`` (the lane form of
    :func:`quadload.simulate._advance`), blocks over threads.

    Arrays are block-major with the lane last. The right-hand side's arrays are flat per
    block, ``S[block, i * L + l]`` (C order of ``(n, L)``; so are ``P``, ``TRAJ``, ``PL``);
    ``WX[block, j, l]``, ``NOISE[block, l, step, j]`` (each run's draws as drawn),
    ``LAST[block, i, l]``,
    ``METRICS[block, m, l]``, ``LOGS[block, l, row, channel]``, ``STATUS[block, l]``.
    """
    for b in prange(S.shape[0]):
        _advance_block(S[b], WX[b], P[b], TRAJ[b], PL[b], SCHED_T[b], SCHED_M[b], NOISE[b], Ad,
                       Ld, C, ymean, cdir, sdir, lam_xi, lam_eta, lam_sig, signed, k0, nsteps,
                       n_total, dt, log_every, LOGS[b], STATUS[b], T_END[b], LAST[b],
                       METRICS[b], win0, win1, angle_limit, n_aux, sat_index)


def advance_block(s, x, Pb, tb, pb, sched_t, sched_m, noise, Ad, Ld, C, ymean, cdir, sdir,
                  lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every, logs,
                  st, t_end, last, mb, win0, win1, angle_limit, n_aux, sat_index):
    """One block (``s[i * L + l]``) through up to ``nsteps`` steps; see :func:`advance_lanes`.
    """
    L = _LANES  # a compile-time constant: the short lane loops unroll and vectorise
    n = s.shape[0] // L
    nx = x.shape[0]
    ns = sched_t.shape[0]
    n_alive = 0
    for l in range(L):
        if st[l] == 0:
            n_alive += 1
    if n_alive == 0:
        return
    # flat (n * L) buffers, each one distinct: the block right-hand side takes them noalias
    REF = np.empty((2, REF_SIZE * L))
    K = np.zeros((4, n * L))
    TMP = np.empty(n * L)
    AUX = np.zeros((2, n_aux * L))
    FW = np.zeros(_NF * L)
    GUST = np.zeros((_NG, L))
    XN = np.empty((nx, L))
    NZ = np.empty((nx, L))
    ML = np.empty(L)
    ALIVE = np.empty(L)
    BAD = np.empty(L)
    for l in range(L):
        ALIVE[l] = 1.0 if st[l] == 0 else 0.0
    mflat = mb.reshape(-1)  # (N_METRICS, L), C order: metric i of lane l at i * L + l
    for k in range(k0, min(k0 + nsteps, n_total + 1)):
        t = k * dt
        final = k == n_total
        for l in range(L):
            ML[l] = sched_m[0, l]
        for j in range(1, ns):
            for l in range(L):
                ML[l] = sched_m[j, l] if t >= sched_t[j, l] else ML[l]
        for i in range(_NG):
            for l in range(L):
                GUST[i, l] = ymean[i]
            for j in range(nx):
                cij = C[i, j]
                for l in range(L):
                    GUST[i, l] += cij * x[j, l]
        for l in range(L):
            u = GUST[_G.V_x, l]
            v = GUST[_G.V_y, l]
            GUST[_G.V_x, l] = cdir * u - sdir * v
            GUST[_G.V_y, l] = sdir * u + cdir * v
        for l in range(L):
            f0, f1, f2, f3, f4, f5, f6, f7 = drag_force(
                GUST[_G.V_x, l], GUST[_G.V_y, l], GUST[_G.V_z, l], GUST[_G.p, l],
                GUST[_G.q, l], GUST[_G.r, l], lam_xi, lam_eta, lam_sig, signed)
            FW[0 * L + l] = f0
            FW[1 * L + l] = f1
            FW[2 * L + l] = f2
            FW[3 * L + l] = f3
            FW[4 * L + l] = f4
            FW[5 * L + l] = f5
            FW[6 * L + l] = f6
            FW[7 * L + l] = f7
        ref1 = REF[0]
        aux1 = AUX[0]
        # classical RK4: one right-hand side, four stages (at the final step only the first,
        # the state's own evaluation, for its log row)
        for stage in range(4):
            h = 0.0 if stage == 0 else (dt if stage == 3 else 0.5 * dt)
            kk = K[stage]
            if stage == 0:
                RHS_BLOCK(t, s, ML, FW, Pb, tb, pb, ref1, kk, aux1)
            else:
                RHS_BLOCK(t + h, TMP, ML, FW, Pb, tb, pb, REF[1], kk, AUX[1])
            if final:
                break
            if stage < 3:
                hn = dt if stage == 2 else 0.5 * dt
                for i in range(n * L):
                    TMP[i] = s[i] + hn * kk[i]
        if k % log_every == 0:
            _log_rows(logs, k // log_every, s, aux1, ML, FW, GUST, ref1, ALIVE)
        if final:  # final state: logged; the running lanes finish
            for l in range(L):
                if ALIVE[l] > 0.5:
                    st[l] = 1
                    t_end[l] = t
                    for i in range(n):
                        last[i, l] = s[i * L + l]
            break
        c6 = dt / 6.0
        k1 = K[0]
        k2 = K[1]
        k3 = K[2]
        k4 = K[3]
        for i in range(n * L):
            TMP[i] = s[i] + c6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        in_win = 1.0 if (t >= win0 and t <= win1) else 0.0
        METRICS_BLOCK(mflat, s, ref1, aux1, ALIVE, in_win, sat_index)
        # divergence per lane: non-finite (status 2) before the angle limit (status 3)
        for l in range(L):
            BAD[l] = 0.0
        for i in range(n):
            for l in range(L):
                v = TMP[i * L + l]
                BAD[l] = 2.0 if not (v - v == 0.0) else BAD[l]
        for l in range(L):
            over = (abs(TMP[_S.alpha * L + l]) >= angle_limit
                    or abs(TMP[_S.beta * L + l]) >= angle_limit
                    or abs(TMP[_S.phi * L + l]) >= angle_limit
                    or abs(TMP[_S.theta * L + l]) >= angle_limit)
            BAD[l] = 3.0 if (BAD[l] == 0.0 and over) else BAD[l]
        n_alive = 0
        for l in range(L):
            if ALIVE[l] > 0.5 and BAD[l] != 0.0:
                st[l] = int(BAD[l])
                t_end[l] = t + dt
                for i in range(n):
                    last[i, l] = s[i * L + l]
                ALIVE[l] = 0.0
            if ALIVE[l] > 0.5:
                n_alive += 1
        # a frozen lane keeps its last finite state
        for i in range(n):
            for l in range(L):
                s[i * L + l] = TMP[i * L + l] if ALIVE[l] > 0.5 else s[i * L + l]
        for j in range(nx):  # this step's draws, lane last
            for l in range(L):
                NZ[j, l] = noise[l, k - k0, j]
        _wind_lanes(Ad, Ld, x, NZ, XN)
        if n_alive == 0:
            break


def _log_rows(logs, row, s, aux, ML, FW, GUST, ref, ALIVE):
    """One log row per running lane, in the scalar path's layout (``log_layout``)."""
    L = _LANES
    n = s.shape[0] // L
    n_aux = aux.shape[0] // L
    for l in range(L):
        if ALIVE[l] > 0.5:
            r = logs[l, row]
            for i in range(_NPS):
                r[i] = s[i * L + l]
            for i in range(n_aux):
                r[_NPS + i] = aux[i * L + l]
            o = _NPS + n_aux
            r[o] = ML[l]
            for i in range(_NF):
                r[o + 1 + i] = FW[i * L + l]
            o += 1 + _NF
            for i in range(GUST.shape[0]):
                r[o + i] = GUST[i, l]
            o += GUST.shape[0]
            for i in range(REF_SIZE):
                r[o + i] = ref[i * L + l]
            o2 = o + REF_SIZE
            for i in range(n - _NPS):
                r[o2 + i] = s[(_NPS + i) * L + l]


def _wind_lanes(Ad, Ld, x, nz, xn):
    """``x <- Ad x + Ld n`` per lane (:func:`quadload.wind.wind_step`, same summation order)."""
    nx = x.shape[0]
    L = _LANES
    for i in range(nx):
        for l in range(L):
            xn[i, l] = 0.0
        for j in range(nx):
            a = Ad[i, j]
            d = Ld[i, j]
            for l in range(L):
                xn[i, l] += a * x[j, l] + d * nz[j, l]
    for i in range(nx):
        for l in range(L):
            x[i, l] = xn[i, l]


_KERNELS = {}


def _compile(fn, g, name, parallel=False, inline=False, fastmath=DEFAULT_FASTMATH,
             cache=False, nogil=False):
    """``fn``'s code as a kernel ``name`` on the globals ``g``. ``cache``: on disk, which is
    sound only when ``name`` is unique to ``g`` (numba keys its cache on the name and the
    source file, not on the globals)."""
    code = fn.__code__.replace(co_name=name, co_qualname=name)
    f = types.FunctionType(code, g, name)
    f.__qualname__ = name
    if not HAVE_NUMBA:  # pragma: no cover
        return f
    return numba.njit(parallel=parallel, error_model="numpy", fastmath=set(fastmath),
                      inline="always" if inline else "never", cache=cache, nogil=nogil)(f)


_RHS_LANE_ARRAYS = ["s", "fw", "P", "traj", "plant_p", "ref", "ds", "aux"]
_RHS_PARAM_ARRAYS = ("P", "traj", "plant_p")  # per-run parameters (the rest is state)
_PLANS = {}


def _mode_codes(plan, packed):
    """One run's values of the ``plan`` slots (:func:`plan_for`) in its packed vectors
    ``packed`` (``{"P": ..., "traj": ..., "plant_p": ...}``); a slot past a vector's end (the
    open loop's is short) is in code its kind folds away: 0."""
    return tuple(float(packed[a][sl]) if sl < packed[a].size else 0.0 for a, sl in plan)


def plan_for(law):
    """The slots of the right-hand side's parameter arrays that decide its branches for
    controller kernel ``law`` (:func:`quadload._lanify.uniform_plan`): runs agreeing on them
    share a block and a kernel compiled for their values."""
    if law not in _PLANS:
        from . import simulate as sim

        _PLANS[law] = uniform_plan(sim._rhs, _RHS_PARAM_ARRAYS,
                                   bindings={sim._rhs.py_func: {"LAW": law}})
    return _PLANS[law]


def block_rhs(controller, plant=None, reference=None, thrust_model="commanded",
              lanes=DEFAULT_LANES, cache=True):
    """The block right-hand side the lane engine runs for ``controller`` on ``plant`` (its
    mode codes compiled in, as :func:`advance_group` groups them), not yet compiled: for
    inspecting its source (``.lane_source``) or its machine code, e.g. compiled for another
    CPU with ``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``.

    Example
    -------
    >>> from quadload.controllers import make_controller
    >>> rb = block_rhs(make_controller("designed"))  # doctest: +SKIP
    >>> vec = numba.types.float64[::1]  # doctest: +SKIP
    >>> rb.compile((numba.types.float64,) + (vec,) * 9)  # doctest: +SKIP
    """
    from . import simulate as sim
    from ._lanify import lane_block
    from .dynamics import pack_plant
    from .params import PlantParams
    from .trajectory import Helix

    plant = plant or PlantParams()
    per_run = {"P": np.asarray(controller.pack(plant), float),
               "traj": (reference or Helix()).pack(),
               "plant_p": pack_plant(plant, sim.THRUST_MODELS[thrust_model])}
    law = controller.kernel
    plan = plan_for(law)
    consts = dict(zip(plan, _mode_codes(plan, per_run) if SPECIALISE else [None] * len(plan)))
    return lane_block(sim._rhs, _RHS_LANE_ARRAYS, ["m_l"], lanes=lanes, uniform=consts,
                      bindings={sim._rhs.py_func: {"LAW": law}}, cache=cache)


def lane_kernels(law, lanes=DEFAULT_LANES, uniform=None, fastmath=DEFAULT_FASTMATH,
                 math_ns=None):
    """The compiled lane ``advance`` for controller kernel ``law``, block width ``lanes`` and
    the mode codes ``uniform`` (``{(array, slot): value}``), once per process.

    Raises :class:`NotLanifiable` when the law (or a kernel it calls) cannot be mapped onto
    lanes; the message says why.
    """
    uniform = dict(uniform or {})
    key = (law, int(lanes), tuple(sorted(uniform.items())), frozenset(fastmath), math_ns)
    if key in _KERNELS:
        return _KERNELS[key]
    from . import simulate as sim

    rhs_block = lane_block(sim._rhs, _RHS_LANE_ARRAYS, ["m_l"], lanes=lanes, uniform=uniform,
                           fastmath=fastmath, bindings={sim._rhs.py_func: {"LAW": law}},
                           math_ns=math_ns)
    # the metrics: the scalar path's own kernel, run in lanes (a stopped lane's mask is its
    # "alive" flag)
    metrics_block = lane_block(sim.accumulate_metrics, ["m", "s", "ref", "aux"], ["alive"],
                               lanes=lanes, fastmath=fastmath, math_ns=math_ns)
    g = dict(globals())
    g.update(RHS_BLOCK=rhs_block, METRICS_BLOCK=metrics_block, drag_force=sim.drag_force,
             _LANES=int(lanes), _G=sim._G, _NF=sim._NF, _NG=sim._NG)
    # named by the block right-hand side's digest (and this block's width, maths flags and
    # vector width) when that one is cached on disk: then these are cached too, and a later
    # process loads all of it without compiling
    cache = rhs_block.lane_key is not None and metrics_block.lane_key is not None
    if cache:
        import hashlib

        tag = hashlib.sha256(repr((rhs_block.lane_key, metrics_block.lane_key, int(lanes),
                                   sorted(fastmath), ZMM_ACTIVE, sim._NF, sim._NG)
                                  ).encode()).hexdigest()[:20]
    else:
        tag = f"{len(_KERNELS) + 1}"
    for helper in ("_log_rows", "_wind_lanes"):
        g[helper] = _compile(globals()[helper], g, f"{helper}__k{tag}", inline=True,
                             fastmath=fastmath)
    g["_advance_block"] = _compile(advance_block, g, f"advance_block__k{tag}",
                                   fastmath=fastmath, cache=cache)
    adv = _compile(advance_lanes, g, f"advance_lanes__k{tag}", parallel=True, fastmath=fastmath,
                   cache=cache, nogil=True)
    adv.rhs_block = rhs_block
    adv.block = g["_advance_block"]
    _KERNELS[key] = adv
    return adv


def advance_group(law, lanes, S, WX, P, traj, plant_p, sched_t, sched_m, streams, wind_args,
                  n_total, dt, log_every, n_log, width, window, angle_limit, n_aux, sat_index,
                  chunk, progress=None, fastmath=DEFAULT_FASTMATH):
    """Run one group of the simulator (runs of one controller kernel ``law``) on the lanes.

    ``S`` (runs, n), ``WX`` (runs, nx), ``P``, ``traj``, ``plant_p``, ``sched_t``, ``sched_m``
    are the scalar path's per-run arrays; ``streams`` the runs' :class:`WindStream` (or None);
    ``wind_args`` = (Ad, Ld, C, ymean, cos dir, sin dir, lam_xi, lam_eta, lam_sigma, signed).
    Runs sharing the mode codes of :func:`plan_for` go into blocks of ``lanes`` (the last one
    padded). Returns ``(status, t_end, last_state, metrics, logs)`` per run, as the scalar
    path fills them.
    """
    G, n = S.shape
    plan = plan_for(law)
    per_run = {"P": P, "traj": traj, "plant_p": plant_p}
    keys = [_mode_codes(plan, {a: v[j] for a, v in per_run.items()}) for j in range(G)]
    from .simulate import N_METRICS

    groups = {}
    for j, kk in enumerate(keys):
        groups.setdefault(kk, []).append(j)
    if len(groups) > 1:
        status = np.zeros(G, dtype=np.int64)
        t_end = np.full(G, np.nan)
        last = np.zeros((G, n))
        metrics = np.zeros((G, N_METRICS))
        logs = np.full((G, n_log, width), np.nan)
    for kk, runs in groups.items():
        consts = dict(zip(plan, kk if SPECIALISE else [None] * len(plan)))
        adv = lane_kernels(law, lanes, consts, fastmath=fastmath)
        runs = np.asarray(runs)
        sub = _advance_blocks(adv, int(lanes), S[runs], WX[runs], P[runs], traj[runs],
                              plant_p[runs], sched_t[runs], sched_m[runs],
                              None if streams is None else [streams[j] for j in runs],
                              wind_args, n_total, dt, log_every, n_log, width, window,
                              angle_limit, n_aux, sat_index, chunk,
                              progress if len(groups) == 1 else None)
        if len(groups) == 1:  # the runs in order: the block outputs as they are
            return sub
        status[runs], t_end[runs], last[runs], metrics[runs], logs[runs] = sub
    if progress is not None and len(groups) > 1:
        progress(n_total, n_total)
    return status, t_end, last, metrics, logs


def _advance_blocks(adv, L, S, WX, P, traj, plant_p, sched_t, sched_m, streams, wind_args,
                    n_total, dt, log_every, n_log, width, window, angle_limit, n_aux, sat_index,
                    chunk, progress):
    G, n = S.shape
    nx = WX.shape[1]
    nb = -(-G // L)
    # block-major, lane last; the last block padded with copies of its first run
    idx = np.arange(nb * L).reshape(nb, L)
    real = idx < G
    idx = np.where(real, idx, (np.arange(nb) * L)[:, None])

    def soa(a):  # (runs, k) -> (blocks, k, L)
        return np.ascontiguousarray(np.transpose(a[idx], (0, 2, 1)))

    def flat(a):  # (runs, k) -> (blocks, k * L), C order of (k, L)
        return soa(a).reshape(nb, -1)

    BS, BP, BT, BPL = flat(S), flat(P), flat(traj), flat(plant_p)
    BWX, BST, BSM = soa(WX), soa(sched_t), soa(sched_m)
    from .simulate import N_METRICS

    LOGS = np.full((nb, L, n_log, width), np.nan)
    STATUS = np.zeros((nb, L), dtype=np.int64)
    T_END = np.full((nb, L), np.nan)
    LAST = np.zeros((nb, n, L))
    MET = np.zeros((nb, N_METRICS, L))
    args = tuple(wind_args)
    tail = (dt, log_every, LOGS, STATUS, T_END, LAST, MET, float(window[0]), float(window[1]),
            angle_limit, n_aux, sat_index)
    # compile (no step taken) before any noise is drawn (a law that fails to compile in lanes
    # leaves this group's random streams untouched; simulate_group restores those of groups
    # already run)
    with _quiet_llvm_remarks(ZMM_ACTIVE):
        adv(BS, BWX, BP, BT, BPL, BST, BSM, np.zeros((nb, L, 1, nx)), *args, 0, 0, n_total,
            *tail)
    threads = max(1, numba.get_num_threads()) if HAVE_NUMBA else 1

    def draw(k0):  # this chunk's noise, each run's own draws (a padding lane: its run's)
        steps = min(chunk, n_total - k0 + 1)
        if streams is None:
            return np.zeros((nb, L, steps, nx))
        noise = np.empty((nb, L, steps, nx))
        draw_noise([(streams[j], noise[j // L, j % L]) for j in range(G)], threads)
        for l in range(G - (nb - 1) * L, L):
            noise[nb - 1, l] = noise[nb - 1, 0]
        return noise

    # the next chunk's noise is drawn (numpy, GIL released) while the kernel (nogil) runs
    # this one; a run's draws stay in its own order, so its numbers do not change
    pool = ThreadPoolExecutor(1) if streams is not None and n_total + 1 > chunk else None
    try:
        k0 = 0
        noise = draw(k0)
        while k0 <= n_total and np.any(STATUS[real] == 0):
            steps = noise.shape[2]
            k1 = k0 + steps
            more = k1 <= n_total
            nxt = pool.submit(draw, k1) if pool is not None and more else None
            adv(BS, BWX, BP, BT, BPL, BST, BSM, noise, *args, k0, steps, n_total, *tail)
            k0 = k1
            if progress is not None:
                progress(min(k0, n_total), n_total)
            if not more:
                break
            noise = nxt.result() if nxt is not None else draw(k1)  # no wind: zeros
    finally:  # interrupted: wait for a draw under way
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    rb, rl = np.nonzero(real)  # row-major: run order
    # run j is lane j % L of block j // L, so the (blocks, L, ...) logs are the runs in order
    # (then the padding): a view, not a copy, unless the padding is most of it
    logs = LOGS.reshape(nb * L, n_log, width)[:G]
    if 2 * G < nb * L:
        logs = logs.copy()
    return (STATUS[rb, rl], T_END[rb, rl], LAST[rb, :, rl], MET[rb, :, rl], logs)


_WARNED = set()


def _fallback(c0, why):
    """Say once per controller (label and reason) that it runs on the scalar path."""
    key = (getattr(c0, "label", "?"), why)
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(f"controller {key[0]!r} runs on the scalar path, not in lanes: {why}",
                      RuntimeWarning, stacklevel=4)


def simulate_group(c0, lanes, S, WX, P, traj, plant_p, sched_t, sched_m, streams, wind_args,
                   n_total, dt, log_every, log_shape, gstatus, gt_end, glast, gmetrics, window,
                   angle_limit, n_aux, sat, chunk, progress):
    """The simulator's group on the lane engine, filling the group's outputs in place.

    Returns ``(k0, logs)``: the step the scalar path goes on from and the group's logs
    (``log_shape`` = (rows, channels) per run): ``(n_total + 1, logs)`` when the lanes ran the
    group, ``(0, None)`` when the controller falls back to the scalar path (said once, with
    the reason: a python-control system, or a law the lane transform or numba cannot compile
    in lanes).
    """
    if getattr(c0, "serial", False) or not HAVE_NUMBA:
        _fallback(c0, "a python-control system (or numba absent) is evaluated by Python "
                      "calls, one run at a time")
        return 0, None
    # a later group's kernel may fail to compile after an earlier group drew its noise: the
    # scalar path then starts every run from its seed's first draw again
    states = None if streams is None else [st.rng.bit_generator.state for st in streams]

    def restore():
        if states is not None:
            for st, state in zip(streams, states):
                st.rng.bit_generator.state = state

    try:
        out = advance_group(c0.kernel, lanes, S, WX, P, traj, plant_p, sched_t, sched_m,
                            streams, wind_args, n_total, dt, log_every, log_shape[0],
                            log_shape[1], window, angle_limit, n_aux, sat, chunk,
                            progress=progress)
    except NotLanifiable as exc:
        restore()
        _fallback(c0, f"its law cannot be mapped onto lanes ({exc})")
        return 0, None
    except numba.core.errors.NumbaError as exc:
        restore()
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        _fallback(c0, f"its lane kernel does not compile ({first})")
        return 0, None
    gstatus[:], gt_end[:], glast[:], gmetrics[:], logs = out
    return n_total + 1, logs


