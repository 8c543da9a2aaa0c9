"""The README section "What it finds" is the rendering of facts read from the records
(:mod:`analysis.report.findings`): the committed section is exactly the rendering of the
committed values, every fact's path resolves on real records of the commands (short runs), the
checker names a planted wrong value and passes the true ones, and the verdict formatter prints
what the verdict rule decides, with the Wilson interval of its closed form.

The full recomputation at the README's settings is ``python -m analysis.report.findings
--check`` (CI); here the records are short runs of the same commands and functions."""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import re

import pytest

from analysis.report import findings as F

COMMITTED = json.loads(F.VALUES_PATH.read_text())["values"]
Z95 = 1.959963984540054  # standard normal 0.975 quantile

#: facts a short horizon cannot give: times and counts of divergences that happen after 11 s
#: (the earliest SMC divergence is past 12 s, the windless ones past 16 s); the full check
#: resolves them on the 40 s runs
LATE = {"body.ado.first_t", "s2.alt.t", "smc.first_t", "smc.nowind_t", "fig8.const_smc_div"}


def _cli(args) -> dict:
    from quadload.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(args) == 0
    return json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def records():
    """Real records, short: the study under one reading on 1 seed to 11 s (tuning on 1
    training seed), Theorem 1 on a 3 s run, the loops at hover, Monte Carlo of 2 draws, the
    scenario comparison to 11 s; the swing design is the stored one (tests/test_swing_report.py
    checks that a fresh synthesis gives it)."""
    from analysis.design.swing_compare import compare_scenarios
    from analysis.design.swing_study import load_design
    from analysis.study.reproduce import reproduce
    from quadload.records import jsonable

    mc = ["montecarlo", "--runs", "2", "--t-final", "11", "--window", "10", "11",
          "--scenario", "3", "--vary", "wind,payload,cable,w20", "--json", "--quiet",
          "--controller"]
    return {
        "reproduce": jsonable(reproduce(["project"], runs=1, seed=1, t_final=11.0,
                                        tuning_seeds=1)),
        "theorem": _cli(["theorem", "--t-final", "3", "--json"]),
        "loops": _cli(["loops", "--json"]),
        "tune": load_design()["tune"],
        "mc_designed": _cli(mc + ["designed"]), "mc_swing": _cli(mc + ["swing_damping"]),
        "swing_compare": jsonable({n: {k: v for k, v in s.items() if k != "result"}
                                   for n, s in compare_scenarios(t_final=11.0).items()}),
        "settings": F._settings_record(),
    }


def _project_only(path: str) -> str:
    """The short study runs one reading: every reading's path read on it."""
    return re.sub(r"readings\.(printed\+composite|printed|body)\.", "readings.project.", path)


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _typed(fact, v) -> bool:
    """The value has the type its format prints."""
    num = _num
    if fact.fmt == "verdict":
        return (set(v) == {"holds", "k", "d", "undecided", "ci"}
                and v["holds"] in ("holds", "partly", "does not hold", "undecided")
                and all(isinstance(v[k], int) for k in ("k", "d", "undecided"))
                and (v["ci"] is None) == (v["d"] == 0))
    if fact.fmt in ("effect", "ratio_ci"):
        return num(v.get("effect", v.get("ratio"))) and len(v["ci"]) == 2 \
            and isinstance(v["pairs"], int)
    if fact.fmt in ("range2", "range3f"):
        return len(v) == 2 and all(map(num, v)) and v[0] <= v[1]
    if fact.fmt in ("int", "word"):
        return isinstance(v, int) and not isinstance(v, bool)
    if fact.fmt == "names":
        return isinstance(v, list) and all(isinstance(x, str) for x in v)
    if fact.fmt in ("bool", "str"):
        return isinstance(v, {"bool": bool, "str": str}[fact.fmt])
    if fact.fmt == "none":
        return v is None or num(v)
    return num(v)


# ----------------------------------------------------------------------------- (a) identity
def test_the_readme_section_is_the_rendering_of_the_committed_values():
    section = F.readme_section(F.README_PATH.read_text())
    assert section == F.render(COMMITTED)
    assert section.startswith("## What it finds")
    assert "python -m analysis.report.findings --check" in " ".join(section.split())


