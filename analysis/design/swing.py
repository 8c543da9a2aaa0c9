"""Swing damping beyond the paper: swing-angle and swing-rate feedback into the position loop,
its gains synthesised by D-stability LMIs (cvxpy) over the payload/cable polytope, and verified
on the full linearised loop at every vertex.

Why
---
With the paper's law the disturbance observer (Eq. 15) cancels the cable's pull on the vehicle,
so the vehicle follows the commanded acceleration and the payload hangs from it as an undamped
pendulum: the hover swing mode has damping 0.038 at 2.47 rad/s (:mod:`analysis.linear.loops`).

The feedback
------------
The commanded acceleration of Eq. (18), ``a_c = xi_d_ddot + (c1 + k1) e2 + (1 - c1^2) e1``
(per axis), gets a swing correction through its feedforward term,

    xi_d_ddot  ->  xi_d_ddot - K_s (sigma_i - sigma_r,i),                            (S1)

with ``sigma_x = (beta, beta_dot)`` on the x axis and ``sigma_y = (alpha, alpha_dot)`` on y,
``sigma_r = (angle_r, rate_r)`` the reference swing the motion needs (S1',
:func:`quadload.controllers.swing_damping.reference_swing`: by default the conical pendulum's
periodic swing on the reference's osculating circle, the quasi-static swing of the cable along
``-(xi_d_ddot + g e3)`` times ``1/(1 - l w^2/g)``, with its rate; zero at hover, so the hover
analysis below does not see it; it keeps the law from fighting the swing a manoeuvre needs,
e.g. 0.12 rad on the helix)
(the payload sits at ``xi + l [s_b, c_b s_a, -c_b c_a]``, Eq. 1, so beta displaces it along x
and alpha along y) and ``K_s = (k_angle, k_rate)`` per axis [m/s^2/rad, m/s^2/(rad/s)]. Every
other part of the law (U of Eq. 18 with the swing prediction ``a``, the observers, the mass law,
the attitude loop) is the paper's, so with ``K_s = 0`` the law is the paper's exactly.

The synthesis model (per horizontal axis, at hover)
---------------------------------------------------
At the closed loop's hover equilibrium the mass law of Eq. (13) has leaked m_hat to 0 and the
observer carries the payload (:func:`analysis.linear.loops.equilibrium`), so ``U_x = m_Q (a_c -
d_hat)``. Linearising Eq. (5) at hover (the cable tension is m_L g), with ``r = m_L/m_Q``::

    m_Q x_ddot = U_x + m_L g beta,        x_ddot + l beta_ddot = -g beta,             (S2)
    d_hat_dot = k3 (r g beta - d_hat)        (the NDO of Eq. 15 is a first-order lag on
                                             d = x_ddot - U_x/m_Q = r g beta),        (S3)

and the paper's position loop at a constant reference is ``a_c = -(1 + c1 k1) x - (c1 + k1)
x_dot``. With the state ``s = (x, x_dot, beta, beta_dot, d_hat)`` and input ``u = -K_s sigma``::

    x_ddot    = -(1 + c1 k1) x - (c1 + k1) x_dot + r g beta - d_hat + u
    beta_ddot = -(x_ddot + g beta)/l
    d_hat_dot = k3 (r g beta - d_hat)                                                 (S4)

The attitude loop and the command filter are taken as instantaneous (they are 3-10x faster).
With ``K_s = 0`` this model gives the full loop's swing pole (-0.0933 +- 2.4646 j at Table 1's
m_L = 1.5 kg, l = 1.5 m) to four digits: the test suite checks it. The entries of (S4) are
multi-affine in ``(r, 1/l)`` (``r/l`` is the only product), so on the box m_L in
[0.2, 2.5] kg, l in [0.5, 2] m every (A, B) is a convex combination of the four vertex values
with the bilinear-interpolation weights: an LMI that is affine in (A, B) and holds at the four
vertices with one Lyapunov matrix holds on the whole box.

The LMIs (Chilali and Gahinet 1996)
-----------------------------------
The closed loop ``A_cl = A - B K_s C`` (C picks sigma) has its poles in the region
``{Re z <= -h} and {damping >= zeta}`` (a conic sector of half-angle theta = arccos zeta) iff
there is ``X > 0`` with::

    A_cl X + X A_cl^T + 2 h X < 0,                                                    (S5)
    [[sin(theta) (A_cl X + X A_cl^T), cos(theta) (A_cl X - X A_cl^T)],
     [cos(theta) (X A_cl^T - A_cl X), sin(theta) (A_cl X + X A_cl^T)]] < 0.           (S6)

With the paper's position gains fixed this is a static output-feedback problem (bilinear in
X and K_s). It is convexified by restricting X to be block-diagonal between the non-swing
states and sigma, ``X = diag(X_1, X_2)``: then ``C X = X_2 C`` and ``B K_s C X = B Y C`` with
``Y = K_s X_2``, so (S5)-(S6) are LMIs in (X, Y) and ``K_s = Y X_2^-1`` (a sufficient
condition). Normalising ``X_2 >= I`` and minimising ``||Y||`` keeps the gains small;
``||Y|| <= k_max`` bounds ``||K_s|| <= k_max``. ``lyapunov = "common"``: one X for all
vertices (certifies the box of the synthesis model). If that is infeasible, ``"vertex"``: X_1
per vertex with a common X_2 (K_s stays one gain; certifies the vertices only, the interior is
checked by eigenvalues on a grid). If both fail, the requirements are relaxed one at a time to
name the binding one.

What is synthesised and what is verified
----------------------------------------
*Synthesised*: K_s on the reduced model (S4) for the polytope. *Verified*: the full 27-state
loop (plant Eq. 5/6, the paper's law with (S1), both observers, the mass law, the command
filter) linearised at hover at every vertex by python-control, its poles by numpy: every pole in
the half-plane, the swing mode (largest participation of alpha, beta and their rates) in the
sector, and all poles' damping reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from analysis.linear.loops import (
    F_NAMES,
    Q_NAMES,
    QD_NAMES,
    U_NAMES,
    XC_NAMES,
    equilibrium,
    hover_reference,
    modes,
    plant_iosys,
)
from quadload.controllers import builtin_law, make_controller
from quadload.controllers.backstepping import PAPER_DIAGNOSTICS
from quadload.controllers.interface import output_layout
from quadload.dynamics import STATE_LAYOUT
from quadload.io import read_toml
from quadload.params import Gains, PlantParams
from quadload.records import ABSENT, Record
from quadload.schema import SchemaError, build
from quadload.simulate import LOG, STATE_SIZE, simulate
from quadload.trajectory import REF_LAYOUT, REF_SIZE, helix_reference

__all__ = ["SwingDesignRecord", "SwingLimits", "InfeasibleSwingSpec", "load_swing_limits",
           "reduced_model", "vertices",
           "synthesise", "region_ok", "full_loop_hover", "verify_full_loop", "tune_swing",
           "gains_toml", "AXES", "hover_decay"]

#: horizontal axis -> (gain index into Gains vectors, swing angle name): x is moved by beta,
#: y by alpha (Eq. 1)
AXES = {"x": (0, "beta"), "y": (1, "alpha")}
#: indices of the fed-back states (angle, angle_dot) in the state of (S4)
SWING_FB = (2, 3)


@dataclass(frozen=True)
class SwingDesignRecord(Record):
    """A swing-feedback design (:func:`tune_swing`; with its box certificate,
    :func:`analysis.design.swing_box.tune_swing_box`; ``quadload tune --objective swing --json``).

    Attributes
    ----------
    objective : str
    spec : dict
        The specification: damping, decay [1/s], payload [kg] and cable [m] ranges, gain bound.
    law : str
    gains : dict
        Per axis ``k_angle`` [m/s^2 per rad] and ``k_rate`` [m/s^2 per rad/s].
    units : dict
    synthesised : str
    synthesis : dict
        Per axis the LMI synthesis' figures.
    paper_gains : dict
    verified_on, vertices, verified, verified_body_thrust, paper : optional
        The full loop at each vertex of the box (with ``verify``).
    box : dict, optional
        The certificate over the continuum of the box (:func:`tune_swing_box`).
    """

    objective: str
    spec: dict
    law: str
    gains: dict
    units: dict
    synthesised: str
    synthesis: dict
    paper_gains: dict
    verified_on: str = ABSENT
    vertices: list = ABSENT
    verified: bool = ABSENT
    verified_body_thrust: bool = ABSENT
    paper: list = ABSENT
    box: dict = ABSENT


class InfeasibleSwingSpec(ValueError):
    """The swing specification has no solution; the message names the binding requirement."""


@dataclass(frozen=True)
class SwingLimits:
    """Specification of the swing-gain synthesis (a ``[limits]`` TOML table).

    Parameters
    ----------
    zeta_min : float
        Damping of every pole of the synthesis model, in (0, 1). Default 0.3 (the specification's
        target).
    decay_min : float
        Decay rate h: every pole has ``Re <= -h`` [1/s], >= 0. Default 0.3 1/s (the paper's
        swing mode decays at 0.093 1/s; 0.3 1/s is a 2.3 s time constant).
    m_l_range : tuple of 2 float
        Payload mass range [kg]. Default (0.2, 2.5).
    l_range : tuple of 2 float
        Cable length range [m]. Default (0.5, 2.0).
    k_max : float
        Bound on the 2-norm of each axis's swing gain (k_angle, k_rate) [m/s^2 per rad]
        (enforced through ``||Y|| <= k_max``, a sufficient condition). Default 20.
    margin : float
        Strictness of the LMIs: ``<= -margin I`` instead of ``< 0``. Default 1e-6.
    """

    zeta_min: float = 0.3
    decay_min: float = 0.3
    m_l_range: tuple = (0.2, 2.5)
    l_range: tuple = (0.5, 2.0)
    k_max: float = 20.0
    margin: float = 1e-6

    def __post_init__(self):
        s = object.__setattr__
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("m_l_range", "l_range"):
                try:
                    lo, hi = (float(x) for x in v)
                except (TypeError, ValueError):
                    raise ValueError(f"{f.name}={v!r} must be two numbers [low, high]") from None
                if not (0 < lo <= hi < math.inf):
                    raise ValueError(f"{f.name}={[lo, hi]!r} is out of range; valid: "
                                     "0 < low <= high < inf")
                s(self, f.name, (lo, hi))
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{f.name}={v!r} is not a finite number")
            s(self, f.name, float(v))
        if not (0 < self.zeta_min < 1):
            raise ValueError(f"zeta_min={self.zeta_min!r} is out of range; valid range: (0, 1)")
        if self.decay_min < 0:
            raise ValueError(f"decay_min={self.decay_min!r} is out of range; valid range: "
                             "[0, inf)")
        if self.k_max <= 0:
            raise ValueError(f"k_max={self.k_max!r} is out of range; valid range: (0, inf)")
        if self.margin < 0:
            raise ValueError(f"margin={self.margin!r} is out of range; valid range: [0, inf)")


def load_swing_limits(path) -> SwingLimits:
    """The :class:`SwingLimits` of a TOML file (a ``[limits]`` table, or its keys at the top
    level); ``None`` gives the defaults. Unknown keys and wrong types are refused naming the file
    and the field.

    Parameters
    ----------
    path : path-like or None

    Returns
    -------
    SwingLimits

    Example
    -------
    >>> load_swing_limits(None).zeta_min
    0.3
    """
    if path is None:
        return SwingLimits()

    data = read_toml(path, "swing limits file")
    if "limits" not in data:
        data = {"limits": data}
    extra = sorted(k for k in data if k != "limits")
    if extra:
        raise SchemaError(f"{path}: table [{extra[0]}] is not known; a swing limits file has "
                          "one table [limits]")
    return build(SwingLimits, data["limits"], source=str(path), path="limits.")


# ----------------------------------------------------------------------------- the model (S4)
def reduced_model(m_l: float, l: float, plant: PlantParams | None = None,
                  gains: Gains | None = None, axis: str = "x"):
    """The synthesis model (S4) of one horizontal axis at hover.

    Parameters
    ----------
    m_l, l : float
        Payload mass [kg] and cable length [m].
    plant : PlantParams, optional
        For m_Q and g (Table 1 by default).
    gains : Gains, optional
        The paper's gains (c1, k1, k3 of ``axis``; Table 3 by default).
    axis : {"x", "y"}

    Returns
    -------
    A : ndarray (5, 5)
        State matrix with the paper's position loop closed, state
        ``(x, x_dot, angle, angle_dot, d_hat)`` (angle = beta on x, alpha on y).
    B : ndarray (5, 1)
        Input matrix of the swing correction u (added to the commanded acceleration).
    C : ndarray (2, 5)
        Picks ``sigma = (angle, angle_dot)``.

    Example
    -------
    >>> A, B, C = reduced_model(1.5, 1.5)
    >>> lam = np.linalg.eigvals(A)
    >>> round(float(max(abs(z.imag) for z in lam if abs(z.imag) > 2)), 3)
    2.465
    """
    plant = plant or PlantParams()
    gains = gains or Gains()
    i = AXES[axis][0]
    c1, k1, k3 = gains.c1[i], gains.k1[i], gains.k3[i]
    g = plant.g
    r = m_l / plant.m_q
    kp, kd = 1.0 + c1 * k1, c1 + k1
    # x_ddot row (S4), then beta_ddot = -(x_ddot + g beta)/l
    xdd = np.array([-kp, -kd, r * g, 0.0, -1.0])
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1] = xdd
    A[2, 3] = 1.0
    A[3] = -(xdd + np.array([0.0, 0.0, g, 0.0, 0.0])) / l
    A[4, 2] = k3 * r * g
    A[4, 4] = -k3
    B = np.array([[0.0], [1.0], [0.0], [-1.0 / l], [0.0]])
    C = np.zeros((2, 5))
    C[0, 2] = 1.0
    C[1, 3] = 1.0
    return A, B, C


def vertices(lim: SwingLimits) -> list:
    """The four (m_L, l) corners of the polytope [kg, m].

    Parameters
    ----------
    lim : SwingLimits

    Returns
    -------
    list of (float, float)
    """
    return [(m, l) for m in lim.m_l_range for l in lim.l_range]


def region_ok(poles, zeta_min: float, decay_min: float, tol: float = 1e-9) -> bool:
    """Whether every pole has ``Re <= -decay_min`` and damping ``>= zeta_min`` (numpy check,
    independent of the LMI).

    Parameters
    ----------
    poles : array of complex
    zeta_min : float
        Least damping.
    decay_min : float
        Least decay rate [1/s].
    tol : float
        Tolerance.

    Returns
    -------
    bool
    """
    p = np.asarray(poles, dtype=complex)
    wn = np.abs(p)
    zeta = np.where(wn > 0, -p.real / np.maximum(wn, 1e-300), 1.0)
    return bool(np.all(p.real <= -decay_min + tol) and np.all(zeta >= zeta_min - tol))


# ----------------------------------------------------------------------------- the LMIs
def _lmi_problem(systems, lim: SwingLimits, lyapunov: str, fb, use=("zeta", "decay", "k_max")):
    import cvxpy as cp

    n = systems[0][0].shape[0]
    nf = len(fb)
    rest = [i for i in range(n) if i not in fb]
    perm = rest + list(fb)  # X = diag(X_1 (rest), X_2 (fed back)): C X = X_2 C
    Y = cp.Variable((1, nf))
    X2 = cp.Variable((nf, nf), symmetric=True)
    shared = lyapunov == "common"
    X1s = [cp.Variable((n - nf, n - nf), symmetric=True)] * len(systems) if shared else \
        [cp.Variable((n - nf, n - nf), symmetric=True) for _ in systems]
    theta = math.acos(lim.zeta_min)
    st, ct = math.sin(theta), math.cos(theta)
    eps = lim.margin
    cons = [X2 >> np.eye(nf)]
    seen = set()
    Cp = np.zeros((nf, n))
    Cp[:, n - nf:] = np.eye(nf)
    for (A, B), X1 in zip(systems, X1s):
        if id(X1) not in seen:
            cons.append(X1 >> eps * np.eye(n - nf))
            seen.add(id(X1))
        Ap, Bp = A[np.ix_(perm, perm)], B[perm]
        Z12 = np.zeros((n - nf, nf))
        X = cp.bmat([[X1, Z12], [Z12.T, X2]])
        AX = Ap @ X - Bp @ Y @ Cp  # A_cl X with B K C X = B Y C (C X = X2 C), Y = K X2
        S = AX + AX.T
        if "decay" in use:
            cons.append(S + 2 * lim.decay_min * X << -eps * np.eye(n))
        if "zeta" in use:
            D = AX - AX.T
            M = cp.bmat([[st * S, ct * D], [-ct * D, st * S]])
            cons.append((M + M.T) / 2 << -eps * np.eye(2 * n))
        else:
            cons.append(S << -eps * np.eye(n))
    t = cp.Variable()
    cons.append(cp.norm(Y, 2) <= t)
    if "k_max" in use:
        cons.append(t <= lim.k_max)
    return cp.Problem(cp.Minimize(t), cons), Y, X2


def _solve(systems, lim, lyapunov, fb, use=("zeta", "decay", "k_max")):
    import cvxpy as cp

    prob, Y, X2 = _lmi_problem(systems, lim, lyapunov, fb, use)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        prob.solve(solver=cp.SCS, eps=1e-9, max_iters=50000)
    if prob.status not in ("optimal", "optimal_inaccurate") or Y.value is None:
        return None, prob.status
    K = Y.value @ np.linalg.inv(X2.value)
    return K.reshape(-1), prob.status


def _closed(A, B, K, fb):
    Kf = np.zeros(A.shape[0])
    Kf[list(fb)] = K
    return A - np.outer(B[:, 0], Kf)


def _margins(systems, K, fb=SWING_FB):
    """Worst case over the systems of (min pole damping, decay rate = -max Re)."""
    zmin, dmin = np.inf, np.inf
    for A, B in systems:
        lam = np.linalg.eigvals(_closed(A, B, K, fb))
        wn = np.abs(lam)
        zmin = min(zmin, float(np.min(np.where(wn > 0, -lam.real / np.maximum(wn, 1e-300),
                                                1.0))))
        dmin = min(dmin, float(-lam.real.max()))
    return zmin, dmin


def _grid_search(systems, lim: SwingLimits, n: int = 81):
    """Maximise the worst-case pole damping over the vertices subject to the decay rate, over
    K = (k_angle, k_rate) with ||K|| <= k_max: a coarse grid, then a finer one around the best.
    Returns (K, zeta_worst, decay_worst, best_zeta_any, best_decay_any)."""
    best, best_z, best_d = None, -np.inf, -np.inf
    lo = np.array([-lim.k_max, -lim.k_max])
    hi = -lo
    for _ in range(3):
        ka, kr = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
        for K in np.column_stack([ka.ravel(), kr.ravel()]):
            if np.hypot(*K) > lim.k_max:
                continue
            z, d = _margins(systems, K)
            best_z = max(best_z, z)
            best_d = max(best_d, d)
            if d >= lim.decay_min and (best is None or z > best[1]):
                best = (K, z, d)
        if best is None:
            break
        step = (hi - lo) / (n - 1)
        lo, hi = best[0] - 2 * step, best[0] + 2 * step
        n = 21
    return best, best_z, best_d


def certify(systems, K, lim: SwingLimits, fb=SWING_FB):
    """The D-stability LMIs (S5)-(S6) for a fixed gain K (convex in X): ``"common"`` if one X
    holds at every vertex (the whole box of the synthesis model is certified), else ``"vertex"``
    if each vertex has its own X (the vertices only), else ``None``. Returns (method, status)."""
    import cvxpy as cp

    theta = math.acos(lim.zeta_min)
    st, ct = math.sin(theta), math.cos(theta)
    n = systems[0][0].shape[0]
    status = None
    for lyap in ("common", "vertex"):
        Xc = cp.Variable((n, n), symmetric=True)
        cons = []
        for A, B in systems:
            X = Xc if lyap == "common" else cp.Variable((n, n), symmetric=True)
            Acl = _closed(A, B, K, fb)
            cons.append(X >> np.eye(n))
            S = Acl @ X + X @ Acl.T
            D = Acl @ X - X @ Acl.T
            cons.append(S + 2 * lim.decay_min * X << -lim.margin * np.eye(n))
            M = cp.bmat([[st * S, ct * D], [-ct * D, st * S]])
            cons.append((M + M.T) / 2 << -lim.margin * np.eye(2 * n))
        prob = cp.Problem(cp.Minimize(0), cons)
        try:
            prob.solve(solver=cp.CLARABEL)
        except cp.SolverError:
            prob.solve(solver=cp.SCS, eps=1e-9, max_iters=50000)
        status = prob.status
        if status == "optimal":
            return lyap, status
    return None, status


def full_state_lmi(systems, lim: SwingLimits):
    """For comparison: the convex state-feedback synthesis of (S5)-(S6) on the four mechanical
    states (x, x_dot, angle, angle_dot; X block-diagonal against d_hat), which also changes the
    paper's position gains. Returns gains or None with the solver status (no k_max bound)."""
    K, status = _solve(systems, lim, "common", [0, 1, 2, 3], ("zeta", "decay"))
    if K is None:
        return {"status": status, "gains": None}
    return {"status": status, "gains": dict(zip(("k_x", "k_x_dot", "k_angle", "k_rate"),
                                                map(float, K))),
            "norm": float(np.linalg.norm(K))}


