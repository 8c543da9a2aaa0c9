"""Fixed-step simulation of plant + controller + observers + wind, vectorised over a batch of runs.

Design (for speed from the start): the closed loop (plant, controller states, command filter) is
one ODE integrated by classical RK4 inside a numba-compiled kernel that loops over the time steps
of a run (:func:`_advance_run`; the runs of a batch are handed to threads, the kernel releasing
the GIL). The wind filters advance by their exact
discrete equivalent once per step and the wind force and payload mass are held over the step
(zero-order hold). Random draws are made in numpy, one ``default_rng(seed)`` per run, in chunks,
so a run's numbers do not depend on the batch it is in, on the chunk size or on the number of
threads. Logging is decimated (``log_every``) and window metrics (maximum and RMS errors, swing,
control effort) are accumulated at every step inside the kernel, so a long batch does not hold
every step in memory.

A run that diverges (non-finite state, or |alpha|, |beta|, |phi| or |theta| reaching
``angle_limit``) stops there: its status, time and last finite state are recorded and its data up
to that point kept.
"""

from __future__ import annotations

import math
import time as _time
import types
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from . import lanes as _lanes
from ._jit import HAVE_NUMBA, borrowed, kernel, numba
from ._layout import Layout
from .controllers import Controller, ControllerError, builtin_law
from .controllers.backstepping import PAPER_DIAGNOSTICS, PAPER_STATES
from .controllers.interface import output_layout
from .dynamics import (
    N_PLANT_STATES,
    PLANT_LAYOUT,
    STATE_LAYOUT,
    applied_thrust,
    attitude_accel,
    pack_plant,
    plant_accel_sc,
)
from .io import atomic_path
from .params import PlantParams, WindParams, check_positive
from .plant import Level, check_step, level_of
from .plant.cable import cable_series
from .plant.sampling import (
    ControlParams,
    SensorParams,
    held_law,
    no_sync,
    plan_sampling,
    sample_step,
    sampling_tail,
)
from .plant.slack import CABLE_STATES, N_CABLE, bind_cable_kernels, cable_initial
from .trajectory import REF_LAYOUT, REF_SIZE, Helix, MassSchedule, helix_reference
from .wind import WindStream, discretise, drag_force, draw_noise, wind_step

__all__ = ["simulate", "SimResult", "LOG", "METRICS", "STATUS", "STATE_SIZE", "log_layout",
           "closed_loop_rhs", "rhs_for"]

THRUST_MODELS = {"body": 0, "commanded": 1}
ENGINES = ("scalar", "lanes")
#: Wind force F_w and gust as logged (and as the kernel holds them).
WIND_FORCE_LAYOUT = Layout([("F_x", 1), ("F_y", 1), ("F_z", 1), ("F_alpha", 1), ("F_beta", 1),
                            ("tau_phi", 1), ("tau_theta", 1), ("tau_psi", 1)])
GUST_LAYOUT = Layout([("V_x", 1), ("V_y", 1), ("V_z", 1), ("p", 1), ("q", 1), ("r", 1)])


def log_layout(diagnostics, n_states: int, n_level: int = 0, n_cable: int = 0) -> dict:
    """Logged channels (name -> slice of a log row) for a controller with these outputs.

    ``q``, ``qd``, then the law's outputs (``thrust``, ``torque``, its diagnostics), the payload
    mass ``m_l``, ``wind_force`` (8), ``gust`` (6: inertial V_x, V_y, V_z [m/s], p, q, r
    [rad/s]), ``reference`` (``REF_LAYOUT``), the controller state ``xc``, with the taut/slack
    cable (``n_cable`` states, :mod:`quadload.plant.slack`) ``cable_states`` and its
    ``payload_position`` (3, m) and ``tension`` (N), and, on a plant level with ``n_level``
    states of its own (:mod:`quadload.plant`), ``level_states``.
    """
    fields = [("q", 8), ("qd", 8)] + list(output_layout(diagnostics).fields)
    fields += [("m_l", 1), ("wind_force", WIND_FORCE_LAYOUT.size), ("gust", GUST_LAYOUT.size),
               ("reference", REF_SIZE)]
    if n_states:
        fields.append(("xc", n_states))
    lay = Layout(fields)
    out = dict(lay.slices)
    if not n_states:
        out["xc"] = slice(lay.stop, lay.stop)
    if n_cable:
        c = lay.stop
        out["cable_states"] = slice(c, c + n_cable)
        out["payload_position"] = slice(c + CABLE_STATES.at.payload_position,
                                        c + CABLE_STATES.at.payload_position + 3)
        out["tension"] = slice(c + CABLE_STATES.at.tension, c + CABLE_STATES.at.tension + 1)
    if n_level:
        out["level_states"] = slice(lay.stop + n_cable, lay.stop + n_cable + n_level)
    return out


#: The built-in (paper's) controllers' log layout; ``SimResult.layout`` is each result's own.
LOG = log_layout(PAPER_DIAGNOSTICS, len(PAPER_STATES))
STATE_SIZE = N_PLANT_STATES + len(PAPER_STATES)  # of the paper's law

METRICS_LAYOUT = Layout([
    ("max_abs_error", 4),  # x, y, z, psi over the window
    ("sum_sq_error", 4),
    ("n_window", 1),
    ("max_swing", 2),  # alpha, beta over the window
    ("max_abs_error_all", 4),
    ("max_swing_all", 2),
    ("saturated_steps", 2),  # thrust, tilt (when the controller declares "saturated")
    ("sum_sq_thrust", 1),
    ("max_thrust", 1),
    ("sum_sq_torque", 1),
    ("max_torque", 1),
])
METRICS = dict(METRICS_LAYOUT.slices)
N_METRICS = METRICS_LAYOUT.size

STATUS = {0: "running", 1: "finished", 2: "diverged: non-finite state",
          3: "diverged: angle limit reached"}

_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at
_PL = PLANT_LAYOUT.at
_F = WIND_FORCE_LAYOUT.at
_G = GUST_LAYOUT.at
_M = METRICS_LAYOUT.at
_U = output_layout({}).at
_NPS = N_PLANT_STATES
_NF = WIND_FORCE_LAYOUT.size
_NG = GUST_LAYOUT.size


LAW = builtin_law  # the law the module-level (cached) kernels use; rebound for others