def test_every_committed_value_has_its_formats_type():
    assert set(COMMITTED) == {f.id for f in F.FACTS}
    bad = [f.id for f in F.FACTS if not _typed(f, COMMITTED[f.id])]
    assert not bad, bad


# ----------------------------------------------------------------------------- (b) paths
def test_every_path_resolves_on_real_records_with_its_formats_type(records):
    failed, typed = {}, []
    for f in F.FACTS:
        try:
            v = F.resolve(records, _project_only(f.path))
        except KeyError as exc:
            failed[f.id] = str(exc)
            continue
        if not _typed(f, v):
            typed.append((f.id, v))
        F.fmt_value(f, v)  # every value prints
    assert set(failed) <= LATE, {k: v for k, v in failed.items() if k not in LATE}
    assert all(m.strip("\"'").startswith("reproduce:") for m in failed.values())
    assert not typed, typed
    assert len(F.FACTS) - len(failed) > 250


def test_a_late_fact_fails_on_the_short_run_only_for_want_of_a_divergence(records):
    """The facts the short records cannot give are divergence times or counts; their paths
    resolve up to the list or table of divergences, which is there and empty of the run."""
    r = records["reproduce"]["readings"]["project"]
    s3 = next(c for c in r["claims"] if c["id"] == "s3_smc_fails")
    assert s3["parts"][0]["stats"]["smc"]["diverged_at"] == []
    cells = r["factorial"]["3"]["cells"]
    assert all("smc" not in c["divergences"] for c in cells)


def test_a_path_that_the_record_lacks_is_named():
    rec = {"r": {"a": [{"id": "x", "v": 1.5}, {"id": "y", "v": 2.5}], "t": ["diverged at 3 s",
                                                                         "diverged at 1.5 s"]}}
    assert F.resolve(rec, "r:a[id=y].v") == 2.5
    assert F.resolve(rec, "r:a[*].v@max") == 2.5
    assert F.resolve(rec, "r:a[?id=x].v") == [1.5]
    assert F.resolve(rec, "r:t@first_t") == 1.5
    for bad in ("r:a[id=z].v", "r:a[2]", "r:b", "q:a"):
        with pytest.raises(KeyError, match=re.escape(bad)):
            F.resolve(rec, bad)


# ----------------------------------------------------------------------------- (c) checker
def test_the_true_values_pass_the_check():
    assert F.compare(COMMITTED, copy.deepcopy(COMMITTED)) == []


@pytest.mark.parametrize("fid,change", [
    ("l1.bound", lambda v: v * 1.01),  # 754 -> 761
    ("t4.project.designed.x", lambda v: v + 0.001),  # 0.058 -> 0.059
    ("runs", lambda v: v + 1),
    ("v.project.s1_observer_helps", lambda v: {**v, "holds": "holds"}),
    ("v.project.s1_designed_best", lambda v: {**v, "k": v["k"] - 1}),
    ("obs.x", lambda v: {**v, "ci": [v["ci"][0], v["ci"][1] * 1.05]}),
    ("th.paper_gains_satisfy", lambda v: not v),
    ("lp.upper_x", lambda v: 61.0),
])
def test_a_planted_wrong_value_is_reported_naming_the_fact(fid, change):
    fresh = copy.deepcopy(COMMITTED)
    fresh[fid] = change(fresh[fid])
    out = F.compare(COMMITTED, fresh)
    assert len(out) == 1 and out[0].startswith(fid + " ("), out


def test_the_tolerance_is_the_printed_digits_or_a_millionth():
    """A change below the printed digits passes; a value on a rounding boundary that moves by
    less than 1e-6 relative passes although its printed digit flips; a larger move fails."""
    f = next(f for f in F.FACTS if f.id == "lp.delay")  # printed at two significant digits
    v = COMMITTED[f.id]
    assert F._agree(f.fmt, v, v * (1 + 1e-3)) and F.fmt_value(f, v * 1.001) == F.fmt_value(f, v)
    edge = 0.0675
    assert F.fmt_value(f, edge * (1 - 1e-9)) != F.fmt_value(f, edge * (1 + 1e-9))
    assert F._agree(f.fmt, edge * (1 - 1e-9), edge * (1 + 1e-9))
    assert not F._agree(f.fmt, 0.0674, 0.0676)
    assert not F._agree("int", 20, 21) and not F._agree("sig2", None, 0.1)
    assert not F._agree("bool", True, 1)


