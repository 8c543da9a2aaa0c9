"""Cost of the plant levels and the taut/slack cable per 40-s run, side by side in one process.

Scenario 3 (designed controller, payload 1.5/1/0.5 kg, Dryden wind seed 1, dt = 1 ms, 40 s),
one run per call (one thread), kernels loaded from the disk cache by a warm-up call; each case's
CPU time, best of ``--repeat`` over ``--rounds`` alternating rounds, reported as the ratio to
the paper level timed in the same rounds.

    python benchmarks/bench_levels.py [--repeat 5] [--rounds 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

from quadload.scenarios import builtin_scenario
from quadload.simulate import simulate

CASES = {
    "paper": dict(level="paper"),
    "rigid": dict(level="rigid"),
    "rotors": dict(level="rotors"),
    "paper + taut_slack": dict(level="paper", cable="taut_slack"),
    "rigid + taut_slack": dict(level="rigid", cable="taut_slack"),
    "rotors + taut_slack": dict(level="rotors", cable="taut_slack"),
    # a toss at t = 0: one slack phase (0.6 s) and one located re-tautening
    "paper + taut_slack, toss": dict(level="paper", cable="taut_slack",
                                     toss=(0.5, 0.0, 3.0)),
    "rotors + taut_slack, toss": dict(level="rotors", cable="taut_slack",
                                      toss=(0.5, 0.0, 3.0)),
}


def _run(case: dict, t_final: float):
    sc = builtin_scenario(3)
    kw = dict(case)
    control, sensors = kw.pop("control", None), kw.pop("sensors", None)
    toss = kw.pop("toss", None)
    plant = sc.plant.replace(**kw)
    t = time.process_time()  # CPU time: one run is one thread; steadier than wall on a
    # shared machine
    r = simulate(sc.controllers["designed"], plant=plant, wind=sc.wind,
                 mass_schedule=sc.mass_schedule, t_final=t_final, seeds=1, control=control,
                 sensors=sensors, payload_velocity=toss)
    return time.process_time() - t, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--t-final", type=float, default=40.0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    for case in CASES.values():  # warm-up: compile or load every kernel
        _run(case, 0.01)
    best = {k: float("inf") for k in CASES}
    status = {}
    for _ in range(a.rounds):
        for name, case in CASES.items():
            for _ in range(a.repeat):
                dt, r = _run(case, a.t_final)
                best[name] = min(best[name], dt)
                status[name] = r.reason(0)
    base = best["paper"]
    out = {name: {"cpu_s": best[name], "ratio_to_paper": best[name] / base,
                  "status": status[name]} for name in CASES}
    for name, v in out.items():
        print(f"{name:<30} {v['cpu_s'] * 1e3:8.1f} ms  {v['ratio_to_paper']:5.2f}x  "
              f"{v['status']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
