"""The stored swing-damping design (package data) and the data of the report chapter "Beyond
the paper" (:func:`report_data`).

The design (:func:`analysis.design.swing_box.tune_swing_box`) and the hover decay check
(:func:`analysis.design.swing.hover_decay`: a python-control linearisation of the 27-state
loop) are too slow for the report's budget, so both are stored in
``quadload/scenario_data/swing_design.json``, written by ``quadload tune --objective swing --out
FILE.json`` (:func:`write_design`); ``tests/test_swing_report.py`` checks that a fresh synthesis
equals the stored one. The scenario comparison and a small Monte Carlo are run live.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["DESIGN_PATH", "design_data", "write_design", "load_design",
           "certificate_data", "CERT_RUNS"]

import quadload
from analysis.certificates.swing import swing_check
from analysis.design.swing import hover_decay
from analysis.design.swing_box import tune_swing_box
from quadload.controllers import make_controller
from quadload.io import atomic_path
from quadload.params import PlantParams, WindParams
from quadload.records import jsonable
from quadload.scenarios import builtin_scenario, run_scenario
from quadload.trajectory import MassSchedule

#: the stored design (package data)
DESIGN_PATH = Path(quadload.__file__).resolve().parent / "scenario_data" / "swing_design.json"
#: points kept of the hover decay curves in the stored design
_DECAY_POINTS = 301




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
    """:func:`analysis.certificates.swing.swing_check` on the runs of :data:`CERT_RUNS`
    (Scenario 1's helix, the controller ``swing_damping``): per run the label, ``holds`` and the
    x/y axes (bounds, simulated peaks, position and swing error bounds).

    Returns
    -------
    list of dict
    """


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
    """The design as stored: :func:`~analysis.design.swing.tune_swing` (gains, reduced-model and
    full-loop poles at every vertex, damping per corner, the paper's law at the same corners)
    :func:`~analysis.design.swing.hover_decay` (numbers, and its curves on ``_DECAY_POINTS``
    points) and :func:`certificate_data`, each computed when None.

    Returns
    -------
    dict
        ``{"generator", "tune", "decay", "certificate"}``, JSON-safe.

    Parameters
    ----------
    tune : dict, optional
        A :func:`~analysis.design.swing_box.tune_swing_box` record.
    decay : dict, optional
        A :func:`~analysis.design.swing.hover_decay` result.
    certificate : list, optional
        A :func:`certificate_data` result.
    """

    tune = tune_swing_box() if tune is None else tune
    decay = hover_decay() if decay is None else decay
    certificate = certificate_data() if certificate is None else certificate
    d = dict(decay)
    k = np.unique(np.linspace(0, len(d["t"]) - 1, _DECAY_POINTS).round().astype(int))
    for key in ("t", "beta", "beta_linear"):
        d[key] = np.asarray(d[key])[k]
    return jsonable({"generator": "quadload tune --objective swing --out "
                                "quadload/scenario_data/swing_design.json",
                   "tune": tune, "decay": d, "certificate": certificate})


def write_design(path, tune: dict | None = None, decay: dict | None = None,
                 certificate: list | None = None) -> dict:
    """Write :func:`design_data` to ``path`` atomically; returns it.

    Parameters
    ----------
    path : path-like
    tune, decay, certificate : optional
        As in :func:`design_data`.

    Returns
    -------
    dict
        The design written.
    """

    data = design_data(tune, decay, certificate)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1) + "\n")
    return data


def load_design(path=None) -> dict:
    """The stored design (``DESIGN_PATH`` unless ``path``).

    Parameters
    ----------
    path : path-like, optional

    Returns
    -------
    dict

    Example
    -------
    >>> load_design()["tune"]["gains"]["x"]["k_rate"]
    -2.0
    """
    return json.loads(Path(DESIGN_PATH if path is None else path).read_text())
