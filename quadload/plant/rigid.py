"""The ``rigid`` plant level: the quadrotor a rigid body, the payload as in the paper.

States: the paper's ``q = [x, y, z, alpha, beta, phi, theta, psi]`` and ``q_dot``, then the
controller's states, then the level's own: the body rates ``omega = (p, q, r)`` [rad/s]. The
slots of ``q_dot`` holding the Euler-angle rates are outputs, not states: before the law reads
the state they are written from the body rates (:func:`euler_rates`), and after every step
(:func:`sync_euler_rates`), so a controller reads what it reads on the paper level and no
controller state moves.

Equations:

* translation and swing: Eq. (5)-(6) (:func:`quadload.dynamics.plant_accel_sc`) driven by the
  thrust ``|U| R(phi, theta, psi) e3`` (the body z axis, ZYX Euler angles);
* attitude kinematics: ``eta_dot = W(eta)^-1 omega`` (:func:`euler_rates`);
* Euler's rotational equations with the gyroscopic term:
  ``I omega_dot = tau - omega x (I omega)``, ``tau`` the law's torque plus the wind's, both in
  body axes (:func:`quadload.dynamics.attitude_accel`, the same form in body rates).

The cable force passes through the centre of mass, so it exerts no torque.
"""

from __future__ import annotations

import numpy as np

from .._jit import borrowed, kernel
from .._layout import Layout
from ..controllers import builtin_law
from ..controllers.interface import output_layout
from ..dynamics import PLANT_LAYOUT, STATE_LAYOUT, applied_thrust, attitude_accel, plant_accel_sc
from ..trajectory import helix_reference

__all__ = ["RIGID_STATES", "euler_rates", "body_rates", "rigid_rhs", "sync_euler_rates",
           "rigid_initial"]

#: The rigid level's own states, after the controller's.
RIGID_STATES = Layout([("p", 1), ("q", 1), ("r", 1)])
N_RIGID = RIGID_STATES.size

_S = STATE_LAYOUT.at
_PL = PLANT_LAYOUT.at
_U = output_layout({}).at
_FT = 5  # wind-force slots of the torques (tau_phi, tau_theta, tau_psi) in F_w

LAW = builtin_law  # rebound to each controller's kernel when the level's kernels are built


@kernel
def euler_rates(phi, theta, p, q, r):
    """ZYX Euler-angle rates from body rates: ``eta_dot = W(eta)^-1 omega``.

    Parameters
    ----------
    phi, theta : float or array
        Roll and pitch [rad] (singular at theta = +-pi/2).
    p, q, r : float or array
        Body rates [rad/s].

    Returns
    -------
    phi_dot, theta_dot, psi_dot : float or array
        [rad/s].
    """
    sph = np.sin(phi)
    cph = np.cos(phi)
    u = q * sph + r * cph
    return p + u * np.tan(theta), q * cph - r * sph, u / np.cos(theta)


@kernel
def body_rates(phi, theta, phid, thetad, psid):
    """Body rates from ZYX Euler-angle rates: ``omega = W(eta) eta_dot`` (inverse of
    :func:`euler_rates`).

    Returns
    -------
    p, q, r : float or array
        [rad/s].

    Parameters
    ----------
    phi, theta : float or array
        Roll and pitch [rad].
    phid, thetad, psid : float or array
        Euler-angle rates [rad/s].
    """
    sph = np.sin(phi)
    cph = np.cos(phi)
    sth = np.sin(theta)
    cth = np.cos(theta)
    return (phid - sth * psid, cph * thetad + sph * cth * psid,
            -sph * thetad + cph * cth * psid)


@kernel(inline=True)
def sync_euler_rates(s, o):
    """Write the Euler-angle rates of ``s`` from its body rates at offset ``o``.

    Parameters
    ----------
    s : ndarray
        Closed-loop state, written in its Euler-rate slots.
    o : int
        Offset of the body rates p, q, r in ``s``.
    """
    pd, td, sd = euler_rates(s[_S.phi], s[_S.theta], s[o], s[o + 1], s[o + 2])
    s[_S.phi_dot] = pd
    s[_S.theta_dot] = td
    s[_S.psi_dot] = sd