def synthesise(lim: SwingLimits | None = None, plant: PlantParams | None = None,
               gains: Gains | None = None, axis: str = "x", extra_points=()) -> dict:
    """Swing gains K_s = (k_angle, k_rate) of one axis meeting (S5)-(S6) over the polytope.

    The convex route for this fixed structure (the paper's position gains held, X block-diagonal
    between position and swing states) is infeasible even for plain stability: the Lyapunov
    matrix must couple the vehicle's and the payload's states. So the two gains are found by a
    search that maximises the worst-case pole damping over the four vertices subject to the
    decay rate (numpy eigenvalues, coarse-to-fine grid within ``||K_s|| <= k_max``), and the
    result is certified by the same LMIs with K_s fixed (convex in X): one common X certifies the
    whole box of the synthesis model; per-vertex X's only the vertices.

    Parameters
    ----------
    lim : SwingLimits
    plant : PlantParams
        m_Q, g (m_L and l come from the polytope).
    gains : Gains
        The paper's gains, held fixed.
    axis : {"x", "y"}
    extra_points : sequence of (m_l, l)
        Points of the box added to the four vertices (where the box certificate of the full
        loop failed, :func:`tune_swing`).

    Returns
    -------
    dict
        ``k_angle``, ``k_rate`` (the gains of (S1)), ``method``, ``lyapunov`` ("common" or
        "vertex": the certificate), ``worst_damping``, ``worst_decay_1_per_s``, per vertex the
        synthesis model's closed-loop poles and whether numpy's eigenvalues meet the spec
        (``vertices``), and ``full_state_lmi`` (the convex 4-gain synthesis, for comparison).

    Raises
    ------
    InfeasibleSwingSpec
        With a message naming the binding requirement and the best value reachable.

    Example
    -------
    >>> r = synthesise()
    >>> r["lyapunov"], all(v["meets_spec"] for v in r["vertices"])
    ('vertex', True)
    """
    lim = lim or SwingLimits()
    plant = plant or PlantParams()
    gains = gains or Gains()
    verts = vertices(lim) + [tuple(p) for p in extra_points]
    systems = [reduced_model(m, l, plant, gains, axis)[:2] for m, l in verts]
    best, best_z, best_d = _grid_search(systems, lim)
    where = (f"over m_L in {list(lim.m_l_range)} kg, l in {list(lim.l_range)} m with "
             f"||K_s|| <= k_max = {lim.k_max:g}")
    if best is None:
        raise InfeasibleSwingSpec(
            f"swing spec infeasible on axis {axis}: the binding requirement is the decay rate "
            f"decay_min = {lim.decay_min:g} 1/s (best reachable {best_d:.4g} 1/s {where})")
    K, z, d = best
    if z < lim.zeta_min:
        raise InfeasibleSwingSpec(
            f"swing spec infeasible on axis {axis}: the binding requirement is the damping "
            f"zeta_min = {lim.zeta_min:g} (best worst-case damping {z:.4g} with decay >= "
            f"{lim.decay_min:g} 1/s {where})")
    lyap, status = certify(systems, K, lim)
    if lyap is None:
        raise InfeasibleSwingSpec(
            f"swing spec not certified on axis {axis}: the D-stability LMIs for zeta_min = "
            f"{lim.zeta_min:g}, decay_min = {lim.decay_min:g} 1/s have no solution for the "
            f"gains found (solver status {status}); relax the spec")
    out = {"axis": axis, "angle": AXES[axis][1], "k_angle": float(K[0]), "k_rate": float(K[1]),
           "method": "worst-case damping search (numpy eigenvalues at the vertices), "
                     "certified by the D-stability LMIs with the gains fixed",
           "lyapunov": lyap, "solver_status": status, "worst_damping": z,
           "worst_decay_1_per_s": d, "vertices": [],
           "full_state_lmi": full_state_lmi(systems, lim)}
    # the vertex certificate does not cover the interior: check it by eigenvalues on a grid
    grid = [(m, l) for m in np.linspace(*lim.m_l_range, 9) for l in np.linspace(*lim.l_range, 9)]
    zg, dg = _margins([reduced_model(m, l, plant, gains, axis)[:2] for m, l in grid], K)
    out["interior_grid"] = {"points": len(grid), "worst_damping": zg,
                            "worst_decay_1_per_s": dg,
                            "meets_spec": bool(zg >= lim.zeta_min and dg >= lim.decay_min)}
    for (m, l), (A, B) in zip(verts, systems):
        lam = np.linalg.eigvals(_closed(A, B, K, SWING_FB))
        out["vertices"].append({"m_l": m, "l": l,
                                "poles": [[float(q.real), float(q.imag)] for q in lam],
                                "meets_spec": region_ok(lam, lim.zeta_min, lim.decay_min)})
    return out


