"""Speed of two source trees side by side (not part of the tests).

Each tree runs in its own subprocess (``sys.path`` pointing at it, its own numba cache folder,
keyed by its sources), the two trees alternating round by round; each process times a 40-s
Scenario 3 run (designed controller, Dryden wind w20 = 10 m/s, payload schedule 1.5/1.0/0.5
kg, dt = 1 ms) after a warm-up call, as one scalar run, a scalar batch of 16 and a lane batch
of 64. It reports the minimum wall and CPU time (the calling thread's for one run, the
process's for a batch) over rounds x repeats, and the ratios new / old.

Usage::

    git archive ad5e244 | tar -x -C /tmp/base24
    python benchmarks/bench_side_by_side.py --old /tmp/base24 --new . --rounds 6 --repeat 9
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CASES = {"single_scalar": (1, "scalar"), "batch16_scalar": (16, "scalar"),
         "batch64_lanes": (64, "lanes")}

CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
import quadload
assert quadload.__file__.startswith({root!r}), quadload.__file__
from quadload.controllers import make_controller
from quadload.params import WindParams
from quadload.simulate import simulate
from quadload.trajectory import MassSchedule
sched = MassSchedule(times=(0.0, 10.0, 20.0), masses=(1.5, 1.0, 0.5))
c = make_controller("designed")
out = {{}}
for name, (n, eng) in {cases!r}.items():
    kw = dict(t_final={tf}, dt=1e-3, wind=WindParams(w20=10.0), mass_schedule=sched,
              seeds=list(range(n)), engine=eng)
    simulate([c] * n, **dict(kw, t_final=0.01))
    clock = time.thread_time if n == 1 else time.process_time
    wall = cpu = float("inf")
    for _ in range({repeat}):
        t0, c0 = time.perf_counter(), clock()
        r = simulate([c] * n, **kw)
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, clock() - c0)
    assert (r.status == 1).all()
    out[name], out[name + "_cpu"] = wall, cpu
print(json.dumps(out))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="source folder of the older tree")
    ap.add_argument("--new", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--t-final", type=float, default=40.0)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    a = ap.parse_args(argv)
    roots = {"old": os.path.abspath(a.old), "new": os.path.abspath(a.new)}
    cases = {k: CASES[k] for k in a.cases}
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    best = {}
    for r in range(a.rounds):
        order = list(roots.items())
        for tag, root in (order if r % 2 == 0 else order[::-1]):
            code = CHILD.format(root=root, tf=a.t_final, repeat=a.repeat, cases=cases)
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               env=env, check=True)
            res = json.loads(p.stdout.strip().splitlines()[-1])
            print(r, tag, res, flush=True)
            for k, v in res.items():
                best.setdefault(tag, {})[k] = min(v, best.get(tag, {}).get(k, float("inf")))
    out = {"t_final": a.t_final, "rounds": a.rounds, "repeat": a.repeat, "best_s": best,
           "new_over_old": {k: best["new"][k] / best["old"][k] for k in best["new"]}}
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
