"""The paper's Scenarios 1-3 as data (TOML), their runs, and their summary metrics.

A scenario file has a ``[scenario]`` table (number, name, description, controllers, t_final, dt,
seed, window, log_every, thrust_model, assumptions) and optional ``[plant]`` (with
``level`` and ``[plant.rotors]``, :mod:`quadload.plant`), ``[control]``, ``[sensors]``
(:mod:`quadload.plant.sampling`), ``[cable]``, ``[initial]`` (:mod:`quadload.plant.slack`),
``[wind]``, ``[mass_schedule]``, ``[reference]``,
``[gains]`` tables and ``[controller.NAME]`` tables of
per-controller overrides. Every field is checked before anything runs; an error names the field
and the file. The built-in files are in ``quadload/scenario_data``.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .controllers import REGISTRY, ControllerError, make_controller, scenario_controller
from .params import Gains, PlantParams, WindParams
from .plant.sampling import ControlParams, SensorParams
from .plant.slack import CableTable, InitialTable
from .schema import show
from .simulate import THRUST_MODELS, SimResult, simulate
from .trajectory import Helix, MassSchedule

__all__ = ["Scenario", "load_scenario", "builtin_scenario", "run_scenario", "ScenarioRun",
           "controller_summary", "describe_run", "definition_of", "describe_definition",
           "merge_tables", "DEFINING_FIELDS"]

_NOT_IN_TABLE = {"toml": False}  # a Scenario field that is a table of its own, or internal


@dataclass(frozen=True)
class Scenario:
    """A runnable scenario: plant, wind, payload schedule, reference, controllers, settings.

    The ``[scenario]`` table of a scenario file holds the fields not marked as tables; their
    TOML types and ranges come from the annotations and the ``metadata`` below
    (:mod:`quadload.schema`), so a field added here is read from the file with no other code.
    """

    number: int = field(metadata={"ge": 1, "optional": True})  # base's number with base
    name: str = field(metadata={"optional": True})
    description: str = field(metadata={"optional": True})
    controllers: dict = field(metadata={"toml": "strings", "min_length": 1})
    # name -> controller; names are checked in scenario_from_dict (built-in, registered,
    # or module:object)
    plant: PlantParams = field(metadata=_NOT_IN_TABLE)
    wind: WindParams | None = field(metadata=_NOT_IN_TABLE)
    mass_schedule: MassSchedule = field(metadata=_NOT_IN_TABLE)
    reference: Helix = field(metadata=_NOT_IN_TABLE)
    t_final: float = field(default=40.0, metadata={"gt": 0.0, "finite": True})
    dt: float = field(default=1e-3, metadata={"gt": 0.0, "finite": True})
    seed: int = field(default=1, metadata={"ge": 0})
    window: tuple = field(default=(10.0, 40.0), metadata={"length": 2, "ge": 0.0,
                                                          "finite": True})
    log_every: int = field(default=10, metadata={"ge": 1})
    thrust_model: str = field(default="commanded", metadata={"choices": tuple(THRUST_MODELS)})
    assumptions: tuple = ()
    #: ``[scenario] base = N``: the file extends the paper's Scenario N, its own tables and
    #: fields overriding N's (table by table, key by key)
    base: int | None = field(default=None, metadata={"ge": 1, "le": 3})
    control: ControlParams = field(default=ControlParams(), metadata=_NOT_IN_TABLE)
    sensors: SensorParams = field(default=SensorParams(), metadata=_NOT_IN_TABLE)
    initial: InitialTable = field(default=InitialTable(), metadata=_NOT_IN_TABLE)
    source: str = field(default="", metadata=_NOT_IN_TABLE)
    raw: dict = field(default_factory=dict, compare=False, repr=False, metadata=_NOT_IN_TABLE)

    def with_overrides(self, **kw) -> "Scenario":
        """A copy with the fields of ``kw`` replaced."""
        from dataclasses import replace
        return replace(self, **kw)


def _err(source, msg):
    return ValueError(f"{source}: {msg}")


def scenario_from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and validate a :class:`Scenario` from the parsed TOML ``data``.

    The layout and every value's type are checked by :func:`quadload.schema.check_file`
    (``"scenario file"``); the cross-field rules (dt <= t_final, window ordered and inside the
    horizon, log_every at most the number of steps, the RK4 step-size limit) by
    :func:`quadload.checks.check_scenario`.
    """
    from .schema import build, check_file

    head = data.get("scenario") if isinstance(data, dict) else None
    base = head.get("base") if isinstance(head, dict) else None
    if base is not None:  # extend the paper's Scenario `base`: its tables under the file's
        if isinstance(base, bool) or base not in (1, 2, 3):
            raise _err(source, f"scenario.base={show(base)} is not valid; valid values: "
                               "[1, 2, 3] (the paper's scenario the file extends)")
        num = head.get("number")
        if num is not None and num != base:
            raise _err(source, f"scenario.number={show(num)} differs from scenario.base={base}; "
                               "a file that extends Scenario N has its number (leave number "
                               "out)")
        data = merge_tables(_builtin_data(base), data)
    tables = check_file(data, "scenario file", source=source)
    sc = tables["scenario"]
    if "number" not in sc:
        raise _err(source, "scenario.number is missing; valid type: integer >= 1 (or "
                           "scenario.base = 1, 2 or 3 to extend the paper's Scenario N)")
    names = list(sc["controllers"])
    if len(set(names)) != len(names):
        raise _err(source, f"scenario.controllers={show(names)} names a controller twice")
    ov_tables = data.get("controller", {})
    for i, n in enumerate(names):
        # a registered name, "module:object", or a name whose table gives object = "module:object"
        if n not in REGISTRY and ":" not in str(n) and "object" not in ov_tables.get(n, {}):
            raise _err(source, f"scenario.controllers[{i}]={show(n)} is not valid; valid values: "
                               f"{sorted(REGISTRY)}, \"module:object\", or a name with "
                               f"[controller.{n}] object = \"module:object\"")

    def table(key, cls):
        return build(cls, data.get(key, {}), source=source, path=f"{key}.")

    plant = table("plant", PlantParams)
    if "cable" in data:  # [cable] model: the plant's cable model
        model = table("cable", CableTable).model
        if "cable" in data.get("plant", {}) and data["plant"]["cable"] != model:
            raise _err(source, f"cable.model={show(model)} differs from plant.cable="
                               f"{show(data['plant']['cable'])}; valid: one of them, or both "
                               "the same")
        plant = plant.replace(cable=model)
    initial = table("initial", InitialTable)
    if initial.payload_velocity is not None and plant.cable != "taut_slack":
        raise _err(source, f"initial.payload_velocity={show(list(initial.payload_velocity))} "
                           f"needs cable.model = \"taut_slack\" (cable model is "
                           f"{show(plant.cable)}: a rigid cable holds no velocity along it)")
    wind = table("wind", WindParams) if "wind" in data else None
    sched = (table("mass_schedule", MassSchedule) if "mass_schedule" in data
             else MassSchedule(times=(0.0,), masses=(plant.m_l,)))
    ref = table("reference", Helix)
    gains = table("gains", Gains)
    control = table("control", ControlParams)
    sensors = table("sensors", SensorParams)
    overrides = data.get("controller", {})
    for n in overrides:
        if n not in names:
            raise _err(source, f"[controller.{n}] names a controller not in scenario.controllers "
                               f"{show(names)}")
    ctrls = {}
    for n in names:
        tbl = dict(overrides.get(n, {}))
        if "object" not in tbl and isinstance(REGISTRY.get(n), dict):
            # a built-in: its table is checked by the schema against the controller's own
            # parameter dataclass (types, ranges, unknown keys), over the built-in's values
            base = make_controller(n, gains=gains)
            ctrls[n] = build(type(base), tbl, source=source, path=f"controller.{n}.", base=base)
            continue
        try:  # a registered user controller or module:object, with its parameters
            ctrls[n] = scenario_controller(n, tbl, gains, source=source)
        except ControllerError as exc:
            raise ValueError(f"{source}: {exc}") from None
        except (ValueError, TypeError) as exc:
            raise _err(source, f"[controller.{n}]: {exc}") from None
    settings = {k: v for k, v in sc.items() if k != "controllers"}
    settings.setdefault("name", "")
    settings.setdefault("description", "")
    scen = Scenario(controllers=ctrls, plant=plant, wind=wind, mass_schedule=sched, reference=ref,
                    control=control, sensors=sensors, initial=initial, source=source, raw=data,
                    **settings)
    from .checks import check_scenario

    check_scenario(scen)
    return scen


