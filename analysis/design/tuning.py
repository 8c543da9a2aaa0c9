"""Gain search minimising Theorem 1's bound 2b/a (cvxpy), and tighter peak bounds (per-axis L1
impulse-response bounds; invariant-ellipsoid LMIs, cvxpy SDP, as cross-check) compared on
re-simulated runs: after the fact, for inputs within the bounds taken from each run.

The gain search
---------------
With K and E fixed (taken from a reference run), ``b = beta0 + beta1 gamma`` is affine in
``gamma = gamma2/gamma1`` and ``a`` is the minimum of affine terms, so ``2b/a`` is a
linear-fractional objective over a polyhedron: quasiconvex. It is solved exactly as one LP by the
Charnes-Cooper transform (HiGHS), and cross-checked by cvxpy's DQCP bisection (``qcp=True``) on
the epigraph form ``s <= each term of a`` (the form cvxpy accepts). Limits (defaults, each
overridable from a TOML file):

* ``c1, k1 <= 2``: position loop natural frequency sqrt(c k + 1) <= 2.2 rad/s, below the swing
  frequency (3.46 rad/s open loop) and within a tilt budget (the commanded acceleration
  (1 + c k) e1 stays below g for a 2 m error); the loop analysis shows that stiffer position
  loops push the nearly undamped swing mode into the right half plane;
* ``c2, k2 <= 10``: attitude bandwidth about 10 rad/s (torque budget, motor lag);
* ``k3, k4 <= 40``: observer noise bandwidth (the observers differentiate velocity);
* ``gamma <= 5`` with ``gamma1`` fixed at the paper's 0.3: adaptation chattering (Remark 3);
* time-scale separation ``min(c2, k2 of roll, pitch) >= rho * max(c1, k1 of x, y)`` (rho = 2);
* every gain >= ``floor`` = 0.1 and each condition of Theorem 1 with a margin of 1e-3.

The LMI bound
-------------
Per axis the corrected error dynamics (:mod:`analysis.certificates.peak`, derived in
:mod:`analysis.certificates.theorem1`) are linear: ``x = (e1, e2, d_tilde)``, ``e1' = -c e1 + e2``,
``e2' = -e1 - k e2 - d_tilde + w_m``, ``d_tilde' = -k_o d_tilde + d_dot + k_o w_m`` with
``|d_dot| <= E`` and the mass-coupling input ``w_m = (m_tilde (W + l a) + m_L l (a_t - a))_i/m``
(m = m_Q + m_L; a the controller's predicted, a_t the true payload acceleration),
``|w_m| <= W`` (zero on attitude axes). Earlier versions fed w_m into d_tilde' with gain 1 and
took the printed U_bar as regressor; on a hover run with a wrong initial mass estimate the
simulated error then exceeded that "certified" bound (ERRATA page).
If ``P > 0`` and ``[[A'P + PA + alpha P, PB], [B'P, -alpha diag(mu)]] <= 0`` with
``sum(mu) = 1`` (inputs normalised to |w_j| <= 1), the ellipsoid ``x'Px <= 1`` is invariant and
attracts every trajectory, so ultimately ``|x|^2 <= 1/lambda_min(P)``; maximising
``lambda_min(P)`` over P, mu and a line search on alpha gives the bound. Added over the six axes
(plus the mass-error term of e) it bounds the same quantity e as 2b/a.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from dataclasses import dataclass, field, fields

import cvxpy as cp
import numpy as np

from analysis.certificates.theorem1 import bound_constants, conditions, theorem_M
from quadload.params import Gains, PlantParams
from quadload.records import Record
from quadload.schema import register_file

__all__ = ["Limits", "load_limits", "search_gains", "bound_of", "lmi_axis_bound", "lmi_bound",
           "tune_summary", "TuneRecord", "InfeasibleLimits", "search_gains_corrected"]


class InfeasibleLimits(ValueError):
    """The limits exclude every gain set that satisfies Theorem 1."""


@dataclass(frozen=True)
class Limits:
    """Practical limits of the gain search (see the module docstring for the defaults' reasons).

    ``extra`` holds user constraints as strings ``"lhs <= rhs"`` over the variable names
    c1_0..c1_2, k1_*, c2_*, k2_*, k3_*, k4_*, gamma, each side a sum of ``coef*name`` or numbers.
    """

    c1_max: float = 2.0
    k1_max: float = 2.0
    c2_max: float = 10.0
    k2_max: float = 10.0
    k3_max: float = 40.0
    k4_max: float = 40.0
    gamma_max: float = 5.0
    gamma1: float = 0.3
    floor: float = 0.1
    separation: float = 2.0
    condition_margin: float = 1e-3
    K_min: float | None = None
    K_max: float | None = None
    E_xi: float | None = None
    E_eta: float | None = None
    m_l: float = 1.5
    m_l_min: float | None = None
    extra: tuple = field(default_factory=tuple)

    @property
    def m_l_M(self) -> float:
        """Payload at which Theorem 1's M is evaluated: the lightest (``m_l_min``, default
        ``m_l``); ``m_l`` (the heaviest) is the one of m_L^2 in b."""
        return self.m_l if self.m_l_min is None else self.m_l_min

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "extra" or v is None:
                continue
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"{f.name}={v!r} is not a finite number (a bool or a "
                                 "string is not a number)")
            if f.name != "condition_margin" and v <= 0 and f.name != "separation":
                raise ValueError(f"{f.name}={v!r} is out of range; valid range: (0, inf)")
            if f.name in ("separation", "condition_margin") and v < 0:
                raise ValueError(f"{f.name}={v!r} is out of range; valid range: [0, inf)")
        # contradictory pairs: no search can meet both
        if self.m_l_min is not None and self.m_l_min > self.m_l:
            raise ValueError(f"m_l_min={self.m_l_min!r} kg is above m_l={self.m_l!r} kg (the "
                             f"heaviest payload); valid range: (0, {self.m_l!r}] kg")
        if self.K_min is not None and self.K_max is not None and self.K_min > self.K_max:
            raise ValueError(f"K_min={self.K_min!r} is above K_max={self.K_max!r}; valid range: "
                             f"(0, {self.K_max!r}]")


#: the gain-limits TOML file (``quadload tune --limits``) declared to the core's schema
register_file("limits file", {"tables": {"limits": Limits}, "bare": "limits"})


def load_limits(path) -> Limits:
    """The :class:`Limits` of a TOML file (``None``: the defaults), checked by the schema.

    Parameters
    ----------
    path : path-like or None

    Returns
    -------
    Limits
    """
    if path is None:
        return Limits()
    from quadload.schema import load_table

    return load_table(path, "limits file")  # strict types, unknown keys refused, file named


_GROUPS = ("c1", "k1", "c2", "k2", "k3", "k4")


def _names():
    return [f"{g}_{i}" for g in _GROUPS for i in range(3)] + ["gamma"]


def _user_rows(lim, idx: dict) -> list:
    """The user's ``limits.extra`` constraints ``lhs <= rhs`` as rows ``(v, h, label)`` of
    ``v . x <= h`` (shared by the printed and the corrected gain searches)."""
    rows = []
    for k, e in enumerate(lim.extra):
        if "<=" not in e:
            raise ValueError(f"limits.extra[{k}]={e!r} must read 'lhs <= rhs'")
        lhs, rhs = e.split("<=")
        vl, cl = _parse_side(lhs, idx)
        vr, cr = _parse_side(rhs, idx)
        rows.append((vl - vr, cr - cl, f"{e} (user)"))
    return rows


def _parse_side(expr: str, idx: dict):
    vec = np.zeros(len(idx))
    const = 0.0
    for term in expr.replace("-", "+-").split("+"):
        term = term.strip()
        if not term:
            continue
        if "*" in term:
            c, n = term.split("*")
            c, n = float(c), n.strip()
        else:
            try:
                const += float(term)
                continue
            except ValueError:
                c, n = 1.0, term
                if n.startswith("-"):
                    c, n = -1.0, n[1:]
        if n not in idx:
            raise ValueError(f"limits.extra: unknown variable {n!r}; valid: {sorted(idx)}")
        vec[idx[n]] += c
    return vec, const


def _constraints(lim: Limits, M: float, K_min: float):
    """Rows (G, h, label) of G x <= h over x = [gains(18), gamma] and a-terms (row, const)."""
    names = _names()
    idx = {n: i for i, n in enumerate(names)}
    rows = []

    def add(vec, h, label):
        rows.append((vec, h, label))

    eps = lim.condition_margin
    for g in _GROUPS:
        ub = getattr(lim, f"{g}_max")
        lb = {"k1": 0.5 + eps, "k2": 0.5 + eps, "k3": M + eps, "k4": 1.0 + eps}.get(g, lim.floor)
        lb = max(lb, lim.floor)
        for i in range(3):
            v = np.zeros(len(names))
            v[idx[f"{g}_{i}"]] = 1.0
            add(v, ub, f"{g}[{i}] <= {g}_max = {ub:g} (limit)")
            add(-v, -lb, f"{g}[{i}] >= {lb:.6g} "
                         f"({'Theorem 1' if g in ('k1', 'k2', 'k3', 'k4') else 'floor'})")
    v = np.zeros(len(names))
    v[idx["gamma"]] = 1.0
    add(v, lim.gamma_max, f"gamma <= gamma_max = {lim.gamma_max:g} (limit)")
    add(-v, -(1.0 + eps), "gamma >= 1 (Theorem 1)")
    if lim.separation > 0:
        for slow in ("c1", "k1"):
            for i in range(2):
                for fast in ("c2", "k2"):
                    for j in range(2):
                        v = np.zeros(len(names))
                        v[idx[f"{slow}_{i}"]] = lim.separation
                        v[idx[f"{fast}_{j}"]] = -1.0
                        add(v, 0.0, f"{fast}[{j}] >= {lim.separation:g} {slow}[{i}] "
                                    "(time-scale separation)")
    for row in _user_rows(lim, idx):
        add(*row)
    # terms of a: a <= term_j(x) = t_j . x + d_j
    terms = []
    for g, off in (("c1", 0.0), ("c2", 0.0), ("k1", -0.5), ("k2", -0.5), ("k3", -M),
                   ("k4", -1.0)):
        for i in range(3):
            v = np.zeros(len(names))
            v[idx[f"{g}_{i}"]] = 1.0
            terms.append((v, off))
    v = np.zeros(len(names))
    v[idx["gamma"]] = K_min / 2.0
    terms.append((v, -K_min / 2.0))
    return names, rows, terms


@contextlib.contextmanager
def _quiet_stdout():
    """HiGHS prints a banner on the C stdout: send it to the null device (``--json`` must stay
    JSON and the progress bar readable)."""
    import sys

    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured stdout (tests): nothing to guard
        yield
        return
    saved = os.dup(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, fd)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, fd)
        os.close(saved)
        os.close(null)


def _solve_lp(beta0, beta1, rows, terms, n):
    """Charnes-Cooper LP of min (beta0 + beta1 gamma)/s s.t. s <= terms, G x <= h."""
    y = cp.Variable(n)
    ys = cp.Variable()
    tau = cp.Variable(nonneg=True)
    G = np.array([r[0] for r in rows])
    h = np.array([r[1] for r in rows])
    T = np.array([t[0] for t in terms])
    d = np.array([t[1] for t in terms])
    cons = [G @ y <= h * tau, ys <= T @ y + d * tau, ys == 1, tau >= 0]
    prob = cp.Problem(cp.Minimize(beta0 * tau + beta1 * y[-1]), cons)
    with _quiet_stdout():
        prob.solve(solver=cp.HIGHS, output_flag=False)
    return prob, y, tau, cons


def _solve_dqcp(beta0, beta1, rows, terms, n):
    x = cp.Variable(n)
    s = cp.Variable(pos=True)
    G = np.array([r[0] for r in rows])
    h = np.array([r[1] for r in rows])
    T = np.array([t[0] for t in terms])
    d = np.array([t[1] for t in terms])
    obj = 2 * (beta0 + beta1 * x[-1]) / s
    prob = cp.Problem(cp.Minimize(obj), [G @ x <= h, s <= T @ x + d, s >= 1e-6])
    with warnings.catch_warnings():  # bisection reports its infeasible probes as warnings
        warnings.simplefilter("ignore")
        prob.solve(qcp=True, solver=cp.CLARABEL, low=0.0, high=1e3 * 2 * (beta0 + beta1 * 1e3))
    return prob, x


def _binding(rows, x, tol=1e-7):
    return [lab for (v, h, lab) in rows if abs(v @ x - h) <= tol * max(1.0, abs(h))]


def _diagnose_infeasible(rows, terms, n):
    """Groups of constraints whose removal restores feasibility, and direct bound conflicts."""
    msgs = []
    lab = [r[2] for r in rows]
    # direct conflicts: an upper and a lower bound on the same variable
    for i in range(n):
        ub = [(h, l) for (v, h, l) in rows if v[i] > 0 and np.count_nonzero(v) == 1]
        lb = [(-h, l) for (v, h, l) in rows if v[i] < 0 and np.count_nonzero(v) == 1]
        for hu, lu in ub:
            for hl, ll in lb:
                if hl > hu:
                    msgs.append(f"{ll} conflicts with {lu}")
    if msgs:
        return msgs
    kinds = sorted({l.split("(")[-1].rstrip(")") for l in lab})
    for kind in kinds:
        keep = [r for r in rows if not r[2].endswith(f"({kind})")]
        if _feasibility(keep, n) == "optimal":
            msgs.append(f"the '{kind}' constraints cannot all hold with the others")
    return msgs or ["the constraints are jointly infeasible"]


def _feasibility(rows, n: int) -> str:
    """cvxpy status of the LP feasibility problem ``G x <= h`` over the constraint ``rows``
    (each ``(g, h, label)``) in ``n`` variables."""
    x = cp.Variable(n)
    G = np.array([r[0] for r in rows])
    h = np.array([r[1] for r in rows])
    p = cp.Problem(cp.Minimize(0), [G @ x <= h])
    with _quiet_stdout():
        p.solve(solver=cp.HIGHS, output_flag=False)
    return p.status


def _secondary(rows, terms, n, beta0, beta1, bound, lim, rel_tol=1e-9):
    """Among the gains whose 2b/a is within ``rel_tol`` of the optimum ``bound``, the one of
    least normalised gain norm ``sum_j x_j / x_j,max`` (an LP: with s <= every a-term,
    ``2 (beta0 + beta1 gamma) <= bound (1 + rel_tol) s`` is linear). Returns x or None."""
    x = cp.Variable(n)
    s = cp.Variable()
    G = np.array([r[0] for r in rows])
    h = np.array([r[1] for r in rows])
    T = np.array([t[0] for t in terms])
    d = np.array([t[1] for t in terms])
    scale = np.array([getattr(lim, f"{g}_max") for g in _GROUPS for _ in range(3)]
                     + [lim.gamma_max])
    prob = cp.Problem(cp.Minimize(cp.sum(x / scale)),
                      [G @ x <= h, s <= T @ x + d,
                       2 * (beta0 + beta1 * x[-1]) <= bound * (1 + rel_tol) * s])
    with _quiet_stdout():
        prob.solve(solver=cp.HIGHS, output_flag=False)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    return np.asarray(x.value)


def _gains_of(x, names, gamma1):
    v = {nm: x[i] for i, nm in enumerate(names)}
    return Gains(c1=[v[f"c1_{i}"] for i in range(3)], k1=[v[f"k1_{i}"] for i in range(3)],
                 c2=[v[f"c2_{i}"] for i in range(3)], k2=[v[f"k2_{i}"] for i in range(3)],
                 k3=[v[f"k3_{i}"] for i in range(3)], k4=[v[f"k4_{i}"] for i in range(3)],
                 gamma1=gamma1, gamma2=gamma1 * v["gamma"])


def search_gains(lim: Limits, plant: PlantParams, K_min: float, K_max: float, E_xi: float,
                 E_eta: float, secondary: str = "min_gain_norm") -> dict:
    """Minimise 2b/a over the gains under ``lim``; exact LP plus a DQCP cross-check.

    The optimum of 2b/a is not unique (E^2 dominates b and most gains do not enter the limiting
    term of a), so with ``secondary = "min_gain_norm"`` (default) a second LP picks, among the
    gains within 1e-9 of the optimal bound, the one of least normalised gain norm
    ``sum_j x_j/x_j,max``: the least aggressive gains with the same certificate, instead of a
    corner of the limit box. ``secondary = None`` keeps the first LP's vertex (``primary``).

    Returns the gains, the bound, the solver, status, the DQCP bound and their gap, every
    binding constraint of the returned gains, and ``primary_gains``. Raises
    :class:`InfeasibleLimits` naming the conflicting constraints.

    Parameters
    ----------
    lim : Limits
    plant : PlantParams
    K_min, K_max : float
        Bounds of K.
    E_xi, E_eta : float
        Disturbance-rate bounds.
    secondary : str
        Tie-break among optimal gains.

    Returns
    -------
    dict
        The gains, the bound and the binding constraints.
    """
    M = theorem_M(plant, lim.m_l_M)
    names, rows, terms = _constraints(lim, M, K_min)
    n = len(names)
    beta0 = E_xi**2 / 2 + E_eta**2 / 2
    beta1 = K_max * lim.m_l**2 / 2
    scale = max(beta0, beta1, 1e-300)  # the objective is homogeneous in (beta0, beta1)
    prob, y, tau, _ = _solve_lp(beta0 / scale, beta1 / scale, rows, terms, n)
    if prob.status in ("infeasible", "infeasible_inaccurate"):
        raise InfeasibleLimits("no gains satisfy Theorem 1 within the limits: "
                               + "; ".join(_diagnose_infeasible(rows, terms, n)))
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"gain search failed: solver status {prob.status}")
    x = np.asarray(y.value) / float(tau.value)
    bound_lp = 2 * prob.value * scale
    # DQCP cross-check (bisection on the quasiconvex form)
    try:
        pq, xq = _solve_dqcp(beta0 / scale, beta1 / scale, rows, terms, n)
        bound_q = float(pq.value) * scale
        status_q = pq.status
    except cp.error.SolverError as exc:  # pragma: no cover
        bound_q, status_q = math.nan, f"error: {exc}"
    primary = _gains_of(x, names, lim.gamma1)
    if secondary == "min_gain_norm":
        x2 = _secondary(rows, terms, n, beta0, beta1, bound_lp, lim)
        if x2 is not None:
            x = x2
    elif secondary is not None:
        raise ValueError(f"secondary={secondary!r} is not valid; valid values: "
                         "['min_gain_norm', None]")
    gains = _gains_of(x, names, lim.gamma1)
    check = bound_constants(gains, plant.replace(m_l=lim.m_l), K_min, K_max, E_xi, E_eta,
                            m_l_M=lim.m_l_M)
    slack = min(h - vec @ x for vec, h, _ in rows)
    a_binding = [k for k, v in check["a_terms"].items() if abs(v - check["a"]) <= 1e-7 * max(
        1.0, abs(check["a"]))]
    return {"gains": gains, "bound": bound_lp, "bound_substituted": check["bound"],
            "a": check["a"], "b": check["b"], "solver": "HIGHS (Charnes-Cooper LP)",
            "status": prob.status, "dqcp_bound": bound_q, "dqcp_status": status_q,
            "dqcp_solver": "CLARABEL (cvxpy qcp bisection)",
            "gap": abs(bound_q - bound_lp) / bound_lp if math.isfinite(bound_q) else math.nan,
            "min_slack": float(slack), "binding": _binding(rows, x), "a_binding": a_binding,
            "primary_gains": primary,
            "secondary_objective": ("minimum normalised gain norm sum(x/x_max) among the "
                                    "gains within 1e-9 of the optimal 2b/a")
            if secondary else None}


def _corrected_constraints(lim: Limits, rho: float, phi2_min: float, m_min: float):
    """Rows and a-terms of the corrected (Young-weights) reading at a fixed rho, over
    x = [gains(18), s, gamma] with s >= every k3_i (s stands for k3max): the a-terms
    ``c1_i, c2_i, k1_i - 1/2, k2_i - 1/2, k3_i (1 - rho/2) - 1, k4_i - 1,
    gamma1 phi2_min (gamma - s/(rho m_min))/2`` are affine in x."""
    names = [f"{g}_{i}" for g in _GROUPS for i in range(3)] + ["s", "gamma"]
    idx = {n: i for i, n in enumerate(names)}
    n = len(names)
    rows = []

    def unit(name, c=1.0):
        v = np.zeros(n)
        v[idx[name]] = c
        return v

    for g in _GROUPS:
        ub = getattr(lim, f"{g}_max")
        for i in range(3):
            rows.append((unit(f"{g}_{i}"), ub, f"{g}[{i}] <= {g}_max = {ub:g} (limit)"))
            rows.append((-unit(f"{g}_{i}"), -lim.floor, f"{g}[{i}] >= {lim.floor:g} (floor)"))
            rows.append((unit(f"k3_{i}") - unit("s"), 0.0, "s >= k3 (k3max)") if g == "k3"
                        else None)
    rows = [r for r in rows if r is not None]
    rows.append((unit("gamma"), lim.gamma_max, f"gamma <= gamma_max = {lim.gamma_max:g} "
                                               "(limit)"))
    if lim.separation > 0:
        for slow in ("c1", "k1"):
            for i in range(2):
                for fast in ("c2", "k2"):
                    for j in range(2):
                        rows.append((unit(f"{slow}_{i}", lim.separation) - unit(f"{fast}_{j}"),
                                     0.0, f"{fast}[{j}] >= {lim.separation:g} {slow}[{i}] "
                                          "(time-scale separation)"))
    rows.extend(_user_rows(lim, idx))
    terms = []
    for g, off, c in (("c1", 0.0, 1.0), ("c2", 0.0, 1.0), ("k1", -0.5, 1.0),
                      ("k2", -0.5, 1.0), ("k3", -1.0, 1 - rho / 2), ("k4", -1.0, 1.0)):
        for i in range(3):
            terms.append((unit(f"{g}_{i}", c), off))
    q = lim.gamma1 * phi2_min / 2
    terms.append((unit("gamma", q) - unit("s", q / (rho * m_min)), 0.0))
    return names, rows, terms


def search_gains_corrected(lim: Limits, phi2_min: float, phi2_max: float, m_min: float,
                           E_xi: float, E_eta: float, n_rho: int = 40) -> dict:
    """Minimise the corrected reading's 2b/a with the Young weights
    (:func:`analysis.certificates.theorem1.young_constants`) over the gains under ``lim``: for
    each rho of a grid of (0, 2) the bound
    is linear-fractional in (gains, gamma) (one Charnes-Cooper LP, HiGHS); the best rho wins.

    Parameters
    ----------
    lim : Limits
        ``m_l`` the heaviest payload (enters b).
    phi2_min, phi2_max : float
        Bounds of |W + l a|^2 [m^2/s^4] (from a reference run).
    m_min : float
        Lightest total mass [kg].
    E_xi, E_eta : float
        Bounds of |d_dot| [m/s^3], [rad/s^3].
    n_rho : int
        Points of the rho grid (0, 2), ends excluded.

    Returns
    -------
    dict
        ``gains``, ``bound`` (Young-weights 2b/a), ``rho``, ``solver``, ``status``,
        ``by_rho`` (the optimum per rho), ``binding``.
    """
    beta0 = E_xi**2 / 2 + E_eta**2 / 2
    beta1 = phi2_max / m_min * lim.m_l**2 / 2
    scale = max(beta0, beta1, 1e-300)
    best, by = None, []
    for rho in np.linspace(0.0, 2.0, n_rho + 2)[1:-1]:
        names, rows, terms = _corrected_constraints(lim, float(rho), phi2_min, m_min)
        n = len(names)
        prob, y, tau, _ = _solve_lp(beta0 / scale, beta1 / scale, rows, terms, n)
        if prob.status not in ("optimal", "optimal_inaccurate") or not tau.value:
            by.append({"rho": float(rho), "bound": math.inf})
            continue
        bound = 2 * prob.value * scale
        by.append({"rho": float(rho), "bound": float(bound)})
        if best is None or bound < best[0]:
            best = (bound, float(rho), np.asarray(y.value) / float(tau.value), rows, names)
    if best is None:
        raise InfeasibleLimits("no gains satisfy the corrected reading (Young weights) within "
                               "the limits at any rho")
    bound, rho, x, rows, names = best
    return {"gains": _gains_of(x, names, lim.gamma1), "bound": float(bound), "rho": rho,
            "solver": f"HIGHS (Charnes-Cooper LP per rho, {n_rho} values of rho in (0, 2))",
            "status": "optimal", "by_rho": by, "binding": _binding(rows, x)}


def bound_of(gains: Gains, plant: PlantParams, K_min, K_max, E_xi, E_eta, m_l,
             m_l_M: float | None = None) -> float:
    """Printed 2b/a with m_L^2 at ``m_l`` and M at ``m_l_M`` (default ``m_l``).

    Parameters
    ----------
    gains : Gains
    plant : PlantParams
    K_min, K_max : float
        Bounds of K.
    E_xi, E_eta : float
        Disturbance-rate bounds.
    m_l : float
        Payload for m_L^2 [kg].
    m_l_M : float, optional
        Payload for M [kg].

    Returns
    -------
    float
    """
    return bound_constants(gains, plant.replace(m_l=m_l), K_min, K_max, E_xi, E_eta,
                           m_l_M=m_l_M)["bound"]


def lmi_axis_bound(c: float, k: float, ko: float, E: float, W: float = 0.0,
                   alphas=None) -> dict:
    """Invariant-ellipsoid bound on |(e1, e2, d_tilde)|^2 for one axis of the corrected error
    model (:mod:`analysis.certificates.peak`: the mass input enters e2' with gain 1 and d_tilde'
    with gain k_o). Returns ``{"bound", "alpha", "P", "eig_check"}``; ``eig_check`` holds the
    largest
    eigenvalue of the LMI matrix at the solution (<= ~0) and ``lambda_min(P)``.

    Parameters
    ----------
    c, k : float
        Backstepping gains.
    ko : float
        Observer gain.
    E : float
        Disturbance-rate bound.
    W : float
        Mass-input bound.
    alphas : sequence of float, optional
        Decay rates to try.

    Returns
    -------
    dict
    """
    from analysis.certificates.peak import axis_system, lmi_ellipsoid

    A, B = axis_system(c, k, ko, mass_input=True)
    r = lmi_ellipsoid(A, B, [E, W], alphas=alphas)
    chk = None
    if r["P"] is not None:
        chk = {"lmi_max_eig": r["lmi_max_eig"],
               "lambda_min_P": float(np.linalg.eigvalsh(np.asarray(r["P"])).min())}
    return {"bound": r["bound"], "alpha": r["alpha"], "P": r["P"], "eig_check": chk}


def lmi_bound(gains: Gains, E_xi_axes, E_eta_axes, W_axes=(0.0, 0.0, 0.0), m_tilde_max=0.0,
              m_total=3.3) -> dict:
    """Sum of the per-axis LMI bounds over x, y, z, phi, theta, psi, plus the mass term of e.

    ``E_*_axes``: per-axis bounds of |d_dot|; ``W_axes``: per-axis bounds of the mass-coupling
    input (m_tilde (W + l a) + m_L l (a_t - a))_i / (m_Q + m_L) (corrected model,
    :mod:`analysis.certificates.peak`);
    ``m_tilde_max``: bound of |m_tilde|.

    Parameters
    ----------
    gains : Gains
    E_xi_axes, E_eta_axes : array (3,)
        Per-axis disturbance-rate bounds.
    W_axes : array (3,)
        Per-axis mass-input bounds.
    m_tilde_max : float
        Largest mass error [kg].
    m_total : float
        Total mass [kg].

    Returns
    -------
    dict
    """
    axes = []
    for i in range(3):
        axes.append(lmi_axis_bound(gains.c1[i], gains.k1[i], gains.k3[i], E_xi_axes[i],
                                   W_axes[i]))
    for i in range(3):
        axes.append(lmi_axis_bound(gains.c2[i], gains.k2[i], gains.k4[i], E_eta_axes[i], 0.0))
    mass_term = m_tilde_max**2 / (gains.gamma1 * m_total)
    total = sum(a["bound"] for a in axes) + mass_term
    return {"bound": total, "axes": [a["bound"] for a in axes], "mass_term": mass_term,
            "alphas": [a["alpha"] for a in axes],
            "checks": [a["eig_check"] for a in axes], "solver": "CLARABEL (SDP)"}


def _precheck(lim: Limits, plant: PlantParams) -> None:
    """Refuse limits that admit no gains before any simulation (the constraints do not depend
    on K or E); raises :class:`InfeasibleLimits` naming the conflicting constraints."""
    names, rows, terms = _constraints(lim, theorem_M(plant, lim.m_l_M), 1.0)
    n = len(names)
    if _feasibility(rows, n) in ("infeasible", "infeasible_inaccurate"):
        raise InfeasibleLimits("no gains satisfy Theorem 1 within the limits: "
                               + "; ".join(_diagnose_infeasible(rows, terms, n)))


def _hover_swing(ctrl, plant):
    """Max real part of the hover closed-loop poles and the swing mode's damping ratio."""
    import control

    from analysis.linear.loops import (
        Q_NAMES,
        QD_NAMES,
        XC_NAMES,
        _swing_mode,
        closed_loop_iosys,
        equilibrium,
        hover_reference,
        modes,
    )

    ref = hover_reference()
    xe = equilibrium(ctrl, plant, ref)
    A = control.linearize(closed_loop_iosys(ctrl, plant, ref), xe, np.zeros(8)).A
    md = modes(A, Q_NAMES + QD_NAMES + XC_NAMES)
    sw = _swing_mode(md)
    return {"max_real_pole": float(max(m["re"] for m in md)),
            "swing_damping": sw["zeta"] if sw else None,
            "swing_rad_s": sw["wn_rad_s"] if sw else None}


