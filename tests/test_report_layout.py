"""The layout checks of analysis.report.layout on planted defects: each check finds the defect
it is for on a constructed page and passes the same page without it (the typeset report itself
is checked in tests/test_report.py, on the quick report that module builds)."""

import pymupdf
import pytest

from analysis.report.layout import (
    TEXT_AREA,
    check_captions,
    check_outside,
    check_overlap,
    check_page,
    check_patterns,
    check_pdf,
    fill,
    read_page,
    starts_chapter,
)

X0, Y0, X1, Y1 = TEXT_AREA


def _page(write, tmp_path=None):
    """A one-page A4 PDF drawn by ``write(page)``, read back as a layout Page."""
    doc = pymupdf.open()
    pg = doc.new_page(width=595.28, height=841.89)
    write(pg)
    data = doc.tobytes()
    doc.close()
    doc = pymupdf.open(stream=data, filetype="pdf")
    p = read_page(doc[0], 1)
    doc.close()
    return p


def _text(pg, x, y, s, size=10):
    pg.insert_text((x, y), s, fontsize=size, fontname="helv")


def test_text_in_the_margin_is_outside_and_inside_is_not():
    ok = _page(lambda pg: _text(pg, X0 + 5, Y0 + 40, "inside the text area"))
    assert check_outside(ok) == []
    left = _page(lambda pg: _text(pg, X0 - 30, Y0 + 40, "-(k_3 - 1) starts in the margin"))
    right = _page(lambda pg: _text(pg, X1 - 40, Y0 + 60, "printed+composite header"))
    for p in (left, right):  # the text line, and the ink it leaves beside the text area
        found = check_outside(p)
        assert len(found) == 2 and found[0].startswith("text") and "ink" in found[1], found
    wide = _page(lambda pg: pg.draw_rect(pymupdf.Rect(X0, Y0 + 10, X1 + 20, Y0 + 100)))
    assert any("ink" in d for d in check_outside(wide))


def test_a_label_printed_over_its_equation_overlaps():
    def eq(pg, dx):
        _text(pg, X0 + 100, Y0 + 100, "e(t) <= -2 b / a + V(0) exp(-a t)", 11)
        _text(pg, X0 + 100 + dx, Y0 + 101, "(Th. 1e)", 10)

    assert check_overlap(_page(lambda pg: eq(pg, 300))) == []  # the label beside it
    found = check_overlap(_page(lambda pg: eq(pg, 20)))        # the label over it
    assert len(found) == 1 and "Th. 1e" in found[0]
    # two lines of a table stacked at the usual leading do not overlap
    stacked = _page(lambda pg: [_text(pg, X0 + 10, Y0 + 100 + 11 * k, f"row {k} 0.123 m", 8.5)
                                for k in range(5)])
    assert check_overlap(stacked) == []


@pytest.mark.parametrize("kind, text", [
    ("path", "written to /work/wt/28/reports/x.pdf"),
    ("path", "see /home/user/ERRATA.md"),
    ("path", "scratch in /tmp/quadload-typst-1"),
    ("path", "Theorem 1 corrected (analysis/lyapunov.py)"),
    ("internal", "issue 11's corrected error model"),
    ("internal", "as in #28 above"),
    ("internal", "[S1-designed-beats-ado] holds"),
    ("repr", "k = {'x': 1.0}"),
    ("repr", "gains ['c1', 'k1']"),
    ("repr", "value array([1., 2.])"),
    ("repr", "np.float64(0.5)"),
    ("repr", "bound None"),
    ("repr", "(holds: True)"),
    ("repr", "k1[0] > 0.5"),
    ("repr", "ubar_form = 'printed'"),
    ("placeholder", "max |e| [(unit)]"),
    ("placeholder", "value {{ bound }}"),
])
def test_each_pattern_finds_its_planted_defect(kind, text):
    p = _page(lambda pg: _text(pg, X0 + 5, Y0 + 40, text, 9))
    found = check_patterns(p)
    assert kind in found, (kind, text, found)


def test_clean_prose_matches_no_pattern():
    lines = ["The tracking error along x stays below 0.05 m over the window 10-40 s.",
             "Scenario 2 is windless: one deterministic run, seed-independent.",
             "Theorem 1 (Eq. 14) holds on 20 of 20 seeds; Figure 4 of the paper.",
             "Units: m, rad, N, 1/s; spectra in m\u00b2/s per rad/s; see Table 4.",
             "None of the 20 seeds diverged.", "Notes: m/s, rad/s, N m."]
    p = _page(lambda pg: [_text(pg, X0 + 5, Y0 + 40 + 14 * k, s, 9)
                          for k, s in enumerate(lines)])
    found = check_patterns(p)
    assert found == {}, found


