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

import re

from analysis.report import histories, plots
from analysis.report.beyond import chapter_beyond
from analysis.report.blocks import (
    cell,
    chapter,
    diverged_cell,
    equation,
    figure,
    fmt,
    heading,
    literal,
    m,
    paragraph,
    table,
    verdict_cell,
)
from analysis.report.certificates import (
    E_NORM,
    E_UNIT,
    chapter_loops,
    chapter_theorem,
    chapter_tuning,
    short_verdict,
    theorem1_errata,
    theorem_verdicts,
)
from analysis.report.evidence import ctl_name, evidence_blocks, gain_symbol, labels_by_id, plain
from analysis.report.figures import LABELS, figure_functions
from analysis.report.reproduction import chapter_reproduction, reading_cell
from analysis.study.claims import PAPER
from quadload.params import ASSUMPTIONS, Gains, PlantParams, WindParams

__all__ = ["CHAPTERS", "ERRATA", "chapter_summary", "chapter_reproduction", "summary_rows",
           "chapter_parameters", "chapter_model",
           "chapter_wind", "chapter_scenario", "chapter_theorem", "chapter_tuning",
           "chapter_loops", "chapter_assumptions", "claim_rows"]

AXES = ("x", "y", "z", "psi")
AXIS_UNIT = {"x": "m", "y": "m", "z": "m", "psi": "rad"}
AXIS_MATH = {"x": "e_x", "y": "e_y", "z": "e_z", "psi": "e_psi"}


# ----------------------------------------------------------------------------- helpers
def claim_rows(r) -> list:
    """(scenario, claim dict, body-thrust claim dict or None, number of seeds) per claim.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    list of tuple
    """
    out = []
    for n, s in r["scenarios"].items():
        js = s["json"]
        for c in js["claims"]:
            body = next((b for b in s["body_claims"] if b["claim"] == c["claim"]), None)
            out.append((n, c, body, js["runs"]))
    return out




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
        # a module reference is the toolkit's inside, not the reader's: dropped with its "of"
        text = re.sub(r"\s*\((?::mod:`[^`]+`)\)|\s*(?:\bof\s+)?:mod:`[^`]+`", "", text)
        text = re.sub(r":\w+:`([^`]+)`", r"\1", text)  # another Sphinx role: its target
        first = re.split(r"\.\s+(?=[A-Z\"`])", text)[0]  # the first sentence ("Eq. (13)" kept)
        # the unit: a bracket outside the literals (``[cable] model`` is a name, not a unit)
        unit = re.search(r"\[([^\]]+)\]", re.sub(r"``[^`]+``", "", first))
        if unit:
            first = first.replace(unit.group(0), "")
        first = re.sub(r"\s{2,}", " ", re.sub(r"\s+(?=[,;:.)])", "", first))
        meaning = re.sub(r"``([^`]+)``", lambda mt: _LITERAL.get(mt.group(1), mt.group(1)),
                         first).strip().rstrip(".")
        names = [n.strip() for n in mt.group(1).split(",")]
        units = unit.group(1).split(", ") if unit else []
        pair = re.search(r"\(([\w]+(?:, [\w]+)+)\)", meaning)
        symbols = pair.group(1).split(", ") if pair else []
        for k, name in enumerate(names):  # one unit (and symbol) per name when listed per name
            u = units[k] if len(units) == len(names) else (unit.group(1) if unit else "-")
            own = meaning
            if len(names) > 1 and len(symbols) == len(names):  # its own symbol of the pair
                own = (meaning.replace(pair.group(0), symbols[k]) if k == 0 else
                       f"As {names[0]}: the gains {symbols[k]}")
            out[name] = (own, u)
    return out


#: literals of the docstrings as a reader writes them
_LITERAL = {"inf": "infinity", "None": "not set", "True": "yes", "False": "no"}


def _val(v):
    if isinstance(v, (list, tuple)):
        return ", ".join(fmt(x) for x in v)
    if isinstance(v, str):
        return v
    return fmt(v)


