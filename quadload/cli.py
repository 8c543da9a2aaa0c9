"""The ``quadload`` command: the composition root of the toolkit.

Sub-commands import what they need when they run, so ``import quadload`` and ``quadload --help``
stay light. Every sub-command takes ``--json`` for machine-readable output on stdout; progress
goes to stderr. Bad input exits with status 2 and one line naming the parameter.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

__all__ = ["main"]


class Progress:
    """A progress bar on a terminal, progress lines otherwise (on stderr).

    :meth:`resume` sets the baseline (work already done, e.g. by a resumed study), so the ETA
    is ``(total - done) / rate`` with the rate measured over this session's work only; 100 % is
    shown once.
    """

    def __init__(self, label: str, enabled: bool = True):
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last = -1.0
        self.base = None  # (done, time) at the first call
        self.finished = False

    def resume(self, done, total) -> None:
        """Set the baseline: ``done`` of ``total`` were done before this session (a resumed
        study), so the ETA counts only this session's rate."""
        if self.enabled and 0 < done < total:
            print(f"{self.label}: resuming at {100 * done / total:.0f}% ({done}/{total} done "
                  "before)", file=sys.stderr)
        self.base = (done, time.perf_counter())

    def eta(self, done, total) -> float:
        """Seconds left at ``done`` of ``total``: NaN until some work of this session is done."""
        now = time.perf_counter()
        if self.base is None:
            return float("nan")
        d0, t0 = self.base
        rate = (done - d0) / (now - t0) if now > t0 and done > d0 else 0.0
        return (total - done) / rate if rate > 0 else float("nan")

    def __call__(self, done, total):
        if not self.enabled or self.finished:
            return
        if self.base is None:
            self.base = (0, self.t0)
        frac = done / total if total else 1.0
        el = time.perf_counter() - self.t0
        eta = 0.0 if done >= total else self.eta(done, total)
        eta_s = "   ?" if not math.isfinite(eta) else f"{eta:5.1f}s"
        if done >= total:
            self.finished = True
        if self.tty:
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  ETA {eta_s}")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif frac - self.last >= 0.25 or done >= total:
            self.last = frac
            eta_t = "?" if not math.isfinite(eta) else f"{eta:.1f} s"
            print(f"{self.label}: {100 * frac:.0f}% ({el:.1f} s, ETA {eta_t})", file=sys.stderr)


def _json_default(o):
    import numpy as np

    from quadload.records import Record

    if isinstance(o, Record):
        return o.to_json()

    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def _clean(o):
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def emit_json(obj) -> None:
    text = json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=2)
    print(text)


# --------------------------------------------------------------------------- scenario
def cmd_scenario(args) -> int:
    from analysis.study.claims import scenario_json
    from quadload.scenarios import builtin_scenario, load_scenario, run_scenario

    if args.number is None and not args.config:
        raise ValueError("scenario: give a scenario number (1, 2 or 3) or --config FILE")
    if args.out:
        from quadload.io import check_output_dir

        check_output_dir(args.out, "--out")
    sc = load_scenario(args.config) if args.config else builtin_scenario(args.number)
    if args.config and args.number is not None and sc.number != args.number:
        raise ValueError(f"scenario {args.number} conflicts with --config {args.config}, which "
                         f"defines scenario {sc.number}; give the number of the file or none")
    if args.seed is not None:
        sc = sc.with_overrides(seed=args.seed)
    if getattr(args, "log_every", None) is not None:
        sc = sc.with_overrides(log_every=args.log_every)
    if getattr(args, "window", None) is not None:
        sc = sc.with_overrides(window=tuple(args.window))
    _check_horizon(sc.window, sc.t_final if args.t_final is None else args.t_final,
                   "--window" if getattr(args, "window", None) else "scenario.window")
    if args.out:  # room for the traces and figures, before the work
        from quadload.checks import check_scenario, simulation_bytes
        from quadload.io import check_free_space

        check_scenario(sc, t_final=args.t_final, runs=args.runs)
        tf = sc.t_final if args.t_final is None else args.t_final
        logs = simulation_bytes(len(sc.controllers) * args.runs, int(round(tf / sc.dt)),
                                sc.log_every) / 2  # one copy of the logged series
        check_free_space(args.out, 3 * logs + 4 * 2**20, "the traces (npz, csv) and figures")
    run = run_scenario(sc, runs=args.runs, t_final=args.t_final,
                       thrust_model=args.thrust_model,
                       progress=Progress(f"scenario {sc.number}", not args.quiet))
    out = scenario_json(run)
    if args.out:
        from analysis.report.figures import write_scenario_outputs
        from quadload.io import made_dirs

        with made_dirs(args.out):  # a failed write leaves no empty folder behind
            out["files"] = write_scenario_outputs(run, Path(args.out))
    if args.json:
        emit_json(out)
    else:
        _print_scenario(out)
    _note_diverged(run)
    return 0


