"""Sampled control, delay and sensor noise (:mod:`quadload.plant.sampling`).

* zero-order hold: the applied thrust changes only at sample instants (shifted by the delay);
* convergence: the sampled loop tends to the continuous one at first order in the period
  (measured gaps 10.3, 5.2, 2.1, 1.06 mm at 100-1000 Hz over 5 s: ratio 2.0 per halving);
* a position bias b: the loop regulates the measured position, so the true tracking error
  moves by b (an independent fact of any loop with integral action), checked against a
  noise-free run;
* white noise: same seed, same numbers; another seed, other numbers; no noise and no rate, the
  continuous path bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadload.controllers import make_controller
from quadload.params import PlantParams
from quadload.plant.sampling import ControlParams, SensorParams, plan_sampling
from quadload.scenarios import builtin_scenario
from quadload.simulate import simulate

SC = builtin_scenario(3)


def _run(t_final=2.0, **kw):
    return simulate(make_controller("designed"), reference=SC.reference, t_final=t_final,
                    mass_schedule=SC.mass_schedule, **kw)


@pytest.fixture(scope="module")
def continuous():
    return _run(log_every=10)


def test_zero_order_hold_and_delay_change_outputs_only_at_samples():
    every, delay = 20, 7  # 50 Hz at dt = 1 ms, 7 ms delay
    r = _run(t_final=0.5, log_every=1, control=ControlParams(rate_hz=50.0, delay_s=0.007))
    u = r.series("thrust")[0]
    changes = np.nonzero(np.any(np.diff(u, axis=0) != 0, axis=1))[0] + 1
    assert changes.size >= 20  # the helix is tracked: the output does change
    assert np.all((changes - delay) % every == 0)
    assert changes[0] == every + delay  # the first sample's output holds until the second's
    r0 = _run(t_final=0.5, log_every=1, control=ControlParams(rate_hz=50.0))
    c0 = np.nonzero(np.any(np.diff(r0.series("thrust")[0], axis=0) != 0, axis=1))[0] + 1
    assert np.all(c0 % every == 0)


def test_sampled_tends_to_continuous_at_first_order(continuous):
    xi = continuous.series("q")[0][:, :3]
    gaps = []
    for rate in (125.0, 250.0, 500.0):
        r = _run(log_every=10, control=ControlParams(rate_hz=rate))
        assert r.status[0] == 1
        gaps.append(np.max(np.abs(r.series("q")[0][:, :3] - xi)))
    assert gaps[0] > gaps[1] > gaps[2]
    assert 1.7 < gaps[0] / gaps[1] < 2.4 and 1.7 < gaps[1] / gaps[2] < 2.4


def test_position_bias_shifts_the_true_error_by_the_bias():
    seed, std = 4, 0.1
    clean = _run(t_final=12.0, seeds=seed)
    r = _run(t_final=12.0, seeds=seed, sensors=SensorParams(position_bias_std=std))
    # the bias is the first draw of the run's sensor stream (documented seeding)
    b = np.random.default_rng((seed, 0x5E45)).standard_normal(16)[:3] * std

    def err(res):
        return res.series("reference")[0][:, :3] - res.series("q")[0][:, :3]

    shift = (err(r) - err(clean))[-200:].mean(axis=0)
    np.testing.assert_allclose(shift, b, atol=2e-3)  # settled to 2 mm of a 0.1-m bias


def test_noise_seeded_per_run():
    s = SensorParams(position_std=0.01, attitude_rate_std=0.02)
    a = _run(t_final=0.5, seeds=[1, 2], sensors=s)
    b = _run(t_final=0.5, seeds=[1, 2], sensors=s)
    assert np.array_equal(a.logs, b.logs)
    assert not np.array_equal(a.logs[0], a.logs[1])


def test_no_noise_no_rate_is_the_continuous_path(continuous):
    r = _run(log_every=10, control=ControlParams(), sensors=SensorParams())
    assert np.array_equal(r.logs, continuous.logs)


def test_sampling_errors_name_the_field():
    with pytest.raises(ValueError, match="control.rate_hz=300.0 is not valid with dt"):
        plan_sampling(ControlParams(rate_hz=300.0), None, 1e-3, 100)
    with pytest.raises(ValueError, match="control.delay_s"):
        plan_sampling(ControlParams(delay_s=0.0005), None, 1e-3, 100)
    with pytest.raises(ValueError, match="rate_hz"):
        ControlParams(rate_hz=-1.0)
    with pytest.raises(ValueError, match="swing_std"):
        SensorParams(swing_std=-0.1)


def test_sampled_runs_on_every_level():
    for level in ("rigid", "rotors"):
        r = simulate(make_controller("designed"), plant=PlantParams(level=level),
                     t_final=0.3, control=ControlParams(rate_hz=200.0),
                     sensors=SensorParams(position_std=1e-3))
        assert r.status[0] == 1, (level, r.reason(0))
