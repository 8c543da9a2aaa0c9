"""Verdict logic on hand-built run summaries: holds / partly / does not hold / comparator
diverged / seed-dependent, the corrected claims, and stats that never turn a divergence into a
number."""

import json

import pytest

from analysis.claims import (
    RunSet,
    claims_from_runsets,
    compare_part,
    condition_part,
    stat,
    verdict,
)


def ok(x=0.1, y=0.1, z=0.1, psi=0.01, **extra):
    s = {"status": "finished", "reason": "finished", "t_end_s": 40.0,
         "max_abs_error": {"x": x, "y": y, "z": z, "psi": psi},
         "max_swing_rad": {"alpha": 0.1, "beta": 0.1}}
    s.update(extra)
    return s


def div(t=19.3):
    return {"status": "diverged", "reason": f"diverged: angle limit reached at t = {t:.4f} s",
            "t_end_s": t, "max_abs_error": {"x": 0.0, "y": 0.0, "z": 0.0, "psi": 0.0},
            "max_swing_rad": {"alpha": 0.0, "beta": 0.0}}


def _by(name):
    return {c["id"]: c for c in name}


def s1(designed, ado, none, seeds=None):
    seeds = seeds or list(range(len(designed)))
    return RunSet(seeds=seeds, runs={"designed": designed, "ado": ado, "none": none},
                  info={"number": 1, "masses": [1.5], "m_q": 1.8, "g": 9.81})


def test_holds_partly_does_not_hold():
    a = [ok(0.1, 0.1, 0.1, 0.01)] * 3
    worse = [ok(1.0, 1.0, 1.0, 0.1)] * 3
    c = _by(claims_from_runsets(s1(a, worse, worse)))["s1_designed_best"]
    assert c["holds"] == "holds" and c["holds_fraction"] == 1.0 and c["seeds"] == 3
    assert not c["seed_dependent"]
    # designed worse on psi only: 6 of 8 comparisons won -> partly, never collapsed into holds
    a_psi = [ok(0.1, 0.1, 0.1, 1.0)] * 3
    c = _by(claims_from_runsets(s1(a_psi, worse, worse)))["s1_designed_best"]
    assert c["holds"] == "partly" and c["holds_fraction"] == 0.0
    c = _by(claims_from_runsets(s1(worse, a, a)))["s1_designed_best"]
    assert c["holds"] == "does not hold" and c["holds_fraction"] == 0.0


def test_a_diverged_comparator_is_never_a_win():
    # Scenario 2 as the project finds it: the comparator diverges; the old logic scored it +inf
    rs = RunSet(seeds=[1, 2], runs={"with_convergence": [ok(z=5.0)] * 2,
                                    "without_convergence": [div(16.87), div(17.0)]},
                info={"number": 2, "masses": [1.5, 1.0, 0.5]})
    c = _by(claims_from_runsets(rs))["s2_altitude"]
    assert c["holds"] == "comparator diverged"
    assert c["holds_fraction"] is None
    assert [d["t_s"] for d in c["comparator_diverged"]] == [16.87, 17.0]
    assert "comparator diverged" in c["evidence"] and "16.87" in c["evidence"]
    # the diverged run's metrics (0.0 in its summary) never appear as numbers
    st = c["parts"][0]["stats"]["without_convergence"]
    assert st["median"] is None and st["diverged"] == 2
    assert st["diverged_at"][0] == "diverged at 16.87 s (angle limit reached)"
    assert "0.0000" not in c["evidence"] and "inf" not in c["evidence"]


def test_verdict_rests_on_the_comparisons_that_remain():
    # none diverges on every seed: the verdict rests on designed vs ado alone
    a = [ok(0.1, 0.1, 0.1, 0.01)] * 2
    worse = [ok(1.0, 1.0, 1.0, 0.1)] * 2
    c = _by(claims_from_runsets(s1(a, worse, [div(5.0), div(6.0)])))["s1_designed_best"]
    assert c["holds"] == "holds"
    assert sum(p["outcome"] == "comparator diverged" for p in c["parts"]) == 4
    assert len(c["comparator_diverged"]) == 8  # 4 comparisons x 2 seeds, each with its time
    # a comparator that diverges on one seed only: that seed is excluded, the others decide
    p = compare_part("x", "a", [ok(x=0.1), ok(x=0.1), ok(x=0.1)], "b",
                     [div(3.0), ok(x=1.0), ok(x=1.0)], lambda s: s["max_abs_error"]["x"],
                     [7, 8, 9])
    assert p["per_seed"] == ["comparator diverged", "won", "won"] and p["outcome"] == "won"
    assert p["comparator_diverged"] == [{"controller": "b", "seed": 7, "t_s": 3.0,
                                         "reason": "diverged: angle limit reached at t = "
                                                   "3.0000 s"}]
    # a diverged subject loses, whatever its (meaningless) metric says
    p = compare_part("x", "a", [div(2.0)], "b", [ok(x=1.0)],
                     lambda s: s["max_abs_error"]["x"], [1])
    assert p["outcome"] == "lost"


