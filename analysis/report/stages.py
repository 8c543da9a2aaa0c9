"""The report's computing stages: each returns the results its chapters are made from.

:func:`analysis.report.build_report` runs them (model, wind, scenarios; Theorem 1, tuning and
loops come from their own modules) and keeps the results, so the document can be re-rendered
without recomputing.
"""

from __future__ import annotations

import math
import time

import numpy as np

from analysis.study.claims import check_claims, scenario_json
from quadload.params import Gains, PlantParams, WindParams

__all__ = ["stage_model", "stage_wind", "stage_scenarios", "stage_reproduction", "apply_config",
           "stage_loop_response"]


def stage_model(plant: PlantParams):
    """The model stage: the energy drift of an open-loop run under constant thrust (10 s).

    Parameters
    ----------
    plant : PlantParams

    Returns
    -------
    dict
        ``t``, ``drift`` (relative drift of ``E - U . xi``), ``max_drift``, ``swing_wn``, ``q``.
    """
    from quadload.controllers import make_controller
    from quadload.dynamics import mechanical_energy
    from quadload.simulate import simulate

    q0 = np.array([0, 0, 0, 0.6, -0.4, 0.1, -0.2, 0.3])
    qd0 = np.array([0.5, -0.3, 0.2, 0.8, -1.1, 0.1, 0.05, -0.5])
    u = np.array([0.0, 0.0, plant.m_total * plant.g])
    r = simulate(make_controller("open_loop", open_loop_thrust=u), plant=plant, t_final=10.0,
                 dt=1e-3, q0=q0, qd0=qd0, log_every=10)
    q, qd = r.series("q")[0], r.series("qd")[0]
    E = mechanical_energy(q, qd, plant) - q[:, :3] @ u
    drift = (E - E[0]) / abs(E[0])
    return {"t": r.t, "drift": drift, "max_drift": float(np.abs(drift).max()),
            "swing_wn": plant.swing_frequency(), "q": q}


def stage_wind(wind: WindParams, quick: bool):
    """The wind stage: intensities, scales, filter mismatch, sample statistics and PSD checks.

    Parameters
    ----------
    wind : WindParams
    quick : bool
        Fewer and shorter sample series.

    Returns
    -------
    dict
        ``sigma``, ``L``, ``mismatch``, ``samples`` (per step and filter form), ``psd`` (per
        step).
    """
    from analysis.linear.spectra import filter_mismatch, psd_check, sample_variance_band
    from quadload.wind import generate, turbulence_intensities, turbulence_scales

    su, sv, sw = turbulence_intensities(wind.altitude, wind.w20, wind.low_altitude)
    lu, lv, lw = turbulence_scales(wind.altitude, wind.scales, wind.low_altitude)
    out = {"sigma": (su, sv, sw), "L": (lu, lv, lw), "mismatch": filter_mismatch(wind, "paper"),
           "samples": {}, "psd": {}}
    n, batch = (2**15, 4) if quick else (2**17, 8)
    for dt in (1e-3, 1e-2):
        for form in ("exact", "paper"):
            w = wind.replace(form=form)
            x = generate(w, n, dt, seed=7, batch=batch)
            band = sample_variance_band(w, dt, n, batch=batch)
            out["samples"][(dt, form)] = {
                k: {"std": float(np.sqrt(x[:, :, i].var(axis=1).mean())),
                    "sigma": math.sqrt(band[k]["variance"]),
                    "band_std": (math.sqrt(max(band[k]["band"][0], 0)),
                                 math.sqrt(band[k]["band"][1]))}
                for i, k in enumerate("uvwpqr")}
        out["psd"][dt] = psd_check(wind, dt, n=n, batch=batch, seed=3)
    return out


def stage_scenarios(cfg: dict, seed: int, runs: int, t_final, log):
    """Every built-in scenario on ``runs`` wind seeds from ``seed`` (a windless scenario is
    deterministic and runs once), under the paper's reading of Eq. (6) and with body thrust;
    the runs, their JSON (:func:`analysis.study.claims.scenario_json`) and the claims, and the
    swing-damping controller flown on the same seeds (``"swing_damping"``).

    Parameters
    ----------
    cfg : dict or None
        The report config's tables.
    seed : int
        Base wind seed.
    runs : int
        Seeds per scenario.
    t_final : float or None
        A shorter horizon [s].
    log : callable
        ``log(text)``, progress lines.

    Returns
    -------
    dict
        Per scenario number: ``run``, ``json``, ``body_claims``, ``body_json``, and
        ``swing_damping``.
    """
    from quadload.controllers import make_controller
    from quadload.scenarios import builtin_scenario, run_scenario

    out = {}
    for n in (1, 2, 3):
        sc = apply_config(builtin_scenario(n), cfg).with_overrides(seed=seed)
        t0 = time.perf_counter()
        k = runs if sc.wind is not None else 1  # windless: deterministic, one run stands for all
        run = run_scenario(sc, runs=k, t_final=t_final)
        js = scenario_json(run)
        body = run_scenario(sc, runs=k, t_final=t_final, thrust_model="body")
        # the swing-damping controller of "Beyond the paper" on the same seeds, for the swing
        # histories of every controller (not part of the paper's claims)
        sd = run_scenario(sc.with_overrides(
            controllers={"swing_damping": make_controller("swing_damping")}), runs=k,
            t_final=t_final)
        out[n] = {"run": run, "json": js, "body_claims": check_claims(body),
                  "body_json": scenario_json(body), "swing_damping": sd}
        k_s = len(run.seeds)
        log(f"  scenario {n}: {k_s} seed{'' if k_s == 1 else 's'} x {len(run.names)} controllers "
            f"({time.perf_counter() - t0:.1f} s)")
    return out


