"""The report's document model: plain data a Typst template renders generically.

A chapter is ``{"title": str, "blocks": [block, ...]}``; each block is a dict with a ``kind``
the template knows (paragraph, markup, heading, list, definitions, table, figure, equation).
Chapter builders use the small constructors below; nothing here knows any chapter.

Example
-------
>>> ch = chapter("Demo", paragraph("Text."),
...              table(["quantity", "value"], [["m_Q", fmt(1.8)]], "Masses.", units=["", "kg"]))
>>> ch["blocks"][1]["rows"]
[['m_Q', '1.8']]
"""

from __future__ import annotations

import math
import re

__all__ = ["chapter", "paragraph", "markup", "heading", "items", "definitions", "table",
           "figure", "equation", "cell", "m", "fmt", "verdict_cell", "diverged_cell",
           "BadCell", "unit_markup", "unit_cell", "BREAK_ROWS", "BREAK_CHARS",
           "typeset_text", "literal", "SUB", "END"]


class BadCell(ValueError):
    """A table cell that is empty or not a finite number's text."""


def fmt(v, n: int = 4) -> str:
    """A number as table text: ``n`` significant digits; None -> "n/a", inf -> "unbounded".

    Parameters
    ----------
    v : number or None
    n : int
        Significant digits.

    Returns
    -------
    str
    """
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    v = float(v)
    if math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return "unbounded" if v > 0 else "minus unbounded"
    return f"{v:.{n}g}"


def chapter(title: str, *blocks) -> dict:
    """A chapter: a level-1 heading (a PDF bookmark and a contents entry) and its blocks.

    Parameters
    ----------
    title : str
    *blocks : dict or None
        Its blocks (None ones are dropped).

    Returns
    -------
    dict
        The chapter.
    """
    return {"title": title, "blocks": [b for b in blocks if b is not None]}


_SUP = str.maketrans("0123456789-+/.()", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077"
                     "\u2078\u2079\u207b\u207a\u141f\u22c5\u207d\u207e")
_GREEK = {"alpha": "\u03b1", "beta": "\u03b2", "gamma": "\u03b3", "eta": "\u03b7",
          "xi": "\u03be", "rho": "\u03c1", "sigma": "\u03c3", "phi": "\u03c6",
          "theta": "\u03b8", "psi": "\u03c8", "tau": "\u03c4", "lambda": "\u03bb",
          "omega": "\u03c9", "Phi": "\u03a6", "Delta": "\u0394", "pi": "\u03c0",
          "delta": "\u03b4", "kappa": "\u03ba", "zeta": "\u03b6", "mu": "\u03bc",
          "epsilon": "\u03b5", "chi": "\u03c7", "nu": "\u03bd"}
_ACCENT = {"tilde": "\u0303", "dot": "\u0307", "hat": "\u0302", "ddot": "\u0308",
           "bar": "\u0304"}
#: the marks around a subscript in typeset text: the template sets what is between them as a
#: subscript (``m_Q`` -> m, SUB, "Q", END); a text extractor reads "mQ"
SUB, END = "\ue000", "\ue001"
_ACC = "(?:tilde|dot|hat|ddot|bar)"
_NAMES = "(?:" + "|".join(sorted(_GREEK, key=len, reverse=True)) + ")"


def _sub(s: str) -> str:
    """A subscript's Greek name (with its digits) as the letter: xi2 -> ξ2."""
    mt = re.fullmatch(rf"({_NAMES})(\d*)", s)
    return _GREEK[mt.group(1)] + mt.group(2) if mt else s


def _symbol(mt) -> str:
    """A word or a subscripted symbol with its Greek names as letters ("tau_phi" -> τ_φ,
    "theta" -> θ); an identifier whose head is a longer word ("rolloff_tau", "drag_xi": a
    field a user types) is left as written."""
    parts = mt.group(0).split("_")
    if len(parts) > 1 and len(parts[0]) > 1 and parts[0] not in _GREEK:
        return mt.group(0)
    return "_".join(_GREEK.get(p, p) for p in parts)


def _power_of_ten(mt) -> str:
    """``3.084e+08`` -> 3.084×10⁸, ``5e-05`` -> 5×10⁻⁵ (a number in Python's e-notation as a
    reader writes it)."""
    exp = ("-" if mt.group(2) == "-" else "") + mt.group(3)
    return f"{mt.group(1)}\u00d710{exp.translate(_SUP)}"


