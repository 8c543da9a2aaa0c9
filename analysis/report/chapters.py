"""The report's chapters: each a small function ``chapter_xxx(r) -> dict`` of plain data.

``r`` is the dict of stage results and run context built by
:func:`analysis.report.build_report` (keys ``model``, ``wind``, ``scenarios``, ``theorem``,
``tuning``, ``loops``, ``systems``, ``params``, ``context``). A chapter is made with the
constructors of :mod:`analysis.report.blocks` (paragraphs, tables with units, figures, equations);
the template renders them generically, so adding a chapter is adding a function to
:data:`CHAPTERS`, never a template edit.

Example
-------
>>> from analysis.report.blocks import chapter, paragraph, table, fmt
>>> def chapter_demo(r):
...     return chapter("Demo", paragraph("One number."),
...                    table(["quantity", "value"], [["M", fmt(r["theorem"]["M"])]],
...                          "M of Theorem 1.", units=["", "-"]))
>>> chapter_demo({"theorem": {"M": 1.15}})["title"]
'Demo'
"""

from __future__ import annotations

import math
import re

from quadload.params import ASSUMPTIONS, Gains, PlantParams, WindParams

from ..claims import PAPER
from ..figures import LABELS, figure_functions
from . import plots
from .blocks import (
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
    paragraph,
    table,
    verdict_cell,
)

__all__ = ["CHAPTERS", "ERRATA", "chapter_summary", "chapter_parameters", "chapter_model",
           "chapter_wind", "chapter_scenario", "chapter_theorem", "chapter_tuning",
           "chapter_loops", "chapter_assumptions", "claim_rows", "theorem_verdict",
           "assumption4_fails"]

AXES = ("x", "y", "z", "psi")
AXIS_UNIT = {"x": "m", "y": "m", "z": "m", "psi": "rad"}
AXIS_MATH = {"x": "e_x", "y": "e_y", "z": "e_z", "psi": "e_psi"}


# ----------------------------------------------------------------------------- helpers
def _paper_ref(claim: str) -> str:
    """The paper's figure/table a claim cites, from its trailing parenthesis."""
    mt = re.search(r"\(((?:Table|Figs?\.|Section)[^()]*)\)\s*$", claim)
    return mt.group(1) if mt else "text"


def _seeds_cell(c: dict, n_seeds: int) -> str:
    hf = c.get("holds_fraction")
    if hf is not None:
        return f"{round(hf * n_seeds)}/{n_seeds}"
    return f"median of {n_seeds}"


def claim_rows(r) -> list:
    """(scenario, claim dict, body-thrust claim dict or None, number of seeds) per claim."""
    out = []
    for n, s in r["scenarios"].items():
        js = s["json"]
        for c in js["claims"]:
            body = next((b for b in s["body_claims"] if b["claim"] == c["claim"]), None)
            out.append((n, c, body, js["runs"]))
    return out


def assumption4_fails(th) -> bool:
    """Assumption 4 (|d_dot| <= E) fails when E grows as the step shrinks: the finite-difference
    bound rises by more than a factor 2 per decade of dt (a bounded derivative would converge;
    white-noise-driven filters give about sqrt(10) = 3.16 per decade)."""
    by = th["E"].get("by_step", {})
    steps = sorted((float(k), v) for k, v in by.items())
    for (h0, e0), (h1, e1) in zip(steps, steps[1:]):
        per_decade = (max(e0["xi"], e0["eta"]) / max(e1["xi"], e1["eta"], 1e-300)) \
            ** (1.0 / max(math.log10(h1 / h0), 1e-12))
        if per_decade > 2.0:
            return True
    return False


def theorem_verdict(th) -> str:
    """"not applicable" when a gain condition or Assumption 4 fails (the theorem then
    guarantees nothing, whatever e does); else whether e stays below 2b/a. A verdict supplied
    by the Theorem 1 analysis itself (``th["verdict"]``) wins."""
    if th.get("verdict"):
        return th["verdict"]
    if not th["satisfied"] or assumption4_fails(th):
        return "not applicable"
    return "holds" if th["empirical"]["t_prime"] is not None else "does not hold"


def _value_or_diverged(c: dict, ax: str, key: str = "max_abs_error"):
    if c["status"] != "finished":
        return diverged_cell(c["t_end_s"], c["reason"].split(" at t")[0].replace("diverged: ",
                                                                                 ""))
    return fmt(c[key][ax])


def _band(c: dict, ax: str, key: str = "max_abs_error"):
    sp = c.get("spread", {}).get(key, {}).get(ax)
    if sp is None:
        return (cell("all diverged", "diverged"),) * 2 if c.get("spread") else ("n/a", "n/a")
    return fmt(sp["median"]), f"{fmt(sp['p5'], 3)} to {fmt(sp['p95'], 3)}"


def _ctl(name: str) -> str:
    """A controller's display name (the same as in the figures' legends)."""
    return LABELS.get(name, name)


