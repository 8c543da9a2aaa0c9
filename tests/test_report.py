"""The report: one quick typeset PDF (built once per module) checked as a reader would check it.

A4 pages, a bookmark per chapter, each claim and verdict and the corrected equations in the
text, no empty or "-inf" table cell, numbers equal to the commands' JSON for the same seed, and
failures (a stage, a broken template) leaving no file and, for Typst, one line naming the line.
"""

import json
import re
import unicodedata
from pathlib import Path

import pypdf
import pytest

from analysis.report import CHAPTERS, SECTIONS, TypesetError, build_report
from analysis.report.blocks import BadCell, table, typeset_text
from analysis.report.evidence import labels_by_id, plain
from analysis.report.layout import check_pdf
from analysis.report.typeset import TEMPLATE
from quadload.cli import main

A4 = (595.28, 841.89)  # [pt] 210 x 297 mm


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    path = d / "out" / "quick.pdf"
    lines = []
    _, results = build_report(out=path, quick=True, seed=2, runs=2, log=lines.append, fmt="typ")
    return path, lines, results


_TEXTS = {}


def _num(v, n=4):
    """A record's number as the report prints it: ``n`` significant digits, e-notation as
    a power of ten (``3.084e+08`` -> 3.084×10⁸)."""
    return typeset_text(f"{v:.{n}g}")


def _text(path):
    """The reader and the text of the PDF at ``path``, extracted once per file version (pypdf
    takes seconds for the report; most tests read the same quick report)."""
    st = Path(path).stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _TEXTS:
        r = pypdf.PdfReader(str(path))
        _TEXTS[key] = (r, "\n".join(p.extract_text() for p in r.pages))
    return _TEXTS[key]


def _flat(s):
    """NFKC (math italic -> ASCII letters) and no whitespace: robust to PDF text extraction."""
    return re.sub(r"\s+", "", unicodedata.normalize("NFKC", s))


def _doc(path):
    return json.loads((path.with_name(path.stem + "-typst") / "report.json").read_text())


def test_every_page_is_a4_and_marked_quick(quick_report):
    path, lines, _ = quick_report
    r, text = _text(path)
    assert len(r.pages) > 15
    for i, p in enumerate(r.pages):
        w, h = float(p.mediabox.width), float(p.mediabox.height)
        assert abs(w - A4[0]) < 0.5 and abs(h - A4[1]) < 0.5, (i, w, h)
    assert text.count("QUICK PREVIEW") >= len(r.pages)  # marked on every page
    meta = r.metadata
    assert meta.title == "quadload analysis report" and meta.author == "quadload"
    assert meta.subject
    assert any("done in" in ln for ln in lines) and any("[9/9]" in ln for ln in lines)


def test_outline_has_every_chapter_and_contents(quick_report):
    path, _, _ = quick_report
    r, text = _text(path)
    top = [o.title for o in r.outline if not isinstance(o, list)]
    for k, s in enumerate(SECTIONS, 1):
        assert f"{k} {s}" in top, (s, top)
    assert "Contents" in text
    # every table and figure is numbered and captioned
    doc = _doc(path)
    n_tab = sum(b["kind"] == "table" for ch in doc["chapters"] for b in ch["blocks"])
    n_fig = sum(b["kind"] == "figure" for ch in doc["chapters"] for b in ch["blocks"])
    for kind, n in (("Table", n_tab), ("Figure", n_fig)):
        nums = {int(x) for x in re.findall(kind + r"\s*(\d+)\s*:", text)}
        assert nums == set(range(1, n + 1)), (kind, n, sorted(nums))


def test_claims_verdicts_and_corrected_equations_in_text(quick_report):
    path, _, results = quick_report
    _, text = _text(path)
    flat = _flat(text)
    for s in results["scenarios"].values():
        for c in s["json"]["claims"]:
            assert _flat(c["claim"]) in flat, c["claim"]
            assert c["holds"].upper() in text
    # corrected equations (typeset math, read back through NFKC)
    for piece in ("M22=mLl2diag(cos2β,1)",            # cos^2 beta, not theta
                  "+cαcβα̇",                          # the sign of C1(3,1)
                  "F=λV|V|",                         # sign-preserving drag
                  "Tq=4rπV",                          # T_q = 4r/(pi V)
                  "k3i>M",                            # Theorem 1's condition with M
                  "M=1+12(mQ+mL)"):                   # and M defined
        assert piece in flat, piece
    for why in ("is the cable length", "breaks energy conservation", "prints Uy twice",
                "loses the wind’s sign"):  # each equation with its reason (typeset quotes)
        assert _flat(why) in flat, why


