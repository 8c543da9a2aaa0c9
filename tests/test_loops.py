"""Loop analysis: linearisation against closed forms and finite differences, stability,
margins of a textbook loop through the same code path, linear vs nonlinear response."""

import math

import control
import numpy as np
import pytest

from analysis.linear.loops import (
    closed_loop_iosys,
    equilibrium,
    hover_reference,
    interconnected_loop,
    loop_transfer,
    loops_summary,
    margins,
    open_loop_hover,
    plant_iosys,
)
from quadload.controllers import make_controller
from quadload.dynamics import forward_dynamics
from quadload.params import Gains, PlantParams, WindParams
from quadload.simulate import simulate

PLANT = PlantParams()


def test_open_loop_hover_linearisation_closed_form():
    lin = open_loop_hover(PLANT)
    lam = np.linalg.eigvals(lin.A)
    wn = math.sqrt(PLANT.g * PLANT.m_total / (PLANT.m_q * PLANT.l))
    osc = np.sort(lam[np.abs(lam) > 1e-3].imag)
    np.testing.assert_allclose(osc, [-wn, -wn, wn, wn], atol=1e-6)
    assert np.sum(np.abs(lam) < 1e-6) == 12  # six double integrators
    B = lin.B
    # instantaneous response: a horizontal force moves the quadrotor alone (the cable cannot
    # push), a vertical one moves both; the swing reacts with -1/(m_Q l)
    assert B[8 + 0, 0] == pytest.approx(1 / PLANT.m_q, rel=1e-6)
    assert B[8 + 1, 1] == pytest.approx(1 / PLANT.m_q, rel=1e-6)
    assert B[8 + 2, 2] == pytest.approx(1 / PLANT.m_total, rel=1e-6)
    assert B[8 + 4, 0] == pytest.approx(-1 / (PLANT.m_q * PLANT.l), rel=1e-6)
    assert B[8 + 5, 3] == pytest.approx(1 / PLANT.inertia[0], rel=1e-6)


