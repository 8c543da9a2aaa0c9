"""The paper's claims about Scenarios 1-3, checked over wind seeds by one verdict rule.

A claim is made of **parts**, each evaluated seed by seed:

* a comparison "A is smaller than B" on one metric (:func:`compare_part`): on a seed where A
  (the subject) diverged it is lost, whatever B did; where only B diverged it is
  ``"comparator diverged"`` (undecided, counted, never a win); a tie is lost; a "markedly"
  comparison needs the ratio A/B below ``VERDICT_RULE["markedly"]``. Each comparison also
  reports its **effect** (:func:`effect`): the geometric mean over seeds of the paired ratio
  A/B with a bootstrap interval;
* a condition on one controller's runs (:func:`condition_part`), e.g. "SMC fails to track".

**The verdict rule** (:func:`verdict`): on each seed the claim holds (every part won), does not
hold (a part lost) or is undecided (no part lost, a comparator diverged). The headline comes
from the fraction of decided seeds on which it holds against the declared thresholds of
:data:`VERDICT_RULE` (``holds``, ``does_not_hold``), with its 95 % Wilson interval
(``holds_fraction_ci``); undecided seeds are counted in the headline. Every part of a claim
rests on the same seeds. The per-controller median and 5-95 % band of every metric are shown,
and diverged runs as "diverged at t (reason)", never as numbers.

Causes come from factorial control runs (:func:`factorial_causes`): each candidate factor
toggled alone and in pairs on the same seeds, the effect on the claim's per-seed outcome with a
bootstrap interval; a factor is named a cause only when toggling it alone changes the outcome.

The claim functions read :class:`RunSet` objects, plain run summaries (the dicts of
:func:`quadload.scenarios.controller_summary`), so the logic is tested on hand-built ones;
:func:`runset` makes one from a scenario run. Optional control runs (other RunSets) feed the
``why`` line of each claim.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import binomtest

from quadload.records import ABSENT, Record
from quadload.scenarios import ScenarioRun

__all__ = ["PAPER", "ClaimRecord", "RunSet", "runset", "scenario_info", "compare_part",
           "condition_part", "verdict", "scenario_json", "check_claims", "claims_from_runsets",
           "summaries", "stat",
           "VERDICTS", "VERDICT_RULE", "TRACK_TOL_M", "effect", "seed_verdicts", "headline",
           "wilson_interval", "bootstrap_mean", "factorial_causes", "fraction_label"]

# Table 4 of the paper: maximum tracking errors of Scenario 1 (m, m, m, rad)
PAPER = {
    1: {"table4_max_abs_error": {
        "designed": {"x": 0.0493, "y": 0.0814, "z": 0.0123, "psi": 0.0021},
        "ado": {"x": 0.6267, "y": 0.7447, "z": 0.2543, "psi": 0.0689},
        "none": {"x": 1.6932, "y": 3.7352, "z": 0.1548, "psi": 0.3642}}},
    2: {"figures": "Fig. 6 (mass estimation error), Fig. 7 (altitude error): qualitative"},
    3: {"figures": "Figs. 8-11 (swing, tracking, errors, estimates): qualitative"},
}
AXES = ("x", "y", "z", "psi")
TRACK_TOL_M = 0.2  # "tracks the trajectory": max position error over the window below this
MASS_TOL = 0.05  # "estimates the mass": |m_L - m_hat| below this fraction of the final mass
VERDICTS = ("holds", "partly", "does not hold", "undecided")
CI_LEVEL = 0.95
#: The one verdict rule: a claim holds on a seed when every part is won; over the decided seeds
#: it "holds" when it holds on at least ``holds`` of them, "does not hold" at most
#: ``does_not_hold``, "partly" between; ``markedly`` is the ratio of the subject's metric to
#: the comparator's below which a seed counts as "markedly lower"; ``interval``: the holds
#: fraction's interval.
VERDICT_RULE = {"holds": 0.8, "does_not_hold": 0.2, "markedly": 0.8, "level": CI_LEVEL,
                "interval": "Wilson score"}
N_BOOT = 2000  # bootstrap resamples of every effect interval
BOOT_SEED = 20240  # resampling seed: the same runs give the same intervals


# ----------------------------------------------------------------------------- claims
@dataclass(frozen=True)
class ClaimRecord(Record):
    """One claim of the paper with its verdict over seeds (:func:`claims_from_runsets`).

    Attributes
    ----------
    id, claim : str
        The claim's key and its text.
    holds : str
        One of :data:`VERDICTS`, by the one rule (:func:`verdict`).
    seeds, decided, undecided, holds_count : int
        Seeds in all, decided, undecided (every comparator diverged), and those it holds on.
    holds_fraction : float or None
        ``holds_count / decided`` (None when no seed decided).
    holds_fraction_ci : list or None
        Its interval (:data:`VERDICT_RULE`'s ``interval`` at ``level``).
    seed_dependent : bool
        The decided seeds disagree.
    per_seed_verdicts : list
        ``"holds"``, ``"does not hold"`` or None per seed.
    comparator_diverged : list
        The parts' diverged comparators.
    verdict_rule : dict
        The rule the verdict was taken by.
    headline : str
        "HOLDS on 17/18 decided seeds (...)".
    parts : list of dict
        The comparisons and conditions the verdict is made of.
    effects : list of dict
        Each comparison's effect with its bootstrap interval.
    evidence, why : str
        The verdict with every part's numbers; what the control runs say.
    controls : list of str
        The control runs the ``why`` cites.
    correction : str, optional
        How the claim is restated where the paper's form cannot be tested as printed.
    causes, interactions, cause_target, causes_seeds : optional
        From the factorial control (:func:`analysis.study.experiment.factorial`): each factor's
        effect alone, the pairwise interactions, what the causes are of, and on how many seeds.
    """

    id: str
    claim: str
    holds: str
    seeds: int
    decided: int
    undecided: int
    holds_count: int
    holds_fraction: float
    holds_fraction_ci: list
    seed_dependent: bool
    per_seed_verdicts: list
    comparator_diverged: list
    verdict_rule: dict
    headline: str
    parts: list
    effects: list
    evidence: str
    why: str
    controls: list
    correction: str = ABSENT
    causes: list = ABSENT
    interactions: list = ABSENT
    cause_target: str = ABSENT
    causes_seeds: int = ABSENT


# ----------------------------------------------------------------------------- run sets
@dataclass
class RunSet:
    """The summaries of one scenario's runs: ``runs[controller][k]`` for seed ``seeds[k]``.

    ``info`` holds scenario facts the claims need: ``number``, ``window``, ``switch_times``,
    ``masses`` (payload schedule), ``wind`` (bool), ``label`` (what the set is, for evidence).
    """

    seeds: list
    runs: dict
    info: dict = field(default_factory=dict)

    def has(self, *names) -> bool:
        """Whether every controller of ``names`` has runs in the set."""
        return all(n in self.runs for n in names)


def _extra(run: ScenarioRun, i: int) -> dict:
    """Numbers of run ``i`` beyond the summary that the why-lines quote."""
    r = run.result
    rows = r.valid_rows(i)
    if rows < 1 or not all(k in r.layout for k in ("ubar_la", "m_hat", "d_hat_xi")):
        return {}  # a controller without the paper's diagnostics
    w2 = np.sum(r.series("ubar_la")[i, :rows] ** 2, axis=1)
    return {"m_hat_end": float(r.series("m_hat")[i, rows - 1, 0]),
            "d_hat_z_end": float(r.series("d_hat_xi")[i, rows - 1, 2]),
            "ubar_la_sq_median": float(np.median(w2))}


def runset(run: ScenarioRun, names=None, label: str = "") -> RunSet:
    """The :class:`RunSet` of ``run`` (optionally only the controllers ``names``).

    Parameters
    ----------
    run : ScenarioRun
    names : list of str, optional
        Controllers to keep.
    label : str
        A label for the set.

    Returns
    -------
    RunSet
    """
    sc = run.scenario
    out = {}
    for n in (run.names if names is None else names):
        out[n] = []
        for i in run.runs_of(n):
            s = dict(run.summary(i))
            s["extra"] = _extra(run, i)
            ctrl = sc.controllers[n]  # a user's controller may have no gains and no mass law
            s["gamma2"] = getattr(getattr(ctrl, "gains", None), "gamma2", None)
            s["mass_law"] = getattr(ctrl, "mass_law", None)
            out[n].append(s)
    return RunSet(seeds=list(run.seeds), runs=out,
                  info=scenario_info(sc, tuple(run.result.window), label))


def scenario_info(sc, window, label: str = "") -> dict:
    """The scenario facts a :class:`RunSet` carries (see its ``info``).

    Parameters
    ----------
    sc : Scenario
    window : (float, float)
        The metric window [s].
    label : str
        A label.

    Returns
    -------
    dict
    """
    return {"number": sc.number, "window": tuple(window),
            "switch_times": list(sc.mass_schedule.switch_times),
            "masses": list(sc.mass_schedule.masses), "wind": sc.wind is not None,
            "m_q": sc.plant.m_q, "g": sc.plant.g, "label": label}


# ----------------------------------------------------------------------------- statistics
def _finished(s) -> bool:
    return s["status"] == "finished"


def _div_text(s) -> str:
    """"diverged at t s (cause)" from a summary's status, time and reason."""
    cause = re.sub(r"\s*at t = [-+0-9.eE]+ s$", "", str(s.get("reason", "")))
    cause = re.sub(r"^diverged:\s*", "", cause) or "diverged"
    return f"diverged at {s['t_end_s']:.4g} s ({cause})"


def stat(summaries, metric) -> dict:
    """Median and 5-95 % band of ``metric(summary)`` over the finished runs; diverged ones listed.

    Parameters
    ----------
    summaries : list of dict
        Run summaries.
    metric : callable
        ``metric(summary) -> float``.

    Returns
    -------
    dict
        ``{"median", "p5", "p95", "finished", "diverged", "diverged_at"}``; the numbers are
        ``None`` when no run finished (never 0 or inf).
    """
    v = np.array([metric(s) for s in summaries if _finished(s)], dtype=float)
    v = v[np.isfinite(v)]
    div = [s for s in summaries if not _finished(s)]
    out = {"median": None, "p5": None, "p95": None, "finished": int(v.size),
           "diverged": len(div), "diverged_at": [_div_text(s) for s in div]}
    if v.size:
        out.update(median=float(np.median(v)), p5=float(np.percentile(v, 5)),
                   p95=float(np.percentile(v, 95)))
    return out


def _fmt_stat(name, st, unit="") -> str:
    if st["median"] is None:
        return f"{name} {st['diverged_at'][0] if st['diverged_at'] else 'no data'}" + (
            f" (all {st['diverged']} seeds)" if st["diverged"] > 1 else "")
    out = f"{name} {st['median']:.4g}{unit}"
    if st["finished"] > 1:
        out += f" [{st['p5']:.3g}, {st['p95']:.3g}]"
    if st["diverged"]:
        out += (f" ({st['diverged']} seed{'s' if st['diverged'] != 1 else ''} diverged, first "
                f"{st['diverged_at'][0]})")
    return out


# ----------------------------------------------------------------------------- statistics of seeds
def wilson_interval(k: int, n: int, level: float = CI_LEVEL):
    """Wilson score interval of a binomial proportion ``k/n`` (:func:`scipy.stats.binomtest`).

    Parameters
    ----------
    k, n : int
        Successes and trials, ``0 <= k <= n``.
    level : float
        Confidence level.

    Returns
    -------
    list of float or None
        ``[low, high]``; ``None`` when ``n == 0``.
    """
    if n == 0:
        return None
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return [float(ci.low), float(ci.high)]


def bootstrap_mean(values, level: float = CI_LEVEL, n_boot: int = N_BOOT,
                   seed: int = BOOT_SEED):
    """The mean of ``values`` and its percentile-bootstrap interval over resampled seeds.

    Parameters
    ----------
    values : sequence of float
        One value per seed (paired differences, log ratios).
    level : float
        Confidence level of the interval.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling (the same values give the same interval, bit for bit).

    Returns
    -------
    tuple
        ``(mean, [low, high])``; ``(None, None)`` for no values; one value gives ``[v, v]``.
    """
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return None, None
    idx = np.random.default_rng(seed).integers(0, v.size, size=(n_boot, v.size))
    means = v[idx].mean(axis=1)
    a = (1.0 - level) / 2.0
    return float(v.mean()), [float(np.quantile(means, a)), float(np.quantile(means, 1 - a))]


def fraction_label(frac, rule=None) -> str:
    """The verdict word of a holds fraction under ``rule``.

    Parameters
    ----------
    frac : float or None
        Fraction of decided seeds on which the claim holds (``None``: none decided).
    rule : dict, optional
        Thresholds ``holds`` and ``does_not_hold`` (default :data:`VERDICT_RULE`).

    Returns
    -------
    str
        One of :data:`VERDICTS`.
    """
    rule = rule or VERDICT_RULE
    if frac is None:
        return "undecided"
    if frac >= rule["holds"]:
        return "holds"
    if frac <= rule["does_not_hold"]:
        return "does not hold"
    return "partly"


# ----------------------------------------------------------------------------- parts
def _outcome(per_seed) -> str:
    """A part over the seeds, by the verdict rule: won / lost / mixed / undecided."""
    dec = [o for o in per_seed if o in ("won", "lost")]
    if not dec:
        return "undecided"
    return {"holds": "won", "does not hold": "lost", "partly": "mixed"}[
        fraction_label(dec.count("won") / len(dec))]


def _log_ratios(a_runs, b_runs, metric):
    out = []
    for sa, sb in zip(a_runs, b_runs):
        if _finished(sa) and _finished(sb):
            va, vb = float(metric(sa)), float(metric(sb))
            if np.isfinite(va) and np.isfinite(vb) and va > 0 and vb > 0:
                out.append(math.log(va / vb))
    return out


def effect(label, a_name, a_runs, b_name, b_runs, metric, threshold=1.0) -> dict:
    """The paired effect of a comparison: the geometric mean over seeds of
    ``metric(a) / metric(b)`` (both runs finished, both metrics positive) with its
    bootstrap interval (:func:`bootstrap_mean` of the log ratios).

    Parameters
    ----------
    label : str
        The part's label.
    a_name, b_name : str
        Subject and comparator.
    a_runs, b_runs : list of dict
        Their run summaries, seed by seed (the same seeds).
    metric : callable
        Summary -> float.
    threshold : float
        The ratio the part's per-seed test uses (recorded).

    Returns
    -------
    dict
        ``{"part", "subject", "comparator", "ratio", "ci", "pairs", "threshold"}``
        (``ratio`` and ``ci`` ``None`` without a finished pair).
    """
    m, ci = bootstrap_mean(_log_ratios(a_runs, b_runs, metric))
    return {"part": label, "subject": a_name, "comparator": b_name,
            "ratio": None if m is None else math.exp(m),
            "ci": None if ci is None else [math.exp(ci[0]), math.exp(ci[1])],
            "pairs": len(_log_ratios(a_runs, b_runs, metric)), "threshold": float(threshold)}


def compare_part(label, a_name, a_runs, b_name, b_runs, metric, seeds, unit="",
                 threshold: float = 1.0) -> dict:
    """"``a_name`` has a ``metric`` below ``threshold`` times ``b_name``'s", seed by seed.

    A seed on which ``a`` (the subject) diverged is lost, whatever ``b`` did; a seed on which
    only ``b`` diverged is ``"comparator diverged"``: undecided, counted, never a win. A tie is
    lost. ``threshold`` below 1 is "markedly" smaller.

    Parameters
    ----------
    label : str
    a_name, b_name : str
        Subject and comparator.
    a_runs, b_runs : list of dict
        Run summaries seed by seed.
    metric : callable
        Summary -> float.
    seeds : list of int
        The seeds (for the comparator-diverged records).
    unit : str
        Unit in the text.
    threshold : float
        Ratio below which a seed is won (1: smaller; :data:`VERDICT_RULE` ``markedly``).

    Returns
    -------
    dict
        ``{"label", "kind", "subject", "comparator", "per_seed", "outcome", "threshold",
        "stats", "comparator_diverged", "effect", "text"}``.
    """
    per_seed, cdiv = [], []
    for k, (sa, sb) in enumerate(zip(a_runs, b_runs)):
        if not _finished(sa):
            per_seed.append("lost")
        elif not _finished(sb):
            per_seed.append("comparator diverged")
            cdiv.append({"controller": b_name, "seed": seeds[k], "t_s": sb["t_end_s"],
                         "reason": sb["reason"]})
        else:
            per_seed.append("won" if metric(sa) < threshold * metric(sb) else "lost")
    sa, sb = stat(a_runs, metric), stat(b_runs, metric)
    eff = effect(label, a_name, a_runs, b_name, b_runs, metric, threshold)
    out = {"label": label, "kind": "comparison", "subject": a_name, "comparator": b_name,
           "per_seed": per_seed, "outcome": _outcome(per_seed), "threshold": float(threshold),
           "stats": {a_name: sa, b_name: sb}, "comparator_diverged": cdiv, "effect": eff}
    txt = f"{label}: {_fmt_stat(a_name, sa, unit)} vs {_fmt_stat(b_name, sb, unit)}"
    n = per_seed.count("won") + per_seed.count("lost")
    txt += f" -> won on {per_seed.count('won')}/{n} decided seeds"
    if threshold != 1.0:
        txt += f" (won: ratio below {threshold:g})"
    if eff["ratio"] is not None:
        txt += (f", ratio {eff['ratio']:.3g} [{eff['ci'][0]:.3g}, {eff['ci'][1]:.3g}] over "
                f"{eff['pairs']} pair{'s' if eff['pairs'] != 1 else ''}")
    if cdiv:
        txt += (f"; {len(cdiv)} seed{'s' if len(cdiv) != 1 else ''} undecided: comparator "
                "diverged (first at "
                f"{cdiv[0]['t_s']:.4g} s on seed {cdiv[0]['seed']})")
    out["text"] = txt
    return out


def condition_part(label, name, runs, metric, test, on_diverged: bool, seeds, unit="") -> dict:
    """"``test(metric(summary))`` holds for ``name``", seed by seed; a diverged run counts as
    ``on_diverged`` (True for "fails to track", False for "tracks").

    Parameters
    ----------
    label : str
        The part's text.
    name : str
        The controller.
    runs : list of dict
        Its run summaries, one per seed.
    metric : callable
        ``metric(summary) -> float``.
    test : callable
        ``test(value) -> bool``.
    on_diverged : bool
        The outcome of a diverged run.
    seeds : list of int
        The seeds, in the order of ``runs``.
    unit : str
        Unit of the metric, for the text.

    Returns
    -------
    dict
        The part: label, per-seed outcomes, statistics.
    """
    per_seed = []
    for s in runs:
        ok = on_diverged if not _finished(s) else bool(test(metric(s)))
        per_seed.append("won" if ok else "lost")
    st = stat(runs, metric)
    out = {"label": label, "kind": "condition", "subject": name, "per_seed": per_seed,
           "outcome": _outcome(per_seed), "stats": {name: st}, "comparator_diverged": []}
    out["text"] = (f"{label}: {_fmt_stat(name, st, unit)} -> won on "
                   f"{per_seed.count('won')}/{len(per_seed)} seeds")
    return out


def seed_verdicts(parts, n: int) -> list:
    """Per seed: ``"holds"`` (every part won), ``"does not hold"`` (a part lost, e.g. the
    subject diverged) or ``None`` (undecided: no part lost, a comparator diverged).

    Parameters
    ----------
    parts : list of dict
        Parts with ``per_seed`` lists of ``"won"``, ``"lost"``, ``"comparator diverged"``.
    n : int
        Number of seeds; every part must have exactly ``n``.

    Returns
    -------
    list
        ``n`` entries.

    Raises
    ------
    ValueError
        A part on another number of seeds.
    """
    for p in parts:
        if len(p["per_seed"]) != n:
            raise ValueError(f"part {p['label']!r} has {len(p['per_seed'])} seeds, the claim "
                             f"{n}: every part of a claim rests on the same seeds")
    out = []
    for k in range(n):
        oc = [p["per_seed"][k] for p in parts]
        out.append("does not hold" if "lost" in oc else
                   ("holds" if oc and all(o == "won" for o in oc) else None))
    return out


def verdict(parts, seeds, rule=None) -> dict:
    """The one verdict rule: a claim holds or not on each seed (:func:`seed_verdicts`); the
    headline is the fraction of decided seeds on which it holds, against ``rule``'s thresholds.

    Parameters
    ----------
    parts : list of dict
        The claim's parts, all on ``seeds``.
    seeds : list of int
    rule : dict, optional
        Default :data:`VERDICT_RULE`.

    Returns
    -------
    dict
        ``{"holds", "seeds", "decided", "undecided", "holds_count", "holds_fraction",
        "holds_fraction_ci", "seed_dependent", "per_seed_verdicts", "comparator_diverged",
        "verdict_rule", "headline"}``.
    """
    rule = rule or VERDICT_RULE
    n = len(seeds)
    per_seed = seed_verdicts(parts, n)
    dec = [x for x in per_seed if x is not None]
    k = sum(x == "holds" for x in dec)
    frac = k / len(dec) if dec else None
    v = {"holds": fraction_label(frac, rule), "seeds": n, "decided": len(dec),
         "undecided": n - len(dec), "holds_count": k, "holds_fraction": frac,
         "holds_fraction_ci": wilson_interval(k, len(dec), rule["level"]),
         "seed_dependent": len(set(dec)) > 1, "per_seed_verdicts": per_seed,
         "comparator_diverged": [c for p in parts for c in p["comparator_diverged"]],
         "verdict_rule": dict(rule)}
    v["headline"] = headline(v)
    return v


def headline(v: dict) -> str:
    """"HOLDS on 17/18 decided seeds (0.94 [0.74, 0.99]); 2 of 20 undecided (comparator
    diverged)" from a :func:`verdict`.

    Parameters
    ----------
    v : dict
        A :func:`verdict`.

    Returns
    -------
    str
    """
    if not v["decided"]:
        return f"UNDECIDED: no seed of {v['seeds']} decided (every comparator diverged)"
    ci = v["holds_fraction_ci"]
    out = (f"{v['holds'].upper()} on {v['holds_count']}/{v['decided']} decided seeds "
           f"({v['holds_fraction']:.2f} [{ci[0]:.2f}, {ci[1]:.2f}])")
    if v["undecided"]:
        out += f"; {v['undecided']} of {v['seeds']} undecided (comparator diverged)"
    return out


def _claim(cid, text, parts, seeds, *, why="", controls=(), correction="", tag="") -> ClaimRecord:
    v = verdict(parts, seeds)
    ev = v["headline"] + "; " + "; ".join(p["text"] for p in parts)
    out = {"id": cid, "claim": text, **v, "parts": parts,
           "effects": [p["effect"] for p in parts if p["kind"] == "comparison"],
           "evidence": (f"{tag}: " if tag else "") + ev, "why": why,
           "controls": list(controls)}
    if correction:
        out["correction"] = correction
    return ClaimRecord.of(out)


# ----------------------------------------------------------------------------- causes
def factorial_causes(factors, cells, main=None) -> dict:
    """Causes of a claim's outcome from a factorial control, seed by seed.

    Parameters
    ----------
    factors : list of (str, (level_main, level_other))
        Each candidate factor with the main run's level first.
    cells : dict of tuple to list
        For each combination of levels (a tuple in ``factors``' order) the per-seed outcome:
        1 (the claim holds on the seed), 0 (it does not) or None (undecided); every cell on
        the same seeds.
    main : tuple, optional
        The main run's combination (default: every factor at its first level).

    Returns
    -------
    dict
        ``{"causes": [{"factor", "levels", "main_level", "effect_alone", "ci", "pairs",
        "is_cause", "effect_elsewhere"}], "interactions": [{"factors", "effect", "ci",
        "pairs"}]}``: ``effect_alone`` is the mean
        over seeds of (outcome with the factor toggled alone from ``main``) minus (outcome of
        ``main``), with its bootstrap interval; ``is_cause`` when that interval excludes 0.
        The interaction of two factors is the mean of ``y11 - y10 - y01 + y00`` (the others at
        ``main``). ``effect_elsewhere`` gives the same toggle with some other factors away
        from ``main`` (an outcome two factors each suffice for is no factor's "cause" at
        ``main``, and shows here).
    """
    main = tuple(main) if main is not None else tuple(lv[0] for _, lv in factors)

    def toggled(*idx):
        c = list(main)
        for i in idx:
            lv = factors[i][1]
            c[i] = lv[1] if main[i] == lv[0] else lv[0]
        return tuple(c)

    def paired(combos_signs):
        ys = [cells[c] for c, _ in combos_signs]
        out = []
        for k in range(len(ys[0])):
            vals = [y[k] for y in ys]
            if all(v is not None for v in vals):
                out.append(sum(s * v for (_, s), v in zip(combos_signs, vals)))
        return out

    def elsewhere(i):
        """The factor's effect with the other factors at each other combination of levels."""
        others = [j for j in range(len(factors)) if j != i]
        out = []
        for sub in itertools.product((False, True), repeat=len(others)):
            if not any(sub):
                continue  # the main corner: effect_alone
            flip = [j for j, f in zip(others, sub) if f]
            d = paired([(toggled(i, *flip), 1), (toggled(*flip), -1)])
            m, ci = bootstrap_mean(d)
            out.append({"others": {factors[j][0]: toggled(*flip)[j] for j in flip},
                        "effect": m, "ci": ci, "pairs": len(d)})
        return out

    causes, inter = [], []
    for i, (name, levels) in enumerate(factors):
        d = paired([(toggled(i), 1), (main, -1)])
        m, ci = bootstrap_mean(d)
        causes.append({"factor": name, "levels": list(levels), "main_level": main[i],
                       "effect_alone": m, "ci": ci, "pairs": len(d),
                       "is_cause": ci is not None and (ci[0] > 0 or ci[1] < 0),
                       "effect_elsewhere": elsewhere(i)})
    for i in range(len(factors)):
        for j in range(i + 1, len(factors)):
            d = paired([(toggled(i, j), 1), (toggled(i), -1), (toggled(j), -1), (main, 1)])
            m, ci = bootstrap_mean(d)
            inter.append({"factors": [factors[i][0], factors[j][0]], "effect": m, "ci": ci,
                          "pairs": len(d)})
    return {"causes": causes, "interactions": inter}


# ----------------------------------------------------------------------------- metrics
def _err(ax):
    return lambda s: s["max_abs_error"][ax]


def _pos_err(s):
    return max(s["max_abs_error"][a] for a in ("x", "y", "z"))


def _swing(s):
    return max(s["max_swing_rad"].values())


def _dist(ax):
    return lambda s: s.get("disturbance_estimate_rms_error", {}).get(ax, np.nan)


def _mass_final(s):
    return s.get("mass_estimate_error", {}).get("final", np.nan)


def _mass_after(s):
    return s.get("mass_estimate_error", {}).get("max_after_switch", np.nan)


def _med(rs: RunSet, name, metric):
    return stat(rs.runs[name], metric)["median"]


def _g(v, unit=""):
    return "n/a" if v is None else f"{v:.3g}{unit}"


# ----------------------------------------------------------------------------- claims
def _beats(rs, a, others, axes, threshold=1.0):
    return [compare_part(f"{ax} max|e|", a, rs.runs[a], b, rs.runs[b], _err(ax), rs.seeds,
                         " rad" if ax == "psi" else " m", threshold=threshold)
            for ax in axes for b in others]


def _share(rs, nw, name, axes) -> str:
    cells = []
    for ax in axes:
        w, n = _med(rs, name, _err(ax)), _med(nw, name, _err(ax))
        cells.append(f"{ax} n/a" if w is None or n is None or w <= 0 else
                     f"{ax} {_g(n)}/{_g(w)} = {100 * n / w:.0f} %")
    return f"{name} " + ", ".join(cells)


def _claims_s1(rs: RunSet, ctl: dict, tag: str) -> list:
    out = []
    nw, mf = ctl.get("no_wind"), ctl.get("mass_fixed")
    why = []
    if nw is not None and nw.has("designed"):
        why.append("control 'no_wind': without wind the designed errors are " + ", ".join(
            f"{ax} {_g(_med(nw, 'designed', _err(ax)))}" for ax in AXES))
    if mf is not None and mf.has("designed"):
        why.append("control 'mass_fixed' (m_hat fixed at the true payload): designed " + ", ".join(
            f"{ax} {_g(_med(mf, 'designed', _err(ax)))}" for ax in AXES))
    out.append(_claim("s1_designed_best", "The designed disturbance observer gives smaller "
                      "maximum tracking errors than the adaptive observer and no observer "
                      "(Table 4)", _beats(rs, "designed", ["ado", "none"], AXES), rs.seeds,
                      why="; ".join(why), controls=[k for k in ("no_wind", "mass_fixed")
                                                    if k in ctl], tag=tag))
    why = ""
    if nw is not None and nw.has("ado", "none"):
        why = "control 'no_wind': the share of each error that remains without wind: " + \
            "; ".join(_share(rs, nw, c, "xyz") for c in ("ado", "none")) + \
            " (a share near or above 100 % is the controller's own transient, not wind)"
    out.append(_claim("s1_observer_helps", "With a disturbance observer the tracking errors are "
                      "markedly lower than without (Section 5.1)",
                      _beats(rs, "ado", ["none"], "xyz", VERDICT_RULE["markedly"]), rs.seeds,
                      why=why,
                      controls=["no_wind"] if why else [], tag=tag))
    parts = [compare_part(f"{ax} RMS(d_w - d_hat)", "designed", rs.runs["designed"], "ado",
                          rs.runs["ado"], _dist(ax), rs.seeds, " m/s^2") for ax in "xy"]
    dz = stat(rs.runs["designed"], _dist("z"))["median"]
    mq, g = rs.info.get("m_q", 1.8), rs.info.get("g", 9.81)
    m0 = rs.info.get("masses", [1.5])[0]
    law = rs.runs["designed"][0].get("mass_law", "convergence")
    corr = (f"the z row is left out: with the literal Eq. (13) m_hat leaks to 0 and the z "
            f"'estimation error' is the payload weight the observer carries, m_L g/m_Q = "
            f"{m0 * g / mq:.4g} m/s^2, not wind; here (designed, mass_law = {law}) it is "
            f"{_g(dz)} m/s^2")
    why = ""
    if mf is not None and mf.has("designed"):
        why = (f"control 'mass_fixed': with m_hat fixed at the true payload the designed z "
               f"error is {_g(_med(mf, 'designed', _dist('z')))} m/s^2")
    out.append(_claim("s1_wind_estimate", "The designed observer estimates the wind disturbance "
                      "more accurately than the adaptive one (Fig. 5)", parts, rs.seeds,
                      why=why, controls=["mass_fixed"] if why else [], correction=corr, tag=tag))
    return out


def _claims_s2(rs: RunSet, ctl: dict, tag: str) -> list:
    out = []
    m_end = rs.info.get("masses", [0.5])[-1]
    off = ctl.get("observer_off")
    parts = [condition_part(f"final |m_L - m_hat| < {MASS_TOL:g} x {m_end:g} kg",
                            "with_convergence", rs.runs["with_convergence"], _mass_final,
                            lambda v: v < MASS_TOL * m_end, False, rs.seeds, " kg")]
    s0 = rs.runs["with_convergence"][0]
    ex = s0.get("extra", {})
    why = ""
    law = s0.get("mass_law", "convergence")
    if ex and law == "convergence":
        why = (f"the convergence term -gamma2 m_hat |U_bar + l a|^2 is a leakage of rate "
               f"gamma2 |U_bar + l a|^2 = {s0['gamma2'] * ex['ubar_la_sq_median']:.3g} 1/s "
               f"towards 0; m_hat ends at {ex['m_hat_end']:.3g} kg while the observer carries "
               f"the payload's weight (d_hat_z = {ex['d_hat_z_end']:.3g} m/s^2)")
    elif ex:
        why = (f"mass_law = {law} (the toolkit's variant, NOT the paper's Eq. 13): m_hat ends "
               f"at {ex['m_hat_end']:.3g} kg, d_hat_z at {ex['d_hat_z_end']:.3g} m/s^2")
    if off is not None and off.has("with_convergence"):
        why += (f"; control 'observer_off' (no Eq. 15 observer): final mass error "
                f"{_g(_med(off, 'with_convergence', _mass_final), ' kg')} with the term, "
                f"{_g(_med(off, 'without_convergence', _mass_final), ' kg')} without")
    out.append(_claim("s2_mass_converges", "The convergence term brings the payload-mass "
                      "estimation error to zero (Fig. 6)", parts, rs.seeds, why=why,
                      controls=["observer_off"] if off is not None else [], tag=tag))
    parts = [compare_part("z max|e|", "with_convergence", rs.runs["with_convergence"],
                          "without_convergence", rs.runs["without_convergence"], _err("z"),
                          rs.seeds, " m")]
    why = ""
    if off is not None and off.has("with_convergence", "without_convergence"):
        why = ("control 'observer_off': " + _fmt_stat(
            "with_convergence", stat(off.runs["with_convergence"], _err("z")), " m") + " vs " +
            _fmt_stat("without_convergence", stat(off.runs["without_convergence"], _err("z")),
                      " m") + " (z max|e|)")
    out.append(_claim("s2_altitude", "The convergence term lowers the altitude tracking error "
                      "(Fig. 7)", parts, rs.seeds, why=why,
                      controls=["observer_off"] if why else [], tag=tag))
    return out


def _claims_s3(rs: RunSet, ctl: dict, tag: str) -> list:
    out = []
    sw = rs.info.get("switch_times", [])
    const = ctl.get("smc_constant_payload")
    nw = ctl.get("no_wind")
    tol = TRACK_TOL_M
    parts = [condition_part(f"smc fails (max position error > {tol:g} m or diverges)", "smc",
                            rs.runs["smc"], _pos_err, lambda v: v > tol, True, rs.seeds, " m")]
    for c in ("designed", "adoa"):
        parts.append(condition_part(f"{c} tracks (max position error <= {tol:g} m)", c,
                                    rs.runs[c], _pos_err, lambda v: v <= tol, False, rs.seeds,
                                    " m"))
    why = ""
    if const is not None and const.has("smc"):
        why = (f"control 'smc_constant_payload' (payload {rs.info.get('masses', [1.5])[0]:g} kg "
               f"throughout, same wind, same seeds): "
               + _fmt_stat("smc", stat(const.runs["smc"], _pos_err), " m")
               + (f"; payload switches at {', '.join(f'{t:g}' for t in sw)} s" if sw else "")
               + "; the cause, if any, is named by the factorial control (causes)")
    out.append(_claim("s3_smc_fails", "SMC fails to follow the trajectory when the payload "
                      "changes, while the designed controller and ADOA track it (Fig. 9)",
                      parts, rs.seeds, why=why,
                      controls=["smc_constant_payload"] if why else [], tag=tag))
    out.append(_claim("s3_designed_best", "The designed controller tracks better than ADOA and "
                      "SMC (Fig. 10)", _beats(rs, "designed", ["adoa", "smc"], AXES), rs.seeds,
                      tag=tag))
    parts = [compare_part("max swing", c, rs.runs[c], "adoa", rs.runs["adoa"], _swing,
                          rs.seeds, " rad") for c in ("designed", "smc")]
    out.append(_claim("s3_swing", "The payload swings little with the designed controller and "
                      "SMC, much with ADOA (Fig. 8)", parts, rs.seeds, tag=tag))
    m_end = rs.info.get("masses", [0.5])[-1]
    after = (sw[-1] if sw else 0.0) + 2.0
    parts = [condition_part(f"designed: max |m_L - m_hat| from {after:g} s < {MASS_TOL:g} x "
                            f"{m_end:g} kg", "designed", rs.runs["designed"], _mass_after,
                            lambda v: v < MASS_TOL * m_end, False, rs.seeds, " kg")]
    why = ""
    s0 = rs.runs["designed"][0]
    if s0.get("extra"):
        why = f"m_hat ends at {s0['extra']['m_hat_end']:.3g} kg (seed {rs.seeds[0]})"
    if nw is not None and nw.has("designed"):
        e_nw = _med(nw, "designed", _mass_after)
        why += f"; control 'no_wind': without wind the same error is {_g(e_nw, ' kg')}"
    out.append(_claim("s3_mass_estimate", "The designed controller accurately estimates the "
                      "payload mass variations despite the wind (Fig. 11, Sections 5.3 and 6)",
                      parts, rs.seeds, why=why.lstrip("; "),
                      controls=["no_wind"] if nw is not None else [], tag=tag))
    return out


def claims_from_runsets(rs: RunSet, controls: dict | None = None) -> list:
    """Every claim the paper makes about the scenario of ``rs``, with verdicts over its seeds.

    Parameters
    ----------
    rs : RunSet
        The scenario's runs (``info["number"]`` says which scenario).
    controls : dict of str to RunSet, optional
        Control runs: ``"no_wind"``, ``"mass_fixed"`` (Scenario 1), ``"observer_off"``
        (Scenario 2), ``"smc_constant_payload"`` (Scenario 3); each one present is cited in the
        claims' ``why``.

    Returns
    -------
    list of ClaimRecord
        One per claim: ``id``, ``claim``, ``holds`` (one of ``VERDICTS``), ``headline``,
        ``seeds``, ``decided``, ``undecided``, ``holds_count``, ``holds_fraction``,
        ``holds_fraction_ci``, ``verdict_rule``, ``seed_dependent``, ``per_seed_verdicts``,
        ``comparator_diverged``, ``parts``, ``effects``, ``evidence``, ``why``, ``controls``
        (and ``correction`` where the claim is restated).

    Example
    -------
    >>> ok = {"status": "finished", "t_end_s": 40.0, "reason": "finished",
    ...       "max_abs_error": {"x": 0.1, "y": 0.1, "z": 0.1, "psi": 0.1}}
    >>> bad = {"status": "diverged", "t_end_s": 19.3, "reason": "swing angle limit"}
    >>> rs = RunSet(seeds=[1], runs={"with_convergence": [ok], "without_convergence": [bad]},
    ...             info={"number": 2, "masses": [1.5, 0.5]})
    >>> claims_from_runsets(rs)[1]["holds"]
    'undecided'
    """
    ctl = controls or {}
    n = rs.info.get("number")
    w = rs.info.get("window")
    tag = (f"{len(rs.seeds)} seed{'s' if len(rs.seeds) != 1 else ''}"
           + (f", window {w[0]:g}-{w[1]:g} s" if w else "")
           + (f", {rs.info['label']}" if rs.info.get("label") else ""))
    if n == 1 and rs.has("designed", "ado", "none"):
        return _claims_s1(rs, ctl, tag)
    if n == 2 and rs.has("with_convergence", "without_convergence"):
        return _claims_s2(rs, ctl, tag)
    if n == 3 and rs.has("designed", "adoa", "smc"):
        return _claims_s3(rs, ctl, tag)
    return []


def check_claims(run: ScenarioRun, controls: dict | None = None) -> list:
    """Verdicts on the paper's claims for the scenario of ``run`` (see
    :func:`claims_from_runsets`); ``controls`` maps control names to ScenarioRuns or RunSets.

    Parameters
    ----------
    run : ScenarioRun
        The scenario's runs.
    controls : dict, optional
        ``{control name: ScenarioRun or RunSet}``.

    Returns
    -------
    list of ClaimRecord
        One per claim (see :func:`claims_from_runsets`).
    """
    ctl = {k: (v if isinstance(v, RunSet) else runset(v)) for k, v in (controls or {}).items()}
    return claims_from_runsets(runset(run), ctl)


# ----------------------------------------------------------------------------- scenario JSON
def summaries(run: ScenarioRun) -> dict:
    """Per controller: the first seed's summary and, with several seeds, median and 5-95 %.

    Parameters
    ----------
    run : ScenarioRun

    Returns
    -------
    dict
        ``{controller: summary}``.
    """
    out = {}
    for name in run.names:
        idx = run.runs_of(name)
        sums = [run.summary(i) for i in idx]
        entry = dict(sums[0])
        entry["seed"] = run.seeds[0]
        if len(idx) > 1:
            spread = {}
            for key in ("max_abs_error", "rms_error", "max_swing_rad"):
                spread[key] = {}
                for ax in sums[0][key]:
                    v = np.array([s[key][ax] for s in sums if s["status"] == "finished"])
                    spread[key][ax] = ({"median": float(np.median(v)),
                                        "p5": float(np.percentile(v, 5)),
                                        "p95": float(np.percentile(v, 95))} if v.size else None)
            entry["spread"] = spread
            entry["runs"] = len(idx)
            entry["diverged_runs"] = int(sum(s["status"] != "finished" for s in sums))
        out[name] = entry
    return out


def scenario_json(run: ScenarioRun) -> dict:
    """The machine-readable summary of a scenario run (the CLI's ``--json``).

    Parameters
    ----------
    run : ScenarioRun

    Returns
    -------
    dict
    """
    from quadload.scenarios import definition_of, describe_definition

    sc = run.scenario
    definition = dict(definition_of(sc), text=describe_definition(sc))
    claims = check_claims(run)
    if definition["kind"] != "paper":  # the paper's claims, tested on another setup: say so
        tag = ("a variant of the paper's scenario" if definition["kind"] == "extends"
               else "a scenario of its own, not the paper's")
        claims = [c.replace(claim=f"{c['claim']} [tested on {tag}]") for c in claims]
    return {
        "scenario": sc.number,
        "definition": definition,
        "name": sc.name,
        "seed": run.seeds[0],
        "seeds": run.seeds,
        "runs": len(run.seeds),
        "t_final_s": float(run.result.meta["t_final"]),
        "dt_s": sc.dt,
        "thrust_model": run.result.meta["thrust_model"],
        "plant_level": run.result.meta.get("plant_level", "paper"),
        "cable_model": run.result.meta.get("cable", "rigid"),
        "window_s": list(run.result.window),
        "controllers": summaries(run),
        "paper": PAPER.get(sc.number, {}),
        "claims": claims,
        "assumptions": list(sc.assumptions) + _global_assumptions(),
        "wall_time_s": run.result.wall_time_s,
    }


def _global_assumptions() -> list:
    from quadload.params import ASSUMPTIONS
    return [f"{a.key}: {a.text}: {a.value}" for a in ASSUMPTIONS]
