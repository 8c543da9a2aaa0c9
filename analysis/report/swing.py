"""The swing-damping part of the report chapter "Beyond the paper": the stored design
(:mod:`analysis.design.swing_study`), the Scenario 1-3 comparison and a Monte Carlo rendered as
paragraphs, tables (units under the header), equations and figures."""

from __future__ import annotations

import math
import time

import numpy as np

from analysis.design.swing import SwingLimits, damping_map, tune_swing
from analysis.design.swing_compare import compare_scenarios
from analysis.design.swing_study import load_design
from analysis.report import blocks as b
from analysis.study.montecarlo import montecarlo_pair, supported_percentiles
from quadload.params import Gains

__all__ = ["report_data", "chapter", "chapter_blocks", "law_equations", "SECTIONS"]

#: The chapter's sections, in order (each paragraph, table and figure names its own).
LAW, SYN, DECAY, CERT, SCEN, MC = SECTIONS = (
    "The law", "Synthesis over the payload and cable box", "Nonlinear check at hover",
    "Certificate", "Scenarios 1-3", "Monte Carlo over payload, cable and wind")

def report_data(seed: int = 1, runs: int = 10, quick: bool = True) -> dict:
    """Everything the chapter "Beyond the paper" shows, as plain data
    (:func:`chapter`: title, paragraphs, tables with units, figures as
    functions), plus ``timing_s``.

    Parameters
    ----------
    seed : int
        Base seed of the Monte Carlo.
    runs : int
        Monte Carlo runs per controller (the chapter says how many).
    quick : bool
        Monte Carlo on a 20-s horizon with the window [10, 20] s (the default report);
        False: Scenario 3's 40 s and window.

    Returns
    -------
    dict
        The chapter's data; the design and the hover decay come from the stored design
        (:func:`load_design`), the Scenario 1-3 comparison and the Monte Carlo are run.

    Example
    -------
    >>> d = report_data(runs=2)  # doctest: +SKIP
    >>> d["title"]  # doctest: +SKIP
    'Beyond the paper: swing damping, plant levels, a slack cable'
    """

    t0 = time.perf_counter()
    design = load_design()
    t1 = time.perf_counter()
    scen = compare_scenarios()
    for v in scen.values():
        v.pop("result", None)
    t2 = time.perf_counter()
    mc = montecarlo_pair(seed, runs, 20.0 if quick else None, (10.0, 20.0) if quick else None)
    mc = {c: supported_percentiles(st) for c, st in mc.items()}  # only what the draws support
    t3 = time.perf_counter()
    data = chapter(tune=design["tune"], scenarios=scen, montecarlo=mc, decay=design["decay"],
                   certificate=design["certificate"])
    data["timing_s"] = {"design": t1 - t0, "scenarios": t2 - t1, "montecarlo": t3 - t2,
                        "total": time.perf_counter() - t0}
    data["data"] = {"scenarios": scen, "montecarlo": mc}
    return data


