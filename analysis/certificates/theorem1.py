"""Theorem 1 of the paper: the gain conditions, the constants a and b, the ultimate bound 2b/a,
and the error e(t) and V(t) of a simulated run against them, in two readings.

Reading ``printed``: the paper's conditions, a, b and 2b/a exactly as printed (with the squared
mass term in e and K bounded below in a, above in b; see below).

Reading ``corrected`` (derivation)
----------------------------------
Write m = m_Q + m_L, W the bracket of Eq. (18) (it contains ``g e3 - d_hat``), a the predicted
payload acceleration and ``phi = W + l a`` (the regressor the proof needs). With U of Eq. (18),
``U - m_L l a = m W - m_tilde phi`` and the model ``m xi_ddot = U - m_L l a - m g e3 + m d``
give ``xi_ddot = W - g e3 + d - m_tilde phi/m`` when the plant's payload acceleration equals
the controller's prediction a. In general the plant moves with the true a_t, adding
``+ m_L l (a_t - a)/m`` to xi_ddot (an input entering exactly like ``-m_tilde phi/m``; zero at
hover and at steady swing). The LMI, peak-to-peak and mean-square bounds of
:mod:`analysis.certificates.peak` and :mod:`analysis.certificates.dtfree` carry it; the constants
a, b below (like the paper's) assume a_t = a and so apply only where that holds. Hence

* ``e_xi1' = e_xi2 - c1 e_xi1``, ``e_xi2' = -e_xi1 - k1 e_xi2 - d_tilde + m_tilde phi/m``;
* the observer (15) gives ``d_hat' = k3 (xi_ddot - W + g e3 - d_hat)``, so
  ``d_tilde' = d_dot - k3 d_tilde + k3 m_tilde phi/m``  (the paper drops this k3);
* the mass law (13) with U_bar + l a = phi:
  ``m_tilde' = -gamma1 e_xi2' phi + gamma2 m_hat |phi|^2``.

With V as in the paper (the m_tilde term weighted ``1/(2 gamma1 m)``) the ``e_xi2' m_tilde phi/m``
terms cancel only if the mass law's regressor is phi (``ubar_form = "proof"``); with the printed
U_bar they do not (the residual ``m_tilde e_xi2' (phi - U_bar_printed - l a)/m`` is not bounded
by the proof). What is left is
``V' = -c|e1|^2 - k1|e2|^2 - e2'd_tilde + d_tilde'd_dot - d_tilde'k3 d_tilde
+ sum_i k3i m_tilde d_tilde_i phi_i/m + gamma K m_tilde m_hat + (attitude terms)``, K = |phi|^2/m.
Young's inequality with a free weight rho in (0, 2):
``k3i m_tilde d_i phi_i/m <= (rho k3i/2) d_i^2 + k3i m_tilde^2 phi_i^2 /(2 rho m^2)``, and
``-e2'd <= (|e2|^2 + |d|^2)/2``, ``d'd_dot <= (|d|^2 + E^2)/2``,
``m_tilde m_hat <= (m_L^2 - m_tilde^2)/2``, so

``V' <= -c1|e1|^2 - (k1 - 1/2)|e2|^2 - sum_i (k3i (1 - rho/2) - 1) d_i^2
- (K/2)(gamma - k3max/(rho m)) m_tilde^2 + (attitude as printed) + gamma K m_L^2/2
+ E_xi^2/2 + E_eta^2/2``.

Against ``e = |e1|^2 + ... + m_tilde^2/(gamma1 m) + |d|^2`` this is ``V' <= -a e + b`` with

``a = min{c1i, c2i, k1i - 1/2, k2i - 1/2, k3i (1 - rho/2) - 1, k4i - 1,
gamma1 |phi|^2_min (gamma - k3max/(rho m_min))/2}``,
``b = gamma K_max m_L,max^2/2 + E_xi^2/2 + E_eta^2/2``.

The mass term of a carries the factor ``gamma1 m`` (the printed ``K (gamma - 1)/2`` lacks it) and
is worst at the lightest payload (m_min), b at the heaviest. Some rho in (0, 2) makes both the
d_tilde and the m_tilde terms positive iff ``k3i > 1`` and
``gamma > k3max / (2 m_min (1 - 1/k3min))`` (4.58 with Table 3, k3 = 20, m_min = 2.3 kg).
That threshold is only sufficient: it comes from the unit weights of V and Young's splits.
The sharp one (:mod:`analysis.certificates.sharp`, :func:`corrected_conditions`) weights the blocks
of V and asks the quadratic form of V' to be negative definite: ``gamma > gamma_min`` = the SDP's
least gamma, ``1/(8 min k1 m_min)`` = 0.054 for Table 3 (2.20 with the paper's unit weights),
with every gain positive. Table 3's gains satisfy it; the mass law with the printed U_bar does
not (the reading adds the condition ``ubar_form = "proof"``). The reported a, b and bound are
those of the best weighted V (:func:`corrected_constants`, an S-procedure LMI); the fixed-
weights figures are kept beside them (:func:`young_constants`, key ``young``). With the unit
weights ``V' <= -a e + b = -2 a V + b``; with weights ``e <= 2 (p_max/p_min) b/a`` after t'.
For the unit weights: ``V' <= -a e + b = -2 a V + b`` gives
``V(t) <= b/(2a) + (V(0) - b/(2a)) e^(-2at)``: e tends to b/a and ``e(t) <= 2b/a`` after a finite
t' (the paper's statement, kept). A payload that changes makes m_tilde jump: the bound applies
between the jumps.

ERRATA: the error of Theorem 1 contains ``m_tilde^2 / (gamma_1 (m_Q + m_L))`` (the square, as V
requires), and K = (U_bar + l a)^T (U_bar + l a) / (m_Q + m_L) varies along a run: ``a`` takes the
lower bound K_min (it enters a through ``K (gamma - 1)/2``), ``b`` the upper bound K_max.

E_w_xi, E_w_eta (Assumption 4, bounds of |d_dot|): the filters are driven by white noise, so in
continuous time d has no bounded derivative; at a step dt the sampled increments give
``max |Delta d| / dt``, which grows like dt^(-1/2). :func:`disturbance_rate_bounds` reports it at
the run's step and at coarser steps, so the dependence is visible.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.certificates.errors import (
    accel_mismatch,
)
from analysis.certificates.sharp import METHOD as SDP_METHOD
from analysis.certificates.sharp import gamma_min, paper_v_threshold, sharp_constants
from quadload.params import Gains, PlantParams, WindParams
from quadload.simulate import SimResult
from quadload.wind import generate, wind_force

__all__ = ["theorem_M", "conditions", "bound_constants", "K_series", "error_series",
           "disturbance_rate_bounds", "empirical_check", "corrected_conditions",
           "corrected_constants", "young_conditions", "young_constants", "accel_condition",
           "THEOREM_ERRATA"]

#: Corrections to Theorem 1 and its proof (printed on the report's errata page).
THEOREM_ERRATA = [
    {"where": "Proof of Theorem 1, d_tilde_xi dynamics after Eq. (18)",
     "printed": "d_tilde' = d_dot - k3 d_tilde + m_tilde (U_bar + l a)/(m_Q + m_L)",
     "corrected": "d_tilde' = d_dot - k3 d_tilde + k3 m_tilde (W + l a)/(m_Q + m_L)",
     "reason": "Eq. (15) gives d_hat' = k3 (xi_ddot - model acceleration - d_hat); the mass "
               "error enters the acceleration with 1/(m_Q + m_L) and is then multiplied by k3"},
    {"where": "Eq. (13), U_bar, used in the proof",
     "printed": "U_bar = xi_d_ddot + k1 e2 + c1 (e2 + c1 e1) + g e3",
     "corrected": "the regressor is W + l a, W the bracket of Eq. (18) (with e1 - c1^2 e1 and "
                  "- d_hat)",
     "reason": "the cancellation of the e_xi2 m_tilde terms in V' needs the mass law's "
               "regressor to be the one in the error dynamics"},
    {"where": "Theorem 1, a (mass term)",
     "printed": "K (gamma - 1)/2",
     "corrected": "gamma1 |W + l a|^2_min (gamma - k3max/(rho m_min))/2",
     "reason": "e weights m_tilde^2 by 1/(gamma1 (m_Q + m_L)); the k3 of the observer error "
               "enters Young's inequality (rho in (0, 2) free)"},
    {"where": "Theorem 1, condition on k3 and gamma",
     "printed": "k3i > M = 1 + 1/(2 (m_Q + m_L)), gamma > 1",
     "corrected": "every gain > 0 and gamma > gamma_min, the least gamma for which a V with "
                  "weighted blocks (e1, e2, d_tilde per axis; m_tilde) has a negative definite "
                  "derivative (an SDP; 1/(8 min k1 m_min) = 0.054 with Table 3); unit weights "
                  "need 2.20, fixed Young weights k3max/(2 m_min (1 - 1/k3min)) = 4.58",
     "reason": "the k3 m_tilde d_tilde' phi/m cross term of V'; m_min = m_Q + lightest payload "
               "is the worst case"},
    {"where": "Theorem 1, b",
     "printed": "K gamma m_L^2/2 + E_xi^2/2 + E_eta^2/2",
     "corrected": "gamma K_max m_L,max^2/2 + E_xi^2/2 + E_eta^2/2",
     "reason": "K varies along the run and m_L along the schedule: the largest of each"},
    {"where": "Assumption 4",
     "printed": "|d_dot| <= E",
     "corrected": "fails for the Dryden filters (relative degree 1): d is continuous but "
                  "nowhere differentiable; the theorem is not applicable to that wind",
     "reason": "white noise through a filter of relative degree 1 has no derivative; the "
               "finite-difference E grows like dt^-1/2"},
]


def theorem_M(plant: PlantParams, m_l: float | None = None) -> float:
    """M = 1 + 1 / (2 (m_Q + m_L)) of Theorem 1.

    Parameters
    ----------
    plant : PlantParams
    m_l : float, optional
        Payload mass [kg] (default the plant's).

    Returns
    -------
    float
    """
    m = plant.m_q + (plant.m_l if m_l is None else m_l)
    return 1.0 + 1.0 / (2.0 * m)


def conditions(gains: Gains, plant: PlantParams, m_l_max: float | None = None) -> list:
    """Theorem 1's conditions, each with its value, threshold, verdict and margin.

    ``k1i > 1/2``, ``k2i > 1/2``, ``k3i > M``, ``k4i > 1`` (i = 1, 2, 3) and
    ``gamma = gamma2/gamma1 > 1``. M is evaluated at the smallest total mass (the payload at its
    lightest is the worst case for k3 > M); with ``m_l_max`` None the plant's payload is used.

    Parameters
    ----------
    gains : Gains
    plant : PlantParams
    m_l_max : float, optional
        Heaviest payload [kg].

    Returns
    -------
    list of dict
    """
    M = theorem_M(plant, m_l_max)
    out = []
    for name, vals, thr in (("k1", gains.k1, 0.5), ("k2", gains.k2, 0.5), ("k3", gains.k3, M),
                            ("k4", gains.k4, 1.0)):
        for i, v in enumerate(vals):
            out.append({"name": f"{name}[{i}] > {'M' if name == 'k3' else thr}", "value": v,
                        "threshold": thr, "holds": bool(v > thr), "margin": v - thr})
    gam = gains.gamma2 / gains.gamma1
    out.append({"name": "gamma = gamma2/gamma1 > 1", "value": gam, "threshold": 1.0,
                "holds": bool(gam > 1.0), "margin": gam - 1.0})
    return out


def bound_constants(gains: Gains, plant: PlantParams, K_min: float, K_max: float,
                    E_xi: float, E_eta: float, m_l: float | None = None,
                    m_l_M: float | None = None) -> dict:
    """a, b and the ultimate bound 2b/a of Theorem 1.

    ``a = min_i min{c1i, c2i, k1i - 1/2, k2i - 1/2, k3i - M, k4i - 1, K_min (gamma - 1)/2}``,
    ``b = K_max gamma m_L^2 / 2 + E_xi^2 / 2 + E_eta^2 / 2``. ``bound`` is 2b/a (on e), ``b/a``
    the bound on V. ``a <= 0`` (a condition fails) gives ``bound = inf``. ``m_l`` is the payload
    of ``m_L^2`` in b (its heaviest), ``m_l_M`` the payload of M (its lightest, the worst case
    for k3 - M, as in :func:`conditions`); ``m_l_M`` None uses ``m_l`` (one payload).

    Parameters
    ----------
    gains : Gains
    plant : PlantParams
    K_min, K_max : float
        Bounds of K along the run.
    E_xi, E_eta : float
        Disturbance-rate bounds.
    m_l : float, optional
        Payload mass for m_L^2 in b [kg].
    m_l_M : float, optional
        Payload mass for M [kg].

    Returns
    -------
    dict
        ``a``, ``b``, ``bound`` and their terms.

    Examples
    --------
    >>> c = bound_constants(Gains(), PlantParams(), 29.0, 30.0, 1.0, 1.0)
    >>> round(c["a"], 3)
    0.5
    """
    m_l = plant.m_l if m_l is None else m_l
    M = theorem_M(plant, m_l if m_l_M is None else m_l_M)
    gam = gains.gamma2 / gains.gamma1
    terms = {"c1": min(gains.c1), "c2": min(gains.c2), "k1 - 1/2": min(gains.k1) - 0.5,
             "k2 - 1/2": min(gains.k2) - 0.5, "k3 - M": min(gains.k3) - M,
             "k4 - 1": min(gains.k4) - 1.0, "K (gamma - 1)/2": K_min * (gam - 1.0) / 2.0}
    a = min(terms.values())
    b = K_max * gam * m_l**2 / 2.0 + E_xi**2 / 2.0 + E_eta**2 / 2.0
    limiting = min(terms, key=terms.get)
    return {"a": a, "b": b, "bound": (2 * b / a) if a > 0 else math.inf,
            "V_bound": (b / a) if a > 0 else math.inf, "a_terms": terms, "a_limited_by": limiting,
            "M": M, "gamma": gam}


def young_conditions(gains: Gains, m_min: float, ubar_form: str | None = None) -> list:
    """Conditions of the corrected reading with the Young's-inequality weights of the module
    docstring (sufficient, not sharp: :func:`corrected_conditions` has the sharp ones), each
    with value, threshold, holds.

    ``m_min`` is the smallest total mass m_Q + m_L of the schedule [kg]. With ``ubar_form``
    (the controller's) a further condition: the mass law must use the regressor W + l a
    (``"proof"``), or the cancellation of the e_xi2 m_tilde terms fails (value 1 if it does).

    Parameters
    ----------
    gains : Gains
    m_min : float
        Lightest total mass [kg].
    ubar_form : {"printed", "proof"}, optional
        The mass law's regressor (default the gains' controller's).

    Returns
    -------
    list of dict
    """
    out = []
    for name, vals, thr in (("c1", gains.c1, 0.0), ("c2", gains.c2, 0.0), ("k1", gains.k1, 0.5),
                            ("k2", gains.k2, 0.5), ("k3", gains.k3, 1.0), ("k4", gains.k4, 1.0)):
        for i, v in enumerate(vals):
            out.append({"name": f"{name}[{i}] > {thr:g}", "value": v, "threshold": thr,
                        "holds": bool(v > thr), "margin": v - thr})
    gam = gains.gamma2 / gains.gamma1
    k3min, k3max = min(gains.k3), max(gains.k3)
    thr = k3max / (2 * m_min * (1 - 1 / k3min)) if k3min > 1 else math.inf
    out.append({"name": "gamma > k3max/(2 m_min (1 - 1/k3min))", "value": gam, "threshold": thr,
                "holds": bool(gam > thr), "margin": gam - thr})
    if ubar_form is not None:
        v = 1.0 if ubar_form == "proof" else 0.0
        out.append({"name": "mass law regressor is W + l a (ubar_form = 'proof')", "value": v,
                    "threshold": 1.0, "holds": v >= 1.0, "margin": v - 1.0})
    return out


def corrected_conditions(gains: Gains, m_min: float, ubar_form: str | None = None) -> list:
    """The conditions of the corrected reading, sharp over the weighted Lyapunov functions of
    :mod:`analysis.certificates.sharp`: every gain positive and ``gamma > gamma_min`` (the SDP's
    least gamma at the lightest total mass). The one function ``theorem``, ``tune`` and the report
    use.

    Parameters
    ----------
    gains : Gains
    m_min : float
        Smallest total mass m_Q + m_L of the schedule [kg].
    ubar_form : str or None
        The controller's mass-law regressor; given, a condition that it is ``"proof"``
        (W + l a), without which the e_xi2 m_tilde terms of V' do not cancel.

    Returns
    -------
    list of dict
        ``name, value, threshold, holds, margin`` each; the gamma condition also carries
        ``method``, ``young_threshold`` (the fixed-weights figure) and ``paper_v_threshold``
        (the exact threshold with the paper's V, every weight 1).
    """
    out = []
    for name in ("c1", "c2", "k1", "k2", "k3", "k4"):
        for i, v in enumerate(getattr(gains, name)):
            out.append({"name": f"{name}[{i}] > 0", "value": v, "threshold": 0.0,
                        "holds": bool(v > 0), "margin": v})
    gam = gains.gamma2 / gains.gamma1
    gm = gamma_min(gains, m_min)
    k3min, k3max = min(gains.k3), max(gains.k3)
    young = k3max / (2 * m_min * (1 - 1 / k3min)) if k3min > 1 else math.inf
    out.append({"name": "gamma > gamma_min (SDP over the weights of V, sharp)", "value": gam,
                "threshold": gm["gamma_min"], "holds": bool(gam > gm["gamma_min"]),
                "margin": gam - gm["gamma_min"], "method": gm["method"],
                "young_threshold": young,
                "paper_v_threshold": paper_v_threshold(gains, m_min)})
    if ubar_form is not None:
        v = 1.0 if ubar_form == "proof" else 0.0
        out.append({"name": "mass law regressor is W + l a (ubar_form = 'proof')", "value": v,
                    "threshold": 1.0, "holds": v >= 1.0, "margin": v - 1.0})
    return out


def corrected_constants(gains: Gains, phi2_min: float, phi2_max: float, m_min: float,
                        m_max: float, m_l_max: float, E_xi: float, E_eta: float) -> dict:
    """a, b and the bound on e of the corrected reading with the best V of the weighted family
    (:func:`analysis.certificates.sharp.sharp_constants`), beside the Young-weights figure
    (:func:`young_constants`, key ``young``).

    Parameters are those of :func:`young_constants`.

    Returns
    -------
    dict
        ``a, b, bound`` (e <= bound after a finite t'; inf when gamma <= gamma_min),
        ``V_bound``, ``gamma_min``, ``method``, ``weight_ratio``, ``weights``, ``a_terms``,
        ``a_limited_by``, ``K_max``, ``m_min``, ``m_max``, ``young``.

    Parameters
    ----------
    gains : Gains
    phi2_min, phi2_max : float
        Bounds of |phi|^2 along the run.
    m_min, m_max : float
        Total-mass bounds [kg].
    m_l_max : float
        Heaviest payload [kg].
    E_xi, E_eta : float
        Disturbance-rate bounds.
    """
    sh = sharp_constants(gains, phi2_min, phi2_max, m_min, m_max, m_l_max, E_xi, E_eta)
    yg = young_constants(gains, phi2_min, phi2_max, m_min, m_max, m_l_max, E_xi, E_eta)
    ok = math.isfinite(sh["bound"])
    return {"a": sh["a"], "b": sh["b"], "bound": sh["bound"],
            "V_bound": sh["bound"] / 2 if ok else math.inf,
            "gamma_min": sh["gamma_min"], "gamma": sh["gamma"], "method": SDP_METHOD,
            "bound_method": sh["method"],
            "weight_ratio": sh["weight_ratio"], "weights": sh["weights"],
            "a_terms": {"S-procedure LMI (a, weights scaled to min 1)": sh["a"]},
            "a_limited_by": "the S-procedure LMI" if ok else "gamma <= gamma_min",
            "rho": yg["rho"], "K_max": phi2_max / m_min, "m_min": m_min, "m_max": m_max,
            "young": {k: yg[k] for k in ("a", "b", "bound", "rho", "a_limited_by")}}


#: Largest |l (a_t - a_c)| [m/s^2] along a run for which the corrected reading still applies.
ACCEL_MISMATCH_TOL = 1e-6


def accel_condition(res, i: int, plant: PlantParams, ctrl) -> dict:
    """The corrected reading's run condition: the payload acceleration the controller predicts
    (a_c) is the true one (a_t), so that the input w_a = m_L l (a_t - a_c)/m of the error model
    (:func:`analysis.certificates.errors.accel_mismatch`) vanishes.

    The proof (module docstring) has no term for w_a; where it is not zero (on the helix, in
    wind: the swing is not at rest) the corrected a and b do not bound the error and the
    reading is "not applicable" on that run; the L1 and LMI bounds of
    :mod:`analysis.certificates.peak` carry w_a and still apply. At hover without lateral motion
    a_t = a_c exactly.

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
        The condition's name, value, tolerance and whether it holds.
    """

    wa = np.abs(accel_mismatch(res, i, plant, ctrl))
    v = float(np.nanmax(wa)) if np.isfinite(wa).any() else math.inf
    bad = np.nonzero(~(wa.max(axis=1) <= ACCEL_MISMATCH_TOL))[0] if wa.size else []
    return {"t_fail": float(res.t[bad[0]]) if len(bad) else None,
            "name": "payload acceleration predicted exactly, max |l (a_t - a_c)| <= "
                    f"{ACCEL_MISMATCH_TOL:g} m/s^2 (the proof has no term for w_a)",
            "value": v, "threshold": ACCEL_MISMATCH_TOL, "holds": bool(v <= ACCEL_MISMATCH_TOL),
            "margin": ACCEL_MISMATCH_TOL - v}


def young_constants(gains: Gains, phi2_min: float, phi2_max: float, m_min: float,
                    m_max: float, m_l_max: float, E_xi: float, E_eta: float,
                    n_rho: int = 4001) -> dict:
    """a, b and 2b/a of the corrected reading with the unit weights and Young's inequality of
    the module docstring (a sufficient bound; :func:`corrected_constants` is the sharp one).

    Parameters
    ----------
    gains : Gains
    phi2_min, phi2_max : float
        Bounds of |W + l a|^2 over the run [m^2/s^4].
    m_min, m_max : float
        Smallest and largest total mass m_Q + m_L over the schedule [kg].
    m_l_max : float
        Heaviest payload [kg] (enters b).
    E_xi, E_eta : float
        Bounds of |d_xi_dot| [m/s^3], |d_eta_dot| [rad/s^3].
    n_rho : int
        Grid points of the Young weight rho.

    Returns
    -------
    dict
        ``a, b, bound`` (2b/a, ``inf`` when a <= 0), ``a_terms``, ``a_limited_by``, ``rho``
        (Young weight maximising a on a grid of (0, 2)), ``K_max`` = phi2_max/m_min.

    Example
    -------
    >>> c = young_constants(Gains(), 90.0, 110.0, 2.3, 3.3, 1.5, 0.0, 0.0)
    >>> c["a"] < 0  # Table 3's gamma is below the Young-weights threshold
    True
    """
    gam = gains.gamma2 / gains.gamma1
    k3 = np.asarray(gains.k3, float)
    K_max = phi2_max / m_min
    fixed = {"c1": min(gains.c1), "c2": min(gains.c2), "k1 - 1/2": min(gains.k1) - 0.5,
             "k2 - 1/2": min(gains.k2) - 0.5, "k4 - 1": min(gains.k4) - 1.0}
    rho = np.linspace(0.0, 2.0, n_rho)[1:-1]
    t_d = k3.min() * (1 - rho / 2) - 1
    t_m = gains.gamma1 * phi2_min * (gam - k3.max() / (rho * m_min)) / 2
    a_rho = np.minimum(np.minimum(t_d, t_m), min(fixed.values()))
    j = int(np.argmax(a_rho))
    terms = {**fixed, "k3 (1 - rho/2) - 1": float(t_d[j]),
             "gamma1 |phi|^2_min (gamma - k3max/(rho m_min))/2": float(t_m[j])}
    a = min(terms.values())
    b = gam * K_max * m_l_max**2 / 2 + E_xi**2 / 2 + E_eta**2 / 2
    return {"a": a, "b": b, "bound": (2 * b / a) if a > 0 else math.inf,
            "V_bound": (b / a) if a > 0 else math.inf, "a_terms": terms,
            "a_limited_by": min(terms, key=terms.get), "rho": float(rho[j]), "gamma": gam,
            "K_max": K_max, "m_min": m_min, "m_max": m_max}




def K_series(res: SimResult, i: int, plant: PlantParams) -> np.ndarray:
    """K(t) = |U_bar + l a|^2 / (m_Q + m_L(t)) along run i (from the logged U_bar + l a).

    Parameters
    ----------
    res : SimResult
        The runs.
    i : int
        Run index.
    plant : PlantParams

    Returns
    -------
    ndarray (N,)
    """
    rows = res.valid_rows(i)
    w = res.series("ubar_la")[i, :rows]
    m = plant.m_q + res.series("m_l")[i, :rows, 0]
    return np.sum(w**2, axis=1) / m


def error_series(res: SimResult, i: int, plant: PlantParams, gains: Gains) -> dict:
    """Theorem 1's error e(t) and V(t) = e/2 along run i, with its parts.

    ``e = |e_xi1|^2 + |e_xi2|^2 + |e_eta1|^2 + |e_eta2|^2 + m_tilde^2/(gamma1 (m_Q + m_L))
    + |d_tilde_xi|^2 + |d_tilde_eta|^2`` with d_xi = F_w_xi/(m_Q + m_L), d_eta = I^-1 tau_w.

    Parameters
    ----------
    res : SimResult
        The runs.
    i : int
        Run index.
    plant : PlantParams
    gains : Gains

    Returns
    -------
    dict
        ``t``, ``e``, ``V`` and the parts of e.
    """
    rows = res.valid_rows(i)
    s = lambda n: res.series(n)[i, :rows]  # noqa: E731
    m = plant.m_q + s("m_l")[:, 0]
    fw = s("wind_force")
    d_xi = fw[:, :3] / m[:, None]
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    parts = {
        "e_xi1": np.sum(s("e_xi1") ** 2, 1), "e_xi2": np.sum(s("e_xi2") ** 2, 1),
        "e_eta1": np.sum(s("e_eta1") ** 2, 1), "e_eta2": np.sum(s("e_eta2") ** 2, 1),
        "m_tilde": (s("m_l")[:, 0] - s("m_hat")[:, 0]) ** 2 / (gains.gamma1 * m),
        "d_tilde_xi": np.sum((d_xi - s("d_hat_xi")) ** 2, 1),
        "d_tilde_eta": np.sum((d_eta - s("d_hat_eta")) ** 2, 1),
    }
    e = sum(parts.values())
    return {"t": res.t[:rows], "e": e, "V": e / 2.0, "parts": parts}


def disturbance_rate_bounds(wind: WindParams | None, plant: PlantParams, dt: float, t_final: float,
                            seed: int, m_l_min: float | None = None, factors=(1, 10, 100)) -> dict:
    """sup |d_dot| of the run's wind (same seed, same draws as the simulator) at step dt and at
    coarser steps (the series subsampled by ``factors``): E_xi, E_eta [per s^3, rad/s^3], the
    norms Theorem 1 uses, and ``xi_axes``/``eta_axes``, the per-axis bounds the LMIs use.

    Parameters
    ----------
    wind : WindParams or None
    plant : PlantParams
    dt : float
        Step [s].
    t_final : float
        Horizon [s].
    seed : int
        Wind seed.
    m_l_min : float, optional
        Lightest payload [kg].
    factors : sequence of int
        Subsampling factors.

    Returns
    -------
    dict
    """
    if wind is None or wind.w20 == 0:  # no turbulence: d constant (mean wind or none)
        return {"xi": 0.0, "eta": 0.0, "xi_axes": np.zeros(3), "eta_axes": np.zeros(3),
                "by_step": {}}
    n = int(round(t_final / dt)) + 1
    gust = generate(wind, n, dt, seed)
    fw = wind_force(gust, wind)
    m = plant.m_q + (plant.m_l if m_l_min is None else m_l_min)
    d_xi = fw[:, :3] / m
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    by = {}
    for f in factors:
        h = dt * f
        ex = np.linalg.norm(np.diff(d_xi[::f], axis=0), axis=1).max() / h
        ee = np.linalg.norm(np.diff(d_eta[::f], axis=0), axis=1).max() / h
        by[f"{h:g}"] = {"xi": float(ex), "eta": float(ee)}
    first = by[f"{dt:g}"]
    return {"xi": first["xi"], "eta": first["eta"], "by_step": by,
            "xi_axes": np.abs(np.diff(d_xi, axis=0)).max(axis=0) / dt,
            "eta_axes": np.abs(np.diff(d_eta, axis=0)).max(axis=0) / dt,
            "note": "white-noise-driven filters: sup|d_dot| grows like dt^(-1/2); "
                    "the bound is only meaningful at a stated step"}


def empirical_check(t, e, bound, status: str | None = None, t_end: float | None = None) -> dict:
    """The first time t' after which e(t) stays at or below the bound, and max e after it.

    A diverged run (``status`` not "finished") makes no bound claim at all: the result is
    ``{"status": "diverged", "t": t_end, "reason": status, "t_prime": None, ...}`` and
    ``text`` reads "diverged at t (reason)".

    Parameters
    ----------
    t : array (N,)
        Times [s].
    e : array (N,)
        The error.
    bound : float
    status : str, optional
        The run's status.
    t_end : float, optional
        Its end time [s].

    Returns
    -------
    dict
        ``t_prime``, ``max_e_after_t_prime``, ``holds_at_end``, ``max_e``, ``text``.
    """
    if status is not None and status != "finished":
        return {"status": "diverged", "t": t_end, "reason": status, "t_prime": None,
                "max_e_after_t_prime": None, "holds_at_end": None, "max_e": None,
                "text": f"diverged at t = {t_end:.4g} s ({status})"}
    e = np.asarray(e, float)
    above = np.nonzero(~(e <= bound))[0]
    base = {"status": "finished", "t": None, "reason": None}
    if above.size == 0:
        k = 0
    elif above[-1] == e.size - 1:
        return {**base, "t_prime": None, "max_e_after_t_prime": None, "holds_at_end": False,
                "max_e": float(e.max()), "text": f"e exceeds the bound {bound:.4g} at the end"}
    else:
        k = above[-1] + 1
    return {**base, "t_prime": float(t[k]), "max_e_after_t_prime": float(e[k:].max()),
            "holds_at_end": True, "max_e": float(e.max()),
            "text": f"e <= {bound:.4g} from t' = {float(t[k]):.4g} s on"}
