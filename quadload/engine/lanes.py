"""The lane engine: blocks of L runs of one controller advanced together as structure of arrays.

Each state variable of a block is an array of L (``S[n_state, L]``), every loop over lanes is
innermost, and the closed-loop right-hand side is the scalar path's own
(:mod:`quadload.engine.closed_loop`: the plant level's right-hand side with the controller's law,
the reference and the plant) turned into a lane kernel by
:func:`quadload.engine._lanify.lane_block` -- one source for each equation; so is every other
phase of the step: the held payload mass, the gust and wind force, the RK4 stage combination
(:func:`~quadload.engine.closed_loop.rk4_advance`), the log row, the metrics, the divergence
test, the step's end (:func:`~quadload.engine.closed_loop.settle`: advance, stop, or stay
frozen) and the wind filters' update (:func:`quadload.wind.filter_update`). What the lane loop
writes itself is only the order of the phases (the scalar loop's), this step's draws gathered
lane last, and the mask of running lanes. The right-hand side's lane loop
``for l in range(L): rhs_lane(..., l)`` is straight-line code LLVM can vectorise when the maths
is branch-free (:mod:`quadload.engine._lanemath`); the array phases have their lanes written
out inside their innermost loops (:mod:`quadload.engine._innermost`).

Semantics are the scalar path's (:func:`quadload.engine.scalar.advance_run`): RK4 with wind
force and payload mass held over a step, metrics and logs of the stage-1 quantities, a run that
diverges (status 2: non-finite state, 3: angle limit) stops at ``t + dt`` with its last finite
state. In a block a diverged lane is *frozen* by a mask: its state stops changing and it no longer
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
is ignored, with no change to the code or the numbers. ``tests/test_lanes.py`` checks the
switch on the open loop's block right-hand side compiled for an AVX-512 CPU.

Compiled kernels are cached on disk (:mod:`quadload._gencache`): the first lane call of a
controller and set of mode codes on a machine compiles, later processes load it
(``benchmarks/README.md`` has the times). Not when the law reads a value the digest cannot fix
(a user's object) or the cache folder cannot be written: that kernel is compiled once per
process.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .. import _gencache
from .._jit import HAVE_NUMBA, numba, prange
from ..dynamics import pack_plant
from ..params import PlantParams
from ..trajectory import REF_SIZE, Helix
from ..wind import draw_noise, filter_update
from . import closed_loop
from ._lanify import DEFAULT_FASTMATH, NotLanifiable, lane_block, uniform_plan
from .args import Group, Outputs, RunArrays
from .binding import bind
from .closed_loop import _rhs
from .layout import N_METRICS, THRUST_MODELS

__all__ = ["lane_kernels", "block_rhs", "target_has_avx512f", "advance_group",
           "simulate_group", "plan_for", "NotLanifiable", "DEFAULT_LANES", "advance_lanes",
           "advance_block"]

DEFAULT_LANES = 8
WIDE_VECTORS = os.environ.get("QUADLOAD_LANES_ZMM", "") not in ("", "0")


def target_has_avx512f() -> bool:
    """Whether the CPU numba compiles for has AVX-512F: numba's CPU feature string
    (``NUMBA_CPU_FEATURES``, set with ``NUMBA_CPU_NAME`` to compile for another CPU), else the
    host's features.

    Returns
    -------
    bool
        True when the target CPU has AVX-512F (False without numba).
    """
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


# names the templates read, bound per compiled kernel (:func:`lane_kernels`)
RHS_BLOCK = None
METRICS_BLOCK = None
MASS_BLOCK = None
GUST_BLOCK = None
DIVERGENCE_BLOCK = None
RK4_BLOCK = None
LOG_BLOCK = None
SETTLE_BLOCK = None
WIND_BLOCK = None
_advance_block = None
_LANES = DEFAULT_LANES  # its block width
_NF = closed_loop._NF
_NG = closed_loop._NG
_G = closed_loop._G


def advance_lanes(run, wind, noise, k0, nsteps, rules, out):
    """Advance every block by up to ``nsteps`` steps from step ``k0`` (the lane form of
    :func:`quadload.engine.scalar.advance_run`), blocks over threads.

    Arrays are block-major with the lane last. The right-hand side's arrays are flat per
    block, ``run.S[block, i * L + l]`` (C order of ``(n, L)``; so are ``P``, ``traj``,
    ``plant_p``); ``run.WX[block, j, l]``, ``noise[block, l, step, j]`` (each run's draws as
    drawn), ``out.last[block, l, i]``, ``out.metrics[block, m, l]``,
    ``out.logs[block, l, row, channel]``, ``out.status[block, l]``.

    Parameters
    ----------
    run : RunArrays
        The blocks' per-run arrays (``run.S`` and ``run.WX`` advanced in place).
    wind : WindArgs
        The wind's discrete filter and drag model.
    noise : ndarray (blocks, L, steps, nx)
        This chunk's draws.
    k0 : int
        The first step.
    nsteps : int
        Steps at most (fewer at the horizon's end or when every lane has stopped).
    rules : Rules
        How the batch steps, logs, measures and stops.
    out : Outputs
        Written: logs, status, end time, last finite state, metrics.
    """
    for b in prange(run.S.shape[0]):
        _advance_block(b, run, wind, noise, k0, nsteps, rules, out)


def advance_block(b, run, wind, noise, k0, nsteps, rules, out):
    """Block ``b`` (``s[i * L + l]``) through up to ``nsteps`` steps; see :func:`advance_lanes`.

    The step is the scalar path's (:func:`quadload.engine.scalar.advance_run`), phase by
    phase, each phase the scalar kernel run in lanes; what is the lane engine's own is the
    data's layout (this step's draws gathered lane last) and the mask of running lanes.

    Parameters
    ----------
    b, run, wind, noise, k0, nsteps, rules, out
        The block's index, then as :func:`advance_lanes`.
    """
    s = run.S[b]
    xf = run.WX[b].reshape(-1)  # the same memory, flat (nx * L), C order of (nx, L)
    Pb = run.P[b]
    tb = run.traj[b]
    pb = run.plant_p[b]
    ns = run.sched_t.shape[1]
    sched_t = run.sched_t[b].reshape(-1)
    sched_m = run.sched_m[b].reshape(-1)
    noise = noise[b]
    n_total = rules.n_total
    dt = rules.dt
    log_every = rules.log_every
    n_aux = rules.n_aux
    logs = out.logs[b]
    st = out.status[b]
    t_end = out.t_end[b]
    last = out.last[b]
    mb = out.metrics[b]
    L = _LANES  # a compile-time constant: the short lane loops unroll and vectorise
    n = s.shape[0] // L
    nx = run.WX.shape[1]
    n_alive = 0
    for l in range(L):
        if st[l] == 0:
            n_alive += 1
    if n_alive == 0:
        return
    # flat (n * L) buffers, each one distinct: the block kernels take them noalias
    REF = np.empty((2, REF_SIZE * L))
    KK = np.zeros(n * L)
    KSUM = np.zeros(n * L)
    TMP = np.empty(n * L)
    AUX = np.zeros((2, n_aux * L))
    FW = np.zeros(_NF * L)
    GUST = np.zeros(_NG * L)
    XN = np.empty(nx * L)
    NZ = np.empty(nx * L)
    ML = np.empty(L)
    ALIVE = np.empty(L)
    BAD = np.empty(L)
    HORIZON = np.ones(L)  # the status code of a run that reaches the horizon
    for l in range(L):
        ALIVE[l] = 1.0 if st[l] == 0 else 0.0
    mflat = mb.reshape(-1)  # (N_METRICS, L), C order: metric i of lane l at i * L + l
    for k in range(k0, min(k0 + nsteps, n_total + 1)):
        t = k * dt
        final = k == n_total
        MASS_BLOCK(t, sched_t, sched_m, ns, ML)
        GUST_BLOCK(xf, wind.C, wind.ymean, wind.cdir, wind.sdir, wind.lam_xi, wind.lam_eta,
                   wind.lam_sig, wind.signed, GUST, FW)
        ref1 = REF[0]
        aux1 = AUX[0]
        # RK4 (rk4_step's stages): one right-hand side, four stages (at the final step only
        # the first, the state's own evaluation, for its log row)
        for stage in range(4):
            if stage == 0:
                RHS_BLOCK(t, s, ML, FW, Pb, tb, pb, ref1, KK, aux1)
            else:
                h = dt if stage == 3 else 0.5 * dt
                RHS_BLOCK(t + h, TMP, ML, FW, Pb, tb, pb, REF[1], KK, AUX[1])
            if final:
                break
            RK4_BLOCK(s, KK, KSUM, TMP, stage, dt, n)
        if k % log_every == 0:
            LOG_BLOCK(logs, 0, k // log_every, s, aux1, ML, FW, GUST, ref1, ALIVE)
        if final:  # final state: logged; the running lanes finish
            SETTLE_BLOCK(st, t_end, last, s, TMP, 0, HORIZON, t, n)
            break
        in_win = 1.0 if (t >= rules.win0 and t <= rules.win1) else 0.0
        METRICS_BLOCK(mflat, s, ref1, aux1, ALIVE, in_win, rules.sat_index)
        DIVERGENCE_BLOCK(TMP, n, rules.angle_limit, BAD)
        SETTLE_BLOCK(st, t_end, last, s, TMP, 0, BAD, t + dt, n)  # a stopped lane is frozen
        n_alive = 0
        for l in range(L):
            ALIVE[l] = 1.0 if st[l] == 0 else 0.0
            if st[l] == 0:
                n_alive += 1
        for j in range(nx):  # this step's draws, lane last
            for l in range(L):
                NZ[j * L + l] = noise[l, k - k0, j]
        WIND_BLOCK(wind.Ad, wind.Ld, xf, NZ, XN)
        if n_alive == 0:
            break


_KERNELS = {}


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
    controller kernel ``law`` (:func:`quadload.engine._lanify.uniform_plan`): runs agreeing on them
    share a block and a kernel compiled for their values.

    Parameters
    ----------
    law : numba dispatcher
        The controller kernel bound into the right-hand side.

    Returns
    -------
    list of (str, int)
        ``(array parameter, slot)`` of ``P``, ``traj``, ``plant_p``, sorted; computed once per
        ``law`` in a process.
    """
    if law not in _PLANS:
        _PLANS[law] = uniform_plan(_rhs, _RHS_PARAM_ARRAYS, bindings={_rhs.py_func: {"LAW": law}})
    return _PLANS[law]