# ----------------------------------------------------------------------------- the full loop
def _swing_controller_iosys(ctrl, plant, reference, ks: dict):
    """The paper's controller with (S1) as a ``control.NonlinearIOSystem``: the compiled law of
    :mod:`quadload.controllers` evaluated on a reference whose acceleration feedforward carries
    the swing correction (the law uses xi_d_ddot only as that feedforward and in the printed
    U_bar of the mass law). An implementation of (S1) independent of the controller's, for a
    constant reference (sigma_r = 0): the tests check that the two linearise alike."""
    import control


    _ST = STATE_LAYOUT.at
    _XDD = REF_LAYOUT.at.xi_d_ddot
    P = ctrl.pack(plant)
    tp = reference.pack()
    kx, ky = ks["x"], ks["y"]

    def _eval(t, x, u):
        ref = np.empty(REF_SIZE)
        helix_reference(float(t), tp, ref)
        q = np.asarray(u, dtype=float)
        ref[_XDD] -= kx[0] * q[_ST.beta] + kx[1] * q[_ST.beta_dot]  # x axis
        ref[_XDD + 1] -= ky[0] * q[_ST.alpha] + ky[1] * q[_ST.alpha_dot]  # y axis
        s = np.concatenate([q[:16], np.asarray(x, dtype=float)])
        ds = np.empty(STATE_SIZE)
        aux = np.empty(output_layout(PAPER_DIAGNOSTICS).size)
        builtin_law(0.0, s, ref, P, ds, aux)
        return ds[16:], aux

    return control.nlsys(lambda t, x, u, p: _eval(t, x, u)[0],
                         lambda t, x, u, p: _eval(t, x, u)[1][:6],
                         inputs=Q_NAMES + QD_NAMES, outputs=U_NAMES, states=XC_NAMES,
                         name="controller")


