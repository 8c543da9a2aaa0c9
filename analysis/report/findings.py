"""The README section "What it finds", written from the records of the commands it cites.

Every number of the section is a **fact**: a short id, a path into one named record (the JSON
of ``quadload reproduce --json``, ``quadload theorem --json``, ``quadload loops --json``,
``quadload tune --objective swing --json``, ``quadload montecarlo ... --json`` per controller,
:func:`analysis.design.swing_compare.compare_scenarios` and the toolkit's declared settings)
and the format it is printed in. :func:`compute_records` runs the commands at the README's
settings, :func:`extract` reads the facts from the records, :func:`render` writes the section
from the facts (ratios and ranges the text quotes are computed from them here; a qualitative
statement the text makes about them is a *guard*, and a record that contradicts it stops the
rendering with the statement named), and :func:`compare` tells which committed facts a fresh
computation no longer gives.

``python -m analysis.report.findings --write`` recomputes the records, stores the facts in
``analysis/report/findings_values.json`` and rewrites the section between the README's
``<!-- findings:start -->`` and ``<!-- findings:end -->`` markers; ``--check`` recomputes and
lists every fact that differs from the committed one (exit 1), or the README section that is
not the rendering of the committed facts.

**Tolerance of the check.** Integers, words, booleans and verdicts (word, k, d, undecided)
compare exactly. A float passes when its printed text is the committed one (the README prints
2-3 significant digits, so any change a reader could see fails), or, for a value on a rounding
boundary, when it is within ``REL_TOL`` = 1e-6 relative of it: far above the spread of
floating-point operation order (the lanes engine, another order of the same operations, agrees
with the scalar one to about 1e-12) and far below any printed digit. Wall time and machine load
are written, never checked.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["FACTS", "Fact", "RECORDS", "REL_TOL", "VALUES_PATH", "README_PATH", "compare",
           "compute_records", "extract", "fmt_value", "readme_section", "render", "resolve",
           "verdict_text", "write_readme", "main"]

ROOT = Path(__file__).resolve().parents[2]
VALUES_PATH = Path(__file__).resolve().parent / "findings_values.json"
README_PATH = ROOT / "README.md"
START, END = "<!-- findings:start -->", "<!-- findings:end -->"
REL_TOL = 1e-6
WIDTH = 96  # the README's line width

READINGS = ("project", "printed", "printed+composite", "body")
CLAIMS = ("s1_designed_best", "s1_observer_helps", "s1_wind_estimate", "s2_mass_converges",
          "s2_altitude", "s3_smc_fails", "s3_designed_best", "s3_swing", "s3_mass_estimate")
CHOICES = ("thrust model body", "baselines tuned", "start on the reference", "window from 5 s",
           "window from 20 s", "drag form other", "rate stage other")
_MC = ["montecarlo", "--scenario", "3", "--vary", "wind,payload,cable,w20", "--seed", "1",
       "--json", "--quiet", "--runs"]


def _mc_args(controller: str) -> list:
    from analysis.report.beyond import MC_DRAWS  # the report's chapter runs the same study

    return _MC + [str(MC_DRAWS[False]), "--controller", controller]


#: the records: name -> the ``quadload`` arguments that print it (``None``: computed in-process)
RECORDS = {"reproduce": ["reproduce", "--json", "--quiet"],
           "theorem": ["theorem", "--json"],
           "loops": ["loops", "--json"],
           "tune": ["tune", "--objective", "swing", "--json"],
           "mc_designed": "designed", "mc_swing": "swing_damping",
           "swing_compare": None, "settings": None}


# ----------------------------------------------------------------------------- facts
@dataclass(frozen=True)
class Fact:
    """One number of the section: ``path`` is ``RECORD:key.key[i].key`` (``[k=v]`` selects the
    first list element whose ``k`` is ``v``, ``[?k=v]`` all of them, ``[*]`` every element),
    optionally ``@reducer`` (:data:`REDUCERS`); ``fmt`` a key of :data:`FORMATS`; ``checked``
    False for a measurement of the machine (wall time, load)."""

    id: str
    path: str
    fmt: str
    checked: bool = True


def _t4(r, c, ax, fmt="sig2"):
    return Fact(f"t4.{r}.{c}.{ax}", f"reproduce:readings.{r}.table4.{c}.{ax}", fmt)


def _claim_path(r, cid):
    return f"reproduce:readings.{r}.claims[id={cid}]"


def _fac(r, n, cid, factor, what="effect_alone"):
    """The path of a factor's cause entry (``what=None``) or of one of its fields."""
    path = f"reproduce:readings.{r}.factorial.{n}.claims.{cid}.causes[factor={factor}]"
    return path if what is None else f"{path}.{what}"


def _generated_facts() -> list:
    """Facts every reading or choice has alike: Table 4, the verdicts, the sensitivity."""
    out = []
    for r in READINGS:
        out += [_t4(r, "designed", ax, "sig3" if ax == "psi" or (r, ax) == ("project", "z")
                    else "sig2") for ax in ("x", "y", "z", "psi")]
        out += [Fact(f"v.{r}.{c}", _claim_path(r, c) + "@verdict", "verdict") for c in CLAIMS]
        for c in ("s1_designed_best", "s1_observer_helps", "s3_swing", "s3_designed_best"):
            out.append(Fact(f"vt.{r}.{c}", f"reproduce:readings.{r}.vs_tuned_baselines."
                            f"claims[id={c}].as_tuned@verdict", "verdict"))
        out.append(Fact(f"tuned.{r}.ado.delta1",
                        f"reproduce:readings.{r}.vs_tuned_baselines.gains.ado.tuned.delta1", "g"))
    for ch in CHOICES:
        out += [Fact(f"sens.{ch}.{c}", f"reproduce:sensitivity.verdicts.{ch}.{c}@verdict",
                     "verdict") for c in CLAIMS]
    for c in ("ado", "none"):
        out += [_t4("project", c, "psi"), Fact(f"paper.{c}.psi",
                                               f"reproduce:paper.table4.{c}.psi", "sig2")]
        out.append(Fact(f"rate.{c}.psi",
                        f"reproduce:readings.project.controls_table4.rate_form.{c}.psi", "sig2"))
    out += [Fact(f"paper.designed.{ax}", f"reproduce:paper.table4.designed.{ax}", "sig2")
            for ax in ("x", "y", "z", "psi")]
    return out


_P = "reproduce:readings.project"
_S1 = _claim_path("project", "s1_observer_helps")
_S3S = _claim_path("project", "s3_smc_fails")
_S3D = _claim_path("project", "s3_designed_best")
_TUNED = "reproduce:readings.project.vs_tuned_baselines"
_CELL = "reproduce:readings.project.factorial.3.cells"
_TH = "theorem:"
_LU = "loops:points[label=hover].margins"
_BOX = "tune:box"

