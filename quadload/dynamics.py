"""The 8-DOF quadrotor + suspended payload model, Eq. (1)-(6) with the corrections of ERRATA.md.

Coordinates ``q = [x, y, z, alpha, beta, phi, theta, psi]``, inertial z up, gravity ``-g e3``.
The payload sits at ``xi + l [s_b, c_b s_a, -c_b c_a]`` (Eq. 1).

The translational and swing rows of Eq. (5) form a coupled 5x5 linear system in
``(xi_ddot, sigma_ddot)``. With ``M12 = m_L l J`` the columns of ``J`` are orthogonal and
``J^T J = diag(c_b^2, 1)``, so the Schur complement is diagonal and the system has the closed form
used in :func:`forward_dynamics` (no matrix solve, exact, vectorised).

The elementwise kernels below (``payload_accel``, ``swing_accel``, ``plant_accel``) take and return
scalars or broadcastable arrays; the same source is compiled by numba for the simulator and run
as numpy code by the public functions, so each equation is written once.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from ._layout import Layout
from .params import PlantParams

__all__ = [
    "STATE_LAYOUT",
    "N_PLANT_STATES",
    "PLANT_LAYOUT",
    "pack_plant",
    "mass_matrix",
    "forward_dynamics",
    "mechanical_energy",
    "payload_position",
    "payload_accel",
    "swing_accel",
    "plant_accel",
    "applied_thrust",
]

Q_FIELDS = ("x", "y", "z", "alpha", "beta", "phi", "theta", "psi")
#: The plant's part of the closed-loop state ``s = [q, q_dot, controller states]``; a
#: controller's own states follow from offset ``N_PLANT_STATES``.
STATE_LAYOUT = Layout([(n, 1) for n in Q_FIELDS] + [(n + "_dot", 1) for n in Q_FIELDS])
N_PLANT_STATES = STATE_LAYOUT.size
#: The true plant as the simulator's kernel reads it (the controllers' model is in their own
#: packed parameters); ``thrust_model`` 0 is "body", 1 "commanded".
PLANT_LAYOUT = Layout([("m_q", 1), ("l", 1), ("g", 1), ("inertia", 3), ("thrust_model", 1)])


def pack_plant(plant: PlantParams, thrust_model_code: int) -> np.ndarray:
    """The true plant packed by :data:`PLANT_LAYOUT` (the payload mass is passed per step).

    Parameters
    ----------
    plant : PlantParams
    thrust_model_code : int
        ``THRUST_MODELS`` code (0 body, 1 commanded).

    Returns
    -------
    ndarray
        The packed row.
    """
    return PLANT_LAYOUT.pack(m_q=plant.m_q, l=plant.l, g=plant.g, inertia=plant.inertia,
                             thrust_model=thrust_model_code)


@kernel
def payload_accel(sa, ca, sb, cb, ad, bd, add, bdd):
    """The vector ``a`` of Eq. (6): a = d^2/dt^2 [s_b, c_b s_a, -c_b c_a].

    Parameters
    ----------
    sa, ca, sb, cb : float or array
        sin/cos of alpha and beta.
    ad, bd, add, bdd : float or array
        alpha_dot, beta_dot, alpha_ddot, beta_ddot [rad/s, rad/s^2].

    Returns
    -------
    a1, a2, a3 : float or array
        Components of ``a`` [1/s^2]; the payload's acceleration relative to the quadrotor is l a.
    """
    a1 = -sb * bd * bd + cb * bdd
    a2 = (-cb * sa * (bd * bd + ad * ad) - 2.0 * sb * ca * bd * ad
          - sb * sa * bdd + cb * ca * add)
    a3 = (cb * ca * (bd * bd + ad * ad) - 2.0 * sb * sa * bd * ad
          + sb * ca * bdd + cb * sa * add)
    return a1, a2, a3


@kernel
def swing_accel(trig, rates, acc, f_sigma, m_l, l, g):
    """Swing rows of Eq. (5)/(6): sigma_ddot given the quadrotor's acceleration xi_ddot.

    ``sigma_ddot = M22^-1 (F_w_sigma - M12^T xi_ddot - m_L l C2 sigma_dot - G2)``, with
    ``M22 = m_L l^2 diag(c_b^2, 1)`` (ERRATA: cos^2 beta, not theta) and ``M12 = m_L l J``
    (ERRATA: the printed "/" is an "l").

    Parameters
    ----------
    trig : tuple (sa, ca, sb, cb) of float or array
        sin/cos of alpha and beta.
    rates : tuple (ad, bd)
        Swing rates [rad/s].
    acc : tuple (xdd, ydd, zdd)
        Quadrotor acceleration [m/s^2] (inertial, z up; gravity is not included in it).
    f_sigma : tuple (f_alpha, f_beta)
        Generalised wind forces on the swing coordinates [N m].
    m_l, l, g : float
        Payload mass [kg], cable length [m], gravity [m/s^2].

    Returns
    -------
    alpha_ddot, beta_ddot : float or array
        [rad/s^2].
    """
    sa, ca, sb, cb = trig
    ad, bd = rates
    xdd, ydd, zdd = acc
    f_alpha, f_beta = f_sigma
    j1 = cb * ca * ydd + cb * sa * zdd
    j2 = cb * xdd - sb * sa * ydd + sb * ca * zdd
    add = (f_alpha / (m_l * l) - j1 + 2.0 * l * sb * cb * ad * bd - g * sa * cb) / (l * cb * cb)
    bdd = (f_beta / (m_l * l) - j2 - l * sb * cb * ad * ad - g * ca * sb) / l
    return add, bdd


@kernel
def plant_accel(angles, rates, thrust, f_w, m_q, m_l, l, g):
    """Solve the coupled translational and swing rows of Eq. (5) in closed form.

    Rows 1-3: ``m xi_ddot + m_L l (J sigma_ddot + h) = U + F_w_xi - m g e3``; rows 4-5: the swing
    equation :func:`swing_accel`. Eliminating xi_ddot with ``J^T J = diag(c_b^2, 1)`` gives
    ``sigma_ddot = (m / m_Q) S(R / m)`` where ``S`` is the swing equation and
    ``R = U + F_w_xi - m g e3 - m_L l h`` the translational force without the unknown term.

    Parameters
    ----------
    angles : tuple (alpha, beta) of float or array
        Swing angles [rad].
    rates : tuple (alpha_dot, beta_dot)
        [rad/s].
    thrust : tuple (ux, uy, uz)
        Inertial thrust U [N].
    f_w : tuple (F_x, F_y, F_z, F_alpha, F_beta)
        Generalised wind forces [N, N m].
    m_q, m_l, l, g : float
        Quadrotor and payload mass [kg], cable length [m], gravity [m/s^2].

    Returns
    -------
    xdd, ydd, zdd, alpha_ddot, beta_ddot : float or array
        Quadrotor translational acceleration [m/s^2] and swing angular accelerations [rad/s^2].
    """
    alpha, beta = angles
    return plant_accel_sc((np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)), rates,
                          thrust, f_w, m_q, m_l, l, g)


@kernel
def plant_accel_sc(trig, rates, thrust, f_w, m_q, m_l, l, g):
    """:func:`plant_accel` given ``trig = (sin alpha, cos alpha, sin beta, cos beta)`` (the
    simulator computes them once per evaluation, ahead of the law, which then shares them);
    ``rates = (alpha_dot, beta_dot)``, ``thrust = (ux, uy, uz)``, ``f_w`` the wind's
    ``(F_x, F_y, F_z, F_alpha, F_beta)``."""
    sa, ca, sb, cb = trig
    ad, bd = rates
    ux, uy, uz = thrust
    fx, fy, fz, fa, fb = f_w
    m = m_q + m_l
    h1, h2, h3 = payload_accel(sa, ca, sb, cb, ad, bd, 0.0, 0.0)
    rx = (ux + fx - m_l * l * h1) / m
    ry = (uy + fy - m_l * l * h2) / m
    rz = (uz + fz - m_l * l * h3) / m - g
    add0, bdd0 = swing_accel(trig, rates, (rx, ry, rz), (fa, fb), m_l, l, g)
    add = add0 * (m / m_q)
    bdd = bdd0 * (m / m_q)
    a1, a2, a3 = payload_accel(sa, ca, sb, cb, ad, bd, add, bdd)
    xdd = (ux + fx - m_l * l * a1) / m
    ydd = (uy + fy - m_l * l * a2) / m
    zdd = (uz + fz - m_l * l * a3) / m - g
    return xdd, ydd, zdd, add, bdd


@kernel
def attitude_accel(phid, thetad, psid, tx, ty, tz, ix, iy, iz):
    """Eq. (6), attitude rows: eta_ddot = I^-1 (tau - eta_dot x (I eta_dot)).

    ``tx, ty, tz`` are the total torques (control plus wind) [N m]; ERRATA: the garbled C3 is
    replaced by this form, which conserves the rotational kinetic energy.
    """
    cx = thetad * (iz * psid) - psid * (iy * thetad)
    cy = psid * (ix * phid) - phid * (iz * psid)
    cz = phid * (iy * thetad) - thetad * (ix * phid)
    return (tx - cx) / ix, (ty - cy) / iy, (tz - cz) / iz


@kernel
def applied_thrust(ux, uy, uz, phi, theta, psi):
    """Thrust the rotors produce: ``T R(phi, theta, psi) e3`` with ``T = |U|`` (paper Section 2.1).

    The controller commands the inertial vector U; the vehicle can only point its thrust along
    its body z axis, so the attitude error reaches the translational dynamics through here.

    Parameters
    ----------
    ux, uy, uz : float or array
        Commanded inertial thrust U [N].
    phi, theta, psi : float or array
        Euler angles [rad].

    Returns
    -------
    fx, fy, fz : float or array
        Applied force [N], inertial frame.
    """
    T = np.sqrt(ux * ux + uy * uy + uz * uz)
    cph = np.cos(phi)
    sph = np.sin(phi)
    cth = np.cos(theta)
    sth = np.sin(theta)
    cps = np.cos(psi)
    sps = np.sin(psi)
    return (T * (cph * sth * cps + sph * sps), T * (cph * sth * sps - sph * cps), T * cph * cth)


def _split(arr, n, name):
    a = np.asarray(arr, dtype=float)
    if a.shape[-1:] != (n,):
        raise ValueError(f"{name} has shape {a.shape}; its last axis must have length {n}")
    return a


def forward_dynamics(q, qd, thrust, torque, wind_force, plant: PlantParams):
    """Generalised accelerations of Eq. (5)/(6), vectorised over leading batch axes.

    Parameters
    ----------
    q, qd : array_like, shape (..., 8)
        Generalised coordinates ``[x, y, z, alpha, beta, phi, theta, psi]`` [m, rad] and rates.
    thrust : array_like, shape (..., 3)
        Inertial thrust vector U = T R e3 [N].
    torque : array_like, shape (..., 3)
        Control torque tau [N m].
    wind_force : array_like, shape (..., 8)
        Generalised wind force F_w [N, N m].
    plant : PlantParams

    Returns
    -------
    qdd : ndarray, shape (..., 8)

    Examples
    --------
    >>> p = PlantParams()
    >>> q = np.zeros(8); u = np.array([0, 0, p.m_total * p.g])
    >>> np.allclose(forward_dynamics(q, q, u, np.zeros(3), np.zeros(8), p), 0)
    True
    """
    q = _split(q, 8, "q")
    qd = _split(qd, 8, "qd")
    u = _split(thrust, 3, "thrust")
    tau = _split(torque, 3, "torque")
    fw = _split(wind_force, 8, "wind_force")
    xdd, ydd, zdd, add, bdd = plant_accel.py_func(
        (q[..., 3], q[..., 4]), (qd[..., 3], qd[..., 4]), (u[..., 0], u[..., 1], u[..., 2]),
        (fw[..., 0], fw[..., 1], fw[..., 2], fw[..., 3], fw[..., 4]),
        plant.m_q, plant.m_l, plant.l, plant.g)
    ix, iy, iz = plant.inertia
    pdd, tdd, sdd = attitude_accel.py_func(qd[..., 5], qd[..., 6], qd[..., 7],
                                           tau[..., 0] + fw[..., 5], tau[..., 1] + fw[..., 6],
                                           tau[..., 2] + fw[..., 7], ix, iy, iz)
    out = np.stack(np.broadcast_arrays(xdd, ydd, zdd, add, bdd, pdd, tdd, sdd), axis=-1)
    return out


def mass_matrix(q, plant: PlantParams):
    """The inertia matrix M(q) of Eq. (5) with the ERRATA corrections, shape (..., 8, 8).

    ``M11 = (m_Q + m_L) I3``, ``M12 = m_L l [[0, c_b], [c_a c_b, -s_a s_b], [s_a c_b, c_a s_b]]``,
    ``M22 = m_L l^2 diag(c_b^2, 1)``, attitude block ``diag(I_x, I_y, I_z)``.

    Parameters
    ----------
    q : array (..., 8)
        Generalised coordinates.
    plant : PlantParams

    Returns
    -------
    ndarray (..., 8, 8)
    """
    q = _split(q, 8, "q")
    sa, ca = np.sin(q[..., 3]), np.cos(q[..., 3])
    sb, cb = np.sin(q[..., 4]), np.cos(q[..., 4])
    m = plant.m_total
    ml = plant.m_l * plant.l
    M = np.zeros(q.shape[:-1] + (8, 8))
    M[..., 0, 0] = M[..., 1, 1] = M[..., 2, 2] = m
    J = [[0.0 * sa, cb], [ca * cb, -sa * sb], [sa * cb, ca * sb]]
    for i in range(3):
        for j in range(2):
            M[..., i, 3 + j] = ml * J[i][j]
            M[..., 3 + j, i] = ml * J[i][j]
    M[..., 3, 3] = ml * plant.l * cb**2
    M[..., 4, 4] = ml * plant.l
    for k in range(3):
        M[..., 5 + k, 5 + k] = plant.inertia[k]
    return M


def mechanical_energy(q, qd, plant: PlantParams):
    """Total mechanical energy [J]: 1/2 qd^T M qd + (m_Q + m_L) g z - m_L g l c_b c_a.

    The attitude block contributes 1/2 eta_dot^T I eta_dot, which Eq. (6) conserves on its own.
    With U = tau = F_w = 0 the energy is conserved; with constant U, ``E - U . xi`` is.

    Parameters
    ----------
    q, qd : array (..., 8)
        Generalised coordinates and their rates.
    plant : PlantParams

    Returns
    -------
    float or ndarray
        Energy [J].
    """
    q = _split(q, 8, "q")
    qd = _split(qd, 8, "qd")
    M = mass_matrix(q, plant)
    kin = 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)
    pot = plant.m_total * plant.g * q[..., 2] - plant.m_l * plant.g * plant.l * np.cos(
        q[..., 4]) * np.cos(q[..., 3])
    return kin + pot


def payload_position(q, plant: PlantParams):
    """Payload position xi_L of Eq. (1), shape (..., 3) [m].

    Parameters
    ----------
    q : array (..., 8)
        Generalised coordinates.
    plant : PlantParams

    Returns
    -------
    ndarray (..., 3)
    """
    q = _split(q, 8, "q")
    a, b = q[..., 3], q[..., 4]
    l = plant.l
    return np.stack([q[..., 0] + l * np.sin(b), q[..., 1] + l * np.cos(b) * np.sin(a),
                     q[..., 2] - l * np.cos(b) * np.cos(a)], axis=-1)