def _note_diverged(run) -> None:
    """One stderr line per controller with diverged runs: the scenario ran (exit 0), but say so."""
    from quadload.scenarios import describe_run

    for name in run.names:
        bad = [i for i in run.runs_of(name) if run.summary(i)["status"] != "finished"]
        if bad:
            print(f"note: {name} diverged in {len(bad)}/{len(run.seeds)} run(s); first: "
                  f"{describe_run(run.summary(bad[0]))}", file=sys.stderr)


def _plant_words(out) -> str:
    """The plant a scenario ran on, as the run header says it: the thrust model on the paper
    level (the only level it applies to), the level otherwise; the cable model when not rigid."""
    level = out.get("plant_level", "paper")
    words = (f"thrust model {out['thrust_model']}" if level == "paper" else
             f"plant level {level} (thrust along body z)")
    cable = out.get("cable_model", "rigid")
    return words + (f", cable {cable}" if cable != "rigid" else "")


def _print_scenario(out) -> None:
    print(f"Scenario {out['scenario']}: {out['name']}  (seed {out['seed']}, runs {out['runs']}, "
          f"window {out['window_s'][0]:g}-{out['window_s'][1]:g} s, {_plant_words(out)})")
    if out.get("definition", {}).get("kind", "paper") != "paper":
        print(f"  {out['definition']['text']}")
    print(f"{'controller':<22}{'status':<10}{'x [m]':>9}{'y [m]':>9}{'z [m]':>9}{'psi [rad]':>11}"
          f"{'alpha':>8}{'beta':>8}")
    from quadload.scenarios import describe_run

    for name, c in out["controllers"].items():
        if c["status"] != "finished":  # a diverged run is a result, never a row of numbers
            print(f"{name:<22}{describe_run(c)}")
            continue
        e = c["max_abs_error"]
        s = c["max_swing_rad"]
        print(f"{name:<22}{c['status']:<10}{e['x']:9.4f}{e['y']:9.4f}{e['z']:9.4f}{e['psi']:11.4f}"
              f"{s['alpha']:8.3f}{s['beta']:8.3f}")
        if c.get("diverged_runs"):
            print(f"{'':<22}(first seed; {c['diverged_runs']}/{c['runs']} seeds diverged)")
    paper = out["paper"].get("table4_max_abs_error")
    if paper:
        own = out.get("definition", {}).get("kind", "paper") != "paper"
        print("paper Table 4" + (" (the paper's setup, not this one):" if own else ":"))
        for name, e in paper.items():
            print(f"{name:<22}{'':<10}{e['x']:9.4f}{e['y']:9.4f}{e['z']:9.4f}{e['psi']:11.4f}")
    print("claims:" + ("" if out["claims"] else " none (the paper makes none about this "
                                                 "scenario)"))
    for c in out["claims"]:
        print(f"  [{c['holds']}] {c['claim']}\n      {c['evidence']}")
    if "files" in out:
        print(f"wrote {len(out['files'])} files")


# --------------------------------------------------------------------------- reproduce
def _skip_list(text: str) -> tuple:
    from analysis.study.reproduce import STEPS

    out = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in out if k not in STEPS]
    if bad:
        raise argparse.ArgumentTypeError(f"skip={text!r} is not valid; valid values: a comma "
                                         f"list of {list(STEPS)}")
    return out


def cmd_reproduce(args) -> int:
    from analysis.report.study_text import text_lines
    from analysis.study.reproduce import reproduce
    from quadload.io import atomic_path, check_output_dir, made_dirs
    from quadload.readings import load_readings

    load_readings(args.readings)  # every reading checked before any run (exit 2 on error)
    if args.out:
        check_output_dir(args.out, "--out")  # created when the results are written
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    out = reproduce(args.readings, runs=args.runs, seed=args.seed, t_final=args.t_final, log=log,
                    skip=args.skip)
    text = "\n".join(text_lines(out))
    if args.out:
        d = Path(args.out)
        js = json.dumps(_clean(json.loads(json.dumps(out, default=_json_default))), indent=2)
        with made_dirs(d):
            for name, content in (("reproduce.json", js), ("reproduce.txt", text)):
                with atomic_path(d / name) as tmp:
                    Path(tmp).write_text(content + "\n")
        out = out.replace(files=[str(d / "reproduce.json"), str(d / "reproduce.txt")])
    if args.json:
        emit_json(out)
    else:
        print(text)
    return 0


