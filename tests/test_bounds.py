"""The corrected error model and the LMI bound built on it, against simulation.

Each test checks against an independent fact: the numerically differentiated observer error of a
simulated run, the exact reachable peak of the impulse response (L1 norm), a scalar closed form,
and simulated runs built to stress the bound."""


import numpy as np
import pytest
from conftest import bang_bang_reached

from analysis.certificates.errors import true_regressor
from analysis.certificates.peak import axis_system, lmi_check, lmi_ellipsoid, reachable_peak
from analysis.linear.loops import hover_reference
from quadload.controllers import make_controller
from quadload.params import Gains, PlantParams
from quadload.scenarios import builtin_scenario, run_scenario

PLANT = PlantParams()


def _hover_run(ctrl, wind=None, t_final=6.0, log_every=1, seed=3):
    """A hover run wrapped as a ScenarioRun (so lmi_check finds its wind draws and masses)."""
    sc = builtin_scenario(1)
    sc = sc.with_overrides(controllers={"c": ctrl}, wind=wind, reference=hover_reference(),
                           seed=seed, t_final=t_final, log_every=log_every,
                           window=(0.0, t_final))
    return run_scenario(sc)


@pytest.fixture(scope="module")
def wrong_mass_hover():
    # hover, no wind, the mass estimate starts at 0.5 kg for a 1.5 kg payload
    return _hover_run(make_controller("designed", m_hat0=0.5))


def test_observer_error_equation_corrected_fits_paper_does_not(wrong_mass_hover):
    run = wrong_mass_hover
    r, ctrl = run.result, run.scenario.controllers["c"]
    m = PLANT.m_q + r.series("m_l")[0, :, 0]
    d_tilde = r.series("wind_force")[0, :, :3] / m[:, None] - r.series("d_hat_xi")[0]
    m_tilde = r.series("m_l")[0, :, 0] - r.series("m_hat")[0, :, 0]
    k3 = np.asarray(ctrl.gains.k3)
    rate = np.gradient(d_tilde, r.t, axis=0)[5:-5, 2]
    phi = true_regressor(r, 0, ctrl)
    corrected = (-k3 * d_tilde + k3 * m_tilde[:, None] * phi / m[:, None])[5:-5, 2]
    paper = (-k3 * d_tilde + m_tilde[:, None] * r.series("ubar_la")[0] / m[:, None])[5:-5, 2]
    scale = np.abs(rate).max()
    assert scale > 1.0
    assert np.abs(rate - corrected).max() < 3e-3 * scale  # central differences, dt = 1 ms
    assert np.abs(rate - paper).max() > 0.5 * scale


@pytest.fixture(scope="module")
def wrong_mass_helix():
    # the helix of scenario 1, no wind, m_hat(0) = 0.5 kg: the payload swings, so the
    # predicted payload acceleration a_c differs from the true a_t
    sc = builtin_scenario(1)
    return run_scenario(sc.with_overrides(controllers={"c": make_controller(
        "designed", m_hat0=0.5)}, wind=None, seed=3, t_final=4.0, log_every=1,
        window=(0.0, 4.0)))


def test_error_model_fits_x_y_z_on_the_helix_with_the_accel_mismatch(wrong_mass_helix):
    # numerically differentiated e2 and d_tilde of the simulation against the corrected model
    # x' = A x + B (0, w_m); w_m = m_tilde phi/m + m_L l (a_t - a_c)/m. Without the
    # acceleration-mismatch part the x/y residual is ~45 % of the rate (review finding 1).
    from analysis.certificates.errors import axis_states

    run = wrong_mass_helix
    r, ctrl = run.result, run.scenario.controllers["c"]
    st = axis_states(r, 0, PLANT, ctrl)
    g = ctrl.gains
    s = slice(10, -10)
    for j, ax in enumerate("xyz"):
        a = st["axes"][ax]
        x = a["x"]
        rate = np.gradient(x, r.t, axis=0)[s]
        A, B = axis_system(g.c1[j], g.k1[j], g.k3[j])
        pred = (x @ A.T + np.outer(a["w_m"], B[:, 1]))[s]
        old = (x @ A.T + np.outer(a["w_mass"], B[:, 1]))[s]
        for k in (1, 2):  # e2' and d_tilde'
            scale = np.abs(rate[:, k]).max()
            assert scale > 0.1, (ax, k)
            assert np.abs(rate[:, k] - pred[:, k]).max() < 3e-3 * scale, (ax, k)
        if ax != "z":
            assert np.abs(rate[:, 2] - old[:, 2]).max() > 0.2 * np.abs(rate[:, 2]).max(), ax


