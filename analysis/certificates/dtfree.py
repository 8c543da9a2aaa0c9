"""Bounds on the corrected per-axis error model that do not depend on the time step.

Theorem 1 and the LMI bound of :mod:`analysis.certificates.peak` need ``|d_dot| <= E``; with the
Dryden filters (relative degree 1) no such E exists and the finite-difference E grows like dt^-1/2.
Three replacements, each stated with what it certifies (per axis, the error-model state
``x = (e1, e2, d_tilde)`` of :mod:`analysis.certificates.peak`, mass input
``w_m = m_tilde phi_i/m + m_L l (a_t - a_c)_i/m``, mass and payload-acceleration mismatch):

(a) :func:`mean_square_bound` -- Ito calculus on Theorem 1's own Lyapunov function restricted
    to the axis, ``V = |x|^2``. The gust is ``g = C_g x_w`` with ``dx_w = A x_w dt + B_n dW``
    (``B_n = sqrt(2 pi) B``: the filters' white noise has two-sided density 1) and
    ``d = f(g)``, f the drag map of Eq. (9) divided by the mass or inertia (``lambda g|g|/m``).
    Ito: ``dd = mu dt + sigma dW`` with ``sigma = f'(g) C_g B_n`` and
    ``mu = f'(g) C_g A x_w + f''(g) |C_g B_n|^2 / 2``. Then
    ``d|x|^2 = [x'(A_e + A_e')x + 2 x_3 mu + 2 x'b_m w_m + |sigma|^2] dt + 2 x_3 sigma dW`` and,
    with Young's inequality ``2 x_3 mu <= eps1 x_3^2 + mu^2/eps1``,
    ``2 x'b_m w_m <= eps2 (b_m'x)^2 + w_m^2/eps2``,
    ``d E|x|^2/dt <= -alpha E|x|^2 + beta``, ``alpha = -lambda_max(A_e + A_e' + eps1 e3 e3' +
    eps2 b_m b_m')``, ``beta = E mu^2/eps1 + W^2/eps2 + E|sigma|^2`` (stationary moments of the
    wind filters, by seeded sampling of their Gaussian state; W = sup|w_m| from the run). So
    ``E|x(t)|^2 <= beta/alpha + (E|x(0)|^2 - beta/alpha) e^(-alpha t)``; eps1, eps2 minimise
    beta/alpha. Certifies the *mean* over wind realisations, for |w_m| <= W and between
    payload switches (a switch makes d = F_w/(m_Q + m_L) jump, an impulse in d_dot that this
    derivation does not cover; (c) does).
(b) :func:`smoothed_rate_bound` -- a named modelling choice: the wind passed through an extra
    roll-off ``1/(tau s + 1)`` (default ``tau = r/V``, span over airspeed: gusts shorter than the
    vehicle average out over it). Every filter then has relative degree >= 2 and ``g_s' =
    (g - g_s)/tau`` is a Gaussian process, but ``d_dot = 2 k |g_s| g_s'`` (signed drag) is a
    product of Gaussians (heavy-tailed, kurtosis ~9), unbounded: no deterministic E exists. E_i
    is taken as a stated quantile (0.99) of ``sup_{t <= T} |d_dot_i|`` over a horizon T (40 s),
    from seeded realisations of the linear filters alone (no closed-loop simulation): a property
    of the model, independent of dt, exceeded over the horizon with probability ~1 %. Bounds
    built on it are probabilistic with that exceedance probability.
(c) :func:`peak_to_peak_bound` -- no d_dot at all. With d_hat' = k (d - w_m - d_hat) the
    observer error is ``d_tilde = s/(s + k) d + ...``; the impulse response of s/(s + k) has L1
    norm 2, so ``|d_tilde| <= 2 sup|d|``, and in general each output j of the axis (inputs d and
    w_m, state (e1, e2, d_hat), ``d_tilde = d - d_hat``) obeys
    ``|y_j(t)| <= |C_j e^(A t) x(0)| + sum_k ||h_jk||_1 sup|u_k|`` (L1 norm of the impulse
    response, feedthrough included): exact peak-to-peak gains, certified for
    ``|d_i| <= D_i`` (D from the run) and ``|w_m| <= W``.
"""

