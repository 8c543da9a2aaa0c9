"""Checks made before a run starts: refuse what cannot give an answer.

* **RK4 step size.** Fixed-step RK4 on a linear mode ``x' = lambda x`` is stable only while
  ``z = lambda dt`` lies in the stability region ``|1 + z + z^2/2 + z^3/6 + z^4/24| <= 1``
  (2.785 on the negative real axis, 2 sqrt(2) on the imaginary axis). :func:`loop_modes` lists
  the closed loop's modes from the configuration alone: the command filter
  ``s^2 + 2 zeta wn s + wn^2``, the observers' ``d_hat' = k (d - d_hat)`` (poles ``-k3``,
  ``-k4``), the backstepping error dynamics ``e1'' + (c + k) e1' + (c k + 1) e1 = 0`` (Eq. 10-11,
  18; with the adaptive observer ``d_hat' = -delta e2`` as a third state; SMC adds
  ``kappa/eps`` to ``k`` inside its boundary layer), the mass law's leakage
  ``gamma2 |U_bar + l a|^2`` at the start (Eq. 13; at least ``gamma2 g^2``, its hover value),
  and the payload swing
  ``+- j sqrt(g (m_Q + m_L)/(m_Q l))``. :func:`rk4_step_limit` is the smallest
  ``r(arg lambda)/|lambda|`` over them, ``r`` the stability radius along the mode's direction.
  A step above it is refused with the mode named; the nonlinear loop may need a smaller one.
* **Window.** A metric window that is empty (the horizon ends before it starts) is refused.
* **Memory.** The logged series of a batch need ``batch x (steps/log_every + 1) x LOG_WIDTH``
  doubles; an estimate above the memory available is refused with the option that lowers it.
"""

from __future__ import annotations

import functools
import math
import os

from .engine.layout import LOG
from .io import format_bytes
from .plant import check_step
from .plant.sampling import plan_sampling

__all__ = ["rk4_radius", "loop_modes", "rk4_step_limit", "check_dt", "check_window",
           "available_memory", "check_memory", "simulation_bytes", "check_scenario",
           "format_bytes"]

_RK4_REAL = 2.785293563405282  # stability radius of RK4 on the negative real axis


def _rk4_gain(z: complex) -> float:
    return abs(1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24)


@functools.lru_cache(maxsize=256)
def rk4_radius(angle: float) -> float:
    """Stability radius of classical RK4 along the ray ``z = r exp(i angle)``.

    Parameters
    ----------
    angle : float
        ``arg(lambda)`` in [pi/2, 3 pi/2] (a stable or marginal mode) [rad].

    Returns
    -------
    float
        The largest r with ``|R(r e^{i angle})| <= 1`` on the whole segment from 0.

    Examples
    --------
    >>> round(rk4_radius(math.pi), 4)
    2.7853
    >>> round(rk4_radius(math.pi / 2), 4)
    2.8284
    """
    d = complex(math.cos(angle), math.sin(angle))
    r, step = 0.0, 1e-2
    while r < 10.0 and _rk4_gain((r + step) * d) <= 1 + 1e-12:
        r += step
    lo, hi = r, r + step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _rk4_gain(mid * d) <= 1 + 1e-12 else (lo, mid)
    return lo


def loop_modes(ctrl, plant, reference=None) -> list:
    """``[(description, eigenvalue), ...]`` of the closed loop of ``ctrl`` on ``plant``.

    Parameters
    ----------
    ctrl : Controller
        Its :meth:`~quadload.controllers.Controller.modes` (the modes it adds to the loop).
    plant : PlantParams
    reference : Helix, optional
        The reference; it sets the mass law's leakage rate at the start (default: hover).

    Returns
    -------
    list of (str, complex)
    """
    w = plant.swing_frequency()
    swing = (f"payload swing sqrt(g (m_Q + m_L)/(m_Q l)) = {w:.4g} rad/s (l={plant.l:g} m)",
             complex(0.0, w))
    own = getattr(ctrl, "modes", None)  # the controller's own (Controller.modes)
    return (list(own(plant, reference)) if callable(own) else []) + [swing]


