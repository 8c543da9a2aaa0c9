"""Disturbance observers (paper Eq. 15-16, Scenario 1's adaptive observer) and the adaptive
payload-mass law (Eq. 13).

Each function is an elementwise kernel for one axis (or a scalar law), used by the compiled
controller in :mod:`quadload.controllers` and callable from Python with floats or arrays.
"""

from __future__ import annotations

from ._jit import kernel

__all__ = ["ndo_estimate", "ndo_rate", "ado_rate", "mass_law_rate", "mass_error_estimate",
           "OBSERVERS", "MASS_LAWS", "observer_estimate", "observer_rate", "mass_estimate",
           "mass_rate", "mass_reference", "mass_observer"]


@kernel
def ndo_estimate(z, k, v):
    """``d_hat = z + p``, ``p = k * velocity`` (Eq. 15/16, first line), one axis.

    Parameters
    ----------
    z : float
        Observer state.
    k : float
        Gain.
    v : float
        Velocity (or angular rate).

    Returns
    -------
    float
        ``d_hat``.
    """
    return z + k * v


@kernel
def ndo_rate(z, k, v, model_accel):
    """Nonlinear disturbance observer state rate, Eq. (15)/(16), one axis.

    ``z_dot = -k z - k (f_model + k v)`` with ``f_model`` the model acceleration without the
    disturbance: for Eq. (15) ``U/(m_Q + m_hat) - g e3 - m_hat l a/(m_Q + m_hat)``, for Eq. (16)
    ``I^-1 (tau - eta_dot x I eta_dot)``. Then ``d_hat_dot = k (d - d_hat)`` for the true model.

    Parameters
    ----------
    z : float
        Observer state.
    k : float
        Gain.
    v : float
        Velocity (or angular rate).
    model_accel : float
        ``f_model`` of the axis.

    Returns
    -------
    float
        ``z_dot``.
    """
    return -k * z - k * (model_accel + k * v)


@kernel
def ado_rate(delta, e2):
    """Scenario 1's adaptive disturbance observer: ``d_hat_dot = -delta e_2``, one axis.

    Parameters
    ----------
    delta : float
        Observer gain.
    e2 : float
        Backstepping error e_2 of the axis.

    Returns
    -------
    float
        ``d_hat_dot``.
    """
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

    Parameters
    ----------
    m_hat : float
        Estimate [kg] (or ``m_hat - m_ref`` for the variants).
    e2w : float
        ``e_xi2 . (U_bar + l a)``.
    ww : float
        ``|U_bar + l a|^2``.
    gamma1, gamma2 : float
        Adaptation and convergence gains.

    Returns
    -------
    float
        ``m_hat_dot`` [kg/s].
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


# --- the observer and mass-law options of the backstepping law, as composable kernels -------
#: Disturbance observers: none, Eq. (15)/(16), Scenario 1's adaptive observer.
OBSERVERS = {"none": 0, "ndo": 1, "ado": 2}
#: Payload-mass laws: Eq. (13) as printed (with gamma2), without the convergence term
#: (gamma2 = 0), a fixed nominal mass, and the toolkit's variants (not the paper's) that leak
#: towards a reference m_ref instead of 0: "composite" (m_ref = m_hat + m_tilde_hat read off the
#: Eq. 15 observer, :func:`mass_error_estimate`) and "prior" (m_ref = m_prior).
MASS_LAWS = {"convergence": 0, "no_convergence": 1, "fixed": 2, "composite": 3, "prior": 4}
_NONE = OBSERVERS["none"]
_NDO = OBSERVERS["ndo"]
_ADO = OBSERVERS["ado"]
_FIXED = MASS_LAWS["fixed"]
_NO_CONV = MASS_LAWS["no_convergence"]
_COMPOSITE = MASS_LAWS["composite"]
_PRIOR = MASS_LAWS["prior"]


@kernel
def mass_observer(obs, mass_law):
    """Kind of the position observer's states: ``obs``, except that the composite mass law with
    no observer runs an Eq. (15) observer of its own (its estimate not fed to U).

    Parameters
    ----------
    obs : int
        ``OBSERVERS`` code of the position observer.
    mass_law : int
        ``MASS_LAWS`` code.

    Returns
    -------
    int
        ``OBSERVERS`` code of the states it runs.
    """
    if obs == _NONE and mass_law == _COMPOSITE:
        return _NDO
    return obs