from __future__ import annotations

import math
from dataclasses import replace as _replace

import numpy as np
from scipy import linalg

from analysis.certificates.errors import assumption4, axis_states, true_regressor
from analysis.certificates.premises import certificate_verdict, run_premises
from analysis.certificates.theorem1 import (
    K_series,
    accel_condition,
    bound_constants,
    conditions,
    corrected_conditions,
    corrected_constants,
    empirical_check,
    error_series,
)
from quadload.params import PlantParams, WindParams
from quadload.scenarios import run_scenario
from quadload.simulate import STATUS
from quadload.wind import _combined_state_space, van_loan

__all__ = ["wind_rate_moments", "mean_square_bound", "smoothed_rate_bound", "rate_sup_samples",
           "peak_to_peak_axis", "peak_to_peak_bound", "level_system", "dt_free_summary",
           "dt_free_with_premises", "smoothed_wind_run"]

XI = ("x", "y", "z")
ETA = ("phi", "theta", "psi")


def _wind_model(wind: WindParams, tau: float | None = None):
    """(A, B_n, C) of the Dryden filters with inertial outputs [V_x, V_y, V_z, p, q, r];
    with ``tau`` an extra first-order roll-off on every output (states appended)."""

    if tau is not None and wind.rolloff_tau > 0:  # the roll-off is added here, not twice
        wind = _replace(wind, rolloff_tau=0.0)
    A, B, C = _combined_state_space(wind)
    Bn = math.sqrt(2 * math.pi) * B
    c, s = math.cos(wind.direction), math.sin(wind.direction)
    R = np.eye(6)
    R[:2, :2] = [[c, -s], [s, c]]
    C = R @ C
    if tau is None:
        return A, Bn, C
    n = A.shape[0]
    # g_s' = (C x - g_s)/tau: augmented state (x, g_s), outputs g_s
    Aa = np.zeros((n + 6, n + 6))
    Aa[:n, :n] = A
    Aa[n:, :n] = C / tau
    Aa[n:, n:] = -np.eye(6) / tau
    Ba = np.vstack([Bn, np.zeros((6, Bn.shape[1]))])
    Ca = np.hstack([np.zeros((6, n)), np.eye(6)])
    return Aa, Ba, Ca


def _drag_coeffs(wind: WindParams, plant: PlantParams, m: float):
    """Per output [V_x, V_y, V_z, p, q, r] the factor k of d = k g|g| (Eq. 9 over m or I)."""
    return np.concatenate([np.asarray(wind.drag_xi) / m,
                           np.asarray(wind.drag_eta) / np.asarray(plant.inertia)])


def wind_rate_moments(wind: WindParams, plant: PlantParams, m: float, n: int = 200000,
                      seed: int = 0, tau: float | None = None) -> dict:
    """Stationary moments of the disturbance's Ito drift and diffusion per axis (module
    docstring (a)): ``E mu^2`` and ``E |sigma|^2`` for d_i = k_i g_i|g_i| (signed drag), g the
    inertial gust plus the mean wind, sampled from the filters' stationary Gaussian state with
    a seeded generator; with ``tau`` also ``std_rate`` of d_dot of the smoothed wind.

    Parameters
    ----------
    wind : WindParams
    plant : PlantParams
    m : float
        Total mass [kg].
    n : int
        Samples.
    seed : int
        Seed.
    tau : float, optional
        Roll-off time constant [s].

    Returns
    -------
    dict
        Per axis the moments.
    """
    A, Bn, C = _wind_model(wind, tau)
    S = linalg.solve_continuous_lyapunov(A, -Bn @ Bn.T)
    S = 0.5 * (S + S.T)
    lam, vec = np.linalg.eigh(S)
    L = vec * np.sqrt(np.clip(lam, 0, None))
    X = np.random.default_rng(seed).normal(size=(n, A.shape[0])) @ L.T
    mean = np.zeros(6)
    mean[0] = math.cos(wind.direction) * wind.mean_wind
    mean[1] = math.sin(wind.direction) * wind.mean_wind
    g = X @ C.T + mean
    gd = X @ (C @ A).T  # drift of g
    cb2 = np.sum((C @ Bn) ** 2, axis=1)  # |C_g B_n|^2 per output
    k = _drag_coeffs(wind, plant, m)
    f1 = 2 * k * np.abs(g)
    f2 = 2 * k * np.sign(g)
    mu = f1 * gd + 0.5 * f2 * cb2
    out = {"E_mu2": np.mean(mu**2, axis=0), "E_sigma2": np.mean(f1**2, axis=0) * cb2,
           "cb2": cb2, "outputs": ["V_x", "V_y", "V_z", "p", "q", "r"]}
    if tau is not None:
        out["std_rate"] = np.sqrt(np.mean((f1 * gd) ** 2, axis=0))
    return out


