"""The reproduction study: readings as scenario-file fields, the JSON shape, verdicts printed
as the claim functions return them, control runs cited, bad input refused before any run."""

import json

import pytest

from analysis.report.study_text import claim_lines, reading_verdicts, text_lines
from analysis.study.claims import fraction_label, verdict
from analysis.study.experiment import FACTORS, TUNING, start_state
from analysis.study.reproduce import reproduce
from quadload.cli import main
from quadload.readings import BUILTIN_READINGS, apply_reading, load_reading
from quadload.scenarios import builtin_scenario, load_scenario

T_FINAL = 11.0  # window 10-11 s: short runs, the logic is what is tested here


@pytest.fixture(scope="module")
def study():
    return reproduce(["project", "printed+composite"], runs=2, seed=3, t_final=T_FINAL,
                     tuning_seeds=2)


def test_bad_skip_is_refused(capsys):
    assert main(["reproduce", "--skip", "causes,magic", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "magic" in err and "sensitivity" in err
    with pytest.raises(ValueError, match="skip"):
        reproduce(["project"], runs=1, skip=["nope"])


def test_json_shape_and_strictness(study):
    assert set(study) >= {"paper", "readings", "settings"}
    assert study["paper"]["table4"]["designed"]["psi"] == 0.0021
    assert list(study["readings"]) == ["project", "printed+composite"]
    for r in study["readings"].values():
        assert set(r["table4"]) == {"designed", "ado", "none"}
        for row in r["table4"].values():
            assert set(row) >= {"x", "y", "z", "psi", "band_5_95", "runs", "diverged_runs"}
            assert row["runs"] == 2
        assert len(r["claims"]) == 9
        for c in r["claims"]:
            assert set(c) >= {"id", "claim", "holds", "seeds", "holds_fraction",
                              "holds_fraction_ci", "headline", "verdict_rule", "effects",
                              "causes", "seed_dependent", "comparator_diverged", "evidence",
                              "why"}
            # the verdict is the one the parts give (the claim function's own rule)
            assert c["holds"] == verdict(c["parts"], list(range(c["seeds"])))["holds"]
        assert set(r["why"]["table4"]) == {"designed", "ado", "none"}
    json.dumps(study, allow_nan=False, default=dict)  # records as their fields, no NaN
    ids = [c["id"] for c in study["paper"]["claims"]]
    assert "s3_mass_estimate" in ids  # the Fig. 11 claim


def test_no_wind_scenario_runs_once_and_controls_are_cited(study):
    r = study["readings"]["project"]
    by = {c["id"]: c for c in r["claims"]}
    assert by["s2_mass_converges"]["seeds"] == 1  # no wind: deterministic
    assert "observer_off" in by["s2_mass_converges"]["controls"]
    # every windy claim and every windy control rests on the main seeds, whatever its parts
    assert study["settings"]["control_runs"] == study["settings"]["runs"] == 2
    for r in study["readings"].values():
        for c in r["claims"]:
            if not c["id"].startswith("s2"):
                assert c["seeds"] == 2 and c["causes_seeds"] == 2
                assert all(len(p["per_seed"]) == 2 for p in c["parts"])
        for n in ("1", "3"):
            assert all(cell["seeds"] == 2 for cell in r["factorial"][n]["cells"])
    assert "smc_constant_payload" in by["s3_smc_fails"]["controls"]
    assert "no_wind" in by["s1_designed_best"]["controls"]
    assert "mass_fixed" in by["s1_wind_estimate"]["controls"]
    # the composite reading says its mass law is not the paper's
    pc = {c["id"]: c for c in study["readings"]["printed+composite"]["claims"]}
    assert "NOT the paper's" in pc["s2_mass_converges"]["why"]


def test_every_verdict_printed_equals_the_claim_functions(study):
    lines = claim_lines(study)
    names = list(study["readings"])
    i = 0
    for k, pc in enumerate(study["paper"]["claims"]):
        assert lines[i].startswith(f"[{pc['id']}]")
        for j, n in enumerate(names):
            c = study["readings"][n]["claims"][k]
            assert c["id"] == pc["id"]
            printed = lines[i + 1 + j].split()[1:]
            want = c["holds"].upper().split()
            assert printed[:len(want)] == want, (n, c["id"], lines[i + 1 + j])
            assert f"seeds {c['seeds']}," in lines[i + 1 + j]
        i += 1 + len(names)
    # the evidence lines of `quadload reproduce` and the summary page's per-reading cells
    text = "\n".join(text_lines(study))
    for n, r in study["readings"].items():
        for c in r["claims"]:
            assert f"[{c['id']}] {c['holds'].upper()}:" in text
            assert f"{n} {c['holds'].upper()} (" in reading_verdicts(study, c["id"])


def test_headline_and_fraction_cannot_disagree(study):
    for r in study["readings"].values():
        for c in r["claims"]:
            assert c["holds"] == fraction_label(c["holds_fraction"], c["verdict_rule"])
            dec = [v for v in c["per_seed_verdicts"] if v is not None]
            assert (c["decided"], c["undecided"]) == (len(dec), c["seeds"] - len(dec))
            if c["undecided"]:
                assert f"{c['undecided']} of {c['seeds']} undecided" in c["headline"]
            if c["decided"]:
                lo, hi = c["holds_fraction_ci"]
                assert lo <= c["holds_fraction"] <= hi
            for e in c["effects"]:
                assert e["ratio"] is None or e["ci"][0] <= e["ratio"] <= e["ci"][1]
    for row in study["sensitivity"]["verdicts"].values():
        for v in row.values():
            assert v["holds"] == fraction_label(v["holds_fraction"])


def test_causes_come_from_the_factorial(study):
    r = study["readings"]["project"]
    for c in r["claims"]:
        n = int(c["id"][1])
        assert [z["factor"] for z in c["causes"]] == [f for f, _ in FACTORS[n]]
        for z in c["causes"]:
            ci = z["ci"]
            assert z["is_cause"] == (ci is not None and (ci[0] > 0 or ci[1] < 0))
        # the factorial has every combination of the levels
        cells = r["factorial"][str(n)]["cells"]
        assert len(cells) == 2 ** len(FACTORS[n])
        assert len({tuple(x["levels"]) for x in cells}) == len(cells)
    # the main-corner cell reproduces the main runs' verdicts (same setup, same seeds)
    for n in ("1", "3"):
        main = next(x for x in r["factorial"][n]["cells"]
                    if x["levels"] == [lv[0] for _, lv in FACTORS[int(n)]])
        for c in r["claims"]:
            if c["id"] in main["holds"]:
                assert main["holds"][c["id"]] == c["holds"]
    # windless cells are deterministic: their outcome is the same on every seed
    text = "\n".join(text_lines(study))
    assert "cause?" in text and "is named by the factorial" in text
    assert "so the payload change is not" not in text and "so the wind is" not in text


def test_tuning_is_one_procedure_with_one_budget(study):
    vt = study["readings"]["project"]["vs_tuned_baselines"]
    main_seeds = set(study["readings"]["project"]["seeds"])
    assert set(vt["gains"]) == set(TUNING["grids"])
    for g in vt["gains"].values():
        assert len(g["candidates"]) == TUNING["budget"]
        assert len(g["training_seeds"]) == vt["procedure"]["training_seeds"] == 2
        assert not set(g["training_seeds"]) & main_seeds  # held out
        # the configured gains are a candidate, so the tuned objective is never worse
        assert g["configured"] in [c["gains"] for c in g["candidates"]]
        if g["objective_configured"] is not None:
            assert g["objective_tuned"] <= g["objective_configured"]
    ids = {row["id"] for row in vt["claims"]}
    assert {"s1_designed_best", "s1_observer_helps", "s3_designed_best", "s3_swing"} <= ids
    assert not any(i.startswith("s2") for i in ids)
    for row in vt["claims"]:
        assert row["flips"] == (row["as_tuned"]["holds"] != row["as_configured"]["holds"])


def test_sensitivity_flips_are_the_verdicts_that_differ(study):
    sens = study["sensitivity"]
    base = {c["id"]: c["holds"] for c in study["readings"][sens["base"]]["claims"]}
    for choice in sens["choices"]:
        row = sens["verdicts"][choice]
        assert set(row) == set(base)
        assert sens["flips"][choice] == [k for k in base if row[k]["holds"] != base[k]]
    # the drag form and the rate stage are wind fields: Scenario 2 (no wind) cannot move
    for choice in ("drag form other", "rate stage other"):
        for cid in ("s2_mass_converges", "s2_altitude"):
            assert cid not in sens["flips"][choice]
    # the same setup reached two ways gives the same numbers: the rate-stage choice is the
    # factorial's rate_form cell
    t4 = study["readings"][sens["base"]]["controls_table4"]["rate_form"]
    for ctrl, row in sens["table4"]["rate stage other"].items():
        assert row == {ax: t4[ctrl][ax] for ax in ("x", "y", "z", "psi")}
    # the tuned baselines' column is the vs_tuned_baselines verdicts
    vt = {r["id"]: r for r in study["readings"][sens["base"]]["vs_tuned_baselines"]["claims"]}
    for cid, row in vt.items():
        assert sens["verdicts"]["baselines tuned"][cid]["holds"] == row["as_tuned"]["holds"]


def test_start_on_the_reference_and_the_body_reading():
    sc = builtin_scenario(1)
    q0, qd0 = start_state(sc)
    h = sc.reference  # helix x = r sin(w t), y = r cos(w t), z = z0 + vz t at t = 0
    assert list(q0[:3]) == [0.0, h.radius, h.z0] and q0[7] == h.psi
    assert list(qd0[:3]) == [h.radius * h.rate, 0.0, h.climb]
    assert not q0[3:7].any() and not qd0[3:].any()
    assert "body" in BUILTIN_READINGS
    for n in (1, 2, 3):
        assert apply_reading(builtin_scenario(n), load_reading("body")).thrust_model == "body"
        assert apply_reading(builtin_scenario(n), load_reading("project")).thrust_model == \
            "commanded"


def test_readings_are_ordinary_scenario_fields(tmp_path):
    for name in BUILTIN_READINGS:
        assert load_reading(name).name == name
    pr = apply_reading(builtin_scenario(1), load_reading("printed+composite"))
    assert pr.wind.rate_form == "printed" and pr.wind.form == "paper"
    assert pr.wind.drag_form == "literal"
    assert pr.controllers["designed"].mass_law == "composite"
    assert pr.controllers["ado"].mass_law == "convergence"
    assert apply_reading(builtin_scenario(2), load_reading("printed")).wind is None
    assert apply_reading(builtin_scenario(1), load_reading("project")).controllers == \
        builtin_scenario(1).controllers
    # the same switches in a user's scenario file
    f = tmp_path / "s1.toml"
    f.write_text("""
[scenario]
number = 1
controllers = ["designed"]
[wind]
rate_form = "printed"
[controller.designed]
mass_law = "prior"
m_prior = 1.2
""")
    sc = load_scenario(f)
    assert sc.wind.rate_form == "printed" and sc.controllers["designed"].m_prior == 1.2


@pytest.mark.parametrize("body, words", [
    ('[wind]\nrate_form = "with_s"\n', ["rate_form", "standards", "printed"]),
    ('[controller.designed]\nmass_law = "magic"\n', ["mass_law", "composite", "prior"]),
    ('[wind]\nratefrom = "printed"\n', ["ratefrom", "valid fields"]),
    ('[reading]\ntitle = "x"\n', ["title", "valid fields"]),
    ('[controller.designd]\nmass_law = "prior"\n', ["designd", "valid names"]),
    ('[scenario]\nthrust_model = "bdy"\n', ["thrust_model", "commanded", "body"]),
    ('[scenario]\nt_final = 3.0\n', ["t_final", "thrust_model"]),
])
def test_bad_reading_is_one_line_exit_2_before_any_run(tmp_path, capsys, body, words):
    f = tmp_path / "mine.toml"
    f.write_text(body)
    out = tmp_path / "out"
    rc = main(["reproduce", "--readings", f"project,{f}", "--runs", "1", "--t-final", "10.5",
               "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert "mine.toml" in err and all(w in err for w in words), err
    assert not out.exists()  # refused before anything was made


def test_unknown_reading_name(capsys):
    assert main(["reproduce", "--readings", "projekt", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "projekt" in err and "printed+composite" in err


def test_cli_json_and_files(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["reproduce", "--readings", "printed", "--runs", "1", "--seed", "2",
                 "--t-final", str(T_FINAL), "--json", "--out", str(out), "--quiet",
                 "--skip", "causes,tuning,sensitivity"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert list(js["readings"]) == ["printed"] and js["settings"]["seed"] == 2
    assert js["settings"]["steps"] == [] and "sensitivity" not in js
    assert "vs_tuned_baselines" not in js["readings"]["printed"]
    on_disk = json.loads((out / "reproduce.json").read_text())
    assert on_disk["readings"]["printed"]["table4"] == js["readings"]["printed"]["table4"]
    assert "Table 4" in (out / "reproduce.txt").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["reproduce.json", "reproduce.txt"]


def test_table_shows_a_diverged_row_as_its_time_never_a_number():
    from analysis.report.study_text import table_lines
    from analysis.study.claims import PAPER

    row = {ax: None for ax in ("x", "y", "z", "psi")}
    row.update(band_5_95={ax: None for ax in ("x", "y", "z", "psi")}, runs=2, diverged_runs=2,
               diverged_at=["diverged at 19.47 s (angle limit reached)"] * 2)
    ok = {ax: 0.5 for ax in ("x", "y", "z", "psi")}
    ok.update(band_5_95={ax: [0.4, 0.6] for ax in ("x", "y", "z", "psi")}, runs=2,
              diverged_runs=0, diverged_at=[])
    data = {"paper": {"table4": PAPER[1]["table4_max_abs_error"]},
            "readings": {"r": {"table4": {"designed": ok, "ado": ok, "none": row}}}}
    lines = table_lines(data)
    none_rows = [ln for ln in lines if ln.startswith("none ")]
    assert len(none_rows) == 4 and all("diverged at 19.47 s" in ln for ln in none_rows)
    assert not any("0.0000" in ln or "inf" in ln or "nan" in ln for ln in none_rows)
    assert any("2/2 seeds diverged, first diverged at 19.47 s (angle limit reached)" in ln
               for ln in lines)


@pytest.mark.parametrize("text, field", [
    ('[reading]\nname = 5\n', "reading.name=5"),
    ('[wind]\nw20 = "10"\n', 'wind.w20="10"'),
    ('wind = 5\n', "wind=5"),
    ('[plant]\nm_l = true\n', "plant.m_l=true"),
    ('[controller.designed]\nmass_law = "zzz"\n', "mass_law"),
    ('[controller.designed]\nfoo = 1\n', "foo"),
])
def test_reading_files_go_through_the_one_schema(tmp_path, text, field):
    """A reading file gets the same strict types as every other TOML file: a
    string or a bool is not a number, a table is a table; the message names file and field."""
    from quadload.readings import load_reading

    p = tmp_path / "r.toml"
    p.write_text(text)
    with pytest.raises(ValueError) as exc:
        load_reading(p)
    msg = str(exc.value)
    assert str(p) in msg and field in msg and "\n" not in msg