def fig_vertex_poles(tune: dict):
    """Full-loop poles at the four vertices, paper's law and swing damping, with the spec's
    sector and half-plane."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    sp = tune["spec"]
    marks = "os^D"
    for k, (v, p) in enumerate(zip(tune["vertices"], tune.get("paper", tune["vertices"]))):
        lab = f"m_L={v['m_l']:g} kg, l={v['l']:g} m"
        pp = np.array(p.get("poles", [p["swing_mode"]["pole"]]))
        ax.plot(pp[:, 0], pp[:, 1], marks[k % 4], mfc="none", color="0.5", ms=5)
        vv = np.array(v["poles"])
        ax.plot(vv[:, 0], vv[:, 1], marks[k % 4], color=f"C{k}", ms=5, label=lab)
    ymax = 6.0
    th = math.acos(sp["zeta_min"])
    ax.plot([0, -ymax / math.tan(th)], [0, ymax], "k--", lw=0.8)
    ax.plot([0, -ymax / math.tan(th)], [0, -ymax], "k--", lw=0.8,
            label=f"damping {sp['zeta_min']:g}")
    ax.axvline(-sp["decay_min_1_per_s"], color="k", lw=0.8, ls=":",
               label=f"Re = -{sp['decay_min_1_per_s']:g} 1/s")
    ax.set_xlim(-8, 0.5)
    ax.set_ylim(-ymax, ymax)
    ax.set_xlabel("Re [1/s]")
    ax.set_ylabel("Im [rad/s]")
    ax.set_title("Hover poles at the polytope's vertices (grey: paper's law)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return fig


def fig_damping_map(lim: SwingLimits | None = None, gains: Gains | None = None):
    """Worst pole damping over the (m_L, l) box, paper's law and swing damping (model S4)."""
    import matplotlib.pyplot as plt

    ms, ls, zp, zs = damping_map(lim, gains)
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True, sharey=True)
    for a, z, t in zip(axs, (zp, zs), ("paper's law", "swing damping")):
        c = a.contourf(ms, ls, z.T, levels=np.linspace(0, 0.8, 17), cmap="viridis")
        lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
        if lo < 0.3 < hi:
            a.contour(ms, ls, z.T, levels=[0.3], colors="w", linewidths=1.2)
            where = "white: 0.3"
        else:  # the 0.3 level is not crossed on the grid: say which side it is on
            where = f"{'above' if lo >= 0.3 else 'below'} 0.3 everywhere: {lo:.2f}-{hi:.2f}"
        a.set_title(f"{t}: worst pole damping ({where})", fontsize=9)
        a.set_xlabel("payload mass m_L [kg]")
    axs[0].set_ylabel("cable length l [m]")
    fig.colorbar(c, ax=axs, label="damping [-]")
    return fig


def _fmt(v, n=3):
    return None if v is None else float(f"{v:.{n}g}")


def law_equations() -> list:
    """Eq. (S1) and (S1') typeset (Typst math), each with the reason it is as written.

    Returns
    -------
    list of dict
        ``{"math", "tag", "reason", "section"}`` per equation.
    """
    return [
        {"section": LAW, "tag": "S1",
         "math": "dot.double(xi)_(d,x) & <- dot.double(xi)_(d,x) - (k_\"angle\" (beta - "
                 "beta_r) + k_\"rate\" (dot(beta) - rho_beta)) \\\n"
                 "dot.double(xi)_(d,y) & <- dot.double(xi)_(d,y) - (k_\"angle\" (alpha - "
                 "alpha_r) + k_\"rate\" (dot(alpha) - rho_alpha))",
         "reason": "swing feedback into the acceleration feedforward of Eq. (18) and of the "
                   "printed $overline(U)$ of Eq. (13); $beta$ displaces the payload along x, "
                   "$alpha$ along y (Eq. 1); everything else is the paper's law"},
        {"section": LAW, "tag": "S1'",
         # two lines: on one the equation ran into its tag
         "math": "beta_r & = A arcsin(-a_x / norm(a + g e_3)), quad alpha_r = A "
                 "op(\"atan2\")(-a_y, a_z + g), \\\n"
                 "A & = min(1 / (1 - l omega^2 / g), 2), quad "
                 "omega^2 = norm(a_h)^2 / norm(v_h)^2",
         "reason": "the conical pendulum's periodic swing on the reference's osculating circle "
                   "(exact on the helix, zero at hover); its rates $rho = A omega^2 v_h / "
                   "(a_z + g)$; $a$, $v$: the reference acceleration and velocity"},
    ]


def _box_paragraph(b: dict) -> str:
    """The chapter's sentence on the certificate over the continuum of the box (the ``box``
    record of :func:`analysis.design.swing_box.tune_swing_box`)."""
    return ("Over the whole box, not only its vertices: the full loop's hover linearisation is "
            "multi-affine in (m_L, 1/(m_Q + m_L), 1/l) (identified, residual carried), so over "
            "each cell of an adaptive grid in (m_L, 1/l) a structured small-gain test on a "
            "circle around each swing pole keeps the poles inside it; the least damping of the "
            f"circles' extreme rays over {b['cells']} cells certifies the swing damping at least "
            f"{b['certified_min_damping']:.3f} everywhere in the box. Sampled on a "
            f"{b['sample_grid'][0]} x {b['sample_grid'][1]} grid the least is "
            f"{b['sampled_min_damping']:.3f}, at m_L = {b['argmin']['m_l']:.3g} kg, l = "
            f"{b['argmin']['l']:.3g} m: inside the box, so the vertices alone could not certify "
            "it.")