def _run_inputs(run, plant, masses, seed, sc):
    """K (printed regressor), E (at the run's step) and the LMI check of one run."""
    from analysis.certificates.peak import lmi_check
    from analysis.certificates.theorem1 import K_series, disturbance_rate_bounds

    Ks = K_series(run.result, 0, plant)
    Ks = Ks[np.isfinite(Ks)]
    E = disturbance_rate_bounds(sc.wind, plant, sc.dt, run.result.meta["t_final"], seed,
                                m_l_min=min(masses))
    ctrl = run.scenario.controllers["designed"]
    lm = lmi_check(run, 0, ctrl, plant)
    return {"K_min": float(Ks.min()), "K_max": float(Ks.max()), "E": E, "lmi": lm}


def _lmi_total(lm, run, plant, gamma1, key="bound"):
    """Sum of the per-axis LMI bounds (``key = "l1_bound"``: the L1 peak bounds) plus the mass
    term sup m_tilde^2/(gamma1 m_min) of e."""
    if not lm["axes"]:
        return math.nan
    r = run.result
    mt = np.nanmax(np.abs(r.series("m_l")[0, :, 0] - r.series("m_hat")[0, :, 0]))
    m_min = plant.m_q + float(np.nanmin(r.series("m_l")[0, :, 0]))
    return float(sum(a[key] for a in lm["axes"].values()) + mt**2 / (gamma1 * m_min))


