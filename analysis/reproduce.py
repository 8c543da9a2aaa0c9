"""The reproduction study: Table 4 and every claim of the paper under each reading, over seeds,
with control runs that show the cause of each gap.

For each reading (:mod:`quadload.readings`) :func:`reproduce` runs, one ``simulate`` call per
batch (all seeds and controllers together):

* Scenario 1 with its controllers and, in the same batch, the control ``mass_fixed`` (each
  controller with m_hat fixed at the true payload); the control ``no_wind`` (one run each: no
  wind is deterministic); the control ``rate_form`` (the same reading with the other q, r rate
  stage, for psi);
* Scenario 2 (no wind: one run) with the control ``observer_off`` (both mass laws without the
  Eq. 15-16 observers) in the same batch;
* Scenario 3 with the control ``smc_constant_payload`` (SMC, same wind seeds, payload constant)
  in the same batch, and ``no_wind``.

The result is one dict (the JSON of ``quadload reproduce``):
``{"paper": {...}, "readings": {NAME: {"table4": {CONTROLLER: {"x", "y", "z", "psi", ...}},
"claims": [...], "why": {"table4": {CONTROLLER: line}, "claims": {ID: line}}}}, ...}``.
:func:`text_lines` renders it for the terminal and the report's Reproduction chapter.
"""

from __future__ import annotations

import math
import time

from quadload.readings import BUILTIN_READINGS, apply_reading, load_readings
from quadload.scenarios import ScenarioRun, builtin_scenario
from quadload.simulate import simulate
from quadload.trajectory import MassSchedule

from .claims import (
    AXES,
    PAPER,
    VERDICTS,
    RunSet,
    claims_from_runsets,
    runset,
    scenario_info,
    stat,
)

__all__ = ["reproduce", "text_lines", "reading_verdicts", "reading_lines",
           "DEFAULT_RUNS"]

DEFAULT_RUNS = 20
CONTROL_RUNS = 5  # seeds of the windy control runs: they show a cause, the verdicts use `runs`
_OFF_BY = 2.0  # a Table 4 entry more than this factor from the paper's gets a cause


def _batch(sc, variants: dict, seeds, t_final=None) -> ScenarioRun:
    """One ``simulate`` call over ``variants`` (name -> (ControllerConfig, MassSchedule or None))
    x ``seeds``, as a ScenarioRun whose controllers are the variants."""
    names = list(variants)
    tf = sc.t_final if t_final is None else float(t_final)
    win = (min(sc.window[0], tf), min(sc.window[1], tf))
    ctrls = [variants[n][0] for n in names for _ in seeds]
    sched = [variants[n][1] or sc.mass_schedule for n in names for _ in seeds]
    res = simulate(ctrls, plant=sc.plant, wind=sc.wind, reference=sc.reference, t_final=tf,
                   dt=sc.dt, seeds=list(seeds) * len(names), mass_schedule=sched,
                   log_every=sc.log_every, window=win, labels=[n for n in names for _ in seeds],
                   thrust_model=sc.thrust_model)
    sc2 = sc.with_overrides(controllers={n: variants[n][0] for n in names})
    return ScenarioRun(scenario=sc2, result=res, names=names, seeds=list(seeds))


def _main(sc) -> dict:
    return {n: (c, None) for n, c in sc.controllers.items()}


class _Runs:
    """Run summaries by what was run: a setup run once (for one reading) serves every reading
    that runs it, and a scenario run made elsewhere (the report's) can be handed in."""

    def __init__(self, reuse=()):
        self.store = {}
        self.simulated = 0  # runs simulated here (not reused)
        for run in reuse:
            tf = float(run.result.meta["t_final"])
            rs = runset(run)
            for n in run.names:
                self.store[self._key(run.scenario, run.scenario.controllers[n], None,
                                     run.seeds, tf)] = rs.runs[n]

    @staticmethod
    def _key(sc, cfg, sched, seeds, tf):
        return (sc.number, sc.plant, sc.wind, sc.reference, sc.dt, sc.window, sc.log_every,
                sc.thrust_model, float(tf), cfg, sched or sc.mass_schedule, tuple(seeds))

    def get(self, sc, variants: dict, seeds, t_final=None, label="") -> RunSet:
        """A RunSet of ``variants`` x ``seeds``; the missing ones in one ``simulate`` call."""
        tf = sc.t_final if t_final is None else float(t_final)
        keys = {n: self._key(sc, c, m, seeds, tf) for n, (c, m) in variants.items()}
        missing = {n: variants[n] for n, k in keys.items() if k not in self.store}
        if missing:
            rs = runset(_batch(sc, missing, seeds, tf))
            self.simulated += len(missing) * len(seeds)
            for n in missing:
                self.store[keys[n]] = rs.runs[n]
        win = (min(sc.window[0], tf), min(sc.window[1], tf))
        return RunSet(seeds=list(seeds), runs={n: self.store[k] for n, k in keys.items()},
                      info=scenario_info(sc, win, label))


