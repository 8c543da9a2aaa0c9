"""The PDF analysis report: every result of the toolkit with its evidence and assumptions.

:func:`build_report` runs each stage (model, wind, scenarios, Theorem 1, tuning, loops), keeps
the numbers, and writes the pages; the claim summary comes first. Text on the pages is generated
from the results, never canned. The file is written to a temporary name beside the target and
renamed only when complete.
"""

from __future__ import annotations

import datetime as _dt
import math
import subprocess
import textwrap
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["pdf.fonttype"] = 42
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from quadload import __version__  # noqa: E402
from quadload.io import atomic_path, ensure_writable_dir, read_toml  # noqa: E402
from quadload.params import ASSUMPTIONS, Gains, PlantParams, WindParams  # noqa: E402

from .claims import PAPER, check_claims, scenario_json  # noqa: E402
from .figures import COLORS, figure_functions  # noqa: E402

__all__ = ["build_report", "ERRATA_APPLIED", "SECTIONS"]

PAGE = (8.27, 11.69)
SECTIONS = ("Summary of the paper's claims", "Parameters and assumptions", "Model",
            "Dryden wind", "Scenario 1", "Scenario 2", "Scenario 3", "Theorem 1",
            "Gain tuning", "Loop analysis")

ERRATA_APPLIED = [
    "M12 = m_L l [[0, c_b], [c_a c_b, -s_a s_b], [s_a c_b, c_a s_b]] (printed '/' is 'l')",
    "M22 = m_L l^2 diag(cos^2 beta, 1) (printed cos^2 theta)",
    "C blocks are m_L l C1, m_L l C2; C1(3,1) = +c_a c_b a' - s_a s_b b' (printed sign breaks "
    "energy conservation)",
    "F_a = [U_x, U_y, U_z, 0, 0, tau] (printed U_y twice)",
    "R and U third column: standard ZYX, U = T R e3",
    "Attitude rows: Eq. (6), eta_ddot = I^-1 (tau - eta_dot x I eta_dot) + d (C3 garbled)",
    "xi and sigma rows solved together (sigma_ddot appears in a); closed form via the diagonal "
    "Schur complement J^T J = diag(c_b^2, 1)",
    "Desired attitude: phi_d = arcsin((U_x s_psi - U_y c_psi)/T), theta_d = atan2(U_x c_psi + "
    "U_y s_psi, U_z) (printed form lacks /T and has other signs)",
    "Theorem 1 error: m_tilde^2/(gamma_1 (m_Q + m_L)) (the square); K bounded below for a, "
    "above for b",
    "Dryden: 0.000823 per foot; 1797 lengths; '+' in L_u; two-sided spectra; K_p with sigma_w, "
    "L_w; T_q = 4r/(pi V), T_r = 3r/(pi V); q, r filters carry s/V",
    "Drag map Eq. (9): sign-preserving lambda V|V|; Table 2's eta/sigma coefficients",
]


def _theorem_errata() -> list:
    from .lyapunov import errata_lines

    return errata_lines()


class Doc:
    """Pages of the report (matplotlib figures) written to one PdfPages."""

    def __init__(self, pdf: PdfPages, quick: bool):
        self.pdf = pdf
        self.quick = quick
        self.page = 0
        self.section = ""

    def _decorate(self, fig):
        self.page += 1
        fig.text(0.5, 0.015, f"quadload {__version__}   page {self.page}   {self.section}",
                 ha="center", fontsize=7, color="0.4")
        if self.quick:
            fig.text(0.5, 0.985, "QUICK PREVIEW: shortened horizon and few seeds, not the full "
                     "analysis", ha="center", va="top", fontsize=8, color="#d62728",
                     weight="bold")

    def figure(self, fig, caption: str = ""):
        # room above for the banner and below for the caption and footer
        w, h = fig.get_size_inches()
        fig.set_size_inches(w, h + 1.3)
        eng = fig.get_layout_engine()
        top = 1 - 0.55 / (h + 1.3)
        bottom = 0.75 / (h + 1.3)
        if eng is not None and hasattr(eng, "set"):
            eng.set(rect=(0.0, bottom, 1.0, top - bottom))
        else:
            fig.subplots_adjust(bottom=bottom + 0.05, top=top - 0.03)
        if caption:
            fig.text(0.5, 0.045, "\n".join(textwrap.wrap(caption, 120)), ha="center",
                     va="bottom", fontsize=7)
        self._decorate(fig)
        self.pdf.savefig(fig)
        plt.close(fig)

    def text(self, title: str, blocks, section: str | None = None):
        """A text page: ``blocks`` is a list of (kind, content) with kind in
        {"p": paragraph, "h": heading, "mono": preformatted lines}."""
        if section:
            self.section = section
        lines = [("title", title)]
        for kind, content in blocks:
            if kind == "p":
                lines += [("p", ln) for ln in textwrap.wrap(content, 100)] + [("p", "")]
            elif kind == "h":
                lines += [("h", content)]
            else:  # preformatted: keep columns, wrap what would run off the page
                for ln in content:
                    parts = textwrap.wrap(ln, 118, subsequent_indent="      ",
                                          drop_whitespace=False) if len(ln) > 118 else [ln]
                    lines += [("mono", part) for part in parts]
                lines += [("p", "")]
        per_page = 62
        chunks = [lines[i:i + per_page] for i in range(0, len(lines), per_page)] or [lines]
        for ci, chunk in enumerate(chunks):
            fig = plt.figure(figsize=PAGE)
            y = 0.955
            for kind, ln in chunk:
                if kind == "title":
                    fig.text(0.07, y, ln, fontsize=15, weight="bold")
                    y -= 0.03
                elif kind == "h":
                    y -= 0.004
                    fig.text(0.07, y, ln, fontsize=10.5, weight="bold")
                    y -= 0.017
                elif kind == "mono":
                    fig.text(0.07, y, ln, fontsize=7, family="monospace")
                    y -= 0.0135
                else:
                    fig.text(0.07, y, ln, fontsize=8.5)
                    y -= 0.0145
            if ci > 0:
                fig.text(0.93, 0.955, f"{title} (cont.)", ha="right", fontsize=8, color="0.4")
            self._decorate(fig)
            self.pdf.savefig(fig)
            plt.close(fig)