@kernel
def _rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """Right-hand side of the closed loop: ``ds = f(t, s)`` with wind force ``fw`` held.

    ``s = [q(8), qd(8), xc]``; ``plant_p`` (``PLANT_LAYOUT``) is the true plant (the controller's
    model sits in ``P``); ``LAW`` is the controller's kernel (the controller interface).
    The law is inlined into it; its callers pass borrowed arrays
    (:func:`~quadload._jit.borrowed`), so the reference counting of the arguments is a null
    test, not an atomic operation.
    """
    s = borrowed(s)  # no opaque refcount calls: LLVM may merge the law's loads of s with ours
    ref = borrowed(ref)
    P = borrowed(P)
    ds = borrowed(ds)
    aux = borrowed(aux)
    helix_reference(t, borrowed(traj), ref)
    # the plant's sin/cos of the swing angles, ahead of the law: a law's own sin/cos of them
    # (the paper's law takes them) are then the same calls on the same values, which LLVM
    # removes (one sincos pair per angle per evaluation, not two)
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    LAW(t, s, ref, P, ds, aux)
    ux = aux[_U.thrust]
    uy = aux[_U.thrust + 1]
    uz = aux[_U.thrust + 2]
    if plant_p[_PL.thrust_model] < 0.5:  # "body": the thrust points along the body z axis
        ux, uy, uz = applied_thrust(ux, uy, uz, s[_S.phi], s[_S.theta], s[_S.psi])
    # else "commanded": U drives xi directly, as Eq. (6) reads
    xdd, ydd, zdd, add, bdd = plant_accel_sc(sa, ca, sb, cb, s[_S.alpha_dot],
                                             s[_S.beta_dot], ux, uy, uz,
                                             fw[_F.F_x], fw[_F.F_y], fw[_F.F_z], fw[_F.F_alpha],
                                             fw[_F.F_beta], plant_p[_PL.m_q], m_l,
                                             plant_p[_PL.l], plant_p[_PL.g])
    pdd, tdd, sdd = attitude_accel(s[_S.phi_dot], s[_S.theta_dot], s[_S.psi_dot],
                                   aux[_U.torque] + fw[_F.tau_phi],
                                   aux[_U.torque + 1] + fw[_F.tau_theta],
                                   aux[_U.torque + 2] + fw[_F.tau_psi], plant_p[_PL.inertia],
                                   plant_p[_PL.inertia + 1], plant_p[_PL.inertia + 2])
    for i in range(_S.x_dot):
        ds[i] = s[_S.x_dot + i]
    ds[_S.x_dot] = xdd
    ds[_S.y_dot] = ydd
    ds[_S.z_dot] = zdd
    ds[_S.alpha_dot] = add
    ds[_S.beta_dot] = bdd
    ds[_S.phi_dot] = pdd
    ds[_S.theta_dot] = tdd
    ds[_S.psi_dot] = sdd


@kernel
def closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """:func:`_rhs` for the built-in controllers (callable from Python); :func:`rhs_for` gives
    the same for any controller."""
    _rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)


@kernel
def rk4_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, ref, aux, ref_tmp, aux_tmp, kk,
             ksum, tmp):
    """Classical RK4 from ``s`` at time ``t``: the new state into ``tmp``.

    The four stages run through one evaluation of :func:`_rhs` in a loop (the law is inlined
    once, not four times: compile time), with the stage slopes summed as they come, in the
    order ``((k1 + 2 k2) + 2 k3) + k4`` of the textbook formula (same rounding). ``ref`` and
    ``aux`` get the stage-1 evaluation (time t), ``ksum`` the slope sum. ``n_stages = 1``
    evaluates stage 1 only (the final state, logged but not advanced).
    """
    n = s.shape[0]
    for st in range(n_stages):
        if st == 0:
            ts = t
            for i in range(n):
                tmp[i] = s[i]
        elif st == 3:
            ts = t + dt
            for i in range(n):
                tmp[i] = s[i] + dt * kk[i]
        else:
            ts = t + 0.5 * dt
            for i in range(n):
                tmp[i] = s[i] + 0.5 * dt * kk[i]
        _rhs(ts, tmp, m_l, fw, P, traj, plant_p, ref_tmp, kk, aux_tmp)
        if st == 0:
            for i in range(n):
                ksum[i] = kk[i]
            for i in range(ref.shape[0]):
                ref[i] = ref_tmp[i]
            for i in range(aux.shape[0]):
                aux[i] = aux_tmp[i]
        elif st == 3:
            for i in range(n):
                ksum[i] += kk[i]
        else:
            for i in range(n):
                ksum[i] += 2.0 * kk[i]
    if n_stages == 4:
        for i in range(n):
            tmp[i] = s[i] + dt / 6.0 * ksum[i]


@kernel(inline=True)
def _log_row(logs, b, r, s, aux, m_l, fw, gust, ref):
    """Write log row ``logs[b, r]`` (indices, not a row view: no reference counting)."""
    for i in range(_NPS):
        logs[b, r, i] = s[i]
    for i in range(aux.shape[0]):
        logs[b, r, _NPS + i] = aux[i]
    o = _NPS + aux.shape[0]
    logs[b, r, o] = m_l
    for i in range(fw.shape[0]):
        logs[b, r, o + 1 + i] = fw[i]
    o += 1 + fw.shape[0]
    for i in range(gust.shape[0]):
        logs[b, r, o + i] = gust[i]
    o += gust.shape[0]
    for i in range(ref.shape[0]):
        logs[b, r, o + i] = ref[i]
    o2 = o + ref.shape[0]
    for i in range(s.shape[0] - _NPS):
        logs[b, r, o2 + i] = s[_NPS + i]


@kernel
def _psi_error(psi_d, psi):
    """``psi_d - psi`` wrapped to [-pi, pi) (as the paper's law computes it)."""
    e_psi = psi_d - psi
    if e_psi > np.pi or e_psi < -np.pi:
        e_psi = (e_psi + np.pi) % (2.0 * np.pi) - np.pi
    return e_psi


