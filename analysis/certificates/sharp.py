"""The sharp threshold of the corrected Theorem 1 over weighted Lyapunov functions (cvxpy SDPs).

The family of V
---------------
Per translational axis i the corrected error model (:mod:`analysis.certificates.theorem1`) has the
states ``e1_i, e2_i, d_i`` (d = d_tilde_xi), and one mass error m_tilde is shared by the three
axes.
V is a sum of weighted blocks (the paper's V has every weight 1):

``V = sum_i (p1_i e1_i^2 + p2_i e2_i^2 + p3_i d_i^2)/2 + p4 m_tilde^2/(2 gamma1 m)
+ sum_i (q1_i e_eta1_i^2 + q2_i e_eta2_i^2 + q3_i d_eta_i^2)/2``.

With ``w = m_tilde |phi|/m`` and u = phi/|phi| (m = m_Q + m_L, phi = W + l a) its derivative
between payload switches is ``V' = z'Q z + 2 z'B v`` with, for axis i (order e1, e2, d, w),

``Q_i = [[-p1 c1, (p1 - p2)/2, 0, 0], [., -p2 k1, -p2/2, (p2 - p4) u_i/2],
[0, ., -p3 k3, p3 k3 u_i/2], [0, ., ., -p4 gamma m]]``  (gamma = gamma2/gamma1),

and the inputs ``v = (d_dot_i, v_m = m_L |phi|/m)`` entering through ``B[d, d_dot] = p3/2``
and ``B[w, v_m] = p4 gamma m/2`` (``m_tilde m_hat = m_tilde m_L - m_tilde^2``). The attitude
blocks are the same without w. Eliminating every state but w, the condition on w is linear in
``u_i^2`` with ``sum u_i^2 = 1``: the worst direction of phi is an axis, so one 4 x 4 (6 x 6
with the inputs) LMI per axis is exact for every direction.

The sharp threshold
-------------------
The homogeneous part is negative definite for some weights iff gamma > gamma_min, with
``gamma_min = min gamma s.t. Q_i(p, gamma) <= 0 (i = 1, 2, 3), p >= 0, p4 = 1`` at the lightest
total mass m_min (Q_ww = -p4 gamma m is least negative there): one SDP, linear in (p, gamma)
once p4 = 1 fixes the scale. The closed strict set's infimum equals the non-strict minimum
(the strict set is the interior of a convex set with non-empty interior). Above gamma_min the
input terms are absorbed (S-procedure), so a > 0 and b < inf; below it no V of the family has
V' negative on the error states, so none gives a bound. The SDP's value equals
``1/(8 min_i k1_i m_min)`` (c1 and k3 do not enter), which the tests check by a second method
(Nelder-Mead on the Schur complement over the weights) and a grid search over the weights.

The bound
---------
For gamma > gamma_min the S-procedure LMI ``[[Q + a D, B], [B', -Lambda]] <= 0`` at the four
vertices of (m, 1/|phi|^2) (the matrix is affine in each; D = diag(1, 1, 1, m/(gamma1 |phi|^2))
is the weight of e) gives ``V' <= -a e + b`` with ``b = lambda_d E_xi^2 + lambda_eta E_eta^2
+ lambda_m v_max^2``. With the weights in [sigma, kappa sigma], ``e >= 2V/p_max`` and
``e <= 2V/p_min`` give ``limsup e <= (p_max/p_min) b/a``, and ``e(t) <= 2 (p_max/p_min) b/a``
after a finite t' (the paper's statement has p_max = p_min = 1). a = 1 fixes the scale; b is
minimised for each kappa of a grid and the least bound kept. Each solution is substituted back
and the LMI blocks' eigenvalues checked by numpy (largest <= 1e-7 of the block's norm: the
solver's round-off), else that kappa gives no bound.
"""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np

from quadload.params import Gains