def test_no_table_cell_empty_or_minus_inf(quick_report):
    path, _, _ = quick_report
    _, text = _text(path)
    assert "-inf" not in text and "nan" not in text.split()
    for ch in _doc(path)["chapters"]:
        for b in ch["blocks"]:
            if b["kind"] != "table":
                continue
            for row in b["rows"]:
                for c in row:
                    t = c.get("text", c.get("math", c.get("markup"))) if isinstance(c, dict) \
                        else c
                    assert t.strip() and t.strip().lower() not in ("-inf", "inf", "nan"), \
                        (b["caption"], row)
    with pytest.raises(BadCell):
        table(["a", "b"], [["1", ""]], "an empty cell is refused")
    with pytest.raises(BadCell):
        table(["a", "b"], [["1", "-inf"]], "so is -inf")


def test_diverged_runs_are_marked_not_numbers(quick_report):
    path, _, results = quick_report
    _, text = _text(path)
    div = [(n, name, c) for n, s in results["scenarios"].items()
           for name, c in s["json"]["controllers"].items() if c["status"] != "finished"]
    for n, name, c in div:
        assert f"diverged at {c['t_end_s']:.2f} s" in text, (n, name)


def test_report_numbers_match_the_commands_json(quick_report, capsys):
    path, _, results = quick_report
    _, text = _text(path)
    assert main(["scenario", "1", "--seed", "2", "--runs", "2", "--t-final", "15", "--json",
                 "--quiet"]) == 0
    js = json.loads(capsys.readouterr().out)
    for name in ("designed", "ado", "none"):
        c = js["controllers"][name]
        if c["status"] == "finished":
            assert _num(c['max_abs_error']['x']) in text, name
        sp = c["spread"]["max_abs_error"]["y"]
        assert _num(sp['median']) in text
        assert _num(sp['p5'], 3) + " to " + _num(sp['p95'], 3) in text
    assert main(["wind", "--altitude", "4", "--w20", "10", "--json"]) == 0
    w = json.loads(capsys.readouterr().out)
    assert f"{w['sigma']['u']:.4f}" in text
    assert f"{w['filter_mismatch']['v']['max_db']:.4f}" in text
    assert f"{w['filter_mismatch']['w']['variance_ratio']:.4f}" in text
    th = results["theorem"]
    assert _num(th['bound']) in text and _num(th['M']) in text


def test_failure_mid_report_leaves_no_file(tmp_path, quick_report):
    out = tmp_path / "r.pdf"
    results = quick_report[2]
    for stage, res in (("scenarios", None), ("pages", results)):
        with pytest.raises(RuntimeError, match="injected"):
            build_report(out=out, quick=True, runs=1, log=lambda m: None, _fail_at=stage,
                         _results=res)
        assert not out.exists()
        assert not list(tmp_path.iterdir())  # no temporary file left behind either


def test_failed_typst_compile_is_one_line_naming_the_template_line(tmp_path, quick_report):
    src = TEMPLATE.read_text().splitlines()
    k = next(i for i, ln in enumerate(src) if ln.startswith("#let render(data)"))
    src.insert(k + 1, "  let broken = (1, 2")  # an unclosed delimiter
    bad = tmp_path / "bad.typ"
    bad.write_text("\n".join(src) + "\n")
    out = tmp_path / "o" / "r.pdf"
    out.parent.mkdir()
    with pytest.raises(TypesetError) as ei:
        build_report(out=out, quick=True, runs=2, seed=2, log=lambda m: None,
                     _results=quick_report[2], _template=bad, fmt="typ",
                     chapters=CHAPTERS[:1])  # no figures to draw: the compile is what fails
    msg = str(ei.value)
    assert "\n" not in msg and f"template.typ line {k + 2}," in msg, msg
    assert not list(out.parent.iterdir())  # no PDF, no source folder, no temporary file


