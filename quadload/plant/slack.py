"""The taut/slack cable (``[cable] model = "taut_slack"``): a hybrid of the rigid cable and a
free point-mass payload, on any plant level.

States (after the controller's, before the level's own; :data:`CABLE_STATES`): the payload's
world position and velocity, the mode (1 taut, 0 slack), the tension [N] and the time of the
latest transition [s] (-1 before the first; the mode is 2 at t = 0 when taut, until the
first step computes the tension). The controller reads the same slots on every
cable model:

* **taut**: the plant is the rigid cable's (the level's right-hand side, unchanged); the
  payload's position and velocity are outputs, ``xi + l n`` and ``xi_dot + l n_dot`` with
  ``n = [s_b, c_b s_a, -c_b c_a]`` (Eq. 1), written after every step, and the tension is
  ``T = -m_L n . (xi_L'' + g e3)`` (the wind's force on the payload is tangential);
* **slack**: the quadrotor flies free of the cable, ``m_Q xi'' = U_applied + F_xi - m_Q g e3``
  (``U_applied + F_xi`` recovered exactly from the level's rigid-cable rows, so every level's
  thrust model applies), the payload is ballistic, ``m_L xi_L'' = F_L - m_L g e3``, its drag
  ``F_L`` the tangential force whose generalised components are the model's ``F_alpha``,
  ``F_beta`` (:func:`slack_rows`), and the tension is 0. The swing slots are outputs: ``alpha``,
  ``beta`` are the angles of the unit vector ``n = (xi_L - xi) / r`` from the quadrotor to the
  payload in Eq. (1)'s parametrisation (``beta = asin n_x``, ``alpha = atan2(n_y, -n_z)``), their
  rates those of ``n`` (the relative velocity's part normal to ``n`` over ``r``).

Transitions are located within the step (:func:`cable_step`): taut -> slack where the tension
computed on the taut model crosses zero (a rigid cable would have to push), slack -> taut where
the distance ``r`` reaches ``l``. The step fraction of the crossing is found by the Illinois
variant of regula falsi on the RK4 sub-step from the step's start (bracket below
:data:`EVENT_TOL_S` seconds), the transition applied there, and the remainder of the step
integrated in the new mode (one transition per step; a second one waits for the next step,
which checks its start). Re-tautening is an inelastic jerk along ``n``: an impulse
``J = mu (v_L - v_Q) . n`` (``mu = m_Q m_L / (m_Q + m_L)``) sets the relative velocity along the
cable to zero and conserves the total momentum ``m_Q v_Q + m_L v_L`` (every component).

The kernels here are compiled only rebound (:func:`quadload.simulate._level_kernels`):
``LEVEL_RHS`` the level's right-hand side on the controller's law, ``INNER`` the level's step,
``N_AFTER`` the number of the level's own states (after the cable's); see
:func:`bind_cable_kernels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import kernel
from .._layout import Layout
from ..dynamics import PLANT_LAYOUT, STATE_LAYOUT, payload_accel
from ..engine.args import Scratch
from ..params import CABLE_MODELS, _Validated, _vector

__all__ = ["CableTable", "InitialTable", "CABLE_STATES", "N_CABLE", "EVENT_TOL_S", "cable_rhs",
           "cable_step", "cable_initial", "payload_velocities", "jerk_impulse",
           "bind_cable_kernels"]

@dataclass(frozen=True)
class CableTable(_Validated):
    """The ``[cable]`` table of a scenario file: ``model`` sets ``PlantParams.cable``.

    Parameters
    ----------
    model : {"rigid", "taut_slack"}
    """

    model: str = field(default="rigid", metadata={"choices": CABLE_MODELS})

    def __post_init__(self):
        if self.model not in CABLE_MODELS:
            raise ValueError(f"model={self.model!r} is not valid; valid values: "
                             f"{list(CABLE_MODELS)}")


@dataclass(frozen=True)
class InitialTable(_Validated):
    """The ``[initial]`` table of a scenario file.

    Parameters
    ----------
    payload_velocity : tuple of 3 float or None
        The payload's velocity relative to the quadrotor at t = 0 [m/s] (a toss: the cable
        starts slack at length ``l``); needs ``[cable] model = "taut_slack"``. ``None``
        (default): the payload on the cable, at rest relative to the swing.
    """

    payload_velocity: tuple | None = field(default=None, metadata={"length": 3,
                                                                     "toml": "numbers",
                                                                     "finite": True})

    def __post_init__(self):
        if self.payload_velocity is not None:
            object.__setattr__(self, "payload_velocity",
                               _vector("payload_velocity", self.payload_velocity, 3,
                                       positive=False))


#: The taut/slack cable's states, after the controller's and before the level's own.
CABLE_STATES = Layout([("payload_position", 3), ("payload_velocity", 3), ("taut", 1),
                       ("tension", 1), ("event_time", 1)])
N_CABLE = CABLE_STATES.size
#: Width of the bracket on the transition time at which the event search stops [s].
EVENT_TOL_S = 1e-10
_MAX_ITER = 80

_S = STATE_LAYOUT.at
_PL = PLANT_LAYOUT.at
_C = CABLE_STATES.at

N_AFTER = 0  # rebound: the level's own states after the cable's


@kernel(inline=True)
def payload_from_swing(s, o, l):
    """Taut: the payload's position and velocity slots of ``s`` (cable offset ``o``) from the
    quadrotor's and the swing angles and rates."""
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    ad = s[_S.alpha_dot]
    bd = s[_S.beta_dot]
    s[o] = s[_S.x] + l * sb
    s[o + 1] = s[_S.y] + l * cb * sa
    s[o + 2] = s[_S.z] - l * cb * ca
    s[o + 3] = s[_S.x_dot] + l * cb * bd
    s[o + 4] = s[_S.y_dot] + l * (-sb * bd * sa + cb * ca * ad)
    s[o + 5] = s[_S.z_dot] + l * (sb * bd * ca + cb * sa * ad)