def _axis_A(c, k, ko):
    return np.array([[-c, 1.0, 0.0], [-1.0, -k, -1.0], [0.0, 0.0, -ko]])


def mean_square_axis(c, k, ko, E_mu2, E_sigma2, W=0.0, n_grid: int = 60) -> dict:
    """Ultimate bound beta/alpha on E|x|^2 for one axis (module docstring (a)), the Young
    weights eps1, eps2 chosen on a log grid to minimise it; also alpha for the transient."""
    A = _axis_A(c, k, ko)
    b_m = np.array([0.0, 1.0, ko])
    e3 = np.array([0.0, 0.0, 1.0])
    S0 = A + A.T
    best = (math.inf, None, None, None)
    e1s = np.geomspace(1e-3, 1e3, n_grid) if E_mu2 > 0 else [0.0]
    e2s = np.geomspace(1e-4, 1e2, n_grid) if W > 0 else [0.0]
    for e1 in e1s:
        for e2 in e2s:
            M = S0 + e1 * np.outer(e3, e3) + e2 * np.outer(b_m, b_m)
            alpha = -float(np.linalg.eigvalsh(M).max())
            if alpha <= 0:
                continue
            beta = (E_mu2 / e1 if e1 > 0 else 0.0) + (W**2 / e2 if e2 > 0 else 0.0) + E_sigma2
            if beta / alpha < best[0]:
                best = (beta / alpha, alpha, e1, e2)
    return {"bound": best[0], "alpha": best[1], "eps1": best[2], "eps2": best[3]}


def mean_square_bound(gains, wind: WindParams, plant: PlantParams, m: float,
                      W=(0.0, 0.0, 0.0), seed: int = 0) -> dict:
    """Per axis the ultimate mean-square bound on |x|^2 (module docstring (a)), SI units.

    Parameters
    ----------
    gains : Gains
    wind : WindParams
    plant : PlantParams
    m : float
        Total mass [kg].
    W : array (3,)
        Mass-input bounds per translational axis.
    seed : int
        Seed of the moments' samples.

    Returns
    -------
    dict
        Per axis the bound and its parts.
    """
    mom = wind_rate_moments(wind, plant, m, seed=seed)
    out = {}
    for i, ax in enumerate(XI):
        out[ax] = mean_square_axis(gains.c1[i], gains.k1[i], gains.k3[i], mom["E_mu2"][i],
                                   mom["E_sigma2"][i], W[i])
    for i, ax in enumerate(ETA):
        out[ax] = mean_square_axis(gains.c2[i], gains.k2[i], gains.k4[i], mom["E_mu2"][3 + i],
                                   mom["E_sigma2"][3 + i], 0.0)
    return out


