"""Theorem 1: conditions, constants against hand values, and the bound along a run."""

import math
from pathlib import Path

import numpy as np
import pytest

from analysis.certificates.summary import theorem_summary
from analysis.certificates.theorem1 import (
    bound_constants,
    conditions,
    disturbance_rate_bounds,
    empirical_check,
    theorem_M,
)
from quadload.params import Gains, PlantParams, WindParams

PLANT = PlantParams()


def test_paper_gains_satisfy_every_condition():
    cs = conditions(Gains(), PLANT)
    assert len(cs) == 13 and all(c["holds"] for c in cs)
    assert theorem_M(PLANT) == pytest.approx(1 + 1 / 6.6)


@pytest.mark.parametrize("change,name", [
    (dict(k1=(0.4, 1, 2)), "k1[0]"), (dict(k2=(2, 2, 0.5)), "k2[2]"),
    (dict(k3=(20, 1.1, 20)), "k3[1]"), (dict(k4=(0.9, 7, 7)), "k4[0]"),
    (dict(gamma2=0.2), "gamma"),
])
def test_each_violated_condition_is_named(change, name):
    cs = conditions(Gains(**change), PLANT)
    failed = [c["name"] for c in cs if not c["holds"]]
    assert len(failed) == 1 and failed[0].startswith(name)
    bad = [c for c in cs if not c["holds"]][0]
    assert bad["margin"] <= 0


def test_a_b_bound_by_hand():
    # M = 1 + 1/(2*3.3) = 1.151515...; terms: c 1, 1; k1 - 1/2 = 0.5; k2 - 1/2 = 0.5;
    # k3 - M = 18.85; k4 - 1 = 6; K_min (gamma - 1)/2 = 20 (2/3)/2 = 6.667 -> a = 0.5
    # b = 40 (5/3) 1.5^2 / 2 + 3^2/2 + 4^2/2 = 75 + 4.5 + 8 = 87.5; 2b/a = 350
    c = bound_constants(Gains(), PLANT, K_min=20.0, K_max=40.0, E_xi=3.0, E_eta=4.0)
    assert c["a"] == pytest.approx(0.5) and c["b"] == pytest.approx(87.5)
    assert c["bound"] == pytest.approx(350.0) and c["V_bound"] == pytest.approx(175.0)
    # gamma = 1.05: the K term 10 * 0.05 / 2 = 0.25 limits a; b = 12 * 1.05 * 2.25/2 + 0 + 0.5
    g = Gains(k1=(2, 2, 2), gamma1=0.4, gamma2=0.42)
    c = bound_constants(g, PLANT, K_min=10.0, K_max=12.0, E_xi=0.0, E_eta=1.0)
    assert c["a_limited_by"] == "K (gamma - 1)/2" and c["a"] == pytest.approx(0.25)
    assert c["b"] == pytest.approx(12 * 1.05 * 2.25 / 2 + 0.5)
    assert c["bound"] == pytest.approx(2 * c["b"] / 0.25)
    bad = bound_constants(Gains(k1=(0.4, 1, 1)), PLANT, 20.0, 40.0, 1.0, 1.0)
    assert bad["a"] < 0 and math.isinf(bad["bound"])


def test_disturbance_rate_bound_grows_as_the_step_shrinks():
    E = disturbance_rate_bounds(WindParams(), PLANT, 1e-3, 20.0, seed=3, factors=(1, 10, 100))
    steps = sorted(E["by_step"], key=float)
    vals = [E["by_step"][s]["xi"] for s in steps]
    assert vals[0] > vals[1] > vals[2]  # finer step, larger sup |d_dot|
    # white-noise driven: increments ~ sqrt(dt), so sup|d_dot| ~ dt^-1/2 (within a factor 2)
    assert 10 ** 0.5 / 2 < vals[0] / vals[1] < 2 * 10 ** 0.5


def test_empirical_check():
    t = np.linspace(0, 10, 11)
    e = np.array([9, 8, 7, 6, 2, 1, 1, 3, 1, 1, 1.0])
    r = empirical_check(t, e, 2.5)
    assert r["t_prime"] == 8.0 and r["max_e_after_t_prime"] == 1.0
    assert empirical_check(t, e[::-1], 2.5)["t_prime"] is None