def full_loop_hover(ks: dict, plant: PlantParams, gains: Gains | None = None,
                    thrust_model: str = "commanded"):
    """The full closed loop with (S1) linearised at hover: ``(A, state_names)``.

    ``ks = {"x": (k_angle, k_rate), "y": (k_angle, k_rate)}``. The equilibrium is the paper
    loop's (the correction vanishes with the swing). ``thrust_model``: ``"commanded"`` (the
    plant receives U, as the paper's analysis assumes) or ``"body"`` (|U| along the body z axis,
    so the attitude loop and the command filter sit inside the position loop).

    Parameters
    ----------
    ks : dict
        Swing gains.
    plant : PlantParams
    gains : Gains, optional
    thrust_model : {"commanded", "body"}

    Returns
    -------
    A : ndarray
    state_names : list of str
    """
    import control


    gains = gains or Gains()
    ctrl = make_controller("designed", gains=gains)
    ref = hover_reference()
    xeq = equilibrium(ctrl, plant, ref, thrust_model)
    K = _swing_controller_iosys(ctrl, plant, ref, ks)
    cl = control.interconnect([plant_iosys(plant, thrust_model), K],
                              inplist=F_NAMES, outlist=Q_NAMES + U_NAMES, name="closed_loop")
    lin = control.linearize(cl, xeq, np.zeros(8))
    return np.asarray(lin.A), Q_NAMES + QD_NAMES + XC_NAMES