def test_typ_format_writes_a_source_that_recompiles(quick_report, tmp_path):
    import typst

    path, _, _ = quick_report
    src = path.with_name(path.stem + "-typst")
    assert {p.name for p in src.iterdir()} >= {"report.typ", "template.typ", "report.json",
                                                "figures"}
    svgs = list((src / "figures").glob("*.svg"))
    assert svgs and all(p.stat().st_size > 1000 for p in svgs)
    again = tmp_path / "again.pdf"
    typst.compile(str(src / "report.typ"), output=str(again), root=str(src))
    assert len(pypdf.PdfReader(str(again)).pages) == len(pypdf.PdfReader(str(path)).pages)


def test_unwritable_output_folder_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc = main(["report", "--quick", "--out", str(blocker / "r.pdf")])
    assert rc == 2
    assert "cannot be created" in capsys.readouterr().err


def test_every_page_renders_to_png(quick_report, tmp_path):
    """Every page rasterised (pymupdf) to a PNG with ink on it: no blank or broken page."""
    import pymupdf

    path, _, _ = quick_report
    with pymupdf.open(str(path)) as doc:
        for k, pg in enumerate(doc):
            pix = pg.get_pixmap(dpi=40, colorspace=pymupdf.csGRAY)
            out = tmp_path / f"p-{k + 1:02d}.png"
            pix.save(str(out))
            assert out.stat().st_size > 500 and min(pix.samples) < 200, k + 1


def test_figures_mark_divergence_with_a_cross_and_shade_the_window(quick_report):
    import matplotlib.pyplot as plt

    from analysis.report.figures import fig_errors

    run = quick_report[2]["scenarios"][3]["run"]
    res = run.result
    div = [n for n in run.names if res.status[run.index(n)] != 1]
    if not div:
        pytest.skip("no diverged first-seed run in this quick report")
    name = div[0]
    t_end = res.t_end[run.index(name)]
    fig = fig_errors(run, "errors")
    ax = fig.axes[0]
    labels = ax.get_legend().get_texts()
    assert any(f"diverged at t = {t_end:.2f} s" in lab.get_text() for lab in labels)
    crosses = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    assert len(crosses) == 1 and abs(crosses[0].get_xdata()[0] - t_end) <= 2 * run.scenario.dt \
        + (res.t[1] - res.t[0])
    spans = [p for p in ax.patches]  # the shaded metric window
    assert spans and abs(spans[0].get_x() - res.window[0]) < 1e-9
    plt.close(fig)


def test_a_new_chapter_is_data_only(tmp_path, quick_report):
    """A chapter added by a builder function renders through the generic template: a table
    with units, a figure, an equation with its reason, in the outline and the text."""
    import matplotlib.pyplot as plt

    from analysis.report.blocks import chapter, equation, figure, fmt, paragraph, table

    def chapter_extra(r):
        th = r["theorem"]

        def make():
            fig, ax = plt.subplots(figsize=(4, 2))
            ax.plot([0, 1], [0, th["M"]])
            return fig

        return chapter("Extra chapter", paragraph("Plugged in without a template edit."),
                       table(["Symbol", "Value"], [["M", fmt(th["M"])]], "M again.",
                             units=["", "-"]),
                       equation("M = 1 + 1/(2 (m_Q + m_L))", "as in Theorem 1.", "Th. 1"),
                       figure(make, "A line up to M.", "extra"))

    out = tmp_path / "x.pdf"
    build_report(out=out, quick=True, seed=2, runs=2, log=lambda m: None,
                 _results=quick_report[2], chapters=[chapter_extra])
    r, text = _text(out)
    assert [o.title for o in r.outline if not isinstance(o, list)] == ["1 Extra chapter"]
    th = quick_report[2]["theorem"]
    assert "Plugged in without a template edit." in text and _num(th['M']) in text
    assert re.search(r"Table\s1:", text) and re.search(r"Figure\s1:", text) and "Why:" in text