#: The fields that define a scenario (what the paper's claims are about); the run settings
#: (t_final, window, seed, log_every, dt, name, ...) are not in it: the CLI changes them.
DEFINING_FIELDS = ("plant", "wind", "mass_schedule", "reference", "controllers", "thrust_model")


def definition_of(sc: "Scenario") -> dict:
    """How ``sc`` relates to the paper's scenario of its number.

    Returns
    -------
    dict
        ``kind``: ``"paper"`` (the defining fields, :data:`DEFINING_FIELDS`, are the paper's
        Scenario ``number``'s), ``"extends"`` (``[scenario] base = N`` with some of them
        changed) or ``"own"`` (a file whose number is not the paper's, or which differs from it
        without saying ``base``); ``base``; ``differs_from_paper_in`` (the fields that differ,
        ``["number"]`` for a number the paper does not have).

    Parameters
    ----------
    sc : Scenario
    """
    if sc.number not in (1, 2, 3):
        return {"kind": "own", "base": sc.base, "differs_from_paper_in": ["number"]}
    ref = _paper_scenario(sc.number)
    diff = [f for f in DEFINING_FIELDS if f != "controllers" and getattr(sc, f) != getattr(ref, f)]
    if list(sc.controllers) != list(ref.controllers):
        diff.append("controllers")
    else:
        diff += [f"controller.{n}" for n, c in sc.controllers.items() if c != ref.controllers[n]]
    kind = "paper" if not diff else ("extends" if sc.base is not None else "own")
    return {"kind": kind, "base": sc.base, "differs_from_paper_in": diff}


