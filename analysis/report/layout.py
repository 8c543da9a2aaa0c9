"""Layout checks of a typeset report, page by page (pymupdf reads the PDF).

Each check is a function of one page's extracted text lines and drawings and returns the
defects it finds; :func:`check_pdf` runs them all over a PDF. The checks, as a reviewer reads:

* ``outside``: text or drawing outside the text area (the template's margins), e.g. an equation
  starting in the left margin or a table header running past the table;
* ``overlap``: two text lines printed over each other (a label on its equation);
* ``placeholder``: a template placeholder (``[(unit)]``, ``{{``, ``TODO``);
* ``path``: a path of a machine (``/work``, ``/home``, ``/tmp``, ``C:\\``) or of a source file;
* ``internal``: an issue number or an internal claim id;
* ``internal``: also a module path (``analysis.study.claims``), the errata file's name, a
  record's field value (``ubar``);
* ``repr``: a Python repr (``{'``, ``['``, ``array(``, ``np.float64``, ``None``, ``True``, a
  list of integers ``[1, 2, 3]``), a plural left to the reader (``seed(s)``);
* ``ascii``: plain-text maths among typeset maths: a subscript written with an underscore
  (``m_Q``), a caret, ``<=`` / ``->``, a Greek letter spelled out, a number in Python's
  e-notation (``3.084e+08``);
* ``caption``: a figure whose caption is not on its page, a table caption without its table;
* ``sparse``: a page less than a third full that does not end a chapter, or less than
  :data:`NEARLY_EMPTY` full anywhere but at the end (a table's last row alone on a page).

Only the test suite imports this module (pymupdf is a test dependency).

Example
-------
>>> check_pdf("reports/quadload-report.pdf")  # doctest: +SKIP
[]
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass

import pymupdf

__all__ = ["Defect", "Line", "Page", "check_pdf", "read_page", "check_page", "CHECKS",
           "TEXT_AREA", "PATTERNS"]

CM = 72 / 2.54  # [pt]
#: the template's page: A4 with margins x 2.2 cm, top 2.6 cm, bottom 2.4 cm [pt]
TEXT_AREA = (2.2 * CM, 2.6 * CM, 595.28 - 2.2 * CM, 841.89 - 2.4 * CM)
#: tolerance of the text-area and overlap tests [pt]: glyph boxes extend by a fraction of a
#: point beyond the advance widths Typst lays out with
TOL = 1.0

#: a page filled less than this is a defect even where it ends a chapter
NEARLY_EMPTY = 0.15
#: the page footer, the only text of the bottom margin
FOOTER = re.compile(r"page\s+\d+\s+of\s+\d+")
#: field names the report shows as a user types them (a one-letter head and an underscore,
#: not maths: the parameter table's names)
TYPED = ("m_q", "m_l")
#: kind -> regular expressions that must not occur in the text of any page
PATTERNS = {
    "placeholder": [r"\[\(unit\)\]", r"\(unit\)", r"\{\{|\}\}", r"\bTODO\b", r"\bFIXME\b",
                    r"\bXXX\b", r"#let\b", r"\bunknown block kind\b"],
    "path": [r"(?<![\w.~-])/(?:work|home|tmp|Users|var|opt|root|mnt|usr|private|scratch|srv)"
             r"(?:/|\b)", r"\b[A-Za-z]:\\", r"\b[\w/]+\.(?:py|toml|md)\b"],
    "internal": [r"\bissues?\s*#?\s*\d+", r"(?<![\w&])#\d+\b", r"\b(?:S\d)-[a-z][\w-]*\b",
                 r"\[[a-z]+_[a-z_]+\]", r"\b(?:quadload|analysis|control)\.[a-z_]\w*",
                 r"\bERRATA\b", r"\bubar\b"],
    "repr": [r"\{'", r"\['", r"'\]", r"'\}", r"\barray\(", r"\bnp\.\w+", r"\bdtype\b",
             r"<\w+ object at", r"\bNone\b(?! of)", r"\bTrue\b", r"\bFalse\b", r"\b\w+\[\d+\]",
             r"\w = '", r"\bnan\b", r"(?<![\w-])-?inf\b", r"\[\d+(?:, \d+){2,}\]",
             r"\w\(s\)"],
    "ascii": [r"(?<![\w.])(?!(?:%s)\b)[A-Za-z\u0370-\u03ff][\u0300-\u036f]*_"
              r"[A-Za-z0-9\u0370-\u03ff]{1,5}(?!\w)" % "|".join(TYPED),
              r"_(?:tilde|hat|dot|ddot|bar)(?![A-Za-z0-9])",
              r"[\^\u2303]", r"<=|>=|<-|->",
              r"\b(?:alpha|beta|gamma|delta|eta|xi|rho|sigma|phi|theta|psi|tau|lambda|omega|"
              r"kappa|zeta)\b", r"(?<![\w.])\d+(?:\.\d+)?e[+-]?\d+(?![\w.])"],
}


@dataclass(frozen=True)
class Defect:
    """One layout defect: page (1-based), kind (a key of :data:`CHECKS`), what was found."""

    page: int
    kind: str
    detail: str

    def to_json(self) -> dict:
        """The defect as JSON-ready data.

        Returns
        -------
        dict
            ``{"page": int, "kind": str, "detail": str}``.
        """
        return asdict(self)


@dataclass(frozen=True)
class Line:
    """A text line: its text, the box (x0, y0, x1, y1) [pt] of its glyphs (glyph outlines,
    not advance widths: a justified line ends at the text area's edge), the box of each of its
    visible glyphs, and its largest font size [pt]."""

    text: str
    bbox: tuple
    glyphs: tuple
    size: float


@dataclass(frozen=True)
class Page:
    """A page's number (1-based), size [pt], text lines, drawing boxes (vector figures, table
    rules, images; unclipped, so they only place captions and measure the fill) and the
    inked pixel columns beside the text area in the body, ``(x [pt], y [pt])`` of the first
    inked pixel of each (the page rendered at 72 dpi: what a reader sees, clipping applied)."""

    number: int
    size: tuple
    lines: tuple
    drawings: tuple
    ink_outside: tuple = ()


#: glyphs drawn over another by design (math accents, the radical's and the integral's
#: extension pieces)
_OVERPRINT = set("\u02d9\u00a8\u02dc\u005e\u00af\u2192\u20d7\u02c6\u0307\u0308\u0303"
                 "\u2223\u23d0\u2502\u221a\u222b\u2320\u2321\u239b\u239c\u239d\u239e\u239f"
                 "\u23a0\u23a1\u23a2\u23a3\u23a4\u23a5\u23a6\u2016|")


#: punctuation Typst lets hang into the right margin of a justified line (overhang)
_HANG = set(",.;:-\u2010\u2013\u2014'\u2019\"\u201d)")


def read_page(page, number: int) -> Page:
    """The :class:`Page` of a pymupdf page.

    Parameters
    ----------
    page : pymupdf.Page
    number : int
        1-based.

    Returns
    -------
    Page
    """
    lines = []
    raw = page.get_text("rawdict", flags=pymupdf.TEXT_ACCURATE_BBOXES)
    for b in raw["blocks"]:
        for ln in b.get("lines", []):
            chars = [c for s in ln["spans"] for c in s["chars"]]
            boxes = tuple(tuple(c["bbox"]) for c in chars
                          if c["c"].strip() and c["bbox"][2] > c["bbox"][0])
            if not boxes:
                continue
            text = "".join(c["c"] for c in chars).strip()
            vis = [c for c in chars if c["c"].strip() and c["bbox"][2] > c["bbox"][0]]
            while len(vis) > 1 and vis[-1]["c"] in _HANG:  # hangs into the margin by design
                vis.pop()
            bbox = (min(g[0] for g in boxes), min(g[1] for g in boxes),
                    max(c["bbox"][2] for c in vis), max(g[3] for g in boxes))
            keep = tuple(g for c, g in zip((c for c in chars if c["c"].strip()
                                            and c["bbox"][2] > c["bbox"][0]), boxes)
                         if c["c"] not in _OVERPRINT)
            lines.append(Line(text, bbox, keep, max(s["size"] for s in ln["spans"])))
    draws = []
    for kind, rect in page.get_bboxlog():
        if kind in ("fill-path", "stroke-path", "fill-image", "fill-shade", "fill-imgmask"):
            r = tuple(rect)
            if r[2] - r[0] > 0.1 or r[3] - r[1] > 0.1:
                draws.append(r)
    return Page(number, (page.rect.width, page.rect.height), tuple(lines), tuple(draws),
                _ink_outside(page))


def _ink_outside(page) -> tuple:
    """(x, y) [pt] of the first inked pixel of each pixel column left or right of the text area
    (by more than 2 pt) between the header and footer zones, the page rendered at 72 dpi."""
    import numpy as np

    pix = page.get_pixmap(dpi=72, colorspace=pymupdf.csGRAY, alpha=False)
    a = np.frombuffer(pix.samples, dtype=np.uint8).reshape(pix.height, pix.stride)[:, :pix.width]
    x0, y0, x1, y1 = (int(round(v)) for v in TEXT_AREA)
    band = a[y0 + 2:y1 - 2]
    out = []
    for lo, hi in ((0, x0 - 2), (x1 + 3, pix.width)):
        ink = band[:, lo:hi] < 200
        for j in np.flatnonzero(ink.any(axis=0)):
            out.append((lo + int(j), y0 + 2 + int(np.argmax(ink[:, j]))))
    return tuple(out)


def _body(p: Page, box) -> bool:
    """Whether a box is in the body (not the header or footer zone)."""
    return box[3] > TEXT_AREA[1] + TOL and box[1] < TEXT_AREA[3] - TOL


def check_outside(p: Page, area=TEXT_AREA) -> list:
    """Text or drawings beyond the text area: horizontally anywhere, vertically in the body."""
    x0, y0, x1, y1 = area
    out = []
    for ln in p.lines:
        b = ln.bbox
        if b[0] < x0 - TOL or b[2] > x1 + TOL:
            out.append(f"text {ln.text[:50]!r} at x {b[0]:.1f}-{b[2]:.1f} pt, text area "
                       f"{x0:.1f}-{x1:.1f}")
        elif _body(p, b) and (b[1] < y0 - 3 * TOL and b[3] > y0 + TOL
                              or b[3] > y1 + 3 * TOL and b[1] < y1 - TOL):
            out.append(f"text {ln.text[:50]!r} crosses the text area's edge at y "
                       f"{b[1]:.1f}-{b[3]:.1f} pt")
        elif b[1] >= y1 - TOL and not FOOTER.search(ln.text):
            out.append(f"text {ln.text[:50]!r} in the bottom margin at y {b[1]:.1f} pt "
                       "(only the page footer belongs there)")
    if p.ink_outside:
        xs = [x for x, _ in p.ink_outside]
        out.append(f"ink beside the text area at x {min(xs)}-{max(xs)} pt (from y "
                   f"{p.ink_outside[0][1]} pt), text area {x0:.1f}-{x1:.1f}")
    return out


def _area(a, b) -> float:
    return max(min(a[2], b[2]) - max(a[0], b[0]), 0.0) * max(min(a[3], b[3]) - max(a[1], b[1]),
                                                            0.0)


def check_overlap(p: Page, share: float = 0.15) -> list:
    """Two text lines with glyphs printed over each other: a glyph of one covering more than
    ``share`` of a glyph of the other (accents and the extension pieces of radicals and
    delimiters, drawn over others by design, are left out)."""
    out = []
    ls = [ln for ln in p.lines if ln.glyphs]
    for i, a in enumerate(ls):
        for b in ls[i + 1:]:
            if _area(a.bbox, b.bbox) <= 0:
                continue
            hit = next(((g, h) for g in a.glyphs for h in b.glyphs
                        if _area(g, h) > share * min(_area(g, g), _area(h, h)) > 0), None)
            if hit:
                out.append(f"{a.text[:40]!r} overlaps {b.text[:40]!r} at "
                           f"({hit[0][0]:.0f}, {hit[0][1]:.0f}) pt")
    return out


def check_patterns(p: Page, kinds=("placeholder", "path", "internal", "repr", "ascii")) -> dict:
    """{kind: [match, ...]} of :data:`PATTERNS` in the page's text (lines joined, a
    hyphenation break undone)."""
    text = "\n".join(ln.text for ln in p.lines)
    text = re.sub(r"-\n(?=[a-z])", "", text)
    out = {}
    for kind in kinds:
        for pat in PATTERNS[kind]:
            for mt in re.finditer(pat, text):
                a, b = max(mt.start() - 25, 0), mt.end() + 25
                out.setdefault(kind, []).append(
                    f"{mt.group(0)!r} in ...{text[a:b]!r}...".replace("\\n", " "))
    return out


_FIG = re.compile(r"^Figure\s+\d+\s*:")
_TAB = re.compile(r"^Table\s+\d+\s*:")


def _block_end(p: Page, first: Line) -> float:
    """The bottom [pt] of the paragraph that starts with ``first``: the lines below it in its
    font size, each starting within half a size of the previous one's foot."""
    end = first.bbox[3]
    for o in sorted(p.lines, key=lambda o: o.bbox[1]):
        if o.bbox[1] > first.bbox[1] and abs(o.size - first.size) < 0.5 \
                and o.bbox[1] - end < 0.5 * first.size:
            end = max(end, o.bbox[3])
    return end