def test_report_format_must_be_pdf_or_typ(capsys):
    assert main(["report", "--format", "docx"]) == 2  # one line on stderr, exit 2
    err = capsys.readouterr().err
    assert "--format" in err and err.count("\n") == 1
    with pytest.raises(ValueError, match="format='docx'"):
        build_report(out="x.pdf", fmt="docx")




def _chapter_input(results):
    """The dict a chapter builder receives (build_report adds the loop systems and params)."""
    from quadload.params import Gains, PlantParams, WindParams

    lp, Pl, Kl = results["loops"]
    return {**results, "loops": lp, "systems": (Pl, Kl),
            "params": {"plant": PlantParams(), "wind": WindParams(), "gains": Gains()}}


def _cell_text(c):
    return c.get("text", c.get("markup", c.get("math"))) if isinstance(c, dict) else c


def _check_verdict_cell(got, want):
    """A verdict cell is the claim's verdict in upper case, then k/d: the seeds on which it
    holds of those that decided it (counted here from the per-seed verdicts)."""
    words = want["holds"].upper().split()
    toks = _cell_text(got).split()
    assert toks[:len(words)] == words, (got, want["holds"])
    dec = [v for v in want["per_seed_verdicts"] if v is not None]
    assert toks[len(words)] == f"{sum(v == 'holds' for v in dec)}/{len(dec)}", (got, want)
    assert ("*" in toks) == bool(want["seed_dependent"])


def test_every_printed_verdict_equals_the_claim_functions(quick_report):
    """Summary and Reproduction tables against the claim functions called again on the same
    runs, and Theorem 1's verdicts against theorem_summary: equal, with their seeds."""
    from analysis.report.certificates import short_verdict
    from analysis.study.claims import check_claims

    path, _, results = quick_report
    doc = _doc(path)
    rp = results["reproduction"]
    names = list(rp["readings"])
    summ = next(ch for ch in doc["chapters"] if ch["title"] == SECTIONS[0])
    claims_t, t1_t = [b for b in summ["blocks"] if b["kind"] == "table"][:2]
    assert claims_t["header"][-len(names):] == [f"Reading {n.replace('+', '+ ')}" for n in names]
    k = 0
    for s in results["scenarios"].values():
        fresh = check_claims(s["run"])
        assert fresh
        for c in fresh:
            row = claims_t["rows"][k]
            k += 1
            assert row[2] == typeset_text(c["claim"])
            want = [c, next(b for b in s["body_claims"] if b["id"] == c["id"])] + [
                next(x for x in rp["readings"][n]["claims"] if x["id"] == c["id"])
                for n in names]
            for got, w in zip(row[3:], want, strict=True):
                _check_verdict_cell(got, w)
    assert k == len(claims_t["rows"])
    th = results["theorem"]
    for row, key in zip(t1_t["rows"], ("printed", "corrected"), strict=True):
        v = short_verdict(th["verdict"][key])
        assert _cell_text(row[1]) == v.upper() and row[-1] == typeset_text(th["verdict"][key])
        if not th["assumptions"]["4"]["holds"]:  # never "holds" when an assumption fails
            assert v == "not applicable"
    # the Reproduction chapter's verdict table
    rep = next(ch for ch in doc["chapters"] if ch["title"] == "Reproduction")
    vt = next(b for b in rep["blocks"] if b["kind"] == "table" and b["header"][:2] ==
              ["Claim", "Statement"])
    labels = labels_by_id(rp["paper"]["claims"])
    for row, pc in zip(vt["rows"], rp["paper"]["claims"], strict=True):
        assert row[0] == labels[pc["id"]] and row[1] == typeset_text(pc["claim"])
        for got, n in zip(row[2:], names, strict=True):
            _check_verdict_cell(got, next(x for x in rp["readings"][n]["claims"]
                                          if x["id"] == pc["id"]))
    # and the typeset PDF carries the Theorem 1 verdict texts
    _, text = _text(path)
    for key in ("printed", "corrected"):
        assert _flat(short_verdict(th["verdict"][key]).upper()) in _flat(text)


