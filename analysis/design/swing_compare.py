"""The swing-damping controller against the paper's on Scenarios 1-3.

The Monte Carlo over payload mass, cable length and wind intensity is ``quadload montecarlo
--vary wind,payload,cable,w20`` (:mod:`analysis.study.montecarlo`), one study per controller with
the same seed (the same draws); :func:`analysis.report.swing.report_data` runs both.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["compare_scenarios", "PAPER", "SWING"]

PAPER = "designed"
SWING = "swing_damping"


def _metrics(r, k: int) -> dict:
    """The comparison's metrics of run k of a SimResult (None when it diverged): max position
    error over the window [m], max swing over the whole run and over the window [rad], RMS
    thrust magnitude over the window [N], max torque [N m]."""
    ok = int(r.status[k]) == 1
    if not ok:
        return {"status": "diverged", "t_end_s": float(r.t_end[k]), "reason": r.reason(k),
                "max_error_m": None, "max_swing_rad": None, "max_swing_window_rad": None,
                "rms_thrust_N": None, "max_torque_Nm": None}
    err = r.metric("max_abs_error")[k][:3]
    sw = r.metric("max_swing_all")[k]
    n = max(float(r.metric("n_window")[k][0]), 1.0)
    return {"status": "finished", "t_end_s": float(r.t_end[k]), "reason": r.reason(k),
            "max_error_m": float(np.max(err)), "max_swing_rad": float(np.max(sw)),
            "max_swing_window_rad": float(np.max(r.metric("max_swing")[k])),
            "rms_thrust_N": float(math.sqrt(r.metric("sum_sq_thrust")[k][0] / n)),
            "max_torque_Nm": float(r.metric("max_torque")[k][0])}


def compare_scenarios(numbers=(1, 2, 3), t_final=None, controllers=(PAPER, SWING)) -> dict:
    """Each built-in scenario flown by ``controllers`` (its own wind seed, payload schedule and
    horizon): per controller the max position error over the window [m] per axis, the max swing
    over the whole run [rad], RMS thrust [N] and the run's status.

    Parameters
    ----------
    numbers : sequence of int
        Scenarios.
    t_final : float, optional
        A shorter horizon [s].
    controllers : sequence of str

    Returns
    -------
    dict
        Per scenario and controller the metrics.
    """
    from quadload.controllers import make_controller
    from quadload.scenarios import builtin_scenario
    from quadload.simulate import simulate

    out = {}
    for n in numbers:
        sc = builtin_scenario(n)
        tf = sc.t_final if t_final is None else float(t_final)
        win = (min(sc.window[0], tf), min(sc.window[1], tf))
        ctrls = [make_controller(c) for c in controllers]
        r = simulate(ctrls, plant=sc.plant, wind=sc.wind, reference=sc.reference, t_final=tf,
                     dt=sc.dt, seeds=sc.seed, mass_schedule=sc.mass_schedule,
                     log_every=sc.log_every, window=win, thrust_model=sc.thrust_model)
        res = {}
        for k, c in enumerate(controllers):
            m = _metrics(r, k)
            if m["status"] == "finished":
                mx = r.metric("max_abs_error")[k][:3]
                m["max_abs_error_m"] = dict(zip("xyz", map(float, mx)))
            res[c] = m
        out[str(n)] = {"t_final_s": tf, "window_s": list(win), "controllers": res,
                       "result": r}
    return out
