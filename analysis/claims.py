"""The paper's claims about Scenarios 1-3, checked against a scenario run.

Each check returns ``{"claim", "holds": "holds" | "partly" | "does not hold", "evidence"}`` with
the numbers behind the verdict. Comparisons use the median over the wind seeds of the run (the
single seed when there is one); a diverged run counts as failing to track. The thresholds are
stated in the evidence text.
"""

from __future__ import annotations

import numpy as np

from quadload.scenarios import ScenarioRun

__all__ = ["PAPER", "scenario_json", "check_claims", "summaries"]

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


def _med(run: ScenarioRun, name: str, key: str, ax: str) -> float:
    vals = []
    for i in run.runs_of(name):
        s = run.summary(i)
        vals.append(s[key][ax] if s["status"] == "finished" else np.inf)
    return float(np.median(vals))


def _diverged(run, name):
    return int(sum(run.result.status[i] != 1 for i in run.runs_of(name)))


def _mass_law_why(run) -> str:
    """Why the estimate goes where it goes: the leakage rate and the estimate at the end."""
    r = run.result
    i = run.index("with_convergence")
    rows = r.valid_rows(i)
    w2 = np.sum(r.series("ubar_la")[i, :rows] ** 2, axis=1)
    g2 = run.scenario.controllers["with_convergence"].gains.gamma2
    mh = r.series("m_hat")[i, rows - 1, 0]
    dz = r.series("d_hat_xi")[i, rows - 1, 2]
    out = (f". Why: the convergence term -gamma2 m_hat |U_bar + l a|^2 is a leakage of rate "
           f"gamma2 |U_bar + l a|^2 = {g2 * float(np.median(w2)):.3g} 1/s (median) that pulls "
           f"m_hat towards gamma1 e2.(U_bar + l a)/(gamma2 |U_bar + l a|^2), which vanishes as "
           f"the tracking error does; m_hat ends at {mh:.3g} kg while the observer carries the "
           f"payload's weight (d_hat_z = {dz:.3g} m/s^2)")
    if "without_convergence" in run.names:
        j = run.index("without_convergence")
        rows_j = r.valid_rows(j)
        peak = float(np.nanmax(r.series("m_hat")[j, :rows_j, 0]))
        out += (f"; without the term the estimate is a pure integrator of e2.(U_bar + l a), "
                f"which the start 2 m below the reference drives to {peak:.3g} kg")
    return out


def _divergence_times(run, name):
    t = [run.result.t_end[i] for i in run.runs_of(name) if run.result.status[i] != 1]
    if not t:
        return ""
    sw = run.scenario.mass_schedule.switch_times
    return (f"; {name} diverges at t = {np.median(t):.1f} s (median; payload switches at "
            + ", ".join(f"{s:g}" for s in sw) + " s)")


def _fmt(v):
    return "diverged" if not np.isfinite(v) else f"{v:.4g}"


def _verdict(n_ok, n_all):
    return "holds" if n_ok == n_all else ("partly" if n_ok > 0 else "does not hold")


def _beats(run, a, others, key="max_abs_error", axes=AXES):
    rows, ok, total = [], 0, 0
    for ax in axes:
        va = _med(run, a, key, ax)
        for b in others:
            vb = _med(run, b, key, ax)
            total += 1
            ok += int(va < vb)
        rows.append(f"{ax}: " + ", ".join([f"{a} {_fmt(va)}"] +
                                          [f"{b} {_fmt(_med(run, b, key, ax))}" for b in others]))
    return ok, total, "; ".join(rows)


