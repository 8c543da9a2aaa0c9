"""The ``paper`` plant level: Eq. (5)-(6) as the paper prints them (:mod:`quadload.dynamics`).

States: ``q = [x, y, z, alpha, beta, phi, theta, psi]`` and ``q_dot`` (the controller reads and
the level integrates the same 16 slots), no states of its own. The law's thrust U drives the
translation directly (``thrust_model`` "commanded", the literal reading of Eq. (6)) or as
``|U| R(eta) e3`` ("body"); its torque drives the Euler angles' second derivatives.
"""

from __future__ import annotations

import numpy as np

from .._jit import borrowed, kernel
from .._layout import Layout
from ..controllers import builtin_law
from ..controllers.interface import output_layout
from ..dynamics import PLANT_LAYOUT, STATE_LAYOUT, applied_thrust, attitude_accel, plant_accel_sc
from ..trajectory import helix_reference
from ..wind import WIND_FORCE_LAYOUT

__all__ = ["PAPER_STATES", "paper_rhs", "paper_sync", "paper_initial"]

#: The paper level has no states of its own.
PAPER_STATES = Layout([])

_S = STATE_LAYOUT.at
_PL = PLANT_LAYOUT.at
_F = WIND_FORCE_LAYOUT.at
_U = output_layout({}).at

LAW = builtin_law  # the law the module-level (cached) kernels use; rebound for others


@kernel
def paper_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """Right-hand side of the closed loop: ``ds = f(t, s)`` with wind force ``fw`` held.

    ``s = [q(8), qd(8), xc]``; ``plant_p`` (``PLANT_LAYOUT``) is the true plant (the controller's
    model sits in ``P``); ``LAW`` is the controller's kernel (the controller interface).
    The law is inlined into it; its callers pass borrowed arrays
    (:func:`~quadload._jit.borrowed`), so the reference counting of the arguments is a null
    test, not an atomic operation.

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state ``[q(8), qd(8), xc]``.
    m_l : float
        Payload mass [kg], held over the step.
    fw : ndarray
        Generalised wind force (``WIND_FORCE_LAYOUT``) [N, N m], held over the step.
    P : ndarray
        The controller's packed parameters.
    traj : ndarray
        The packed reference (``HELIX_LAYOUT``).
    plant_p : ndarray
        The true plant's packed row (``PLANT_LAYOUT``).
    ref : ndarray
        Reference at ``t`` (``REF_LAYOUT``), written.
    ds : ndarray
        State rates, written.
    aux : ndarray
        The law's outputs, written: thrust U [N] (3), torque tau [N m] (3), diagnostics.
    """
    s = borrowed(s)  # no opaque refcount calls: LLVM may merge the law's loads of s with ours
    ref = borrowed(ref)
    P = borrowed(P)
    ds = borrowed(ds)
    aux = borrowed(aux)
    helix_reference(t, borrowed(traj), ref)
    # the plant's sin/cos of the swing angles, ahead of the law: a law's own sin/cos of them
    # (the paper's law takes them) are then the same calls on the same values, which LLVM
    # removes (one sincos pair per angle per evaluation, not two)
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    LAW(t, s, ref, P, ds, aux)
    ux = aux[_U.thrust]
    uy = aux[_U.thrust + 1]
    uz = aux[_U.thrust + 2]
    if plant_p[_PL.thrust_model] < 0.5:  # "body": the thrust points along the body z axis
        ux, uy, uz = applied_thrust(ux, uy, uz, s[_S.phi], s[_S.theta], s[_S.psi])
    # else "commanded": U drives xi directly, as Eq. (6) reads
    xdd, ydd, zdd, add, bdd = plant_accel_sc((sa, ca, sb, cb), (s[_S.alpha_dot], s[_S.beta_dot]),
                                             (ux, uy, uz),
                                             (fw[_F.F_x], fw[_F.F_y], fw[_F.F_z], fw[_F.F_alpha],
                                              fw[_F.F_beta]), plant_p[_PL.m_q], m_l,
                                             plant_p[_PL.l], plant_p[_PL.g])
    pdd, tdd, sdd = attitude_accel(s[_S.phi_dot], s[_S.theta_dot], s[_S.psi_dot],
                                   aux[_U.torque] + fw[_F.tau_phi],
                                   aux[_U.torque + 1] + fw[_F.tau_theta],
                                   aux[_U.torque + 2] + fw[_F.tau_psi], plant_p[_PL.inertia],
                                   plant_p[_PL.inertia + 1], plant_p[_PL.inertia + 2])
    for i in range(_S.x_dot):
        ds[i] = s[_S.x_dot + i]
    ds[_S.x_dot] = xdd
    ds[_S.y_dot] = ydd
    ds[_S.z_dot] = zdd
    ds[_S.alpha_dot] = add
    ds[_S.beta_dot] = bdd
    ds[_S.phi_dot] = pdd
    ds[_S.theta_dot] = tdd
    ds[_S.psi_dot] = sdd


@kernel(inline=True)
def paper_sync(s):
    """After a step: nothing to write (the controller's slots are the level's states).

    Parameters
    ----------
    s : ndarray
        The closed-loop state after the step; left unchanged.
    """
    return None


def paper_initial(plant, q0, qd0, m_l0) -> np.ndarray:
    """The level's own initial states: none.

    Parameters
    ----------
    plant : PlantParams
        The true plant (unused).
    q0, qd0 : ndarray
        Initial generalised coordinates and rates (8 each) (unused).
    m_l0 : float
        Initial payload mass [kg] (unused).

    Returns
    -------
    ndarray
        An empty array.
    """
    return np.zeros(0)
