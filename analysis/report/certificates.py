"""Chapters of the report's certificates: Theorem 1 (two readings, Assumption 4, LMI and dt-free
bounds beside simulation), the gain tuning, and the loop analysis.

Each builder reads the dicts of :func:`analysis.certificates.summary.theorem_summary`
(``lmi=True``),
:func:`analysis.design.tuning.tune_summary` and :func:`analysis.linear.loops.loops_summary` and
returns plain data (:mod:`analysis.report.blocks`): every figure a table cell with its unit, every
diverged run a "diverged at t (reason)" cell, never a number.

Example
-------
>>> short_verdict("not applicable (Assumption 4 fails: Dryden filters ...)")
'not applicable'
>>> short_verdict("holds on this run (1 seed)")
'holds'
"""

from __future__ import annotations

import math

from analysis.report import histories, loopplots, plots
from analysis.report.blocks import (
    cell,
    chapter,
    definitions,
    diverged_cell,
    equation,
    figure,
    fmt,
    heading,
    items,
    m,
    markup,
    paragraph,
    table,
    typeset_text,
    verdict_cell,
)
from analysis.report.evidence import plain

__all__ = ["chapter_theorem", "chapter_tuning", "chapter_loops", "short_verdict",
           "theorem_verdicts", "THEOREM1_EQUATIONS", "theorem1_errata", "esc"]

READINGS = (("printed", "As printed"), ("corrected", "Corrected"))
#: the mass law's regressor, by the controller's ``ubar_form``
UBAR_FORMS = {"printed": "the printed regressor (Ū + l a), not the proof's W + l a",
              "proof": "the proof's regressor W + l a"}
#: the unit of Theorem 1's e and its bounds: a sum of squared errors, each in SI units
E_UNIT = "SI^2"
#: the unit of K = |Ū + l a|^2 / (m_Q + m_L) and of b (e per second)
K_UNIT = "m^2/(s^4 kg)"
B_UNIT = "SI^2/s"
#: how E_UNIT is read, said in the captions that use it
E_NORM = ("e and its bounds are sums of squared errors each in SI units (m^2, m^2/s^2, rad^2, "
          "rad^2/s^2, kg^2, m^2/s^4), written SI^2; b is in SI^2/s")


def esc(text: str) -> str:
    """Plain text as Typst markup that shows it literally (for generated strings).

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    out = []
    for ch in str(text):
        out.append("\\" + ch if ch in "\\#$*_`<>@[]~/=-+" else ch)
    return "".join(out)


def short_verdict(v: str) -> str:
    """The class of a Theorem 1 verdict text: "holds", "does not hold", "not applicable" or
    "contradicted" (the run diverged: no bound claim survives it).

    Parameters
    ----------
    v : str
        A verdict text.

    Returns
    -------
    str
    """
    for k in ("not applicable", "does not hold", "holds", "contradicted"):
        if v.startswith(k):
            return k
    return v


def theorem_verdicts(th) -> dict:
    """``{"printed": text, "corrected": text}``: the verdicts of Theorem 1's analysis itself.

    Parameters
    ----------
    th : dict
        The Theorem 1 stage's result.

    Returns
    -------
    dict
    """
    v = th.get("verdict")
    if isinstance(v, dict):
        return dict(v)
    return {}


def _t1_verdict_cell(text: str):
    s = short_verdict(text)
    return cell(text, {"holds": "good", "does not hold": "bad", "contradicted": "diverged"}
                .get(s, "weak"))


# (Typst math of the corrected equation, the printed one, tag): the order of
# analysis.certificates.theorem1.THEOREM_ERRATA, whose reasons are printed beside them
THEOREM1_EQUATIONS = [
    ("dot(tilde(d))_xi = dot(d)_xi - k_3 tilde(d)_xi + k_3 tilde(m)_L phi / (m_Q + m_L)",
     "dot(tilde(d))_xi = dot(d)_xi - k_3 tilde(d)_xi + tilde(m)_L (macron(U) + l a) / "
     "(m_Q + m_L)", "Th. 1 proof"),
    ("phi = W + l a, quad W = macron(U) + (1 - 2 c_1^2) e_(xi 1) - hat(d)_xi",
     "macron(U) + l a", "13, 18"),
    ("a_m = gamma_1 / 2 (min_t abs(phi)^2) (gamma - k_(3,max) / (rho m_min)), quad "
     "rho in (0, 2)", "K (gamma - 1) / 2", "Th. 1"),
    ("k_(3 i) > 1, quad gamma > k_(3,max) / (2 m_min (1 - 1 / k_(3,min))), quad "
     "a_d = k_(3 i) (1 - rho / 2) - 1", "k_(3 i) > M = 1 + 1 / (2 (m_Q + m_L))", "Th. 1"),
    ("b = gamma K_max m_(L,max)^2 / 2 + E_xi^2 / 2 + E_eta^2 / 2, quad "
     "K_max = max_t abs(phi)^2 / m_min", "b = K gamma m_L^2 / 2 + E_xi^2 / 2 + E_eta^2 / 2",
     "Th. 1"),
    ("abs(dot(d)) <= E quad \"fails for the Dryden filters: not applicable\"",
     "abs(dot(d)) <= E", "Ass. 4"),
]


def theorem1_errata() -> list:
    """Equation blocks of the corrected Theorem 1, each with the printed form and its reason
    (from :data:`analysis.certificates.theorem1.THEOREM_ERRATA`).

    Returns
    -------
    list of dict
    """
    from analysis.certificates.theorem1 import THEOREM_ERRATA

    if len(THEOREM_ERRATA) != len(THEOREM1_EQUATIONS):
        raise ValueError("THEOREM1_EQUATIONS must follow "
                         "analysis.certificates.theorem1.THEOREM_ERRATA")
    out = []
    for e, (corr, printed, tag) in zip(THEOREM_ERRATA, THEOREM1_EQUATIONS):
        out.append(equation(corr, f"{esc(typeset_text(e['where']))}: printed ${printed}$; "
                            f"{esc(typeset_text(e['reason']))}.", tag))
    return out


# ----------------------------------------------------------------------------- theorem 1
def _cond_rows(conds):
    def row(c):
        if "regressor" in c["name"]:  # a yes/no condition recorded as 1/0 against 1
            return [plain(c["name"]), "yes" if c["value"] else "no", "yes", "-",
                    verdict_cell("holds" if c["holds"] else "does not hold")]
        return [plain(c["name"]), fmt(c["value"]), fmt(c["threshold"]),
                fmt(c["margin"]) if math.isfinite(c["margin"]) else "below the threshold",
                verdict_cell("holds" if c["holds"] else "does not hold")]
    return [row(c) for c in conds]


def _sentence(text) -> str:
    """A record's phrase as a sentence of the text: its first letter a capital."""
    t = plain(text)
    return t[:1].upper() + t[1:]