@kernel
def mass_reference(mass_law, m_hat, m_model, dw, ww, m_prior):
    """The leakage target m_ref of the variants: ``m_hat + m_tilde_hat`` (composite, with
    ``m_model = m_Q + m_hat``, ``dw = d_hat^T (W + l a)``, ``ww = |W + l a|^2``) or
    ``m_prior`` (prior); 0 for the paper's laws.

    Parameters
    ----------
    mass_law : int
        ``MASS_LAWS`` code.
    m_hat : float
        Estimate [kg].
    m_model : float
        ``m_Q + m_hat`` [kg].
    dw : float
        ``d_hat . (W + l a)``.
    ww : float
        ``|W + l a|^2``.
    m_prior : float
        The prior's mass [kg].

    Returns
    -------
    float
        ``m_ref`` [kg].
    """
    if mass_law == _COMPOSITE:
        return m_hat + mass_error_estimate(m_model, dw, ww)
    if mass_law == _PRIOR:
        return m_prior
    return 0.0


@kernel
def observer_estimate(kind, z1, z2, z3, k1, k2, k3, v1, v2, v3):
    """Disturbance estimate of observer ``kind`` (``OBSERVERS``) on three axes from its states
    ``z``: NDO ``z + k v`` (Eq. 15/16, :func:`ndo_estimate`), adaptive ``z`` itself, none 0.
    (One branch for the three axes: the compiled batch kernel stays small.)

    Parameters
    ----------
    kind : int
        ``OBSERVERS`` code.
    z1, z2, z3 : float
        States.
    k1, k2, k3 : float
        NDO gains.
    v1, v2, v3 : float
        Velocities (or rates).

    Returns
    -------
    d1, d2, d3 : float
        Estimates.
    """
    if kind == _NDO:
        return ndo_estimate(z1, k1, v1), ndo_estimate(z2, k2, v2), ndo_estimate(z3, k3, v3)
    if kind == _ADO:
        return z1, z2, z3
    return 0.0, 0.0, 0.0


@kernel
def observer_rate(kind, z, k, v, f, d, e):
    """State rates of observer ``kind`` on three axes: :func:`ndo_rate` (Eq. 15/16, states
    ``z``, gains ``k``, velocities ``v``, model accelerations ``f``), :func:`ado_rate` (gains
    ``d``, errors ``e``), or 0; each argument after ``kind`` is a 3-tuple, one entry per
    axis.

    Parameters
    ----------
    kind : int
        ``OBSERVERS`` code.
    z, k, v, f, d, e : 3-tuples of float
        States, NDO gains, velocities (or rates), model accelerations, adaptive observer
        gains, backstepping errors e_2.

    Returns
    -------
    r1, r2, r3 : float
        State rates.
    """
    if kind == _NDO:
        return (ndo_rate(z[0], k[0], v[0], f[0]), ndo_rate(z[1], k[1], v[1], f[1]),
                ndo_rate(z[2], k[2], v[2], f[2]))
    if kind == _ADO:
        return ado_rate(d[0], e[0]), ado_rate(d[1], e[1]), ado_rate(d[2], e[2])
    return 0.0, 0.0, 0.0


@kernel
def mass_estimate(kind, state, nominal):
    """Payload mass the law uses: its state, or ``nominal`` for the fixed law.

    Parameters
    ----------
    kind : int
        ``MASS_LAWS`` code.
    state : float
        The law's state.
    nominal : float
        The fixed law's mass [kg].

    Returns
    -------
    float
        Mass [kg].
    """
    if kind == _FIXED:
        return nominal
    return state


@kernel
def mass_rate(kind, m_hat, e2w, ww, gamma1, gamma2, m_ref):
    """Rate of the payload-mass estimate under law ``kind`` (``MASS_LAWS``): Eq. (13)
    (:func:`mass_law_rate`), the same with gamma2 = 0, 0 for the fixed mass, or the variants'
    leakage towards ``m_ref`` (:func:`mass_reference`):
    ``gamma1 e_xi2 . v - gamma2 (m_hat - m_ref) |v|^2``.

    Parameters
    ----------
    kind : int
        ``MASS_LAWS`` code.
    m_hat : float
        Estimate [kg].
    e2w, ww : float
        As in :func:`mass_law_rate`.
    gamma1, gamma2 : float
        Gains.
    m_ref : float
        Leakage target of the variants [kg].

    Returns
    -------
    float
        ``m_hat_dot`` [kg/s].
    """
    if kind == _FIXED:
        return 0.0
    if kind == _NO_CONV:
        return mass_law_rate(m_hat, e2w, ww, gamma1, 0.0)
    if kind == _COMPOSITE or kind == _PRIOR:
        return mass_law_rate(m_hat - m_ref, e2w, ww, gamma1, gamma2)
    return mass_law_rate(m_hat, e2w, ww, gamma1, gamma2)
