"""Certificates that claim exactly what they prove: the sharp corrected threshold of Theorem 1
(SDP over weighted Lyapunov functions) checked by independent methods in both directions, the
premises behind every "certified", and the held-wind factor of the L1 bound."""

import math

import numpy as np
import pytest
from scipy import linalg, optimize

from analysis.certificates.sharp import (
    gamma_min,
    paper_v_threshold,
    q_matrices,
    required_gamma,
    sharp_constants,
    weights_at,
)
from quadload.params import Gains, WindParams

CASES = [Gains(),  # Table 3: k1 = (1, 1, 2), k3 = 20
         Gains(c1=(0.5, 2, 1), k1=(0.7, 3, 1.5), k3=(3, 8, 1.5)),
         Gains(c1=(5, 5, 5), k1=(5, 5, 5), k3=(20, 20, 20))]


@pytest.mark.parametrize("g", CASES)
def test_gamma_min_against_a_second_method_and_a_grid(g):
    m = 2.3
    gm = gamma_min(g, m)["gamma_min"]
    rng = np.random.default_rng(0)
    per_axis = []
    grid = np.log(np.geomspace(1e-3, 1e2, 8))
    for i in sorted({g.k1.index(v) for v in g.k1}):  # axes of distinct (k1; c1, k3 do not enter)
        gi = Gains(c1=(g.c1[i],) * 3, k1=(g.k1[i],) * 3, k3=(g.k3[i],) * 3)
        gm_i = gamma_min(gi, m)["gamma_min"]
        # second method: the Schur-complement requirement minimised over the weights
        # (Nelder-Mead on log-weights from several starts)
        nm = min(optimize.minimize(req_axis, rng.normal(size=3), args=(gi, m),
                                   method="Nelder-Mead",
                                   options={"xatol": 1e-10, "fatol": 1e-14,
                                            "maxiter": 2000}).fun for _ in range(2))
        # the SDP's optimum is accurate to its solver tolerance (CLARABEL ~1e-8 relative);
        # Nelder-Mead converges to ~1e-9 here
        assert nm == pytest.approx(gm_i, rel=1e-5)
        # a grid over the weights never beats it
        vals = [req_axis(np.array([a, b, c]), gi, m) for a in grid for b in grid for c in grid]
        assert min(vals) >= gm_i * (1 - 1e-7)
        per_axis.append(gm_i)
    assert gm == pytest.approx(max(per_axis), rel=1e-6)  # the worst axis (of least k1)
    assert gm == pytest.approx(1 / (8 * min(g.k1) * m), rel=1e-5)  # the closed form found


def req_axis(lp, gi, m):
    w = list(np.exp(np.clip(lp, -30, 30)))
    r = required_gamma(gi, m, [w] * 3)
    return r if math.isfinite(r) else 1e9


@pytest.mark.parametrize("g", CASES[:2])
def test_gamma_min_certificate_above_none_below(g):
    m = 2.3
    gm = gamma_min(g, m)["gamma_min"]
    up = weights_at(g, m, gm * 1.001)
    assert up["t"] > 0 and up["max_eig"] < 0  # weights built, numpy: Q_i negative definite
    Qs = q_matrices(g, m, gm * 1.001, up["weights"])
    assert max(np.linalg.eigvalsh(Q).max() for Q in Qs) < 0
    down = weights_at(g, m, gm * 0.999)
    assert down["t"] < 0  # no weights make V' negative below gamma_min
    # and the required gamma of the best weights found above lies between
    assert gm * 0.999 < required_gamma(g, m, up["weights"]) < gm * 1.001


def test_paper_v_threshold_closed_form():
    # the paper's V (unit weights): gamma > k3^2 k1 / (4 m (k1 k3 - 1/4)), worst axis k1 = 1
    v = paper_v_threshold(Gains(), 2.3)
    assert v == pytest.approx(400 / (4 * 2.3 * (20 - 0.25)), rel=1e-12)  # 2.2014
    assert v > 5 / 3 > gamma_min(Gains(), 2.3)["gamma_min"]


def test_sharp_bound_is_none_below_gamma_min_and_finite_above():
    g = Gains(k1=(1, 1, 1))
    gm = 1 / (8 * 2.3)
    lo = sharp_constants(g.replace(gamma2=g.gamma1 * gm * 0.99), 90, 110, 2.3, 3.3, 1.5, 5, 3)
    assert lo["bound"] == math.inf
    hi = sharp_constants(g.replace(gamma2=g.gamma1 * gm * 1.5), 90, 110, 2.3, 3.3, 1.5, 5, 3)
    assert math.isfinite(hi["bound"]) and hi["a"] > 0


def test_l1_held_input_factor_against_the_impulse_train_worst_case():
    # the wind is held over each step: d jumps by at most E dt at each step, the worst
    # |x_k(N dt)| is E dt sum_n |h_k(n dt)| (signs matched to the time-reversed response);
    # built here by running the discrete system with that input sequence
    from analysis.certificates.peak import axis_system, l1_peak_bound

    A, B = axis_system(1.0, 1.0, 20.0, True)
    for dt, factor in ((1e-3, 0.02 / (1 - math.exp(-0.02))), (4e-3, 0.08 / (1 - math.exp(-0.08)))):
        E = 3.0
        r = l1_peak_bound(A, B[:, :1], [E], held={0: dt})
        assert r["held_factor"][0][2] == pytest.approx(factor, rel=1e-9)
        assert factor == pytest.approx({1e-3: 1.010, 4e-3: 1.040}[dt], abs=1e-3)
        N = int(40 / (-np.linalg.eigvals(A).real.max()) / dt)
        Phi = linalg.expm(A * dt)
        h = np.empty((N, 3))
        v = B[:, 0].copy()
        for n in range(N):
            h[n] = v
            v = Phi @ v
        for k in range(3):
            # worst-case impulse train for component k, x(N dt) = sum_n h(N-1-n) u_n
            u = E * dt * np.sign(h[::-1, k])
            x = np.zeros(3)
            for n in range(N):
                x = Phi @ x + B[:, 0] * u[n] if n else B[:, 0] * u[0]
            worst = abs(x[k])
            assert worst <= r["peaks"][k] * (1 + 1e-9)
            if k == 2:  # first-order component: the bound is the worst case itself
                assert worst == pytest.approx(r["peaks"][k], rel=1e-6)
                # and the old continuous L1 norm with a 1e-3 inflation fell short of it
                assert worst > (1 + 1e-3) * E / 20.0


