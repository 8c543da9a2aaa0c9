"""Reference trajectories with analytic derivatives, and payload-mass schedules.

The paper's Section 5 reference is the helix ``xi_d = [sin t, cos t, 2 + 0.1 t]`` m with
``psi_d = 2`` rad. :class:`Helix` generalises it (radius, rate, climb, yaw); radius 0 and climb 0
give a hover point. A reference is packed into a float array for the compiled simulator and
evaluated by :func:`helix_reference`, the one implementation used everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from ._layout import Layout
from .params import RANGES, _finite, _Validated, check_range

__all__ = ["Helix", "MassSchedule", "helix_reference", "REF_SIZE", "REF_LAYOUT", "HELIX_LAYOUT"]

#: The reference every controller reads: xi_d, its two derivatives, psi_d and its two.
REF_LAYOUT = Layout([("xi_d", 3), ("xi_d_dot", 3), ("xi_d_ddot", 3), ("psi_d", 1),
                     ("psi_d_dot", 1), ("psi_d_ddot", 1)])
REF_SIZE = REF_LAYOUT.size
_R = REF_LAYOUT.at
#: The packed helix read by :func:`helix_reference`.
HELIX_LAYOUT = Layout([("radius", 1), ("rate", 1), ("z0", 1), ("climb", 1), ("psi", 1)])
_H = HELIX_LAYOUT.at


@dataclass(frozen=True)
class Helix(_Validated):
    """``xi_d = [r sin(w t), r cos(w t), z0 + vz t]``, ``psi_d`` constant.

    Parameters
    ----------
    radius : float
        Helix radius r [m], >= 0. Paper: 1.
    rate : float
        Angular rate w [rad/s]. Paper: 1.
    z0 : float
        Initial altitude [m]. Paper: 2.
    climb : float
        Climb rate vz [m/s]. Paper: 0.1.
    psi : float
        Desired yaw psi_d [rad]. Paper: 2.
    """

    radius: float = 1.0
    rate: float = 1.0
    z0: float = 2.0
    climb: float = 0.1
    psi: float = 2.0

    def __post_init__(self):
        for name, (lo, hi, unit) in (("radius", (0.0, 1e4, "m")),
                                     ("rate", (-1e3, 1e3, "rad/s")), ("z0", (-1e4, 1e4, "m")),
                                     ("climb", (-1e3, 1e3, "m/s")),
                                     ("psi", (-1e3, 1e3, "rad"))):  # physical ranges
            object.__setattr__(self, name, check_range(name, getattr(self, name), lo, hi, unit))

    def pack(self) -> np.ndarray:
        """The helix packed by ``HELIX_LAYOUT`` for the compiled reference."""
        return HELIX_LAYOUT.pack(radius=self.radius, rate=self.rate, z0=self.z0,
                                 climb=self.climb, psi=self.psi)

    def evaluate(self, t) -> np.ndarray:
        """Reference at times ``t``: array (..., 12) = xi_d, xi_d_dot, xi_d_ddot, psi_d, rates."""
        t = np.asarray(t, dtype=float)
        out = np.empty(t.shape + (REF_SIZE,))
        flat_t = t.reshape(-1)
        flat = out.reshape(-1, REF_SIZE)
        p = self.pack()
        for i, ti in enumerate(flat_t):
            helix_reference(ti, p, flat[i])
        return out

    def altitude_range(self, t_final: float):
        """Altitudes [m] at the start and at ``t_final``."""
        return (self.z0, self.z0 + self.climb * t_final)


@kernel(inline=True)
def helix_reference(t, p, out):
    """Fill ``out`` (``REF_LAYOUT``) with the helix reference and its analytic derivatives at
    time t.

    Parameters
    ----------
    t : float
        Time [s].
    p : ndarray
        The packed helix (``HELIX_LAYOUT``).
    out : ndarray
        The reference, written.
    """
    r = p[_H.radius]
    w = p[_H.rate]
    z0 = p[_H.z0]
    vz = p[_H.climb]
    psi = p[_H.psi]
    s = np.sin(w * t)
    c = np.cos(w * t)
    out[_R.xi_d] = r * s
    out[_R.xi_d + 1] = r * c
    out[_R.xi_d + 2] = z0 + vz * t
    out[_R.xi_d_dot] = r * w * c
    out[_R.xi_d_dot + 1] = -r * w * s
    out[_R.xi_d_dot + 2] = vz
    out[_R.xi_d_ddot] = -r * w * w * s
    out[_R.xi_d_ddot + 1] = -r * w * w * c
    out[_R.xi_d_ddot + 2] = 0.0
    out[_R.psi_d] = psi
    out[_R.psi_d_dot] = 0.0
    out[_R.psi_d_ddot] = 0.0


@dataclass(frozen=True)
class MassSchedule(_Validated):
    """Piecewise-constant payload mass: ``masses[j]`` from ``times[j]`` on (times[0] = 0).

    Scenario 2 of the paper: ``MassSchedule(times=(0, 10, 20), masses=(1.5, 1.0, 0.5))``.
    """

    times: tuple = (0.0,)
    masses: tuple = (1.5,)

    def __post_init__(self):
        t = tuple(_finite(f"times[{i}]", v) for i, v in enumerate(np.atleast_1d(self.times)))
        lo, hi, unit, _ = RANGES["m_l"]
        m = tuple(check_range(f"masses[{i}]", v, lo, hi, unit) for i, v in
                  enumerate(np.atleast_1d(self.masses)))
        if len(t) != len(m) or not t:
            raise ValueError(f"times has {len(t)} entries and masses {len(m)}; they must match "
                             "and be non-empty")
        if t[0] != 0.0:
            raise ValueError(f"times[0]={t[0]!r} must be 0 (the schedule starts at t = 0)")
        if any(b <= a for a, b in zip(t, t[1:])):
            raise ValueError(f"times={t!r} must be strictly increasing")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "masses", m)

    def at(self, t) -> np.ndarray:
        """Payload mass [kg] at times ``t`` (piecewise constant, right-continuous)."""
        idx = np.searchsorted(np.asarray(self.times), np.asarray(t, float), side="right") - 1
        return np.asarray(self.masses)[idx]

    @property
    def switch_times(self) -> tuple:
        """Times [s] at which the payload mass changes."""
        return self.times[1:]