@kernel(inline=True)
def accumulate_metrics(m, s, ref, aux, alive, in_win, sat_index):
    """One step's contribution to a run's metrics (``METRICS``), from the stage-1 state ``s``,
    reference ``ref`` and controller outputs ``aux``: errors and swing over the whole run,
    and inside the window (``in_win`` 1.0) also their squares, the thrust and the torque.
    ``alive`` 0.0 leaves ``m`` unchanged (a stopped lane of a block). Written with selects, not
    branches, so that the lane engine runs this same source in lanes
    (:func:`quadload._lanify.lane_block`)."""
    a = alive > 0.5
    w = a and in_win > 0.5
    ex = abs(ref[_R.xi_d] - s[_S.x])
    ey = abs(ref[_R.xi_d + 1] - s[_S.y])
    ez = abs(ref[_R.xi_d + 2] - s[_S.z])
    ep = abs(_psi_error(ref[_R.psi_d], s[_S.psi]))
    sw_a = abs(s[_S.alpha])
    sw_b = abs(s[_S.beta])
    o = _M.max_abs_error_all
    m[o] = max(m[o], ex) if a else m[o]
    m[o + 1] = max(m[o + 1], ey) if a else m[o + 1]
    m[o + 2] = max(m[o + 2], ez) if a else m[o + 2]
    m[o + 3] = max(m[o + 3], ep) if a else m[o + 3]
    o = _M.max_swing_all
    m[o] = max(m[o], sw_a) if a else m[o]
    m[o + 1] = max(m[o + 1], sw_b) if a else m[o + 1]
    if sat_index >= 0:
        o = _M.saturated_steps
        m[o] = m[o] + aux[sat_index] if a else m[o]
        m[o + 1] = m[o + 1] + aux[sat_index + 1] if a else m[o + 1]
    o = _M.max_abs_error
    m[o] = max(m[o], ex) if w else m[o]
    m[o + 1] = max(m[o + 1], ey) if w else m[o + 1]
    m[o + 2] = max(m[o + 2], ez) if w else m[o + 2]
    m[o + 3] = max(m[o + 3], ep) if w else m[o + 3]
    o = _M.sum_sq_error
    m[o] = m[o] + ex * ex if w else m[o]
    m[o + 1] = m[o + 1] + ey * ey if w else m[o + 1]
    m[o + 2] = m[o + 2] + ez * ez if w else m[o + 2]
    m[o + 3] = m[o + 3] + ep * ep if w else m[o + 3]
    o = _M.n_window
    m[o] = m[o] + 1.0 if w else m[o]
    o = _M.max_swing
    m[o] = max(m[o], sw_a) if w else m[o]
    m[o + 1] = max(m[o + 1], sw_b) if w else m[o + 1]
    th2 = (aux[_U.thrust] * aux[_U.thrust] + aux[_U.thrust + 1] * aux[_U.thrust + 1]
           + aux[_U.thrust + 2] * aux[_U.thrust + 2])
    tq2 = (aux[_U.torque] * aux[_U.torque] + aux[_U.torque + 1] * aux[_U.torque + 1]
           + aux[_U.torque + 2] * aux[_U.torque + 2])
    o = _M.sum_sq_thrust
    m[o] = m[o] + th2 if w else m[o]
    o = _M.max_thrust
    m[o] = max(m[o], np.sqrt(th2)) if w else m[o]
    o = _M.sum_sq_torque
    m[o] = m[o] + tq2 if w else m[o]
    o = _M.max_torque
    m[o] = max(m[o], np.sqrt(tq2)) if w else m[o]


def work_size(n, n_aux, nx):
    """Length of one run's scratch row for :func:`_advance` (``_work_offsets``)."""
    return 2 * REF_SIZE + 3 * n + 2 * n_aux + _NF + _NG + nx


@kernel(inline=True)
def _work_offsets(n, n_aux):
    """Named offsets into a run's scratch row: ref, ref_tmp, kk, ksum, tmp, aux, aux_tmp, fw,
    gust, xn (``work_size``)."""
    o_reft = REF_SIZE
    o_kk = o_reft + REF_SIZE
    o_ks = o_kk + n
    o_tmp = o_ks + n
    o_aux = o_tmp + n
    o_auxt = o_aux + n_aux
    o_fw = o_auxt + n_aux
    o_g = o_fw + _NF
    o_xn = o_g + _NG
    return o_reft, o_kk, o_ks, o_tmp, o_aux, o_auxt, o_fw, o_g, o_xn


