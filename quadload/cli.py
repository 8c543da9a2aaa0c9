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
    """A progress bar on a terminal, progress lines otherwise (on stderr)."""

    def __init__(self, label: str, enabled: bool = True):
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last = -1.0

    def __call__(self, done, total):
        if not self.enabled:
            return
        frac = done / total if total else 1.0
        el = time.perf_counter() - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        if self.tty:
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  ETA {eta:5.1f}s")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif frac - self.last >= 0.25 or done >= total:
            self.last = frac
            print(f"{self.label}: {100 * frac:.0f}% ({el:.1f} s, ETA {eta:.1f} s)", file=sys.stderr)


def _json_default(o):
    import numpy as np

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
    from analysis.claims import scenario_json
    from quadload.scenarios import builtin_scenario, load_scenario, run_scenario

    if args.number is None and not args.config:
        raise ValueError("scenario: give a scenario number (1, 2 or 3) or --config FILE")
    sc = load_scenario(args.config) if args.config else builtin_scenario(args.number)
    if args.config and args.number is not None and sc.number != args.number:
        print(f"note: {args.config} defines scenario {sc.number}; running it", file=sys.stderr)
    if args.seed is not None:
        sc = sc.with_overrides(seed=args.seed)
    run = run_scenario(sc, runs=args.runs, t_final=args.t_final,
                       thrust_model=args.thrust_model,
                       progress=Progress(f"scenario {sc.number}", not args.quiet))
    out = scenario_json(run)
    if args.out:
        from analysis.figures import write_scenario_outputs

        out["files"] = write_scenario_outputs(run, Path(args.out))
    if args.json:
        emit_json(out)
    else:
        _print_scenario(out)
    return 0


def _print_scenario(out) -> None:
    print(f"Scenario {out['scenario']}: {out['name']}  (seed {out['seed']}, runs {out['runs']}, "
          f"window {out['window_s'][0]:g}-{out['window_s'][1]:g} s, thrust model "
          f"{out['thrust_model']})")
    print(f"{'controller':<22}{'status':<10}{'x [m]':>9}{'y [m]':>9}{'z [m]':>9}{'psi [rad]':>11}"
          f"{'alpha':>8}{'beta':>8}")
    for name, c in out["controllers"].items():
        e = c["max_abs_error"]
        s = c["max_swing_rad"]
        print(f"{name:<22}{c['status']:<10}{e['x']:9.4f}{e['y']:9.4f}{e['z']:9.4f}{e['psi']:11.4f}"
              f"{s['alpha']:8.3f}{s['beta']:8.3f}")
    paper = out["paper"].get("table4_max_abs_error")
    if paper:
        print("paper Table 4:")
        for name, e in paper.items():
            print(f"{name:<22}{'':<10}{e['x']:9.4f}{e['y']:9.4f}{e['z']:9.4f}{e['psi']:11.4f}")
    print("claims:")
    for c in out["claims"]:
        print(f"  [{c['holds']}] {c['claim']}\n      {c['evidence']}")
    if "files" in out:
        print(f"wrote {len(out['files'])} files")


