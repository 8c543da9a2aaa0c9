"""Evidence and causes of the paper's claims as tables, from the claim records of
:func:`analysis.study.claims.check_claims` and :func:`analysis.study.reproduce.reproduce`.

A claim is named by the paper's figure or table it cites ("Fig. 9"), never by its internal id.
Each table is followed by one sentence saying how to read it.

Example
-------
>>> claim_label({"claim": "SMC fails to follow the trajectory (Fig. 9)"})
'Fig. 9'
"""

from __future__ import annotations

import re

from analysis.report.blocks import cell, paragraph, table, verdict_cell

#: the controllers' names in the tables (the records key them by the command-line names)
CONTROLLER_NAMES = {"designed": "designed", "ado": "ADO", "adoa": "ADOA", "smc": "SMC",
                    "none": "no observer", "with_convergence": "with convergence term",
                    "without_convergence": "without convergence term",
                    "swing_damping": "swing damping"}


def ctl_name(name: str) -> str:
    """A controller's name in a table (ADO for ``ado``, no observer for ``none``).

    Parameters
    ----------
    name : str
        The controller's command-line name.

    Returns
    -------
    str
    """
    return CONTROLLER_NAMES.get(name, name)

__all__ = ["claim_label", "labels_by_id", "evidence_blocks", "causes_blocks", "tuning_blocks",
           "factorial_blocks", "table4_gap_blocks", "plain"]


def claim_label(c: dict) -> str:
    """The paper's figure, table or section a claim cites (its trailing parenthesis), with
    "Sections 5.3 and 6" shortened to the first reference.

    Parameters
    ----------
    c : dict
        A claim record; only its ``"claim"`` text is read.

    Returns
    -------
    str
        The reference ("Fig. 9", "Table 4", "Section 5.3"), or "text" when the claim's text
        ends in no such parenthesis.
    """
    mt = re.search(r"\(((?:Table|Figs?\.|Section)[^()]*)\)\s*$", c["claim"])
    if not mt:
        return "text"
    return mt.group(1).split(",")[0].strip()


def labels_by_id(claims) -> dict:
    """{claim id: paper label}; two claims citing the same figure get "a", "b".

    Parameters
    ----------
    claims : iterable of dict
        Claim records, each with ``"id"`` and ``"claim"``; the suffixes follow their order.

    Returns
    -------
    dict
        {claim id: label}: :func:`claim_label`, with "a", "b", ... appended when several
        claims share it.
    """
    out, seen = {}, {}
    for c in claims:
        lab = claim_label(c)
        seen.setdefault(lab, []).append(c["id"])
    for lab, ids in seen.items():
        for k, cid in enumerate(ids):
            out[cid] = lab if len(ids) == 1 else f"{lab}{'abcdefgh'[k]}"
    return out


def plain(text: str) -> str:
    """A record's text with Python literals written as a reader writes them: a list repr as
    its items, ``name = 'value'`` as ``name value``, ``control 'no_wind'`` as ``control
    no wind`` (the records' keys read as words), a gain entry ``k1[0]`` as ``k1,x``, ``inf`` as
    infinity.

    Parameters
    ----------
    text : object
        The record's text (converted with ``str``).

    Returns
    -------
    str
        The text rewritten.

    Example
    -------
    >>> plain("Dryden filters ['u', 'v'] fail; k3[2] > M; ubar_form = 'proof'")
    'Dryden filters u, v fail; k3,z > M; ubar form proof'
    >>> plain("mass law regressor is W + l a (ubar_form = 'proof')")
    'mass law regressor is W + l a'
    >>> plain("control smc constant payload: with_convergence 1.5 m")
    'control SMC constant payload: with convergence term 1.5 m'
    """
    # the controller field a condition names is the toolkit's inside: the condition says it
    t = re.sub(r"\s*\(ubar_form = '\w+'\)", "", str(text))
    t = re.sub(r"\[((?:'[^']*'(?:, )?)+)\]", lambda mt: mt.group(1).replace("'", ""), t)
    t = re.sub(r"(\w+) = '([^']*)'", lambda mt: f"{mt.group(1).replace('_', ' ')} "
               f"{mt.group(2).replace('_', ' ')}", t)
    t = re.sub(r"control '([\w ]+)'", lambda mt: "control " + mt.group(1).replace("_", " "), t)
    t = re.sub(r"\b([ck][1-4])\[([0-2])\]", _gain_axis, t)
    t = re.sub(r"([+-]?)\binf\b", lambda mt: mt.group(1) + "infinity", t)
    t = re.sub(r"\breadings '([^']*)'", lambda mt: f"readings {mt.group(1)}", t)
    # a controller's command-line name as the tables name it ("none" is left: also a word)
    t = re.sub(r"\b(with_convergence|without_convergence|smc|adoa|ado)\b",
               lambda mt: CONTROLLER_NAMES[mt.group(1)], t)
    return t