@kernel(nogil=True)
def _advance_run(b, S, WX, P, traj, plant_p, sched_t, sched_m, noise, Ad, Ld, C, ymean, cdir,
                 sdir, lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every,
                 logs, status, t_end, last_good, metrics, win0, win1, angle_limit, n_aux,
                 sat_index, work):
    """Advance run ``b`` by up to ``nsteps`` steps from step ``k0`` (unless it has stopped) with
    the controller kernel ``LAW`` (``n_aux`` outputs; its "saturated" diagnostic at
    ``sat_index``, -1 if it has none). Everything the step loop touches is a borrowed
    array (:func:`~quadload._jit.borrowed`: rows of the arguments and of the scratch row
    ``work[b]``), so the inlined right-hand side, law, logging and wind update cost no
    reference counting."""
    n = S.shape[1]
    nx = WX.shape[1]
    s = borrowed(S[b])
    x = borrowed(WX[b])
    w = borrowed(work[b])
    for i in range(w.shape[0]):  # zeros: a law writes only its own rates and outputs
        w[i] = 0.0
    o_reft, o_kk, o_ks, o_tmp, o_aux, o_auxt, o_fw, o_g, o_xn = _work_offsets(n, n_aux)
    ref = borrowed(w[:o_reft])
    ref_tmp = borrowed(w[o_reft:o_kk])
    kk = borrowed(w[o_kk:o_ks])
    ksum = borrowed(w[o_ks:o_tmp])
    tmp = borrowed(w[o_tmp:o_aux])
    aux = borrowed(w[o_aux:o_auxt])
    aux_tmp = borrowed(w[o_auxt:o_fw])
    fw = borrowed(w[o_fw:o_g])
    gust = borrowed(w[o_g:o_xn])
    xn = borrowed(w[o_xn:o_xn + nx])
    m = borrowed(metrics[b])
    Pb = borrowed(P[b])
    tb = borrowed(traj[b])
    pb = borrowed(plant_p[b])
    nb = borrowed(noise[b])
    Ad = borrowed(Ad)
    Ld = borrowed(Ld)
    C = borrowed(C)
    lam_xi = borrowed(lam_xi)
    lam_eta = borrowed(lam_eta)
    lam_sig = borrowed(lam_sig)
    for k in range(k0, min(k0 + nsteps, n_total + 1)):
        t = k * dt
        m_l = sched_m[b, 0]
        for j in range(1, sched_t.shape[1]):
            if t >= sched_t[b, j]:
                m_l = sched_m[b, j]
        for i in range(gust.shape[0]):
            acc = ymean[i]
            for j in range(nx):
                acc += C[i, j] * x[j]
            gust[i] = acc
        u = gust[_G.V_x]
        v = gust[_G.V_y]
        gust[_G.V_x] = cdir * u - sdir * v
        gust[_G.V_y] = sdir * u + cdir * v
        f = drag_force(gust[_G.V_x], gust[_G.V_y], gust[_G.V_z], gust[_G.p], gust[_G.q],
                       gust[_G.r], lam_xi, lam_eta, lam_sig, signed)
        for i in range(fw.shape[0]):
            fw[i] = f[i]
        last = k == n_total  # final state: evaluate (stage 1), log it and stop
        rk4_step(t, s, dt, 1 if last else 4, m_l, fw, Pb, tb, pb, ref, aux, ref_tmp,
                 aux_tmp, kk, ksum, tmp)
        if last:
            if k % log_every == 0:
                _log_row(logs, b, k // log_every, s, aux, m_l, fw, gust, ref)
            status[b] = 1
            t_end[b] = t
            for i in range(n):
                last_good[b, i] = s[i]
            break
        # stage-1 quantities are those at time t: log and accumulate them
        if k % log_every == 0:
            _log_row(logs, b, k // log_every, s, aux, m_l, fw, gust, ref)
        accumulate_metrics(m, s, ref, aux, 1.0,
                           1.0 if (t >= win0 and t <= win1) else 0.0, sat_index)
        bad = 0
        for i in range(n):
            if not np.isfinite(tmp[i]):
                bad = 2
        if bad == 0:
            if (abs(tmp[_S.alpha]) >= angle_limit or abs(tmp[_S.beta]) >= angle_limit
                    or abs(tmp[_S.phi]) >= angle_limit or abs(tmp[_S.theta]) >= angle_limit):
                bad = 3
        if bad != 0:
            status[b] = bad
            t_end[b] = t + dt
            for i in range(n):
                last_good[b, i] = s[i]
                s[i] = tmp[i]
            break
        for i in range(n):
            s[i] = tmp[i]
        wind_step(Ad, Ld, x, nb, k - k0, xn)


def _rk4_synced(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, ref, aux, ref_tmp, aux_tmp, kk,
                ksum, tmp):
    """:func:`rk4_step` of a plant level, then the level's ``SYNC`` of the new state (its
    output slots from its own states); compiled only rebound (:func:`_kernels_for`)."""
    rk4_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, ref, aux, ref_tmp, aux_tmp, kk,
             ksum, tmp)
    SYNC(tmp)  # noqa: F821 (bound by _kernels_for)


_REBOUND = {}
_REBIND_COUNT = [0]


def _rebind(fn, parallel=False, inline=False, nogil=False, cache_as=None, **bindings):
    """``fn``'s source compiled with some of its globals rebound (a user controller's kernel
    for ``LAW``, and the kernels rebuilt on it): the built-in entry points are cached on disk,
    these are compiled once per process -- unless ``cache_as`` names the binding (a suffix
    that stands for one fixed set of bindings, such as a plant level's kernels on the built-in
    law): then that name is the function's and it is cached on disk too."""
    py = getattr(fn, "py_func", fn)
    g = dict(py.__globals__)
    g.update(bindings)
    # a name of its own: numba's symbol names are the qualified name plus a per-process
    # counter, so a copy named like the original could take the place of the disk-cached
    # built-in kernel when that is loaded later in the process (seen: the built-in open loop
    # running a user's law)
    _REBIND_COUNT[0] += 1
    name = (f"{py.__name__}__user{_REBIND_COUNT[0]}" if cache_as is None
            else f"{py.__name__}__{cache_as}")
    code = py.__code__.replace(co_name=name, co_qualname=name)
    f = types.FunctionType(code, g, name)
    f.__qualname__ = name
    if not HAVE_NUMBA:
        return f
    return numba.njit(parallel=parallel, error_model="numpy", nogil=nogil,
                      cache=cache_as is not None, inline="always" if inline else "never")(f)


def _batch_advance(run, serial=False):
    """The batch step: every unfinished run of the batch advanced by ``run``
    (:func:`_advance_run`, which releases the GIL), over ``numba.get_num_threads()`` Python
    threads (runs handed out one at a time, so early-stopping runs do not unbalance them), or
    one after the other when ``serial``. One compiled kernel serves a single run and a batch
    (a ``prange`` kernel would emit the run kernel's machine code a second time: 5 s of
    compile), and a run's numbers do not depend on the thread that ran it."""

    def advance(S, WX, P, traj, plant_p, sched_t, sched_m, noise, Ad, Ld, C, ymean, cdir, sdir,
                lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every, logs,
                status, t_end, last_good, metrics, win0, win1, angle_limit, n_aux, sat_index,
                work):
        def one(b):
            if status[b] == 0:
                run(b, S, WX, P, traj, plant_p, sched_t, sched_m, noise, Ad, Ld, C, ymean, cdir,
                    sdir, lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every,
                    logs, status, t_end, last_good, metrics, win0, win1, angle_limit, n_aux,
                    sat_index, work)

        B = S.shape[0]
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


_ADVANCE = {False: _batch_advance(_advance_run), True: _batch_advance(_advance_run, True)}


_FIRST_CHUNK = 64  # steps of a group's first chunk
_CHUNK_WALL = 0.2  # target wall time of one chunk [s]


def _law_failed(ctrl, exc, t: float) -> ValueError:
    """A user's law that raised during the batch, as one line naming the controller."""
    from .controllers.interface import ControllerError

    why = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), "")
    return ControllerError(f"controller {getattr(ctrl, 'label', type(ctrl).__name__)!r}: the law "
                           f"raised {type(exc).__name__}"
                           + (f" ({why[:160]})" if why else "")
                           + f" during the run (in the chunk from t = {t:g} s); a law must "
                             "return finite outputs and not raise")


def _kernels_for(law, serial=False, level: Level | None = None, cable: bool = False):
    """(advance, closed_loop_rhs) compiled for controller kernel ``law``; ``serial``: the runs
    one after the other on this thread; ``level``: a plant level of :mod:`quadload.plant`
    (its own right-hand side), ``None`` for the paper's; ``cable``: the taut/slack cable
    (:mod:`quadload.plant.slack`) around the level."""
    if level is not None or cable:
        return _level_kernels(law, serial, level or _PAPER_LEVEL, cable)
    if law is builtin_law:
        return _ADVANCE[bool(serial)], closed_loop_rhs
    key = (law, serial)
    if key not in _REBOUND:
        rhs = _rebind(_rhs, LAW=law)
        rk4 = _rebind(rk4_step, _rhs=rhs)
        run = _rebind(_advance_run, nogil=True, rk4_step=rk4)
        _REBOUND[key] = (_batch_advance(run, serial), _rebind(closed_loop_rhs, _rhs=rhs))
    return _REBOUND[key]


def _level_kernels(law, serial, level: Level, cable: bool = False):
    """:func:`_kernels_for` on plant level ``level`` (compiled once per process)."""
    key = (law, serial, level.name, cable)
    if key not in _REBOUND:
        # on the built-in law the bindings are fixed by the level's name: cached on disk
        tag = (f"{level.name}{'_ts' if cable else ''}_builtin" if law is builtin_law
               else None)
        rhs, wrap = _cabled(_rebind(level.rhs, cache_as=tag, LAW=law), level, cable, tag)
        rk4 = _rebind(rk4_step, cache_as=tag, _rhs=rhs)
        step = wrap(_rebind(_rk4_synced, cache_as=tag, rk4_step=rk4, SYNC=level.sync))
        run = _rebind(_advance_run, nogil=True, cache_as=tag, rk4_step=step)
        _REBOUND[key] = (_batch_advance(run, serial),
                         _rebind(closed_loop_rhs, cache_as=tag, _rhs=rhs))
    return _REBOUND[key]


