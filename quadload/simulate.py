"""Fixed-step simulation of plant + controller + observers + wind, vectorised over a batch of runs.

The public entry point of the engine (:mod:`quadload.engine`). The closed loop (plant,
controller states, command filter) is one ODE integrated by classical RK4 inside a
numba-compiled kernel that loops over the time steps of a run (the scalar engine,
:mod:`quadload.engine.scalar`, runs of a batch handed to threads) or of a block of runs (the
lane engine, :mod:`quadload.engine.lanes`). The wind filters advance by their exact discrete
equivalent once per step and the wind force and payload mass are held over the step
(zero-order hold). Random draws are made in numpy, one ``default_rng(seed)`` per run, in chunks,
so a run's numbers do not depend on the batch it is in, on the chunk size or on the number of
threads. Logging is decimated (``log_every``) and window metrics (maximum and RMS errors, swing,
control effort) are accumulated at every step inside the kernel, so a long batch does not hold
every step in memory.

A run that diverges (non-finite state, or |alpha|, |beta|, |phi| or |theta| reaching
``angle_limit``) stops there: its status, time and last finite state are recorded and its data up
to that point kept.

:func:`simulate` runs in named phases: the options checked (:func:`_checked_options`), the batch
laid out per run (:func:`_batch`), the initial states (:func:`_initial_states`), the wind
(:func:`_wind_of`), then each group of runs sharing a controller kernel advanced
(:func:`_run_group`: the lane engine, else the scalar chunk loop :func:`_run_scalar`) and its
outputs gathered into the batch's (:func:`_gather`).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass

import numpy as np

from ._jit import HAVE_NUMBA, numba
from .controllers import ControllerError, as_controller, builtin_law
from .dynamics import N_PLANT_STATES, applied_thrust  # noqa: F401 (applied_thrust: public name)
from .engine import lanes as _lanes
from .engine.args import Group, Outputs, RunArrays, WindArgs, rules
from .engine.closed_loop import closed_loop_rhs  # noqa: F401 (public name)
from .engine.layout import (  # noqa: F401 (public names)
    GUST_LAYOUT,
    LOG,
    METRICS,
    METRICS_LAYOUT,
    N_METRICS,
    STATE_SIZE,
    STATUS,
    THRUST_MODELS,
    WIND_FORCE_LAYOUT,
    log_layout,
)
from .engine.result import SimResult
from .engine.scalar import kernels_for as _kernels_for  # a module seam the tests replace
from .engine.scalar import rhs_for, work_size  # noqa: F401 (rhs_for: public name)
from .params import PlantParams, WindParams, check_positive
from .plant import Level, check_step, level_of
from .plant.sampling import ControlParams, SensorParams, plan_sampling, sampling_tail
from .plant.slack import CABLE_STATES, cable_initial, payload_velocities
from .trajectory import Helix, MassSchedule
from .wind import WindStream, discretise, draw_noise

__all__ = ["simulate", "SimResult", "LOG", "METRICS", "STATUS", "STATE_SIZE", "log_layout",
           "closed_loop_rhs", "rhs_for"]

ENGINES = ("scalar", "lanes")
_FIRST_CHUNK = 64  # steps of a group's first chunk
_CHUNK_WALL = 0.2  # target wall time of one chunk [s]


def _law_failed(ctrl, exc, t: float) -> ValueError:
    """A user's law that raised during the batch, as one line naming the controller."""
    why = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), "")
    return ControllerError(f"controller {getattr(ctrl, 'label', type(ctrl).__name__)!r}: the law "
                           f"raised {type(exc).__name__}"
                           + (f" ({why[:160]})" if why else "")
                           + f" during the run (in the chunk from t = {t:g} s); a law must "
                             "return finite outputs and not raise")


def _union_layout(ctrls, n_level: int = 0, cable=None) -> dict:
    """One log layout for a batch of controllers: every channel any of them declares (a
    diagnostic declared by two controllers must have one width)."""
    if len(ctrls) == 1:
        return log_layout(ctrls[0].diagnostics, ctrls[0].n_states, n_level, cable)
    diag = {}
    for c in ctrls:
        for name, w in c.diagnostics.items():
            if diag.setdefault(name, w) != w:
                raise ControllerError(f"controllers in one batch declare diagnostic {name!r} "
                                      f"with widths {diag[name]} and {w}; the interface expects "
                                      "one width per name")
    return log_layout(diag, max(c.n_states for c in ctrls), n_level, cable)