def _lmi_block(th):
    lm = th.get("lmi")
    if not lm:
        return None
    if not lm["axes"]:
        return paragraph(f"LMI bound: no bound claim, the run {lm['status']}.")
    rows = [[ax, fmt(v.get("l1_bound")), fmt(v["bound"]), fmt(v["ultimate_bound"]),
             fmt(v["simulated_peak"]),
             fmt(v["reachable_peak"]), fmt(v["inputs"]["d_dot_max"]),
             fmt(v["inputs"].get("w_m_max")) if "w_m_max" in v["inputs"] else "-",
             verdict_cell("holds" if v["holds"] else "does not hold")]
            for ax, v in lm["axes"].items()]
    return table(["Axis", "L1 bound", "LMI bound", "Ultimate bound", "Simulated peak",
                  "Reachable peak", m("sup|dot(d)|"), m("sup|w_m|"), "Bound holds"], rows,
                 "L1 (impulse-response) peak bound (primary, within ~1.1x of the reachable "
                 "peak) and LMI (invariant-ellipsoid) bound (cross-check) on "
                 "|(e1, e2, d_tilde)|^2 of each axis, "
                 "corrected error model, inputs taken from this run (after the fact): look at "
                 "the simulated peak against the bound; 'holds' asks it at every logged time. "
                 "The wind is held over each step, so its rate input is an impulse train and "
                 "its L1 term is the left Riemann sum of the impulse response (k dt/(1 - "
                 f"e^(-k dt)) times the integral for d_tilde). {_sentence(lm['certified_for'])}. "
                 f"Premises: {plain(lm.get('verdict', ''))}.",
                 units=["", E_UNIT, E_UNIT, E_UNIT, E_UNIT, E_UNIT, "m/s^3", "m/s^2", ""],
                 align="lrrrrrrrl", size=7.5)


def _dtfree_blocks(th):
    d = th.get("dt_free")
    if not d:
        return []
    if not d.get("peak_to_peak"):
        return [paragraph(f"dt-free bounds: no bound claim, the run {d['status']}.")]
    ms = (d.get("mean_square") or {}).get("axes", {})
    rows = []
    for ax, v in d["peak_to_peak"]["axes"].items():
        w = ms.get(ax)
        rows.append([ax, fmt(v["bound"]), fmt(v["simulated_peak"]),
                     verdict_cell("holds" if v["holds"] else "does not hold"),
                     fmt(w["bound"]) if w else "not applicable",
                     fmt(w["simulated_time_mean"]) if w else "not applicable",
                     (verdict_cell("holds" if w["holds"] else "does not hold")
                      if w and w["holds"] is not None else cell("not evaluated", "weak"))])
    out = [paragraph("Premises of the dt-free bounds on this run (thrust model, no actuator "
                     "limit active, the acceleration mismatch carried as an input; Assumption 4 "
                     f"is what they replace): {plain(d.get('verdict', 'not checked'))}."),
           table(["Axis", "Peak-to-peak bound", "Simulated peak", "Holds", "Mean-square bound",
                  "Simulated time mean", "Holds"], rows,
                 "Bounds that do not depend on the step dt beside the "
                 "simulated values they bound: peak-to-peak for |d| <= sup|d| and |w_m| <= "
                 "sup|w_m| of this run; mean square of |x|^2 over wind realisations, compared "
                 "with this run's time average (one seed).",
                 units=["", E_UNIT, E_UNIT, "", E_UNIT, E_UNIT, ""], align="lrrlrrl",
                 size=7.5)]
    sw = d.get("smoothed_wind")
    if sw:
        out.append(paragraph(
            f"Smoothed wind (an extra roll-off tau = {sw['tau_s']:.3g} s makes Assumption 4 "
            f"hold in probability): E_xi = {fmt(sw['E_xi'])} m/s^3, E_eta = {fmt(sw['E_eta'])} "
            f"rad/s^3 (model property, dt-free); the corrected 2b/a with them is "
            f"{fmt(sw['corrected_bound'])} (a = {fmt(sw['corrected_a'])} 1/s). {plain(sw['note'])}."
            + _smoothed_comparison(sw)))
    return out