def _cabled(rhs, level: Level | None, cable: bool, tag):
    """``(rhs, wrap_step)`` with the taut/slack cable around the level (``cable``;
    :func:`quadload.plant.slack.bind_cable_kernels`), else ``rhs`` and no wrapping."""
    if not cable:
        return rhs, lambda step: step
    return bind_cable_kernels(lambda fn, **kw: _rebind(fn, cache_as=tag, **kw), rhs,
                              0 if level is None else level.states.size)


def _sampled_kernels(law, serial, level: Level | None, cable: bool = False):
    """:func:`_kernels_for` of a sampled run (:mod:`quadload.plant.sampling`): the level's
    right-hand side on the held law, the RK4 step inside the sample step running ``law``."""
    key = (law, serial, "sampled", None if level is None else level.name, cable)
    if key not in _REBOUND:
        name = ("paper" if level is None else level.name) + ("_ts" if cable else "")
        tag = f"{name}_sampled_builtin" if law is builtin_law else None
        held = _rebind(held_law, inline=True, cache_as=tag, REAL_LAW=law)
        rhs = _rebind(_rhs if level is None else level.rhs, cache_as=tag, LAW=held)
        rhs, wrap = _cabled(rhs, level, cable, tag)
        rk4 = wrap(_rebind(rk4_step, cache_as=tag, _rhs=rhs))
        step = _rebind(sample_step, cache_as=tag, rk4_step=rk4, REAL_LAW=law,
                       SYNC=no_sync if level is None else level.sync, HELIX=helix_reference)
        run = _rebind(_advance_run, nogil=True, cache_as=tag, rk4_step=step)
        _REBOUND[key] = (_batch_advance(run, serial), _rebind(closed_loop_rhs, cache_as=tag,
                                                              _rhs=rhs))
    return _REBOUND[key]


def rhs_for(controller: Controller, plant: PlantParams | None = None):
    """``closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)`` compiled for
    ``controller``'s kernel (the built-ins' is cached, a user's compiled on first use), on the
    plant level of ``plant`` (default the paper's; on another level ``s`` ends with the level's
    states and ``plant_p`` is the level's ``pack``, :mod:`quadload.plant`)."""
    return _kernels_for(controller.kernel, level=None if plant is None else level_of(plant))[1]


@dataclass
class SimResult:
    """Outcome of :func:`simulate`: decimated series, window metrics, and how each run ended.

    Attributes
    ----------
    t : ndarray (n_log,)
        Log times [s].
    logs : ndarray (batch, n_log, width)
        Logged channels (see ``layout``); NaN after a run stopped, and for a diagnostic the
        run's controller does not declare.
    status : ndarray of int (batch,)
        Codes of ``STATUS``: 1 finished, 2 non-finite state, 3 angle limit.
    t_end : ndarray (batch,)
        Time each run ended [s] (the divergence time for a diverged run).
    last_state : ndarray (batch, 16 + controller states)
        Last finite state of each run (NaN-padded where controllers have fewer states).
    metrics : ndarray (batch, N_METRICS)
        Accumulated per-step metrics (see ``METRICS``).
    labels : list of str
        Controller name of each run.
    seeds : list of int
    window : (float, float)
        Window of the ``max_abs_error``/RMS metrics [s].
    layout : dict
        Channel name -> slice of a log row (``LOG`` for the paper's controllers).
    """

    t: np.ndarray
    logs: np.ndarray
    status: np.ndarray
    t_end: np.ndarray
    last_state: np.ndarray
    metrics: np.ndarray
    labels: list
    seeds: list
    dt: float
    window: tuple
    wall_time_s: float = 0.0
    meta: dict = field(default_factory=dict)
    layout: dict = field(default_factory=lambda: dict(LOG))

    @property
    def batch(self) -> int:
        return self.logs.shape[0]

    def series(self, name: str) -> np.ndarray:
        """Named channel, shape (batch, n_log, width). ``tension`` and ``payload_position``
        are logged channels with the taut/slack cable; with the rigid cable they are derived
        from the logs (:func:`quadload.plant.cable.cable_series`)."""
        if name in _DERIVED and name not in self.layout:
            return self._derived(name)
        if name not in self.layout:
            raise KeyError(f"unknown series {name!r}; known: {sorted(self.layout)}")
        return self.logs[:, :, self.layout[name]]

    def _derived(self, name: str) -> np.ndarray:
        plant = PlantParams(**self.meta["plant"]) if "plant" in self.meta else PlantParams()
        out = []
        for run in range(self.batch):
            c = cable_series(self, plant, run)
            out.append(c.tension[:, None] if name == "tension" else c.payload_position)
        return np.stack(out)

    def metric(self, name: str) -> np.ndarray:
        return self.metrics[:, METRICS[name]]

    def rms_error(self) -> np.ndarray:
        """RMS of the x, y, z, psi errors over the window, (batch, 4)."""
        n = np.maximum(self.metric("n_window"), 1.0)
        return np.sqrt(self.metric("sum_sq_error") / n)

    def reason(self, i: int) -> str:
        code = int(self.status[i])
        r = STATUS[code]
        return r if code == 1 else f"{r} at t = {self.t_end[i]:.4f} s"

    def valid_rows(self, i: int) -> int:
        return int(np.sum(self.t <= self.t_end[i] + 1e-12))

    def to_npz(self, path) -> None:
        """Write every series, metric and status to ``path`` (atomically)."""
        arrays = {name: self.series(name) for name in (*self.layout, *_DERIVED)}
        arrays.update(t=self.t, status=self.status, t_end=self.t_end,
                      last_state=self.last_state, metrics=self.metrics,
                      labels=np.array(self.labels), seeds=np.array(self.seeds),
                      window=np.array(self.window), dt=np.array(self.dt))
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)

    def column_names(self) -> list:
        names = []
        comps = {"q": ["x", "y", "z", "alpha", "beta", "phi", "theta", "psi"]}
        comps["qd"] = [c + "_dot" for c in comps["q"]]
        for name, sl in self.layout.items():
            w = sl.stop - sl.start
            sub = comps.get(name, [str(i) for i in range(w)])
            names += [f"{name}.{c}" if w > 1 else name for c in sub]
        return names

    def to_csv(self, path, run: int = 0) -> None:
        """Write run ``run``'s series, one row per log time, with a header (atomically)."""
        rows = self.valid_rows(run)
        data = np.column_stack([self.t[:rows], self.logs[run, :rows]])
        header = ",".join(["t"] + self.column_names())
        with atomic_path(path, suffix=".csv") as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.10g")


