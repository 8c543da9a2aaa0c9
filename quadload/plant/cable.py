"""The rigid cable's tension and the payload's position, from a run's logs, on every level.

The rigid cable (every level's cable today) is a constraint: its tension is the force that
keeps the payload at distance ``l``. From the payload's equation
``m_L xi_L'' = -T n - m_L g e3 + F_L`` (``n`` the unit vector from the quadrotor to the payload)
projected on ``n``, with the wind's force on the payload tangential to the cable (the swing
rows of Eq. (5) carry only its tangential components, ``F_alpha``, ``F_beta``):

    T = -m_L n . (xi_L'' + g e3),   xi_L'' = xi'' + l a(alpha, beta, rates, sigma'')

(``a`` of :func:`quadload.dynamics.payload_accel`), the accelerations those of Eq. (5) under the
thrust the level applies: U ("commanded"), ``|U| R e3`` ("body" and ``rigid``), or the rotors'
thrust along body z (``rotors``, from the logged rotor speeds). A rigid cable is only a model of
a real one while ``T >= 0``: :func:`cable_series` reports where that premise first fails.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics import applied_thrust, payload_accel, payload_position, plant_accel
from ..params import PlantParams
from .rotors import rotor_wrench

__all__ = ["cable_series", "CableSeries"]


@dataclass(frozen=True)
class CableSeries:
    """Cable quantities of one run at the log times.

    Attributes
    ----------
    tension : ndarray (n_log,)
        Tension of the rigid cable [N] (negative: the cable would have to push).
    payload_position : ndarray (n_log, 3)
        Payload position in the world frame [m].
    first_slack_time : float or None
        First log time with negative tension [s] (the rigid-cable premise failed), ``None``
        when it held at every log time.
    """

    tension: np.ndarray
    payload_position: np.ndarray
    first_slack_time: float | None

    def to_json(self) -> dict:
        """The least and largest tension [N] and the first slack time [s] (None if none)."""
        return {"tension_min_N": float(np.nanmin(self.tension)),
                "tension_max_N": float(np.nanmax(self.tension)),
                "first_slack_time_s": self.first_slack_time}


def _applied(result, run, plant: PlantParams):
    """The thrust vector the level applied at the log times, (n_log, 3) [N]."""
    q = result.series("q")[run]
    u = result.series("thrust")[run]
    level = result.meta.get("plant_level", "paper")
    if level == "paper" and result.meta.get("thrust_model", "commanded") == "commanded":
        return u
    if level == "rotors":
        r = plant.rotors
        w = result.series("level_states")[run][:, 3:7]
        mag = rotor_wrench.py_func(w[:, 0], w[:, 1], w[:, 2], w[:, 3], r.arm_length,
                                   r.k_thrust, r.k_drag)[0]
        zero = np.zeros_like(mag)
        return np.stack(applied_thrust.py_func(zero, zero, mag, q[:, 5], q[:, 6], q[:, 7]),
                        axis=1)
    return np.stack(applied_thrust.py_func(u[:, 0], u[:, 1], u[:, 2], q[:, 5], q[:, 6],
                                           q[:, 7]), axis=1)


def cable_series(result, plant: PlantParams, run: int = 0) -> CableSeries:
    """Tension and payload position of run ``run`` of ``result`` (a :class:`SimResult` of
    ``plant``) at its log times.

    Parameters
    ----------
    result : SimResult
    plant : PlantParams
        The plant the run flew (its rotors, for the ``rotors`` level).
    run : int

    Returns
    -------
    CableSeries
    """
    q = result.series("q")[run]
    qd = result.series("qd")[run]
    fw = result.series("wind_force")[run]
    m_l = result.series("m_l")[run][:, 0]
    u = _applied(result, run, plant)
    xdd, ydd, zdd, add, bdd = plant_accel.py_func(
        (q[:, 3], q[:, 4]), (qd[:, 3], qd[:, 4]), tuple(u[:, :3].T), tuple(fw[:, :5].T),
        plant.m_q, m_l, plant.l, plant.g)
    sa, ca, sb, cb = np.sin(q[:, 3]), np.cos(q[:, 3]), np.sin(q[:, 4]), np.cos(q[:, 4])
    a1, a2, a3 = payload_accel.py_func(sa, ca, sb, cb, qd[:, 3], qd[:, 4], add, bdd)
    n = np.stack([sb, cb * sa, -cb * ca], axis=1)  # quadrotor -> payload, unit
    acc = np.stack([xdd + plant.l * a1, ydd + plant.l * a2, zdd + plant.l * a3 + plant.g],
                   axis=1)
    tension = -m_l * np.sum(n * acc, axis=1)
    valid = np.arange(len(result.t)) < result.valid_rows(run)
    slack = np.nonzero(valid & (tension < 0))[0]
    return CableSeries(tension=tension, payload_position=payload_position(q, plant),
                       first_slack_time=float(result.t[slack[0]]) if slack.size else None)