def describe_definition(sc: "Scenario") -> str:
    """One phrase for the scenario's relation to the paper (headers of the CLI and report).

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    str
    """
    d = definition_of(sc)
    diff = ", ".join(d["differs_from_paper_in"])
    if d["kind"] == "paper":
        return f"the paper's Scenario {sc.number}"
    if d["kind"] == "extends":
        return f"extends the paper's Scenario {sc.base}, changing {diff}"
    if d["differs_from_paper_in"] == ["number"]:
        return f"own scenario {sc.number} (the paper has Scenarios 1-3: no claims of its own)"
    return (f"own scenario, not the paper's Scenario {sc.number} (differs in {diff}; "
            f"[scenario] base = {sc.number} extends it explicitly)")


def merge_tables(base: dict, over: dict) -> dict:
    """``base`` with ``over`` laid on it: tables merged key by key (recursively), any other
    value replaced.

    Parameters
    ----------
    base, over : dict
        Parsed TOML tables.

    Returns
    -------
    dict
        A new dict (``base`` is not changed).

    Examples
    --------
    >>> merge_tables({"wind": {"w20": 10.0, "altitude": 4.0}}, {"wind": {"w20": 0.0}})
    {'wind': {'w20': 0.0, 'altitude': 4.0}}
    """
    out = dict(base)
    for k, v in over.items():
        out[k] = merge_tables(out[k], v) if isinstance(v, dict) and isinstance(
            out.get(k), dict) else v
    return out


def _builtin_data(number: int) -> dict:
    res = resources.files("quadload").joinpath("scenario_data", f"scenario{number}.toml")
    return tomllib.loads(res.read_text())


def load_scenario(path) -> Scenario:
    """Load and validate a scenario TOML file; errors name the field and the file.

    Parameters
    ----------
    path : path-like
        A scenario file.

    Returns
    -------
    Scenario
    """
    from .io import read_toml

    return scenario_from_dict(read_toml(path, "scenario file"), source=str(Path(path)))


def builtin_scenario(number: int) -> Scenario:
    """The paper's Scenario ``number`` (1, 2 or 3) as shipped in ``scenario_data``.

    Parameters
    ----------
    number : int
        1, 2 or 3.

    Returns
    -------
    Scenario
    """
    if number not in (1, 2, 3):
        raise ValueError(f"scenario={number!r} is not valid; valid values: [1, 2, 3]")
    return scenario_from_dict(_builtin_data(number), source=f"scenario{number}.toml")


@functools.lru_cache(maxsize=3)
def _paper_scenario(number: int) -> Scenario:
    return builtin_scenario(number)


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
        """Index of the run of controller ``name`` on the seed at ``seed_index``."""
        return self.names.index(name) * len(self.seeds) + seed_index

    def runs_of(self, name: str) -> list:
        """Indices of every run of controller ``name``, in seed order."""
        k = self.names.index(name)
        return list(range(k * len(self.seeds), (k + 1) * len(self.seeds)))


