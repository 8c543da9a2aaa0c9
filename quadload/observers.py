"""Disturbance observers (paper Eq. 15-16, Scenario 1's adaptive observer) and the adaptive
payload-mass law (Eq. 13).

Each function is an elementwise kernel for one axis (or a scalar law), used by the compiled
controller in :mod:`quadload.controllers` and callable from Python with floats or arrays.
"""

from __future__ import annotations

from ._jit import kernel

__all__ = ["ndo_estimate", "ndo_rate", "ado_rate", "mass_law_rate", "mass_error_estimate"]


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

    The toolkit's variants (not the paper's; :mod:`quadload.controllers`, ``mass_law``) call this
    with ``m_hat - m_ref`` in place of ``m_hat``, i.e. a leakage towards ``m_ref`` rather than
    towards 0: ``m_ref = m_prior`` ("prior") or ``m_ref = m_hat + m_tilde_hat`` ("composite",
    :func:`mass_error_estimate`).
    """
    return gamma1 * e2w - gamma2 * m_hat * ww


@kernel
def mass_error_estimate(m_model, dw, ww):
    """Payload-mass error ``m_tilde = m_L - m_hat`` read off the Eq. (15) observer (toolkit's own).

    With no wind the position observer settles at ``d_hat = -m_tilde (W + l a)/(m_Q + m_L)``
    (the model acceleration ``U/(m_Q + m_hat) - g e3 - m_hat l a/(m_Q + m_hat)`` that Eq. (15)
    assumes differs from the true one by exactly this), so

    ``m_tilde_hat = -(m_Q + m_hat) d_hat . (W + l a) / |W + l a|^2``,

    which has the sign of ``m_tilde`` and vanishes with it (it is ``m_tilde (m_Q + m_hat)/(m_Q +
    m_L)``, the first-order inversion). Wind in ``d_hat`` along ``W + l a`` biases it.

    Parameters
    ----------
    m_model : float
        ``m_Q + m_hat`` [kg].
    dw : float
        ``d_hat . (W + l a)`` [m^2/s^4].
    ww : float
        ``|W + l a|^2`` [m^2/s^4]; ``W`` contains ``g e3``, so it is about ``g^2`` in flight
        (values below 1e-9 give 0).

    Returns
    -------
    float
        ``m_tilde_hat`` [kg].

    Example
    -------
    >>> round(mass_error_estimate(2.0, -0.5 * 9.81**2 / 2.5, 9.81**2), 3)
    0.4
    """
    if ww < 1e-9:
        return 0.0
    return -m_model * dw / ww