def _reading_runs(rd, seeds, t_final, log, cache: _Runs) -> dict:
    """Every run of one reading: {scenario: (RunSet, {control: RunSet})}.

    Control runs use the first ``CONTROL_RUNS`` seeds (no-wind ones run once).
    """
    out = {}
    one, cseeds = seeds[:1], seeds[:CONTROL_RUNS]
    t0 = time.perf_counter()
    s1 = apply_reading(builtin_scenario(1), rd)
    ctl1 = {"mass_fixed": cache.get(s1, {n: (c.replace(mass_law="fixed",
                                                       nominal_mass=s1.plant.m_l), None)
                                         for n, c in s1.controllers.items()}, cseeds, t_final,
                                    "m_hat fixed at the true payload"),
            "no_wind": cache.get(s1.with_overrides(wind=None), _main(s1), one, t_final,
                                 "no wind")}
    other = "printed" if s1.wind.rate_form == "standards" else "standards"
    s1o = s1.with_overrides(wind=s1.wind.replace(rate_form=other))
    ctl1["rate_form"] = cache.get(s1o, _main(s1o), cseeds, t_final, f"rate_form = {other}")
    out[1] = (cache.get(s1, _main(s1), seeds, t_final, rd.name), ctl1)

    s2 = apply_reading(builtin_scenario(2), rd)
    s2seeds = one if s2.wind is None else seeds  # no wind: deterministic, one run
    off = {n: (c.replace(observer="none"), None) for n, c in s2.controllers.items()}
    out[2] = (cache.get(s2, _main(s2), s2seeds, t_final, rd.name),
              {"observer_off": cache.get(s2, off, s2seeds, t_final, "observers off")})

    s3 = apply_reading(builtin_scenario(3), rd)
    const = MassSchedule(times=(0.0,), masses=(s3.mass_schedule.masses[0],))
    ctl3 = {"smc_constant_payload": cache.get(s3, {"smc": (s3.controllers["smc"], const)},
                                              cseeds, t_final, "SMC, constant payload"),
            "no_wind": cache.get(s3.with_overrides(wind=None), _main(s3), one, t_final,
                                 "no wind")}
    out[3] = (cache.get(s3, _main(s3), seeds, t_final, rd.name), ctl3)
    if log:
        log(f"  reading {rd.name}: {time.perf_counter() - t0:.1f} s")
    return out


def _table4(rs: RunSet) -> dict:
    out = {}
    for name, runs in rs.runs.items():
        sts = {ax: stat(runs, lambda s, ax=ax: s["max_abs_error"][ax]) for ax in AXES}
        row = {ax: sts[ax]["median"] for ax in AXES}
        row["band_5_95"] = {ax: (None if sts[ax]["median"] is None
                                 else [sts[ax]["p5"], sts[ax]["p95"]]) for ax in AXES}
        row["runs"] = len(runs)
        row["diverged_runs"] = sts["x"]["diverged"]
        row["diverged_at"] = sts["x"]["diverged_at"]
        out[name] = row
    return out


_CONTROL_TEXT = {"no_wind": "without wind", "mass_fixed": "with m_hat fixed at the true payload",
                 "rate_form": "with the other q, r rate stage"}


def _why_row(name, row, paper, controls: dict) -> str:
    """Why a Table 4 row differs from the paper's, axis by axis, citing the control runs."""
    if row["x"] is None:
        return f"{name}: {row['diverged_at'][0]} on every seed; no numbers to compare"
    close, parts = [], []
    for ax in AXES:
        v, p = row[ax], paper[ax]
        if v is None:
            parts.append(f"{ax}: diverged")
            continue
        if not v > 0:
            parts.append(f"{ax}: no error in the window")
            continue
        gap = abs(math.log(v / p))
        if gap <= math.log(_OFF_BY):
            close.append(ax)
            continue
        cands = []
        for cname, tab in controls.items():
            if ax != "psi" and cname == "rate_form":
                continue
            c = tab.get(name, {}).get(ax)
            if c is not None and c > 0:
                cands.append((abs(math.log(c / p)), cname, c))
        txt = f"{ax} {v:.3g} vs paper {p:.3g} ({v / p:.2g}x)"
        if cands:
            txt += ": " + ", ".join(f"{_CONTROL_TEXT[c]} {val:.3g}" for _, c, val in
                                    sorted(cands, key=lambda t: t[1]))
            best = min(cands)
            if best[0] < 0.5 * gap:
                txt += (f" -> cause: control '{best[1]}' ({_CONTROL_TEXT[best[1]]}) brings it "
                        f"to {best[2] / p:.2g}x the paper's")
            else:
                txt += " -> no control run closes the gap"
        parts.append(txt)
    head = f"{name}: " + (f"{', '.join(close)} within {_OFF_BY:g}x of the paper" if close
                          else "every axis off by more than " + f"{_OFF_BY:g}x")
    return head + ("; " + "; ".join(parts) if parts else "")


