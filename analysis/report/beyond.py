"""The chapter "Beyond the paper": the swing-damping controller's design, certificate and
comparison (:mod:`analysis.design.swing`, :mod:`analysis.report.swing`), then the paper's
Scenarios 1-3 and claims on the plant levels beyond the paper's model and a toss that slackens
the cable (:mod:`analysis.study.levels`), all from the ``swing`` stage."""

from __future__ import annotations

from analysis.report import blocks as b
from analysis.report.evidence import ctl_name
from analysis.report.swing import chapter_blocks, report_data
from analysis.study.levels import levels_record, toss_record

__all__ = ["chapter_beyond", "stage_swing", "level_blocks"]

#: Draws per controller of the swing chapter's Monte Carlo: the README's 256 (enough for the
#: p99 it prints), 4 in the quick preview (which prints only the percentiles 4 draws support).
MC_DRAWS = {False: 256, True: 4}
#: Seeds and horizon of the levels' record (quick preview: fewer seeds, the quick horizon).
LEVEL_SEEDS = {False: 3, True: 2}
_LEVEL_WORDS = {"paper": "paper (Eq. 5-6, commanded thrust)",
                "rigid": "rigid (rigid body, thrust along body z)",
                "rotors": "rotors (rigid + 4 rotors, motor lag, limits)"}


def stage_swing(seed: int, quick: bool) -> dict:
    """The chapter's data: the stored design and certificate, the Scenario 1-3 comparison and
    a Monte Carlo of :data:`MC_DRAWS` draws per controller at the settings of the README's
    figure (Scenario 3's 40 s and window, seed ``seed``; the quick preview: 4 draws on a 20-s
    horizon) (:func:`analysis.report.swing.report_data`); under ``levels`` Scenarios 1-3 on the
    paper, rigid and rotors levels (3 wind seeds, the paper's 40 s; quick: 2 seeds, 15 s;
    :func:`analysis.study.levels.levels_record`) and under ``toss`` the toss
    (:func:`analysis.study.levels.toss_record`).

    Parameters
    ----------
    seed : int
        Base seed.
    quick : bool
        The quick preview.

    Returns
    -------
    dict
    """

    data = report_data(seed=seed, runs=MC_DRAWS[bool(quick)], quick=quick)
    data["levels"] = levels_record(seed=seed, runs=LEVEL_SEEDS[bool(quick)],
                                   t_final=15.0 if quick else None)
    data["toss"] = toss_record()
    return data


def chapter_beyond(r):
    """Design, certificate and comparison of the swing-damping controller; the plant levels;
    the toss.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """

    ch = chapter_blocks(r["swing"])
    if "levels" in r["swing"]:
        ch["blocks"] += level_blocks(r["swing"]["levels"], r["swing"]["toss"])
    return ch


def _error_cells(cell) -> list:
    first = cell["first_seed"]
    if first["max_abs_error"] is None:
        return [b.diverged_cell(first["t_end_s"]), b.cell("-"), b.cell("-"), b.cell("-")]
    return [b.fmt(first["max_abs_error"][ax]) for ax in ("x", "y", "z", "psi")]


def _span(seeds) -> str:
    """Consecutive seeds as a reader writes them: 1-3 (one seed: 1)."""
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else f"{seeds[0]}"


def _table4(number: int, entry: dict, levels, seeds) -> dict:
    rows = []
    for name in entry["controllers"]:
        for k, level in enumerate(levels):
            c = entry["table"][level][name]
            head = [b.cell(ctl_name(name), rowspan=len(levels))] if k == 0 else []
            rows.append(head + [level] + _error_cells(c) + [f"{c['finished']}/{c['runs']}"])
    span = _span(seeds)
    who = ("of the one (windless, deterministic) run, on each plant level; 'finished': whether "
           "it did not diverge" if entry.get("windless") else
           f"of the first wind seed ({seeds[0]}), as the paper's Table 4 gives one run, on each "
           f"plant level; 'finished' counts the seeds {span} that did not diverge")
    return b.table(["controller", "level", "x", "y", "z", "psi", "finished"], rows,
                   f"Scenario {number}: maximum |error| over the window "
                   f"{entry['window_s'][0]:g}-{entry['window_s'][1]:g} s {who}.",
                   units=["", "", "m", "m", "m", "rad", ""], align="llrrrrr")


