"""The closed loop both engines run: right-hand side, RK4 step and its stage combination, log
row, metrics, and the other phases of one step (held payload mass, gust and wind force,
divergence test, the step's end: advance or stop).

Each is written once as a scalar kernel on 1-D arrays; the scalar step loop
(:mod:`quadload.engine.scalar`) calls them, the lane engine (:mod:`quadload.engine.lanes`) runs
the same sources in lanes (:func:`quadload.engine._lanify.lane_block`). The right-hand side is
the plant level's (:mod:`quadload.plant`; the paper's here) with the controller's law ``LAW``
bound into it (:mod:`quadload.engine.binding`).
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..controllers.interface import output_layout
from ..dynamics import N_PLANT_STATES, STATE_LAYOUT
from ..plant.paper import paper_rhs as _rhs
from ..trajectory import REF_LAYOUT, REF_SIZE
from ..wind import GUST_LAYOUT, WIND_FORCE_LAYOUT, drag_force
from .layout import METRICS_LAYOUT

__all__ = ["closed_loop_rhs", "rk4_step", "rk4_advance", "settle", "accumulate_metrics",
           "held_mass", "mass_into", "gust_and_force", "divergence", "divergence_into"]

_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at
_G = GUST_LAYOUT.at
_M = METRICS_LAYOUT.at
_U = output_layout({}).at
_NPS = N_PLANT_STATES
_NF = WIND_FORCE_LAYOUT.size
_NG = GUST_LAYOUT.size


@kernel
def closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """The paper level's right-hand side for the built-in controllers (callable from Python);
    :func:`quadload.engine.scalar.rhs_for` gives the same for any controller.

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state: the plant's 16 entries (``STATE_LAYOUT``), then the controller's.
    m_l : float
        Payload mass [kg], held over the step.
    fw : ndarray
        Generalised wind force (``WIND_FORCE_LAYOUT``) [N, N m], held over the step.
    P : ndarray
        The controller's packed parameters.
    traj : ndarray
        The packed reference (``HELIX_LAYOUT``).
    plant_p : ndarray
        The true plant's packed row (``PLANT_LAYOUT``).
    ref : ndarray
        Reference at ``t`` (``REF_LAYOUT``), written.
    ds : ndarray
        State rates ``f(t, s)``, written.
    aux : ndarray
        The law's outputs, written: thrust U [N] (3), torque tau [N m] (3), diagnostics.
    """
    _rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)


@kernel(inline=True)
def rk4_advance(s, kk, ksum, tmp, st, dt, n):
    """After RK4 stage ``st``'s slope ``kk``: add it to the slope sum, in the order
    ``((k1 + 2 k2) + 2 k3) + k4`` of the textbook formula, and write the state the next stage
    is evaluated at, or after the fourth stage the new state ``s + dt / 6 * (ksum + k4)``
    (the last sum is not stored: nothing reads it).

    The one source of the stage combination: :func:`rk4_step` calls it, the lane engine runs
    it in lanes.

    Parameters
    ----------
    s : ndarray
        The state at the step's start; read only.
    kk : ndarray
        Stage ``st``'s slope.
    ksum : ndarray
        The slope sum, updated (set at ``st = 0``).
    tmp : ndarray
        Written: ``s + dt/2 k1``, ``s + dt/2 k2``, ``s + dt k3``, then the new state.
    st : int
        The stage, 0 to 3.
    dt : float
        Step [s].
    n : int
        Entries of the state.
    """
    if st == 0:
        for i in range(n):
            ksum[i] = kk[i]
            tmp[i] = s[i] + 0.5 * dt * kk[i]
    elif st == 3:
        for i in range(n):
            tmp[i] = s[i] + dt / 6.0 * (ksum[i] + kk[i])
    elif st == 2:
        for i in range(n):
            ksum[i] += 2.0 * kk[i]
            tmp[i] = s[i] + dt * kk[i]
    else:
        for i in range(n):
            ksum[i] += 2.0 * kk[i]
            tmp[i] = s[i] + 0.5 * dt * kk[i]


@kernel
def rk4_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w):
    """Classical RK4 from ``s`` at time ``t``: the new state into ``tmp``.

    The four stages run through one evaluation of :func:`_rhs` in a loop (the law is inlined
    once, not four times: compile time), each followed by :func:`rk4_advance`. ``ref`` and
    ``aux`` get the stage-1 evaluation (time t), ``ksum`` the slope sum. ``n_stages = 1``
    evaluates stage 1 only (the final state, logged but not advanced). ``w`` is the run's
    :class:`~quadload.engine.args.Scratch`.

    Parameters
    ----------
    t : float
        Time at the step's start [s].
    s : ndarray
        Closed-loop state at ``t``; read only.
    dt : float
        Step [s].
    n_stages : int
        4 (a full step) or 1 (stage 1 only).
    m_l : float
        Payload mass [kg], held over the step.
    fw : ndarray
        Generalised wind force (``WIND_FORCE_LAYOUT``) [N, N m], held over the step.
    P : ndarray
        The controller's packed parameters.
    traj : ndarray
        The packed reference (``HELIX_LAYOUT``).
    plant_p : ndarray
        The true plant's packed row (``PLANT_LAYOUT``).
    w : Scratch
        The run's scratch, written: ``w.tmp`` the new state (with ``n_stages = 4``), ``w.ref``
        and ``w.aux`` the stage-1 reference and outputs, ``w.ksum`` the slope sum.
    """
    ref = w.ref
    aux = w.aux
    ref_tmp = w.ref_tmp
    aux_tmp = w.aux_tmp
    kk = w.kk
    ksum = w.ksum
    tmp = w.tmp
    n = s.shape[0]
    for i in range(n):
        tmp[i] = s[i]
    for st in range(n_stages):
        ts = t if st == 0 else (t + dt if st == 3 else t + 0.5 * dt)
        _rhs(ts, tmp, m_l, fw, P, traj, plant_p, ref_tmp, kk, aux_tmp)
        if st == 0:
            for i in range(ref.shape[0]):
                ref[i] = ref_tmp[i]
            for i in range(aux.shape[0]):
                aux[i] = aux_tmp[i]
        if n_stages == 4:
            rk4_advance(s, kk, ksum, tmp, st, dt, n)


@kernel(inline=True)
def _log_row(logs, b, r, s, aux, m_l, fw, gust, ref, alive):
    """Write log row ``logs[b, r]`` of a running run (``alive`` 1.0; indices, not a row view:
    no reference counting), in the layout of :func:`quadload.engine.layout.log_layout`: the
    plant's states, the law's outputs, the payload mass, the wind force, the gust, the
    reference, the controller's states. The lane engine runs this source in lanes."""
    if alive > 0.5:
        for i in range(_NPS):
            logs[b, r, i] = s[i]
        for i in range(aux.shape[0]):
            logs[b, r, _NPS + i] = aux[i]
        o = _NPS + aux.shape[0]
        logs[b, r, o] = m_l
        for i in range(fw.shape[0]):
            logs[b, r, o + 1 + i] = fw[i]
        o2 = o + 1 + fw.shape[0]
        for i in range(gust.shape[0]):
            logs[b, r, o2 + i] = gust[i]
        o3 = o2 + gust.shape[0]
        for i in range(ref.shape[0]):
            logs[b, r, o3 + i] = ref[i]
        o4 = o3 + ref.shape[0]
        for i in range(s.shape[0] - _NPS):
            logs[b, r, o4 + i] = s[_NPS + i]


