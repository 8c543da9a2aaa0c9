"""Record the scalar simulator's exact numbers (float.hex) for ``tests/test_reference.py``.

The reference is the code of commit 5dc3794 (before the scalar kernel's plumbing was reworked,
which changed no equation) with one function replaced: the wind's noise factor
``quadload/wind.py:_sqrtm_psd``, which now returns the symmetric square root of the covariance
(unique: a factor built from the eigenvectors as the eigensolver returns them depended on their
signs, which differ between OpenBLAS's kernels for different CPUs). Regenerate only from that
commit with that function replaced, never from the code under test; the script must be run from
the old tree (its ``examples/``)::

    git -C /work/main archive 5dc3794 | tar -x -C /tmp/ql_5dc3794
    # in /tmp/ql_5dc3794/quadload/wind.py, _sqrtm_psd: return the symmetric root
    #     S = (vec * np.sqrt(np.clip(lam, 0.0, None))) @ vec.T; return 0.5 * (S + S.T)
    mkdir -p /tmp/ql_5dc3794/tests/data && cp tests/data/make_scalar_reference.py "$_"
    cd /tmp/ql_5dc3794 && PYTHONPATH=. python tests/data/make_scalar_reference.py \
        scalar_reference.json 5dc3794

The cases (``CASES``) cover the three scenarios (Scenario 3 over its full 40 s with wind), every
built-in law (designed, ado/none/adoa, smc, open loop, swing damping), the literal drag form,
the body thrust model, a mass schedule, actuator limits, a user NumbaController (the README's
PD, compiled serially: its parallel batch costs 12 s to compile) and runs that diverge. Per
run: status, t_end, final (last finite) state, metrics and every logged channel at a few log
rows.
"""

import importlib.util
import json
import platform
import sys
from pathlib import Path

import numpy as np

from quadload.controllers import make_controller
from quadload.params import PlantParams, WindParams
from quadload.scenarios import builtin_scenario, run_scenario
from quadload.simulate import simulate
from quadload.trajectory import Helix, MassSchedule

ROOT = Path(__file__).resolve().parents[2]
#: log rows stored per run (clipped to the run's length; the last row is always stored)
ROWS = (0, 1, 7, 50, 333, 1000, 2500)


def _pd():
    spec = importlib.util.spec_from_file_location("custom_controller",
                                                  ROOT / "examples" / "custom_controller.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("custom_controller", mod)
    spec.loader.exec_module(mod)
    return mod.PD


def _scenario(n, t_final):
    def run():
        r = run_scenario(builtin_scenario(n), t_final=t_final)
        return r.result, r.names
    return run


def _sim(names, ctrls, **kw):
    def run():
        return simulate(ctrls, **kw), names
    return run


def _swing_quasi_static():
    """The swing-damping law of the reference commit: its quasi-static reference swing (the
    conical one, the later default, changes the law, not the kernel plumbing)."""
    from quadload.controllers.swing_damping import SwingDamping

    if "swing_reference" in SwingDamping.__dataclass_fields__:
        return make_controller("swing_damping", swing_reference="quasi_static")
    return make_controller("swing_damping")


def cases():
    """name -> callable returning (SimResult, run names)."""
    wind = WindParams(w20=10.0)
    sched = MassSchedule(times=(0.0, 1.0, 2.0), masses=(1.5, 0.9, 1.2))
    short = dict(t_final=3.0, dt=1e-3, window=(0.5, 3.0), log_every=10)
    plant = PlantParams()
    u = (0.0, 0.0, plant.m_total * plant.g)
    return {
        "scenario1": _scenario(1, 4.0),
        "scenario2": _scenario(2, 12.0),
        "scenario3_full": _scenario(3, None),
        "builtins_wind_sched": _sim(
            ["designed", "smc", "swing_damping", "open_loop", "limits"],
            [make_controller("designed"), make_controller("smc"),
             _swing_quasi_static(),
             make_controller("open_loop", open_loop_thrust=u, open_loop_torque=(1e-4, 0, 0)),
             make_controller("designed", thrust_max=40.0, tilt_max=0.2)],
            wind=wind, seeds=[3, 4, 5, 6, 7], mass_schedule=sched, **short),
        "literal_drag": _sim(["designed"], make_controller("designed"),
                             wind=WindParams(w20=12.0, drag_form="literal"), seeds=11, **short),
        "body_thrust": _sim(["designed", "smc"], [make_controller("designed", filter_wn=30.0),
                                                  make_controller("smc")],
                            wind=wind, seeds=2, thrust_model="body", **short),
        "user_pd": _sim(["pd"], _pd(), wind=wind, seeds=5, mass_schedule=sched,
                        reference=Helix(), **short),
        "diverges": _sim(["open_loop_tumble", "designed_unstable"],
                         [make_controller("open_loop", open_loop_thrust=u,
                                          open_loop_torque=(0.05, 0.0, 0.0)),
                          make_controller("designed", filter_wn=400.0, filter_zeta=0.02)],
                         **{**short, "thrust_model": "body"}),
    }


def _hex(a):
    return [float(v).hex() for v in np.asarray(a, float).ravel()]


def pick(res, names):
    """The stored numbers of every run of ``res``."""
    out = {}
    for i, name in enumerate(names if len(names) == res.batch else
                             [f"{n}#{j}" for n in names for j in range(res.batch // len(names))]):
        n_valid = res.valid_rows(i)
        rows = sorted({r for r in ROWS if r < n_valid} | {n_valid - 1})
        out[name] = {"status": int(res.status[i]), "t_end": float(res.t_end[i]).hex(),
                     "last_state": _hex(res.last_state[i]), "metrics": _hex(res.metrics[i]),
                     "rows": rows, "logs": [_hex(res.logs[i, r]) for r in rows]}
    return out


def main(path, commit):
    import numba

    ref = {"commit": commit, "machine": platform.machine(), "numpy": np.__version__,
           "numba": numba.__version__, "python": platform.python_version(), "cases": {}}
    for name, run in cases().items():
        res, names = run()
        ref["cases"][name] = pick(res, names)
    Path(path).write_text(json.dumps(ref, indent=0))
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "unknown")
