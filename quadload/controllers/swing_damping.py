"""The swing-damping controller: the paper's law (Eq. 10-18: backstepping, NDO, mass law) with
swing-angle and swing-rate feedback into the position loop. Not the paper's.

The law (derivation and gain synthesis in :mod:`analysis.design.swing`, Eq. S1)
-------------------------------------------------------------------------------
The acceleration feedforward xi_d_ddot of Eq. (18) (and of the printed U_bar of Eq. 13)
becomes, on x and y::

    xi_d_ddot,x - (k_angle,x (beta  - beta_r)  + k_rate,x (beta_dot  - rate_x))
    xi_d_ddot,y - (k_angle,y (alpha - alpha_r) + k_rate,y (alpha_dot - rate_y))

(the payload sits at ``xi + l [s_b, c_b s_a, -c_b c_a]``, Eq. 1: beta displaces it along x,
alpha along y). The reference swing (S1') is the swing the payload needs to follow the
reference without being fought (:func:`reference_swing`, ``swing_reference``):

* ``"quasi_static"``: the cable along ``-(xi_d_ddot + g e3)``, ``beta_r = asin(-a_x/|a + g
  e3|)``, ``alpha_r = atan2(-a_y, a_z + g)``, rates zero. It leaves out the pendulum's dynamic
  amplification and the swing's rate, so on the helix the law fights the swing the motion needs
  (2.4x the paper controller's position error on Scenarios 1-3).
* ``"conical"`` (default): the periodic solution of the linear pendulum ``l sigma'' + g sigma =
  -a`` on the reference's osculating circle (rate ``w^2 = |a_h|^2/|v_h|^2``, exact on the
  helix, where ``a'' = -w^2 a``): the quasi-static swing times ``1/(1 - l w^2/g)`` (capped at
  2), its rate ``amp w^2 v_h/(a_z + g)`` (the jerk is ``-w^2 v_h`` on that circle). It needs
  no state and no jerk in the reference vector; at hover it is zero, so the hover design and
  its decay test are the same for both.

Everything else is :func:`~.backstepping.paper_law` unchanged. The gains are
``Gains.swing_angle`` and ``Gains.swing_rate`` (x, y), by default the design of ``quadload tune
--objective swing``; with zero gains the law is the paper's bit for bit.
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
from .modes import paper_modes

__all__ = ["SwingDamping", "SWING_LAYOUT", "SWING_REFERENCES", "swing_correction",
           "reference_swing"]

#: The paper's layout plus the swing gains (x, y) of Eq. (S1).
SWING_LAYOUT = PAPER_LAYOUT.extend((("swing_angle", 2), ("swing_rate", 2),
                                    ("swing_reference", 1)))
#: reference-swing models of Eq. (S1'): packed code of ``SwingDamping.swing_reference``
SWING_REFERENCES = {"quasi_static": 0.0, "conical": 1.0}
_W = SWING_LAYOUT.at
_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at


@dataclass(frozen=True)
class SwingDamping(_PaperParams, Controller):
    """The paper's controller plus swing feedback (Eq. S1 of :mod:`analysis.design.swing`): every
    field of :class:`~quadload.controllers.Backstepping`; the swing gains are ``gains.swing_angle``
    and ``gains.swing_rate``.

    Parameters
    ----------
    swing_reference : {"conical", "quasi_static"}
        Reference swing of Eq. (S1') (module docstring). Default ``"conical"``.

    Example
    -------
    >>> SwingDamping().pack(PlantParams())[SWING_LAYOUT["swing_rate"]].tolist()
    [-2.0, -2.0]
    """

    swing_reference: str = "conical"
    law = "swing_damping"

    def __post_init__(self):
        super().__post_init__()
        if self.swing_reference not in SWING_REFERENCES:
            raise ValueError(f"swing_reference={self.swing_reference!r} is not known; valid: "
                             f"{sorted(SWING_REFERENCES)}")

    @property
    def label(self) -> str:
        """``swing_damping``, the label of the run in results."""
        return "swing_damping"

    def modes(self, plant: PlantParams, reference=None) -> list:
        """The paper's loop modes plus those of the swing feedback: per horizontal axis the
        poles of the hover model (S4) of :mod:`analysis.design.swing` closed with ``K_s`` (position
        loop, swing, observer), so that the pre-run RK4 check sees large swing gains."""
        return paper_modes(self, plant, reference) + swing_feedback_modes(self.gains, plant)

    def pack(self, plant: PlantParams) -> np.ndarray:
        """Packed parameters (``SWING_LAYOUT``) read by the built-in dispatcher."""
        return SWING_LAYOUT.pack(kind=BUILTIN_KINDS["swing_damping"],
                                 swing_angle=self.gains.swing_angle,
                                 swing_rate=self.gains.swing_rate,
                                 swing_reference=SWING_REFERENCES[self.swing_reference],
                                 **self._paper_values(plant))


def swing_feedback_modes(gains, plant: PlantParams) -> list:
    """``[(description, eigenvalue), ...]`` of the hover model (S4) of :mod:`analysis.design.swing`
    per horizontal axis: state ``(x, x_dot, sigma, sigma_dot, d_hat)``, the paper's position
    loop with ``c1, k1``, the NDO's ``k3``, and ``u = -(k_angle sigma + k_rate sigma_dot)``.

    Parameters
    ----------
    gains : Gains
    plant : PlantParams

    Returns
    -------
    list of (str, complex)
    """
    r, g, ll = plant.m_l / plant.m_q, plant.g, plant.l
    out = []
    for ax, (name, sig) in enumerate((("x", "beta"), ("y", "alpha"))):
        c, k, k3 = gains.c1[ax], gains.k1[ax], gains.k3[ax]
        ka, kr = gains.swing_angle[ax], gains.swing_rate[ax]
        xdd = np.array([-(1 + c * k), -(c + k), r * g - ka, -kr, -1.0])
        A = np.zeros((5, 5))
        A[0, 1] = A[2, 3] = 1.0
        A[1] = xdd
        A[3] = -(xdd + np.array([0.0, 0.0, g, 0.0, 0.0])) / ll
        A[4, 2], A[4, 4] = k3 * r * g, -k3
        for lam in np.linalg.eigvals(A):
            out.append((f"swing feedback on {name} ({sig}; swing_angle={ka:g}, swing_rate="
                        f"{kr:g}, l={ll:g} m)", complex(lam)))
    return out


@kernel(inline=True)
def reference_swing(ref, P):
    """The reference swing of Eq. (S1'): ``(beta_r, alpha_r, rate_x, rate_y)`` [rad, rad/s].

    ``quasi_static``: the cable along ``-(xi_d_ddot + g e3)``, no rate. ``conical``: that
    swing times the conical pendulum's amplification ``1/(1 - l w^2/g)`` (capped at 2), with
    ``w^2 = |a_h|^2/|v_h|^2`` the rate of the reference's osculating circle (exact on the helix),
    and the rate ``amp w^2 v_h/(a_z + g)`` (the derivative of the linearised swing along that
    circle, jerk ``-w^2 v_h``); at hover (v_h = 0) both models give zero.

    Parameters
    ----------
    ref : ndarray
        Reference (``REF`` offsets).
    P : ndarray
        Packed ``SWING_LAYOUT`` parameters.

    Returns
    -------
    beta_r, alpha_r : float
        Reference swing angles [rad].
    rate_x, rate_y : float
        Their rates [rad/s].
    """
    nx = ref[_R.xi_d_ddot]
    ny = ref[_R.xi_d_ddot + 1]
    nz = ref[_R.xi_d_ddot + 2] + P[_W.g]
    nrm = np.sqrt(nx * nx + ny * ny + nz * nz)
    beta_r = np.arcsin(-nx / nrm)
    alpha_r = np.arctan2(-ny, nz)
    rate_x = 0.0
    rate_y = 0.0
    if P[_W.swing_reference] > 0.5:
        vx = ref[_R.xi_d_dot]
        vy = ref[_R.xi_d_dot + 1]
        v2 = vx * vx + vy * vy
        if v2 > 1e-9:
            w2 = (nx * nx + ny * ny) / v2
            amp = 1.0 / max(1.0 - P[_W.l] * w2 / P[_W.g], 0.5)
            beta_r *= amp
            alpha_r *= amp
            rate_x = amp * w2 * vx / nz
            rate_y = amp * w2 * vy / nz
    return beta_r, alpha_r, rate_x, rate_y


@kernel(inline=True)
def swing_correction(s, ref, P):
    """The corrections of Eq. (S1) to xi_d_ddot on x and y [m/s^2].

    Parameters
    ----------
    s : ndarray
        Closed-loop state.
    ref : ndarray
        Reference.
    P : ndarray
        Packed ``SWING_LAYOUT`` parameters.

    Returns
    -------
    cx, cy : float
        Corrections [m/s^2].
    """
    beta_r, alpha_r, rate_x, rate_y = reference_swing(ref, P)
    cx = -(P[_W.swing_angle] * (s[_S.beta] - beta_r)
           + P[_W.swing_rate] * (s[_S.beta_dot] - rate_x))
    cy = -(P[_W.swing_angle + 1] * (s[_S.alpha] - alpha_r)
           + P[_W.swing_rate + 1] * (s[_S.alpha_dot] - rate_y))
    return cx, cy