# --------------------------------------------------------------------------- wind
def cmd_wind(args) -> int:
    from analysis.linear.spectra import wind_summary
    from quadload.params import WindParams

    if args.plot:
        from quadload.io import check_output_file

        check_output_file(args.plot, ".png", "--plot")
    if args.dt is not None and args.samples is None and not args.plot:
        raise ValueError(f"--dt={args.dt!r} is the step of the generated samples; it needs "
                         "--samples N (or --plot)")
    wp = WindParams(w20=args.w20, altitude=args.altitude, airspeed=args.airspeed,
                    form=args.form, scales=args.scales, span=args.span)
    _check_wind_sampling(wp, args.samples, args.dt)
    # the record plus what this command adds (the plot file, the altitude the model used)
    out = dict(wind_summary(wp, omega=args.omega, samples=args.samples, dt=args.dt,
                            seed=args.seed))
    if args.plot:
        from analysis.report.plots import plot_wind

        plot_wind(wp, args.plot, samples=args.samples or 2**16, dt=args.dt or 1e-2,
                  seed=args.seed)
        out["plot"] = args.plot
    from quadload.wind import altitude_used

    out["altitude_used_m"] = altitude_used(wp.altitude, wp.low_altitude)
    if args.json:
        emit_json(out)
    else:

        h_used = altitude_used(wp.altitude, wp.low_altitude)
        used = "" if h_used == wp.altitude else f" (evaluated at {h_used:g} m: clamped to 10 ft)"
        print(f"Dryden wind at h = {args.altitude} m{used}, w20 = {args.w20} m/s, V = "
              f"{out['airspeed_m_s']} m/s, scales {args.scales}, form {args.form} "
              f"(PSD {out['psd_convention']}, rad/s)")
        print(f"{'comp':<6}{'sigma':>12}{'L [m]':>10}{'max dB err':>12}{'var ratio':>11}"
              f"{'sample std':>12}")
        for k in ("u", "v", "w", "p", "q", "r"):
            sg = out["sigma"].get(k, out["sigma_rates"].get(k))
            L = out["scale"].get(k, float("nan"))
            fm = out["filter_mismatch"].get(k, {})
            sd = out.get("samples", {}).get("std", {}).get(k, float("nan"))
            print(f"{k:<6}{sg:12.5g}{L:10.4g}{fm.get('max_db', float('nan')):12.4f}"
                  f"{fm.get('variance_ratio', float('nan')):11.4f}{sd:12.5g}")
    return 0


# --------------------------------------------------------------------------- other commands
def cmd_loops(args) -> int:
    from analysis.linear.loops import loops_summary
    from quadload.controllers import REGISTRY, resolve

    if args.plot:  # the figures' folder, before any work
        from quadload.io import check_output_dir

        check_output_dir(args.plot, "--plot")
    gains = _load_gains(args.gains)
    spec = args.controller
    if isinstance(REGISTRY.get(spec), dict):  # a built-in: its name, with --gains
        controller = spec
    else:  # a registered user controller or module:object (cwd searched first), checked once
        from analysis.linear.loops import hover_reference
        from quadload.params import PlantParams

        controller = resolve(spec, base_dir=Path.cwd())
        controller.check(PlantParams(), hover_reference())  # bad law: one line, exit 2
    from quadload.params import Gains, PlantParams

    plant = PlantParams(level=args.level)
    rec, systems = loops_summary(gains=gains, at=args.at, thrust_model=args.thrust_model,
                                 controller=controller, plant=plant, return_systems=True)
    out = dict(rec)  # the record plus the figures this command writes
    if args.plot and args.at == "hover":
        from analysis.report.loopplots import write_loop_plots

        out["plots"] = write_loop_plots(systems, gains or Gains(), plant, args.thrust_model,
                                        rec["wind_to_error"]["omega_rad_s"], args.plot)
    if args.json:
        emit_json(out)
    else:
        from analysis.report.terminal import print_loops as print_summary

        print_summary(out)
    return 0


def cmd_theorem(args) -> int:
    from analysis.certificates.summary import theorem_summary

    gains = _load_gains(args.gains) if args.gains is not None else None
    if args.config is not None:
        from quadload.scenarios import load_scenario

        scenario = load_scenario(args.config)  # validated before any run starts
    else:
        scenario = args.scenario
    if args.controller is not None:
        scenario = _theorem_scenario(scenario, args.controller)  # checked before any run
    if args.strict:
        # the conditions depend on the gains and the payloads only: refuse before any run
        from analysis.certificates.summary import scenario_of
        from analysis.certificates.theorem1 import conditions

        sc, _ = scenario_of(scenario)
        name = "designed" if "designed" in sc.controllers else list(sc.controllers)[0]
        g = gains or sc.controllers[name].gains
        bad = [c for c in conditions(g, sc.plant, min(sc.mass_schedule.masses))
               if not c["holds"]]
        if bad:
            c = bad[0]
            print(f"quadload theorem: Theorem 1 condition {c['name']} fails: value "
                  f"{c['value']:.6g}, threshold {c['threshold']:.6g}"
                  + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""), file=sys.stderr)
            return 1
    out = theorem_summary(gains=gains, scenario=scenario, t_final=args.t_final, lmi=True,
                          controller=args.controller)
    if args.json:
        emit_json(out)
    else:
        from analysis.report.terminal import print_theorem as print_summary

        print_summary(out)
    return 1 if (args.strict and not out["satisfied"]) else 0


