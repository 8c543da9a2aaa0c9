"""The reproduction study (:func:`analysis.study.reproduce.reproduce`) as text lines: the
terminal output of ``quadload reproduce`` and the lists of the report's Reproduction chapter."""

from __future__ import annotations

from analysis.study.claims import AXES, VERDICT_RULE

__all__ = ["text_lines", "table_lines", "claim_lines", "cause_lines", "factorial_lines",
           "tuning_lines", "sensitivity_lines", "rule_text", "why_lines", "reading_verdicts"]


def table_lines(data) -> list:
    """Table 4 side by side: the paper, then each reading (medians over the seeds).

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        A :func:`analysis.study.reproduce.reproduce` record.

    Returns
    -------
    list of str
    """
    names = list(data["readings"])
    lines = [f"{'controller':<11}{'axis':<5}{'paper':>9}" + "".join(f"{n[:22]:>24}"
                                                                   for n in names)]
    for ctrl, prow in data["paper"]["table4"].items():
        for ax in AXES:
            cells = []
            for n in names:
                row = data["readings"][n]["table4"].get(ctrl)
                if row is None:
                    cells.append("n/a")
                    continue
                band = row["band_5_95"][ax]
                cells.append(_cell(row[ax], row) + (f" [{band[0]:.2g},{band[1]:.2g}]"
                                               if band and row["runs"] > 1 else ""))
            lines.append(f"{ctrl:<11}{ax:<5}{prow[ax]:>9.4g}" + "".join(f"{c:>24}"
                                                                       for c in cells))
    for n in names:
        for ctrl, row in data["readings"][n]["table4"].items():
            if row["diverged_runs"]:
                lines.append(f"{n}: {ctrl} {row['diverged_runs']}/{row['runs']} seeds "
                             f"diverged, first {row['diverged_at'][0]}")
    return lines


def claim_lines(data) -> list:
    """Each claim's verdict under each reading: the verdict, its seeds, holds fraction with its
    interval, undecided seeds and the flags.

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        A :func:`analysis.study.reproduce.reproduce` record.

    Returns
    -------
    list of str
    """
    lines = []
    names = list(data["readings"])
    for i, pc in enumerate(data["paper"]["claims"]):
        lines.append(f"[{pc['id']}] {pc['claim']}")
        for n in names:
            c = data["readings"][n]["claims"][i]
            hf = "n/a" if c["holds_fraction"] is None else f"{c['holds_fraction']:.2f}"
            ci = c.get("holds_fraction_ci")
            ci_t = f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else ""
            flag = ", SEED-DEPENDENT" if c["seed_dependent"] else ""
            und = f", {c['undecided']} undecided" if c.get("undecided") else ""
            lines.append(f"    {n:<20} {_mark(c['holds']):<20} seeds {c['seeds']}, holds on "
                         f"{hf}{ci_t} of the {c.get('decided', c['seeds'])} decided{und}{flag}")
    return lines


def cause_lines(c: dict) -> list:
    """The causes of one claim from its factorial control: each factor's effect alone on the
    per-seed outcome, the interactions whose interval excludes 0.

    Parameters
    ----------
    c : dict
        A claim of the study (with ``causes``).

    Returns
    -------
    list of str
    """
    if "causes" not in c:
        return []
    n = c.get("causes_seeds")
    out = []
    for z in c["causes"]:
        other = [lv for lv in z["levels"] if lv != z["main_level"]][0]
        ci = z["ci"]
        verdict = "A CAUSE" if z["is_cause"] else "not a cause"
        out.append(f"{z['factor']} ({z['main_level']} -> {other}) alone changes {c['cause_target']}"
                   f" (1 holds, 0 not) by {_num(z['effect_alone'], '+.2f')}"
                   + (f" [{ci[0]:+.2f}, {ci[1]:+.2f}]" if ci else "")
                   + f" over {z['pairs']} of {n} seeds: {verdict}" + _elsewhere(z))
    for it in c.get("interactions", []):
        ci = it["ci"]
        if ci is not None and (ci[0] > 0 or ci[1] < 0):
            out.append(f"interaction {' x '.join(it['factors'])}: {it['effect']:+.2f} "
                       f"[{ci[0]:+.2f}, {ci[1]:+.2f}] over {it['pairs']} seeds")
    return out


