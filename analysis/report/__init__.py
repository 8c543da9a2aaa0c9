"""The analysis report: every result of the toolkit with its evidence, typeset with Typst.

:func:`build_report` runs each stage (model, wind, scenarios, Theorem 1, tuning, loops), keeps
the numbers, turns them into a document of plain data with the chapter builders of
:mod:`analysis.report.chapters`, and typesets it with the package's template
(:mod:`analysis.report.typeset`). Text is generated from the results, never canned. The PDF is
written to a temporary name beside the target and renamed only when complete.
"""

from __future__ import annotations

import datetime as _dt
import subprocess
import time
from pathlib import Path

from analysis.certificates.summary import theorem_summary
from analysis.design.tuning import Limits, tune_summary
from analysis.linear.loops import loops_summary
from analysis.report.beyond import stage_swing
from analysis.report.blocks import typeset_text
from analysis.report.certificates import short_verdict, theorem_verdicts
from analysis.report.chapters import CHAPTERS, ERRATA, claim_rows
from analysis.report.stages import (
    apply_config,
    stage_loop_response,
    stage_model,
    stage_reproduction,
    stage_scenarios,
    stage_wind,
)
from analysis.report.typeset import TEMPLATE, TypesetError, check_space, typeset
from quadload import __version__
from quadload.io import check_output_file, remove_stale_temps
from quadload.params import Gains, PlantParams, WindParams
from quadload.scenarios import builtin_scenario
from quadload.schema import load_file

__all__ = ["build_report", "build_document", "CHAPTERS", "ERRATA", "SECTIONS", "TEMPLATE",
           "TypesetError", "FORMATS"]

FORMATS = ("pdf", "typ")
PAPER_REF = ("R. Wang, J. Shen, H. Qiu, B. Zhu, 'Adaptive control of quadrotor suspended load "
             "systems with variable payload and wind disturbances'")


def _git_commit() -> str:
    try:
        cwd = Path(__file__).parent
        r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, cwd=cwd, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True,
                               cwd=cwd, timeout=5).stdout.strip()
        return (r.stdout.strip() + (" (modified)" if dirty else "")) if r.returncode == 0 \
            else "none"
    except (OSError, subprocess.SubprocessError):
        return "none"


def build_document(r: dict, chapters=None) -> dict:
    """The whole document as data: metadata, title page and the chapters' blocks.

    Parameters
    ----------
    r : dict
        Stage results and run context (see :mod:`analysis.report.chapters`).
    chapters : list of callables or None
        Chapter builders (default :data:`CHAPTERS`).

    Returns
    -------
    dict
    """
    ctx = r["context"]
    quick = ctx["quick"]
    js1 = r["scenarios"][next(iter(r["scenarios"]))]["json"]
    verdicts = [c["holds"] for _, c, _, _ in claim_rows(r)] + [
        short_verdict(theorem_verdicts(r["theorem"])[k]) for k in ("printed", "corrected")
        if isinstance(r["theorem"].get("verdict"), dict) or k == "printed"]
    tally = ", ".join(f"{verdicts.count(v)} {v}" for v in dict.fromkeys(verdicts))
    banner = ("QUICK PREVIEW: shortened horizon and few seeds, not the full analysis"
              if quick else None)
    fields = [
        ["Paper", PAPER_REF],
        ["Toolkit", f"quadload {__version__}, git commit {ctx['commit']}"],
        ["Generated", ctx["generated"]],
        ["Seeds", f"base seed {ctx['seed']}, {ctx['runs']} wind seeds per windy scenario "
                  "(the windless Scenario 2 is deterministic and runs once)"],
        ["Horizon", ("15 s (quick preview)" if quick else "the paper's") +
         f", step {js1['dt_s']:g} s"],
        ["Thrust model", f"{js1['thrust_model']} (the paper's reading of Eq. (6): U drives "
                         "the translation); every verdict repeated with body thrust "
                         "|U| R(eta) e3"],
        ["Readings", "Eq. (6) read as printed (commanded force) and physically (body thrust); "
                     "errata of Section 2 applied; spectra two-sided in rad/s"],
        ["Verdicts", f"{len(verdicts)} claims: {tally}"],
    ]
    return {
        "meta": {"title": "quadload analysis report", "author": "quadload",
                 "subject": "Adaptive control of a quadrotor with a suspended payload in Dryden "
                            "wind: paper claims checked",
                 "keywords": ["quadrotor", "suspended payload", "Dryden", "backstepping",
                              "Lyapunov", "LMI"],
                 "footer": f"quadload {__version__}" + ("  QUICK PREVIEW" if quick else "")},
        "banner": banner,
        "title_page": {"title": "quadload analysis report",
                       "subtitle": "The paper's claims, model, wind, Theorem 1, gains and loops, "
                                   "re-derived and checked",
                       "banner": banner,
                       "fields": [[k, typeset_text(v)] for k, v in fields],
                       "note": "Every number in this document is computed by the toolkit in "
                               "this run; the same seed gives the same numbers. Tables and "
                               "figures are numbered; each caption says what to look at."},
        "chapters": [build(r) for build in (chapters or CHAPTERS)],
    }


