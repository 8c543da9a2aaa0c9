"""The paper's controller and observers: extraction, tracking, observer convergence, mass law."""

import math

import numpy as np
import pytest

from quadload.controllers import (
    N_PLANT_STATES,
    desired_attitude,
    make_controller,
)
from quadload.observers import mass_error_estimate, mass_law_rate
from quadload.params import PlantParams, WindParams
from quadload.simulate import simulate
from quadload.trajectory import Helix, MassSchedule


def _rot(phi, theta, psi):
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    Rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return Rz @ Ry @ Rx


def test_attitude_extraction_inverts_thrust(rng):
    for _ in range(500):
        U = rng.normal(0, 10, 3)
        U[2] = abs(U[2]) + 1e-3
        psi = rng.uniform(-math.pi, math.pi)
        phi, theta = desired_attitude(U[0], U[1], U[2], psi)
        T = np.linalg.norm(U)
        np.testing.assert_allclose(T * _rot(phi, theta, psi) @ [0, 0, 1], U, atol=1e-12 * T)
    assert desired_attitude(0.0, 0.0, 0.0, 1.0) == (0.0, 0.0)


def test_no_wind_known_mass_tracking_error_decays():
    plant = PlantParams()
    ctrl = make_controller("designed", mass_law="fixed", nominal_mass=plant.m_l)
    r = simulate(ctrl, plant=plant, t_final=25.0, log_every=10)
    assert r.status[0] == 1
    e = np.abs(r.series("e_xi1")[0])
    t = r.t
    assert e[t >= 20].max() < 1e-3
    assert e[(t > 1) & (t < 2)].max() > 10 * e[t >= 20].max()  # it decays, from a real error


@pytest.mark.parametrize("axis,k3", [(0, 20.0), (1, 20.0), (0, 8.0), (1, 35.0)])
def test_constant_disturbance_estimated_at_the_observer_rate(axis, k3):
    from quadload.params import Gains

    # a light payload: its swing would otherwise add its own reaction to what the observer sees
    plant = PlantParams(m_l=1e-3)
    # a mean wind alone makes a constant force lambda V|V| along its direction (no turbulence)
    wind = WindParams(w20=0.0, mean_wind=2.0, airspeed=1.0, direction=axis * math.pi / 2)
    ref = Helix(radius=0.0, rate=0.0, z0=0.0, climb=0.0, psi=0.0)
    k3s = tuple(k3 if i == axis else 20.0 for i in range(3))
    ctrl = make_controller("designed", mass_law="fixed", nominal_mass=plant.m_l,
                           gains=Gains(k3=k3s))
    r = simulate(ctrl, plant=plant, wind=wind, reference=ref, t_final=1.0, log_every=1)
    d_true = 0.4 * 2.0**2 / plant.m_total
    dh = r.series("d_hat_xi")[0, :, axis]
    t = r.t
    # the other horizontal axis sees no disturbance
    assert abs(r.series("d_hat_xi")[0, :, 1 - axis]).max() < 1e-3 * d_true
    # d_hat_dot = k3 (d - d_hat): d_hat = d (1 - exp(-k3 t)) for an exact model
    i1 = np.searchsorted(t, 1 / k3)
    assert dh[i1] / d_true == pytest.approx(1 - math.exp(-1), abs=0.03)
    assert abs(dh[t >= 5 / k3] - d_true).max() < 0.02 * d_true
    assert np.all(np.abs(r.series("e_xi1")[0][t >= 0.5]) < 0.05)


def test_mass_law_without_gamma2_is_the_law_without_convergence_term(rng):
    for _ in range(50):
        m, e2w, ww, g1 = rng.uniform(0, 3), rng.normal(), rng.uniform(0, 200), rng.uniform(0, 1)
        assert mass_law_rate(m, e2w, ww, g1, 0.0) == g1 * e2w
    plant = PlantParams()
    a = make_controller("without_convergence")
    b = make_controller("with_convergence", gains=a.gains.replace(gamma2=0.0))
    sched = MassSchedule(times=(0.0, 1.0), masses=(1.5, 0.5))
    ra = simulate(a, plant=plant, t_final=2.0, mass_schedule=sched)
    rb = simulate(b, plant=plant, t_final=2.0, mass_schedule=sched)
    assert np.array_equal(ra.logs, rb.logs, equal_nan=True)


