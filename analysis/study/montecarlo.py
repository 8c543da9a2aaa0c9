"""Monte Carlo batches over wind seeds, payload masses and gain sets; statistics; local or Dask.

Run ``i`` of a study with base seed ``s`` is fully determined by ``(s, i)``: its wind seed is
``s + i``, and its payload and gain perturbations are drawn from
``default_rng([s, i, 1])`` and ``default_rng([s, i, 2])``; the physical draws of ``payload``,
``cable`` and ``w20`` (m_L, l, W20 uniform on their ranges, always drawn in that order, so a
draw does not depend on which of them are varied) from ``default_rng([s, i, 3])``. Two studies
with the same seed and ranges fly the same draws whatever their controller: that is how two
controllers are compared. So a result does not depend on the
chunking, the number of workers or the executor, and any run can be replayed from its index.

Runs are executed in chunks (one compiled batch per chunk, parallel over the machine's cores
inside the kernel). With ``out`` the accumulated results are written atomically after each chunk
and a later call with the same study resumes from the chunks already done. With a scheduler
address the chunks go to an existing Dask ``distributed`` cluster (optional dependency).
"""

from __future__ import annotations

import json
import time
from collections import namedtuple
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from quadload.io import atomic_path
from quadload.params import RANGES
from quadload.records import ABSENT, Record
from quadload.simulate import METRICS, N_METRICS, STATUS, simulate

__all__ = ["MonteCarloRecord", "montecarlo_pair", "Study", "run_chunk", "run_study", "statistics",
           "montecarlo_cli", "percentile_supported", "supported_percentiles"]

VARY = ("wind", "mass", "gains", "payload", "cable", "w20")
#: vary entries that change the plant or the wind of a run (one simulated batch per draw)
PHYSICAL = ("payload", "cable", "w20")


