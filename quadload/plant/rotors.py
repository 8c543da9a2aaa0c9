"""The ``rotors`` plant level: the ``rigid`` level driven by four rotors with motor lag.

States after the controller's: the body rates ``(p, q, r)`` [rad/s] and the rotor speeds
``w_1..w_4`` [rad/s]. Rotor i gives thrust ``f_i = k_f w_i^2`` along body z and reaction torque
``+-k_m w_i^2`` about it (:class:`quadload.params.RotorParams`: "+" layout, rotor 1 on +x, 2 on
+y, 3 on -x, 4 on -y; 1 and 3 clockwise seen from above, their reaction torque +z).

Allocation (:func:`mix`): the controller's thrust magnitude ``T = |U|`` and torque ``tau``
(body axes) give the rotor thrusts by the exact inverse of

    T = f1 + f2 + f3 + f4,  tau_x = L (f2 - f4),  tau_y = L (f3 - f1),
    tau_z = c (f1 - f2 + f3 - f4),  c = k_m / k_f,

then saturation: each rotor's thrust clipped to ``[0, thrust_max_per_rotor]`` on its own (no
priority between thrust and torques: with a clipped rotor, the produced thrust and torques
differ from the commanded ones). The commanded speed ``sqrt(f_i / k_f)`` is reached through the
motor lag ``w_i_dot = (w_i_cmd - w_i) / tau_motor``; the forces are those of the actual speeds.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import borrowed, kernel
from .._layout import Layout
from ..controllers import builtin_law
from ..controllers.interface import output_layout
from ..dynamics import PLANT_LAYOUT, STATE_LAYOUT, attitude_accel
from ..params import PlantParams
from ..trajectory import helix_reference
from .rigid import rigid_initial, sync_euler_rates, translation_rows

__all__ = ["ROTOR_STATES", "ROTOR_PLANT_LAYOUT", "mix", "rotor_wrench", "rotors_rhs",
           "rotors_sync", "rotors_initial", "pack_rotors"]

#: The rotors level's own states, after the controller's.
ROTOR_STATES = Layout([("p", 1), ("q", 1), ("r", 1), ("w", 4)])
N_ROTOR = ROTOR_STATES.size
#: The true plant row of the rotors level: the paper's row, then the rotors.
ROTOR_PLANT_LAYOUT = PLANT_LAYOUT.extend([("arm_length", 1), ("k_thrust", 1), ("k_drag", 1),
                                          ("tau_motor", 1), ("thrust_max", 1)])

_S = STATE_LAYOUT.at
_PL = ROTOR_PLANT_LAYOUT.at
_U = output_layout({}).at
_FT = 5  # wind-force slots of the torques in F_w

LAW = builtin_law  # rebound to each controller's kernel when the level's kernels are built


@kernel
def mix(thrust, tx, ty, tz, arm, k_f, k_m, f_max):
    """Rotor thrusts [N] for thrust ``thrust`` [N] and body torques ``tx, ty, tz`` [N m]: the
    exact allocation, each rotor then clipped to ``[0, f_max]`` (module docstring).

    Returns
    -------
    f1, f2, f3, f4 : float

    Parameters
    ----------
    thrust : float
        Collective thrust [N].
    tx, ty, tz : float
        Body torques [N m].
    arm : float
        Arm length [m].
    k_f, k_m : float
        Thrust [N s^2/rad^2] and drag [N m s^2/rad^2] coefficients.
    f_max : float
        Largest thrust per rotor [N].
    """
    c = k_m / k_f
    a = 0.25 * thrust
    f1 = a - ty / (2.0 * arm) + tz / (4.0 * c)
    f2 = a + tx / (2.0 * arm) - tz / (4.0 * c)
    f3 = a + ty / (2.0 * arm) + tz / (4.0 * c)
    f4 = a - tx / (2.0 * arm) - tz / (4.0 * c)
    return (min(max(f1, 0.0), f_max), min(max(f2, 0.0), f_max), min(max(f3, 0.0), f_max),
            min(max(f4, 0.0), f_max))


@kernel
def rotor_wrench(w1, w2, w3, w4, arm, k_f, k_m):
    """Thrust [N] and body torques [N m] of rotor speeds ``w1..w4`` [rad/s].

    Returns
    -------
    thrust, tx, ty, tz : float

    Parameters
    ----------
    w1, w2, w3, w4 : float
        Rotor speeds [rad/s].
    arm : float
        Arm length [m].
    k_f, k_m : float
        Thrust and drag coefficients.
    """
    f1 = k_f * w1 * abs(w1)
    f2 = k_f * w2 * abs(w2)
    f3 = k_f * w3 * abs(w3)
    f4 = k_f * w4 * abs(w4)
    return (f1 + f2 + f3 + f4, arm * (f2 - f4), arm * (f3 - f1),
            (k_m / k_f) * (f1 - f2 + f3 - f4))


@kernel
def rotors_rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux):
    """Right-hand side of the closed loop on the ``rotors`` level (the signature of
    :func:`quadload.plant.paper.paper_rhs`); ``s`` ends with the body rates and the rotor speeds,
    and ``plant_p`` is a :data:`ROTOR_PLANT_LAYOUT` row. ``s``'s Euler-rate slots are written from
    the body rates first (the law reads them).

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
    o = s.shape[0] - N_ROTOR
    ow = o + 3
    sync_euler_rates(s, o)
    helix_reference(t, borrowed(traj), ref)
    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    LAW(t, s, ref, P, ds, aux)
    arm = plant_p[_PL.arm_length]
    k_f = plant_p[_PL.k_thrust]
    k_m = plant_p[_PL.k_drag]
    t_cmd = np.sqrt(aux[_U.thrust] ** 2 + aux[_U.thrust + 1] ** 2 + aux[_U.thrust + 2] ** 2)
    f1, f2, f3, f4 = mix(t_cmd, aux[_U.torque], aux[_U.torque + 1], aux[_U.torque + 2], arm,
                         k_f, k_m, plant_p[_PL.thrust_max])
    rate = 1.0 / plant_p[_PL.tau_motor]
    ds[ow] = (np.sqrt(f1 / k_f) - s[ow]) * rate
    ds[ow + 1] = (np.sqrt(f2 / k_f) - s[ow + 1]) * rate
    ds[ow + 2] = (np.sqrt(f3 / k_f) - s[ow + 2]) * rate
    ds[ow + 3] = (np.sqrt(f4 / k_f) - s[ow + 3]) * rate
    thrust, tx, ty, tz = rotor_wrench(s[ow], s[ow + 1], s[ow + 2], s[ow + 3], arm, k_f, k_m)
    translation_rows(s, sa, ca, sb, cb, thrust, m_l, fw, plant_p, ds)
    dp, dq, dr = attitude_accel(s[o], s[o + 1], s[o + 2], tx + fw[_FT], ty + fw[_FT + 1],
                                tz + fw[_FT + 2], plant_p[_PL.inertia],
                                plant_p[_PL.inertia + 1], plant_p[_PL.inertia + 2])
    ds[o] = dp
    ds[o + 1] = dq
    ds[o + 2] = dr