def chapter(tune: dict | None = None, scenarios: dict | None = None,
            montecarlo: dict | None = None, decay: dict | None = None,
            certificate: list | None = None) -> dict:
    """The report chapter "Beyond the paper" as data: title, paragraphs, tables (each column
    with its unit) and figures (functions returning matplotlib Figures).

    Parameters
    ----------
    tune : dict, optional
        :func:`tune_swing` (computed when None).
    scenarios : dict, optional
        :func:`analysis.design.swing_compare.compare_scenarios` (its table is left out when None).
    montecarlo : dict, optional
        ``{controller: statistics}`` of :func:`analysis.study.montecarlo.montecarlo_pair` (left out
        when None).
    decay : dict, optional
        :func:`hover_decay` (nonlinear swing decay against the linear prediction).
    certificate : list of dict, optional
        :func:`analysis.report.swing.certificate_data` (the peak bounds on simulated runs).

    Returns
    -------
    dict
        ``{"title", "paragraphs": [str], "tables": [{"caption", "columns": [{"name", "unit"}],
        "rows"}], "figures": [{"caption", "make"}]}``.
    """
    tune = tune or tune_swing()
    ch = _Parts()
    _synthesis_part(ch, tune)
    if certificate is not None:
        _certificate_part(ch, certificate)
    if decay is not None:
        _decay_part(ch, decay)
    if scenarios is not None:
        _scenarios_part(ch, scenarios)
    if montecarlo is not None:
        _montecarlo_part(ch, montecarlo)
    return {"title": "Beyond the paper: swing damping, plant levels, a slack cable",
            "paragraphs": ch.paras,
            "paragraph_sections": ch.psec, "equations": law_equations(), "tables": ch.tables,
            "figures": ch.figures, "sections": list(SECTIONS)}


class _Parts:
    """The chapter's paragraphs (each with its section), tables and figures, in order."""

    def __init__(self):
        self.paras, self.psec, self.tables, self.figures = [], [], [], []

    def para(self, text: str, section: str) -> None:
        self.paras.append(text)
        self.psec.append(section)