def test_control_law_is_callable_from_python_and_finite():
    plant = PlantParams()
    for name in ("designed", "ado", "none", "adoa", "smc", "with_convergence"):
        c = make_controller(name)
        P = c.pack(plant)
        xc = c.initial_state(np.zeros(8), np.zeros(8), plant, plant.m_l)
        ref = Helix().evaluate(0.0)
        s = np.concatenate([np.zeros(N_PLANT_STATES), xc])
        for law in (c.kernel, c.law_kernel):  # the shared built-in kernel and the law's own
            ds, aux = np.zeros(N_PLANT_STATES + c.n_states), np.zeros(c.outputs.size)
            law(0.0, s, ref, P, ds, aux)
            assert np.all(np.isfinite(ds[N_PLANT_STATES:])) and np.all(np.isfinite(aux))
            assert aux[c.outputs["thrust"]][2] > 0  # thrust up towards the reference above


def test_thrust_and_tilt_limits_bind_and_are_counted():
    c = make_controller("designed", thrust_max=35.0, tilt_max=0.1)
    r = simulate(c, t_final=3.0)
    th = np.linalg.norm(r.series("thrust")[0], axis=1)
    assert np.nanmax(th) <= 35.0 + 1e-9
    sat = r.metric("saturated_steps")[0]
    assert sat[0] > 0 and sat[1] > 0
    unl = simulate(make_controller("designed"), t_final=3.0)
    assert unl.metric("saturated_steps")[0].sum() == 0


@pytest.mark.parametrize("thrust_max,tilt_max", [(35.0, math.pi / 2), (math.inf, 0.1),
                                                 (40.0, 0.05)])
def test_each_limit_holds_at_its_value_and_is_reached(thrust_max, tilt_max):
    # the logged thrust vector's magnitude and its angle from e3 stay within the limits and
    # reach them (a limit applied at another value, or not at all, fails), against the
    # unlimited run that exceeds them
    kw = dict(t_final=2.0, log_every=1, mass_schedule=MassSchedule(times=(0.0, 0.5),
                                                                   masses=(0.2, 2.5)))
    lim = simulate(make_controller("designed", thrust_max=thrust_max, tilt_max=tilt_max), **kw)
    free = simulate(make_controller("designed"), **kw)
    for r, bound in ((lim, True), (free, False)):
        u = r.series("thrust")[0]
        mag = np.linalg.norm(u, axis=1)
        tilt = np.arctan2(np.linalg.norm(u[:, :2], axis=1), u[:, 2])
        both = math.isfinite(thrust_max) and tilt_max < math.pi / 2
        if bound:
            # with both limits the tilt limit (applied second) shortens a clamped vector, so
            # only the bound, not the reach, holds for the magnitude
            if math.isfinite(thrust_max):
                assert mag.max() <= thrust_max * (1 + 1e-12)
                assert both or mag.max() == pytest.approx(thrust_max, rel=1e-9)
            if tilt_max < math.pi / 2:
                assert tilt.max() <= tilt_max + 1e-12
                assert tilt.max() == pytest.approx(tilt_max, rel=1e-9)
            sat = r.metric("saturated_steps")[0]
            assert bool(sat[0] > 0) == math.isfinite(thrust_max)
            assert bool(sat[1] > 0) == (tilt_max < math.pi / 2)
        else:
            assert mag.max() > thrust_max or tilt.max() > tilt_max


@pytest.mark.parametrize("kw,field", [(dict(thrust_max=0.0), "thrust_max"),
                                      (dict(tilt_max=2.0), "tilt_max"),
                                      (dict(observer="kalman"), "observer"),
                                      (dict(filter_wn=-1.0), "filter_wn"),
                                      (dict(delta1=(1, 2)), "delta1")])
def test_bad_controller_config_named(kw, field):
    with pytest.raises(ValueError, match=field):
        make_controller("designed", **kw)
    with pytest.raises(ValueError, match="controller"):
        make_controller("pid")