def block_rhs(controller, plant=None, reference=None, thrust_model="commanded",
              lanes=DEFAULT_LANES, cache=True):
    """The block right-hand side the lane engine runs for ``controller`` on ``plant`` (its
    mode codes compiled in, as :func:`advance_group` groups them), not yet compiled: for
    inspecting its source (``.lane_source``) or its machine code, e.g. compiled for another
    CPU with ``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``.

    Parameters
    ----------
    controller : Controller
        A controller (its ``pack`` and ``kernel``).
    plant : PlantParams, optional
        The true plant (default :class:`~quadload.params.PlantParams`).
    reference : Helix, optional
        The reference (default :class:`~quadload.trajectory.Helix`).
    thrust_model : str
        ``"commanded"`` or ``"body"`` (``THRUST_MODELS``).
    lanes : int
        The block width L.
    cache : bool
        Whether the compiled kernel may be cached on disk.

    Returns
    -------
    numba dispatcher
        The block right-hand side (:func:`quadload.engine._lanify.lane_block`), not compiled;
        ``.lane_source`` is its generated source.

    Example
    -------
    >>> from quadload.controllers import make_controller
    >>> rb = block_rhs(make_controller("designed"))  # doctest: +SKIP
    >>> vec = numba.types.float64[::1]  # doctest: +SKIP
    >>> rb.compile((numba.types.float64,) + (vec,) * 9)  # doctest: +SKIP
    """
    plant = plant or PlantParams()
    per_run = {"P": np.asarray(controller.pack(plant), float),
               "traj": (reference or Helix()).pack(),
               "plant_p": pack_plant(plant, THRUST_MODELS[thrust_model])}
    law = controller.kernel
    plan = plan_for(law)
    consts = dict(zip(plan, _mode_codes(plan, per_run) if SPECIALISE else [None] * len(plan)))
    return lane_block(_rhs, _RHS_LANE_ARRAYS, ["m_l"], lanes=lanes, uniform=consts,
                      bindings={_rhs.py_func: {"LAW": law}}, cache=cache)


