"""The swing_damping controller (quadload.controllers, Eq. S1 of analysis/design/swing.py): its
nonlinear swing decay at hover against the linear prediction, its linearisation against the
synthesis' verification loop, zero swing gains giving the paper's law bit for bit, and a
scenario file naming it."""

import numpy as np
import pytest

from analysis.design.swing import SwingLimits, full_loop_hover, hover_decay
from quadload.controllers import REGISTRY, make_controller
from quadload.params import Gains, PlantParams


def test_registered_by_name():
    assert "swing_damping" in REGISTRY
    c = make_controller("swing_damping")
    assert c.law == "swing_damping" and c.observer == "ndo" and c.mass_law == "convergence"


def test_hover_decay_nonlinear_matches_linear_prediction():
    """From beta(0) = 0.05 rad at hover, no wind: the simulated beta follows the linearised
    loop's response (built independently, by the verification wrapper) and decays at the
    predicted rate, faster than the spec's 0.3 1/s and five times the paper's law's."""
    d = hover_decay("swing_damping", beta0=0.05, t_final=6.0)
    assert d["max_dev_rad"] < 0.02 * d["beta0_rad"]
    assert d["measured_decay_1_per_s"] == pytest.approx(d["linear_decay_1_per_s"], rel=0.03)
    assert d["measured_decay_1_per_s"] > SwingLimits().decay_min
    assert d["swing_damping"] >= SwingLimits().zeta_min
    paper = hover_decay("designed", beta0=0.05, t_final=6.0)
    assert d["measured_decay_1_per_s"] > 5 * paper["measured_decay_1_per_s"]


@pytest.mark.parametrize("name,designed_gains", [("designed", False), ("swing_damping", True)])
def test_controller_linearisation_equals_the_verification_loop(name, designed_gains):
    """The compiled controller linearised by analysis.linear.loops against the synthesis' wrapper
    (the paper's law on a shifted reference acceleration; K_s = 0 for the paper's controller):
    the same 27 poles."""
    from analysis.linear.loops import equilibrium, hover_reference, linearize_loop

    plant = PlantParams(m_l=0.7, l=1.2)
    g = Gains()
    ks = ({"x": (g.swing_angle[0], g.swing_rate[0]), "y": (g.swing_angle[1], g.swing_rate[1])}
          if designed_gains else {"x": (0.0, 0.0), "y": (0.0, 0.0)})
    A, _ = full_loop_hover(ks, plant, g)
    ctrl = make_controller(name, gains=g)
    ref = hover_reference()
    lin = linearize_loop(ctrl, plant, ref, equilibrium(ctrl, plant, ref))[0]
    a = np.sort_complex(np.linalg.eigvals(A))
    b = np.sort_complex(np.linalg.eigvals(lin.A))
    assert np.allclose(a, b, rtol=1e-6, atol=1e-6)


def test_zero_swing_gains_are_the_papers_law_bit_for_bit():
    from quadload.params import WindParams
    from quadload.simulate import simulate

    g0 = Gains(swing_angle=(0.0, 0.0), swing_rate=(0.0, 0.0))
    ctrls = [make_controller("designed"), make_controller("swing_damping", gains=g0),
             make_controller("swing_damping")]
    r = simulate(ctrls, wind=WindParams(w20=10.0), t_final=1.0, seeds=3, log_every=50)
    assert np.array_equal(r.logs[0], r.logs[1])
    assert not np.array_equal(r.logs[0], r.logs[2])  # the default gains do act


def test_scenario_file_names_it(tmp_path):
    from quadload.scenarios import load_scenario, run_scenario

    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nnumber = 3\ncontrollers = ["designed", "swing_damping"]\n'
                 't_final = 3.0\nwindow = [0.0, 3.0]\n[wind]\nw20 = 10.0\n'
                 '[gains]\nswing_angle = [-5.0, -5.0]\n')
    sc = load_scenario(p)
    assert sc.controllers["swing_damping"].gains.swing_angle == (-5.0, -5.0)
    run = run_scenario(sc)
    assert list(run.result.status) == [1, 1]
