"""Sampled control with delay, and sensor noise, on any plant level.

Continuous control (the default) evaluates the law at every RK4 stage on the true state. With
``[control] rate_hz`` (or a ``delay_s``, or ``[sensors]`` noise) the law instead runs at the
sample instants ``t_j = j / rate_hz`` only:

* it reads the measured state: the true ``q, q_dot`` plus the run's sensor bias (drawn once)
  and white noise (drawn per sample), seeded by the run's seed (its own stream, independent of
  the wind's), :class:`SensorParams`;
* its outputs (thrust, torque, diagnostics) are held until the next sample (zero-order hold)
  and reach the plant ``delay_s`` later (a multiple of the step ``dt``; before the first
  output is due, the first one is applied);
* its own states (observers, mass law, command filter) are integrated over each sample
  interval on that sample's measurement, by the simulator's RK4 at its step ``dt`` (a digital
  controller with a fine inner integrator); the once-per-sample forward-Euler update
  ``xc += T dxc/dt`` is not used: with it the paper's law diverges at 100-200 Hz (its mass
  law's transient at t = 0 is too fast for T = 5-10 ms).

Noise with no rate set samples at every step (``rate_hz = 1 / dt``).

Implementation: the law a sampled run's right-hand side calls is :func:`held_law` (the law on
the held measurement for its states' rates, the held outputs for the plant), and
:func:`sample_step` (bound around the RK4 step) takes the sample and runs the law once for its
outputs. The held outputs, the measurement, the delay line, the bias and the noise table live
in the tail of the run's packed controller row ``P`` (:func:`sampling_tail`), after the law's
own parameters, which it reads as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics import N_PLANT_STATES
from ..params import _Validated, check_positive

__all__ = ["ControlParams", "SensorParams", "SamplingPlan", "plan_sampling", "sampling_tail",
           "held_law", "SENSOR_GROUPS"]

#: Sensor channel groups and their slots in ``[q, q_dot]``.
SENSOR_GROUPS = (("position", (0, 3)), ("swing", (3, 5)), ("attitude", (5, 8)),
                 ("velocity", (8, 11)), ("swing_rate", (11, 13)), ("attitude_rate", (13, 16)))
_HEADER = 4  # last entries of a sampled P row: tail start, steps per sample, delay steps, rows
_SENSOR_STREAM = 0x5E45  # the sensor draws' stream, mixed with the run's seed


@dataclass(frozen=True)
class ControlParams(_Validated):
    """How the controller is run (``[control]``).

    Parameters
    ----------
    rate_hz : float or None
        Sample rate of the law [Hz]; ``None`` (default): continuous. ``1 / (rate_hz dt)`` must
        be a whole number of steps.
    delay_s : float
        Delay from a sample to its output reaching the plant [s], a multiple of ``dt``.
        Default 0.
    """

    rate_hz: float | None = None
    delay_s: float = 0.0

    def __post_init__(self):
        if self.rate_hz is not None:
            object.__setattr__(self, "rate_hz", check_positive("rate_hz", self.rate_hz))
        object.__setattr__(self, "delay_s", check_positive("delay_s", self.delay_s,
                                                           allow_zero=True))

    @property
    def continuous(self) -> bool:
        """Whether the law runs continuously on the true state (no rate, no delay)."""
        return self.rate_hz is None and self.delay_s == 0.0


@dataclass(frozen=True)
class SensorParams(_Validated):
    """Sensor noise on what the controller reads (``[sensors]``): white noise (standard
    deviation per sample) and a bias (standard deviation of a constant drawn once per run), per
    group, in SI units (m, m/s, rad, rad/s). All 0 (default): noise-free.

    Parameters
    ----------
    position_std, velocity_std, attitude_std, attitude_rate_std, swing_std, swing_rate_std :
        float
        White noise on x, y, z [m]; their rates [m/s]; phi, theta, psi [rad]; their rates
        [rad/s]; alpha, beta [rad]; their rates [rad/s].
    position_bias_std, velocity_bias_std, attitude_bias_std, attitude_rate_bias_std,
    swing_bias_std, swing_rate_bias_std : float
        The biases' standard deviations, same units.
    """

    position_std: float = 0.0
    velocity_std: float = 0.0
    attitude_std: float = 0.0
    attitude_rate_std: float = 0.0
    swing_std: float = 0.0
    swing_rate_std: float = 0.0
    position_bias_std: float = 0.0
    velocity_bias_std: float = 0.0
    attitude_bias_std: float = 0.0
    attitude_rate_bias_std: float = 0.0
    swing_bias_std: float = 0.0
    swing_rate_bias_std: float = 0.0

    def __post_init__(self):
        for name in self.to_dict():
            object.__setattr__(self, name, check_positive(name, getattr(self, name),
                                                          allow_zero=True))

    def vectors(self) -> tuple:
        """(white, bias) standard deviations over the 16 slots of ``[q, q_dot]``."""
        white = np.zeros(N_PLANT_STATES)
        bias = np.zeros(N_PLANT_STATES)
        for name, (a, b) in SENSOR_GROUPS:
            white[a:b] = getattr(self, f"{name}_std")
            bias[a:b] = getattr(self, f"{name}_bias_std")
        return white, bias

    @property
    def active(self) -> bool:
        """Whether any noise or bias is set."""
        return any(v > 0 for v in self.to_dict().values())


@dataclass(frozen=True)
class SamplingPlan:
    """A run's sampling in steps: ``every`` steps per sample, ``delay`` steps of delay, ``rows``
    samples in the run."""

    every: int
    delay: int
    rows: int


def _whole(name, value, seconds, unit, dt):
    """``seconds / dt`` as a whole number of steps, or ``ValueError`` naming ``name=value``."""
    n = seconds / dt
    k = int(round(n))
    if abs(n - k) > 1e-6 * max(1.0, n):
        raise ValueError(f"{name}={value!r} is not valid with dt={dt!r}: it must give a whole "
                         f"number of steps ({unit} = {n:.6g} steps)")
    return k


def plan_sampling(control: ControlParams | None, sensors: SensorParams | None, dt: float,
                  n_total: int) -> SamplingPlan | None:
    """The sampling of a run, or ``None`` for continuous control on the true state.

    Parameters
    ----------
    control : ControlParams or None
        Rate and delay; None for continuous control.
    sensors : SensorParams or None
        Noise; None for none.
    dt : float
        Step [s].
    n_total : int
        Steps of the run.

    Returns
    -------
    SamplingPlan or None

    Raises
    ------
    ValueError
        Naming ``control.rate_hz`` or ``control.delay_s`` when it is not a whole number of
        steps (or the rate exceeds ``1 / dt``).
    """
    control = control or ControlParams()
    noisy = sensors is not None and sensors.active
    if control.continuous and not noisy:
        return None
    every = 1
    if control.rate_hz is not None:
        if control.rate_hz * dt > 1.0 + 1e-12:
            raise ValueError(f"control.rate_hz={control.rate_hz!r} is out of range; valid "
                             f"range: (0, 1/dt = {1.0 / dt:g}]")
        every = max(1, _whole("control.rate_hz", control.rate_hz, 1.0 / control.rate_hz,
                                  "1/rate_hz", dt))
    delay = _whole("control.delay_s", control.delay_s, control.delay_s, "delay_s", dt)
    return SamplingPlan(every=every, delay=delay, rows=n_total // every + 1)


def sampling_tail(plan: SamplingPlan, sensors: SensorParams | None, n_aux: int,
                  seed: int) -> np.ndarray:
    """The tail of a sampled run's ``P`` row: held outputs (``n_aux``), current outputs
    (``n_aux``), bias (16), measurement (16), scratch (16), delay line (``delay * n_aux``), noise
    table (``rows * 16``), then the header (tail start, set by the caller; every; delay; rows).

    Parameters
    ----------
    plan : SamplingPlan
    sensors : SensorParams or None
    n_aux : int
        The law's number of outputs.
    seed : int
        The run's seed (the sensor stream is ``default_rng((seed, 0x5E45))``).

    Returns
    -------
    ndarray
    """
    n_noise = plan.rows * N_PLANT_STATES
    body = np.zeros(2 * n_aux + 3 * N_PLANT_STATES + plan.delay * n_aux + n_noise + _HEADER)
    if sensors is not None and sensors.active:
        white, bias = sensors.vectors()
        rng = np.random.default_rng((int(seed), _SENSOR_STREAM))
        o = 2 * n_aux
        body[o:o + N_PLANT_STATES] = bias * rng.standard_normal(N_PLANT_STATES)
        o2 = o + 3 * N_PLANT_STATES + plan.delay * n_aux
        body[o2:o2 + n_noise] = (rng.standard_normal((plan.rows, N_PLANT_STATES))
                                 * white).reshape(-1)
    body[-3] = plan.every
    body[-2] = plan.delay
    body[-1] = plan.rows
    return body


def held_law(t, s, ref, P, ds, aux):
    """The law of a sampled run's right-hand side (compiled only rebound, ``REAL_LAW`` the
    controller's): the controller's law on the held measurement gives its states' rates, the
    held outputs drive the plant.

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state: the plant's 16 entries (``STATE`` offsets), then the controller's own
        states.
    ref : ndarray
        Reference at ``t`` (``REF`` offsets).
    P : ndarray
        The controller's packed parameters, the plant model appended.
    ds : ndarray
        State rates, written at the controller's own states.
    aux : ndarray
        Outputs, written: thrust U [N] (3), torque tau [N m] (3), then the declared diagnostics.
    """
    n_p = P.shape[0]
    o = int(P[n_p - 4])
    n_aux = aux.shape[0]
    o_meas = o + 2 * n_aux + N_PLANT_STATES
    o_save = o_meas + N_PLANT_STATES
    for i in range(N_PLANT_STATES):
        P[o_save + i] = s[i]
        s[i] = P[o_meas + i]
    REAL_LAW(t, s, ref, P, ds, aux)  # noqa: F821 (bound)
    for i in range(N_PLANT_STATES):
        s[i] = P[o_save + i]
    for i in range(n_aux):
        aux[i] = P[o + i]


def sample_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w):
    """The RK4 step of a sampled run: at a sample instant the measurement is taken and the law
    ``REAL_LAW`` runs once on it for the outputs, the delay line moves, then
    ``rk4_step`` (bound to the held law) and the level's ``SYNC``. Compiled only rebound; the
    scratch (:class:`quadload.engine.args.Scratch` ``w``) ``tmp``, ``kk``, ``aux_tmp``,
    ``ref_tmp`` are free before the step."""
    aux = w.aux
    ref_tmp = w.ref_tmp
    aux_tmp = w.aux_tmp
    kk = w.kk
    tmp = w.tmp
    n_p = P.shape[0]
    o = int(P[n_p - 4])
    every = int(P[n_p - 3])
    delay = int(P[n_p - 2])
    n_aux = aux.shape[0]
    k = int(round(t / dt))
    o_cur = o + n_aux
    o_bias = o_cur + n_aux
    o_meas = o_bias + N_PLANT_STATES
    o_ring = o_meas + 2 * N_PLANT_STATES
    o_noise = o_ring + delay * n_aux
    if k % every == 0:
        j = k // every
        for i in range(s.shape[0]):
            tmp[i] = s[i]
        for i in range(N_PLANT_STATES):
            tmp[i] += P[o_bias + i] + P[o_noise + j * N_PLANT_STATES + i]
            P[o_meas + i] = tmp[i]
        HELIX(t, traj, ref_tmp)  # noqa: F821 (bound)
        REAL_LAW(t, tmp, ref_tmp, P, kk, aux_tmp)  # noqa: F821 (bound)
        for i in range(n_aux):
            P[o_cur + i] = aux_tmp[i]
    if delay == 0:
        for i in range(n_aux):
            P[o + i] = P[o_cur + i]
    else:
        slot = o_ring + (k % delay) * n_aux
        if k == 0:
            for d in range(delay):
                for i in range(n_aux):
                    P[o_ring + d * n_aux + i] = P[o_cur + i]
        for i in range(n_aux):
            P[o + i] = P[slot + i]
            P[slot + i] = P[o_cur + i]
    rk4_step(t, s, dt, n_stages, m_l, fw, P, traj, plant_p, w)  # noqa: F821 (bound)
    SYNC(tmp)  # noqa: F821 (bound)
