"""Terminal text of the command line: one printer per command's JSON record (``quadload
theorem``, ``loops``, ``tune``, ``tune --objective swing``, ``montecarlo``)."""

from __future__ import annotations

import math

from analysis.study.montecarlo import DRAW_KEYS

__all__ = ["print_theorem", "print_loops", "print_tuning", "print_swing", "print_montecarlo"]


def _f(x, fmt=".4g"):
    return "null" if x is None else format(x, fmt)


def print_theorem(out) -> None:
    """Print a Theorem 1 record as text on stdout.

    Parameters
    ----------
    out : TheoremRecord
        A :func:`analysis.certificates.summary.theorem_summary` record.

    Returns
    -------
    None
    """
    r = out["run"]
    print(f"Theorem 1 on {r['source']} ({r['controller']}, seed {r['seed']}): run {r['status']}")
    a4 = out["assumptions"]["4"]
    print(f"  Assumption 4 {'holds' if a4['holds'] else 'FAILS'}: {a4['why']}")
    for key in ("printed", "corrected"):
        rd = out[key]
        print(f"  [{key}] conditions {'satisfied' if rd['satisfied'] else 'NOT satisfied'}; "
              f"a = {_f(rd['a'])} (limited by {rd['a_limited_by']}), b = {_f(rd['b'])}, "
              f"2b/a = {_f(rd['bound'])}")
        for c in rd["conditions"]:
            if not c["holds"]:
                print(f"      FAIL {c['name']}: value {c['value']:.4g}, threshold "
                      f"{c['threshold']:.4g}")
        if key == "corrected":
            print(f"      gamma_min = {_f(rd['gamma_min'])} (sharp, SDP over the weights of V); "
                  f"paper's V {_f(rd['gamma_paper_v'])}; Young weights "
                  f"{_f(rd['gamma_young'])}; gamma = {_f(out['gamma'])}")
        print(f"      verdict: {rd['verdict']}")
    for p in out["premises"]:
        print(f"  premise [{'ok' if p['holds'] else 'FAIL'}] {p['name']}"
              + ("" if p["holds"] else f" (first at t = {_f(p['t_fail'])} s)"))
    print(f"  E_xi = {out['E']['xi']:.4g}, E_eta = {out['E']['eta']:.4g} at dt = "
          f"{out['E']['dt_s']:g} s ({out['E']['note']})")
    emp = out["empirical"]
    if emp["status"] != "finished":
        print(f"  run {emp['text']}: no bound claim")
    elif emp["t_prime"] is None:
        print(f"  e(t) exceeds the printed 2b/a at the end of the run (max e = {emp['max_e']:.4g})")
    else:
        print(f"  e(t) <= printed 2b/a from t' = {emp['t_prime']:.3g} s on; max e after t' = "
              f"{emp['max_e_after_t_prime']:.4g} (max e overall {emp['max_e']:.4g})")
    if "lmi" in out:
        lm = out["lmi"]
        print(f"  L1 peak bound (primary) and LMI bound (cross-check), after-the-fact inputs "
              f"({lm['status']}): holds = {lm['holds']}")
        for ax, v in lm["axes"].items():
            print(f"      {ax}: L1 {_f(v.get('l1_bound'))}, LMI {v['bound']:.4g}, simulated "
                  f"peak {v['simulated_peak']:.4g}")


