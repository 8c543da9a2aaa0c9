"""The chapter "Beyond the paper": the swing-damping controller's design, certificate and
comparison (:mod:`analysis.design.swing`, :mod:`analysis.report.swing`), from the ``swing``
stage."""

from __future__ import annotations

__all__ = ["chapter_beyond", "stage_swing"]


def stage_swing(seed: int, quick: bool) -> dict:
    """The chapter's data: the stored design and certificate, the Scenario 1-3 comparison and
    a Monte Carlo of 10 draws per controller (4 in the quick preview) on a 20-s horizon
    (:func:`analysis.report.swing.report_data`)."""
    from analysis.report.swing import report_data

    return report_data(seed=seed, runs=4 if quick else 10, quick=True)


def chapter_beyond(r):
    """Design, certificate and comparison of the swing-damping controller."""
    from analysis.report.swing import chapter_blocks

    return chapter_blocks(r["swing"])