@dataclass(frozen=True)
class Study:
    """A Monte Carlo study: ``runs`` runs of ``controller`` on ``scenario``.

    Parameters
    ----------
    scenario : int
        1, 2 or 3.
    controller : str
        A controller of the scenario.
    runs : int
        Number of runs.
    vary : tuple of str
        Subset of ("wind", "mass", "gains", "payload", "cable", "w20"): wind seeds (else all
        runs use ``seed``), payload masses scaled by ``U(1 - mass_spread, 1 + mass_spread)``,
        gains scaled one by one by ``exp(N(0, gains_spread))``; ``payload``: a constant payload
        ``m_L ~ U(m_l_range)`` instead of the scenario's schedule (the controller's initial
        mass estimate follows it unless the controller fixes one); ``cable``: the cable length
        ``l ~ U(l_range)`` of the plant (and of the controller's model); ``w20``: the Dryden
        intensity ``W20 ~ U(w20_range)`` (the scenario's other wind settings kept).
    seed : int
        Base seed.
    t_final : float or None
        Horizon (None: the scenario's).
    window : (float, float) or None
        Metric window [s] (None: the scenario's, clipped to the horizon).
    config : str or None
        A scenario TOML file (``quadload scenario --config``) used instead of the built-in
        ``scenario``; its controllers may be users' (``module:object``).
    m_l_range, l_range, w20_range : (float, float)
        Ranges of the ``payload`` [kg], ``cable`` [m] and ``w20`` [m/s] draws. Defaults:
        (0.2, 2.5) kg, (0.5, 2.0) m, (5, 15) m/s.
    engine : {"scalar", "lanes"}
        The simulator's engine (:func:`quadload.simulate.simulate`); "lanes" agrees with the
        stored "scalar" numbers to about 1e-12.
    """

    scenario: int = 3
    controller: str = "designed"
    runs: int = 100
    vary: tuple = ("wind",)
    seed: int = 1
    t_final: float | None = None
    mass_spread: float = 0.3
    gains_spread: float = 0.2
    window: tuple | None = None
    config: str | None = None
    m_l_range: tuple = (0.2, 2.5)
    l_range: tuple = (0.5, 2.0)
    w20_range: tuple = (5.0, 15.0)
    engine: str = "scalar"

    def __post_init__(self):
        if self.engine not in ("scalar", "lanes"):
            raise ValueError(f"engine={self.engine!r} is not valid; valid values: "
                             "['scalar', 'lanes']")
        for name, lo_ok in (("m_l_range", 0.0), ("l_range", 0.0), ("w20_range", 0.0)):
            v = getattr(self, name)
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError):
                raise ValueError(f"{name}={v!r} must be two numbers [low, high]") from None
            if not (lo_ok < lo <= hi < float("inf")):
                raise ValueError(f"{name}={[lo, hi]!r} is out of range; valid: "
                                 f"{lo_ok:g} < low <= high < inf")
            # the draws must be physical values of their field (quadload.params.RANGES)
            plo, phi, unit, _ = RANGES[_RANGE_FIELD[name]]
            if lo < plo or hi > phi:
                raise ValueError(f"{name}={[lo, hi]!r} {unit} reaches outside the valid range "
                                 f"[{plo:g}, {phi:g}] {unit} of {_RANGE_FIELD[name]}")
            object.__setattr__(self, name, (lo, hi))
        if self.scenario not in (1, 2, 3) and not (self.config and isinstance(self.scenario, int)
                                                   and self.scenario >= 1):  # a file's own
            raise ValueError(f"scenario={self.scenario!r} is not valid; valid values: [1, 2, 3]")
        if int(self.runs) != self.runs or self.runs < 1:
            raise ValueError(f"runs={self.runs!r} is out of range; valid range: integers >= 1")
        if isinstance(self.vary, str) or not self.vary:
            raise ValueError(f"vary={self.vary!r} is empty or not a tuple; valid: a non-empty "
                             f"subset of {list(VARY)}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed={self.seed!r} is out of range; valid range: integers >= 0")
        bad = set(self.vary) - set(VARY)
        if bad:
            raise ValueError(f"vary={sorted(bad)} is not valid; valid values: {list(VARY)}")
        if not 0 <= self.mass_spread < 1:
            raise ValueError(f"mass_spread={self.mass_spread!r} is out of range; valid: [0, 1)")
        if self.t_final is not None and not self.t_final > 0:
            raise ValueError(f"t_final={self.t_final!r} is out of range; valid range: (0, inf)")

    def key(self) -> str:
        """The study's identity as JSON (a resumed ``--out`` file must match it)."""
        d = asdict(self)
        d["vary"] = sorted(d["vary"])
        if d["window"] is None:
            del d["window"]  # the key of a study without a window is the key it always had
        else:
            d["window"] = [float(w) for w in d["window"]]
        if d["config"] is None:
            del d["config"]  # likewise for a built-in scenario
        for v, name in (("payload", "m_l_range"), ("cable", "l_range"), ("w20", "w20_range")):
            if v in self.vary:
                d[name] = [float(x) for x in d[name]]
            else:
                del d[name]  # a study that does not draw it has the key it always had
        if d["engine"] == "scalar":
            del d["engine"]  # and for the default engine
        return json.dumps(d, sort_keys=True)

    @property
    def scenario_label(self) -> str:
        """``scenario N`` or ``file PATH``, for messages."""
        return f"file {self.config}" if self.config else f"scenario {self.scenario}"


#: the field each draw range of a study sets
_RANGE_FIELD = {"m_l_range": "m_l", "l_range": "l", "w20_range": "w20"}


@dataclass(frozen=True)
class MonteCarloRecord(Record):
    """The statistics of a Monte Carlo study (:func:`statistics`; ``quadload montecarlo
    --json`` adds how it ran).

    Attributes
    ----------
    runs, completed, failures : int
        Draws asked for, done, and diverged.
    failure_rate : float
        Diverged over done.
    max_abs_error, rms_error : dict
        Per axis (x, y, z [m], psi [rad]) the median, p5, p95 and max over the finished runs.
    max_swing_rad : dict
        Per swing angle (alpha, beta) [rad], the same.
    percentiles : dict
        The percentiles the number of draws supports.
    diverged_runs : list
        Each diverged run, replayable.
    worst : dict, optional
        The worst run (a diverged one first) and how to replay it.
    study, command, wall_s, resumed_from_runs, simulated_s_per_wall_s, executor, notes, out
        Optional: the study's key, the command that reproduces it, and how it ran.
    """

    runs: int
    completed: int
    failures: int
    failure_rate: float
    max_abs_error: dict
    rms_error: dict
    max_swing_rad: dict
    percentiles: dict
    diverged_runs: list
    worst: dict = ABSENT
    study: dict = ABSENT
    command: str = ABSENT
    wall_s: float = ABSENT
    resumed_from_runs: int = ABSENT
    simulated_s_per_wall_s: float = ABSENT
    executor: str = ABSENT
    notes: list = ABSENT
    out: str = ABSENT


