"""Theorem 1 of the paper: the gain conditions, the constants a and b, the ultimate bound 2b/a,
and the error e(t) and V(t) of a simulated run against them.

ERRATA: the error of Theorem 1 contains ``m_tilde^2 / (gamma_1 (m_Q + m_L))`` (the square, as V
requires), and K = (U_bar + l a)^T (U_bar + l a) / (m_Q + m_L) varies along a run: ``a`` takes the
lower bound K_min (it enters a through ``K (gamma - 1)/2``), ``b`` the upper bound K_max.

E_w_xi, E_w_eta (Assumption 4, bounds of |d_dot|): the filters are driven by white noise, so in
continuous time d has no bounded derivative; at a step dt the sampled increments give
``max |Delta d| / dt``, which grows like dt^(-1/2). :func:`disturbance_rate_bounds` reports it at
the run's step and at coarser steps, so the dependence is visible.
"""

from __future__ import annotations

import math

import numpy as np

from quadload.params import Gains, PlantParams, WindParams
from quadload.simulate import SimResult
from quadload.wind import generate, wind_force

__all__ = ["theorem_M", "conditions", "bound_constants", "K_series", "error_series",
           "disturbance_rate_bounds", "empirical_check", "theorem_summary", "print_summary"]


def theorem_M(plant: PlantParams, m_l: float | None = None) -> float:
    """M = 1 + 1 / (2 (m_Q + m_L)) of Theorem 1."""
    m = plant.m_q + (plant.m_l if m_l is None else m_l)
    return 1.0 + 1.0 / (2.0 * m)


def conditions(gains: Gains, plant: PlantParams, m_l_max: float | None = None) -> list:
    """Theorem 1's conditions, each with its value, threshold, verdict and margin.

    ``k1i > 1/2``, ``k2i > 1/2``, ``k3i > M``, ``k4i > 1`` (i = 1, 2, 3) and
    ``gamma = gamma2/gamma1 > 1``. M is evaluated at the smallest total mass (the payload at its
    lightest is the worst case for k3 > M); with ``m_l_max`` None the plant's payload is used.
    """
    M = theorem_M(plant, m_l_max)
    out = []
    for name, vals, thr in (("k1", gains.k1, 0.5), ("k2", gains.k2, 0.5), ("k3", gains.k3, M),
                            ("k4", gains.k4, 1.0)):
        for i, v in enumerate(vals):
            out.append({"name": f"{name}[{i}] > {'M' if name == 'k3' else thr}", "value": v,
                        "threshold": thr, "holds": bool(v > thr), "margin": v - thr})
    gam = gains.gamma2 / gains.gamma1
    out.append({"name": "gamma = gamma2/gamma1 > 1", "value": gam, "threshold": 1.0,
                "holds": bool(gam > 1.0), "margin": gam - 1.0})
    return out


def bound_constants(gains: Gains, plant: PlantParams, K_min: float, K_max: float,
                    E_xi: float, E_eta: float, m_l: float | None = None) -> dict:
    """a, b and the ultimate bound 2b/a of Theorem 1.

    ``a = min_i min{c1i, c2i, k1i - 1/2, k2i - 1/2, k3i - M, k4i - 1, K_min (gamma - 1)/2}``,
    ``b = K_max gamma m_L^2 / 2 + E_xi^2 / 2 + E_eta^2 / 2``. ``bound`` is 2b/a (on e), ``b/a``
    the bound on V. ``a <= 0`` (a condition fails) gives ``bound = inf``.

    Examples
    --------
    >>> c = bound_constants(Gains(), PlantParams(), 29.0, 30.0, 1.0, 1.0)
    >>> round(c["a"], 3)
    0.5
    """
    m_l = plant.m_l if m_l is None else m_l
    M = theorem_M(plant, m_l)
    gam = gains.gamma2 / gains.gamma1
    terms = {"c1": min(gains.c1), "c2": min(gains.c2), "k1 - 1/2": min(gains.k1) - 0.5,
             "k2 - 1/2": min(gains.k2) - 0.5, "k3 - M": min(gains.k3) - M,
             "k4 - 1": min(gains.k4) - 1.0, "K (gamma - 1)/2": K_min * (gam - 1.0) / 2.0}
    a = min(terms.values())
    b = K_max * gam * m_l**2 / 2.0 + E_xi**2 / 2.0 + E_eta**2 / 2.0
    limiting = min(terms, key=terms.get)
    return {"a": a, "b": b, "bound": (2 * b / a) if a > 0 else math.inf,
            "V_bound": (b / a) if a > 0 else math.inf, "a_terms": terms, "a_limited_by": limiting,
            "M": M, "gamma": gam}


