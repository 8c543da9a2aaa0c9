"""Gain search and LMI bounds: optimality against brute force, constraints, monotonicity,
certified bounds against a simulation that meets their assumptions, infeasibility messages."""


import numpy as np
import pytest

from analysis.certificates.theorem1 import bound_constants, error_series
from analysis.design.tuning import InfeasibleLimits, Limits, lmi_axis_bound, lmi_bound, search_gains
from quadload.controllers import make_controller
from quadload.params import PlantParams, WindParams
from quadload.simulate import simulate
from quadload.trajectory import Helix

PLANT = PlantParams()
KW = dict(K_min=28.0, K_max=40.0, E_xi=30.0, E_eta=50.0)


def test_optimum_against_brute_force_grid():
    # reduced problem: every gain but k1 and gamma pinned by its upper limit; those two free
    lim = Limits(c1_max=1.0, c2_max=4.0, k2_max=4.0, k3_max=5.0, k4_max=5.0, k1_max=2.0,
                 gamma_max=3.0, separation=0.0, condition_margin=0.0)
    res = search_gains(lim, PLANT, **KW)
    # brute force on the printed formulas, written out here (vectorised over the grid):
    # a = min(c1, c2, k1 - 1/2, k2 - 1/2, k3 - M, k4 - 1, K_min (gamma - 1)/2),
    # b = K_max gamma m_L^2/2 + E_xi^2/2 + E_eta^2/2, with c1 = 1, c2 = k2 = 4, k3 = k4 = 5
    k1, gam = np.meshgrid(np.linspace(0.5, 2.0, 301), np.linspace(1.0, 3.0, 401))
    M = 1 + 1 / (2 * (PLANT.m_q + lim.m_l))
    a = np.minimum.reduce([np.full_like(k1, 1.0), np.full_like(k1, 4.0), k1 - 0.5,
                           np.full_like(k1, 3.5), np.full_like(k1, 5 - M),
                           np.full_like(k1, 4.0), KW["K_min"] * (gam - 1) / 2])
    b = KW["K_max"] * gam * lim.m_l**2 / 2 + KW["E_xi"] ** 2 / 2 + KW["E_eta"] ** 2 / 2
    best = float(np.min(np.where(a > 0, 2 * b / np.where(a > 0, a, 1.0), np.inf)))
    assert res["status"] == "optimal"
    assert res["bound"] <= best * (1 + 1e-9)
    assert res["bound"] == pytest.approx(best, rel=2e-3)  # grid resolution
    assert res["bound_substituted"] == pytest.approx(res["bound"], rel=1e-7)
    assert res["gap"] < 1e-4  # DQCP bisection agrees with the LP


def test_optimum_satisfies_every_constraint():
    lim = Limits()
    res = search_gains(lim, PLANT, **KW)
    g = res["gains"]
    assert res["min_slack"] >= -1e-7
    assert max(g.c1 + g.k1) <= 2 + 1e-7 and max(g.k3 + g.k4) <= 40 + 1e-7
    assert min(g.c2[:2] + g.k2[:2]) >= 2 * max(g.c1[:2] + g.k1[:2]) - 1e-7
    assert min(g.k1 + g.k2) > 0.5 and min(g.k4) > 1 and g.gamma2 / g.gamma1 > 1


def test_tightening_a_limit_never_lowers_the_optimum():
    prev = 0.0
    for k1_max in (3.0, 2.0, 1.5, 1.0, 0.8):
        b = search_gains(Limits(k1_max=k1_max), PLANT, **KW)["bound"]
        assert b >= prev * (1 - 1e-9)
        prev = b
    prev = 0.0
    for gmax in (10.0, 3.0, 1.2, 1.05):
        b = search_gains(Limits(gamma_max=gmax), PLANT, **KW)["bound"]
        assert b >= prev * (1 - 1e-9)
        prev = b


@pytest.mark.parametrize("lim,needle", [
    (Limits(k3_max=1.0), "k3[0] >= 1.15"),
    (Limits(c2_max=1.0, separation=20.0), "time-scale separation"),
    (Limits(extra=("k4_0 <= 0.5",)), "user"),
])
def test_infeasible_limits_name_the_binding_constraints(lim, needle):
    with pytest.raises(InfeasibleLimits) as exc:
        search_gains(lim, PLANT, **KW)
    assert needle in str(exc.value)


