"""The rigid cable's tension from the logs (:func:`quadload.plant.cable.cable_series`) against
closed forms: a hanging payload in hover, m_L g (on every level); the two-body rotation in free
fall, the reduced mass times l times the rate squared; a downward thrust F that makes the cable
push, -m_L F / (m_Q + m_L), reported as the first time the rigid-cable premise (T >= 0) fails.
The formula is exact at the log times (the same equations), so the tolerance is rounding."""

from __future__ import annotations

import numpy as np
import pytest

from quadload.controllers.open_loop import OpenLoop
from quadload.dynamics import payload_position
from quadload.params import PlantParams
from quadload.plant.cable import cable_series
from quadload.simulate import simulate


@pytest.mark.parametrize("level", ["paper", "rigid", "rotors"])
def test_hover_tension_is_the_payload_weight(level):
    p = PlantParams(level=level)
    r = simulate(OpenLoop(open_loop_thrust=(0, 0, p.m_total * p.g)), plant=p, t_final=0.5)
    c = cable_series(r, p)
    np.testing.assert_allclose(c.tension, p.m_l * p.g, rtol=1e-12)
    assert c.first_slack_time is None
    np.testing.assert_allclose(c.payload_position[:, 2], -p.l, atol=1e-12)


def test_free_fall_rotation_tension_closed_form():
    p = PlantParams()
    qd0 = np.zeros(8)
    qd0[3] = 2.0  # alpha rate [rad/s]; in free fall the pair rotates at a constant rate
    r = simulate(OpenLoop(), plant=p, t_final=0.5, qd0=qd0)
    assert r.status[0] == 1
    c = cable_series(r, p)
    mu = p.m_q * p.m_l / p.m_total
    np.testing.assert_allclose(c.tension, mu * p.l * 4.0, rtol=1e-9)
    np.testing.assert_allclose(c.payload_position, payload_position(r.series("q")[0], p))


def test_downward_thrust_makes_the_rigid_cable_push():
    p = PlantParams()
    force = 10.0
    r = simulate(OpenLoop(open_loop_thrust=(0, 0, -force)), plant=p, t_final=0.2)
    c = cable_series(r, p)
    np.testing.assert_allclose(c.tension, -p.m_l * force / p.m_total, rtol=1e-12)
    assert c.first_slack_time == 0.0
    assert c.to_json()["tension_max_N"] < 0