def test_theorem_summary_on_a_short_run():
    out = theorem_summary(t_final=3.0)
    assert out["satisfied"] is True
    assert set(out) >= {"satisfied", "conditions", "a", "b", "bound", "K", "E", "empirical"}
    assert out["K"]["min"] <= out["K"]["max"]
    # Table 3: the smallest of c1, c2, k1 - 1/2, k2 - 1/2, k3 - M, k4 - 1 is k1 - 1/2 = 0.5, and
    # K_min (gamma - 1)/2 = K_min / 3 exceeds it for K near g^2 / (m_Q + m_L) = 29
    assert out["K"]["min"] / 3 > 0.5
    assert out["a"] == pytest.approx(0.5) and out["a_limited_by"] == "k1 - 1/2"
    # b = K_max gamma m_L^2 / 2 + (E_xi^2 + E_eta^2) / 2 with m_L = 1.5 kg (largest payload)
    e2 = out["E"]["xi"] ** 2 + out["E"]["eta"] ** 2
    b = out["K"]["max"] * (0.5 / 0.3) * 1.5**2 / 2 + e2 / 2
    assert out["b"] == pytest.approx(b, rel=1e-12)
    emp = out["empirical"]
    assert set(emp) >= {"max_e_after_t_prime", "t_prime"}
    assert out["E"]["xi"] > 0 and out["E"]["eta"] > 0