def test_theorem_chapter_tables_lmi_and_corrected_errata(quick_report):
    """Theorem 1: both readings' conditions, the LMI per axis beside the simulated peak, and the
    corrected equations of Theorem 1 in the errata chapter with their reasons."""
    from analysis.certificates.theorem1 import THEOREM_ERRATA

    path, _, results = quick_report
    doc = _doc(path)
    th = results["theorem"]
    ch = next(c for c in doc["chapters"] if c["title"] == "Theorem 1")
    tabs = [b for b in ch["blocks"] if b["kind"] == "table"]
    conds = [t for t in tabs if t["header"][:3] == ["Condition", "Value", "Threshold"]]
    assert [[r[0] for r in t["rows"]] for t in conds] == \
        [[typeset_text(plain(c["name"])) for c in th[k]["conditions"]]
         for k in ("printed", "corrected")]
    assert "k1,x > 0.5" in [r[0] for r in conds[0]["rows"]]  # k1[0]: the x axis entry
    if th["lmi"]["axes"]:
        lmi = next(t for t in tabs if t["header"][1:3] == ["L1 bound", "LMI bound"])
        ip = lmi["header"].index("Simulated peak")
        for row, (ax, v) in zip(lmi["rows"], th["lmi"]["axes"].items(), strict=True):
            assert row[0] == typeset_text(ax) and row[ip] == _num(v['simulated_peak'])
            assert row[1] == _num(v['l1_bound'])
            assert _cell_text(row[-1]) == ("HOLDS" if v["holds"] else "DOES NOT HOLD")
    model = next(c for c in doc["chapters"] if c["title"] == "Model and errata")
    reasons = [b.get("reason", "") for b in model["blocks"] if b["kind"] == "equation"]
    _, text = _text(path)
    flat = _flat(text).replace("\u2019", "'")  # typeset quotes
    for e in THEOREM_ERRATA:
        where, why = typeset_text(e["where"]), typeset_text(e["reason"])  # maths as typeset
        assert any(_flat(where[:30]) in _flat(r.replace("\\", "")) for r in reasons)
        # up to the first typeset symbol (text extraction repeats an accented letter)
        key = max(re.split(r"[^\x00-\x7f]", why), key=len)[:40]
        assert len(key) >= 12 and _flat(key) in flat, why


def test_loop_chapter_margins_frozen_time_points_and_body_thrust(quick_report):
    """Margin table with units and lower/upper gain margins; frozen-time helix points and a
    body-thrust margin table appear when the results carry them."""
    from analysis.report.certificates import chapter_loops

    r = _chapter_input(quick_report[2])
    lp = r["loops"]
    base = chapter_loops(r)
    mt = next(b for b in base["blocks"] if b["kind"] == "table" and b["header"][1] == "GM-")
    assert mt["units"][1:5] == ["dB", "dB", "deg", "s"]
    for row, (ch, mg) in zip(mt["rows"], lp["margins"].items(), strict=True):
        assert row[0] == typeset_text(ch) and row[4] == _num(mg['delay_s'])
        assert row[1] == (_num(mg['gain_lower_db']) if mg["gain_lower_db"] > -1e300
                          else "none")
    pts = [dict(lp["points"][0], label=f"helix t={t:g} s (frozen-time)") for t in (10, 20)]
    more = chapter_loops({**r, "loops": {**lp, "points": pts}, "loops_body": lp})
    caps = [b["caption"] for b in more["blocks"] if b["kind"] == "table"]
    assert any("Frozen-time" in c for c in caps) and any("body axis" in c for c in caps)
    ft = next(b for b in more["blocks"] if b["kind"] == "table" and b["header"][0] == "Point")
    assert [row[0] for row in ft["rows"]] == [p["label"] for p in pts]


