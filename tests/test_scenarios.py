"""Scenarios: built-in files, short end-to-end runs, bad files, CLI JSON."""

import json

import numpy as np
import pytest

from analysis.study.claims import scenario_json
from quadload.cli import main
from quadload.scenarios import builtin_scenario, load_scenario, run_scenario

NAMES = {1: ["designed", "ado", "none"], 2: ["with_convergence", "without_convergence"],
         3: ["designed", "adoa", "smc"]}


@pytest.mark.parametrize("n", [1, 2, 3])
def test_each_scenario_runs_end_to_end_on_a_short_horizon(n):
    sc = builtin_scenario(n)
    assert list(sc.controllers) == NAMES[n]
    run = run_scenario(sc, runs=2, t_final=3.0)
    out = scenario_json(run)
    assert out["scenario"] == n and out["runs"] == 2 and out["window_s"] == [3.0, 3.0]
    for name in NAMES[n]:
        c = out["controllers"][name]
        assert set(c["max_abs_error"]) == {"x", "y", "z", "psi"}
        assert set(c["max_swing_rad"]) == {"alpha", "beta"}
        assert c["status"] in ("finished", "diverged")
    assert out["assumptions"] and isinstance(out["claims"], list)
    if n == 2:
        assert "mass_estimate_error" in out["controllers"]["with_convergence"]
    if n == 1:
        assert out["paper"]["table4_max_abs_error"]["designed"]["x"] == 0.0493


def _write(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


GOOD = """
[scenario]
number = 1
controllers = ["designed"]
t_final = 1.0
window = [0.0, 1.0]
"""


@pytest.mark.parametrize("text,needle", [
    (GOOD.replace('"designed"', '"pid"'), 'scenario.controllers[0]="pid" is not valid'),
    (GOOD + "\n[plant]\nm_l = -1.0\n", "m_l"),
    (GOOD.replace("number = 1\n", ""), "scenario.number"),
    ("[plant]\nm_l = 1.0\n", "[scenario]"),
    (GOOD + "\n[wind]\nw20 = -3\n", "w20"),
    (GOOD + "\n[controller.designed]\nfilter_wn = 0\n", "filter_wn"),
    (GOOD + "\n[controller.smc]\nsmc_eps1 = 1\n", "controller.smc"),
    (GOOD.replace("t_final = 1.0", "t_final = 1.0\ndt = 2.0"), "scenario.dt"),
    (GOOD + "\n[mass_schedule]\ntimes = [0, 10]\nmasses = [1.5]\n", "masses"),
    ("not toml [", "not valid TOML"),
])
def test_bad_scenario_files_fail_before_running(tmp_path, text, needle):
    p = _write(tmp_path, text)
    with pytest.raises(ValueError) as exc:
        load_scenario(p)
    assert needle in str(exc.value) and str(p) in str(exc.value)


def test_user_scenario_file_runs(tmp_path):
    p = _write(tmp_path, GOOD + "\n[wind]\nw20 = 5.0\n[controller.designed]\nfilter_wn = 60\n")
    sc = load_scenario(p)
    assert sc.controllers["designed"].filter_wn == 60 and sc.wind.w20 == 5.0
    run = run_scenario(sc)
    assert run.result.status[0] == 1


def test_cli_scenario_json_and_out(tmp_path, capsys):
    rc = main(["scenario", "2", "--t-final", "2", "--window", "0", "2", "--json", "--quiet",
               "--out", str(tmp_path)])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == 2 and set(out["controllers"]) == set(NAMES[2])
    files = out["files"]
    assert any(f.endswith(".npz") for f in files) and any(f.endswith(".png") for f in files)
    data = np.load(tmp_path / "scenario2.npz")
    assert data["q"].shape[0] == 2


def test_cli_bad_config_is_one_clear_error(tmp_path, capsys):
    p = _write(tmp_path, GOOD.replace('"designed"', '"pid"'))
    assert main(["scenario", "1", "--config", str(p), "--json", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pid" in err and str(p) in err and err.count("\n") == 1


def test_cli_wind_json(capsys):
    assert main(["wind", "--altitude", "5", "--w20", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["psd_convention"] == "two-sided" and set(out["sigma"]) == {"u", "v", "w"}
    assert main(["wind", "--altitude", "-5", "--w20", "10", "--json"]) == 2


def test_wind_rolloff_tau_from_a_scenario_file(tmp_path):
    """[wind] rolloff_tau (the smoothed wind, A21) loads; a negative or non-number value is
    refused with one line naming the field."""
    sc = load_scenario(_write(tmp_path, GOOD + "\n[wind]\nrolloff_tau = 0.045\n"))
    assert sc.wind.rolloff_tau == 0.045
    for bad in ("-1", '"x"'):
        with pytest.raises(ValueError) as exc:
            load_scenario(_write(tmp_path, GOOD + f"\n[wind]\nrolloff_tau = {bad}\n"))
        msg = str(exc.value)
        assert "rolloff_tau" in msg and "\n" not in msg
