"""Invariant-ellipsoid (LMI) bound on the corrected per-axis error model, applied to a run.

Error model (derived in :mod:`analysis.lyapunov`, module docstring; checked against simulation
in ``tests/test_bounds.py``). Per translational axis i, with ``x = (e1, e2, d_tilde)``,
``m = m_Q + m_L`` and ``phi = W + l a`` (the bracket of Eq. 18 plus l a):

``e1' = -c1 e1 + e2``, ``e2' = -e1 - k1 e2 - d_tilde + w_m``,
``d_tilde' = -k3 d_tilde + d_dot + k3 w_m``,
``w_m = m_tilde phi_i / m + m_L l (a_t - a_c)_i / m``,

where the second part of w_m is the payload-acceleration mismatch: the controller builds U with
the *predicted* a_c (swing equation at the commanded acceleration, Eq. (6)), the plant moves with
the true a_t, so ``U - m_L l a_t = m W - m_tilde phi + m_L l (a_c - a_t)``. It enters like the
mass term (gain 1 in e2', k3 in d_tilde'); it vanishes at hover and at constant swing, not on
the helix. a_t is recomputed from the logged q, qd, U, F_w (Eq. (5)/(6), :func:`accel_mismatch`).

and per attitude axis (no mass input) ``x = (e1, e2, d_tilde_eta)`` with c2, k2, k4. So
``x' = A x + B w``, ``w = (d_dot, w_m)``, ``|w_j| <= w_j,max``.

Certificate. Scale the inputs to ``|v_j| <= 1`` (``B_s = B diag(w_max)``). If P > 0, alpha > 0
and mu_j >= 0 with ``sum mu_j = 1`` satisfy

``[[A'P + PA + alpha P, P B_s], [B_s'P, -alpha diag(mu)]] <= 0``            (LMI)

then for V = x'Px, ``V' = [x; v]' [[A'P + PA, P B_s], [B_s'P, 0]] [x; v]
<= -alpha V + alpha sum mu_j v_j^2 <= -alpha (V - 1)``, so
``V(t) <= 1 + (V(0) - 1)_+ e^(-alpha t)`` and ``|x(t)|^2 <= V(t)/lambda_min(P)``: the
ellipsoid x'Px <= 1 is invariant and attracts every trajectory. ``lambda_min(P)`` is maximised
by an SDP at each alpha of a grid (cvxpy, CLARABEL); the certificate is re-checked by
eigenvalues after substitution. The bound is *certified* only for inputs within the stated
bounds; here they are taken from the run it is applied to (after-the-fact): ``d_dot`` from the
run's own wind draws at its step (per-axis sup of the increments over dt; with white-noise-
driven filters this is a property of the step, not of the wind) and ``w_m`` from the logged
m_tilde, the recomputed phi and the recomputed a_t - a_c.

Reachable peak (tightness). For ``|w_j| <= w_j,max`` the largest reachable |x_k| is exactly
``sum_j w_j,max ||e_k' e^(At) b_j||_1`` (the L1 norm of the impulse response, attained by
w_j = w_max sign(...) of the time-reversed response), so
``max_k (that)^2 <= sup |x|^2 <= LMI bound``: :func:`reachable_peak` computes the left side.
"""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np
from scipy import linalg, optimize

from .premises import certificate_verdict, run_premises

__all__ = ["axis_system", "lmi_ellipsoid", "reachable_peak", "lmi_check", "axis_states",
           "accel_mismatch", "l1_peak_bound", "free_response", "lmi_envelope",
           "axis_certificate"]

XI_AXES = ("x", "y", "z")
ETA_AXES = ("phi", "theta", "psi")