def _g(v, n=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a" if v is None else ("inf" if v > 0 else "-inf")
    return f"{v:.{n}g}"


def _git_commit() -> str:
    try:
        r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, cwd=Path(__file__).parent, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True,
                               cwd=Path(__file__).parent, timeout=5).stdout.strip()
        return (r.stdout.strip() + (" (modified)" if dirty else "")) if r.returncode == 0 \
            else "none"
    except (OSError, subprocess.SubprocessError):
        return "none"


# ----------------------------------------------------------------------------- stages
def stage_model(plant: PlantParams):
    from quadload.controllers import make_controller
    from quadload.dynamics import mechanical_energy
    from quadload.simulate import simulate

    q0 = np.array([0, 0, 0, 0.6, -0.4, 0.1, -0.2, 0.3])
    qd0 = np.array([0.5, -0.3, 0.2, 0.8, -1.1, 0.1, 0.05, -0.5])
    u = np.array([0.0, 0.0, plant.m_total * plant.g])
    r = simulate(make_controller("open_loop", open_loop_thrust=u), plant=plant, t_final=10.0,
                 dt=1e-3, q0=q0, qd0=qd0, log_every=10)
    q, qd = r.series("q")[0], r.series("qd")[0]
    E = mechanical_energy(q, qd, plant) - q[:, :3] @ u
    drift = (E - E[0]) / abs(E[0])
    return {"t": r.t, "drift": drift, "max_drift": float(np.abs(drift).max()),
            "swing_wn": plant.swing_frequency(), "q": q}


def fig_energy(m):
    fig, axs = plt.subplots(2, 1, figsize=(7.5, 5), constrained_layout=True)
    axs[0].plot(m["t"], m["q"][:, 3], label="alpha")
    axs[0].plot(m["t"], m["q"][:, 4], label="beta")
    axs[0].set_ylabel("swing angle [rad]")
    axs[0].legend(fontsize=8)
    axs[0].grid(alpha=0.3)
    axs[1].plot(m["t"], m["drift"], color="k", lw=0.8)
    axs[1].set_ylabel("relative drift of E - U.xi [-]")
    axs[1].set_xlabel("time t [s]")
    axs[1].grid(alpha=0.3)
    axs[0].set_title(f"Energy check: payload swinging under constant thrust, RK4 dt = 1 ms; "
                     f"max |drift| = {m['max_drift']:.2e}")
    return fig


def stage_wind(wind: WindParams, quick: bool):
    from analysis.spectra import filter_mismatch, psd_check, sample_variance_band
    from quadload.wind import generate, turbulence_intensities, turbulence_scales

    su, sv, sw = turbulence_intensities(wind.altitude, wind.w20, wind.low_altitude)
    lu, lv, lw = turbulence_scales(wind.altitude, wind.scales, wind.low_altitude)
    out = {"sigma": (su, sv, sw), "L": (lu, lv, lw), "mismatch": filter_mismatch(wind, "paper"),
           "samples": {}, "psd": {}}
    n, batch = (2**15, 4) if quick else (2**17, 8)
    for dt in (1e-3, 1e-2):
        for form in ("exact", "paper"):
            w = wind.replace(form=form)
            x = generate(w, n, dt, seed=7, batch=batch)
            band = sample_variance_band(w, dt, n, batch=batch)
            out["samples"][(dt, form)] = {
                k: {"std": float(np.sqrt(x[:, :, i].var(axis=1).mean())),
                    "sigma": math.sqrt(band[k]["variance"]),
                    "band_std": (math.sqrt(max(band[k]["band"][0], 0)),
                                 math.sqrt(band[k]["band"][1]))}
                for i, k in enumerate("uvwpqr")}
        out["psd"][dt] = psd_check(wind, dt, n=n, batch=batch, seed=3)
    return out