def _exact_discretisation(A, Bn, h):
    """(Ad, Ld) of ``dx = A x dt + B_n dW`` over a step h (Van Loan): x_{k+1} = Ad x_k +
    Ld n_k, n_k standard normal."""
    Ad, Qd = van_loan(A, Bn @ Bn.T, h)
    lam, vec = np.linalg.eigh(0.5 * (Qd + Qd.T))
    return Ad, vec * np.sqrt(np.clip(lam, 0, None))


def rate_sup_samples(wind: WindParams, plant: PlantParams, m: float, tau: float,
                     horizon: float = 40.0, n_rep: int = 200, h: float | None = None,
                     seed: int = 0) -> np.ndarray:
    """``sup_{t <= horizon} |d_dot_i(t)|`` (n_rep, 6) of the smoothed-wind model, one row per
    seeded realisation: the linear filters plus roll-off (:func:`_wind_model`) simulated by
    exact discretisation at step ``h`` (default tau/40; the sampled sup is within ~3 % of
    the continuous one there) from their stationary state, and
    ``d_dot = 2 k |g_s| g_s'`` with ``g_s' = (C_g x_w - g_s)/tau`` read from the state (no
    differencing, so no dt in it). No closed-loop simulation is involved.

    Parameters
    ----------
    wind : WindParams
    plant : PlantParams
    m : float
        Total mass [kg].
    tau : float
        Roll-off time constant [s].
    horizon : float
        Horizon of each realisation [s].
    n_rep : int
        Realisations.
    h : float, optional
        Step [s].
    seed : int
        Base seed.

    Returns
    -------
    ndarray (n_rep, 6)
    """
    A, Bn, C = _wind_model(wind, tau)
    h = tau / 40.0 if h is None else float(h)
    Ad, Ld = _exact_discretisation(A, Bn, h)
    S = linalg.solve_continuous_lyapunov(A, -Bn @ Bn.T)
    lam, vec = np.linalg.eigh(0.5 * (S + S.T))
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n_rep, A.shape[0])) @ (vec * np.sqrt(np.clip(lam, 0, None))).T
    mean = np.zeros(6)
    mean[0] = math.cos(wind.direction) * wind.mean_wind
    mean[1] = math.sin(wind.direction) * wind.mean_wind
    k = _drag_coeffs(wind, plant, m)
    CA = C @ A  # g_s' = C A x (the roll-off rows of A)
    sup = np.zeros((n_rep, 6))
    for _ in range(int(math.ceil(horizon / h)) + 1):
        rate = 2 * k * np.abs(x @ C.T + mean) * (x @ CA.T)
        np.maximum(sup, np.abs(rate), out=sup)
        x = x @ Ad.T + rng.normal(size=x.shape) @ Ld.T
    return sup


