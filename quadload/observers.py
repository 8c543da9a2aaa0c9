"""Disturbance observers (paper Eq. 15-16, Scenario 1's adaptive observer) and the adaptive
payload-mass law (Eq. 13).

Each function is an elementwise kernel for one axis (or a scalar law), used by the compiled
controller in :mod:`quadload.controllers` and callable from Python with floats or arrays.
"""

from __future__ import annotations

from ._jit import kernel

__all__ = ["ndo_estimate", "ndo_rate", "ado_rate", "mass_law_rate"]


@kernel
def ndo_estimate(z, k, v):
    """``d_hat = z + p``, ``p = k * velocity`` (Eq. 15/16, first line), one axis."""
    return z + k * v


@kernel
def ndo_rate(z, k, v, model_accel):
    """Nonlinear disturbance observer state rate, Eq. (15)/(16), one axis.

    ``z_dot = -k z - k (f_model + k v)`` with ``f_model`` the model acceleration without the
    disturbance: for Eq. (15) ``U/(m_Q + m_hat) - g e3 - m_hat l a/(m_Q + m_hat)``, for Eq. (16)
    ``I^-1 (tau - eta_dot x I eta_dot)``. Then ``d_hat_dot = k (d - d_hat)`` for the true model.
    """
    return -k * z - k * (model_accel + k * v)


@kernel
def ado_rate(delta, e2):
    """Scenario 1's adaptive disturbance observer: ``d_hat_dot = -delta e_2``, one axis."""
    return -delta * e2


@kernel
def mass_law_rate(m_hat, e2w, ww, gamma1, gamma2):
    """Adaptive payload-mass law, Eq. (13).

    ``m_hat_dot = gamma1 e_xi2^T (U_bar + l a) - gamma2 m_hat (U_bar + l a)^T (U_bar + l a)``;
    ``e2w`` is ``e_xi2 . (U_bar + l a)``, ``ww`` is ``|U_bar + l a|^2``. ``gamma2 = 0`` is the law
    without the convergence term (Section 5.2), exactly.
    """
    return gamma1 * e2w - gamma2 * m_hat * ww