__all__ = ["gamma_min", "weights_at", "required_gamma", "sharp_constants", "paper_v_threshold",
           "METHOD"]

#: How ``gamma_min`` is computed (reported as ``corrected.method``).
METHOD = ("SDP (cvxpy, CLARABEL): least gamma with a V = weighted sum of the blocks e1, e2, "
          "d_tilde (per axis) and m_tilde whose derivative's quadratic form is negative "
          "semidefinite, one LMI per axis at the lightest total mass")

_KAPPAS = (1.0, 3.0, 10.0, 100.0, 1e3)


def _q_axis(p1, p2, p3, p4, gam_m, c1, k1, k3):
    """Quadratic form of V' for one translational axis (order e1, e2, d, w); ``gam_m`` is
    p4 gamma m (an expression or a number)."""
    return [[-p1 * c1, (p1 - p2) / 2, 0, 0],
            [(p1 - p2) / 2, -p2 * k1, -p2 / 2, (p2 - p4) / 2],
            [0, -p2 / 2, -p3 * k3, p3 * k3 / 2],
            [0, (p2 - p4) / 2, p3 * k3 / 2, -gam_m]]


def _solve(prob):
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:  # pragma: no cover - fallback
        prob.solve(solver=cp.SCS, eps=1e-9)
    return prob.status


def gamma_min(gains: Gains, m_min: float) -> dict:
    """The least gamma = gamma2/gamma1 for which some V of the family (module docstring) has
    a negative definite derivative on the error states: the sharp corrected threshold.

    Parameters
    ----------
    gains : Gains
        c1, k1, k3 enter (per axis).
    m_min : float
        Smallest total mass m_Q + m_L of the schedule [kg].

    Returns
    -------
    dict
        ``gamma_min``, ``weights`` (p1, p2, p3 per axis, p4 = 1, at the optimum), ``status``,
        ``method``. ``gamma_min`` is inf when a gain c1, k1 or k3 is not positive (no V of the
        family then makes the e1, e2, d block negative).
    """
    c1, k1, k3 = (np.asarray(getattr(gains, n), float) for n in ("c1", "k1", "k3"))
    if min(c1.min(), k1.min(), k3.min()) <= 0:
        return {"gamma_min": math.inf, "weights": None, "status": "gain not positive",
                "method": METHOD}
    p = cp.Variable((3, 3), nonneg=True)
    g = cp.Variable()
    cons = []
    for i in range(3):
        Q = cp.bmat(_q_axis(p[i, 0], p[i, 1], p[i, 2], 1.0, g * m_min, c1[i], k1[i], k3[i]))
        cons.append((Q + Q.T) / 2 << 0)
    prob = cp.Problem(cp.Minimize(g), cons)
    status = _solve(prob)
    if status not in ("optimal", "optimal_inaccurate"):
        return {"gamma_min": math.nan, "weights": None, "status": status, "method": METHOD}
    return {"gamma_min": float(g.value), "weights": np.asarray(p.value).tolist(),
            "status": status, "method": METHOD}


def q_matrices(gains: Gains, m: float, gamma: float, weights) -> list:
    """The three 4 x 4 matrices Q_i of the module docstring (numbers) for the weights
    ``weights[i] = (p1, p2, p3)`` and p4 = 1."""
    c1, k1, k3 = (np.asarray(getattr(gains, n), float) for n in ("c1", "k1", "k3"))
    return [np.array(_q_axis(*weights[i], 1.0, gamma * m, c1[i], k1[i], k3[i]), float)
            for i in range(3)]


