"""Swing-damping synthesis (analysis/design/swing.py): the synthesis model against the full
loop, the
synthesised poles against the spec by numpy eigenvalues, the LMIs against closed-form regions,
and an over-tight spec refused naming the binding requirement."""

import math
import subprocess
import sys

import numpy as np
import pytest

from analysis.design.swing import (
    InfeasibleSwingSpec,
    SwingLimits,
    certify,
    gains_toml,
    hover_decay,
    load_swing_limits,
    reduced_model,
    region_ok,
    synthesise,
    tune_swing,
    vertices,
)
from analysis.report.swing import chapter, chapter_blocks
from quadload.params import Gains, PlantParams


@pytest.fixture(scope="module")
def tune():
    return tune_swing(SwingLimits())


@pytest.fixture(scope="module")
def design(tune):
    return {**tune["synthesis"]["x"], **tune["gains"]["x"]}


def _zeta(lam):
    return -lam.real / np.abs(lam)


def test_reduced_model_matches_full_loop_swing_pole():
    """(S4) with K_s = 0 against the swing pole of the full 27-state loop linearised from the
    nonlinear kernels (analysis.linear.loops), at two points of the polytope."""
    from analysis.linear.loops import (
        Q_NAMES,
        QD_NAMES,
        XC_NAMES,
        _swing_mode,
        equilibrium,
        hover_reference,
        linearize_loop,
        modes,
    )
    from quadload.controllers import make_controller

    ctrl = make_controller("designed")
    ref = hover_reference()
    for m, l in ((1.5, 1.5), (0.5, 0.8)):
        plant = PlantParams(m_l=m, l=l)
        lin = linearize_loop(ctrl, plant, ref, equilibrium(ctrl, plant, ref))[0]
        md = _swing_mode(modes(lin.A, Q_NAMES + QD_NAMES + XC_NAMES))
        sw = (md["re"], md["im"])
        lam = np.linalg.eigvals(reduced_model(m, l, plant)[0])
        near = lam[np.argmin(np.abs(lam - complex(*sw)))]
        assert abs(near - complex(*sw)) < 2e-3 * abs(near)


def test_model_is_multiaffine_in_mass_ratio_and_inverse_length():
    """The polytope argument: (A, B) at an interior point is the bilinear interpolation of the
    vertex values in (m_L, 1/l) with non-negative weights summing to 1."""
    lim = SwingLimits()
    (m0, m1), (l0, l1) = lim.m_l_range, lim.l_range
    m, l = 1.1, 0.9
    a = (m - m0) / (m1 - m0)
    b = (1 / l - 1 / l0) / (1 / l1 - 1 / l0)
    w = {(m0, l0): (1 - a) * (1 - b), (m0, l1): (1 - a) * b, (m1, l0): a * (1 - b),
         (m1, l1): a * b}
    assert all(0 <= x <= 1 for x in w.values()) and math.isclose(sum(w.values()), 1.0)
    A, B, _ = reduced_model(m, l)
    Ai = sum(wt * reduced_model(*v)[0] for v, wt in w.items())
    Bi = sum(wt * reduced_model(*v)[1] for v, wt in w.items())
    assert np.allclose(A, Ai, atol=1e-12) and np.allclose(B, Bi, atol=1e-12)


def test_sector_and_halfplane_lmi_against_closed_form_poles():
    """A system with poles -1 +- 2j (damping 1/sqrt(5) = 0.447, decay 1): the LMIs certify
    zeta 0.4 / decay 0.9 and refuse zeta 0.5, and refuse decay 1.1."""
    A = np.array([[0.0, 1.0], [-5.0, -2.0]])
    B = np.zeros((2, 1))
    sys_ = [(A, B)]
    K = np.zeros(2)
    fb = (0, 1)
    assert certify(sys_, K, SwingLimits(zeta_min=0.4, decay_min=0.9), fb)[0] == "common"
    assert certify(sys_, K, SwingLimits(zeta_min=0.5, decay_min=0.9), fb)[0] is None
    assert certify(sys_, K, SwingLimits(zeta_min=0.4, decay_min=1.1), fb)[0] is None


def test_synthesised_poles_meet_spec_at_every_vertex_and_inside(design):
    lim = SwingLimits()
    K = np.array([[design["k_angle"], design["k_rate"]]])
    pts = vertices(lim) + [(m, l) for m in np.linspace(0.2, 2.5, 5)
                           for l in np.linspace(0.5, 2.0, 5)]
    for m, l in pts:
        A, B, C = reduced_model(m, l)
        lam = np.linalg.eigvals(A - B @ K @ C)
        assert lam.real.max() <= -lim.decay_min, (m, l, lam)
        assert _zeta(lam).min() >= lim.zeta_min, (m, l, lam)
    assert design["lyapunov"] in ("common", "vertex")
    # Gains' default swing gains are this design (recorded in quadload/params.py)
    assert (design["k_angle"], design["k_rate"]) == pytest.approx(
        (Gains().swing_angle[0], Gains().swing_rate[0]), abs=1e-12)
    assert all(v["meets_spec"] for v in design["vertices"])
    # the paper's controller (K_s = 0) fails the same check at every vertex
    for m, l in vertices(lim):
        assert not region_ok(np.linalg.eigvals(reduced_model(m, l)[0]), 0.3, 0.3)