#: every fact of the section
FACTS = _generated_facts() + [
    Fact("version", "settings:version", "str"),
    Fact("readings", "reproduce:settings.readings@len", "word"),
    Fact("runs", "reproduce:settings.runs", "int"),
    Fact("seed", "reproduce:settings.seed", "int"),
    Fact("rule.holds", "reproduce:settings.verdict_rule.holds", "g"),
    Fact("rule.dnh", "reproduce:settings.verdict_rule.does_not_hold", "g"),
    Fact("rule.markedly", "reproduce:settings.verdict_rule.markedly", "g"),
    Fact("rule.level", "reproduce:settings.verdict_rule.level", "pct"),
    Fact("boot.level", "reproduce:settings.bootstrap.level", "pct"),
    Fact("boot.resamples", "reproduce:settings.bootstrap.resamples", "int"),
    Fact("simulated_runs", "reproduce:settings.simulated_runs", "int"),
    Fact("wall_s", "reproduce:wall_time_s", "f0", checked=False),
    Fact("load", "settings:load_average", "f0", checked=False),
    Fact("cores", "settings:cores", "int", checked=False),
    Fact("s2.seeds", _claim_path("project", "s2_mass_converges") + ".seeds", "int"),
    Fact("tune.budget", _TUNED + ".procedure.budget", "int"),
    Fact("tune.n_train", _TUNED + ".procedure.training_seeds", "int"),
    Fact("tune.train_first", _TUNED + ".gains.ado.training_seeds[0]", "int"),
    Fact("tune.train_last", _TUNED + ".gains.ado.training_seeds@last", "int"),
    Fact("win.a", "reproduce:sensitivity.choices[3]@number", "g"),
    Fact("win.b", "reproduce:sensitivity.choices[4]@number", "g"),
    Fact("win.main", "settings:scenario1_window_s[0]", "g"),
    _t4("project", "none", "z", "sig3"), Fact("paper.none.z", "reproduce:paper.table4.none.z",
                                             "sig3"),
    Fact("nowind.designed.psi", _P + ".controls_table4.no_wind.designed.psi", "e1"),
    Fact("rate.designed.psi", _P + ".controls_table4.rate_form.designed.psi", "sig2"),
    Fact("massfixed.none.z", _P + ".controls_table4.mass_fixed.none.z", "sig2"),
    Fact("t4.printed+composite.none.z", "reproduce:readings.printed+composite.table4.none.z",
         "sig2"),
    Fact("leak_rate", _claim_path("project", "s2_mass_converges")
         + ".why@re:= ([0-9.]+) 1/s", "sig2"),
    Fact("body.ado.diverged", "reproduce:readings.body.table4.ado.diverged_runs", "int"),
    Fact("body.ado.runs", "reproduce:readings.body.table4.ado.runs", "int"),
    Fact("body.ado.first_t", "reproduce:readings.body.table4.ado.diverged_at@first_t", "sig2"),
    Fact("body.none.diverged", "reproduce:readings.body.table4.none.diverged_runs", "int"),
    Fact("obs.x", _S1 + ".effects[0]@ratio_ci", "ratio_ci"),
    Fact("obs.y", _S1 + ".effects[1]@ratio_ci", "ratio_ci"),
    Fact("obs.z", _S1 + ".effects[2]@ratio_ci", "ratio_ci"),
    Fact("obs.pairs", _S1 + ".effects[2].pairs", "int"),
    Fact("obs.wind", _fac("project", 1, "s1_observer_helps", "wind", None) + "@effect",
         "effect"),
    Fact("obs.mass", _fac("project", 1, "s1_observer_helps", "mass law", None) + "@effect",
         "effect"),
    Fact("obs.mass.printed", _fac("printed", 1, "s1_observer_helps", "mass law", None)
         + "@effect", "effect"),
    Fact("weight", _claim_path("project", "s1_wind_estimate")
         + ".correction@re:m_L g/m_Q = ([0-9.]+)", "f3"),
    Fact("s2.m_end", _claim_path("project", "s2_mass_converges")
         + ".why@re:m_hat ends at ([0-9.eE+-]+) kg", "e1"),
    Fact("s2.m_true", "settings:scenario2_final_payload_kg", "g"),
    Fact("s2.obs", _fac("project", 2, "s2_mass_converges", "observers"), "g"),
    Fact("s2.ic", _fac("project", 2, "s2_mass_converges", "initial condition"), "g"),
    Fact("s2.alt.t", _claim_path("project", "s2_altitude")
         + ".parts[0].stats.without_convergence.diverged_at@first_t", "sig3"),
    Fact("track_tol", "settings:track_tol_m", "g"),
    Fact("adoa.median", _S3S + ".parts[2].stats.adoa.median", "sig2"),
    Fact("adoa.diverged", _S3S + ".parts[2].stats.adoa.diverged", "int"),
    Fact("smc.diverged", _S3S + ".parts[0].stats.smc.diverged", "int"),
    Fact("smc.first_t", _S3S + ".parts[0].stats.smc.diverged_at@first_t", "sig3"),
    Fact("smc.kappa", _TUNED + ".gains.smc.configured.smc_kappa1", "g"),
    Fact("smc.tuned.kappa", _TUNED + ".gains.smc.tuned.smc_kappa1", "g"),
    Fact("smc.tuned.eps", _TUNED + ".gains.smc.tuned.smc_eps1", "g"),
    Fact("smc.fac.wind", _fac("project", 3, "s3_smc_fails", "wind"), "g"),
    Fact("smc.fac.payload", _fac("project", 3, "s3_smc_fails", "payload change"), "g"),
    Fact("smc.nowind_t", _CELL + "[label=wind off, payload change schedule, drag form as read]"
         ".divergences.smc.first@first_t", "sig3"),
    Fact("smc.both_off.diverged", _CELL + "[label=wind off, payload change constant, drag form "
         "as read].divergences@keys", "names"),
    Fact("smc.inter", "reproduce:readings.project.factorial.3.claims.s3_smc_fails."
         "interactions[0]@effect", "effect"),
    Fact("smc.inter.factors", "reproduce:readings.project.factorial.3.claims.s3_smc_fails."
         "interactions[0].factors@join", "str"),
    Fact("smc.tuned.pairs", _TUNED + ".claims[id=s3_designed_best].effects_tuned[1].pairs",
         "int"),
    Fact("fig10.adoa", _S3D + ".effects[?comparator=adoa].ratio@range", "range2"),
    Fact("fig10.adoa.pairs", _S3D + ".effects[0].pairs", "int"),
    Fact("fig10.tuned.x", _TUNED + ".claims[id=s3_designed_best].effects_tuned[1]@ratio_ci",
         "ratio_ci"),
    Fact("fig10.tuned.y", _TUNED + ".claims[id=s3_designed_best].effects_tuned[3].ratio",
         "sig2"),
    Fact("fig10.tuned.z", _TUNED + ".claims[id=s3_designed_best].effects_tuned[5].ratio",
         "sig2"),
    Fact("fig8.payload", _fac("project", 3, "s3_swing", "payload change", None) + "@effect",
         "effect"),
    Fact("fig8.const_smc_div", _CELL + "[label=wind on, payload change constant, drag form as "
         "read].divergences.smc.diverged", "int"),
    Fact("adoa.cand_min_div", _TUNED + ".gains.adoa.candidates[*].diverged@min", "int"),
    Fact("adoa.cand_inf", _TUNED + ".gains.adoa.candidates[*].objective@count_none", "int"),
    Fact("adoa.first_delta", _TUNED + ".gains.adoa.candidates[0].gains.delta1", "g"),
    Fact("adoa.tuned_delta", _TUNED + ".gains.adoa.tuned.delta1", "g"),
    Fact("fig11.wind", _fac("printed+composite", 3, "s3_mass_estimate", "wind", None)
         + "@effect", "effect"),
    Fact("fig11.drag", _fac("printed+composite", 3, "s3_mass_estimate", "drag form"), "f2"),
    Fact("fig11.drag.cause", _fac("printed+composite", 3, "s3_mass_estimate", "drag form",
                                  "is_cause"), "bool"),
    Fact("swing.zeta", "loops:points[label=hover].modes@swing_zeta", "sig1"),
    Fact("k_angle", "tune:gains.x.k_angle", "g"),
    Fact("k_rate", "tune:gains.x.k_rate", "f1"),
    Fact("box.cert", _BOX + ".certified_min_damping", "sig2"),
    Fact("box.uncertified", _BOX + ".uncertified_cells", "int"),
    Fact("box.m_lo", "tune:spec.m_l_range_kg[0]", "g"),
    Fact("box.m_hi", "tune:spec.m_l_range_kg[1]", "g"),
    Fact("box.l_lo", "tune:spec.l_range_m[0]", "g"),
    Fact("box.l_hi", "tune:spec.l_range_m[1]", "g"),
    Fact("box.cells", _BOX + ".cells", "int"),
    Fact("box.grid_m", _BOX + ".sample_grid[0]", "int"),
    Fact("box.grid_l", _BOX + ".sample_grid[1]", "int"),
    Fact("box.sampled", _BOX + ".sampled_min_damping", "sig3"),
    Fact("box.arg_m", _BOX + ".argmin.m_l", "g"),
    Fact("box.arg_l", _BOX + ".argmin.l", "sig3"),
    Fact("box.vertex", "tune:vertices[*].swing_mode.damping@min", "sig3"),
    Fact("box.paper", "tune:paper[*].swing_mode.damping@range", "range3f"),
    Fact("cmp.swing.designed", "swing_compare:3.controllers.designed.max_swing_rad", "sig2"),
    Fact("cmp.swing.swing", "swing_compare:3.controllers.swing_damping.max_swing_rad", "sig2"),
    Fact("mc.runs", "mc_designed:runs", "int"),
    Fact("mc.seed", "mc_designed:study.seed", "int"),
    Fact("mc.w_lo", "mc_designed:study.w20_range[0]", "g"),
    Fact("mc.w_hi", "mc_designed:study.w20_range[1]", "g"),
    Fact("mc.t_final", "settings:scenario3_t_final_s", "g"),
    Fact("mc.swing.designed", "mc_designed:percentiles.max_swing_rad.p50", "sig3"),
    Fact("mc.swing.swing", "mc_swing:percentiles.max_swing_rad.p50", "sig3"),
    Fact("mc.error.designed", "mc_designed:percentiles.max_error_m.p50", "sig2"),
    Fact("mc.error.swing", "mc_swing:percentiles.max_error_m.p50", "sig2"),
    Fact("mc.failures.designed", "mc_designed:failures", "int"),
    Fact("mc.failures.swing", "mc_swing:failures", "int"),
    Fact("th.scenario", _TH + "run.source@number", "g"),
    Fact("th.verdict.printed", _TH + "verdict.printed@head", "str"),
    Fact("th.verdict.corrected", _TH + "verdict.corrected@head", "str"),
    Fact("th.reldeg", _TH + "assumptions.4.relative_degrees@values_max", "int"),
    Fact("th.gamma_min", _TH + "corrected.gamma_min", "sig3"),
    Fact("th.m_min", _TH + "corrected.m_min_kg", "g"),
    Fact("th.k1_min", _TH + "gains.k1@min", "g"),
    Fact("th.gamma_paper_v", _TH + "corrected.gamma_paper_v", "sig3"),
    Fact("th.gamma_young", _TH + "corrected.gamma_young", "sig3"),
    Fact("th.gamma", _TH + "gamma", "sig3"),
    Fact("th.paper_gains_satisfy", _TH + "corrected.paper_gains_satisfy", "bool"),
    Fact("th.ubar_form", _TH + "corrected.controller_ubar_form", "str"),
    Fact("th.acc_premise", _TH + "premises[3].holds", "bool"),
    Fact("l1.bound", _TH + "lmi.axes.z.l1_bound", "f0"),
    Fact("l1.sim", _TH + "lmi.axes.z.simulated_peak", "f0"),
    Fact("l1.reach", _TH + "lmi.axes.z.reachable_peak", "f0"),
    Fact("l1.holds", _TH + "lmi.axes.z.l1_holds", "bool"),
    Fact("th.k3", _TH + "gains.k3[2]", "g"),
    Fact("th.dt", _TH + "run.dt_s", "g"),
    Fact("sm.quantile", _TH + "dt_free.smoothed_wind.quantile", "g"),
    Fact("sm.bound", _TH + "dt_free.smoothed_wind.printed.bound", "e2"),
    Fact("sm.peak", _TH + "dt_free.smoothed_wind.printed.simulated_peak", "f0"),
    Fact("sm.holds", _TH + "dt_free.smoothed_wind.printed.holds", "bool"),
    Fact("lp.delay", _LU + ".U_x.delay_s", "sig2"),
    Fact("lp.delays", _LU + ".U_x.delays_at_crossovers_s@min", "sig2"),
    Fact("lp.crossovers", _LU + ".U_x.gain_crossovers_rad_s@len", "word"),
    Fact("lp.disk", _LU + ".U_x.disk.gain_db", "sig3"),
    Fact("lp.lower", _LU + ".U_x.gain_lower_db", "sig3"),
    Fact("lp.cand_x", _LU + ".U_x.gain_candidates_db@max", "f0"),
    Fact("lp.cand_y", _LU + ".U_y.gain_candidates_db@max", "f0"),
    Fact("lp.upper_x", _LU + ".U_x.gain_upper_db", "none"),
    Fact("lp.upper_y", _LU + ".U_y.gain_upper_db", "none"),
    Fact("lp.range", _LU + ".U_x.gain_note@re:within \\+/-([0-9.]+) dB", "g"),
] + [Fact(f"cmp.err.{n}.{c}", f"swing_compare:{n}.controllers.{c}.max_error_m", "sig3")
     for n in (1, 2, 3) for c in ("designed", "swing_damping")]