#: the axes a gain vector runs over: translation (c1, k1, k3), attitude (c2, k2, k4)
_GAIN_AXES = {"1": ("x", "y", "z"), "3": ("x", "y", "z"), "2": ("phi", "theta", "psi"),
              "4": ("phi", "theta", "psi")}


def _gain_axis(mt) -> str:
    """"k1[0]" -> "k1,x": a gain vector's entry named by its axis."""
    g = mt.group(1)
    return f"{g},{_GAIN_AXES[g[1]][int(mt.group(2))]}"


def _seeds(p) -> str:
    ps = p["per_seed"]
    won, lost = ps.count("won"), ps.count("lost")
    und = len(ps) - won - lost
    return f"{won + lost} / {und}"


def _effect(p) -> str:
    e = p.get("effect")
    if p["kind"] == "comparison":
        if not e or e["ratio"] is None:
            return "no finished pair"
        return f"{e['ratio']:.3g} [{e['ci'][0]:.3g}, {e['ci'][1]:.3g}]"
    # a condition: the subject's median and band, as the claim function wrote it
    mt = re.search(r":\s*(.*?)\s*->", p["text"])
    return mt.group(1).split(" ", 1)[-1] if mt else "-"


def _part_outcome(p):
    return cell({"won": "won", "lost": "lost", "mixed": "mixed"}.get(p["outcome"],
                                                                      p["outcome"]),
                {"won": "good", "lost": "bad"}.get(p["outcome"], "partly"))


def evidence_blocks(claims, verdict_of, caption: str, labels=None) -> list:
    """The evidence table of ``claims`` (one row per part) and its sentence.

    Parameters
    ----------
    claims : list of dict
        Claim records (with ``parts``).
    verdict_of : callable
        Claim -> verdict cell (e.g. the seeds it holds on).
    caption : str
        What the table is of (its first sentence).
    labels : dict or None
        {claim id: paper label} (default :func:`labels_by_id` of ``claims``).

    Returns
    -------
    list of blocks
    """
    labels = labels or labels_by_id(claims)
    rows = []
    for c in claims:
        parts = c["parts"]
        for k, p in enumerate(parts):
            head = [cell(labels[c["id"]], rowspan=len(parts))] if k == 0 else []
            row = head + [plain(p["label"]), ctl_name(p["subject"]),
                          ", ".join(ctl_name(c) for c in p["comparator"].split(", "))
                          if p.get("comparator") else "-",
                          _effect(p), _seeds(p), _part_outcome(p)]
            if k == 0:
                v = verdict_of(c)
                v = v if isinstance(v, dict) else {"text": str(v)}
                row.append(cell(v["text"], v.get("mark"), rowspan=len(parts)))
            rows.append(row)
    t = table(["Claim", "Part", "Subject", "Comparator", "Effect [95 % interval]",
               "Seeds decided / undecided", "Outcome", "Verdict"], rows,
              caption + " Effect of a comparison: the geometric mean over the decided seeds of "
              "the subject's metric divided by the comparator's, with its bootstrap interval; "
              "of a condition: the subject's median [5 %, 95 %].",
              units=["", "", "", "", "-", "", "", ""],
              widths=["auto", "1fr", "auto", "auto", "2.6cm", "1.5cm", "auto", "1.7cm"],
              align="llllrcll", size=7)
    n = len(claims)
    held = sum(c["holds"] == "holds" for c in claims)
    return [t, paragraph(f"Read a row as one part of a claim: a seed is won when the subject's "
                         f"metric is below the threshold times the comparator's (a ratio below "
                         f"1 favours the subject); a claim holds on a seed when every part is "
                         f"won. {held} of these {n} claims hold under the verdict rule.")]