def _claims_table(rec: dict) -> dict:
    levels = rec["levels"]
    rows = []
    for number, entry in rec["scenarios"].items():
        base = entry["claims"][levels[0]]
        by_id = {lv: {c["id"]: c for c in entry["claims"][lv]} for lv in levels}
        for c in base:
            row = [f"S{number}: {c['claim']}"]
            for level in levels:
                v = by_id[level][c["id"]]
                row.append(b.verdict_cell(v["holds"]))
                row.append(f"{v['holds_count']}/{v['decided']}" if v.get("decided") else "-")
            rows.append(row)
    header = ["claim"]
    for level in levels:
        header += [level, "k/d"]
    return b.table(header, rows,
                   "The paper's claims on each plant level, by the verdict rule of the "
                   "scenario chapters (one rule over the seeds; a diverged subject loses); "
                   "'k/d': the claim held on k of the d seeds that decided it (as in the "
                   "summary; a seed where a comparator diverged and the subject finished decides "
                   "nothing).",
                   widths=["3fr"] + ["auto"] * (2 * len(levels)), size=7.5)


def _toss_figure(toss: dict):
    def make():
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        t = np.asarray(toss["t"])
        slack = np.asarray(toss["taut"]) < 0.5
        fig, axs = plt.subplots(2, 1, figsize=(7, 4.2), sharex=True, constrained_layout=True)
        axs[0].plot(t, toss["tension"], lw=1.0)
        axs[0].set_ylabel("tension [N]")
        axs[1].plot(t, toss["distance"], lw=1.0, label="quadrotor-payload distance")
        axs[1].axhline(toss["l"], ls="--", lw=0.8, color="k", label="cable length l")
        axs[1].set_ylabel("distance [m]")
        axs[1].set_xlabel("t [s]")
        for ax in axs:
            ax.fill_between(t, 0, 1, where=slack, color="0.85", transform=ax.get_xaxis_transform(),
                            label="slack" if ax is axs[1] else None)
        axs[1].legend(fontsize=7, loc="lower right")
        return fig

    v = toss["v_rel"]
    return b.figure(make, f"A toss on the {toss['level']} level with the taut/slack cable: the "
                          f"designed controller holds hover at z = 2 m (no wind) while the "
                          f"payload leaves the hanging point at ({v[0]:g}, {v[1]:g}, {v[2]:g}) "
                          f"m/s relative to the quadrotor. Grey: the cable slack (payload "
                          f"ballistic, tension 0); it re-tautens at t = "
                          f"{', '.join(f'{x:.3f}' for x in toss['transitions'])} s with an "
                          f"inelastic jerk (an impulse, not drawn: the tension shown is the "
                          f"taut cable's force after it).", stem="beyond_toss")


def level_blocks(rec: dict, toss: dict) -> list:
    """The levels' part of the chapter: Table 4 per scenario on each level, the claims beside
    each other, the toss figure.

    Parameters
    ----------
    rec : dict
        :func:`analysis.study.levels.levels_record`.
    toss : dict
        :func:`analysis.study.levels.toss_record`.

    Returns
    -------
    list of dict
        Blocks (:mod:`analysis.report.blocks`).
    """
    levels = rec["levels"]
    out = [b.heading("Plant levels beyond the paper's model"),
           b.paragraph(
               "Every number above and in the scenario chapters is for the paper's plant. Here "
               "the same scenarios (controllers, payload schedules, Dryden wind) run on each "
               "plant level: " + "; ".join(_LEVEL_WORDS.get(lv, lv) for lv in levels) +
               f". Wind seeds {_span(rec['seeds'])} (the same draws on every "
               "level; the windless Scenario 2 runs once), horizon "
               f"{rec['t_final_s']:g} s, continuous control on the true state, rigid cable. "
               "The controllers are the paper's, unchanged: on the rigid-body levels they see "
               "their commanded inertial thrust U applied as |U| along the body z axis.")]
    for number, entry in rec["scenarios"].items():
        out.append(_table4(number, entry, levels, rec["seeds"]))
    out += [b.heading("The paper's claims on the rigid and rotor levels"), _claims_table(rec),
            b.heading("A toss: the cable goes slack"),
            b.paragraph(
                "With the taut/slack cable the payload is a free point mass while the cable is "
                "slack and the rigid cable's model while it is taut; a transition is located "
                "within the integration step and re-tautening is an inelastic jerk along the "
                "cable that conserves the momentum. Run status: " + toss["status"] +
                f"; smallest logged tension {toss['min_tension']:.3g} N (never negative)."),
            _toss_figure(toss)]
    return out
