"""The paper's Scenarios 1-3 as data (TOML), their runs, and their summary metrics.

A scenario file has a ``[scenario]`` table (number, name, description, controllers, t_final, dt,
seed, window, log_every, thrust_model, assumptions) and optional ``[plant]``, ``[wind]``,
``[mass_schedule]``, ``[reference]``, ``[gains]`` tables and ``[controller.NAME]`` tables of
per-controller overrides. Every field is checked before anything runs; an error names the field
and the file. The built-in files are in ``quadload/scenario_data``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .controllers import REGISTRY, ControllerError, scenario_controller
from .params import Gains, PlantParams, WindParams
from .simulate import THRUST_MODELS, SimResult, simulate
from .trajectory import Helix, MassSchedule

__all__ = ["Scenario", "load_scenario", "builtin_scenario", "run_scenario", "ScenarioRun",
           "controller_summary"]

_SCENARIO_KEYS = {"number", "name", "description", "controllers", "t_final", "dt", "seed",
                  "window", "log_every", "thrust_model", "assumptions"}
_TOP_KEYS = {"scenario", "plant", "wind", "mass_schedule", "reference", "gains", "controller"}


@dataclass(frozen=True)
class Scenario:
    """A runnable scenario: plant, wind, payload schedule, reference, controllers, settings."""

    number: int
    name: str
    description: str
    controllers: dict  # name -> ControllerConfig
    plant: PlantParams
    wind: WindParams | None
    mass_schedule: MassSchedule
    reference: Helix
    t_final: float = 40.0
    dt: float = 1e-3
    seed: int = 1
    window: tuple = (10.0, 40.0)
    log_every: int = 10
    thrust_model: str = "commanded"
    assumptions: tuple = ()
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def with_overrides(self, **kw) -> "Scenario":
        from dataclasses import replace
        return replace(self, **kw)


def _err(source, msg):
    return ValueError(f"{source}: {msg}")


def scenario_from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and validate a :class:`Scenario` from the parsed TOML ``data``."""
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise _err(source, f"unknown table(s) {sorted(unknown)}; valid: {sorted(_TOP_KEYS)}")
    sc = data.get("scenario")
    if not isinstance(sc, dict):
        raise _err(source, "missing table [scenario]")
    bad = set(sc) - _SCENARIO_KEYS
    if bad:
        raise _err(source, f"unknown field(s) scenario.{sorted(bad)}; valid: "
                           f"{sorted(_SCENARIO_KEYS)}")
    for req in ("number", "controllers"):
        if req not in sc:
            raise _err(source, f"missing field scenario.{req}")
    names = sc["controllers"]
    if not isinstance(names, list) or not names:
        raise _err(source, f"scenario.controllers={names!r} must be a non-empty list of names")
    ov_tables = data.get("controller", {})
    for n in names:
        # a registered name, "module:object", or a name whose table gives object = "module:object"
        if n not in REGISTRY and ":" not in str(n) and not (
                isinstance(ov_tables, dict) and "object" in ov_tables.get(n, {})):
            raise _err(source, f"scenario.controllers: unknown controller {n!r}; valid names: "
                               f"{sorted(REGISTRY)}, 'module:object', or a name with "
                               f"[controller.{n}] object = 'module:object'")

    def num(key, default, cast=float, lo=None, hi=None, lo_open=True):
        v = sc.get(key, default)
        try:
            v = cast(v)
        except (TypeError, ValueError):
            raise _err(source, f"scenario.{key}={v!r} is not a number") from None
        if isinstance(v, float) and not math.isfinite(v):
            raise _err(source, f"scenario.{key}={v!r} is not finite")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise _err(source, f"scenario.{key}={v!r} is out of range; valid range: "
                               f"{'(' if lo_open else '['}{lo}, {hi if hi else 'inf'})")
        return v

    t_final = num("t_final", 40.0, float, 0.0)
    dt = num("dt", 1e-3, float, 0.0)
    if dt > t_final:
        raise _err(source, f"scenario.dt={dt!r} is out of range; valid range: (0, t_final]")
    seed = num("seed", 1, int, 0, lo_open=False)
    log_every = num("log_every", 10, int, 1, lo_open=False)
    window = sc.get("window", [10.0, 40.0])
    if (not isinstance(window, list) or len(window) != 2
            or not all(isinstance(w, (int, float)) for w in window) or window[0] > window[1]):
        raise _err(source, f"scenario.window={window!r} must be [t0, t1] with t0 <= t1")
    tm = sc.get("thrust_model", "commanded")
    if tm not in THRUST_MODELS:
        raise _err(source, f"scenario.thrust_model={tm!r} is not valid; valid values: "
                           f"{list(THRUST_MODELS)}")

    def table(key, cls):
        t = data.get(key, {})
        if not isinstance(t, dict):
            raise _err(source, f"[{key}] must be a table")
        try:
            return cls.from_dict(t, source=f"{source} [{key}]")
        except ValueError as exc:
            raise ValueError(str(exc)) from None

    plant = table("plant", PlantParams)
    wind = table("wind", WindParams) if "wind" in data else None
    sched = (table("mass_schedule", MassSchedule) if "mass_schedule" in data
             else MassSchedule(times=(0.0,), masses=(plant.m_l,)))
    ref = table("reference", Helix)
    gains = table("gains", Gains)
    overrides = data.get("controller", {})
    if not isinstance(overrides, dict):
        raise _err(source, "[controller] must hold tables [controller.NAME]")
    for n in overrides:
        if n not in names:
            raise _err(source, f"[controller.{n}] names a controller not in scenario.controllers")
    ctrls = {}
    for n in names:
        try:
            ctrls[n] = scenario_controller(n, overrides.get(n, {}), gains, source=source)
        except ControllerError as exc:
            raise ValueError(f"{source}: {exc}") from None
        except (ValueError, TypeError) as exc:
            raise _err(source, f"[controller.{n}]: {exc}") from None
    assumptions = sc.get("assumptions", [])
    if not isinstance(assumptions, list) or not all(isinstance(a, str) for a in assumptions):
        raise _err(source, "scenario.assumptions must be a list of strings")
    return Scenario(number=int(sc["number"]), name=str(sc.get("name", "")),
                    description=str(sc.get("description", "")), controllers=ctrls, plant=plant,
                    wind=wind, mass_schedule=sched, reference=ref, t_final=t_final, dt=dt,
                    seed=seed, window=(float(window[0]), float(window[1])),
                    log_every=log_every, thrust_model=tm, assumptions=tuple(assumptions),
                    source=source, raw=data)


