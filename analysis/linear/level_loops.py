"""The plant of any plant level (``rigid``, ``rotors``) as a python-control I/O system, for the
loop analysis (:mod:`analysis.linear.loops`).

The level's compiled right-hand side (:mod:`quadload.plant`) is evaluated on the open-loop law
(constant inputs, so the plant's inputs U, tau, F_w are those of the paper's plant I/O system),
with the plant's states being the paper's ``q`` and ``q_dot`` without the Euler-angle rates
(on these levels they are outputs of the body rates, not states), then the level's own states
(body rates; rotor speeds). Its outputs are the 16 values of ``[q, q_dot]`` the controller reads,
the Euler-angle rates from the body rates (:func:`quadload.plant.euler_rates`), so the
controller's I/O system is joined to it by the same signal names as to the paper's plant.
"""

from __future__ import annotations

import math

import control
import numpy as np

from quadload.controllers import make_controller
from quadload.dynamics import N_PLANT_STATES, STATE_LAYOUT
from quadload.params import PlantParams
from quadload.plant import LEVELS, euler_rates, mix
from quadload.simulate import rhs_for
from quadload.trajectory import REF_SIZE, Helix

__all__ = ["level_plant_iosys", "level_state_names", "level_equilibrium", "KEEP"]

_S = STATE_LAYOUT.at
_EULER_RATES = (_S.phi_dot, _S.theta_dot, _S.psi_dot)
#: Slots of ``[q, q_dot]`` that are states on the rigid-body levels (not the Euler-angle rates).
KEEP = [i for i in range(N_PLANT_STATES) if i not in _EULER_RATES]
_OPEN_LOOP = make_controller("open_loop")


def level_state_names(level: str) -> list:
    """The level's own state names (``p, q_rate, r`` body rates, ``w1..w4`` rotor speeds).

    Parameters
    ----------
    level : str
        A plant level of :data:`quadload.plant.LEVELS`.

    Returns
    -------
    list of str
    """
    lay = LEVELS[level].states
    names = []
    for n, w in lay.fields:
        names += [("q_rate" if n == "q" else n)] if w == 1 else [f"{n}{i + 1}" for i in range(w)]
    return names


def level_plant_iosys(plant: PlantParams, q_names, qd_names, u_names, f_names,
                      name: str = "plant") -> control.NonlinearIOSystem:
    """The plant of level ``plant.level`` (``"rigid"`` or ``"rotors"``): inputs U, tau, F_w;
    outputs ``q`` and ``q_dot`` (module docstring).

    Parameters
    ----------
    plant : PlantParams
    q_names, qd_names, u_names, f_names : list of str
        Signal names of the paper's plant I/O system (outputs, and inputs U/tau and F_w).
    name : str

    Returns
    -------
    control.NonlinearIOSystem
    """
    level = LEVELS[plant.level]
    rhs = rhs_for(_OPEN_LOOP, plant=plant)
    pp = np.asarray(level.pack(plant, 0), float)
    P = np.asarray(_OPEN_LOOP.pack(plant), float)  # [kind, U (3), tau (3)]
    traj = Helix().pack()
    n_lvl = level.states.size
    n = N_PLANT_STATES + n_lvl
    ref = np.empty(REF_SIZE)
    aux = np.empty(_OPEN_LOOP.outputs.size)
    m_l = plant.m_l

    def full(x):
        s = np.zeros(n)
        s[KEEP] = x[:len(KEEP)]
        s[N_PLANT_STATES:] = x[len(KEEP):]
        return s

    def upd(t, x, u, params):
        s = full(x)
        P[1:7] = u[:6]
        ds = np.empty(n)
        rhs(float(t), s, m_l, np.ascontiguousarray(u[6:], float), P, traj, pp, ref, ds, aux)
        return np.concatenate([ds[KEEP], ds[N_PLANT_STATES:]])

    def out(t, x, u, params):
        s = full(x)
        o = N_PLANT_STATES
        s[list(_EULER_RATES)] = euler_rates.py_func(s[_S.phi], s[_S.theta], s[o], s[o + 1],
                                                    s[o + 2])
        return s[:N_PLANT_STATES]

    states = [(q_names + qd_names)[i] for i in KEEP] + level_state_names(plant.level)
    return control.nlsys(upd, out, inputs=u_names + f_names, outputs=q_names + qd_names,
                         states=states, name=name)


def level_equilibrium(plant: PlantParams, xeq_paper: np.ndarray, u_eq: np.ndarray) -> np.ndarray:
    """The level plant's hover equilibrium from the paper level's (``thrust_model="body"``):
    level attitude, so ``|U| R e3 = U``; no body rate; on ``rotors`` each rotor at the speed of
    its share of ``(|U|, tau)`` (:func:`quadload.plant.mix`).

    Parameters
    ----------
    plant : PlantParams
    xeq_paper : array (16,)
        The paper plant's equilibrium ``[q, q_dot]`` (Euler-angle rates 0).
    u_eq : array (6,)
        The controller's (U, tau) there.

    Returns
    -------
    ndarray
        The level plant's state (:func:`level_plant_iosys`).
    """
    own = np.zeros(LEVELS[plant.level].states.size)
    if plant.level == "rotors":
        r = plant.rotors
        f = mix.py_func(float(np.linalg.norm(u_eq[:3])), u_eq[3], u_eq[4], u_eq[5],
                        r.arm_length, r.k_thrust, r.k_drag, r.thrust_max_per_rotor)
        own[3:] = [math.sqrt(fi / r.k_thrust) for fi in f]
    return np.concatenate([np.asarray(xeq_paper, float)[KEEP], own])