@kernel(inline=True)
def swing_from_relative(s, o):
    """Slack: the swing slots of ``s`` from the payload's position and velocity relative to the
    quadrotor (the direction ``n`` of the module docstring and its rate); returns ``r``."""
    dx = s[o] - s[_S.x]
    dy = s[o + 1] - s[_S.y]
    dz = s[o + 2] - s[_S.z]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r > 0.0:
        nx = dx / r
        ny = dy / r
        nz = dz / r
        vx = s[o + 3] - s[_S.x_dot]
        vy = s[o + 4] - s[_S.y_dot]
        vz = s[o + 5] - s[_S.z_dot]
        vr = vx * nx + vy * ny + vz * nz
        ndx = (vx - vr * nx) / r
        ndy = (vy - vr * ny) / r
        ndz = (vz - vr * nz) / r
        beta = math.asin(min(1.0, max(-1.0, nx)))
        alpha = math.atan2(ny, -nz)
        cb = math.cos(beta)
        s[_S.alpha] = alpha
        s[_S.beta] = beta
        s[_S.beta_dot] = ndx / cb
        s[_S.alpha_dot] = (math.cos(alpha) * ndy + math.sin(alpha) * ndz) / cb
    return r


@kernel(inline=True)
def taut_tension(s, ds, m_l, l, g):
    """Tension [N] of the rigid cable at state ``s`` with the level's rows ``ds``:
    ``-m_L n . (xi'' + l a + g e3)`` (:func:`quadload.dynamics.payload_accel`)."""
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    a1, a2, a3 = payload_accel(sa, ca, sb, cb, s[_S.alpha_dot], s[_S.beta_dot],
                               ds[_S.alpha_dot], ds[_S.beta_dot])
    return -m_l * (sb * (ds[_S.x_dot] + l * a1) + cb * sa * (ds[_S.y_dot] + l * a2)
                   - cb * ca * (ds[_S.z_dot] + l * a3 + g))