def _smoothed_comparison(sw) -> str:
    """The smoothed-wind run beside its bound (absent in older JSON: empty)."""
    run, pr = sw.get("smoothed_run"), sw.get("printed")
    if not run or not pr:
        return ""
    if run["status"] != "finished":
        return f" Smoothed-wind run: diverged at t = {run['t_end_s']:.4g} s ({run['status']})."
    txt = (f" Smoothed-wind run (seed {run['seed']}): printed-reading 2b/a = "
           f"{fmt(pr['bound'])} against max e = {fmt(pr['simulated_peak'])} "
           f"({'holds' if pr['holds'] else 'does not hold'})")
    co = sw.get("corrected") or {}
    if co.get("conditions_hold"):
        txt += (f"; corrected 2b/a = {fmt(co['bound'])} against max e after t' = "
                f"{fmt(co['max_e_after_t_prime'])} "
                f"({'holds' if co['holds'] else 'does not hold'})")
    else:
        txt += "; corrected reading not applicable (its conditions fail)"
    return txt + "."


def _premises_table(th):
    """The run's premises of every certificate on the page, each with its value and whether it
    held (analysis/certificates/premises.py)."""
    rows = []
    for p in th["premises"]:
        v = p["value"]
        if isinstance(v, dict):
            v = ", ".join(f"{k}: {x['saturated_steps']} steps" for k, x in v.items())
        rows.append([plain(p["name"]), verdict_cell("holds" if p["holds"] else "does not hold"),
                     fmt(p["t_fail"]) if p["t_fail"] is not None else "-",
                     plain(v) if isinstance(v, str) else fmt(v)])
    return table(["Premise", "Held", "First failed at", "Value"], rows,
                 "The premises of Theorem 1 (both readings) on this run; a certificate is "
                 f"'certified' only when all held. Here: {plain(th['premises_verdict'])}.",
                 units=["", "", "s", ""], widths=["1fr", "auto", "auto", "1.2fr"],
                 align="llrl", size=7.5)


def _theorem_caption(th) -> str:
    """The caption of e(t) against the bounds the figure draws (a reading without a finite
    bound has no line, and the caption says so)."""
    drawn, none = [], []
    for key in ("printed", "corrected"):
        b = (th.get(key) or {}).get("bound")
        (drawn if b is not None and math.isfinite(b) else none).append(key)
    txt = "e(t) of Theorem 1 along Scenario 3 (designed controller) against 2b/a "
    txt += ("of the " + " and the ".join(drawn) + " reading" + ("s" if len(drawn) > 1 else "")
            if drawn else "(no finite bound in either reading)")
    if none and drawn:
        txt += "; the " + " and ".join(none) + " reading has no finite bound, so no line"
    if not th["assumptions"]["4"]["holds"]:
        txt += ". Not applicable: Assumption 4 fails, so the lines bound nothing"
    return txt + "; look at the gap between the curve and the bound."


