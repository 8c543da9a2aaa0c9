"""The sliding-mode baseline of Scenario 3 (paper silent on its form).

Surface ``s = e_2`` of Eq. (10)/(11), the same model compensation as the backstepping law, and
the reaching law ``k s + kappa sat(s/eps)`` in place of the ``e_1`` cross term; by default the
nominal payload mass and no observer (``REGISTRY["smc"]``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..params import PlantParams, _ranged, _ranged_vector
from .backstepping import BUILTIN_KINDS, SMC_LAYOUT, _PaperParams, paper_law
from .interface import Controller

__all__ = ["SlidingMode", "smc_law"]


@dataclass(frozen=True)
class SlidingMode(_PaperParams, Controller):
    """SMC baseline: every field of :class:`~quadload.controllers.Backstepping` plus

    Parameters
    ----------
    smc_kappa1, smc_kappa2 : tuple of 3 float
        Switching gains kappa of the position and attitude surfaces [m/s^2], [rad/s^2]
        (paper silent). Default 1 per axis.
    smc_eps1, smc_eps2 : float
        Boundary layers eps [m/s], [rad/s]. Default 0.1.

    Example
    -------
    >>> SlidingMode(observer="none", mass_law="fixed").label
    'smc'
    """

    smc_kappa1: tuple = (1.0, 1.0, 1.0)
    smc_kappa2: tuple = (1.0, 1.0, 1.0)
    smc_eps1: float = 0.1
    smc_eps2: float = 0.1

    law = "smc"

    def __post_init__(self):
        super().__post_init__()
        s = object.__setattr__
        for name in ("smc_kappa1", "smc_kappa2"):
            s(self, name, _ranged_vector(name, getattr(self, name), 3, "smc_kappa"))
        for name in ("smc_eps1", "smc_eps2"):
            s(self, name, _ranged(name, getattr(self, name), "smc_eps"))

    @property
    def label(self) -> str:
        """``smc``, the label of the run in results."""
        return "smc"

    def switching_gain(self, loop: str) -> tuple:
        """kappa/eps of the boundary layer: the reaching term's slope inside it, added to the
        loop gain k."""
        kap, eps = ((self.smc_kappa1, self.smc_eps1) if loop == "position"
                    else (self.smc_kappa2, self.smc_eps2))
        return tuple(k / eps for k in kap)

    def pack(self, plant: PlantParams) -> np.ndarray:
        """Packed parameters (``SMC_LAYOUT``) read by :func:`smc_law`."""
        return SMC_LAYOUT.pack(kind=BUILTIN_KINDS["smc"], kappa1=self.smc_kappa1,
                               kappa2=self.smc_kappa2, eps1=self.smc_eps1, eps2=self.smc_eps2,
                               **self._paper_values(plant))


@kernel
def smc_law(t, s, ref, P, ds, aux):
    """The SMC baseline on the controller interface (:func:`paper_law` with the reaching term).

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
    paper_law(s, ref, P, ds, aux, True, False, 0.0, 0.0)


SlidingMode.law_kernel = staticmethod(smc_law)
