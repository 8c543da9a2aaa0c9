"""The reproduction study's experiments beyond the main runs: factorial control runs (causes),
the baselines' unspecified gains tuned by one declared procedure, and the open choices that may
flip a verdict (sensitivity).

Every function here takes a run cache (``cache.get(sc, variants, seeds, t_final, label,
start)`` returning a :class:`~analysis.study.claims.RunSet`, see :mod:`analysis.study.reproduce`)
so a setup run once serves every experiment that runs it; all runs use the main runs' seeds unless
said otherwise (tuning trains on its own seeds and is evaluated on the main ones).

**Factorial controls** (:func:`factorial`): per scenario a list of candidate factors, each
with the main run's level first:

* Scenario 1: wind (on / off), mass law (as read / m_hat fixed at the true payload), q, r rate
  stage (as read / the other);
* Scenario 2 (no wind): the Eq. (15)-(16) observers (on / off), the initial condition (at
  rest at the origin / on the reference);
* Scenario 3: wind, payload change (the schedule / constant at the first mass), drag form (as
  read / the other).

Every combination runs on the main seeds (a windless cell is deterministic: it runs once and
stands for every seed); each claim of the scenario is evaluated on every cell by the claim
functions, and :func:`analysis.study.claims.factorial_causes` turns the per-seed outcomes into each
factor's effect alone and the pairwise interactions, with intervals.

**Tuning** (:func:`tune_baselines`): the gains the paper does not give (SMC's position-loop
kappa and boundary layer eps; the adaptive observers' position-loop delta of ``ado`` and
``adoa``) are chosen by one procedure with one budget for every baseline: :data:`TUNING`.

**Sensitivity** (:func:`sensitivity`): each claim's verdict under each open choice.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass

import numpy as np

from analysis.study.claims import RunSet, claims_from_runsets, factorial_causes, stat
from quadload.readings import apply_reading
from quadload.records import Record
from quadload.scenarios import builtin_scenario
from quadload.trajectory import REF_LAYOUT, MassSchedule

__all__ = ["FACTORS", "TUNING", "factorial", "tune_baselines", "sensitivity", "start_state",
           "cell_request", "BaselineTuningRecord", "TunedBaselineRecord",
           "cause_outcomes", "CAUSE_TARGET", "SENSITIVITY_CHOICES"]

#: factor name -> (levels, main level first) per scenario
FACTORS = {
    1: [("wind", ("on", "off")), ("mass law", ("as read", "fixed at the true payload")),
        ("rate stage", ("as read", "other"))],
    2: [("observers", ("on", "off")), ("initial condition", ("at rest", "on the reference"))],
    3: [("wind", ("on", "off")), ("payload change", ("schedule", "constant")),
        ("drag form", ("as read", "other"))],
}
#: a claim whose cause is asked of one part (its index): "SMC fails" for Fig. 9, not the
#: tracking of the other two controllers
CAUSE_TARGET = {"s3_smc_fails": 0}

#: The tuning procedure: the same candidate budget, objective and training seeds for every
#: baseline; evaluation on the main (held-out) seeds.
TUNING = {
    "objective": "median over the training seeds of the maximum position error max(|e_x|, "
                 "|e_y|, |e_z|) over the window; a diverged training run scores +inf",
    "budget": 9,
    "training_seeds": 5,
    "training_seed_offset": 100000,  # training seeds: seed + offset, ...; disjoint from the main
    "grids": {
        "smc": {"smc_kappa1": [1.0, 3.0, 10.0], "smc_eps1": [0.03, 0.1, 0.3]},
        "ado": {"delta1": [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]},
        "adoa": {"delta1": [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]},
    },
    "scenario": {"ado": 1, "smc": 3, "adoa": 3},
    "note": "position-loop gains only: under the commanded thrust model the attitude loop does "
            "not feed the translation, so its gains cannot move the objective; attitude gains "
            "stay as configured",
}

#: the open choices of the sensitivity table, each toggled alone from the base reading
SENSITIVITY_CHOICES = ("thrust model body", "baselines tuned", "start on the reference",
                       "window from 5 s", "window from 20 s", "drag form other",
                       "rate stage other")


_SCENARIOS: dict = {}


def reading_scenario(n: int, rd):
    """``apply_reading(builtin_scenario(n), rd)``, built once per reading (the study asks for
    it many times; building validates the whole scenario).

    Parameters
    ----------
    n : int
        Scenario number.
    rd : Reading

    Returns
    -------
    Scenario
    """
    key = (n, rd.name, rd.source, json.dumps(rd.overlay, sort_keys=True))
    if key not in _SCENARIOS:
        _SCENARIOS[key] = apply_reading(builtin_scenario(n), rd)
    return _SCENARIOS[key]


def start_state(sc):
    """``(q0, qd0)`` of a run that starts on the reference: position, yaw and velocity of the
    reference at t = 0, level attitude, payload hanging straight down at rest.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    tuple of ndarray
        ``q0``, ``qd0`` (8,) in the coordinates ``[x, y, z, alpha, beta, phi, theta, psi]``.
    """
    r = sc.reference.evaluate(0.0)
    at = REF_LAYOUT.at
    q0 = np.zeros(8)
    qd0 = np.zeros(8)
    q0[0:3] = r[at.xi_d:at.xi_d + 3]
    q0[7] = r[at.psi_d]
    qd0[0:3] = r[at.xi_d_dot:at.xi_d_dot + 3]
    return q0, qd0


def _other(value, choices):
    return choices[1] if value == choices[0] else choices[0]


def _cell_setup(n, sc, levels):
    """(scenario, variants, start) of one factorial cell of Scenario ``n``."""
    lv = dict(zip([f for f, _ in FACTORS[n]], levels))
    start = "rest"
    if n == 1:
        if lv["rate stage"] == "other":
            sc = sc.with_overrides(wind=sc.wind.replace(
                rate_form=_other(sc.wind.rate_form, ("standards", "printed"))))
        if lv["wind"] == "off":
            sc = sc.with_overrides(wind=None)
        fixed = lv["mass law"] != "as read"
        variants = {k: (c.replace(mass_law="fixed", nominal_mass=sc.plant.m_l) if fixed else c,
                        None) for k, c in sc.controllers.items()}
    elif n == 2:
        off = lv["observers"] == "off"
        variants = {k: (c.replace(observer="none") if off else c, None)
                    for k, c in sc.controllers.items()}
        start = "reference" if lv["initial condition"] == "on the reference" else "rest"
    else:
        if lv["drag form"] == "other":
            sc = sc.with_overrides(wind=sc.wind.replace(
                drag_form=_other(sc.wind.drag_form, ("signed", "literal"))))
        if lv["wind"] == "off":
            sc = sc.with_overrides(wind=None)
        sched = (MassSchedule(times=(0.0,), masses=(sc.mass_schedule.masses[0],))
                 if lv["payload change"] == "constant" else None)
        variants = {k: (c, sched) for k, c in sc.controllers.items()}
    return sc, variants, start


def _broadcast(rs: RunSet, seeds) -> RunSet:
    """A deterministic (windless) RunSet run once, standing for every seed of ``seeds``."""
    if len(rs.seeds) == len(seeds):
        return rs
    runs = {k: [v[0]] * len(seeds) for k, v in rs.runs.items()}
    return RunSet(seeds=list(seeds), runs=runs,
                  info={**rs.info, "deterministic": "no wind: run once, the same on every seed"})


def cell_runs(n, sc, levels, seeds, t_final, cache, label="") -> RunSet:
    """The RunSet of one factorial cell on ``seeds`` (a windless cell run once).

    Parameters
    ----------
    n : int
        Scenario number.
    sc : Scenario
        The scenario under the reading.
    levels : tuple of str
        One level per factor of :data:`FACTORS` ``[n]``.
    seeds : list of int
    t_final : float or None
    cache : run cache
    label : str

    Returns
    -------
    RunSet
        On ``seeds`` (a windless cell's one run standing for each).
    """
    sc2, variants, run_seeds, _, start = cell_request(n, sc, levels, seeds, t_final)
    rs = cache.get(sc2, variants, run_seeds, t_final, label, start=start)
    return _broadcast(rs, seeds) if sc2.wind is None else rs


def cell_request(n, sc, levels, seeds, t_final) -> tuple:
    """The runs one factorial cell needs, as the run cache's ``prefetch`` takes them.

    Parameters
    ----------
    n : int
        Scenario number.
    sc : Scenario
        The scenario under the reading.
    levels : tuple of str
        One level per factor of :data:`FACTORS` ``[n]``.
    seeds : list of int
    t_final : float or None

    Returns
    -------
    tuple
        ``(scenario, variants, seeds, t_final, start)``; a windless cell on the first seed only.
    """
    sc2, variants, start = _cell_setup(n, sc, levels)
    run_seeds = seeds if sc2.wind is not None else seeds[:1]
    return sc2, variants, run_seeds, t_final, start


def cause_outcomes(claim) -> list:
    """Per seed 1 / 0 / None: the claim (or its :data:`CAUSE_TARGET` part) holds, does not,
    is undecided.

    Parameters
    ----------
    claim : ClaimRecord
        A claim of :func:`analysis.study.claims.claims_from_runsets`.

    Returns
    -------
    list
    """
    k = CAUSE_TARGET.get(claim["id"])
    if k is not None:
        return [{"won": 1, "lost": 0}.get(o) for o in claim["parts"][k]["per_seed"]]
    return [None if v is None else int(v == "holds") for v in claim["per_seed_verdicts"]]


def _divergences(rs: RunSet) -> dict:
    out = {}
    for name, runs in rs.runs.items():
        st = stat(runs, lambda s: 0.0)
        if st["diverged"]:
            out[name] = {"diverged": st["diverged"], "of": len(runs),
                         "first": st["diverged_at"][0]}
    return out


def factorial(n, sc, seeds, t_final, cache) -> dict:
    """Every combination of Scenario ``n``'s :data:`FACTORS` on ``seeds`` and the causes of
    each of its claims.

    Parameters
    ----------
    n : int
        Scenario number.
    sc : Scenario
        The scenario under the reading (the main run's setup).
    seeds : list of int
        The main runs' seeds.
    t_final : float or None
        Horizon.
    cache : run cache

    Returns
    -------
    dict
        ``{"factors", "cells": [{"levels", "label", "divergences", "holds"}], "claims":
        {ID: {"target", "causes", "interactions"}}, "runsets": {levels: RunSet}}`` (the
        ``runsets`` entry is for the caller's why lines and is not part of the JSON).
    """
    factors = FACTORS[n]
    combos = list(itertools.product(*[lv for _, lv in factors]))
    cache.prefetch([cell_request(n, sc, lv, seeds, t_final) for lv in combos])
    cells, outs, runsets = [], {}, {}
    for levels in combos:
        label = ", ".join(f"{f} {lv}" for (f, _), lv in zip(factors, levels))
        rs = cell_runs(n, sc, levels, seeds, t_final, cache, label)
        runsets[levels] = rs
        claims = claims_from_runsets(rs)
        outs[levels] = {c["id"]: cause_outcomes(c) for c in claims}
        cells.append({"levels": list(levels), "label": label, "seeds": len(rs.seeds),
                      "deterministic": "deterministic" in rs.info or sc.wind is None,
                      "divergences": _divergences(rs),
                      "holds": {c["id"]: c["holds"] for c in claims},
                      "holds_fraction": {c["id"]: c["holds_fraction"] for c in claims}})
    res = {}
    for cid in outs[combos[0]]:
        fc = factorial_causes(factors, {lv: outs[lv][cid] for lv in combos})
        res[cid] = {"target": ("part: " + _part_label(runsets[combos[0]], cid)
                               if cid in CAUSE_TARGET else "the claim's per-seed verdict"),
                    **fc}
    return {"factors": [{"factor": f, "levels": list(lv)} for f, lv in factors],
            "seeds": len(seeds), "cells": cells, "claims": res, "runsets": runsets}


def _part_label(rs, cid):
    c = next(c for c in claims_from_runsets(rs) if c["id"] == cid)
    return c["parts"][CAUSE_TARGET[cid]]["label"]


# ----------------------------------------------------------------------------- tuning
def _pos_objective(runs) -> float:
    v = [max(s["max_abs_error"][a] for a in "xyz") if s["status"] == "finished" else np.inf
         for s in runs]
    return float(np.median(v))


def _score(runs) -> dict:
    """The objective of one candidate on the training seeds: ``None`` (not +inf) in the JSON
    when most of its training runs diverged."""
    v = _pos_objective(runs)
    return {"objective": v if np.isfinite(v) else None,
            "diverged": sum(s["status"] != "finished" for s in runs)}


def _candidates(grid: dict) -> list:
    keys = list(grid)
    return [dict(zip(keys, vals)) for vals in itertools.product(*[grid[k] for k in keys])]


def _with(cfg, cand: dict):
    kw = {k: (tuple([float(v)] * 3) if isinstance(getattr(cfg, k), tuple) else float(v))
          for k, v in cand.items()}
    return cfg.replace(**kw)


@dataclass(frozen=True)
class TunedBaselineRecord(Record):
    """One baseline's tuning (:func:`tune_baselines`).

    Attributes
    ----------
    scenario : int
        The scenario it is tuned on (:data:`TUNING` ``["scenario"]``).
    configured, tuned : dict
        The tuned gains as configured and as chosen.
    objective_configured, objective_tuned : float or None
        The objective of each on the training seeds (None: most training runs diverged).
    candidates : list of dict
        Every candidate's gains, objective and diverged training runs.
    training_seeds : list of int
    config : ControllerConfig
        The tuned controller (for the runs; not part of the JSON form).
    """

    scenario: int
    configured: dict
    tuned: dict
    objective_configured: float
    objective_tuned: float
    candidates: list
    training_seeds: list
    config: object

    def to_json(self) -> dict:
        """The record in strict JSON form, without the tuned controller ``config``.

        Returns
        -------
        dict
        """
        return {k: v for k, v in super().to_json().items() if k != "config"}


@dataclass(frozen=True)
class BaselineTuningRecord(Record):
    """The baselines' unspecified gains tuned under one reading (:func:`tune_baselines`).

    Attributes
    ----------
    procedure : dict
        :data:`TUNING` with the training seeds per candidate used.
    baselines : dict of str to TunedBaselineRecord
    """

    procedure: dict
    baselines: dict


def tune_baselines(rd, seed: int, t_final, cache,
                   training_seeds: int | None = None) -> BaselineTuningRecord:
    """Each baseline's unspecified gains under reading ``rd`` by the :data:`TUNING` procedure.

    Parameters
    ----------
    rd : Reading
    seed : int
        The study's base seed; training seeds start at ``seed + training_seed_offset``.
    t_final : float or None
        Horizon.
    cache : run cache
    training_seeds : int, optional
        Training seeds per candidate (default ``TUNING["training_seeds"]``; tests use fewer).

    Returns
    -------
    BaselineTuningRecord
        ``{"procedure": TUNING, "baselines": {NAME: TunedBaselineRecord {"scenario",
        "configured", "tuned", "objective_configured", "objective_tuned", "candidates":
        [{"gains", "objective"}], "training_seeds", "config"}}}`` (``config``: the tuned
        controller, not JSON).
    """
    base = int(seed) + TUNING["training_seed_offset"]
    k = TUNING["training_seeds"] if training_seeds is None else int(training_seeds)
    train = [base + i for i in range(k)]
    baselines, setups = {}, {}
    for name, n in TUNING["scenario"].items():
        sc = reading_scenario(n, rd)
        cands = _candidates(TUNING["grids"][name])
        if len(cands) != TUNING["budget"]:
            raise ValueError(f"tuning grid of {name} has {len(cands)} candidates; the budget "
                             f"is {TUNING['budget']} for every baseline")
        cfg = sc.controllers[name]
        variants = {f"{name}#{i}": (_with(cfg, c), None) for i, c in enumerate(cands)}
        setups[name] = (sc, cfg, cands, {**variants, name: (cfg, None)})
    # every candidate of every baseline (and the configured gains: a candidate equal to them
    # is the same run) in one batch per scenario
    cache.prefetch([(sc, v, train, t_final, "rest") for sc, _, _, v in setups.values()])
    for name, n in TUNING["scenario"].items():
        sc, cfg, cands, _ = setups[name]
        grid = TUNING["grids"][name]
        variants = {f"{name}#{i}": (_with(cfg, c), None) for i, c in enumerate(cands)}
        rs = cache.get(sc, variants, train, t_final, f"tuning {name}")
        scored = [{"gains": c, **_score(rs.runs[f"{name}#{i}"])} for i, c in enumerate(cands)]
        best = min(range(len(scored)), key=lambda i: (
            np.inf if scored[i]["objective"] is None else scored[i]["objective"], i))
        conf = {k: (getattr(cfg, k)[0] if isinstance(getattr(cfg, k), tuple)
                    else getattr(cfg, k)) for k in grid}
        conf_rs = cache.get(sc, {name: (cfg, None)}, train, t_final, f"tuning {name}")
        baselines[name] = TunedBaselineRecord(
            scenario=n, configured=conf, tuned=scored[best]["gains"],
            objective_configured=_score(conf_rs.runs[name])["objective"],
            objective_tuned=scored[best]["objective"], candidates=scored,
            training_seeds=train, config=_with(cfg, scored[best]["gains"]))
    return BaselineTuningRecord(procedure={**TUNING, "training_seeds": k}, baselines=baselines)


def tuned_scenario(sc, tuning):
    """``sc`` with each of its tuned baselines replaced by its tuned configuration.

    Parameters
    ----------
    sc : Scenario
    tuning : BaselineTuningRecord
        :func:`tune_baselines`.

    Returns
    -------
    Scenario
    """
    tb = tuning["baselines"]
    ctrls = {k: (tb[k]["config"] if k in tb and tb[k]["scenario"] == sc.number else c)
             for k, c in sc.controllers.items()}
    return sc.with_overrides(controllers=ctrls)


# ----------------------------------------------------------------------------- sensitivity
def _choice_scenario(choice, sc, tuning):
    """(scenario, start) of ``sc`` under one open choice toggled from the base reading."""
    if choice == "thrust model body":
        return sc.with_overrides(thrust_model="body"), "rest"
    if choice == "baselines tuned":
        return tuned_scenario(sc, tuning), "rest"
    if choice == "start on the reference":
        return sc, "reference"
    if choice.startswith("window from "):
        t0 = float(choice.split()[2])
        return sc.with_overrides(window=(t0, sc.window[1])), "rest"
    if choice == "drag form other" and sc.wind is not None:
        return sc.with_overrides(wind=sc.wind.replace(
            drag_form=_other(sc.wind.drag_form, ("signed", "literal")))), "rest"
    if choice == "rate stage other" and sc.wind is not None:
        return sc.with_overrides(wind=sc.wind.replace(
            rate_form=_other(sc.wind.rate_form, ("standards", "printed")))), "rest"
    return sc, "rest"


def sensitivity(rd, base_claims: list, seeds, t_final, cache, tuning,
                choices=SENSITIVITY_CHOICES) -> dict:
    """Each claim's verdict under each open choice toggled alone from reading ``rd``.

    Parameters
    ----------
    rd : Reading
        The base reading.
    base_claims : list of ClaimRecord
        Its claims (the verdicts a choice may flip).
    seeds : list of int
    t_final : float or None
    cache : run cache
    tuning : BaselineTuningRecord
        :func:`tune_baselines` of ``rd`` (the "baselines tuned" choice).
    choices : sequence of str
        Of :data:`SENSITIVITY_CHOICES`.

    Returns
    -------
    dict
        ``{"base": NAME, "choices": [...], "verdicts": {CHOICE: {ID: {"holds",
        "holds_fraction", "holds_fraction_ci", "decided", "seeds"}}}, "flips": {CHOICE: [ID,
        ...]}, "table4": {CHOICE: {CONTROLLER: {AXIS: median or None}}}}``; a choice that
        does not touch a scenario (drag form without wind) reuses its base runs.
    """
    base = {c["id"]: c for c in base_claims}
    verdicts, flips, table4 = {}, {}, {}
    reqs = {}
    for choice in choices:
        for n in (1, 2, 3):
            sc2, start = _choice_scenario(choice, reading_scenario(n, rd), tuning)
            sd = seeds if sc2.wind is not None else seeds[:1]
            reqs[choice, n] = (sc2, {k: (c, None) for k, c in sc2.controllers.items()}, sd,
                               t_final, start)
    cache.prefetch(reqs.values())  # a choice's runs that share a setup: one batch
    for choice in choices:
        row = {}
        for n in (1, 2, 3):
            sc2, variants, sd, _, start = reqs[choice, n]
            rs = cache.get(sc2, variants, sd, t_final, choice, start=start)
            for c in claims_from_runsets(rs):
                row[c["id"]] = {k: c[k] for k in ("holds", "holds_fraction",
                                                  "holds_fraction_ci", "decided", "seeds")}
            if n == 1:
                table4[choice] = {k: {ax: stat(v, lambda s, ax=ax: s["max_abs_error"][ax])[
                    "median"] for ax in ("x", "y", "z", "psi")} for k, v in rs.runs.items()}
        verdicts[choice] = row
        flips[choice] = [cid for cid, v in row.items()
                         if cid in base and v["holds"] != base[cid]["holds"]]
    return {"base": rd.name, "choices": list(choices), "verdicts": verdicts, "flips": flips,
            "table4": table4}