def chapter_theorem(r):
    """Theorem 1 in two readings: Assumption 4, conditions, constants, verdicts, the LMI and
    dt-free bounds beside simulation, and e(t).

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    th = r["theorem"]
    a4 = th["assumptions"]["4"]
    run = th["run"]
    vs = theorem_verdicts(th)
    emp = th["empirical"]
    vrows = []
    for key, title in READINGS:
        rd = th[key]
        vrows.append([title, verdict_cell("holds" if rd["satisfied"] else "does not hold"),
                      fmt(rd["a"]), plain(rd["a_limited_by"]), fmt(rd["b"]), fmt(rd["bound"]),
                      _t1_verdict_cell(vs.get(key, "not evaluated"))])
    a4t = table(["Assumption", "Holds", "Why"],
                [[cell("4: |d_dot| <= E"), verdict_cell("holds" if a4["holds"] else
                                                        "does not hold"), plain(a4["why"])]]
                + ([["relative degree of each filter", "-",
                     ", ".join(f"{k}: {v}" for k, v in a4["relative_degrees"].items())]]
                   if a4.get("relative_degrees") else []),
                "Assumption 4 checked from the wind model, not assumed. When it fails the "
                "theorem is not applicable, whatever e(t) does.",
                widths=["auto", "auto", "1fr"], align="lll")
    vt = table(["Reading", "Conditions", "a", "a limited by", "b", "2b/a", "Verdict"], vrows,
               "Theorem 1 in both readings: conditions with the run's gains, the constants and "
               "the verdict (a verdict is 'not applicable' when Assumption 4 or a condition "
               "fails, never 'holds').",
               units=["", "", "1/s", "", E_UNIT, E_UNIT, ""],
               widths=["auto", "auto", "auto", "1fr", "auto", "auto", "1.8fr"], align="llrlrrl",
               size=7.5)
    pr, co = th["printed"], th["corrected"]
    by = th["E"]["by_step"]
    consts = _constants_rows(th)
    brows = [[k, fmt(v["xi"], 3), fmt(v["eta"], 3)] for k, v in by.items()]
    return chapter(
        "Theorem 1",
        paragraph("Theorem 1 states that, if its gain conditions hold and the wind disturbance "
                  "has a bounded derivative (Assumption 4), the error e(t) of the closed loop "
                  "is ultimately bounded by 2b/a. It is checked in two readings: as printed, and "
                  "corrected (the observer-error equation carries k3, the mass law needs the "
                  "regressor W + l a, M at the lightest payload, m_L^2 at the heaviest; "
                  "derivation and equations in the Model and errata chapter). The corrected "
                  "gain threshold is sharp over Lyapunov functions "
                  "that weight the blocks e1, e2, d_tilde (per axis) and m_tilde: the least "
                  "gamma for which one of them has a negative definite derivative, found by an "
                  "SDP and checked by a second method and a grid over the weights "
                  "(in the test suite); below it no V of that family gives a bound. "
                  "The paper's V and fixed Young weights give larger, sufficient thresholds, "
                  "listed beside it. "
                  f"Run: {run['source']}, {run['controller']} controller, seed {run['seed']} "
                  f"({run['n_seeds']} seed), {run['status']}."),
        a4t, _premises_table(th), vt,
        paragraph(f"Empirical check against the printed 2b/a: {plain(emp['text'])}. Table 3's "
                  "gains satisfy the corrected gain conditions (k3 and gamma): "
                  f"{'yes' if co['paper_gains_satisfy'] else 'no'}; the corrected reading as a "
                  f"whole {'holds' if co['satisfied'] else 'does not hold'} (table above)"
                  + ("" if co["satisfied"] else ", because the controller's mass law uses "
                     + UBAR_FORMS.get(co["controller_ubar_form"], co["controller_ubar_form"]))
                  + "."),
        *_printed_equations(),
        table(["Condition", "Value", "Threshold", "Margin", "Holds"], _cond_rows(pr["conditions"]),
              "Conditions as printed with the run's gains; the threshold of k3 is M at the "
              "lightest payload. Look at the margins: the smallest limits a.", align="lrrrl"),
        heading("Conditions of the corrected reading"),
        equation("k_(3 i) > 1, quad gamma > k_(3,max) / (2 m_min (1 - 1 / k_(3,min))), \\ "
                 "a = min{c_(1 i), c_(2 i), k_(1 i) - 1/2, k_(2 i) - 1/2, "
                 "k_(3 i) (1 - rho/2) - 1, k_(4 i) - 1, \\ "
                 "gamma_1 / 2 abs(phi)^2_min (gamma - k_(3,max) / (rho m_min))}",
                 "Young's inequality on the $k_3 tilde(m)_L tilde(d)$ term with a free weight "
                 "$rho in (0, 2)$; the lightest total mass $m_min$ is the worst case.", "Th. 1c"),
        table(["Condition", "Value", "Threshold", "Margin", "Holds"],
              _cond_rows(co["conditions"]),
              "Conditions of the corrected reading with the run's gains (the last row: the "
              "mass law must use the regressor W + l a for the proof's cancellation).",
              align="lrrrl"),
        table(["Symbol", "Value", "Unit", "Note"], consts,
              "Constants of both readings along the run. Units: " + E_NORM + ".",
              widths=["auto", "auto", "auto", "1fr"], align="lrll"),
        table(["dt", m("E_xi"), m("E_eta")], brows,
              "E from the run's own wind draws at coarser steps. Look at the growth as dt "
              "shrinks (about sqrt(10) per decade): d has no bounded derivative, Assumption 4 "
              "fails, and 2b/a is as large as the step makes it.",
              units=["s", "m/s^3", "rad/s^3"]),
        heading("Bounds beside simulation (after the fact, for inputs within the stated "
                "bounds)"),
        _lmi_block(th),
        *_dtfree_blocks(th),
        figure(lambda: plots.fig_theorem(th), _theorem_caption(th), "theorem1"),
    )



def _constants_rows(th) -> list:
    """The Symbol/Value/Unit/Note rows of both readings' constants along the run."""
    co, emp, run = th["corrected"], th["empirical"], th["run"]
    return [
        [m("M"), fmt(th["M"]), "-", f"1 + 1/(2 (m_Q + m_L)); the k3 conditions use the "
         f"lightest payload; m_L = {fmt(th['m_l_used_in_b'])} kg in b"],
        [m("gamma"), fmt(th["gamma"]), "-", "gamma_2 / gamma_1"],
        [m("K_min"), fmt(th["K"]["min"]), K_UNIT, th["K"]["source"]],
        [m("K_max"), fmt(th["K"]["max"]), K_UNIT, th["K"]["source"]],
        [m("E_xi"), fmt(th["E"]["xi"]), "m/s^3", f"sup |d_xi_dot| at dt = {th['E']['dt_s']:g} s"],
        [m("E_eta"), fmt(th["E"]["eta"]), "rad/s^3",
         f"sup |d_eta_dot| at dt = {th['E']['dt_s']:g} s"],
        [m("a"), fmt(th["a"]), "1/s", f"printed; limited by {plain(th['a_limited_by'])}"],
        [m("b"), fmt(th["b"]), B_UNIT, "printed"],
        [m("2b/a"), fmt(th["bound"]), E_UNIT, "printed ultimate bound on e"],
        [m("b/a"), fmt(th["V_bound"]), E_UNIT, "printed ultimate bound on V"],
        [m("gamma_min"), fmt(co["gamma_min"]), "-", "corrected, sharp: least gamma over the "
         "weights of V (SDP)"],
        [m('gamma_"paper V"'), fmt(co["gamma_paper_v"]), "-", "corrected, exact with the paper's "
         "V (unit weights)"],
        [m('gamma_"Young"'), fmt(co["gamma_young"]), "-", "corrected, fixed Young weights "
         "(sufficient only)"],
        [m("rho"), fmt(co["rho"], 5), "-", "Young weight maximising a of the fixed-weights figure"],
        [m("min|phi|^2"), fmt(co["phi2"]["min"]), "m^2/s^4", "corrected regressor W + l a"],
        [m("max|phi|^2"), fmt(co["phi2"]["max"]), "m^2/s^4", "corrected regressor W + l a"],
        [m("m_min"), fmt(co["m_min_kg"]), "kg", "corrected: lightest total mass"],
        [m("a_c"), fmt(co["a"]), "1/s", "corrected, best weighted V (S-procedure LMI; weights "
         "scaled to least 1)"],
        [m("2b_c/a_c"), fmt(co["bound"]), E_UNIT, "corrected bound on e after t': "
         "2 (p_max/p_min) b/a of the best weighted V"],
        [m("max e"), fmt(emp.get("max_e")), E_UNIT, f"simulated, whole run ({run['status']})"],
        [m("t'"), fmt(emp.get("t_prime")), "s", "e <= printed 2b/a from t' on"],
    ]