def load_scenario(path) -> Scenario:
    """Load and validate a scenario TOML file; errors name the field and the file."""
    from .io import read_toml

    return scenario_from_dict(read_toml(path, "scenario file"), source=str(Path(path)))


def builtin_scenario(number: int) -> Scenario:
    """The paper's Scenario ``number`` (1, 2 or 3) as shipped in ``scenario_data``."""
    if number not in (1, 2, 3):
        raise ValueError(f"scenario={number!r} is not valid; valid values: [1, 2, 3]")
    res = resources.files("quadload").joinpath("scenario_data", f"scenario{number}.toml")
    return scenario_from_dict(tomllib.loads(res.read_text()), source=f"scenario{number}.toml")


@dataclass
class ScenarioRun:
    """A scenario's batch result: one :class:`SimResult` over controllers x seeds."""

    scenario: Scenario
    result: SimResult
    names: list
    seeds: list
    _summaries: dict = field(default_factory=dict, repr=False, compare=False)

    def summary(self, i: int) -> dict:
        """:func:`controller_summary` of run ``i``, computed once (the result does not change)."""
        if i not in self._summaries:
            self._summaries[i] = controller_summary(self, i)
        return self._summaries[i]

    def index(self, name: str, seed_index: int = 0) -> int:
        return self.names.index(name) * len(self.seeds) + seed_index

    def runs_of(self, name: str) -> list:
        k = self.names.index(name)
        return list(range(k * len(self.seeds), (k + 1) * len(self.seeds)))