@pytest.fixture(scope="module")
def saturated_run():
    from quadload.scenarios import builtin_scenario, run_scenario
    from quadload.trajectory import MassSchedule

    sc = builtin_scenario(3)
    c = sc.controllers["designed"].replace(tilt_max=0.05)
    s = sc.with_overrides(mass_schedule=MassSchedule(times=(0.0, 1.0), masses=(0.2, 2.5)),
                          wind=WindParams(w20=0.0), controllers={"designed": c})
    return run_scenario(s, t_final=2.0), c


def test_tilt_saturation_makes_the_bound_not_applicable(saturated_run):
    from analysis.certificates.peak import lmi_check

    run, c = saturated_run
    assert run.result.metric("saturated_steps")[0][1] > 0  # the tilt limit binds
    lm = lmi_check(run, 0, c, run.scenario.plant)
    assert lm["certified"] is False
    assert lm["verdict"].startswith("not applicable: no actuator limit active (thrust, tilt) "
                                    "failed at t = ")
    names = {p["name"]: p for p in lm["premises"]}
    assert names["Assumption 4 (|d_dot| <= E)"]["holds"] is True  # no wind: F_w = 0
    assert names["no actuator limit active (thrust, tilt)"]["value"]["tilt"]["saturated_steps"] > 0


def test_a_disturbance_jump_at_a_payload_switch_fails_assumption_4():
    from analysis.certificates.peak import lmi_check
    from quadload.scenarios import builtin_scenario, run_scenario
    from quadload.trajectory import MassSchedule

    base = builtin_scenario(1)
    c = base.controllers["designed"]
    for switch, holds in ((True, False), (False, True)):
        sch = MassSchedule(times=(0.0, 0.5), masses=(1.0, 1.5)) if switch else \
            MassSchedule(times=(0.0,), masses=(1.0,))
        sc = base.with_overrides(wind=WindParams(w20=0.0, mean_wind=5.0), mass_schedule=sch,
                                 controllers={"designed": c})
        run = run_scenario(sc, t_final=1.0)
        lm = lmi_check(run, 0, c, sc.plant)
        a4 = lm["premises"][0]
        assert a4["holds"] is holds
        if switch:
            # jump = |F_w| |1/(m_Q + 1.0) - 1/(m_Q + 1.5)| from the logged wind force
            fw = np.linalg.norm(run.result.series("wind_force")[0, 0, :3])
            mq = sc.plant.m_q
            assert a4["t_fail"] == pytest.approx(0.5)
            assert a4["switch_jumps"][0]["jump"] == pytest.approx(
                fw * abs(1 / (mq + 1.0) - 1 / (mq + 1.5)), rel=1e-9)
            assert lm["verdict"] == ("not applicable: Assumption 4 (|d_dot| <= E) failed at "
                                     "t = 0.5 s")
            assert lm["certified"] is False


def test_corrected_gain_search_against_random_feasible_gains():
    # one LP per rho: the optimum over the rho grid is never beaten by gains drawn inside the
    # limits, each scored by the corrected (Young-weights) 2b/a written out here from the
    # docstring formula, at the same rho grid
    from analysis.design.tuning import Limits, search_gains_corrected

    lim = Limits()
    p2min, p2max, m_min, E_xi, E_eta = 90.0, 110.0, 2.3, 5.0, 3.0
    out = search_gains_corrected(lim, p2min, p2max, m_min, E_xi, E_eta, n_rho=10)
    rhos = np.linspace(0, 2, 12)[1:-1]

    def bound(g, gam):
        b = gam * p2max / m_min * lim.m_l**2 / 2 + E_xi**2 / 2 + E_eta**2 / 2
        best = math.inf
        for rho in rhos:
            a = min(min(g["c1"]), min(g["c2"]), min(g["k1"]) - 0.5, min(g["k2"]) - 0.5,
                    min(g["k3"]) * (1 - rho / 2) - 1, min(g["k4"]) - 1,
                    lim.gamma1 * p2min * (gam - max(g["k3"]) / (rho * m_min)) / 2)
            if a > 0:
                best = min(best, 2 * b / a)
        return best

    g = out["gains"]
    assert bound(g.to_dict(), g.gamma2 / g.gamma1) == pytest.approx(out["bound"], rel=1e-6)
    rng = np.random.default_rng(5)
    for _ in range(200):
        x = {k: rng.uniform(lim.floor, getattr(lim, f"{k}_max"), 3) for k in
             ("c1", "k1", "c2", "k2", "k3", "k4")}
        if min(x["c2"][:2].min(), x["k2"][:2].min()) < lim.separation * max(
                x["c1"][:2].max(), x["k1"][:2].max()):
            continue  # outside the time-scale separation constraint
        gam = rng.uniform(0.0, lim.gamma_max)
        assert bound(x, gam) >= out["bound"] * (1 - 1e-7)
