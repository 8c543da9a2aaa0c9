"""Verdict logic on hand-built run summaries: the one verdict rule (holds / partly / does not
hold / undecided from the fraction of decided seeds, with its interval), a diverged subject that
always loses, effects with bootstrap intervals, factorial causes, the corrected claims, and stats
that never turn a divergence into a number."""

import json

import numpy as np
import pytest

from analysis.study.claims import (
    VERDICT_RULE,
    RunSet,
    claims_from_runsets,
    compare_part,
    condition_part,
    effect,
    factorial_causes,
    stat,
    verdict,
    wilson_interval,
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
    assert not c["seed_dependent"] and c["undecided"] == 0
    # designed worse on psi on every seed: a part lost on each seed -> does not hold there
    a_psi = [ok(0.1, 0.1, 0.1, 1.0)] * 3
    c = _by(claims_from_runsets(s1(a_psi, worse, worse)))["s1_designed_best"]
    assert c["holds"] == "does not hold" and c["holds_fraction"] == 0.0
    assert c["per_seed_verdicts"] == ["does not hold"] * 3
    c = _by(claims_from_runsets(s1(worse, a, a)))["s1_designed_best"]
    assert c["holds"] == "does not hold" and c["holds_fraction"] == 0.0
    # holds on 3 of 5 seeds: between the thresholds -> partly; the label is the fraction's
    d = [ok(0.1, 0.1, 0.1, 0.01)] * 3 + [ok(2.0, 2.0, 2.0, 0.2)] * 2
    c = _by(claims_from_runsets(s1(d, [ok(1.0, 1.0, 1.0, 0.1)] * 5, [ok(1.0, 1.0, 1.0, 0.1)] * 5)))
    c = c["s1_designed_best"]
    assert c["holds"] == "partly" and c["holds_fraction"] == pytest.approx(0.6)
    assert c["headline"].startswith("PARTLY on 3/5 decided seeds")


def _x(s):
    return s["max_abs_error"]["x"]


def test_a_diverged_subject_loses_whatever_the_comparator_did():
    # subject diverged first, subject diverged second (both diverged), comparator finished
    for sa, sb in ((div(2.0), div(5.0)), (div(5.0), div(2.0)), (div(2.0), ok(x=1.0))):
        p = compare_part("x", "a", [sa], "b", [sb], _x, [1])
        assert p["per_seed"] == ["lost"], (sa["t_end_s"], sb["t_end_s"])
        v = verdict([p], [1])
        assert v["holds"] == "does not hold" and v["undecided"] == 0
    # the other direction: a finished subject against a diverged comparator is undecided
    p = compare_part("x", "a", [ok(x=9.0)], "b", [div(3.0)], _x, [7])
    assert p["per_seed"] == ["comparator diverged"] and p["outcome"] == "undecided"
    assert p["comparator_diverged"] == [{"controller": "b", "seed": 7, "t_s": 3.0,
                                         "reason": "diverged: angle limit reached at t = "
                                                   "3.0000 s"}]
    # a gale in which the designed controller diverges on every seed: the ranking does not hold
    c = _by(claims_from_runsets(s1([div(4.0)] * 3, [div(6.0)] * 3, [ok()] * 3)))
    assert c["s1_designed_best"]["holds"] == "does not hold"


def test_a_diverged_comparator_is_never_a_win():
    # Scenario 2 as the project finds it: the comparator diverges on every seed
    rs = RunSet(seeds=[1, 2], runs={"with_convergence": [ok(z=5.0)] * 2,
                                    "without_convergence": [div(16.87), div(17.0)]},
                info={"number": 2, "masses": [1.5, 1.0, 0.5]})
    c = _by(claims_from_runsets(rs))["s2_altitude"]
    assert c["holds"] == "undecided" and c["decided"] == 0 and c["undecided"] == 2
    assert c["holds_fraction"] is None and c["holds_fraction_ci"] is None
    assert [d["t_s"] for d in c["comparator_diverged"]] == [16.87, 17.0]
    assert "UNDECIDED" in c["headline"] and "16.87" in c["evidence"]
    # the diverged run's metrics never appear as numbers
    st = c["parts"][0]["stats"]["without_convergence"]
    assert st["median"] is None and st["diverged"] == 2
    assert st["diverged_at"][0] == "diverged at 16.87 s (angle limit reached)"
    assert "0.0000" not in c["evidence"] and "inf" not in c["evidence"]
    assert c["effects"][0]["ratio"] is None and c["effects"][0]["pairs"] == 0


def test_all_comparators_diverged_is_not_a_clean_holds():
    # designed beats ado on every seed, none diverges on every seed: no seed is decided
    a = [ok(0.1, 0.1, 0.1, 0.01)] * 2
    worse = [ok(1.0, 1.0, 1.0, 0.1)] * 2
    c = _by(claims_from_runsets(s1(a, worse, [div(5.0), div(6.0)])))["s1_designed_best"]
    assert c["holds"] == "undecided" and c["per_seed_verdicts"] == [None, None]
    assert len(c["comparator_diverged"]) == 8  # 4 comparisons x 2 seeds, each with its time
    # one seed's comparator diverged: counted and shown in the headline, the rest decide
    c = _by(claims_from_runsets(s1(a * 2, worse * 2, [div(5.0)] + [worse[0]] * 3)))
    c = c["s1_designed_best"]
    assert c["holds"] == "holds" and (c["decided"], c["undecided"]) == (3, 1)
    assert "1 of 4 undecided" in c["headline"]
    # ... but a lost part on that seed decides it: the claim does not hold there
    c = _by(claims_from_runsets(s1([ok(0.1, 0.1, 0.1, 0.5)] + a, worse[:1] * 3,
                                   [div(5.0)] + worse)))["s1_designed_best"]
    assert c["per_seed_verdicts"][0] == "does not hold"


def test_ties_and_markedly():
    # a tie is lost, in both orders
    for xa, xb in ((1.0, 1.0), (2.0, 2.0)):
        assert compare_part("x", "a", [ok(x=xa)], "b", [ok(x=xb)], _x, [1])["per_seed"] == \
            ["lost"]
    # ratio 0.9: smaller, but not markedly smaller (threshold 0.8); ratio 0.7: markedly
    assert compare_part("x", "a", [ok(x=0.9)], "b", [ok(x=1.0)], _x, [1])["per_seed"] == ["won"]
    assert compare_part("x", "a", [ok(x=0.9)], "b", [ok(x=1.0)], _x, [1],
                        threshold=0.8)["per_seed"] == ["lost"]
    assert compare_part("x", "a", [ok(x=0.7)], "b", [ok(x=1.0)], _x, [1],
                        threshold=0.8)["per_seed"] == ["won"]
    # the observer claim uses the declared "markedly": ado at 0.9 x none's errors loses
    c = _by(claims_from_runsets(s1([ok()] * 2, [ok(0.9, 0.9, 0.9)] * 2, [ok(1.0, 1.0, 1.0)] * 2)))
    c = c["s1_observer_helps"]
    assert c["holds"] == "does not hold"
    assert c["verdict_rule"]["markedly"] == VERDICT_RULE["markedly"] == 0.8
    assert all(e["ratio"] == pytest.approx(0.9) and e["threshold"] == 0.8 for e in c["effects"])


def test_seed_dependent_and_the_headline_agrees_with_the_fraction():
    # ado beats none on x on 3 seeds of 5, loses on 2 (the x ranking flips with the seed)
    ado = [ok(x=v, y=0.5, z=0.1) for v in (0.5, 0.5, 0.5, 2.0, 2.0)]
    none = [ok(x=1.0, y=1.0, z=1.0)] * 5
    c = _by(claims_from_runsets(s1([ok()] * 5, ado, none)))["s1_observer_helps"]
    assert c["per_seed_verdicts"] == ["holds"] * 3 + ["does not hold"] * 2
    assert c["seed_dependent"] and c["holds_fraction"] == pytest.approx(0.6)
    assert c["holds"] == "partly"  # a part won on the majority no longer makes it "holds"
    # constructed per-seed outcomes of two parts: the label is always the fraction's
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(1, 9))
        parts = [{"label": f"p{j}", "per_seed": list(rng.choice(
            ["won", "lost", "comparator diverged"], n)), "comparator_diverged": []}
            for j in range(2)]
        v = verdict(parts, list(range(n)))
        per = v["per_seed_verdicts"]
        dec = [x for x in per if x is not None]
        assert v["decided"] == len(dec) and v["undecided"] == n - len(dec)
        for k in range(n):
            oc = [p["per_seed"][k] for p in parts]
            assert per[k] == ("does not hold" if "lost" in oc else
                              "holds" if oc == ["won", "won"] else None)
        f = v["holds_fraction"]
        want = ("undecided" if f is None else "holds" if f >= 0.8 else
                "does not hold" if f <= 0.2 else "partly")
        assert v["holds"] == want
    # parts on different seed counts are refused (a 5-seed control is no part of a 20-seed claim)
    with pytest.raises(ValueError, match="same seeds"):
        verdict([{"label": "a", "per_seed": ["won"] * 2, "comparator_diverged": []}], [1, 2, 3])


