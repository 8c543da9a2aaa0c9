"""Kernels shared by the built-in laws: attitude extraction and the saturation function."""

from __future__ import annotations

import numpy as np

from .._jit import kernel

__all__ = ["desired_attitude", "sat"]


@kernel
def desired_attitude(ux, uy, uz, psi):
    """Exact inverse of ``U = T R(phi, theta, psi) e3`` with ZYX angles (ERRATA, Section 3).

    ``phi_d = arcsin((U_x s_psi - U_y c_psi) / T)``, ``theta_d = atan2(U_x c_psi + U_y s_psi,
    U_z)``. The paper's printed form lacks the division by T and has the signs of another frame.
    Returns ``(0, 0)`` for T = 0 (python-control's interconnect calls with zero inputs).

    Parameters
    ----------
    ux, uy, uz : float
        The inertial thrust vector U [N].
    psi : float
        Yaw [rad].

    Returns
    -------
    phi_d, theta_d : float
        Desired roll and pitch [rad].

    Example
    -------
    >>> desired_attitude(0.0, 0.0, 1.0, 0.3)
    (0.0, 0.0)
    """
    T = np.sqrt(ux * ux + uy * uy + uz * uz)
    if T < 1e-12:
        return 0.0, 0.0
    sp = np.sin(psi)
    cp = np.cos(psi)
    arg = (ux * sp - uy * cp) / T
    if arg > 1.0:
        arg = 1.0
    elif arg < -1.0:
        arg = -1.0
    return np.arcsin(arg), np.arctan2(ux * cp + uy * sp, uz)


@kernel
def sat(x):
    """Saturation ``sat(x) = clip(x, -1, 1)`` of the SMC reaching law.

    Parameters
    ----------
    x : float

    Returns
    -------
    float
        ``x`` clipped to [-1, 1].
    """
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x