def weights_at(gains: Gains, m_min: float, gamma: float) -> dict:
    """Weights that make V' most negative at ``gamma``: max t s.t. Q_i(p, gamma) <= -t I
    (p4 = 1, p1..p3 in [0, 1e6]). t > 0 constructs a certificate (check it with
    :func:`q_matrices` and ``numpy.linalg.eigvalsh``); t <= 0 means none exists at ``gamma``.

    Returns
    -------
    dict
        ``t``, ``weights`` (3 x 3), ``max_eig`` (numpy's largest eigenvalue of the Q_i built
        from the weights), ``status``.

    Parameters
    ----------
    gains : Gains
    m_min : float
        Lightest total mass [kg].
    gamma : float
    """
    c1, k1, k3 = (np.asarray(getattr(gains, n), float) for n in ("c1", "k1", "k3"))
    p = cp.Variable((3, 3), nonneg=True)
    t = cp.Variable()
    cons = [p <= 1e6]
    for i in range(3):
        Q = cp.bmat(_q_axis(p[i, 0], p[i, 1], p[i, 2], 1.0, gamma * m_min, c1[i], k1[i],
                            k3[i]))
        cons.append((Q + Q.T) / 2 + t * np.eye(4) << 0)
    prob = cp.Problem(cp.Maximize(t), cons)
    status = _solve(prob)
    w = np.asarray(p.value)
    eig = max(float(np.linalg.eigvalsh(Q).max()) for Q in q_matrices(gains, m_min, gamma, w))
    return {"t": float(t.value), "weights": w.tolist(), "max_eig": eig, "status": status}


def required_gamma(gains: Gains, m_min: float, weights) -> float:
    """The least gamma for which fixed weights (p1, p2, p3 per axis, p4 = 1) make every Q_i
    negative definite, by the Schur complement on w: ``max_i g_i'(-A_i)^-1 g_i / m_min`` (inf
    when an A_i, the e1, e2, d block, is not negative definite). Used to check the SDP.

    Parameters
    ----------
    gains : Gains
    m_min : float
        Lightest total mass [kg].
    weights : dict
        ``p1``, ``p2``, ``p3`` per axis.

    Returns
    -------
    float
    """
    out = 0.0
    for Q in q_matrices(gains, m_min, 0.0, weights):
        A, g = Q[:3, :3], Q[:3, 3]
        ev = np.linalg.eigvalsh(A)
        if ev.max() >= -1e-13 * max(1.0, abs(ev).max()):  # not (numerically) negative definite
            return math.inf
        out = max(out, float(g @ np.linalg.solve(-A, g)) / m_min)
    return out


def paper_v_threshold(gains: Gains, m_min: float) -> float:
    """The exact threshold with the paper's V (every weight 1): ``max_i k3_i^2 k1_i /
    (4 m_min (k1_i k3_i - 1/4))`` (Schur complement of Q_i at unit weights).

    Parameters
    ----------
    gains : Gains
    m_min : float
        Lightest total mass [kg].

    Returns
    -------
    float
    """
    return required_gamma(gains, m_min, [[1.0, 1.0, 1.0]] * 3)


def _att_block(q, c2, k2, k4, a, lam, with_input, build=cp.bmat):
    M = [[-q[0] * c2 + a, (q[0] - q[1]) / 2, 0],
         [(q[0] - q[1]) / 2, -q[1] * k2 + a, -q[1] / 2],
         [0, -q[1] / 2, -q[2] * k4 + a]]
    if with_input:
        M = [r + [0] for r in M]
        M[2][3] = q[2] / 2
        M.append([0, 0, q[2] / 2, -lam])
    return build(M)


def _xi_block(p, p4, i, gains, gamma, m, s, a, *, lam, use, build=cp.bmat):
    """Block of translational axis ``i``; ``lam = (lam_d, lam_m)`` and ``use = (use_d, use_m)``
    the multipliers and switches of the disturbance-rate and mass inputs."""
    lam_d, lam_m = lam
    use_d, use_m = use
    c1, k1, k3 = gains.c1[i], gains.k1[i], gains.k3[i]
    Q = _q_axis(p[0], p[1], p[2], p4, p4 * gamma * m, c1, k1, k3)
    M = [list(r) for r in Q]
    for j in range(3):
        M[j][j] = M[j][j] + a
    M[3][3] = M[3][3] + a * m * s / gains.gamma1
    n = 4
    if use_d:
        for r in M:
            r.append(0)
        M[2][n] = p[2] / 2
        M.append([0] * n + [-lam_d])
        M[n][2] = p[2] / 2
        n += 1
    if use_m:
        for r in M:
            r.append(0)
        M[3][n] = p4 * gamma * m / 2
        M.append([0] * n + [-lam_m])
        M[n][3] = p4 * gamma * m / 2
    return build(M)