def _one_reading(rd, seeds, t_final, log, cache) -> dict:
    runs = _reading_runs(rd, seeds, t_final, log, cache)
    rs1, ctl1 = runs[1]
    t4 = _table4(rs1)
    ctl_t4 = {c: _table4(ctl1[c]) for c in ("no_wind", "mass_fixed", "rate_form")}
    paper = PAPER[1]["table4_max_abs_error"]
    claims = []
    for n in (1, 2, 3):
        rs, ctl = runs[n]
        claims += claims_from_runsets(rs, ctl)
    why_t4 = {name: _why_row(name, row, paper[name], ctl_t4) for name, row in t4.items()
              if name in paper}
    return {"description": rd.description, "assumptions": list(rd.assumptions),
            "source": rd.source, "seeds": list(seeds),
            "table4": t4, "controls_table4": ctl_t4, "claims": claims,
            "why": {"table4": why_t4, "claims": {c["id"]: c["why"] for c in claims}}}


def _precheck(rds, runs: int, t_final) -> None:
    """Every scenario of every reading through the pre-run checks (step, window, log_every,
    memory of its largest batch) before anything is allocated."""
    from quadload.checks import check_scenario, check_window

    for rd in rds:
        for n in (1, 2, 3):
            sc = apply_reading(builtin_scenario(n), rd)
            if t_final is not None:
                check_window(sc.window, float(t_final), field=f"scenario {n} window",
                             horizon="--t-final")
            check_scenario(sc, t_final=t_final, runs=runs)


def reproduce(readings=BUILTIN_READINGS, runs: int = DEFAULT_RUNS, seed: int = 1,
              t_final: float | None = None, log=None, reuse=()) -> dict:
    """Table 4 and every claim under each reading, over ``runs`` wind seeds.

    Parameters
    ----------
    readings : sequence of str or str
        Reading names or TOML paths (a comma-separated string is split); all are validated
        before any run.
    runs : int
        Wind seeds ``seed, seed + 1, ...`` per windy scenario (no-wind runs are deterministic
        and run once).
    seed : int
        Base wind seed.
    t_final : float or None
        Shorter horizon (tests); the window is clipped to it.
    log : callable or None
        Receives one progress line per reading.
    reuse : sequence of ScenarioRun
        Runs already made (the report's): a controller's runs are used wherever a reading runs
        exactly that setup on those seeds and horizon. Within the study, a setup two readings
        share (e.g. SMC under ``printed`` and ``printed+composite``) runs once.

    Returns
    -------
    dict
        ``{"paper", "readings": {NAME: {"table4", "claims", "why", ...}}, "settings",
        "wall_time_s"}``; diverged entries are ``None`` with their "diverged at t" texts.

    Example
    -------
    >>> out = reproduce(["project"], runs=1, t_final=2.0)  # doctest: +SKIP
    >>> sorted(out["readings"]["project"]["table4"])  # doctest: +SKIP
    ['ado', 'designed', 'none']
    """
    if int(runs) != runs or runs < 1:
        raise ValueError(f"runs={runs!r} is out of range; valid range: integers >= 1")
    if t_final is not None and not (float(t_final) > 0):
        raise ValueError(f"t_final={t_final!r} is out of range; valid range: (0, inf)")
    rds = load_readings(readings)  # every reading checked before the first run
    _precheck(rds, int(runs), t_final)  # sizes, horizon and memory before the seed list
    seeds = [int(seed) + i for i in range(int(runs))]
    t0 = time.perf_counter()
    out = {"readings": {}}
    cache = _Runs(reuse)
    for rd in rds:
        out["readings"][rd.name] = _one_reading(rd, seeds, t_final, log, cache)
    first = next(iter(out["readings"].values()))
    out["paper"] = {"table4": PAPER[1]["table4_max_abs_error"],
                    "claims": [{"id": c["id"], "claim": c["claim"], "holds": "holds (asserted)"}
                               for c in first["claims"]]}
    out["settings"] = {"readings": [r.name for r in rds], "runs": int(runs), "seed": int(seed),
                       "control_runs": min(int(runs), CONTROL_RUNS), "t_final_s": t_final,
                       "simulated_runs": cache.simulated,
                       "verdicts": list(VERDICTS)}
    out["wall_time_s"] = time.perf_counter() - t0
    return {"paper": out["paper"], "readings": out["readings"], "settings": out["settings"],
            "wall_time_s": out["wall_time_s"]}


