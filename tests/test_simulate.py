"""The simulator: conservation laws, divergence handling, batch/chunk invariance, I/O."""

import numpy as np
import pytest

from quadload.controllers import make_controller
from quadload.dynamics import mechanical_energy
from quadload.params import PlantParams, WindParams
from quadload.simulate import simulate
from quadload.trajectory import MassSchedule

PLANT = PlantParams()
Q0 = np.array([0.0, 0.0, 0.0, 0.6, -0.4, 0.1, -0.2, 0.3])
QD0 = np.array([0.5, -0.3, 0.2, 0.8, -1.1, 0.1, 0.05, -0.5])
# in free fall the cable carries no load and the swing rates stay constant: keep them small
QD0_FALL = np.array([0.5, -0.3, 0.2, 0.03, -0.02, 0.1, 0.05, -0.5])
PLANT = PlantParams(inertia=(0.03, 0.04, 0.05))  # unequal inertia: gyroscopic terms act


def _energy_drift(u, tau=(0.0, 0.0, 0.0), qd0=QD0):
    ctrl = make_controller("open_loop", open_loop_thrust=u, open_loop_torque=tau)
    r = simulate(ctrl, plant=PLANT, t_final=10.0, dt=1e-3, q0=Q0, qd0=qd0, log_every=100)
    assert r.status[0] == 1
    q, qd = r.series("q")[0], r.series("qd")[0]
    E = mechanical_energy(q, qd, PLANT) - q[:, :3] @ np.asarray(u, float)
    return np.max(np.abs(E - E[0])) / abs(E[0])


def test_unforced_swinging_fall_conserves_energy():
    assert _energy_drift((0.0, 0.0, 0.0), qd0=QD0_FALL) < 1e-8


@pytest.mark.parametrize("u", [(0.0, 0.0, PLANT.m_total * PLANT.g),
                               (3.0, -2.0, PLANT.m_total * PLANT.g * 1.1)])
def test_constant_thrust_conserves_energy_minus_work(u):
    # E - U . xi is the conserved quantity under a constant inertial force U; with U = m g e3
    # the payload swings as a pendulum, exchanging energy with the quadrotor
    assert _energy_drift(u) < 1e-8


def test_divergence_stops_the_run_and_keeps_its_data():
    ctrl = make_controller("open_loop", open_loop_thrust=(0, 0, PLANT.m_total * PLANT.g),
                           open_loop_torque=(0.05, 0.0, 0.0))
    r = simulate(ctrl, plant=PLANT, t_final=10.0, dt=1e-3, log_every=10)
    assert r.status[0] == 3
    assert "angle limit" in r.reason(0) and "t = " in r.reason(0)
    # phi = (tau / I_x) t^2 / 2 reaches pi/2 at t = sqrt(pi I_x / tau)
    t_expect = np.sqrt(np.pi * PLANT.inertia[0] / 0.05)
    assert abs(r.t_end[0] - t_expect) < 2e-3
    rows = r.valid_rows(0)
    q = r.series("q")[0]
    assert np.all(np.isfinite(q[:rows])) and np.all(np.isnan(q[rows:]))
    assert abs(r.last_state[0, 5]) < np.pi / 2 and np.all(np.isfinite(r.last_state[0]))


def test_same_seed_same_numbers_and_batch_equals_single_runs():
    wind = WindParams()
    ctrls = [make_controller("designed"), make_controller("adoa"), make_controller("designed")]
    sched = MassSchedule(times=(0.0, 1.0), masses=(1.5, 1.0))
    kw = dict(plant=PLANT, wind=wind, t_final=2.0, log_every=20, mass_schedule=sched)
    batch = simulate(ctrls, seeds=[5, 6, 7], **kw)
    for i, (c, s) in enumerate(zip(ctrls, [5, 6, 7])):
        single = simulate(c, seeds=s, chunk_steps=333, **kw)
        assert np.array_equal(single.logs[0], batch.logs[i], equal_nan=True)
        assert np.array_equal(single.metrics[0], batch.metrics[i])
    again = simulate(ctrls, seeds=[5, 6, 7], **kw)
    assert np.array_equal(again.logs, batch.logs, equal_nan=True)
    other = simulate(ctrls[0], seeds=8, **kw)
    assert not np.array_equal(other.logs[0], batch.logs[0], equal_nan=True)


def test_outputs_written_atomically(tmp_path):
    r = simulate(make_controller("designed"), t_final=0.5, log_every=50)
    r.to_npz(tmp_path / "run.npz")
    r.to_csv(tmp_path / "run.csv")
    data = np.load(tmp_path / "run.npz")
    assert np.array_equal(data["q"], r.series("q"))
    csv = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    assert csv.shape == (r.valid_rows(0), 1 + r.logs.shape[2])
    header = (tmp_path / "run.csv").read_text().splitlines()[0]
    assert header.startswith("t,q.x,q.y,q.z,q.alpha")
    assert not list(tmp_path.glob(".*tmp*"))


@pytest.mark.parametrize("kw,field", [
    (dict(t_final=-1.0), "t_final"), (dict(dt=0.0), "dt"), (dict(dt=float("nan")), "dt"),
    (dict(log_every=0), "log_every"), (dict(angle_limit=2.0), "angle_limit"),
    (dict(thrust_model="rigid"), "thrust_model"),
])
def test_bad_simulation_input_is_named(kw, field):
    with pytest.raises(ValueError, match=field):
        simulate(make_controller("designed"), **kw)


def test_compiled_kernels_agree_with_their_python_source(tmp_path):
    """The same source run as plain Python (QUADLOAD_NO_JIT=1) gives the compiled numbers."""
    import os
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from quadload.simulate import simulate\n"
        "from quadload.controllers import make_controller\n"
        "from quadload.params import WindParams\n"
        "from quadload.trajectory import MassSchedule\n"
        "r = simulate([make_controller('designed'), make_controller('smc'),\n"
        "              make_controller('ado')], wind=WindParams(), seeds=[3, 4, 5],\n"
        "             t_final=0.2, log_every=5,\n"
        "             mass_schedule=MassSchedule(times=(0.0, 0.1), masses=(1.5, 1.0)))\n"
        "np.save(sys.argv[1], np.concatenate([r.logs.ravel(), r.metrics.ravel()]))\n")
    out = {}
    for mode in ("0", "1"):
        path = tmp_path / f"r{mode}.npy"
        env = {**os.environ, "QUADLOAD_NO_JIT": mode}
        subprocess.run([sys.executable, "-c", code, str(path)], check=True, env=env)
        out[mode] = np.load(path)
    a, b = out["0"], out["1"]
    fin = np.isfinite(a)
    assert np.array_equal(fin, np.isfinite(b))
    # libm and numpy's transcendental functions may differ in the last bit
    assert np.max(np.abs(a[fin] - b[fin]) / (1 + np.abs(a[fin]))) < 1e-12
