"""The README's study figures are internally consistent with the declared verdict rule.

No simulation: the README section "What it finds" prints each verdict as ``VERDICT k/d`` (the
claim holds on k of the d decided seeds), most with the 95 % Wilson interval ``[lo, hi]``. Each
printed verdict must be the one the rule gives for k/d (so "HOLDS 4/18" cannot be printed) and
each printed interval must be the Wilson score interval of k/d, computed here from its closed
form (not by the code under test), to the two printed decimals.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from analysis.study.claims import VERDICT_RULE

README = Path(__file__).resolve().parents[1] / "README.md"
VERDICT = re.compile(r"\b(HOLDS|DOES NOT HOLD|PARTLY|UNDECIDED) (\d+)/(\d+)"
                     r"(?: \[(\d\.\d\d), (\d\.\d\d)\])?")
Z95 = 1.959963984540054  # standard normal 0.975 quantile


def _section() -> str:
    text = README.read_text()
    start = text.index("## What it finds")
    end = text.index("\n## ", start + 1)
    return text[start:end]


def _printed():
    return [(m.group(1), int(m.group(2)), int(m.group(3)),
             None if m.group(4) is None else (float(m.group(4)), float(m.group(5))), m.group(0))
            for m in VERDICT.finditer(" ".join(_section().split()))]


def _rule(k: int, d: int) -> str:
    if d == 0:
        return "UNDECIDED"
    f = k / d
    if f >= VERDICT_RULE["holds"]:
        return "HOLDS"
    if f <= VERDICT_RULE["does_not_hold"]:
        return "DOES NOT HOLD"
    return "PARTLY"


def _wilson(k: int, n: int) -> tuple:
    p = k / n
    den = 1 + Z95 ** 2 / n
    mid = (p + Z95 ** 2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n)) / den
    return mid - half, mid + half


def test_the_section_prints_its_verdicts_as_k_of_d():
    """Enough verdicts parsed that the checks below are not vacuous (the section has about 30)."""
    assert len(_printed()) >= 20


def test_every_printed_verdict_is_the_rules_verdict_of_its_fraction():
    bad = [s for v, k, d, _, s in _printed() if k > d or _rule(k, d) != v]
    assert not bad, f"verdict words contradict the rule's thresholds: {bad}"


def test_every_printed_interval_is_the_wilson_interval_of_its_fraction():
    checked = 0
    for _v, k, d, ci, s in _printed():
        if ci is None:
            continue
        lo, hi = _wilson(k, d)
        assert abs(ci[0] - lo) <= 0.005 + 1e-9 and abs(ci[1] - hi) <= 0.005 + 1e-9, \
            f"{s}: Wilson 95 % of {k}/{d} is [{lo:.3f}, {hi:.3f}]"
        checked += 1
    assert checked >= 5


@pytest.mark.parametrize("k,d,v", [(4, 18, "HOLDS"), (16, 20, "PARTLY"), (4, 20, "PARTLY"),
                                   (5, 20, "DOES NOT HOLD")])
def test_the_check_rejects_a_wrong_verdict(k, d, v):
    """The rule as the checks apply it: 4/18 does not hold, 16/20 = 0.8 holds, 4/20 = 0.2 does
    not hold, 5/20 is partly; so each of these printed pairs would be caught."""
    assert _rule(k, d) != v


def test_wilson_closed_form_against_a_known_value():
    """Wilson 95 % of 0/20 is [0, 0.161] and of 20/20 [0.839, 1] (tabulated values)."""
    assert _wilson(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert _wilson(20, 20) == pytest.approx((0.8389, 1.0), abs=1e-4)


_WITHIN = re.compile(r"([a-z, ]+?) within 2x of the paper under `[\w+]+` \(([\d.]+) / ([\d.]+) / "
                     r"([\d.]+)\s+m against ([\d.]+) / ([\d.]+) / ([\d.]+)\)")
_TIMES = re.compile(r"([\d.]+) (?:rad |m )?under `[\w+]+` against the paper's ([\d.]+) \((\d+)x\)")


def _ratio_ok(ours: float, paper: float) -> bool:
    return 0.5 <= ours / paper <= 2.0


def test_within_2x_sentences_agree_with_the_numbers_they_print():
    """A "x, y, z within 2x of the paper under R (a / b / c m against d / e / f)" sentence:
    every named axis's printed value is within 0.5-2x of the printed paper value (so "within 2x
    under every reading" beside a 0.37x row cannot be printed), and each "(56x)" ratio is the
    quotient of the two printed numbers to their printed precision."""
    sec = " ".join(_section().split())
    found = list(_WITHIN.finditer(sec))
    assert found, "no 'within 2x' sentence parsed"
    for mt in found:
        axes = [a.strip() for a in mt.group(1).split(",")][-3:]
        ours = [float(x) for x in mt.group(2, 3, 4)]
        paper = [float(x) for x in mt.group(5, 6, 7)]
        named = [k for k, a in enumerate(("x", "y", "z")) if a in axes]
        bad = [("xyz"[k], ours[k], paper[k]) for k in named if not _ratio_ok(ours[k], paper[k])]
        assert not bad, f"{mt.group(0)}: not within 2x: {bad}"
    times = list(_TIMES.finditer(sec))
    assert times
    for mt in times:
        ours, paper, x = float(mt.group(1)), float(mt.group(2)), int(mt.group(3))
        # the printed values carry 2-3 digits: the quotient within 5 % of the printed ratio
        assert abs(ours / paper - x) <= 0.05 * x + 0.5, mt.group(0)


def test_the_within_2x_check_rejects_a_planted_contradiction():
    assert not _ratio_ok(0.0301, 0.0814)  # the 0.37x row under "within 2x"
    assert _ratio_ok(0.058, 0.049)
    mt = _WITHIN.search("x, y, z within 2x of the paper under `printed` (0.063 / 0.0301 / 0.0067 "
                        "m against 0.049 / 0.081 / 0.012)")
    assert mt and not _ratio_ok(float(mt.group(3)), float(mt.group(6)))