def test_figure_caption_needs_its_figure_and_table_caption_its_table():
    def with_figure(pg):
        pg.draw_rect(pymupdf.Rect(X0, Y0 + 10, X1, Y0 + 200), color=(0, 0, 0))
        _text(pg, X0 + 5, Y0 + 215, "Figure 3: Swing angles.", 9)

    assert check_captions(_page(with_figure)) == []
    alone = _page(lambda pg: _text(pg, X0 + 5, Y0 + 215, "Figure 3: Swing angles.", 9))
    assert len(check_captions(alone)) == 1

    def with_table(pg):
        _text(pg, X0 + 5, Y1 - 200, "Table 7: Margins.", 9)
        pg.draw_line((X0, Y1 - 190), (X1, Y1 - 190))
        _text(pg, X0 + 5, Y1 - 178, "Channel   GM-   GM+", 8.5)

    assert check_captions(_page(with_table)) == []
    foot = _page(lambda pg: _text(pg, X0 + 5, Y1 - 5, "Table 7: Margins.", 9))
    assert len(check_captions(foot)) == 1  # the caption at the foot, its table on the next page


def test_a_sparse_page_is_a_defect_unless_a_chapter_follows():
    sparse = _page(lambda pg: _text(pg, X0, Y0 + 0.25 * (Y1 - Y0), "one figure's worth of text"))
    full = _page(lambda pg: _text(pg, X0, Y1 - 10, "text down to the foot"))
    chapter = _page(lambda pg: _text(pg, X0, Y0 + 20, "9 Theorem 1", 16))
    assert fill(sparse) < 1 / 3 < fill(full)
    assert starts_chapter(chapter) and not starts_chapter(full)
    assert [d.kind for d in check_page(sparse, nxt=full)] == ["sparse"]
    assert check_page(sparse, nxt=chapter) == []  # it ends a chapter
    assert check_page(sparse, nxt=None) == []     # the last page
    assert check_page(full, nxt=full) == []


def test_check_pdf_reports_page_numbers(tmp_path):
    doc = pymupdf.open()
    for k in range(3):
        pg = doc.new_page(width=595.28, height=841.89)
        _text(pg, X0, Y1 - 10, f"page {k + 1} full")
    _text(doc[1], X0 + 5, Y0 + 40, "path /home/me/x here")
    path = tmp_path / "x.pdf"
    doc.save(str(path))
    doc.close()
    found = check_pdf(path)
    assert [(d.page, d.kind) for d in found] == [(2, "path")]
    assert found[0].to_json()["page"] == 2


@pytest.mark.parametrize("kind, text", [
    ("ascii", "Quadrotor mass m_Q and payload m_L"),
    ("ascii", "the finite-difference E grows like dt^-1/2"),
    ("ascii", "k1,x <= k1_max = 2 (limit)"),
    ("ascii", "c2,phi >= 2 k1,x"),
    ("ascii", "observer error d_tilde_xi"),
    ("ascii", "the printed bound 3.084e+08 against a peak of 348"),
    ("ascii", "the estimate ends at 5.04e-05 kg"),
    ("internal", "the verdict of analysis.certificates.theorem1"),
    ("internal", "Assumptions of the toolkit (quadload.params.ASSUMPTIONS)"),
    ("internal", "the mass error that V = e/2 requires (ERRATA)"),
    ("internal", "regressor is W + l a (ubar form proof)"),
    ("repr", "counts the seeds [1, 2, 3] that did not diverge"),
    ("repr", "on the same 20 seed(s) from 1"),
])
def test_the_second_reader_s_patterns_find_their_planted_defects(kind, text):
    p = _page(lambda pg: _text(pg, X0 + 5, Y0 + 40, text, 9))
    assert kind in check_patterns(p), (kind, text)


def test_the_second_reader_s_patterns_pass_what_a_reader_writes():
    lines = ["Quadrotor mass mQ and payload mL as subscripts (the typeset form).",
             "Field m_q as typed; swing_damping, drag_xi and rotors.k_thrust as typed.",
             "errors over [10, 40] s, interval [0.043, 0.091]; 20 seeds, 1 seed.",
             "the printed bound 3.084\u00d710\u2078 against 5.04\u00d710\u207b\u2075 kg.",
             "The toolkit's parameter classes; Model and errata chapter; Eq. (13)."]
    p = _page(lambda pg: [_text(pg, X0 + 5, Y0 + 40 + 14 * k, s, 9)
                          for k, s in enumerate(lines)])
    assert check_patterns(p) == {}


def test_a_nearly_empty_page_is_a_defect_even_where_a_chapter_follows():
    tail = _page(lambda pg: [pg.draw_line((X0, Y0 + 10), (X1, Y0 + 10)),
                             _text(pg, X0 + 5, Y0 + 30, "rolloff_tau 0 s the last row", 8.5)])
    quarter = _page(lambda pg: _text(pg, X0, Y0 + 0.25 * (Y1 - Y0), "a chapter's last lines"))
    chapter = _page(lambda pg: _text(pg, X0, Y0 + 20, "3 Model and errata", 16))
    assert [d.kind for d in check_page(tail, nxt=chapter)] == ["sparse"]
    assert check_page(quarter, nxt=chapter) == []  # a short chapter end: not nearly empty
    assert check_page(tail, nxt=None) == []        # the last page may be short