def test_full_loop_at_vertices_meets_spec(tune):
    """Verification on the full linearised loop (numpy eigenvalues) at every vertex, where the
    paper's law misses the spec."""
    lim = SwingLimits()
    assert [(v["m_l"], v["l"]) for v in tune["vertices"]] == vertices(lim)
    for v, p in zip(tune["vertices"], tune["paper"]):
        lam = np.array([complex(*q) for q in v["poles"]])
        assert len(lam) == 27 and lam.real.max() <= -lim.decay_min
        assert v["swing_mode"]["damping"] >= lim.zeta_min
        assert v["swing_mode"]["swing_participation"] > 0.3
        assert v["body_thrust"]["swing_mode"]["damping"] >= lim.zeta_min
        assert p["swing_mode"]["damping"] < 0.2
    assert tune["verified"] and tune["verified_body_thrust"]


def test_paper_hover_decay_nonlinear_matches_linear():
    """The nonlinear run from an initial swing against the linearised loop's response, for the
    paper's law (the swing-damping law's own check is in test_swing_damping)."""
    d = hover_decay("designed", beta0=0.05, t_final=6.0)
    assert d["max_dev_rad"] < 0.02 * d["beta0_rad"]
    assert d["measured_decay_1_per_s"] == pytest.approx(d["linear_decay_1_per_s"], rel=0.03)
    assert d["measured_decay_1_per_s"] < 0.2  # nearly undamped


def test_chapter_data_has_units_and_figures(tune):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ch = chapter(tune)
    assert ch["title"].startswith("Beyond the paper")
    assert all(isinstance(p, str) and p for p in ch["paragraphs"])
    for t in ch["tables"]:
        assert all({"name", "unit"} <= set(c) for c in t["columns"])
        assert all(len(r) == len(t["columns"]) for r in t["rows"])
    for f in ch["figures"]:
        fig = f["make"]()
        assert isinstance(fig, matplotlib.figure.Figure)
        plt.close(fig)
    assert chapter_blocks(ch)["blocks"]


def test_tightened_spec_is_refused_naming_the_binding_requirement():
    with pytest.raises(InfeasibleSwingSpec, match=r"binding requirement is the damping "
                                                   r"zeta_min = 0.8"):
        synthesise(SwingLimits(zeta_min=0.8))
    with pytest.raises(InfeasibleSwingSpec, match=r"binding requirement is the decay rate"):
        synthesise(SwingLimits(decay_min=3.0))


def test_cli_infeasible_spec_one_line_exit_2(tmp_path):
    lim = tmp_path / "tight.toml"
    lim.write_text("[limits]\nzeta_min = 0.8\n")
    out = tmp_path / "g.toml"
    r = subprocess.run([sys.executable, "-m", "quadload.cli", "tune", "--objective", "swing",
                        "--limits", str(lim), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "zeta_min = 0.8" in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == [lim]


def test_limits_file_refuses_unknown_and_out_of_range(tmp_path):
    p = tmp_path / "l.toml"
    p.write_text("[limits]\nzeta = 0.4\n")
    with pytest.raises(ValueError, match="zeta"):
        load_swing_limits(p)
    p.write_text("zeta_min = 1.5\n")
    with pytest.raises(ValueError, match=r"zeta_min=1.5 is out of range"):
        load_swing_limits(p)


def test_gains_toml_round_trips_as_a_gains_file(tmp_path, design):
    from quadload.schema import load_table

    out = {"paper_gains": Gains().to_dict(),
           "spec": {"zeta_min": 0.3, "decay_min_1_per_s": 0.3, "m_l_range_kg": [0.2, 2.5],
                    "l_range_m": [0.5, 2.0]},
           "gains": {"x": design, "y": design}}
    p = tmp_path / "g.toml"
    p.write_text(gains_toml(out))
    g = load_table(p, "gains file")
    assert g.swing_angle == (design["k_angle"],) * 2 and g.swing_rate == (design["k_rate"],) * 2
    assert g.c1 == Gains().c1


def test_stored_design_equals_a_fresh_synthesis(tune):
    # the report reads the design from package data (analysis/report/swing.py); a change of
    # the synthesis, the spec or the paper's gains without regenerating the file fails here.
    # Tolerances: gains 1e-9 relative (a grid search: exact). Poles 1e-5: the loop has the
    # command filter's critically damped double poles, which are defective, so a perturbation
    # d of A moves them by ~sqrt(d ||A||); measured (analysis/swing_box.identify_box_model's
    # fit): a spectral-norm change of 4e-11 moves the poles by up to 2.3e-6, and round-off
    # differences between CPUs are of that order (they failed an atol of 1e-6 by 1.5e-7..1e-6).
    # The swing mode is simple and well conditioned (the same change moves its damping by
    # 4e-15): damping 1e-6.
    from analysis.design.swing_study import load_design

    stored = load_design()["tune"]
    for ax in ("x", "y"):
        for k in ("k_angle", "k_rate"):
            assert stored["gains"][ax][k] == pytest.approx(tune["gains"][ax][k], rel=1e-9)
    assert stored["spec"] == tune["spec"]
    for key in ("vertices", "paper"):
        assert len(stored[key]) == len(tune[key]) == 4
        for s, f in zip(stored[key], tune[key]):
            assert (s["m_l"], s["l"]) == (f["m_l"], f["l"])
            ps = np.array(sorted(map(tuple, s["poles"])))
            pf = np.array(sorted(map(tuple, np.asarray(f["poles"]).tolist())))
            assert np.allclose(ps, pf, atol=1e-5)
            assert s["swing_mode"]["damping"] == pytest.approx(f["swing_mode"]["damping"],
                                                               abs=1e-6)