def _synthesis_part(ch: _Parts, tune) -> None:
    """The law, the synthesis and its result, the box certificate, the vertices' table."""
    sp = tune["spec"]
    gx = tune["gains"]["x"]
    syn = tune["synthesis"]["x"]
    pv = {(p["m_l"], p["l"]): p for p in tune["paper"]}
    zp = [p["swing_mode"]["damping"] for p in tune["paper"]]
    zs = [v["swing_mode"]["damping"] for v in tune["vertices"]]
    ch.paras += [
        "The paper's disturbance observer cancels the cable's pull on the vehicle, so the vehicle "
        "follows the commanded acceleration and the payload hangs from it as an almost undamped "
        f"pendulum: at the polytope's vertices the hover swing damping of the paper's law is "
        f"{min(zp):.3f} to {max(zp):.3f}. The swing-damping controller keeps every part of the "
        "paper's law (backstepping, NDO, mass law, attitude loop) and adds swing-angle and "
        "swing-rate feedback to the acceleration feedforward (Eq. S1), measured from the "
        "reference swing and its rate (Eq. S1'; zero at hover).",
        "Synthesis model: per horizontal axis, the hover loop with the paper's position gains, "
        "the swing and the NDO as a first-order lag (attitude loop instantaneous). "
        "With no swing feedback it reproduces the full loop's swing pole to four digits. Its "
        "entries are multi-affine in (m_L/m_Q, 1/l), so the box m_L in "
        f"{sp['m_l_range_kg']} kg, l in {sp['l_range_m']} m is the convex hull of its vertices.",
        f"Specification: every pole with damping >= {sp['zeta_min']:g} (conic sector) and "
        f"Re <= -{sp['decay_min_1_per_s']:g} 1/s (half-plane), the Chilali-Gahinet LMIs. "
        "With the paper's gains fixed the gain synthesis is a static output-feedback problem; "
        "its convexification with a block-diagonal Lyapunov matrix is infeasible even for plain "
        "stability (the matrix must couple vehicle and payload), and no common Lyapunov matrix "
        "certifies the whole box for any gain tried. So the two gains come from a search that "
        "maximises the worst-case damping over the vertices, and the LMIs with the gains fixed "
        f"certify them with a {syn['lyapunov']} Lyapunov matrix (per vertex); the interior is "
        f"checked by eigenvalues on a {syn['interior_grid']['points']}-point grid (worst damping "
        f"{syn['interior_grid']['worst_damping']:.3f}).",
        f"Result: k_angle = {gx['k_angle']:.3g} m/s^2/rad, k_rate = {gx['k_rate']:.3g} "
        "m/s^2/(rad/s) on both axes (negative: the vehicle moves towards the payload's "
        "displacement). Verified on the full 27-state loop (python-control linearisation of the "
        "nonlinear kernels, numpy eigenvalues): swing damping "
        f"{min(zs):.3f} to {max(zs):.3f} at the vertices, slowest pole "
        f"{max(v['max_real'] for v in tune['vertices']):.3f} 1/s; with the physical body-thrust "
        "model the swing damping is "
        f"{min(v['body_thrust']['swing_mode']['damping'] for v in tune['vertices']):.3f} or more.",
    ]
    ch.psec += [LAW, SYN, SYN, SYN]  # the section of each paragraph
    # the certificate over the continuum of the box (analysis/design/swing_box.py)
    if "box" in tune:
        ch.para(_box_paragraph(tune["box"]), SYN)
    ch.tables.append({
        "section": SYN,
        "caption": "Hover swing mode at the polytope's vertices (full loop, commanded thrust)",
        "columns": [{"name": "m_L", "unit": "kg"}, {"name": "l", "unit": "m"},
                    {"name": "paper: swing damping", "unit": "-"},
                    {"name": "swing damping", "unit": "-"},
                    {"name": "swing frequency", "unit": "rad/s"},
                    {"name": "slowest pole Re", "unit": "1/s"},
                    {"name": "body thrust: swing damping", "unit": "-"}],
        "rows": [[v["m_l"], v["l"], _fmt(pv[(v["m_l"], v["l"])]["swing_mode"]["damping"]),
                  _fmt(v["swing_mode"]["damping"]), _fmt(v["swing_mode"]["wn_rad_s"]),
                  _fmt(v["max_real"]), _fmt(v["body_thrust"]["swing_mode"]["damping"])]
                 for v in tune["vertices"]]})
    ch.figures += [{"section": SYN,
                "caption": "Full-loop hover poles at the four vertices with the spec's sector "
                           "and half-plane (grey: the paper's law)",
                "make": lambda: fig_vertex_poles(tune)},
               {"section": SYN,
                "caption": "Worst pole damping of the synthesis model over the (m_L, l) box",
                "make": lambda: fig_damping_map()}]


def _certificate_part(ch: _Parts, certificate) -> None:
    """The peak bounds on simulated runs."""
    ch.para(
        "Certificate: the corrected error "
        "model with the swing feedback in the loop, per horizontal axis the state (e1, e2, "
        "d_tilde, sigma - sigma_r, sigma_dot - rho) driven by d_dot, the mass and "
        "payload-acceleration input w_m, the reference-swing rate mismatch r and the "
        "pendulum's linearisation residual w_s (an identity along a run, checked against "
        "the differentiated simulation). The L1 impulse-response bound (primary) and the "
        "LMI ellipsoid (cross-check) with input bounds taken from the run (after-the-fact: "
        "Assumption 4 fails for the Dryden filters, so d_dot is a property of the step; "
        "the stress runs use the smoothed wind of A21).", CERT)
    rows = []
    for cr in certificate:
        for ax in ("x", "y"):
            v = cr["axes"][ax]
            rows.append([cr["label"], ax, _fmt(v["l1_bound"]), _fmt(v["bound"]),
                         _fmt(v["simulated_peak"]), _fmt(v["position_error_bound_m"]),
                         _fmt(v["position_error_simulated_m"]),
                         "HOLDS" if v["holds"] else "DOES NOT HOLD"])
    ch.tables.append({"section": CERT,
                      "caption": "Peak bounds for the swing-damping controller on simulated "
                                 "runs (|x|^2 of the 5-state axis model, a sum of squared "
                                 "errors each in SI units (m, m/s, m/s^2, rad, rad/s), written "
                                 "SI^2; |e1| = position error)",
                      "columns": [{"name": "run", "unit": ""}, {"name": "axis", "unit": ""},
                                  {"name": "L1 bound", "unit": "SI^2"},
                                  {"name": "LMI bound", "unit": "SI^2"},
                                  {"name": "simulated peak", "unit": "SI^2"},
                                  {"name": "|e1| bound", "unit": "m"},
                                  {"name": "|e1| simulated", "unit": "m"},
                                  {"name": "verdict", "unit": ""}],
                      "rows": rows})


