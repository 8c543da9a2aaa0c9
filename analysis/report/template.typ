// The quadload report template.
//
// It renders the data in report.json: a title page, the contents, then chapters, each a list of
// generic blocks (paragraph, markup, heading, list, table, figure, equation). Nothing in here is
// specific to one chapter, so a new chapter is new data, not a template edit.
// Edit freely and recompile with `typst compile report.typ`.

#let accent = rgb("#1f4e79")
#let marks = (
  diverged: (fill: rgb("#b00020"), style: "italic"),
  bad: (fill: rgb("#b00020"), weight: "bold"),
  good: (fill: rgb("#1b5e20"), weight: "bold"),
  partly: (fill: rgb("#8a5a00"), weight: "bold"),
  weak: (fill: luma(90)),
)

// a string is shown literally; {text, mark} gets a style; {math} is typeset as inline math
#let cell-content(c) = {
  if type(c) == dictionary {
    if "math" in c { eval(c.math, mode: "math") } else if "markup" in c {
      eval(c.markup, mode: "markup")
    } else {
      let s = marks.at(c.at("mark", default: "none"), default: none)
      if s == none { c.text } else { text(..s, c.text) }
    }
  } else { c }
}
#let cell(c) = {
  if type(c) == dictionary and c.at("rowspan", default: 1) > 1 {
    table.cell(rowspan: c.rowspan, cell-content(c))
  } else { cell-content(c) }
}

#let render-table(b) = {
  let n = b.header.len()
  let units = b.at("units", default: none)
  let head = range(n).map(i => {
    let h = strong(cell-content(b.header.at(i)))
    let u = if units == none { "" } else { units.at(i) }
    if u == "" { h } else { [#h \ #text(size: 0.85em, [\[#eval(u, mode: "markup")\]])] }
  })
  let widths = b.at("widths", default: none)
  let cols = if widths == none { n } else { widths.map(w => eval(w)) }
  let al = b.at("align", default: none)
  let aligns = if al == none { (left,) + (right,) * (n - 1) } else {
    al.map(a => if a == "l" { left } else if a == "c" { center } else { right })
  }
  // a short table is kept on one page with its caption; a long one breaks across pages,
  // starting on a new page unless its caption and first rows (10em) fit on this one
  let brk = b.at("breakable", default: false)
  if brk {
    block(breakable: false, height: 10em, above: 1.2em, below: 0pt, [])
    v(-10em)
  }
  show figure: set block(breakable: brk)
  figure(
    kind: table,
    caption: figure.caption(position: top, b.caption),
    text(size: b.at("size", default: 8.5) * 1pt, hyphenate: false, {
      set par(justify: false)
      table(
        columns: cols,
        align: (x, y) => aligns.at(x) + horizon,
        stroke: none,
        inset: (x: 4pt, y: 3pt),
        fill: (x, y) => if y > 0 and calc.even(y) { luma(245) },
        table.hline(stroke: 0.8pt),
        table.header(..head),
        table.hline(stroke: 0.5pt),
        ..b.rows.map(r => r.map(cell)).flatten(),
        table.hline(stroke: 0.8pt),
      )
    }),
  )
}

#let render-equation(b) = block(breakable: false, width: 100%, {
  let tag = b.at("tag", default: none)
  if tag == none {
    math.equation(block: true, eval(b.math, mode: "math"))
  } else {
    math.equation(block: true, numbering: _ => "(" + tag + ")", eval(b.math, mode: "math"))
  }
  let why = b.at("reason", default: none)
  if why != none {
    pad(left: 1.5em, right: 1.5em, top: -0.3em,
      text(size: 0.9em, [#emph[Why:] #eval(why, mode: "markup")]))
  }
})

#let render-block(b) = {
  if b.kind == "paragraph" { par(b.text) }
  else if b.kind == "markup" { eval(b.text, mode: "markup") }
  else if b.kind == "heading" { heading(level: 2, b.text) }
  else if b.kind == "list" { list(..b.items.map(i => cell-content(i))) }
  else if b.kind == "definitions" {
    // symbol (math) and its meaning with unit
    grid(columns: (auto, 1fr), column-gutter: 1em, row-gutter: 0.6em,
      ..b.items.map(d => (eval(d.symbol, mode: "math"), eval(d.meaning, mode: "markup")))
        .flatten())
  }
  else if b.kind == "table" { render-table(b) }
  else if b.kind == "figure" {
    figure(image(b.path, width: eval(b.at("width", default: "100%"))), caption: b.caption)
  }
  else if b.kind == "equation" { render-equation(b) }
  else { panic("unknown block kind " + b.kind) }
}

#let title-page(t) = page(header: none, footer: none, {
  v(3cm)
  text(size: 24pt, weight: "bold", fill: accent, t.title)
  v(0.4cm)
  text(size: 13pt, t.subtitle)
  v(1.2cm)
  if t.at("banner", default: none) != none {
    block(fill: rgb("#fde8e8"), inset: 8pt, radius: 2pt, width: 100%,
      text(fill: rgb("#b00020"), weight: "bold", t.banner))
    v(0.6cm)
  }
  grid(columns: (auto, 1fr), column-gutter: 1.2em, row-gutter: 0.8em,
    ..t.fields.map(f => (strong(f.at(0)), f.at(1))).flatten())
  v(1fr)
  text(size: 9pt, fill: luma(80), t.note)
})

#let render(data) = {
  set document(title: data.meta.title, author: data.meta.author,
    keywords: data.meta.keywords, description: data.meta.subject)
  set text(font: "New Computer Modern", size: 10pt, lang: "en")
  set par(justify: true)
  set heading(numbering: "1.1")
  set math.equation(numbering: "(1)")
  show heading.where(level: 1): it => {
    pagebreak(weak: true)
    block(below: 1em, text(size: 16pt, fill: accent, it))
  }
  show figure: set block(above: 1.2em, below: 1.2em)
  show figure.caption: set text(size: 9pt)
  // an option's two hyphens stay two (the font's ligature would set an en dash)
  show "--": set text(ligatures: false)
  // a subscript the generated text marks (U+E000 ... U+E001 around it): m_Q as m with Q below
  show regex("\u{E000}[^\u{E001}]*\u{E001}"): it => sub(
    it.text.replace("\u{E000}", "").replace("\u{E001}", ""))
  set page(
    paper: "a4",
    margin: (x: 2.2cm, top: 2.6cm, bottom: 2.4cm),
    header: context {
      set text(size: 8pt, fill: luma(90))
      if data.at("banner", default: none) != none {
        align(center, text(fill: rgb("#b00020"), weight: "bold", data.banner))
      }
      // the chapter starting on this page, else the one running from an earlier page
      let chap = heading.where(level: 1, outlined: true)
      let on = query(chap).filter(h => h.location().page() == here().page())
      let before = query(selector(chap).before(here()))
      let h = if on.len() > 0 { on.first() } else if before.len() > 0 { before.last() }
      grid(columns: (1fr, 1fr), data.meta.title, align(right, if h != none { h.body }))
      v(-0.5em)
      line(length: 100%, stroke: 0.4pt + luma(150))
    },
    footer: context {
      set text(size: 8pt, fill: luma(90))
      align(center, data.meta.footer + "   page " + counter(page).display()
        + " of " + str(counter(page).final().first()))
    },
  )
  title-page(data.title_page)
  outline(title: "Contents", depth: 2)
  for ch in data.chapters {
    heading(level: 1, ch.title)
    for b in ch.blocks { render-block(b) }
  }
}
