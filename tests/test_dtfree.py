"""dt-free bounds: closed forms, sample means over seeds, and independence of dt."""

import math

import numpy as np
import pytest
from scipy import linalg

from analysis.certificates.dtfree import (
    _exact_discretisation,
    _wind_model,
    mean_square_bound,
    peak_to_peak_axis,
    peak_to_peak_bound,
    smoothed_rate_bound,
)
from analysis.certificates.errors import axis_states
from quadload.params import PlantParams, WindParams
from quadload.scenarios import builtin_scenario, run_scenario

PLANT = PlantParams()


def test_observer_error_peak_gain_is_two():
    # d_tilde = s/(s + k) d: impulse response delta - k e^(-kt), L1 norm 1 + 1 = 2
    for k in (3.0, 20.0):
        b = peak_to_peak_axis(1.0, 1.0, k, 1.0)
        assert b["d_tilde_gain"] == pytest.approx(2.0, rel=2e-3)
    # the gain is reached: integrate d_hat' = k (d - d_hat) (Euler, independent of the code
    # above) for d = -1 then +1; just after the flip d_tilde = d - d_hat = 2 - O(dt)
    k, dt = 5.0, 1e-4
    d_hat, peak = -1.0, 0.0
    for j in range(40000):
        d = -1.0 if j < 20000 else 1.0
        peak = max(peak, abs(d - d_hat))
        d_hat += dt * k * (d - d_hat)
    assert peak == pytest.approx(2.0, abs=1e-3)


@pytest.fixture(scope="module")
def wind_runs():
    sc = builtin_scenario(1)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"]})
    return run_scenario(sc, runs=12, t_final=6.0)


def test_peak_to_peak_bound_holds_on_wind_runs(wind_runs):
    run = wind_runs
    ctrl = run.scenario.controllers["designed"]
    for i in (0, 5):
        out = peak_to_peak_bound(run, i, ctrl, run.scenario.plant)
        assert out["holds"]
        for ax, v in out["axes"].items():
            assert v["bound"] >= v["simulated_peak"] > 0, ax
            assert v["d_tilde_peak_bound"] >= v["d_tilde_simulated_peak"], ax


def test_mean_square_bound_above_the_sample_mean_over_seeds(wind_runs):
    run = wind_runs
    sc = run.scenario
    ctrl = sc.controllers["designed"]
    n = len(run.seeds)
    states = [axis_states(run.result, i, sc.plant, ctrl) for i in range(n)]
    W = [max(float(np.nanmax(np.abs(s["axes"][ax]["w_m"]))) for s in states) for ax in "xyz"]
    ms = mean_square_bound(ctrl.gains, sc.wind, sc.plant, sc.plant.m_total, W=W)
    t = states[0]["t"]
    for ax, b in ms.items():
        x2 = np.mean([np.sum(s["axes"][ax]["x"] ** 2, axis=1) for s in states], axis=0)
        x20 = x2[0]
        env = b["bound"] + max(x20 - b["bound"], 0.0) * np.exp(-b["alpha"] * t)
        assert np.all(x2 <= env), ax
        assert b["bound"] < math.inf


def _fd_rate_std(wind, tau, dt, n=40000, seed=2):
    """Std of finite-difference rates of the (smoothed) x gust from exact discretisation."""
    A, Bn, C = _wind_model(wind, tau)
    k = A.shape[0]
    Ad, Ld = _exact_discretisation(A, Bn, dt)
    S = linalg.solve_continuous_lyapunov(A, -Bn @ Bn.T)
    lam, vec = np.linalg.eigh(0.5 * (S + S.T))
    x = (vec * np.sqrt(np.clip(lam, 0, None))) @ np.random.default_rng(seed).normal(size=k)
    nz = np.random.default_rng(seed + 1).normal(size=(n, k))
    g = np.empty(n)
    for i in range(n):
        g[i] = C[0] @ x
        x = Ad @ x + Ld @ nz[i]
    return float(np.std(np.diff(g)) / dt)