def _as_list(x, n):
    if isinstance(x, (list, tuple)):
        if len(x) not in (1, n):
            raise ValueError(f"a per-run list has {len(x)} entries; the batch has {n}")
        return list(x) * (n if len(x) == 1 else 1)
    return [x] * n


#: The fallbacks to the scalar path already said in this process (one warning each).
_LEVEL_WARNED = set()


def _say_scalar_path(engine: str, key: str, message: str) -> None:
    """Under ``engine="lanes"``, warn once per process and ``key`` that a run takes the
    scalar path (``message`` says what and why)."""
    if engine == "lanes" and key not in _LEVEL_WARNED:
        _LEVEL_WARNED.add(key)
        warnings.warn(message, RuntimeWarning, stacklevel=4)


def _check_level(plant: PlantParams, dt: float, engine: str) -> Level:
    """The plant level of ``plant``, its step-size rule checked; the lane engine runs the paper
    level only (another level falls back to the scalar path, said once per level and
    process)."""
    level = level_of(plant)
    if level.name == "paper":
        return level
    check_step(plant, dt)
    _say_scalar_path(engine, level.name, f"plant level {level.name!r} runs on the scalar path, "
                     "not in lanes: the lane engine has the paper level only")
    return level


def _check_lane_fallbacks(plan, engine: str, cable: str) -> None:
    """Sampled or noisy runs and the taut/slack cable take the scalar path: each said once per
    process under lanes."""
    if plan is not None:
        _say_scalar_path(engine, "sampled", "sampled control and sensor noise run on the "
                         "scalar path, not in lanes")
    if cable != "rigid":
        _say_scalar_path(engine, "cable", f"the {cable} cable runs on the scalar path, not in "
                         "lanes: the lane engine has the rigid cable only")


def _with_sampling_tail(P, plan, sensors, n_aux: int, seeds) -> np.ndarray:
    """The group's packed rows ``P`` with each run's sampler tail
    (:func:`quadload.plant.sampling.sampling_tail`) appended, its start recorded."""
    tails = np.stack([sampling_tail(plan, sensors, n_aux, sd) for sd in seeds])
    tails[:, -4] = P.shape[1]
    return np.ascontiguousarray(np.concatenate([P, tails], axis=1))


def _checked_options(t_final, dt, log_every, angle_limit, window, engine, lanes):
    """The scalar options checked (one ``ValueError`` naming the first bad one); returns
    ``(t_final, dt, angle_limit)`` as floats."""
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
    return t_final, dt, angle_limit


def _batch(controllers, seeds, mass_schedule, plant):
    """The per-run lists of a batch: controllers (as :class:`Controller`), seeds, schedules."""
    ctrl_list = controllers if isinstance(controllers, (list, tuple)) else [controllers]
    seed_list = list(seeds) if isinstance(seeds, (list, tuple, np.ndarray)) else [seeds]
    sched_list = (mass_schedule if isinstance(mass_schedule, (list, tuple)) else
                  [mass_schedule])
    B = max(len(ctrl_list), len(seed_list), len(sched_list))
    ctrl_list = _as_list(list(ctrl_list), B)
    seed_list = [int(s) for s in _as_list(seed_list, B)]
    sched_list = [s if s is not None else MassSchedule(times=(0.0,), masses=(plant.m_l,))
                  for s in _as_list(list(sched_list), B)]
    return [as_controller(c) for c in ctrl_list], seed_list, sched_list


def _step_count(t_final, dt, log_every, thrust_model):
    """Steps of the horizon, checked (and ``thrust_model``)."""
    if not t_final / dt <= 2.0 ** 53:  # also inf: no exact step count
        raise ValueError(f"t_final={t_final!r} s is more than 2^53 steps of dt={dt!r} s; valid "
                         f"range: (0, {2.0 ** 53 * dt:.3g}] s")
    if thrust_model not in THRUST_MODELS:
        raise ValueError(f"thrust_model={thrust_model!r} is not valid; valid values: "
                         f"{list(THRUST_MODELS)}")
    return int(round(t_final / dt))


