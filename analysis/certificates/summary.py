"""Theorem 1 on a scenario run, every certificate beside it: the orchestrator that runs the
scenario once and asks each certificate of the registry (:mod:`analysis.certificates`) for its
reading, premises checked on the same run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.certificates.errors import assumption4, true_regressor
from analysis.certificates.premises import certificate_verdict, run_premises
from analysis.certificates.registry import run_certificates
from analysis.certificates.theorem1 import (
    K_series,
    accel_condition,
    bound_constants,
    conditions,
    corrected_conditions,
    corrected_constants,
    disturbance_rate_bounds,
    empirical_check,
    error_series,
)
from quadload.params import Gains
from quadload.records import ABSENT, Record
from quadload.scenarios import Scenario, builtin_scenario, load_scenario, run_scenario
from quadload.simulate import STATUS

__all__ = ["theorem_summary", "TheoremRecord", "scenario_of"]


@dataclass(frozen=True)
class TheoremRecord(Record):
    """Theorem 1 on one run with the certificates of the registry (:func:`theorem_summary`;
    ``quadload theorem --json`` prints its :meth:`~quadload.records.Record.to_json`).

    Attributes
    ----------
    run : dict
        Source, controller, seed, horizon and status of the run.
    assumptions : dict
        ``{"4": ...}``: Assumption 4 from the wind model and on the run.
    premises : list of dict
        Each premise of the certificates, checked on the run.
    certified : bool
        Whether every premise held.
    premises_verdict : str
        The premises' verdict in words.
    printed, corrected : dict
        The two readings of Theorem 1 (conditions, a, b, bound, verdict, ...).
    verdict : dict
        ``{"printed": str, "corrected": str}``.
    satisfied, conditions, a, b, bound, V_bound, a_limited_by, a_terms, M, gamma, K, E
        The printed reading's figures at the top level, as the paper states them.
    m_l_used_in_b : float
        Payload in b [kg].
    empirical : dict
        e(t) of the run against the bound.
    series : dict
        e(t), decimated.
    gains : dict
        The controller's gains.
    lmi, dt_free : dict, optional
        Records of the registry's certificates (with ``lmi=True``).
    """

    run: dict
    assumptions: dict
    premises: list
    certified: bool
    premises_verdict: str
    printed: dict
    corrected: dict
    verdict: dict
    satisfied: bool
    conditions: list
    a: float
    b: float
    bound: float
    V_bound: float
    a_limited_by: str
    a_terms: dict
    M: float
    gamma: float
    K: dict
    E: dict
    m_l_used_in_b: float
    empirical: dict
    series: dict
    gains: dict
    lmi: dict = ABSENT
    dt_free: dict = ABSENT


def _verdict(premises: dict, reading: dict, emp: dict, n_seeds: int = 1) -> str:
    """One rule: a failed premise of the run
    (:func:`analysis.certificates.premises.certificate_verdict`)
    first, then a failed gain condition, a diverged run, the bound on the run."""
    if not premises["certified"]:
        return premises["text"]
    if not reading["satisfied"]:
        bad = [c["name"] for c in reading["conditions"] if not c["holds"]]
        return "not applicable (conditions fail: " + ", ".join(bad) + ")"
    if emp["status"] != "finished":
        return f"contradicted: {emp['text']}"
    if emp["t_prime"] is None:
        return f"does not hold on this run ({n_seeds} seed)"
    return f"holds on this run ({n_seeds} seed)"


def _gamma_cond(conds: list) -> dict:
    return next(c for c in conds if c["name"].startswith("gamma"))


def scenario_of(scenario):

    """The scenario of ``quadload theorem`` and its label.

    Parameters
    ----------
    scenario : int, Scenario or str
        A built-in scenario number, a Scenario, or a scenario TOML path.

    Returns
    -------
    (Scenario, str)
        The scenario and a label naming its source.
    """
    if isinstance(scenario, Scenario):
        return scenario, f"scenario {scenario.number}" if hasattr(scenario, "number") else ""
    if isinstance(scenario, (int, np.integer)):
        return builtin_scenario(int(scenario)), f"scenario {int(scenario)}"
    return load_scenario(scenario), f"config {scenario}"


def _corrected_reading(res, idx, ctrl, gains, masses, plant, E, es, ok, status) -> dict:
    """The corrected reading of :func:`theorem_summary` on run ``idx``: its conditions
    (:func:`corrected_conditions`, the one function ``tune`` and the report use), the sharp
    constants (:func:`corrected_constants`), the threshold figures and the empirical check."""
    m_min, m_max = plant.m_q + min(masses), plant.m_q + max(masses)
    phi = true_regressor(res, idx, ctrl)
    p2 = np.sum(phi**2, axis=1)
    p2 = p2[np.isfinite(p2)]
    p2min, p2max = (float(p2.min()), float(p2.max())) if p2.size else (math.nan, math.nan)
    cc = corrected_conditions(gains, m_min, ctrl.ubar_form)
    cons_c = corrected_constants(gains, p2min, p2max, m_min, m_max, max(masses), E["xi"],
                                 E["eta"])
    emp_c = empirical_check(es["t"][ok], es["e"][ok], cons_c["bound"], status,
                            float(res.t_end[idx]))
    return {"conditions": cc, "satisfied": all(c["holds"] for c in cc),
            "a": cons_c["a"], "b": cons_c["b"], "bound": cons_c["bound"],
            "a_terms": cons_c["a_terms"], "a_limited_by": cons_c["a_limited_by"],
            "gamma_min": cons_c["gamma_min"], "method": cons_c["method"],
            "bound_method": cons_c["bound_method"],
            "gamma_young": _gamma_cond(cc)["young_threshold"],
            "gamma_paper_v": _gamma_cond(cc)["paper_v_threshold"],
            "weight_ratio": cons_c["weight_ratio"], "weights": cons_c["weights"],
            "young": cons_c["young"],
            "rho": cons_c["rho"], "phi2": {"min": p2min, "max": p2max},
            "K_max": cons_c["K_max"], "m_min_kg": m_min, "m_l_max_kg": max(masses),
            "regressor": "W + l a (bracket of Eq. 18), recomputed from the logged series",
            "empirical": emp_c,
            "paper_gains_satisfy": all(c["holds"] for c in corrected_conditions(Gains(), m_min)),
            "controller_ubar_form": ctrl.ubar_form}


def theorem_summary(gains: Gains | None = None, scenario=3, t_final: float | None = None,
                    seed: int | None = None, run=None, lmi: bool = False,
                    controller: str | None = None) -> TheoremRecord:
    """Everything ``quadload theorem --json`` reports for one run of ``scenario``.

    Parameters
    ----------
    gains, run : Gains, ScenarioRun, optional
        The scenario's gains by default; a run to reuse.
    scenario : int, Scenario or path-like
    t_final, seed : float, int, optional
        A shorter horizon [s]; the wind seed (default the scenario's).
    lmi : bool
        Also the invariant-ellipsoid bound of :func:`analysis.certificates.peak.lmi_check` on the
        run.
    controller : str, optional
        Default ``designed``.

    Returns
    -------
    dict
        Theorem 1 ``printed`` and ``corrected``: ``conditions``, ``satisfied``, ``a``, ``b``,
        ``bound``, ``verdict``; ``assumptions["4"]``, ``empirical``; the top level as printed.
    """

    sc, label = scenario_of(scenario)
    names = list(sc.controllers)
    name = controller or ("designed" if "designed" in names else names[0])
    if name not in sc.controllers:
        raise ValueError(f"controller={name!r} is not in the scenario; valid: {names}")
    if gains is not None:
        sc = sc.with_overrides(controllers={name: sc.controllers[name].replace(gains=gains)})
    else:
        gains = sc.controllers[name].gains
    sc = sc.with_overrides(controllers={name: sc.controllers[name]})
    if seed is not None:
        sc = sc.with_overrides(seed=seed)
    if run is None:
        run = run_scenario(sc, t_final=t_final)
    ctrl = sc.controllers[name]
    res = run.result
    idx = run.names.index(name) * len(run.seeds) if name in run.names else 0
    plant = sc.plant
    masses = sc.mass_schedule.masses
    tf = res.meta["t_final"]

    status = STATUS[int(res.status[idx])]
    A4 = assumption4(sc.wind)
    accel = accel_condition(res, idx, plant, ctrl)
    prem = run_premises(run, idx, plant, A4, accel, accel_required=True)
    pv = certificate_verdict(prem)
    A4 = {**A4, "holds": prem[0]["holds"], "model_holds": A4["holds"],
          "switch_jumps": prem[0]["switch_jumps"],
          "why": A4["why"] if not A4["holds"] or prem[0]["holds"] else prem[0]["value"]
          + " at t = " + f"{prem[0]['t_fail']:.4g} s: " + prem[0]["why"]}
    E = disturbance_rate_bounds(sc.wind, plant, sc.dt, tf, run.seeds[0], m_l_min=min(masses))
    es = error_series(res, idx, plant, gains)
    ok = np.isfinite(es["e"])
    # printed reading
    conds = conditions(gains, plant, m_l_max=min(masses))
    Ks = K_series(res, idx, plant)
    Ks = Ks[np.isfinite(Ks)]
    K_min, K_max = (float(Ks.min()), float(Ks.max())) if Ks.size else (math.nan, math.nan)
    consts = bound_constants(gains, plant, K_min, K_max, E["xi"], E["eta"], m_l=max(masses),
                             m_l_M=min(masses))
    emp = empirical_check(es["t"][ok], es["e"][ok], consts["bound"], status, float(res.t_end[idx]))
    printed = {"conditions": conds, "satisfied": all(c["holds"] for c in conds),
               "a": consts["a"], "b": consts["b"], "bound": consts["bound"],
               "a_terms": consts["a_terms"], "a_limited_by": consts["a_limited_by"],
               "M": consts["M"], "M_at_m_l_kg": min(masses), "K": {"min": K_min, "max": K_max},
               "regressor": "logged U_bar + l a (the controller's ubar_form)"}
    printed["premises"] = prem
    printed["verdict"] = _verdict(pv, printed, emp)
    corrected = _corrected_reading(res, idx, ctrl, gains, masses, plant, E, es, ok, status)
    corrected["premises"] = prem
    corrected["verdict"] = _verdict(pv, corrected, corrected["empirical"])
    out = {
        "run": {"source": label, "controller": name, "seed": run.seeds[0], "t_final_s": tf,
                "status": status, "t_end_s": float(res.t_end[idx]), "dt_s": sc.dt,
                "n_seeds": 1},
        "assumptions": {"4": A4},
        "premises": prem, "certified": pv["certified"], "premises_verdict": pv["text"],
        "printed": printed, "corrected": corrected,
        "verdict": {"printed": printed["verdict"], "corrected": corrected["verdict"]},
        "satisfied": printed["satisfied"],
        "conditions": conds,
        "a": consts["a"], "b": consts["b"], "bound": consts["bound"],
        "V_bound": consts["V_bound"], "a_limited_by": consts["a_limited_by"],
        "a_terms": consts["a_terms"], "M": consts["M"], "gamma": consts["gamma"],
        "K": {"min": K_min, "max": K_max,
              "source": f"{label} run, {name} controller, seed {run.seeds[0]}"},
        "E": {"xi": E["xi"], "eta": E["eta"], "by_step": E["by_step"],
              "xi_axes": [float(v) for v in E["xi_axes"]],
              "eta_axes": [float(v) for v in E["eta_axes"]],
              "note": E.get("note", ""), "dt_s": sc.dt,
              "meaningful": A4["holds"]},
        "m_l_used_in_b": max(masses),
        "empirical": {**emp, "bound": consts["bound"] if emp["status"] == "finished" else None},
        "series": {"t": es["t"][::10].tolist(), "e": es["e"][::10].tolist()},
        "gains": gains.to_dict(),
    }
    if emp["status"] != "finished":
        # K, W and E of a diverged run are not bounds of anything: no bound claim, null numbers
        for rd in (out["printed"], out["corrected"], out):
            rd.update(a=None, b=None, bound=None)
        out["V_bound"] = None
    if lmi:
        out.update(run_certificates(run, idx, ctrl, plant, sc))
    return TheoremRecord.of(out)