def factorial_lines(reading) -> list:
    """Every factorial control cell's divergences, per scenario (none hidden).

    Parameters
    ----------
    reading : ReadingRecord or Mapping
        One reading of :func:`reproduce`.

    Returns
    -------
    list of str
    """
    lines = []
    for n, fac in reading.get("factorial", {}).items():
        for cell in fac["cells"]:
            if cell["divergences"]:
                lines.append(f"S{n} control ({cell['label']}, {cell['seeds']} seed"
                             + ("s" if cell["seeds"] != 1 else "")
                             + (", deterministic" if cell["deterministic"] else "") + "): "
                             + "; ".join(f"{k} {v['diverged']}/{v['of']} diverged, first "
                                         f"{v['first']}" for k, v in cell["divergences"].items()))
    return lines


def tuning_lines(reading) -> list:
    """The tuned baselines' gains and the claims against them, as configured and as tuned.

    Parameters
    ----------
    reading : ReadingRecord or Mapping
        One reading of :func:`reproduce`.

    Returns
    -------
    list of str
    """
    vt = reading.get("vs_tuned_baselines")
    if not vt:
        return []
    pr = vt["procedure"]
    lines = [f"tuning: {pr['budget']} candidates per baseline on {pr['training_seeds']} "
             f"training seeds (held out from the evaluation); objective: {pr['objective']}"]
    for k, g in vt["gains"].items():
        lines.append(f"  {k} (S{g['scenario']}): configured {g['configured']} objective "
                     f"{_num(g['objective_configured'], '.3g')} m -> tuned {g['tuned']} "
                     f"objective {_num(g['objective_tuned'], '.3g')} m")
    for row in vt["claims"]:
        lines.append(f"  [{row['id']}] vs {', '.join(row['baselines'])}: as configured "
                     f"{row['as_configured']['headline']}; as tuned {row['as_tuned']['headline']}"
                     + (" -> FLIPS" if row["flips"] else ""))
    return lines


def sensitivity_lines(data) -> list:
    """The sensitivity table: each claim's verdict under each open choice (``!``: flipped),
    then the Table 4 medians under each choice.

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        :func:`reproduce`.

    Returns
    -------
    list of str
    """
    sens = data.get("sensitivity")
    if not sens:
        return []
    base = {c["id"]: c for c in data["readings"][sens["base"]]["claims"]}
    ch = sens["choices"]
    lines = [f"Sensitivity (base reading {sens['base']}; each choice toggled alone; "
             f"! = verdict flips):",
             f"{'claim':<20}{'base':>15}" + "".join(f"{c[:17]:>19}" for c in ch)]
    for cid, c in base.items():
        cells = []
        for choice in ch:
            v = sens["verdicts"][choice].get(cid)
            cells.append("n/a" if v is None else
                         ("!" if cid in sens["flips"][choice] else "") + v["holds"].upper())
        lines.append(f"{cid:<20}{c['holds'].upper():>15}" + "".join(f"{x:>19}" for x in cells))
    base_t4 = data["readings"][sens["base"]]["table4"]
    for ctrl in base_t4:
        for ax in AXES:
            cells = [_num((sens.get("table4", {}).get(choice, {}).get(ctrl) or {}).get(ax),
                          ".4g") for choice in ch]
            lines.append(f"{'T4 ' + ctrl + ' ' + ax:<20}{_num(base_t4[ctrl][ax], '.4g'):>15}"
                         + "".join(f"{x:>19}" for x in cells))
    return lines


