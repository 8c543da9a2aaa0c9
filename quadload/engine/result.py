"""The outcome of a simulation: decimated series, window metrics, how each run ended."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..io import atomic_path
from ..params import PlantParams
from ..plant.cable import cable_series
from .layout import LOG, METRICS, STATUS

#: Channels every result has: logged with the taut/slack cable, derived with the rigid one.
DERIVED = ("tension", "payload_position")

__all__ = ["SimResult"]


@dataclass
class SimResult:
    """Outcome of :func:`simulate`: decimated series, window metrics, and how each run ended.

    Attributes
    ----------
    t : ndarray (n_log,)
        Log times [s].
    logs : ndarray (batch, n_log, width)
        Logged channels (see ``layout``); NaN after a run stopped, and for a diagnostic the
        run's controller does not declare.
    status : ndarray of int (batch,)
        Codes of ``STATUS``: 1 finished, 2 non-finite state, 3 angle limit.
    t_end : ndarray (batch,)
        Time each run ended [s] (the divergence time for a diverged run).
    last_state : ndarray (batch, 16 + controller states)
        Last finite state of each run (NaN-padded where controllers have fewer states).
    metrics : ndarray (batch, N_METRICS)
        Accumulated per-step metrics (see ``METRICS``).
    labels : list of str
        Controller name of each run.
    seeds : list of int
    window : (float, float)
        Window of the ``max_abs_error``/RMS metrics [s].
    layout : dict
        Channel name -> slice of a log row (``LOG`` for the paper's controllers).
    """

    t: np.ndarray
    logs: np.ndarray
    status: np.ndarray
    t_end: np.ndarray
    last_state: np.ndarray
    metrics: np.ndarray
    labels: list
    seeds: list
    dt: float
    window: tuple
    wall_time_s: float = 0.0
    meta: dict = field(default_factory=dict)
    layout: dict = field(default_factory=lambda: dict(LOG))

    @property
    def batch(self) -> int:
        """Number of runs."""
        return self.logs.shape[0]

    def series(self, name: str) -> np.ndarray:
        """Named channel, shape (batch, n_log, width). ``tension`` and ``payload_position``
        are logged channels with the taut/slack cable; with the rigid cable they are derived
        from the logs (:func:`quadload.plant.cable.cable_series`)."""
        if name in DERIVED and name not in self.layout:
            return self._derived(name)
        if name not in self.layout:
            raise KeyError(f"unknown series {name!r}; known: {sorted(self.layout)}")
        return self.logs[:, :, self.layout[name]]

    def _derived(self, name: str) -> np.ndarray:
        plant = PlantParams(**self.meta["plant"]) if "plant" in self.meta else PlantParams()
        out = []
        for run in range(self.batch):
            c = cable_series(self, plant, run)
            out.append(c.tension[:, None] if name == "tension" else c.payload_position)
        return np.stack(out)

    def metric(self, name: str) -> np.ndarray:
        """Named metric (``METRICS``) of every run, shape (batch, width)."""
        return self.metrics[:, METRICS[name]]

    def rms_error(self) -> np.ndarray:
        """RMS of the x, y, z, psi errors over the window, (batch, 4)."""
        n = np.maximum(self.metric("n_window"), 1.0)
        return np.sqrt(self.metric("sum_sq_error") / n)

    def reason(self, i: int) -> str:
        """How run ``i`` ended, in words (``STATUS``; with the time [s] for a diverged run)."""
        code = int(self.status[i])
        r = STATUS[code]
        return r if code == 1 else f"{r} at t = {self.t_end[i]:.4f} s"

    def valid_rows(self, i: int) -> int:
        """Number of log rows of run ``i`` at or before its end time (the rest are NaN)."""
        return int(np.sum(self.t <= self.t_end[i] + 1e-12))

    def to_npz(self, path) -> None:
        """Write every series, metric and status to ``path`` (atomically)."""
        arrays = {name: self.series(name) for name in (*self.layout, *DERIVED)}
        arrays.update(t=self.t, status=self.status, t_end=self.t_end,
                      last_state=self.last_state, metrics=self.metrics,
                      labels=np.array(self.labels), seeds=np.array(self.seeds),
                      window=np.array(self.window), dt=np.array(self.dt))
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)

    def column_names(self) -> list:
        """Names of a log row's columns (``q.x``, ``qd.alpha_dot``, ``thrust.0``, ...), in order."""
        names = []
        comps = {"q": ["x", "y", "z", "alpha", "beta", "phi", "theta", "psi"]}
        comps["qd"] = [c + "_dot" for c in comps["q"]]
        for name, sl in self.layout.items():
            w = sl.stop - sl.start
            sub = comps.get(name, [str(i) for i in range(w)])
            names += [f"{name}.{c}" if w > 1 else name for c in sub]
        return names

    def to_csv(self, path, run: int = 0) -> None:
        """Write run ``run``'s series, one row per log time, with a header (atomically)."""
        rows = self.valid_rows(run)
        data = np.column_stack([self.t[:rows], self.logs[run, :rows]])
        header = ",".join(["t"] + self.column_names())
        with atomic_path(path, suffix=".csv") as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.10g")
