"""Typeset a report document (the data of :mod:`analysis.report.blocks`) with Typst.

The source is three files and a folder: ``report.typ`` (two lines: import the template, render
the data), ``template.typ`` (the package's template), ``report.json`` (the document) and
``figures/*.svg``. They are built in a scratch folder in the system's temporary folder (removed
on every exit; one left by a killed run is removed by the next), compiled with the ``typst``
package, and the PDF is written atomically; a failed compile raises :class:`TypesetError` with
one line naming the source line, and leaves nothing behind.
"""

from __future__ import annotations

import glob
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from quadload.io import atomic_path  # noqa: E402

__all__ = ["TEMPLATE", "TypesetError", "typeset", "write_source", "figure_overflow",
           "check_space",
           "remove_stale_scratch", "SCRATCH_TAG"]

TEMPLATE = Path(__file__).with_name("template.typ")
MAIN = '#import "template.typ": render\n#render(json("report.json"))\n'


class TypesetError(RuntimeError):
    """Typst could not compile the document; the message is one line naming the source line."""


def _error_line(exc) -> str:
    diag = getattr(exc, "diagnostic", "") or ""
    msg = getattr(exc, "message", "") or str(exc)
    loc = re.search(r"\u250c\u2500\s*(\S+?):(\d+):(\d+)", diag)
    where = f"{Path(loc.group(1)).name} line {loc.group(2)}, column {loc.group(3)}" if loc \
        else "unknown location"
    return f"typesetting failed at {where}: {msg.splitlines()[0] if msg else 'error'}"


def figure_overflow(fig) -> dict:
    """How far [pt] the drawn artists (titles, labels, legends) reach beyond a figure's canvas
    on each side, after it was drawn; empty when everything is inside (a clipped title shows
    here). Sides reached by less than half a point are left out.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    dict
        ``{"left"|"right"|"bottom"|"top": pt}``.
    """
    r = fig.canvas.get_renderer()
    tb = fig.get_tightbbox(r)  # inches
    w, h = fig.get_size_inches()
    over = {"left": -tb.x0, "bottom": -tb.y0, "right": tb.x1 - w, "top": tb.y1 - h}
    return {k: round(72 * v, 1) for k, v in over.items() if 72 * v > 0.5}


def write_source(doc: dict, folder: Path, template: Path | None = None) -> Path:
    """Write report.typ, template.typ, report.json and figures/*.svg into ``folder``.

    Figure blocks carry a ``make`` callable; it is called here, the figure written as SVG, and
    the block given the file's relative path (and ``overflow_pt``, :func:`figure_overflow`,
    when a drawn element reaches beyond the canvas). Returns the path of report.typ.

    Parameters
    ----------
    doc : dict
        The document.
    folder : pathlib.Path
    template : pathlib.Path, optional
        The Typst template (default the package's).

    Returns
    -------
    pathlib.Path
        ``report.typ``.
    """
    folder = Path(folder)
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    k = 0
    chapters = []
    for ch in doc["chapters"]:
        blocks = []
        for b in ch["blocks"]:
            if b["kind"] == "figure":
                k += 1
                rel = f"figures/fig{k:02d}-{b['stem']}.svg"
                fig = b["make"]()
                fig.savefig(folder / rel, format="svg", metadata={"Date": None})
                over = figure_overflow(fig)
                plt.close(fig)
                b = {key: v for key, v in b.items() if key != "make"} | {"path": rel}
                if over:
                    b["overflow_pt"] = over
            blocks.append(b)
        chapters.append({**ch, "blocks": blocks})
    data = {**doc, "chapters": chapters}
    (folder / "report.json").write_text(json.dumps(data, indent=1, allow_nan=False))
    shutil.copyfile(template or TEMPLATE, folder / "template.typ")
    main = folder / "report.typ"
    main.write_text(MAIN)
    return main