def text_lines(data) -> list:
    """The whole study as text lines (terminal and report).

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        The study's record.

    Returns
    -------
    list of str
    """
    lines = ["Table 4 (max |error| over 10-40 s, medians [5 %, 95 %] over "
             f"{data['settings']['runs']} seeds from {data['settings']['seed']}):"]
    rule = data["settings"].get("verdict_rule", VERDICT_RULE)
    lines += table_lines(data) + ["", f"Verdicts ({rule_text(rule)}):"] + claim_lines(data)
    lines += [""] + sensitivity_lines(data) + [""]
    for n, r in data["readings"].items():
        lines.append(f"Why it differs, reading {n}:")
        lines += ["  " + ln for ln in why_lines(r)]
        lines += ["  " + ln for ln in tuning_lines(r) + factorial_lines(r)] + [""]
    return lines


def rule_text(rule: dict) -> str:
    """The declared verdict rule in one sentence.

    Parameters
    ----------
    rule : dict
        :data:`analysis.study.claims.VERDICT_RULE`.

    Returns
    -------
    str
    """
    return (f"per seed a claim holds when every part is won; a diverged subject loses; a "
            f"diverged comparator with a finished subject leaves the seed undecided; HOLDS when "
            f"it holds on >= {rule['holds']:.0%} of the decided seeds, DOES NOT HOLD at <= "
            f"{rule['does_not_hold']:.0%}, PARTLY between; interval: {rule['interval']} "
            f"{rule['level']:.0%}; 'markedly': the subject's metric below {rule['markedly']:g} "
            f"x the comparator's on the seed")


def why_lines(reading) -> list:
    """Why one reading's Table 4 rows and verdicts differ from the paper's: a line per row,
    then per claim its verdict with the evidence, the correction and the reason (terminal and
    report).

    Parameters
    ----------
    reading : ReadingRecord or Mapping
        One reading of a :func:`analysis.study.reproduce.reproduce` record.

    Returns
    -------
    list of str
    """
    lines = [f"Table 4 {w}" for w in reading["why"]["table4"].values()]
    for c in reading["claims"]:
        lines.append(f"[{c['id']}] {_mark(c['holds'])}: {c['evidence']}")
        if c.get("correction"):
            lines.append(f"[{c['id']}] correction: {c['correction']}")
        if c["why"]:
            lines.append(f"[{c['id']}] why it differs: {c['why']}")
        lines += [f"[{c['id']}] cause? {ln}" for ln in cause_lines(c)]
    return lines




# ----------------------------------------------------------------------------- rendering
def _cell(v, row) -> str:
    if v is not None:
        return f"{v:.4g}"
    at = row["diverged_at"][0] if row["diverged_at"] else "diverged"
    return at.split(" (")[0]  # "diverged at 19.47 s"; the cause is listed under the table


def _mark(h) -> str:
    return h.upper()


def _num(v, fmt=".2f"):
    return "n/a" if v is None else format(v, fmt)


def _elsewhere(z) -> str:
    """Where toggling the factor does change the outcome, though not from the main run."""
    hits = [e for e in z.get("effect_elsewhere", []) if e["ci"] is not None
            and (e["ci"][0] > 0 or e["ci"][1] < 0)]
    if not hits:
        return ""
    return "; it does with " + "; with ".join(
        ", ".join(f"{k} {v}" for k, v in e["others"].items())
        + f": {e['effect']:+.2f} [{e['ci'][0]:+.2f}, {e['ci'][1]:+.2f}] over {e['pairs']} seeds"
        for e in hits)


def reading_verdicts(data, claim_id: str) -> str:
    """"project HOLDS (1.00), printed ..." for one claim: its verdict and holds fraction under
    each reading.

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        The study's record.
    claim_id : str

    Returns
    -------
    str
    """
    cells = []
    for n, r in data["readings"].items():
        c = next((c for c in r["claims"] if c["id"] == claim_id), None)
        if c is None:
            cells.append(f"{n} n/a")
            continue
        hf = "n/a" if c["holds_fraction"] is None else f"{c['holds_fraction']:.2f}"
        cells.append(f"{n} {_mark(c['holds'])} ({hf} of {c['seeds']} seeds)")
    return ", ".join(cells)