# ----------------------------------------------------------------------------- paths
_TOKEN = re.compile(r"([^.\[\]]+)|\[([^\]]*)\]")
_T = re.compile(r"\bat ([-+0-9.eE]+) s\b")
_NUM = re.compile(r"[-+]?\d+(?:\.\d+)?")


def _first_t(texts) -> float:
    """The earliest time of "diverged at T s (...)" texts (one text or a list)."""
    texts = [texts] if isinstance(texts, str) else list(texts)
    ts = [float(m.group(1)) for t in texts for m in [_T.search(t)] if m]
    if not ts:
        raise ValueError(f"no 'at T s' time in {texts!r}")
    return min(ts)


def _verdict(v) -> dict:
    """A claim's verdict in the section's terms: word, k of d decided, undecided, interval
    (the sensitivity table and the tuned rows carry the fraction, not the count)."""
    d = int(v["decided"])
    k = v.get("holds_count")
    if k is None:
        k = 0 if not d else round(float(v["holds_fraction"]) * d)
    und = v.get("undecided", int(v["seeds"]) - d)
    ci = v.get("holds_fraction_ci")
    return {"holds": str(v["holds"]), "k": int(k), "d": d, "undecided": int(und),
            "ci": None if ci is None else [float(ci[0]), float(ci[1])]}


def _swing_zeta(modes) -> float:
    """Damping ratio of the mode the swing takes the largest part in."""
    return float(max(modes, key=lambda m: m["swing_participation"])["zeta"])


def _regex(pattern: str):
    def get(text):
        m = re.search(pattern, str(text))
        if m is None:
            raise ValueError(f"{pattern!r} not found in {str(text)[:80]!r}")
        return float(m.group(1))
    return get


#: reducers a path may end with (``@name`` or ``@re:PATTERN``)
REDUCERS = {
    "min": lambda v: min(v), "max": lambda v: max(v), "len": len, "last": lambda v: v[-1],
    "first_t": _first_t, "verdict": _verdict, "swing_zeta": _swing_zeta,
    "range": lambda v: [min(v), max(v)],
    "count_none": lambda v: sum(x is None for x in v),
    "keys": lambda v: sorted(v), "join": lambda v: " x ".join(map(str, v)),
    "number": lambda v: float(_NUM.search(str(v)).group(0)),
    "head": lambda v: str(v).split(":")[0],
    "values_max": lambda v: max(v.values()),
    "effect": lambda v: {"effect": v.get("effect", v.get("effect_alone")), "ci": v["ci"],
                         "pairs": int(v["pairs"])},
    "ratio_ci": lambda v: {"ratio": v["ratio"], "ci": v["ci"], "pairs": int(v["pairs"])},
}


def _step(obj, tok):
    key, sel = tok
    if key:
        return obj[key]
    if re.fullmatch(r"-?\d+", sel):
        return obj[int(sel)]
    k, _, want = sel.partition("=")
    for item in obj:
        if str(item[k]) == want:
            return item
    raise KeyError(f"no element with {k} = {want!r}")


def _walk(obj, toks):
    for i, tok in enumerate(toks):
        key, sel = tok
        if not key and (sel == "*" or sel.startswith("?")):
            items = list(obj)
            if sel != "*":
                k, _, want = sel[1:].partition("=")
                items = [x for x in items if str(x[k]) == want]
            return [_walk(x, toks[i + 1:]) for x in items]
        obj = _step(obj, tok)
    return obj


def resolve(records, path: str):
    """The value ``path`` names in ``records`` (see :class:`Fact`).

    Parameters
    ----------
    records : mapping
        Record name -> its JSON (or a Mapping-like record read by key).
    path : str
        ``RECORD:key.key[i][k=v][?k=v][*]...@reducer``.

    Returns
    -------
    object
        A JSON value (number, string, bool, None, list or dict).

    Raises
    ------
    KeyError
        A key, index or selection the record does not have (the message names the path).
    """
    name, _, rest = path.partition(":")
    rest, _, red = rest.partition("@")
    try:
        toks = [(m.group(1), m.group(2)) for m in _TOKEN.finditer(rest)]
        val = _walk(records[name], toks)
        if red:
            val = _regex(red[3:])(val) if red.startswith("re:") else REDUCERS[red](val)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        raise KeyError(f"{path}: {exc}") from None
    return json.loads(json.dumps(val))  # plain JSON: a Mapping-like record's parts included


def extract(records, facts=None) -> dict:
    """Every fact's value read from ``records``.

    Parameters
    ----------
    records : mapping
        Record name -> JSON (:func:`compute_records`).
    facts : sequence of Fact, optional
        Default :data:`FACTS`.

    Returns
    -------
    dict
        Fact id -> value.
    """
    return {f.id: resolve(records, f.path) for f in (FACTS if facts is None else facts)}


# ----------------------------------------------------------------------------- formats
def _sig(v: float, n: int) -> str:
    """``v`` to ``n`` significant digits, trailing zeros kept, no exponent."""
    r = float(f"{v:.{n - 1}e}")  # rounded to n significant digits
    if r == 0:
        return "0"
    d = max(n - 1 - int(math.floor(math.log10(abs(r)))), 0)
    return f"{r:.{d}f}"


def _exp(v: float, n: int) -> str:
    """``v`` as ``m.men`` with ``n`` significant digits: 1e-4, 4.0e6."""
    m, e = f"{v:.{n - 1}e}".split("e")
    return f"{m}e{int(e)}"


_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def verdict_text(v: dict, interval: bool = True) -> str:
    """``VERDICT k/d [lo, hi]`` of a verdict (:func:`_verdict`'s form); the word must be the
    rule's word for k/d (:data:`analysis.study.claims.VERDICT_RULE`), else the record
    contradicts its own rule and this raises.

    Parameters
    ----------
    v : dict
        ``{"holds", "k", "d", "undecided", "ci"}``.
    interval : bool
        Print the 95 % Wilson interval (two decimals) when one is defined (d > 0).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        The word is not the rule's word of k/d, or k > d.
    """
    from analysis.study.claims import fraction_label

    k, d = int(v["k"]), int(v["d"])
    if not 0 <= k <= d or fraction_label(k / d if d else None) != v["holds"]:
        raise ValueError(f"verdict {v['holds']!r} with {k}/{d} contradicts the verdict rule")
    out = f"{v['holds'].upper()} {k}/{d}"
    if interval and d:
        lo, hi = v["ci"]
        out += f" [{lo:.2f}, {hi:.2f}]"
    return out