def causes_blocks(claims, labels, reading: str) -> list:
    """The factorial causes of each claim under one reading: the effect on the per-seed outcome
    of toggling each factor alone, with its interval; a cause when the interval excludes 0.

    Parameters
    ----------
    claims : list of dict
        Claim records; each one's ``"causes"`` (may be absent or empty) lists the factors with
        ``factor``, ``levels``, ``main_level``, ``effect_alone``, ``ci``, ``pairs`` and
        ``is_cause``.
    labels : dict
        {claim id: paper label} (:func:`labels_by_id`).
    reading : str
        The reading's name, for the caption.

    Returns
    -------
    list of blocks
        The causes table and its sentence; empty when no claim has causes.
    """
    rows = []
    for c in claims:
        cs = c.get("causes") or []
        for k, z in enumerate(cs):
            lv = [x for x in z["levels"] if x != z["main_level"]]
            ci = z["ci"]
            rows.append(([cell(labels[c["id"]], rowspan=len(cs))] if k == 0 else [])
                        + [z["factor"], f"{z['main_level']} to {lv[0] if lv else '-'}",
                           "n/a" if z["effect_alone"] is None else
                           f"{z['effect_alone']:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]",
                           str(z["pairs"]),
                           cell("cause", "bad") if z["is_cause"] else "no"])
    if not rows:
        return []
    named = sorted({z["factor"] for c in claims for z in c.get("causes") or [] if z["is_cause"]})
    return [table(["Claim", "Factor", "Toggled", "Effect alone [95 % interval]", "Seeds",
                   "Cause"], rows,
                  f"Causes under reading {reading}, from the factorial control: each factor "
                  "toggled alone from the main run on the same seeds.",
                  units=["", "", "", "-", "", ""], widths=["auto", "auto", "1fr", "auto",
                                                           "auto", "auto"],
                  align="lllrrl", size=7),
            paragraph("Effect alone: the change of the per-seed outcome (1 the claim holds, 0 "
                      "not) when the factor alone is toggled, mean over seeds; a factor is a "
                      "cause when its interval excludes 0. Named causes: "
                      + (", ".join(named) if named else "none") + ".")]


def gain_symbol(key: str) -> str:
    """A baseline gain's field name as its symbol, for
    :func:`~analysis.report.blocks.typeset_text`: ``smc_kappa1`` -> ``kappa_1`` (κ₁),
    ``delta1`` -> ``delta_1``.

    Parameters
    ----------
    key : str
        The gain's field name (as in a tuning grid).

    Returns
    -------
    str
    """
    k = re.sub(r"^(?:smc|adoa|ado)_", "", key)
    mt = re.fullmatch(r"(kappa|delta|eps)(\d)", k)
    if mt:
        return ("epsilon" if mt.group(1) == "eps" else mt.group(1)) + "_" + mt.group(2)
    return k.replace("_", " ")


def _gains(g: dict) -> str:
    """A baseline's gains as symbols: smc_kappa1 -> kappa_1 (typeset κ₁), delta1 -> delta_1."""
    return ", ".join(f"{gain_symbol(k)} {v:g}" for k, v in g.items())


def _kd(v: dict):
    """A verdict with the seeds it holds on: "HOLDS 18/18"."""
    k = round((v["holds_fraction"] or 0.0) * v["decided"])
    vc = verdict_cell(v["holds"])
    return cell(f"{vc['text']} {k}/{v['decided']}", vc.get("mark"))


def tuning_blocks(vt: dict, labels: dict, reading: str) -> list:
    """The tuned baselines (gains and objective as configured and as tuned) and the claims
    against them, as configured and as tuned.

    Parameters
    ----------
    vt : dict or None
        A reading's ``"vs_tuned_baselines"`` record: ``"procedure"`` (``budget``,
        ``training_seeds``, ``objective``), ``"gains"`` ({baseline: ``scenario``,
        ``configured``, ``tuned``, ``objective_configured``, ``objective_tuned`` [m]}) and
        ``"claims"`` (rows with ``id``, ``baselines``, ``as_configured``, ``as_tuned``,
        ``flips``).
    labels : dict
        {claim id: paper label}; a claim not in it is named by its id.
    reading : str
        The reading's name, for the captions.

    Returns
    -------
    list of blocks
        The gains table, the claims table and a sentence; empty when ``vt`` is empty or None.
    """
    if not vt:
        return []
    pr = vt["procedure"]
    grows = []
    for k, g in vt["gains"].items():
        oc, ot = g["objective_configured"], g["objective_tuned"]
        grows.append([ctl_name(k), f"Scenario {g['scenario']}", _gains(g["configured"]),
                      "diverged" if oc is None else f"{oc:.3g}", _gains(g["tuned"]),
                      "diverged" if ot is None else f"{ot:.3g}"])
    crows = []
    for row in vt["claims"]:
        a, b = row["as_configured"], row["as_tuned"]
        crows.append([labels.get(row["id"], row["id"]),
                      ", ".join(ctl_name(c) for c in row["baselines"]),
                      _kd(a), _kd(b), cell("flips", "bad") if row["flips"] else "no"])
    return [table(["Baseline", "Tuned on", "Gains as configured", "Objective", "Gains tuned",
                   "Objective"], grows,
                  f"Baselines tuned under reading {reading}: {pr['budget']} candidates each on "
                  f"{pr['training_seeds']} training seeds held out from the evaluation; "
                  f"objective: {plain(pr['objective'])} ('diverged': a training run "
                  "diverged).",
                  units=["", "", "", "m", "", "m"], align="lllrlr", size=7),
            table(["Claim", "Against", "As configured", "As tuned", "Verdict changes"], crows,
                  f"The claims against the baselines as configured and as tuned (reading "
                  f"{reading}); k/d: holds on k of the d decided seeds.", align="lllll",
                  size=7),
            paragraph("A claim whose verdict changes when the baselines are tuned rests on "
                      "the baselines' gains, which the paper does not give.")]