@kernel(inline=True)
def rotors_sync(s):
    """After a step: the Euler-rate slots from the body rates.

    Parameters
    ----------
    s : ndarray
        Closed-loop state, written in its Euler-rate slots.
    """
    sync_euler_rates(s, s.shape[0] - N_ROTOR)


def pack_rotors(plant: PlantParams, thrust_model_code: int) -> np.ndarray:
    """The true plant as a :data:`ROTOR_PLANT_LAYOUT` row.

    Parameters
    ----------
    plant : PlantParams
        With ``level = "rotors"``.
    thrust_model_code : int
        ``THRUST_MODELS`` code, packed as on the paper level (the thrust is along body z on
        this level whatever it says).

    Returns
    -------
    ndarray
    """
    r = plant.rotors
    return ROTOR_PLANT_LAYOUT.pack(m_q=plant.m_q, l=plant.l, g=plant.g, inertia=plant.inertia,
                                   thrust_model=thrust_model_code, arm_length=r.arm_length,
                                   k_thrust=r.k_thrust, k_drag=r.k_drag,
                                   tau_motor=r.tau_motor, thrust_max=r.thrust_max_per_rotor)


def rotors_initial(plant: PlantParams, q0, qd0, m_l0: float) -> np.ndarray:
    """The level's initial states: body rates of the initial Euler rates, and each rotor at
    the speed that, with no torque, holds the vehicle and its payload ``m_l0`` in hover.

    Parameters
    ----------
    plant : PlantParams
    q0, qd0 : array (8,)
    m_l0 : float
        Payload mass at t = 0 [kg].

    Returns
    -------
    ndarray (7,)
        ``(p, q, r, w_1, w_2, w_3, w_4)``.
    """
    f = min((plant.m_q + m_l0) * plant.g / 4.0, plant.rotors.thrust_max_per_rotor)
    w = math.sqrt(f / plant.rotors.k_thrust)
    return np.concatenate([rigid_initial(plant, q0, qd0), [w, w, w, w]])
