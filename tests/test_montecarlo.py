"""Monte Carlo: batch = single runs, independence of chunking/workers, resume, Dask."""

import json

import numpy as np
import pytest

from analysis.study.montecarlo import Study, run_chunk, run_study, statistics
from quadload.cli import main

STUDY = Study(scenario=3, controller="designed", runs=10, vary=("wind", "mass", "gains"),
              seed=5, t_final=2.0)


@pytest.fixture(scope="module")
def reference():
    return run_study(STUDY, chunk=10)


def test_batch_equals_single_runs(reference):
    for i in (0, 3, 9):
        single = run_chunk(STUDY, [i])
        assert np.array_equal(single["metrics"][0], reference["metrics"][i])
        assert single["seeds"][0] == STUDY.seed + i


def test_independent_of_chunking_and_workers(reference):
    for chunk, workers in ((3, 1), (4, 2), (1, None)):
        acc = run_study(STUDY, chunk=chunk, workers=workers)
        assert np.array_equal(acc["metrics"], reference["metrics"])
        assert np.array_equal(acc["status"], reference["status"])


def test_resume_after_interruption(tmp_path, reference):
    out = tmp_path / "mc.npz"
    with pytest.raises(KeyboardInterrupt):
        run_study(STUDY, chunk=4, out=out, _stop_after=1)
    partial = np.load(out)
    assert partial["done"].sum() == 4
    acc = run_study(STUDY, chunk=4, out=out)
    assert acc["resumed_from"] == 4
    assert statistics(STUDY, acc) == statistics(STUDY, reference)
    other = Study(scenario=3, runs=10, seed=6, t_final=2.0)
    with pytest.raises(ValueError, match="different study"):
        run_study(other, out=out)


def test_statistics_and_worst_case_replay(reference):
    st = statistics(STUDY, reference)
    assert st["completed"] == 10 and 0 <= st["failure_rate"] <= 1
    w = st["worst"]["index"]
    again = run_chunk(STUDY, [w])
    assert np.array_equal(again["metrics"][0], reference["metrics"][w])
    for a in ("x", "y", "z"):
        v = st["max_abs_error"][a]
        assert v["p5"] <= v["median"] <= v["p95"] <= v["max"]


def test_dask_local_cluster_equals_local_bit_for_bit(reference):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        acc = run_study(STUDY, chunk=3, scheduler=cluster.scheduler_address)
    assert np.array_equal(acc["metrics"], reference["metrics"])
    assert np.array_equal(acc["t_end"], reference["t_end"], equal_nan=True)


def test_cli_montecarlo_json(capsys, tmp_path):
    rc = main(["montecarlo", "--runs", "4", "--scenario", "1", "--t-final", "1", "--window", "0",
               "1", "--json", "--quiet", "--out", str(tmp_path / "r.npz")])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["completed"] == 4 and "worst" in out and out["executor"] == "local"
    assert main(["montecarlo", "--runs", "4", "--vary", "weather", "--json", "--quiet"]) == 2


PHYS = Study(scenario=3, controller="designed", runs=3, vary=("wind", "payload", "cable", "w20"),
             seed=2, t_final=1.0, window=(0.0, 1.0), m_l_range=(0.3, 0.6),
             l_range=(1.0, 1.2), w20_range=(8.0, 9.0))


def test_physical_draws_in_range_reproducible_and_flown():
    # the draws lie in the stated ranges, equal draw(), repeat bit for bit, are the same for
    # another controller (the comparison's premise), and are what was simulated: run i equals
    # a direct simulate() of PlantParams(m_l, l) in WindParams(w20) built from the draw
    from dataclasses import replace

    from analysis.study.montecarlo import draw
    from quadload.controllers import make_controller
    from quadload.params import PlantParams
    from quadload.scenarios import builtin_scenario
    from quadload.simulate import simulate
    from quadload.trajectory import MassSchedule

    a = run_study(PHYS, chunk=2)
    b = run_study(PHYS, chunk=3)
    sw = run_study(replace(PHYS, controller="swing_damping"), chunk=3)
    assert np.array_equal(a["metrics"], b["metrics"])
    for k, (lo, hi) in (("m_l", PHYS.m_l_range), ("l", PHYS.l_range), ("w20", PHYS.w20_range)):
        assert np.all((a[k] >= lo) & (a[k] <= hi)), k
        assert np.array_equal(a[k], sw[k]), k
    assert len(set(a["l"])) == 3
    sc = builtin_scenario(3)
    for i in (0, 2):
        m, l, w = draw(PHYS, i)
        assert (m, l, w) == (a["m_l"][i], a["l"][i], a["w20"][i])
        r = simulate(make_controller("designed"), plant=PlantParams(m_l=m, l=l),
                     wind=replace(sc.wind, w20=w), reference=sc.reference, t_final=1.0,
                     dt=sc.dt, seeds=PHYS.seed + i,
                     mass_schedule=MassSchedule(times=(0.0,), masses=(m,)), log_every=1000,
                     window=(0.0, 1.0), thrust_model=sc.thrust_model)
        assert np.array_equal(r.metrics[0], a["metrics"][i])
    assert not np.array_equal(a["metrics"], sw["metrics"])
    st = statistics(PHYS, a)
    p = st["percentiles"]
    assert p["finished"] == 3 and st["diverged_runs"] == []
    for k in ("max_error_m", "max_swing_rad", "rms_thrust_N"):
        assert p[k]["p50"] <= p[k]["p90"] <= p[k]["p99"] <= p[k]["max"]