def _bound_problem(gains, gamma, verts, E_xi, E_eta, v_max):
    """The S-procedure SDP of the module docstring with the weight ratio kappa a parameter
    (compiled once, solved for each kappa)."""
    p = cp.Variable((3, 3))
    q = cp.Variable((3, 3))
    p4 = cp.Variable()
    sig = cp.Variable(nonneg=True)
    lam = cp.Variable(3, nonneg=True)  # d_dot_xi, d_dot_eta, v_m
    kappa = cp.Parameter(pos=True)
    use_d, use_e, use_m = E_xi > 0, E_eta > 0, v_max > 0
    allw = cp.hstack([cp.vec(p, order="C"), cp.vec(q, order="C"), cp.reshape(p4, (1,),
                                                                              order="C")])
    cons = [allw >= sig, allw <= kappa * sig]
    for i in range(3):
        for m, s in verts:
            X = _xi_block(p[i], p4, i, gains, gamma, m, s, 1.0, lam=(lam[0], lam[2]),
                          use=(use_d, use_m))
            cons.append((X + X.T) / 2 << 0)
        Y = _att_block(q[i], gains.c2[i], gains.k2[i], gains.k4[i], 1.0, lam[1], use_e)
        cons.append((Y + Y.T) / 2 << 0)
    b = lam[0] * E_xi**2 + lam[1] * E_eta**2 + lam[2] * v_max**2
    prob = cp.Problem(cp.Minimize(b + 1e-9 * cp.sum(lam)), cons)
    return prob, kappa, p, q, p4, lam


#: Largest eigenvalue of an LMI block, relative to its norm, accepted as the solver's round-off
LMI_TOL = 1e-7


def _lmi_residual(gains, gamma, verts, p, q, p4, lam, use):
    """Largest eigenvalue (relative to the block's norm) of the S-procedure LMI blocks with the
    solver's values substituted (numpy): the certificate is re-checked, not taken on trust."""
    num = lambda M: np.array(M, float)  # noqa: E731
    worst = -math.inf
    for i in range(3):
        blocks = [_xi_block(p[i], p4, i, gains, gamma, m, s, 1.0, lam=(lam[0], lam[2]),
                            use=(use[0], use[2]), build=num) for m, s in verts]
        blocks.append(_att_block(q[i], gains.c2[i], gains.k2[i], gains.k4[i], 1.0, lam[1],
                                 use[1], build=num))
        for X in blocks:
            X = (X + X.T) / 2
            worst = max(worst, float(np.linalg.eigvalsh(X).max()) / max(np.linalg.norm(X, 2),
                                                                        1e-300))
    return worst


def _bound_result(p, q, p4, lam, E_xi, E_eta, v_max, kappa, status, check):
    if status not in ("optimal", "optimal_inaccurate"):
        return None
    res = check(np.asarray(p.value), np.asarray(q.value), float(p4.value),
                np.asarray(lam.value))
    if res > LMI_TOL:  # the substituted LMI is not negative semidefinite: no certificate
        return None
    w = np.concatenate([np.ravel(p.value), np.ravel(q.value), [float(p4.value)]])
    sigma = float(w.min())
    if sigma <= 0:
        return None
    bval = float(E_xi**2 * lam.value[0] + E_eta**2 * lam.value[1] + v_max**2 * lam.value[2])
    ratio = float(w.max() / w.min())
    # reported with the smallest weight scaled to 1: a = 1/sigma, b = b/sigma
    return {"a": 1.0 / sigma, "b": bval / sigma, "ratio": ratio,
            "bound": 2 * ratio * bval, "kappa": kappa, "status": status,
            "weights": {"p": (np.asarray(p.value) / sigma).tolist(),
                        "q": (np.asarray(q.value) / sigma).tolist(),
                        "p4": float(p4.value) / sigma},
            "lambda": (np.asarray(lam.value) / sigma).tolist(), "lmi_residual": res}