def test_lmi_and_l1_bounds_hold_on_the_helix(wrong_mass_helix):
    from analysis.certificates.dtfree import peak_to_peak_bound

    run = wrong_mass_helix
    ctrl = run.scenario.controllers["c"]
    out = lmi_check(run, 0, ctrl, PLANT)
    p2p = peak_to_peak_bound(run, 0, ctrl, PLANT)
    for ax in ("x", "y", "z"):
        a = out["axes"][ax]
        assert a["bound"] >= a["simulated_peak"] > 0, ax
        assert a["l1_bound"] >= a["simulated_peak"] and a["l1_holds"], ax
        b = p2p["axes"][ax]
        assert b["bound"] >= b["simulated_peak"] > 0, ax
    assert out["holds"] and p2p["holds"]


def test_lmi_bound_holds_with_wrong_initial_mass_and_the_old_model_does_not(wrong_mass_hover):
    run = wrong_mass_hover
    ctrl = run.scenario.controllers["c"]
    out = lmi_check(run, 0, ctrl, PLANT)
    z = out["axes"]["z"]
    # the mass coupling alone drives the bound (no wind)
    assert z["inputs"]["d_dot_max"] == 0.0 and z["inputs"]["w_m_max"] > 1.0
    assert out["holds"] and z["bound"] >= z["simulated_peak"] > 0
    # ... and it is tight: the simulated peak reaches a fair share of the bound
    assert z["simulated_peak"] > 0.2 * z["bound"]
    # the old model (mass input with gain 1 into d_tilde) certifies far less than what happens
    g = ctrl.gains
    A, _ = axis_system(g.c1[2], g.k1[2], g.k3[2])
    old = lmi_ellipsoid(A, np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
                        [0.0, z["inputs"]["w_m_max"]])
    assert old["bound"] < 0.2 * z["simulated_peak"]


def test_lmi_bound_holds_on_scenario2_payload_schedule():
    sc = builtin_scenario(2)
    run = run_scenario(sc.with_overrides(controllers={"designed": sc.controllers[
        "with_convergence"]}), t_final=24.0)
    out = lmi_check(run, 0, run.scenario.controllers["designed"], sc.plant)
    assert out["holds"] and out["model_applies"] is True
    body = run_scenario(run.scenario, t_final=1.0, thrust_model="body")
    assert lmi_check(body, 0, run.scenario.controllers["designed"], sc.plant)[
        "model_applies"] is False
    for ax in ("x", "y", "z"):
        a = out["axes"][ax]
        assert a["bound"] >= a["simulated_peak"] > 0, ax
        assert a["l1_bound"] >= a["simulated_peak"] and a["l1_holds"], ax


@pytest.mark.parametrize("gains", ["paper", 11, 12])
def test_lmi_bound_holds_with_wind_and_random_gains(gains):
    if gains == "paper":
        g = Gains()
    else:
        rng = np.random.default_rng(gains)
        g = Gains(c1=rng.uniform(0.8, 1.5, 3), k1=rng.uniform(0.8, 1.5, 3),
                  c2=rng.uniform(2, 5, 3), k2=rng.uniform(2, 5, 3), k3=rng.uniform(5, 30, 3),
                  k4=rng.uniform(3, 15, 3), gamma1=0.3, gamma2=0.5)
    sc = builtin_scenario(3)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"].replace(
        gains=g, m_hat0=1.0)}, seed=5)
    run = run_scenario(sc, t_final=6.0)
    out = lmi_check(run, 0, run.scenario.controllers["designed"], sc.plant)
    assert out["status"] == "finished"
    for ax, a in out["axes"].items():
        assert a["bound"] >= a["simulated_peak"] > 0, ax
        assert a["l1_bound"] >= a["simulated_peak"], ax
        assert a["holds"] and a["l1_holds"] and a["lmi_holds"], ax