def study_scenario(study: Study):
    """The :class:`quadload.scenarios.Scenario` a study runs: its ``config`` file (validated by
    ``load_scenario``) or the built-in ``scenario``."""
    from quadload.scenarios import builtin_scenario, load_scenario

    return load_scenario(study.config) if study.config else builtin_scenario(study.scenario)


def has_gains(ctrl) -> bool:
    """Does ``ctrl`` carry the paper's :class:`Gains` (a ``gains`` field that ``replace``
    sets)? The built-in backstepping/SMC laws do; users' controllers and ``open_loop`` not."""
    from quadload.params import Gains

    return isinstance(getattr(ctrl, "gains", None), Gains) and hasattr(ctrl, "replace")


#: What a study says when ``vary`` has "gains" but its controller has none to vary.
NO_GAINS_NOTE = ("vary 'gains' left controller {name!r} unchanged: it has no gains field (a "
                 "user's or the open-loop controller); its runs vary only {rest}")


def study_controller(study: Study, sc):
    """The study's controller: the scenario's, or (built-in scenarios only; a scenario file
    names its controllers) a registered one the scenario does not fly (e.g. ``swing_damping``
    on Scenario 3); ``ValueError`` naming the valid ones otherwise."""
    if study.controller in sc.controllers:
        return sc.controllers[study.controller]
    from quadload.controllers import REGISTRY, make_controller

    if study.config:
        raise ValueError(f"controller={study.controller!r} is not in {study.scenario_label}; "
                         f"valid: {sorted(sc.controllers)}")
    if study.controller in REGISTRY:
        return make_controller(study.controller)
    raise ValueError(f"controller={study.controller!r} is not in {study.scenario_label} nor "
                     f"registered; valid: {sorted(set(sc.controllers) | set(REGISTRY))}")


def draw(study: Study, i: int) -> tuple:
    """(m_L [kg], l [m], W20 [m/s]) of run ``i``: ``U(m_l_range)``, ``U(l_range)``,
    ``U(w20_range)`` from ``default_rng([seed, i, 3])``, in that order (used by the ``payload``,
    ``cable`` and ``w20`` entries of ``vary``).

    Example
    -------
    >>> m, l, w = draw(Study(), 0)
    >>> 0.2 <= m <= 2.5 and 0.5 <= l <= 2.0 and 5.0 <= w <= 15.0
    True
    """
    rng = np.random.default_rng([study.seed, i, 3])
    return (float(rng.uniform(*study.m_l_range)), float(rng.uniform(*study.l_range)),
            float(rng.uniform(*study.w20_range)))


def _physical(study: Study, sc, i: int):
    """Plant, wind and base payload schedule of run ``i`` (the scenario's unless drawn)."""
    from dataclasses import replace

    from quadload.params import WindParams
    from quadload.trajectory import MassSchedule

    m, l, w = draw(study, i)
    plant, wind, sched = sc.plant, sc.wind, sc.mass_schedule
    if "payload" in study.vary:
        plant = replace(plant, m_l=m)
        sched = MassSchedule(times=(0.0,), masses=(m,))
    if "cable" in study.vary:
        plant = replace(plant, l=l)
    if "w20" in study.vary:
        wind = replace(wind or WindParams(), w20=w)
    return plant, wind, sched


#: What run ``i`` of a study flies (:func:`_run_setup`).
RunSetup = namedtuple("RunSetup", "seed schedule controller mass_scale gain_scale plant wind")


def _run_setup(study: Study, sc, i: int):
    """Wind seed, payload schedule, controller, perturbation factors, plant and wind of run
    ``i``."""
    from quadload.trajectory import MassSchedule

    seed = study.seed + i if "wind" in study.vary else study.seed
    mass_scale = 1.0
    ctrl = study_controller(study, sc)
    plant, wind, base = _physical(study, sc, i)
    gain_scale = np.ones(20)
    if "mass" in study.vary:
        mass_scale = float(np.random.default_rng([study.seed, i, 1]).uniform(
            1 - study.mass_spread, 1 + study.mass_spread))
    if "gains" in study.vary and has_gains(ctrl):
        gain_scale = np.exp(np.random.default_rng([study.seed, i, 2]).normal(
            0, study.gains_spread, 20))
        from quadload.params import Gains

        g = Gains.from_vector(ctrl.gains.as_vector() * gain_scale, base=ctrl.gains)
        ctrl = ctrl.replace(gains=g)
    sched = MassSchedule(times=base.times, masses=tuple(m * mass_scale for m in base.masses))
    return RunSetup(seed, sched, ctrl, mass_scale, gain_scale, plant, wind)


