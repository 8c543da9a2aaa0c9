"""The stored references and how a run is compared with them (shared by ``test_reference.py``
and ``data/measure_spread.py``).

Two references, each written by a script from an older commit (so not from the code under
test): ``data/scalar_reference.json`` (``data/make_scalar_reference.py``: the three scenarios,
Scenario 3 over its full 40 s with wind, every built-in law, the literal drag form, the body
thrust model, a mass schedule, actuator limits, a user controller, diverging runs) and
``data/builtin_reference.json`` (``data/make_builtin_reference.py``: Scenarios 1-3 for 12 s and
six built-in variants). Both become one form: ``{case: {run: {"status", "t_end", series...}}}``
where a series is a float array (rows x columns, or a vector).

The comparison is a normalised deviation, one number per run and series:

* a 2-D series (log rows, or the state at stored times): for each column, the largest absolute
  difference over the rows divided by ``max(that column's largest magnitude in the reference,
  FLOOR)``, the maximum over columns;
* a vector (metrics, last state): elementwise ``|got - ref| / max(|ref|, FLOOR)``;
* ``FLOOR = 1e-3`` (SI: 1 mm, 1 mrad, 1 mN, ...): a quantity that stays below it over a run is
  rounding noise around an exact zero (Scenario 2's lateral errors are 1e-17 m), compared in
  absolute terms, not relative to its own noise;
* NaN must meet NaN (a diverged run's rows): a NaN against a number deviates by ``inf``.
"""

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
ROOT = HERE.parent

#: The open-loop controller's reference predates the simulator measuring every run's errors
#: (its old dummy states reported zero errors): its controller state and the error metrics are
#: not comparable, its physics (state, inputs, swing, effort) is.
_OPEN_LOOP_METRICS = ("n_window", "max_swing", "max_swing_all", "sum_sq_thrust", "max_thrust",
                      "sum_sq_torque", "max_torque")


#: Magnitude below which a series is compared in absolute terms (see the module docstring).
FLOOR = 1e-3


def _load(name):
    spec = importlib.util.spec_from_file_location(name, DATA / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


SCALAR = _load("make_scalar_reference")
BUILTIN = _load("make_builtin_reference")


def _floats(hexes):
    return np.array([float.fromhex(h) for h in hexes])


def _from_scalar_pick(picked):
    return {run: {"status": r["status"], "t_end": float.fromhex(r["t_end"]),
                  "last_state": _floats(r["last_state"]), "metrics": _floats(r["metrics"]),
                  "logs": np.array([_floats(row) for row in r["logs"]])}
            for run, r in picked.items()}


def _from_builtin_pick(label, r):
    from quadload.simulate import METRICS

    out = {"status": r["status"]}
    for ch in BUILTIN.CHANNELS:
        if label == "open_loop" and ch == "xc":
            continue
        out[ch] = np.asarray(r[ch], float)
    m = np.asarray(r["metrics"], float)
    if label == "open_loop":
        m = m[np.concatenate([np.arange(METRICS[k].start, METRICS[k].stop)
                              for k in _OPEN_LOOP_METRICS])]
    out["metrics"] = m
    return out


def case_names():
    """Every case of both references, as ``(reference, case)`` keys."""
    stored = json.loads((DATA / "scalar_reference.json").read_text())
    return ([f"scalar/{c}" for c in sorted(stored["cases"])]
            + [f"builtin/scenario{n}" for n in (1, 2, 3)] + ["builtin/variants"])


def load_stored():
    """Both stored references in the common form."""
    sref = json.loads((DATA / "scalar_reference.json").read_text())
    bref = json.loads((DATA / "builtin_reference.json").read_text())
    out = {f"scalar/{c}": _from_scalar_pick(v) for c, v in sref["cases"].items()}
    for n, runs in bref["scenarios"].items():
        out[f"builtin/scenario{n}"] = {name: _from_builtin_pick(name, r)
                                       for name, r in runs.items()}
    out["builtin/variants"] = {name: _from_builtin_pick(name, r)
                               for name, r in bref["variants"].items()}
    return out


def compute(case, **overrides):
    """Run one case with today's code, in the common form. ``overrides``: keyword arguments
    given to every ``simulate`` call of a ``builtin/variants`` case (tests of the comparison)."""
    kind, name = case.split("/")
    if kind == "scalar":
        res, names = SCALAR.cases()[name]()
        return _from_scalar_pick(SCALAR.pick(res, names))
    from quadload.scenarios import builtin_scenario, run_scenario
    from quadload.simulate import simulate

    t_final = json.loads((DATA / "builtin_reference.json").read_text())["t_final"]
    if name.startswith("scenario"):
        run = run_scenario(builtin_scenario(int(name[-1])), t_final=t_final)
        return {n: _from_builtin_pick(n, BUILTIN._pick(run.result, run.index(n)))
                for n in run.names}
    variants, common = BUILTIN._variants()
    out = {}
    for label, (ctrl, kw) in variants.items():
        res = simulate(ctrl, **{**common, **kw, **overrides})
        out[label] = _from_builtin_pick(label, BUILTIN._pick(res, 0))
    return out


def compute_all():
    return {case: compute(case) for case in case_names()}


def _deviation(g, r):
    g = np.asarray(g, float)
    r = np.asarray(r, float)
    if g.shape != r.shape:
        return math.inf
    nan_g, nan_r = np.isnan(g), np.isnan(r)
    if (nan_g != nan_r).any():
        return math.inf
    g = np.where(nan_r, 0.0, g)
    r = np.where(nan_r, 0.0, r)
    diff = np.abs(g - r)
    if r.ndim == 1:
        return float(np.max(diff / np.maximum(np.abs(r), FLOOR), initial=0.0))
    return float(np.max(diff / np.maximum(np.abs(r).max(axis=0), FLOOR), initial=0.0))


def deviations(got, ref):
    """Every ``(case, run, series, deviation)`` of ``got`` against ``ref``; status and run
    names must match exactly (a mismatch is an ``inf`` deviation of ``"status"``)."""
    out = []
    for case, runs in ref.items():
        g_runs = got.get(case, {})
        for run in sorted(set(runs) | set(g_runs)):
            r, g = runs.get(run), g_runs.get(run)
            if r is None or g is None or g["status"] != r["status"]:
                out.append((case, run, "status", math.inf))
                continue
            for key, rv in r.items():
                if key == "status":
                    continue
                if key == "t_end":
                    dev = abs(g[key] - rv) / max(rv, FLOOR)
                else:
                    dev = _deviation(g[key], rv)
                out.append((case, run, key, dev))
    return out


def worst(devs):
    """The largest deviation and where it is (JSON-able)."""
    case, run, key, dev = max(devs, key=lambda d: d[3])
    return {"deviation": dev, "case": case, "run": run, "series": key}


if __name__ == "__main__":
    print(json.dumps(worst(deviations(compute_all(), load_stored()))), file=sys.stdout)