def _ratio_ci(r: float, ci) -> str:
    """A ratio at two significant digits and its interval at the same decimals."""
    s = _sig(r, 2)
    d = len(s.split(".")[1]) if "." in s else 0
    return f"{s} [{ci[0]:.{d}f}, {ci[1]:.{d}f}]"


def _ci(c, f=".2f") -> str:
    return f"[{c[0]:{f}}, {c[1]:{f}}]"


#: formats: name -> value -> text
FORMATS = {
    "sig1": lambda v: _sig(v, 1), "sig2": lambda v: _sig(v, 2), "sig3": lambda v: _sig(v, 3),
    "f0": lambda v: f"{v:.0f}", "f1": lambda v: f"{v:.1f}", "f2": lambda v: f"{v:.2f}",
    "f3": lambda v: f"{v:.3f}", "g": lambda v: f"{v:g}", "int": lambda v: str(int(v)),
    "e1": lambda v: _exp(v, 1), "e2": lambda v: _exp(v, 2), "str": str,
    "word": lambda v: _WORDS[int(v)] if 0 <= int(v) < len(_WORDS) else str(int(v)),
    "pct": lambda v: f"{100 * v:g}", "names": lambda v: ", ".join(v),
    "bool": lambda v: "yes" if v else "no",
    "none": lambda v: "none" if v is None else f"{v:.3g}",
    "verdict": verdict_text,
    "effect": lambda v: f"{v['effect']:+.2f} {_ci(v['ci'], '+.2f')}",
    "ratio_ci": lambda v: _ratio_ci(v["ratio"], v["ci"]),
    "range2": lambda v: f"{v[0]:.2f}-{v[1]:.2f}", "range3f": lambda v: f"{v[0]:.3f}-{v[1]:.3f}",
}


def fmt_value(fact: Fact, value) -> str:
    """``value`` printed as ``fact`` prints it.

    Parameters
    ----------
    fact : Fact
    value : object
        The fact's value (:func:`extract`).

    Returns
    -------
    str
    """
    return FORMATS[fact.fmt](value)


# ----------------------------------------------------------------------------- records
_MAIN = "import sys; from quadload.cli import main; sys.exit(main(sys.argv[1:]))"


def _cli_json(args: list) -> dict:
    """The JSON a ``quadload`` command prints (a fresh process, as a user runs it)."""
    p = subprocess.run([sys.executable, "-c", _MAIN, *args], capture_output=True, text=True,
                       cwd=ROOT)
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"quadload {' '.join(args)}: exit {p.returncode}: {tail}")
    return json.loads(p.stdout)


def _settings_record() -> dict:
    """The toolkit's declared settings the section quotes, and the machine the records ran on
    (cores, load average: written, never checked)."""
    import quadload
    from analysis.study.claims import TRACK_TOL_M
    from quadload.scenarios import builtin_scenario

    s1, s2, s3 = (builtin_scenario(n) for n in (1, 2, 3))
    return {"version": quadload.__version__, "track_tol_m": TRACK_TOL_M,
            "scenario1_window_s": list(s1.window), "scenario3_t_final_s": s3.t_final,
            "scenario2_final_payload_kg": s2.mass_schedule.masses[-1],
            "cores": os.cpu_count(), "load_average": os.getloadavg()[0]}


def _swing_compare() -> dict:
    from analysis.design.swing_compare import compare_scenarios
    from quadload.records import jsonable

    return jsonable({n: {k: v for k, v in sc.items() if k != "result"}
                     for n, sc in compare_scenarios().items()})


def compute_records(names=None, log=None) -> dict:
    """Run the commands of :data:`RECORDS` at the README's settings (the commands' defaults:
    four readings, 20 seeds from 1; Scenario 3; hover; the report's Monte Carlo draws).

    Parameters
    ----------
    names : sequence of str, optional
        Records to compute (default all).
    log : callable, optional
        ``log(text)``: one line per record with its wall time.

    Returns
    -------
    dict
        Record name -> JSON.
    """
    out = {}
    for name in (RECORDS if names is None else names):
        t0 = time.perf_counter()
        spec = RECORDS[name]
        if name == "swing_compare":
            out[name] = _swing_compare()
        elif name == "settings":
            out[name] = _settings_record()
        elif isinstance(spec, str):
            out[name] = _cli_json(_mc_args(spec))
        else:
            out[name] = _cli_json(spec)
        if log:
            log(f"{name}: {time.perf_counter() - t0:.1f} s")
    return out


# ----------------------------------------------------------------------------- render
_BY_ID = {f.id: f for f in FACTS}
_NAMES = {"s1_designed_best": "the Table 4 ranking", "s1_observer_helps": "the observer claim",
          "s1_wind_estimate": "Fig. 5", "s2_mass_converges": "Fig. 6", "s2_altitude": "Fig. 7",
          "s3_smc_fails": "Fig. 9", "s3_designed_best": "Fig. 10", "s3_swing": "Fig. 8",
          "s3_mass_estimate": "Fig. 11"}
_CHOICE_TEXT = {"thrust model body": "body thrust", "baselines tuned": "tuning the baselines",
                "start on the reference": "starting on the reference",
                "drag form other": "the drag form", "rate stage other": "the rate stage"}


class _Ctx:
    """The facts for the text: ``c["id"]`` printed, ``c.v("id")`` the value."""

    def __init__(self, values: dict):
        missing = sorted(set(_BY_ID) - set(values))
        if missing:
            raise KeyError(f"facts without a value: {missing[:5]}")
        self.values = values

    def v(self, fid):
        return self.values[fid]

    def __getitem__(self, fid):
        return fmt_value(_BY_ID[fid], self.values[fid])

    def vk(self, fid):
        """A verdict without its interval (one-run claims)."""
        return verdict_text(self.values[fid], interval=False)


def _guard(ok: bool, statement: str) -> None:
    """A qualitative statement of the text about the facts; a record that contradicts it
    stops the rendering (the text is then rewritten by hand, not silently kept)."""
    if not ok:
        raise ValueError(f"the README's statement no longer holds on the records: {statement}")


def _x(a: float, b: float) -> str:
    """The ratio a/b as the text prints it (two significant digits)."""
    return _sig(a / b, 2)


def _of(k: int, n: int, noun: str = "seeds") -> str:
    return f"all {n} {noun}" if k == n else f"{k} of {n} {noun}"


def _four(c: _Ctx, prefix: str, cid: str, interval: bool = True) -> str:
    """The verdicts of a claim under the four readings, ``A / B / C / D``."""
    vs = [c.v(f"{prefix}.{r}.{cid}") for r in READINGS]
    return " / ".join(verdict_text(v, interval) for v in vs)


def _same(c: _Ctx, prefix: str, cid: str, readings=READINGS) -> bool:
    vs = [c.v(f"{prefix}.{r}.{cid}") for r in readings]
    return all(v == vs[0] for v in vs)


def _within(c: _Ctx) -> str:
    """Table 4's designed row against the paper's, reading by reading: the axes within 2x."""
    axes = ("x", "y", "z")
    paper = " / ".join(c[f"paper.designed.{a}"] for a in axes)
    close, parts = [], []
    for r in READINGS[:3]:
        nums = " / ".join(c[f"t4.{r}.designed.{a}"] for a in axes)
        ratio = {a: c.v(f"t4.{r}.designed.{a}") / c.v(f"paper.designed.{a}") for a in axes}
        ok = [a for a in axes if 0.5 <= ratio[a] <= 2.0]
        if len(ok) == 3:
            close.append(f"`{r}` ({nums}" + (f" m against {paper})" if not close else ")"))
            continue
        off = " and ".join(f"{a} is {_sig(ratio[a], 2)}x" for a in axes if a not in ok)
        within = " and ".join(ok) + " are within 2x and " if ok else ""
        parts.append(f"under `{r}` {within}{off} ({nums})")
    head = ("x, y, z within 2x of the paper under " + " and ".join(close)) if close else ""
    return "; ".join(([head] if head else []) + parts)


def _min_psi(c: _Ctx) -> tuple:
    """The least designed psi the study finds in wind: each reading's Table 4 and the project
    reading's other rate stage."""
    cands = [(c.v(f"t4.{r}.designed.psi"), f"`{r}`") for r in READINGS]
    cands.append((c.v("rate.designed.psi"), "`project`, printed rate stage"))
    return min(cands, key=lambda t: t[0])


def _flips(c: _Ctx) -> str:
    """Which verdicts each open choice flips from the project reading's."""
    texts, none = [], []
    for ch in CHOICES:
        by = {}
        for cid in CLAIMS:
            new, old = c.v(f"sens.{ch}.{cid}"), c.v(f"v.project.{cid}")
            if new["holds"] != old["holds"]:
                by.setdefault(new["holds"].upper(), []).append(_NAMES[cid])
        what = _CHOICE_TEXT.get(ch, f"the {ch}")
        if not by:
            none.append(what)
            continue
        texts.append(f"{what} flips " + _and(
            f"{_and(names)} to {word}" for word, names in by.items()))
    if none:
        texts.append(_and(none) + (" flip none" if len(none) > 1 else " flips none"))
    return "; ".join(texts)