@kernel(inline=True)
def slack_rows(s, o, m_l, fw, plant_p, ds):
    """Slack: replace the level's rigid-cable translation and swing rows in ``ds`` by the free
    quadrotor's and the ballistic payload's (module docstring)."""
    m_q = plant_p[_PL.m_q]
    l = plant_p[_PL.l]
    g = plant_p[_PL.g]
    m = m_q + m_l
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    a1, a2, a3 = payload_accel(sa, ca, sb, cb, s[_S.alpha_dot], s[_S.beta_dot],
                               ds[_S.alpha_dot], ds[_S.beta_dot])
    # rows 1-3 of Eq. (5): m xi'' + m_L l a = U_applied + F_xi - m g e3
    fx = m * ds[_S.x_dot] + m_l * l * a1
    fy = m * ds[_S.y_dot] + m_l * l * a2
    fz = m * (ds[_S.z_dot] + g) + m_l * l * a3
    ds[_S.x_dot] = fx / m_q
    ds[_S.y_dot] = fy / m_q
    ds[_S.z_dot] = fz / m_q - g
    ds[_S.alpha] = 0.0  # outputs while slack (written from the payload's states)
    ds[_S.beta] = 0.0
    ds[_S.alpha_dot] = 0.0
    ds[_S.beta_dot] = 0.0
    ka = fw[3] / (l * cb * cb)  # F_L = ka dn/dalpha + kb dn/dbeta
    kb = fw[4] / l
    for i in range(3):
        ds[o + i] = s[o + 3 + i]
    ds[o + 3] = (kb * cb) / m_l
    ds[o + 4] = (ka * cb * ca - kb * sb * sa) / m_l
    ds[o + 5] = (ka * cb * sa + kb * sb * ca) / m_l - g
    for i in range(6, N_CABLE):
        ds[o + i] = 0.0


def cable_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """The closed loop's right-hand side with the taut/slack cable (signature of
    :func:`quadload.plant.paper.paper_rhs`): the level's (``LEVEL_RHS``) while taut; while slack the
    swing slots written from the payload first, the rows then replaced (:func:`slack_rows`).
    Compiled only rebound.

    Parameters
    ----------
    t, s, m_l, fw, P, traj, plant_p, ref, ds, aux
        Those of the closed-loop right-hand side (the level's ``rhs``, :mod:`quadload.plant`).
    """
    o = s.shape[0] - N_AFTER - N_CABLE
    taut = s[o + _C.taut] > 0.5
    if not taut:
        swing_from_relative(s, o)
    LEVEL_RHS(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)  # noqa: F821 (bound)
    if taut:
        for i in range(N_CABLE):
            ds[o + i] = 0.0
    else:
        slack_rows(s, o, m_l, fw, plant_p, ds)


@kernel
def jerk_impulse(mq, ml, nx, ny, nz, vqx, vqy, vqz, vlx, vly, vlz):
    """The impulse ``J`` [N s] along ``n`` (from the quadrotor to the payload) of an inelastic
    re-tautening: ``mu n^T (v_L - v_Q)`` (positive at a located re-tautening, where the payload
    moves away), which leaves no relative velocity along ``n``. The quadrotor gains ``J n``, the
    payload ``-J n``.

    Parameters
    ----------
    mq, ml : float
        Masses [kg].
    nx, ny, nz : float
        Unit vector from the quadrotor to the payload.
    vqx, vqy, vqz, vlx, vly, vlz : float
        Velocities of the quadrotor and the payload [m/s].

    Returns
    -------
    float
    """
    vr = (vlx - vqx) * nx + (vly - vqy) * ny + (vlz - vqz) * nz
    return mq * ml / (mq + ml) * vr


@kernel(inline=True)
def go_slack(s, o, l):
    """Taut -> slack at state ``s``: the payload's states from the swing (they are exact)."""
    payload_from_swing(s, o, l)
    s[o + _C.taut] = 0.0
    s[o + _C.tension] = 0.0


@kernel(inline=True)
def go_taut(s, o, m_q, m_l, l):
    """Slack -> taut at state ``s``: the jerk (:func:`jerk_impulse`), then the swing angles of
    the direction and its rates of the tangential relative velocity over ``l``, so that the
    taut model's payload velocity is the payload's after the jerk."""
    dx = s[o] - s[_S.x]
    dy = s[o + 1] - s[_S.y]
    dz = s[o + 2] - s[_S.z]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    nx = dx / r
    ny = dy / r
    nz = dz / r
    J = jerk_impulse(m_q, m_l, nx, ny, nz, s[_S.x_dot], s[_S.y_dot], s[_S.z_dot], s[o + 3],
                     s[o + 4], s[o + 5])
    s[_S.x_dot] += J * nx / m_q
    s[_S.y_dot] += J * ny / m_q
    s[_S.z_dot] += J * nz / m_q
    s[o + 3] -= J * nx / m_l
    s[o + 4] -= J * ny / m_l
    s[o + 5] -= J * nz / m_l
    # on the sphere r = l along n; the swing of n, its rates of the (now tangential) relative
    # velocity over l: the taut model's payload velocity is the payload's after the jerk
    s[o] = s[_S.x] + l * nx
    s[o + 1] = s[_S.y] + l * ny
    s[o + 2] = s[_S.z] + l * nz
    swing_from_relative(s, o)
    s[o + _C.taut] = 1.0