def _doc_params(cls) -> dict:
    """{field: (meaning, unit)} parsed from a numpydoc Parameters section (unit in [..])."""
    out = {}
    doc = cls.__doc__ or ""
    lines = doc.splitlines()
    for i, ln in enumerate(lines):
        mt = re.match(r"\s{4}([a-z_0-9, ]+) : ", ln)
        if not mt:
            continue
        desc = []
        for nxt in lines[i + 1:]:
            if not nxt.startswith(" " * 8):
                break
            desc.append(nxt.strip())
        text = " ".join(desc)
        first = text.split(". ")[0]
        unit = re.search(r"\[([^\]]+)\]", first)
        meaning = re.sub(r"\s*\[[^\]]+\]", "", first).rstrip(".")
        for name in mt.group(1).split(","):
            out[name.strip()] = (meaning, unit.group(1) if unit else "-")
    return out


def _val(v):
    if isinstance(v, (list, tuple)):
        return ", ".join(fmt(x) for x in v)
    if isinstance(v, str):
        return v
    return fmt(v)


# ----------------------------------------------------------------------------- summary
def chapter_summary(r):
    """One page: every claim, the paper's figure, the verdict under each reading, the seeds."""
    ctx = r["context"]
    th = r["theorem"]
    rows = []
    for k, (n, c, body, nseed) in enumerate(claim_rows(r), 1):
        rows.append([str(k), f"S{n}", c["claim"], _paper_ref(c["claim"]),
                     verdict_cell(c["holds"]),
                     verdict_cell(body["holds"]) if body else cell("not evaluated", "weak"),
                     _seeds_cell(c, nseed)])
    rows.append([str(len(rows) + 1), "T1", "Theorem 1: e(t) <= 2b/a after some t' (Scenario 3, "
                 "designed controller)", "Theorem 1", verdict_cell(theorem_verdict(th)),
                 cell("not evaluated", "weak"), "1 (seed " + str(ctx["seed"]) + ")"])
    return chapter(
        "Summary of the paper's claims",
        paragraph(f"Each claim of the paper checked on {ctx['runs']} wind seeds per scenario "
                  f"(base seed {ctx['seed']}). Verdicts compare medians over the seeds of the "
                  "maxima over the metric window (after the initial transient); a diverged run "
                  "counts as failing to track, so a verdict never wins against a diverged run. "
                  "Two readings of Eq. (6): the paper's, where the commanded force U drives the "
                  "translation directly, and the physical one, where the thrust acts along the "
                  "body axis (|U| R(eta) e3). The evidence behind each verdict is in the "
                  "scenario chapters."),
        table(["#", "", "Claim", "Paper", "Verdict, paper's reading", "Verdict, body thrust",
               "Seeds"], rows,
              "Verdicts on the paper's claims. Look at the two verdict columns: where they "
              "differ, the claim depends on how Eq. (6) is read.",
              widths=["auto", "auto", "1fr", "auto", "2.3cm", "2.3cm", "auto"],
              align="rllllll", size=8),
        paragraph(f"Theorem 1 (last row): 2b/a = {fmt(th['bound'])} against max e = "
                  f"{fmt(th['empirical']['max_e'])}; the bound is dominated by E_eta = "
                  f"{fmt(th['E']['eta'])} at dt = {th['E']['dt_s']:g} s. Gain conditions with "
                  f"the paper's gains: {'satisfied' if th['satisfied'] else 'NOT satisfied'}. "
                  + ("Assumption 4 fails: the bound E on the disturbance rate grows as the step "
                     "shrinks (Theorem 1 chapter), so the theorem guarantees nothing and is not "
                     "applicable, although e stays below 2b/a on this run. "
                     if assumption4_fails(th) else "") +
                  "The theorem ignores the swing; the linearised hover loop has max Re(pole) = "
                  f"{fmt(r['loops']['points'][0]['max_real_pole'])} 1/s and swing damping ratio "
                  f"{fmt(r['loops']['swing_mode']['closed_loop_damping'])}."),
    )


# ----------------------------------------------------------------------------- parameters
def chapter_parameters(r):
    """Plant, gains and wind as used, each with its unit and meaning (from the docstrings)."""
    p = r["params"]
    gain_units = {"c1": "1/s", "k1": "1/s", "c2": "1/s", "k2": "1/s", "k3": "1/s", "k4": "1/s",
                  "gamma1": "Eq. (13)", "gamma2": "Eq. (13)"}

    def rows(obj, cls, units=None):
        doc = _doc_params(cls)
        out = []
        for k, v in obj.to_dict().items():
            meaning, unit = doc.get(k, ("", "-"))
            if units:
                unit = units.get(k, unit)
            out.append([k, _val(v) if v is not None else "V = w20", unit or "-",
                        meaning or "-"])
        return out

    hdr = ["Name", "Value", "Unit", "Meaning"]
    w = ["auto", "auto", "auto", "1fr"]
    return chapter(
        "Parameters",
        paragraph("The values every run of this report used, as read from the parameter "
                  "classes (quadload.params) with the report's configuration applied."),
        table(hdr, rows(p["plant"], PlantParams), "Plant (Table 1; the payload of Scenario 1 is "
              "assumed, A1).", widths=w, align="llll"),
        table(hdr, rows(p["gains"], Gains, gain_units), "Controller and observer gains (Table 3), "
              "one entry per axis (x, y, z or phi, theta, psi).", widths=w, align="llll"),
        table(hdr, rows(p["wind"], WindParams), "Wind and drag (Section 2.2, Table 2).",
              widths=w, align="llll"),
    )


