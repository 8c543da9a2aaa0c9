"""The engine's named layouts: a log row, the metrics of a run, the held wind, a run's status.

Plain data (no kernels), so every module that reads a result (:mod:`quadload.checks`, the
analysis) can import it without importing the kernels.
"""

from __future__ import annotations

from .._layout import Layout
from ..controllers.backstepping import PAPER_DIAGNOSTICS, PAPER_STATES
from ..controllers.interface import output_layout
from ..dynamics import N_PLANT_STATES
from ..trajectory import REF_SIZE
from ..wind import GUST_LAYOUT, WIND_FORCE_LAYOUT

__all__ = ["log_layout", "LOG", "METRICS", "METRICS_LAYOUT", "N_METRICS", "STATUS", "STATE_SIZE",
           "THRUST_MODELS", "WIND_FORCE_LAYOUT", "GUST_LAYOUT"]

#: ``thrust_model`` name -> the code packed into the true plant's row.
THRUST_MODELS = {"body": 0, "commanded": 1}


def log_layout(diagnostics, n_states: int, n_level: int = 0,
               cable: Layout | None = None) -> dict:
    """Logged channels (name -> slice of a log row) for a controller with these outputs.

    ``q``, ``qd``, then the law's outputs (``thrust``, ``torque``, its diagnostics), the payload
    mass ``m_l``, ``wind_force`` (8), ``gust`` (6: inertial V_x, V_y, V_z [m/s], p, q, r
    [rad/s]), ``reference`` (``REF_LAYOUT``), the controller state ``xc``, with the taut/slack
    cable (its state layout ``cable``, :mod:`quadload.plant.slack`) ``cable_states`` and its
    ``payload_position`` (3, m) and ``tension`` (N), and, on a plant level with ``n_level``
    states of its own (:mod:`quadload.plant`), ``level_states``.

    Parameters
    ----------
    diagnostics : dict
        The law's diagnostics, ``{name: width}`` in order.
    n_states : int
        The controller's states.
    n_level : int
        The plant level's own states.
    cable : Layout, optional
        The taut/slack cable's states (before the level's), ``None`` for the rigid cable.

    Returns
    -------
    dict
        Channel name -> slice of a log row.
    """
    fields = [("q", 8), ("qd", 8)] + list(output_layout(diagnostics).fields)
    fields += [("m_l", 1), ("wind_force", WIND_FORCE_LAYOUT.size), ("gust", GUST_LAYOUT.size),
               ("reference", REF_SIZE)]
    if n_states:
        fields.append(("xc", n_states))
    lay = Layout(fields)
    out = dict(lay.slices)
    if not n_states:
        out["xc"] = slice(lay.stop, lay.stop)
    n_cable = 0 if cable is None else cable.size
    if cable is not None:
        c = lay.stop
        out["cable_states"] = slice(c, c + n_cable)
        pp, tn = cable.at.payload_position, cable.at.tension
        out["payload_position"] = slice(c + pp, c + pp + 3)
        out["tension"] = slice(c + tn, c + tn + 1)
    if n_level:
        out["level_states"] = slice(lay.stop + n_cable, lay.stop + n_cable + n_level)
    return out


#: The built-in (paper's) controllers' log layout; ``SimResult.layout`` is each result's own.
LOG = log_layout(PAPER_DIAGNOSTICS, len(PAPER_STATES))
STATE_SIZE = N_PLANT_STATES + len(PAPER_STATES)  # of the paper's law

METRICS_LAYOUT = Layout([
    ("max_abs_error", 4),  # x, y, z, psi over the window
    ("sum_sq_error", 4),
    ("n_window", 1),
    ("max_swing", 2),  # alpha, beta over the window
    ("max_abs_error_all", 4),
    ("max_swing_all", 2),
    ("saturated_steps", 2),  # thrust, tilt (when the controller declares "saturated")
    ("sum_sq_thrust", 1),
    ("max_thrust", 1),
    ("sum_sq_torque", 1),
    ("max_torque", 1),
])
METRICS = dict(METRICS_LAYOUT.slices)
N_METRICS = METRICS_LAYOUT.size

STATUS = {0: "running", 1: "finished", 2: "diverged: non-finite state",
          3: "diverged: angle limit reached"}