def test_smoothed_wind_rate_does_not_depend_on_dt():
    w = WindParams()
    tau = w.span / w.airspeed_used
    raw = [_fd_rate_std(w, None, dt) for dt in (2e-3, 1e-3)]
    smooth = [_fd_rate_std(w, tau, dt) for dt in (2e-3, 1e-3)]
    # white-noise driven: the finite-difference rate grows like dt^-1/2 ...
    assert raw[1] / raw[0] == pytest.approx(math.sqrt(2), rel=0.1)
    # ... smoothed: it converges, to the model's standard deviation of g_s' (no dt in it)
    assert smooth[1] / smooth[0] == pytest.approx(1.0, abs=0.05)
    A, Bn, C = _wind_model(w, tau)
    S = linalg.solve_continuous_lyapunov(A, -Bn @ Bn.T)
    std_model = math.sqrt((C @ A @ S @ A.T @ C.T)[0, 0])
    assert smooth[1] == pytest.approx(std_model, rel=0.1)
    E = smoothed_rate_bound(w, PLANT, PLANT.m_total, horizon=4.0)
    assert E["tau_s"] == pytest.approx(0.045) and E["E_xi"] > 0
    assert smoothed_rate_bound(w, PLANT, PLANT.m_total, horizon=4.0)["E_xi"] == E["E_xi"]