# ----------------------------------------------------------------------------- rendering
def _cell(v, row) -> str:
    if v is not None:
        return f"{v:.4g}"
    at = row["diverged_at"][0] if row["diverged_at"] else "diverged"
    return at.split(" (")[0]  # "diverged at 19.47 s"; the cause is listed under the table


def _mark(h) -> str:
    return h.upper()


def table_lines(data) -> list:
    """Table 4 side by side: the paper, then each reading (medians over the seeds)."""
    names = list(data["readings"])
    lines = [f"{'controller':<11}{'axis':<5}{'paper':>9}" + "".join(f"{n[:22]:>24}"
                                                                   for n in names)]
    for ctrl, prow in data["paper"]["table4"].items():
        for ax in AXES:
            cells = []
            for n in names:
                row = data["readings"][n]["table4"].get(ctrl)
                if row is None:
                    cells.append("n/a")
                    continue
                band = row["band_5_95"][ax]
                cells.append(_cell(row[ax], row) + (f" [{band[0]:.2g},{band[1]:.2g}]"
                                               if band and row["runs"] > 1 else ""))
            lines.append(f"{ctrl:<11}{ax:<5}{prow[ax]:>9.4g}" + "".join(f"{c:>24}"
                                                                       for c in cells))
    for n in names:
        for ctrl, row in data["readings"][n]["table4"].items():
            if row["diverged_runs"]:
                lines.append(f"{n}: {ctrl} {row['diverged_runs']}/{row['runs']} seeds "
                             f"diverged, first {row['diverged_at'][0]}")
    return lines


def claim_lines(data) -> list:
    """Each claim's verdict under each reading, with seeds, holds fraction and the flags."""
    lines = []
    names = list(data["readings"])
    for i, pc in enumerate(data["paper"]["claims"]):
        lines.append(f"[{pc['id']}] {pc['claim']}")
        for n in names:
            c = data["readings"][n]["claims"][i]
            hf = "n/a" if c["holds_fraction"] is None else f"{c['holds_fraction']:.2f}"
            flag = ", SEED-DEPENDENT" if c["seed_dependent"] else ""
            lines.append(f"    {n:<20} {_mark(c['holds']):<20} seeds {c['seeds']}, holds on "
                         f"{hf} of them{flag}")
    return lines


def text_lines(data) -> list:
    """The whole study as text lines (terminal and report)."""
    lines = ["Table 4 (max |error| over 10-40 s, medians [5 %, 95 %] over "
             f"{data['settings']['runs']} seed(s) from {data['settings']['seed']}):"]
    lines += table_lines(data) + ["", "Verdicts:"] + claim_lines(data) + [""]
    for n, r in data["readings"].items():
        lines.append(f"Why it differs, reading {n}:")
        lines += ["  " + ln for ln in why_lines(r)] + [""]
    return lines


def why_lines(reading) -> list:
    """Why one reading's Table 4 rows and verdicts differ from the paper's: a line per row,
    then per claim its verdict with the evidence, the correction and the reason (terminal and
    report)."""
    lines = [f"Table 4 {w}" for w in reading["why"]["table4"].values()]
    for c in reading["claims"]:
        lines.append(f"[{c['id']}] {_mark(c['holds'])}: {c['evidence']}")
        if c.get("correction"):
            lines.append(f"[{c['id']}] correction: {c['correction']}")
        if c["why"]:
            lines.append(f"[{c['id']}] why it differs: {c['why']}")
    return lines


def reading_verdicts(data, claim_id: str) -> str:
    """"project HOLDS (1.00), printed ..." for one claim: its verdict and holds fraction under
    each reading."""
    cells = []
    for n, r in data["readings"].items():
        c = next((c for c in r["claims"] if c["id"] == claim_id), None)
        if c is None:
            cells.append(f"{n} n/a")
            continue
        hf = "n/a" if c["holds_fraction"] is None else f"{c['holds_fraction']:.2f}"
        cells.append(f"{n} {_mark(c['holds'])} ({hf} of {c['seeds']} seeds)")
    return ", ".join(cells)


def reading_lines(data) -> list:
    """The readings' files, descriptions and assumptions (the report's assumption page)."""
    lines = []
    for n, r in data["readings"].items():
        lines.append(f"{n} ({r['source']}): {r['description']}")
        lines += [f"    - {a}" for a in r["assumptions"]]
    return lines