def test_wilson_interval_against_its_closed_form():
    z = 1.959963984540054  # the 97.5 % normal quantile
    for k, n in ((0, 5), (3, 5), (5, 5), (17, 20), (9, 18), (1, 1)):
        p = k / n
        mid = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        lo, hi = wilson_interval(k, n)
        assert lo == pytest.approx(max(mid - half, 0.0), abs=1e-9)
        assert hi == pytest.approx(min(mid + half, 1.0), abs=1e-9)
    assert wilson_interval(0, 0) is None


def test_effect_interval_has_the_known_answer():
    from scipy.stats import norm

    # constant ratio: the geometric mean is the ratio and the interval has no width
    e = effect("x", "a", [ok(x=0.5)] * 4, "b", [ok(x=1.0)] * 4, _x)
    assert e["ratio"] == pytest.approx(0.5) and e["ci"] == pytest.approx([0.5, 0.5])
    # log ratios of a normal sample (sd 0.3, n 400): the mean's 95 % interval is
    # +-1.96 sd / sqrt(n) = +-0.0294 (CLT); percentile bootstrap with 2000 resamples agrees to
    # within 15 % (its Monte Carlo error at this n and B is a few %)
    n, sd, mu = 400, 0.3, np.log(0.7)
    lr = mu + sd * norm.ppf((np.arange(n) + 0.5) / n)
    a = [ok(x=float(np.exp(v))) for v in lr]
    e = effect("x", "a", a, "b", [ok(x=1.0)] * n, _x)
    m = float(np.mean(lr))
    assert np.log(e["ratio"]) == pytest.approx(m, abs=1e-12)
    half = 1.959964 * float(np.std(lr)) / np.sqrt(n)
    lo, hi = np.log(e["ci"])
    assert (m - lo) == pytest.approx(half, rel=0.15) and (hi - m) == pytest.approx(half, rel=0.15)
    # seeded: the same runs, the same interval bit for bit; a diverged pair has no ratio
    assert effect("x", "a", a, "b", [ok(x=1.0)] * n, _x)["ci"] == e["ci"]
    assert effect("x", "a", [div()], "b", [ok()], _x)["pairs"] == 0