def test_a_record_that_contradicts_a_statement_stops_the_rendering():
    bad = copy.deepcopy(COMMITTED)
    bad["box.uncertified"] = 3
    with pytest.raises(ValueError, match="every cell of the box is certified"):
        F.render(bad)
    bad = copy.deepcopy(COMMITTED)
    bad["v.project.s1_observer_helps"]["holds"] = "holds"  # 11/19 cannot hold
    with pytest.raises(ValueError, match="contradicts the verdict rule"):
        F.render(bad)


def test_the_check_command_names_mismatches_and_exits_1(tmp_path, capsys, records):
    """``--check`` on records that give other values (the short runs) exits 1 with one line
    per differing or unresolved fact; on records that give the committed values it exits 0
    and prints nothing (``--write`` is not run here: it rewrites the README)."""
    for name, r in records.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(r))
    assert F.main(["--check", "--records", str(tmp_path)]) == 1
    lines = capsys.readouterr().out.splitlines()
    ids = {next(f.id for f in F.FACTS if ln.startswith((f.id + " (", f.id + ":")))
           for ln in lines}
    assert {"runs", "smc.first_t", "t4.printed.designed.x"} <= ids, lines[:5]
    assert not any(ln.startswith("README.md") for ln in lines)
    assert len(lines) == len(ids)  # one line per fact


def test_the_check_command_passes_when_the_records_give_the_committed_values(
        tmp_path, capsys, monkeypatch, records):
    for name, r in records.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(r))
    monkeypatch.setattr(F, "resolve", lambda rec, path: COMMITTED[_ID[path]])
    assert F.main(["--check", "--records", str(tmp_path)]) == 0
    assert capsys.readouterr().out == ""
    assert F.main(["--frobnicate"]) == 2


_ID = {f.path: f.id for f in F.FACTS}


# ----------------------------------------------------------------------------- (d) verdicts
def _rule(k: int, d: int) -> str:
    if d == 0:
        return "UNDECIDED"
    return "HOLDS" if k / d >= 0.8 else ("DOES NOT HOLD" if k / d <= 0.2 else "PARTLY")


def _wilson(k: int, n: int) -> tuple:
    p = k / n
    den = 1 + Z95 ** 2 / n
    mid = (p + Z95 ** 2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n)) / den
    return mid - half, mid + half


@pytest.mark.parametrize("k,d,u", [(19, 19, 1), (16, 20, 0), (4, 20, 0), (5, 20, 0),
                                   (15, 20, 0), (4, 18, 2), (0, 0, 20), (1, 1, 0), (0, 1, 0),
                                   (11, 19, 1)])
def test_the_verdict_formatter_prints_the_rules_verdict(k, d, u):
    """Per-seed outcomes built by hand go through the project's verdict rule
    (:func:`analysis.study.claims.verdict`); the printed text is the thresholds' word of k/d
    (0.8 and 0.2, as declared) with the Wilson interval of its closed form."""
    from analysis.study.claims import verdict

    per_seed = ["won"] * k + ["lost"] * (d - k) + ["comparator diverged"] * u
    part = {"label": "p", "per_seed": per_seed, "comparator_diverged": []}
    v = F.resolve({"r": verdict([part], list(range(len(per_seed))))}, "r:@verdict")
    text = F.verdict_text(v)
    want = f"{_rule(k, d)} {k}/{d}"
    if d:
        lo, hi = _wilson(k, d)
        want += f" [{lo:.2f}, {hi:.2f}]"
    assert text == want
    assert F.verdict_text(v, interval=False) == f"{_rule(k, d)} {k}/{d}"
    assert v["undecided"] == u


def test_the_verdict_formatter_refuses_a_word_the_rule_does_not_give():
    with pytest.raises(ValueError):
        F.verdict_text({"holds": "holds", "k": 4, "d": 18, "undecided": 2, "ci": [0.1, 0.4]})
    with pytest.raises(ValueError):
        F.verdict_text({"holds": "undecided", "k": 1, "d": 1, "undecided": 0, "ci": [0.2, 1]})