@kernel(inline=True)
def translation_rows(s, sa, ca, sb, cb, thrust, m_l, fw, plant_p, ds):
    """Translation and swing rows of ``ds`` (and ``ds[:8] = q_dot``) for a body-z thrust of
    magnitude ``thrust`` [N]; the attitude rows are left to the caller."""
    ux, uy, uz = applied_thrust(0.0, 0.0, thrust, s[_S.phi], s[_S.theta], s[_S.psi])
    xdd, ydd, zdd, add, bdd = plant_accel_sc((sa, ca, sb, cb), (s[_S.alpha_dot], s[_S.beta_dot]),
                                             (ux, uy, uz), (fw[0], fw[1], fw[2], fw[3], fw[4]),
                                             plant_p[_PL.m_q], m_l, plant_p[_PL.l],
                                             plant_p[_PL.g])
    for i in range(_S.x_dot):
        ds[i] = s[_S.x_dot + i]
    ds[_S.x_dot] = xdd
    ds[_S.y_dot] = ydd
    ds[_S.z_dot] = zdd
    ds[_S.alpha_dot] = add
    ds[_S.beta_dot] = bdd
    ds[_S.phi_dot] = 0.0  # outputs, not states (sync_euler_rates)
    ds[_S.theta_dot] = 0.0
    ds[_S.psi_dot] = 0.0


@kernel
def rigid_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """Right-hand side of the closed loop on the ``rigid`` level (the signature of
    :func:`quadload.plant.paper.paper_rhs`); the body rates are the last 3 entries of ``s``.

    ``s``'s Euler-rate slots are written from the body rates first (the law reads them).

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state (plant, controller, level states).
    m_l : float
        Payload mass over the step [kg].
    fw : ndarray
        Generalised wind force of the step (8).
    P : ndarray
        The controller's packed parameters.
    traj : ndarray
        The packed reference trajectory.
    plant_p : ndarray
        The level's packed true plant row.
    ref : ndarray
        Work array for the reference at ``t``.
    ds : ndarray
        Rates of ``s``, written.
    aux : ndarray
        The law's outputs, written.
    """
    s = borrowed(s)
    ref = borrowed(ref)
    P = borrowed(P)
    ds = borrowed(ds)
    aux = borrowed(aux)
    o = s.shape[0] - N_RIGID
    sync_euler_rates(s, o)
    helix_reference(t, borrowed(traj), ref)
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    LAW(t, s, ref, P, ds, aux)
    thrust = np.sqrt(aux[_U.thrust] ** 2 + aux[_U.thrust + 1] ** 2 + aux[_U.thrust + 2] ** 2)
    translation_rows(s, sa, ca, sb, cb, thrust, m_l, fw, plant_p, ds)
    dp, dq, dr = attitude_accel(s[o], s[o + 1], s[o + 2], aux[_U.torque] + fw[_FT],
                                aux[_U.torque + 1] + fw[_FT + 1],
                                aux[_U.torque + 2] + fw[_FT + 2], plant_p[_PL.inertia],
                                plant_p[_PL.inertia + 1], plant_p[_PL.inertia + 2])
    ds[o] = dp
    ds[o + 1] = dq
    ds[o + 2] = dr


@kernel(inline=True)
def rigid_sync(s):
    """After a step: the Euler-rate slots from the body rates (the last 3 entries)."""
    sync_euler_rates(s, s.shape[0] - N_RIGID)


def rigid_initial(plant, q0, qd0) -> np.ndarray:
    """The level's initial states: the body rates of the initial Euler-angle rates.

    Parameters
    ----------
    plant : PlantParams
    q0, qd0 : array (8,)
        Initial coordinates and rates (the Euler-angle rates in ``qd0[5:8]``).

    Returns
    -------
    ndarray (3,)
        ``(p, q, r)`` [rad/s].
    """
    return np.array(body_rates.py_func(q0[5], q0[6], qd0[5], qd0[6], qd0[7]), float)