def _and(items) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _wrap(block: str) -> str:
    bullet = block.startswith("- ")
    return textwrap.fill(block, WIDTH, subsequent_indent="  " if bullet else "",
                         break_on_hyphens=False, break_long_words=False)


def _intro(c: _Ctx) -> list:
    return [
        f"## What it finds (version {c['version']}; `quadload reproduce` and the report's "
        "Reproduction chapter regenerate every number)",
        "This section is generated from the records of the commands it cites "
        "(`analysis/report/findings.py`, the values in `analysis/report/findings_values.json`): "
        "`python -m analysis.report.findings --write` reruns them at these settings and "
        "rewrites it, `python -m analysis.report.findings --check` reruns them and names every "
        "number that differs (CI runs it).",
        "`quadload reproduce` runs Table 4 and every claim of the paper under "
        f"{c['readings']} readings of the paper's open choices "
        "(`quadload/scenario_data/readings/*.toml`, ordinary scenario-file fields): `project` "
        "(the toolkit's defaults: exact Dryden factors, the standards' rate stage (s/V)/(T s + "
        "1) for the gust rates q, r, drag lambda V|V|, Eq. 13 literal), `printed` (Eq. 8, 9 "
        "and 13 exactly as printed: first-order v, w filters, G_q and G_r without the s, "
        "lambda V^2), `printed+composite` (as `printed`, with the toolkit's composite mass "
        "law, which is **not** the paper's) and `body` (as `project`, with the rotors' thrust "
        "|U| R(eta) e3 along the body axis; the other readings use the commanded thrust of "
        "Eq. 6 read literally; `[scenario] thrust_model` is the one scenario setting a reading "
        "file may set).",
        "How a verdict is reached (`verdict_rule` in the JSON; `analysis/study/claims.py`):",
    ]


def _rule(c: _Ctx) -> list:
    return [
        f"- Every windy number, main and control run alike, rests on the same **{c['runs']} "
        f"wind seeds** (base seed {c['seed']}; `seeds` = `--runs`); a windless run is "
        f"deterministic and runs once (Scenario 2's claims rest on {c['s2.seeds']} run).",
        "- Per seed a claim holds when every part is won. A **diverged subject loses** that "
        "seed, whatever its comparator did; a diverged comparator with a finished subject "
        "leaves the seed **undecided** (counted; the headline says how many). A tie is lost.",
        "- The verdict is the fraction of decided seeds on which the claim holds: **HOLDS** at "
        f">= {c['rule.holds']}, **DOES NOT HOLD** at <= {c['rule.dnh']}, **PARTLY** between, "
        f"**UNDECIDED** when no seed is decided; with a {c['rule.level']} % Wilson interval "
        "(`holds_fraction_ci`).",
        "- Each comparison reports its **effect**, the geometric mean over seeds of the paired "
        f"ratio subject/comparator with a seeded bootstrap {c['boot.level']} % interval "
        f"({c['boot.resamples']} resamples; `effects`). \"Markedly lower\" is declared as a "
        f"ratio below {c['rule.markedly']} on the seed.",
        "- A **cause** is named only from a factorial control (`causes`, `interactions`, "
        "`factorial`): per scenario the candidate factors (Scenario 1: wind, mass law, rate "
        "stage; Scenario 2: observers, initial condition; Scenario 3: wind, payload change, "
        "drag form) run in every combination on the same seeds; a factor is a cause when "
        "toggling it alone from the main run changes the claim's per-seed outcome (bootstrap "
        "interval of the change excluding 0). Every control cell's divergences are listed.",
        "- **Baselines** whose gains the paper does not give (SMC's position kappa and "
        "boundary layer eps; the adaptive observers' delta of `ado` and `adoa`) are also "
        f"tuned, by one procedure with one budget: {c['tune.budget']} candidates each, "
        f"objective the median over {c['tune.n_train']} training seeds "
        f"({c['tune.train_first']}-{c['tune.train_last']}, disjoint from the {c['runs']} "
        "evaluation seeds) of the maximum position error, a diverged training run scoring "
        "+inf (`vs_tuned_baselines`, with the gains and every candidate's score).",
        "- The **sensitivity** table (`sensitivity`) gives each verdict with one open choice "
        "toggled alone from `project`: thrust model body, baselines tuned, start on the "
        f"reference, window from {c['win.a']} s or {c['win.b']} s (instead of "
        f"{c['win.main']} s), the other drag form, the other rate stage.",
    ]


def _table4(c: _Ctx) -> list:
    v = c.v
    psi_min, where = _min_psi(c)
    _guard(all(0.5 <= v(f"rate.{n}.psi") / v(f"paper.{n}.psi") <= 2 for n in ("ado", "none")),
           "the paper's ado and none psi are within 2x of the printed rate stage's")
    _guard(v("body.none.diverged") > 0, "under `body`, `none` diverges on some seeds")
    return [
        f"Table 4 (medians over {c['runs']} seeds, base seed {c['seed']}; the 5-95 % band is in "
        "the output):",
        f"- **Designed observer**: {_within(c)}.",
        f"- **psi**: {c['t4.project.designed.psi']} rad under `project` against the paper's "
        f"{c['paper.designed.psi']} ({_x(v('t4.project.designed.psi'), v('paper.designed.psi'))}"
        f"x); ado {c['t4.project.ado.psi']} (paper {c['paper.ado.psi']}), none "
        f"{c['t4.project.none.psi']} ({c['paper.none.psi']}). Wind reaches psi only through "
        f"tau_psi = lambda r|r|; without wind psi is {c['nowind.designed.psi']} rad. With the "
        f"printed rate stage (no s; same {c['runs']} seeds) psi is {c['rate.designed.psi']} "
        f"(designed, {_x(v('rate.designed.psi'), v('paper.designed.psi'))}x the paper's), "
        f"{c['rate.ado.psi']} (ado, {_x(v('rate.ado.psi'), v('paper.ado.psi'))}x) and "
        f"{c['rate.none.psi']} (none, {_x(v('rate.none.psi'), v('paper.none.psi'))}x): the "
        "paper's ado and none rows are close to the printed stage's; its designed row is "
        f"{_x(psi_min, v('paper.designed.psi'))}x below the least designed psi we find in wind "
        f"({_sig(psi_min, 2)} rad, {where}).",
        f"- **z without an observer**: {c['t4.project.none.z']} m against the paper's "
        f"{c['paper.none.z']}. Toggling the mass law alone (m_hat fixed at the true payload, "
        f"same {c['runs']} seeds) gives {c['massfixed.none.z']} m, and the composite mass law "
        f"(`printed+composite`) {c['t4.printed+composite.none.z']} m: the literal mass law "
        "(Eq. 13), whose convergence term -gamma2 m_hat |U_bar + l a|^2 is a leakage towards 0 "
        f"(rate about {c['leak_rate']} 1/s), makes the gap.",
        f"- **Body thrust**: `ado` diverges on {_of(v('body.ado.diverged'), v('body.ado.runs'))}"
        f" (the earliest at {c['body.ado.first_t']} s) and `none` on {c['body.none.diverged']} of "
        f"{c['runs']}; the designed row stays close ({c['t4.body.designed.x']} / "
        f"{c['t4.body.designed.y']} / {c['t4.body.designed.z']} m).",
        "Verdicts under project / printed / printed+composite / body, each as `VERDICT k/d "
        f"[{c['rule.level']} % Wilson interval]`: the claim holds on k of the d decided seeds "
        f"({c['runs']} wind seeds from {c['seed']} for the windy scenarios 1 and 3; Scenario 2 "
        f"is windless, {c['s2.seeds']} run):",
    ]