def rk4_step_limit(ctrl, plant, reference=None) -> tuple[float, str]:
    """The largest RK4 step [s] that keeps every mode of :func:`loop_modes` stable, and the
    mode that sets it.

    Parameters
    ----------
    ctrl : Controller
        The controller (its declared modes, or the payload swing only).
    plant : PlantParams
        The true plant.
    reference : Helix, optional
        The reference (default the paper's helix).

    Returns
    -------
    dt_max : float
        The step limit [s].
    mode : str
        The mode that sets it.

    Examples
    --------
    >>> from quadload.controllers import make_controller
    >>> from quadload.params import PlantParams
    >>> dt, mode = rk4_step_limit(make_controller("adoa"), PlantParams())
    >>> round(dt, 4), mode.split(" (")[0]
    (0.0696, 'command filter')
    """
    best, which = math.inf, ""
    for what, lam in modes_sorted(loop_modes(ctrl, plant, reference)):
        lam = complex(lam)
        if abs(lam) == 0 or lam.real > 1e-12 * abs(lam):
            continue  # an unstable or zero mode: no step keeps it bounded, none needed
        lim = rk4_radius(math.atan2(lam.imag, lam.real) % (2 * math.pi)) / abs(lam)
        if lim < best:
            best, which = lim, f"{what}, |lambda| = {abs(lam):.4g} rad/s"
    return best, which


def modes_sorted(modes):
    return sorted(modes, key=lambda m: -abs(complex(m[1])))


def check_dt(dt: float, controllers: dict, plant, reference=None, *, field: str = "dt") -> None:
    """``ValueError`` naming ``dt``, the limit and the mode if ``dt`` exceeds the RK4 limit of
    any controller's loop.

    Parameters
    ----------
    dt : float
        Integration step [s].
    controllers : dict
        ``{name: Controller}`` of the run.
    plant : PlantParams
        The true plant.
    reference : Helix, optional
        The reference (default the paper's helix).
    field : str
        Name of the step in the message.
    """
    for name, ctrl in controllers.items():
        lim, mode = rk4_step_limit(ctrl, plant, reference)
        if dt > lim:
            raise ValueError(f"{field}={float(dt)!r} s is above the RK4 stability limit "
                             f"{lim:.4g} s of the fastest mode of controller {name!r}: {mode}; "
                             f"valid range: (0, {lim:.4g}] s")


def check_window(window, t_final: float, *, field: str = "window",
                 horizon: str = "t_final") -> None:
    """``ValueError`` if the metric window is empty over the horizon ``[0, t_final]``.

    Parameters
    ----------
    window : (float, float)
        ``[t0, t1]`` [s].
    t_final : float
        Horizon [s].
    field, horizon : str
        Names of the window and the horizon in the message.

    Examples
    --------
    >>> try:
    ...     check_window((10.0, 40.0), 5.0, horizon="--t-final")
    ... except ValueError as e:
    ...     print(str(e).split(":")[0])
    --t-final=5.0 s ends before the metric window [10, 40] s starts
    """
    t0, t1 = float(window[0]), float(window[1])
    if not t0 < t1:
        raise ValueError(f"{field}=[{t0!r}, {t1!r}] is empty; valid: [t0, t1] with "
                         "0 <= t0 < t1")
    if t_final <= t0:
        raise ValueError(f"{horizon}={float(t_final)!r} s ends before the metric window "
                         f"[{t0:g}, {t1:g}] s starts: no data to compute the metrics on; "
                         f"valid range: ({t0:g}, inf) s")


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable``), else the physical memory.

    Returns
    -------
    int
        Bytes.
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover
        pass
    try:  # pragma: no cover
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 2**63


def _log_width() -> int:
    """Width of a log row of the paper's controllers (the widest built-in layout)."""
    return max(sl.stop for sl in LOG.values())


def simulation_bytes(batch: int, n_steps: int, log_every: int, chunk_steps: int = 4000,
                     n_wind: int = 16) -> float:
    """Estimated peak bytes of :func:`quadload.simulate.simulate` for a batch: the log
    ``batch x (n_steps // log_every + 1) x LOG_WIDTH`` doubles, twice (the summaries and
    figures take copies of series), plus the noise buffer of one chunk.

    Parameters
    ----------
    batch : int
        Runs.
    n_steps : int
        Steps per run.
    log_every : int
        Steps per log row.
    chunk_steps : int
        Steps per compiled call.
    n_wind : int
        Noise channels per run.

    Returns
    -------
    float
        Bytes.
    """
    n_log = n_steps // max(int(log_every), 1) + 1
    return 8.0 * batch * (2.0 * n_log * _log_width() + min(chunk_steps, n_steps + 1) * n_wind)