def check_captions(p: Page) -> list:
    """A figure caption needs its figure (drawings ending just above it, at least 40 pt tall)
    on its page; a table caption needs its table's first row below it on its page."""
    out = []
    for ln in p.lines:
        top = ln.bbox[1]
        if _FIG.match(ln.text):
            above = [d for d in p.drawings if d[3] <= top + TOL and d[3] > top - 40]
            if not above or max(top - d[1] for d in above) < 40:
                out.append(f"{ln.text[:40]!r}: no figure above it on its page")
        elif _TAB.match(ln.text):
            end = _block_end(p, ln)  # the caption's last line
            below = [o for o in p.lines if end < o.bbox[1] < end + 40]
            rules = [d for d in p.drawings if end - TOL < d[1] < end + 40]
            if not below or not rules:
                out.append(f"{ln.text[:40]!r}: its table is not on its page")
    return out


def fill(p: Page) -> float:
    """Fraction of the text area's height the page's body content reaches."""
    x0, y0, x1, y1 = TEXT_AREA
    bottoms = [ln.bbox[3] for ln in p.lines if _body(p, ln.bbox)] + \
        [d[3] for d in p.drawings if _body(p, d) and d[1] > y0 - TOL]
    return 0.0 if not bottoms else (min(max(bottoms), y1) - y0) / (y1 - y0)


