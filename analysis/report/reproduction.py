"""The report's Reproduction chapter and the per-reading verdict cells of the summary, from the
data of :func:`analysis.study.reproduce.reproduce`.

Every verdict cell is the claim function's own verdict (``claim["holds"]``, upper case) followed
by the seeds it holds on, of those that decided it: ``"PARTLY 3/5 *"`` (``*``: the per-seed
verdicts differ); a test reads the cells back against the
claims.

Example
-------
>>> c = {"holds": "partly", "seeds": 5, "per_seed_verdicts": ["holds"] * 3 + ["partly"] * 2}
>>> seeds_text(c)
'3/5'
"""

from __future__ import annotations

from analysis.report import histories
from analysis.report.blocks import cell, chapter, figure, heading, m, paragraph, table, verdict_cell
from analysis.report.evidence import (
    causes_blocks,
    ctl_name,
    evidence_blocks,
    factorial_blocks,
    labels_by_id,
    plain,
    table4_gap_blocks,
    tuning_blocks,
)
from analysis.report.study_text import rule_text
from analysis.study.claims import AXES

__all__ = ["chapter_reproduction", "reading_cell", "seeds_text"]

AXIS_UNIT = {"x": "m", "y": "m", "z": "m", "psi": "rad"}
AXIS_MATH = {"x": "e_x", "y": "e_y", "z": "e_z", "psi": "e_psi"}


def seeds_text(c: dict) -> str:
    """"k/d": the seeds on which the claim holds out of those that decided it.

    Parameters
    ----------
    c : dict
        The claim's record.

    Returns
    -------
    str
    """
    per = c.get("per_seed_verdicts")
    if per is None:
        hf = c.get("holds_fraction")
        return f"median of {c['seeds']}" if hf is None else f"{hf:.2f} of {c['seeds']} seeds"
    dec = [v for v in per if v is not None]
    k = sum(v == "holds" for v in dec)
    txt = f"{k}/{len(dec)}"
    if len(dec) < c["seeds"]:
        txt += f" ({c['seeds'] - len(dec)} undecided)"
    return txt


def reading_cell(c: dict | None):
    """A verdict of one claim under one reading: the claim function's verdict and its seeds.

    Parameters
    ----------
    c : dict or None
        The claim's record under the reading (None: not evaluated).

    Returns
    -------
    str or dict
        The cell.
    """
    if c is None:
        return cell("not evaluated", "weak")
    v = verdict_cell(c["holds"])
    flag = " *" if c.get("seed_dependent") else ""
    return cell(f"{v['text']} {seeds_text(c)}{flag}", v.get("mark"))


def _t4_cell(row, ax):
    if row is None:
        return "not run"
    v = row[ax]
    if v is None:
        at = row["diverged_at"][0] if row["diverged_at"] else "diverged"
        return cell(at.split(" (")[0], "diverged")
    band = row["band_5_95"][ax]
    txt = f"{v:.4g}"
    if band and row["runs"] > 1:
        txt += f" [{band[0]:.2g}, {band[1]:.2g}]"
    if row["diverged_runs"]:
        return cell(txt + f", {row['diverged_runs']}/{row['runs']} diverged", "partly")
    return txt


def _ci(c) -> str:
    ci = c.get("holds_fraction_ci")
    return "n/a" if not ci else f"[{ci[0]:.2f}, {ci[1]:.2f}]"


def _sens_table(data):
    sens = data.get("sensitivity")
    if not sens:
        return []
    base = data["readings"][sens["base"]]["claims"]
    labels = labels_by_id(base)
    rows = []
    for c in base:
        row = [labels[c["id"]], reading_cell(c)]
        for ch in sens["choices"]:
            v = sens["verdicts"][ch].get(c["id"])
            if v is None:
                row.append(cell("not evaluated", "weak"))
                continue
            flip = c["id"] in sens["flips"][ch]
            vc = verdict_cell(v["holds"])
            row.append(cell(("FLIPS: " if flip else "") + vc["text"], vc.get("mark")))
        rows.append(row)
    t4 = data["readings"][sens["base"]]["table4"].get("designed")
    for ax in AXES if t4 else ():
        row = [f"Table 4 designed {ax} ({AXIS_UNIT[ax]})", _num(t4[ax])]
        for ch in sens["choices"]:
            row.append(_num(sens.get("table4", {}).get(ch, {}).get("designed", {}).get(ax)))
        rows.append(row)
    return [table(["Claim", f"Base ({sens['base']})"] + list(sens["choices"]), rows,
                  "Sensitivity: each verdict with one open choice toggled alone from the base "
                  f"reading, on the same {data['settings']['runs']} seeds; FLIPS: the verdict "
                  "differs from the base; last rows: the designed controller's Table 4 medians "
                  "under each choice.", align="l" * (2 + len(sens["choices"])), size=6.5)]