def factorial_blocks(reading: dict, name: str) -> list:
    """Every divergence in the factorial control runs of one reading, cell by cell.

    Parameters
    ----------
    reading : dict
        One reading's record; its ``"factorial"`` ({scenario number: {``cells``: [{``label``,
        ``deterministic``, ``divergences``: {controller: {``diverged``, ``of``, ``first``}}}]}})
        is read (absent: no divergence).
    name : str
        The reading's name, for the caption and the sentence.

    Returns
    -------
    list of blocks
        The divergences table, or one sentence saying none diverged.
    """
    rows = []
    for n, fac in reading.get("factorial", {}).items():
        for c in fac["cells"]:
            for k, v in c["divergences"].items():
                # a windless cell's one run stands for every seed: counted once
                count = (f"{1 if v['diverged'] else 0} of 1" if c["deterministic"]
                         else f"{v['diverged']} of {v['of']}")
                rows.append([f"Scenario {n}", c["label"], ctl_name(k), count,
                             str(v["first"]), "yes" if c["deterministic"] else "no"])
    if not rows:
        return [paragraph(f"No factorial control run of reading {name} diverged.")]
    return [table(["Scenario", "Control cell", "Controller", "Diverged", "First", "Windless"],
                  rows, f"Divergences in the factorial control runs of reading {name} "
                  "(a windless cell is deterministic and runs once). A diverged control run "
                  "counts against its subject on that seed (a windless cell's one run on every "
                  "seed it stands for); the verdicts above include these seeds.",
                  widths=["auto", "1fr", "auto", "auto", "1fr", "auto"], align="lllrll",
                  size=7)]


def table4_gap_blocks(reading: dict, paper: dict, name: str, axes, units) -> list:
    """Table 4 of one reading against the paper: the ratio per axis, and each control run's
    value (no wind, mass fixed at the truth, the other rate stage) beside it.

    Parameters
    ----------
    reading : dict
        One reading's record: ``"table4"`` ({controller: {axis: maximum absolute error, median
        over the seeds, or None when diverged}}) and ``"controls_table4"`` ({``"no_wind"``,
        ``"mass_fixed"``, ``"rate_form"``: the same per control run}, optional).
    paper : dict
        The paper's Table 4: {controller: {axis: maximum absolute error}}; a controller the
        reading lacks is skipped.
    name : str
        The reading's name (the caption and a column's header).
    axes : sequence of str
        The axes, in row order ("x", "y", "z", "psi").
    units : dict
        {axis: unit} ("m" for x, y, z; "rad" for psi).

    Returns
    -------
    list of blocks
        The table and its sentence; empty when no controller of ``paper`` is in the reading.
    """
    ctl = reading.get("controls_table4", {})
    rows = []
    for ctrl, prow in paper.items():
        row_r = reading["table4"].get(ctrl)
        if row_r is None:
            continue
        for k, ax in enumerate(axes):
            v = row_r[ax]
            ratio = "diverged" if v is None else f"{v / prow[ax]:.2g}"
            r = ([cell(ctl_name(ctrl), rowspan=len(axes))] if k == 0 else []) + [
                ax, units[ax], f"{prow[ax]:.3g}", "diverged" if v is None else f"{v:.3g}",
                cell(ratio, None if v is None or 0.5 <= v / prow[ax] <= 2 else "partly")]
            for key in ("no_wind", "mass_fixed", "rate_form"):
                cv = (ctl.get(key) or {}).get(ctrl)
                r.append("not run" if cv is None else
                         ("diverged" if cv.get(ax) is None else f"{cv[ax]:.3g}"))
            rows.append(r)
    if not rows:
        return []
    far = sum(1 for r in rows if isinstance(r[-4], dict))
    div = sum(1 for r in rows if r[-4] == "diverged")
    return [table(["Controller", "Axis", "Unit", "Paper", name, "Ratio", "No wind",
                   "Mass fixed", "Other rate stage"], rows,
                  f"Table 4 under reading {name} against the paper (median over the seeds) and "
                  "the control runs: orange: outside 0.5-2x the paper.",
                  align="llcrrrrrr", size=7),
            paragraph(f"{far} of {len(rows) - div} finished rows lie outside 0.5-2x the paper"
                      + (f" ({div} diverged: no ratio)" if div else "") + "; a control run "
                      "that brings a row near the paper's value points at the factor it "
                      "toggles (the claims' causes come from the factorial control above).")]
