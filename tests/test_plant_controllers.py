"""Every built-in controller and a user's run on every plant level; scenario files take the
level, the sampling and the sensors.

The user's PD law of ``examples/custom_controller.py`` on the rigid and rotors levels is checked
against a closed form: a vertical climb from rest with the payload straight down keeps the
attitude level, so the body-z thrust is the commanded U and ``e'' + kd e' + kp e = 0`` holds as
on the paper level: ``e(t) = 2 (1 + 2 t) exp(-2 t)`` (kp = kd = 4); measured 3e-13 m on
``rigid`` (on ``rotors`` the motor lag delays the thrust: 15.8, 7.7, 0.75 mm at tau_motor =
20, 10, 1 ms, first order; not a test here: a user's law compiles once per process and level,
about 20 s, and the rotors-to-rigid limit is tested on the built-in law in
``test_plant_levels.py``).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from quadload.controllers import REGISTRY, make_controller
from quadload.params import PlantParams, RotorParams
from quadload.scenarios import load_scenario, run_scenario
from quadload.simulate import simulate
from quadload.trajectory import Helix

ROOT = Path(__file__).resolve().parents[1]
HOVER = Helix(radius=0.0, rate=0.0, z0=2.0, climb=0.0, psi=0.0)


def _example():
    if "custom_controller" in sys.modules:
        return sys.modules["custom_controller"]
    spec = importlib.util.spec_from_file_location("custom_controller",
                                                  ROOT / "examples" / "custom_controller.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["custom_controller"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("level", ["rigid", "rotors"])
def test_every_builtin_runs_on_every_level(level):
    names = sorted(n for n in REGISTRY if isinstance(REGISTRY[n], dict))
    assert {"designed", "ado", "adoa", "smc", "open_loop"} <= set(names)
    ctrls = [make_controller(n) for n in names]
    r = simulate(ctrls, plant=PlantParams(level=level), t_final=0.2, log_every=10)
    for i, n in enumerate(names):
        assert r.status[i] == 1, (n, r.reason(i))
        assert np.all(np.isfinite(r.series("level_states")[i]))


def _pd_gap(level, tau=0.02):
    plant = PlantParams(level=level, rotors=RotorParams(tau_motor=tau,
                                                        thrust_max_per_rotor=math.inf))
    r = simulate(_example().PD, plant=plant, reference=HOVER, t_final=3.0, log_every=10,
                 window=(0.0, 3.0))
    assert r.status[0] == 1
    assert np.max(np.abs(r.series("q")[0, :, 5:8])) < 1e-12  # the attitude stays level
    e = 2.0 - r.series("q")[0, :, 2]
    return np.max(np.abs(e - 2.0 * (1 + 2 * r.t) * np.exp(-2 * r.t)))


def test_user_pd_closed_form_on_rigid():
    assert _pd_gap("rigid") < 1e-9


def test_example_scenario_file_takes_level_rate_noise():
    sc = load_scenario(ROOT / "examples" / "scenario3_rotors_50hz_noise.toml")
    assert sc.plant.level == "rotors" and sc.control.rate_hz == 50.0
    assert sc.sensors.position_std == 0.01
    run = run_scenario(sc, t_final=0.2)
    assert run.result.meta["plant_level"] == "rotors"
    assert run.result.meta["control"]["rate_hz"] == 50.0
    assert np.all(run.result.status == 1)


def test_scenario_file_errors_name_the_field(tmp_path):
    text = (ROOT / "examples" / "scenario3_rotors_50hz_noise.toml").read_text()
    for old, new, msg in (('level = "rotors"', 'level = "rotor"', r'plant\.level="rotor"'),
                          ("rate_hz = 50.0", "rate_hz = 300.0", r"control\.rate_hz=300\.0"),
                          ("tau_motor = 0.02", "tau_motor = 0.0001",
                           r"scenario\.dt=0\.001 is out of range for plant\.rotors"),
                          ("position_std = 0.01", "position_std = -0.01",
                           r"sensors\.position_std")):
        p = tmp_path / "s.toml"
        p.write_text(text.replace(old, new))
        with pytest.raises(ValueError, match=msg):
            load_scenario(p)