def test_python_control_linearisation_matches_finite_differences(rng):
    P = plant_iosys(PLANT)
    x = np.concatenate([rng.uniform(-0.5, 0.5, 8), rng.normal(0, 0.5, 8)])
    u = np.concatenate([rng.normal(0, 5, 3) + [0, 0, 30], rng.normal(0, 0.1, 3),
                        rng.normal(0, 0.5, 8)])
    lin = control.linearize(P, x, u, copy_names=True)

    def f(xx, uu):
        return np.concatenate([xx[8:], forward_dynamics(xx[:8], xx[8:], uu[:3], uu[3:6],
                                                        uu[6:], PLANT)])

    h = 1e-6
    Jx = np.column_stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(16)])
    Ju = np.column_stack([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(14)])
    # python-control differences forward, these centrally: agreement to the forward error
    np.testing.assert_allclose(lin.A, Jx, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(lin.B, Ju, rtol=1e-5, atol=1e-5)
    assert lin.state_labels[3] == "alpha" and lin.input_labels[0] == "U_x"


def test_interconnect_and_compiled_loop_agree(rng):
    ctrl = make_controller("designed")
    ref = hover_reference()
    a = interconnected_loop(ctrl, PLANT, ref)
    b = closed_loop_iosys(ctrl, PLANT, ref)
    for _ in range(5):
        x = equilibrium(ctrl, PLANT, ref) + rng.normal(0, 0.05, 27)
        u = rng.normal(0, 0.1, 8)
        np.testing.assert_allclose(a.dynamics(0.3, x, u), b.dynamics(0.3, x, u), rtol=1e-10,
                                   atol=1e-10)


@pytest.fixture(scope="module")
def hover_summary():
    return loops_summary(omega=np.logspace(-2, 3, 200))


def test_paper_gains_closed_loop_stable_at_hover(hover_summary):
    s = hover_summary
    assert s["stable"] is True
    assert max(p[0] for p in s["closed_loop_poles"]) < 0
    sw = s["swing_mode"]
    assert sw["open_loop_rad_s"] == pytest.approx(3.4627, abs=1e-4)
    assert 0 < sw["closed_loop_damping"] < 1 and sw["closed_loop_rad_s"] > 0
    assert set(s["margins"]) == {"U_x", "U_y", "U_z", "tau_phi", "tau_theta", "tau_psi"}
    for m in s["margins"].values():
        assert m["min_abs_1_plus_L"] > 0 and m["disk"]["alpha"] > 0
    dc = s["wind_to_error"]["dc_gain_m_per_N"]
    assert dc["with_observer"]["x"] < 0.01 * dc["without_observer"]["x"]

    # without an observer and with the true mass, statically W_x = (1 + c k) e_1 and the
    # predicted sigma_ddot from the commanded acceleration gives m_L l a_1 = -m_L (1 + c k) e_1,
    # so U_x = m_Q (1 + c k) e_1 balances F: e_1 = F / (m_Q (1 + c_1 k_1)) (x and y); in z the
    # cable is rigid and a_3 = 0: e_1 = F / ((m_Q + m_L)(1 + c k))
    ctrl = make_controller("none", mass_law="fixed", nominal_mass=PLANT.m_l)
    ref = hover_reference()
    lin = control.linearize(closed_loop_iosys(ctrl, PLANT, ref),
                            equilibrium(ctrl, PLANT, ref), np.zeros(8))
    for i, (c, k) in enumerate(zip(Gains().c1, Gains().k1)):
        # (the unused controller states add poles at 0 that do not reach this channel)
        dcg = abs(np.asarray(control.frequency_response(lin[i, i], [1e-7]).complex).item())
        m = PLANT.m_q if i < 2 else PLANT.m_total
        assert dcg == pytest.approx(1 / (m * (1 + c * k)), rel=1e-6)


def test_constructed_unstable_gains_reported_and_confirmed_by_simulation():
    # the law cancels the payload's reaction, so the swing is left nearly undamped and only the
    # observer's lag acts on it; a stiffer position loop turns that lag into negative damping
    g = Gains(c1=(5, 5, 5), k1=(5, 5, 5))
    ctrl = make_controller("designed", gains=g)
    ref = hover_reference()
    xeq = equilibrium(ctrl, PLANT, ref)
    lin = control.linearize(closed_loop_iosys(ctrl, PLANT, ref), xeq, np.zeros(8))
    lam = lin.poles()
    assert lam.real.max() > 0
    s = loops_summary(gains=g, omega=np.logspace(-1, 2, 50))
    assert s["stable"] is False
    # the nonlinear loop started next to the equilibrium swings away from it at the growth
    # rate of the unstable pole
    x0 = xeq.copy()
    x0[3] += 1e-4
    r = simulate(ctrl, plant=PLANT, reference=ref, t_final=260.0, q0=x0[:8], qd0=x0[8:16],
                 xc0=x0[16:], log_every=20)
    a = r.series("q")[0, :, 3]
    t = r.t
    env = [np.abs(a[(t >= t0) & (t < t0 + 10)]).max() for t0 in (50.0, 250.0)]
    assert env[1] / env[0] == pytest.approx(math.exp(lam.real.max() * 200.0), rel=0.25)


def test_margins_of_a_textbook_loop_through_the_same_code_path():
    k = 4.0
    # six decoupled channels P_i = 1/(s+1)^3 and a static controller -k I: L_i = k/(s+1)^3
    G = control.tf([1], [1, 3, 3, 1])
    Gs = control.ss(G)
    A = np.kron(np.eye(6), Gs.A)
    B = np.kron(np.eye(6), Gs.B)
    C = np.kron(np.eye(6), Gs.C)
    P = control.ss(A, np.hstack([B, np.zeros((18, 8))]), C, 0)
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 6)), np.zeros((6, 0)), -k * np.eye(6))
    L = loop_transfer(P, K, 2)
    m = margins(L)
    wc = math.sqrt(k ** (2 / 3) - 1)
    pm = 180 - 3 * math.degrees(math.atan(wc))
    assert m["gain_db"] == pytest.approx(20 * math.log10(8 / k), abs=1e-3)
    assert m["phase_crossover_rad_s"] == pytest.approx(math.sqrt(3), rel=1e-4)
    assert m["phase_deg"] == pytest.approx(pm, abs=1e-3)
    assert m["crossover_rad_s"] == pytest.approx(wc, rel=1e-4)
    assert m["delay_s"] == pytest.approx(math.radians(pm) / wc, rel=1e-4)
    # vector margin: min over w of |1 + k/(1 + jw)^3|, by brute force
    w = np.logspace(-3, 4, 200001)
    vm = np.min(np.abs(1 + k / (1 + 1j * w) ** 3))
    assert m["min_abs_1_plus_L"] == pytest.approx(vm, rel=1e-3)