def run_scenario(sc: Scenario, *, seeds=None, runs: int = 1, t_final: float | None = None,
                 progress=None, thrust_model: str | None = None) -> ScenarioRun:
    """Run every controller of ``sc`` over ``runs`` wind seeds (``sc.seed``, ``sc.seed + 1``, ...)
    in one batch. ``t_final`` shortens the horizon (tests); the window is clipped to it.

    Parameters
    ----------
    sc : Scenario
    seeds : list of int, optional
        Wind seeds (default ``runs`` of them from ``sc.seed``).
    runs : int
        Seeds when ``seeds`` is not given.
    t_final : float, optional
        A shorter horizon [s].
    progress : callable, optional
        ``progress(done, total)``.
    thrust_model : {"commanded", "body"}, optional
        Overrides the scenario's.

    Returns
    -------
    ScenarioRun
    """
    from .checks import check_scenario

    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise ValueError(f"runs={show(runs)} is out of range; valid range: integers >= 1")
    n_runs = len(seeds) if seeds is not None else int(runs)
    check_scenario(sc, t_final=t_final, runs=n_runs)  # before the seed list is built
    seeds = list(seeds) if seeds is not None else [sc.seed + i for i in range(n_runs)]
    names = list(sc.controllers)
    tf = sc.t_final if t_final is None else float(t_final)
    win = (min(sc.window[0], tf), min(sc.window[1], tf))
    ctrls = [sc.controllers[n] for n in names for _ in seeds]
    res = simulate(ctrls, plant=sc.plant, wind=sc.wind, reference=sc.reference, t_final=tf,
                   dt=sc.dt, seeds=seeds * len(names), mass_schedule=sc.mass_schedule,
                   log_every=sc.log_every, window=win, labels=[n for n in names for _ in seeds],
                   progress=progress, thrust_model=thrust_model or sc.thrust_model,
                   control=sc.control, sensors=sc.sensors,
                   payload_velocity=sc.initial.payload_velocity)
    return ScenarioRun(scenario=sc, result=res, names=names, seeds=seeds)


def controller_summary(run: ScenarioRun, i: int) -> dict:
    """Metrics of run ``i`` in SI units (errors in m and rad) as the scenario JSON holds them.

    Parameters
    ----------
    run : ScenarioRun
    i : int
        Run index (controller x seed, :meth:`ScenarioRun.index`).

    Returns
    -------
    dict
        ``status``, ``reason``, ``t_end_s``, ``max_abs_error``, ``rms_error``, swing, effort.
    """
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
        "max_swing_rad": dict(zip(("alpha", "beta"), map(float, sw))),
        "max_swing_rad_whole_run": dict(zip(("alpha", "beta"), map(float, swa))),
        "saturated_steps": dict(zip(("thrust", "tilt"),
                                    map(int, r.metric("saturated_steps")[i]))),
    }
    n_win = float(r.metric("n_window")[i][0])
    n = max(n_win, 1.0)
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
    if out["status"] != "finished":
        out = _as_diverged(out)
    elif n_win == 0:  # a horizon that ends before the window: no data, so no window metrics
        for key in ("max_abs_error", "rms_error", "max_swing_rad", "effort"):
            out[key] = {k: float("nan") for k in out[key]}
        out["window_empty"] = True
    return out


_RUN_FIELDS = ("status", "reason", "t_end_s", "diverged_at_s")


def _as_diverged(out: dict) -> dict:
    """A diverged run's summary: every metric NaN (``null`` in JSON), never a number that reads
    as a result; ``diverged_at_s`` and ``reason`` say what happened."""
    def blank(v):
        if isinstance(v, dict):
            return {k: blank(x) for k, x in v.items()}
        return float("nan")

    res = {k: (v if k in _RUN_FIELDS else blank(v)) for k, v in out.items()}
    res["diverged_at_s"] = out["t_end_s"]
    return res


def describe_run(summary: dict) -> str:
    """``"finished"`` or ``"diverged at t = 0.0370 s (angle limit)"`` for a summary of
    :func:`controller_summary`.

    Parameters
    ----------
    summary : dict
        A :func:`controller_summary`.

    Returns
    -------
    str
    """
    if summary["status"] == "finished":
        return "finished"
    why = summary.get("reason", "diverged").split(" at t = ")[0]
    why = why.split(": ", 1)[1] if why.startswith("diverged: ") else why
    return f"diverged at t = {summary['t_end_s']:.4f} s ({why})"