def axis_system(c: float, k: float, ko: float, mass_input: bool = True):
    """(A, B) of one axis of the corrected error model; B columns ``(d_dot, w_m)`` or
    ``(d_dot,)`` without the mass input (attitude axes).

    Example
    -------
    >>> A, B = axis_system(1.0, 1.0, 20.0)
    >>> B[:, 1].tolist()
    [0.0, 1.0, 20.0]
    """
    A = np.array([[-c, 1.0, 0.0], [-1.0, -k, -1.0], [0.0, 0.0, -ko]])
    cols = [[0.0, 0.0, 1.0]] + ([[0.0, 1.0, ko]] if mass_input else [])
    return A, np.array(cols).T


def lmi_ellipsoid(A, B, w_max, alphas=None, refine: bool = True) -> dict:
    """Best invariant ellipsoid for ``x' = A x + B w``, ``|w_j| <= w_max[j]`` (module docstring).

    Returns
    -------
    dict
        ``bound`` (ultimate bound on |x|^2, 1/lambda_min(P) in the unscaled units), ``P``
        (scaled so that the ellipsoid is x'Px <= 1 in the original units), ``alpha``,
        ``lmi_max_eig`` (<= ~0 after substitution). ``bound = 0`` without inputs. alpha: best
        of a 20-point geometric grid on (0, 2 decay rate), refined (``refine``) by a bounded
        golden-section search between its grid neighbours.
    """
    A = np.asarray(A, float)
    w_max = np.asarray(w_max, float)
    keep = w_max > 0
    if not keep.any():
        return {"bound": 0.0, "P": None, "alpha": None, "lmi_max_eig": None}
    Bs = np.asarray(B, float)[:, keep] * w_max[keep]
    sc = float(np.abs(Bs).max())
    Bn = Bs / sc  # x scales with sc: solve for x/sc, scale back
    n, nw = A.shape[0], Bn.shape[1]
    lam_A = np.linalg.eigvals(A).real
    if lam_A.max() >= 0:
        return {"bound": math.inf, "P": None, "alpha": None, "lmi_max_eig": None}
    amax = 2 * float(-lam_A.max())
    alphas = np.geomspace(1e-3 * amax, 0.999 * amax, 20) if alphas is None else alphas
    # one parametrised problem (DPP): compiled once, re-solved for each alpha
    P = cp.Variable((n, n), symmetric=True)
    mu = cp.Variable(nw, nonneg=True)
    t = cp.Variable()
    alp = cp.Parameter(nonneg=True)
    aP = cp.Variable((n, n), symmetric=True)  # alpha P, tied to P by an affine-in-P equality
    Mx = cp.bmat([[A.T @ P + P @ A + aP, P @ Bn], [Bn.T @ P, -cp.diag(alp * mu)]])
    prob = cp.Problem(cp.Maximize(t), [0.5 * (Mx + Mx.T) << 0, P >> t * np.eye(n),
                                       cp.sum(mu) == 1, aP == alp * P])

    def solve(al):
        alp.value = float(al)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                prob.solve(solver=cp.CLARABEL)
            except cp.error.SolverError:
                return None
        if prob.status not in ("optimal", "optimal_inaccurate") or P.value is None:
            return None
        Pv = 0.5 * (P.value + P.value.T)
        muv = np.maximum(mu.value, 0.0)
        # substitute back: keep only certificates that hold as numbers
        Mv = np.block([[A.T @ Pv + Pv @ A + al * Pv, Pv @ Bn], [Bn.T @ Pv, -al * np.diag(muv)]])
        lmax = float(np.linalg.eigvalsh(0.5 * (Mv + Mv.T)).max())
        lam_p = float(np.linalg.eigvalsh(Pv).min())
        if lam_p <= 0 or muv.sum() > 1 + 1e-7 or lmax > 1e-7 * max(1.0, np.abs(Mv).max()):
            return None
        return (lam_p, float(al), Pv, lmax)

    found = [r for r in (solve(al) for al in alphas) if r is not None]
    best = max(found, key=lambda r: r[0]) if found else None
    if best is not None and refine and len(alphas) > 2:
        # lambda_min(P*(alpha)) is quasi-concave in alpha: refine between the grid neighbours
        # of the best grid point (golden section on log alpha)
        grid = np.sort(np.asarray(alphas, float))
        k = int(np.searchsorted(grid, best[1]))
        lo, hi = math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, len(grid) - 1)])
        cache = {}

        def neg(la):
            r = solve(math.exp(la))
            cache[la] = r
            return -r[0] if r is not None else 0.0

        optimize.minimize_scalar(neg, bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-3, "maxiter": 25})
        for r in cache.values():
            if r is not None and r[0] > best[0]:
                best = r
    if best is None:
        return {"bound": math.inf, "P": None, "alpha": None, "lmi_max_eig": None}
    lam_p, al, Pv, lmax = best
    # certificate slack: the LMI holds to lmax; absorb it by a relative margin on the bound
    margin = 1.0 + 1e-6
    return {"bound": margin * sc**2 / lam_p, "P": (Pv / sc**2).tolist(), "alpha": al,
            "lmi_max_eig": lmax}