def print_loops(out) -> None:
    """Print a loop-analysis record as text on stdout.

    Parameters
    ----------
    out : LoopsRecord
        A :func:`analysis.linear.loops.loops_summary` record.

    Returns
    -------
    None
    """
    level = out.get("plant_level", "paper")
    plant = (f"thrust model {out.get('thrust_model') or 'commanded'}" if level == "paper"
             else f"plant level {level}")
    print(f"Loop analysis ({out['controller']}, at {out['at']}, {plant}): stable = "
          f"{out['stable']}")
    if out["at"] != "hover":
        print(f"  ({out['linearisation']})")
    for pt in out["points"]:
        sw = pt["swing_mode"]
        print(f"  {pt['label']}: max Re(pole) = {pt['max_real_pole']:.4g} 1/s; swing mode "
              f"{sw['closed_loop_rad_s']:.4g} rad/s, damping {sw['closed_loop_damping']:.4g} "
              f"(open loop {sw['open_loop_rad_s']:.4g} rad/s)")
        if pt.get("margins_note"):
            print(f"    {pt['margins_note']}")
            continue
        print(f"    {'channel':<10}{'GM- [dB]':>9}{'GM+ [dB]':>9}{'PM [deg]':>10}{'delay [s]':>11}"
              f"{'min|1+L|':>10}{'disk a':>8}{'disk GM [dB]':>13}")
        for ch, m in pt["margins"].items():
            print(f"    {ch:<10}{_db(m['gain_lower_db']):>9}{_db(m['gain_upper_db']):>9}"
                  f"{m['phase_deg']:10.2f}{m['delay_s']:11.4g}"
                  f"{m['min_abs_1_plus_L']:10.3f}{m['disk']['alpha']:8.3f}"
                  f"{m['disk']['gain_db']:13.2f}")


def print_tuning(out) -> None:
    """Print a gain-tuning record as text on stdout.

    Parameters
    ----------
    out : TuneRecord or Mapping
        A :func:`analysis.design.tuning.tune_summary` record.

    Returns
    -------
    None
    """
    print(f"Gain search ({out['solver']}): status {out['status']}, DQCP check "
          f"{out['dqcp_check']['bound']:.6g} (gap {out['dqcp_check']['relative_gap']:.2e})")
    g = out["gains"]
    for k in ("c1", "k1", "c2", "k2", "k3", "k4"):
        print(f"  {k} = {[round(v, 4) for v in g[k]]}")
    print(f"  gamma1 = {g['gamma1']:.4g}, gamma2 = {g['gamma2']:.4g}")
    print(f"  2b/a: paper {out['bound_paper']:.6g}, tuned {out['bound_tuned']:.6g}")
    print(f"  L1 peak bound (primary): paper {out['l1_bound_paper']:.6g}, tuned "
          f"{out['l1_bound_tuned']:.6g}; LMI bound (cross-check): paper "
          f"{out['lmi_bound_paper']:.6g}, tuned {out['lmi_bound_tuned']:.6g}; "
          f"{out['bounds_label']}")
    print(f"  simulated peak e (window): paper {out['simulated_peak_error_paper']:.6g}, tuned "
          f"{out['simulated_peak_error_tuned']:.6g}")
    print(f"  secondary objective: {out['secondary_objective']}")
    print(f"  after the fact (tuned run's own K, E): 2b/a = {out['after_the_fact']['bound']:.6g}")
    hs = out["hover_swing_damping"]
    print(f"  hover swing damping: paper {hs['paper']:.4g}, tuned {hs['tuned']:.4g}, LP vertex "
          f"{hs['primary_vertex']:.4g}")
    print(f"  binding ({len(out['binding_constraints'])}): "
          + "; ".join(out["binding_constraints"]))
    print(f"  a limited by: {', '.join(out['binding_a_terms'])}")
    cs = out["corrected_search"]
    cb = cs["corrected_bounds"]
    print(f"  corrected conditions (as `theorem`): "
          f"{'satisfied' if out['corrected_conditions_satisfied'] else 'NOT satisfied'}; "
          f"{out['corrected_verdict']}")
    print(f"  corrected search (Young weights, rho = {cs['rho']:.3g}): 2b/a = "
          f"{cs['bound_young']:.6g}; sharp bound: paper {cb['paper']['sharp']:.6g}, printed "
          f"search {cb['printed_search']['sharp']:.6g}, corrected search "
          f"{cb['corrected_search']['sharp']:.6g}")


