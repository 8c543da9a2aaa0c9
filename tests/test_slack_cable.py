"""The taut/slack cable against independent facts.

* a vertical toss under a thrust that holds the quadrotor alone (``U = m_Q g``): while slack the
  payload is ballistic and the quadrotor still (closed forms, which RK4 integrates exactly: the
  accelerations are constant); the cable re-tautens at ``t* = 2 v / g``; the jerk leaves both at
  the common velocity ``-m_L v / (m_Q + m_L)`` and the system then falls at
  ``-m_L g / (m_Q + m_L)`` with tension ``m_Q m_L g / (m_Q + m_L)`` (closed forms);
* a swing under a constant tilted thrust: gravity acts on both bodies alike, so the relative
  coordinate is a pendulum in the effective gravity ``-U / m_Q`` with reduced mass, whose
  tension ``mu (l th'^2 + g_e cos th)`` reaches zero at ``cos th* = (2 g_e cos th0 - l w0^2) /
  (3 g_e)`` (energy); the time of that angle is a quadrature (a second method, scipy);
* the jerk itself on random states (momentum, relative velocity along the cable);
* the taut phase against the rigid-cable model (same level, no slack: the same states; the
  tension against :func:`quadload.plant.cable.cable_series`, an independent formula).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from quadload.controllers import make_controller
from quadload.params import PlantParams
from quadload.plant.cable import cable_series
from quadload.plant.slack import CABLE_STATES, EVENT_TOL_S, go_taut
from quadload.simulate import simulate

C = CABLE_STATES.at
PLANT = PlantParams(cable="taut_slack")
M_Q, M_L, L, G = PLANT.m_q, PLANT.m_l, PLANT.l, PLANT.g
M = M_Q + M_L
DT = 1e-3


def _open_loop(thrust):
    return make_controller("open_loop", open_loop_thrust=tuple(thrust))


@pytest.fixture(scope="module")
def toss():
    v = 2.0  # upward, relative to the quadrotor [m/s]; apex 0.2 m, below the quadrotor
    r = simulate(_open_loop((0.0, 0.0, M_Q * G)), plant=PLANT, wind=None, t_final=0.6, dt=DT,
                 log_every=1, payload_velocity=(0.0, 0.0, v))
    return r, v


def test_toss_is_ballistic_while_slack_and_the_quadrotor_holds(toss):
    r, v = toss
    t = r.t
    slack = t < 2 * v / G - DT
    assert slack.sum() > 300
    p = r.series("payload_position")[0]
    # constant accelerations: RK4 is exact, so only rounding is left (1e-12 m is 1e4 ulps)
    np.testing.assert_allclose(p[slack, 2], -L + v * t[slack] - 0.5 * G * t[slack] ** 2,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(p[slack, :2], 0.0, atol=1e-12)
    q = r.series("q")[0]
    np.testing.assert_allclose(q[slack, :3], 0.0, atol=1e-12)
    cs = r.series("cable_states")[0]
    assert np.all(cs[slack, C.taut] == 0.0)
    assert np.all(r.series("tension")[0][slack] == 0.0)


def test_toss_retautens_at_the_closed_form_time(toss):
    r, v = toss
    t_star = 2 * v / G
    cs = r.series("cable_states")[0]
    after = r.t > t_star + DT
    # the distance along each RK4 sub-step is exactly the quadratic of the ballistic flight, so
    # the located time is inside the search's final bracket (EVENT_TOL_S) up to rounding
    assert np.all(np.abs(cs[after, C.event_time] - t_star) <= 2 * EVENT_TOL_S)
    assert np.all(cs[after, C.taut] == 1.0)


def test_toss_jerk_conserves_momentum_and_then_falls_as_one_body(toss):
    r, v = toss
    t_star = 2 * v / G
    after = r.t > t_star + DT
    tau = r.t[after] - t_star
    v_c = -M_L * v / M  # momentum m_L (-v) before the jerk, shared after it
    a = -M_L * G / M  # thrust m_Q g on the whole system, hanging straight
    qd = r.series("qd")[0][after]
    q = r.series("q")[0][after]
    # exact but for the event time (within 2e-10 s, velocity jump 2 m/s): 1e-8 is ample
    np.testing.assert_allclose(qd[:, 2], v_c + a * tau, atol=1e-8)
    np.testing.assert_allclose(q[:, 2], v_c * tau + 0.5 * a * tau ** 2, atol=1e-8)
    vl = r.series("cable_states")[0][after][:, C.payload_velocity + 2]
    np.testing.assert_allclose(vl, qd[:, 2], atol=1e-8)  # no relative velocity along the cable
    np.testing.assert_allclose(r.series("tension")[0][after, 0], M_Q * M_L * G / M, rtol=1e-9)
    np.testing.assert_allclose(q[:, 3:5], 0.0, atol=1e-12)


def test_tension_is_never_negative(toss, swing):
    for res in (toss[0], swing[0]):
        ten = r_valid(res, res.series("tension")[0, :, 0])
        assert np.all(ten >= 0.0)
        assert np.any(ten > 0.0) and np.any(ten == 0.0)  # both phases present


def r_valid(res, x):
    return x[:res.valid_rows(0)]


def test_jerk_on_random_states_conserves_momentum_and_kills_the_radial_velocity():
    rng = np.random.default_rng(7)
    o = 16
    for _ in range(50):
        s = np.zeros(16 + CABLE_STATES.size)
        s[:3] = rng.normal(size=3)
        s[8:11] = rng.normal(size=3)
        n = rng.normal(size=3)
        n[2] = -abs(n[2]) - 0.5  # below the quadrotor: beta, alpha well inside (-pi/2, pi/2)
        n /= np.linalg.norm(n)
        s[o:o + 3] = s[:3] + L * n
        v_rel = rng.normal(size=3)
        v_rel += (abs(v_rel @ n) + 0.1 - v_rel @ n) * n  # separating
        s[o + 3:o + 6] = s[8:11] + v_rel
        p_before = M_Q * s[8:11] + M_L * s[o + 3:o + 6]
        go_taut.py_func(s, o, M_Q, M_L, L)
        p_after = M_Q * s[8:11] + M_L * s[o + 3:o + 6]
        np.testing.assert_allclose(p_after, p_before, atol=1e-12)
        np.testing.assert_allclose((s[o + 3:o + 6] - s[8:11]) @ n, 0.0, atol=1e-12)
        # the swing written from the direction, its rates giving the same payload velocity
        a, b, ad, bd = s[3], s[4], s[11], s[12]
        nn = np.array([np.sin(b), np.cos(b) * np.sin(a), -np.cos(b) * np.cos(a)])
        np.testing.assert_allclose(nn, n, atol=1e-12)
        nd = np.array([np.cos(b) * bd, -np.sin(b) * bd * np.sin(a) + np.cos(b) * np.cos(a) * ad,
                       np.sin(b) * bd * np.cos(a) + np.cos(b) * np.sin(a) * ad])
        np.testing.assert_allclose(s[8:11] + L * nd, s[o + 3:o + 6], atol=1e-12)
        assert s[o + C.taut] == 1.0


GAMMA = math.radians(30.0)  # tilt of the thrust (towards +y): effective gravity at alpha = -30 deg
U_MAG = M * G
G_E = U_MAG / M_Q  # the relative coordinate's effective gravity [m/s^2]
TH_STAR = math.radians(100.0)  # angle from the effective "down" where the tension vanishes
# l w0^2 = 2 g_e cos th0 - 3 g_e cos th*, th0 = GAMMA (released at alpha = 0)
W0 = math.sqrt((2 * G_E * math.cos(GAMMA) - 3 * G_E * math.cos(TH_STAR)) / L)


def _t_star() -> float:
    """The time of th* by quadrature of dt = dth / th'(th), th'^2 from the energy."""
    def inv_rate(th):
        return 1.0 / math.sqrt(W0 ** 2 - 2 * G_E / L * (math.cos(GAMMA) - math.cos(th)))

    val, err = quad(inv_rate, GAMMA, TH_STAR, epsabs=1e-14, epsrel=1e-13)
    assert err < 1e-12
    return val


@pytest.fixture(scope="module")
def swing():
    t_star = _t_star()
    q0 = np.zeros(8)
    qd0 = np.zeros(8)
    qd0[3] = W0
    u = (0.0, U_MAG * math.sin(GAMMA), U_MAG * math.cos(GAMMA))
    r = simulate(_open_loop(u), plant=PLANT, wind=None, t_final=round(t_star + 0.03, 3),
                 dt=DT, log_every=1, q0=q0, qd0=qd0)
    return r, t_star


def test_swing_slackens_where_the_pendulum_tension_vanishes(swing):
    r, t_star = swing
    assert r.status[0] == 1
    cs = r.series("cable_states")[0]
    after = r.t > t_star + DT
    assert np.all(cs[after, C.taut] == 0.0)
    # RK4 at dt = 1 ms over 0.3 s of a 5-rad/s swing: phase error ~ (w dt)^4 w t ~ 1e-12 s,
    # and the search stops at a bracket of EVENT_TOL_S = 1e-10 s (measured here: 8e-14 s at
    # dt = 1 ms, 5e-15 s at 0.5 ms: the regula falsi ends far inside its bracket)
    assert abs(cs[after, C.event_time][0] - t_star) < 2 * EVENT_TOL_S
    before = r.t < t_star - DT
    alpha = r.series("q")[0][before, 3]
    assert abs(alpha[-1] + GAMMA - TH_STAR) < 0.02  # the last taut row, within a step's swing


def test_slack_payload_after_the_event_is_ballistic(swing):
    r, t_star = swing
    rows = np.nonzero(r.t > t_star + DT)[0][:r.valid_rows(0)]
    cs = r.series("cable_states")[0]
    k0 = rows[0]
    p0 = cs[k0, C.payload_position:C.payload_position + 3]
    v0 = cs[k0, C.payload_velocity:C.payload_velocity + 3]
    tau = (r.t[rows] - r.t[k0])[:, None]
    pred = p0 + v0 * tau - 0.5 * G * tau ** 2 * np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(cs[rows, C.payload_position:C.payload_position + 3], pred,
                               atol=1e-12)


@pytest.fixture(scope="module")
def taut_pair():
    c = make_controller("designed")
    out = {}
    for model in ("rigid", "taut_slack"):
        out[model] = simulate(c, plant=PlantParams(cable=model), wind=None, t_final=2.0, dt=DT)
    return out


def test_taut_phase_equals_the_rigid_cable(taut_pair):
    rig, ts = taut_pair["rigid"], taut_pair["taut_slack"]
    assert np.all(ts.series("cable_states")[0][:, C.taut] == 1.0)  # it never slackens
    for ch in ("q", "qd", "thrust", "torque", "xc"):
        np.testing.assert_allclose(ts.series(ch), rig.series(ch), rtol=0, atol=1e-12)
    # the tension the cable model logs against the rigid cable's, computed afterwards from the
    # logged accelerations (a second formula): agreement to rounding of a ~30 N force
    t_rig = cable_series(rig, PlantParams()).tension
    np.testing.assert_allclose(ts.series("tension")[0, :, 0], t_rig, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ts.series("payload_position"), rig.series("payload_position"),
                               atol=1e-12)


def test_bad_cable_model_and_payload_velocity_are_refused():
    with pytest.raises(ValueError, match=r'cable="elastic" is not valid; valid values'):
        PlantParams(cable="elastic")
    with pytest.raises(ValueError, match="payload_velocity.*needs plant.cable='taut_slack'"):
        simulate(make_controller("designed"), t_final=0.01, payload_velocity=(0, 0, 1))
    with pytest.raises(ValueError, match="payload_velocity=.*valid: 3 finite numbers"):
        simulate(make_controller("designed"), plant=PLANT, t_final=0.01,
                 payload_velocity=(0, 1))


def test_lanes_asked_for_the_slack_cable_say_they_run_on_the_scalar_path(toss, monkeypatch):
    import warnings

    import quadload.simulate as sim

    monkeypatch.setattr(sim, "_LEVEL_WARNED", set())
    r, v = toss
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        lane = simulate(_open_loop((0.0, 0.0, M_Q * G)), plant=PLANT, wind=None, t_final=0.6,
                        dt=DT, log_every=1, payload_velocity=(0.0, 0.0, v), engine="lanes")
        simulate(_open_loop((0.0, 0.0, M_Q * G)), plant=PLANT, wind=None, t_final=0.1, dt=DT,
                 payload_velocity=(0.0, 0.0, v), engine="lanes")
    said = [str(w.message) for w in got if "cable" in str(w.message)]
    assert len(said) == 1 and "scalar path" in said[0] and "taut_slack" in said[0]
    # it is the scalar path's run, bit for bit
    for f in ("status", "t_end", "last_state", "logs"):
        assert np.array_equal(getattr(lane, f), getattr(r, f), equal_nan=True), f