def test_cli_refuses_a_bad_range_before_any_work(capsys):
    assert main(["montecarlo", "--runs", "2", "--vary", "payload", "--m-l-range", "2", "1",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "m_l_range" in err[0]


def test_diverged_run_is_reported_with_time_and_reason():
    # a run that leaves the angle limit: its metrics are not numbers in the percentiles, it
    # is listed as "diverged at t (reason)" with its draws
    from analysis.study.montecarlo import diverged_runs

    acc = {"done": np.array([True, True]), "status": np.array([1, 2]),
           "t_end": np.array([1.0, 0.25]), "seeds": np.array([4, 5]),
           "m_l": np.array([0.5, 0.2]), "l": np.array([1.0, 2.0]), "w20": np.array([5., 15.])}
    d = diverged_runs(acc)
    assert len(d) == 1 and d[0]["index"] == 1 and d[0]["t_s"] == 0.25
    assert d[0]["text"].startswith("diverged at t = 0.250 s (") and d[0]["l"] == 2.0


def test_physical_draws_through_dask_equal_local():
    distributed = pytest.importorskip("distributed")
    local = run_study(PHYS, chunk=3)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        acc = run_study(PHYS, chunk=2, scheduler=cluster.scheduler_address)
    for k in ("metrics", "status", "l", "w20", "m_l"):
        assert np.array_equal(acc[k], local[k]), k


def test_draws_are_uniform_independent_and_fixed_per_run():
    # a statistical check of the physical draws and the perturbation factors over 600 runs:
    # uniform on their ranges (Kolmogorov-Smirnov), uncorrelated between parameters and from
    # one run to the next, log-normal gains with the stated spread; run i's draws do not
    # depend on how many runs the study has (the study is not compared with itself)
    from dataclasses import replace

    from scipy import stats

    from analysis.study.montecarlo import Study, _run_setup, draw, study_scenario

    study = Study(runs=600, vary=("wind", "mass", "gains", "payload", "cable", "w20"), seed=11)
    n = study.runs
    d = np.array([draw(study, i) for i in range(n)])
    for j, (lo, hi) in enumerate((study.m_l_range, study.l_range, study.w20_range)):
        assert stats.kstest(d[:, j], stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3, j
    lim = 4.0 / np.sqrt(n)  # |r| of independent samples: sd 1/sqrt(n)
    r = np.corrcoef(d.T)
    assert np.all(np.abs(r[np.triu_indices(3, 1)]) < lim), r
    for j in range(3):
        assert abs(np.corrcoef(d[:-1, j], d[1:, j])[0, 1]) < lim
    sc = study_scenario(study)
    setups = [_run_setup(study, sc, i) for i in range(0, n, 3)]
    ms = np.array([s.mass_scale for s in setups])
    assert stats.kstest(ms, stats.uniform(1 - study.mass_spread, 2 * study.mass_spread).cdf
                        ).pvalue > 1e-3
    lg = np.log(np.array([s.gain_scale for s in setups]))
    assert abs(lg.mean()) < 4 * study.gains_spread / np.sqrt(lg.size)
    chi = stats.chi2(lg.size - 1)
    s2 = lg.var(ddof=1) * (lg.size - 1) / study.gains_spread**2
    assert chi.ppf(1e-4) < s2 < chi.ppf(1 - 1e-4)
    assert len({s.seed for s in setups}) == len(setups)  # a wind seed of its own per run
    small = replace(study, runs=7)
    for i in (0, 3, 6):
        assert draw(small, i) == tuple(d[i])
        a, b = _run_setup(small, sc, i), _run_setup(study, sc, i)
        assert (a.seed, a.mass_scale) == (b.seed, b.mass_scale)
        assert np.array_equal(a.gain_scale, b.gain_scale)
    assert draw(replace(study, seed=12), 0) != draw(study, 0)