# ----------------------------------------------------------------------------- summary
def _repro_claim(r, name: str, cid: str):
    rp = r.get("reproduction")
    if not rp or name not in rp["readings"]:
        return None
    return next((c for c in rp["readings"][name]["claims"] if c["id"] == cid), None)


def summary_rows(r) -> tuple:
    """(header, rows) of the summary's verdict table: per claim, the paper's figure, the
    verdict of the report's runs under each thrust model and under each reading of the
    reproduction study, each with the seeds it holds on.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    header : list
    rows : list
    """
    rp = r.get("reproduction") or {"readings": {}}
    names = list(rp["readings"])
    rows = []
    for k, (n, c, body, _) in enumerate(claim_rows(r), 1):
        rows.append([str(k), f"S{n}", c["claim"], reading_cell(c),
                     reading_cell(body)] + [reading_cell(_repro_claim(r, nm, c["id"]))
                                            for nm in names])
    header = ["#", "", "Claim (the paper's figure)", "This report's runs", "Body thrust"] + \
        [f"Reading {nm.replace('+', '+ ')}" for nm in names]
    return header, rows


def chapter_summary(r):
    """One page: every claim, the paper's figure, the verdict under each reading with the
    seeds it holds on, and Theorem 1 in its two readings.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    ctx = r["context"]
    th = r["theorem"]
    header, rows = summary_rows(r)
    nr = len(header) - 5
    vs = theorem_verdicts(th)
    a4 = th.get("assumptions", {}).get("4")
    t1 = []
    for key, title in (("printed", "as printed"), ("corrected", "corrected")):
        rd = th.get(key) or th
        full = vs[key]
        t1.append([f"Theorem 1 {title}", verdict_cell(short_verdict(full)),
                   "yes" if rd["satisfied"] else "no",
                   ("holds" if a4["holds"] else "fails") if a4 else "not checked",
                   fmt(rd["bound"]), full])
    return chapter(
        "Summary of the paper's claims",
        paragraph(f"Each claim of the paper checked on {ctx['runs']} wind seeds per windy "
                  "scenario (Scenario 2 is windless: deterministic, one run) "
                  f"(base seed {ctx['seed']}). One verdict rule: on each seed a claim holds "
                  "when every part is won (a diverged subject loses; a diverged comparator with "
                  "a finished subject leaves the seed undecided, counted), and the verdict is "
                  "the fraction of decided seeds on which it holds against declared thresholds "
                  "(Reproduction chapter); maxima over the metric window after the initial "
                  "transient; each cell gives the seeds on which the claim holds. Columns: the "
                  "report's own runs under the paper's reading of "
                  "Eq. (6) (U drives the translation), the same with the physical thrust "
                  "|U| R(eta) e3, and the readings of the Reproduction chapter (which adds the "
                  "control runs). The evidence is in the scenario and Reproduction chapters."),
        table(header, rows,
              "Verdicts on the paper's claims, as the claim functions return them; k/d: the "
              "claim holds on k of the d seeds that decided it; *: the per-seed verdicts differ "
              "(seed-dependent). Where the columns differ, the claim depends on how the paper "
              "is read.",
              widths=["auto", "auto", "1fr"] + ["1.75cm"] * (2 + nr),
              align="rll" + "l" * (2 + nr), size=6.5),
        table(["Theorem", "Verdict", "Conditions hold", "Assumption 4", "2b/a", "Why"], t1,
              f"Theorem 1 on Scenario 3, designed controller, {th.get('run', {}).get('n_seeds', 1)}"
              f" seed (seed {ctx['seed']}): 'not applicable' when Assumption 4 or a condition "
              f"fails, never 'holds'. Units: {E_NORM}.", units=["", "", "", "", E_UNIT, ""],
              widths=["auto", "auto", "auto", "auto", "auto", "1fr"], align="llllrl", size=7.5),
        paragraph("The theorem ignores the swing; the linearised hover loop has max Re(pole) = "
                  f"{fmt(r['loops']['points'][0]['max_real_pole'])} 1/s and swing damping ratio "
                  f"{fmt(r['loops']['swing_mode']['closed_loop_damping'])}."),
    )


# ----------------------------------------------------------------------------- parameters
def chapter_parameters(r):
    """Plant, gains and wind as used, each with its unit and meaning (from the docstrings).

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    p = r["params"]
    gain_units = {"c1": "1/s", "k1": "1/s", "c2": "1/s", "k2": "1/s", "k3": "1/s", "k4": "1/s",
                  "gamma1": "-", "gamma2": "-"}
    #: the normalisation of a gain the paper gives without a unit
    notes = {g: "; unitless in the paper (SI quantities)" for g in ("gamma1", "gamma2")}

    def rows(obj, cls, units=None, prefix=""):
        doc = _doc_params(cls)
        out = []
        items = obj.items() if isinstance(obj, dict) else obj.to_dict().items()
        for k, v in items:
            if isinstance(v, dict):  # a nested parameter table ([plant.rotors]): its own rows
                sub = type(getattr(cls(), k))
                out.extend(rows(v, sub, units, prefix=f"{prefix}{k}."))
                continue
            meaning, unit = doc.get(k, ("", "-"))
            if units:
                unit = units.get(k, unit)
            out.append([literal(prefix + k), _val(v) if v is not None else "V = w20",
                        unit or "-", (meaning + notes.get(k, "")) or "-"])
        return out

    hdr = ["Name", "Value", "Unit", "Meaning"]
    w = ["auto", "auto", "auto", "1fr"]
    return chapter(
        "Parameters",
        paragraph("The values every run of this report used, as read from the parameter "
                  "classes of the toolkit with the report's configuration applied."),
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


#: the paper's control law, mass law and observers, as printed (two typographical slips
#: fixed, said in the reasons): (Typst math, tag, reason)
CONTROL_LAW = [
    ("U = (m_Q + m_L) (dot.double(xi)_d + (c_1 + k_1) e_(xi 2) + e_(xi 1) - c_1^T c_1 "
     "e_(xi 1) + g e_3 - d_xi) + m_L l a, \\ "
     "tau = I (dot.double(eta)_d + (c_2 + k_2) e_(eta 2) + e_(eta 1) - c_2^T c_2 e_(eta 1) - "
     "d_eta) + dot(eta) times I dot(eta)", "12",
     "the position and attitude laws with the payload mass known; $e_(xi 1) = xi_d - xi$, "
     "$e_(xi 2)$ the velocity error of the backstepping, $a$ the payload acceleration term of "
     "Eq. (6)."),
    ("dot(hat(m))_L = gamma_1 e_(xi 2)^T (macron(U) + l a) - gamma_2 hat(m)_L "
     "(macron(U) + l a)^T (macron(U) + l a), \\ "
     "macron(U) = dot.double(xi)_d + k_1 e_(xi 2) + c_1 (e_(xi 2) + c_1 e_(xi 1)) + g e_3",
     "13", "the mass law; its second term is the convergence term Scenario 2 tests (without "
     "it: $gamma_2 = 0$)."),
    ("hat(d)_(w xi) = z_xi + k_3 dot(xi), \\ dot(z)_xi = -k_3 z_xi - k_3 (U / (m_Q + "
     "hat(m)_L) - g e_3 - (hat(m)_L l a) / (m_Q + hat(m)_L) + k_3 dot(xi))", "15",
     "the translational disturbance observer; the printed $-k_3 z$ is $-k_3 z_xi$."),
    ("hat(d)_(w eta) = z_eta + k_4 dot(eta), \\ dot(z)_eta = -k_4 z_eta - k_4 (I^(-1) "
     "(tau - dot(eta) times I dot(eta)) + k_4 dot(eta))", "16",
     "the attitude disturbance observer; the printed $eta times I eta$ is the gyroscopic term "
     "$dot(eta) times I dot(eta)$ of Eq. (6)."),
    ("U = (m_Q + hat(m)_L) (dot.double(xi)_d + (c_1 + k_1) e_(xi 2) + e_(xi 1) - c_1^T c_1 "
     "e_(xi 1) + g e_3 - hat(d)_(w xi)) + hat(m)_L l a", "18",
     "the designed controller: Eq. (12) with the estimates of Eqs. (13), (15) and (16); $tau$ "
     "as in Eq. (12) with $hat(d)_(w eta)$."),
]


def chapter_model(r):
    """The corrected equations, each with its reason, and the checks of this run.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    mo = r["model"]
    blocks = [paragraph("The 8-DOF model of Section 2.1 is implemented with the corrections "
                        "below (the toolkit's errata list), checked in the test suite against an "
                        "independent sympy derivation of the Euler-Lagrange equations of "
                        "Eq. (1)-(3) at 120 random states and parameter sets (relative error "
                        "< 1e-10), by energy conservation, and by the hover swing frequency."),
              heading("Corrected equations")]
    for math_src, tag, why in ERRATA:
        blocks.append(equation(math_src, why, tag))
    blocks += [heading("Control law, mass law and observers (cited in this report)")]
    blocks += [equation(src, why, tag) for src, tag, why in CONTROL_LAW]
    blocks += [heading("Theorem 1 corrected"), *theorem1_errata()]
    blocks += [
        heading("Checks in this run"),
        table(["Check", "Value", "Unit"],
              [["relative drift of E - U \u00b7 xi over 10 s (RK4, dt = 1 ms)",
                f"{mo['max_drift']:.3e}", "-"],
               ["hover swing natural frequency sqrt(g (m_Q + m_L)/(m_Q l))",
                f"{mo['swing_wn']:.5f}", "rad/s"]],
              "Model checks: the drift should be near round-off; the frequency is the "
              "closed form of the linearised hover swing.", widths=["1fr", "auto", "auto"]),
        figure(lambda: plots.fig_energy(mo), "Energy conservation. Look at the lower panel: "
               "with constant thrust U the quantity E - U \u00b7 xi stays constant to the drift "
               "shown; "
               "the printed C1(3,1) sign would make it grow.", "energy"),
    ]
    return chapter("Model and errata", *blocks)


# ----------------------------------------------------------------------------- wind
def chapter_wind(r):
    """Dryden intensities, filter mismatch, sample statistics and the PSD figure.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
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
                               "smaller the band in the shaded window, the better the observer. "
                               "d is the wind's share only: in z the estimate also carries the "
                               "payload weight the mass estimate misses (the equilibrium d_hat_z "
                               "of the Loop analysis chapter), so the z error sits at that "
                               "offset for both observers.",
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


def _error_table(n, j, run=None):
    """Table 4's rows of one scenario: seed value, median and band over the seeds (a single
    deterministic run has no band), diverged seeds, and whether the error envelope grows over
    the window (a growing oscillation in a run that finished)."""
    paper = PAPER.get(n, {}).get("table4_max_abs_error", {})
    many = j["runs"] > 1
    rows = []
    for name, c in j["controllers"].items():
        grow = histories.envelope_growth(run, name) if run is not None else None
        for ax in AXES:
            med, band = _band(c, ax)
            row = ([cell(_ctl(name), rowspan=len(AXES))] if ax == AXES[0] else []) + \
                [m(AXIS_MATH[ax]), AXIS_UNIT[ax]]
            if paper:
                row.append(fmt(paper[name][ax]) if name in paper else "not in paper")
            div = c.get("diverged_runs", 0)
            row += [_value_or_diverged(c, ax)] + ([med, band] if many else []) + \
                [cell(f"{div}/{c.get('runs', 1)}", "diverged" if div else None)]
            if ax == AXES[0]:
                row.append(_growth_cell(c, grow, len(AXES)))
            rows.append(row)
    hdr = ["Controller", "Axis", "Unit"] + (["Paper, Table 4"] if paper else []) + \
        ([f"Seed {j['seed']}", "Median", "5-95 % band", "Diverged seeds"] if many else
         ["The run", "Diverged"]) + ["Error envelope"]
    spread = (f"median and 5-95 % band over {j['runs']} seeds, finished seeds only; the "
              "diverged seeds are counted). A diverged seed is never a number"
              if many else "one deterministic run: windless, no seed to vary). A diverged run is "
                           "never a number")
    return table(hdr, rows,
                 f"Maximum |error| over the window {j['window_s'][0]:g}-{j['window_s'][1]:g} s"
                 f" ({'side by side with the paper, ' if paper else ''}{spread}. "
                 "Error envelope: the "
                 f"largest |e| in the last quarter of the window over that in its first quarter "
                 f"({'seed ' + str(j['seed']) if many else 'the run'}); above "
                 f"{histories.GROWTH:g} the run finished with a growing error.",
                 align="llcr" + "r" * (len(hdr) - 5) + "l", size=8)


def _growth_cell(c, grow, span):
    if c["status"] != "finished" or grow is None:
        return cell("-", rowspan=span)
    if grow > histories.GROWTH:
        return cell(f"grows {grow:.2g}x", "bad", rowspan=span)
    return cell(f"steady ({grow:.2g}x)", rowspan=span)


def _effort_table(j, who: str):
    rows = []
    for name, c in j["controllers"].items():
        s, e = c["max_swing_rad"], c["effort"]
        vals = [s["alpha"], s["beta"], e["thrust_rms_N"], e["thrust_peak_N"], e["torque_rms_Nm"],
                e["torque_peak_Nm"]]
        if c["status"] != "finished" and all(v is None or v != v for v in vals):
            rows.append([_ctl(name), _value_or_diverged(c, "x")]
                        + [cell("diverged", "diverged")] * (len(vals) - 1))
            continue
        rows.append([_ctl(name)] + [fmt(v, 3) for v in vals])
    return table(["Controller", m("max|alpha|"), m("max|beta|"), "thrust rms", "thrust peak",
                  "torque rms", "torque peak"], rows,
                 f"Swing and control effort over the window, {who} (up to the "
                 "divergence time for a diverged run).",
                 units=["", "rad", "rad", "N", "N", "N m", "N m"])


def _mass_row(name: str, c: dict) -> list:
    """A row of the mass-estimation table; a diverged run is marked, never a number."""
    me = c["mass_estimate_error"]
    if c["status"] != "finished":
        return [_ctl(name), _value_or_diverged(c, "x"), cell("diverged", "diverged"),
                cell("diverged", "diverged")]
    return [_ctl(name), fmt(me["final"]), fmt(me["max_after_switch"]), fmt(me["after_s"])]


def _history_figures(n: int, run, extra=()) -> list:
    """Errors and swing over every seed of the chapter's runs (median and band), and the
    control effort against the rotor set's limits."""
    ns = len(run.seeds)
    windy = run.scenario.wind is not None
    out = []
    if ns > 1:
        out += [figure(lambda: histories.fig_error_bands(run), f"Scenario {n}: tracking errors "
                       f"over the {ns} seeds of the tables (median line, 5-95 % band; diverged "
                       "seeds left out and counted in the legend). Log scale.",
                       f"s{n}-error-bands"),
                figure(lambda: histories.fig_ecdf(run), f"Scenario {n}: the distribution over "
                       f"the {ns} seeds of each controller's maximum |error| in the window "
                       "(the numbers of the error table's median and band): a curve to the "
                       "left is a smaller error on more seeds.", f"s{n}-ecdf")]
    over = (f"over the {ns} seeds (median line, 5-95 % band)" if ns > 1 else
            "in the one deterministic run")
    out.append(figure(lambda: histories.fig_swing_bands(run, extra), f"Scenario {n}: swing "
                      f"angles of every controller {over}" + (
                          ", with the swing-damping controller of the chapter Beyond the paper "
                          + ("on the same seeds" if windy else "in the same windless run")
                          if extra else "") + ".", f"s{n}-swing-bands"))
    lim = histories.rotor_limits(run.scenario.plant)
    out.append(figure(lambda: histories.fig_effort(run), f"Scenario {n}: thrust |U| and the "
                      + (f"torques on seed {run.seeds[0]}" if windy else "torques in the one "
                         "(windless) run") + " against the limits of the rotor set (total "
                      f"thrust up to {lim['thrust_N'][1]:g} N, roll and pitch torque "
                      f"{lim['torque_rp_Nm']:.3g} N m, yaw {lim['torque_yaw_Nm']:.3g} N m; "
                      f"enforced at the plant level 'rotors', this run: '{lim['level']}').",
                      f"s{n}-effort"))
    return out


def chapter_scenario(n: int):
    """The builder of the chapter of Scenario ``n``.

    Parameters
    ----------
    n : int
        1, 2 or 3.

    Returns
    -------
    callable
        ``build(r) -> dict``, the chapter builder.
    """

    def build(r):
        s = r["scenarios"][n]
        j = s["json"]
        run = s["run"]
        windy = run.scenario.wind is not None
        seeds = (f"{j['runs']} seeds from {j['seed']}" if windy else
                 "windless: deterministic, one run (no seed to vary)")
        who = f"seed {j['seed']}" if windy else "the one (windless) run"
        blocks = [paragraph(f"{j['name']}: {seeds}, metric window "
                            f"{j['window_s'][0]:g}-{j['window_s'][1]:g} s, horizon "
                            f"{j['t_final_s']:g} s, step {j['dt_s']:g} s, thrust model "
                            f"{j['thrust_model']}."),
                  _error_table(n, j, run), _effort_table(j, who)]
        mass = [(name, c) for name, c in j["controllers"].items()
                if "mass_estimate_error" in c]
        if mass:
            blocks.append(table(
                ["Controller", "final", "max after switch", "after"],
                [_mass_row(name, c) for name, c in mass],
                f"Payload-mass estimation error (true minus estimated payload mass), {who}: "
                "final value and largest value after each switch settles.",
                units=["", "kg", "kg", "s"]))
        vrows = []
        labels = labels_by_id(j["claims"])
        for c in j["claims"]:
            body = next((b for b in s["body_claims"] if b["claim"] == c["claim"]), None)
            vrows.append([labels[c["id"]], c["claim"], reading_cell(c), reading_cell(body)])
        if vrows:
            blocks.append(table(["Claim", "Statement", "Paper's reading", "Body thrust"], vrows,
                                "Verdicts (paper's reading of Eq. 6); the body-thrust column "
                                "repeats the check with the thrust along the body axis.",
                                widths=["auto", "1fr", "auto", "auto"], align="llll", size=7.5))
            blocks += evidence_blocks(j["claims"], reading_cell,
                                      f"Evidence of the claims of Scenario {n} (paper's reading "
                                      f"of Eq. 6, " + (f"{j['runs']} seeds)." if j["runs"] > 1
                                                       else "one deterministic run)."), labels)
        for stem, make in figure_functions(run).items():
            blocks.append(figure(make, f"Scenario {n}: {FIG_CAPTIONS.get(stem, stem)} "
                                 + (f"Seed {run.seeds[0]}." if windy else "The one run."),
                                 f"s{n}-{stem}"))
        blocks += _history_figures(n, run, [s["swing_damping"]] if s.get("swing_damping")
                                   else [])
        return chapter(f"Scenario {n}", *blocks)

    build.__name__ = f"chapter_scenario{n}"
    return build


# ----------------------------------------------------------------------------- assumptions
def _grids(grids) -> str:
    """A tuning grid {baseline: {gain: [values]}} as text: "ADO: delta_1 1, 2, 5; SMC: ..."
    (the baselines' table names, the gains' symbols)."""
    if not isinstance(grids, dict):
        return str(grids)
    out = []
    for k, v in grids.items():
        if isinstance(v, dict):
            out.append(f"{ctl_name(k)}: " + "; ".join(f"{gain_symbol(g)} {_val(x)}"
                                                       for g, x in v.items()))
        else:
            out.append(f"{ctl_name(k)} {_val(v)}")
    return "; ".join(out)


def _study_rows(rp) -> list:
    """The reproduction study's own choices: verdict rule, bootstrap, tuning procedure."""
    st = rp["settings"]
    rule = st.get("verdict_rule", {})
    rows = [["verdict rule", ", ".join(f"{k.replace('_', ' ')} {_val(v)}"
                                       for k, v in rule.items())],
            ["bootstrap", ", ".join(f"{k.replace('_', ' ')} {_val(v)}"
                                    for k, v in st.get("bootstrap", {}).items())]]
    vt = next((rd["vs_tuned_baselines"] for rd in rp["readings"].values()
               if "vs_tuned_baselines" in rd), None)
    if vt:
        pr = vt["procedure"]
        rows.append(["tuning", f"budget {pr['budget']} candidates per baseline, "
                     f"{pr['training_seeds']} training seeds (seed + {pr['training_seed_offset']}"
                     f"...), objective: {plain(pr['objective'])}; grids: {_grids(pr['grids'])}; "
                     f"{plain(pr['note'])}"])
    return rows


def chapter_assumptions(r):
    """Every choice where the paper is silent, per scenario, and the stage times.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    ctx = r["context"]
    arows = [[a.key, plain(a.text), plain(a.value)] for a in ASSUMPTIONS]
    srows = []
    for n, s in r["scenarios"].items():
        for a in s["run"].scenario.assumptions:
            srows.append([f"Scenario {n}", plain(a)])
    times = [[k, f"{v:.1f}"] for k, v in ctx["timings"].items()]
    rp = r.get("reproduction") or {"readings": {}}
    rrows = [[n, plain(a)] for n, rd in rp["readings"].items() for a in rd["assumptions"]]
    return chapter(
        "Assumptions",
        paragraph("Where the paper is silent the toolkit makes a defensible, configurable "
                  "choice; these are the values this report used."),
        table(["Key", "Assumption", "Value used"], arows,
              "Assumptions of the toolkit (its list of choices where the paper is silent).",
              widths=["auto", "1fr", "1fr"], align="lll", size=8),
        table(["Scenario", "Assumption"], srows, "Assumptions of the scenario files.",
              widths=["auto", "1fr"], align="ll", size=8) if srows else None,
        table(["Reading", "Assumption"], rrows, "Assumptions of the readings of the paper's open "
              "choices (Reproduction chapter).", widths=["auto", "1fr"], align="ll", size=8)
        if rrows else None,
        table(["Study choice", "Value used"], _study_rows(rp), "Choices of the reproduction "
              "study where the paper is silent (configurable in the study's verdict rule and "
              "experiment settings).",
              widths=["auto", "1fr"], align="ll",
              size=8) if rp.get("settings") else None,
        table(["Stage", "Time"], times, "Wall time of each stage of this report.",
              units=["", "s"]),
    )


#: The report's chapters in order. A later chapter is one more builder here (as
#: :func:`~analysis.report.beyond.chapter_beyond` was): ``CHAPTERS.insert(i, builder)`` or
#: ``CHAPTERS.append(builder)``; a builder takes the stage results ``r`` and returns
#: :func:`analysis.report.blocks.chapter`; no template edit. Its own stage results go into
#: ``build_report``'s ``stages`` list (every stage's result is in ``r`` under its name).
CHAPTERS = [chapter_summary, chapter_parameters, chapter_model, chapter_wind,
            chapter_scenario(1), chapter_scenario(2), chapter_scenario(3),
            chapter_reproduction, chapter_theorem, chapter_tuning, chapter_loops,
            chapter_beyond, chapter_assumptions]
