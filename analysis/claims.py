"""The paper's claims about Scenarios 1-3, checked over wind seeds, with honest verdicts.

A claim is made of **parts**, each evaluated seed by seed:

* a comparison "A is smaller than B" on one metric (:func:`compare_part`): on a seed where B
  diverged it is ``"comparator diverged"`` (excluded: a diverged run is never beaten), where A
  diverged it is lost;
* a condition on one controller's runs (:func:`condition_part`), e.g. "SMC fails to track".

A part's outcome over the seeds is the majority of the seeds it was decided on (a tie is lost);
a part decided on no seed is ``"comparator diverged"``. The verdict (:func:`verdict`) rests on
the parts that remain: all won ``"holds"``, some ``"partly"``, none ``"does not hold"``, and no
part left ``"comparator diverged"``. Each verdict carries ``seeds``, ``holds_fraction`` (the
fraction of decided seeds on which the seed's own verdict is "holds"), ``seed_dependent`` (the
seeds' verdicts differ), the per-controller median and 5-95 % band of every metric, and the
diverged runs as "diverged at t (reason)", never as numbers.

The claim functions read :class:`RunSet` objects, plain run summaries (the dicts of
:func:`quadload.scenarios.controller_summary`), so the logic is tested on hand-built ones;
:func:`runset` makes one from a scenario run. Optional control runs (other RunSets) feed the
``why`` line of each claim.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from quadload.scenarios import ScenarioRun

__all__ = ["PAPER", "RunSet", "runset", "scenario_info", "compare_part", "condition_part",
           "verdict", "scenario_json", "check_claims", "claims_from_runsets", "summaries", "stat",
           "VERDICTS", "TRACK_TOL_M"]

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
VERDICTS = ("holds", "partly", "does not hold", "comparator diverged")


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
    """The :class:`RunSet` of ``run`` (optionally only the controllers ``names``)."""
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
    """The scenario facts a :class:`RunSet` carries (see its ``info``)."""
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

    Returns ``{"median", "p5", "p95", "finished", "diverged", "diverged_at"}``; the numbers are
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
        out += f" ({st['diverged']} seed(s) diverged, first {st['diverged_at'][0]})"
    return out


# ----------------------------------------------------------------------------- parts
def _outcome(per_seed) -> str:
    won = per_seed.count("won")
    lost = per_seed.count("lost")
    if won + lost == 0:
        return "comparator diverged"
    return "won" if won > lost else "lost"


def compare_part(label, a_name, a_runs, b_name, b_runs, metric, seeds, unit="") -> dict:
    """"``a_name`` has the smaller ``metric`` than ``b_name``", seed by seed.

    A seed on which ``b`` diverged is ``"comparator diverged"`` (with the time), not a win; a
    seed on which ``a`` diverged is lost.
    """
    per_seed, cdiv = [], []
    for k, (sa, sb) in enumerate(zip(a_runs, b_runs)):
        if not _finished(sb):
            per_seed.append("comparator diverged")
            cdiv.append({"controller": b_name, "seed": seeds[k], "t_s": sb["t_end_s"],
                         "reason": sb["reason"]})
        elif not _finished(sa):
            per_seed.append("lost")
        else:
            per_seed.append("won" if metric(sa) < metric(sb) else "lost")
    sa, sb = stat(a_runs, metric), stat(b_runs, metric)
    out = {"label": label, "kind": "comparison", "subject": a_name, "comparator": b_name,
           "per_seed": per_seed, "outcome": _outcome(per_seed),
           "stats": {a_name: sa, b_name: sb}, "comparator_diverged": cdiv}
    txt = f"{label}: {_fmt_stat(a_name, sa, unit)} vs {_fmt_stat(b_name, sb, unit)}"
    if out["outcome"] == "comparator diverged":
        txt += f" -> comparator diverged (at {cdiv[0]['t_s']:.4g} s on seed {cdiv[0]['seed']})"
    else:
        n = per_seed.count("won") + per_seed.count("lost")
        txt += f" -> {out['outcome']} on {per_seed.count('won')}/{n} seeds"
        if cdiv:
            txt += f"; {len(cdiv)} seed(s) excluded: comparator diverged"
    out["text"] = txt
    return out


def condition_part(label, name, runs, metric, test, on_diverged: bool, seeds, unit="") -> dict:
    """"``test(metric(summary))`` holds for ``name``", seed by seed; a diverged run counts as
    ``on_diverged`` (True for "fails to track", False for "tracks")."""
    per_seed = []
    for s in runs:
        ok = on_diverged if not _finished(s) else bool(test(metric(s)))
        per_seed.append("won" if ok else "lost")
    st = stat(runs, metric)
    out = {"label": label, "kind": "condition", "subject": name, "per_seed": per_seed,
           "outcome": _outcome(per_seed), "stats": {name: st}, "comparator_diverged": []}
    out["text"] = (f"{label}: {_fmt_stat(name, st, unit)} -> {out['outcome']} on "
                   f"{per_seed.count('won')}/{len(per_seed)} seeds")
    return out


def _seed_verdict(outcomes):
    dec = [o for o in outcomes if o in ("won", "lost")]
    if not dec:
        return None
    won = dec.count("won")
    return "holds" if won == len(dec) else ("partly" if won else "does not hold")


def verdict(parts, seeds) -> dict:
    """The verdict over the parts that remain, and how it depends on the seed.

    Returns ``{"holds", "seeds", "holds_fraction", "seed_dependent", "per_seed_verdicts",
    "comparator_diverged"}``.
    """
    kept = [p for p in parts if p["outcome"] != "comparator diverged"]
    if not kept:
        v = "comparator diverged"
    else:
        won = sum(p["outcome"] == "won" for p in kept)
        v = "holds" if won == len(kept) else ("partly" if won else "does not hold")
    n = len(seeds)
    # a part decided on fewer seeds (a control run with fewer seeds) is silent on the rest
    per_seed = [_seed_verdict([p["per_seed"][k] for p in parts if k < len(p["per_seed"])])
                for k in range(n)]
    decided = [x for x in per_seed if x is not None]
    cdiv = [c for p in parts for c in p["comparator_diverged"]]
    return {"holds": v, "seeds": n,
            "holds_fraction": (sum(x == "holds" for x in decided) / len(decided)
                               if decided else None),
            "seed_dependent": len(set(decided)) > 1,
            "per_seed_verdicts": per_seed,
            "comparator_diverged": cdiv}


def _claim(cid, text, parts, seeds, *, why="", controls=(), correction="", tag="") -> dict:
    v = verdict(parts, seeds)
    ev = "; ".join(p["text"] for p in parts)
    if v["seed_dependent"]:
        counts = {x: v["per_seed_verdicts"].count(x) for x in VERDICTS[:3]
                  if v["per_seed_verdicts"].count(x)}
        ev += ("; SEED-DEPENDENT: per-seed verdicts " +
               ", ".join(f"{k} on {c}" for k, c in counts.items()))
    if v["holds"] == "comparator diverged":
        ev += "; no comparison remains: every comparator diverged, which is not a win"
    out = {"id": cid, "claim": text, **v, "parts": parts,
           "evidence": (f"{tag}: " if tag else "") + ev, "why": why,
           "controls": list(controls)}
    if correction:
        out["correction"] = correction
    return out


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
def _beats(rs, a, others, axes, unit_of=lambda ax: " rad" if ax == "psi" else " m"):
    return [compare_part(f"{ax} max|e|", a, rs.runs[a], b, rs.runs[b], _err(ax), rs.seeds,
                         unit_of(ax)) for ax in axes for b in others]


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
                      _beats(rs, "ado", ["none"], "xyz"), rs.seeds, why=why,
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
        # the payload change is the cause only if SMC tracks without it (same wind seeds)
        cp = condition_part(f"smc tracks with a constant payload (control "
                            f"'smc_constant_payload', max position error <= {tol:g} m)", "smc",
                            const.runs["smc"], _pos_err, lambda v: v <= tol, False,
                            const.seeds, " m")
        parts.append(cp)
        st = cp["stats"]["smc"]
        why = (f"control 'smc_constant_payload' (payload {rs.info.get('masses', [1.5])[0]:g} kg "
               f"throughout, same wind): " + _fmt_stat("smc", st, " m") +
               (f"; payload switches at {', '.join(f'{t:g}' for t in sw)} s" if sw else ""))
        if st["diverged"] or (st["median"] is not None and st["median"] > tol):
            why += ("; SMC fails with a constant payload too, so the payload change is not "
                    "what makes it fail")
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
        if e_nw is not None:
            why += (", so the wind is not the cause" if e_nw >= MASS_TOL * m_end
                    else ", so the wind is what spoils it")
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
    list of dict
        One per claim: ``id``, ``claim``, ``holds`` (one of ``VERDICTS``), ``seeds``,
        ``holds_fraction``, ``seed_dependent``, ``per_seed_verdicts``, ``comparator_diverged``,
        ``parts``, ``evidence``, ``why``, ``controls`` (and ``correction`` where the claim is
        restated).

    Example
    -------
    >>> ok = {"status": "finished", "t_end_s": 40.0, "reason": "finished",
    ...       "max_abs_error": {"x": 0.1, "y": 0.1, "z": 0.1, "psi": 0.1}}
    >>> bad = {"status": "diverged", "t_end_s": 19.3, "reason": "swing angle limit"}
    >>> rs = RunSet(seeds=[1], runs={"with_convergence": [ok], "without_convergence": [bad]},
    ...             info={"number": 2, "masses": [1.5, 0.5]})
    >>> claims_from_runsets(rs)[1]["holds"]
    'comparator diverged'
    """
    ctl = controls or {}
    n = rs.info.get("number")
    w = rs.info.get("window")
    tag = (f"{len(rs.seeds)} seed(s)" + (f", window {w[0]:g}-{w[1]:g} s" if w else "")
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
    :func:`claims_from_runsets`); ``controls`` maps control names to ScenarioRuns or RunSets."""
    ctl = {k: (v if isinstance(v, RunSet) else runset(v)) for k, v in (controls or {}).items()}
    return claims_from_runsets(runset(run), ctl)


# ----------------------------------------------------------------------------- scenario JSON
def summaries(run: ScenarioRun) -> dict:
    """Per controller: the first seed's summary and, with several seeds, median and 5-95 %."""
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
    """The machine-readable summary of a scenario run (the CLI's ``--json``)."""
    from quadload.scenarios import definition_of, describe_definition

    sc = run.scenario
    definition = dict(definition_of(sc), text=describe_definition(sc))
    claims = check_claims(run)
    if definition["kind"] != "paper":  # the paper's claims, tested on another setup: say so
        tag = ("a variant of the paper's scenario" if definition["kind"] == "extends"
               else "a scenario of its own, not the paper's")
        claims = [dict(c, claim=f"{c['claim']} [tested on {tag}]") for c in claims]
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