def smoothed_rate_bound(wind: WindParams, plant: PlantParams, m: float,
                        tau: float | None = None, z: float | None = None, seed: int = 0,
                        horizon: float = 40.0, quantile: float = 0.99,
                        n_rep: int = 200) -> dict:
    """E_xi, E_eta of the smoothed wind (module docstring (b)): per axis the ``quantile`` of
    ``sup_{t <= horizon} |d_dot_i|`` over ``n_rep`` seeded realisations of the model
    (:func:`rate_sup_samples`), combined as norms over the axes; ``tau`` defaults to
    ``wind.rolloff_tau`` when that is > 0, else span/airspeed. ``z`` (deprecated, ignored)
    was the number of standard deviations of the former, wrong Gaussian reading; ``z`` in the
    output is E/std(d_dot) per axis, for reference.

    Returns
    -------
    dict
        ``E_xi``, ``E_eta``, per-axis ``E_xi_axes``, ``E_eta_axes``, ``exceedance_probability``
        (= 1 - quantile, that sup|d_dot_i| over the horizon exceeds E_i), ``std_rate``,
        ``note``.

    Parameters
    ----------
    wind : WindParams
    plant : PlantParams
    m : float
        Total mass [kg].
    tau : float, optional
        Roll-off time constant [s].
    z : float, optional
        Ignored (deprecated).
    seed : int
        Base seed.
    horizon : float
        Horizon [s].
    quantile : float
        Quantile of the sup over realisations.
    n_rep : int
        Realisations.
    """
    if tau is None:
        tau = wind.rolloff_tau if wind.rolloff_tau > 0 else wind.span / wind.airspeed_used
    tau = float(tau)
    if not tau > 0:
        raise ValueError(f"tau={tau!r} is out of range; valid range: (0, inf)")
    if not 0 < quantile < 1:
        raise ValueError(f"quantile={quantile!r} is out of range; valid range: (0, 1)")
    sup = rate_sup_samples(wind, plant, m, tau, horizon, n_rep, seed=seed)
    ax = np.quantile(sup, quantile, axis=0)
    std = wind_rate_moments(wind, plant, m, seed=seed, tau=tau)["std_rate"]
    zs = np.divide(ax, std, out=np.zeros(6), where=std > 0)
    return {"tau_s": tau, "z": float(np.max(zs)), "z_axes": zs.tolist(), "quantile": quantile,
            "horizon_s": horizon, "n_realisations": n_rep,
            "exceedance_probability": 1.0 - quantile, "std_rate": std.tolist(),
            "E_xi_axes": ax[:3], "E_eta_axes": ax[3:],
            "E_xi": float(np.linalg.norm(ax[:3])), "E_eta": float(np.linalg.norm(ax[3:])),
            "note": f"E_i is the {quantile:g} quantile of sup|d_dot_i| over {horizon:g} s of "
                    f"the smoothed-wind model ({n_rep} seeded realisations): a probabilistic "
                    f"bound, exceeded over the horizon with probability ~{1 - quantile:.2g} "
                    "per axis; a property of the model, independent of dt; not a "
                    "deterministic bound (d_dot is a product of Gaussians, heavy-tailed)"}


def level_system(c, k, ko, mass_input: bool = True):
    """Axis error model with the disturbance level as input (module docstring (c)): state
    (e1, e2, d_hat), inputs (d, w_m), outputs (e1, e2, d_tilde); returns (A, B, C, D).

    Parameters
    ----------
    c, k : float
        Backstepping gains of the axis.
    ko : float
        Observer gain.
    mass_input : bool
        Include the mass input.

    Returns
    -------
    A, B, C, D : ndarray
    """
    A = np.array([[-c, 1.0, 0.0], [-1.0, -k, 1.0], [0.0, 0.0, -ko]])
    B = np.array([[0.0, 0.0], [-1.0, 1.0], [ko, -ko]])
    C = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])
    D = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    if not mass_input:
        B, D = B[:, :1], D[:, :1]
    return A, B, C, D


def peak_to_peak_axis(c, k, ko, D_max, W=0.0, x0=None, t_max=None, n=8001) -> dict:
    """Per output of one axis the peak bound ``sup_t |C_j e^(At) x0| + sum_k ||h_jk||_1 u_k``
    and the bound on |x|^2 (sum of their squares). ``x0`` is the initial (e1, e2, d_hat).

    Parameters
    ----------
    c, k : float
        Backstepping gains of the axis.
    ko : float
        Observer gain.
    D_max : float
        Peak of the disturbance level.
    W : float
        Peak of the mass input.
    x0 : array (3,), optional
        Initial (e1, e2, d_hat).
    t_max : float, optional
        Quadrature horizon [s].
    n : int
        Quadrature points.

    Returns
    -------
    dict
        ``per_output`` peaks and ``bound`` on |x|^2.
    """
    A, B, C, D = level_system(c, k, ko, mass_input=True)
    u = np.array([D_max, W])
    decay = -np.linalg.eigvals(A).real.max()
    t_max = 40.0 / decay if t_max is None else t_max
    t = np.linspace(0, t_max, n)
    h = t[1] - t[0]
    Phi = linalg.expm(A * h)
    X = np.empty((n, 3, 2))
    X[0] = B
    for j in range(1, n):
        X[j] = Phi @ X[j - 1]
    resp = np.abs(np.einsum("ik,tkj->tij", C, X))
    w = np.full(n, h)
    w[0] = w[-1] = h / 2
    l1 = np.tensordot(w, resp, axes=(0, 0)) + np.abs(D)  # (3 outputs, 2 inputs)
    forced = l1 @ u
    free = np.zeros(3)
    if x0 is not None:
        xs = np.empty((n, 3))
        xs[0] = x0
        for j in range(1, n):
            xs[j] = Phi @ xs[j - 1]
        free = np.abs(xs @ C.T).max(axis=0)
    peaks = forced + free
    return {"peaks": peaks.tolist(), "bound": float(np.sum(peaks**2)),
            "l1": l1.tolist(), "d_tilde_gain": float(l1[2, 0])}


