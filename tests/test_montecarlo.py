"""Monte Carlo: batch = single runs, independence of chunking/workers, resume, Dask."""

import json

import numpy as np
import pytest

from analysis.montecarlo import Study, run_chunk, run_study, statistics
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