def typeset_text(text: str) -> str:
    """Plain-text maths as a reader reads it: exponents raised (``dt^(-1/2)`` -> dt⁻¹ᐟ²,
    ``m/s^3`` -> m/s³), Greek names as letters, ``d_tilde`` / ``d_dot`` / ``m_hat`` /
    ``U_bar`` accented (``d_xi_dot``: the dot on d), a one-letter symbol's subscript marked
    for the template to set (``m_Q``: :data:`SUB` ... :data:`END`), ``sqrt`` as √, ``<=`` /
    ``>=`` as ≤ / ≥, ``0.8 x`` as 0.8 ×, ``3.1e+08`` as 3.1×10⁸.

    Parameters
    ----------
    text : object
        The text (converted with ``str``).

    Returns
    -------
    str
        The text with its maths typeset as Unicode.

    Example
    -------
    >>> typeset_text("|d| <= E grows like dt^-1/2; sigma^2 in m^2/s^2")
    '|d| ≤ E grows like dt⁻¹ᐟ²; σ² in m²/s²'
    >>> typeset_text("bound 3.084e+08, error 5.04e-05 kg")
    'bound 3.084×10⁸, error 5.04×10⁻⁵ kg'
    >>> typeset_text("d_tilde") == "d" + chr(0x303)
    True
    >>> typeset_text("m_Q + m_L") == f"m{SUB}Q{END} + m{SUB}L{END}"
    True
    """
    t = str(text)
    # a derivative of a subscripted symbol: d_xi_dot -> d with the dot, subscript xi
    t = re.sub(rf"(?<![\w.])([A-Za-z]|{_NAMES})_(?!{_ACC}_)([A-Za-z]+\d*)_({_ACC})\b",
               lambda mt: f"{_GREEK.get(mt.group(1), mt.group(1))}{_ACCENT[mt.group(3)]}_"
                          f"{mt.group(2)}", t)
    t = re.sub(rf"\b([A-Za-z]+)((?:_{_ACC})+)(?=\b|_)",
               lambda mt: _GREEK.get(mt.group(1), mt.group(1)) + "".join(
                   _ACCENT[a] for a in mt.group(2).split("_")[1:]), t)
    t = re.sub(r"(?<![\w.])[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*(?![\w])", _symbol, t)
    t = re.sub(r"\^\((-?[\d/.]+)\)|\^(-?\d+(?:/\d+)?)",
               lambda mt: (mt.group(1) or mt.group(2)).translate(_SUP), t)
    # a one-letter (or Greek, accented) symbol's subscript set as a subscript: m_Q, e_x, d_w
    t = re.sub(rf"(?<![\w.])([A-Za-z\u0370-\u03ff][\u0300-\u036f]*|[A-Za-z]\d(?=_[a-z]{{3}}\b))_"
               rf"({_NAMES}\d*|[A-Za-z0-9\u0370-\u03ff]{{1,5}})(?![\w\u0300-\u036f])",
               lambda mt: f"{mt.group(1)}{SUB}{_sub(mt.group(2))}{END}", t)
    t = re.sub(r"\be\^\(([^()]*)\)", r"exp(\1)", t)
    # a Greek gain with its index: gamma1 -> γ with 1 below (a typed field stays literal)
    t = re.sub(rf"(?<![\w.])({_NAMES})(\d)(?!\w)", lambda mt: f"{_GREEK[mt.group(1)]}{SUB}"
               f"{mt.group(2)}{END}", t)
    t = re.sub(r"(?<=\d) x (?=[\d(]|the\b)", " \u00d7 ", t)  # a product: 0.8 x, 9 x 9
    t = re.sub(r"(?<=\d)x(?![\w\d])", "\u00d7", t)  # a factor: 2x, 6.6x
    t = t.replace(" <- ", " \u2190 ").replace(" -> ", " \u2192 ")
    t = re.sub(r"(?<![\w.])(\d+(?:\.\d+)?)e([+-]?)0*(\d+)(?![\w.])", _power_of_ten, t)
    return t.replace("sqrt(", "\u221a(").replace("<=", "\u2264").replace(">=", "\u2265")


def paragraph(text: str) -> dict:
    """Literal text (no markup is interpreted: safe for generated evidence strings), its
    plain-text maths typeset (:func:`typeset_text`).

    Parameters
    ----------
    text : str

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "paragraph", "text": typeset_text(text)}


def markup(text: str) -> dict:
    """Typst markup (inline ``$math$``, ``_emphasis_``); for hand-written text only.

    Parameters
    ----------
    text : str
        Typst markup.

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "markup", "text": text}


