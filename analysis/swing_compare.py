"""The swing-damping controller against the paper's on Scenarios 1-3 and on a Monte Carlo over
payload mass, cable length and wind intensity.

Monte Carlo: run ``i`` of base seed ``s`` draws ``m_L ~ U(m_l_range)``, ``l ~ U(l_range)``,
``W20 ~ U(w20_range)`` from ``default_rng([s, i, 3])`` and uses wind seed ``s + i``; both
controllers fly the same draw (Scenario 3's helix, horizon and window; the payload constant at
the drawn m_L, the controller's initial mass estimate the drawn m_L). A diverged run enters the
table as a divergence (status, time, reason), never as a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MonteCarloSpec", "draw", "run_montecarlo", "percentiles", "compare_scenarios",
           "PAPER", "SWING"]

PAPER = "designed"
SWING = "swing_damping"


@dataclass(frozen=True)
class MonteCarloSpec:
    """The Monte Carlo of the comparison (defaults: the issue's ranges)."""

    runs: int = 256
    seed: int = 1
    m_l_range: tuple = (0.2, 2.5)
    l_range: tuple = (0.5, 2.0)
    w20_range: tuple = (5.0, 15.0)
    t_final: float = 40.0
    window: tuple = (10.0, 40.0)
    dt: float = 1e-3

    def __post_init__(self):
        if isinstance(self.runs, bool) or int(self.runs) != self.runs or self.runs < 1:
            raise ValueError(f"runs={self.runs!r} is out of range; valid range: integers >= 1")
        for name in ("m_l_range", "l_range", "w20_range"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi < math.inf):
                raise ValueError(f"{name}={[lo, hi]!r} is out of range; valid: 0 < low <= high")
        if not self.t_final > 0:
            raise ValueError(f"t_final={self.t_final!r} is out of range; valid range: (0, inf)")


def draw(spec: MonteCarloSpec, i: int) -> tuple:
    """(m_L [kg], l [m], W20 [m/s], wind seed) of run ``i``."""
    rng = np.random.default_rng([spec.seed, i, 3])
    m = rng.uniform(*spec.m_l_range)
    l = rng.uniform(*spec.l_range)
    w = rng.uniform(*spec.w20_range)
    return float(m), float(l), float(w), spec.seed + i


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


def run_montecarlo(spec: MonteCarloSpec | None = None, controllers=(PAPER, SWING),
                   progress=None) -> dict:
    """Every run of ``spec`` for each controller: ``{"draws": [...], "runs": {name: [...]}}``.

    Example
    -------
    >>> out = run_montecarlo(MonteCarloSpec(runs=1, t_final=0.5, window=(0, 0.5)))  # doctest: +SKIP
    """
    from quadload.controllers import make_controller
    from quadload.params import PlantParams, WindParams
    from quadload.simulate import simulate
    from quadload.trajectory import Helix

    spec = spec or MonteCarloSpec()
    out = {"spec": {k: getattr(spec, k) for k in spec.__dataclass_fields__},
           "controllers": list(controllers), "draws": [], "runs": {c: [] for c in controllers}}
    for i in range(spec.runs):
        m, l, w, seed = draw(spec, i)
        plant = PlantParams(m_l=m, l=l)
        ctrls = [make_controller(c) for c in controllers]
        r = simulate(ctrls, plant=plant, wind=WindParams(w20=w), reference=Helix(),
                     t_final=spec.t_final, dt=spec.dt, seeds=seed, log_every=1000,
                     window=spec.window)
        out["draws"].append({"m_l": m, "l": l, "w20": w, "seed": seed})
        for k, c in enumerate(controllers):
            out["runs"][c].append(_metrics(r, k))
        if progress:
            progress(i + 1, spec.runs)
    out["statistics"] = percentiles(out)
    return out


def percentiles(out: dict, q=(50, 90, 99, 100)) -> dict:
    """Per controller and metric the percentiles over the finished runs, and the divergences
    (count and the draws where they happened)."""
    st = {}
    for c, runs in out["runs"].items():
        fin = [r for r in runs if r["status"] == "finished"]
        div = [(i, r) for i, r in enumerate(runs) if r["status"] != "finished"]
        d = {"finished": len(fin), "diverged": len(div),
             "divergences": [{**out["draws"][i], "t_s": r["t_end_s"], "reason": r["reason"]}
                             for i, r in div]}
        for key in ("max_error_m", "max_swing_rad", "rms_thrust_N", "max_torque_Nm"):
            v = np.array([r[key] for r in fin], dtype=float)
            d[key] = {f"p{p}": (float(np.percentile(v, p)) if v.size else None) for p in q}
        st[c] = d
    return st


def compare_scenarios(numbers=(1, 2, 3), t_final=None, controllers=(PAPER, SWING)) -> dict:
    """Each built-in scenario flown by ``controllers`` (its own wind seed, payload schedule and
    horizon): per controller the max position error over the window [m] per axis, the max swing
    over the whole run [rad], RMS thrust [N] and the run's status."""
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