def verify_full_loop(ks: dict, lim: SwingLimits, plant: PlantParams | None = None,
                     gains: Gains | None = None, points=None,
                     thrust_model: str = "commanded") -> list:
    """Full-loop poles (numpy eigenvalues of the python-control linearisation) at each point.

    Returns per point ``m_l``, ``l``, ``poles`` [[re, im], ...], ``swing_mode`` (the pole
    pair with the largest swing participation: rad/s, damping), ``min_damping`` and
    ``max_real`` over all poles, and ``meets_spec``: every pole with Re <= -decay_min and the
    swing mode's damping >= zeta_min; ``all_poles_in_region`` also asks the sector of every
    pole.

    Parameters
    ----------
    ks : dict
        Swing gains.
    lim : SwingLimits
    plant : PlantParams, optional
    gains : Gains, optional
    points : sequence of (float, float), optional
        (m_L, l) points (default the vertices).
    thrust_model : {"commanded", "body"}

    Returns
    -------
    list of dict
        Per point its poles and whether they meet the spec.
    """

    plant = plant or PlantParams()
    points = vertices(lim) if points is None else points
    out = []
    for m, l in points:
        A, names = full_loop_hover(ks, plant.replace(m_l=m, l=l), gains, thrust_model)
        lam = np.linalg.eigvals(A)
        md = modes(A, names)
        sw = max((q for q in md if q["im"] > 0), key=lambda q: q["swing_participation"])
        wn = np.abs(lam)
        zeta = np.where(wn > 0, -lam.real / np.maximum(wn, 1e-300), 1.0)
        max_re = float(lam.real.max())
        out.append({"m_l": m, "l": l,
                    "poles": [[float(z.real), float(z.imag)] for z in
                              sorted(lam, key=lambda z: (-z.real, z.imag))],
                    "swing_mode": {"wn_rad_s": sw["wn_rad_s"], "damping": sw["zeta"],
                                   "pole": [sw["re"], sw["im"]],
                                   "swing_participation": sw["swing_participation"]},
                    "min_damping": float(zeta.min()), "max_real": max_re,
                    "meets_spec": bool(max_re <= -lim.decay_min + 1e-9
                                       and sw["zeta"] >= lim.zeta_min - 1e-9),
                    "all_poles_in_region": region_ok(lam, lim.zeta_min, lim.decay_min)})
    return out