def test_factorial_causes_alone_and_interaction():
    # outcome = the claim holds unless A and B are both present (an AND): from the main
    # corner (A, B present), toggling either alone changes it on every seed
    f = [("A", ("on", "off")), ("B", ("on", "off")), ("C", ("x", "y"))]
    n = 6

    def y(a, b, c):
        return [0 if (a == "on" and b == "on") else 1] * n

    cells = {(a, b, c): y(a, b, c) for a in ("on", "off") for b in ("on", "off")
             for c in ("x", "y")}
    out = factorial_causes(f, cells)
    by = {c["factor"]: c for c in out["causes"]}
    assert by["A"]["effect_alone"] == 1.0 and by["A"]["is_cause"]
    assert by["B"]["effect_alone"] == 1.0 and by["B"]["is_cause"]
    assert by["C"]["effect_alone"] == 0.0 and not by["C"]["is_cause"]  # C does nothing
    ab = next(i for i in out["interactions"] if i["factors"] == ["A", "B"])
    assert ab["effect"] == -1.0  # y11 - y10 - y01 + y00 = 1 - 1 - 1 + 0
    # an OR: the outcome fails when A or B is present; toggling A alone from the main corner
    # changes nothing (B still there): A is not named a cause, though it matters with B off
    cells = {(a, b, c): [0 if (a == "on" or b == "on") else 1] * n for (a, b, c) in cells}
    out = factorial_causes(f, cells)
    assert not any(c["is_cause"] for c in out["causes"])
    # ... and the factorial shows A alone suffices once B is off: +1 on every seed
    ea = {tuple(sorted(e["others"].items())): e for e in out["causes"][0]["effect_elsewhere"]}
    assert ea[(("B", "off"),)]["effect"] == 1.0 and ea[(("C", "y"),)]["effect"] == 0.0
    assert len(ea) == 3  # B off; C other; both
    ab = next(i for i in out["interactions"] if i["factors"] == ["A", "B"])
    assert ab["effect"] == 1.0
    # half the seeds flip: the effect is 0.5 with an interval that excludes 0
    cells = {k: list(v) for k, v in cells.items()}
    cells[("off", "on", "x")] = [1, 0] * 3
    c = factorial_causes(f, cells)["causes"][0]
    assert c["effect_alone"] == pytest.approx(0.5) and c["ci"][0] > 0 and c["is_cause"]
    # undecided seeds drop out of the pairs
    cells[("on", "off", "x")] = [None] * 3 + [1] * 3
    assert factorial_causes(f, cells)["causes"][1]["pairs"] == 3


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
    assert parts[0]["outcome"] == "mixed"  # won on 1 of 2 seeds
    assert v["holds"] == "partly" and v["holds_fraction"] == 0.5
    assert v["per_seed_verdicts"] == ["holds", "does not hold"] and v["seed_dependent"]
    json.dumps(v, allow_nan=False)


