"""Constant inputs (tests, benchmarks, the energy checks): no states, no feedback."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from .._layout import Layout
from ..params import PlantParams, _Validated, _vector
from .backstepping import BUILTIN_KINDS
from .interface import Controller, output_layout

__all__ = ["OpenLoop", "open_loop_law", "OPEN_LOOP_LAYOUT"]

OPEN_LOOP_LAYOUT = Layout([("kind", 1), ("thrust", 3), ("torque", 3)])
_P = OPEN_LOOP_LAYOUT.at
_A = output_layout({}).at


@dataclass(frozen=True)
class OpenLoop(_Validated, Controller):
    """Constant thrust U and torque tau.

    Parameters
    ----------
    open_loop_thrust : tuple of 3 float
        Inertial thrust vector U [N].
    open_loop_torque : tuple of 3 float
        Torque tau [N m].

    Example
    -------
    >>> OpenLoop(open_loop_thrust=(0, 0, 30.0)).pack(PlantParams()).tolist()
    [2.0, 0.0, 0.0, 30.0, 0.0, 0.0, 0.0]
    """

    open_loop_thrust: tuple = (0.0, 0.0, 0.0)
    open_loop_torque: tuple = (0.0, 0.0, 0.0)

    law = "open_loop"
    observer = "none"
    mass_law = "fixed"
    label = "open_loop"
    states = ()
    diagnostics = {}

    def __post_init__(self):
        s = object.__setattr__
        s(self, "open_loop_thrust", _vector("open_loop_thrust", self.open_loop_thrust, 3,
                                            positive=False))
        s(self, "open_loop_torque", _vector("open_loop_torque", self.open_loop_torque, 3,
                                            positive=False))

    def pack(self, plant: PlantParams) -> np.ndarray:
        """The packed row: the constant thrust and torque."""
        return OPEN_LOOP_LAYOUT.pack(kind=BUILTIN_KINDS["open_loop"],
                                     thrust=self.open_loop_thrust, torque=self.open_loop_torque)

    def initial_state(self, q0, qd0, plant, m_l0) -> np.ndarray:
        """No states: an empty array."""
        return np.zeros(0)

    def modes(self, plant, reference=None) -> list:
        """No feedback, so no modes of its own (the plant's swing is the check's)."""
        return []


@kernel
def open_loop_law(t, s, ref, P, ds, aux):
    """Constant inputs on the controller interface.

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state: the plant's 16 entries (``STATE`` offsets), then the controller's own
        states.
    ref : ndarray
        Reference at ``t`` (``REF`` offsets).
    P : ndarray
        The controller's packed parameters, the plant model appended.
    ds : ndarray
        State rates, written at the controller's own states.
    aux : ndarray
        Outputs, written: thrust U [N] (3), torque tau [N m] (3), then the declared diagnostics.
    """
    for i in range(3):
        aux[_A.thrust + i] = P[_P.thrust + i]
        aux[_A.torque + i] = P[_P.torque + i]


OpenLoop.law_kernel = staticmethod(open_loop_law)