def reachable_peak(A, B, w_max, t_max: float | None = None, n: int = 4001,
                   n_dir: int = 64, seed: int = 0) -> float:
    """``max_c (sum_j w_j ||c' e^(At) b_j||_1)^2`` over unit directions c (the coordinate axes
    and ``n_dir`` seeded random ones): the square of the largest reachable c'x under
    ``|w_j| <= w_max[j]`` from x(0) = 0, hence a lower bound of sup |x|^2 and of any valid bound
    on it; by trapezoidal quadrature of the impulse response on [0, t_max]."""
    A = np.asarray(A, float)
    B = np.asarray(B, float) * np.asarray(w_max, float)
    decay = -np.linalg.eigvals(A).real.max()
    t_max = 40.0 / decay if t_max is None else t_max
    X, w = _impulse(A, B, t_max, n)
    dirs = np.random.default_rng(seed).normal(size=(n_dir, A.shape[0]))
    dirs = np.vstack([np.eye(A.shape[0]), dirs / np.linalg.norm(dirs, axis=1, keepdims=True)])
    resp = np.abs(np.einsum("dk,tkj->tdj", dirs, X))  # (n, n_dir, n_inputs)
    l1 = np.tensordot(w, resp, axes=(0, 0)).sum(axis=1)
    return float(np.max(l1) ** 2)


def accel_mismatch(res, i: int, plant, ctrl) -> np.ndarray:
    """``l (a_t - a_c)`` (N, 3) along run i: the payload's true relative acceleration (Eq. (6)'s
    a from the swing accelerations of Eq. (5)/(6), recomputed from the logged q, qd, thrust and
    wind force, with the logged m_L(t)) minus the controller's predicted one.

    The controller's ``l a_c`` follows from its logged outputs: ``U = (m_Q + m_hat) W +
    m_hat l a_c`` and ``phi = W + l a_c`` (:func:`analysis.lyapunov.true_regressor`) give
    ``l a_c = ((m_Q + m_hat) phi - U)/m_Q`` (without thrust saturation).
    """
    from quadload.dynamics import payload_accel, plant_accel

    from .lyapunov import true_regressor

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


def _impulse(A, B, t_max, n):
    """Impulse response ``e^(At) B`` (n, nx, nu) on an n-point grid of [0, t_max] and the
    trapezoidal weights of that grid."""
    t = np.linspace(0.0, t_max, n)
    h = t[1] - t[0]
    Phi = linalg.expm(A * h)
    X = np.empty((n,) + B.shape)
    X[0] = B
    for i in range(1, n):
        X[i] = Phi @ X[i - 1]
    w = np.full(n, h)
    w[0] = w[-1] = h / 2
    return X, w


