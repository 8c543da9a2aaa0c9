"""The named argument bundles of the engine's kernels (named tuples: numba passes them into
compiled code as structs, a field read is free), in place of long lists of positional arrays.

The same bundles serve both engines: the scalar path's arrays are run-major (``S[run, i]``),
the lane engine's block-major with the lane last (:mod:`quadload.engine.lanes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

__all__ = ["RunArrays", "WindArgs", "Rules", "Outputs", "Scratch", "Group", "rules"]


class RunArrays(NamedTuple):
    """Per-run arrays a step reads (and the state it advances)."""

    S: np.ndarray  #: closed-loop state [q, qd, xc, level states]
    WX: np.ndarray  #: wind filter states
    P: np.ndarray  #: the controller's packed parameters (the sampler's tail after them)
    traj: np.ndarray  #: packed reference
    plant_p: np.ndarray  #: the true plant's packed row
    sched_t: np.ndarray  #: payload-mass schedule times (inf-padded) [s]
    sched_m: np.ndarray  #: payload masses of the schedule [kg]


class WindArgs(NamedTuple):
    """The wind's discrete filter and drag model (shared by every run of a batch)."""

    Ad: np.ndarray
    Ld: np.ndarray
    C: np.ndarray
    ymean: np.ndarray
    cdir: float  #: cos of the mean-wind direction
    sdir: float
    lam_xi: np.ndarray
    lam_eta: np.ndarray
    lam_sig: np.ndarray
    signed: bool


class Rules(NamedTuple):
    """How a batch steps, logs, measures and stops (the same for every chunk)."""

    n_total: int  #: steps of the horizon
    dt: float
    log_every: int
    win0: float  #: metrics window [s]
    win1: float
    angle_limit: float  #: divergence threshold on alpha, beta, phi, theta [rad]
    n_aux: int  #: the law's outputs
    sat_index: int  #: its "saturated" diagnostic, -1 if none


def rules(n_total, dt, log_every, window, angle_limit, n_aux, sat_index) -> Rules:
    """:class:`Rules` with the types the compiled kernels are specialised on (one compile).

    Parameters
    ----------
    n_total, dt, log_every : int, float, int
        Steps, step [s], log decimation.
    window : (float, float)
        Metrics window [s].
    angle_limit : float
        [rad].
    n_aux, sat_index : int
        The law's outputs and its "saturated" slot (-1: none).

    Returns
    -------
    Rules
    """
    return Rules(int(n_total), float(dt), int(log_every), float(window[0]), float(window[1]),
                 float(angle_limit), int(n_aux), int(sat_index))


class Outputs(NamedTuple):
    """What a batch fills in: logs, status, end time, last finite state, metrics."""

    logs: np.ndarray
    status: np.ndarray
    t_end: np.ndarray
    last: np.ndarray
    metrics: np.ndarray


class Scratch(NamedTuple):
    """One run's RK4 scratch: the stage-1 reference and outputs, their stage copies, the stage
    slope, the slope sum and the next state."""

    ref: np.ndarray
    aux: np.ndarray
    ref_tmp: np.ndarray
    aux_tmp: np.ndarray
    kk: np.ndarray
    ksum: np.ndarray
    tmp: np.ndarray


@dataclass
class Group:
    """Runs of one controller kernel as an engine advances them (Python side).

    Attributes
    ----------
    run : RunArrays
        Run-major arrays of the group.
    streams : list of WindStream or None
        Each run's noise stream (None: no wind).
    wind : WindArgs
    rules : Rules
    log_shape : (int, int)
        Log rows and channels per run.
    chunk : int
        Steps per compiled call at most.
    progress : callable or None
        ``progress(steps_done, steps_total)``.
    """

    run: RunArrays
    streams: list | None
    wind: WindArgs
    rules: Rules
    log_shape: tuple
    chunk: int
    progress: Callable | None = None