def stage_reproduction(seed: int, runs: int, t_final, log, reuse=(), tuning_seeds=None,
                       tuning_readings=None):
    """The reproduction study (:func:`analysis.study.reproduce.reproduce`) on the built-in scenarios
    under the built-in readings; the report's ``config`` does not apply to it (the scenario
    runs are reused for the reading ``project`` only where they ran exactly its setup);
    ``tuning_seeds``, ``tuning_readings``: training seeds of the baselines' tuning and the
    readings tuned under (the quick preview uses 2 and the first reading only).

    Parameters
    ----------
    seed : int
        Base seed.
    runs : int
        Seeds per setup.
    t_final : float or None
        A shorter horizon [s].
    log : callable
        ``log(text)``, progress lines.
    reuse : sequence
        Scenario runs to reuse.
    tuning_seeds : int, optional
        Training seeds of the baselines' tuning.
    tuning_readings : sequence of str, optional
        Readings tuned under.

    Returns
    -------
    ReproductionRecord
        The study's record.
    """
    from analysis.study.reproduce import reproduce

    t0 = time.perf_counter()
    out = reproduce(runs=runs, seed=seed, t_final=t_final, log=log, reuse=reuse,
                    tuning_seeds=tuning_seeds, tuning_readings=tuning_readings)
    log(f"  reproduction: {len(out['readings'])} readings x {runs} seeds "
        f"({time.perf_counter() - t0:.1f} s)")
    return out


def apply_config(sc, cfg):
    """The scenario ``sc`` with a report config's ``[plant]``, ``[wind]`` and ``[gains]`` applied.

    Gains reach only the controllers with a ``gains`` field; the others are named in the
    scenario's assumptions.

    Parameters
    ----------
    sc : Scenario
    cfg : dict or None
        The report config's tables.

    Returns
    -------
    Scenario
    """
    if not cfg:
        return sc
    kw = {}
    if "plant" in cfg:
        kw["plant"] = PlantParams.from_dict({**sc.plant.to_dict(), **cfg["plant"]},
                                            source="report config [plant]")
    if "wind" in cfg and sc.wind is not None:
        kw["wind"] = WindParams.from_dict({**sc.wind.to_dict(), **cfg["wind"]},
                                          source="report config [wind]")
    if "gains" in cfg:
        g = Gains.from_dict({**Gains().to_dict(), **cfg["gains"]}, source="report config [gains]")
        from analysis.study.montecarlo import has_gains

        kw["controllers"] = {n: c.replace(gains=g) if has_gains(c) else c
                             for n, c in sc.controllers.items()}
        kept = sorted(n for n, c in sc.controllers.items() if not has_gains(c))
        if kept:  # users' controllers (and open_loop) have no Gains to set: say so
            kw["assumptions"] = tuple(sc.assumptions) + (
                f"report config [gains] not applied to {', '.join(kept)}: no gains field "
                "(user or open-loop controller); run with its own parameters",)
    return sc.with_overrides(**kw)


def stage_loop_response(Pl, Kl, omega=None) -> dict:
    """The loop transfer L(j omega) with the loop broken at each actuator channel (the others
    closed), on a log grid: the record the Bode, Nyquist and sensitivity figures are drawn
    from.

    Parameters
    ----------
    Pl, Kl : control.StateSpace
        The linearised plant and controller of :func:`analysis.linear.loops.loops_summary`.
    omega : array or None
        Frequencies [rad/s] (default 600 points from 0.01 to 1000 rad/s).

    Returns
    -------
    dict
        ``{"omega_rad_s": [...], "channels": {name: {"re": [...], "im": [...]}}}``.
    """
    import control

    from analysis.linear.loops import U_NAMES, loop_transfer

    om = np.logspace(-2, 3, 600) if omega is None else np.asarray(omega, float)
    ch = {}
    for k, name in enumerate(U_NAMES):
        r = np.asarray(control.frequency_response(loop_transfer(Pl, Kl, k), om).complex)
        r = r.reshape(-1)
        ch[name] = {"re": r.real.tolist(), "im": r.imag.tolist()}
    return {"omega_rad_s": om.tolist(), "channels": ch}