def run_chunk(study: Study, indices) -> dict:
    """Simulate runs ``indices`` of ``study``: one compiled batch per distinct (plant, wind)
    (the whole chunk unless ``vary`` draws payload, cable or W20); plain arrays out
    (picklable).

    Parameters
    ----------
    study : Study
    indices : sequence of int
        Run indices.

    Returns
    -------
    dict
        Per-run arrays: ``metrics``, ``status``, ``t_end``, ``seeds`` and the draws.
    """
    sc = study_scenario(study)
    idx = [int(i) for i in indices]
    setups = [_run_setup(study, sc, i) for i in idx]
    tf = sc.t_final if study.t_final is None else study.t_final
    w = sc.window if study.window is None else study.window
    win = (min(w[0], tf), min(w[1], tf))
    groups = {}
    for k, st in enumerate(setups):
        groups.setdefault((st.plant, st.wind), []).append(k)
    n = len(idx)
    out = {"indices": np.array(idx), "metrics": np.zeros((n, N_METRICS)),
           "status": np.zeros(n, dtype=np.int64), "t_end": np.zeros(n),
           "seeds": np.array([s.seed for s in setups]),
           "mass_scale": np.array([s.mass_scale for s in setups]),
           "gain_scale": np.stack([s.gain_scale for s in setups]),
           "m_l": np.array([s.schedule.masses[0] for s in setups]),
           "l": np.array([s.plant.l for s in setups]),
           "w20": np.array([s.wind.w20 if s.wind is not None else 0.0 for s in setups])}
    for (plant, wind), ks in groups.items():
        res = simulate([setups[k].controller for k in ks], plant=plant, wind=wind,
                       reference=sc.reference, t_final=tf, dt=sc.dt,
                       seeds=[setups[k].seed for k in ks],
                       mass_schedule=[setups[k].schedule for k in ks],
                       log_every=max(1, int(round(tf / sc.dt))), window=win,
                       thrust_model=sc.thrust_model, engine=study.engine,
                       control=sc.control, sensors=sc.sensors,
                       payload_velocity=sc.initial.payload_velocity)
        out["metrics"][ks] = res.metrics
        out["status"][ks] = res.status
        out["t_end"][ks] = res.t_end
    return out


def _empty(study: Study) -> dict:
    n = study.runs
    return {"metrics": np.full((n, N_METRICS), np.nan), "status": np.zeros(n, dtype=np.int64),
            "t_end": np.full(n, np.nan), "seeds": np.zeros(n, dtype=np.int64),
            "mass_scale": np.ones(n), "gain_scale": np.ones((n, 20)),
            "m_l": np.full(n, np.nan), "l": np.full(n, np.nan), "w20": np.full(n, np.nan),
            "done": np.zeros(n, dtype=bool)}


def _save(path, study, acc):
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, study=np.array(study.key()), **acc)


_ACC_KEYS = ("metrics", "status", "t_end", "seeds", "mass_scale", "gain_scale", "done")
#: per-run draws of the physical parameters (absent from study files written before them)
DRAW_KEYS = ("m_l", "l", "w20")


def _load(path, study):
    """The accumulated results of ``study`` in ``path`` (None if there is no such file);
    ``ValueError`` naming the file if it is not a study file of this study."""
    p = Path(path)
    if not p.exists():
        return None
    if p.is_dir():
        raise ValueError(f"--out={str(p)!r} is a folder; valid: a .npz file path")
    try:
        with np.load(p, allow_pickle=False) as d:
            files = set(d.files)
            if "study" not in files or not set(_ACC_KEYS) <= files:
                raise ValueError(f"--out={str(p)!r} is an npz file but not a quadload study "
                                 "(no 'study' record); choose another --out or delete it")
            if str(d["study"]) != study.key():
                raise ValueError(f"--out={str(p)!r} holds a different study; choose another "
                                 "--out or delete it")
            acc = {k: d[k].copy() for k in _ACC_KEYS}
            for k in DRAW_KEYS:
                acc[k] = d[k].copy() if k in files else np.full(study.runs, np.nan)
    except ValueError as exc:
        if str(exc).startswith("--out="):
            raise
        raise ValueError(f"--out={str(p)!r} is not a readable .npz study file (corrupt or "
                         "another format); choose another --out or delete it") from None
    except (OSError, EOFError, KeyError):
        raise ValueError(f"--out={str(p)!r} is not a readable .npz study file (corrupt or "
                         "another format); choose another --out or delete it") from None
    if acc["done"].shape != (study.runs,):
        raise ValueError(f"--out={str(p)!r} holds {acc['done'].shape} runs; the study has "
                         f"{study.runs}")
    return acc