def lmi_envelope(cert: dict, x0, t) -> tuple:
    """Bound on |x(t)|^2 from the LMI certificate for a start x0 (module docstring):
    ``bound (1 + (V(0) - 1)_+ e^(-alpha t))`` with ``V(0) = x0'P x0`` (P scaled so that the
    ellipsoid is V <= 1); returns (envelope over t, V(0)).

    Example
    -------
    >>> c = lmi_ellipsoid(np.array([[-2.0]]), np.array([[1.0]]), [3.0])
    >>> env, v0 = lmi_envelope(c, np.array([0.0]), np.array([0.0, 1.0]))
    >>> bool(np.allclose(env, c["bound"]))
    True
    """
    Pm = np.asarray(cert["P"])
    x0 = np.asarray(x0, float)
    v0 = float(x0 @ Pm @ x0)
    t = np.asarray(t, float)
    return cert["bound"] * (1 + max(v0 - 1, 0.0) * np.exp(-cert["alpha"] * t)), v0


def _held_sums(A, b, dt, t_max):
    """``dt sup_tau sum_{n >= 0} |e_k' e^(A (tau + n dt)) b|`` per component k: the worst peak of
    x' = A x + b u for an impulse train u = sum_n u_n delta(t - n dt), |u_n| <= 1 (the jumps of a
    signal held over each step of dt, divided by dt).

    For a component whose row of A is diagonal (h_k = b_k e^(A_kk s), monotone) it is exactly
    the left Riemann sum ``|b_k| dt / (1 - e^(A_kk dt))`` (tau = 0). Otherwise the left sum
    S_k plus ``dt ||e_k' e^(As) A b||_1`` (``|h(tau + n dt)| <= |h(n dt)| + int_cell |h'|``),
    the derivative's L1 norm by a trapezoid on 8001 points.
    """
    n = int(math.ceil(t_max / dt)) + 1
    Phi = linalg.expm(A * dt)
    out = np.zeros(A.shape[0])
    # the terms Phi^n b in blocks of Phi^0..Phi^(blk-1) applied to Phi^(done) b
    v = np.asarray(b, float).copy()
    blk = min(n, 4096)
    powers = np.empty((blk, A.shape[0], A.shape[0]))
    powers[0] = np.eye(A.shape[0])
    for j in range(1, blk):
        powers[j] = Phi @ powers[j - 1]
    PhiB = powers[-1] @ Phi
    done = 0
    while done < n:
        m = min(blk, n - done)
        out += np.abs(powers[:m] @ v).sum(axis=0)
        v = PhiB @ v
        done += m
    out *= dt
    X, w = _impulse(A, (A @ b)[:, None], t_max, 8001)
    deriv = np.tensordot(w, np.abs(X[:, :, 0]), axes=(0, 0))
    for k in range(A.shape[0]):
        if np.count_nonzero(np.delete(A[k], k)) == 0:
            continue  # monotone: the left sum is the supremum
        out[k] += dt * deriv[k]
    return out