def test_cli_theorem_json_has_dt_free_bounds(capsys):
    import json

    from quadload.cli import main

    assert main(["theorem", "--scenario", "3", "--t-final", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    d = out["dt_free"]
    assert d["peak_to_peak"]["holds"] is True
    for v in d["mean_square"]["axes"].values():
        assert v["bound"] >= v["simulated_time_mean"]
    assert d["smoothed_wind"]["tau_s"] == pytest.approx(0.045)
    # its premises, checked on the run: Scenario 3 flies the commanded thrust without limits,
    # and Assumption 4 is not among them (these bounds stand in for it)
    names = [p["name"] for p in d["premises"]]
    assert names and not any(n.startswith("Assumption 4") for n in names)
    assert d["certified"] is all(p["holds"] for p in d["premises"]) is True


def test_dt_free_bounds_not_applicable_when_a_tilt_limit_is_active(tmp_path, capsys):
    import json

    from quadload.cli import main

    f = tmp_path / "limits.toml"
    f.write_text('[scenario]\nbase = 3\ncontrollers = ["designed"]\n'
                 '[controller.designed]\ntilt_max = 0.02\n')
    assert main(["theorem", "--config", str(f), "--t-final", "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["dt_free"]
    assert d["certified"] is False and d["verdict"].startswith("not applicable: no actuator")


def test_smoothed_wind_E_is_the_stated_quantile_of_the_sup_over_the_horizon():
    # independent: the simulator's own wind generator (quadload.wind.generate, exact
    # discretisation at 1 ms) through the roll-off, the simulator's drag map (wind_force), and
    # d_dot by differencing d = F_x/m. Over 20 s, sup|d_dot| must exceed the 0.99-quantile E
    # in ~1 % of 30 seeds, the medians of sup|d_dot| must agree, and the former "4.5 sigma of a
    # Gaussian d_dot" is exceeded in nearly every run (review finding 3).
    from analysis.certificates.dtfree import rate_sup_samples
    from quadload.wind import generate, wind_force

    w = WindParams()
    tau = w.span / w.airspeed_used
    m = PLANT.m_total
    T, dt, n_seeds = 20.0, 1e-3, 30
    G = generate(w, int(T / dt) + 1, dt, seed=100, batch=n_seeds)
    a = math.exp(-dt / tau)
    gs = np.empty_like(G)
    gs[:, 0] = G[:, 0]
    for i in range(1, G.shape[1]):
        gs[:, i] = a * gs[:, i - 1] + (1 - a) * G[:, i - 1]
    d = np.stack([wind_force(gs[b], w)[:, :3] for b in range(n_seeds)]) / m
    sup = np.abs(np.diff(d, axis=1)).max(axis=1) / dt  # (n_seeds, 3)
    E = smoothed_rate_bound(w, PLANT, m, horizon=T)
    assert E["quantile"] == 0.99 and E["exceedance_probability"] == pytest.approx(0.01)
    exceed = (sup > np.asarray(E["E_xi_axes"])).sum(axis=0)
    assert np.all(exceed <= 3), exceed  # binomial(30, 0.01): P(>= 4) ~ 2e-4
    model = rate_sup_samples(w, PLANT, m, tau, T, 200)[:, :3]
    ratio = np.median(sup, axis=0) / np.median(model, axis=0)
    assert np.all((ratio > 0.9) & (ratio < 1.15)), ratio
    old = 4.5 * np.asarray(E["std_rate"][:3])
    assert np.all((sup > old).sum(axis=0) >= 25)


def test_mean_square_axis_ito_term_against_the_stationary_covariance():
    # only the Ito (diffusion) term: d|x|^2 = [x'(A + A')x + E|sigma|^2] dt + ..., so
    # beta/alpha = E|sigma|^2 / -lambda_max(A + A') exactly, and it must lie above the exact
    # stationary E|x|^2 = trace(S), A S + S A' + sigma^2 e3 e3' = 0 (dropping the Ito term
    # gives 0 and fails)
    from analysis.certificates.dtfree import mean_square_axis

    A = np.array([[-1.0, 1.0, 0.0], [-1.0, -1.0, -1.0], [0.0, 0.0, -20.0]])
    r = mean_square_axis(1.0, 1.0, 20.0, 0.0, 4.0, 0.0)
    assert r["bound"] == pytest.approx(4.0 / -np.linalg.eigvalsh(A + A.T).max(), rel=1e-12)
    e3 = np.array([0.0, 0.0, 1.0])
    S = linalg.solve_continuous_lyapunov(A, -4.0 * np.outer(e3, e3))
    assert r["bound"] >= np.trace(S) > 0


def test_smoothed_wind_bound_against_the_smoothed_run(wind_runs):
    """dt_free_summary runs the same scenario (seed, horizon) with the smoothed wind and puts
    Theorem 1's printed-reading bound 2b/a (smoothed E) beside e(t) of that run: on Scenario 1,
    6 s, the bound is at or above the simulated peak of e (transient included)."""
    from analysis.certificates.dtfree import dt_free_summary
    from analysis.certificates.theorem1 import error_series

    run = wind_runs
    ctrl = run.scenario.controllers["designed"]
    sw = dt_free_summary(run, 0, ctrl, run.scenario.plant)["smoothed_wind"]
    for key in ("tau_s", "E_xi", "E_eta", "corrected_bound", "corrected_a", "note"):
        assert key in sw  # what the report reads
    assert sw["smoothed_run"]["status"] == "finished"
    assert sw["smoothed_run"]["seed"] == run.seeds[0]
    p = sw["printed"]
    assert p["conditions_hold"] is True and p["holds"] is True
    assert p["bound"] >= p["simulated_peak"] > 0
    # the run really is the smoothed one: its e differs from the plain-wind run's e
    e_plain = error_series(run.result, 0, run.scenario.plant, ctrl.gains)["e"]
    assert p["simulated_peak"] != pytest.approx(float(np.nanmax(e_plain)), rel=1e-6)
    c = sw["corrected"]
    if c["conditions_hold"]:
        assert c["holds"] is True
    else:
        assert c["holds"] is None


def test_smoothed_wind_E_in_the_summary_does_not_depend_on_dt():
    """The smoothed E comes from the linear filters, not the step: halving the scenario's dt
    leaves it bit-identical (the finite-difference E of the plain wind grows instead)."""
    from analysis.certificates.dtfree import dt_free_summary

    sc = builtin_scenario(1)
    sc = sc.with_overrides(controllers={"designed": sc.controllers["designed"]})
    Es = []
    for dt in (sc.dt, sc.dt / 2):
        run = run_scenario(sc.with_overrides(dt=dt), t_final=1.0)
        sw = dt_free_summary(run, 0, sc.controllers["designed"], sc.plant)["smoothed_wind"]
        assert sw["smoothed_run"]["status"] == "finished"
        Es.append((sw["E_xi"], sw["E_eta"]))
    assert Es[0] == Es[1]