def test_observer_carries_the_mass_error_as_the_composite_law_assumes():
    # the premise of mass_law="composite": with no wind and a wrong fixed mass m_hat, the hover
    # thrust U_z = (m_Q + m_hat)(g - d_hat_z) must carry the true weight (m_Q + m_L) g, so
    # d_hat_z = g - (m_Q + m_L) g/(m_Q + m_hat) = -m_tilde g/(m_Q + m_hat): a force balance,
    # independent of the code, and d_hat = -m_tilde (W + l a)/(m_Q + m_L) with W_z = g - d_hat_z
    plant = PlantParams()
    hover = Helix(radius=0.0, rate=0.0, z0=0.0, climb=0.0, psi=0.0)
    m_wrong = 1.0
    ctrl = make_controller("designed", mass_law="fixed", nominal_mass=m_wrong)
    r = simulate(ctrl, plant=plant, reference=hover, t_final=3.0)
    dz = r.series("d_hat_xi")[0, -1, 2]
    m_tilde = plant.m_l - m_wrong
    assert dz == pytest.approx(plant.g - plant.m_total * plant.g / (plant.m_q + m_wrong), rel=1e-3)
    w = plant.g - dz
    assert dz == pytest.approx(-m_tilde * w / plant.m_total, rel=1e-3)
    est = mass_error_estimate(plant.m_q + m_wrong, dz * w, w * w)
    assert est == pytest.approx(m_tilde * (plant.m_q + m_wrong) / plant.m_total, rel=1e-3)


@pytest.mark.parametrize("name", ["designed", "none"])
def test_composite_mass_law_converges_to_the_true_mass_from_a_wrong_start(name):
    # no wind, m_hat(0) = 0.5 kg against 1.5 kg, then the payload drops to 1.0 and 0.5 kg (Fig. 6)
    plant = PlantParams()
    sched = MassSchedule(times=(0.0, 4.0, 8.0), masses=(1.5, 1.0, 0.5))
    ctrl = make_controller(name, mass_law="composite", m_hat0=0.5)
    r = simulate(ctrl, plant=plant, t_final=12.0, mass_schedule=sched)
    assert r.status[0] == 1
    t, mh = r.t, r.series("m_hat")[0, :, 0]
    for t_after, m_true in ((2.0, 1.5), (6.0, 1.0), (10.0, 0.5)):
        sel = (t >= t_after) & (t < t_after + 2.0)
        assert np.abs(mh[sel] - m_true).max() < 0.01 * m_true, (t_after, m_true)
    # against the literal law, which from the same start leaks towards 0 (Eq. 13's gamma2 term)
    lit = simulate(make_controller(name, m_hat0=0.5), plant=plant, t_final=3.0)
    assert abs(lit.series("m_hat")[0, -1, 0]) < 0.1 * plant.m_l


def test_prior_mass_law_converges_to_the_prior():
    # sigma-modification towards m_prior: with the observer absorbing the rest, e_xi2 -> 0 and the
    # law's equilibrium is m_hat = m_prior, whatever the true mass (1.5 kg) and the start (0.5 kg)
    plant = PlantParams()
    ctrl = make_controller("designed", mass_law="prior", m_prior=1.1, m_hat0=0.5)
    r = simulate(ctrl, plant=plant, t_final=6.0)
    assert r.status[0] == 1
    assert r.series("m_hat")[0, -1, 0] == pytest.approx(1.1, abs=1e-3)
    with pytest.raises(ValueError, match="m_prior"):
        make_controller("designed", mass_law="prior", m_prior=-1.0)
    with pytest.raises(ValueError, match="composite"):
        make_controller("ado", mass_law="composite")


@pytest.mark.parametrize("kw,field", [(dict(smc_kappa1=(1e6, 1.0, 1.0)), "smc_kappa1[0]"),
                                      (dict(smc_kappa2=(1.0, -1.0, 1.0)), "smc_kappa2[1]"),
                                      (dict(smc_eps1=0.0), "smc_eps1"),
                                      (dict(smc_eps2=1e9), "smc_eps2")])
def test_smc_gains_have_physical_ranges_named_with_their_units(kw, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")) as e:
        make_controller("smc", **kw)
    assert "valid range" in str(e.value) and "m/s" in str(e.value)
    make_controller("smc", smc_kappa1=(10.0, 10.0, 10.0), smc_eps1=0.03)  # the tuned baseline
