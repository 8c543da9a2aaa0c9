"""The peak bounds applied to swing_damping (analysis/certificates/swing.py, Eq. S7-S12).

Independent facts: the numerically differentiated states of a simulated run (the error model is
an identity along it), scipy's lsim of the model under the bang-bang input that attains the L1
peak, and simulated runs built to stress the bound (heaviest/lightest payload, longest cable,
strongest smoothed wind, a mass estimate at the other end of the range)."""

import numpy as np
import pytest
from conftest import bang_bang_reached

from analysis.certificates.swing import INPUTS, swing_axis_states, swing_axis_system, swing_check
from analysis.design.swing_study import CERT_RUNS
from quadload.controllers import make_controller
from quadload.params import Gains, PlantParams, WindParams
from quadload.scenarios import builtin_scenario, run_scenario
from quadload.trajectory import MassSchedule

G = Gains()


def _run(m_l=1.5, l=1.5, m_hat0=0.5, wind=None, seed=3, t_final=6.0, log_every=1,
         swing_reference="conical"):
    sc = builtin_scenario(1)
    ctrl = make_controller("swing_damping", m_hat0=m_hat0, swing_reference=swing_reference)
    sc = sc.with_overrides(controllers={"c": ctrl}, plant=PlantParams(m_l=m_l, l=l),
                           mass_schedule=MassSchedule(times=[0.0], masses=[m_l]), wind=wind,
                           seed=seed, t_final=t_final, log_every=log_every,
                           window=(0.0, t_final))
    return run_scenario(sc), ctrl


@pytest.fixture(scope="module", params=["conical", "quasi_static"])
def helix_run(request):
    return _run(swing_reference=request.param)


def test_error_model_with_swing_feedback_is_an_identity_along_a_run(helix_run):
    # d x/dt of the logged states (central differences, dt = 1 ms) against A x + B w with the
    # recomputed inputs: every row within 1e-4 of its scale. Without the swing feedback in
    # (S8) the e2 row misses by more than 10 %: the test fails on a model
    # that forgets the law's extra term, or gets its sign wrong. Reference models: the conical
    # swing is the pendulum's periodic solution on the helix, so its rate reference matches
    # the true rate of its swing (r ~ 0); the quasi-static one has no rate (r = its rate,
    # ~ w^2 r_helix/g = 0.1 rad/s).
    run, ctrl = helix_run
    r = run.result
    st = swing_axis_states(r, 0, run.scenario.plant, ctrl, run.scenario.reference)
    s = slice(10, -10)
    for ax, a in st["axes"].items():
        x = a["x"]
        rate = np.gradient(x, r.t, axis=0)[s]
        w = np.column_stack([np.zeros(len(x))] + [a[k] for k in INPUTS[1:]])
        scale = np.abs(rate).max(axis=0)
        assert np.all(scale > 1e-2), ax
        pred = (x @ a["A"].T + w @ a["B"].T)[s]
        assert np.all(np.abs(rate - pred).max(axis=0) < 1e-4 * scale), ax
        A0 = a["A"].copy()
        A0[1, 3:] = 0.0  # no swing feedback in e2'
        old = (x @ A0.T + w @ a["B"].T)[s]
        assert np.abs(rate - old)[:, 1].max() > 0.1 * scale[1], ax
        if ctrl.swing_reference == "conical":
            assert np.abs(a["r"]).max() < 2e-3, ax
        else:
            assert 0.09 < np.abs(a["r"]).max() < 0.11, ax


@pytest.mark.parametrize("m_l,l", [(0.2, 0.5), (0.2, 2.0), (2.5, 0.5), (2.5, 2.0)])
def test_model_is_hurwitz_and_l1_peak_attained_by_bang_bang_input(m_l, l):
    # at the polytope's corners (the law's gains do not depend on m_L; l enters A): drive the
    # model with w_j = w_max sign(h_kj(T - t)) through scipy's lsim; |x_k(T)| must reach 99 %
    # of the L1 peak p_k and not exceed it, for the position error and the swing error.
    from analysis.certificates.peak import l1_peak_bound

    A, B = swing_axis_system(G.c1[0], G.k1[0], G.k3[0], G.swing_angle[0], G.swing_rate[0], l)
    assert np.linalg.eigvals(A).real.max() < 0
    wv = np.array([2.0, 1.0, 0.1, 0.2])
    pk = l1_peak_bound(A, B, wv)["peaks"]
    for k in (0, 3):
        assert 0.99 * pk[k] <= bang_bang_reached(A, B, wv, k, n=40001) <= pk[k] * (1 + 1e-6), k


STRESS = [v for k, v in CERT_RUNS.items() if k.startswith("stress")]


@pytest.mark.parametrize("m_l,l,m_hat0,w20,tau,seed,t_final", STRESS)
def test_swing_bound_holds_on_stress_runs_and_is_not_vacuous(m_l, l, m_hat0, w20, tau, seed,
                                                             t_final):
    # heaviest or lightest payload on the longest cable, the mass estimate at the other end of
    # the range, strongest wind of the Monte Carlo (W20 = 15 m/s, smoothed so that d_dot is
    # bounded, A21): both bounds hold at every logged t on x and y; the L1 bound is within
    # 1.6x of the model's reachable peak and within 4x (|x|^2) / 3x (position error) of the
    # simulated run.
    assert len(STRESS) == 2 and w20 == 15.0 and tau > 0
    run, ctrl = _run(m_l, l, m_hat0, WindParams(w20=w20, rolloff_tau=tau), seed, t_final, 2)
    out = swing_check(run, 0, ctrl, run.scenario.plant)
    assert out["status"] == "finished" and out["holds"]
    for ax in ("x", "y"):
        v = out["axes"][ax]
        assert v["l1_holds"] and v["lmi_holds"], ax
        assert v["simulated_peak"] <= v["l1_bound"] <= 4.0 * v["simulated_peak"], ax
        assert v["reachable_peak"] <= v["l1_ultimate_bound"] <= 1.6 * v["reachable_peak"], ax
        assert (v["position_error_simulated_m"] <= v["position_error_bound_m"]
                <= 3.0 * v["position_error_simulated_m"]), ax
        assert v["swing_error_simulated_rad"] <= v["swing_error_bound_rad"], ax


def test_theorem_cli_reports_the_swing_bound(tmp_path):
    import contextlib
    import io
    import json

    from quadload.cli import main

    out = tmp_path / "th.json"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["theorem", "--controller", "swing_damping", "--scenario", "1",
                   "--t-final", "2", "--json"])
    assert rc == 0
    out.write_text(buf.getvalue())
    d = json.loads(out.read_text())
    assert d["run"]["controller"] == "swing_damping"
    assert "S7" in d["lmi"]["model"] and "not_applicable" in d["dt_free"]
    assert set(d["lmi"]["axes"]["x"]["inputs"]) == {n + "_max" for n in INPUTS}
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["theorem", "--controller", "open_loop", "--t-final", "1"]) == 2
    assert "controller='open_loop'" in err.getvalue() and len(err.getvalue().splitlines()) == 1