def test_smc_claim_and_the_constant_payload_control():
    track = [ok(0.05, 0.05, 0.05)] * 2
    rs = RunSet(seeds=[1, 2], runs={"designed": track, "adoa": track,
                                    "smc": [div(19.3), div(19.4)]},
                info={"number": 3, "masses": [1.5, 1.0, 0.5], "switch_times": [10.0, 20.0]})
    c = _by(claims_from_runsets(rs))["s3_smc_fails"]
    assert c["holds"] == "holds"
    # the control is cited, but it is no part of the verdict (its seeds may differ)
    const = RunSet(seeds=[1, 2], runs={"smc": [div(19.3), div(19.3)]},
                   info={"number": 3, "masses": [1.5]})
    c2 = _by(claims_from_runsets(rs, {"smc_constant_payload": const}))["s3_smc_fails"]
    assert c2["holds"] == "holds" and len(c2["parts"]) == len(c["parts"])
    assert "smc_constant_payload" in c2["controls"] and "factorial" in c2["why"]
    # Fig. 10 against a diverged SMC: undecided on every seed, never a clean holds
    c = _by(claims_from_runsets(rs))["s3_designed_best"]
    assert c["holds"] == "does not hold"  # designed ties ADOA exactly: a tie is lost
    rs.runs["adoa"] = [ok(0.5, 0.5, 0.5, 0.5)] * 2
    c = _by(claims_from_runsets(rs))["s3_designed_best"]
    assert c["holds"] == "undecided" and c["undecided"] == 2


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
