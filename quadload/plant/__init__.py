"""The plant levels: the true plant the simulator integrates, behind one interface.

The interface (the same on every level, :class:`Level`):

* **what the controller reads** (:data:`READS`): the closed-loop state ``s = [q (8), q_dot (8),
  controller states, level states]`` with the layout of :data:`quadload.dynamics.STATE_LAYOUT`
  for its first 16 entries (Euler angles and their rates included, whatever the level's own
  attitude states are: a level writes those slots from its states before the law runs), so a
  controller's states sit at the same offsets on every level, and a level with more states puts
  them after the controller's;
* **what it drives** (:data:`DRIVES`): the inertial thrust vector U [N] and the torque tau
  [N m] (the first outputs of every law); the ``paper`` level applies them as Eq. (6) reads
  (``thrust_model`` "commanded" or "body"), ``rigid`` applies ``|U|`` along the body z axis and
  tau as a body torque, ``rotors`` turns (|U|, tau) into four rotor speed commands
  (:mod:`.rotors`);
* **the level's own states** (``Level.states``) follow the controller's, logged as the
  ``level_states`` channel; with the taut/slack cable (:mod:`.slack`) the cable's states sit
  between the controller's and the level's (logged as ``cable_states``).

Levels (:data:`LEVELS`; chosen by :attr:`quadload.params.PlantParams.level`, ``[plant] level``
in TOML):

``paper``
    Eq. (5)-(6), :mod:`.paper` (:mod:`quadload.dynamics`); no states of its own. The default.
``rigid``
    :mod:`.rigid`: body rates (3).
``rotors``
    :mod:`.rotors`: body rates (3) and rotor speeds (4).

Each level is its own compiled right-hand side ``rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds,
aux)`` calling the global ``LAW``, which the engine binds to each controller's kernel
(:mod:`quadload.engine.binding`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .._layout import Layout
from ..controllers.interface import output_layout
from ..dynamics import STATE_LAYOUT, pack_plant
from ..params import PLANT_LEVELS, PlantParams
from .paper import PAPER_STATES, paper_initial, paper_rhs, paper_sync
from .rigid import RIGID_STATES, body_rates, euler_rates, rigid_initial, rigid_rhs, rigid_sync
from .rotors import (
    ROTOR_PLANT_LAYOUT,
    ROTOR_STATES,
    mix,
    pack_rotors,
    rotor_wrench,
    rotors_initial,
    rotors_rhs,
    rotors_sync,
)

__all__ = ["Level", "LEVELS", "READS", "DRIVES", "PLANT_LEVELS", "level_of", "check_step",
           "euler_rates", "body_rates", "mix", "rotor_wrench", "ROTOR_PLANT_LAYOUT"]

#: What a controller may read of the closed-loop state on every level (its first 16 slots).
READS = STATE_LAYOUT
#: What a controller drives on every level: the first outputs of its law.
DRIVES = output_layout({})


@dataclass(frozen=True)
class Level:
    """A plant level as the simulator binds it.

    Attributes
    ----------
    name : str
    states : Layout
        The level's own states (after the controller's).
    rhs : kernel
        Closed-loop right-hand side ``rhs(t, s, m_l, fw, P, traj, plant_p, ref, ds, aux)``
        (:data:`READS` of ``s`` for the law, :data:`DRIVES` of ``aux`` from it), calling the
        global ``LAW`` (bound to each controller's kernel).
    sync : kernel
        ``sync(s)``: the output slots of the state (Euler-angle rates) from the level's states,
        applied after every step.
    pack : callable
        ``pack(plant, thrust_model_code)``: the true plant row the right-hand side reads.
    initial : callable
        ``initial(plant, q0, qd0, m_l0)``: the level's states at t = 0.
    """

    name: str
    states: Layout
    rhs: object
    sync: object
    pack: Callable
    initial: Callable


def _rigid_initial(plant, q0, qd0, m_l0):
    return rigid_initial(plant, q0, qd0)


LEVELS = {
    "paper": Level("paper", PAPER_STATES, paper_rhs, paper_sync, pack_plant, paper_initial),
    "rigid": Level("rigid", RIGID_STATES, rigid_rhs, rigid_sync, pack_plant, _rigid_initial),
    "rotors": Level("rotors", ROTOR_STATES, rotors_rhs, rotors_sync, pack_rotors,
                    rotors_initial),
}


def level_of(plant: PlantParams) -> Level:
    """The :class:`Level` of ``plant.level``.

    Parameters
    ----------
    plant : PlantParams

    Returns
    -------
    Level
    """
    return LEVELS[plant.level]


def check_step(plant: PlantParams, dt: float, field: str = "dt") -> None:
    """Refuse a step ``dt`` the level cannot take: on ``rotors``, RK4 needs
    ``dt <= 2.5 tau_motor`` (its stability limit on the motor lag is 2.785 tau_motor).

    Parameters
    ----------
    plant : PlantParams
    dt : float
        Integration step [s].
    field : str
        Name of the step in the message.

    Raises
    ------
    ValueError
        Naming ``field``, its value and the valid range.
    """
    tau = plant.rotors.tau_motor
    if plant.level == "rotors" and dt > 2.5 * tau:
        raise ValueError(f"{field}={dt!r} is out of range for plant.rotors.tau_motor={tau!r}; "
                         f"valid range: (0, 2.5 tau_motor = {2.5 * tau:g}] (RK4 stability)")