def peak_to_peak_bound(run, i: int, ctrl, plant) -> dict:
    """Peak-to-peak bound per axis for run i with D = sup|d_i|, W = sup|w_m| of the run and the
    run's initial state, against the simulated peak of |x|^2.

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    i : int
        Run index.
    ctrl : Controller
        The run's controller.
    plant : PlantParams
        The true plant.

    Returns
    -------
    dict
        Per axis the bound and the simulated peak, the premises and the verdict.
    """

    st = axis_states(run.result, i, plant, ctrl)
    r = run.result
    rows = r.valid_rows(i)
    m = plant.m_q + r.series("m_l")[i, :rows, 0]
    fw = r.series("wind_force")[i, :rows]
    d_all = np.column_stack([fw[:, :3] / m[:, None], fw[:, 5:8] / np.asarray(plant.inertia)])
    dhat = np.column_stack([r.series("d_hat_xi")[i, :rows], r.series("d_hat_eta")[i, :rows]])
    g = ctrl.gains
    out = {}
    for j, ax in enumerate(XI + ETA):
        a = st["axes"][ax]
        if j < 3:
            c, k, ko = g.c1[j], g.k1[j], g.k3[j]
            W = float(np.nanmax(np.abs(a["w_m"])))
        else:
            c, k, ko = g.c2[j - 3], g.k2[j - 3], g.k4[j - 3]
            W = 0.0
        D = float(np.nanmax(np.abs(d_all[:, j])))
        x0 = np.array([a["x"][0, 0], a["x"][0, 1], dhat[0, j]])
        b = peak_to_peak_axis(c, k, ko, D, W, x0=x0)
        peak = float(np.nanmax(np.sum(a["x"] ** 2, axis=1)))
        out[ax] = {"bound": b["bound"], "simulated_peak": peak,
                   "holds": bool(peak <= b["bound"] * (1 + 1e-9) + 1e-20),
                   "inputs": {"d_max": D, "w_m_max": W}, "d_tilde_peak_bound": b["peaks"][2],
                   "d_tilde_simulated_peak": float(np.nanmax(np.abs(a["x"][:, 2])))}
    return {"holds": all(v["holds"] for v in out.values()), "axes": out,
            "certified_for": "after-the-fact, for inputs within the stated bounds: |d_i| <= "
                             "sup|d_i| and |w_m| <= sup|w_m| of this run; dt-free"}