@kernel(inline=True)
def settle(status, t_end, last, s, tmp, b, code, t_stop, n):
    """The end of a step for run ``b``, unless it has stopped: with ``code`` 0 its new state
    ``tmp`` becomes ``s``; else it stops with status ``code`` at ``t_stop``, its last finite
    state ``s`` recorded (``code`` 1 at the horizon, 2 or 3 from :func:`divergence`). The lane
    engine runs this source in lanes (a stopped lane keeps its state: it is frozen); the state
    is taken by a select, so the lanes' copies have no branch in the common case.

    Parameters
    ----------
    status : ndarray of int
        The runs' status (0 running), ``status[b]`` set when the run stops.
    t_end : ndarray
        The runs' end times [s], ``t_end[b]`` set when it stops.
    last : ndarray (runs, n)
        The runs' last finite states, row ``b`` set when it stops.
    s : ndarray
        The run's state at the step's start.
    tmp : ndarray
        The state at the step's end.
    b : int
        The run.
    code : int
        0 (go on), 1 (the horizon), 2 or 3 (diverged).
    t_stop : float
        The time it stops at [s].
    n : int
        Entries of the state.
    """
    go = status[b] == 0 and code == 0
    for i in range(n):
        s[i] = tmp[i] if go else s[i]
    if status[b] == 0 and code != 0:
        t_end[b] = t_stop
        for i in range(n):
            last[b, i] = s[i]
        status[b] = int(code)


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
    (:func:`quadload.engine._lanify.lane_block`).

    Parameters
    ----------
    m : ndarray
        The run's metrics (``METRICS_LAYOUT``), updated in place.
    s : ndarray
        Stage-1 closed-loop state (``STATE_LAYOUT`` first).
    ref : ndarray
        Stage-1 reference (``REF_LAYOUT``).
    aux : ndarray
        Stage-1 controller outputs: thrust U [N] (3), torque tau [N m] (3), diagnostics.
    alive : float
        1.0 for a running run (lane), 0.0 for a stopped one.
    in_win : float
        1.0 when the step's time is inside the metrics window, else 0.0.
    sat_index : int
        Offset in ``aux`` of the law's two ``saturated`` diagnostics; -1 when it has none.
    """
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


@kernel(inline=True)
def _work_offsets(n, n_aux):
    """Named offsets into a run's scratch row: ref, ref_tmp, kk, ksum, tmp, aux, aux_tmp, fw,
    gust, xn (:func:`quadload.engine.scalar.work_size`)."""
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


@kernel(inline=True)
def held_mass(t, sched_t, sched_m, n_sched):
    """The payload mass at time ``t`` of a schedule (``n_sched`` times ``sched_t``, inf-padded;
    masses ``sched_m``), held over the step.

    Parameters
    ----------
    t : float
        Time [s].
    sched_t : ndarray
        The schedule's switching times [s], ascending, inf-padded (``sched_t[0]`` unused).
    sched_m : ndarray
        The payload mass from each switching time on [kg].
    n_sched : int
        Entries of the schedule.

    Returns
    -------
    float
        The payload mass [kg]: ``sched_m[j]`` of the last ``j >= 1`` with
        ``t >= sched_t[j]``, else ``sched_m[0]``.
    """
    m_l = sched_m[0]
    for j in range(1, n_sched):
        if t >= sched_t[j]:
            m_l = sched_m[j]
    return m_l


@kernel(inline=True)
def mass_into(t, sched_t, sched_m, n_sched, ml):
    """:func:`held_mass` into ``ml[0]`` (the source of the lane engine's mass phase).

    Parameters
    ----------
    t, sched_t, sched_m, n_sched
        As :func:`held_mass`.
    ml : ndarray
        Written: ``ml[0]`` the payload mass [kg].
    """
    ml[0] = held_mass(t, sched_t, sched_m, n_sched)


@kernel(inline=True)
def gust_and_force(x, C, ymean, cdir, sdir, lam_xi, lam_eta, lam_sig, signed, gust, fw):
    """The gust of the wind filters' state ``x`` (``ymean + C x``, turned from the wind frame
    by the mean-wind direction) into ``gust`` and its drag force (Eq. 9) into ``fw``, held over
    the step (the wind's fields of :class:`~quadload.engine.args.WindArgs`). Sizes come from
    ``C`` and the layouts, not from the arrays it writes (the lane form's arrays are flat).

    Parameters
    ----------
    x : ndarray
        The wind filters' state.
    C : ndarray
        Output matrix of the filters, ``(GUST_LAYOUT.size, len(x))``.
    ymean : ndarray
        Mean gust (``GUST_LAYOUT``) [m/s, rad/s].
    cdir, sdir : float
        Cosine and sine of the mean-wind direction.
    lam_xi, lam_eta, lam_sig : ndarray
        Drag coefficients of the translation (3), attitude (3) and swing (2), Eq. (9).
    signed : bool
        The signed (default) form of Eq. (9), else the literal one
        (:func:`quadload.wind.drag_force`).
    gust : ndarray
        Written: the inertial gust (``GUST_LAYOUT``) [m/s, rad/s].
    fw : ndarray
        Written: the generalised wind force (``WIND_FORCE_LAYOUT``) [N, N m].
    """
    nx = C.shape[1]
    for i in range(_NG):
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
    for i in range(_NF):
        fw[i] = f[i]


@kernel(inline=True)
def divergence(tmp, n, angle_limit):
    """The status a step's new state ``tmp`` (``n`` entries) ends its run with: 0 (goes on), 2
    (a non-finite entry) or 3 (|alpha|, |beta|, |phi| or |theta| at ``angle_limit`` or over;
    tested after finiteness).

    Parameters
    ----------
    tmp : ndarray
        The new closed-loop state (``STATE_LAYOUT`` first).
    n : int
        Entries of ``tmp`` tested for finiteness.
    angle_limit : float
        Divergence threshold on alpha, beta, phi, theta [rad].

    Returns
    -------
    int
        0, 2 or 3 (``STATUS`` codes; 0: the run goes on).
    """
    bad = 0
    for i in range(n):
        if not np.isfinite(tmp[i]):
            bad = 2
    if bad == 0:
        if (abs(tmp[_S.alpha]) >= angle_limit or abs(tmp[_S.beta]) >= angle_limit
                or abs(tmp[_S.phi]) >= angle_limit or abs(tmp[_S.theta]) >= angle_limit):
            bad = 3
    return bad


@kernel(inline=True)
def divergence_into(tmp, n, angle_limit, bad):
    """:func:`divergence` into ``bad[0]`` (the source of the lane engine's divergence phase).

    Parameters
    ----------
    tmp, n, angle_limit
        As :func:`divergence`.
    bad : ndarray
        Written: ``bad[0]`` the status code (0, 2 or 3).
    """
    bad[0] = divergence(tmp, n, angle_limit)