def _plural(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def _verdicts_s1(c: _Ctx) -> list:
    v = c.v
    und = v("v.project.s1_designed_best")["undecided"]
    body = v("v.body.s1_designed_best")
    _guard(body["undecided"] == v("runs") and v("body.ado.diverged") == v("body.ado.runs"),
           "under `body` the ranking is undecided on every seed, `ado` diverging on each")
    tuned = " / ".join(verdict_text(v(f"vt.{r}.s1_designed_best")) + (
        f" ({v(f'vt.{r}.s1_designed_best')['undecided']} undecided)"
        if v(f"vt.{r}.s1_designed_best")["undecided"] else "") for r in READINGS)
    deltas = " / ".join(c[f"tuned.{r}.ado.delta1"] for r in READINGS)
    ow, om, omp = v("obs.wind"), v("obs.mass"), v("obs.mass.printed")
    _guard(ow["ci"][1] < 0, "the wind is a cause of the observer claim (interval below 0)")
    _guard(om["effect"] > 0 and om["ci"][0] <= 0 <= om["ci"][1],
           "the fixed mass law raises the fraction, its interval touching 0")
    _guard(omp["ci"][0] > 0, "under `printed` the mass law is a cause (interval above 0)")
    _guard(all(v(f"obs.{a}")["ratio"] < 1 for a in "xy")
           and v("v.project.s1_observer_helps")["k"] < v("v.project.s1_observer_helps")["d"],
           "under `project` x and y are lower with the observer, not on every seed markedly")
    first = [
        f"- Table 4 ranking (designed best on x, y, z, psi): {c['v.project.s1_designed_best']} "
        f"({_plural(und, 'seed', 'seeds')} undecided where `none` diverged) / "
        f"{c['v.printed.s1_designed_best']} / {c['v.printed+composite.s1_designed_best']} / "
        f"{c['v.body.s1_designed_best']} (`ado` diverged on every seed). Against the tuned "
        f"`ado` (delta {deltas}): {tuned}.",
        "- \"An observer **markedly** lowers the errors\" (ado vs none, ratio < "
        f"{c['rule.markedly']} on every axis of the seed): {_four(c, 'v', 's1_observer_helps')}"
        f". Under `project` the effects are x {c['obs.x']}, y {c['obs.y']}, z {c['obs.z']} "
        f"({c['obs.pairs']} pairs): x and y are lower, not always markedly. Against the tuned "
        f"`ado` it {c['vt.project.s1_observer_helps']} and starting on the reference it "
        f"{c['sens.start on the reference.s1_observer_helps']}: the verdict depends on the "
        "baseline's tuning and on the initial condition. Factorial (project): the wind is a "
        f"cause (toggled alone {c['obs.wind']} over {ow['pairs']} seeds: without wind the claim "
        f"holds on fewer seeds); the mass law (m_hat fixed) raises the fraction by "
        f"{c['obs.mass']} ({om['pairs']} seeds), its interval touching 0, so it is not named a "
        f"cause under `project`; under `printed` it is ({c['obs.mass.printed']}, "
        f"{omp['pairs']} seeds).",
    ]
    return first + _verdicts_s1_figs(c)


def _verdicts_s1_figs(c: _Ctx) -> list:
    v = c.v
    _guard(_same(c, "v", "s1_wind_estimate", READINGS[:3]),
           "Fig. 5 has one verdict under the three commanded readings")
    comp = [r for r in READINGS if v(f"v.{r}.s2_mass_converges")["holds"] == "holds"]
    _guard(comp == ["printed+composite"], "only the composite law reproduces Fig. 6")
    _guard(v("s2.obs") == 0 and v("s2.ic") == 0,
           "neither the observers nor the initial condition changes Fig. 6")
    _guard(all(v(f"v.{r}.s2_altitude")["d"] == 0 for r in READINGS),
           "Fig. 7 is undecided under all four readings")
    _guard(v("sens.start on the reference.s2_altitude")["d"] == 1,
           "started on the reference, Fig. 7's comparator finishes (the run is decided)")
    return [
        f"- Fig. 5 (the designed observer estimates the wind better): "
        f"{c['v.project.s1_wind_estimate']} under each commanded reading on x and y; the z "
        "row is left out, being the payload weight the observer carries once m_hat has leaked "
        f"to 0 (m_L g/m_Q = {c['weight']} m/s^2), not wind. {c['v.body.s1_wind_estimate']} "
        "under `body`.",
        f"- Fig. 6 (the convergence term brings the mass error to 0; {c['s2.seeds']} run, no "
        f"wind): {_four(c, 'v', 's2_mass_converges', interval=False)}. With Eq. (13) m_hat ends "
        f"at {c['s2.m_end']} kg (true {c['s2.m_true']} kg) while the observer carries the "
        "weight; only the composite law (not the paper's) reproduces Fig. 6. Neither the "
        "observers nor the initial condition, toggled alone, changes it.",
        f"- Fig. 7 (the convergence term lowers the altitude error; {c['s2.seeds']} run): "
        f"{c.vk('v.project.s2_altitude')} under all four (without the term the loop diverges "
        f"at {c['s2.alt.t']} s). Started on the reference it "
        f"{c.vk('sens.start on the reference.s2_altitude')}: the comparator then finishes and "
        "the literal term is the worse one.",
    ]


def _verdicts_s3(c: _Ctx) -> list:
    v = c.v
    runs = v("runs")
    _guard(v("smc.fac.wind") == 0 and v("smc.fac.payload") == 0,
           "neither the wind nor the payload change toggled alone changes SMC's failure")
    _guard("smc" not in v("smc.both_off.diverged")
           and v("smc.inter.factors") == "wind x payload change",
           "with both the wind and the payload change removed SMC tracks")
    _guard(v("smc.diverged") == runs, "SMC as configured diverges on every seed")
    _guard(_same(c, "v", "s3_designed_best") and v("v.project.s3_designed_best")["d"] == 0,
           "Fig. 10 is undecided under all four readings")
    ad = v("fig10.adoa")
    return [
        f"- Fig. 9 (SMC fails when the payload changes; the designed controller and ADOA "
        f"track): {_four(c, 'v', 's3_smc_fails')}, because ADOA misses the {c['track_tol']} m "
        f"tracking threshold ({c['adoa.median']} m median, {c['adoa.diverged']} of {runs} "
        f"seeds diverged under `project`). SMC as configured (kappa {c['smc.kappa']} m/s^2) "
        f"diverges on {_of(v('smc.diverged'), runs)} (the earliest at {c['smc.first_t']} s). The "
        "factorial on SMC's failure: neither the wind nor the payload change toggled alone "
        "from the main run changes it (SMC fails with a constant payload in wind, and with "
        f"the payload change without wind, where it diverges at {c['smc.nowind_t']} s); with "
        f"both removed it tracks (interaction {c['smc.inter']}, {v('smc.inter')['pairs']} "
        "seeds): each suffices, so the payload change *is* enough to make it fail, and so is "
        f"the wind. The tuned SMC (kappa {c['smc.tuned.kappa']} m/s^2, eps "
        f"{c['smc.tuned.eps']}) does not fail: it finishes on "
        f"{_of(v('smc.tuned.pairs'), runs)} (next item).",
        f"- Fig. 10 (designed tracks better than ADOA and SMC): "
        f"{c.vk('v.project.s3_designed_best')} under all four: SMC as configured diverged on "
        "every seed, so no seed is decided (against ADOA alone the designed errors are "
        f"{ad[0]:.2f}-{ad[1]:.2f}x ADOA's on x, y, z, psi, {c['fig10.adoa.pairs']} pairs). "
        f"Against the tuned SMC it {c['vt.project.s3_designed_best']}: the designed errors "
        f"are {c['fig10.tuned.x'].replace(' [', 'x [', 1)} (x), {c['fig10.tuned.y']}x (y), "
        f"{c['fig10.tuned.z']}x (z) the tuned SMC's.",
    ] + _verdicts_s3_swing(c)


def _verdicts_s3_swing(c: _Ctx) -> list:
    v = c.v
    runs = v("runs")
    _guard(_same(c, "v", "s3_swing"), "Fig. 8 has one verdict under all four readings")
    _guard(v("fig8.payload")["ci"][0] > 0, "the factorial names the payload change for Fig. 8")
    _guard(v("vt.printed.s3_swing") == v("vt.printed+composite.s3_swing"),
           "Fig. 8 against the tuned baselines is the same under `printed` and "
           "`printed+composite`")
    tp = v("vt.project.s3_swing")
    _guard(tp["d"] == 0 and tp["undecided"] == runs,
           "the tuned ADOA diverges on every evaluation seed under `project`")
    _guard(v("adoa.cand_inf") == v("tune.budget") and v("adoa.tuned_delta")
           == v("adoa.first_delta"), "every ADOA candidate scores +inf; the first is kept")
    _guard(_same(c, "v", "s3_mass_estimate"), "Fig. 11 has one verdict under every reading")
    _guard(v("fig11.wind")["ci"][0] > 0 and not v("fig11.drag.cause"),
           "the wind, not the drag form, is the cause of Fig. 11 under `printed+composite`")
    fin = runs - v("fig8.const_smc_div")
    pu = v("vt.printed.s3_swing")["undecided"]
    return [
        f"- Fig. 8 (little swing with designed and SMC, much with ADOA): "
        f"{c['v.project.s3_swing']} under all four (the configured SMC diverges); the "
        f"factorial names the payload change (project: {c['fig8.payload']} over "
        f"{v('fig8.payload')['pairs']} seeds with a constant payload, under which the "
        f"configured SMC finishes on {fin} of {runs}). Against the tuned baselines it "
        f"{c['vt.printed.s3_swing']} under `printed` and `printed+composite` ({pu} undecided "
        f"where ADOA diverged) but is {c.vk('vt.project.s3_swing')} under `project`: there "
        f"every ADOA candidate diverged on at least {c['adoa.cand_min_div']} of the "
        f"{c['tune.n_train']} training seeds (objective +inf for all {c['adoa.cand_inf']}), "
        f"the procedure keeps the first candidate (delta {c['adoa.first_delta']}), and that "
        f"ADOA diverges on every evaluation seed; under `body` {c['vt.body.s3_swing']} "
        f"({v('vt.body.s3_swing')['undecided']} seeds undecided where the tuned ADOA "
        "diverged).",
        f"- Fig. 11 (the design estimates the payload-mass changes despite wind): "
        f"{c['v.project.s3_mass_estimate']} under every reading: m_hat goes to 0 under Eq. "
        "(13). Under `printed+composite` the factorial names the wind as the cause "
        f"({c['fig11.wind']} over {v('fig11.wind')['pairs']} seeds: without wind it holds on "
        f"every seed) and not the drag form ({c['fig11.drag']}: switching lambda V^2 to lambda "
        "V|V| leaves it failing).",
        f"- Which verdicts flip with which choice (from `project`, {c['runs']} seeds; see "
        f"`sensitivity`): {_flips(c)}.",
        f"- Runtime: `quadload reproduce` ({c['readings']} readings, {c['runs']} seeds, every "
        f"experiment) simulates {c['simulated_runs']} runs in about "
        f"{v('wall_s') / 60:.1f} min ({c['wall_s']} s wall on a shared {c['cores']}-core "
        f"machine at load average {c['load']}, when these values were written). The runs of "
        "one setup (every factorial cell, tuning candidate and sensitivity row that shares "
        "plant, wind, horizon, thrust model and start) go to the simulator as one batch and "
        "no run is simulated twice; the numbers do not depend on the batching (the JSON is "
        "bit-identical), nor, measurably, does the wall time. `--skip "
        "causes,tuning,sensitivity` leaves the experiments out. The report's `--quick` "
        "preview runs the study on a shorter horizon with fewer seeds, tunes on fewer "
        "training seeds and under the first reading only (`settings.tuned_readings`; "
        "`reproduce(tuning_readings=1)`), and says so in its Reproduction chapter.",
    ]


def _beyond(c: _Ctx) -> list:
    v = c.v
    _guard(v("box.uncertified") == 0, "every cell of the box is certified")
    _guard(v("box.sampled") < v("box.vertex") and v("box.sampled") >= v("box.cert"),
           "the sampled least damping is below the vertices' and above the certified bound")
    _guard(v("box.arg_l") not in (v("box.l_lo"), v("box.l_hi")),
           "the sampled least damping is inside the box")
    fails = (v("mc.failures.designed"), v("mc.failures.swing"))
    div = ("no divergence for either controller" if fails == (0, 0) else
           f"{fails[0]} and {fails[1]} diverged runs")
    errs = " / ".join(f"{v(f'cmp.err.{n}.swing_damping') / v(f'cmp.err.{n}.designed'):.2f}x"
                      for n in (1, 2, 3))
    return [
        "- The controller cancels the payload's reaction, so the swing mode is left almost "
        f"undamped (damping ratio about {c['swing.zeta']} at hover); Theorem 1 does not cover "
        "the swing, and gains that satisfy its conditions can destabilise it.",
        "- Beyond the paper, `swing_damping` (`quadload tune --objective swing`; the report's "
        "chapter \"Beyond the paper\"): the paper's law plus swing-angle and swing-rate "
        "feedback measured from the conical pendulum's reference swing. Gains k_angle = "
        f"{c['k_angle']} m/s^2/rad, k_rate = {c['k_rate']} m/s^2/(rad/s) give a hover swing "
        f"damping certified at least {c['box.cert']} over the whole box of payload "
        f"{c['box.m_lo']}-{c['box.m_hi']} kg and cable {c['box.l_lo']}-{c['box.l_hi']} m "
        "(`tune --objective swing --json`, `box`: a bound between grid points on the full "
        f"loop's linearisation, {c['box.cells']} cells); sampled on a {c['box.grid_m']} x "
        f"{c['box.grid_l']} grid the least is {c['box.sampled']}, inside the box (m_L = "
        f"{c['box.arg_m']} kg, l = {c['box.arg_l']} m), below the {c['box.vertex']} of the "
        f"vertices (the paper's law at the vertices: {c['box.paper']}). Scenarios 1-3 "
        "(`analysis.design.swing_compare.compare_scenarios`, each on its own seed): max swing "
        f"over the run {c['cmp.swing.designed']} -> {c['cmp.swing.swing']} rad (Scenario 3), "
        f"largest axis error {errs} the paper controller's. {c['mc.runs']} draws of payload, "
        f"cable and W20 {c['mc.w_lo']}-{c['mc.w_hi']} m/s (`quadload montecarlo --vary "
        f"wind,payload,cable,w20`, seed {c['mc.seed']}, {c['mc.t_final']} s; the same study as "
        f"the report's chapter \"Beyond the paper\"): max swing p50 {c['mc.swing.designed']} "
        f"-> {c['mc.swing.swing']} rad, max error p50 {c['mc.error.designed']} -> "
        f"{c['mc.error.swing']} m, {div}.",
    ] + _theorem(c)


def _theorem(c: _Ctx) -> list:
    v = c.v
    _guard(v("th.verdict.printed") == v("th.verdict.corrected") == "not applicable",
           "Theorem 1 is not applicable in both readings")
    _guard(v("th.reldeg") == 1, "every Dryden filter has relative degree 1")
    closed = 1 / (8 * v("th.k1_min") * v("th.m_min"))
    _guard(abs(v("th.gamma_min") - closed) <= REL_TOL * closed,
           "the sharp threshold equals 1/(8 k1_min m_min)")
    _guard(v("th.gamma_min") < v("th.gamma") < min(v("th.gamma_paper_v"), v("th.gamma_young")),
           "Table 3's gamma fails the paper-V and Young readings and passes the sharp one")
    _guard(v("th.paper_gains_satisfy"), "the paper's gains satisfy the corrected conditions")
    _guard(v("th.ubar_form") == "printed" and not v("th.acc_premise"),
           "Scenario 3's controller uses the printed U_bar; the acceleration premise fails")
    return [
        f"- Theorem 1 (`quadload theorem --json`, Scenario {c['th.scenario']}): **not "
        "applicable** to Dryden wind, in both readings. Every Dryden filter has relative "
        f"degree {c['th.reldeg']}, so the disturbance is continuous but nowhere differentiable "
        "and Assumption 4 (|d_dot| <= E) fails; the finite-difference E grows like dt^(-1/2) "
        "and measures the time step, not the wind. Corrected (k3 on the mass input, the "
        "regressor W + l a, M at the lightest payload), the sharp gain threshold over "
        "Lyapunov functions V = weighted sum of the blocks e1, e2, d_tilde (per axis) and "
        f"m_tilde is gamma > gamma_min = {c['th.gamma_min']} for Table 3 (an SDP, "
        "`corrected.gamma_min`; it equals 1/(8 k1_min m_min), checked by a second method and "
        "a grid over the weights; below it no V of that family has a negative derivative). "
        f"With the paper's V (unit weights) the exact threshold is {c['th.gamma_paper_v']} "
        f"and with fixed Young's-inequality weights {c['th.gamma_young']}, so those readings "
        f"fail Table 3's gamma = {c['th.gamma']} and the sharp one does not: the paper's gains "
        "satisfy the corrected gain conditions. Scenario 3's controller still fails the "
        "reading: its mass law uses the printed U_bar, not W + l a, and the run's premises "
        "fail (Assumption 4; the predicted payload acceleration is not the true one on the "
        "helix).",
        "- Every certificate (`theorem`, the L1/LMI bounds, `tune`) lists its premises with "
        "their values and whether each held on the run: Assumption 4 (from the wind model, "
        "and no jump of d = F_w/(m_Q + m_L) at a payload switch: a mean wind with a switch "
        "fails it), the commanded-thrust model, no actuator limit active (thrust, tilt), and "
        "for Theorem 1 the predicted payload acceleration equal to the true one. `certified` "
        "is true only when all held, else the verdict reads \"not applicable: PREMISE failed "
        "at t = ...\".",
    ] + _bounds(c)


def _bounds(c: _Ctx) -> list:
    v = c.v
    _guard(v("l1.holds") and v("l1.sim") <= v("l1.reach") <= v("l1.bound"),
           "the L1 bound holds: simulated <= reachable <= bound")
    _guard(v("sm.holds"), "the printed 2b/a holds on the smoothed-wind run")
    kdt = v("th.k3") * v("th.dt")
    ratio = v("sm.bound") / v("sm.peak")
    _guard(v("lp.upper_x") is None and v("lp.upper_y") is None, "no upper gain margin is confirmed")
    _guard(v("lp.delay") == v("lp.delays"), "the delay margin is the binding crossover's")
    return [
        "- Bounds that do hold, each checked against simulated runs built to stress it: the "
        f"per-axis L1 (impulse-response) peak bound on the corrected error model (Scenario "
        f"{c['th.scenario']} z: L1 bound {c['l1.bound']} against a simulated peak of "
        f"{c['l1.sim']} and a reachable peak of {c['l1.reach']}; the wind is held over each "
        "step, so the rate input is an impulse train and its term is the left Riemann sum of "
        f"the impulse response, k dt/(1 - e^(-k dt)) = {kdt / (1 - math.exp(-kdt)):.3f} times "
        f"the integral for d_tilde at dt = {v('th.dt') * 1e3:g} ms and k = {c['th.k3']}), the "
        "LMI invariant ellipsoid as a cross-check, an Ito mean-square bound, and a "
        f"smoothed-wind bound whose E is the {c['sm.quantile']} quantile of sup|d_dot| over "
        "the horizon (probabilistic, said so). All take their inputs from the run (after the "
        "fact). The smoothed wind (`[wind] rolloff_tau`, an extra 1/(tau s + 1) on every gust "
        "output, off by default; assumption A21) is a model where Assumption 4 holds: there "
        f"the printed 2b/a holds on the simulated run but is about {_exp(ratio, 1)} times its "
        f"peak (Scenario {c['th.scenario']}: {c['sm.bound']} against {c['sm.peak']}, "
        "`quadload theorem --json`, `dt_free.smoothed_wind.printed`), and the corrected "
        f"reading is not applicable on Scenario {c['th.scenario']} (its mass law uses the "
        "printed U_bar; the "
        "predicted payload acceleration is not the true one on the helix).",
        "- The corrected reading also needs the payload acceleration the controller predicts "
        "to be the true one (the proof has no term for the mismatch): true at hover, not on "
        "the helix, where the corrected reading is \"not applicable\" and only the L1/LMI "
        "bounds (which carry it) apply.",
        f"- Loop margins at hover (`quadload loops --json`): delay margin of U_x "
        f"{c['lp.delay']} s (the binding one of {c['lp.crossovers']} gain crossovers), disk "
        f"gain margin {c['lp.disk']} dB, lower gain margin {c['lp.lower']} dB; the upper gain "
        f"margins python-control finds at {c['lp.cand_x']} and {c['lp.cand_y']} dB are not "
        f"confirmed by closing the loop and are reported as none within +/-{c['lp.range']} dB.",
    ]


def render(values: dict) -> str:
    """The README section "What it finds" written from the facts' values.

    Parameters
    ----------
    values : dict
        Fact id -> value (:func:`extract`, or the committed ``findings_values.json``).

    Returns
    -------
    str
        The section, heading to last line, without the markers.

    Raises
    ------
    ValueError
        A statement of the text that the values contradict (named), or a verdict that
        contradicts the verdict rule.
    """
    c = _Ctx(values)
    intro, rule, t4 = _intro(c), _rule(c), _table4(c)
    items = _verdicts_s1(c) + _verdicts_s3(c) + _beyond(c)
    paras = [intro[0]] + [_wrap(p) for p in intro[1:]] + [
        "\n".join(map(_wrap, rule)), _wrap(t4[0]), "\n".join(map(_wrap, t4[1:-1])),
        _wrap(t4[-1]), "\n".join(map(_wrap, items))]
    return "\n\n".join(paras) + "\n"


# ----------------------------------------------------------------------------- readme, check
def readme_section(text: str) -> str:
    """The text between the findings markers of a README (the section without the markers).

    Parameters
    ----------
    text : str
        The README.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        The markers are missing or out of order.
    """
    i, j = text.find(START), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"README: no {START} ... {END} markers")
    return text[i + len(START):j].strip("\n") + "\n"