def _initial_states(ctrl_list, plant, reference, sched_list, q0, qd0, xc0):
    """``(q0, qd0, xc)`` per run: the plant's (default zero), each controller's (its
    ``initial_state`` or ``xc0``); every distinct user controller checked once first."""
    B = len(ctrl_list)
    q0a = np.broadcast_to(np.zeros(8) if q0 is None else np.asarray(q0, float), (B, 8))
    qd0a = np.broadcast_to(np.zeros(8) if qd0 is None else np.asarray(qd0, float), (B, 8))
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
    return q0a, qd0a, XC


def _schedules(sched_list):
    """The payload-mass schedules as arrays (times inf-padded, masses held)."""
    B = len(sched_list)
    n_sched = max(len(s.times) for s in sched_list)
    sched_t = np.full((B, n_sched), np.inf)
    sched_m = np.zeros((B, n_sched))
    for b, s in enumerate(sched_list):
        sched_t[b, :len(s.times)] = s.times
        sched_m[b, :len(s.masses)] = s.masses
        sched_m[b, len(s.masses):] = s.masses[-1]
    return sched_t, sched_m


def _wind_of(wind, dt, seed_list):
    """``(streams, WX, WindArgs)``: each run's noise stream and filter state (None and zeros
    without turbulence) and the discrete filter and drag model."""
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
        WX = np.zeros((len(seed_list), 1))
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
    return streams, WX, WindArgs(Ad, Ld, C, ymean, math.cos(direction), math.sin(direction),
                                 lam[0], lam[1], lam[2], signed)


@dataclass
class _Batch:
    """What every group of a batch reads: the per-run lists and arrays, the plant level, the
    sampler, the wind, the rules."""

    ctrl_list: list
    seed_list: list
    sched_list: list
    plant: PlantParams
    q0: np.ndarray
    qd0: np.ndarray
    xc: list
    traj: np.ndarray
    plant_p: np.ndarray
    sched_t: np.ndarray
    sched_m: np.ndarray
    level: Level
    cable: object  # the taut/slack cable's state layout, None for the rigid cable
    pvel: list  # each run's initial payload velocity relative to the quadrotor (or None)
    plan: object
    sensors: SensorParams | None
    streams: list | None
    WX: np.ndarray
    wind: WindArgs
    n_total: int
    dt: float
    log_every: int
    window: tuple
    angle_limit: float
    engine: str
    lanes: int
    chunk: int
    progress: object


def _group_runs(batch: _Batch, idx) -> RunArrays:
    """The run-major arrays of the group of runs ``idx`` (one controller kernel)."""
    ctrl_list, plant, level = batch.ctrl_list, batch.plant, batch.level
    c0 = ctrl_list[idx[0]]
    idx_a = np.asarray(idx)
    n_level = level.states.size
    n_cable = 0 if batch.cable is None else batch.cable.size
    n_run = N_PLANT_STATES + c0.n_states + n_cable + n_level
    Pg = [np.asarray(ctrl_list[b].pack(plant), float) for b in idx]
    P = np.zeros((len(idx), max(p.size for p in Pg)))
    for j, p in enumerate(Pg):
        P[j, :p.size] = p
    if batch.plan is not None:  # the sampler's state after the law's parameters
        P = _with_sampling_tail(P, batch.plan, batch.sensors, c0.outputs.size,
                                [batch.seed_list[b] for b in idx])
    S = np.zeros((len(idx), n_run))
    for j, b in enumerate(idx):
        S[j, :N_PLANT_STATES] = np.concatenate([batch.q0[b], batch.qd0[b]])
        S[j, N_PLANT_STATES:N_PLANT_STATES + c0.n_states] = batch.xc[b]
        S[j, n_run - n_level:] = level.initial(plant, batch.q0[b], batch.qd0[b],
                                               batch.sched_list[b].masses[0])
        if n_cable:  # the cable's states between the controller's and the level's
            S[j, n_run - n_level - n_cable:n_run - n_level] = cable_initial(
                plant, batch.q0[b], batch.qd0[b], batch.pvel[b])
    return RunArrays(S, np.ascontiguousarray(batch.WX[idx_a]), P, batch.traj[idx_a],
                     batch.plant_p[idx_a], batch.sched_t[idx_a], batch.sched_m[idx_a])