# ----------------------------------------------------------------------------- model
# (Typst math, paper's equation, why it is written so: Typst markup with $inline math$)
ERRATA = [
    ("M_(12) = m_L l mat(0, c_beta; c_alpha c_beta, -s_alpha s_beta; "
     "s_alpha c_beta, c_alpha s_beta)", "3",
     "the printed '/' ($m_L slash cos beta$) is the cable length $l$, lost in the typesetting; "
     "columns $alpha$, $beta$; $c$ and $s$ are cos and sin."),
    ("M_(22) = m_L l^2 op(\"diag\")(cos^2 beta, 1)", "3",
     "the paper prints $cos^2 theta$; the payload's kinetic energy depends on the swing angle "
     "$beta$, not on the quadrotor's pitch."),
    ("C_(12) = m_L l C_1, quad C_(22) = m_L l C_2, quad "
     "C_1^((3,1)) = + c_alpha c_beta dot(alpha) - s_alpha s_beta dot(beta)", "3",
     "the printed sign of the (3,1) entry breaks energy conservation (checked below); the "
     "printed $m_L slash$ is $m_L l$ as in $M_(12)$."),
    ("F_a = (U_x, U_y, U_z, 0, 0, tau_phi, tau_theta, tau_psi)^T", "2",
     "the paper prints $U_y$ twice."),
    ("U = T R(eta) e_3, quad R = R_z (psi) R_y (theta) R_x (phi)", "4",
     "the printed third column of $R$ is not a rotation; the standard ZYX one is used."),
    ("dot.double(eta) = I^(-1) (tau - dot(eta) times I dot(eta)) + d_(w eta)", "6",
     "the $C_3$ block is garbled in print; the attitude rows use the paper's own Eq. (6)."),
    ("J^T J = op(\"diag\")(c_beta^2, 1)", "6",
     "$a$ contains the swing accelerations $dot.double(sigma)$, so the $xi$ and $sigma$ rows "
     "are solved together; the diagonal Schur complement gives the closed form."),
    ("phi_d = arcsin((U_x s_psi - U_y c_psi) / T), quad "
     "theta_d = op(\"atan2\")(U_x c_psi + U_y s_psi, U_z)", "19",
     "the printed form lacks the division by $T = |U|$ (its arcsin arguments are in newtons) "
     "and has the wrong signs for the paper's $z$-up frame; this is the exact inverse of "
     "$U = T R e_3$."),
    ("e = ... + tilde(m)_L^2 / (gamma_1 (m_Q + m_L)) + ...", "Th. 1",
     "$V$ requires the square of the mass error; $K$ is bounded below in $a$ and above in $b$."),
    ("sigma_w = 0.1 u_0, quad sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4",
     "7", "MIL-HDBK-1797 low-altitude intensities: $h$ in feet inside the formula (the "
     "constant 0.000823 is per foot), $u_0$ the wind speed at 20 ft."),
    ("2 L_w = h, quad L_u = 2 L_v = h / (0.177 + 0.000823 h)^1.2", "7",
     "the MIL-HDBK-1797 lengths the paper prints, $h$ in feet; the printed $plus.minus$ in "
     "$L_u$ is $+$."),
    ("T_q = (4 r)/(pi V), quad T_r = (3 r)/(pi V), quad "
     "G_q = (s slash V)/(T_q s + 1) H_w", "8",
     "Eq. (7) swaps $3r$ and $4r$; $Phi_q$ and $Phi_r$ carry $(omega slash V)^2$, so the "
     "filters carry $s slash V$; $K_p$ uses $sigma_w$ and $L_w$. Spectra are two-sided in "
     "rad/s."),
    ("F = lambda V abs(V)", "9",
     "the printed $lambda V^2$ is always positive and loses the wind's sign; Table 2's $eta$ and "
     "$sigma$ coefficients are used as counted there."),
]