def build_report(out="reports/quadload-report.pdf", *, quick: bool = False, seed: int = 1,
                 runs: int | None = None, config=None, log=print, fmt: str = "pdf",
                 chapters=None, _fail_at: str | None = None, _results: dict | None = None,
                 _template: Path | None = None):
    """Run every analysis and write the typeset PDF; returns its path and the stage results.

    Parameters
    ----------
    out : str or Path
        Output PDF (its folder is created); written atomically. Checked before any work
        (suffix .pdf, not a folder, writable); a temporary left by a killed run is removed.
    quick : bool
        Shortened horizon (15 s) and few seeds, marked on every page.
    seed : int
        Base wind seed.
    runs : int or None
        Wind seeds per scenario for the spread (default 20; quick 3).
    config : str or None
        TOML with [plant], [wind], [gains] overrides applied to every scenario, checked
        before any work by :func:`quadload.schema.load_file` (types, unknown keys) and the
        dataclasses' ranges (``ValueError`` naming the file and the field). The reproduction
        study runs the built-in readings and ignores it.
    log : callable
        Receives one progress line per stage.
    fmt : {"pdf", "typ"}
        "typ" also keeps the Typst source (report.typ, template.typ, report.json, figures/)
        in the folder ``<out stem>-typst`` beside the PDF, to edit and recompile.
    chapters : list of callables or None
        Chapter builders ``f(results) -> dict`` (default :data:`CHAPTERS`). To add a chapter,
        write a builder with the constructors of :mod:`analysis.report.blocks` and append it to
        :data:`CHAPTERS` (or pass the list here); the template needs no edit.

    Stages: model, wind, scenarios, reproduction (:func:`analysis.study.reproduce.reproduce`,
    reusing the scenario runs), theorem (:func:`analysis.certificates.summary.theorem_summary` with
    ``lmi=True``), tuning, loops, swing (the chapter "Beyond the paper",
    :func:`analysis.report.beyond.stage_swing`), write.

    Returns
    -------
    (Path, dict)
        The PDF's path and the stage results the document was made from (``_results`` takes
        such a dict back to re-render without recomputing).

    Example
    -------
    >>> build_report("r.pdf", quick=True)  # doctest: +SKIP
    """
    if fmt not in FORMATS:
        raise ValueError(f"format={fmt!r} is not valid; valid values: {list(FORMATS)}")
    out = check_output_file(out, ".pdf", "out")  # suffix, not a folder, writable: before work
    cfg = _checked_config(config)
    check_space(out)  # room for the PDF and the scratch, before any work
    remove_stale_temps(out, ".pdf")  # a temporary left by a killed run (the folder is made
    # when the PDF is written: a failed run leaves none behind)
    runs = runs or (3 if quick else 20)
    params = {name: cls.from_dict({**cls().to_dict(), **cfg.get(name, {})})
              for name, cls in (("plant", PlantParams), ("wind", WindParams), ("gains", Gains))}
    T0 = time.perf_counter()
    st = _Stages(log, _fail_at, _results)
    results = _compute(st, cfg, params, quick=quick, seed=seed, runs=runs)
    context = {"seed": seed, "runs": runs, "quick": quick, "commit": _git_commit(),
               "version": __version__,
               "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}

    def _write():
        # every stage's result under its name (a new stage is seen by every chapter), the
        # loop systems apart
        r = {**st.results, **results, "params": params,
             "context": {**context, "timings": dict(st.timings)}}
        doc = build_document(r, chapters)
        if _fail_at == "pages":
            raise RuntimeError("injected failure while writing pages")
        src = out.with_name(out.stem + "-typst") if fmt == "typ" else None
        typeset(doc, out, source_dir=src, template=_template, log=log)
        return out

    st("write", _write)
    log(f"  all stages done in {time.perf_counter() - T0:.1f} s")  # the caller names the file
    return out, st.results


def _checked_config(config) -> dict:
    """The report config's tables, checked before any work: types, tables and unknown keys
    (:func:`quadload.schema.load_file`), each table's ranges over the defaults, and the
    scenarios' own values with it applied (``ValueError`` naming the file and the field)."""
    if not config:
        return {}
    cfg = load_file(config, "report config")
    for name, cls in (("plant", PlantParams), ("wind", WindParams), ("gains", Gains)):
        if name in cfg:
            cls.from_dict({**cls().to_dict(), **cfg[name]}, source=str(config), path=f"{name}.")
    try:
        apply_config(builtin_scenario(3), cfg)
    except ValueError as exc:
        raise ValueError(f"{config}: {exc}") from None
    return cfg


class _Stages:
    """Runs the report's stages in order, one progress line before and after each, keeping
    every result (``results``: reused when given back) and its wall time (``timings``)."""

    NAMES = ("model", "wind", "scenarios", "reproduction", "theorem", "tuning", "loops",
             "swing", "write")

    def __init__(self, log, fail_at=None, results=None):
        self.log, self.fail_at = log, fail_at
        self.results = dict(results or {})
        self.timings = {}

    def __call__(self, name, fn):
        i, n = self.NAMES.index(name) + 1, len(self.NAMES)
        self.log(f"[{i}/{n}] {name} ...")
        t = time.perf_counter()
        if self.fail_at == name:
            raise RuntimeError(f"injected failure in stage {name}")
        if name in self.results:
            res = self.results[name]
        else:
            res = fn()
            if name != "write":  # the stage results, not the file, are what can be reused
                self.results[name] = res
        self.timings[name] = time.perf_counter() - t
        self.log(f"[{i}/{n}] {name} done in {self.timings[name]:.1f} s")
        return res


def _compute(st: _Stages, cfg: dict, params: dict, *, quick: bool, seed: int, runs: int) -> dict:
    """Every computing stage through ``st``: the results the chapters read, by name."""
    t_final = 15.0 if quick else None
    plant, wind, gains = params["plant"], params["wind"], params["gains"]
    log = st.log
    r = {"model": st("model", lambda: stage_model(plant)),
         "wind": st("wind", lambda: stage_wind(wind, quick))}
    scen = r["scenarios"] = st("scenarios", lambda: stage_scenarios(cfg, seed, runs, t_final,
                                                                     log))
    r["reproduction"] = st("reproduction", lambda: stage_reproduction(
        seed, runs, t_final, log, [scen[n]["run"] for n in sorted(scen)],
        tuning_seeds=2 if quick else None, tuning_readings=1 if quick else None))
    r["theorem"] = st("theorem", lambda: theorem_summary(gains=gains, scenario=3, seed=seed,
                                                         run=None, t_final=t_final, lmi=True))
    r["tuning"] = st("tuning", lambda: tune_summary(Limits(), t_final=t_final, seed=seed))

    def _loops():
        lp, (_, Pl, Kl) = loops_summary(gains=gains, plant=plant, return_systems=True)
        return {**lp, "responses": stage_loop_response(Pl, Kl)}, Pl, Kl

    r["loops"], Pl, Kl = st("loops", _loops)
    r["systems"] = (Pl, Kl)
    r["swing"] = st("swing", lambda: stage_swing(seed, quick))
    return r


SECTIONS = ("Summary of the paper's claims", "Parameters", "Model and errata", "Dryden wind",
            "Scenario 1", "Scenario 2", "Scenario 3", "Reproduction", "Theorem 1", "Gain tuning",
            "Loop analysis", "Beyond the paper: swing damping, plant levels, a slack cable",
            "Assumptions")