def check_memory(needed: float, what: str, lower: str) -> None:
    """``ValueError`` naming the estimate, the memory available and the options that lower it
    (``lower``) if ``needed`` bytes exceed what the machine has.

    Parameters
    ----------
    needed : float
        Estimated bytes.
    what : str
        What needs them, for the message.
    lower : str
        The options that lower the estimate, for the message.
    """
    have = available_memory()
    if needed > have:
        raise ValueError(f"{what} needs about {format_bytes(needed)} of memory, more than the "
                         f"{format_bytes(have)} available; lower it with {lower}")


_MAX_STEPS = 2.0 ** 53  # steps of one run: beyond it a step count is not an exact integer


def check_scenario(sc, *, t_final: float | None = None, runs: int = 1,
                   source: str | None = None) -> None:
    """Every pre-run check of a :class:`~quadload.scenarios.Scenario`: the file's dt, window and
    log_every against its horizon (or the shortened ``t_final``), the RK4 step limit, and the
    memory of ``runs`` seeds of every controller (messages name ``scenario.FIELD``).

    Parameters
    ----------
    sc : Scenario
        The scenario to check.
    t_final : float, optional
        A shortened horizon [s] (default the scenario's).
    runs : int
        Seeds per controller.
    source : str, optional
        The file's name, for the messages.
    """
    src = f"{source or sc.source}: " if (source or sc.source) else ""
    tf = sc.t_final if t_final is None else float(t_final)
    try:
        if sc.dt > sc.t_final:
            raise ValueError(f"scenario.dt={sc.dt!r} s is longer than scenario.t_final="
                             f"{sc.t_final!r} s; valid range: (0, t_final]")
        if t_final is None and sc.window[1] > sc.t_final + 1e-12:
            raise ValueError(f"scenario.window=[{sc.window[0]!r}, {sc.window[1]!r}] ends after "
                             f"scenario.t_final={sc.t_final!r} s; valid: 0 <= t0 < t1 <= t_final")
        if t_final is None:  # a shortened horizon (tests, --quick) clips the window; the CLI
            # refuses one that empties it (check_window with --t-final)
            check_window(sc.window, tf, field="scenario.window", horizon="scenario.t_final")
        check_dt(sc.dt, sc.controllers, sc.plant, sc.reference, field="scenario.dt")
        hz = "t_final" if t_final is not None else "scenario.t_final"
        if not tf / sc.dt <= _MAX_STEPS:  # also inf: no step count, no run
            raise ValueError(f"{hz}={tf!r} s is more than {_MAX_STEPS:.3g} steps of "
                             f"scenario.dt={sc.dt!r} s; valid range: (0, "
                             f"{_MAX_STEPS * sc.dt:.3g}] s")
        check_step(sc.plant, sc.dt, field="scenario.dt")
        plan_sampling(getattr(sc, "control", None), getattr(sc, "sensors", None), sc.dt,
                      int(round(tf / sc.dt)))
        n_steps = int(round(tf / sc.dt))
        if n_steps < 1:  # the horizon, not log_every, is what is wrong
            raise ValueError(f"{hz}={tf!r} s is shorter than one step (scenario.dt="
                             f"{sc.dt!r} s); valid range: [{sc.dt!r}, inf) s")
        if sc.log_every > n_steps:
            raise ValueError(f"scenario.log_every={sc.log_every!r} is more than the "
                             f"{n_steps} steps of {hz}={tf!r} s at dt={sc.dt!r} s; valid: "
                             f"log_every in [1, {n_steps}], or {hz} >= "
                             f"{sc.log_every * sc.dt:g} s")
    except ValueError as exc:
        raise ValueError(f"{src}{exc}") from None
    batch = len(sc.controllers) * int(runs)
    need = simulation_bytes(batch, n_steps, sc.log_every)
    steps = f"{n_steps}" if n_steps < 10**12 else f"{float(n_steps):.3g}"
    check_memory(need, f"{src}the scenario ({batch} run(s) of {steps} steps, logging every "
                       f"{sc.log_every})", "--runs, a larger --log-every (scenario.log_every) "
                                           "or a shorter --t-final")