def l1_peak_bound(A, B, w_max, t_max: float | None = None, n: int = 8001,
                  held: dict | None = None) -> dict:
    """Per-component peak bound of ``x' = A x + B w``, ``|w_j| <= w_max[j]``, from x(0) = 0:

    ``sup_t |x_k(t)| <= p_k = sum_j w_max[j] ||e_k' e^(At) b_j||_1``, hence
    ``sup_t |x(t)|^2 <= sum_k p_k^2``. Each p_k is attained (w_j = w_max sign of the
    time-reversed response), so the bound is exact per component and loose on |x|^2 only by the
    components peaking at different times (within ~1.1x of :func:`reachable_peak` on the axis
    models). The L1 norms are trapezoidal quadratures on [0, t_max] (default 40/decay, tail
    < e^-40), inflated by 1e-3 to cover the quadrature error of |h| at its sign changes.

    ``held = {j: dt}``: input j is the rate of a signal held over each step of dt (the
    simulator's wind: d jumps by at most w_max[j] dt at each step, so w_j is an impulse train).
    Its worst case is then the left Riemann sum of |h| (:func:`_held_sums`), not the integral:
    ``k dt / (1 - e^(-k dt))`` times the continuous L1 norm for a first-order component
    (1.010 at k dt = 0.02), and no inflation is needed.

    Returns
    -------
    dict
        ``peaks`` (p_k per component), ``bound`` (sum p_k^2), ``held_factor`` (per held input,
        for each first-order component the held sum over the exact continuous L1 norm; None
        for the others).

    Example
    -------
    >>> r = l1_peak_bound(np.array([[-2.0]]), np.array([[1.0]]), [3.0])
    >>> round(r["peaks"][0], 2)  # |x| <= 3/2
    1.5
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float) * np.asarray(w_max, float)
    held = held or {}
    decay = -np.linalg.eigvals(A).real.max()
    if decay <= 0:
        return {"peaks": [math.inf] * A.shape[0], "bound": math.inf, "held_factor": {}}
    t_max = 40.0 / decay if t_max is None else t_max
    X, w = _impulse(A, B, t_max, n)
    cont = np.tensordot(w, np.abs(X), axes=(0, 0))  # (nx, nu) continuous L1 norms
    peaks = np.zeros(A.shape[0])
    factors = {}
    for j in range(B.shape[1]):
        if j in held and np.any(B[:, j]):
            hs = _held_sums(A, B[:, j], float(held[j]), t_max)
            peaks += hs
            # against the exact continuous L1 norm |b_k|/|A_kk| of a first-order component
            factors[j] = [float(hs[k] * abs(A[k, k]) / abs(B[k, j]))
                          if B[k, j] and np.count_nonzero(np.delete(A[k], k)) == 0 else None
                          for k in range(A.shape[0])]
        else:
            peaks += (1.0 + 1e-3) * cont[:, j]
    return {"peaks": peaks.tolist(), "bound": float(np.sum(peaks**2)), "held_factor": factors}


def free_response(A, x0, t) -> np.ndarray:
    """``e^(A (t - t_0)) x0`` on the logged times t (N, nx), stepping one expm per distinct step."""
    t = np.asarray(t, float)
    out = np.empty((t.size, len(x0)))
    out[0] = x0
    dts = np.diff(t)
    if dts.size and np.allclose(dts, dts[0], rtol=1e-9, atol=0):
        Phi = linalg.expm(np.asarray(A, float) * dts[0])
        for i in range(1, t.size):
            out[i] = Phi @ out[i - 1]
    else:
        for i in range(1, t.size):
            out[i] = linalg.expm(np.asarray(A, float) * (t[i] - t[0])) @ x0
    return out


def axis_states(res, i: int, plant, ctrl) -> dict:
    """Per axis the error-model state ``x(t) = (e1, e2, d_tilde)`` (N, 3) of run i, and the mass
    input ``w_m(t) = m_tilde phi_i/m + m_L l (a_t - a_c)_i/m`` (N,) of the translational axes
    (module docstring; ``w_mass`` and ``w_accel`` are its two parts)."""
    from .lyapunov import true_regressor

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


def _rate_bounds(run, i: int, plant) -> tuple:
    """Per-axis sup |d_dot| of run i at its step: the same wind draws as the simulator (seed,
    dt) and d = F_w/(m_Q + m_L(t)) with the schedule's masses."""
    from quadload.wind import generate, wind_force

    sc = run.scenario
    res = run.result
    if sc.wind is None or sc.wind.w20 == 0:  # no turbulence: d constant between switches
        return np.zeros(3), np.zeros(3)
    n = int(round(res.meta["t_final"] / sc.dt)) + 1
    t = np.arange(n) * sc.dt
    fw = wind_force(generate(sc.wind, n, sc.dt, res.seeds[i]), sc.wind)
    m = plant.m_q + sc.mass_schedule.at(t)
    d_xi = fw[:, :3] / m[:, None]
    d_eta = fw[:, 5:8] / np.asarray(plant.inertia)
    return (np.abs(np.diff(d_xi, axis=0)).max(axis=0) / sc.dt,
            np.abs(np.diff(d_eta, axis=0)).max(axis=0) / sc.dt)