def test_lmi_axis_bound_of_a_scalar_case_is_certified():
    r = lmi_axis_bound(1.0, 1.0, 20.0, E=5.0)
    assert r["eig_check"]["lmi_max_eig"] <= 1e-7 and r["eig_check"]["lambda_min_P"] > 0
    # the bound scales with the square of the input bound (linearity)
    r2 = lmi_axis_bound(1.0, 1.0, 20.0, E=10.0)
    assert r2["bound"] == pytest.approx(4 * r["bound"], rel=1e-3)


def test_lmi_bound_holds_on_a_run_that_meets_its_assumptions():
    # exact model for the proof's error dynamics: a light payload (no swing coupling), known
    # mass, the observers started at the true disturbance, the vehicle on the reference
    plant = PlantParams(m_l=1e-3)
    wind = WindParams(w20=3.0)
    ref = Helix()
    ctrl = make_controller("designed", mass_law="fixed", nominal_mass=plant.m_l)
    r0 = ref.evaluate(0.0)
    q0 = np.zeros(8)
    q0[:3] = r0[:3]
    q0[7] = r0[9]
    qd0 = np.zeros(8)
    qd0[:3] = r0[3:6]
    probe = simulate(ctrl, plant=plant, wind=wind, reference=ref, t_final=1e-3, dt=1e-3,
                     q0=q0, qd0=qd0, log_every=1, seeds=4)
    fw0 = probe.series("wind_force")[0, 0]
    xc0 = ctrl.initial_state(q0, qd0, plant, plant.m_l)
    xc0[1:4] += fw0[:3] / plant.m_total  # z = d - k3 v: d_hat(0) = d(0)
    xc0[4:7] += fw0[5:8] / np.asarray(plant.inertia)
    res = simulate(ctrl, plant=plant, wind=wind, reference=ref, t_final=20.0, q0=q0, qd0=qd0,
                   xc0=xc0, log_every=1, seeds=4, window=(0.0, 20.0))
    assert res.status[0] == 1
    es = error_series(res, 0, plant, ctrl.gains)
    e = es["e"] - es["parts"]["m_tilde"]
    m = plant.m_total
    fw = res.series("wind_force")[0]
    dxi = np.abs(np.diff(fw[:, :3] / m, axis=0)).max(axis=0) / res.dt
    deta = np.abs(np.diff(fw[:, 5:8] / np.asarray(plant.inertia), axis=0)).max(axis=0) / res.dt
    lmi = lmi_bound(ctrl.gains, dxi, deta, m_total=m)
    assert e.max() <= lmi["bound"] * 1.01  # 1 %: the wind is held over each step
    paper = bound_constants(ctrl.gains, plant, 1.0, 1.0, float(np.linalg.norm(dxi)),
                            float(np.linalg.norm(deta)))
    assert lmi["bound"] <= paper["bound"]


def test_cli_tune_json_and_infeasible_limits(tmp_path, capsys):
    import json

    from quadload.cli import main

    assert main(["tune", "--t-final", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("gains", "conditions_satisfied", "bound_paper", "bound_tuned", "lmi_bound_paper",
              "lmi_bound_tuned", "simulated_peak_error_paper", "simulated_peak_error_tuned",
              "solver", "status"):
        assert k in out, k
    assert out["conditions_satisfied"] is True and out["bound_tuned"] <= out["bound_paper"]
    f = tmp_path / "lim.toml"
    f.write_text("[limits]\nk4_max = 0.9\n")
    assert main(["tune", "--limits", str(f), "--json"]) == 2
    err = capsys.readouterr().err
    assert "k4[0]" in err and "conflicts" in err


def test_secondary_objective_keeps_the_bound_and_lowers_the_gain_norm():
    lim = Limits()
    sec = search_gains(lim, PLANT, **KW)
    pri = search_gains(lim, PLANT, secondary=None, **KW)
    assert sec["bound_substituted"] == pytest.approx(pri["bound"], rel=1e-7)

    def norm(g):
        return sum(sum(getattr(g, k)) / getattr(lim, f"{k}_max")
                   for k in ("c1", "k1", "c2", "k2", "k3", "k4")) + g.gamma2 / g.gamma1 / 5.0

    assert norm(sec["gains"]) < 0.7 * norm(pri["gains"])
    # every limit the vertex sits on is listed, however many (the old list stopped at 12)
    g = pri["gains"]
    at_limit = [f"{k}[{i}] <= {k}_max" for k in ("c1", "k1", "c2", "k2", "k3", "k4")
                for i, v in enumerate(getattr(g, k)) if abs(v - getattr(lim, f"{k}_max")) < 1e-7]
    assert len(at_limit) > 12
    for lab in at_limit:
        assert any(b.startswith(lab) for b in pri["binding"]), lab
    assert len(pri["binding"]) >= len(at_limit)