def study_bytes(study: Study, chunk: int) -> float:
    """Estimated peak bytes of a study: the per-run arrays (kept and saved, so twice) and one
    chunk's batch (noise buffer and two log rows per run)."""
    from quadload.checks import simulation_bytes

    sc = study_scenario(study)
    tf = sc.t_final if study.t_final is None else study.t_final
    if not tf / sc.dt <= 2.0 ** 53:  # also inf
        raise ValueError(f"t_final={tf!r} s is more than 2^53 steps of dt={sc.dt!r} s; valid "
                         f"range: (0, {2.0 ** 53 * sc.dt:.3g}] s")
    n_steps = int(round(tf / sc.dt))
    per_run = 8.0 * (N_METRICS + 20 + 5)
    return 2 * study.runs * per_run + simulation_bytes(min(chunk, study.runs), n_steps, n_steps)


def check_study(study: Study, chunk: int) -> None:
    """Pre-run checks of a study: the metric window is not empty over the horizon, the step
    is inside the RK4 limit, the memory estimate fits the machine."""
    from quadload.checks import check_memory, check_scenario

    sc = study_scenario(study)
    check_scenario(sc.with_overrides(controllers={study.controller:
                                                  study_controller(study, sc)}),
                   t_final=study.t_final, runs=0)
    check_memory(study_bytes(study, chunk), f"the study ({study.runs} runs, chunks of {chunk})",
                 "--runs or --chunk")


def run_study(study: Study, *, chunk: int = 64, workers: int | None = None,
              scheduler: str | None = None, out=None, progress=None, timeout: float = 60.0,
              _stop_after=None) -> dict:
    """Run (or resume) a study; returns the per-run arrays (see :func:`run_chunk`).

    ``workers`` sets the number of compute threads of the local executor; ``scheduler`` sends
    the chunks to a Dask distributed cluster at that address instead (``workers`` is then
    refused: the cluster's workers are set when it is started). ``timeout`` [s] bounds the wait
    for the scheduler and for its first worker: past it, ``ValueError`` names the address.

    Parameters
    ----------
    study : Study
    chunk : int
        Runs per chunk.
    workers : int, optional
        Local threads.
    scheduler : str, optional
        A Dask scheduler address.
    out : path-like, optional
        An ``.npz`` to resume from and write.
    progress : callable, optional
        ``progress(done, total)``.
    timeout : float
        Wait for the scheduler and its first worker [s].

    Returns
    -------
    dict
        The per-run arrays of :func:`run_chunk`, ``done``, ``wall_s``, ``resumed_from``.
    """
    if int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk={chunk!r} is out of range; valid range: integers >= 1")
    if scheduler and workers:
        raise ValueError("--workers sets the local executor's threads; with --scheduler the "
                         "cluster's workers are those started with it (drop --workers)")
    if not (timeout > 0):
        raise ValueError(f"timeout={timeout!r} is out of range; valid range: (0, inf) s")
    check_study(study, chunk)
    acc = (_load(out, study) if out else None) or _empty(study)
    todo = [i for i in range(study.runs) if not acc["done"][i]]
    chunks = [todo[k:k + chunk] for k in range(0, len(todo), chunk)]
    done0 = int(acc["done"].sum())
    t0 = time.perf_counter()
    if progress is not None and hasattr(progress, "resume"):
        progress.resume(done0, study.runs)  # a resumed study's ETA counts new runs only

    def absorb(r, n_chunks_done):
        ii = r["indices"]
        for k in ("metrics", "status", "t_end", "seeds", "mass_scale", "gain_scale") + DRAW_KEYS:
            acc[k][ii] = r[k]
        acc["done"][ii] = True
        if out:
            _save(out, study, acc)
        if progress:
            progress(int(acc["done"].sum()), study.runs)
        if _stop_after is not None and n_chunks_done >= _stop_after:
            raise KeyboardInterrupt("stopped on request")

    if scheduler:
        try:
            from distributed import Client, as_completed
        except ImportError as exc:  # pragma: no cover
            raise ValueError("--scheduler needs the optional dependency: pip install "
                             "'quadload[distributed]'") from exc
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"--scheduler {scheduler}: cannot reach the scheduler within "
                             f"{timeout:g} s ({type(exc).__name__})") from None
        with client:
            try:
                client.wait_for_workers(1, timeout=timeout)
            except (TimeoutError, OSError):
                raise ValueError(f"--scheduler {scheduler}: no worker joined the scheduler "
                                 f"within {timeout:g} s (--scheduler-timeout)") from None
            futs = [client.submit(run_chunk, study, c, pure=False) for c in chunks]
            for n, f in enumerate(as_completed(futs), 1):
                absorb(f.result(), n)
    else:
        if workers:
            import numba

            numba.set_num_threads(min(int(workers), numba.config.NUMBA_NUM_THREADS))
        for n, c in enumerate(chunks, 1):
            absorb(run_chunk(study, c), n)
    acc["wall_s"] = time.perf_counter() - t0
    acc["resumed_from"] = done0
    return acc