def axis_certificate(A, B, w_max, x, t, held: dict | None = None) -> dict:
    """The L1 peak bound (primary) and the LMI ellipsoid (cross-check) of ``x' = A x + B w``,
    ``|w_j| <= w_max[j]``, against a logged trajectory ``x(t)`` (N, n) of that system.

    ``l1_bound`` is ``max_t sum_k (|(e^(A t) x0)_k| + p_k)^2`` (:func:`l1_peak_bound`),
    ``bound`` the LMI's ``ultimate_bound (1 + (V(0) - 1)_+ e^(-alpha t))`` over the run (without
    inputs the Lyapunov decay of x(0)); ``l1_holds``/``lmi_holds`` ask |x(t)|^2 <= each at every
    logged t, ``holds`` both; ``simulated_peak`` is max_t |x(t)|^2, ``reachable_peak`` the
    reachable sup of the model under the input bounds (:func:`reachable_peak`, a lower bound of
    every valid bound).
    """
    wmax = [float(v) for v in w_max]
    cert = lmi_ellipsoid(A, B, wmax)
    x = np.asarray(x, float)
    t = np.asarray(t, float)
    x2 = np.sum(x**2, axis=1)
    peak = float(np.nanmax(x2))
    if cert["P"] is None and cert["bound"] == 0.0:
        # no input: x decays; Lyapunov A'P + PA = -I gives V' <= -V/lambda_max(P), so
        # |x(t)|^2 <= (x0'P x0/lambda_min(P)) e^(-t/lambda_max(P))
        Pl = linalg.solve_continuous_lyapunov(A.T, -np.eye(A.shape[0]))
        lp = np.linalg.eigvalsh(Pl)
        v0 = float(x[0] @ Pl @ x[0])
        env = v0 / lp[0] * np.exp(-(t - t[0]) / lp[-1])
        holds = bool(np.all(x2 <= env * (1 + 1e-6) + 1e-12))
    elif cert["P"] is None:
        holds, env, v0 = False, None, None
    else:
        env, v0 = lmi_envelope(cert, x[0], t - t[0])
        holds = bool(np.all(x2 <= env * (1 + 1e-9) + 1e-15))
    bound_run = float(np.max(env)) if env is not None else math.inf
    # the per-component L1 bound (primary): |x_k(t)| <= |(e^(At) x0)_k| + p_k
    l1 = l1_peak_bound(A, B, wmax, held=held)
    free = np.abs(free_response(A, x[0], t - t[0]))
    env1 = np.sum((free + np.asarray(l1["peaks"])) ** 2, axis=1)
    l1_run = float(np.max(env1))
    l1_holds = bool(np.all(x2 <= env1 * (1 + 1e-9) + 1e-15))
    lmi_holds = bool(holds and peak <= bound_run * (1 + 1e-9) + 1e-12)
    return {"bound": bound_run, "ultimate_bound": cert["bound"],
            "l1_bound": l1_run, "l1_ultimate_bound": l1["bound"],
            "l1_peaks": l1["peaks"], "l1_holds": l1_holds, "lmi_holds": lmi_holds,
            "simulated_peak": peak, "holds": bool(lmi_holds and l1_holds),
            "V0": v0, "alpha": cert["alpha"],
            "reachable_peak": reachable_peak(A, B, wmax) if cert["P"] is not None else 0.0}