def _run_group(batch: _Batch, idx):
    """One group of runs (one controller kernel) advanced to the end: on the lanes when the
    engine, the level and the sampler allow it, else (or after a fallback) on the scalar path.
    Returns ``(Outputs, log layout)`` of the group."""
    c0 = batch.ctrl_list[idx[0]]
    run = _group_runs(batch, idx)
    n_level = batch.level.states.size
    glay = log_layout(c0.diagnostics, c0.n_states, n_level, batch.cable)
    n_log = batch.n_total // batch.log_every + 1
    G, n_run = run.S.shape
    sat = c0.outputs["saturated"].start if "saturated" in c0.outputs else -1
    group = Group(run=run, streams=None if batch.streams is None else
                  [batch.streams[b] for b in idx], wind=batch.wind,
                  rules=rules(batch.n_total, batch.dt, batch.log_every, batch.window,
                              batch.angle_limit, c0.outputs.size, sat),
                  log_shape=(n_log, max(sl.stop for sl in glay.values())), chunk=batch.chunk,
                  progress=batch.progress)
    out = Outputs(logs=None, status=np.zeros(G, dtype=np.int64), t_end=np.full(G, np.nan),
                  last=np.zeros((G, n_run)), metrics=np.zeros((G, N_METRICS)))
    scalar = (batch.engine == "scalar" or batch.level.name != "paper"
              or batch.plan is not None or batch.cable is not None)
    k0, logs = (0, None) if scalar else _lanes.simulate_group(c0, batch.lanes, group, out)
    if logs is None:  # the scalar path fills the logs
        logs = np.full((G,) + group.log_shape, np.nan)
    out = out._replace(logs=logs)
    if k0 <= batch.n_total:
        _run_scalar(c0, group, out, k0, batch)
    return out, glay


def _run_scalar(c0, group: Group, out: Outputs, k0: int, batch: _Batch) -> None:
    """The scalar path's chunk loop over a group from step ``k0``: each chunk's noise drawn,
    then every running run advanced by one compiled call. Chunks are short enough (about
    ``_CHUNK_WALL`` s) that Ctrl-C and SIGTERM, handled between them, are answered quickly even
    with a slow law; the numbers do not depend on the chunking (the noise streams are drawn in
    order)."""
    run, streams, n_total = group.run, group.streams, group.rules.n_total
    # a batch runs over threads (a user's kernel is compiled on first use); python-control
    # systems always serially
    advance = _kernels_for(c0.kernel, serial=getattr(c0, "serial", False), level=batch.level,
                          sampled=batch.plan is not None, cable=batch.cable is not None)[0]
    G, nx = run.WX.shape
    work = np.zeros((G, work_size(run.S.shape[1], c0.outputs.size, nx)))
    cur = min(group.chunk, _FIRST_CHUNK)  # a short first chunk measures the law's speed
    while k0 <= n_total and np.any(out.status == 0):
        steps = min(cur, n_total - k0 + 1)
        if streams is not None:
            noise = np.empty((G, steps, nx))
            draw_noise([(st, noise[j]) for j, st in enumerate(streams)],
                       1 if not HAVE_NUMBA else numba.get_num_threads())
        else:
            noise = np.zeros((G, steps, nx))
        t_call = _time.perf_counter()
        try:
            advance(run, group.wind, noise, k0, steps, group.rules, out, work)
        except Exception as exc:  # noqa: BLE001 - a user's law raising mid-run
            if c0.kernel is builtin_law:
                raise
            raise _law_failed(c0, exc, k0 * group.rules.dt) from None
        el = _time.perf_counter() - t_call
        cur = max(1, min(group.chunk, int(steps * _CHUNK_WALL / max(el, 1e-9))))
        k0 += steps
        if group.progress is not None:
            group.progress(min(k0, n_total), n_total)