def _theorem_scenario(scenario, name: str):
    """The scenario of ``quadload theorem`` with controller ``name`` (a built-in of the paper's
    structure: gains, observers and mass law) added when it does not fly there."""
    from analysis.certificates.summary import scenario_of
    from quadload.controllers import make_controller

    sc, _ = scenario_of(scenario)
    if name in sc.controllers:
        return sc
    ctrl = make_controller(name)
    if not hasattr(ctrl, "ubar_form"):
        raise ValueError(f"controller={name!r} has no Theorem 1 structure (gains, observers, "
                         "mass law); valid: the paper's law and its variants (designed, ado, "
                         "adoa, smc, swing_damping, ...)")
    return sc.with_overrides(controllers={**sc.controllers, name: ctrl})


def cmd_tune(args) -> int:
    if args.objective == "swing":
        return _tune_swing(args)
    if args.out:
        raise ValueError(f"out={args.out!r}: --out writes swing gains; it needs --objective swing")
    from analysis.design.tuning import load_limits, tune_summary

    limits = load_limits(args.limits)
    out = tune_summary(limits, t_final=args.t_final)
    if args.json:
        emit_json(out)
    else:
        from analysis.report.terminal import print_tuning as print_summary

        print_summary(out)
    return 0 if out["status"] in ("optimal", "optimal_inaccurate") else 1


def _tune_swing(args) -> int:
    """``tune --objective swing``: swing-feedback gains over the payload/cable polytope."""
    from analysis.design.swing import gains_toml, load_swing_limits
    from analysis.design.swing_box import tune_swing_box
    from analysis.report.terminal import print_swing as print_summary
    from quadload.io import atomic_path, check_not_an_input, check_output_file

    lim = load_swing_limits(args.limits)
    design = bool(args.out) and str(args.out).endswith(".json")
    if args.out:
        check_output_file(args.out, ".json" if design else ".toml", "out")
        check_not_an_input(args.out, {"--limits": args.limits}, "--out")
    # the design record plus the file this command wrote
    out = dict(tune_swing_box(lim))  # an infeasible or uncertified spec raises (exit 2)
    if design:  # the stored design of the report chapter (analysis/report/swing.py)
        from analysis.design.swing_study import write_design

        write_design(args.out, tune=out)
        out["design_file"] = str(args.out)
    elif args.out:
        with atomic_path(args.out) as tmp:
            Path(tmp).write_text(gains_toml(out))
        out["gains_file"] = str(args.out)
    if args.json:
        emit_json(out)
    else:
        print_summary(out)
        if args.out:
            print(f"  {'design' if design else 'gains'} written to {args.out}")
    return 0


def cmd_montecarlo(args) -> int:
    from analysis.study.montecarlo import montecarlo_cli

    out = montecarlo_cli(args, Progress("montecarlo", not args.quiet))
    if args.json:
        emit_json(out)
    else:
        from analysis.report.terminal import print_montecarlo as print_summary

        print_summary(out)
    if out.get("failures"):  # the study ran (exit 0); its diverged runs are results: say so
        print(f"note: {out['failures']}/{out['completed']} run(s) diverged; the worst is run "
              f"{out['worst']['index']}", file=sys.stderr)
    return 0


