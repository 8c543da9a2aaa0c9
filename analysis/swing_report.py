"""The stored swing-damping design (package data) and the data of the report chapter "Beyond
the paper" (:func:`report_data`).

The design (:func:`analysis.swing_box.tune_swing_box`, ~60 s) and the hover decay check
(:func:`analysis.swing.hover_decay`, ~15 s: a python-control linearisation of the 27-state
loop) are too slow for the report's budget, so both are stored in
``quadload/scenario_data/swing_design.json``, written by ``quadload tune --objective swing --out
FILE.json`` (:func:`write_design`); ``tests/test_swing_report.py`` checks that a fresh synthesis
equals the stored one. The scenario comparison and a small Monte Carlo are run live.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

__all__ = ["DESIGN_PATH", "design_data", "write_design", "load_design", "report_data",
           "montecarlo_pair", "certificate_data", "CERT_RUNS", "percentile_supported",
           "supported_percentiles"]

import quadload

#: the stored design (package data)
DESIGN_PATH = Path(quadload.__file__).resolve().parent / "scenario_data" / "swing_design.json"
#: points kept of the hover decay curves in the stored design
_DECAY_POINTS = 301


def _plain(obj):
    """JSON-safe copy: arrays to lists, numpy scalars to floats, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


#: the runs the stored certificate is computed on: label -> (m_L, l, m_hat0, W20, rolloff_tau,
#: wind seed, horizon [s]); the first two are the stress runs of tests/test_swing_bounds.py,
#: each seed the most stressing (largest simulated peak against the bound) of three
CERT_RUNS = {"stress: m_L 2.5 kg, l 2 m, m_hat0 0.2 kg, W20 15 m/s smoothed":
             (2.5, 2.0, 0.2, 15.0, 0.5, 3, 8.0),
             "stress: m_L 0.2 kg, l 2 m, m_hat0 2.5 kg, W20 15 m/s smoothed":
             (0.2, 2.0, 2.5, 15.0, 0.5, 6, 8.0),
             "hover-to-helix: m_L 1.5 kg, l 1.5 m, Dryden W20 10 m/s (Scenario 1's)":
             (1.5, 1.5, None, 10.0, 0.0, 1, 8.0)}


def certificate_data() -> list:
    """:func:`analysis.swing_bounds.swing_check` on the runs of :data:`CERT_RUNS` (Scenario 1's
    helix, the controller ``swing_damping``): per run the label, ``holds`` and the x/y axes
    (bounds, simulated peaks, position and swing error bounds)."""
    from quadload.controllers import make_controller
    from quadload.params import PlantParams, WindParams
    from quadload.scenarios import builtin_scenario, run_scenario
    from quadload.trajectory import MassSchedule

    from .swing_bounds import swing_check

    out = []
    for label, (m, l, mh0, w20, tau, seed, tf) in CERT_RUNS.items():
        ctrl = make_controller("swing_damping", m_hat0=mh0)
        sc = builtin_scenario(1).with_overrides(
            controllers={"c": ctrl}, plant=PlantParams(m_l=m, l=l),
            mass_schedule=MassSchedule(times=(0.0,), masses=(m,)),
            wind=WindParams(w20=w20, rolloff_tau=tau), seed=seed, t_final=tf, log_every=2,
            window=(0.0, tf))
        c = swing_check(run_scenario(sc), 0, ctrl, sc.plant)
        keep = ("l1_bound", "bound", "simulated_peak", "reachable_peak", "l1_ultimate_bound",
                "holds", "inputs", "position_error_bound_m", "position_error_simulated_m",
                "swing_error_bound_rad", "swing_error_simulated_rad")
        out.append({"label": label, "holds": c["holds"], "status": c["status"],
                    "certified_for": c["certified_for"],
                    "axes": {ax: {k: c["axes"][ax][k] for k in keep} for ax in ("x", "y")}})
    return out


def design_data(tune: dict | None = None, decay: dict | None = None,
                certificate: list | None = None) -> dict:
    """The design as stored: :func:`~analysis.swing.tune_swing` (gains, reduced-model and
    full-loop poles at every vertex, damping per corner, the paper's law at the same corners)
    :func:`~analysis.swing.hover_decay` (numbers, and its curves on ``_DECAY_POINTS``
    points) and :func:`certificate_data`, each computed when None (~60 s).

    Returns
    -------
    dict
        ``{"generator", "tune", "decay", "certificate"}``, JSON-safe.
    """
    from .swing import hover_decay
    from .swing_box import tune_swing_box

    tune = tune_swing_box() if tune is None else tune
    decay = hover_decay() if decay is None else decay
    certificate = certificate_data() if certificate is None else certificate
    d = dict(decay)
    k = np.unique(np.linspace(0, len(d["t"]) - 1, _DECAY_POINTS).round().astype(int))
    for key in ("t", "beta", "beta_linear"):
        d[key] = np.asarray(d[key])[k]
    return _plain({"generator": "quadload tune --objective swing --out "
                                "quadload/scenario_data/swing_design.json",
                   "tune": tune, "decay": d, "certificate": certificate})