def _printed_equations() -> list:
    """The heading, equations and symbol definitions of Theorem 1 as printed."""
    return [
        heading("Conditions and constants as printed"),
        equation("k_(1 i) > 1/2, quad k_(2 i) > 1/2, quad k_(3 i) > M, quad k_(4 i) > 1, quad "
                 "gamma = gamma_2 / gamma_1 > 1, quad i = 1, 2, 3",
                 "the conditions of Theorem 1; $M$ is evaluated at the lightest payload, the "
                 "worst case for $k_3 > M$.", "Th. 1"),
        equation("M = 1 + 1 / (2 (m_Q + m_L)), quad "
                 "K = ((macron(U) + l a)^T (macron(U) + l a)) / (m_Q + m_L)",
                 "$M$ is defined in the proof of Theorem 1; $K$ varies along a run, so $a$ "
                 "takes its lower and $b$ its upper bound.", "Th. 1"),
        equation("a = min_i min{c_(1 i), c_(2 i), k_(1 i) - 1/2, k_(2 i) - 1/2, k_(3 i) - M, "
                 "k_(4 i) - 1, K_min (gamma - 1)/2}", "as printed, with $K$ bounded below.",
                 "Th. 1"),
        equation("b = K_max gamma m_L^2 / 2 + E_xi^2 / 2 + E_eta^2 / 2, quad "
                 "e(t) <= (2 b) / a quad (t >= t')", "as printed, with $K$ bounded above.",
                 "Th. 1"),
        equation("e = norm(e_(xi 1))^2 + norm(e_(xi 2))^2 + norm(e_(eta 1))^2 + "
                 "norm(e_(eta 2))^2 + tilde(m)_L^2 / (gamma_1 (m_Q + m_L)) + "
                 "norm(tilde(d)_xi)^2 + norm(tilde(d)_eta)^2", "the error of Theorem 1 with "
                 "the square of the mass error that $V = e slash 2$ requires (Model and errata "
                 "chapter).",
                 "Th. 1"),
        definitions([
            ("c_(1 i), k_(1 i)", "position backstepping gains, axis $i = x, y, z$ [1/s]"),
            ("c_(2 i), k_(2 i)", "attitude backstepping gains, axis $i = phi, theta, psi$ "
                                 "[1/s]"),
            ("k_(3 i), k_(4 i)", "disturbance-observer gains, Eq. (15), (16) [1/s]"),
            ("gamma_1, gamma_2", "mass-law gains of Eq. (13); $gamma = gamma_2 slash gamma_1$ "
                                 "[-]"),
            ("m_Q, m_L, l", "quadrotor mass, payload mass [kg]; cable length [m]"),
            ("M", "$1 + 1 slash (2 (m_Q + m_L))$, the threshold of $k_3$ [-]"),
            ("macron(U), a", "the virtual control of Eq. (12) and the payload acceleration term "
                             "of Eq. (6); $K$ their squared norm over the total mass"),
            ("phi = W + l a", "the regressor of the corrected reading ($W$ the bracket of "
                              "Eq. (18)) [m/s#super[2]]"),
            ("E_xi, E_eta", "bounds of $|dot(d)_xi|$ [m/s#super[3]], $|dot(d)_eta|$ "
                            "[rad/s#super[3]] (Assumption 4); white-noise-driven Dryden filters "
                            "make them grow like $d t^(-1 slash 2)$"),
            ("e_(xi 1), e_(xi 2)", "position and velocity tracking errors [m], [m/s]"),
            ("e_(eta 1), e_(eta 2)", "attitude and rate errors [rad], [rad/s]"),
            ("tilde(m)_L, tilde(d)", "mass and disturbance estimation errors [kg], "
                                     "[m/s#super[2]]"),
            ("e, V = e slash 2", "the error and Lyapunov function of Theorem 1, sums of squared "
                                 "errors each in SI units (written SI#super[2])"),
            ("a, b", "decay rate [1/s] and the constant of $dot(V) <= -a V + b$"),
        ]),
    ]

# ----------------------------------------------------------------------------- tuning
def _sim_cells(s, get):
    """One simulated quantity of the tuning runs: a number, or the run's divergence."""
    if s["status"] != "finished":
        return diverged_cell(s["t_end_s"], str(s.get("reason") or s["status"]))
    return fmt(get(s), 4)


def tuning_verdict(tu) -> str:
    """One rule over the tuning's figures: the tuned gains are better when they lower every
    bound that applies to the run (the L1 and LMI bounds; the printed 2b/a does not apply while
    Assumption 4 fails) and the simulated errors; worse when they raise all of them; mixed
    otherwise. Returns the sentence with the ratios (tuned over paper)."""
    sp, st = tu["simulation"]["paper"], tu["simulation"]["tuned"]
    if st["status"] != "finished":
        return "Verdict on the tuning: worse: the tuned gains' run diverged."
    pairs = [("L1 bound", tu.get("l1_bound_paper"), tu.get("l1_bound_tuned")),
             ("LMI bound", tu["lmi_bound_paper"], tu["lmi_bound_tuned"])]
    if sp["status"] == "finished":
        pairs += [(f"max |e_{ax}|", sp["max_abs_error"][ax], st["max_abs_error"][ax])
                  for ax in ("x", "y", "z")]
    ratios = [(k, b / a) for k, a, b in pairs if a and b]
    if not ratios:
        return "Verdict on the tuning: undecided (no bound or error of both gain sets)."
    up = [k for k, q in ratios if q > 1]
    verdict = "better" if not up else ("worse" if len(up) == len(ratios) else "mixed")
    pb = tu["bound_tuned"] / tu["bound_paper"] if tu["bound_paper"] else None
    a4 = tu["assumption_4"]["holds"]
    return (f"Verdict on the tuning: {verdict.upper()}. The search lowers the printed 2b/a "
            + (f"{1 / pb:.2g}-fold" if pb and pb < 1 else "not at all")
            + ("" if a4 else " (a bound that does not apply here: Assumption 4 fails)")
            + "; tuned over paper gains: " + ", ".join(f"{k} {q:.2g}x" for k, q in ratios)
            + (". The tuned gains are not recommended." if verdict == "worse" else "."))


