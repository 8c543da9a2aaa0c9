"""Disturbance observers (paper Eq. 15-16, Scenario 1's adaptive observer) and the adaptive
payload-mass law (Eq. 13).

Each function is an elementwise kernel for one axis (or a scalar law), used by the compiled
controller in :mod:`quadload.controllers` and callable from Python with floats or arrays.
"""

from __future__ import annotations

from ._jit import kernel

__all__ = ["ndo_estimate", "ndo_rate", "ado_rate", "mass_law_rate", "OBSERVERS", "MASS_LAWS",
           "observer_estimate", "observer_rate", "mass_estimate", "mass_rate"]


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


# --- the observer and mass-law options of the backstepping law, as composable kernels -------
#: Disturbance observers: none, Eq. (15)/(16), Scenario 1's adaptive observer.
OBSERVERS = {"none": 0, "ndo": 1, "ado": 2}
#: Payload-mass laws: Eq. (13) as printed (with gamma2), without the convergence term
#: (gamma2 = 0), a fixed nominal mass.
MASS_LAWS = {"convergence": 0, "no_convergence": 1, "fixed": 2}
_NDO = OBSERVERS["ndo"]
_ADO = OBSERVERS["ado"]
_FIXED = MASS_LAWS["fixed"]
_NO_CONV = MASS_LAWS["no_convergence"]


@kernel(inline=True)
def observer_estimate(kind, z, k, v):
    """Disturbance estimate of observer ``kind`` (``OBSERVERS``) from its state ``z``, one axis:
    NDO ``z + k v`` (Eq. 15/16), adaptive ``z`` itself, none 0."""
    if kind == _NDO:
        return ndo_estimate(z, k, v)
    if kind == _ADO:
        return z
    return 0.0


@kernel(inline=True)
def observer_rate(kind, z, k, v, model_accel, delta, e2):
    """State rate of observer ``kind``, one axis: :func:`ndo_rate` (Eq. 15/16),
    :func:`ado_rate`, or 0."""
    if kind == _NDO:
        return ndo_rate(z, k, v, model_accel)
    if kind == _ADO:
        return ado_rate(delta, e2)
    return 0.0


@kernel(inline=True)
def mass_estimate(kind, state, nominal):
    """Payload mass the law uses: its state, or ``nominal`` for the fixed law."""
    if kind == _FIXED:
        return nominal
    return state


@kernel(inline=True)
def mass_rate(kind, m_hat, e2w, ww, gamma1, gamma2):
    """Rate of the payload-mass estimate under law ``kind`` (``MASS_LAWS``): Eq. (13)
    (:func:`mass_law_rate`), the same with gamma2 = 0, or 0 for the fixed mass."""
    if kind == _FIXED:
        return 0.0
    if kind == _NO_CONV:
        return mass_law_rate(m_hat, e2w, ww, gamma1, 0.0)
    return mass_law_rate(m_hat, e2w, ww, gamma1, gamma2)