def lmi_check(run, i: int, ctrl, plant, E_xi=None, E_eta=None, W=None, only=None) -> dict:
    """The L1 peak bound (primary) and the LMI bound (cross-check) of each axis against the
    simulated peak of the same quantity |x|^2.

    ``l1_bound`` per axis is ``max_t sum_k (|(e^(A t) x0)_k| + p_k)^2`` (:func:`l1_peak_bound`;
    ``l1_holds`` asks |x(t)|^2 <= the bracket at every logged t); ``bound`` is the LMI's.

    Inputs default to the run's own (after-the-fact): ``E_xi``/``E_eta`` per axis from
    :func:`_rate_bounds`, ``W`` per translational axis = sup_t |w_m(t)|. ``simulated_peak`` is
    max_t |x(t)|^2 over the run. The bound at time t is the ultimate bound times
    ``1 + (V(0) - 1)_+ e^(-alpha t)`` (the transient of an initial state outside the ellipsoid;
    without inputs the Lyapunov decay of x(0)); ``holds`` asks |x(t)|^2 <= that at every logged
    t; ``bound`` is its largest value over the run, ``ultimate_bound`` its limit. ``holds``
    per axis is both (``l1_holds``, ``lmi_holds``). ``only``: the axes to compute (default all
    six; :func:`analysis.swing_bounds.swing_check` computes x and y with its own model).
    """
    from quadload.simulate import STATUS

    res = run.result
    if int(res.status[i]) != 1:
        return {"holds": None, "status": f"diverged at t = {res.t_end[i]:.4g} s "
                                         f"({STATUS[int(res.status[i])]})", "axes": {}}
    st = axis_states(res, i, plant, ctrl)
    if E_xi is None or E_eta is None:
        exi, eeta = _rate_bounds(run, i, plant)
        E_xi = exi if E_xi is None else E_xi
        E_eta = eeta if E_eta is None else E_eta
    g = ctrl.gains
    t = st["t"]
    axes = {}
    for j, ax in enumerate(XI_AXES + ETA_AXES):
        if only is not None and ax not in only:
            continue
        a = st["axes"][ax]
        if j < 3:
            Wj = float(np.nanmax(np.abs(a["w_m"]))) if W is None else float(W[j])
            A, B = axis_system(g.c1[j], g.k1[j], g.k3[j], True)
            wmax = [float(E_xi[j]), Wj]
        else:
            jj = j - 3
            A, B = axis_system(g.c2[jj], g.k2[jj], g.k4[jj], False)
            wmax = [float(E_eta[jj])]
        # the wind is held over each step: its rate input (column 0) is an impulse train
        axes[ax] = axis_certificate(A, B, wmax, a["x"], t, held={0: run.scenario.dt})
        axes[ax]["inputs"] = {"d_dot_max": wmax[0], **({"w_m_max": wmax[1]} if j < 3 else {})}
    tm = run.result.meta.get("thrust_model", getattr(run.scenario, "thrust_model", "commanded"))
    from .lyapunov import assumption4

    a4 = assumption4(run.scenario.wind)
    wa = max((float(np.nanmax(np.abs(st["axes"][ax]["w_accel"]))) for ax in XI_AXES),
             default=0.0)
    prem = run_premises(run, i, plant, a4, {"holds": True, "value": wa, "threshold": None},
                        accel_required=False)
    pv = certificate_verdict(prem)
    label = ("after-the-fact, for inputs within the stated per-axis bounds (taken from this "
             "run)" + ("" if a4["holds"] else "; Assumption 4 fails (Dryden filters of "
                       "relative degree 1): sup|d_dot| is a property of the step dt, so this "
                       "is a bound for this run's sampled inputs, not a certificate for the "
                       "wind model"))
    return {"holds": all(v["holds"] for v in axes.values()), "status": "finished",
            "primary": "l1_bound",
            "primary_note": "per-component L1 (impulse-response) peak bound, exact per "
                            "component for peak-bounded inputs held over each step (the "
                            "simulator's zero-order hold); the LMI ellipsoid ('bound') is "
                            "a cross-check (looser: an ellipsoid around a box-like set)",
            "model_applies": tm == "commanded",
            "model_note": "the error model takes the commanded thrust U as applied (Eq. 6 as "
                          "the paper uses it); with the body thrust model the attitude lag "
                          "enters the translation and the bound is not certified"
                          if tm != "commanded" else "commanded thrust model: the error model "
                                                    "is exact up to the held wind",
            "quantity": "|(e1, e2, d_tilde)|^2 per axis (the axis's part of Theorem 1's e)",
            "certified_for": label,
            "premises": prem, "certified": pv["certified"], "verdict": pv["text"],
            "axes": axes}