def dt_free_summary(run, i: int, ctrl, plant, gains=None) -> dict:
    """The three dt-free bounds of module docstring (a)-(c) for run i, each beside the
    simulated value it bounds (one run: the mean-square bound is compared with the run's time
    average of |x|^2 after 5/alpha, an estimate of the stationary mean from one seed).

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    i : int
        Run index.
    ctrl : Controller
        The run's controller.
    plant : PlantParams
        The true plant.
    gains : Gains, optional
        The gains (default the controller's).

    Returns
    -------
    dict
        The three bounds with their premises and verdicts, each beside its simulated value.
    """

    sc = run.scenario
    r = run.result
    if int(r.status[i]) != 1:
        return {"status": f"diverged at t = {r.t_end[i]:.4g} s", "mean_square": None,
                "smoothed_wind": None, "peak_to_peak": None}
    p2p = peak_to_peak_bound(run, i, ctrl, plant)
    out = {"status": "finished", "peak_to_peak": p2p}
    if sc.wind is None or sc.wind.w20 == 0:
        out["mean_square"] = out["smoothed_wind"] = None
        out["note"] = "no turbulence: (a) and (b) do not apply"
        return out
    st = axis_states(r, i, plant, ctrl)
    W = [float(np.nanmax(np.abs(st["axes"][ax]["w_m"]))) for ax in XI]
    m_min = plant.m_q + min(sc.mass_schedule.masses)
    ms = mean_square_bound(ctrl.gains, sc.wind, plant, m_min, W=W)
    t = st["t"]
    msd = {}
    for ax, v in ms.items():
        x2 = np.sum(st["axes"][ax]["x"] ** 2, axis=1)
        sel = t >= t[0] + (5.0 / v["alpha"] if v["alpha"] else 0.0)
        sim = float(np.mean(x2[sel])) if sel.any() else None
        msd[ax] = {"bound": float(v["bound"]), "simulated_time_mean": sim,
                   "holds": None if sim is None else bool(sim <= v["bound"]),
                   "alpha": v["alpha"]}
    out["mean_square"] = {"axes": msd, "certifies": "E|x|^2 over wind realisations "
                          "(stationary), for |w_m| <= sup|w_m| of the run", "n_seeds": 1}
    sm = smoothed_rate_bound(sc.wind, plant, m_min, horizon=float(r.meta["t_final"]))
    g = gains or ctrl.gains

    phi = true_regressor(r, i, ctrl)
    p2 = np.sum(phi**2, axis=1)
    masses = sc.mass_schedule.masses
    cc = corrected_constants(g, float(np.nanmin(p2)), float(np.nanmax(p2)), m_min,
                             plant.m_q + max(masses), max(masses), sm["E_xi"], sm["E_eta"])
    sim = smoothed_wind_run(run, i, ctrl, plant, sm, g)
    out["smoothed_wind"] = {"tau_s": sm["tau_s"], "z": sm["z"], "quantile": sm["quantile"],
                            "horizon_s": sm["horizon_s"],
                            "exceedance_probability": sm["exceedance_probability"],
                            "E_xi": sm["E_xi"],
                            "E_eta": sm["E_eta"], "corrected_bound": cc["bound"],
                            "corrected_a": cc["a"], **sim,
                            "note": sm["note"] + "; compared with the same scenario (same seed, "
                            "same horizon) run with the smoothed wind ([wind] rolloff_tau = "
                            f"{sm['tau_s']:.4g} s), 1 seed"}
    return out


