"""The fast modes of the paper's closed loop, as its controllers declare them for the pre-run
RK4 step check (:func:`quadload.checks.rk4_step_limit`).

Every controller answers ``modes(plant, reference) -> [(description, eigenvalue), ...]``
(:meth:`quadload.controllers.Controller.modes`); the paper's structure (backstepping, SMC,
swing damping) answers with :func:`paper_modes`: the command filter, the error dynamics of each
backstepping loop (Eq. 10-11 with the observer's error, or with the adaptive observer's state),
the disturbance observers (Eq. 15-16: ``-k3``, ``-k4``) and the mass law's leakage
(``-gamma2 |U_bar + l a|^2``, Eq. 13). The payload swing is added by the check itself: it is the
plant's, not a controller's.
"""

from __future__ import annotations

import math

import numpy as np

from ..trajectory import REF_LAYOUT

__all__ = ["paper_modes", "second_order", "with_ado", "leakage_w2"]


def second_order(c: float, k: float) -> np.ndarray:
    """Eigenvalues of one backstepping axis ``e1' = -c e1 + e2, e2' = -e1 - k e2``.

    Parameters
    ----------
    c, k : float
        The axis's gains.

    Returns
    -------
    ndarray
        The two eigenvalues [1/s] (complex).

    Example
    -------
    >>> sorted(second_order(1.0, 1.0).imag.round(6).tolist())
    [-1.0, 1.0]
    """
    return np.linalg.eigvals(np.array([[-c, 1.0], [-1.0, -k]]))


def with_ado(c: float, k: float, delta: float) -> np.ndarray:
    """Eigenvalues of one axis with the adaptive observer: states e1, e1', d_tilde with
    ``e1'' = -(c k + 1) e1 - (c + k) e1' - d_tilde`` and ``d_tilde' = delta e2``.

    Parameters
    ----------
    c, k : float
        The axis's backstepping gains.
    delta : float
        The adaptive observer's gain.

    Returns
    -------
    ndarray
        The three eigenvalues [1/s] (complex).
    """
    return np.linalg.eigvals(np.array([[0.0, 1.0, 0.0], [-(c * k + 1), -(c + k), -1.0],
                                       [delta * c, delta, 0.0]]))


def leakage_w2(ctrl, plant, reference) -> tuple[float, str]:
    """``|U_bar + l a|^2`` of Eq. (13) at the start (vehicle at rest at the origin, the paper's
    initial state, ``a = 0``), at least its hover value ``g^2``; and where it was taken.

    Parameters
    ----------
    ctrl : Controller
        A paper-family controller.
    plant : PlantParams
    reference : Helix

    Returns
    -------
    w2 : float
        ``|U_bar + l a|^2`` [m^2/s^4].
    where : str
        Where it was taken.
    """
    if reference is None:
        return plant.g ** 2, "at hover"
    r = reference.evaluate(0.0)
    g = ctrl.gains
    c, k = np.asarray(g.c1), np.asarray(g.k1)
    e1 = r[REF_LAYOUT["xi_d"]]  # xi_d(0) - 0
    e2 = r[REF_LAYOUT["xi_d_dot"]] + c * e1  # xi_d_dot(0) - 0 + c1 e1
    acc = r[REF_LAYOUT["xi_d_ddot"]]
    if ctrl.ubar_form == "proof":  # the bracket of Eq. (18) with d_hat(0) = 0
        w = acc + (c + k) * e2 + (1 - c * c) * e1
    else:  # as printed: xi_d_ddot + k1 e2 + c1 (e2 + c1 e1)
        w = acc + k * e2 + c * (e2 + c * e1)
    w = w + np.array([0.0, 0.0, plant.g])
    return max(float(w @ w), plant.g ** 2), "at t = 0"


def paper_modes(ctrl, plant, reference=None) -> list:
    """``[(description, eigenvalue), ...]`` of a controller of the paper's structure.

    Parameters
    ----------
    ctrl : Backstepping, SlidingMode or SwingDamping
        Its ``switching_gain(loop)`` (3 values, per axis) adds to the loop gain ``k`` (the SMC
        baseline's ``kappa/eps``; zero for the others).
    plant : PlantParams
    reference : Helix, optional
        Sets the mass law's leakage rate at the start (default: hover).

    Returns
    -------
    list of (str, complex)
    """
    modes = []
    wn, zeta = ctrl.filter_wn, ctrl.filter_zeta
    for lam in np.roots([1.0, 2 * zeta * wn, wn * wn]):
        modes.append((f"command filter (filter_wn={wn:g} rad/s, filter_zeta={zeta:g})", lam))
    g = ctrl.gains
    for loop, cs, ks, dl in (("position", g.c1, g.k1, ctrl.delta1),
                             ("attitude", g.c2, g.k2, ctrl.delta2)):
        extra = ctrl.switching_gain(loop)
        for i in range(3):
            k = ks[i] + extra[i]
            what = (f"{loop} loop axis {i} (c={cs[i]:g}, k={ks[i]:g}"
                    + (f", smc kappa/eps={extra[i]:g}" if extra[i] else "") + ")")
            if ctrl.observer == "ado":
                lams = with_ado(cs[i], k, dl[i])
                what = what[:-1] + f", ado delta={dl[i]:g})"
            else:
                lams = second_order(cs[i], k)
            modes += [(what, lam) for lam in lams]
    if ctrl.observer == "ndo":
        for name, ks in (("k3", g.k3), ("k4", g.k4)):
            for i in range(3):
                modes.append((f"disturbance observer {name}[{i}]={ks[i]:g}", -ks[i]))
    if ctrl.mass_law not in ("no_convergence", "fixed") and g.gamma2 > 0:  # every leaky law
        w2, at = leakage_w2(ctrl, plant, reference)
        modes.append((f"mass law leakage gamma2 |U_bar + l a|^2 (gamma2={g.gamma2:g}, "
                      f"|U_bar + l a| = {math.sqrt(w2):.4g} m/s^2 {at})", -g.gamma2 * w2))
    return modes