def _corrected_tuning(lim, run_p, run_t, tuned, plant, masses, E_xi, E_eta, a4) -> dict:
    """The corrected reading in ``tune``: the tuned gains' conditions by the function
    ``theorem`` uses (:func:`analysis.certificates.theorem1.corrected_conditions`, with the
    controller's mass-law regressor), their run's premises, and the corrected gain search
    (:func:`search_gains_corrected`) with the sharp bound of the paper's, the printed search's
    and the corrected search's gains (phi and E from the paper gains' run)."""
    from analysis.certificates.errors import true_regressor
    from analysis.certificates.premises import certificate_verdict, run_premises
    from analysis.certificates.theorem1 import (
        accel_condition,
        corrected_conditions,
        corrected_constants,
    )

    m_min, m_max = plant.m_q + min(masses), plant.m_q + max(masses)
    ctrl_t = run_t.scenario.controllers["designed"]
    cc_t = corrected_conditions(tuned, m_min, ctrl_t.ubar_form)
    prem_t = run_premises(run_t, 0, plant, a4, accel_condition(run_t.result, 0, plant, ctrl_t))
    phi = true_regressor(run_p.result, 0, run_p.scenario.controllers["designed"])
    p2 = np.sum(phi**2, axis=1)
    p2 = p2[np.isfinite(p2)]
    p2min, p2max = float(p2.min()), float(p2.max())
    corr = search_gains_corrected(lim, p2min, p2max, m_min, E_xi, E_eta)

    def corrected_bounds(g):
        c = corrected_constants(g, p2min, p2max, m_min, m_max, lim.m_l, E_xi, E_eta)
        return {"sharp": c["bound"], "young": c["young"]["bound"], "gamma_min": c["gamma_min"]}

    ok = all(c["holds"] for c in cc_t)
    return {
        "corrected_conditions": cc_t, "corrected_conditions_satisfied": ok,
        "corrected_premises": prem_t,
        "corrected_verdict": certificate_verdict(prem_t)["text"] if ok else
        "not applicable (conditions fail: " + ", ".join(c["name"] for c in cc_t
                                                         if not c["holds"]) + ")",
        "corrected_search": {
            "objective": "corrected reading's 2b/a with the Young weights (linear-fractional "
                         "per rho: one LP per rho); phi = W + l a and E from the paper gains' run",
            "gains": corr["gains"].to_dict(), "rho": corr["rho"], "bound_young": corr["bound"],
            "solver": corr["solver"], "binding_constraints": corr["binding"],
            "corrected_bounds": {"paper": corrected_bounds(Gains()),
                                 "printed_search": corrected_bounds(tuned),
                                 "corrected_search": corrected_bounds(corr["gains"])},
            "phi2": {"min": p2min, "max": p2max},
            "note": "'sharp' is the bound of the best weighted V (analysis.certificates.sharp); "
                    "'young' the fixed-weights one the search minimises"}}