def chapter_model(r):
    """The corrected equations, each with its reason, and the checks of this run."""
    mo = r["model"]
    blocks = [paragraph("The 8-DOF model of Section 2.1 is implemented with the corrections "
                        "below (/work/shared/ERRATA.md), checked in the test suite against an "
                        "independent sympy derivation of the Euler-Lagrange equations of "
                        "Eq. (1)-(3) at 120 random states and parameter sets (relative error "
                        "< 1e-10), by energy conservation, and by the hover swing frequency."),
              heading("Corrected equations")]
    for math_src, tag, why in ERRATA:
        blocks.append(equation(math_src, why, tag))
    blocks += [
        heading("Checks in this run"),
        table(["Check", "Value", "Unit"],
              [["relative drift of E - U.xi over 10 s (RK4, dt = 1 ms)",
                f"{mo['max_drift']:.3e}", "-"],
               ["hover swing natural frequency sqrt(g (m_Q + m_L)/(m_Q l))",
                f"{mo['swing_wn']:.5f}", "rad/s"]],
              "Model checks: the drift should be near round-off; the frequency is the "
              "closed form of the linearised hover swing.", widths=["1fr", "auto", "auto"]),
        figure(lambda: plots.fig_energy(mo), "Energy conservation. Look at the lower panel: "
               "with constant thrust U the quantity E - U.xi stays constant to the drift shown; "
               "the printed C1(3,1) sign would make it grow.", "energy"),
    ]
    return chapter("Model and errata", *blocks)