def check_claims(run: ScenarioRun) -> list:
    """Verdicts on the paper's claims for the scenario of ``run``."""
    n = run.scenario.number
    nseed = len(run.seeds)
    tag = f"median over {nseed} seed(s), window {run.result.window[0]:g}-{run.result.window[1]:g} s"
    claims = []
    names = set(run.names)
    if n == 1 and {"designed", "ado", "none"} <= names:
        ok, tot, ev = _beats(run, "designed", ["ado", "none"])
        claims.append({"claim": "The designed disturbance observer gives smaller maximum tracking "
                                "errors than the adaptive observer and no observer (Table 4)",
                       "holds": _verdict(ok, tot),
                       "evidence": f"{ok}/{tot} comparisons won; max |e| ({tag}): {ev}"})
        ok, tot, ev = _beats(run, "ado", ["none"], axes=("x", "y", "z"))
        claims.append({"claim": "With a disturbance observer the tracking errors are markedly "
                                "lower than without (Section 5.1)",
                       "holds": _verdict(ok, tot), "evidence": f"adaptive vs none, {ev}"})
        dd = [_med(run, c, "disturbance_estimate_rms_error", ax) if _diverged(run, c) == 0
              else np.inf for c in ("designed", "ado") for ax in ("x", "y", "z")]
        ok = sum(dd[i] < dd[3 + i] for i in range(3))
        claims.append({"claim": "The designed observer estimates the wind disturbance more "
                                "accurately than the adaptive one (Fig. 5)",
                       "holds": _verdict(ok, 3),
                       "evidence": "RMS of d_w_xi - d_hat over the window [m/s^2], designed vs "
                                   "adaptive: " + ", ".join(
                                       f"{ax} {_fmt(dd[i])} vs {_fmt(dd[3 + i])}"
                                       for i, ax in enumerate("xyz"))})
    if n == 2 and {"with_convergence", "without_convergence"} <= names:
        fin = [run.summary(i)["mass_estimate_error"]["final"]
               for i in run.runs_of("with_convergence")]
        fin_wo = [run.summary(i)["mass_estimate_error"]["final"]
                  for i in run.runs_of("without_convergence")]
        m_end = run.scenario.mass_schedule.masses[-1]
        ok = float(np.median(fin)) < 0.05 * m_end
        claims.append({"claim": "The convergence term brings the payload-mass estimation error "
                                "to zero (Fig. 6)",
                       "holds": "holds" if ok else "does not hold",
                       "evidence": f"final |m_L - m_hat| with the term {_fmt(np.median(fin))} kg "
                                   f"(threshold 5 % of {m_end} kg), without "
                                   f"{_fmt(np.median(fin_wo))} kg"
                                   + (f" ({_diverged(run, 'without_convergence')} run(s) "
                                      "without the term diverged)"
                                      if _diverged(run, "without_convergence") else "")
                                   + _mass_law_why(run)})
        ok, tot, ev = _beats(run, "with_convergence", ["without_convergence"], axes=("z",))
        claims.append({"claim": "The convergence term lowers the altitude tracking error (Fig. 7)",
                       "holds": _verdict(ok, tot), "evidence": f"max |e_z| ({tag}): {ev}"})
    if n == 3 and {"designed", "adoa", "smc"} <= names:
        track = {c: max(_med(run, c, "max_abs_error", ax) for ax in ("x", "y", "z"))
                 for c in ("designed", "adoa", "smc")}
        smc_fails = track["smc"] > TRACK_TOL_M
        others_track = track["designed"] <= TRACK_TOL_M and track["adoa"] <= TRACK_TOL_M
        claims.append({"claim": "SMC fails to follow the trajectory when the payload changes, "
                                "while the designed controller and ADOA track it (Fig. 9)",
                       "holds": _verdict(int(smc_fails) + int(others_track), 2),
                       "evidence": "largest max position error over the window: "
                       + ", ".join(f"{c} {_fmt(v)}" + (" m" if np.isfinite(v) else "")
                                   for c, v in track.items())
                       + f" (tracking threshold {TRACK_TOL_M} m); diverged runs: "
                       + ", ".join(f"{c} {_diverged(run, c)}/{nseed}"
                                   for c in ("designed", "adoa", "smc"))
                       + _divergence_times(run, "smc")})
        ok, tot, ev = _beats(run, "designed", ["adoa", "smc"])
        claims.append({"claim": "The designed controller tracks better than ADOA and SMC (Fig. 10)",
                       "holds": _verdict(ok, tot), "evidence": f"{ok}/{tot} won; {ev}"})
        sw = {c: max(_med(run, c, "max_swing_rad", a) for a in ("alpha", "beta"))
              for c in ("designed", "adoa", "smc")}
        ok = int(sw["designed"] < sw["adoa"]) + int(sw["smc"] < sw["adoa"])
        claims.append({"claim": "The payload swings little with the designed controller and SMC, "
                                "much with ADOA (Fig. 8)",
                       "holds": _verdict(ok, 2),
                       "evidence": "max swing over the window [rad]: " + ", ".join(
                           f"{c} {_fmt(v)}" for c, v in sw.items())})
    return claims


def scenario_json(run: ScenarioRun) -> dict:
    """The machine-readable summary of a scenario run (the CLI's ``--json``)."""
    sc = run.scenario
    return {
        "scenario": sc.number,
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
        "claims": check_claims(run),
        "assumptions": list(sc.assumptions) + _global_assumptions(),
        "wall_time_s": run.result.wall_time_s,
    }


def _global_assumptions() -> list:
    from quadload.params import ASSUMPTIONS
    return [f"{a.key}: {a.text}: {a.value}" for a in ASSUMPTIONS]