def write_design(path, tune: dict | None = None, decay: dict | None = None,
                 certificate: list | None = None) -> dict:
    """Write :func:`design_data` to ``path`` atomically; returns it."""
    from quadload.io import atomic_path

    data = design_data(tune, decay, certificate)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1) + "\n")
    return data


def load_design(path=None) -> dict:
    """The stored design (``DESIGN_PATH`` unless ``path``).

    Example
    -------
    >>> load_design()["tune"]["gains"]["x"]["k_rate"]
    -2.0
    """
    return json.loads(Path(DESIGN_PATH if path is None else path).read_text())


def montecarlo_pair(seed: int = 1, runs: int = 256, t_final: float | None = None,
                    window=None, controllers=("designed", "swing_damping")) -> dict:
    """The Monte Carlo of the comparison for each controller: Scenario 3, ``vary = wind,
    payload, cable, w20`` with the default ranges (m_L 0.2-2.5 kg, l 0.5-2 m, W20 5-15 m/s), the
    same seed, hence the same draws; what ``quadload montecarlo --scenario 3 --vary
    wind,payload,cable,w20 --controller C --seed S --runs N`` gives.

    Returns
    -------
    dict
        ``{controller: statistics}`` (:func:`analysis.montecarlo.statistics`, with ``study``
        and ``command``).
    """
    from .montecarlo import Study, run_study, statistics

    out = {}
    for c in controllers:
        st = Study(scenario=3, controller=c, runs=runs, seed=seed, t_final=t_final,
                   window=None if window is None else tuple(window),
                   vary=("wind", "payload", "cable", "w20"))
        s = statistics(st, run_study(st))
        s["study"] = json.loads(st.key())
        s["command"] = (f"quadload montecarlo --scenario 3 --vary wind,payload,cable,w20 "
                        f"--controller {c} --seed {seed} --runs {runs}"
                        + (f" --t-final {t_final:g}" if t_final is not None else "")
                        + (f" --window {window[0]:g} {window[1]:g}" if window else ""))
        out[c] = s
    return out


def percentile_supported(p: float, n: int) -> bool:
    """Whether ``n`` draws support printing the ``p``-th percentile: at least one draw lies
    above it, ``n (1 - p/100) >= 1`` (the 99th needs 100 draws, the 90th 10); the maximum
    (p = 100) and the median always are (for ``n >= 1``).

    Parameters
    ----------
    p : float
        Percentile in [0, 100].
    n : int
        Finished draws.

    Returns
    -------
    bool
    """
    if n < 1:
        return False
    return p >= 100 or p <= 50 or n * (1.0 - p / 100.0) >= 1.0 - 1e-9


def supported_percentiles(stats: dict) -> dict:
    """A Monte Carlo's statistics (:func:`analysis.montecarlo.statistics`) with every percentile
    its finished draws do not support (:func:`percentile_supported`) set to None (printed
    "n/a"), and ``percentiles["unsupported"]`` listing them."""
    pc = dict(stats["percentiles"])
    n = int(pc.get("finished", 0))
    dropped = set()
    for key, v in list(pc.items()):
        if isinstance(v, dict):
            keep = {}
            for q, x in v.items():
                p = 100.0 if q == "max" else float(q[1:])
                if percentile_supported(p, n):
                    keep[q] = x
                else:
                    keep[q] = None
                    dropped.add(q)
            pc[key] = keep
    pc["unsupported"] = sorted(dropped)
    return {**stats, "percentiles": pc}


def report_data(seed: int = 1, runs: int = 10, quick: bool = True) -> dict:
    """Everything the chapter "Beyond the paper" shows, as plain data
    (:func:`analysis.swing.chapter`: title, paragraphs, tables with units, figures as
    functions), plus ``timing_s``.

    Parameters
    ----------
    seed : int
        Base seed of the Monte Carlo.
    runs : int
        Monte Carlo runs per controller (the chapter says how many).
    quick : bool
        Monte Carlo on a 20-s horizon with the window [10, 20] s (the default report);
        False: Scenario 3's 40 s and window.

    Returns
    -------
    dict
        The chapter's data; the design and the hover decay come from the stored design
        (:func:`load_design`), the Scenario 1-3 comparison and the Monte Carlo are run.

    Example
    -------
    >>> d = report_data(runs=2)  # doctest: +SKIP
    >>> d["title"]  # doctest: +SKIP
    'Beyond the paper: a swing-damping controller'
    """
    from .swing import chapter
    from .swing_compare import compare_scenarios

    t0 = time.perf_counter()
    design = load_design()
    t1 = time.perf_counter()
    scen = compare_scenarios()
    for v in scen.values():
        v.pop("result", None)
    t2 = time.perf_counter()
    mc = montecarlo_pair(seed, runs, 20.0 if quick else None, (10.0, 20.0) if quick else None)
    mc = {c: supported_percentiles(st) for c, st in mc.items()}  # only what the draws support
    t3 = time.perf_counter()
    data = chapter(tune=design["tune"], scenarios=scen, montecarlo=mc, decay=design["decay"],
                   certificate=design["certificate"])
    data["timing_s"] = {"design": t1 - t0, "scenarios": t2 - t1, "montecarlo": t3 - t2,
                        "total": time.perf_counter() - t0}
    data["data"] = {"scenarios": scen, "montecarlo": mc}
    return data