def run_scenario(sc: Scenario, *, seeds=None, runs: int = 1, t_final: float | None = None,
                 progress=None, thrust_model: str | None = None) -> ScenarioRun:
    """Run every controller of ``sc`` over ``runs`` wind seeds (``sc.seed``, ``sc.seed + 1``, ...)
    in one batch. ``t_final`` shortens the horizon (tests); the window is clipped to it."""
    if int(runs) != runs or runs < 1:
        raise ValueError(f"runs={runs!r} is out of range; valid range: integers >= 1")
    seeds = list(seeds) if seeds is not None else [sc.seed + i for i in range(int(runs))]
    names = list(sc.controllers)
    tf = sc.t_final if t_final is None else float(t_final)
    win = (min(sc.window[0], tf), min(sc.window[1], tf))
    ctrls = [sc.controllers[n] for n in names for _ in seeds]
    res = simulate(ctrls, plant=sc.plant, wind=sc.wind, reference=sc.reference, t_final=tf,
                   dt=sc.dt, seeds=seeds * len(names), mass_schedule=sc.mass_schedule,
                   log_every=sc.log_every, window=win, labels=[n for n in names for _ in seeds],
                   progress=progress, thrust_model=thrust_model or sc.thrust_model)
    return ScenarioRun(scenario=sc, result=res, names=names, seeds=seeds)


def controller_summary(run: ScenarioRun, i: int) -> dict:
    """Metrics of run ``i`` in SI units (errors in m and rad) as the scenario JSON holds them."""
    r = run.result
    ax = ("x", "y", "z", "psi")
    mx = r.metric("max_abs_error")[i]
    rms = r.rms_error()[i]
    mxa = r.metric("max_abs_error_all")[i]
    sw = r.metric("max_swing")[i]
    swa = r.metric("max_swing_all")[i]
    out = {
        "status": "finished" if r.status[i] == 1 else "diverged",
        "reason": r.reason(i),
        "t_end_s": float(r.t_end[i]),
        "max_abs_error": dict(zip(ax, map(float, mx))),
        "rms_error": dict(zip(ax, map(float, rms))),
        "max_abs_error_whole_run": dict(zip(ax, map(float, mxa))),
        "max_swing_rad": {"alpha": float(sw[0]), "beta": float(sw[1])},
        "max_swing_rad_whole_run": {"alpha": float(swa[0]), "beta": float(swa[1])},
        "saturated_steps": dict(zip(("thrust", "tilt"),
                                    map(int, r.metric("saturated_steps")[i]))),
    }
    n = max(float(r.metric("n_window")[i][0]), 1.0)
    out["effort"] = {"thrust_rms_N": float(np.sqrt(r.metric("sum_sq_thrust")[i][0] / n)),
                     "thrust_peak_N": float(r.metric("max_thrust")[i][0]),
                     "torque_rms_Nm": float(np.sqrt(r.metric("sum_sq_torque")[i][0] / n)),
                     "torque_peak_Nm": float(r.metric("max_torque")[i][0])}
    cfg = run.scenario.controllers[run.result.labels[i]]
    if getattr(cfg, "mass_law", "fixed") != "fixed" and "m_hat" in cfg.diagnostics:
        rows = r.valid_rows(i)
        t = r.t[:rows]
        err = np.abs(r.series("m_l")[i, :rows, 0] - r.series("m_hat")[i, :rows, 0])
        sw_t = run.scenario.mass_schedule.switch_times
        t_after = (sw_t[-1] if sw_t else 0.0) + 2.0
        sel = t >= t_after
        out["mass_estimate_error"] = {
            "final": float(err[-1]) if rows else float("nan"),
            "max_after_switch": float(err[sel].max()) if sel.any() else float("nan"),
            "after_s": t_after,
        }
    # wind-disturbance estimation error over the window (Fig. 5)
    if (run.scenario.wind is not None and getattr(cfg, "observer", "none") != "none"
            and "d_hat_xi" in cfg.diagnostics):
        rows = r.valid_rows(i)
        t = r.t[:rows]
        sel = (t >= r.window[0]) & (t <= r.window[1])
        fw = r.series("wind_force")[i, :rows, 0:3]
        m = run.scenario.plant.m_q + r.series("m_l")[i, :rows, 0:1]
        d_true = fw / m
        d_hat = r.series("d_hat_xi")[i, :rows]
        if sel.any():
            e = d_true[sel] - d_hat[sel]
            out["disturbance_estimate_rms_error"] = dict(
                zip(("x", "y", "z"), map(float, np.sqrt(np.mean(e**2, axis=0)))))
    return out