def cmd_report(args) -> int:
    import re

    from analysis.report import build_report
    from quadload.io import check_output_file

    check_output_file(args.out, ".pdf", "--out")
    from quadload.io import check_not_an_input

    check_not_an_input(args.out, {"--config": args.config}, "--out")
    if args.runs is not None:  # a seed count the memory cannot hold is refused before work
        from quadload.checks import check_scenario
        from quadload.scenarios import builtin_scenario

        for n in (1, 2, 3):
            check_scenario(builtin_scenario(n), t_final=15.0 if args.quick else None,
                           runs=args.runs)
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()
    timings = {}

    def log(msg):
        m = re.match(r"\[(\d+)/(\d+)\] (\w+) (.*)", msg)
        if m:
            t = re.match(r"done in ([0-9.]+) s", m.group(4))
            if t:
                timings[m.group(3)] = float(t.group(1))
        if args.quiet:
            return
        if tty and m:  # a bar on a terminal: stages done out of all, with the elapsed time
            i, n = int(m.group(1)), int(m.group(2))
            done = i if m.group(4).startswith("done") else i - 1
            bar = "#" * int(30 * done / n)
            sys.stderr.write(f"\rreport [{bar:<30}] {done}/{n} {m.group(3):<10} "
                             f"{time.perf_counter() - t0:6.1f} s")
            if done == n:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif not tty:
            print(msg, file=sys.stderr)

    from analysis.report import TypesetError

    try:
        path, results = build_report(out=args.out, quick=args.quick, seed=args.seed,
                                     runs=args.runs, config=args.config, log=log,
                                     fmt=args.format)
    except TypesetError as exc:  # one line naming the template line; no PDF was written
        print(f"quadload report: error: {exc}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - t0
    src = path.with_name(path.stem + "-typst") if args.format == "typ" else None
    if args.json:
        emit_json(_report_summary(path, results, timings, wall, args, src))
    else:
        print(f"wrote {path} in {wall:.1f} s")
        if src is not None:
            print(f"Typst source in {src} (edit, then: typst compile report.typ)")
    return 0


def _report_summary(path, results, timings, wall, args, src=None) -> dict:
    """``report --json``: the verdicts of every scenario, the files written, the stage times."""
    verdicts = {}
    for n, r in (results.get("scenarios") or {}).items():
        js = r.get("json", {}) if isinstance(r, dict) else {}
        verdicts[str(n)] = {"seeds": js.get("runs"),
                            "claims": [{"claim": c.get("claim"), "holds": c.get("holds"),
                                        "evidence": c.get("evidence")}
                                       for c in js.get("claims", [])]}
    return {"files": [str(path)] + ([str(src)] if src is not None else []),
            "quick": bool(args.quick), "seed": args.seed,
            "verdicts": verdicts, "timings_s": timings, "wall_s": wall}


def _load_gains(path):
    from quadload.params import Gains

    if path is None:
        return Gains()
    from quadload.schema import load_table

    return load_table(path, "gains file")


def _check_horizon(window, t_final, field) -> None:
    """Refuse a metric window that is empty or starts after the horizon (before any work)."""
    from quadload.checks import check_window

    check_window(window, t_final, field=field, horizon="--t-final")
    if window[1] > t_final:
        print(f"note: the metric window {field}=[{window[0]:g}, {window[1]:g}] s is clipped to "
              f"[{window[0]:g}, {t_final:g}] s by the horizon", file=sys.stderr)


def _check_wind_sampling(wp, samples, dt) -> None:
    """``wind --samples/--dt``: refuse a step the exact discretisation cannot take and a sample
    count the memory cannot hold, before any work."""
    import numpy as np

    from quadload.checks import check_memory

    if dt is not None and wp.w20 > 0:
        from quadload.wind import _combined_state_space

        A = _combined_state_space(wp, None)[0]
        lam = float(np.max(np.abs(np.linalg.eigvals(A))))
        lim = _WIND_DT_POLES / lam
        if dt > lim:
            raise ValueError(f"--dt={dt!r} s is too long for the exact (Van Loan) discretisation "
                             f"of the fastest Dryden filter pole ({lam:.4g} rad/s; it needs "
                             f"|pole| dt <= {_WIND_DT_POLES:g}); valid range: (0, {lim:.4g}] s")
    if samples is not None:
        nx = 16
        check_memory(8.0 * samples * (6 + nx) * 3, f"--samples={samples}",
                     "a smaller --samples")


_WIND_DT_POLES = 10.0  # |pole| dt limit: the stationary covariance is kept to 1e-15 up to it


def _nonneg_int(name):
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not an integer") from None
        if v < 0:
            raise argparse.ArgumentTypeError(f"{name}={s} is out of range; valid range: "
                                             "integers >= 0")
        return v
    return conv


def _nonneg_float(name):
    def conv(s):
        v = _float(name)(s)
        if v < 0:
            raise argparse.ArgumentTypeError(f"{name}={s} is out of range; valid range: [0, inf)")
        return v
    return conv


def _float(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name}={s} is not finite; valid range: finite real")
        return v
    return conv


def _positive_float(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not a number") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name}={s} is out of range; valid range: (0, inf)")
        return v
    return conv


def _positive_int(name):
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not an integer") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name}={s} is out of range; valid range: >= 1")
        return v
    return conv


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (no usage block), exit 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _describe(sub) -> None:
    """Give every sub-command its help line as its ``--help`` description."""
    for action in sub._choices_actions:
        parser = sub.choices.get(action.dest)
        if parser is not None and not parser.description:
            parser.description = action.help[:1].upper() + action.help[1:] + "."


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="quadload",
        description="Quadrotor + suspended payload in Dryden wind: simulate the paper's adaptive "
                    "controller and baselines, verify the wind filters, analyse loops, check "
                    "Theorem 1, tune gains, and write a PDF report.")
    from quadload import __version__

    p.add_argument("--version", action="version", version=f"quadload {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("report", help="write the PDF analysis report (the main job)")
    r.add_argument("--out", default="reports/quadload-report.pdf",
                   help="output PDF path (default: reports/quadload-report.pdf)")
    r.add_argument("--quick", action="store_true",
                   help="reduced version (shorter horizon, fewer seeds), marked on every page")
    r.add_argument("--seed", type=_nonneg_int("seed"), default=1,
                   help="base wind seed (default 1)")
    r.add_argument("--runs", type=_positive_int("runs"), default=None,
                   help="wind seeds per scenario for the spread (default 20, quick 3)")
    r.add_argument("--config", default=None,
                   help="TOML with [gains] / [wind] / [plant] overrides for every scenario")
    r.add_argument("--json", action="store_true",
                   help="print the summary (verdicts, files, stage timings) as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.add_argument("--format", choices=("pdf", "typ"), default="pdf",
                   help="pdf: the typeset PDF; typ: also keep its Typst source (report.typ, "
                        "template.typ, report.json, figures/) in <out stem>-typst/ beside it")
    r.set_defaults(func=cmd_report)

    s = sub.add_parser("scenario", help="run one of the paper's Scenarios 1-3")
    s.add_argument("number", type=int, choices=[1, 2, 3], nargs="?", default=None,
                   help="scenario number (optional with --config)")
    s.add_argument("--seed", type=_nonneg_int("seed"), default=None,
                   help="wind seed (default: the file's, 1)")
    s.add_argument("--runs", type=_positive_int("runs"), default=1,
                   help="repeat over R wind seeds and report median and 5-95 %% range")
    s.add_argument("--config", default=None, help="scenario TOML file replacing the built-in one")
    s.add_argument("--out", default=None,
                   help="folder for traces (npz, csv) and the paper-equivalent figures (PNG)")
    s.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                   help="shorten the horizon [s]")
    s.add_argument("--window", type=_nonneg_float("window"), nargs=2, default=None,
                   metavar=("T0", "T1"),
                   help="metric window [s] (default: the file's, 10 40); it must start before "
                        "the horizon ends")
    s.add_argument("--log-every", type=_positive_int("log_every"), default=None,
                   help="log every N steps (default: the file's, 10); larger uses less memory")
    s.add_argument("--thrust-model", choices=["commanded", "body"], default=None,
                   help="commanded: U drives xi as in Eq. (6) (default); body: |U| R e3")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=cmd_scenario)

    rp = sub.add_parser("reproduce", help="Table 4 and every claim under each reading of the "
                        "paper, over seeds, with control runs that show each gap's cause")
    rp.add_argument("--readings", default="project,printed,printed+composite,body",
                    help="comma list of reading names (project, printed, printed+composite, "
                         "body) or reading .toml files (default: the four built-in readings)")
    rp.add_argument("--runs", type=_positive_int("runs"), default=20,
                    help="wind seeds per windy scenario (default 20; no-wind runs once)")
    rp.add_argument("--seed", type=int, default=1, help="base wind seed (default 1)")
    rp.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten the horizon [s] (the window is clipped to it)")
    rp.add_argument("--out", default=None,
                    help="folder for reproduce.json and reproduce.txt (written atomically)")
    rp.add_argument("--skip", type=_skip_list, default=(),
                    help="comma list of experiments to leave out: causes (the factorial beyond "
                         "the cited controls), tuning (tuned baselines), sensitivity (the table "
                         "of open choices; it needs tuning)")
    rp.add_argument("--json", action="store_true", help="machine-readable output")
    rp.add_argument("--quiet", action="store_true", help="no progress output")
    rp.set_defaults(func=cmd_reproduce)

    w = sub.add_parser("wind", help="Dryden intensities, scales, spectra, filter checks")
    w.add_argument("--altitude", type=_float("altitude"), required=True,
                   help="altitude h [m], at most 304.8 (1000 ft, the low-altitude model)")
    w.add_argument("--w20", type=_float("w20"), required=True, help="wind speed at 20 ft [m/s]")
    w.add_argument("--airspeed", type=_float("airspeed"), default=None,
                   help="airspeed V [m/s] (default w20)")
    w.add_argument("--span", type=_float("span"), default=0.45,
                   help="vehicle span r [m] (default 0.45)")
    w.add_argument("--form", choices=["paper", "exact"], default="exact",
                   help="filter form: paper's first order or exact spectral factors")
    w.add_argument("--scales", choices=["mil-f-8785c", "mil-hdbk-1797"], default="mil-hdbk-1797",
                   help="scale-length convention")
    w.add_argument("--omega", type=_positive_float("omega"), nargs="+", default=None,
                   help="frequencies [rad/s] at which to give the PSD (default: a log grid)")
    w.add_argument("--samples", type=_positive_int("samples"), default=None,
                   help="generate N samples of each gust")
    w.add_argument("--dt", type=_positive_float("dt"), default=None,
                   help="sample step [s] for --samples")
    w.add_argument("--seed", type=_nonneg_int("seed"), default=0,
                   help="seed for --samples (default 0)")
    w.add_argument("--plot", default=None, help="PNG with Phi, |G|^2 and Welch per component")
    w.add_argument("--json", action="store_true", help="machine-readable output")
    w.set_defaults(func=cmd_wind)

    lo = sub.add_parser("loops", help="linearised loop analysis (poles, margins, sensitivity)")
    lo.add_argument("--gains", default=None, help="TOML file with a [gains] table")
    lo.add_argument("--at", choices=["hover", "helix"], default="hover",
                    help="operating point(s) of the linearisation (helix: frozen-time)")
    lo.add_argument("--thrust-model", choices=["commanded", "body"], default="commanded",
                    help="plant thrust: the commanded inertial vector U (the paper's analysis) "
                         "or |U| along the body z axis (physical)")
    lo.add_argument("--level", choices=["paper", "rigid", "rotors"], default="paper",
                    help="plant level to linearise (rigid, rotors: thrust along body z, so "
                         "--thrust-model does not apply; rotors with [plant.rotors] defaults)")
    lo.add_argument("--controller", default="designed",
                    help="controller to analyse: a registered name (built-ins: designed, ado, "
                         "none, adoa, smc, ...) or module:object of a user controller "
                         "(default designed)")
    lo.add_argument("--plot", default=None, help="folder for Bode/pole plots (PNG)")
    lo.add_argument("--json", action="store_true", help="machine-readable output")
    lo.set_defaults(func=cmd_loops)

    th = sub.add_parser("theorem", help="check Theorem 1's conditions and bound on a run")
    th.add_argument("--gains", default=None, help="TOML file with a [gains] table")
    th_src = th.add_mutually_exclusive_group()
    th_src.add_argument("--scenario", type=int, choices=[1, 2, 3], default=3,
                        help="built-in scenario whose run is checked (default 3)")
    th_src.add_argument("--config", default=None,
                        help="scenario TOML file whose run is checked (instead of --scenario)")
    th.add_argument("--controller", default=None,
                    help="controller whose run is checked (default the scenario's designed); "
                         "swing_damping gets the bound with its swing feedback in the error "
                         "model (analysis/certificates/swing.py)")
    th.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten the run [s]")
    th.add_argument("--strict", action="store_true",
                    help="exit 1, before any run, if a printed condition of Theorem 1 fails "
                         "(one line on stderr naming it)")
    th.add_argument("--json", action="store_true", help="machine-readable output")
    th.set_defaults(func=cmd_theorem)

    tu = sub.add_parser("tune", help="cvxpy gain search minimising the bound 2b/a, or the "
                                     "swing-damping gains (--objective swing)")
    tu.add_argument("--objective", choices=["bound", "swing"], default="bound",
                    help="bound: Theorem 1's 2b/a (default); swing: swing-angle/rate feedback "
                         "gains with damping and decay over the payload/cable polytope, "
                         "verified on the full loop at every vertex")
    tu.add_argument("--limits", default=None,
                    help="TOML file of gain limits and constraints (with --objective swing: a "
                         "[limits] table of analysis.design.swing.SwingLimits: zeta_min, "
                         "decay_min, "
                         "m_l_range, l_range, k_max, margin)")
    tu.add_argument("--out", default=None,
                    help="with --objective swing: FILE.toml writes the gains as a [gains] "
                         "TOML file; FILE.json the stored design of the report chapter (gains, "
                         "vertex poles, hover decay, certificate; takes a minute or more)")
    tu.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten the Scenario 3 re-simulations [s]")
    tu.add_argument("--json", action="store_true", help="machine-readable output")
    tu.set_defaults(func=cmd_tune)

    mc = sub.add_parser("montecarlo", help="Monte Carlo batches over seeds, masses, gains")
    mc.add_argument("--runs", type=_positive_int("runs"), required=True, help="number of runs")
    mc.add_argument("--scenario", type=int, choices=[1, 2, 3], default=None,
                    help="built-in scenario (default 3); not with --config")
    mc.add_argument("--config", default=None,
                    help="scenario TOML file (as for `quadload scenario --config`) instead of "
                         "--scenario; its controllers may be users' (module:object)")
    mc.add_argument("--controller", default="designed", help="controller name (default designed)")
    mc.add_argument("--vary", default="wind",
                    help="comma list of wind, mass, gains, payload, cable, w20 (default wind; "
                         "payload, cable, w20 draw m_L, l, W20 uniform on --m-l-range, "
                         "--l-range, --w20-range)")
    mc.add_argument("--workers", type=_positive_int("workers"), default=None,
                    help="compute threads of the local executor (default: all cores); not "
                         "with --scheduler, whose cluster has its own workers")
    mc.add_argument("--scheduler", default=None,
                    help="address of a Dask distributed scheduler to run on")
    mc.add_argument("--scheduler-timeout", type=_positive_float("scheduler_timeout"),
                    default=60.0,
                    help="seconds to wait for the scheduler and a first worker (default 60)")
    mc.add_argument("--window", type=_nonneg_float("window"), nargs=2, default=None,
                    metavar=("T0", "T1"),
                    help="metric window [s] (default: the scenario's, 10 40)")
    for opt, what, unit in (("--m-l-range", "payload", "kg, default 0.2 2.5"),
                            ("--l-range", "cable", "m, default 0.5 2.0"),
                            ("--w20-range", "w20", "m/s, default 5 15")):
        mc.add_argument(opt, type=_positive_float(opt[2:].replace("-", "_")), nargs=2,
                        default=None, metavar=("LOW", "HIGH"),
                        help=f"range of the uniform draw of --vary {what} [{unit}]")
    mc.add_argument("--chunk", type=_positive_int("chunk"), default=64, help="runs per task")
    mc.add_argument("--engine", choices=["scalar", "lanes"], default="scalar",
                    help="simulator engine: scalar (default; the stored numbers) or lanes "
                         "(blocks of runs in SIMD lanes, agreeing to about 1e-12)")
    mc.add_argument("--seed", type=_nonneg_int("seed"), default=1, help="base seed")
    mc.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten each run [s]")
    mc.add_argument("--out", default=None,
                    help="results file (.npz), written as chunks complete; reused to resume")
    mc.add_argument("--json", action="store_true", help="machine-readable output")
    mc.add_argument("--quiet", action="store_true", help="no progress output")
    mc.set_defaults(func=cmd_montecarlo)
    _describe(sub)
    return p


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` and temp-file cleanup runs."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _quiet_stdout() -> None:
    """After a broken pipe: send what is left of stdout to /dev/null (no second error at exit)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover
        pass


def main(argv=None) -> int:
    """Run the ``quadload`` command; returns the exit status.

    0 done (also when a simulated run diverged: that is a result, reported as such); 1 a
    command's own negative outcome (``theorem --strict``, ``tune`` without an optimum); 2 bad
    input, one line on stderr, nothing written; 130 interrupted (Ctrl-C); 143 terminated
    (SIGTERM); 141 the reader of stdout went away (broken pipe, no message).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    import signal

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a bad argument (2, one line printed)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    prev = None
    try:
        prev = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave the signals alone
        prev = None
    name = f"quadload {args.command}"
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not as an ignored error at exit
        return rc
    except (ValueError, OSError) as exc:
        if isinstance(exc, BrokenPipeError):
            _quiet_stdout()
            return 141
        print(f"{name}: error: {_os_line(exc) if isinstance(exc, OSError) else _one_line(exc)}",
              file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{name}: error: out of memory; lower --runs (or the size of the study)",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return _stopped(130, argv)
    except Terminated:
        print(f"{name}: terminated", file=sys.stderr)
        return _stopped(143, argv)
    finally:
        if prev is not None:
            signal.signal(signal.SIGTERM, prev)


def _os_line(exc: OSError) -> str:
    """An ``OSError`` as one line naming its path and the reason in words (no errno number):
    ``"/full/disk/out.npz: no space left on the device"``."""
    if exc.errno is None:  # ours: already a sentence naming the path
        return _one_line(exc)
    from quadload.io import os_reason

    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    where = " -> ".join(paths) if paths else "a file"
    return f"{where}: {os_reason(exc)}"


def _stopped(rc: int, argv) -> int:
    """``rc`` of an interrupted command. Run as the ``quadload`` program (``argv`` None), exit
    at once: every temporary and scratch folder was removed on the way here (``finally``
    blocks), and the interpreter's teardown (numba, LLVM) would add about a second."""
    if argv is None:
        import os

        for f in (sys.stdout, sys.stderr):
            try:
                f.flush()
            except (OSError, ValueError):
                pass
        os._exit(rc)
    return rc


def _one_line(exc) -> str:
    return " ".join(str(exc).split("\n")).strip() or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