def K_series(res: SimResult, i: int, plant: PlantParams) -> np.ndarray:
    """K(t) = |U_bar + l a|^2 / (m_Q + m_L(t)) along run i (from the logged U_bar + l a)."""
    rows = res.valid_rows(i)
    w = res.series("ubar_la")[i, :rows]
    m = plant.m_q + res.series("m_l")[i, :rows, 0]
    return np.sum(w**2, axis=1) / m


def error_series(res: SimResult, i: int, plant: PlantParams, gains: Gains) -> dict:
    """Theorem 1's error e(t) and V(t) = e/2 along run i, with its parts.

    ``e = |e_xi1|^2 + |e_xi2|^2 + |e_eta1|^2 + |e_eta2|^2 + m_tilde^2/(gamma1 (m_Q + m_L))
    + |d_tilde_xi|^2 + |d_tilde_eta|^2`` with d_xi = F_w_xi/(m_Q + m_L), d_eta = I^-1 tau_w.
    """
    rows = res.valid_rows(i)
    s = lambda n: res.series(n)[i, :rows]  # noqa: E731
    m = plant.m_q + s("m_l")[:, 0]
    fw = s("wind_force")
    d_xi = fw[:, :3] / m[:, None]
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    parts = {
        "e_xi1": np.sum(s("e_xi1") ** 2, 1), "e_xi2": np.sum(s("e_xi2") ** 2, 1),
        "e_eta1": np.sum(s("e_eta1") ** 2, 1), "e_eta2": np.sum(s("e_eta2") ** 2, 1),
        "m_tilde": (s("m_l")[:, 0] - s("m_hat")[:, 0]) ** 2 / (gains.gamma1 * m),
        "d_tilde_xi": np.sum((d_xi - s("d_hat_xi")) ** 2, 1),
        "d_tilde_eta": np.sum((d_eta - s("d_hat_eta")) ** 2, 1),
    }
    e = sum(parts.values())
    return {"t": res.t[:rows], "e": e, "V": e / 2.0, "parts": parts}


def disturbance_rate_bounds(wind: WindParams | None, plant: PlantParams, dt: float, t_final: float,
                            seed: int, m_l_min: float | None = None, factors=(1, 10, 100)) -> dict:
    """sup |d_dot| of the run's wind (same seed, same draws as the simulator) at step dt and at
    coarser steps (the series subsampled by ``factors``): E_xi, E_eta [per s^3, rad/s^3], the
    norms Theorem 1 uses, and ``xi_axes``/``eta_axes``, the per-axis bounds the LMIs use."""
    if wind is None or (wind.w20 == 0 and wind.mean_wind == 0):
        return {"xi": 0.0, "eta": 0.0, "xi_axes": np.zeros(3), "eta_axes": np.zeros(3),
                "by_step": {}}
    n = int(round(t_final / dt)) + 1
    gust = generate(wind, n, dt, seed)
    fw = wind_force(gust, wind)
    m = plant.m_q + (plant.m_l if m_l_min is None else m_l_min)
    d_xi = fw[:, :3] / m
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    by = {}
    for f in factors:
        h = dt * f
        ex = np.linalg.norm(np.diff(d_xi[::f], axis=0), axis=1).max() / h
        ee = np.linalg.norm(np.diff(d_eta[::f], axis=0), axis=1).max() / h
        by[f"{h:g}"] = {"xi": float(ex), "eta": float(ee)}
    first = by[f"{dt:g}"]
    return {"xi": first["xi"], "eta": first["eta"], "by_step": by,
            "xi_axes": np.abs(np.diff(d_xi, axis=0)).max(axis=0) / dt,
            "eta_axes": np.abs(np.diff(d_eta, axis=0)).max(axis=0) / dt,
            "note": "white-noise-driven filters: sup|d_dot| grows like dt^(-1/2); "
                    "the bound is only meaningful at a stated step"}


