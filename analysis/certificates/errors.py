"""The error model every certificate reads: the regressor the proof needs, the acceleration
mismatch between the plant's payload and the controller's prediction, the per-axis error
states of a run, and Assumption 4 (relative degrees of the wind filters).

One source for these, shared by Theorem 1 (:mod:`analysis.certificates.theorem1`), the peak
bounds (:mod:`analysis.certificates.peak`), the dt-free bounds
(:mod:`analysis.certificates.dtfree`) and the swing bounds (:mod:`analysis.certificates.swing`).
"""

from __future__ import annotations

import numpy as np

from quadload.dynamics import payload_accel, plant_accel
from quadload.params import WindParams
from quadload.simulate import SimResult
from quadload.wind import filter_coefficients

__all__ = ["true_regressor", "relative_degrees", "assumption4", "accel_mismatch", "axis_states",
           "XI_AXES", "ETA_AXES"]

XI_AXES = ("x", "y", "z")
ETA_AXES = ("phi", "theta", "psi")


def true_regressor(res: SimResult, i: int, ctrl) -> np.ndarray:
    """phi = W + l a along run i (N, 3), the regressor of the corrected error model.

    The simulator logs ``ubar_la`` = (the controller's U_bar) + l a. With ``ubar_form =
    "proof"`` that is phi; with the printed U_bar, ``W - U_bar = (1 - 2 c1^2) e1 - d_hat``
    (compare Eq. (18) with Eq. (13)), so ``phi = ubar_la + (1 - 2 c1^2) e1 - d_hat``.

    Parameters
    ----------
    res : SimResult
        The runs.
    i : int
        Run index.
    ctrl : Controller

    Returns
    -------
    ndarray (N, 3)
    """
    rows = res.valid_rows(i)
    v = res.series("ubar_la")[i, :rows]
    if ctrl.ubar_form == "proof":
        return v.copy()
    c = np.asarray(ctrl.gains.c1, float)
    cross = 0.0 if ctrl.law == "smc" else 1.0
    return (v + (cross - 2 * c**2) * res.series("e_xi1")[i, :rows]
            - res.series("d_hat_xi")[i, :rows])


def relative_degrees(wind: WindParams) -> dict:
    """Relative degree (den order - num order) of each Dryden filter of Eq. (8) in use, +1 with
    the smoothed wind's roll-off (``wind.rolloff_tau > 0``).

    Parameters
    ----------
    wind : WindParams

    Returns
    -------
    dict
        ``{component: degree}``.
    """

    co = filter_coefficients(wind)
    extra = 1 if wind.rolloff_tau > 0 else 0  # the smoothed wind's roll-off (A21)
    out = {}
    for k in ("u", "v", "w", "p", "q", "r"):
        num, den = (np.trim_zeros(np.asarray(x, float), "f") for x in co[k])
        out[k] = int(len(den) - len(num)) + extra
    return out


def assumption4(wind: WindParams | None, tau: float | None = None) -> dict:
    """Assumption 4 (|d_dot| <= E) checked from the disturbance model, not assumed.

    * no wind, or a constant mean wind: d is constant, holds with E = 0;
    * Dryden turbulence: white noise through the Eq. (8) filters. A filter of relative degree 1
      gives a gust that is continuous but nowhere differentiable (its "derivative" has a white-
      noise part), and the translational drag map of Eq. (9) (lambda V|V|) is C^1, so d has no
      derivative: fails. (The swing rows of Eq. (9), sign(V_y) sqrt(V_y^2 + V_z^2), are not
      even continuous in V; a payload switch makes d = F_w/(m_Q + m_L) jump, so A4 also fails
      at each switch.) With relative degree >= 2 (an extra roll-off ``1/(tau s + 1)``, ``tau``
      given), d is C^1 in the translational rows and ``d_dot = 2 k |g_s| g_s'`` is a product
      of Gaussians (heavy-tailed, not Gaussian): bounded on a finite horizon with probability
      one, but by no deterministic E: holds only "in probability", E a stated quantile of
      sup|d_dot| over the horizon (:func:`analysis.certificates.dtfree.smoothed_rate_bound`). A
      wind with ``rolloff_tau > 0`` is that model itself (``tau`` is then ignored).

    Returns ``{"holds": bool, "why": str, "relative_degrees": {...}}``.

    Parameters
    ----------
    wind : WindParams or None
    tau : float, optional
        Roll-off time constant [s] (default the wind's).

    Returns
    -------
    dict
        ``holds``, ``why`` and the filters' relative degrees.
    """
    if wind is None or wind.w20 == 0:
        return {"holds": True, "in_probability": False, "relative_degrees": {},
                "why": "no turbulence: d is constant (mean wind or none), d_dot = 0, E = 0"}
    rd = relative_degrees(wind)  # includes the model's own roll-off (rolloff_tau > 0)
    if wind.rolloff_tau > 0:
        tau, extra = wind.rolloff_tau, 0
    else:
        extra = 1 if tau is not None and tau > 0 else 0
    rmin = min(rd.values()) + extra
    if rmin < 2:
        bad = sorted(k for k, v in rd.items() if v + extra < 2)
        return {"holds": False, "in_probability": False, "relative_degrees": rd,
                "why": f"Dryden filters {bad} have relative degree 1: the gusts (and d, through "
                       "the C^1 translational drag map of Eq. 9) are continuous but nowhere "
                       "differentiable, "
                       "so no E bounds |d_dot|; a finite-difference E grows like dt^-1/2"}
    return {"holds": True, "in_probability": True, "relative_degrees": rd,
            "why": f"with the extra roll-off (tau = {tau:g} s) every filter has relative degree "
                   ">= 2: d is C^1 (translational rows), d_dot = 2k|g_s|g_s' a product of "
                   "Gaussians (heavy-tailed); E is a stated quantile (0.99) of sup|d_dot| over "
                   "the horizon, exceeded with probability ~1 %: not a deterministic bound"}