def _decay_part(ch: _Parts, decay) -> None:
    """The nonlinear swing decay at hover against the linear prediction."""
    ch.para(
        f"Nonlinear check: from an initial swing of {decay['beta0_rad']:g} rad at hover "
        f"(no wind, m_L = {decay['m_l']:g} kg, l = {decay['l']:g} m) the simulated beta "
        f"follows the linearised loop's response within {decay['max_dev_rad']:.2g} rad; "
        f"the envelope of beta decays at {decay['measured_decay_1_per_s']:.3g} 1/s "
        f"(simulation) against {decay['linear_decay_1_per_s']:.3g} 1/s (linearised loop, "
        "the same RMS-window measure); the swing pole alone has "
        f"{decay['predicted_decay_1_per_s']:.3g} 1/s, the envelope also carries the "
        "loop's slower modes that the initial swing excites.", DECAY)
    ch.figures.append({"section": DECAY,
                       "caption": "Swing decay at hover: nonlinear simulation and linear "
                                  "prediction", "make": lambda: fig_decay(decay)})


def _scenarios_part(ch: _Parts, scenarios) -> None:
    """Scenarios 1-3, the paper's controller against swing_damping."""
    if "3" in scenarios:
        c3 = scenarios["3"]["controllers"]
        a, bb = c3.get("designed"), c3.get("swing_damping")
        if a and bb and a["status"] == bb["status"] == "finished":
            ratios = []
            for n, sc in scenarios.items():
                p, q = sc["controllers"].get("designed"), sc["controllers"].get("swing_damping")
                if p and q and p["status"] == q["status"] == "finished":
                    ratios.append(f"{q['max_error_m'] / p['max_error_m']:.2f}x on Scenario {n}")
                elif p and q:  # no ratio against a diverged run
                    ratios.append(f"no ratio on Scenario {n} (a run diverged)")
            ch.para(
                "Reference swing (Eq. S1'): the feedback acts on the swing error from the "
                "conical pendulum's periodic swing on the reference's osculating circle (the "
                "quasi-static swing times 1/(1 - l w^2/g), and its rate), so it damps the "
                "payload's own oscillation without fighting the swing the helix needs; with "
                "the quasi-static swing and no rate reference (the first design) the max "
                "position error was 2.3-7x the paper controller's. Scenario 3: the swing over "
                f"the whole run drops from {a['max_swing_rad']:.3f} to {bb['max_swing_rad']:.3f} "
                f"rad (over the window {a['max_swing_window_rad']:.3f} to "
                f"{bb['max_swing_window_rad']:.3f} rad); the max position error against the "
                "paper controller's, one run each with the scenario's own wind seed: "
                + ", ".join(ratios) + " (the Monte Carlo below spreads it over draws).", SCEN)
    rows = []
    for n, sc in scenarios.items():
        for c, m in sc["controllers"].items():
            if m["status"] != "finished":
                rows.append([int(n), c, None, None, None, None, None,
                             f"diverged at {m['t_end_s']:.2f} s ({m['reason']})"])
                continue
            e = m["max_abs_error_m"]
            rows.append([int(n), c, _fmt(e["x"]), _fmt(e["y"]), _fmt(e["z"]),
                         _fmt(m["max_swing_rad"]), _fmt(m.get("max_swing_window_rad")),
                         _fmt(m["rms_thrust_N"]), "finished"])
    ch.tables.append({"section": SCEN,
                      "caption": "Scenarios 1-3: paper's controller (designed) and "
                                 "swing_damping, one run each with the scenario's own wind "
                                 "seed (errors over the scenario's window, swing over the "
                                 "whole run and over the window)",
                      "columns": [{"name": "scenario", "unit": ""},
                                  {"name": "controller", "unit": ""},
                                  {"name": "max |e_x|", "unit": "m"},
                                  {"name": "max |e_y|", "unit": "m"},
                                  {"name": "max |e_z|", "unit": "m"},
                                  {"name": "max swing (run)", "unit": "rad"},
                                  {"name": "max swing (window)", "unit": "rad"},
                                  {"name": "RMS thrust", "unit": "N"},
                                  {"name": "status", "unit": ""}],
                      "rows": rows})


