"""Plant levels ``rigid`` and ``rotors`` against independent facts.

* torque-free rotation of the rigid level: rotational kinetic energy and the inertial angular
  momentum R(eta) I omega conserved; the axisymmetric body's precession of the body rates at the
  closed-form rate ``Omega = (I_a - I_t) / I_t r``; a spin about the intermediate axis growing at
  the linearised rate ``r sqrt((I_y - I_z)(I_z - I_x) / (I_x I_y))``, about the major and minor
  axes staying small;
* the whole rigid plant conserves its mechanical energy without input (free fall, swinging
  payload, tumbling body);
* the rotors level's mixer inverts its wrench map exactly inside the limits and clips each rotor
  at them; with fast, unlimited motors the rotors level tends to the rigid level as
  ``tau_motor`` shrinks, at first order.

Tolerances: RK4 at dt = 1 ms on these motions keeps the invariants to about 1e-12 relative
(measured here: rotational energy 2e-14, momentum 2e-12, total energy 2e-14, precession
closed form 1e-12 rad/s); 1e-9 leaves margin across CPUs and is seven orders below the momentum
drift of a body without the gyroscopic term (``test_gyroscopic_term_matters``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadload.controllers import make_controller
from quadload.controllers.open_loop import OpenLoop
from quadload.dynamics import mechanical_energy
from quadload.params import PlantParams, RotorParams
from quadload.plant import body_rates, euler_rates, mix, rotor_wrench
from quadload.simulate import simulate


def _rot(phi, theta, psi):
    """ZYX rotation matrix R = Rz(psi) Ry(theta) Rx(phi), body to inertial (independent of the
    package's code)."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    rz = np.array([[cps, -sps, 0], [sps, cps, 0], [0, 0, 1]])
    ry = np.array([[cth, 0, sth], [0, 1, 0], [-sth, 0, cth]])
    rx = np.array([[1, 0, 0], [0, cph, -sph], [0, sph, cph]])
    return rz @ ry @ rx


def _free_spin(inertia, omega0, t_final=3.0, eta0=(0.0, 0.0, 0.0), swing=(0.0, 0.0),
               swing_rate=(0.0, 0.0)):
    """Torque-free, thrust-free run of the rigid level from body rates ``omega0``."""
    plant = PlantParams(level="rigid", inertia=inertia)
    q0 = np.zeros(8)
    q0[3:5] = swing
    q0[5:8] = eta0
    qd0 = np.zeros(8)
    qd0[3:5] = swing_rate
    qd0[5:8] = euler_rates.py_func(eta0[0], eta0[1], *omega0)
    res = simulate(OpenLoop(), plant=plant, t_final=t_final, q0=q0, qd0=qd0, log_every=10)
    assert res.status[0] == 1, res.reason(0)
    return plant, res


def test_euler_rate_maps_are_inverse():
    rng = np.random.default_rng(3)
    for _ in range(20):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        w = rng.normal(size=3)
        back = body_rates.py_func(phi, theta, *euler_rates.py_func(phi, theta, *w))
        np.testing.assert_allclose(back, w, rtol=0, atol=1e-12)


def test_torque_free_energy_and_momentum_conserved():
    inertia = (0.02, 0.03, 0.045)
    plant, res = _free_spin(inertia, (0.8, -0.5, 3.0), eta0=(0.2, -0.1, 0.3))
    w = res.series("level_states")[0]
    eta = res.series("q")[0][:, 5:8]
    I = np.array(inertia)
    energy = 0.5 * np.sum(I * w * w, axis=1)
    L = np.array([_rot(*e) @ (I * wi) for e, wi in zip(eta, w)])
    assert np.ptp(energy) / energy[0] < 1e-9
    assert np.max(np.abs(L - L[0])) / np.linalg.norm(L[0]) < 1e-9
    # the body rates really move (not a trivial steady spin)
    assert np.ptp(w[:, 0]) > 0.5
    # the logged Euler rates are those of the body rates (the controller's outputs)
    qd = res.series("qd")[0][:, 5:8]
    np.testing.assert_allclose(qd, np.stack(euler_rates.py_func(eta[:, 0], eta[:, 1], w[:, 0],
                                                                w[:, 1], w[:, 2]), axis=1),
                               rtol=0, atol=1e-12)


def test_axisymmetric_precession_closed_form():
    it, ia = 0.03, 0.05
    p0, q0, r0 = 0.3, 0.1, 4.0
    _, res = _free_spin((it, it, ia), (p0, q0, r0))
    w = res.series("level_states")[0]
    om = (ia - it) / it * r0
    t = res.t
    np.testing.assert_allclose(w[:, 0], p0 * np.cos(om * t) - q0 * np.sin(om * t), atol=1e-9)
    np.testing.assert_allclose(w[:, 1], p0 * np.sin(om * t) + q0 * np.cos(om * t), atol=1e-9)
    np.testing.assert_allclose(w[:, 2], r0, atol=1e-12)


@pytest.mark.parametrize("inertia,kind", [((0.02, 0.03, 0.045), "major"),
                                          ((0.045, 0.03, 0.02), "minor"),
                                          ((0.02, 0.045, 0.03), "intermediate")])
def test_spin_stability_by_axis(inertia, kind):
    r0, eps = 5.0, 1e-4
    _, res = _free_spin(inertia, (eps, eps, r0), t_final=3.0)
    w = res.series("level_states")[0]
    ix, iy, iz = inertia
    if kind != "intermediate":
        assert np.max(np.abs(w[:, :2])) < 10 * eps
        return
    lam = r0 * math.sqrt((iy - iz) * (iz - ix) / (ix * iy))
    # growth of the perturbation while it is small (linear regime): slope of log|omega_xy|
    amp = np.hypot(w[:, 0], w[:, 1])
    sel = (res.t > 0.5) & (amp < 1e-2)
    slope = np.polyfit(res.t[sel], np.log(amp[sel]), 1)[0]
    assert slope == pytest.approx(lam, rel=0.03)
    assert amp[-1] > 100 * eps


def test_gyroscopic_term_matters():
    """The other direction: the momentum check of ``test_torque_free_energy_and_momentum_
    conserved`` fails for a body without the gyroscopic term (constant body rates, the same
    kinematics, integrated here by scipy): its inertial momentum drifts by O(1)."""
    from scipy.integrate import solve_ivp

    inertia = np.array((0.02, 0.03, 0.045))
    w0 = np.array((0.8, -0.5, 3.0))
    sol = solve_ivp(lambda t, e: euler_rates.py_func(e[0], e[1], *w0), (0, 3.0),
                    [0.2, -0.1, 0.3], rtol=1e-10, atol=1e-12)
    L = np.array([_rot(*e) @ (inertia * w0) for e in sol.y.T])
    assert np.max(np.abs(L - L[0])) / np.linalg.norm(L[0]) > 1e-2
    _, res = _free_spin(tuple(inertia), tuple(w0), eta0=(0.2, -0.1, 0.3))
    assert np.ptp(res.series("level_states")[0][:, :2], axis=0).min() > 0.5


def test_rigid_energy_conserved_without_input():
    inertia = (0.02, 0.03, 0.045)
    # free fall (no thrust): the payload circles the vehicle from its initial swing rates
    plant, res = _free_spin(inertia, (0.4, 0.2, 2.0), swing=(0.4, -0.3), swing_rate=(0.3, -0.2),
                            t_final=1.5)
    q = res.series("q")[0]
    qd = res.series("qd")[0].copy()
    w = res.series("level_states")[0]
    qd[:, 5:8] = 0.0  # the rotational energy is the body's, from its body rates
    e = mechanical_energy(q, qd, plant) + 0.5 * np.sum(np.array(inertia) * w * w, axis=1)
    assert np.ptp(q[:, 3]) > 0.2  # the payload moves
    assert np.ptp(e) / abs(plant.m_total * plant.g * plant.l) < 1e-9


def test_mixer_inverts_the_wrench_and_clips():
    r = RotorParams()
    T, tx, ty, tz = 30.0, 0.3, -0.2, 0.05
    f = mix.py_func(T, tx, ty, tz, r.arm_length, r.k_thrust, r.k_drag, np.inf)
    w = [math.sqrt(fi / r.k_thrust) for fi in f]
    np.testing.assert_allclose(rotor_wrench.py_func(*w, r.arm_length, r.k_thrust, r.k_drag),
                               (T, tx, ty, tz), rtol=1e-12, atol=1e-12)
    # beyond the limits: each rotor clipped to [0, f_max]
    f = mix.py_func(30.0, 5.0, 0.0, 0.0, r.arm_length, r.k_thrust, r.k_drag, 9.0)
    assert min(f) == 0.0 and max(f) == 9.0


@pytest.fixture(scope="module")
def rigid_designed():
    res = simulate(make_controller("designed"), plant=PlantParams(level="rigid"), t_final=3.0,
                   log_every=10)
    assert res.status[0] == 1
    return res


def test_rotors_tend_to_rigid_as_motor_lag_shrinks(rigid_designed):
    xi = rigid_designed.series("q")[0][:, :3]
    errs = []
    for tau in (0.008, 0.004, 0.002):
        plant = PlantParams(level="rotors", rotors=RotorParams(
            tau_motor=tau, thrust_max_per_rotor=math.inf))
        res = simulate(make_controller("designed"), plant=plant, t_final=3.0, log_every=10)
        assert res.status[0] == 1
        errs.append(np.max(np.abs(res.series("q")[0][:, :3] - xi)))
    # first order in tau: halving tau halves the gap (ratios measured 2.01-2.03; gap 7.3e-4 m
    # at tau = 2 ms)
    assert errs[0] > errs[1] > errs[2]
    assert 1.8 < errs[0] / errs[1] < 2.3 and 1.8 < errs[1] / errs[2] < 2.3
    assert errs[2] < 1.5e-3


def test_rotor_limits_change_the_answer(rigid_designed):
    """The other direction: a per-rotor limit below hover (4 x 7.5 N < 3.3 kg x 9.81 m/s^2)
    cannot hold the altitude the rigid level tracks."""
    plant = PlantParams(level="rotors", rotors=RotorParams(tau_motor=0.002,
                                                           thrust_max_per_rotor=7.5))
    res = simulate(make_controller("designed"), plant=plant, t_final=3.0, log_every=10)
    assert res.status[0] == 1
    z = res.series("q")[0][:, 2]
    z_rigid = rigid_designed.series("q")[0][:, 2]
    assert z[-1] < z_rigid[-1] - 1.0


def test_level_errors_name_the_field():
    with pytest.raises(ValueError, match=r"level=\"rigd\" is not valid"):
        PlantParams(level="rigd")
    with pytest.raises(ValueError, match="tau_motor"):
        RotorParams(tau_motor=0.0)
    with pytest.raises(ValueError, match=r"dt=0\.001 is out of range for plant\.rotors"):
        simulate(OpenLoop(), plant=PlantParams(level="rotors",
                                               rotors=RotorParams(tau_motor=1e-4)),
                 t_final=0.01)


def test_paper_level_untouched_by_level_fields():
    """The default plant is the paper level; a rigid run's log has the level's own states."""
    assert PlantParams().level == "paper"
    r = simulate(OpenLoop(), t_final=0.01)
    assert "level_states" not in r.layout and r.meta["plant_level"] == "paper"
