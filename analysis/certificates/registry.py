"""The certificates evaluated on a run beside Theorem 1 (``quadload theorem --lmi``, the
report's certificate chapter).

Adding a certificate is one module with a check function of ``(run, i, ctrl, plant,
scenario) -> dict`` (its premises checked on the run and a ``certified`` flag, see
:mod:`analysis.certificates.premises`) plus one line in :data:`CERTIFICATES`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from analysis.certificates.dtfree import dt_free_with_premises
from analysis.certificates.peak import lmi_check
from analysis.certificates.swing import swing_check

__all__ = ["RunCertificate", "CERTIFICATES", "run_certificates"]


def _swing_law(ctrl) -> bool:
    return ctrl.law == "swing_damping"


def _axis_law(ctrl) -> bool:
    return ctrl.law != "swing_damping"


@dataclass(frozen=True)
class RunCertificate:
    """One certificate of the registry.

    Attributes
    ----------
    key : str
        Key of its record in :func:`analysis.certificates.summary.theorem_summary`'s output.
    title : str
        What it certifies.
    applies : callable
        ``applies(ctrl) -> bool``: whether its error model is the controller's.
    check : callable
        ``check(run, i, ctrl, plant, scenario) -> dict``.
    not_applicable : str
        Why it does not apply, recorded under ``key`` when ``applies`` is false (empty: the
        key is left to another entry).
    """

    key: str
    title: str
    applies: Callable
    check: Callable
    not_applicable: str = ""


CERTIFICATES = (
    RunCertificate("lmi", "L1 and invariant-ellipsoid peak bounds, swing-damping loop",
                   _swing_law, lambda run, i, ctrl, plant, sc: swing_check(run, i, ctrl, plant)),
    RunCertificate("lmi", "L1 and invariant-ellipsoid peak bounds per axis", _axis_law,
                   lambda run, i, ctrl, plant, sc: lmi_check(run, i, ctrl, plant)),
    RunCertificate("dt_free", "bounds that do not depend on the step dt", _axis_law,
                   dt_free_with_premises,
                   "the dt-free bounds use the per-axis error model, which has no swing "
                   "feedback (Eq. S1)"),
)


def run_certificates(run, i: int, ctrl, plant, scenario, registry=CERTIFICATES) -> dict:
    """Every certificate of ``registry`` on run ``i`` of ``run``.

    Parameters
    ----------
    run : quadload.scenarios.ScenarioRun
    i : int
        Index of the run in the batch.
    ctrl : Controller
        The run's controller.
    plant : PlantParams
    scenario : quadload.scenarios.Scenario
    registry : sequence of RunCertificate

    Returns
    -------
    dict
        ``{key: record}``, in registry order; a certificate that does not apply records
        ``{"not_applicable": why}``.
    """
    out = {}
    for c in registry:
        if c.applies(ctrl):
            out[c.key] = c.check(run, i, ctrl, plant, scenario)
        elif c.not_applicable and c.key not in out:
            out[c.key] = {"not_applicable": c.not_applicable}
    return out