# ----------------------------------------------------------------------------- wind
def chapter_wind(r):
    """Dryden intensities, filter mismatch, sample statistics and the PSD figure."""
    w = r["wind"]
    wp = r["params"]["wind"]
    su, sv, sw = w["sigma"]
    lu, lv, lw = w["L"]
    mm = w["mismatch"]
    inten = table(["Quantity", "Symbol", "Value", "Unit"],
                  [["intensity", m("sigma_u"), f"{su:.4f}", "m/s"],
                   ["intensity", m("sigma_v"), f"{sv:.4f}", "m/s"],
                   ["intensity", m("sigma_w"), f"{sw:.4f}", "m/s"],
                   ["scale length", m("L_u"), f"{lu:.3f}", "m"],
                   ["scale length", m("L_v"), f"{lv:.3f}", "m"],
                   ["scale length", m("L_w"), f"{lw:.3f}", "m"],
                   ["altitude", m("h"), fmt(wp.altitude), "m"],
                   ["wind speed at 20 ft", m("u_0"), fmt(wp.w20), "m/s"],
                   ["airspeed in the filters", m("V"), fmt(wp.airspeed_used), "m/s"],
                   ["span", m("r"), fmt(wp.span), "m"]],
                  f"Dryden intensities and scale lengths ({wp.scales}).", align="llrl")
    mis = table(["Component", "max |dB|", "at omega", "Variance ratio"],
                [[k, f"{mm[k]['max_db']:.4f}", fmt(mm[k]["worst_omega_rad_s"]),
                  f"{mm[k]['variance_ratio']:.4f}"] for k in "uvwpqr"],
                "The paper's filters (Eq. 8) against the spectrum (Eq. 7, two-sided): look at "
                "the variance ratio, the share of sigma^2 the printed filter carries.",
                units=["", "dB", "rad/s", "-"])
    srows = []
    for (dt, form), d in w["samples"].items():
        row = [f"{dt:g}", form]
        for k in "uvwpqr":
            lo, hi = d[k]["band_std"]
            ok = lo <= d[k]["std"] <= hi
            row.append(cell(f"{d[k]['std']:.3f} / {d[k]['sigma']:.3f}", None if ok else "bad"))
        srows.append(row)
    samp = table(["dt", "form"] + [f"{k}: std / sigma" for k in "uvwpqr"], srows,
                 "Generated samples: sample std against sigma. A red cell is outside the band of "
                 "4 sd of the sample variance from the exact autocovariance; the std must not "
                 "depend on the step dt.",
                 units=["s", "", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"], size=7.5)
    prow = [[f"{dt:g}"] + [f"{d[k]['fraction_inside']:.3f}" for k in "uvwpqr"]
            for dt, d in w["psd"].items()]
    psd = table(["dt"] + list("uvwpqr"), prow,
                "Welch PSD (Hann, no overlap): fraction of frequencies in [4 bins, Nyquist/4] "
                "inside the 99 % chi-square band; near 0.99 is right.",
                units=["s"] + ["-"] * 6)
    return chapter(
        "Dryden wind",
        paragraph("Spectra of Eq. (7) as two-sided densities in rad/s (their integral over the "
                  "real line is sigma^2), with MIL-HDBK-1797 lengths. The exact filters are the "
                  "spectral factors, the paper's are first order for u, v, w; white noise of "
                  "two-sided density 1 drives them through an exact (Van Loan) discretisation, "
                  "so the sample std does not depend on the step."),
        inten, mis, samp, psd,
        figure(lambda: plots.fig_wind_psd(wp, r["context"]["quick"]),
               "Dryden spectra per component: Phi (Eq. 7, corrected), |G|^2 of the exact and the "
               "paper's filters, and the Welch estimate of generated samples. Look at where the "
               "dotted paper filter leaves the black spectrum (mid-band for v, w).", "wind_psd"),
    )


# ----------------------------------------------------------------------------- scenarios
FIG_CAPTIONS = {
    "fig03_wind": "Dryden gust velocities and rates of the first seed (paper Fig. 3).",
    "fig04_tracking": "Trajectory against the helix reference (paper Fig. 4); a cross marks "
                      "where a run diverged.",
    "fig05_disturbance_error": "Disturbance estimation error per axis (paper Fig. 5): the "
                               "smaller the band in the shaded window, the better the observer.",
    "fig04b_errors": "Tracking errors over time (Table 4); the table's maxima are taken in the "
                     "shaded window.",
    "fig06_mass_error": "Payload-mass estimation error (paper Fig. 6): look at whether it "
                        "returns to zero after each payload change.",
    "fig07_altitude_error": "Altitude error (paper Fig. 7) with and without the convergence "
                            "term.",
    "fig08_swing": "Swing angles (paper Fig. 8): compare the amplitude between controllers.",
    "fig09_tracking": "Trajectory with payload changes and wind (paper Fig. 9); a cross marks "
                      "where a run diverged.",
    "fig10_errors": "Tracking errors (paper Fig. 10); maxima in the shaded window.",
    "fig11_estimates": "Observer and mass-law estimates against the truth (paper Fig. 11).",
}


def _error_table(n, j):
    paper = PAPER.get(n, {}).get("table4_max_abs_error", {})
    rows = []
    for name, c in j["controllers"].items():
        for ax in AXES:
            med, band = _band(c, ax)
            row = ([cell(_ctl(name), rowspan=len(AXES))] if ax == AXES[0] else []) + \
                [m(AXIS_MATH[ax]), AXIS_UNIT[ax]]
            if paper:
                row.append(fmt(paper[name][ax]) if name in paper else "not in paper")
            div = c.get("diverged_runs", 0)
            row += [_value_or_diverged(c, ax), med, band,
                    cell(f"{div}/{c.get('runs', 1)}", "diverged" if div else None)]
            rows.append(row)
    hdr = ["Controller", "Axis", "Unit"] + (["Paper, Table 4"] if paper else []) + \
        [f"Seed {j['seed']}", "Median", "5-95 % band", "Diverged seeds"]
    return table(hdr, rows,
                 f"Maximum |error| over the window {j['window_s'][0]:g}-{j['window_s'][1]:g} s"
                 f" ({'side by side with the paper, ' if paper else ''}median and 5-95 % band "
                 f"over {j['runs']} seeds, finished seeds only; the last column counts the "
                 "diverged ones). A diverged seed is never a number.",
                 align="llcrrrrr" if paper else "llcrrrr", size=8)


def _effort_table(j):
    rows = []
    for name, c in j["controllers"].items():
        s, e = c["max_swing_rad"], c["effort"]
        rows.append([_ctl(name), fmt(s["alpha"], 3), fmt(s["beta"], 3), fmt(e["thrust_rms_N"], 3),
                     fmt(e["thrust_peak_N"], 3), fmt(e["torque_rms_Nm"], 3),
                     fmt(e["torque_peak_Nm"], 3)])
    return table(["Controller", m("max|alpha|"), m("max|beta|"), "thrust rms", "thrust peak",
                  "torque rms", "torque peak"], rows,
                 f"Swing and control effort over the window, seed {j['seed']} (up to the "
                 "divergence time for a diverged run).",
                 units=["", "rad", "rad", "N", "N", "N m", "N m"])


def chapter_scenario(n: int):
    """The builder of the chapter of Scenario ``n``."""

    def build(r):
        s = r["scenarios"][n]
        j = s["json"]
        run = s["run"]
        blocks = [paragraph(f"{j['name']}: {j['runs']} seeds from {j['seed']}, metric window "
                            f"{j['window_s'][0]:g}-{j['window_s'][1]:g} s, horizon "
                            f"{j['t_final_s']:g} s, step {j['dt_s']:g} s, thrust model "
                            f"{j['thrust_model']}."),
                  _error_table(n, j), _effort_table(j)]
        mass = [(name, c["mass_estimate_error"]) for name, c in j["controllers"].items()
                if "mass_estimate_error" in c]
        if mass:
            blocks.append(table(
                ["Controller", "final", "max after switch", "after"],
                [[_ctl(name), fmt(me["final"]), fmt(me["max_after_switch"]), f"{me['after_s']:g}"]
                 for name, me in mass],
                f"Payload-mass estimation error (true minus estimated payload mass), seed "
                f"{j['seed']}: final value and largest value after each switch settles.",
                units=["", "kg", "kg", "s"]))
        vrows = []
        for c in j["claims"]:
            body = next((b for b in s["body_claims"] if b["claim"] == c["claim"]), None)
            vrows.append([c["claim"], verdict_cell(c["holds"]),
                          verdict_cell(body["holds"]) if body else cell("not evaluated", "weak"),
                          c["evidence"]])
        if vrows:
            blocks.append(table(["Claim", "Paper's reading", "Body thrust", "Evidence"], vrows,
                                "Verdicts with their evidence (paper's reading of Eq. 6); the "
                                "body-thrust column repeats the check with |U| R(eta) e3.",
                                widths=["2fr", "auto", "auto", "3fr"], align="llll", size=7.5))
        for stem, make in figure_functions(run).items():
            blocks.append(figure(make, f"Scenario {n}: {FIG_CAPTIONS.get(stem, stem)} "
                                 f"Seed {run.seeds[0]}.", f"s{n}-{stem}"))
        return chapter(f"Scenario {n}", *blocks)

    build.__name__ = f"chapter_scenario{n}"
    return build


# ----------------------------------------------------------------------------- theorem 1
def chapter_theorem(r):
    """Theorem 1: the conditions typeset with every symbol defined, a, b, 2b/a and e(t)."""
    th = r["theorem"]
    rows = [[c["name"], fmt(c["value"]), fmt(c["threshold"]), f"{c['margin']:+.4g}",
             verdict_cell("holds" if c["holds"] else "does not hold")] for c in th["conditions"]]
    by = th["E"]["by_step"]
    consts = [
        [m("M"), fmt(th["M"]), "-", f"1 + 1/(2 (m_Q + m_L)) with m_L = "
         f"{fmt(th['m_l_used_in_b'])} kg, in a; the k3 conditions use the lightest payload"],
        [m("gamma"), fmt(th["gamma"]), "-", "gamma_2 / gamma_1"],
        [m("K_min"), fmt(th["K"]["min"]), "mixed", th["K"]["source"]],
        [m("K_max"), fmt(th["K"]["max"]), "mixed", th["K"]["source"]],
        [m("E_xi"), fmt(th["E"]["xi"]), "m/s^3", f"sup |d_xi_dot| at dt = {th['E']['dt_s']:g} s"],
        [m("E_eta"), fmt(th["E"]["eta"]), "rad/s^3",
         f"sup |d_eta_dot| at dt = {th['E']['dt_s']:g} s"],
        [m("a"), fmt(th["a"]), "1/s", f"limited by {th['a_limited_by']}"],
        [m("b"), fmt(th["b"]), "mixed", f"m_L = {fmt(th['m_l_used_in_b'])} kg in b"],
        [m("2b/a"), fmt(th["bound"]), "mixed", "ultimate bound on e"],
        [m("b/a"), fmt(th["V_bound"]), "mixed", "ultimate bound on V"],
        [m("max e"), fmt(th["empirical"]["max_e"]), "mixed", "simulated, whole run"],
        [m("t'"), fmt(th["empirical"]["t_prime"]), "s", "e <= 2b/a from t' on"],
    ]
    brows = [[k, fmt(v["xi"], 3), fmt(v["eta"], 3)] for k, v in by.items()]
    return chapter(
        "Theorem 1",
        paragraph("Theorem 1 states that, if its gain conditions hold and the wind disturbance "
                  "has a bounded derivative (Assumption 4), the error e(t) of the closed loop "
                  "is ultimately bounded by 2b/a. Below: the conditions as printed (with the "
                  "corrections of the errata), every symbol, the constants of this run and the "
                  "check along a simulated run."),
        heading("Conditions and constants"),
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
                 "the square of the mass error that $V = e slash 2$ requires (ERRATA).",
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
            ("E_xi, E_eta", "bounds of $|dot(d)_xi|$ [m/s#super[3]], $|dot(d)_eta|$ "
                            "[rad/s#super[3]] (Assumption 4); white-noise-driven Dryden filters "
                            "make them grow like $d t^(-1 slash 2)$"),
            ("e_(xi 1), e_(xi 2)", "position and velocity tracking errors [m], [m/s]"),
            ("e_(eta 1), e_(eta 2)", "attitude and rate errors [rad], [rad/s]"),
            ("tilde(m)_L, tilde(d)", "mass and disturbance estimation errors [kg], "
                                     "[m/s#super[2]]"),
            ("e, V = e slash 2", "the error and Lyapunov function of Theorem 1 (mixed units)"),
            ("a, b", "decay rate [1/s] and the constant of $dot(V) <= -a V + b$"),
        ]),
        table(["Condition", "Value", "Threshold", "Margin", "Verdict"], rows,
              "Theorem 1's conditions with the paper's gains (Table 3); the threshold of k3 is "
              "M at the lightest payload. Look at the margins: the smallest limits a.",
              align="lrrrl"),
        table(["Symbol", "Value", "Unit", "Note"], consts,
              "Constants of Theorem 1 along the run. 'mixed': Theorem 1 adds quantities of "
              "different units, so a, b and e carry none of their own.",
              widths=["auto", "auto", "auto", "1fr"], align="lrll"),
        table(["dt", m("E_xi"), m("E_eta")], brows,
              "E from the run's own wind draws at coarser steps. Look at the growth as dt "
              "shrinks (about sqrt(10) per decade): d has no bounded derivative, Assumption 4 "
              "fails, and 2b/a is as large as the step makes it.",
              units=["s", "m/s^3", "rad/s^3"]),
        figure(lambda: plots.fig_theorem(th), "e(t) of Theorem 1 along Scenario 3 (designed "
               "controller) against 2b/a: look at the gap between the curve and the dashed "
               "bound.", "theorem1"),
    )