#: the Monte Carlo's metrics as the table names them
_METRIC_WORDS = {"max_error_m": "max position error", "max_swing_rad": "max swing",
                 "rms_thrust_N": "RMS thrust"}


def _montecarlo_part(ch: _Parts, montecarlo) -> None:
    """The Monte Carlo over payload, cable and wind."""
    rows = []
    first = next(iter(montecarlo.values()))
    sd = first["study"]
    for c, st in montecarlo.items():
        pc = st["percentiles"]
        for key, unit in (("max_error_m", "m"), ("max_swing_rad", "rad"),
                          ("rms_thrust_N", "N")):
            rows.append([c, _METRIC_WORDS[key], unit]
                        + [_fmt(pc[key][p]) for p in ("p50", "p90", "p99", "max")]
                        + [f"{pc['finished']}/{st['completed']}"])
        for d in st["diverged_runs"]:
            ch.para(f"Monte Carlo, {c}: run {d['index']} (m_L {d.get('m_l', 0):.3g} "
                         f"kg, l {d.get('l', 0):.3g} m, W20 {d.get('w20', 0):.3g} m/s, "
                         f"wind seed {d['wind_seed']}) {d['text']}.", MC)
    tf = sd.get("t_final") or 40.0
    win = sd.get("window") or [10.0, 40.0]
    ch.tables.append({"section": MC,
                      "caption": f"Monte Carlo, {sd['runs']} draws per controller (seed "
                                 f"{sd['seed']}, the same draws for both): m_L in "
                                 f"{sd['m_l_range']} kg, l in {sd['l_range']} m, W20 in "
                                 f"{sd['w20_range']} m/s, Scenario 3's helix, {tf:g} s, "
                                 f"errors and RMS thrust over [{win[0]:g}, {win[1]:g}] s, "
                                 "swing over the whole run; percentiles over the finished "
                                 "runs, each in the unit of its row (diverged runs are listed, "
                                 "never averaged)",
                      "columns": [{"name": "controller", "unit": ""},
                                  {"name": "metric", "unit": ""}, {"name": "unit", "unit": ""},
                                  {"name": "p50", "unit": ""},
                                  {"name": "p90", "unit": ""},
                                  {"name": "p99", "unit": ""},
                                  {"name": "max", "unit": ""},
                                  {"name": "finished", "unit": "runs"}],
                      "rows": rows})


def fig_decay(decay: dict):
    """beta(t) at hover: nonlinear run and linear prediction."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.2), constrained_layout=True)
    ax.plot(decay["t"], decay["beta"], label="nonlinear (swing damping)")
    ax.plot(decay["t"], decay["beta_linear"], "--", label="linearised loop")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\beta$ [rad]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def chapter_blocks(data: dict) -> dict:
    """:func:`chapter`'s data in the report's document model (:mod:`analysis.report.blocks`):
    ``{"title", "blocks"}``, a heading per section with its paragraphs, equations (typeset),
    tables (units under the header) and figures, in :data:`SECTIONS` order.

    Parameters
    ----------
    data : dict
        A :func:`chapter` result.

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """

    secs = data.get("sections") or [None]
    psec = data.get("paragraph_sections") or [secs[0]] * len(data["paragraphs"])
    out = []
    for sec in secs:
        part = [b.paragraph(p) for p, s in zip(data["paragraphs"], psec) if s == sec]
        part += [b.equation(e["math"], e.get("reason"), e.get("tag"))
                 for e in data.get("equations", []) if e.get("section", secs[0]) == sec]
        for t in data["tables"]:
            if t.get("section", secs[0]) == sec:
                rows = [[b.fmt(c) if not isinstance(c, str) else c for c in r]
                        for r in t["rows"]]
                part.append(b.table([c["name"] for c in t["columns"]], rows, t["caption"],
                                    units=[c["unit"] for c in t["columns"]]))
        for k, f in enumerate(data["figures"]):
            if f.get("section", secs[0]) == sec:
                part.append(b.figure(f["make"], f["caption"], stem=f"swing_{k}"))
        if part:
            out += ([b.heading(sec)] if sec else []) + part
    return b.chapter(data["title"], *out)
