"""The chapter "Beyond the paper": the swing-damping controller's design, certificate and
comparison (:mod:`analysis.swing`, :mod:`analysis.swing_report`), from the ``swing`` stage."""

from __future__ import annotations

__all__ = ["chapter_beyond", "stage_swing"]


def stage_swing(seed: int, quick: bool) -> dict:
    """The chapter's data: the stored design and certificate, the Scenario 1-3 comparison and
    a Monte Carlo of 10 draws per controller (4 in the quick preview) on a 20-s horizon
    (:func:`analysis.swing_report.report_data`).

    Parameters
    ----------
    seed : int
        Base seed.
    quick : bool
        The quick preview.

    Returns
    -------
    dict
    """
    from ..swing_report import report_data

    return report_data(seed=seed, runs=4 if quick else 10, quick=True)


def chapter_beyond(r):
    """Design, certificate and comparison of the swing-damping controller.

    Parameters
    ----------
    r : dict
        The stage results and run context (:func:`analysis.report.build_report`).

    Returns
    -------
    dict
        The chapter (:func:`analysis.report.blocks.chapter`).
    """
    from ..swing import chapter_blocks

    return chapter_blocks(r["swing"])
