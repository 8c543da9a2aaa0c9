"""The paper's Scenarios 1-3 and claims on the plant levels beyond the paper's model, and a toss
that slackens the cable: the record the report's "Beyond the paper" chapter renders.

Compute only (no prose): :func:`levels_record` runs each scenario on each level over the same
wind seeds and applies the claims' verdict rule (:func:`analysis.study.claims.check_claims`) to
each; :func:`toss_record` flies the designed controller at hover with the taut/slack cable after a
toss of the payload.
"""

from __future__ import annotations

import numpy as np

from analysis.study.claims import check_claims
from quadload.controllers import make_controller
from quadload.params import PlantParams
from quadload.plant.slack import CABLE_STATES
from quadload.scenarios import builtin_scenario, controller_summary, run_scenario
from quadload.simulate import simulate
from quadload.trajectory import Helix

__all__ = ["levels_record", "toss_record", "LEVELS_SHOWN"]

#: The levels beside each other in the record.
LEVELS_SHOWN = ("paper", "rigid", "rotors")
_AXES = ("x", "y", "z", "psi")


def _cell(run, name) -> dict:
    """One controller on one level: the first seed's max |error| per axis (as the paper's
    Table 4 gives one run), the median over the seeds that finished, and how many diverged."""
    idx = run.runs_of(name)
    sums = [controller_summary(run, i) for i in idx]
    done = [s for s in sums if s["status"] == "finished"]
    first = sums[0]
    return {"first_seed": {"status": first["status"],
                           "t_end_s": float(first.get("t_end_s", np.nan)),
                           "max_abs_error": first.get("max_abs_error")
                           if first["status"] == "finished" else None},
            "median_max_abs_error": ({ax: float(np.median([s["max_abs_error"][ax]
                                                            for s in done]))
                                      for ax in _AXES} if done else None),
            "finished": len(done), "runs": len(sums)}


def levels_record(seed: int = 1, runs: int = 3, t_final: float | None = None,
                  levels=LEVELS_SHOWN) -> dict:
    """Scenarios 1-3 on each plant level: Table 4's maximum errors and the claims' verdicts.

    Parameters
    ----------
    seed : int
        First wind seed; the runs use ``seed, seed + 1, ...`` on every level (the same draws).
    runs : int
        Wind seeds per scenario and level.
    t_final : float or None
        Horizon [s]; ``None``: each scenario's own (the paper's 40 s). The windows are clipped
        to it (:func:`quadload.scenarios.run_scenario`).
    levels : sequence of str
        Plant levels (:data:`quadload.params.PLANT_LEVELS`).

    Returns
    -------
    dict
        ``seeds``, ``t_final_s``, ``levels``, ``scenarios``: {number: {"controllers": [...],
        "window_s", "table": {level: {controller: cell}}, "claims": {level: [{"id", "claim",
        "holds", "holds_count", "seeds", "decided"}]}}}, ``wall_time_s`` per level.
    """
    import time

    seeds = [seed + i for i in range(int(runs))]
    out = {"seeds": seeds, "levels": list(levels), "scenarios": {}, "wall_time_s": {}}
    for number in (1, 2, 3):
        base = builtin_scenario(number)
        entry = {"controllers": list(base.controllers), "table": {}, "claims": {},
                 "windless": base.wind is None}
        for level in levels:
            sc = base.with_overrides(plant=base.plant.replace(level=level))
            t0 = time.perf_counter()
            # a windless scenario is deterministic: one run, as in the scenario chapters
            run = run_scenario(sc, seeds=seeds if sc.wind is not None else seeds[:1],
                               t_final=t_final)
            out["wall_time_s"][level] = out["wall_time_s"].get(level, 0.0) + (
                time.perf_counter() - t0)
            entry["window_s"] = list(run.result.window)
            entry["t_final_s"] = float(run.result.meta["t_final"])
            entry["table"][level] = {n: _cell(run, n) for n in run.names}
            entry["claims"][level] = [
                {k: c.get(k) for k in ("id", "claim", "holds", "holds_count", "seeds",
                                       "decided", "holds_fraction_ci")}
                for c in check_claims(run)]
        out["scenarios"][number] = entry
    out["t_final_s"] = entry["t_final_s"]
    return out


def toss_record(v_rel=(0.5, 0.0, 3.0), t_final: float = 4.0, level: str = "paper") -> dict:
    """The designed controller holding hover (x, y, z, psi) = (0, 0, 2 m, 0) with the taut/slack
    cable, the payload tossed at t = 0 with velocity ``v_rel`` relative to the quadrotor (the
    cable starts slack at length l), no wind.

    Parameters
    ----------
    v_rel : 3 floats
        The toss [m/s].
    t_final : float
        Horizon [s].
    level : str
        Plant level.

    Returns
    -------
    dict
        ``t`` [s], ``tension`` [N], ``distance`` (quadrotor to payload) [m], ``taut`` (0/1),
        ``z_error`` [m] at every millisecond; ``l``, ``v_rel``, ``transitions`` (times of the
        logged mode changes [s]), ``status``, ``min_tension``.
    """
    plant = PlantParams(level=level, cable="taut_slack")
    ref = Helix(radius=0.0, rate=0.0, z0=2.0, climb=0.0, psi=0.0)
    q0 = np.zeros(8)
    q0[2] = 2.0
    r = simulate(make_controller("designed"), plant=plant, wind=None, reference=ref,
                 t_final=t_final, log_every=1, q0=q0, payload_velocity=tuple(v_rel))
    n = r.valid_rows(0)
    q = r.series("q")[0, :n]
    p = r.series("payload_position")[0, :n]
    taut = r.series("cable_states")[0, :n, CABLE_STATES.at.taut]
    change = np.nonzero(np.diff(taut) != 0)[0]
    ten = r.series("tension")[0, :n, 0]
    return {"t": r.t[:n].tolist(), "tension": ten.tolist(),
            "distance": np.linalg.norm(p - q[:, :3], axis=1).tolist(),
            "taut": taut.tolist(), "z_error": (2.0 - q[:, 2]).tolist(), "l": plant.l,
            "v_rel": list(v_rel), "transitions": r.t[change + 1].tolist(),
            "status": r.reason(0), "min_tension": float(np.min(ten)), "level": level}
