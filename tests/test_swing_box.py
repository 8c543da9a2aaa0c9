"""The swing-damping certificate over the continuum of the payload box
(analysis/design/swing_box.py):
checked against the full loop's own linearisation at points that are not grid points, and in
both directions (a target above the true minimum must not be certified)."""

import numpy as np
import pytest

from analysis.design.swing import SwingLimits
from analysis.design.swing_box import box_certificate, identify_box_model, swing_damping_at
from quadload.params import Gains, PlantParams

KS = {"x": (-6.32, -2.0), "y": (-6.32, -2.0)}  # the stored design's gains
SUB = ((0.2, 0.35), (1.5, 1.75))  # around the sampled minimum (lightest payload, interior l)


@pytest.fixture(scope="module")
def model():
    return identify_box_model(KS, SwingLimits(), PlantParams(), Gains())


def test_box_model_reproduces_the_linearisation(model):
    # (B1) multi-affine in (m, 1/(m_Q + m), 1/l): the residual at the validation points is the
    # linearisation's finite-difference noise (relative 1e-9), not a model error
    assert model["r_fit_rel"] < 1e-7


def test_certified_minimum_holds_between_the_certified_points(model):
    out = box_certificate(KS, SwingLimits(), PlantParams(), Gains(), n0=1, max_depth=3,
                          target=0.36, n_sample=3, box=SUB, model=model)
    cert = out["certified_min_damping"]
    assert cert is not None and cert >= 0.36 - 1e-12 and out["uncertified_cells"] == 0
    assert cert <= out["sampled_min_damping"]
    # points between certified cell centres (not grid points of either the cells or the
    # samples), evaluated on the full loop's linearisation itself
    pts = sorted(out["certified_points"], key=lambda p: (p["m_l"], p["l"]))
    rng = np.random.default_rng(3)
    for _ in range(6):
        a, b = rng.choice(len(pts), 2, replace=False)
        m = 0.5 * (pts[a]["m_l"] + pts[b]["m_l"])
        l = 0.5 * (pts[a]["l"] + pts[b]["l"])
        assert swing_damping_at(KS, PlantParams(), Gains(), m, l) >= cert


def test_a_target_above_the_true_minimum_is_not_certified(model):
    zmin = min(swing_damping_at(KS, PlantParams(), Gains(), m, l)
               for m in np.linspace(*SUB[0], 4) for l in np.linspace(*SUB[1], 4))
    out = box_certificate(KS, SwingLimits(), PlantParams(), Gains(), n0=1, max_depth=1,
                          target=zmin + 0.01, n_sample=2, box=SUB, model=model)
    assert out["certified_min_damping"] is None and out["uncertified_cells"] > 0


def test_stored_design_carries_the_box_certificate():
    # the stored design (quadload tune --objective swing --out ...json) carries the box record;
    # its sampled minimiser is re-evaluated on the linearisation (the swing mode is simple and
    # well conditioned: 1e-6 covers round-off between CPUs, see tests/test_swing.py)
    from analysis.design.swing_study import load_design

    b = load_design()["tune"]["box"]
    assert b["uncertified_cells"] == 0 and b["meets_spec"] is True
    assert SwingLimits().zeta_min <= b["certified_min_damping"] <= b["sampled_min_damping"]
    z = swing_damping_at(KS, PlantParams(), Gains(), b["argmin"]["m_l"], b["argmin"]["l"])
    assert z == pytest.approx(b["sampled_min_damping"], abs=1e-6)
    # the minimiser is inside the box (not a vertex): vertices cannot certify it
    assert b["argmin"]["l"] not in SwingLimits().l_range


def test_synthesis_is_repeated_with_the_sampled_minimiser_until_the_box_is_certified(
        monkeypatch):
    # the loop itself (the stored design certifies in its first round): a certificate below
    # zeta_min adds its sampled minimiser to the synthesis points and synthesises again; one
    # that never meets the spec ends in InfeasibleSwingSpec naming both minima
    import analysis.design.swing_box as sb
    from analysis.design.swing import InfeasibleSwingSpec, SwingDesignRecord, SwingLimits

    calls = []

    def fake_tune(lim, plant, gains, extra_points=()):
        calls.append(list(extra_points))
        return SwingDesignRecord(
            objective="swing", spec={}, law="", units={}, synthesised="", synthesis={},
            paper_gains={},
            gains={ax: {"k_angle": -1.0, "k_rate": -0.5} for ax in ("x", "y")})

    def cert(ok, m_l, l):
        return {"meets_spec": ok, "certified_min_damping": 0.36 if ok else 0.2,
                "sampled_min_damping": 0.38, "argmin": {"m_l": m_l, "l": l}, "method": "test",
                "target": 0.35, "cells": 1, "uncertified_cells": 0, "fit_residual": 0.0,
                "sample_grid": 3}

    rounds = iter([cert(False, 0.2, 1.6), cert(True, 0.2, 1.6)])
    monkeypatch.setattr(sb, "tune_swing", fake_tune)
    monkeypatch.setattr(sb, "box_certificate", lambda *a, **k: next(rounds))
    out = sb.tune_swing_box(SwingLimits())
    assert calls == [[], [(0.2, 1.6)]]
    assert out["box"]["synthesis_rounds"] == 2 and out["box"]["meets_spec"]
    assert out["box"]["synthesis_extra_points"] == [{"m_l": 0.2, "l": 1.6}]
    calls.clear()
    monkeypatch.setattr(sb, "box_certificate", lambda *a, **k: cert(False, 2.5, 0.7))
    with pytest.raises(InfeasibleSwingSpec, match="certified least damping 0.2 < zeta_min"):
        sb.tune_swing_box(SwingLimits(), max_rounds=2)
    assert len(calls) == 2
