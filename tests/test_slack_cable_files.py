"""The cable model and the toss through scenario files, the CLI, readings and Monte Carlo."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.study.montecarlo import Study, run_study
from quadload.cli import main
from quadload.plant.slack import CABLE_STATES
from quadload.readings import apply_reading, load_reading
from quadload.scenarios import builtin_scenario, load_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "scenario3_rotors_50hz_noise_slack.toml"
C = CABLE_STATES.at

TOSS = """
[scenario]
base = 1
controllers = ["designed"]
t_final = 0.5
window = [0.0, 0.5]
[cable]
model = "taut_slack"
[initial]
payload_velocity = [0.0, 0.0, 2.0]
"""


def test_example_runs_from_the_cli_on_rotors_sampled_noisy_slack(capsys):
    rc = main(["scenario", "--config", str(EXAMPLE), "--t-final", "0.2", "--window", "0",
               "0.2", "--json", "--quiet"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["plant_level"] == "rotors" and out["cable_model"] == "taut_slack"
    assert all(c["status"] == "finished" for c in out["controllers"].values())


def test_run_header_says_the_level_and_cable_not_the_thrust_model(capsys):
    rc = main(["scenario", "--config", str(EXAMPLE), "--t-final", "0.05", "--window", "0",
               "0.05", "--quiet"])
    assert rc == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "plant level rotors" in head and "cable taut_slack" in head
    assert "thrust model" not in head


def test_scenario_file_toss_starts_slack(tmp_path):
    p = tmp_path / "toss.toml"
    p.write_text(TOSS)
    sc = load_scenario(p)
    assert sc.plant.cable == "taut_slack" and sc.initial.payload_velocity == (0.0, 0.0, 2.0)
    run = run_scenario(sc)
    cs = run.result.series("cable_states")[0]
    assert cs[0, C.taut] == 0.0  # slack at t = 0
    assert np.any(cs[:, C.taut] == 1.0) and np.all(cs[-1, C.event_time] > 0)  # and re-tautened
    assert run.result.meta["cable"] == "taut_slack"


@pytest.mark.parametrize("old, new, msg", [
    ('model = "taut_slack"', 'model = "slack"', r'cable\.model="slack" is not valid'),
    ('model = "taut_slack"', 'model = "rigid"',
     r'initial\.payload_velocity=\[0\.0, 0\.0, 2\.0\] needs cable\.model = "taut_slack"'),
    ("[0.0, 0.0, 2.0]", "[0.0, 2.0]", r"initial\.payload_velocity"),
])
def test_scenario_file_errors_name_the_field(tmp_path, old, new, msg):
    p = tmp_path / "bad.toml"
    p.write_text(TOSS.replace(old, new))
    with pytest.raises(ValueError, match=msg):
        load_scenario(p)
    assert main(["scenario", "--config", str(p), "--quiet"]) == 2


def test_a_reading_takes_the_level_and_the_cable_model(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text('[reading]\nname = "slack rigid"\n[plant]\nlevel = "rigid"\n'
                 'cable = "taut_slack"\n')
    sc = apply_reading(builtin_scenario(1), load_reading(p))
    assert sc.plant.level == "rigid" and sc.plant.cable == "taut_slack"


def test_monte_carlo_takes_the_cable_model_and_the_toss(tmp_path):
    on = tmp_path / "toss.toml"
    on.write_text(TOSS)
    off = tmp_path / "rigid.toml"
    off.write_text(TOSS.replace('model = "taut_slack"', 'model = "rigid"')
                   .replace("[initial]\npayload_velocity = [0.0, 0.0, 2.0]\n", ""))
    acc = {}
    for name, path in (("toss", on), ("rigid", off)):
        st = Study(scenario=1, controller="designed", runs=2, t_final=0.5, window=(0.0, 0.5),
                   config=str(path))
        acc[name] = run_study(st, chunk=2)
        assert np.all(acc[name]["status"] == 1)
    # the toss (slack, then the jerk) moves the quadrotor: its z error differs from the rigid
    # cable's by far more than rounding
    dz = np.abs(acc["toss"]["metrics"][:, 2] - acc["rigid"]["metrics"][:, 2])
    assert np.all(dz > 1e-3)
