"""The report: a quick PDF that opens, with its sections, claims and numbers matching the
commands' JSON for the same seed; failures leave no file; pages render."""

import json
import shutil
import subprocess

import pypdf
import pytest

from analysis.report import SECTIONS, build_report
from quadload.cli import main


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    path = d / "out" / "quick.pdf"
    lines = []
    _, results = build_report(out=path, quick=True, seed=2, runs=2, log=lines.append)
    return path, lines, results


def _text(path):
    r = pypdf.PdfReader(str(path))
    return r, "\n".join(p.extract_text() for p in r.pages)


def test_quick_report_opens_with_sections_and_claims(quick_report):
    path, lines, _ = quick_report
    r, text = _text(path)
    assert len(r.pages) > 15
    for s in SECTIONS:
        assert s in text, s
    assert text.count("QUICK PREVIEW") >= len(r.pages)  # marked on every page
    for verdict in ("HOLDS", "DOES NOT HOLD"):
        assert verdict in text
    meta = r.metadata
    assert meta.title == "quadload analysis report" and "quadload" in meta.creator
    assert meta.subject
    assert any("done in" in ln for ln in lines) and any("[7/7]" in ln for ln in lines)


def test_report_numbers_match_the_commands_json(quick_report, capsys):
    path, _, _ = quick_report
    _, text = _text(path)
    assert main(["scenario", "1", "--seed", "2", "--runs", "2", "--t-final", "15", "--json",
                 "--quiet"]) == 0
    js = json.loads(capsys.readouterr().out)
    for name in ("designed", "ado", "none"):
        c = js["controllers"][name]
        if c["status"] == "finished":
            assert f"{c['max_abs_error']['x']:.4g}" in text, name
    assert main(["wind", "--altitude", "4", "--w20", "10", "--json"]) == 0
    w = json.loads(capsys.readouterr().out)
    assert f"sigma_u = {w['sigma']['u']:.4f} m/s" in text
    assert f"{w['filter_mismatch']['v']['max_db']:10.4f}".strip() in text


def test_failure_mid_report_leaves_no_file(tmp_path, quick_report):
    out = tmp_path / "r.pdf"
    results = quick_report[2]
    for stage, res in (("scenarios", None), ("pages", results)):
        with pytest.raises(RuntimeError, match="injected"):
            build_report(out=out, quick=True, runs=1, log=lambda m: None, _fail_at=stage,
                         _results=res)
        assert not out.exists()
        assert not list(tmp_path.iterdir())  # no temporary file left behind either


def test_unwritable_output_folder_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc = main(["report", "--quick", "--out", str(blocker / "r.pdf")])
    assert rc == 2
    assert "cannot be created" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="pdftoppm not installed")
def test_first_pages_render_to_png(quick_report, tmp_path):
    path, _, _ = quick_report
    subprocess.run(["pdftoppm", "-r", "40", "-png", "-f", "1", "-l", "3", str(path),
                    str(tmp_path / "p")], check=True)
    pngs = sorted(tmp_path.glob("p-*.png"))
    assert len(pngs) == 3 and all(p.stat().st_size > 1000 for p in pngs)