def statistics(study: Study, acc: dict) -> "MonteCarloRecord":
    """Median, 5/95 % percentiles, failure rate and the worst run (replayable) of a study.

    Parameters
    ----------
    study : Study
    acc : dict
        A :func:`run_study` result.

    Returns
    -------
    dict
    """
    done = acc["done"]
    ok = done & (acc["status"] == 1)
    m = acc["metrics"]
    ax = ("x", "y", "z", "psi")
    out = {"runs": int(study.runs), "completed": int(done.sum()),
           "failures": int((done & (acc["status"] != 1)).sum()),
           "failure_rate": float((done & (acc["status"] != 1)).sum() / max(done.sum(), 1))}

    def pct(v):
        v = v[np.isfinite(v)]
        if v.size == 0:
            return None
        return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)),
                "p95": float(np.percentile(v, 95)), "max": float(v.max())}

    mx = m[:, METRICS["max_abs_error"]]
    n = np.maximum(m[:, METRICS["n_window"]][:, 0], 1)
    rms = np.sqrt(m[:, METRICS["sum_sq_error"]] / n[:, None])
    sw = m[:, METRICS["max_swing"]]
    out["max_abs_error"] = {a: pct(mx[ok, j]) for j, a in enumerate(ax)}
    out["rms_error"] = {a: pct(rms[ok, j]) for j, a in enumerate(ax)}
    out["max_swing_rad"] = {a: pct(sw[ok, j]) for j, a in enumerate(("alpha", "beta"))}
    out["percentiles"] = percentiles(acc)
    out["diverged_runs"] = diverged_runs(acc)
    # worst case: a diverged run first (earliest), else the largest position error
    cand = np.nonzero(done)[0]
    if cand.size:
        fail = cand[acc["status"][cand] != 1]
        if fail.size:
            w = int(fail[np.argmin(acc["t_end"][fail])])
        else:
            w = int(cand[np.argmax(np.max(mx[cand, :3], axis=1))])
        out["worst"] = {"index": w, "wind_seed": int(acc["seeds"][w]),
                        "mass_scale": float(acc["mass_scale"][w]),
                        "status": "finished" if acc["status"][w] == 1 else "diverged",
                        "reason": STATUS.get(int(acc["status"][w]), "unknown"),
                        "t_end_s": float(acc["t_end"][w]),
                        # a diverged run has no metrics: NaN here, null in JSON
                        "max_abs_error": dict(zip(ax, map(float, mx[w] if acc["status"][w] == 1
                                                          else np.full(4, np.nan)))),
                        "replay": f"quadload montecarlo {_scenario_args(study)} --controller "
                                  f"{study.controller} --vary {','.join(sorted(study.vary))} "
                                  f"--seed {study.seed} --runs {w + 1}{_horizon_args(study)} "
                                  f"(run index {w})"
                                  + (f"; wind only: quadload scenario "
                                     f"{_config_arg(study)[1:] or study.scenario} --seed "
                                     f"{int(acc['seeds'][w])}{_horizon_args(study)}"
                                     if set(study.vary) == {"wind"} else "")}
    return MonteCarloRecord.of(out)