def heading(text: str) -> dict:
    """A section heading inside a chapter (level 2, in the outline).

    Parameters
    ----------
    text : str

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "heading", "text": text}


def items(entries) -> dict:
    """A bulleted list of literal strings (their plain-text maths typeset) or cells.

    Parameters
    ----------
    entries : sequence of str or dict

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "list", "items": [e if isinstance(e, dict) else typeset_text(e)
                                      for e in entries]}


def definitions(pairs) -> dict:
    """Symbol definitions: ``[(Typst math symbol, meaning with unit as Typst markup), ...]``.

    Parameters
    ----------
    pairs : sequence of (str, str)

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "definitions", "items": [{"symbol": s, "meaning": t} for s, t in pairs]}


def cell(text, mark: str | None = None, rowspan: int = 1):
    """A table cell; ``mark`` in {"diverged", "bad", "good", "partly", "weak"} styles it;
    ``rowspan`` > 1 spans that many rows (the rows below then omit this column).

    Parameters
    ----------
    text : object
        The cell's text.
    mark : str, optional
        Its style.
    rowspan : int
        Rows it spans.

    Returns
    -------
    str or dict
        The plain text, or the styled cell.
    """
    if mark is None and rowspan == 1:
        return str(text)
    c = {"text": str(text)}
    if mark is not None:
        c["mark"] = mark
    if rowspan > 1:
        c["rowspan"] = int(rowspan)
    return c


def literal(text: str) -> dict:
    """A table cell shown exactly as written (a field name a user types: ``drag_xi``), its
    plain-text maths not typeset.

    Parameters
    ----------
    text : object
        The cell's text (converted with ``str``).

    Returns
    -------
    dict
        The cell: ``{"text": str, "literal": True}``.
    """
    return {"text": str(text), "literal": True}


def unit_cell(u: str):
    """A table cell holding a unit, typeset (exponents raised, :func:`unit_markup`); "-" and ""
    stay as they are.

    Parameters
    ----------
    u : str
        The unit as plain text ("m/s^3", "1/s", "-", "").

    Returns
    -------
    str or dict
        ``u`` itself when it is "", "-" or needs no markup; else ``{"markup": str}``.
    """
    mk = unit_markup(u)
    return u if mk in ("", "\\-") or mk == u else {"markup": mk}


def m(math_src: str) -> dict:
    """A table cell (or header) typeset as inline Typst math.

    Parameters
    ----------
    math_src : str
        Typst math.

    Returns
    -------
    dict
        The cell.
    """
    return {"math": math_src}


def diverged_cell(t_end: float, reason: str = "") -> dict:
    """The cell of a diverged run: never a number.

    Parameters
    ----------
    t_end : float
        The divergence time [s].
    reason : str
        Why.

    Returns
    -------
    dict
        The cell.
    """
    return cell(f"diverged at {t_end:.2f} s" + (f" ({reason})" if reason else ""), "diverged")


VERDICT_MARK = {"holds": "good", "partly": "partly", "does not hold": "bad",
                "not applicable": "weak", "undecided": "weak"}


def verdict_cell(v: str) -> dict:
    """A verdict ("holds", "partly", "does not hold", "not applicable", "undecided") in upper
    case, coloured.

    Parameters
    ----------
    v : str
        The verdict.

    Returns
    -------
    dict
        The cell.
    """
    return cell(v.upper(), VERDICT_MARK.get(v, "weak"))


def _check_cell(c, where):
    text = c.get("text", c.get("math", c.get("markup", ""))) if isinstance(c, dict) else c
    if not isinstance(text, str) or not text.strip() or text.strip().lower() in (
            "-inf", "inf", "nan"):
        raise BadCell(f"{where}: cell {c!r} is empty or not a finite number")
    return c


def table(header, rows, caption: str, units=None, widths=None, align=None,
          size: float | None = None) -> dict:
    """A numbered table: header, rows of cells, a caption saying what to look at.

    Parameters
    ----------
    header : list of str or cell
    rows : list of list
        Cells: str, :func:`cell` or :func:`m`; none may be empty, "inf" or "nan" (use
        :func:`fmt`, which writes "n/a" / "unbounded").
    caption : str
    units : list of str or None
        One per column ("" for none); printed under the header as [unit].
    widths : list of str or None
        Typst column widths ("auto", "1fr", "3cm").
    align : str or None
        One letter per column: l, c, r (default: first left, others right).
    size : float or None
        Font size [pt] (default 8.5).

    Returns
    -------
    dict
    """
    n = len(header)
    rows = [[typeset_text(c) if isinstance(c, str) else
             ({**c, "text": typeset_text(c["text"])} if isinstance(c, dict) and "text" in c
              and not c.get("literal") else c) for c in r] for r in rows]
    header = [typeset_text(h) if isinstance(h, str) else h for h in header]
    for k, h in enumerate(header):  # a "Unit" column's units typeset (exponents raised)
        if h == "Unit":
            for r in rows:
                if k < len(r) and isinstance(r[k], str) and len(r) == n:
                    r[k] = unit_cell(r[k])
    spans = [0] * n  # rows still covered by a rowspan, per column
    for i, r in enumerate(rows):
        free = [k for k in range(n) if spans[k] == 0]
        if len(r) != len(free):
            raise ValueError(f"table {caption[:40]!r}: row {i} has {len(r)} cells, "
                             f"{len(free)} free columns")
        spans = [max(s - 1, 0) for s in spans]
        for k, c in zip(free, r):
            _check_cell(c, f"table {caption[:40]!r} row {i}")
            if isinstance(c, dict) and c.get("rowspan", 1) > 1:
                spans[k] = c["rowspan"] - 1
    if units is not None and len(units) != n:
        raise ValueError(f"table {caption[:40]!r}: {len(units)} units for {n} columns")
    b = {"kind": "table", "header": list(header), "rows": rows, "caption": typeset_text(caption),
         "breakable": len(rows) > BREAK_ROWS or
         sum(len(str(c)) for r in rows for c in r) > BREAK_CHARS}
    if units is not None:
        b["units"] = [unit_markup(u) for u in units]
    if widths is not None:
        b["widths"] = list(widths)
    if align is not None:
        if len(align) != n:
            raise ValueError(f"table {caption[:40]!r}: align {align!r} for {n} columns")
        b["align"] = list(align)
    if size is not None:
        b["size"] = size
    return b


#: a table of more rows than this may break across pages (its caption stays with its first
#: rows); a shorter one is kept on one page
BREAK_ROWS = 14
#: nor one of more characters than this (about half a page of table text)
BREAK_CHARS = 1500

#: unit words written as Typst markup: exponents raised, "1/s" as s^-1
_UNIT_WORDS = {"1/s": "s^-1", "per s": "s^-1", "-": "-"}


def unit_markup(u: str) -> str:
    """A unit as Typst markup with raised exponents: "m/s^3" -> ``m/s#super[3]``, "1/s" ->
    ``s#super[-1]``, "m^2/s^4"; "" stays empty (no unit row).

    Parameters
    ----------
    u : str
        The unit as plain text; surrounding whitespace is ignored.

    Returns
    -------
    str
        Typst markup: "" for no unit, ``\\-`` for "-" (dimensionless), else the unit with
        markup characters escaped and exponents as ``#super[...]`` (minus as U+2212).

    Example
    -------
    >>> unit_markup("rad/s^3")
    'rad/s#super[3]'
    >>> unit_markup("1/s")
    's#super[−1]'
    """
    u = _UNIT_WORDS.get(u.strip(), u.strip())
    if not u:
        return ""
    if u == "-":  # dimensionless; escaped, or markup reads a list item
        return "\\-"
    esc = "".join("\\" + ch if ch in "\\#$*_`<>@[]~=+" else ch for ch in u)
    return re.sub(r"\^(?:\((-?[\d/.]+)\)|(-?[\d.]+))",
                  lambda mt: "#super[" + (mt.group(1) or mt.group(2)).replace("-", "\u2212") + "]",
                  esc)


def figure(make, caption: str, stem: str, width: str = "100%") -> dict:
    """A numbered figure; ``make()`` returns a matplotlib Figure, written as SVG at render.

    Parameters
    ----------
    make : callable
        ``make() -> matplotlib.figure.Figure``.
    caption : str
    stem : str
        The SVG file's stem.
    width : str
        Typst width.

    Returns
    -------
    dict
        The block.
    """
    return {"kind": "figure", "make": make, "stem": stem, "caption": typeset_text(caption),
            "width": width}


def equation(math_src: str, reason: str | None = None, tag: str | None = None) -> dict:
    """A display equation in Typst math, the reason it is as written (Typst markup, inline
    ``$math$``) and its tag in the paper (shown as "(tag)").

    Parameters
    ----------
    math_src : str
        Typst math.
    reason : str, optional
        Why it is as written.
    tag : str, optional
        Its tag in the paper.

    Returns
    -------
    dict
        The block.
    """
    b = {"kind": "equation", "math": math_src}
    if reason:
        b["reason"] = reason
    if tag:
        b["tag"] = tag
    return b