def _groups(ctrl_list) -> dict:
    """Runs that share a controller kernel and layout: they advance together in one compiled
    batch (``{key: [run index, ...]}``, in order)."""
    groups = {}
    for b, c in enumerate(ctrl_list):
        groups.setdefault((id(c.kernel), c.n_states, tuple(c.outputs.fields)), []).append(b)
    return groups


def _gather(batch: _Batch, groups: dict):
    """Every group run (:func:`_run_group`) and its outputs gathered into the batch's:
    ``(status, t_end, last_state, metrics, logs, layout)``."""
    B = len(batch.ctrl_list)
    n_level = batch.level.states.size
    n_log = batch.n_total // batch.log_every + 1
    layout = _union_layout([batch.ctrl_list[idx[0]] for idx in groups.values()], n_level,
                           batch.cable)
    width = max(sl.stop for sl in layout.values())
    n_cable = 0 if batch.cable is None else batch.cable.size
    n_max = N_PLANT_STATES + max(c.n_states for c in batch.ctrl_list) + n_level + n_cable
    status = np.zeros(B, dtype=np.int64)
    t_end = np.full(B, np.nan)
    last_good = np.full((B, n_max), np.nan)
    metrics = np.zeros((B, N_METRICS))
    single = len(groups) == 1
    logs = np.full((B, n_log, width), np.nan) if not single else None
    for idx in groups.values():
        idx_a = np.asarray(idx)
        out, glay = _run_group(batch, idx)
        status[idx_a] = out.status
        t_end[idx_a] = out.t_end
        last_good[idx_a, :out.last.shape[1]] = out.last
        metrics[idx_a] = out.metrics
        if single:
            logs = out.logs
        else:
            for name, sl in glay.items():
                dst = layout[name]
                logs[idx_a, :, dst.start:dst.start + (sl.stop - sl.start)] = out.logs[:, :, sl]
    return status, t_end, last_good, metrics, logs, layout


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
        (:mod:`quadload.engine.lanes`), agreeing with the scalar path to about 1e-12; a controller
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
    t_final, dt, angle_limit = _checked_options(t_final, dt, log_every, angle_limit, window,
                                                engine, lanes)
    ctrl_list, seed_list, sched_list = _batch(controllers, seeds, mass_schedule, plant)
    n_total = _step_count(t_final, dt, log_every, thrust_model)
    log_every = int(log_every)
    q0a, qd0a, XC = _initial_states(ctrl_list, plant, reference, sched_list, q0, qd0, xc0)
    B = len(ctrl_list)
    level, plan = _check_level(plant, dt, engine), plan_sampling(control, sensors, dt, n_total)
    _check_lane_fallbacks(plan, engine, plant.cable)
    sched_t, sched_m = _schedules(sched_list)
    streams, WX, wind_args = _wind_of(wind, dt, seed_list)
    batch = _Batch(ctrl_list=ctrl_list, seed_list=seed_list, sched_list=sched_list, plant=plant,
                   q0=q0a, qd0=qd0a, xc=XC, traj=np.tile(reference.pack(), (B, 1)),
                   plant_p=np.tile(level.pack(plant, THRUST_MODELS[thrust_model]), (B, 1)),
                   sched_t=sched_t, sched_m=sched_m, level=level,
                   cable=CABLE_STATES if plant.cable == "taut_slack" else None,
                   pvel=payload_velocities(payload_velocity, plant.cable == "taut_slack", B),
                   plan=plan, sensors=sensors,
                   streams=streams, WX=WX, wind=wind_args, n_total=n_total, dt=dt,
                   log_every=log_every, window=(float(window[0]), float(window[1])),
                   angle_limit=angle_limit, engine=engine, lanes=int(lanes),
                   chunk=max(1, int(chunk_steps)), progress=progress)
    t0 = _time.perf_counter()
    status, t_end, last_good, metrics, logs, layout = _gather(batch, _groups(ctrl_list))
    wall = _time.perf_counter() - t0
    t = np.arange(n_total // log_every + 1) * (dt * log_every)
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