# ----------------------------------------------------------------------------- tuning
def chapter_tuning(r):
    """The cvxpy gain search: solver, gains, binding constraints, bounds paper vs tuned."""
    tu = r["tuning"]
    g = tu["gains"]
    pg = r["params"]["gains"].to_dict()
    grows = []
    for k in ("c1", "k1", "c2", "k2", "k3", "k4"):
        grows.append([k, ", ".join(fmt(v, 3) for v in pg[k]),
                      ", ".join(fmt(v, 3) for v in g[k]), "1/s"])
    for k in ("gamma1", "gamma2"):
        grows.append([k, fmt(pg[k]), fmt(g[k]), "Eq. (13)"])
    sp, st = tu["simulation"]["paper"], tu["simulation"]["tuned"]
    crow = [["2b/a", fmt(tu["bound_paper"]), fmt(tu["bound_tuned"]), "mixed"],
            ["LMI bound (certified)", fmt(tu["lmi_bound_paper"]), fmt(tu["lmi_bound_tuned"]),
             "mixed"],
            ["simulated peak e", fmt(tu["simulated_peak_error_paper"]),
             fmt(tu["simulated_peak_error_tuned"]), "mixed"]]
    for ax in ("x", "y", "z"):
        crow.append([f"max |e_{ax}|", fmt(sp["max_abs_error"][ax]),
                     fmt(st["max_abs_error"][ax]), "m"])
    for key, lab, u in (("thrust_rms_N", "thrust rms", "N"), ("thrust_peak_N", "thrust peak",
                                                              "N"),
                        ("torque_rms_Nm", "torque rms", "N m"),
                        ("torque_peak_Nm", "torque peak", "N m")):
        crow.append([lab, fmt(sp["effort"][key]), fmt(st["effort"][key]), u])
    crow.append(["max swing", fmt(max(sp["max_swing_rad"].values())),
                 fmt(max(st["max_swing_rad"].values())), "rad"])
    hv = tu["hover_linear_max_real_pole"]
    crow.append(["hover max Re(pole)", fmt(hv["paper"]), fmt(hv["tuned"]), "1/s"])
    return chapter(
        "Gain tuning",
        paragraph("A cvxpy search of (c1, k1, c2, k2, k3, k4, gamma) minimising 2b/a under "
                  "Theorem 1's conditions and practical limits (position gains <= 2, attitude "
                  "<= 10, observers <= 40 rad/s, gamma <= 5, roll/pitch loops at least twice as "
                  "fast as the horizontal ones), solved exactly as a linear-fractional program. "
                  "The LMI bound certifies an invariant ellipsoid of each axis's error dynamics "
                  "with the run's input bounds."),
        table(["Solver", "Status", "DQCP bisection bound", "Relative gap", "Min slack"],
              [[tu["solver"], tu["status"], fmt(tu["dqcp_check"]["bound"], 8),
                fmt(tu["dqcp_check"]["relative_gap"], 2), fmt(tu["min_constraint_slack"], 3)]],
              "The exact solution is checked by a DQCP bisection: the gap should be near zero.",
              align="llrrr"),
        table(["Gain", "Paper (Table 3)", "Tuned", "Unit"], grows,
              "Gains per axis, paper against tuned.", align="llll"),
        paragraph("Binding constraints: " + "; ".join(tu["binding_constraints"][:12]) + "."),
        table(["Quantity", "Paper gains", "Tuned gains", "Unit"], crow,
              "Bounds and the simulated Scenario 3 run (window) with both gain sets: look at "
              "whether the tuned gains lower the bound without raising the effort.",
              align="lrrl"),
        figure(lambda: plots.fig_bounds(tu), "Bounds on e from Theorem 1 and from the LMIs, "
               "and the simulated peak of e over the window, paper against tuned gains "
               "(log scale).", "bounds"),
    )