def test_cli_theorem_strict_with_a_violating_gains_file(tmp_path, capsys):
    import json

    from quadload.cli import main

    f = tmp_path / "g.toml"
    f.write_text("[gains]\nk1 = [0.4, 1.0, 2.0]\n")
    assert main(["theorem", "--gains", str(f), "--t-final", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["satisfied"] is False
    assert [c["name"] for c in out["conditions"] if not c["holds"]] == ["k1[0] > 0.5"]
    assert main(["theorem", "--gains", str(f), "--t-final", "2", "--strict"]) == 1
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and "k1[0] > 0.5" in cap.err
    f.write_text("[gains]\nk1 = [-1.0, 1.0, 2.0]\n")
    assert main(["theorem", "--gains", str(f), "--t-final", "2"]) == 2
    assert "k1[0]" in capsys.readouterr().err


# ---------------------------------------------------------------------- two readings,
# Assumption 4 checked, diverged runs
def test_assumption4_fails_for_dryden_by_relative_degree():
    from analysis.certificates.errors import assumption4, relative_degrees
    from quadload.wind import filter_coefficients

    for form in ("exact", "paper"):
        w = WindParams(form=form)
        rd = relative_degrees(w)
        # independent: the high-frequency slope of |G(j w)| is -20 dB/decade per degree
        co = filter_coefficients(w)
        for k, r in rd.items():
            num, den = co[k]
            g = [abs(np.polyval(num, 1j * x) / np.polyval(den, 1j * x)) for x in (1e5, 1e6)]
            assert math.log10(g[1] / g[0]) == pytest.approx(-r, abs=1e-3), (form, k)
        assert min(rd.values()) == 1
        a4 = assumption4(w)
        assert a4["holds"] is False and "relative degree 1" in a4["why"]
    assert assumption4(None)["holds"] is True
    assert assumption4(WindParams(w20=0.0, mean_wind=3.0, airspeed=3.0))["holds"] is True
    smooth = assumption4(WindParams(), tau=0.1)
    assert smooth["holds"] is True and smooth["in_probability"] is True


def test_young_conditions_and_constants_by_hand():
    # the fixed-weights (Young's inequality) figure, reported beside the sharp one
    from analysis.certificates.theorem1 import young_conditions as corrected_conditions
    from analysis.certificates.theorem1 import young_constants as corrected_constants

    # Table 3 with the lightest payload 0.5 kg: m_min = 2.3 kg; threshold on gamma
    # k3max / (2 m_min (1 - 1/k3min)) = 20 / (4.6 * 0.95) = 4.5767; gamma = 5/3 fails
    cs = corrected_conditions(Gains(), 2.3)
    bad = [c for c in cs if not c["holds"]]
    assert len(bad) == 1 and bad[0]["name"].startswith("gamma")
    assert bad[0]["threshold"] == pytest.approx(20 / (4.6 * 0.95), rel=1e-12)
    # stiff loops (fixed terms >= 4.5), gamma = 5: a = max over rho of min(19 - 10 rho,
    # 0.3 * 90 * (5 - 20/(2.3 rho))/2): equal where 10 rho^2 + 48.5 rho - 20 * 13.5/2.3 = 0
    g = Gains(c1=(5, 5, 5), k1=(5, 5, 5), c2=(5, 5, 5), k2=(5, 5, 5), k3=(20, 20, 20),
              k4=(10, 10, 10), gamma1=0.3, gamma2=1.5)
    assert all(c["holds"] for c in corrected_conditions(g, 2.3))
    rho = (-48.5 + math.sqrt(48.5**2 + 40 * 270 / 2.3)) / 20
    c = corrected_constants(g, 90.0, 120.0, 2.3, 3.3, 1.5, 2.0, 3.0, n_rho=200001)
    assert c["rho"] == pytest.approx(rho, abs=1e-4)
    assert c["a"] == pytest.approx(19 - 10 * rho, abs=1e-3)
    # b = gamma K_max m_L,max^2 / 2 + E^2/2 with K_max = 120 / 2.3 (lightest total mass)
    assert c["b"] == pytest.approx(5 * (120 / 2.3) * 1.5**2 / 2 + 2.0 + 4.5, rel=1e-12)
    assert c["bound"] == pytest.approx(2 * c["b"] / c["a"])


def test_theorem_not_applicable_with_dryden_wind_both_readings():
    out = theorem_summary(t_final=2.0)
    assert out["assumptions"]["4"]["holds"] is False
    for key in ("printed", "corrected"):
        rd = out[key]
        assert set(rd) >= {"conditions", "satisfied", "a", "b", "bound", "verdict"}
        assert rd["verdict"].startswith("not applicable")
        assert "holds" not in rd["verdict"].split("(")[0]
    assert out["printed"]["satisfied"] is True
    assert out["corrected"]["satisfied"] is False  # the printed U_bar in the mass law
    # the sharp threshold (best weighted V) is 1/(8 k1_min m_min) = 0.054 < 5/3: Table 3's
    # gains satisfy the gain conditions; the Young-weights figure 4.58 does not
    assert out["corrected"]["paper_gains_satisfy"] is True
    assert out["corrected"]["gamma_young"] > 5 / 3 > out["corrected"]["gamma_min"]


def test_theorem_on_a_diverged_run_makes_no_bound_claim():
    # k3 = k4 = 1e9 is now refused before running (RK4 limit ~2.8e-9 s at dt = 1 ms); a run that
    # diverges for a physical reason: Scenario 3 in a 120 m/s wind (the top of the w20 range;
    # diverges within 0.2 s)
    from quadload.scenarios import builtin_scenario

    with pytest.raises(ValueError, match="RK4 stability limit"):
        theorem_summary(gains=Gains(k3=(1e9,) * 3, k4=(1e9,) * 3), scenario=2, t_final=1.0)
    sc = builtin_scenario(3).with_overrides(wind=WindParams(w20=120.0))
    out = theorem_summary(gains=Gains(), scenario=sc, t_final=1.0)
    emp = out["empirical"]
    assert emp["status"] == "diverged" and emp["t"] < 1.0
    assert emp["text"].startswith("diverged at t = ") and emp["reason"].startswith("diverged")
    assert out["bound"] is None and out["printed"]["bound"] is None
    # the printed conditions hold, but Assumption 4 fails and the run diverged: never "holds"
    assert out["printed"]["satisfied"] is True
    assert out["printed"]["verdict"].startswith("not applicable")
    assert "holds" not in out["printed"]["verdict"].split("(")[0]


def test_cli_theorem_config_file_reports_lmi(capsys, tmp_path):
    import json

    from quadload.cli import main

    src = Path(__file__).parents[1] / "quadload" / "scenario_data" / "scenario2.toml"
    assert main(["theorem", "--config", str(src), "--t-final", "12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lm = out["lmi"]
    assert lm["holds"] is True
    assert set(lm["axes"]) == {"x", "y", "z", "phi", "theta", "psi"}
    for v in lm["axes"].values():
        assert v["bound"] * (1 + 1e-9) + 1e-20 >= v["simulated_peak"]  # (round-off of 0)
    assert out["assumptions"]["4"]["holds"] is True
    assert main(["theorem", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_K_at_hover_against_its_closed_form():
    from analysis.certificates.errors import true_regressor
    from analysis.certificates.theorem1 import K_series
    from analysis.linear.loops import equilibrium, hover_reference
    from quadload.controllers import make_controller
    from quadload.simulate import simulate

    ref = hover_reference()
    for law, phi_z in (("fixed", PLANT.g),
                       # convergence law: m_hat settles at 0 and d_hat_z carries the weight,
                       # U_z = m_Q (g - d_hat_z) = (m_Q + m_L) g, so W_z = g - d_hat_z
                       ("convergence", PLANT.m_total * PLANT.g / PLANT.m_q)):
        ctrl = make_controller("designed", mass_law=law, nominal_mass=PLANT.m_l)
        xe = equilibrium(ctrl, PLANT, ref)
        r = simulate(ctrl, plant=PLANT, reference=ref, t_final=0.5, q0=xe[:8], qd0=xe[8:16],
                     xc0=xe[16:], log_every=10)
        phi = true_regressor(r, 0, ctrl)
        np.testing.assert_allclose(phi[:, 2], phi_z, rtol=1e-6)
        np.testing.assert_allclose(phi[:, :2], 0.0, atol=1e-6)
        K_true = np.sum(phi**2, axis=1) / PLANT.m_total
        np.testing.assert_allclose(K_true, phi_z**2 / PLANT.m_total, rtol=1e-6)
        # the printed U_bar lacks - d_hat: K from it is g^2/(m_Q + m_L) in both cases
        np.testing.assert_allclose(K_series(r, 0, PLANT), PLANT.g**2 / PLANT.m_total, rtol=1e-6)


def test_rate_bounds_recomputed_from_the_logged_wind_force():
    from analysis.certificates.peak import _rate_bounds
    from quadload.scenarios import builtin_scenario, run_scenario

    sc = builtin_scenario(1)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"]}, seed=7,
                           log_every=1)
    run = run_scenario(sc, t_final=1.0)
    fw = run.result.series("wind_force")[0]
    m = PLANT.m_q + run.result.series("m_l")[0, :, 0]
    dxi = np.abs(np.diff(fw[:, :3] / m[:, None], axis=0)).max(axis=0) / sc.dt  # [m/s^3]
    deta = np.abs(np.diff(fw[:, 5:8] / np.array(PLANT.inertia), axis=0)).max(axis=0) / sc.dt
    exi, eeta = _rate_bounds(run, 0, PLANT)
    np.testing.assert_allclose(exi, dxi, rtol=1e-9)
    np.testing.assert_allclose(eeta, deta, rtol=1e-9)
    E = disturbance_rate_bounds(sc.wind, PLANT, sc.dt, 1.0, seed=7)
    np.testing.assert_allclose(E["xi_axes"], dxi, rtol=1e-9)
    assert E["xi"] == pytest.approx(np.linalg.norm(np.diff(fw[:, :3] / m[:, None], axis=0),
                                                   axis=1).max() / sc.dt, rel=1e-9)


def test_corrected_reading_holds_where_its_conditions_do():
    # no wind (Assumption 4 holds), gamma = 6 > 4.58 and the mass law on W + l a: at hover
    # (the predicted payload acceleration is the true one, w_a = 0) the corrected bound must
    # hold on the simulated payload schedule; with the printed U_bar the corrected reading is
    # not applicable; on the helix the swing is not at rest, w_a != 0 (0.29 m/s^2 on x), which
    # the proof does not cover: not applicable either
    from analysis.linear.loops import hover_reference
    from quadload.scenarios import builtin_scenario

    sc = builtin_scenario(2)
    base = sc.controllers["with_convergence"].replace(gains=Gains(gamma2=1.8))
    hover = sc.with_overrides(reference=hover_reference())
    for s0, form, ok, why in ((hover, "proof", True, ""), (hover, "printed", False, "mass law"),
                              (sc, "proof", True, "predicted payload acceleration")):
        s = s0.with_overrides(controllers={"with_convergence": base.replace(ubar_form=form)})
        out = theorem_summary(scenario=s, t_final=15.0)
        c = out["corrected"]
        assert c["satisfied"] is ok  # the gain conditions (and the mass-law regressor)
        if not why:
            assert c["a"] > 0 and c["verdict"] == "holds on this run (1 seed)"
            assert c["empirical"]["max_e"] <= c["bound"]
            assert out["certified"] is True
        elif not ok:
            assert c["verdict"].startswith("not applicable (conditions fail: " + why)
        else:  # a run premise, not a gain condition: a_c != a_t from the start of the helix
            assert c["verdict"].startswith("not applicable: " + why) and " failed at t = " in \
                c["verdict"]
            acc = next(x for x in c["premises"] if x["name"].startswith(why))
            assert acc["holds"] is False and 0.2 < acc["value"] < 0.4  # m/s^2, on x


def test_mean_wind_only_has_zero_rate_bound_and_the_bounds_hold():
    # w20 = 0 with a mean wind used to crash (generate() needs turbulence); d is constant, so
    # E = 0 -- checked against the logged wind force -- and the peak bounds hold on the run
    from quadload.scenarios import builtin_scenario

    sc = builtin_scenario(1).with_overrides(wind=WindParams(w20=0.0, mean_wind=5.0),
                                            log_every=1)
    out = theorem_summary(scenario=sc, t_final=1.0, lmi=True)
    assert out["run"]["status"] == "finished"
    assert out["E"]["xi"] == 0.0 and out["E"]["eta"] == 0.0
    assert out["assumptions"]["4"]["holds"] is True
    lm = out["lmi"]
    assert lm["holds"] is True
    for ax in ("x", "y", "z", "phi", "theta", "psi"):
        assert lm["axes"][ax]["inputs"]["d_dot_max"] == 0.0
    E = disturbance_rate_bounds(sc.wind, PLANT, sc.dt, 1.0, seed=1)
    assert E["xi"] == 0.0


def test_M_at_the_lightest_payload_everywhere_it_appears():
    # Scenario 3: m_Q = 1.8 kg, payloads 1.5, 1.0, 0.5 kg. M = 1 + 1/(2 (m_Q + m_L)) is largest
    # at the lightest payload (m = 2.3 kg): M = 1 + 1/4.6 in the k3 condition, in the a-term
    # k3 - M and in the reported M; m_L^2 in b at the heaviest (1.5 kg)
    out = theorem_summary(scenario=3, t_final=0.5)
    M = 1.0 + 1.0 / 4.6
    assert out["M"] == pytest.approx(M, rel=1e-12)
    assert out["printed"]["M"] == pytest.approx(M, rel=1e-12)
    for c in out["printed"]["conditions"]:
        if c["name"].startswith("k3"):
            assert c["threshold"] == pytest.approx(M, rel=1e-12)
    assert out["a_terms"]["k3 - M"] == pytest.approx(20.0 - M, rel=1e-12)
    assert out["m_l_used_in_b"] == 1.5
    c = out["corrected"]
    assert c["m_min_kg"] == pytest.approx(2.3)
    gc = [x for x in c["conditions"] if x["name"].startswith("gamma")][0]
    assert gc["young_threshold"] == pytest.approx(20.0 / (2 * 2.3 * (1 - 1 / 20.0)),
                                                  rel=1e-12)  # 4.5767
    # the sharp one at the lightest total mass: 1/(8 k1_min m_min), k1_min = 1 (Table 3);
    # the SDP solver's accuracy (CLARABEL, ~1e-8 relative) sets the tolerance
    assert gc["threshold"] == pytest.approx(1 / (8 * 2.3), rel=1e-6)


def test_tuning_uses_M_at_the_lightest_payload():
    # k3_max between M(heaviest) = 1 + 1/6.6 and M(lightest) = 1 + 1/4.6: no gains satisfy
    # k3 > M at the lightest payload, so the search must refuse
    from analysis.design.tuning import InfeasibleLimits, Limits, search_gains

    lim = Limits(k3_max=1.19, m_l=1.5, m_l_min=0.5)
    assert lim.m_l_M == 0.5
    with pytest.raises(InfeasibleLimits):
        search_gains(lim, PLANT, 29.0, 30.0, 1.0, 1.0)
    g = search_gains(Limits(m_l=1.5, m_l_min=0.5), PLANT, 29.0, 30.0, 1.0, 1.0)["gains"]
    assert min(g.k3) > 1.0 + 1.0 / 4.6


def test_assumption4_with_the_smoothed_wind_model():
    """[wind] rolloff_tau > 0 adds one degree to every filter (checked on the frequency
    response of the library's own state space: -20 dB/decade more at high frequency), so
    Assumption 4 holds in probability; rolloff_tau = 0 keeps the "fails" verdict."""
    from analysis.certificates.errors import assumption4, relative_degrees
    from quadload.wind import _combined_state_space

    w0, w1 = WindParams(), WindParams(rolloff_tau=0.045)
    rd0, rd1 = relative_degrees(w0), relative_degrees(w1)
    assert all(rd1[k] == rd0[k] + 1 for k in rd0)
    A, B, C = _combined_state_space(w1)
    col = {"u": 0, "v": 1, "w": 2, "p": 3, "q": 2, "r": 1}
    for j, k in enumerate(("u", "v", "w", "p", "q", "r")):
        g = [abs(C[j] @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B[:, col[k]]))
             for x in (1e5, 1e6)]
        assert math.log10(g[1] / g[0]) == pytest.approx(-rd1[k], abs=1e-3), k
    a4 = assumption4(w1)
    assert a4["holds"] is True and a4["in_probability"] is True and "0.045" in a4["why"]
    assert assumption4(w0)["holds"] is False
