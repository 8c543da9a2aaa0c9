"""The swing-damping controller: the paper's law (Eq. 10-18: backstepping, NDO, mass law) with
swing-angle and swing-rate feedback into the position loop. Not the paper's.

The law (derivation and gain synthesis in :mod:`analysis.swing`, Eq. S1)
------------------------------------------------------------------------
The acceleration feedforward xi_d_ddot of Eq. (18) (and of the printed U_bar of Eq. 13)
becomes, on x and y::

    xi_d_ddot,x - (k_angle,x (beta  - beta_r)  + k_rate,x beta_dot)
    xi_d_ddot,y - (k_angle,y (alpha - alpha_r) + k_rate,y alpha_dot)

(the payload sits at ``xi + l [s_b, c_b s_a, -c_b c_a]``, Eq. 1: beta displaces it along x,
alpha along y), with ``(alpha_r, beta_r)`` the quasi-static swing of the reference
acceleration (cable along ``-(xi_d_ddot + g e3)``: ``beta_r = asin(-a_x/|a + g e3|)``,
``alpha_r = atan2(-a_y, a_z + g)``; zero at hover). Everything else is
:func:`~.backstepping.paper_law` unchanged. The gains are ``Gains.swing_angle`` and
``Gains.swing_rate`` (x, y), by default the design of ``quadload tune --objective swing``; with
zero gains the law is the paper's bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..dynamics import STATE_LAYOUT
from ..params import PlantParams
from ..trajectory import REF_LAYOUT
from .backstepping import BUILTIN_KINDS, PAPER_LAYOUT, _PaperParams
from .interface import Controller

__all__ = ["SwingDamping", "SWING_LAYOUT", "swing_correction"]

#: The paper's layout plus the swing gains (x, y) of Eq. (S1).
SWING_LAYOUT = PAPER_LAYOUT.extend((("swing_angle", 2), ("swing_rate", 2)))
_W = SWING_LAYOUT.at
_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at


@dataclass(frozen=True)
class SwingDamping(_PaperParams, Controller):
    """The paper's controller plus swing feedback (Eq. S1 of :mod:`analysis.swing`): every field
    of :class:`~quadload.controllers.Backstepping`; the swing gains are ``gains.swing_angle``
    and ``gains.swing_rate``.

    Example
    -------
    >>> SwingDamping().pack(PlantParams())[SWING_LAYOUT["swing_rate"]].tolist()
    [-2.0, -2.0]
    """

    law = "swing_damping"

    @property
    def label(self) -> str:
        return "swing_damping"

    def pack(self, plant: PlantParams) -> np.ndarray:
        """Packed parameters (``SWING_LAYOUT``) read by the built-in dispatcher."""
        return SWING_LAYOUT.pack(kind=BUILTIN_KINDS["swing_damping"],
                                 swing_angle=self.gains.swing_angle,
                                 swing_rate=self.gains.swing_rate, **self._paper_values(plant))


@kernel(inline=True)
def swing_correction(s, ref, P):
    """The corrections of Eq. (S1) to xi_d_ddot on x and y [m/s^2]."""
    nx = ref[_R.xi_d_ddot]
    ny = ref[_R.xi_d_ddot + 1]
    nz = ref[_R.xi_d_ddot + 2] + P[_W.g]
    nrm = np.sqrt(nx * nx + ny * ny + nz * nz)
    beta_r = np.arcsin(-nx / nrm)
    alpha_r = np.arctan2(-ny, nz)
    cx = -(P[_W.swing_angle] * (s[_S.beta] - beta_r) + P[_W.swing_rate] * s[_S.beta_dot])
    cy = -(P[_W.swing_angle + 1] * (s[_S.alpha] - alpha_r)
           + P[_W.swing_rate + 1] * s[_S.alpha_dot])
    return cx, cy
