"""The reproduction study: Table 4 and every claim of the paper under each reading, over seeds,
by one verdict rule, with the causes a factorial control shows, the baselines as configured and
as tuned, and the open choices that flip a verdict.

For each reading (:mod:`quadload.readings`) :func:`reproduce` runs, on the same seeds:

* each scenario's main runs and its factorial control (:func:`analysis.study.experiment.factorial`):
  Scenario 1 wind x mass law x rate stage, Scenario 2 (no wind: one run) observers x initial
  condition, Scenario 3 wind x payload change x drag form; the cells the why lines cite keep
  their names (``no_wind``, ``mass_fixed``, ``rate_form``, ``observer_off``,
  ``smc_constant_payload``);
* the baselines tuned by :data:`analysis.study.experiment.TUNING` (training seeds of their own) and
  every claim against a baseline re-evaluated with the tuned ones on the main seeds;

and, for the first reading, the sensitivity table (:func:`analysis.study.experiment.sensitivity`).
A setup that two readings or two experiments share runs once.

The result is one :class:`ReproductionRecord` (its ``to_json()`` is the JSON of ``quadload
reproduce``): ``{"paper": {...}, "readings": {NAME: ReadingRecord {"table4": {CONTROLLER: {"x",
"y", "z", "psi", ...}}, "claims": [ClaimRecord, ...], "why": {...}, "factorial": {...},
"vs_tuned_baselines": {...}}}, "settings": {...}, "sensitivity": {...}, "wall_time_s"}``.
:func:`analysis.report.study_text.text_lines` renders it for the terminal and the report's
Reproduction chapter.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from analysis.study.claims import (
    AXES,
    BOOT_SEED,
    CI_LEVEL,
    N_BOOT,
    PAPER,
    VERDICT_RULE,
    VERDICTS,
    RunSet,
    claims_from_runsets,
    runset,
    scenario_info,
    stat,
)
from analysis.study.experiment import (
    cell_runs,
    factorial,
    reading_scenario,
    sensitivity,
    start_state,
    tune_baselines,
    tuned_scenario,
)
from quadload.readings import BUILTIN_READINGS, load_readings
from quadload.records import ABSENT, Record
from quadload.scenarios import ScenarioRun
from quadload.simulate import simulate

__all__ = ["reproduce", "ReproductionRecord", "ReadingRecord", "STEPS", "DEFAULT_RUNS"]


@dataclass(frozen=True)
class ReadingRecord(Record):
    """The study under one reading (``reproduce(...)["readings"][NAME]``).

    Attributes
    ----------
    description, source : str
        What the reading is and where it is defined.
    assumptions : list of str
        Its assumptions.
    seeds : list of int
        The main runs' wind seeds.
    table4 : dict
        Per controller of Scenario 1: the median over seeds of each axis' maximum error
        (x, y, z [m], psi [rad]) or None, ``band_5_95``, ``runs``, ``diverged_runs``,
        ``diverged_at``.
    controls_table4 : dict
        The same for the control runs ``no_wind``, ``mass_fixed``, ``rate_form``.
    claims : list of ClaimRecord
        Every claim with its verdict (and its factorial causes with the ``causes`` step).
    why : dict
        ``{"table4": {CONTROLLER: text}, "claims": {ID: text}}``.
    factorial : dict
        Per scenario number (a string) the factorial control (its RunSets left out).
    vs_tuned_baselines : dict, optional
        Every claim against a baseline with the baselines as configured and as tuned
        (the ``tuning`` step, for the readings tuned under).
    """

    description: str
    assumptions: list
    source: str
    seeds: list
    table4: dict
    controls_table4: dict
    claims: list
    why: dict
    factorial: dict
    vs_tuned_baselines: dict = ABSENT


@dataclass(frozen=True)
class ReproductionRecord(Record):
    """The reproduction study (:func:`reproduce`; ``quadload reproduce --json``).

    Attributes
    ----------
    paper : dict
        The paper's Table 4 and its claims (each asserted to hold).
    readings : dict of str to ReadingRecord
        The study under each reading, in the order given.
    settings : dict
        Readings, seeds, horizon, runs simulated, verdict rule, steps, bootstrap.
    sensitivity : dict, optional
        Each claim's verdict under each open choice (the ``sensitivity`` step).
    wall_time_s : float
        Wall time of the study [s].
    files : list of str, optional
        The files the command line wrote (``quadload reproduce --out``).
    """

    paper: dict
    readings: dict
    settings: dict
    sensitivity: dict = ABSENT
    wall_time_s: float = field(kw_only=True)
    files: list = ABSENT

DEFAULT_RUNS = 20
_OFF_BY = 2.0  # a Table 4 entry more than this factor from the paper's gets a cause


_MAX_BATCH = 64  # runs per simulate call: enough to keep both threads busy, logs bounded


def _batch(sc, runs: list, t_final, start="rest") -> list:
    """The summaries of ``runs`` (``[(ControllerConfig, MassSchedule or None, seed)]``) under
    the setup of ``sc``, in ``simulate`` calls of at most ``_MAX_BATCH`` runs (a run's numbers do
    not depend on the batch it is in); ``start``: ``"rest"`` (the paper's zero state) or
    ``"reference"`` (:func:`analysis.study.experiment.start_state`)."""
    q0, qd0 = start_state(sc) if start == "reference" else (None, None)
    tf = float(t_final)
    win = (min(sc.window[0], tf), min(sc.window[1], tf))
    out = []
    for k in range(0, len(runs), _MAX_BATCH):
        part = runs[k:k + _MAX_BATCH]
        names = [f"run{i}" for i in range(len(part))]
        res = simulate([c for c, _, _ in part], plant=sc.plant, wind=sc.wind,
                       reference=sc.reference, t_final=tf, dt=sc.dt,
                       seeds=[sd for _, _, sd in part],
                       mass_schedule=[m or sc.mass_schedule for _, m, _ in part],
                       log_every=sc.log_every, window=win, labels=names,
                       thrust_model=sc.thrust_model, q0=q0, qd0=qd0)
        sc2 = sc.with_overrides(controllers={n: c for n, (c, _, _) in zip(names, part)})
        rs = runset(ScenarioRun(scenario=sc2, result=res, names=names, seeds=[None]))
        out += [rs.runs[n][0] for n in names]
    return out


def _main(sc) -> dict:
    return {n: (c, None) for n, c in sc.controllers.items()}


class _Runs:
    """Run summaries by what was run, one per (setup, controller, payload schedule, seed): a run
    made once serves every reading, experiment and seed set that asks for it, and a scenario run
    made elsewhere (the report's) can be handed in. The runs missing from a request (or from a
    :meth:`prefetch` of many) are simulated together, one batch per setup."""

    def __init__(self, reuse=()):
        self.store = {}
        self.simulated = 0  # runs simulated here (not reused)
        for run in reuse:
            tf = float(run.result.meta["t_final"])
            rs = runset(run)
            setup = self._setup(run.scenario, tf, "rest")
            for n in run.names:
                cfg = run.scenario.controllers[n]
                for sd, summ in zip(run.seeds, rs.runs[n]):
                    self.store[self._key(setup, run.scenario, cfg, None, sd)] = summ

    @staticmethod
    def _setup(sc, tf, start):
        return (sc.number, sc.plant, sc.wind, sc.reference, sc.dt, sc.window, sc.log_every,
                sc.thrust_model, sc.mass_schedule, float(tf), start)

    @staticmethod
    def _key(setup, sc, cfg, sched, seed):
        return (setup, cfg, sched or sc.mass_schedule, int(seed))

    def prefetch(self, requests) -> None:
        """Simulate every run the ``requests`` (``(sc, variants, seeds, t_final, start)``, as
        :meth:`get` takes them) need and the store lacks, one batch per setup.

        Parameters
        ----------
        requests : iterable of tuple
        """
        todo = {}  # setup -> (sc, tf, start, {key: (cfg, sched, seed)})
        for sc, variants, seeds, t_final, start in requests:
            tf = sc.t_final if t_final is None else float(t_final)
            setup = self._setup(sc, tf, start)
            group = todo.setdefault(setup, (sc, tf, start, {}))[3]
            for c, m in variants.values():
                for sd in seeds:
                    key = self._key(setup, sc, c, m, sd)
                    if key not in self.store:
                        group.setdefault(key, (c, m, int(sd)))
        for sc, tf, start, group in todo.values():
            if not group:
                continue
            summaries = _batch(sc, list(group.values()), tf, start)
            self.simulated += len(group)
            self.store.update(zip(group, summaries))

    def get(self, sc, variants: dict, seeds, t_final=None, label="", start="rest") -> RunSet:
        """A RunSet of ``variants`` x ``seeds``; the missing runs simulated in one batch."""
        self.prefetch([(sc, variants, seeds, t_final, start)])
        tf = sc.t_final if t_final is None else float(t_final)
        setup = self._setup(sc, tf, start)
        win = (min(sc.window[0], tf), min(sc.window[1], tf))
        runs = {n: [self.store[self._key(setup, sc, c, m, sd)] for sd in seeds]
                for n, (c, m) in variants.items()}
        return RunSet(seeds=list(seeds), runs=runs, info=scenario_info(sc, win, label))


def _reading_runs(rd, seeds, t_final, log, cache: _Runs, causes: bool = True) -> dict:
    """Every run of one reading: {scenario: (RunSet, {control: RunSet}, factorial or None)}.

    The control runs are cells of the factorial (:func:`analysis.study.experiment.factorial`), on
    the main runs' seeds (a windless one runs once and stands for every seed); without ``causes``
    only the cells the why lines cite run.
    """
    out = {}
    t0 = time.perf_counter()
    for n in (1, 2, 3):
        sc = reading_scenario(n, rd)
        sd = seeds if sc.wind is not None else seeds[:1]  # no wind: deterministic, one run
        fac = factorial(n, sc, sd, t_final, cache) if causes else None

        def cell(*lv, n=n, sc=sc, sd=sd, fac=fac):
            if fac is not None:
                return fac["runsets"][tuple(lv)]
            return cell_runs(n, sc, tuple(lv), sd, t_final, cache, ", ".join(lv))

        main = cache.get(sc, _main(sc), sd, t_final, rd.name)
        if n == 1:
            ctl = {"mass_fixed": cell("on", "fixed at the true payload", "as read"),
                   "no_wind": cell("off", "as read", "as read"),
                   "rate_form": cell("on", "as read", "other")}
        elif n == 2:
            ctl = {"observer_off": cell("off", "at rest")}
        else:
            const = cell("on", "constant", "as read")
            ctl = {"smc_constant_payload": RunSet(seeds=const.seeds,
                                                  runs={"smc": const.runs["smc"]},
                                                  info=const.info),
                   "no_wind": cell("off", "schedule", "as read")}
        out[n] = (main, ctl, fac)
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
                txt += (f" -> closest: control '{best[1]}' ({_CONTROL_TEXT[best[1]]}) brings "
                        f"it to {best[2] / p:.2g}x the paper's (one control; the claims' "
                        "causes come from the factorial)")
            else:
                txt += " -> no control run closes the gap"
        parts.append(txt)
    head = f"{name}: " + (f"{', '.join(close)} within {_OFF_BY:g}x of the paper" if close
                          else "every axis off by more than " + f"{_OFF_BY:g}x")
    return head + ("; " + "; ".join(parts) if parts else "")


def _strip(fac: dict) -> dict:
    """The factorial's JSON part (its RunSets stay out)."""
    return {k: v for k, v in fac.items() if k != "runsets"}


def _vs_tuned(rd, seeds, t_final, cache, tuning, claims) -> dict:
    """Every claim against a baseline, with the baselines as configured and as tuned, on the
    main seeds (held out from the tuning)."""
    base = {c["id"]: c for c in claims}
    rows = []
    for n in (1, 3):
        sc = tuned_scenario(reading_scenario(n, rd), tuning)
        tuned = [k for k in sc.controllers if k in tuning["baselines"]]
        rs = cache.get(sc, _main(sc), seeds, t_final, "baselines tuned")
        for c in claims_from_runsets(rs):
            who = {p.get("comparator") for p in c["parts"]} | {p["subject"] for p in c["parts"]}
            if not who & set(tuned):
                continue
            rows.append({"id": c["id"], "baselines": sorted(who & set(tuned)),
                         "as_configured": _brief(base[c["id"]]), "as_tuned": _brief(c),
                         "flips": c["holds"] != base[c["id"]]["holds"],
                         "effects_tuned": c["effects"]})
    gains = {k: {kk: vv for kk, vv in v.items() if kk != "config"}
             for k, v in tuning["baselines"].items()}
    return {"procedure": tuning["procedure"], "gains": gains, "claims": rows}


def _brief(c: dict) -> dict:
    return {k: c[k] for k in ("holds", "headline", "holds_fraction", "holds_fraction_ci",
                              "decided", "undecided", "seeds")}


def _with_causes(c, fac: dict):
    """Claim ``c`` with its causes from the factorial ``fac`` of its scenario."""
    f = fac["claims"][c["id"]]
    return c.replace(causes=f["causes"], interactions=f["interactions"],
                     cause_target=f["target"], causes_seeds=fac["seeds"])


def _one_reading(rd, seeds, t_final, log, cache, steps, tuning_seeds=None, tune=True) -> tuple:
    """(ReadingRecord, the baselines' tuning or None) of reading ``rd``."""
    runs = _reading_runs(rd, seeds, t_final, log, cache, causes="causes" in steps)
    rs1, ctl1, _ = runs[1]
    t4 = _table4(rs1)
    ctl_t4 = {c: _table4(ctl1[c]) for c in ("no_wind", "mass_fixed", "rate_form")}
    paper = PAPER[1]["table4_max_abs_error"]
    claims, factorials = [], {}
    for n in (1, 2, 3):
        rs, ctl, fac = runs[n]
        cl = claims_from_runsets(rs, ctl)
        if fac is not None:
            factorials[n] = _strip(fac)
            cl = [_with_causes(c, fac) for c in cl]
        claims += cl
    why_t4 = {name: _why_row(name, row, paper[name], ctl_t4) for name, row in t4.items()
              if name in paper}
    tuning, vs_tuned = None, ABSENT
    if "tuning" in steps and tune:
        tuning = tune_baselines(rd, seeds[0], t_final, cache, tuning_seeds)
        vs_tuned = _vs_tuned(rd, seeds, t_final, cache, tuning, claims)
    out = ReadingRecord(
        description=rd.description, assumptions=list(rd.assumptions), source=rd.source,
        seeds=list(seeds), table4=t4, controls_table4=ctl_t4, claims=claims,
        why={"table4": why_t4, "claims": {c["id"]: c["why"] for c in claims}},
        factorial={str(n): f for n, f in factorials.items()}, vs_tuned_baselines=vs_tuned)
    return out, tuning


STEPS = ("causes", "tuning", "sensitivity")


def _precheck(rds, runs: int, t_final) -> None:
    """Every scenario of every reading through the pre-run checks (step, window, log_every,
    memory of its largest batch) before anything is allocated."""
    from quadload.checks import check_scenario, check_window

    for rd in rds:
        for n in (1, 2, 3):
            sc = reading_scenario(n, rd)
            if t_final is not None:
                check_window(sc.window, float(t_final), field=f"scenario {n} window",
                             horizon="--t-final")
            check_scenario(sc, t_final=t_final, runs=runs)


def reproduce(readings=BUILTIN_READINGS, runs: int = DEFAULT_RUNS, seed: int = 1,
              t_final: float | None = None, log=None, reuse=(), skip=(),
              tuning_seeds: int | None = None,
              tuning_readings: int | None = None) -> ReproductionRecord:
    """Table 4 and every claim under each reading, over ``runs`` wind seeds, with factorial
    causes, tuned baselines and the sensitivity of every verdict to the open choices.

    Parameters
    ----------
    readings : sequence of str or str
        Reading names or TOML paths (a comma-separated string is split); all are validated
        before any run.
    runs : int
        Wind seeds ``seed, seed + 1, ...`` of every windy run, main and control alike (no-wind
        runs are deterministic and run once).
    seed : int
        Base wind seed.
    t_final : float or None
        Shorter horizon (tests); the window is clipped to it.
    log : callable or None
        Receives one progress line per reading.
    reuse : sequence of ScenarioRun
        Runs already made (the report's): a controller's runs are used wherever a reading runs
        exactly that setup on those seeds and horizon. Within the study, a setup two readings
        or two experiments share runs once.
    skip : sequence of str
        Experiments left out, of :data:`STEPS` (``"causes"``: the factorial beyond the cells
        the why lines cite; ``"tuning"``: tuned baselines and ``vs_tuned_baselines``;
        ``"sensitivity"``: the table of open choices, which needs ``"tuning"`` for its
        "baselines tuned" column).
    tuning_seeds : int, optional
        Training seeds of the tuning (default ``analysis.study.experiment.TUNING``'s; tests use
        fewer).
    tuning_readings : int, optional
        Tune the baselines under only the first ``tuning_readings`` readings (default: every
        reading; the report's quick preview tunes under the first only). The others get no
        ``vs_tuned_baselines``; ``settings["tuned_readings"]`` names the tuned ones.

    Returns
    -------
    ReproductionRecord
        ``{"paper", "readings": {NAME: ReadingRecord {"table4", "claims", "why", "factorial",
        "vs_tuned_baselines", ...}}, "settings", "sensitivity", "wall_time_s"}``; diverged
        entries are ``None`` with their "diverged at t" texts.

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
    if isinstance(skip, str):
        skip = [k.strip() for k in skip.split(",") if k.strip()]
    bad = sorted(set(skip) - set(STEPS))
    if bad:
        raise ValueError(f"skip={bad!r} is not valid; valid values: {list(STEPS)}")
    steps = [k for k in STEPS if k not in skip]
    if tuning_readings is not None and (int(tuning_readings) != tuning_readings
                                        or tuning_readings < 1):
        raise ValueError(f"tuning_readings={tuning_readings!r} is out of range; valid range: "
                         "integers >= 1")
    rds = load_readings(readings)  # every reading checked before the first run
    _precheck(rds, int(runs), t_final)  # sizes, horizon and memory before the seed list
    seeds = [int(seed) + i for i in range(int(runs))]
    t0 = time.perf_counter()
    readings = {}
    cache = _Runs(reuse)
    tunings = {}
    n_tune = len(rds) if tuning_readings is None else int(tuning_readings)
    for i, rd in enumerate(rds):
        readings[rd.name], tunings[rd.name] = _one_reading(
            rd, seeds, t_final, log, cache, steps, tuning_seeds, tune=i < n_tune)
    first = next(iter(readings.values()))
    sens = ABSENT
    if "sensitivity" in steps and tunings[rds[0].name] is not None:
        sens = sensitivity(rds[0], first["claims"], seeds, t_final, cache,
                           tunings[rds[0].name])
    paper = {"table4": PAPER[1]["table4_max_abs_error"],
             "claims": [{"id": c["id"], "claim": c["claim"], "holds": "holds (asserted)"}
                        for c in first["claims"]]}
    settings = {"readings": [r.name for r in rds], "runs": int(runs), "seed": int(seed),
                "control_runs": int(runs), "t_final_s": t_final,
                "simulated_runs": cache.simulated, "verdicts": list(VERDICTS),
                "tuned_readings": [n for n, t in tunings.items() if t is not None],
                "verdict_rule": dict(VERDICT_RULE), "steps": steps,
                "bootstrap": {"resamples": N_BOOT, "seed": BOOT_SEED, "level": CI_LEVEL}}
    return ReproductionRecord(paper=paper, readings=readings, settings=settings,
                              sensitivity=sens, wall_time_s=time.perf_counter() - t0)
