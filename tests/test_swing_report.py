"""Data of the report chapter "Beyond the paper" (analysis/report/swing.py): plain data with
units, the Monte Carlo saying how many runs it rests on, the stored design consistent with the
runs the tests stress."""

import json

import pytest

from analysis.design.swing_study import CERT_RUNS, load_design
from analysis.report.swing import report_data


@pytest.fixture(scope="module")
def data():
    return report_data(seed=3, runs=2, quick=True)


def test_report_data_is_plain_and_says_how_many_runs(data):
    assert data["title"].startswith("Beyond the paper")
    mc = [t for t in data["tables"] if t["caption"].startswith("Monte Carlo")]
    assert len(mc) == 1 and "2 draws per controller" in mc[0]["caption"]
    assert {r[0] for r in mc[0]["rows"]} == {"designed", "swing_damping"}
    assert all(r[-1] == "2/2" for r in mc[0]["rows"])
    for t in data["tables"]:
        assert all({"name", "unit"} <= set(c) for c in t["columns"])
        assert all(len(r) == len(t["columns"]) for r in t["rows"])
    json.dumps({k: data[k] for k in ("title", "paragraphs", "tables", "timing_s")})
    assert all(callable(f["make"]) for f in data["figures"])
    # the same draws for both controllers, and the scenario table has both on 1-3
    m = data["data"]["montecarlo"]
    assert m["designed"]["study"]["seed"] == m["swing_damping"]["study"]["seed"] == 3
    sc = [t for t in data["tables"] if t["caption"].startswith("Scenarios 1-3")][0]
    assert len(sc["rows"]) == 6


def test_chapter_blocks_render_the_report_data(data):
    import matplotlib

    matplotlib.use("Agg")
    from analysis.report.swing import chapter_blocks

    assert chapter_blocks(data)["blocks"]


def test_stored_certificate_is_of_the_runs_the_tests_rerun():
    # the stored certificate is computed on CERT_RUNS; its stress runs are the ones
    # tests/test_swing_bounds.py simulates afresh (it parametrises over CERT_RUNS)
    cert = load_design()["certificate"]
    assert [c["label"] for c in cert] == list(CERT_RUNS)
    assert all(c["holds"] and c["status"] == "finished" for c in cert)
    for c in cert:
        for v in c["axes"].values():
            assert v["simulated_peak"] <= v["l1_bound"] and v["simulated_peak"] <= v["bound"]