def smoothed_wind_run(run, i: int, ctrl, plant, sm: dict, gains=None) -> dict:
    """Theorem 1's bound 2b/a with the smoothed-wind E of ``sm``
    (:func:`smoothed_rate_bound`) against e(t) of the same scenario, seed and horizon run
    through the simulator with the smoothed wind (``wind.replace(rolloff_tau=tau)``).

    The printed reading uses K of the smoothed run
    (:func:`analysis.certificates.theorem1.K_series`); the corrected reading its regressor, and is
    compared only where its conditions hold. Each
    reading gives ``bound``, ``empirical`` (:func:`analysis.certificates.theorem1.empirical_check`:
    t', max e after t'), ``simulated_peak`` (max e over the whole run, transient included) and
    ``holds`` (e <= bound from t' to the end; None where the conditions fail). A diverged
    smoothed run gives null numbers and its status.

    Returns
    -------
    dict
        ``smoothed_run`` (status, seed, t_final_s, t_end_s), ``printed``, ``corrected``.

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    i : int
        Run index.
    ctrl : Controller
        The run's controller.
    plant : PlantParams
        The true plant.
    sm : dict
        A result of :func:`smoothed_rate_bound`.
    gains : Gains, optional
        The gains (default the controller's).

    Example
    -------
    >>> sm = smoothed_rate_bound(run.scenario.wind, plant, m_min)        # doctest: +SKIP
    >>> smoothed_wind_run(run, 0, ctrl, plant, sm)["printed"]["holds"]    # doctest: +SKIP
    """


    sc = run.scenario
    r = run.result
    g = gains or ctrl.gains
    name = run.names[i // len(run.seeds)]
    seed = run.seeds[i % len(run.seeds)]
    tf = float(r.meta["t_final"])
    sc2 = sc.with_overrides(wind=sc.wind.replace(rolloff_tau=sm["tau_s"]),
                            controllers={name: ctrl})
    rs = run_scenario(sc2, seeds=[seed], t_final=tf).result
    status = STATUS[int(rs.status[0])]
    info = {"status": status, "seed": seed, "t_final_s": tf, "t_end_s": float(rs.t_end[0]),
            "rolloff_tau_s": sm["tau_s"]}
    if status != "finished":
        null = {"bound": None, "simulated_peak": None, "holds": None,
                "empirical": empirical_check([], [], math.nan, status, float(rs.t_end[0]))}
        return {"smoothed_run": info, "printed": dict(null), "corrected": dict(null)}
    masses = sc.mass_schedule.masses
    m_min, m_max = plant.m_q + min(masses), plant.m_q + max(masses)
    es = error_series(rs, 0, plant, g)
    ok = np.isfinite(es["e"])
    t, e = es["t"][ok], es["e"][ok]
    Ks = K_series(rs, 0, plant)
    Ks = Ks[np.isfinite(Ks)]
    pc = bound_constants(g, plant, float(Ks.min()), float(Ks.max()), sm["E_xi"], sm["E_eta"],
                         m_l=max(masses), m_l_M=min(masses))
    p2 = np.sum(true_regressor(rs, 0, ctrl) ** 2, axis=1)
    p2 = p2[np.isfinite(p2)]
    cc = corrected_constants(g, float(p2.min()), float(p2.max()), m_min, m_max, max(masses),
                             sm["E_xi"], sm["E_eta"])
    out = {"smoothed_run": info}
    peak = float(e.max())
    for key, bound, conds in (
            ("printed", pc["bound"], conditions(g, plant, m_l_max=min(masses))),
            ("corrected", cc["bound"], corrected_conditions(g, m_min, ctrl.ubar_form))):
        sat = all(c["holds"] for c in conds)
        emp = empirical_check(t, e, bound, status, float(rs.t_end[0]))
        out[key] = {"bound": float(bound) if math.isfinite(bound) else None, "a": None,
                    "conditions_hold": sat,
                    "simulated_peak": peak, "empirical": emp,
                    "max_e_after_t_prime": emp["max_e_after_t_prime"],
                    "holds": (emp["t_prime"] is not None) if sat else None,
                    "holds_everywhere": bool(peak <= bound) if sat else None}
    out["printed"]["a"] = pc["a"]
    out["corrected"]["a"] = cc["a"]
    return out


def dt_free_with_premises(run, idx, ctrl, plant, sc) -> dict:
    """:func:`analysis.certificates.dtfree.dt_free_summary` with the premises it rests on,
    checked on the
    run: those of the L1 / LMI bounds (thrust model, no actuator limit, the acceleration
    mismatch carried as an input) without Assumption 4, which these bounds replace by the
    wind model's own statistics.

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    idx : int
        Run index.
    ctrl : Controller
        The run's controller.
    plant : PlantParams
        The true plant.
    sc : Scenario
        The scenario (its wind model).

    Returns
    -------
    dict
        :func:`dt_free_summary` with ``premises``, ``certified`` and ``verdict``.
    """

    out = dt_free_summary(run, idx, ctrl, plant)
    accel = accel_condition(run.result, idx, plant, ctrl)
    prem = [p for p in run_premises(run, idx, plant, assumption4(sc.wind), accel,
                                    accel_required=False)
            if not p["name"].startswith("Assumption 4")]
    v = certificate_verdict(prem)
    out.update(premises=prem, certified=v["certified"], verdict=v["text"])
    return out