def percentiles(acc: dict, q=(50, 90, 99, 100)) -> dict:
    """p50/p90/p99/max over the finished runs of: the max position error (largest of
    max |e_x|, |e_y|, |e_z| over the window) [m], the max swing (largest |alpha|, |beta| over
    the whole run) [rad] and the control effort (RMS thrust magnitude over the window) [N];
    ``finished`` says how many runs they rest on."""
    ok = acc["done"] & (acc["status"] == 1)
    m = acc["metrics"][ok]
    n = np.maximum(m[:, METRICS["n_window"]][:, 0], 1)
    vals = {"max_error_m": np.max(m[:, METRICS["max_abs_error"]][:, :3], axis=1),
            "max_swing_rad": np.max(m[:, METRICS["max_swing_all"]], axis=1),
            "rms_thrust_N": np.sqrt(m[:, METRICS["sum_sq_thrust"]][:, 0] / n)}
    out = {"finished": int(ok.sum())}
    for k, v in vals.items():
        out[k] = {("max" if p == 100 else f"p{p}"): (float(np.percentile(v, p)) if v.size
                                                     else None) for p in q}
    return out


def diverged_runs(acc: dict) -> list:
    """Every diverged run: index, wind seed, its draws and "diverged at t (reason)"."""
    out = []
    for i in np.nonzero(acc["done"] & (acc["status"] != 1))[0]:
        reason = STATUS.get(int(acc["status"][i]), "unknown").replace("diverged: ", "")
        d = {"index": int(i), "wind_seed": int(acc["seeds"][i]),
             "t_s": float(acc["t_end"][i]), "reason": reason,
             "text": f"diverged at t = {acc['t_end'][i]:.3f} s ({reason})"}
        for k in DRAW_KEYS:
            if k in acc and np.isfinite(acc[k][i]):
                d[k] = float(acc[k][i])
        out.append(d)
    return out


def _config_arg(study: Study) -> str:
    return f" --config {study.config}" if study.config else ""


def _scenario_args(study: Study) -> str:
    return f"--config {study.config}" if study.config else f"--scenario {study.scenario}"


def _horizon_args(study: Study) -> str:
    """The ``--t-final`` / ``--window`` options that replay a study's horizon and window."""
    out = f" --t-final {study.t_final:g}" if study.t_final is not None else ""
    if study.window is not None:
        out += f" --window {study.window[0]:g} {study.window[1]:g}"
    return out


def _check_workers(workers) -> None:
    """``--workers`` above the machine's cores is refused (the kernel would only oversubscribe
    them: no run is faster, and the option is then silently ignored)."""
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if workers is not None and workers > (cores or 1):
        raise ValueError(f"--workers={workers} is more than the {cores} core(s) this process "
                         f"may use; valid range: [1, {cores}]")