def typeset(doc: dict, out, source_dir=None, template: Path | None = None,
            log=lambda m: None) -> dict:
    """Compile ``doc`` to the PDF ``out``; with ``source_dir`` keep the Typst source there.

    Parameters
    ----------
    doc : dict
        ``{"meta", "title_page", "banner", "chapters"}`` (see :mod:`analysis.report.chapters`).
    out : str or Path
        The PDF (written atomically).
    source_dir : str, Path or None
        Folder for report.typ, template.typ, report.json, figures/ (replaced as a whole).
    template : Path or None
        Another template (tests use a broken one).
    log : callable
        ``log(text)``, progress lines.

    Returns
    -------
    dict
        Seconds spent writing the figures and compiling: ``{"figures_s", "compile_s"}``.
    """
    import typst

    out = Path(out)
    remove_stale_scratch(out)
    tmp = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_TAG}{os.getpid()}-{out.stem}-"))
    try:
        t0 = time.perf_counter()
        main = write_source(doc, tmp, template)
        t1 = time.perf_counter()
        log(f"  figures written in {t1 - t0:.1f} s")
        try:
            pdf = typst.compile(str(main), root=str(tmp), format="pdf")
        except typst.TypstError as exc:
            raise TypesetError(_error_line(exc)) from None
        t2 = time.perf_counter()
        log(f"  typeset in {t2 - t1:.2f} s")
        with atomic_path(out, suffix=".pdf") as p:
            Path(p).write_bytes(pdf)
        if source_dir is not None:
            _replace_dir(tmp, Path(source_dir))
        return {"figures_s": t1 - t0, "compile_s": t2 - t1}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


#: Prefix of a report's scratch folder in the system's temporary folder, then the PID.
SCRATCH_TAG = "quadload-typst-"
#: Free space a report needs [bytes]: in the PDF's folder (the PDF and its temporary: a few
#: MiB) and in the temporary folder (the figures and the Typst source, about 2 MiB), each with
#: a margin of about 10x.
PDF_SPACE = 32 * 2**20
SCRATCH_SPACE = 32 * 2**20


def check_space(out) -> None:
    """``OSError`` (one line naming the folder, its free space and the need) unless the PDF's
    folder and the temporary folder have the room of :data:`PDF_SPACE` and
    :data:`SCRATCH_SPACE`; checked before any work.

    Parameters
    ----------
    out : str or Path
        The PDF to be written.
    """
    from quadload.checks import format_bytes

    out = Path(out)
    folder = out.parent if str(out.parent) else Path(".")
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    for where, need, what in ((folder, PDF_SPACE, "the PDF"),
                              (Path(tempfile.gettempdir()), SCRATCH_SPACE,
                               "the report's scratch (set TMPDIR to another folder)")):
        free = shutil.disk_usage(where).free
        if free < need:
            raise OSError(f"{where}: {format_bytes(free)} free, about {format_bytes(need)} "
                          f"needed for {what}")


def remove_stale_scratch(out) -> list:
    """Remove the scratch folders of killed report runs: those in the temporary folder whose
    process is gone, and the hidden ``.NAME-typst-*`` folders older versions made beside the
    PDF ``out``; the folders removed.

    Parameters
    ----------
    out : str or Path
        The PDF of this run.

    Returns
    -------
    list of Path
    """
    from quadload.io import _pid_alive

    out = Path(out)
    gone = []
    for d in Path(tempfile.gettempdir()).glob(f"{SCRATCH_TAG}*"):
        pid = d.name[len(SCRATCH_TAG):].split("-", 1)[0]
        if d.is_dir() and pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(d, ignore_errors=True)
            gone.append(d)
    folder = out.parent if str(out.parent) else Path(".")
    if folder.is_dir():
        for d in folder.glob(f".{glob.escape(out.stem)}-typst-*"):
            if d.is_dir():
                shutil.rmtree(d, ignore_errors=True)
                gone.append(d)
    return gone


def _replace_dir(src: Path, dst: Path):
    """Move ``src`` to ``dst``, replacing an existing folder only once the new one is there."""
    old = None
    if dst.exists():
        old = dst.with_name(f".{dst.name}-old-{time.time_ns()}")
        dst.rename(old)
    shutil.move(str(src), str(dst))
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