def stage_scenarios(cfg: dict, seed: int, runs: int, t_final, log):
    from quadload.scenarios import builtin_scenario, run_scenario

    out = {}
    for n in (1, 2, 3):
        sc = _apply_config(builtin_scenario(n), cfg).with_overrides(seed=seed)
        t0 = time.perf_counter()
        run = run_scenario(sc, runs=runs, t_final=t_final)
        js = scenario_json(run)
        body = run_scenario(sc, runs=runs, t_final=t_final, thrust_model="body")
        out[n] = {"run": run, "json": js, "body_claims": check_claims(body),
                  "body_json": scenario_json(body)}
        log(f"  scenario {n}: {len(run.seeds)} seeds x {len(run.names)} controllers "
            f"({time.perf_counter() - t0:.1f} s)")
    return out


def _apply_config(sc, cfg):
    if not cfg:
        return sc
    kw = {}
    if "plant" in cfg:
        kw["plant"] = PlantParams.from_dict({**sc.plant.to_dict(), **cfg["plant"]},
                                            source="report config [plant]")
    if "wind" in cfg and sc.wind is not None:
        kw["wind"] = WindParams.from_dict({**sc.wind.to_dict(), **cfg["wind"]},
                                          source="report config [wind]")
    if "gains" in cfg:
        g = Gains.from_dict({**Gains().to_dict(), **cfg["gains"]}, source="report config [gains]")
        kw["controllers"] = {n: c.replace(gains=g) for n, c in sc.controllers.items()}
    return sc.with_overrides(**kw)


def fig_theorem(th):
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    t = np.asarray(th["series"]["t"])
    e = np.asarray(th["series"]["e"])
    ax.semilogy(t, e, color=COLORS["designed"], lw=0.9, label="e(t), designed, Scenario 3")
    if th["bound"] is not None and math.isfinite(th["bound"]):
        ax.axhline(th["bound"], color="#d62728", ls="--",
                   label=f"printed 2b/a = {_g(th['bound'])} (not applicable: Assumption 4 "
                   f"{'holds' if th['assumptions']['4']['holds'] else 'fails'})")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("e(t) [mixed units, as in Theorem 1]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Theorem 1: error along a run against the ultimate bound")
    return fig


def fig_bounds(tu):
    fig, ax = plt.subplots(figsize=(7.5, 4), constrained_layout=True)
    labels = ["2b/a", "L1 peak bound", "LMI bound", "simulated peak e"]
    p = [tu["bound_paper"], tu.get("l1_bound_paper"), tu["lmi_bound_paper"],
         tu["simulated_peak_error_paper"]]
    q = [tu["bound_tuned"], tu.get("l1_bound_tuned"), tu["lmi_bound_tuned"],
         tu["simulated_peak_error_tuned"]]
    p, q = ([math.nan if v is None else v for v in x] for x in (p, q))
    x = np.arange(len(labels))
    ax.bar(x - 0.2, p, 0.4, label="paper gains (Table 3)", color=COLORS["designed"])
    ax.bar(x + 0.2, q, 0.4, label="tuned gains", color=COLORS["smc"])
    ax.set_yscale("log")
    ax.set_xticks(x, labels)
    ax.set_ylabel("bound on / value of e [-]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    ax.set_title("Bounds (after-the-fact, for inputs within the stated bounds) and simulated "
                 "peak (Scenario 3, window)", fontsize=9)
    return fig


def fig_loops(lp):
    fig, axs = plt.subplots(1, 2, figsize=(8, 4), constrained_layout=True)
    p = np.array(lp["closed_loop_poles"])
    o = np.array(lp["open_loop_poles"])
    axs[0].plot(o[:, 0], o[:, 1], "o", mfc="none", color="0.5", label="open loop")
    axs[0].plot(p[:, 0], p[:, 1], "x", color=COLORS["designed"], label="closed loop")
    sw = lp["swing_mode"]["closed_loop_pole"]
    if sw:
        axs[0].plot([sw[0]], [sw[1]], "s", mfc="none", color="#d62728", ms=10,
                    label="swing mode")
    axs[0].axvline(0, color="k", lw=0.6)
    axs[0].set_xscale("symlog", linthresh=0.5)
    axs[0].set_xlabel("Re [1/s]")
    axs[0].set_ylabel("Im [rad/s]")
    axs[0].legend(fontsize=7)
    axs[0].grid(alpha=0.3)
    axs[0].set_title("poles at hover")
    w = np.asarray(lp["wind_to_error"]["omega_rad_s"])
    for ax_, c in zip("xyz", ("-", "--", ":")):
        axs[1].loglog(w, lp["wind_to_error"]["with_observer"][ax_], c, color=COLORS["designed"],
                      label=f"{ax_}, with observer")
        axs[1].loglog(w, lp["wind_to_error"]["without_observer"][ax_], c, color=COLORS["none"],
                      label=f"{ax_}, without observer")
    axs[1].set_xlabel("omega [rad/s]")
    axs[1].set_ylabel("|position error / wind force| [m/N]")
    axs[1].grid(alpha=0.3, which="both")
    axs[1].legend(fontsize=6)
    axs[1].set_title("wind force to position error")
    return fig