def lane_kernels(law, lanes=DEFAULT_LANES, uniform=None, fastmath=DEFAULT_FASTMATH,
                 math_ns=None):
    """The compiled lane ``advance`` for controller kernel ``law``, block width ``lanes`` and
    the mode codes ``uniform`` (``{(array, slot): value}``), once per process.

    Raises :class:`NotLanifiable` when the law (or a kernel it calls) cannot be mapped onto
    lanes; the message says why.

    Parameters
    ----------
    law : numba dispatcher
        The controller kernel.
    lanes : int
        The block width L.
    uniform : dict, optional
        ``{(array, slot): value}``: the mode codes compiled in (:func:`plan_for`); a value
        ``None`` reads lane 0.
    fastmath : set of str or bool
        LLVM fast-math flags.
    math_ns : namespace, optional
        The lane maths kernels (default :mod:`quadload.engine._lanemath`).

    Returns
    -------
    numba dispatcher
        The parallel ``advance`` (:func:`advance_lanes` bound to these kernels); its
        ``.rhs_block`` is the block right-hand side, ``.block`` the per-block kernel.
    """
    uniform = dict(uniform or {})
    key = (law, int(lanes), tuple(sorted(uniform.items())), frozenset(fastmath), math_ns)
    if key in _KERNELS:
        return _KERNELS[key]
    rhs_block = lane_block(_rhs, _RHS_LANE_ARRAYS, ["m_l"], lanes=lanes, uniform=uniform,
                           fastmath=fastmath, bindings={_rhs.py_func: {"LAW": law}},
                           math_ns=math_ns)
    # the metrics: the scalar path's own kernel, run in lanes (a stopped lane's mask is its
    # "alive" flag)
    metrics_block = lane_block(closed_loop.accumulate_metrics, ["m", "s", "ref", "aux"], ["alive"],
                               lanes=lanes, fastmath=fastmath, math_ns=math_ns)
    # the step's other phases: the scalar path's kernels, run in lanes
    inner = dict(lanes=lanes, fastmath=fastmath, math_ns=math_ns, innermost=True)
    phases = dict(
        MASS_BLOCK=lane_block(closed_loop.mass_into, ["sched_t", "sched_m", "ml"], lanes=lanes,
                              fastmath=fastmath, math_ns=math_ns),
        GUST_BLOCK=lane_block(closed_loop.gust_and_force, ["x", "gust", "fw"], lanes=lanes,
                              fastmath=fastmath, math_ns=math_ns),
        DIVERGENCE_BLOCK=lane_block(closed_loop.divergence_into, ["tmp", "bad"], lanes=lanes,
                                    fastmath=fastmath, math_ns=math_ns),
        # the array phases, the lanes innermost (quadload.engine._innermost)
        RK4_BLOCK=lane_block(closed_loop.rk4_advance, ["s", "kk", "ksum", "tmp"], **inner),
        LOG_BLOCK=lane_block(closed_loop._log_row, ["s", "aux", "fw", "gust", "ref"],
                             ["m_l", "alive"], lane_index=["b"], **inner),
        SETTLE_BLOCK=lane_block(closed_loop.settle, ["s", "tmp"], ["code"], lane_index=["b"],
                                **inner),
        WIND_BLOCK=lane_block(filter_update, ["x", "nz", "xn"], **inner))
    g = dict(globals())
    g.update(RHS_BLOCK=rhs_block, METRICS_BLOCK=metrics_block, _LANES=int(lanes), **phases)
    # named by the block kernels' digests (and this block's width, maths flags and vector
    # width) when those are cached on disk: then these are cached too, and a later process
    # loads all of it without compiling
    keys = [rhs_block.lane_key, metrics_block.lane_key] + [
        phases[k].lane_key for k in sorted(phases)]
    cache = None not in keys
    if cache:
        tag = hashlib.sha256(repr((keys, int(lanes), sorted(fastmath), ZMM_ACTIVE, _NF, _NG)
                                  ).encode()).hexdigest()[:20]
    else:
        tag = f"{len(_KERNELS) + 1}"
    g["_advance_block"] = bind(advance_block, f"advance_block__k{tag}", g,
                               fastmath=set(fastmath), cache=cache)
    adv = bind(advance_lanes, f"advance_lanes__k{tag}", g, parallel=True,
               fastmath=set(fastmath), cache=cache, nogil=True)
    adv.rhs_block = rhs_block
    adv.block = g["_advance_block"]
    _KERNELS[key] = adv
    return adv


