"""The "Beyond the paper" chapter's plant-level part: its record and its blocks."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.report.beyond import level_blocks
from analysis.study.claims import check_claims
from analysis.study.levels import levels_record, toss_record
from quadload.scenarios import builtin_scenario, controller_summary, run_scenario

T_FINAL = 11.0  # the windows start at 10 s


@pytest.fixture(scope="module")
def record():
    return levels_record(seed=1, runs=1, t_final=T_FINAL)


def test_record_is_the_scenario_run_on_each_level_with_the_claims_rule(record):
    sc = builtin_scenario(3)
    sc = sc.with_overrides(plant=sc.plant.replace(level="rotors"))
    run = run_scenario(sc, seeds=[1], t_final=T_FINAL)
    entry = record["scenarios"][3]
    for name in run.names:
        s = controller_summary(run, run.runs_of(name)[0])
        cell = entry["table"]["rotors"][name]["first_seed"]
        assert cell["status"] == s["status"]
        if s["status"] == "finished":
            assert cell["max_abs_error"] == s["max_abs_error"]
    assert [c["holds"] for c in entry["claims"]["rotors"]] == [c["holds"] for c in
                                                                check_claims(run)]
    # the levels differ: the body-z thrust couples the attitude into the translation
    e = {lv: entry["table"][lv]["designed"]["first_seed"]["max_abs_error"]["x"]
         for lv in ("paper", "rigid")}
    assert e["paper"] != e["rigid"]


def test_blocks_are_valid_tables_and_a_figure(record):
    toss = toss_record(t_final=1.0)
    assert toss["min_tension"] >= 0.0 and toss["transitions"]
    bl = level_blocks(record, toss)
    kinds = [x["kind"] for x in bl]
    assert kinds.count("table") == 4 and kinds[-1] == "figure"
    fig = bl[-1]["make"]()
    assert len(fig.axes) == 2
    t4 = [x for x in bl if x["kind"] == "table"][:3]
    for tab, entry in zip(t4, record["scenarios"].values()):
        assert len(tab["rows"]) == len(entry["controllers"]) * len(record["levels"])
    # a diverged run is a diverged cell, never a number
    for entry in record["scenarios"].values():
        for cells in entry["table"].values():
            for c in cells.values():
                if c["first_seed"]["status"] != "finished":
                    assert c["first_seed"]["max_abs_error"] is None
    assert np.isfinite(record["t_final_s"])


def test_claims_table_prints_each_verdict_with_the_k_of_d_it_comes_from(record):
    """Read back from the rendered table: each verdict cell is the rule's verdict of the k/d
    printed beside it (a cell reading HOLDS 2/3 would contradict the 0.8 threshold), and d is
    never more than the seeds run."""
    from analysis.study.claims import fraction_label

    bl = level_blocks(record, toss_record(t_final=1.0))
    table = [x for x in bl if x["kind"] == "table"][3]
    n_seeds = len(record["seeds"]) if "seeds" in record else None
    checked = 0
    for row in table["rows"]:
        for verdict, kd in zip(row[1::2], row[2::2]):
            text = verdict["text"] if isinstance(verdict, dict) else str(verdict)
            if kd == "-":
                assert text == "UNDECIDED"
                continue
            k, d = (int(v) for v in kd.split("/"))
            assert 0 <= k <= d and (n_seeds is None or d <= n_seeds)
            assert text == fraction_label(k / d).upper(), (row[0], text, kd)
            checked += 1
    assert checked > 0


def test_the_windless_scenario_runs_once_on_every_level_and_its_claims_rest_on_one_run():
    """Scenario 2 has no wind: its runs are the same on every seed, so the levels' record runs
    it once (as the scenario chapters do) and its claims count one run, while the windy
    scenarios run on every seed asked for; its table's caption says one run, not seeds."""
    rec = levels_record(seed=1, runs=2, t_final=T_FINAL, levels=("paper",))
    for n, entry in rec["scenarios"].items():
        want = 1 if n == 2 else 2
        assert entry["windless"] == (n == 2)
        assert {c["runs"] for c in entry["table"]["paper"].values()} == {want}, n
        assert {c["seeds"] for c in entry["claims"]["paper"]} == {want}, n
    caps = [bl["caption"] for bl in level_blocks(rec, toss_record(t_final=0.5))
            if bl["kind"] == "table"
            and bl["caption"].startswith("Scenario 2")]
    assert caps and "one (windless, deterministic) run" in caps[0] and "seeds" not in caps[0]