def fig_sensitivity(Pl, Kl):
    import control

    from .loops import U_NAMES, loop_transfer

    om = np.logspace(-2, 3, 500)
    fig, axs = plt.subplots(2, 3, figsize=(8.27, 5.5), constrained_layout=True)
    for ch, a in zip(range(6), axs.flat):
        L = loop_transfer(Pl, Kl, ch)
        r = np.asarray(control.frequency_response(L, om).complex).reshape(-1)
        a.loglog(om, np.abs(r), label="|L|", color="k")
        a.loglog(om, np.abs(1 / (1 + r)), label="|S|", color="#1f77b4")
        a.loglog(om, np.abs(r / (1 + r)), label="|T|", color="#ff7f0e")
        a.axhline(1, color="0.7", lw=0.6)
        a.set_title(f"broken at {U_NAMES[ch]}", fontsize=9)
        a.set_xlabel("omega [rad/s]", fontsize=8)
        a.grid(alpha=0.3, which="both")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Loop, sensitivity and complementary sensitivity per actuator channel (hover)")
    return fig


def _claim_rows(js_by_n):
    rows = []
    for n, js in js_by_n.items():
        for c in js["claims"]:
            rows.append((n, c))
    return rows


def build_report(out="reports/quadload-report.pdf", quick: bool = False, seed: int = 1,
                 runs: int | None = None, config=None, log=print, _fail_at: str | None = None,
                 _results: dict | None = None):
    """Run every analysis and write the PDF; returns its path.

    Parameters
    ----------
    out : str or Path
        Output PDF (its folder is created); written atomically.
    quick : bool
        Shortened horizon (15 s) and few seeds, marked on every page.
    seed : int
        Base wind seed.
    runs : int or None
        Wind seeds per scenario for the spread (default 20; quick 3).
    config : str or None
        TOML with [plant], [wind], [gains] overrides applied to every scenario.
    log : callable
        Receives one progress line per stage.

    Returns
    -------
    (Path, dict)
        The PDF's path and the stage results the pages were made from (``_results`` takes such
        a dict back to re-render without recomputing, for tests).
    """
    out = Path(out)
    if out.suffix.lower() != ".pdf":
        raise ValueError(f"out={str(out)!r} must end in .pdf")
    ensure_writable_dir(out.parent if str(out.parent) else ".")
    cfg = {}
    if config:
        cfg = read_toml(config, "config")
        bad = set(cfg) - {"plant", "wind", "gains"}
        if bad:
            raise ValueError(f"{config}: unknown table(s) {sorted(bad)}; valid: plant, wind, "
                             "gains")
        from quadload.scenarios import builtin_scenario

        _apply_config(builtin_scenario(3), cfg)  # validate the overrides before any work
    runs = runs or (3 if quick else 20)
    t_final = 15.0 if quick else None
    plant = PlantParams.from_dict({**PlantParams().to_dict(), **cfg.get("plant", {})})
    wind = WindParams.from_dict({**WindParams().to_dict(), **cfg.get("wind", {})})
    gains = Gains.from_dict({**Gains().to_dict(), **cfg.get("gains", {})})
    T0 = time.perf_counter()
    timings = {}
    stages = ["model", "wind", "scenarios", "theorem", "tuning", "loops", "write"]

    results = dict(_results or {})

    def stage(name, fn):
        i = stages.index(name) + 1
        log(f"[{i}/{len(stages)}] {name} ...")
        t = time.perf_counter()
        if _fail_at == name:
            raise RuntimeError(f"injected failure in stage {name}")
        if name in results:
            r = results[name]
        else:
            r = fn()
            if name != "write":  # the stage results, not the file, are what can be reused
                results[name] = r
        timings[name] = time.perf_counter() - t
        log(f"[{i}/{len(stages)}] {name} done in {timings[name]:.1f} s")
        return r

    model = stage("model", lambda: stage_model(plant))
    windres = stage("wind", lambda: stage_wind(wind, quick))
    scen = stage("scenarios", lambda: stage_scenarios(cfg, seed, runs, t_final, log))

    from .loops import loops_summary
    from .lyapunov import theorem_summary
    from .tuning import Limits, tune_summary

    th = stage("theorem", lambda: theorem_summary(gains=gains, scenario=3, seed=seed,
                                                  run=None, t_final=t_final, lmi=True))
    tu = stage("tuning", lambda: tune_summary(Limits(), t_final=t_final, seed=seed))

    def _loops():
        lp, (_, Pl, Kl) = loops_summary(gains=gains, plant=plant, return_systems=True)
        return lp, Pl, Kl

    lp, Pl, Kl = stage("loops", _loops)

    meta = {"Title": "quadload analysis report", "Author": "quadload",
            "Subject": "Adaptive control of a quadrotor with a suspended payload in Dryden wind: "
                       "paper claims checked", "Creator": f"quadload {__version__}",
            "Keywords": "quadrotor, suspended payload, Dryden, backstepping, Lyapunov, LMI"}

    def _write():
        with atomic_path(out, suffix=".pdf") as tmp:
            with PdfPages(tmp, metadata=meta) as pdf:
                doc = Doc(pdf, quick)
                _pages(doc, plant, wind, gains, model, windres, scen, th, tu, lp, Pl, Kl,
                       seed, runs, quick, timings)
                if _fail_at == "pages":
                    raise RuntimeError("injected failure while writing pages")
        return out

    stage("write", _write)
    log(f"report written to {out} in {time.perf_counter() - T0:.1f} s")
    return out, results