# ----------------------------------------------------------------------------- loops
def chapter_loops(r):
    """Linearised hover loop: poles, swing mode, per-channel margins, wind-to-error gains."""
    lp = r["loops"]
    pt = lp["points"][0]
    sw = lp["swing_mode"]
    summary = table(["Quantity", "Value", "Unit"], [
        ["closed loop at hover stable", "yes" if lp["stable"] else "no", "-"],
        ["max Re(pole)", fmt(pt["max_real_pole"]), "1/s"],
        ["equilibrium m_hat", fmt(pt["equilibrium"]["m_hat"]), "kg"],
        ["equilibrium d_hat_z", fmt(pt["equilibrium"]["d_hat_z"]), "m/s^2"],
        ["swing mode, open loop (undamped)", fmt(sw["open_loop_rad_s"]), "rad/s"],
        ["swing mode, closed loop", fmt(sw["closed_loop_rad_s"]), "rad/s"],
        ["swing damping ratio, closed loop", fmt(sw["closed_loop_damping"]), "-"],
    ], "The hover equilibrium and its swing mode.", widths=["1fr", "auto", "auto"])
    mrows = [[ch, f"{mg['gain_db']:.2f}", f"{mg['phase_deg']:.2f}", fmt(mg["delay_s"]),
              fmt(mg["crossover_rad_s"]), f"{mg['min_abs_1_plus_L']:.3f}",
              f"{mg['disk']['alpha']:.3f}", f"{mg['disk']['gain_db']:.2f}",
              f"{mg['disk']['phase_deg']:.2f}"] for ch, mg in lp["margins"].items()]
    margins = table(["Channel", "GM", "PM", "Delay margin", "Crossover", "min|1+L|",
                     "Disk alpha", "Disk GM", "Disk PM"], mrows,
                    "Margins with the loop broken at one actuator channel, the others closed. "
                    "GM below 0 dB is a downward gain margin; look at min|1+L| and the disk "
                    "margins, which hold for simultaneous gain and phase changes.",
                    units=["", "dB", "deg", "s", "rad/s", "-", "-", "dB", "deg"], size=8)
    dc = lp["wind_to_error"]["dc_gain_m_per_N"]
    dcrows = [[k, fmt(dc["with_observer"][k], 3), fmt(dc["without_observer"][k], 3)]
              for k in dc["with_observer"]]
    dct = table(["Axis", "With observer", "Without observer"], dcrows,
                "Static gain from wind force to position error: the observer should drive it "
                "towards zero.", units=["", "m/N", "m/N"])
    ov = lp["observer_vs_loop"]
    ovt = table(["Loop", "Bandwidth or natural frequency"], [
        ["observer k3 (translation)", _val(ov["observer_bandwidth_xi_rad_s"])],
        ["observer k4 (attitude)", _val(ov["observer_bandwidth_eta_rad_s"])],
        ["position loop", _val(ov["position_loop_wn_rad_s"])],
        ["attitude loop", _val(ov["attitude_loop_wn_rad_s"])]],
        "Observer bandwidths against the loops they serve (x, y, z or phi, theta, psi).",
        units=["", "rad/s"], widths=["auto", "1fr"], align="ll")
    notes = sorted({mg["note"] for mg in lp["margins"].values() if mg.get("note")})
    Pl, Kl = r["systems"]
    return chapter(
        "Loop analysis",
        paragraph("The plant, the controller (observers, mass law, command filter) and the "
                  "closed loop as python-control NonlinearIOSystems built on the toolkit's own "
                  "kernels, linearised at hover with the load straight down and the adaptive and "
                  "observer states at their fixed point. Loops are broken one actuator channel at "
                  "a time with the others closed."),
        summary, margins, dct, ovt,
        items(["Note: " + n for n in notes]) if notes else None,
        figure(lambda: plots.fig_loops(lp), "Left: open- and closed-loop poles at hover (swing "
               "mode boxed; symmetric-log real axis). Right: wind force to position error with "
               "and without the observer; look at the low-frequency end.", "loops"),
        figure(lambda: plots.fig_sensitivity(Pl, Kl), "Loop transfer |L|, sensitivity |S| and "
               "complementary sensitivity |T| with the loop broken at each actuator channel; "
               "peaks of |S| above 1 mark small margins.", "sensitivity"),
    )