def test_tuning_chapter_with_a_diverged_tuned_run_says_so(quick_report):
    """A diverged tuned run is 'diverged at t (reason)' in every simulated cell, never a number;
    its bars are absent from the bounds figure, and the chapter still builds."""
    import matplotlib.pyplot as plt

    from analysis.report import plots
    from analysis.report.certificates import chapter_tuning

    r = _chapter_input(quick_report[2])
    tu = r["tuning"]
    div = {"status": "diverged", "reason": "state not finite", "t_end_s": 12.3,
           "max_abs_error": None, "max_swing_rad": None, "effort": None, "peak_e_window": None}
    bad = {**tu, "simulation": {**tu["simulation"], "tuned": div},
           "simulated_peak_error_tuned": None, "lmi_bound_tuned": None}
    ch = chapter_tuning({**r, "tuning": bad})
    t = next(b for b in ch["blocks"] if b["kind"] == "table"
             and b["header"] == ["Quantity", "Paper gains", "Tuned gains", "Unit"])
    sim = {row[0]: row[2] for row in t["rows"]}
    for q in ("max |e_x|", "thrust peak", "max swing"):  # labels as typeset (e_x: a subscript)
        assert _cell_text(sim[typeset_text(q)]) == "diverged at 12.30 s (state not finite)", q
    assert sim["simulated peak e (window)"] == "n/a" and sim["run status"] == "diverged"
    fig = plots.fig_bounds(bad)
    heights = [p.get_height() for p in fig.axes[0].patches]
    assert sum(h != h for h in heights) == 2  # two NaN bars: the tuned LMI bound and peak
    plt.close(fig)


def test_mass_table_marks_a_diverged_controller():
    """A controller that diverged (its summary NaN-filled, as Scenario 2 without the
    convergence term on seed 1) is 'diverged at t' in the mass table, not a 'nan' cell."""
    from analysis.report.chapters import _mass_row

    nan = float("nan")
    c = {"status": "diverged", "t_end_s": 12.345, "reason": "diverged: state not finite at t "
         "= 12.35 s", "mass_estimate_error": {"final": nan, "max_after_switch": nan,
                                              "after_s": nan}}
    row = _mass_row("without_convergence", c)
    t = table(["Controller", "final", "max after switch", "after"], [row], "mass")
    assert t["rows"][0][1]["text"].startswith("diverged at 12.35 s")
    ok = {"status": "finished", "mass_estimate_error": {"final": 0.5, "max_after_switch": 0.51,
                                                         "after_s": 22.0}}
    assert _mass_row("designed", ok)[1:] == ["0.5", "0.51", "22"]


def test_quick_reproduction_is_a_stated_preview(quick_report):
    """The quick preview tunes the baselines under the first reading only and its Reproduction
    chapter says so (and what else it left out); a full study's chapter carries no such note."""
    from analysis.report.reproduction import _preview

    path, _, results = quick_report
    st = results["reproduction"]["settings"]
    names = list(results["reproduction"]["readings"])
    assert st["tuned_readings"] == names[:1] and len(names) > 1
    for n in names[1:]:
        assert "vs_tuned_baselines" not in results["reproduction"]["readings"][n]
    flat = _flat(_text(path)[1])
    assert _flat("PREVIEW, not the study") in flat
    assert _flat(f"baselines tuned under reading {names[0]} only") in flat
    full = {**st, "tuned_readings": names, "t_final_s": None}
    assert _preview(full) == ""
    assert "horizon 15 s" in _preview({**full, "t_final_s": 15.0})


def test_layout_has_no_defect_on_any_page(quick_report):
    """Every page of the typeset report through the layout checks (analysis.report.layout:
    text or ink outside the text area, overprinted glyphs, placeholders, paths, internal ids,
    Python reprs, captions apart from their figure or table, sparse pages), and no figure
    drawing beyond its own canvas (a clipped title)."""
    path, _, _ = quick_report
    found = check_pdf(path)
    assert not found, "\n".join(f"p{d.page} {d.kind}: {d.detail}" for d in found[:20])
    over = [(b["path"], b["overflow_pt"]) for ch in _doc(path)["chapters"] for b in ch["blocks"]
            if b.get("overflow_pt")]
    assert not over, over