def _subgroup(group: Group, runs, progress) -> Group:
    """The runs ``runs`` of ``group`` as a group of their own."""
    return Group(run=RunArrays(*(a[runs] for a in group.run)),
                 streams=None if group.streams is None else [group.streams[j] for j in runs],
                 wind=group.wind, rules=group.rules, log_shape=group.log_shape,
                 chunk=group.chunk, progress=progress)


def advance_group(law, lanes, group: Group, fastmath=DEFAULT_FASTMATH):
    """Run one group of the simulator (runs of one controller kernel ``law``) on the lanes.

    Parameters
    ----------
    law : numba dispatcher
        The controller's kernel.
    lanes : int
        Block width.
    group : Group
        The scalar path's per-run arrays (run-major), the runs' noise streams, the wind, the
        rules, the log shape, the chunk length and the progress callback.
    fastmath : set of str
        LLVM fast-math flags of the lane kernels.

    Returns
    -------
    tuple
        ``(status, t_end, last_state, metrics, logs)`` per run, as the scalar path fills them.
        Runs sharing the mode codes of :func:`plan_for` go into blocks of ``lanes`` (the last
        one padded).
    """
    run = group.run
    G, n = run.S.shape
    plan = plan_for(law)
    per_run = {"P": run.P, "traj": run.traj, "plant_p": run.plant_p}
    keys = [_mode_codes(plan, {a: v[j] for a, v in per_run.items()}) for j in range(G)]
    groups = {}
    for j, kk in enumerate(keys):
        groups.setdefault(kk, []).append(j)
    if len(groups) > 1:
        status = np.zeros(G, dtype=np.int64)
        t_end = np.full(G, np.nan)
        last = np.zeros((G, n))
        metrics = np.zeros((G, N_METRICS))
        logs = np.full((G,) + tuple(group.log_shape), np.nan)
    for kk, runs in groups.items():
        consts = dict(zip(plan, kk if SPECIALISE else [None] * len(plan)))
        adv = lane_kernels(law, lanes, consts, fastmath=fastmath)
        runs = np.asarray(runs)
        sub = _advance_blocks(adv, int(lanes), _subgroup(
            group, runs, group.progress if len(groups) == 1 else None))
        if len(groups) == 1:  # the runs in order: the block outputs as they are
            return sub
        status[runs], t_end[runs], last[runs], metrics[runs], logs[runs] = sub
    if group.progress is not None and len(groups) > 1:
        group.progress(group.rules.n_total, group.rules.n_total)
    return status, t_end, last, metrics, logs