def accel_mismatch(res, i: int, plant, ctrl) -> np.ndarray:
    """``l (a_t - a_c)`` (N, 3) along run i: the payload's true relative acceleration (Eq. (6)'s
    a from the swing accelerations of Eq. (5)/(6), recomputed from the logged q, qd, thrust and
    wind force, with the logged m_L(t)) minus the controller's predicted one.

    The controller's ``l a_c`` follows from its logged outputs: ``U = (m_Q + m_hat) W +
    m_hat l a_c`` and ``phi = W + l a_c`` (:func:`analysis.certificates.errors.true_regressor`) give
    ``l a_c = ((m_Q + m_hat) phi - U)/m_Q`` (without thrust saturation).

    Parameters
    ----------
    res : SimResult
        The runs.
    i : int
        Run index.
    plant : PlantParams
        The true plant.
    ctrl : Controller
        The run's controller.

    Returns
    -------
    ndarray (N, 3)
        ``l (a_t - a_c)`` [m/s^2] at the log times.
    """


    rows = res.valid_rows(i)
    s = lambda n: res.series(n)[i, :rows]  # noqa: E731
    q, qd, u, fw = s("q"), s("qd"), s("thrust"), s("wind_force")
    m_l = s("m_l")[:, 0]
    al, be = q[:, 3], q[:, 4]
    _, _, _, add, bdd = plant_accel.py_func((al, be), (qd[:, 3], qd[:, 4]), tuple(u[:, :3].T),
                                            tuple(fw[:, :5].T), plant.m_q, m_l, plant.l, plant.g)
    a_t = np.column_stack(payload_accel.py_func(np.sin(al), np.cos(al), np.sin(be), np.cos(be),
                                                qd[:, 3], qd[:, 4], add, bdd))
    phi = true_regressor(res, i, ctrl)
    m_hat = s("m_hat")[:, 0]
    la_c = ((plant.m_q + m_hat)[:, None] * phi - u) / plant.m_q
    return plant.l * a_t - la_c


def axis_states(res, i: int, plant, ctrl) -> dict:
    """Per axis the error-model state ``x(t) = (e1, e2, d_tilde)`` (N, 3) of run i, and the mass
    input ``w_m(t) = m_tilde phi_i/m + m_L l (a_t - a_c)_i/m`` (N,) of the translational axes
    (module docstring; ``w_mass`` and ``w_accel`` are its two parts).

    Parameters
    ----------
    res : SimResult
        The runs.
    i : int
        Run index.
    plant : PlantParams
        The true plant.
    ctrl : Controller
        The run's controller.

    Returns
    -------
    dict
        Per axis name: ``x`` (N, 3) and, on x, y, z, ``w_m``, ``w_mass``, ``w_accel`` (N,).
    """

    rows = res.valid_rows(i)
    s = lambda n: res.series(n)[i, :rows]  # noqa: E731
    m_l = s("m_l")[:, 0]
    m = plant.m_q + m_l
    fw = s("wind_force")
    d_xi = fw[:, :3] / m[:, None]
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    dt_xi = d_xi - s("d_hat_xi")
    dt_eta = d_eta - s("d_hat_eta")
    phi = true_regressor(res, i, ctrl)
    mt = m_l - s("m_hat")[:, 0]
    w_a = m_l[:, None] * accel_mismatch(res, i, plant, ctrl) / m[:, None]
    out = {}
    for j, ax in enumerate(XI_AXES):
        wm = mt * phi[:, j] / m
        out[ax] = {"x": np.column_stack([s("e_xi1")[:, j], s("e_xi2")[:, j], dt_xi[:, j]]),
                   "w_m": wm + w_a[:, j], "w_mass": wm, "w_accel": w_a[:, j]}
    for j, ax in enumerate(ETA_AXES):
        out[ax] = {"x": np.column_stack([s("e_eta1")[:, j], s("e_eta2")[:, j], dt_eta[:, j]]),
                   "w_m": None}
    return {"t": res.t[:rows], "axes": out}