def empirical_check(t, e, bound) -> dict:
    """The first time t' after which e(t) stays at or below the bound, and max e after it."""
    above = np.nonzero(e > bound)[0]
    if above.size == 0:
        k = 0
    elif above[-1] == e.size - 1:
        return {"t_prime": None, "max_e_after_t_prime": None, "holds_at_end": False,
                "max_e": float(e.max())}
    else:
        k = above[-1] + 1
    return {"t_prime": float(t[k]), "max_e_after_t_prime": float(e[k:].max()),
            "holds_at_end": True, "max_e": float(e.max())}


def theorem_summary(gains: Gains | None = None, scenario: int = 3, t_final: float | None = None,
                    seed: int | None = None, run=None) -> dict:
    """Everything ``quadload theorem --json`` reports: conditions, a, b, 2b/a with K and E
    taken from a run of ``scenario`` (designed controller) with ``gains``."""
    from quadload.scenarios import builtin_scenario, run_scenario

    gains = gains or Gains()
    sc = builtin_scenario(scenario)
    name = "designed" if "designed" in sc.controllers else list(sc.controllers)[0]
    sc = sc.with_overrides(controllers={name: sc.controllers[name].replace(gains=gains)})
    if seed is not None:
        sc = sc.with_overrides(seed=seed)
    if run is None:
        run = run_scenario(sc, t_final=t_final)
    res = run.result
    plant = sc.plant
    masses = sc.mass_schedule.masses
    conds = conditions(gains, plant, m_l_max=min(masses))
    Ks = K_series(res, 0, plant)
    tf = res.meta["t_final"]
    E = disturbance_rate_bounds(sc.wind, plant, sc.dt, tf, run.seeds[0], m_l_min=min(masses))
    consts = bound_constants(gains, plant, float(Ks.min()), float(Ks.max()), E["xi"], E["eta"],
                             m_l=max(masses))
    es = error_series(res, 0, plant, gains)
    emp = empirical_check(es["t"], es["e"], consts["bound"])
    return {
        "satisfied": all(c["holds"] for c in conds),
        "conditions": conds,
        "a": consts["a"], "b": consts["b"], "bound": consts["bound"],
        "V_bound": consts["V_bound"], "a_limited_by": consts["a_limited_by"],
        "a_terms": consts["a_terms"], "M": consts["M"], "gamma": consts["gamma"],
        "K": {"min": float(Ks.min()), "max": float(Ks.max()),
              "source": f"scenario {scenario} run, designed controller, seed {run.seeds[0]}"},
        "E": {"xi": E["xi"], "eta": E["eta"], "by_step": E["by_step"],
              "xi_axes": [float(v) for v in E["xi_axes"]],
              "eta_axes": [float(v) for v in E["eta_axes"]],
              "note": E.get("note", ""), "dt_s": sc.dt},
        "m_l_used_in_b": max(masses),
        "empirical": {**emp, "bound": consts["bound"],
                      "status": res.reason(0)},
        "series": {"t": es["t"][::10].tolist(), "e": es["e"][::10].tolist()},
        "gains": gains.to_dict(),
    }


def print_summary(out) -> None:
    print(f"Theorem 1: conditions {'satisfied' if out['satisfied'] else 'NOT satisfied'}")
    for c in out["conditions"]:
        print(f"  [{'ok' if c['holds'] else 'FAIL'}] {c['name']:<28} value {c['value']:.4g}  "
              f"margin {c['margin']:+.4g}")
    print(f"  K in [{out['K']['min']:.4g}, {out['K']['max']:.4g}] (from {out['K']['source']})")
    print(f"  E_xi = {out['E']['xi']:.4g}, E_eta = {out['E']['eta']:.4g} at dt = "
          f"{out['E']['dt_s']:g} s ({out['E']['note']})")
    print(f"  a = {out['a']:.4g} (limited by {out['a_limited_by']}), b = {out['b']:.4g}, "
          f"2b/a = {out['bound']:.4g}")
    emp = out["empirical"]
    if emp["t_prime"] is None:
        print(f"  e(t) exceeds 2b/a at the end of the run (max e = {emp['max_e']:.4g})")
    else:
        print(f"  e(t) <= 2b/a from t' = {emp['t_prime']:.3g} s on; max e after t' = "
              f"{emp['max_e_after_t_prime']:.4g} (max e overall {emp['max_e']:.4g})")