# --------------------------------------------------------------------------- wind
def cmd_wind(args) -> int:
    from analysis.spectra import wind_summary
    from quadload.params import WindParams

    wp = WindParams(w20=args.w20, altitude=args.altitude, airspeed=args.airspeed,
                    form=args.form, scales=args.scales, span=args.span)
    out = wind_summary(wp, omega=args.omega, samples=args.samples, dt=args.dt, seed=args.seed)
    if args.plot:
        from analysis.spectra import plot_wind

        plot_wind(wp, args.plot, samples=args.samples or 2**16, dt=args.dt or 1e-2,
                  seed=args.seed)
        out["plot"] = args.plot
    if args.json:
        emit_json(out)
    else:
        print(f"Dryden wind at h = {args.altitude} m, w20 = {args.w20} m/s, V = "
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
    from analysis.loops import loops_summary

    gains = _load_gains(args.gains)
    out = loops_summary(gains=gains, at=args.at, plot_dir=args.plot)
    if args.json:
        emit_json(out)
    else:
        from analysis.loops import print_summary

        print_summary(out)
    return 0


def cmd_theorem(args) -> int:
    from analysis.lyapunov import theorem_summary

    gains = _load_gains(args.gains)
    out = theorem_summary(gains=gains, scenario=args.scenario, t_final=args.t_final)
    if args.json:
        emit_json(out)
    else:
        from analysis.lyapunov import print_summary

        print_summary(out)
    return 1 if (args.strict and not out["satisfied"]) else 0


def cmd_tune(args) -> int:
    from analysis.tuning import load_limits, tune_summary

    limits = load_limits(args.limits)
    out = tune_summary(limits, t_final=args.t_final)
    if args.json:
        emit_json(out)
    else:
        from analysis.tuning import print_summary

        print_summary(out)
    return 0 if out["status"] in ("optimal", "optimal_inaccurate") else 1


def cmd_montecarlo(args) -> int:
    from analysis.montecarlo import montecarlo_cli

    out = montecarlo_cli(args, Progress("montecarlo", not args.quiet))
    if args.json:
        emit_json(out)
    else:
        from analysis.montecarlo import print_summary

        print_summary(out)
    return 0


def cmd_report(args) -> int:
    import re

    from analysis.report import build_report

    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def log(msg):
        m = re.match(r"\[(\d+)/(\d+)\] (\w+) (.*)", msg)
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

    path, _ = build_report(out=args.out, quick=args.quick, seed=args.seed, runs=args.runs,
                           config=args.config, log=log)
    print(f"wrote {path} in {time.perf_counter() - t0:.1f} s")
    return 0


def _load_gains(path):
    from quadload.params import Gains

    if path is None:
        return Gains()
    from quadload.io import read_toml

    data = read_toml(path, "gains file")
    data = data.get("gains", data)
    return Gains.from_dict(data, source=str(path))


def _positive_float(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not a number") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name}={s!r} is out of range; valid range: (0, inf)")
        return v
    return conv


def _positive_int(name):
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is not an integer") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name}={s!r} is out of range; valid range: >= 1")
        return v
    return conv


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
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
    r.add_argument("--seed", type=int, default=1, help="base wind seed (default 1)")
    r.add_argument("--runs", type=_positive_int("runs"), default=None,
                   help="wind seeds per scenario for the spread (default 20, quick 3)")
    r.add_argument("--config", default=None,
                   help="TOML with [gains] / [wind] / [plant] overrides for every scenario")
    r.set_defaults(func=cmd_report)

    s = sub.add_parser("scenario", help="run one of the paper's Scenarios 1-3")
    s.add_argument("number", type=int, choices=[1, 2, 3], nargs="?", default=None,
                   help="scenario number (optional with --config)")
    s.add_argument("--seed", type=int, default=None, help="wind seed (default: the file's, 1)")
    s.add_argument("--runs", type=_positive_int("runs"), default=1,
                   help="repeat over R wind seeds and report median and 5-95 %% range")
    s.add_argument("--config", default=None, help="scenario TOML file replacing the built-in one")
    s.add_argument("--out", default=None,
                   help="folder for traces (npz, csv) and the paper-equivalent figures (PNG)")
    s.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                   help="shorten the horizon [s]")
    s.add_argument("--thrust-model", choices=["commanded", "body"], default=None,
                   help="commanded: U drives xi as in Eq. (6) (default); body: |U| R e3")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=cmd_scenario)

    w = sub.add_parser("wind", help="Dryden intensities, scales, spectra, filter checks")
    w.add_argument("--altitude", type=float, required=True, help="altitude h [m]")
    w.add_argument("--w20", type=float, required=True, help="wind speed at 20 ft [m/s]")
    w.add_argument("--airspeed", type=float, default=None, help="airspeed V [m/s] (default w20)")
    w.add_argument("--span", type=float, default=0.45, help="vehicle span r [m] (default 0.45)")
    w.add_argument("--form", choices=["paper", "exact"], default="exact",
                   help="filter form: paper's first order or exact spectral factors")
    w.add_argument("--scales", choices=["mil-f-8785c", "mil-hdbk-1797"], default="mil-hdbk-1797",
                   help="scale-length convention")
    w.add_argument("--omega", type=float, nargs="+", default=None,
                   help="frequencies [rad/s] at which to give the PSD (default: a log grid)")
    w.add_argument("--samples", type=int, default=None, help="generate N samples of each gust")
    w.add_argument("--dt", type=float, default=None, help="sample step [s] for --samples")
    w.add_argument("--seed", type=int, default=0, help="seed for --samples (default 0)")
    w.add_argument("--plot", default=None, help="PNG with Phi, |G|^2 and Welch per component")
    w.add_argument("--json", action="store_true", help="machine-readable output")
    w.set_defaults(func=cmd_wind)

    lo = sub.add_parser("loops", help="linearised loop analysis (poles, margins, sensitivity)")
    lo.add_argument("--gains", default=None, help="TOML file with a [gains] table")
    lo.add_argument("--at", choices=["hover", "helix"], default="hover",
                    help="operating point(s) of the linearisation")
    lo.add_argument("--plot", default=None, help="folder for Bode/pole plots (PNG)")
    lo.add_argument("--json", action="store_true", help="machine-readable output")
    lo.set_defaults(func=cmd_loops)

    th = sub.add_parser("theorem", help="check Theorem 1's conditions and bound on a run")
    th.add_argument("--gains", default=None, help="TOML file with a [gains] table")
    th.add_argument("--scenario", type=int, choices=[1, 2, 3], default=3,
                    help="scenario whose run supplies K and E (default 3)")
    th.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten the run [s]")
    th.add_argument("--strict", action="store_true", help="exit 1 if a condition fails")
    th.add_argument("--json", action="store_true", help="machine-readable output")
    th.set_defaults(func=cmd_theorem)

    tu = sub.add_parser("tune", help="cvxpy gain search minimising the bound 2b/a")
    tu.add_argument("--limits", default=None, help="TOML file of gain limits and constraints")
    tu.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten the Scenario 3 re-simulations [s]")
    tu.add_argument("--json", action="store_true", help="machine-readable output")
    tu.set_defaults(func=cmd_tune)

    mc = sub.add_parser("montecarlo", help="Monte Carlo batches over seeds, masses, gains")
    mc.add_argument("--runs", type=_positive_int("runs"), required=True, help="number of runs")
    mc.add_argument("--scenario", type=int, choices=[1, 2, 3], default=3, help="scenario")
    mc.add_argument("--controller", default="designed", help="controller name (default designed)")
    mc.add_argument("--vary", default="wind",
                    help="comma list of wind, mass, gains (default wind)")
    mc.add_argument("--workers", type=_positive_int("workers"), default=None,
                    help="local worker processes (default: all cores)")
    mc.add_argument("--scheduler", default=None,
                    help="address of a Dask distributed scheduler to run on")
    mc.add_argument("--chunk", type=_positive_int("chunk"), default=64, help="runs per task")
    mc.add_argument("--seed", type=int, default=1, help="base seed")
    mc.add_argument("--t-final", type=_positive_float("t_final"), default=None,
                    help="shorten each run [s]")
    mc.add_argument("--out", default=None,
                    help="results file (.npz), written as chunks complete; reused to resume")
    mc.add_argument("--json", action="store_true", help="machine-readable output")
    mc.add_argument("--quiet", action="store_true", help="no progress output")
    mc.set_defaults(func=cmd_montecarlo)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:
        print(f"quadload {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