def tune_swing(lim: SwingLimits | None = None, plant: PlantParams | None = None,
               gains: Gains | None = None, verify: bool = True, extra_points=()) -> dict:
    """The swing design at the vertices (and ``extra_points``) with its verification;
    :func:`analysis.design.swing_box.tune_swing_box` adds the certificate over the box (what
    ``quadload tune --objective swing --json`` reports).

    Returns
    -------
    dict
        ``objective``, ``spec``, ``gains`` ({"x": {"k_angle", "k_rate"}, "y": ...}),
        ``synthesis`` (per axis: lyapunov, solver status, reduced-model poles at the vertices),
        ``vertices`` (the verified full loop: m_l, l, poles, swing_mode, ...), ``verified``
        (whether every vertex meets the spec on the full loop), ``paper`` (the paper's
        controller at the same vertices, swing-mode damping), ``synthesised`` / ``verified_on``
        (what each step covers).

    Parameters
    ----------
    lim : SwingLimits, optional
    plant : PlantParams, optional
    gains : Gains, optional
        The paper's gains (held).
    verify : bool
        Verify on the full loop.
    extra_points : sequence of (float, float)
        (m_L, l) points beside the vertices.
    """
    lim = lim or SwingLimits()
    plant = plant or PlantParams()
    gains = gains or Gains()
    syn = {ax: synthesise(lim, plant, gains, ax, extra_points) for ax in AXES}
    ks = {ax: (syn[ax]["k_angle"], syn[ax]["k_rate"]) for ax in AXES}
    out = {"objective": "swing",
           "spec": {"zeta_min": lim.zeta_min, "decay_min_1_per_s": lim.decay_min,
                    "m_l_range_kg": list(lim.m_l_range), "l_range_m": list(lim.l_range),
                    "k_max": lim.k_max},
           "law": "xi_d_ddot -> xi_d_ddot - (k_angle * angle + k_rate * angle_dot) per axis "
                  "(x: beta, y: alpha), Eq. (S1) of analysis/design/swing.py",
           "gains": {ax: {"angle": syn[ax]["angle"], "k_angle": syn[ax]["k_angle"],
                          "k_rate": syn[ax]["k_rate"]} for ax in AXES},
           "units": {"k_angle": "m/s^2 per rad", "k_rate": "m/s^2 per rad/s"},
           "synthesised": "K_s per axis on the 5-state hover model (S4) (position loop, swing, "
                          "NDO; attitude loop instantaneous) by the D-stability LMIs (S5)-(S6) "
                          "at the polytope's four vertices",
           "synthesis": {ax: {k: syn[ax][k] for k in
                              ("method", "lyapunov", "solver_status", "worst_damping",
                               "worst_decay_1_per_s", "interior_grid", "vertices",
                               "full_state_lmi")} for ax in AXES},
           "paper_gains": gains.to_dict()}
    if verify:
        out["verified_on"] = ("the full 27-state loop linearised at hover (python-control) at "
                              "each vertex, poles by numpy; commanded thrust (the paper's "
                              "analysis), and in body_thrust with |U| along the body z axis "
                              "(attitude loop inside the position loop)")
        out["vertices"] = verify_full_loop(ks, lim, plant, gains)
        for v, b in zip(out["vertices"], verify_full_loop(ks, lim, plant, gains,
                                                          thrust_model="body")):
            v["body_thrust"] = {k: b[k] for k in ("swing_mode", "min_damping", "max_real",
                                                  "meets_spec")}
        out["verified"] = all(v["meets_spec"] for v in out["vertices"])
        out["verified_body_thrust"] = all(v["body_thrust"]["meets_spec"]
                                          for v in out["vertices"])
        zero = {ax: (0.0, 0.0) for ax in AXES}
        out["paper"] = [{"m_l": v["m_l"], "l": v["l"], "swing_mode": v["swing_mode"],
                         "max_real": v["max_real"], "poles": v["poles"]}
                        for v in verify_full_loop(zero, lim, plant, gains)]
    return SwingDesignRecord.of(out)