@dataclass(frozen=True)
class TuneRecord(Record):
    """The gain search of Theorem 1's 2b/a with its checks (:func:`tune_summary`; ``quadload
    tune --json``).

    Attributes
    ----------
    gains, primary_gains : dict
        The tuned gains (after the secondary objective) and the primary LP's vertex.
    secondary_objective, objective : str
    assumption_4 : dict
        Whether Assumption 4 holds for the scenario's wind.
    conditions_satisfied : bool
        Theorem 1's conditions on the tuned gains.
    M, M_at_m_l_kg : float
        Theorem 1's M and the payload mass [kg] it is taken at.
    corrected_conditions, corrected_conditions_satisfied, corrected_premises,
    corrected_verdict, corrected_search
        The corrected reading: the tuned gains' conditions, their run's premises and verdict,
        and the corrected gain search with its bounds.
    bound_paper, bound_tuned, bound_tuned_substituted : float
        2b/a with the search's K, E for the paper's and the tuned gains.
    after_the_fact : dict
        K, E, a, b, 2b/a and the LMI bound on the tuned gains' own run.
    lmi_bound_paper, lmi_bound_tuned, l1_bound_paper, l1_bound_tuned : float
        Each run's LMI and L1 bounds (with the mass term).
    bounds_label : str
    lmi_detail : dict
    simulated_peak_error_paper, simulated_peak_error_tuned : float or None
        Peak error over the window of each run.
    simulation : dict
        Each run's status and figures, horizon [s], seed.
    hover_linear_max_real_pole, hover_swing_damping : dict
        The linearised hover loop of the paper's, tuned and primary-vertex gains.
    solver, status : str
    dqcp_check : dict
        The quasiconvex cross-check of the LP's optimum.
    min_constraint_slack : float
    binding_constraints, binding_a_terms : list
    K, E, limits : dict
        The thrust range [N], the error-model bounds and the limits searched under.
    """

    gains: dict
    primary_gains: dict
    secondary_objective: str
    objective: str
    assumption_4: dict
    conditions_satisfied: bool
    M: float
    M_at_m_l_kg: float
    corrected_conditions: list
    corrected_conditions_satisfied: bool
    corrected_premises: list
    corrected_verdict: str
    corrected_search: dict
    bound_paper: float
    bound_tuned: float
    bound_tuned_substituted: float
    after_the_fact: dict
    lmi_bound_paper: float
    lmi_bound_tuned: float
    l1_bound_paper: float
    l1_bound_tuned: float
    bounds_label: str
    lmi_detail: dict
    simulated_peak_error_paper: float
    simulated_peak_error_tuned: float
    simulation: dict
    hover_linear_max_real_pole: dict
    hover_swing_damping: dict
    solver: str
    status: str
    dqcp_check: dict
    min_constraint_slack: float
    binding_constraints: list
    binding_a_terms: list
    K: dict
    E: dict
    limits: dict