def test_seed_dependent_ranking_is_flagged():
    # ado beats none on x on 3 seeds of 5, loses on 2 (the x ranking flips with the seed)
    xs_ado = [0.5, 0.5, 0.5, 2.0, 2.0]
    ado = [ok(x=v, y=0.5, z=0.1) for v in xs_ado]
    none = [ok(x=1.0, y=1.0, z=1.0)] * 5
    c = _by(claims_from_runsets(s1([ok()] * 5, ado, none)))["s1_observer_helps"]
    assert c["holds"] == "holds"  # the x comparison is won on the majority of seeds
    assert c["seed_dependent"] is True
    assert c["per_seed_verdicts"] == ["holds", "holds", "holds", "partly", "partly"]
    assert c["holds_fraction"] == pytest.approx(0.6)
    assert "SEED-DEPENDENT" in c["evidence"]
    # a tie of decided seeds is lost, not won
    p = compare_part("x", "a", [ok(x=1), ok(x=3)], "b", [ok(x=2), ok(x=2)],
                     lambda s: s["max_abs_error"]["x"], [1, 2])
    assert p["outcome"] == "lost"


def test_stat_median_band_and_divergence():
    runs = [ok(x=v) for v in (1.0, 2.0, 3.0, 4.0)] + [div(12.5)]
    st = stat(runs, lambda s: s["max_abs_error"]["x"])
    assert st["median"] == 2.5 and st["finished"] == 4 and st["diverged"] == 1
    assert st["p5"] == pytest.approx(1.15) and st["p95"] == pytest.approx(3.85)
    assert st["diverged_at"] == ["diverged at 12.5 s (angle limit reached)"]
    assert stat([div()], lambda s: 0.0)["median"] is None


def test_verdict_with_only_conditions_and_json_strict():
    parts = [condition_part("tracks", "a", [ok(), div()], lambda s: 0.1, lambda v: v < 0.2,
                            False, [1, 2])]
    v = verdict(parts, [1, 2])
    assert parts[0]["outcome"] == "lost"  # won on 1 of 2 seeds is a tie: lost
    assert v["holds"] == "does not hold" and v["holds_fraction"] == 0.5
    assert v["per_seed_verdicts"] == ["holds", "does not hold"] and v["seed_dependent"]
    json.dumps(v, allow_nan=False)


def test_smc_claim_needs_the_constant_payload_control_to_blame_the_payload():
    track = [ok(0.05, 0.05, 0.05)] * 2
    rs = RunSet(seeds=[1, 2], runs={"designed": track, "adoa": track,
                                    "smc": [div(19.3), div(19.4)]},
                info={"number": 3, "masses": [1.5, 1.0, 0.5], "switch_times": [10.0, 20.0]})
    c = _by(claims_from_runsets(rs))["s3_smc_fails"]
    assert c["holds"] == "holds"  # without the control nothing contradicts it
    const = RunSet(seeds=[1, 2], runs={"smc": [div(19.3), div(19.3)]},
                   info={"number": 3, "masses": [1.5]})
    c = _by(claims_from_runsets(rs, {"smc_constant_payload": const}))["s3_smc_fails"]
    assert c["holds"] == "partly"
    assert "smc_constant_payload" in c["controls"] and "constant payload too" in c["why"]
    const_ok = RunSet(seeds=[1, 2], runs={"smc": track}, info={"number": 3, "masses": [1.5]})
    c = _by(claims_from_runsets(rs, {"smc_constant_payload": const_ok}))["s3_smc_fails"]
    assert c["holds"] == "holds"
    # Fig. 10 against a diverged SMC: its comparisons are excluded, ADOA's decide
    c = _by(claims_from_runsets(rs))["s3_designed_best"]
    assert c["holds"] == "does not hold"  # designed ties ADOA exactly: never a win
    assert all(p["outcome"] == "comparator diverged" for p in c["parts"]
               if p["comparator"] == "smc")


def test_fig11_mass_claim_and_wind_estimate_correction():
    me = lambda v: {"mass_estimate_error": {"final": v, "max_after_switch": v, "after_s": 22.0}}  # noqa: E731
    good = [ok(**me(0.01))] * 2
    bad = [ok(**me(0.5))] * 2
    info = {"number": 3, "masses": [1.5, 1.0, 0.5], "switch_times": [10.0, 20.0]}
    for runs, want in ((good, "holds"), (bad, "does not hold")):
        rs = RunSet(seeds=[1, 2], runs={"designed": runs, "adoa": good, "smc": good}, info=info)
        assert _by(claims_from_runsets(rs))["s3_mass_estimate"]["holds"] == want
    # Fig. 5: the z row (the payload weight the observer carries) is left out and said so
    d = {"disturbance_estimate_rms_error": {"x": 0.1, "y": 0.1, "z": 8.175}}
    a = {"disturbance_estimate_rms_error": {"x": 0.5, "y": 0.5, "z": 0.2}}
    c = _by(claims_from_runsets(s1([ok(**d)] * 2, [ok(**a)] * 2, [ok()] * 2)))["s1_wind_estimate"]
    assert c["holds"] == "holds" and [p["label"].split()[0] for p in c["parts"]] == ["x", "y"]
    assert "8.175" in c["correction"]