# ----------------------------------------------------------------------------- assumptions
def chapter_assumptions(r):
    """Every choice where the paper is silent, per scenario, and the stage times."""
    ctx = r["context"]
    arows = [[a.key, a.text, a.value] for a in ASSUMPTIONS]
    srows = []
    for n, s in r["scenarios"].items():
        for a in s["run"].scenario.assumptions:
            srows.append([f"S{n}", a])
    times = [[k, f"{v:.1f}"] for k, v in ctx["timings"].items()]
    return chapter(
        "Assumptions",
        paragraph("Where the paper is silent the toolkit makes a defensible, configurable "
                  "choice; these are the values this report used."),
        table(["Key", "Assumption", "Value used"], arows,
              "Assumptions of the toolkit (quadload.params.ASSUMPTIONS).",
              widths=["auto", "1fr", "1fr"], align="lll", size=8),
        table(["Scenario", "Assumption"], srows, "Assumptions of the scenario files.",
              widths=["auto", "1fr"], align="ll", size=8) if srows else None,
        table(["Stage", "Time"], times, "Wall time of each stage of this report.",
              units=["", "s"]),
    )


CHAPTERS = [chapter_summary, chapter_parameters, chapter_model, chapter_wind,
            chapter_scenario(1), chapter_scenario(2), chapter_scenario(3), chapter_theorem,
            chapter_tuning, chapter_loops, chapter_assumptions]