def _preview(st) -> str:
    """What a reduced study (the quick preview) left out, or nothing for the full one."""
    tuned = st.get("tuned_readings")
    untuned = [n for n in st.get("readings", []) if tuned is not None and n not in tuned]
    if not untuned and st.get("t_final_s") is None:
        return ""
    parts = []
    if st.get("t_final_s") is not None:
        parts.append(f"horizon {st['t_final_s']:g} s (window clipped to it)")
    if untuned:
        parts.append("baselines tuned under reading " + ", ".join(tuned or ["none"])
                     + " only (not under " + ", ".join(untuned) + ")")
    return (" PREVIEW, not the study: " + "; ".join(parts) + ". Run quadload reproduce for the "
            "full study.")


def _num(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"


def chapter_reproduction(r):
    """Table 4 side by side (paper and each reading), verdicts per reading with their seeds,
    and the 'why it differs' lines that cite the control runs.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    data = r.get("reproduction")
    if not data:
        return chapter("Reproduction", paragraph("The reproduction study was not run."))
    names = list(data["readings"])
    st = data["settings"]
    labels = labels_by_id(data["paper"]["claims"])
    heads = [n.replace("+", "+ ") for n in names]  # a header may break after the "+"
    rd_rows = [[n, plain(rd["description"])] for n, rd in data["readings"].items()]
    t4 = []
    for ctrl, prow in data["paper"]["table4"].items():
        for ax in AXES:
            row = ([cell(ctl_name(ctrl), rowspan=len(AXES))] if ax == AXES[0] else []) + \
                [m(AXIS_MATH[ax]), AXIS_UNIT[ax], f"{prow[ax]:.4g}"]
            row += [_t4_cell(data["readings"][n]["table4"].get(ctrl), ax) for n in names]
            t4.append(row)
    vrows = []
    for pc in data["paper"]["claims"]:
        vrows.append([labels[pc["id"]], pc["claim"]] + [reading_cell(
            next((c for c in data["readings"][n]["claims"] if c["id"] == pc["id"]), None))
            for n in names])
    blocks = [
        paragraph("Table 4 and the paper's claims under each reading of the paper's open "
                  "choices (the readings shipped with the toolkit). Every windy number rests "
                  f"on the same {st['runs']} seeds from {st['seed']}, main and control runs "
                  "alike (a windless run is deterministic and runs once). The verdict rule: "
                  + rule_text(st.get("verdict_rule") or {}) + ". Causes come only from a "
                  "factorial control (each candidate factor toggled alone and in pairs on the "
                  "same seeds; a factor is a cause when toggling it alone changes the per-seed "
                  "outcome, its bootstrap interval excluding 0). Baselines whose gains the paper "
                  "does not give are also reported as tuned by one procedure with one budget. "
                  "The report's configuration does not apply to this study." + _preview(st)),
        table(["Reading", "Description"], rd_rows, "The readings compared.",
              widths=["auto", "1fr"], align="ll", size=8),
        table(["Controller", "Axis", "Unit", "Paper"] + heads, t4,
              "Table 4 side by side: maximum |error| over the window, median [5 %, 95 %] over "
              "the seeds under each reading; a diverged median is 'diverged at t', and the "
              "count of diverged seeds follows the numbers.",
              align="llcr" + "r" * len(names), size=7.5),
        table(["Claim", "Statement"] + heads, vrows,
              "Verdicts under each reading, as returned by the claim functions; k/d: the claim "
              "holds on k of the d seeds that decided it (undecided seeds counted); *: the "
              "per-seed verdicts differ (seed-dependent).",
              widths=["auto", "1fr"] + ["2.2cm"] * len(names), align="ll" + "l" * len(names),
              size=7),
    ]
    blocks.append(figure(lambda: histories.fig_readings(data), "Table 4 under each reading "
                         "divided by the paper's value, per controller and axis (log scale): a "
                         "dot inside the grey band is within 0.5-2x of the paper.", "readings"))
    blocks += _sens_table(data)
    first = names[0]
    rd0 = data["readings"][first]
    blocks += [heading(f"Evidence under reading {first}"),
               *evidence_blocks(rd0["claims"], reading_cell,
                                f"The parts of each claim under reading {first}.", labels)]
    notes = [[labels.get(cid, cid), plain(w)] for cid, w in rd0["why"].get("claims", {}).items()
             if w]
    if notes:
        blocks += [table(["Claim", "What the control runs show"], notes,
                         f"Control runs beside the claims (reading {first}): each toggles one "
                         "factor on the same seeds.", widths=["auto", "1fr"], align="ll",
                         size=7.5)]
    for n, rd in data["readings"].items():
        blocks += [heading(f"Why reading {n} differs from the paper"),
                   *table4_gap_blocks(rd, data["paper"]["table4"], n, AXES, AXIS_UNIT),
                   *causes_blocks(rd["claims"], labels, n),
                   *tuning_blocks(rd.get("vs_tuned_baselines"), labels, n),
                   *factorial_blocks(rd, n)]
    return chapter("Reproduction", *blocks)