def _advance_blocks(adv, L, group: Group):
    """The group's runs in blocks of ``L`` through the lane kernel ``adv``, chunk by chunk."""
    run, streams, chunk, progress = group.run, group.streams, group.chunk, group.progress
    n_total = group.rules.n_total
    n_log, width = group.log_shape
    G, n = run.S.shape
    nx = run.WX.shape[1]
    nb = -(-G // L)
    # block-major, lane last; the last block padded with copies of its first run
    idx = np.arange(nb * L).reshape(nb, L)
    real = idx < G
    idx = np.where(real, idx, (np.arange(nb) * L)[:, None])

    def soa(a):  # (runs, k) -> (blocks, k, L)
        return np.ascontiguousarray(np.transpose(a[idx], (0, 2, 1)))

    def flat(a):  # (runs, k) -> (blocks, k * L), C order of (k, L)
        return soa(a).reshape(nb, -1)

    blocks = RunArrays(S=flat(run.S), WX=soa(run.WX), P=flat(run.P), traj=flat(run.traj),
                       plant_p=flat(run.plant_p), sched_t=soa(run.sched_t),
                       sched_m=soa(run.sched_m))
    out = Outputs(logs=np.full((nb, L, n_log, width), np.nan),
                  status=np.zeros((nb, L), dtype=np.int64), t_end=np.full((nb, L), np.nan),
                  last=np.zeros((nb, L, n)), metrics=np.zeros((nb, N_METRICS, L)))
    # compile (no step taken) before any noise is drawn (a law that fails to compile in lanes
    # leaves this group's random streams untouched; simulate_group restores those of groups
    # already run)
    with _quiet_llvm_remarks(ZMM_ACTIVE):
        adv(blocks, group.wind, np.zeros((nb, L, 1, nx)), 0, 0, group.rules, out)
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
        while k0 <= n_total and np.any(out.status[real] == 0):
            steps = noise.shape[2]
            k1 = k0 + steps
            more = k1 <= n_total
            nxt = pool.submit(draw, k1) if pool is not None and more else None
            adv(blocks, group.wind, noise, k0, steps, group.rules, out)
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
    logs = out.logs.reshape(nb * L, n_log, width)[:G]
    if 2 * G < nb * L:
        logs = logs.copy()
    return (out.status[rb, rl], out.t_end[rb, rl], out.last[rb, rl],
            out.metrics[rb, :, rl], logs)


_WARNED = set()


def _fallback(c0, why):
    """Say once per controller (label and reason) that it runs on the scalar path."""
    key = (getattr(c0, "label", "?"), why)
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(f"controller {key[0]!r} runs on the scalar path, not in lanes: {why}",
                      RuntimeWarning, stacklevel=4)


def simulate_group(c0, lanes, group: Group, out: Outputs):
    """The simulator's group on the lane engine, filling the group's outputs in place.

    Parameters
    ----------
    c0 : Controller
        The group's controller (its kernel, its label for a warning).
    lanes : int
        Block width.
    group : Group
    out : Outputs
        The group's status, end time, last state and metrics (filled); ``out.logs`` unused.

    Returns
    -------
    (int, ndarray or None)
        The step the scalar path goes on from and the group's logs: ``(n_total + 1, logs)``
        when the lanes ran the group, ``(0, None)`` when the controller falls back to the
        scalar path (said once, with the reason: a python-control system, or a law the lane
        transform or numba cannot compile in lanes).
    """
    if getattr(c0, "serial", False) or not HAVE_NUMBA:
        _fallback(c0, "a python-control system (or numba absent) is evaluated by Python "
                      "calls, one run at a time")
        return 0, None
    # a later group's kernel may fail to compile after an earlier group drew its noise: the
    # scalar path then starts every run from its seed's first draw again
    streams = group.streams
    states = None if streams is None else [st.rng.bit_generator.state for st in streams]

    def restore():
        if states is not None:
            for st, state in zip(streams, states):
                st.rng.bit_generator.state = state

    try:
        res = advance_group(c0.kernel, lanes, group)
    except NotLanifiable as exc:
        restore()
        _fallback(c0, f"its law cannot be mapped onto lanes ({exc})")
        return 0, None
    except numba.core.errors.NumbaError as exc:
        restore()
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        _fallback(c0, f"its lane kernel does not compile ({first})")
        return 0, None
    out.status[:], out.t_end[:], out.last[:], out.metrics[:], logs = res
    return group.rules.n_total + 1, logs