def test_linear_response_matches_nonlinear_for_a_small_step():
    ctrl = make_controller("designed")
    ref = hover_reference()
    xeq = equilibrium(ctrl, PLANT, ref)
    V = 0.35  # mean wind: constant F_x = 0.4 V^2 = 0.049 N and F_beta = 0.0025 V
    wind = WindParams(w20=0.0, mean_wind=V, airspeed=1.0)
    T = 10.0
    r = simulate(ctrl, plant=PLANT, wind=wind, reference=ref, t_final=T, q0=xeq[:8],
                 qd0=xeq[8:16], xc0=xeq[16:], log_every=10)
    lin = control.linearize(closed_loop_iosys(ctrl, PLANT, ref), xeq, np.zeros(8))
    u = np.zeros((8, r.t.size))
    u[0] = 0.4 * V * V
    u[4] = 0.0025 * V
    resp = control.forced_response(lin, r.t, u)
    y_lin = np.asarray(resp.outputs)
    y_nl = (r.series("q")[0] - xeq[:8]).T
    for i in (0, 4):  # x and beta
        peak = np.abs(y_nl[i]).max()
        assert peak > 0
        assert np.abs(y_lin[i] - y_nl[i]).max() < 0.02 * peak


def test_cli_loops_json(capsys, tmp_path):
    import json

    from quadload.cli import main

    assert main(["loops", "--json", "--plot", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"open_loop_poles", "closed_loop_poles", "swing_mode", "margins", "stable"}
    assert set(out["swing_mode"]) >= {"open_loop_rad_s", "closed_loop_rad_s",
                                      "closed_loop_damping"}
    assert set(out["margins"]["U_x"]) >= {"gain_db", "phase_deg", "delay_s"}
    assert len(list(tmp_path.glob("*.png"))) == 3


# ------------------------------------------------------------------ margins checked by closing
# the loop through the perturbation they claim to tolerate
def _closed_loop_stable(L) -> bool:
    return bool(np.all(control.feedback(L, 1).poles().real < 0))


@pytest.fixture(scope="module")
def hover_Ux():
    _, (lin, Pl, Kl) = loops_summary(omega=np.logspace(-2, 3, 50), return_systems=True)
    L = loop_transfer(Pl, Kl, 0)
    return L, margins(L)


def test_delay_margin_is_the_minimum_over_all_gain_crossovers(hover_Ux):
    L, m = hover_Ux
    assert len(m["gain_crossovers_rad_s"]) >= 3
    # the binding crossover is not the one with the smallest phase margin
    assert m["delay_s"] == pytest.approx(min(m["delays_at_crossovers_s"]))
    assert m["delay_s"] < 0.1
    for f, stable in ((0.95, True), (1.05, False)):
        num, den = control.pade(f * m["delay_s"], 10)
        assert _closed_loop_stable(L * control.tf(num, den)) is stable, f


def test_lower_gain_margin_by_scaling_the_loop(hover_Ux):
    L, m = hover_Ux
    assert m["gain_lower_db"] < 0 and m["gain_kind"] == "lower"
    assert m["gain_lower_db"] == pytest.approx(-20.6, abs=0.1)
    k = 10 ** (m["gain_lower_db"] / 20)
    assert _closed_loop_stable(L * (1.05 * k)) and not _closed_loop_stable(L * (0.95 * k))
    assert _closed_loop_stable(L)


def test_disk_margin_closed_form_textbook_loop():
    L = control.tf([4], [1, 3, 3, 1])
    m = margins(L)
    # balanced disk margin alpha = 1/max_w |S - 1/2| (Seiler, Packard, Gahinet 2020, skew 0)
    w = np.logspace(-3, 3, 200001)
    S = 1 / (1 + 4 / (1 + 1j * w) ** 3)
    alpha = 1 / np.max(np.abs(S - 0.5))
    assert m["disk"]["alpha"] == pytest.approx(alpha, rel=1e-3)
    assert m["disk"]["gain_db"] == pytest.approx(3.32, abs=0.005)
    a = m["disk"]["alpha"]
    assert m["disk"]["gain_db"] == pytest.approx(20 * math.log10((2 + a) / (2 - a)), rel=1e-6)
    assert m["gain_upper_db"] == pytest.approx(20 * math.log10(2), abs=1e-6)
    assert m["gain_lower_db"] == -math.inf and m["gain_kind"] == "upper"
    # closing through the disk's gain perturbation (1 + a/2)/(1 - a/2) just inside: stable
    assert _closed_loop_stable(L * (0.99 * (2 + a) / (2 - a)))


def test_hover_disk_gain_margin_in_db_once(hover_Ux):
    L, m = hover_Ux
    a = m["disk"]["alpha"]
    assert m["disk"]["gain_db"] == pytest.approx(20 * math.log10((2 + a) / (2 - a)), rel=1e-6)
    assert m["disk"]["gain_db"] == pytest.approx(6.88, abs=0.02)
    # python-control's own disk margin (which returns dB) on a coarser grid agrees
    dm, dgm, dpm = control.disk_margins(L, np.logspace(-2, 3, 3000), skew=0.0)
    assert m["disk"]["alpha"] == pytest.approx(dm, rel=2e-3)
    assert m["disk"]["gain_db"] == pytest.approx(dgm, rel=2e-3)


def test_loop_breaking_on_a_coupled_plant_with_dynamic_controller(rng):
    # a random coupled 6-input plant and a dynamic 6x6 controller; L_i against the closed form
    # L_i = -e_i' (I - K P S)^-1 K P e_i (u = S w + e_i v, w = K y) and its closed loop against
    # control.feedback of the whole loop (positive feedback, u = K y)
    n, nk = 5, 3
    P = control.ss(rng.normal(size=(n, n)) - 3 * np.eye(n),
                   np.hstack([rng.normal(size=(n, 6)), np.zeros((n, 8))]), rng.normal(size=(4, n)),
                   0)
    K = control.ss(-2 * np.eye(nk) + 0.3 * rng.normal(size=(nk, nk)), rng.normal(size=(nk, 4)),
                   0.5 * rng.normal(size=(6, nk)), 0.2 * rng.normal(size=(6, 4)))
    P6 = P[:, :6]
    for ch in (0, 3):
        L = loop_transfer(P, K, ch)
        e = np.zeros((6, 1))
        e[ch] = 1
        S = np.eye(6) - e @ e.T
        for w in (0.1, 1.0, 7.0):
            Pj = np.asarray(P6(1j * w))
            Kj = np.asarray(K(1j * w))
            ref = -(e.T @ np.linalg.solve(np.eye(6) - Kj @ Pj @ S, Kj @ Pj @ e)).item()
            assert complex(np.asarray(L(1j * w)).item()) == pytest.approx(ref, rel=1e-8)
        whole = control.feedback(P6, K, sign=1)
        np.testing.assert_allclose(np.sort_complex(control.feedback(L, 1).poles()),
                                   np.sort_complex(whole.poles()), rtol=1e-6, atol=1e-8)


def test_swing_mode_by_participation_factors():
    from analysis.linear.loops import participation_factors

    # participation factors of a diagonalisable A in a scaled basis are unchanged by the scaling
    A = np.array([[0.0, 1.0, 0, 0], [-12.0, -0.2, 3.0, 0], [0, 0, 0, 1.0], [1.0, 0, -50.0, -5.0]])
    T = np.diag([1.0, 1.0, 1e3, 1e3])
    lam1, p1 = participation_factors(A)
    lam2, p2 = participation_factors(T @ A @ np.linalg.inv(T))
    o1, o2 = np.argsort(lam1), np.argsort(lam2)
    np.testing.assert_allclose(p1[:, o1], p2[:, o2], atol=1e-9)
    np.testing.assert_allclose(p1.sum(axis=0), 1.0)


def test_body_thrust_model_loops_and_frozen_time_labels(hover_summary):
    s = loops_summary(omega=np.logspace(-1, 2, 40), thrust_model="body")
    assert s["thrust_model"] == "body" and s["stable"]
    # the horizontal components of U reach the plant only through |U|: at hover L = 0
    assert "does not reach the plant" in s["margins"]["U_x"]["note"]
    # the attitude loop carries the translational one: its margins shrink against commanded
    assert (s["margins"]["tau_phi"]["disk"]["alpha"]
            < hover_summary["margins"]["tau_phi"]["disk"]["alpha"])


def test_upper_gain_margins_are_verified_by_closing_the_loop(hover_Ux):
    # the frequency response has a phase crossover of U_x at ~144 dB (|L| ~ 6e-8 near a lightly
    # damped zero): a numerical artefact, the loop closed with +145 dB is still stable, so no
    # upper margin is reported within +/-60 dB (review finding 8)
    L, m = hover_Ux
    assert any(c > 100 for c in m["gain_candidates_db"])
    assert m["gain_upper_db"] == math.inf and m["gain_verified"] is True
    for db in (30.0, 60.0, 145.0):
        assert _closed_loop_stable(L * 10 ** (db / 20)), db
    # the lower margin stays the one closing the loop confirms (-20.6 dB)
    assert m["gain_lower_db"] == pytest.approx(-20.6, abs=0.1)
    # a loop with a real upper margin keeps it exactly (4/(s+1)^3: 2, i.e. 6.02 dB)
    mt = margins(control.tf([4], [1, 3, 3, 1]))
    assert mt["gain_upper_db"] == pytest.approx(20 * math.log10(2), abs=1e-6)
    assert mt["gain_verified"] is True


def test_disk_phase_margin_closed_form_and_python_control(hover_Ux):
    L, m = hover_Ux
    a = m["disk"]["alpha"]
    assert m["disk"]["phase_deg"] == pytest.approx(math.degrees(2 * math.atan(a / 2)), rel=1e-9)
    _, _, dpm = control.disk_margins(L, np.logspace(-2, 3, 3000), skew=0.0)
    assert m["disk"]["phase_deg"] == pytest.approx(dpm, rel=2e-3)


@pytest.mark.parametrize("law,m_ref", [("prior", 0.7), ("composite", None), ("fixed", 1.2)])
def test_hover_equilibrium_mass_estimate_by_mass_law(law, m_ref):
    # at hover (e = 0) the prior law leaks to m_prior, the composite law to the true payload;
    # the z observer then carries the rest of the weight: (m_Q + m_hat)(g - d_hat_z) = m g
    from analysis.linear.loops import hover_mass_estimate

    kw = {"prior": {"m_prior": m_ref}, "fixed": {"nominal_mass": m_ref}}.get(law, {})
    obs = "ndo"
    ctrl = make_controller("designed", mass_law=law, observer=obs, **kw)
    expect = PLANT.m_l if m_ref is None else m_ref
    assert hover_mass_estimate(ctrl, PLANT) == pytest.approx(expect)
    x = equilibrium(ctrl, PLANT, hover_reference())
    assert x[16] == pytest.approx(expect, abs=1e-9)
    g = PLANT.g
    assert x[19] == pytest.approx(g - PLANT.m_total * g / (PLANT.m_q + expect), abs=1e-8)


def test_body_thrust_margins_hold_when_the_loop_is_closed_through_them():
    # every finite margin the body-thrust analysis reports, closed through the perturbation it
    # claims to tolerate: a Pade(10) delay at 0.95x the delay margin is stable and at 1.05x
    # unstable; gains just inside the gain margins stable, just outside unstable; the disk's
    # gain interval (just inside) stable
    _, (lin, Pl, Kl) = loops_summary(omega=np.logspace(-2, 3, 50), thrust_model="body",
                                     return_systems=True)
    checked = 0
    for ch, name in enumerate(("U_x", "U_y", "U_z", "tau_phi", "tau_theta", "tau_psi")):
        L = loop_transfer(Pl, Kl, ch)
        m = margins(L)
        if "does not reach the plant" in m.get("note", ""):  # U_x, U_y at hover (L = 0)
            continue
        assert _closed_loop_stable(L), name
        if math.isfinite(m["delay_s"]):
            for f, stable in ((0.95, True), (1.05, False)):
                num, den = control.pade(f * m["delay_s"], 10)
                assert _closed_loop_stable(L * control.tf(num, den)) is stable, (name, f)
            checked += 1
        for key, inside, outside in (("gain_lower_db", 1.05, 0.95),
                                     ("gain_upper_db", 0.95, 1.05)):
            if math.isfinite(m[key]):
                k = 10 ** (m[key] / 20)
                assert _closed_loop_stable(L * (inside * k)), (name, key)
                assert not _closed_loop_stable(L * (outside * k)), (name, key)
                checked += 1
        a = m["disk"]["alpha"]
        if a < 2:
            for k in (0.99 * (2 + a) / (2 - a), 1.01 * (2 - a) / (2 + a)):
                assert _closed_loop_stable(L * k), (name, k)
    assert checked >= 4


def test_gain_margin_search_meets_its_tolerance_on_a_routh_hurwitz_closed_form():
    # L = k N/D with D = s^3 + 3 s^2 - 1/2, N = -s^2 + s + 1: the closed loop D + k N =
    # s^3 + (3 - k) s^2 + k s + (k - 1/2) is stable (Routh-Hurwitz) exactly for
    # 1/2 < k < 1 + sqrt(3/2), so at k = 1 the margins are 20 log10(1/2) and
    # 20 log10(1 + sqrt(3/2)); the search promises 1e-4 relative in gain (8.7e-4 dB)
    from analysis.linear.loops import verified_gain_margins

    L = control.tf([-1.0, 1.0, 1.0], [1.0, 3.0, 0.0, -0.5])
    tol_db = 20 * math.log10(1 + 1e-4)
    lo, up = 20 * math.log10(0.5), 20 * math.log10(1 + math.sqrt(1.5))
    v = verified_gain_margins(L)
    assert v["nominal_stable"]
    assert abs(v["lower_db"] - lo) <= tol_db and abs(v["upper_db"] - up) <= tol_db, v
    m = margins(L)
    assert m["gain_verified"]
    assert m["gain_lower_db"] == pytest.approx(lo, abs=tol_db)
    assert m["gain_upper_db"] == pytest.approx(up, abs=tol_db)
    # outside the interval the loop closed at unit gain is unstable: no margins claimed
    assert verified_gain_margins(control.tf([-3.0, 3.0, 3.0], [1.0, 3.0, 0.0, -0.5])) == {
        "lower_db": None, "upper_db": None, "nominal_stable": False}