def _verdict_mark(h):
    return {"holds": "HOLDS", "partly": "PARTLY", "does not hold": "DOES NOT HOLD"}[h]


def _pages(doc, plant, wind, gains, model, windres, scen, th, tu, lp, Pl, Kl, seed, runs, quick,
           timings):
    js = {n: scen[n]["json"] for n in (1, 2, 3)}
    # ---------------------------------------------------------------- summary
    now = _dt.datetime.now().isoformat(sep=" ", timespec="minutes")
    blocks = [("p", f"quadload {__version__}, generated {now}"
                    f", git commit {_git_commit()}. Paper: R. Wang, J. Shen, H. Qiu, B. Zhu, "
                    "'Adaptive control of quadrotor suspended load systems with variable payload "
                    f"and wind disturbances'. Base seed {seed}, {runs} wind seeds per scenario"
                    f"{', QUICK preview (15 s horizon)' if quick else ''}. Verdicts are medians "
                    "over the seeds, maxima over the window after the initial transient, under "
                    "the paper's reading of Eq. (6) (U drives the translation); the last column "
                    "repeats each verdict with the physical thrust model (|U| R(eta) e3).")]
    lines = []
    for n, c in _claim_rows(js):
        body = next((b for b in scen[n]["body_claims"] if b["claim"] == c["claim"]), None)
        lines.append(f"S{n}  {_verdict_mark(c['holds']):<14} body model: "
                     f"{_verdict_mark(body['holds']) if body else 'n/a'}")
        for ln in textwrap.wrap(c["claim"], 95):
            lines.append("      " + ln)
        for ln in textwrap.wrap("evidence: " + c["evidence"], 95):
            lines.append("      " + ln)
    vp, vc = th["verdict"]["printed"], th["verdict"]["corrected"]
    lines.append(f"T1  {vp.split(' (')[0].upper():<14} Theorem 1 as printed; corrected "
                 f"reading: {vc.split(' (')[0]}")
    t1 = (f"printed: {vp}; corrected: {vc}. Empirical check on Scenario 3 (seed {seed}, "
          f"1 seed): {th['empirical']['text']}. The theorem ignores the swing;"
          f" the linearised hover loop has max Re(pole) = "
          f"{_g(lp['points'][0]['max_real_pole'])} 1/s and swing damping ratio "
          f"{_g(lp['swing_mode']['closed_loop_damping'])}.")
    lines += ["      " + ln for ln in textwrap.wrap(t1, 95)]
    doc.text("Summary of the paper's claims", blocks + [("mono", lines)],
             section="Summary of the paper's claims")

    # ---------------------------------------------------------------- parameters
    gl = [f"{k:<7} = {v}" for k, v in gains.to_dict().items()]
    pl = [f"{k:<8} = {v}" for k, v in plant.to_dict().items()]
    wl = [f"{k:<12} = {v}" for k, v in wind.to_dict().items()]
    al = []
    for a in ASSUMPTIONS:
        al += textwrap.wrap(f"{a.key}: {a.text}: {a.value}", 110, subsequent_indent="     ")
    sa = []
    for n in (1, 2, 3):
        for a in scen[n]["run"].scenario.assumptions:
            sa += textwrap.wrap(f"S{n}: {a}", 110, subsequent_indent="     ")
    doc.text("Parameters and assumptions", [
        ("h", "Plant (Table 1; payload of Scenario 1 assumed)"), ("mono", pl),
        ("h", "Controller and observer gains (Table 3)"), ("mono", gl),
        ("h", "Wind (Section 2.2, Table 2)"), ("mono", wl),
        ("h", "Assumptions where the paper is silent (value used)"), ("mono", al),
        ("h", "Scenario assumptions"), ("mono", sa),
        ("h", "Stage times [s]"), ("mono", [", ".join(f"{k} {v:.1f}" for k, v in
                                                     timings.items())]),
    ], section="Parameters and assumptions")

    # ---------------------------------------------------------------- model
    doc.text("Model", [
        ("p", "The 8-DOF model of Section 2.1 is implemented with the corrections below, checked "
              "in the test suite against an independent sympy derivation of the Euler-Lagrange "
              "equations of Eq. (1)-(3) at 120 random states and parameter sets (relative error "
              "< 1e-10), by energy conservation, and by the hover swing frequency."),
        ("h", "Corrections applied (ERRATA.md)"), ("mono", [f"- {e}" for e in ERRATA_APPLIED]),
        ("h", "Theorem 1 corrections (analysis/lyapunov.py)"),
        ("mono", [f"- {e}" for e in _theorem_errata()]),
        ("h", "Checks in this run"),
        ("mono", [f"relative drift of E - U.xi over 10 s (RK4, dt = 1 ms): "
                  f"{model['max_drift']:.3e}",
                  f"hover swing natural frequency sqrt(g (m_Q + m_L)/(m_Q l)) = "
                  f"{model['swing_wn']:.5f} rad/s"]),
    ], section="Model")
    doc.figure(fig_energy(model), "Energy conservation: with constant thrust U the quantity "
               "E - U.xi is conserved by the corrected model; the printed C1(3,1) sign would "
               "break it.")

    # ---------------------------------------------------------------- wind
    su, sv, sw = windres["sigma"]
    lu, lv, lw = windres["L"]
    mm = windres["mismatch"]
    lines = [f"sigma_u = {su:.4f} m/s, sigma_v = {sv:.4f} m/s, sigma_w = {sw:.4f} m/s at h = "
             f"{wind.altitude} m, w20 = {wind.w20} m/s",
             f"L_u = {lu:.3f} m, L_v = {lv:.3f} m, L_w = {lw:.3f} m ({wind.scales}), V = "
             f"{wind.airspeed_used} m/s, span r = {wind.span} m", "",
             "paper-form filters against the spectrum (two-sided, rad/s):",
             f"{'comp':<6}{'max |dB|':>10}{'at w [rad/s]':>14}{'variance ratio':>16}"]
    for k in "uvwpqr":
        lines.append(f"{k:<6}{mm[k]['max_db']:10.4f}{mm[k]['worst_omega_rad_s']:14.4g}"
                     f"{mm[k]['variance_ratio']:16.4f}")
    lines += ["", "generated samples: std against sigma (band: 4 sd of the sample variance from "
              "the exact autocovariance)",
              f"{'dt [s]':<7}{'form':<6}" + "".join(f"{k + ' std/sigma':>17}" for k in "uvwpqr")]
    for (dt, form), d in windres["samples"].items():
        cells = []
        for k in "uvwpqr":
            lo, hi = d[k]["band_std"]
            ok = "ok" if lo <= d[k]["std"] <= hi else "OUT"
            cells.append(f"{d[k]['std']:.3f}/{d[k]['sigma']:.3f} {ok:<3}")
        lines.append(f"{dt:<7g}{form:<6}" + "".join(f"{c:>17}" for c in cells))
    lines += ["", "Welch PSD (Hann, no overlap) inside the 99 % chi-square band, fraction of "
              "frequencies in [4 bins, Nyquist/4]:"]
    for dt, d in windres["psd"].items():
        lines.append(f"dt = {dt:g} s: " + ", ".join(f"{k} {d[k]['fraction_inside']:.3f}"
                                                    for k in "uvwpqr"))
    doc.text("Dryden wind", [
        ("p", "Spectra of Eq. (7) as two-sided densities in rad/s (integral over the real line = "
              "sigma^2), MIL-HDBK-1797 lengths; the exact filters are the spectral factors, the "
              "paper's are first order for u, v, w; white noise of two-sided density 1 drives "
              "them through an exact (Van Loan) discretisation, so the sample std does not "
              "depend on the step."),
        ("mono", lines)], section="Dryden wind")
    from .spectra import plot_wind

    doc.figure(plot_wind(wind, None, samples=2**15 if quick else 2**16, dt=1e-2, seed=1),
               "Phi (Eq. 7, corrected), |G|^2 of the exact and the paper's filters "
               "(python-control frequency response), and the Welch estimate of generated "
               "samples, per component.")

    # ---------------------------------------------------------------- scenarios
    for n in (1, 2, 3):
        j = js[n]
        run = scen[n]["run"]
        title = f"Scenario {n}"
        lines = [f"{j['name']}: {j['runs']} seeds from {j['seed']}, window "
                 f"{j['window_s'][0]:g}-{j['window_s'][1]:g} s, horizon {j['t_final_s']:g} s, "
                 f"dt {j['dt_s']:g} s",
                 "", "maximum |error| over the window, seed " + str(j["seed"]) +
                 " (median [5 %, 95 %] over the seeds):",
                 f"{'controller':<21}{'x [m]':>21}{'y [m]':>21}{'z [m]':>21}{'psi [rad]':>21}"]
        for name, c in j["controllers"].items():
            cells = []
            for ax in ("x", "y", "z", "psi"):
                v = c["max_abs_error"][ax] if c["status"] == "finished" else float("nan")
                sp = c.get("spread", {}).get("max_abs_error", {}).get(ax)
                cells.append(f"{_g(v)}" + (f" [{_g(sp['p5'], 2)},{_g(sp['p95'], 2)}]"
                                          if sp else ""))
            lines.append(f"{name:<21}" + "".join(f"{x:>21}" for x in cells))
            if c["status"] != "finished":
                lines.append(f"{'':<21}seed {j['seed']}: {c['reason']}")
            if "diverged_runs" in c and c["diverged_runs"]:
                lines.append(f"{'':<21}{c['diverged_runs']}/{c['runs']} seeds diverged")
        if n == 1:
            lines += ["", "paper, Table 4:"]
            for name, e in PAPER[1]["table4_max_abs_error"].items():
                lines.append(f"{name:<21}" + "".join(f"{_g(e[a]):>21}" for a in
                                                     ("x", "y", "z", "psi")))
        lines += ["", f"{'controller':<21}{'max swing a/b [rad]':>22}{'thrust rms/peak [N]':>22}"
                      f"{'torque rms/peak [Nm]':>22}"]
        for name, c in j["controllers"].items():
            s, e = c["max_swing_rad"], c["effort"]
            lines.append(f"{name:<21}{_g(s['alpha'], 3) + '/' + _g(s['beta'], 3):>22}"
                         f"{_g(e['thrust_rms_N'], 3) + '/' + _g(e['thrust_peak_N'], 3):>22}"
                         f"{_g(e['torque_rms_Nm'], 3) + '/' + _g(e['torque_peak_Nm'], 3):>22}")
            if "mass_estimate_error" in c:
                me = c["mass_estimate_error"]
                lines.append(f"{'':<21}mass estimate error: final {_g(me['final'])} kg, max "
                             f"after {me['after_s']:g} s {_g(me['max_after_switch'])} kg")
        cl = []
        for c in j["claims"]:
            body = next((b for b in scen[n]["body_claims"] if b["claim"] == c["claim"]), None)
            cl += textwrap.wrap(f"[{_verdict_mark(c['holds'])}] {c['claim']} (body thrust "
                                f"model: {_verdict_mark(body['holds']) if body else 'n/a'})", 110)
            cl += textwrap.wrap("evidence: " + c["evidence"], 110, initial_indent="    ",
                                subsequent_indent="    ")
        doc.text(title, [("mono", lines), ("h", "Verdicts on the paper's claims"), ("mono", cl)],
                 section=title)
        for stem, make in figure_functions(run).items():
            doc.figure(make(), f"{title}: {stem.split('_', 1)[1].replace('_', ' ')} "
                       f"(paper-equivalent figure), seed {run.seeds[0]}.")

    # ---------------------------------------------------------------- theorem 1
    from .lyapunov import report_lines as theorem_lines

    doc.text("Theorem 1", [
        ("p", "Theorem 1 in two readings: as printed, and corrected (the observer-error "
              "equation carries k3, the mass law needs the regressor W + l a, the mass term of "
              "a the factor gamma1 (m_Q + m_L), M at the lightest payload, m_L^2 at the "
              "heaviest). Assumption 4 is checked from the wind model: with the Dryden "
              "filters it fails, so the theorem is not applicable to that wind whatever the "
              "figures. The LMI and the dt-free bounds are shown beside the simulated values "
              "they bound."),
        ("mono", theorem_lines(th))], section="Theorem 1")
    doc.figure(fig_theorem(th), "e(t) of Theorem 1 (with the squared mass-error term) along "
               "Scenario 3, designed controller, against 2b/a.")

    # ---------------------------------------------------------------- tuning
    from .tuning import report_lines as tuning_lines

    lines = [f"solver {tu['solver']}: status {tu['status']}; DQCP bisection check "
             f"{_g(tu['dqcp_check']['bound'], 8)} (relative gap "
             f"{_g(tu['dqcp_check']['relative_gap'], 2)}); min constraint slack "
             f"{_g(tu['min_constraint_slack'], 3)}"] + tuning_lines(tu)
    sp, st = tu["simulation"]["paper"], tu["simulation"]["tuned"]
    lines += ["", f"{'':<26}{'paper gains':>18}{'tuned gains':>18}",
              f"{'2b/a':<26}{_g(tu['bound_paper']):>18}{_g(tu['bound_tuned']):>18}",
              f"{'L1 peak bound':<26}{_g(tu.get('l1_bound_paper')):>18}"
              f"{_g(tu.get('l1_bound_tuned')):>18}",
              f"{'LMI bound (cross-check)':<26}{_g(tu['lmi_bound_paper']):>18}"
              f"{_g(tu['lmi_bound_tuned']):>18}",
              f"{'simulated peak e':<26}{_g(tu['simulated_peak_error_paper']):>18}"
              f"{_g(tu['simulated_peak_error_tuned']):>18}"]
    for ax in ("x", "y", "z"):
        lines.append(f"{'max |e_' + ax + '| [m]':<26}{_g((sp['max_abs_error'] or {}).get(ax)):>18}"
                     f"{_g((st['max_abs_error'] or {}).get(ax)):>18}")
    for key, lab in (("thrust_rms_N", "thrust rms [N]"), ("thrust_peak_N", "thrust peak [N]"),
                     ("torque_rms_Nm", "torque rms [Nm]"), ("torque_peak_Nm",
                                                            "torque peak [Nm]")):
        lines.append(f"{lab:<26}{_g((sp['effort'] or {}).get(key)):>18}"
                     f"{_g((st['effort'] or {}).get(key)):>18}")
    sw_p, sw_t = (max(x["max_swing_rad"].values()) if x["max_swing_rad"] else None
                  for x in (sp, st))
    lines.append(f"{'max swing [rad]':<26}{_g(sw_p):>18}{_g(sw_t):>18}")
    lines.append(f"{'run status':<26}{sp['status']:>18}{st['status']:>18}")
    hv = tu["hover_linear_max_real_pole"]
    lines.append(f"{'hover max Re(pole) [1/s]':<26}{_g(hv['paper']):>18}{_g(hv['tuned']):>18}")
    doc.text("Gain tuning", [
        ("p", "cvxpy search of (c1, k1, c2, k2, k3, k4, gamma) minimising 2b/a under Theorem 1's "
              "conditions and practical limits (position gains <= 2, attitude <= 10, observers <= "
              "40 rad/s, gamma <= 5, roll/pitch loops at least twice as fast as the horizontal "
              "ones), solved exactly as a linear-fractional program. The LMI bound certifies an "
              "invariant ellipsoid of each axis's error dynamics with the run's input bounds."),
        ("mono", lines)], section="Gain tuning")
    doc.figure(fig_bounds(tu), "Bounds on e from Theorem 1 and from the LMIs, and the simulated "
               "peak of e over the window, for the paper's and the tuned gains.")

    # ---------------------------------------------------------------- loops
    from .loops import margin_table

    pt = lp["points"][0]
    sw = lp["swing_mode"]
    lines = [f"closed loop at hover stable: {lp['stable']} (max Re(pole) = "
             f"{_g(pt['max_real_pole'])} 1/s); equilibrium m_hat = {_g(pt['equilibrium']['m_hat'])}"
             f" kg, d_hat_z = {_g(pt['equilibrium']['d_hat_z'])} m/s^2",
             f"swing mode: open loop {_g(sw['open_loop_rad_s'])} rad/s (undamped); closed loop "
             f"{_g(sw['closed_loop_rad_s'])} rad/s, damping ratio "
             f"{_g(sw['closed_loop_damping'])} (identified by participation factors)",
             f"thrust model: {lp.get('thrust_model', 'commanded')}; "
             f"{lp.get('linearisation', '')}", ""] + margin_table(lp)
    dc = lp["wind_to_error"]["dc_gain_m_per_N"]
    lines += ["", "static wind-force to position-error gain [m/N]: with observer " +
              ", ".join(f"{k} {_g(v, 3)}" for k, v in dc["with_observer"].items()) +
              "; without " + ", ".join(f"{k} {_g(v, 3)}" for k, v in
                                       dc["without_observer"].items())]
    ov = lp["observer_vs_loop"]
    lines.append(f"observer bandwidths k3 = {ov['observer_bandwidth_xi_rad_s']}, k4 = "
                 f"{ov['observer_bandwidth_eta_rad_s']} rad/s against position-loop "
                 f"{[round(v, 2) for v in ov['position_loop_wn_rad_s']]} and attitude-loop "
                 f"{[round(v, 2) for v in ov['attitude_loop_wn_rad_s']]} rad/s")
    notes = sorted({m["note"] for m in lp["margins"].values() if m["note"]})
    doc.text("Loop analysis", [
        ("p", "The plant, the controller (observers, mass law, command filter) and the closed "
              "loop as python-control NonlinearIOSystems built on the toolkit's own kernels, "
              "linearised at hover with the load straight down and the adaptive and observer "
              "states at their fixed point. Loops are broken one actuator channel at a time "
              "with the others closed; GM below 0 dB is a downward gain margin."),
        ("mono", lines)] + [("p", "Note: " + n) for n in notes], section="Loop analysis")
    doc.figure(fig_loops(lp), "Open- and closed-loop poles at hover (swing mode boxed) and the "
               "transfer from wind force to position error with and without the observer.")
    doc.figure(fig_sensitivity(Pl, Kl), "Loop transfer, sensitivity and complementary "
               "sensitivity with the loop broken at each actuator channel.")