def tune_summary(lim: Limits | None = None, t_final: float | None = None,
                 seed: int = 1) -> TuneRecord:
    """Everything ``quadload tune --json`` reports: the searched gains, the bounds (paper's and
    LMI) for the paper's and the tuned gains, and Scenario 3 re-simulated with both.

    K and E for the search come from the paper gains' run (before the fact); the tuned gains'
    own run then supplies K, E, W and m_tilde again, and 2b/a and the LMI bound are recomputed
    on it (``after_the_fact``: bounds of that run, not a priori guarantees).

    Parameters
    ----------
    lim : Limits, optional
    t_final : float, optional
        A shorter horizon [s].
    seed : int
        Wind seed.

    Returns
    -------
    TuneRecord
    """
    from analysis.certificates.errors import assumption4
    from analysis.certificates.theorem1 import error_series
    from quadload.scenarios import builtin_scenario, controller_summary, run_scenario

    lim = lim or Limits()
    sc = builtin_scenario(3).with_overrides(seed=seed)
    plant = sc.plant
    masses = sc.mass_schedule.masses
    paper = Gains()

    def run_with(g):
        s = sc.with_overrides(controllers={"designed": sc.controllers["designed"].replace(
            gains=g)})
        return run_scenario(s, t_final=t_final)

    _precheck(Limits(**{**{f.name: getattr(lim, f.name) for f in fields(Limits)},
                        "m_l": max(masses), "m_l_min": min(masses)}), plant)
    run_p = run_with(paper)
    inp_p = _run_inputs(run_p, plant, masses, seed, sc)
    tf = run_p.result.meta["t_final"]
    E = inp_p["E"]
    K_min = lim.K_min if lim.K_min is not None else inp_p["K_min"]
    K_max = lim.K_max if lim.K_max is not None else inp_p["K_max"]
    E_xi = lim.E_xi if lim.E_xi is not None else E["xi"]
    E_eta = lim.E_eta if lim.E_eta is not None else E["eta"]
    lim = Limits(**{**{f.name: getattr(lim, f.name) for f in fields(Limits)},
                    "m_l": max(masses), "m_l_min": min(masses)})
    found = search_gains(lim, plant, K_min, K_max, E_xi, E_eta)
    tuned = found["gains"]
    run_t = run_with(tuned)
    inp_t = _run_inputs(run_t, plant, masses, seed, sc)
    after = bound_constants(tuned, plant.replace(m_l=lim.m_l), inp_t["K_min"], inp_t["K_max"],
                            inp_t["E"]["xi"], inp_t["E"]["eta"], m_l_M=lim.m_l_M)

    def sim_stats(run):
        s = controller_summary(run, 0)
        es = error_series(run.result, 0, plant, run.scenario.controllers["designed"].gains)
        win = es["t"] >= run.result.window[0]
        ok = s["status"] == "finished"
        return {"status": s["status"], "reason": s["reason"], "t_end_s": s["t_end_s"],
                "max_abs_error": s["max_abs_error"] if ok else None,
                "max_swing_rad": s["max_swing_rad"] if ok else None,
                "effort": s["effort"] if ok else None,
                "peak_e_window": float(es["e"][win].max()) if (ok and win.any()) else None}

    sp, st = sim_stats(run_p), sim_stats(run_t)
    ctrl_d = sc.controllers["designed"]
    hv = {"paper": _hover_swing(ctrl_d.replace(gains=paper), plant),
          "tuned": _hover_swing(ctrl_d.replace(gains=tuned), plant),
          "primary_vertex": _hover_swing(ctrl_d.replace(gains=found["primary_gains"]), plant)}
    lmi_p = _lmi_total(inp_p["lmi"], run_p, plant, paper.gamma1)
    lmi_t = _lmi_total(inp_t["lmi"], run_t, plant, tuned.gamma1)
    b_paper = bound_of(paper, plant, K_min, K_max, E_xi, E_eta, lim.m_l, lim.m_l_M)
    a4 = assumption4(sc.wind)
    corr = _corrected_tuning(lim, run_p, run_t, tuned, plant, masses, E_xi, E_eta, a4)
    return TuneRecord.of({
        "gains": tuned.to_dict(),
        "primary_gains": found["primary_gains"].to_dict(),
        "secondary_objective": found["secondary_objective"],
        "objective": "printed 2b/a of Theorem 1 (K, E from the paper gains' Scenario 3 run)",
        "assumption_4": a4,
        "conditions_satisfied": all(c["holds"] for c in conditions(tuned, plant, lim.m_l_M)),
        "M": theorem_M(plant, lim.m_l_M), "M_at_m_l_kg": lim.m_l_M,
        **corr,
        "bound_paper": b_paper, "bound_tuned": found["bound"],
        "bound_tuned_substituted": found["bound_substituted"],
        "after_the_fact": {
            "note": "K, E, W and m_tilde recomputed on the tuned gains' own run: bounds of that "
                    "run, after the fact",
            "K": {"min": inp_t["K_min"], "max": inp_t["K_max"]},
            "E": {"xi": inp_t["E"]["xi"], "eta": inp_t["E"]["eta"]},
            "a": after["a"], "b": after["b"], "bound": after["bound"],
            "lmi": inp_t["lmi"]},
        "lmi_bound_paper": lmi_p, "lmi_bound_tuned": lmi_t,
        "l1_bound_paper": _lmi_total(inp_p["lmi"], run_p, plant, paper.gamma1, "l1_bound"),
        "l1_bound_tuned": _lmi_total(inp_t["lmi"], run_t, plant, tuned.gamma1, "l1_bound"),
        "bounds_label": "after-the-fact, for inputs within the bounds taken from each run "
                        "(Assumption 4 " + ("holds" if a4["holds"] else "fails: the finite-"
                        "difference E is a property of the step") + ")",
        "lmi_detail": {"paper": inp_p["lmi"], "tuned": inp_t["lmi"],
                       "note": "each run's LMI bound with that run's own inputs (corrected "
                               "error model, analysis.certificates.peak); totals add the mass "
                               "term"},
        "simulated_peak_error_paper": sp["peak_e_window"],
        "simulated_peak_error_tuned": st["peak_e_window"],
        "simulation": {"paper": sp, "tuned": st, "t_final_s": tf, "seed": seed, "n_seeds": 1},
        "hover_linear_max_real_pole": {k: v["max_real_pole"] for k, v in hv.items()} | {
            "note": "Theorem 1 ignores the swing; the linearised loop says whether the swing "
                    "mode stays damped"},
        "hover_swing_damping": {k: v["swing_damping"] for k, v in hv.items()},
        "solver": found["solver"], "status": found["status"],
        "dqcp_check": {"bound": found["dqcp_bound"], "status": found["dqcp_status"],
                       "solver": found["dqcp_solver"], "relative_gap": found["gap"]},
        "min_constraint_slack": found["min_slack"], "binding_constraints": found["binding"],
        "binding_a_terms": found["a_binding"],
        "K": {"min": K_min, "max": K_max}, "E": {"xi": E_xi, "eta": E_eta, "dt_s": sc.dt},
        "limits": {f.name: getattr(lim, f.name) for f in fields(Limits)},
    })
