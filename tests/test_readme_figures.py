"""The README's headline certificate figures come from the tool: each number quoted in the
README's findings is read from its sentence and checked against the function / CLI JSON that
produces it, to the digits the README prints."""

import re
from pathlib import Path

import pytest

from analysis.certificates.sharp import gamma_min, paper_v_threshold
from quadload.params import Gains

README = (Path(__file__).parents[1] / "README.md").read_text()
TEXT = " ".join(README.split())  # sentences wrap across lines


def _num(pattern):
    m = re.search(pattern, TEXT)
    assert m, f"README sentence not found: {pattern}"
    return list(m.groups())


def _digits(value, printed: str):
    """``printed`` (as the README writes it) equals ``value`` rounded to its digits."""
    dec = len(printed.split(".")[1]) if "." in printed else 0
    return round(value, dec) == pytest.approx(float(printed), abs=10 ** -(dec + 6))


def test_theorem_1_thresholds():
    m_min = 1.8 + 0.5  # Scenario 3: m_Q + the lightest payload
    (gm,) = _num(r"gamma > gamma_min = ([0-9.]+) for Table 3")
    (pv, yg) = _num(r"With the paper's V \(unit weights\) the exact threshold is ([0-9.]+) and "
                    r"with fixed Young's-inequality weights ([0-9.]+)")
    assert _digits(gamma_min(Gains(), m_min)["gamma_min"], gm)
    assert _digits(paper_v_threshold(Gains(), m_min), pv)
    assert _digits(20 / (2 * m_min * (1 - 1 / 20)), yg)


def test_held_wind_factor():
    import math

    (f,) = _num(r"k dt/\(1 - e\^\(-k dt\)\) = ([0-9.]+) times the integral")
    assert _digits(0.02 / (1 - math.exp(-0.02)), f)


def test_swing_box_figures():
    from analysis.design.swing_study import load_design

    b = load_design()["tune"]["box"]
    (cert,) = _num(r"hover swing damping certified at least ([0-9.]+) over the whole box")
    (cells,) = _num(r"full loop's linearisation, ([0-9]+) cells\)")
    (zs, m, l) = _num(r"the least is ([0-9.]+), inside the box \(m_L = ([0-9.]+) kg, l = "
                      r"([0-9.]+) m\)")
    assert _digits(b["certified_min_damping"], cert)
    assert b["cells"] == int(cells)
    assert _digits(b["sampled_min_damping"], zs)
    assert _digits(b["argmin"]["m_l"], m) and _digits(b["argmin"]["l"], l)
    assert "at least 0.388" not in TEXT  # the vertex figure is not a bound over the box


def test_l1_bound_of_scenario_3_z():
    # the record `quadload theorem --json` prints under "lmi" (theorem_summary calls lmi_check
    # on the same run); built here without the dt-free bounds' second simulation
    from analysis.certificates.peak import lmi_check
    from quadload.scenarios import builtin_scenario, run_scenario

    sc = builtin_scenario(3)
    ctrl = sc.controllers["designed"]
    run = run_scenario(sc.with_overrides(controllers={"designed": ctrl}))
    z = lmi_check(run, 0, ctrl, sc.plant)["axes"]["z"]
    (b, p, r) = _num(r"Scenario 3 z: L1 bound ([0-9.]+) against a simulated peak of ([0-9.]+) "
                     r"and a reachable peak of ([0-9.]+)")
    for v, printed in ((z["l1_bound"], b), (z["simulated_peak"], p), (z["reachable_peak"], r)):
        assert _digits(v, printed)
    assert "444" not in TEXT


def test_loop_margins_at_hover():
    from analysis.linear.loops import loops_summary

    m = loops_summary()["margins"]
    ux = m["U_x"]
    (delay, disk, low, c1, c2) = _num(
        r"delay margin of U_x ([0-9.]+) s .*?disk gain margin ([0-9.]+) dB, lower gain margin "
        r"(-[0-9.]+) dB; the upper gain margins python-control finds at ([0-9]+) and ([0-9]+) dB")
    assert _digits(ux["delay_s"], delay)
    assert _digits(ux["disk"]["gain_db"], disk)
    assert _digits(ux["gain_lower_db"], low)
    # the candidates are the frequency response's, unconfirmed: none is a verified margin
    cands = [round(c) for ch in ("U_x", "U_y") for c in m[ch]["gain_candidates_db"] if c > 60]
    assert sorted(cands) == sorted([int(c1), int(c2)])
    assert all(not (m[ch]["gain_upper_db"] or 0) < 60 for ch in ("U_x", "U_y"))


def test_the_reports_monte_carlo_runs_at_the_readme_figures_settings():
    """The swing chapter's Monte Carlo (the full report) has the README figure's number of
    draws (so the two print the same study: seed 1, Scenario 3's 40 s), enough for the p99 it
    prints; the quick preview's few draws print only the percentiles they support."""
    import re

    from analysis.report.beyond import MC_DRAWS
    from analysis.study.montecarlo import percentile_supported

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    n = int(re.search(r"(\d+)\s+draws of payload", text).group(1))
    assert MC_DRAWS[False] == n
    assert percentile_supported(99, MC_DRAWS[False])
    assert not percentile_supported(90, MC_DRAWS[True])