def gains_toml(out: dict) -> str:
    """The synthesised swing gains as a ``[gains]`` TOML table (with the paper's gains they
    were designed around).

    Parameters
    ----------
    out : dict
        A :func:`tune_swing` result.

    Returns
    -------
    str
    """
    g = out["paper_gains"]
    sp = out["spec"]
    lines = ["# swing-damping gains from `quadload tune --objective swing`",
             f"# spec: zeta >= {sp['zeta_min']:g}, Re <= -{sp['decay_min_1_per_s']:g} 1/s over "
             f"m_L {sp['m_l_range_kg']} kg, l {sp['l_range_m']} m",
             "[gains]"]
    for k, v in g.items():
        if k in ("swing_angle", "swing_rate"):
            continue
        if isinstance(v, (list, tuple)):
            lines.append(f"{k} = [{', '.join(repr(float(x)) for x in v)}]")
        else:
            lines.append(f"{k} = {float(v)!r}")
    gx, gy = out["gains"]["x"], out["gains"]["y"]
    lines.append(f"swing_angle = [{gx['k_angle']!r}, {gy['k_angle']!r}]")
    lines.append(f"swing_rate = [{gx['k_rate']!r}, {gy['k_rate']!r}]")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- report chapter
def damping_map(lim: SwingLimits | None = None, gains: Gains | None = None, n: int = 15,
                plant: PlantParams | None = None):
    """Worst pole damping of the synthesis model (S4) on an n x n grid of (m_L, l), with the
    paper's law (K_s = 0) and with ``gains.swing_*``: ``(m_l, l, zeta_paper, zeta_swing)``."""
    lim = lim or SwingLimits()
    gains = gains or Gains()
    ms = np.linspace(*lim.m_l_range, n)
    ls = np.linspace(*lim.l_range, n)
    zp = np.empty((n, n))
    zs = np.empty((n, n))
    K = np.array([gains.swing_angle[0], gains.swing_rate[0]])
    for i, m in enumerate(ms):
        for j, l in enumerate(ls):
            sy = [reduced_model(m, l, plant, gains, "x")[:2]]
            zp[i, j] = _margins(sy, np.zeros(2))[0]
            zs[i, j] = _margins(sy, K)[0]
    return ms, ls, zp, zs


