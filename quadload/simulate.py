"""Fixed-step simulation of plant + controller + observers + wind, vectorised over a batch of runs.

Design (for speed from the start): the closed loop (plant, controller states, command filter) is
one ODE integrated by classical RK4 inside a numba-compiled kernel that loops over the runs of a
batch in parallel (``prange``) and over time steps. The wind filters advance by their exact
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
from dataclasses import dataclass, field

import numpy as np

from ._jit import kernel, prange
from .controllers import AUX, N_AUX, N_CTRL_STATES, ControllerConfig, control_law
from .dynamics import attitude_accel, plant_accel
from .io import atomic_path
from .params import PlantParams, WindParams, check_positive
from .trajectory import REF_SIZE, Helix, MassSchedule, helix_reference
from .wind import WindStream, discretise, drag_force, wind_step

__all__ = ["simulate", "SimResult", "LOG", "METRICS", "STATUS", "STATE_SIZE"]

STATE_SIZE = 16 + N_CTRL_STATES
THRUST_MODELS = {"body": 0, "commanded": 1}

LOG = {"q": slice(0, 8), "qd": slice(8, 16)}
for _name, _sl in AUX.items():
    LOG[_name] = slice(16 + _sl.start, 16 + _sl.stop)
_o = 16 + N_AUX
LOG["m_l"] = slice(_o, _o + 1)
LOG["wind_force"] = slice(_o + 1, _o + 9)
LOG["gust"] = slice(_o + 9, _o + 15)  # inertial V_x, V_y, V_z [m/s], p, q, r [rad/s]
LOG["reference"] = slice(_o + 15, _o + 15 + REF_SIZE)
LOG["xc"] = slice(_o + 15 + REF_SIZE, _o + 15 + REF_SIZE + N_CTRL_STATES)  # controller state
LOG_WIDTH = _o + 15 + REF_SIZE + N_CTRL_STATES

METRICS = {
    "max_abs_error": slice(0, 4),  # x, y, z, psi over the window
    "sum_sq_error": slice(4, 8),
    "n_window": slice(8, 9),
    "max_swing": slice(9, 11),  # alpha, beta over the window
    "max_abs_error_all": slice(11, 15),
    "max_swing_all": slice(15, 17),
    "saturated_steps": slice(17, 19),  # thrust, tilt
    "sum_sq_thrust": slice(19, 20),
    "max_thrust": slice(20, 21),
    "sum_sq_torque": slice(21, 22),
    "max_torque": slice(22, 23),
}
N_METRICS = 23

STATUS = {0: "running", 1: "finished", 2: "diverged: non-finite state",
          3: "diverged: angle limit reached"}


@kernel
def applied_thrust(ux, uy, uz, phi, theta, psi):
    """Thrust the rotors produce: ``T R(phi, theta, psi) e3`` with ``T = |U|`` (paper Section 2.1).

    The controller commands the inertial vector U; the vehicle can only point its thrust along
    its body z axis, so the attitude error reaches the translational dynamics through here.
    """
    T = np.sqrt(ux * ux + uy * uy + uz * uz)
    cph = np.cos(phi)
    sph = np.sin(phi)
    cth = np.cos(theta)
    sth = np.sin(theta)
    cps = np.cos(psi)
    sps = np.sin(psi)
    return (T * (cph * sth * cps + sph * sps), T * (cph * sth * sps - sph * cps), T * cph * cth)


@kernel
def closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """Right-hand side of the closed loop: ``ds = f(t, s)`` with wind force ``fw`` held.

    ``s = [q(8), qd(8), xc(11)]``; ``plant_p = [m_q, l, g, I_x, I_y, I_z, thrust_model]`` is the
    true plant (the controller's model sits in ``P``); thrust_model 0 is "body", 1 "commanded".
    """
    helix_reference(t, traj, ref)
    control_law(s, ref, P, ds, aux)
    if plant_p[6] > 0.5:  # "commanded": U drives xi directly, as Eq. (6) reads
        ux, uy, uz = aux[0], aux[1], aux[2]
    else:  # "body": the thrust points along the body z axis
        ux, uy, uz = applied_thrust(aux[0], aux[1], aux[2], s[5], s[6], s[7])
    xdd, ydd, zdd, add, bdd = plant_accel(s[3], s[4], s[11], s[12], ux, uy, uz,
                                          fw[0], fw[1], fw[2], fw[3], fw[4],
                                          plant_p[0], m_l, plant_p[1], plant_p[2])
    pdd, tdd, sdd = attitude_accel(s[13], s[14], s[15], aux[3] + fw[5], aux[4] + fw[6],
                                   aux[5] + fw[7], plant_p[3], plant_p[4], plant_p[5])
    for i in range(8):
        ds[i] = s[8 + i]
    ds[8] = xdd
    ds[9] = ydd
    ds[10] = zdd
    ds[11] = add
    ds[12] = bdd
    ds[13] = pdd
    ds[14] = tdd
    ds[15] = sdd


@kernel
def rk4_step(t, s, dt, m_l, fw, P, traj, plant_p, ref, k1, k2, k3, k4, tmp, aux, aux_tmp):
    """One classical RK4 step in place; ``k1``/``aux`` hold the stage-1 evaluation afterwards."""
    n = s.shape[0]
    closed_loop_rhs(t, s, m_l, fw, P, traj, plant_p, ref, k1, aux)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * dt * k1[i]
    closed_loop_rhs(t + 0.5 * dt, tmp, m_l, fw, P, traj, plant_p, ref, k2, aux_tmp)
    for i in range(n):
        tmp[i] = s[i] + 0.5 * dt * k2[i]
    closed_loop_rhs(t + 0.5 * dt, tmp, m_l, fw, P, traj, plant_p, ref, k3, aux_tmp)
    for i in range(n):
        tmp[i] = s[i] + dt * k3[i]
    closed_loop_rhs(t + dt, tmp, m_l, fw, P, traj, plant_p, ref, k4, aux_tmp)
    for i in range(n):
        tmp[i] = s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@kernel
def _log_row(row, s, aux, m_l, fw, gust, ref):
    for i in range(16):
        row[i] = s[i]
    for i in range(aux.shape[0]):
        row[16 + i] = aux[i]
    o = 16 + aux.shape[0]
    row[o] = m_l
    for i in range(8):
        row[o + 1 + i] = fw[i]
    for i in range(6):
        row[o + 9 + i] = gust[i]
    for i in range(ref.shape[0]):
        row[o + 15 + i] = ref[i]
    o2 = o + 15 + ref.shape[0]
    for i in range(s.shape[0] - 16):
        row[o2 + i] = s[16 + i]


@kernel(parallel=True)
def _advance(S, WX, P, traj, plant_p, sched_t, sched_m, noise, Ad, Ld, C, ymean, cdir, sdir,
             lam_xi, lam_eta, lam_sig, signed, k0, nsteps, n_total, dt, log_every, logs,
             status, t_end, last_good, metrics, win0, win1, angle_limit):
    """Advance every unfinished run by up to ``nsteps`` steps from step ``k0``."""
    B = S.shape[0]
    n = S.shape[1]
    nx = WX.shape[1]
    for b in prange(B):
        if status[b] != 0:
            continue
        s = S[b]
        x = WX[b]
        ref = np.empty(REF_SIZE)
        k1 = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        tmp = np.empty(n)
        aux = np.empty(N_AUX)
        aux_tmp = np.empty(N_AUX)
        fw = np.zeros(8)
        gust = np.zeros(6)
        xn = np.empty(nx)
        m = metrics[b]
        Pb = P[b]
        tb = traj[b]
        pb = plant_p[b]
        nb = noise[b]
        for k in range(k0, min(k0 + nsteps, n_total + 1)):
            t = k * dt
            m_l = sched_m[b, 0]
            for j in range(1, sched_t.shape[1]):
                if t >= sched_t[b, j]:
                    m_l = sched_m[b, j]
            for i in range(6):
                acc = ymean[i]
                for j in range(nx):
                    acc += C[i, j] * x[j]
                gust[i] = acc
            u = gust[0]
            v = gust[1]
            gust[0] = cdir * u - sdir * v
            gust[1] = sdir * u + cdir * v
            f = drag_force(gust[0], gust[1], gust[2], gust[3], gust[4], gust[5],
                           lam_xi, lam_eta, lam_sig, signed)
            for i in range(8):
                fw[i] = f[i]
            if k == n_total:  # final state: log it and stop
                closed_loop_rhs(t, s, m_l, fw, Pb, tb, pb, ref, k1, aux)
                if k % log_every == 0:
                    _log_row(logs[b, k // log_every], s, aux, m_l, fw, gust, ref)
                status[b] = 1
                t_end[b] = t
                for i in range(n):
                    last_good[b, i] = s[i]
                break
            rk4_step(t, s, dt, m_l, fw, Pb, tb, pb, ref, k1, k2, k3, k4, tmp, aux, aux_tmp)
            # stage-1 quantities are those at time t: log and accumulate them
            if k % log_every == 0:
                helix_reference(t, tb, ref)
                _log_row(logs[b, k // log_every], s, aux, m_l, fw, gust, ref)
            ex = abs(aux[23])
            ey = abs(aux[24])
            ez = abs(aux[25])
            ep = abs(aux[31])
            sw_a = abs(s[3])
            sw_b = abs(s[4])
            m[11] = max(m[11], ex)
            m[12] = max(m[12], ey)
            m[13] = max(m[13], ez)
            m[14] = max(m[14], ep)
            m[15] = max(m[15], sw_a)
            m[16] = max(m[16], sw_b)
            m[17] += aux[18]
            m[18] += aux[19]
            if t >= win0 and t <= win1:
                m[0] = max(m[0], ex)
                m[1] = max(m[1], ey)
                m[2] = max(m[2], ez)
                m[3] = max(m[3], ep)
                m[4] += ex * ex
                m[5] += ey * ey
                m[6] += ez * ez
                m[7] += ep * ep
                m[8] += 1.0
                m[9] = max(m[9], sw_a)
                m[10] = max(m[10], sw_b)
                th2 = aux[0] * aux[0] + aux[1] * aux[1] + aux[2] * aux[2]
                tq2 = aux[3] * aux[3] + aux[4] * aux[4] + aux[5] * aux[5]
                m[19] += th2
                m[20] = max(m[20], np.sqrt(th2))
                m[21] += tq2
                m[22] = max(m[22], np.sqrt(tq2))
            bad = 0
            for i in range(n):
                if not np.isfinite(tmp[i]):
                    bad = 2
            if bad == 0:
                for i in (3, 4, 5, 6):
                    if abs(tmp[i]) >= angle_limit:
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
            wind_step(Ad, Ld, x, nb[k - k0], xn)


@dataclass
class SimResult:
    """Outcome of :func:`simulate`: decimated series, window metrics, and how each run ended.

    Attributes
    ----------
    t : ndarray (n_log,)
        Log times [s].
    logs : ndarray (batch, n_log, LOG_WIDTH)
        Logged channels (see ``LOG``); NaN after a run stopped.
    status : ndarray of int (batch,)
        Codes of ``STATUS``: 1 finished, 2 non-finite state, 3 angle limit.
    t_end : ndarray (batch,)
        Time each run ended [s] (the divergence time for a diverged run).
    last_state : ndarray (batch, STATE_SIZE)
        Last finite state of each run.
    metrics : ndarray (batch, N_METRICS)
        Accumulated per-step metrics (see ``METRICS``).
    labels : list of str
        Controller name of each run.
    seeds : list of int
    window : (float, float)
        Window of the ``max_abs_error``/RMS metrics [s].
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

    @property
    def batch(self) -> int:
        return self.logs.shape[0]

    def series(self, name: str) -> np.ndarray:
        """Named channel, shape (batch, n_log, width)."""
        if name not in LOG:
            raise KeyError(f"unknown series {name!r}; known: {sorted(LOG)}")
        return self.logs[:, :, LOG[name]]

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
        arrays = {name: self.series(name) for name in LOG}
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
        for name, sl in LOG.items():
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


def _as_list(x, n):
    if isinstance(x, (list, tuple)):
        if len(x) not in (1, n):
            raise ValueError(f"a per-run list has {len(x)} entries; the batch has {n}")
        return list(x) * (n if len(x) == 1 else 1)
    return [x] * n


def simulate(controllers, *, plant: PlantParams | None = None, wind: WindParams | None = None,
             reference: Helix | None = None, t_final: float = 40.0, dt: float = 1e-3,
             seeds=0, mass_schedule=None, q0=None, qd0=None, xc0=None, log_every: int = 10,
             window=(10.0, 40.0), angle_limit: float = math.pi / 2, chunk_steps: int = 4000,
             labels=None, progress=None, thrust_model: str = "commanded") -> SimResult:
    """Simulate a batch of closed-loop runs.

    Parameters
    ----------
    controllers : ControllerConfig or list of ControllerConfig
        One per run, or one for all.
    plant : PlantParams, optional
        True plant (its ``m_l`` is the payload when ``mass_schedule`` is None).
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
    xc0 : array (11,) or (batch, 11), optional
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
    ctrl_list = controllers if isinstance(controllers, (list, tuple)) else [controllers]
    seed_list = list(seeds) if isinstance(seeds, (list, tuple, np.ndarray)) else [seeds]
    sched_list = (mass_schedule if isinstance(mass_schedule, (list, tuple)) else
                  [mass_schedule])
    B = max(len(ctrl_list), len(seed_list), len(sched_list))
    ctrl_list = _as_list(list(ctrl_list), B)
    seed_list = [int(s) for s in _as_list(seed_list, B)]
    sched_list = [s if s is not None else MassSchedule(times=(0.0,), masses=(plant.m_l,))
                  for s in _as_list(list(sched_list), B)]
    for c in ctrl_list:
        if not isinstance(c, ControllerConfig):
            raise ValueError(f"controllers must be ControllerConfig objects, got {c!r}")
    n_total = int(round(t_final / dt))
    log_every = int(log_every)

    q0a = np.broadcast_to(np.zeros(8) if q0 is None else np.asarray(q0, float), (B, 8))
    qd0a = np.broadcast_to(np.zeros(8) if qd0 is None else np.asarray(qd0, float), (B, 8))
    S = np.zeros((B, STATE_SIZE))
    S[:, 0:8] = q0a
    S[:, 8:16] = qd0a
    for b, c in enumerate(ctrl_list):
        S[b, 16:] = c.initial_state(q0a[b], qd0a[b], plant, sched_list[b].masses[0])
    if xc0 is not None:
        S[:, 16:] = np.broadcast_to(np.asarray(xc0, float), (B, N_CTRL_STATES))
    P = np.stack([c.pack(plant) for c in ctrl_list])
    traj = np.tile(reference.pack(), (B, 1))
    if thrust_model not in THRUST_MODELS:
        raise ValueError(f"thrust_model={thrust_model!r} is not valid; valid values: "
                         f"{list(THRUST_MODELS)}")
    plant_p = np.tile(np.array([plant.m_q, plant.l, plant.g, *plant.inertia,
                                THRUST_MODELS[thrust_model]]), (B, 1))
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
        C = np.zeros((6, 1))
        ymean = np.zeros(6)
        if wind is not None:
            ymean[0] = wind.mean_wind
        direction = 0.0 if wind is None else wind.direction
        lam = ((np.asarray(wind.drag_xi), np.asarray(wind.drag_eta),
                np.asarray(wind.drag_sigma)) if wind is not None
               else (np.zeros(3), np.zeros(3), np.zeros(2)))
        signed = wind is None or wind.drag_form == "signed"

    n_log = n_total // log_every + 1
    logs = np.full((B, n_log, LOG_WIDTH), np.nan)
    status = np.zeros(B, dtype=np.int64)
    t_end = np.full(B, np.nan)
    last_good = np.zeros((B, STATE_SIZE))
    metrics = np.zeros((B, N_METRICS))
    chunk = max(1, int(chunk_steps))
    nx = WX.shape[1]
    t0 = _time.perf_counter()
    k0 = 0
    while k0 <= n_total and np.any(status == 0):
        steps = min(chunk, n_total - k0 + 1)
        if streams is not None:
            noise = np.empty((B, steps, nx))
            for b, st in enumerate(streams):
                noise[b] = st.noise(steps)
        else:
            noise = np.zeros((B, steps, nx))
        _advance(S, WX, P, traj, plant_p, sched_t, sched_m, noise, Ad, Ld, C, ymean,
                 math.cos(direction), math.sin(direction), lam[0], lam[1], lam[2], signed,
                 k0, steps, n_total, dt, log_every, logs, status, t_end, last_good, metrics,
                 float(window[0]), float(window[1]), angle_limit)
        k0 += steps
        if progress is not None:
            progress(min(k0, n_total), n_total)
    wall = _time.perf_counter() - t0
    t = np.arange(n_log) * (dt * log_every)
    return SimResult(t=t, logs=logs, status=status, t_end=t_end, last_state=last_good,
                     metrics=metrics, dt=dt, window=(float(window[0]), float(window[1])),
                     labels=list(labels) if labels is not None else
                     [c.law if c.law != "backstepping" else f"{c.observer}/{c.mass_law}"
                      for c in ctrl_list],
                     seeds=seed_list, wall_time_s=wall,
                     meta={"t_final": t_final, "n_steps": n_total, "log_every": log_every,
                           "thrust_model": thrust_model})