def montecarlo_cli(args, progress) -> dict:
    """Run ``quadload montecarlo`` from its parsed arguments (checked before any work).

    Parameters
    ----------
    args : argparse.Namespace
        The sub-command's arguments.
    progress : callable
        ``progress(done, total)``.

    Returns
    -------
    dict
        The study's :func:`statistics`.
    """
    vary = tuple(v.strip() for v in args.vary.split(",") if v.strip())
    if not vary:
        raise ValueError(f"--vary={args.vary!r} is empty; valid: a comma list of "
                         f"{', '.join(VARY)}")
    if args.out:
        from quadload.io import check_output_file

        check_output_file(args.out, ".npz", "--out")
    config = getattr(args, "config", None)
    if args.out:
        from quadload.io import check_not_an_input

        check_not_an_input(args.out, {"--config": config}, "--out")
    number = getattr(args, "scenario", None)
    if config and number is not None:
        raise ValueError(f"--scenario {number} and --config {config} both name the scenario; "
                         "give one (the file's [scenario] number labels its study)")
    for opt, key, what in (("--m-l-range", "m_l_range", "payload"),
                           ("--l-range", "l_range", "cable"), ("--w20-range", "w20_range", "w20")):
        if getattr(args, key, None) is not None and what not in vary:
            raise ValueError(f"{opt} sets the draw of --vary {what}, which --vary={args.vary!r} "
                             f"does not include; add {what} to --vary or drop {opt}")
    _check_workers(getattr(args, "workers", None))
    if config:  # the study is labelled with the file's scenario number, not a default
        from quadload.scenarios import load_scenario

        number = load_scenario(config).number
    ranges = {k: tuple(getattr(args, k)) for k in ("m_l_range", "l_range", "w20_range")
              if getattr(args, k, None) is not None}
    study = Study(scenario=3 if number is None else number, controller=args.controller,
                  runs=args.runs, vary=vary,
                  seed=args.seed, t_final=args.t_final,
                  window=tuple(args.window) if getattr(args, "window", None) else None,
                  config=str(config) if config else None,
                  engine=getattr(args, "engine", "scalar"), **ranges)
    sc = study_scenario(study)  # a scenario file is validated here, before any work
    study_controller(study, sc)  # a scenario's or a registered one, checked before any work
    if args.t_final is not None or study.window is not None:
        from quadload.checks import check_window

        check_window(study.window or sc.window, args.t_final or sc.t_final,
                     field="--window" if study.window else "scenario.window",
                     horizon="--t-final")
    if args.out:
        _load(args.out, study)  # a corrupt or foreign file is refused before any work
    acc = run_study(study, chunk=args.chunk, workers=args.workers, scheduler=args.scheduler,
                    out=args.out, progress=progress,
                    timeout=getattr(args, "scheduler_timeout", 60.0))
    st = dict(statistics(study, acc))
    tf = study.t_final or 40.0
    st.update({"study": json.loads(study.key()), "wall_s": acc["wall_s"],
               "resumed_from_runs": acc["resumed_from"],
               "simulated_s_per_wall_s": (st["completed"] - acc["resumed_from"]) * tf
               / max(acc["wall_s"], 1e-9),
               "executor": f"dask {args.scheduler}" if args.scheduler else "local"})
    if "gains" in study.vary and not has_gains(study_controller(study, sc)):
        rest = ", ".join(v for v in sorted(study.vary) if v != "gains") or "nothing"
        st.setdefault("notes", []).append(NO_GAINS_NOTE.format(name=study.controller, rest=rest))
    if args.out:
        st["out"] = args.out
    return MonteCarloRecord.of(st)


def montecarlo_pair(seed: int = 1, runs: int = 256, t_final: float | None = None,
                    window=None, controllers=("designed", "swing_damping")) -> dict:
    """The Monte Carlo of the comparison for each controller: Scenario 3, ``vary = wind,
    payload, cable, w20`` with the default ranges (m_L 0.2-2.5 kg, l 0.5-2 m, W20 5-15 m/s), the
    same seed, hence the same draws; what ``quadload montecarlo --scenario 3 --vary
    wind,payload,cable,w20 --controller C --seed S --runs N`` gives.

    Returns
    -------
    dict
        ``{controller: statistics}`` (:func:`analysis.study.montecarlo.statistics`, with ``study``
        and ``command``).

    Parameters
    ----------
    seed : int
        Base seed (the same draws for every controller).
    runs : int
        Draws per controller.
    t_final : float, optional
        Horizon [s] (default Scenario 3's).
    window : (float, float), optional
        Metric window [s].
    controllers : sequence of str
        Built-in controller names.
    """

    out = {}
    for c in controllers:
        st = Study(scenario=3, controller=c, runs=runs, seed=seed, t_final=t_final,
                   window=None if window is None else tuple(window),
                   vary=("wind", "payload", "cable", "w20"))
        s = statistics(st, run_study(st))
        command = (f"quadload montecarlo --scenario 3 --vary wind,payload,cable,w20 "
                   f"--controller {c} --seed {seed} --runs {runs}"
                   + (f" --t-final {t_final:g}" if t_final is not None else "")
                   + (f" --window {window[0]:g} {window[1]:g}" if window else ""))
        out[c] = s.replace(study=json.loads(st.key()), command=command)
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


def supported_percentiles(stats) -> dict:
    """A Monte Carlo's statistics (:func:`statistics`) with every percentile its finished draws
    do not support (:func:`percentile_supported`) set to None (printed "n/a"), and
    ``percentiles["unsupported"]`` listing them.

    Parameters
    ----------
    stats : MonteCarloRecord or dict
        A :func:`statistics` result.

    Returns
    -------
    dict
        ``stats`` with its ``percentiles`` restricted.
    """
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