def test_claims_are_named_by_the_papers_figures_never_by_their_ids(quick_report):
    """No internal claim id anywhere in the PDF; every claim's paper figure or table in the
    evidence tables of its scenario chapter."""
    path, _, results = quick_report
    _, text = _text(path)
    ids = {c["id"] for s in results["scenarios"].values() for c in s["json"]["claims"]}
    assert ids and not [i for i in ids if i in text]
    doc = _doc(path)
    for n, s in results["scenarios"].items():
        ch = next(c for c in doc["chapters"] if c["title"] == f"Scenario {n}")
        ev = next(b for b in ch["blocks"] if b["kind"] == "table" and b["header"][:2] ==
                  ["Claim", "Part"])
        labels = labels_by_id(s["json"]["claims"])
        got = [_cell_text(r[0]) for r in ev["rows"] if len(r) == len(ev["header"])]
        assert got == [labels[c["id"]] for c in s["json"]["claims"]]  # a claim's first row
        # one row per part; each part's seeds decided / undecided as the claim function counted
        parts = [p for c in s["json"]["claims"] for p in c["parts"]]
        assert len(ev["rows"]) == len(parts)
        for row, p in zip(ev["rows"], parts):
            dec = p["per_seed"].count("won") + p["per_seed"].count("lost")
            assert f"{dec} / {len(p['per_seed']) - dec}" in [_cell_text(c) for c in row]


_NUM = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?(?![\w.])")


def _block_texts(block) -> list:
    """Every text a block prints (paragraph text, table caption and cells, list items)."""
    if block["kind"] in ("paragraph", "markup", "heading"):
        return [block["text"]]
    if block["kind"] == "table":
        cells = [c for r in block["rows"] for c in r] + list(block["header"])
        return [block["caption"]] + [str(_cell_text(c)) for c in cells]
    if block["kind"] == "list":
        return [str(_cell_text(i)) for i in block["items"]]
    return [block.get("caption", "")]


def test_every_number_of_the_summary_is_the_one_of_its_chapter_and_the_cli(quick_report,
                                                                           capsys):
    """Each number the summary chapter prints appears in another chapter (its chapter), and the
    summary's loop and Theorem 1 figures equal the CLI's JSON for the same settings."""
    path, _, results = quick_report
    doc = _doc(path)
    summ, rest = doc["chapters"][0], doc["chapters"][1:]
    elsewhere = " ".join(t for ch in rest for b in ch["blocks"] for t in _block_texts(b))
    others = set(_NUM.findall(elsewhere))
    texts = [t for b in summ["blocks"] for t in _block_texts(b)]
    nums = {x for t in texts for x in _NUM.findall(t)}
    assert len(nums) > 10
    missing = sorted(nums - others)
    assert not missing, missing
    # the verdict of each claim: the summary's cell is the scenario chapter's
    verdict = {}
    for n in results["scenarios"]:
        ch = next(c for c in rest if c["title"] == f"Scenario {n}")
        vt = next(b for b in ch["blocks"] if b["kind"] == "table"
                  and b["header"][:2] == ["Claim", "Statement"])
        verdict.update({r[1]: _cell_text(r[2]) for r in vt["rows"]})
    claims_t = next(b for b in summ["blocks"] if b["kind"] == "table")
    for row in claims_t["rows"]:
        assert _cell_text(row[3]) == verdict[row[2]], row[2]
    # the loop figures of the summary against `quadload loops --json`
    assert main(["loops", "--json"]) == 0
    lj = json.loads(capsys.readouterr().out)
    ptext = " ".join(texts)
    assert _num(lj['points'][0]['max_real_pole']) in ptext
    assert _num(lj['swing_mode']['closed_loop_damping']) in ptext


def test_a_percentile_is_printed_only_when_the_draws_support_it():
    """p-th percentile of n draws: printed when at least one draw lies above it, n (1 - p/100)
    >= 1; so 10 draws give p50, p90 and the max, not p99 (which needs 100)."""
    from analysis.study.montecarlo import percentile_supported, supported_percentiles

    assert percentile_supported(90, 10) and not percentile_supported(99, 10)
    assert percentile_supported(99, 100) and not percentile_supported(99, 99)
    assert percentile_supported(100, 1) and percentile_supported(50, 1)
    assert not percentile_supported(50, 0)
    st = {"percentiles": {"finished": 10, "max_error_m": {"p50": 1.0, "p90": 2.0, "p99": 3.0,
                                                          "max": 4.0}}}
    out = supported_percentiles(st)["percentiles"]
    assert out["max_error_m"] == {"p50": 1.0, "p90": 2.0, "p99": None, "max": 4.0}
    assert out["unsupported"] == ["p99"]