def write_readme(text: str, section: str) -> str:
    """``text`` with the section between the markers replaced by ``section``.

    Parameters
    ----------
    text : str
        The README.
    section : str
        :func:`render`'s output.

    Returns
    -------
    str
    """
    i, j = text.find(START), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"README: no {START} ... {END} markers")
    return text[:i + len(START)] + "\n" + section + text[j:]


#: the printed format of the numbers inside a composite fact (verdict, effect, range)
_INNER = {"verdict": "f2", "effect": "f2", "ratio_ci": "sig2", "range2": "f2", "range3f": "f3"}


def _agree(fmt: str, old, new) -> bool:
    """Whether ``new`` gives ``old``'s fact printed as ``fmt`` (module docstring: the
    tolerance): exact for int, str, bool and None; a float as printed or within ``REL_TOL``."""
    if isinstance(old, (bool, str)) or isinstance(new, (bool, str)) or old is None \
            or new is None:
        return type(old) is type(new) and old == new
    if isinstance(old, (int, float)) and isinstance(new, (int, float)):
        if isinstance(old, int) and isinstance(new, int) or fmt in ("int", "word"):
            return old == new
        a, b = float(old), float(new)
        return FORMATS[fmt](a) == FORMATS[fmt](b) or abs(a - b) <= REL_TOL * max(abs(a), abs(b))
    inner = _INNER.get(fmt, fmt)
    if isinstance(old, list) and isinstance(new, list):
        return len(old) == len(new) and all(_agree(inner, a, b) for a, b in zip(old, new))
    if isinstance(old, dict) and isinstance(new, dict):
        return set(old) == set(new) and all(_agree(inner, old[k], new[k]) for k in old)
    return False


