"""The scalar engine: one run per thread at a time, each run's step loop one compiled call per
chunk of steps.

A step is a short sequence of the shared phases of :mod:`quadload.engine.closed_loop`: the held
payload mass, the gust and its wind force, the RK4 step (the plant level's right-hand side with
the controller's law bound into it), the log row and the metrics of the stage-1 quantities, the
divergence test, the step's end (advance or stop), the wind filters' exact discrete update
(:func:`quadload.wind.filter_update`). Everything the loop touches is a borrowed array
(:func:`~quadload._jit.borrowed`: rows of the arguments and of the run's scratch row), so the
inlined right-hand side, law, logging and wind update cost no reference counting.

Kernel selection (:func:`kernels_for`): the module-level kernels run the built-in law on the
paper level and are cached on disk; any other law, plant level or sampler is bound into copies
of them (:mod:`quadload.engine.binding`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from .._jit import HAVE_NUMBA, borrowed, kernel, numba
from ..controllers import Controller, builtin_law
from ..plant import LEVELS, Level, level_of
from ..plant.sampling import held_law, sample_step
from ..plant.slack import bind_cable_kernels
from ..trajectory import REF_SIZE, helix_reference
from ..wind import filter_update
from .args import Scratch
from .binding import rebind
from .closed_loop import (
    _NF,
    _NG,
    _log_row,
    _rhs,
    _work_offsets,
    accumulate_metrics,
    closed_loop_rhs,
    divergence,
    gust_and_force,
    held_mass,
    rk4_step,
    settle,
)

__all__ = ["kernels_for", "rhs_for", "work_size", "advance_run"]


def work_size(n, n_aux, nx):
    """Length of one run's scratch row for :func:`advance_run` (``_work_offsets``).

    Parameters
    ----------
    n : int
        Closed-loop state entries.
    n_aux : int
        The law's outputs.
    nx : int
        Wind filter states.

    Returns
    -------
    int
        ``2 REF_SIZE + 3 n + 2 n_aux + len(fw) + len(gust) + nx``: reference and its stage
        copy, stage slope, slope sum and next state, outputs and their stage copy, wind force,
        gust, next wind state.
    """
    return 2 * REF_SIZE + 3 * n + 2 * n_aux + _NF + _NG + nx


@kernel(nogil=True)
def advance_run(b, run, wind, noise, k0, nsteps, rules, out, work):
    """Advance run ``b`` of the batch by up to ``nsteps`` steps from step ``k0`` (unless it has
    stopped) with the controller kernel bound into ``rk4_step``.

    Parameters
    ----------
    b : int
    run : RunArrays
        The batch's run-major arrays (``run.S[b]`` advanced in place).
    wind : WindArgs
    noise : ndarray (batch, steps, nx)
        This chunk's draws.
    k0, nsteps : int
    rules : Rules
    out : Outputs
        Logs, status, end time, last finite state, metrics (row ``b`` written).
    work : ndarray (batch, work_size)
        Scratch rows.
    """
    n = run.S.shape[1]
    nx = run.WX.shape[1]
    n_total = rules.n_total
    dt = rules.dt
    log_every = rules.log_every
    win0 = rules.win0
    win1 = rules.win1
    angle_limit = rules.angle_limit
    n_aux = rules.n_aux
    sat_index = rules.sat_index
    logs = out.logs
    status = out.status
    t_end = out.t_end
    last_good = out.last
    s = borrowed(run.S[b])
    x = borrowed(run.WX[b])
    w = borrowed(work[b])
    for i in range(w.shape[0]):  # zeros: a law writes only its own rates and outputs
        w[i] = 0.0
    o_reft, o_kk, o_ks, o_tmp, o_aux, o_auxt, o_fw, o_g, o_xn = _work_offsets(n, n_aux)
    ref = borrowed(w[:o_reft])
    aux = borrowed(w[o_aux:o_auxt])
    tmp = borrowed(w[o_tmp:o_aux])
    scratch = Scratch(ref, aux, borrowed(w[o_reft:o_kk]), borrowed(w[o_auxt:o_fw]),
                      borrowed(w[o_kk:o_ks]), borrowed(w[o_ks:o_tmp]), tmp)
    fw = borrowed(w[o_fw:o_g])
    gust = borrowed(w[o_g:o_xn])
    xn = borrowed(w[o_xn:o_xn + nx])
    m = borrowed(out.metrics[b])
    Pb = borrowed(run.P[b])
    tb = borrowed(run.traj[b])
    pb = borrowed(run.plant_p[b])
    st = borrowed(run.sched_t[b])
    sm = borrowed(run.sched_m[b])
    n_sched = st.shape[0]
    nb = borrowed(noise[b])
    Ad = borrowed(wind.Ad)
    Ld = borrowed(wind.Ld)
    C = borrowed(wind.C)
    ymean = borrowed(wind.ymean)
    cdir = wind.cdir
    sdir = wind.sdir
    lam_xi = borrowed(wind.lam_xi)
    lam_eta = borrowed(wind.lam_eta)
    lam_sig = borrowed(wind.lam_sig)
    signed = wind.signed
    for k in range(k0, min(k0 + nsteps, n_total + 1)):
        t = k * dt
        m_l = held_mass(t, st, sm, n_sched)
        gust_and_force(x, C, ymean, cdir, sdir, lam_xi, lam_eta, lam_sig, signed, gust, fw)
        last = k == n_total  # final state: evaluate (stage 1), log it and stop
        rk4_step(t, s, dt, 1 if last else 4, m_l, fw, Pb, tb, pb, scratch)
        # stage-1 quantities are those at time t: log and accumulate them
        if k % log_every == 0:
            _log_row(logs, b, k // log_every, s, aux, m_l, fw, gust, ref, 1.0)
        if last:
            settle(status, t_end, last_good, s, tmp, b, 1, t, n)
            break
        accumulate_metrics(m, s, ref, aux, 1.0,
                           1.0 if (t >= win0 and t <= win1) else 0.0, sat_index)
        bad = divergence(tmp, n, angle_limit)
        settle(status, t_end, last_good, s, tmp, b, bad, t + dt, n)
        if bad != 0:
            break
        filter_update(Ad, Ld, x, borrowed(nb[k - k0]), xn)


def _rk4_synced(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w):
    """:func:`rk4_step` of a plant level, then the level's ``SYNC`` of the new state (its
    output slots from its own states); compiled only bound (:func:`kernels_for`)."""
    rk4_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w)
    SYNC(w.tmp)  # noqa: F821 (bound by kernels_for)


def _batch_advance(run_kernel, serial=False):
    """The batch step: every unfinished run of the batch advanced by ``run_kernel``
    (:func:`advance_run`, which releases the GIL), over ``numba.get_num_threads()`` Python
    threads (runs handed out one at a time, so early-stopping runs do not unbalance them), or
    one after the other when ``serial``. One compiled kernel serves a single run and a batch
    (a ``prange`` kernel would emit the run kernel's machine code a second time), and a run's
    numbers do not depend on the thread that ran it."""

    def advance(run, wind, noise, k0, nsteps, rules, out, work):
        status = out.status

        def one(b):
            if status[b] == 0:
                run_kernel(b, run, wind, noise, k0, nsteps, rules, out, work)

        B = run.S.shape[0]
        threads = 1 if serial or not HAVE_NUMBA else min(B, numba.get_num_threads())
        if threads <= 1:
            for b in range(B):
                one(b)
        else:
            pool = ThreadPoolExecutor(threads)
            try:
                list(pool.map(one, range(B)))
            finally:  # interrupted (Ctrl-C): drop the queued runs, wait for the running ones
                pool.shutdown(wait=True, cancel_futures=True)

    return advance


_ADVANCE = {False: _batch_advance(advance_run), True: _batch_advance(advance_run, True)}
_BOUND = {}


def kernels_for(law, serial: bool = False, level: Level | None = None, sampled: bool = False,
                cable: bool = False):
    """``(advance, closed_loop_rhs)`` compiled for controller kernel ``law``.

    Parameters
    ----------
    law : numba dispatcher
        The controller's kernel.
    serial : bool
        The runs one after the other on this thread (a python-control system).
    level : Level, optional
        The plant level (:mod:`quadload.plant`); default the paper's.
    sampled : bool
        Sampled control or sensor noise (:mod:`quadload.plant.sampling`).
    cable : bool
        The taut/slack cable (:mod:`quadload.plant.slack`) around the level.

    Returns
    -------
    (callable, numba dispatcher)
        The batch step ``advance(run, wind, noise, k0, nsteps, rules, out, work)`` and the
        closed loop's right-hand side.
    """
    paper = level is None or level.name == "paper"
    if paper and not sampled and not cable and law is builtin_law:
        return _ADVANCE[bool(serial)], closed_loop_rhs
    name = "paper" if level is None else level.name
    key = (law, bool(serial), name, sampled, cable)
    if key not in _BOUND:
        _BOUND[key] = _bound_kernels(law, serial, level, sampled, cable)
    return _BOUND[key]


def _bound_kernels(law, serial, level, sampled, cable=False):
    """The kernels of :func:`kernels_for` for anything but the built-in law on the paper level,
    continuous, rigid cable (compiled once per process; on the built-in law the bindings are
    fixed by the level's name, the sampler and the cable: cached on disk). The taut/slack
    cable's right-hand side wraps the level's, and its step wraps the level's step
    (:func:`quadload.plant.slack.bind_cable_kernels`)."""
    level = level or LEVELS["paper"]
    name = level.name + ("_ts" if cable else "")
    builtin = law is builtin_law
    if sampled:
        tag = f"{name}_sampled_builtin" if builtin else None
        held = rebind(held_law, tag, inline=True, REAL_LAW=law)
        rhs, wrap = _cabled(rebind(level.rhs, tag, LAW=held), level, cable, tag)
        rk4 = wrap(rebind(rk4_step, tag, _rhs=rhs))
        step = rebind(sample_step, tag, rk4_step=rk4, REAL_LAW=law,
                      SYNC=level.sync, HELIX=helix_reference)
    elif cable:
        tag = f"{name}_builtin" if builtin else None
        rhs, wrap = _cabled(rebind(level.rhs, tag, LAW=law), level, cable, tag)
        rk4 = rebind(rk4_step, tag, _rhs=rhs)
        step = wrap(rebind(_rk4_synced, tag, rk4_step=rk4, SYNC=level.sync))
    elif name == "paper":
        tag = None
        rhs = rebind(_rhs, LAW=law)
        step = rebind(rk4_step, _rhs=rhs)
    else:
        tag = f"{name}_builtin" if builtin else None
        rhs = rebind(level.rhs, tag, LAW=law)
        rk4 = rebind(rk4_step, tag, _rhs=rhs)
        step = rebind(_rk4_synced, tag, rk4_step=rk4, SYNC=level.sync)
    run = rebind(advance_run, tag, nogil=True, rk4_step=step)
    return _batch_advance(run, serial), rebind(closed_loop_rhs, tag, _rhs=rhs)


def _cabled(rhs, level: Level, cable: bool, tag):
    """``(rhs, wrap_step)``: with the taut/slack cable its right-hand side around the level's
    and the function wrapping a step, else ``rhs`` and no wrapping."""
    if not cable:
        return rhs, lambda step: step
    return bind_cable_kernels(lambda fn, **kw: rebind(fn, tag, **kw), rhs, level.states.size)


def rhs_for(controller: Controller, plant=None):
    """The closed loop's right-hand side for ``controller`` on the plant level of ``plant``
    (default the paper's).

    Parameters
    ----------
    controller : Controller
    plant : PlantParams, optional
        On another level ``s`` ends with the level's states and ``plant_p`` is the level's
        ``pack`` (:mod:`quadload.plant`).

    Returns
    -------
    numba dispatcher
        ``closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)`` (the built-ins'
        cached on disk, a user's compiled on first use).
    """
    return kernels_for(controller.kernel, level=None if plant is None else level_of(plant))[1]