def _tension_now(t, x, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk):
    """The rigid cable's tension at state ``x`` (a right-hand side evaluation into scratch)."""
    RHS(t, x, m_l, fw, P, traj, plant_p, ref_tmp, kk, aux_tmp)  # noqa: F821 (bound)
    return taut_tension(x, kk, m_l, plant_p[_PL.l], plant_p[_PL.g])


def _event_value(taut, t, x, o, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk):
    """The event function at ``x``, rising through 0 at the transition: ``-T`` taut, ``r - l``
    slack."""
    if taut:
        return -_tension_now(t, x, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
    dx = x[o] - x[_S.x]
    dy = x[o + 1] - x[_S.y]
    dz = x[o + 2] - x[_S.z]
    return math.sqrt(dx * dx + dy * dy + dz * dz) - plant_p[_PL.l]


def _finish(taut, t, x, o, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk):
    """The outputs of the state ``x`` at time ``t``: payload states (taut) or swing slots
    (slack), and the tension."""
    if taut:
        x[o + _C.tension] = _tension_now(t, x, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
        payload_from_swing(x, o, plant_p[_PL.l])
    else:
        x[o + _C.tension] = 0.0
        swing_from_relative(x, o)


def cable_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w):
    """The step with the taut/slack cable (signature of
    :func:`quadload.engine.closed_loop.rk4_step`, ``w`` the run's
    :class:`~quadload.engine.args.Scratch`):
    the level's step ``INNER`` from ``s`` into ``tmp``; a transition within it is located, applied
    and the rest of the step integrated (module docstring). Compiled only rebound.

    Parameters
    ----------
    t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w
        Those of the RK4 step it wraps.
    """
    ref_tmp = w.ref_tmp
    aux_tmp = w.aux_tmp
    kk = w.kk
    tmp = w.tmp
    o = s.shape[0] - N_AFTER - N_CABLE
    if n_stages < 4:
        INNER(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w)  # noqa: F821 (bound)
        return
    taut = s[o + _C.taut] > 0.5
    if not taut:  # the swing slots the law reads at the step's start
        swing_from_relative(s, o)
    if s[o + _C.taut] > 1.5:  # the run's first step: the tension at the start
        s[o + _C.tension] = _tension_now(t, s, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
        s[o + _C.taut] = 1.0
    if taut and s[o + _C.tension] < 0.0:  # a transition at the step's start
        go_slack(s, o, plant_p[_PL.l])
        s[o + _C.event_time] = t
        taut = False
    elif not taut:
        h0 = _event_value(False, t, s, o, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
        if h0 > 0.0:
            go_taut(s, o, plant_p[_PL.m_q], m_l, plant_p[_PL.l])
            s[o + _C.event_time] = t
            taut = True
            s[o + _C.tension] = _tension_now(t, s, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp,
                                             kk)
    INNER(t, s, dt, 4, m_l, fw, P, traj, plant_p, w)  # noqa: F821 (bound)
    h1 = _event_value(taut, t + dt, tmp, o, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
    if not h1 > 0.0:  # no transition (a nan state is left to the caller's check)
        if taut:
            tmp[o + _C.tension] = -h1
            payload_from_swing(tmp, o, plant_p[_PL.l])
        else:
            tmp[o + _C.tension] = 0.0
            swing_from_relative(tmp, o)
        return
    h0 = -s[o + _C.tension] if taut else _event_value(False, t, s, o, m_l, fw, P, traj,
                                                      plant_p, ref_tmp, aux_tmp, kk)
    # Illinois regula falsi on the step fraction: h(a) <= 0 < h(b)
    a, ha, b, hb, side = 0.0, min(h0, 0.0), 1.0, h1, 0
    for _ in range(_MAX_ITER):
        if (b - a) * dt <= EVENT_TOL_S:
            break
        f = (a * hb - b * ha) / (hb - ha) if hb != ha else 0.5 * (a + b)
        if not (a < f < b):
            f = 0.5 * (a + b)
        INNER(t, s, f * dt, 4, m_l, fw, P, traj, plant_p, w)  # noqa: F821 (bound)
        hf = _event_value(taut, t + f * dt, tmp, o, m_l, fw, P, traj, plant_p, ref_tmp,
                          aux_tmp, kk)
        if hf > 0.0:
            b, hb = f, hf
            if side == 1:
                ha *= 0.5
            side = 1
        else:
            a, ha = f, hf
            if side == -1:
                hb *= 0.5
            side = -1
    # the transition at the bracket's end b (the first fraction past it), then the remainder
    INNER(t, s, b * dt, 4, m_l, fw, P, traj, plant_p, w)  # noqa: F821 (bound)
    mid = tmp.copy()
    te = t + b * dt
    if taut:
        go_slack(mid, o, plant_p[_PL.l])
    else:
        go_taut(mid, o, plant_p[_PL.m_q], m_l, plant_p[_PL.l])
    mid[o + _C.event_time] = te
    # the remainder's stage-1 evaluation goes to the stage copies: ref and aux keep the step's
    w2 = Scratch(w.ref_tmp, w.aux_tmp, w.ref_tmp, w.aux_tmp, w.kk, w.ksum, w.tmp)
    INNER(te, mid, (1.0 - b) * dt, 4, m_l, fw, P, traj, plant_p, w2)  # noqa: F821 (bound)
    _finish(not taut, t + dt, tmp, o, m_l, fw, P, traj, plant_p, ref_tmp, aux_tmp, kk)
    # ref and aux hold the stage-1 evaluation at (t, s) of the sub-steps from s, as the caller
    # logs them


def bind_cable_kernels(rebind, rhs, n_after: int):
    """The cable's right-hand side around the level's ``rhs`` and a function that wraps a step.

    Parameters
    ----------
    rebind : callable
        ``rebind(fn, **globals)``: ``fn``'s source compiled with those globals bound (the
        simulator's ``_rebind``).
    rhs : kernel
        The level's right-hand side on the controller's law.
    n_after : int
        The level's own states (after the cable's).

    Returns
    -------
    cable_rhs : kernel
    wrap_step : callable
        ``wrap_step(inner)``: :func:`cable_step` around the level's step ``inner``.
    """
    crhs = rebind(cable_rhs, LEVEL_RHS=rhs, N_AFTER=n_after)

    def wrap_step(inner):
        tension = rebind(_tension_now, RHS=crhs)
        event = rebind(_event_value, _tension_now=tension)
        finish = rebind(_finish, _tension_now=tension)
        return rebind(cable_step, INNER=inner, N_AFTER=n_after, _tension_now=tension,
                      _event_value=event, _finish=finish)

    return crhs, wrap_step


def cable_initial(plant, q0, qd0, payload_velocity=None) -> np.ndarray:
    """The cable's states at t = 0: taut, the payload on the cable at rest relative to the swing
    (tension to be computed by the first step), or -- with ``payload_velocity`` (relative to the
    quadrotor, m/s) -- slack at distance ``l`` with that relative velocity (a toss).

    Parameters
    ----------
    plant : PlantParams
    q0, qd0 : array (8,)
    payload_velocity : array (3,) or None

    Returns
    -------
    ndarray (N_CABLE,)
    """
    x = np.zeros(16 + N_CABLE)
    x[:8] = q0
    x[8:16] = qd0
    payload_from_swing.py_func(x, 16, plant.l)
    x[16 + _C.tension] = 0.0
    x[16 + _C.event_time] = -1.0
    x[16 + _C.taut] = 2.0  # taut, its tension computed by the first step
    if payload_velocity is not None:
        x[16 + 3:16 + 6] = np.asarray(qd0[:3], float) + np.asarray(payload_velocity, float)
        x[16 + _C.taut] = 0.0
        x[16 + _C.tension] = 0.0
    return x[16:]


def payload_velocities(payload_velocity, cable: bool, B: int) -> list:
    """Each run's initial payload velocity relative to the quadrotor, checked before any work.

    Parameters
    ----------
    payload_velocity : array (3,) or (B, 3), or None
        The toss [m/s] (``None``: the payload on the cable at rest relative to the swing).
    cable : bool
        Whether the cable is taut/slack (a rigid cable holds no velocity along it).
    B : int
        Runs in the batch.

    Returns
    -------
    list
        One (3,) array or ``None`` per run.

    Raises
    ------
    ValueError
        Naming ``payload_velocity``, its value and what is valid.
    """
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