def sharp_constants(gains: Gains, phi2_min: float, phi2_max: float, m_min: float, m_max: float,
                    m_l_max: float, E_xi: float, E_eta: float, kappas=_KAPPAS) -> dict:
    """a, b and the ultimate bound on e of the corrected reading with the best V of the family
    (module docstring): ``V' <= -a e + b`` from the S-procedure LMI at the four vertices of
    (m, 1/|phi|^2), e <= 2 (p_max/p_min) b/a after a finite t'.

    Parameters
    ----------
    gains : Gains
    phi2_min, phi2_max : float
        Bounds of |W + l a|^2 over the run [m^2/s^4]; phi2_min must be > 0.
    m_min, m_max : float
        Smallest and largest total mass [kg].
    m_l_max : float
        Heaviest payload [kg]: v_max = m_l_max sqrt(phi2_max)/m_min bounds |v_m|.
    E_xi, E_eta : float
        Bounds of |d_xi_dot| [m/s^3], |d_eta_dot| [rad/s^3].
    kappas : sequence of float
        Grid of the largest weight ratio p_max/p_min tried; the least bound is kept.

    Returns
    -------
    dict
        ``a``, ``b`` (smallest weight scaled to 1), ``bound`` (2 (p_max/p_min) b/a; inf when
        gamma <= gamma_min or phi2_min <= 0), ``weight_ratio``, ``kappa``, ``weights``,
        ``gamma_min``, ``method``.
    """
    gam = gains.gamma2 / gains.gamma1
    gm = gamma_min(gains, m_min)["gamma_min"]
    base = {"gamma_min": gm, "gamma": gam, "method": "S-procedure LMI (cvxpy, CLARABEL) at "
            "the vertices of (m, 1/|phi|^2), least bound over p_max/p_min in "
            f"{list(kappas)}"}
    none = {**base, "a": -math.inf if not gam > gm else math.nan, "b": math.nan,
            "bound": math.inf, "weight_ratio": None, "kappa": None, "weights": None}
    if not (gam > gm) or not (phi2_min > 0) or not math.isfinite(phi2_max):
        return none
    v_max = m_l_max * math.sqrt(phi2_max) / m_min
    verts = [(m, 1.0 / p2) for m in (m_min, m_max) for p2 in (phi2_min, phi2_max)]
    prob, kpar, p, q, p4, lam = _bound_problem(gains, gam, verts, E_xi, E_eta, v_max)
    use = (E_xi > 0, E_eta > 0, v_max > 0)

    def check(pv, qv, p4v, lv):
        return _lmi_residual(gains, gam, verts, pv, qv, p4v, lv, use)

    best = None
    for kap in kappas:
        kpar.value = kap
        with warnings.catch_warnings():  # an inaccurate solve is re-checked, not trusted
            warnings.simplefilter("ignore")
            r = _bound_result(p, q, p4, lam, E_xi, E_eta, v_max, kap, _solve(prob), check)
        if r is not None and (best is None or r["bound"] < best["bound"]):
            best = r
    if best is None:
        return none
    return {**base, "a": best["a"], "b": best["b"], "bound": best["bound"],
            "weight_ratio": best["ratio"], "kappa": best["kappa"], "weights": best["weights"],
            "lambda": best["lambda"], "lmi_residual": best["lmi_residual"]}