def chapter_tuning(r):
    """The cvxpy gain search: gains, every binding constraint, bounds before and after the
    fact, the secondary objective, and both gain sets simulated (None-safe on divergence).

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    tu = r["tuning"]
    g = tu["gains"]
    pg = r["params"]["gains"].to_dict()
    pv = tu.get("primary_gains", g)
    grows = []
    for k in ("c1", "k1", "c2", "k2", "k3", "k4"):
        grows.append([k, ", ".join(fmt(v, 3) for v in pg[k]),
                      ", ".join(fmt(v, 3) for v in pv[k]),
                      ", ".join(fmt(v, 3) for v in g[k]), "1/s"])
    for k in ("gamma1", "gamma2"):
        grows.append([k, fmt(pg[k]), fmt(pv[k]), fmt(g[k]), "-"])
    sp, st = tu["simulation"]["paper"], tu["simulation"]["tuned"]
    af = tu["after_the_fact"]
    crow = [["2b/a (search's K, E)", fmt(tu["bound_paper"]), fmt(tu["bound_tuned"]), E_UNIT],
            ["2b/a after the fact (tuned run's own K, E)", "-", fmt(af["bound"]), E_UNIT],
            ["L1 peak bound (after the fact, run's inputs)", fmt(tu.get("l1_bound_paper")),
             fmt(tu.get("l1_bound_tuned")), E_UNIT],
            ["LMI bound (cross-check; after the fact)", fmt(tu["lmi_bound_paper"]),
             fmt(tu["lmi_bound_tuned"]), E_UNIT],
            ["simulated peak e (window)", fmt(tu["simulated_peak_error_paper"]),
             fmt(tu["simulated_peak_error_tuned"]), E_UNIT]]
    for ax in ("x", "y", "z"):
        crow.append([f"max |e_{ax}|", _sim_cells(sp, lambda s, ax=ax: s["max_abs_error"][ax]),
                     _sim_cells(st, lambda s, ax=ax: s["max_abs_error"][ax]), "m"])
    for key, lab, u in (("thrust_rms_N", "thrust rms", "N"), ("thrust_peak_N", "thrust peak",
                                                              "N"),
                        ("torque_rms_Nm", "torque rms", "N m"),
                        ("torque_peak_Nm", "torque peak", "N m")):
        crow.append([lab, _sim_cells(sp, lambda s, key=key: s["effort"][key]),
                     _sim_cells(st, lambda s, key=key: s["effort"][key]), u])
    crow.append(["max swing", _sim_cells(sp, lambda s: max(s["max_swing_rad"].values())),
                 _sim_cells(st, lambda s: max(s["max_swing_rad"].values())), "rad"])
    crow.append(["run status", sp["status"], st["status"], "-"])
    hv = tu["hover_linear_max_real_pole"]
    hs = tu["hover_swing_damping"]
    crow.append(["hover max Re(pole)", fmt(hv["paper"]), fmt(hv["tuned"]), "1/s"])
    crow.append(["hover swing damping ratio", fmt(hs["paper"]), fmt(hs["tuned"]), "-"])
    arow = [["K min / max", f"{fmt(tu['K']['min'])} / {fmt(tu['K']['max'])}",
             f"{fmt(af['K']['min'])} / {fmt(af['K']['max'])}", K_UNIT],
            [m("E_xi"), fmt(tu["E"]["xi"]), fmt(af["E"]["xi"]), "m/s^3"],
            [m("E_eta"), fmt(tu["E"]["eta"]), fmt(af["E"]["eta"]), "rad/s^3"],
            ["a", "-", fmt(af["a"]), "1/s"], ["b", "-", fmt(af["b"]), B_UNIT],
            ["2b/a", fmt(tu["bound_tuned"]), fmt(af["bound"]), E_UNIT]]
    a4 = tu["assumption_4"]
    return chapter(
        "Gain tuning",
        paragraph("A cvxpy search of (c1, k1, c2, k2, k3, k4, gamma) minimising the printed 2b/a "
                  "under Theorem 1's conditions and practical limits, solved exactly as a "
                  "linear-fractional program and checked by a DQCP bisection; among the optimal "
                  "gains a secondary LP picks the least normalised gain norm. "
                  f"Objective: {tu['objective']}. Assumption 4 "
                  f"{'holds' if a4['holds'] else 'fails'} for this wind, so the objective is a "
                  "figure of merit at the step dt, not a guarantee. The L1 peak bound and the "
                  "LMI (invariant-ellipsoid) bound of each axis's error dynamics are after the "
                  "fact, for inputs within the bounds taken from each run."),
        table(["Solver", "Status", "DQCP bisection bound", "Relative gap", "Min slack"],
              [[tu["solver"], tu["status"], fmt(tu["dqcp_check"]["bound"], 8),
                fmt(tu["dqcp_check"]["relative_gap"], 2), fmt(tu["min_constraint_slack"], 3)]],
              "The exact solution is checked by a DQCP bisection: the gap should be near zero.",
              align="llrrr"),
        table(["Gain", "Paper (Table 3)", "First LP vertex", "Tuned", "Unit"], grows,
              "Gains per axis: the paper's, the primary optimum (first LP vertex) and the tuned "
              "gains after the secondary objective (the mass-law gains of Eq. (13) unitless, as "
              "in the paper: numbers with SI quantities).", align="lllll", size=8),
        paragraph(f"Secondary objective: {plain(tu['secondary_objective'])}. Tuned gains "
                  "satisfy the printed conditions: "
                  f"{'yes' if tu['conditions_satisfied'] else 'no'}; the "
                  "corrected ones (the same function as the Theorem 1 chapter, with the "
                  "controller's mass-law regressor): "
                  f"{'yes' if tu['corrected_conditions_satisfied'] else 'no'} "
                  f"({plain(tu['corrected_verdict'])}). a is limited "
                  f"by: {plain(', '.join(tu['binding_a_terms']))}. A second search minimises the "
                  "corrected reading's 2b/a with the fixed Young weights (one LP per rho, "
                  f"best rho = {fmt(tu['corrected_search']['rho'], 3)}): 2b/a = "
                  f"{fmt(tu['corrected_search']['bound_young'])}; the sharp corrected bound "
                  "(best weighted V) of the paper's, the printed search's and the corrected "
                  "search's gains: " + ", ".join(
                      fmt(tu['corrected_search']['corrected_bounds'][k]['sharp'])
                      for k in ("paper", "printed_search", "corrected_search")) + "."),
        heading(f"Binding constraints ({len(tu['binding_constraints'])})"),
        items([plain(b) for b in tu["binding_constraints"]]) if tu["binding_constraints"] else
        paragraph("No constraint is binding."),
        table(["Quantity", "Search (paper gains' run)", "Tuned gains' own run", "Unit"], arow,
              f"After the fact: {plain(af['note'])}.", widths=["1fr", "auto", "auto", "auto"],
              align="lrrl"),
        table(["Quantity", "Paper gains", "Tuned gains", "Unit"], crow,
              "Bounds and the simulated Scenario 3 run "
              f"({tu['simulation']['n_seeds']} seed, seed {tu['simulation']['seed']}) with both "
              "gain sets: look at whether the tuned gains lower the bound without raising the "
              "effort; a diverged run is shown as such.",
              widths=["1fr", "auto", "auto", "auto"], align="lrrl"),
        paragraph(tuning_verdict(tu)),
        figure(lambda: plots.fig_bounds(tu), "Bounds on e from Theorem 1 and from the LMIs, "
               "and the simulated peak of e over the window, paper against tuned gains "
               "(log scale; a diverged run has no bar).", "bounds"),
    )


# ----------------------------------------------------------------------------- loops
def _db(v):
    return fmt(v, 4) if math.isfinite(v) else "none"


def _margin_rows(margins):
    rows = []
    for ch, mg in margins.items():
        wd = mg.get("delay_crossover_rad_s")
        rows.append([ch, _db(mg["gain_lower_db"]), _db(mg["gain_upper_db"]),
                     fmt(mg["phase_deg"]), fmt(mg["delay_s"]), fmt(wd) if wd else "-",
                     fmt(mg["min_abs_1_plus_L"], 3), fmt(mg["disk"]["alpha"], 3),
                     fmt(mg["disk"]["gain_db"], 4), fmt(mg["disk"]["phase_deg"], 4)])
    return rows


def _response_figures(lp) -> list:
    """Bode (magnitude and phase), Nyquist and |L|, |S|, |T| of the recorded loop responses,
    each channel with its margins marked (none without the record)."""
    resp = lp.get("responses")
    if not resp:
        return []
    mg = lp["margins"]
    return [
        figure(lambda: loopplots.fig_bode(resp, mg), "Bode magnitude and phase of the loop "
               "transfer L with the loop broken at each actuator channel: the circle marks the "
               "gain crossover where the phase margin of the margin table is read, the square "
               "the phase crossover of its lower gain margin.", "bode"),
        figure(lambda: loopplots.fig_nyquist(resp, mg), "Nyquist plots of L near the critical "
               "point -1: the closest approach of the curve to -1 is min|1 + L| of the margin "
               "table (dotted circle); an encirclement count that changes with a gain change "
               "is what the gain margins measure.", "nyquist"),
        figure(lambda: plots.fig_sensitivity(resp), "Loop transfer |L|, sensitivity |S| and "
               "complementary sensitivity |T| with the loop broken at each actuator channel; "
               "peaks of |S| above 1 mark small margins.", "sensitivity"),
    ]


def _psd_figure(r) -> list:
    """Scenario 1's measured error PSD against the loop's predicted wind-to-error response."""
    sc = (r.get("scenarios") or {}).get(1)
    w2e = r["loops"].get("wind_to_error")
    if not sc or not w2e:
        return []
    run = sc["run"]
    return [figure(lambda: histories.fig_error_psd(run, w2e), "Scenario 1, designed "
                   "controller: PSD of the tracking error in the metric window (Welch, Hann, "
                   "mean over the seeds) against the hover loop's prediction |G|^2 Phi_F, the "
                   "wind-to-error gain of the loop analysis applied to the PSD of the run's own "
                   "wind force. Where they part, the helix (not hover) and the nonlinearity "
                   "shape the error.", "error-psd")]


def chapter_loops(r):
    """Linearised loop: poles, swing mode, margins (lower/upper gain, delay over all
    crossovers, disk), wind-to-error gains, frozen-time points and the thrust model.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    lp = r["loops"]
    pts = lp["points"]
    pt = pts[0]
    sw = lp["swing_mode"]
    summary = table(["Quantity", "Value", "Unit"], [
        ["thrust model", lp.get("thrust_model", "commanded"), "-"],
        ["linearisation", lp.get("linearisation", "equilibrium"), "-"],
        ["closed loop stable (every point)", "yes" if lp["stable"] else "no", "-"],
        ["max Re(pole)", fmt(pt["max_real_pole"]), "1/s"],
        ["equilibrium m_hat", fmt(pt["equilibrium"]["m_hat"]), "kg"],
        ["equilibrium d_hat_z", fmt(pt["equilibrium"]["d_hat_z"]), "m/s^2"],
        ["swing mode, open loop (undamped)", fmt(sw["open_loop_rad_s"]), "rad/s"],
        ["swing mode, closed loop", fmt(sw["closed_loop_rad_s"]), "rad/s"],
        ["swing damping ratio, closed loop", fmt(sw["closed_loop_damping"]), "-"],
        ["swing mode identified by", sw.get("identified_by", "participation factors"), "-"],
    ], f"The linearisation point ({pt['label']}) and its swing mode.",
        widths=["auto", "1fr", "auto"], align="lll")
    margins = table(["Channel", "GM-", "GM+", "PM", "Delay margin", "at", "min|1+L|",
                     "Disk alpha", "Disk GM", "Disk PM"], _margin_rows(lp["margins"]),
                    "Margins with the loop broken at one actuator channel, the others closed. "
                    "GM-: the gain reduction, GM+: the gain increase that destabilise; the delay "
                    "margin is the minimum over all gain crossovers ('at' the binding one); "
                    "look at min|1+L| and the disk margins, which hold for simultaneous gain "
                    "and phase changes (disk GM in dB, the gain change the disk allows).",
                    units=["", "dB", "dB", "deg", "s", "rad/s", "-", "-", "dB", "deg"],
                    size=7.5)
    blocks = [summary, margins]
    if len(pts) > 1:  # along the helix: frozen-time points, labelled as such
        prow = [[p["label"], fmt(p["max_real_pole"]), "yes" if p["stable"] else "no",
                 fmt(p["swing_mode"]["closed_loop_rad_s"]),
                 fmt(p["swing_mode"]["closed_loop_damping"])] for p in pts]
        blocks.append(table(["Point", "max Re(pole)", "Stable", "Swing mode", "Swing damping"],
                            prow, "Frozen-time linearisations along the helix: the loop frozen "
                            "at each t; these poles do not certify the time-varying loop.",
                            units=["", "1/s", "", "rad/s", "-"], align="lrlrr"))
    if "wind_to_error" in lp:
        dc = lp["wind_to_error"]["dc_gain_m_per_N"]
        blocks.append(table(["Axis", "With observer", "Without observer"],
                            [[k, fmt(dc["with_observer"][k], 3),
                              fmt(dc["without_observer"][k], 3)] for k in dc["with_observer"]],
                            "Static gain from wind force to position error: the observer should "
                            "drive it towards zero.", units=["", "m/N", "m/N"]))
    if "observer_vs_loop" in lp:
        ov = lp["observer_vs_loop"]

        def _v(x):
            return ", ".join(fmt(v) for v in x)

        blocks.append(table(["Loop", "Bandwidth or natural frequency"], [
            ["observer k3 (translation)", _v(ov["observer_bandwidth_xi_rad_s"])],
            ["observer k4 (attitude)", _v(ov["observer_bandwidth_eta_rad_s"])],
            ["position loop", _v(ov["position_loop_wn_rad_s"])],
            ["attitude loop", _v(ov["attitude_loop_wn_rad_s"])]],
            "Observer bandwidths against the loops they serve (x, y, z or phi, theta, psi).",
            units=["", "rad/s"], widths=["auto", "1fr"], align="ll"))
    notes = sorted({mg["note"] for mg in lp["margins"].values() if mg.get("note")})
    notes = [plain(n) for n in notes]
    body = r.get("loops_body")  # the physical thrust model, if a stage computed it
    if body:
        blocks += [heading("Body thrust model (|U| R(eta) e3)"),
                   table(["Channel", "GM-", "GM+", "PM", "Delay margin", "at", "min|1+L|",
                          "Disk alpha", "Disk GM", "Disk PM"], _margin_rows(body["margins"]),
                         "Margins with the rotors pushing along the body axis: the attitude "
                         "loop sits inside the translational one.",
                         units=["", "dB", "dB", "deg", "s", "rad/s", "-", "-", "dB", "deg"],
                         size=7.5)]
    return chapter(
        "Loop analysis",
        paragraph("The plant, the controller (observers, mass law, command filter) and the "
                  "closed loop as python-control NonlinearIOSystems built on the toolkit's own "
                  "kernels, linearised at hover with the load straight down and the adaptive and "
                  "observer states at their fixed point. Loops are broken one actuator channel at "
                  "a time with the others closed."),
        *blocks,
        items(["Note: " + n for n in notes]) if notes else None,
        markup("A gain margin 'none' means there is no phase crossover on that side: no gain "
               "change in that direction destabilises the loop."),
        figure(lambda: plots.fig_loops(lp), "Left: open- and closed-loop poles at hover (swing "
               "mode boxed; symmetric-log real axis). Right: wind force to position error with "
               "and without the observer; look at the low-frequency end.", "loops"),
        *_response_figures(lp),
        *_psd_figure(r),
    )