def compare(committed: dict, fresh: dict, facts=None) -> list:
    """One line per checked fact whose fresh value does not give the committed one.

    Parameters
    ----------
    committed : dict
        Fact id -> committed value.
    fresh : dict
        Fact id -> recomputed value.
    facts : sequence of Fact, optional
        Default :data:`FACTS`.

    Returns
    -------
    list of str
        ``"ID (PATH): committed A, recomputed B"``; empty when every fact agrees.
    """
    out = []
    for f in (FACTS if facts is None else facts):
        if not f.checked:
            continue
        if f.id not in committed or f.id not in fresh:
            out.append(f"{f.id} ({f.path}): missing from the "
                       + ("committed values" if f.id not in committed else "records"))
            continue
        a, b = committed[f.id], fresh[f.id]
        if not _agree(f.fmt, a, b):
            out.append(f"{f.id} ({f.path}): committed {_show(f, a)}, recomputed {_show(f, b)}")
    return out


def _show(f: Fact, v) -> str:
    try:
        return f"{fmt_value(f, v)!s} ({json.dumps(v)})"
    except (TypeError, ValueError, KeyError, IndexError):
        return json.dumps(v)


def _load_records(folder: Path) -> dict:
    return {n: json.loads((folder / f"{n}.json").read_text()) for n in RECORDS}


def _records(args, log) -> dict:
    if args.records:
        return _load_records(Path(args.records))
    rec = compute_records(log=log)
    if args.save_records:
        d = Path(args.save_records)
        d.mkdir(parents=True, exist_ok=True)
        for n, r in rec.items():
            (d / f"{n}.json").write_text(json.dumps(r) + "\n")
    return rec


def _commands() -> dict:
    out = {}
    for n, spec in RECORDS.items():
        if isinstance(spec, list):
            out[n] = "quadload " + " ".join(spec)
        elif isinstance(spec, str):
            out[n] = "quadload " + " ".join(_mc_args(spec))
    out["swing_compare"] = "analysis.design.swing_compare.compare_scenarios()"
    out["settings"] = "the toolkit's declared settings (analysis/report/findings.py)"
    return out


def _write(values: dict) -> None:
    from quadload.io import atomic_path

    section = render(values)  # a contradicted statement stops here, before any file changes
    doc = {"about": "The facts of the README section 'What it finds', read from the records "
                    "(python -m analysis.report.findings --write; --check recomputes them).",
           "commands": _commands(), "values": values}
    with atomic_path(VALUES_PATH) as tmp:
        Path(tmp).write_text(json.dumps(doc, indent=1) + "\n")
    text = write_readme(README_PATH.read_text(), section)
    with atomic_path(README_PATH) as tmp:
        Path(tmp).write_text(text)


def main(argv=None) -> int:
    """``python -m analysis.report.findings --write | --check``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 every fact agrees (``--check``) or the files were written (``--write``); 1 a
        mismatch (one line each on stdout); 2 bad arguments.
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m analysis.report.findings",
                                 description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true",
                      help="recompute the records, store the facts, rewrite the README section")
    mode.add_argument("--check", action="store_true",
                      help="recompute the records and compare with the committed facts")
    ap.add_argument("--records", help="folder of NAME.json records to read instead of "
                                      "computing them")
    ap.add_argument("--save-records", help="folder to store the computed records in")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    t0 = time.perf_counter()

    def log(m):
        print(f"findings: {m}", file=sys.stderr)

    if args.check:
        committed = json.loads(VALUES_PATH.read_text())["values"]
        bad = []
        if readme_section(README_PATH.read_text()) != render(committed):
            bad.append("README.md: the section between the findings markers is not the "
                       "rendering of the committed values (run --write)")
        rec = _records(args, log)
        fresh = {}
        for f in FACTS:
            try:
                fresh[f.id] = resolve(rec, f.path)
            except KeyError as exc:  # named, as a mismatch
                bad.append(f"{f.id}: does not resolve on the records ({exc})")
        bad += [b for b in compare(committed, fresh) if "missing from the records" not in b]
        for line in bad:
            print(line)
        log(f"{len(bad)} mismatch(es) over {sum(f.checked for f in FACTS)} checked facts, "
            f"{time.perf_counter() - t0:.0f} s")
        return 1 if bad else 0
    _write(extract(_records(args, log)))
    log(f"wrote {VALUES_PATH.name} and README.md ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