def print_swing(out: dict) -> None:
    """Print a swing design record as text on stdout.

    Parameters
    ----------
    out : SwingDesignRecord
        A :func:`analysis.design.swing_box.tune_swing_box` record.

    Returns
    -------
    None
    """
    sp = out["spec"]
    print(f"Swing-damping synthesis: zeta >= {sp['zeta_min']:g}, Re <= -{sp['decay_min_1_per_s']:g}"
          f" 1/s over m_L {sp['m_l_range_kg']} kg x l {sp['l_range_m']} m")
    for ax, g in out["gains"].items():
        s = out["synthesis"][ax]
        print(f"  axis {ax} ({g['angle']}): k_angle = {g['k_angle']:.4g} m/s^2/rad, "
              f"k_rate = {g['k_rate']:.4g} m/s^2/(rad/s)  [{s['lyapunov']} Lyapunov matrix]")
    if "vertices" in out:
        if "box" in out:
            b = out["box"]
            print(f"  box (continuum): certified least swing damping "
                  f"{b['certified_min_damping']:.4g}, sampled least {b['sampled_min_damping']:.4g}"
                  f" at m_L = {b['argmin']['m_l']:.3g} kg, l = {b['argmin']['l']:.3g} m "
                  f"({b['cells']} cells)")
        print(f"  full loop at the vertices (verified: {out['verified']}):")
        for v, p in zip(out["vertices"], out["paper"]):
            sw = v["swing_mode"]
            print(f"    m_L = {v['m_l']:g} kg, l = {v['l']:g} m: swing {sw['wn_rad_s']:.3g} rad/s "
                  f"damping {sw['damping']:.3f} (paper {p['swing_mode']['damping']:.3f}); "
                  f"max Re = {v['max_real']:.3g} 1/s; min damping {v['min_damping']:.3f}")


def print_montecarlo(st) -> None:
    """Print a Monte Carlo record as text on stdout.

    Parameters
    ----------
    st : MonteCarloRecord
        A :func:`analysis.study.montecarlo.montecarlo_cli` record.

    Returns
    -------
    None
    """
    s = st["study"]
    print(f"Monte Carlo: scenario {s['scenario']}, {s['controller']}, vary {s['vary']}, "
          f"{st['completed']}/{st['runs']} runs ({st['executor']}, {st['wall_s']:.1f} s, "
          f"{st['simulated_s_per_wall_s']:.0f} simulated s per s)")
    print(f"  failures: {st['failures']} ({100 * st['failure_rate']:.1f} %)")
    for d in st.get("diverged_runs", []):
        draws = ", ".join(f"{k} {d[k]:.3g}" for k in DRAW_KEYS if k in d)
        print(f"    run {d['index']} (wind seed {d['wind_seed']}{', ' + draws if draws else ''})"
              f": {d['text']}")
    pc = st.get("percentiles")
    if pc and pc["finished"]:
        for k, unit in (("max_error_m", "m"), ("max_swing_rad", "rad"), ("rms_thrust_N", "N")):
            v = pc[k]
            print(f"  {k[:-len(unit) - 1]} [{unit}] over {pc['finished']} finished runs: "
                  f"p50 {v['p50']:.4g}, p90 {v['p90']:.4g}, p99 {v['p99']:.4g}, "
                  f"max {v['max']:.4g}")
    for note in st.get("notes", []):
        print(f"  note: {note}")
    for a, v in st["max_abs_error"].items():
        if v:
            print(f"  max |e_{a}|: median {v['median']:.4g}, 5-95 % [{v['p5']:.4g}, "
                  f"{v['p95']:.4g}], max {v['max']:.4g}")
    if "worst" in st:
        w = st["worst"]
        what = (f"diverged at t = {w['t_end_s']:.4f} s ({w['reason'].replace('diverged: ', '')})"
                if w["status"] != "finished" else "finished")
        print(f"  worst: run {w['index']}, {what}, replay: {w['replay']}")


def _db(v) -> str:
    """A gain margin for a table: 'none' beyond the +/-60 dB scan (inf), '-' when unknown."""
    if v is None:
        return "-"
    return "none" if math.isinf(v) else f"{v:.2f}"