def test_lmi_scalar_closed_form():
    # x' = -a x + w, |w| <= W: the invariant interval |x| <= W/a, so the bound is (W/a)^2
    a, W = 2.0, 3.0
    r = lmi_ellipsoid(np.array([[-a]]), np.array([[1.0]]), [W],
                      alphas=np.linspace(0.5, 3.5, 61))
    assert r["bound"] == pytest.approx((W / a) ** 2, rel=1e-4)
    assert reachable_peak(np.array([[-a]]), np.array([[1.0]]), [W]) == pytest.approx(
        (W / a) ** 2, rel=1e-3)


def test_lmi_bound_against_the_reachable_peak_sound_and_tight():
    # one input (attitude axis, k4 = 7): sup|x|^2 >= reachable peak; the bound must lie above
    # it and within a factor well below 2 (so a bound 2x too small fails)
    A, B = axis_system(2.0, 2.0, 7.0, mass_input=False)
    lmi = lmi_ellipsoid(A, B, [100.0])["bound"]
    reach = reachable_peak(A, B, [100.0])
    assert reach <= lmi <= 1.6 * reach
    # the mass input (translational z of Table 3): sound, and scales with W^2
    A, B = axis_system(2.0, 2.0, 20.0)
    b1 = lmi_ellipsoid(A, B[:, 1:], [3.0])["bound"]
    b2 = lmi_ellipsoid(A, B[:, 1:], [6.0])["bound"]
    assert b2 == pytest.approx(4 * b1, rel=1e-3)
    reach = reachable_peak(A, B[:, 1:], [3.0])
    assert reach <= b1 <= 3.0 * reach  # two-sided ellipsoid around an elongated reachable set


def test_axis_states_start_at_the_true_disturbance():
    # the observers start at d_hat(0) = 0, so d_tilde(0) = d(0) = F_w(0)/m or tau_w(0)/I,
    # taken from the wind draws independently of the logged estimates
    from analysis.certificates.errors import axis_states
    from quadload.wind import generate, wind_force

    sc = builtin_scenario(3)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"]}, seed=9)
    run = run_scenario(sc, t_final=0.1)
    st = axis_states(run.result, 0, sc.plant, sc.controllers["designed"])
    fw0 = wind_force(generate(sc.wind, 2, sc.dt, 9), sc.wind)[0]
    for j, ax in enumerate("xyz"):
        assert st["axes"][ax]["x"][0, 2] == pytest.approx(fw0[j] / sc.plant.m_total, rel=1e-9)
    for j, ax in enumerate(("phi", "theta", "psi")):
        assert st["axes"][ax]["x"][0, 2] == pytest.approx(fw0[5 + j] / sc.plant.inertia[j],
                                                           rel=1e-9)
        assert abs(st["axes"][ax]["x"][0, 2]) > 0


@pytest.mark.parametrize("c,k,ko,w", [(1.0, 1.0, 20.0, [0.0, 2.6]), (1.0, 1.0, 20.0, [100.0, 2.6]),
                                      (2.0, 2.0, 20.0, [0.0, 12.4])])
