"""The loop analysis on the rigid-body levels, against independent facts.

* At hover with level attitude and no body rate, the rigid level's linearisation is the paper
  level's with the body thrust model (the thrust ``|U| R e3`` is the same function; Euler's
  equations linearise to ``I omega_dot = tau`` with ``omega = eta_dot`` at phi = theta = 0):
  the closed-loop poles agree. They differ from the commanded thrust model's, where the
  attitude does not reach the translation.
* The rotor level with a fast, unlimited motor (``tau_motor``) adds the lag ``1/(tau s + 1)``
  at the plant input: at a crossover ``w_c`` it takes ``w_c tau`` rad of phase margin and
  ``tau`` of delay margin, to first order in ``w_c tau``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.linear.loops import (
    equilibrium,
    hover_reference,
    linearize_loop,
    loop_transfer,
    margins,
)
from quadload.controllers import make_controller
from quadload.params import PlantParams, RotorParams

CTRL = make_controller("designed")
REF = hover_reference()
TAU = 1e-4


def _lin(plant, thrust_model="commanded"):
    xeq = equilibrium(CTRL, plant, REF, thrust_model)
    return linearize_loop(CTRL, plant, REF, xeq, thrust_model=thrust_model)


@pytest.fixture(scope="module")
def systems():
    return {"body": _lin(PlantParams(), "body"), "commanded": _lin(PlantParams()),
            "rigid": _lin(PlantParams(level="rigid")),
            "rotors": _lin(PlantParams(level="rotors", rotors=RotorParams(
                tau_motor=TAU, thrust_max_per_rotor=math.inf)))}


def _poles(lin):
    return np.sort_complex(np.linalg.eigvals(lin.A))


def test_rigid_hover_linearisation_is_the_body_thrust_papers(systems):
    pr, pb = _poles(systems["rigid"][0]), _poles(systems["body"][0])
    assert pr.shape == pb.shape
    np.testing.assert_allclose(pr, pb, rtol=0, atol=1e-6 * np.max(np.abs(pb)))
    assert np.all(pr.real < 0)


def test_rigid_hover_linearisation_differs_from_the_commanded_thrust(systems):
    pr, pc = _poles(systems["rigid"][0]), _poles(systems["commanded"][0])
    assert np.max(np.abs(pr - pc)) > 1.0  # rad/s: the attitude loop now feeds the translation


@pytest.mark.parametrize("channel", [2, 3, 5])  # U_z, tau_phi, tau_psi
def test_fast_rotors_lose_the_motor_lags_phase_and_delay(systems, channel):
    mr = margins(loop_transfer(*systems["rigid"][1:], channel))
    mm = margins(loop_transfer(*systems["rotors"][1:], channel))
    wc = mr["crossover_rad_s"]
    assert abs(mm["crossover_rad_s"] - wc) < 1e-3 * wc
    # first order in w_c tau (<= 2.3e-3 here): the second-order rest is below 1e-5 rad
    lost = math.radians(mr["phase_deg"] - mm["phase_deg"])
    assert abs(lost - wc * TAU) < 0.05 * wc * TAU
    assert abs((mr["delay_s"] - mm["delay_s"]) - TAU) < 0.05 * TAU