def starts_chapter(p: Page) -> bool:
    """Whether the page opens with a chapter heading ("N Title" in the 16 pt heading size)."""
    body = sorted((ln for ln in p.lines if _body(p, ln.bbox)), key=lambda ln: ln.bbox[1])
    return bool(body) and body[0].size >= 14 and bool(re.match(r"^\d+\s+\S", body[0].text))


def check_page(p: Page, nxt: Page | None = None, first: bool = False) -> list:
    """Every check on one page; ``nxt`` the following page (None for the last), ``first`` the
    title page (no fill check).

    Parameters
    ----------
    p : Page
        The page checked.
    nxt : Page or None
        The following page; the fill check applies only when there is one: a third when it
        does not start a chapter, :data:`NEARLY_EMPTY` when it does.
    first : bool
        True for the title page: no fill check.

    Returns
    -------
    list of Defect
        The defects found on ``p`` (outside, overlap, the text patterns, caption, sparse);
        empty when it passes.
    """
    out = [Defect(p.number, "outside", d) for d in check_outside(p)]
    out += [Defect(p.number, "overlap", d) for d in check_overlap(p)]
    for kind, found in check_patterns(p).items():
        out += [Defect(p.number, kind, d) for d in found]
    out += [Defect(p.number, "caption", d) for d in check_captions(p)]
    if not first and nxt is not None and not starts_chapter(nxt) and fill(p) < 1 / 3:
        out.append(Defect(p.number, "sparse", f"{fill(p):.0%} full and the chapter goes on "
                                              "on the next page"))
    elif not first and nxt is not None and fill(p) < NEARLY_EMPTY:
        out.append(Defect(p.number, "sparse", f"{fill(p):.0%} full: nearly empty (a "
                                              "table's tail or a line alone)"))
    return out


CHECKS = ("outside", "overlap", "placeholder", "path", "internal", "repr", "ascii", "caption",
          "sparse")


def read_pdf(path) -> list:
    """Every :class:`Page` of the PDF at ``path``."""
    with pymupdf.open(str(path)) as doc:
        return [read_page(pg, k + 1) for k, pg in enumerate(doc)]


def check_pdf(path) -> list:
    """Every check on every page of the PDF at ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    list of Defect
        Empty for a clean report.
    """
    pages = read_pdf(path)
    out = []
    for k, p in enumerate(pages):
        out += check_page(p, pages[k + 1] if k + 1 < len(pages) else None, first=k == 0)
    return out