#: Channels every result has: logged with the taut/slack cable, derived with the rigid one.
_DERIVED = ("tension", "payload_position")


def _union_layout(ctrls, n_level: int = 0, n_cable: int = 0) -> dict:
    """One log layout for a batch of controllers: every channel any of them declares (a
    diagnostic declared by two controllers must have one width)."""
    if len(ctrls) == 1:
        return log_layout(ctrls[0].diagnostics, ctrls[0].n_states, n_level, n_cable)
    diag = {}
    for c in ctrls:
        for name, w in c.diagnostics.items():
            if diag.setdefault(name, w) != w:
                raise ControllerError(f"controllers in one batch declare diagnostic {name!r} "
                                      f"with widths {diag[name]} and {w}; the interface expects "
                                      "one width per name")
    return log_layout(diag, max(c.n_states for c in ctrls), n_level, n_cable)


def _as_list(x, n):
    if isinstance(x, (list, tuple)):
        if len(x) not in (1, n):
            raise ValueError(f"a per-run list has {len(x)} entries; the batch has {n}")
        return list(x) * (n if len(x) == 1 else 1)
    return [x] * n


_LEVEL_WARNED = set()


def _paper_initial(plant, q0, qd0, m_l0):
    return np.zeros(0)


#: The paper level as a :class:`~quadload.plant.Level` (the cable's kernels wrap its step).
_PAPER_LEVEL = Level("paper", Layout([]), _rhs, no_sync, pack_plant, _paper_initial)


def _payload_velocities(payload_velocity, cable: bool, B: int) -> list:
    """Each run's initial payload velocity relative to the quadrotor (``None``: on the cable at
    rest relative to the swing), checked."""
    if payload_velocity is None:
        return [None] * B
    if not cable:
        raise ValueError(f"payload_velocity={np.asarray(payload_velocity).tolist()!r} needs "
                         "plant.cable='taut_slack' (a rigid cable holds no velocity along it)")
    v = np.asarray(payload_velocity, dtype=float)
    if v.shape not in ((3,), (B, 3)) or not np.all(np.isfinite(v)):
        raise ValueError(f"payload_velocity={v.tolist()!r} is not valid; valid: 3 finite "
                         f"numbers [m/s] (or one row of 3 per run, {B} runs)")
    return [row for row in np.broadcast_to(v, (B, 3))]


def _check_level(plant: PlantParams, dt: float, engine: str) -> Level | None:
    """The plant level of ``plant`` (``None``: the paper's), its step-size rule checked; the
    lane engine runs the paper level only (another level falls back to the scalar path, said
    once per level and process)."""
    level = level_of(plant)
    if level is None:
        return None
    check_step(plant, dt)
    if engine == "lanes" and level.name not in _LEVEL_WARNED:
        _LEVEL_WARNED.add(level.name)
        warnings.warn(f"plant level {level.name!r} runs on the scalar path, not in lanes: the "
                      "lane engine has the paper level only", RuntimeWarning, stacklevel=3)
    return level


def _check_sampled_engine(plan, engine: str) -> None:
    """Sampled or noisy runs take the scalar path: said once per process under lanes."""
    if plan is not None and engine == "lanes" and "sampled" not in _LEVEL_WARNED:
        _LEVEL_WARNED.add("sampled")
        warnings.warn("sampled control and sensor noise run on the scalar path, not in lanes",
                      RuntimeWarning, stacklevel=3)


def _with_sampling_tail(P, plan, sensors, n_aux: int, seeds) -> np.ndarray:
    """The group's packed rows ``P`` with each run's sampler tail
    (:func:`quadload.plant.sampling.sampling_tail`) appended, its start recorded."""
    tails = np.stack([sampling_tail(plan, sensors, n_aux, sd) for sd in seeds])
    tails[:, -4] = P.shape[1]
    return np.ascontiguousarray(np.concatenate([P, tails], axis=1))


