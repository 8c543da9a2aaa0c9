"""Record the built-in controllers' numbers from the code as it is on main, before the
controller-interface refactor, for ``tests/test_reference.py``.

Run it against the code of commit 3fcb5ba (before the refactor; the point is an independent
reference) with one function replaced, the wind's noise factor ``quadload/wind.py:_sqrtm_psd``
(now the symmetric square root, see ``make_scalar_reference.py``)::

    git -C /work/main archive 3fcb5ba | tar -x -C /tmp/main_copy
    # replace _sqrtm_psd's return as in make_scalar_reference.py
    mkdir -p /tmp/main_copy/tests/data && cp tests/data/make_builtin_reference.py "$_"
    cd /tmp/main_copy && PYTHONPATH=. python tests/data/make_builtin_reference.py \
        builtin_reference.json

It writes, for Scenarios 1-3 (every controller, 12 s so that Scenario 2/3's first payload switch
at 10 s is inside) and for a few extra built-in variants (open loop, fixed mass, actuator limits,
the proof's U_bar, extraction with psi_d, body thrust model), the state, the thrust and torque,
the controller state and the window metrics at a few log times, as exact float reprs.
"""

import json
import subprocess
import sys

import numpy as np

from quadload.controllers import make_controller
from quadload.params import PlantParams, WindParams
from quadload.scenarios import builtin_scenario, run_scenario
from quadload.simulate import simulate
from quadload.trajectory import MassSchedule

T_FINAL = 12.0
TIMES = (0.0, 0.5, 2.0, 5.0, 10.5, 12.0)
CHANNELS = ("q", "qd", "thrust", "torque", "xc")


def _pick(res, i):
    rows = [int(round(t / (res.t[1] - res.t[0]))) for t in TIMES]
    out = {ch: res.series(ch)[i, rows].tolist() for ch in CHANNELS}
    out["metrics"] = res.metrics[i].tolist()
    out["status"] = int(res.status[i])
    return out


def _variants():
    plant = PlantParams()
    sched = MassSchedule(times=(0.0, 10.0), masses=(1.5, 0.8))
    wind = WindParams(w20=10.0)
    common = dict(plant=plant, t_final=T_FINAL, dt=1e-3, mass_schedule=sched, wind=wind,
                  seeds=7, window=(2.0, 12.0))
    u = (0.0, 0.0, plant.m_total * plant.g)
    return {
        "open_loop": (make_controller("open_loop", open_loop_thrust=u,
                                      open_loop_torque=(1e-3, 0.0, -1e-3)), {}),
        "fixed_mass": (make_controller("designed", mass_law="fixed", nominal_mass=1.2), {}),
        "limits": (make_controller("designed", thrust_max=40.0, tilt_max=0.2), {}),
        "proof_ubar_desired_yaw": (make_controller("ado", ubar_form="proof",
                                                   extraction_yaw="desired"), {}),
        "smc_body": (make_controller("smc"), {"thrust_model": "body"}),
        "designed_body": (make_controller("designed", filter_wn=30.0), {"thrust_model": "body"}),
    }, common


def main(path):
    ref = {"t_final": T_FINAL, "times": list(TIMES), "scenarios": {}, "variants": {}}
    try:
        ref["commit"] = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True,
                                       text=True).stdout.strip()
    except OSError:
        pass
    for n in (1, 2, 3):
        run = run_scenario(builtin_scenario(n), t_final=T_FINAL)
        ref["scenarios"][str(n)] = {name: _pick(run.result, run.index(name))
                                    for name in run.names}
    variants, common = _variants()
    for name, (ctrl, kw) in variants.items():
        res = simulate(ctrl, **{**common, **kw})
        ref["variants"][name] = _pick(res, 0)
    with open(path, "w") as fh:
        json.dump(ref, fh, indent=0)
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    np.set_printoptions(precision=17)
    main(sys.argv[1])