def test_l1_peak_bound_is_attained_by_a_bang_bang_input_and_tight(c, k, ko, w):
    # independent check: drive the axis model with w_j = w_max sign(h_kj(T - t)) (the input that
    # maximises x_k(T)) and integrate it with scipy's lsim; the reached |x_k(T)| must be <= p_k
    # and within 1 % of it, so a bound 2x too small (or a mass-input column scaled wrongly) fails.
    from analysis.certificates.peak import l1_peak_bound

    A, B = axis_system(c, k, ko)
    wv = np.asarray(w)
    r = l1_peak_bound(A, B, wv)
    for kk in range(3):
        reached = bang_bang_reached(A, B, wv, kk)
        assert reached <= r["peaks"][kk] * (1 + 1e-6), kk
        assert reached >= 0.99 * r["peaks"][kk], kk
    # tight on |x|^2 too: between the reachable peak and 1.2 x it
    keep = wv > 0
    reach = reachable_peak(A, B[:, keep], wv[keep], n_dir=200)
    assert reach <= r["bound"] <= 1.2 * reach
    # the LMI cross-check is sound (above) but looser; its refined alpha beats the 20-point grid
    lmi = lmi_ellipsoid(A, B, wv)
    assert lmi["bound"] >= r["bound"] / 1.2
    assert lmi["bound"] <= lmi_ellipsoid(A, B, wv, refine=False)["bound"] * (1 + 1e-6)


def test_lmi_transient_from_outside_the_ellipsoid_against_the_exact_solution():
    # x' = -a x + w, w = +W (worst case), x0 = 20 W/a far outside the ellipsoid: the exact
    # x(t) = W/a + (x0 - W/a) e^(-a t) must stay under the envelope at every t; its cross term
    # decays like e^(-a t), so an envelope decaying at 2 alpha (alpha = a here) fails.
    from analysis.certificates.peak import lmi_envelope

    a, W = 2.0, 3.0
    cert = lmi_ellipsoid(np.array([[-a]]), np.array([[1.0]]), [W])
    assert cert["alpha"] == pytest.approx(a, rel=1e-2)  # scalar: alpha* = a, P = a^2/W^2
    x0 = 20 * W / a
    t = np.linspace(0.0, 6.0, 3001)
    x = W / a + (x0 - W / a) * np.exp(-a * t)
    env, v0 = lmi_envelope(cert, np.array([x0]), t)
    assert v0 > 1
    assert np.all(x**2 <= env * (1 + 1e-9))
    assert np.any(x**2 > cert["bound"] * (1 + (v0 - 1) * np.exp(-2 * cert["alpha"] * t)))
    # 3-state axis model, no input: |e^(At) x0|^2 under the envelope of a certificate for W > 0
    A, B = axis_system(1.0, 1.0, 20.0)
    cert = lmi_ellipsoid(A, B, [100.0, 2.6])
    x0 = np.array([30.0, -40.0, 500.0])
    from analysis.certificates.peak import free_response

    xs = free_response(A, x0, t)
    env, v0 = lmi_envelope(cert, x0, t)
    assert v0 > 1 and np.all(np.sum(xs**2, axis=1) <= env * (1 + 1e-9))


def test_lmi_check_rate_inputs_are_the_logged_wind_force_differences():
    # d_dot_max per axis must be sup|diff(F_w/m)|/dt of the logged wind force (log_every = 1)
    sc = builtin_scenario(3)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"]}, seed=4,
                           log_every=1)
    run = run_scenario(sc, t_final=0.5)
    r = run.result
    m = PLANT.m_q + r.series("m_l")[0, :, 0]
    fw = r.series("wind_force")[0]
    dxi = np.abs(np.diff(fw[:, :3] / m[:, None], axis=0)).max(axis=0) / sc.dt
    deta = np.abs(np.diff(fw[:, 5:8] / np.array(PLANT.inertia), axis=0)).max(axis=0) / sc.dt
    out = lmi_check(run, 0, sc.controllers["designed"], sc.plant)
    got = [out["axes"][ax]["inputs"]["d_dot_max"] for ax in ("x", "y", "z", "phi", "theta",
                                                             "psi")]
    np.testing.assert_allclose(got, np.concatenate([dxi, deta]), rtol=1e-9)


def test_lmi_check_says_after_the_fact_and_not_certified_when_assumption4_fails():
    sc = builtin_scenario(3)
    run = run_scenario(sc.with_overrides(controllers={"designed": sc.controllers["designed"]}),
                       t_final=0.3)
    out = lmi_check(run, 0, sc.controllers["designed"], sc.plant)
    assert out["certified"] is False  # Dryden wind: Assumption 4 fails
    assert out["certified_for"].startswith("after-the-fact")
    assert "Assumption 4 fails" in out["certified_for"]
