"""The premises of the error-model certificates, each checked on the run it is applied to.

Theorem 1 (both readings) and the L1 / LMI / dt-free bounds rest on the error model of
:mod:`analysis.certificates.theorem1` and :mod:`analysis.certificates.peak`. It holds only where

* **Assumption 4**: the disturbance d has a bounded derivative. Checked from the wind model
  (:func:`analysis.certificates.errors.assumption4`) *and* at each payload switch inside the run:
  d_xi = F_w/(m_Q + m_L) jumps by ``|F_w| |1/m_before - 1/m_after|`` there, an impulse in d_dot (a
  mean wind with a payload switch fails it);
* **thrust model**: the commanded U is applied (``thrust_model = "commanded"``); with the body
  model the attitude lag enters the translation;
* **no actuator limit active**: the controller's thrust and tilt limits (its ``saturated``
  diagnostic) never bind; a binding limit replaces the U of the error model by another one;
* **predicted payload acceleration**: the controller's a_c equals the true a_t (the proof of
  Theorem 1 has no term for w_a = m_L l (a_t - a_c)/m). The L1 / LMI bounds carry w_a as an
  input, so for them it is listed as carried, not required.

:func:`run_premises` returns each with its value, whether it held and the first time it
failed; :func:`certificate_verdict` turns them into ``certified`` and the text
"not applicable: PREMISE failed at t = ...".
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["run_premises", "certificate_verdict", "switch_jumps", "JUMP_TOL"]

#: Largest jump of d_xi [m/s^2] at a payload switch still counted as none (round-off).
JUMP_TOL = 1e-12


def switch_jumps(run, i: int, plant) -> list:
    """The jump of d_xi = F_w_xi/(m_Q + m_L) at each payload switch inside run i:
    ``[{"t": t_s, "jump": |F_w(t_s)| |1/m_before - 1/m_after|}]`` (F_w from the logged row at
    the switch, the masses from the schedule).

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    i : int
        Run index.
    plant : PlantParams

    Returns
    -------
    list of dict
    """
    res = run.result
    rows = res.valid_rows(i)
    t = res.t[:rows]
    fw = res.series("wind_force")[i, :rows, :3]
    sch = run.scenario.mass_schedule
    out = []
    for ts in sch.switch_times:
        if ts <= t[0] or ts > t[-1]:
            continue
        k = int(np.searchsorted(t, ts))
        m_b = plant.m_q + float(sch.at(np.array([ts - 1e-9]))[0])
        m_a = plant.m_q + float(sch.at(np.array([ts]))[0])
        out.append({"t": float(ts), "jump": float(np.linalg.norm(fw[min(k, rows - 1)])
                                                  * abs(1 / m_b - 1 / m_a))})
    return out


def _first_true(t, flags):
    idx = np.nonzero(flags)[0]
    return float(t[idx[0]]) if idx.size else None


def _a4_premise(run, i, plant, a4):
    jumps = switch_jumps(run, i, plant)
    bad = [j for j in jumps if j["jump"] > JUMP_TOL]
    t0 = float(run.result.t[0])
    if not a4["holds"]:
        return {"name": "Assumption 4 (|d_dot| <= E)", "holds": False, "t_fail": t0,
                "value": a4["why"].split(":")[0], "why": a4["why"], "switch_jumps": jumps}
    if bad:
        j = bad[0]
        return {"name": "Assumption 4 (|d_dot| <= E)", "holds": False, "t_fail": j["t"],
                "value": f"d_xi jumps by {j['jump']:.4g} m/s^2 at the payload switch",
                "why": "d = F_w/(m_Q + m_L) jumps where m_L does (an impulse in d_dot)",
                "switch_jumps": jumps}
    return {"name": "Assumption 4 (|d_dot| <= E)", "holds": True, "t_fail": None,
            "value": "no jump at the payload switches" if jumps else "no payload switch",
            "why": a4["why"] + ("; " + ("probabilistic E" if a4.get("in_probability") else
                                        "deterministic")), "switch_jumps": jumps}


def _saturation_premise(run, i):
    res = run.result
    rows = res.valid_rows(i)
    t = res.t[:rows]
    names = ("thrust", "tilt")
    try:
        sat = res.series("saturated")[i, :rows]
    except (KeyError, ValueError):
        sat = None
    try:
        steps = [int(v) for v in res.metric("saturated_steps")[i]]
    except (KeyError, ValueError):
        steps = [0, 0]
    val, t_fail = {}, None
    for j, nm in enumerate(names):
        tf = _first_true(t, sat[:, j] > 0) if sat is not None else None
        val[nm] = {"saturated_steps": steps[j], "first_t": tf}
        if steps[j] > 0 or tf is not None:
            cand = tf if tf is not None else float(t[0])
            t_fail = cand if t_fail is None else min(t_fail, cand)
    held = all(v["saturated_steps"] == 0 and v["first_t"] is None for v in val.values())
    return {"name": "no actuator limit active (thrust, tilt)", "holds": held,
            "t_fail": t_fail, "value": val,
            "why": "a binding limit replaces the commanded U of the error model"}


def run_premises(run, i: int, plant, a4: dict, accel: dict, accel_required: bool = True) -> list:
    """The premises of the module docstring on run i, each ``{"name", "holds", "value",
    "t_fail", "why"}`` (``t_fail`` the first time it failed, None when it held).

    Parameters
    ----------
    run : ScenarioRun
        The run (its scenario gives the wind, the schedule and the thrust model).
    i : int
        Row of the run in ``run.result``.
    plant : PlantParams
    a4 : dict
        Assumption 4 from the wind model (:func:`analysis.certificates.errors.assumption4`).
    accel : dict
        The a_c = a_t condition of the run (:func:`analysis.certificates.theorem1.accel_condition`).
    accel_required : bool
        True for Theorem 1 (the proof has no term for w_a); False for the L1 / LMI bounds,
        which carry w_a as an input (listed, always held).

    Returns
    -------
    list of dict
    """
    res = run.result
    tm = res.meta.get("thrust_model", getattr(run.scenario, "thrust_model", "commanded"))
    out = [_a4_premise(run, i, plant, a4),
           {"name": "thrust model: commanded U applied", "holds": tm == "commanded",
            "t_fail": None if tm == "commanded" else float(res.t[0]), "value": tm,
            "why": "with the body thrust model the attitude lag enters the translation"},
           _saturation_premise(run, i)]
    ac = accel
    out.append({"name": "predicted payload acceleration = true (a_c = a_t)",
                "holds": bool(ac["holds"]) if accel_required else True,
                "t_fail": ac.get("t_fail") if accel_required else None, "value": ac["value"],
                "threshold": ac["threshold"],
                "why": ("the proof of Theorem 1 has no term for w_a = m_L l (a_t - a_c)/m"
                        if accel_required else "carried by the bound as the input w_a "
                        "(not required)")})
    return out


def certificate_verdict(premises: list) -> dict:
    """``{"certified": all held, "text": "certified" or "not applicable: PREMISE failed at t
    = ..."}``; the failed premise named is the one that failed first (ties: list order).

    Parameters
    ----------
    premises : list of dict
        Each with ``name``, ``holds``, ``t_fail``.

    Returns
    -------
    dict
    """
    bad = [p for p in premises if not p["holds"]]
    if not bad:
        return {"certified": True, "text": "certified (every premise held on the run)"}
    first = min(bad, key=lambda p: (math.inf if p["t_fail"] is None else p["t_fail"]))
    tf = first["t_fail"]
    when = f"t = {tf:.4g} s" if tf is not None else "t unknown"
    n = len(bad) - 1
    more = "" if n == 0 else f" (and {n} more premise{'s' if n > 1 else ''})"
    return {"certified": False, "text": f"not applicable: {first['name']} failed at {when}"
                                        + more}