def simulate(controllers, *, plant: PlantParams | None = None, wind: WindParams | None = None,
             reference: Helix | None = None, t_final: float = 40.0, dt: float = 1e-3,
             seeds=0, mass_schedule=None, q0=None, qd0=None, xc0=None, log_every: int = 10,
             window=(10.0, 40.0), angle_limit: float = math.pi / 2, chunk_steps: int = 4000,
             labels=None, progress=None, thrust_model: str = "commanded",
             engine: str = "scalar", lanes: int = 8, control: ControlParams | None = None,
             sensors: SensorParams | None = None, payload_velocity=None) -> SimResult:
    """Simulate a batch of closed-loop runs.

    Parameters
    ----------
    controllers : Controller or list of Controller
        One per run, or one for all: a built-in (:func:`quadload.controllers.make_controller`),
        a user's numba controller or a python-control system
        (:func:`quadload.controllers.as_controller` accepts a ``control.NonlinearIOSystem``).
    plant : PlantParams, optional
        True plant (its ``m_l`` is the payload when ``mass_schedule`` is None); its ``level``
        selects the plant level (:mod:`quadload.plant`): ``"paper"`` (default), ``"rigid"``
        or ``"rotors"`` (``thrust_model`` then does not apply: the thrust is along body z);
        its ``cable`` the cable model, ``"rigid"`` (default) or ``"taut_slack"``
        (:mod:`quadload.plant.slack`; logs ``cable_states``).
    wind : WindParams or None
        Dryden wind; ``None`` for no wind.
    reference : Helix, optional
        Reference trajectory; default the paper's helix.
    t_final, dt : float
        Horizon and step [s].
    seeds : int or list of int
        Wind seed of each run.
    mass_schedule : MassSchedule or list, optional
        Payload mass over time per run.
    q0, qd0 : array (8,) or (batch, 8), optional
        Initial state; default zero (the paper's).
    xc0 : array (n_states,) or (batch, n_states), optional
        Initial controller state; default each controller's ``initial_state``.
    log_every : int
        Log every ``log_every`` steps.
    window : (float, float)
        Window of the error metrics [s].
    angle_limit : float
        |alpha|, |beta|, |phi|, |theta| at which a run counts as diverged [rad].
    chunk_steps : int
        Steps per compiled call (memory of the noise buffer; no effect on results).
    labels : list of str, optional
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` after each chunk.
    thrust_model : {"commanded", "body"}
        ``"commanded"`` (default): the commanded U drives the translation directly, the literal
        reading of Eq. (6) (and, by its numbers, what the paper simulated); the attitude loop
        then does not feed back into the translation. ``"body"`` (physical): the rotors' thrust
        ``|U| R(eta) e3`` drives the translation, so attitude errors matter.
    engine : {"scalar", "lanes"}
        ``"scalar"`` (default; the stored numbers are this path's): one run per thread at a
        time. ``"lanes"``: blocks of ``lanes`` runs of one controller as structure of arrays
        (:mod:`quadload.lanes`), agreeing with the scalar path to about 1e-12; a controller
        whose law cannot be mapped onto lanes runs on the scalar path (with one warning), and
        so does a plant level other than ``"paper"`` (one warning per level) and the
        taut/slack cable.
    lanes : int
        Runs per lane block (``engine="lanes"``), >= 1.
    control : ControlParams, optional
        Sampled control (rate, delay; :mod:`quadload.plant.sampling`); default continuous.
    sensors : SensorParams, optional
        Sensor noise on what the controller reads (seeded by each run's seed); default none.
        Sampled or noisy runs take the scalar path.
    payload_velocity : array (3,) or (batch, 3), optional
        Initial velocity of the payload relative to the quadrotor [m/s] (a toss): the cable
        starts slack at length ``l``; only with ``plant.cable = "taut_slack"``.

    Returns
    -------
    SimResult

    Examples
    --------
    >>> from quadload.controllers import make_controller
    >>> r = simulate(make_controller("designed"), t_final=0.1)  # doctest: +SKIP
    >>> r.status[0]  # doctest: +SKIP
    1
    """
    plant = plant or PlantParams()
    reference = reference or Helix()
    t_final = check_positive("t_final", t_final)
    dt = check_positive("dt", dt)
    if dt > t_final:
        raise ValueError(f"dt={dt!r} is out of range; valid range: (0, t_final={t_final}]")
    if int(log_every) != log_every or log_every < 1:
        raise ValueError(f"log_every={log_every!r} is out of range; valid range: integers >= 1")
    angle_limit = check_positive("angle_limit", angle_limit)
    if angle_limit > math.pi / 2:
        raise ValueError(f"angle_limit={angle_limit!r} is out of range; valid range: (0, pi/2]")
    if len(window) != 2 or not window[0] <= window[1]:
        raise ValueError(f"window={window!r} must be (t0, t1) with t0 <= t1")
    if engine not in ENGINES:
        raise ValueError(f"engine={engine!r} is not valid; valid values: {list(ENGINES)}")
    if isinstance(lanes, bool) or int(lanes) != lanes or lanes < 1:
        raise ValueError(f"lanes={lanes!r} is out of range; valid range: integers >= 1")
    ctrl_list = controllers if isinstance(controllers, (list, tuple)) else [controllers]
    seed_list = list(seeds) if isinstance(seeds, (list, tuple, np.ndarray)) else [seeds]
    sched_list = (mass_schedule if isinstance(mass_schedule, (list, tuple)) else
                  [mass_schedule])
    B = max(len(ctrl_list), len(seed_list), len(sched_list))
    ctrl_list = _as_list(list(ctrl_list), B)
    seed_list = [int(s) for s in _as_list(seed_list, B)]
    sched_list = [s if s is not None else MassSchedule(times=(0.0,), masses=(plant.m_l,))
                  for s in _as_list(list(sched_list), B)]
    from .controllers import as_controller

    ctrl_list = [as_controller(c) for c in ctrl_list]
    if not t_final / dt <= 2.0 ** 53:  # also inf: no exact step count
        raise ValueError(f"t_final={t_final!r} s is more than 2^53 steps of dt={dt!r} s; valid "
                         f"range: (0, {2.0 ** 53 * dt:.3g}] s")
    n_total = int(round(t_final / dt))
    log_every = int(log_every)
    if thrust_model not in THRUST_MODELS:
        raise ValueError(f"thrust_model={thrust_model!r} is not valid; valid values: "
                         f"{list(THRUST_MODELS)}")

    q0a = np.broadcast_to(np.zeros(8) if q0 is None else np.asarray(q0, float), (B, 8))
    qd0a = np.broadcast_to(np.zeros(8) if qd0 is None else np.asarray(qd0, float), (B, 8))
    # every distinct user controller is checked once, before anything runs
    checked = set()
    for b, c in enumerate(ctrl_list):
        if c.kernel is not builtin_law and id(c) not in checked:
            c.check(plant, reference, q0a[b], qd0a[b])
            checked.add(id(c))
    XC = [np.asarray(c.initial_state(q0a[b], qd0a[b], plant, sched_list[b].masses[0]), float)
          for b, c in enumerate(ctrl_list)]
    if xc0 is not None:
        xa = np.asarray(xc0, float)
        for b, c in enumerate(ctrl_list):
            row = xa if xa.ndim == 1 else xa[b]
            if row.shape != (c.n_states,):
                raise ValueError(f"xc0 has {row.shape[-1]} values per run; controller "
                                 f"{c.label!r} has {c.n_states} states")
            XC[b] = row.copy()
    traj = np.tile(reference.pack(), (B, 1))
    level, plan = _check_level(plant, dt, engine), plan_sampling(control, sensors, dt, n_total)
    _check_sampled_engine(plan, engine)
    cable = plant.cable == "taut_slack"
    pvel = _payload_velocities(payload_velocity, cable, B)
    n_own = 0 if level is None else level.states.size
    n_cable = N_CABLE if cable else 0
    n_level = n_own + n_cable
    plant_p = np.tile((pack_plant if level is None else level.pack)(
        plant, THRUST_MODELS[thrust_model]), (B, 1))
    n_sched = max(len(s.times) for s in sched_list)
    sched_t = np.full((B, n_sched), np.inf)
    sched_m = np.zeros((B, n_sched))
    for b, s in enumerate(sched_list):
        sched_t[b, :len(s.times)] = s.times
        sched_m[b, :len(s.masses)] = s.masses
        sched_m[b, len(s.masses):] = s.masses[-1]

    if wind is not None and wind.w20 > 0:
        dw = discretise(wind, dt)
        streams = [WindStream(dw, s) for s in seed_list]
        WX = np.stack([st.x for st in streams])
        Ad, Ld, C, ymean = dw.Ad, dw.Ld, dw.C, dw.y_mean
        direction = wind.direction
        lam = (np.asarray(wind.drag_xi), np.asarray(wind.drag_eta), np.asarray(wind.drag_sigma))
        signed = wind.drag_form == "signed"
    else:
        streams = None
        WX = np.zeros((B, 1))
        Ad = Ld = np.zeros((1, 1))
        C = np.zeros((GUST_LAYOUT.size, 1))
        ymean = np.zeros(GUST_LAYOUT.size)
        if wind is not None:
            ymean[GUST_LAYOUT.at.V_x] = wind.mean_wind
        direction = 0.0 if wind is None else wind.direction
        lam = ((np.asarray(wind.drag_xi), np.asarray(wind.drag_eta),
                np.asarray(wind.drag_sigma)) if wind is not None
               else (np.zeros(3), np.zeros(3), np.zeros(2)))
        signed = wind is None or wind.drag_form == "signed"

    # runs that share a controller kernel and layout advance together in one compiled batch
    groups = {}
    for b, c in enumerate(ctrl_list):
        key = (id(c.kernel), c.n_states, tuple(c.outputs.fields))
        groups.setdefault(key, []).append(b)
    n_log = n_total // log_every + 1
    layout = _union_layout([ctrl_list[idx[0]] for idx in groups.values()], n_own, n_cable)
    width = max(sl.stop for sl in layout.values())
    n_max = N_PLANT_STATES + max(c.n_states for c in ctrl_list) + n_level
    status = np.zeros(B, dtype=np.int64)
    t_end = np.full(B, np.nan)
    last_good = np.full((B, n_max), np.nan)
    metrics = np.zeros((B, N_METRICS))
    single = len(groups) == 1
    logs = np.full((B, n_log, width), np.nan) if not single else None
    chunk = max(1, int(chunk_steps))
    nx = WX.shape[1]
    t0 = _time.perf_counter()
    for idx in groups.values():
        c0 = ctrl_list[idx[0]]
        idx_a = np.asarray(idx)
        n_run = N_PLANT_STATES + c0.n_states + n_level
        Pg = [np.asarray(ctrl_list[b].pack(plant), float) for b in idx]
        P = np.zeros((len(idx), max(p.size for p in Pg)))
        for j, p in enumerate(Pg):
            P[j, :p.size] = p
        if plan is not None:  # the sampler's state after the law's parameters
            P = _with_sampling_tail(P, plan, sensors, c0.outputs.size,
                                    [seed_list[b] for b in idx])
        S = np.zeros((len(idx), n_run))
        for j, b in enumerate(idx):
            S[j, :N_PLANT_STATES] = np.concatenate([q0a[b], qd0a[b]])
            S[j, N_PLANT_STATES:N_PLANT_STATES + c0.n_states] = XC[b]
            if level is not None:
                S[j, n_run - n_own:] = level.initial(plant, q0a[b], qd0a[b],
                                                     sched_list[b].masses[0])
            if cable:
                S[j, n_run - n_level:n_run - n_own] = cable_initial(plant, q0a[b], qd0a[b],
                                                                    pvel[b])
        glay = log_layout(c0.diagnostics, c0.n_states, n_own, n_cable)
        gw = max(sl.stop for sl in glay.values())
        gstatus = np.zeros(len(idx), dtype=np.int64)
        gt_end = np.full(len(idx), np.nan)
        glast = np.zeros((len(idx), n_run))
        gmetrics = np.zeros((len(idx), N_METRICS))
        sat = c0.outputs["saturated"].start if "saturated" in c0.outputs else -1
        # a batch runs over threads (a user's kernel is compiled on first use); python-control
        # systems always serially
        serial = getattr(c0, "serial", False)
        advance = (_kernels_for(c0.kernel, serial=serial, level=level, cable=cable)
                   if plan is None else _sampled_kernels(c0.kernel, serial, level, cable))[0]
        gWX = np.ascontiguousarray(WX[idx_a])
        scalar = engine == "scalar" or level is not None or plan is not None or cable
        k0, glogs = (0, None) if scalar else _lanes.simulate_group(
            c0, int(lanes), S, gWX, P, traj[idx_a], plant_p[idx_a], sched_t[idx_a],
            sched_m[idx_a], None if streams is None else [streams[b] for b in idx],
            (Ad, Ld, C, ymean, math.cos(direction), math.sin(direction), lam[0], lam[1],
             lam[2], signed), n_total, dt, log_every, (n_log, gw), gstatus, gt_end, glast,
            gmetrics, window, angle_limit, c0.outputs.size, sat, chunk, progress)
        if glogs is None:  # the scalar path fills the logs
            glogs = np.full((len(idx), n_log, gw), np.nan)
        work = (np.zeros((len(idx), work_size(n_run, c0.outputs.size, nx)))
                if k0 <= n_total else None)  # the scalar path's scratch rows
        cur = min(chunk, _FIRST_CHUNK)  # a short first chunk measures the law's speed
        while k0 <= n_total and np.any(gstatus == 0):
            steps = min(cur, n_total - k0 + 1)
            if streams is not None:
                noise = np.empty((len(idx), steps, nx))
                draw_noise([(streams[b], noise[j]) for j, b in enumerate(idx)],
                           1 if not HAVE_NUMBA else numba.get_num_threads())
            else:
                noise = np.zeros((len(idx), steps, nx))
            t_call = _time.perf_counter()
            try:
                advance(S, gWX, P, traj[idx_a], plant_p[idx_a], sched_t[idx_a], sched_m[idx_a],
                        noise, Ad, Ld, C, ymean, math.cos(direction), math.sin(direction),
                        lam[0], lam[1], lam[2], signed, k0, steps, n_total, dt, log_every, glogs,
                        gstatus, gt_end, glast, gmetrics, float(window[0]), float(window[1]),
                        angle_limit, c0.outputs.size, sat, work)
            except Exception as exc:  # noqa: BLE001 - a user's law raising mid-run
                if c0.kernel is builtin_law:
                    raise
                raise _law_failed(c0, exc, k0 * dt) from None
            # chunks short enough (about _CHUNK_WALL s) that Ctrl-C and SIGTERM, handled between
            # them, are answered quickly even with a slow law; the numbers do not depend on the
            # chunking (the noise streams are drawn in order)
            el = _time.perf_counter() - t_call
            cur = max(1, min(chunk, int(steps * _CHUNK_WALL / max(el, 1e-9))))
            k0 += steps
            if progress is not None:
                progress(min(k0, n_total), n_total)
        status[idx_a] = gstatus
        t_end[idx_a] = gt_end
        last_good[idx_a, :n_run] = glast
        metrics[idx_a] = gmetrics
        if single:
            logs = glogs
        else:
            for name, sl in glay.items():
                dst = layout[name]
                logs[idx_a, :, dst.start:dst.start + (sl.stop - sl.start)] = glogs[:, :, sl]
    wall = _time.perf_counter() - t0
    t = np.arange(n_log) * (dt * log_every)
    return SimResult(t=t, logs=logs, status=status, t_end=t_end, last_state=last_good,
                     metrics=metrics, dt=dt, window=(float(window[0]), float(window[1])),
                     labels=list(labels) if labels is not None else
                     [c.label for c in ctrl_list], layout=layout,
                     seeds=seed_list, wall_time_s=wall,
                     meta={"t_final": t_final, "n_steps": n_total, "log_every": log_every,
                           "thrust_model": thrust_model, "plant_level": plant.level,
                           "cable": plant.cable, "plant": plant.to_dict(),
                           "control": (control or ControlParams()).to_dict(),
                           "sensors": (sensors or SensorParams()).to_dict()})