def _rms_decay(t, y, t1: float, t2: float, span: float) -> float:
    """Decay rate ln(rms(y on [t1, t1+span]) / rms(y on [t2, t2+span])) / (t2 - t1) [1/s]."""
    def rms(a):
        k = (t >= a) & (t < a + span)
        return math.sqrt(float(np.mean(y[k] ** 2)))

    return math.log(rms(t1) / rms(t2)) / (t2 - t1)


def hover_decay(controller: str = "swing_damping", m_l: float = 1.5, l: float = 1.5,
                beta0: float = 0.05, t_final: float = 6.0, dt: float = 1e-3,
                windows=(1.0, 4.0), span: float = 2.0, gains: Gains | None = None) -> dict:
    """Swing decay at hover from an initial swing, nonlinear simulation against the linear one.

    The run starts at the closed loop's hover equilibrium (controller states included) with
    beta = ``beta0``, no wind. The linear prediction is ``expm(A t) dx0`` of the full loop
    linearised at that equilibrium (:func:`full_loop_hover` with the controller's swing gains).
    The decay rate is measured on both as the log-ratio of beta's RMS over two windows of
    ``span`` s starting at ``windows`` (:func:`_rms_decay`), and compared with the swing pole's
    ``-Re``.

    Returns
    -------
    dict
        ``t``, ``beta`` (nonlinear), ``beta_linear``, ``max_dev_rad``,
        ``measured_decay_1_per_s``, ``linear_decay_1_per_s``, ``predicted_decay_1_per_s``
        (the swing pole), ``swing_damping`` (the pole's), and the settings.

    Parameters
    ----------
    controller : str
    m_l : float
        Payload [kg].
    l : float
        Cable [m].
    beta0 : float
        Initial swing [rad].
    t_final : float
        Horizon [s].
    dt : float
        Step [s].
    windows : (float, float)
        Fit window [s].
    span : float
        Plotted span [s].
    gains : Gains, optional
    """
    from scipy.linalg import expm


    gains = gains or Gains()
    plant = PlantParams(m_l=m_l, l=l)
    ref = hover_reference()
    paper = make_controller("designed", gains=gains)
    xeq = equilibrium(paper, plant, ref)  # the swing feedback vanishes there
    ctrl = make_controller(controller, gains=gains)
    q0 = xeq[:8].copy()
    q0[4] += beta0
    r = simulate(ctrl, plant=plant, wind=None, reference=ref, t_final=t_final, dt=dt,
                 q0=q0, qd0=xeq[8:16], xc0=xeq[16:], log_every=10, window=(0.0, t_final))
    if int(r.status[0]) != 1:
        raise RuntimeError(f"hover decay run diverged at {r.t_end[0]:.3g} s ({r.reason(0)})")
    t = r.t
    beta = r.logs[0, :, LOG["q"]][:, 4]
    ks = ({"x": (gains.swing_angle[0], gains.swing_rate[0]),
           "y": (gains.swing_angle[1], gains.swing_rate[1])}
          if controller == "swing_damping" else {"x": (0.0, 0.0), "y": (0.0, 0.0)})
    A, names = full_loop_hover(ks, plant, gains)
    dx0 = np.zeros(A.shape[0])
    dx0[4] = beta0
    h = float(t[1] - t[0])
    step = expm(A * h)
    xs = np.empty((t.size, A.shape[0]))
    xs[0] = dx0
    for k in range(1, t.size):
        xs[k] = step @ xs[k - 1]
    beta_lin = xs[:, 4]
    sw = max((q for q in modes(A, names) if q["im"] > 0), key=lambda q: q["swing_participation"])
    t1, t2 = windows
    return {"controller": controller, "m_l": m_l, "l": l, "beta0_rad": beta0, "dt_s": dt,
            "t": t, "beta": beta, "beta_linear": beta_lin,
            "max_dev_rad": float(np.max(np.abs(beta - beta_lin))),
            "measured_decay_1_per_s": _rms_decay(t, beta, t1, t2, span),
            "linear_decay_1_per_s": _rms_decay(t, beta_lin, t1, t2, span),
            "predicted_decay_1_per_s": -sw["re"], "swing_damping": sw["zeta"],
            "swing_rad_s": sw["wn_rad_s"]}
