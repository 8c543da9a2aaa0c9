"""The hover swing damping of the full loop certified over the continuum of the payload box
(m_L in [m_lo, m_hi] kg, l in [l_lo, l_hi] m), not at its vertices.

The model of the box
--------------------
The full 27-state loop linearised at hover (:func:`analysis.design.swing.full_loop_hover`) is affine
in 1/l at fixed m_L and affine in (m_L, 1/(m_Q + m_L)) at fixed l (checked on the grid the
identification is validated on). So with ``u = 1/(m_Q + m_L)`` and ``i = 1/l``

``A(m, u, i) = A0 + m A_m + u A_u + i A_i + m i A_mi + u i A_ui``,               (B1)

six matrices identified from the linearisation at six points (m in {lo, mid, hi}, i in
{lo, hi}) and validated at six others, all in the coordinates of one diagonal similarity
(balancing at the box's middle point; eigenvalues unchanged, the fast states' large entries
scaled down); the largest validation residual ``r_fit`` (spectral norm, those coordinates),
times 10, is carried as a perturbation everywhere (the certificate's premise: the
linearisation is (B1) up to that residual; it is the finite-difference noise of
python-control's linearisation, ~1e-9 relative).

The bound between grid points
-----------------------------
On a cell [m_a, m_b] x [i_a, i_b] with centre p_c, (B1) gives ``A(p) - A(p_c) = sum_j d_j B_j``
with five fixed matrices B_j and |d_j| <= h_j: d_m, d_i the offsets, d_m d_i, d_u d_i, and
the curvature ``e_u = u - u_c - u'(m_c) d_m`` (|e_u| <= h_m^2/(m_Q + m_a)^3), so that m and u
move together as they do on the box (treating them as independent is 100x looser). The B_j are
of rank 2-5: ``d_j B_j = U_j D_j V_j^T`` (D_j diagonal, |D_j| <= 1), the dropped singular
values and 10 r_fit an unstructured remainder r. z is no eigenvalue of any A(p) of the cell
where the block-norm matrix ``N_jk = ||V_j^T R(z) U_k||`` (R(z) = (zI - A_c)^-1, the
remainder a last block) has spectral radius below 1 (det(I - R U D V^T) = det(I - D V^T R U);
small gain in the block max-norm weighted by N's Perron vector). Around each swing pole
lambda_s of A_c a circle of radius rho on which
this holds (sampled, made rigorous between the samples by the resolvent identity) holds no
eigenvalue of any A(p) of the cell on it, so the number of eigenvalues inside it is constant
over the (connected) cell: those of A_c inside it, the swing poles.
Hence every swing pole of the cell has damping at least that of the circle's extreme ray,
``cos(theta_s + asin(rho/|lambda_s|))`` (theta_s = arccos zeta_s). Cells whose bound is loose
(below the target damping) or fails are split in four, up to ``max_depth``.

The swing poles are the two upper-half-plane poles of largest swing participation
(:func:`analysis.linear.loops.modes`): one per horizontal axis.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg

from analysis.design.swing import (
    InfeasibleSwingSpec,
    SwingLimits,
    full_loop_hover,
    tune_swing,
)
from analysis.linear.loops import modes
from quadload.params import Gains, PlantParams

__all__ = ["identify_box_model", "box_certificate", "swing_damping_at", "tune_swing_box",
           "METHOD"]

METHOD = ("structured small-gain bound per cell of the (m_L, 1/l) grid: the full loop's hover "
          "linearisation is multi-affine in (m_L, 1/(m_Q + m_L), 1/l) (identified from the "
          "linearisation, residual carried); a circle around each swing pole on which "
          "||V^T (zI - A_c)^-1 U|| < 1 for the cell's low-rank perturbation U D V^T keeps the "
          "pole inside it for every point of the cell; cells split adaptively where the bound "
          "is below the target")


def _basis(m, u, i):
    return np.array([1.0, m, u, i, m * i, u * i])


def _full(ks, plant, gains, m, l):
    A, names = full_loop_hover(ks, plant.replace(m_l=float(m), l=float(l)), gains)
    return np.asarray(A, float), names


def identify_box_model(ks: dict, lim, plant, gains) -> dict:
    """The six matrices of (B1) from the linearisation at six points, and the validation
    residual at six others.

    Parameters
    ----------
    ks : dict
        ``{"x": (k_angle, k_rate), "y": (...)}``.
    lim : SwingLimits
        Its ``m_l_range``, ``l_range`` define the box.
    plant : PlantParams
    gains : Gains

    Returns
    -------
    dict
        ``coef`` (6, n, n), ``names``, ``r_fit`` (largest spectral-norm residual),
        ``r_fit_rel`` (relative to ||A||), ``m_q``.
    """
    (m0, m1), (l0, l1) = lim.m_l_range, lim.l_range
    i0, i1 = 1 / l1, 1 / l0
    mq = plant.m_q
    pts = [(m, i) for m in (m0, 0.5 * (m0 + m1), m1) for i in (i0, i1)]
    mats, names = [], None
    for m, i in pts:
        A, names = _full(ks, plant, gains, m, 1 / i)
        mats.append(A)
    F = np.array([_basis(m, 1 / (mq + m), i) for m, i in pts])
    coef = np.tensordot(np.linalg.inv(F), np.array(mats), axes=(1, 0))
    # one diagonal similarity for the whole box (balancing at the middle point): eigenvalues
    # unchanged, the fast states' large entries scaled down
    mm, im = 0.5 * (m0 + m1), 0.5 * (i0 + i1)
    _, T = linalg.matrix_balance(np.tensordot(_basis(mm, 1 / (mq + mm), im), coef,
                                              axes=(0, 0)), permute=False)
    t = np.diag(T)
    coef = coef / t[None, :, None] * t[None, None, :]
    val = [(m0 + f * (m1 - m0), i0 + g * (i1 - i0))
           for f, g in ((0.13, 0.71), (0.37, 0.22), (0.61, 0.93), (0.88, 0.45), (0.05, 0.05),
                        (0.97, 0.6))]
    r, scale = 0.0, 0.0
    for m, i in val:
        A, _ = _full(ks, plant, gains, m, 1 / i)
        A = A / t[:, None] * t[None, :]
        Am = np.tensordot(_basis(m, 1 / (mq + m), i), coef, axes=(0, 0))
        r = max(r, float(np.linalg.norm(A - Am, 2)))
        scale = max(scale, float(np.linalg.norm(A, 2)))
    return {"coef": coef, "names": names, "r_fit": r, "r_fit_rel": r / scale, "m_q": mq,
            "scaling": t,
            "validation_points": [{"m_l": m, "l": 1 / i} for m, i in val]}


def _model(mod, m, u, i):
    return np.tensordot(_basis(m, u, i), mod["coef"], axes=(0, 0))


def _swing_poles(A, names):

    md = [q for q in modes(A, names) if q["im"] > 0]
    md.sort(key=lambda q: -q["swing_participation"])
    return [complex(q["re"], q["im"]) for q in md[:2]]


def swing_damping_at(ks: dict, plant, gains, m_l: float, l: float) -> float:
    """The least damping of the two swing poles of the full loop at hover at (m_L, l),
    from the linearisation itself (not the identified model).

    Parameters
    ----------
    ks : dict
        Swing gains.
    plant : PlantParams
    gains : Gains
    m_l : float
        Payload [kg].
    l : float
        Cable [m].

    Returns
    -------
    float
    """
    A, names = _full(ks, plant, gains, m_l, l)
    return min(-z.real / abs(z) for z in _swing_poles(A, names))


def _factors(Bs, hs, rel=1e-6):
    """Low-rank blocks ``(U_j, V_j)`` with ``d_j B_j = U_j (d_j/h_j) V_j^T`` (|d_j| <= h_j
    scaled into U_j, V_j); singular values below ``rel`` times the largest are dropped into the
    returned unstructured remainder (spectral norm, times h_j)."""
    blocks, rest = [], 0.0
    for B, h in zip(Bs, hs):
        U, s, Vt = np.linalg.svd(B)
        if s[0] == 0 or h == 0:
            continue
        r = int(np.sum(s > rel * s[0]))
        blocks.append((U[:, :r] * np.sqrt(s[:r] * h), Vt[:r].T * np.sqrt(s[:r] * h)))
        rest += h * (s[r] if r < s.size else 0.0)
    return blocks, rest


def _gain_matrices(Ac, blocks, r, zs, d):
    """For each z of ``zs`` the nonnegative matrix N with ``N_jk >= sup ||V_j^T R(z') U_k||``
    over |z' - z| <= d (the remainder E, ||E|| <= r, as a last block U = V = sqrt(r) I), by the
    resolvent identity ``R(z') = R(z) + (z - z') R(z) R(z')``: ``||X R(z') Y|| <= ||X R Y|| +
    d ||X R|| ||R Y|| / (1 - d ||R||)``; Frobenius norms (upper bounds of the spectral ones).
    inf where d ||R|| >= 1. Returns (len(zs), k, k)."""
    n = Ac.shape[0]
    M = zs[:, None, None] * np.eye(n)[None] - Ac[None]
    R = np.linalg.inv(M)
    fro = lambda X: np.sqrt(np.sum(np.abs(X) ** 2, axis=(-2, -1)))  # noqa: E731
    rn = fro(R)
    q = 1.0 - d * rn
    RU = [R @ U for U, _ in blocks]
    VR = [V.T @ R for _, V in blocks]
    sr = math.sqrt(r)
    nRU = [fro(x) for x in RU] + [sr * rn]
    nVR = [fro(x) for x in VR] + [sr * rn]
    k = len(blocks) + 1
    N = np.empty((zs.size, k, k))
    for j in range(k):
        for i in range(k):
            if j < k - 1 and i < k - 1:
                g = fro(blocks[j][1].T @ RU[i])
            elif j < k - 1:
                g = sr * nVR[j]
            elif i < k - 1:
                g = sr * nRU[i]
            else:
                g = r * rn
            N[:, j, i] = g + d * nVR[j] * nRU[i] / np.where(q > 0, q, np.nan)
    N[q <= 0] = np.inf
    return N


def _gain_on_circle(Ac, blocks, r_unstr, center, rho, n0=64, n_max=1024):
    """Whether no z of the circle |z - center| = rho is an eigenvalue of any
    ``A_c + sum_j U_j D_j V_j^T + E`` with |D_j| <= 1 diagonal, ||E|| <= r: det(I - R U D V^T)
    = det(I - D V^T R U) != 0 when the spectral radius of the block-norm matrix
    ``N_jk = ||V_j^T R(z) U_k||`` is below 1 (small gain in the block max-norm weighted by
    N's Perron vector). Sampled on the circle with the between-sample bound of
    :func:`_gain_matrices`, so the check covers every point of the circle."""
    n = n0
    while True:
        zs = center + rho * np.exp(1j * np.linspace(0, 2 * np.pi, n, endpoint=False))
        N = _gain_matrices(Ac, blocks, r_unstr, zs, np.pi * rho / n)
        fin = np.all(np.isfinite(N), axis=(1, 2))
        worst = np.max(np.abs(np.linalg.eigvals(N[fin])), initial=0.0) if fin.any() else 0.0
        if fin.all() and worst < 1.0:
            return True
        if n >= n_max:
            return False
        n = min(n_max, 4 * n)


def _cell_bound(mod, cell, names, target):
    """Certified least swing damping over a cell (m_a, m_b, i_a, i_b) (None when the bound
    fails), the centre's damping, and the circle radius used. The radius is the largest one
    whose extreme ray still has damping ``target``, else smaller ones."""
    ma, mb, ia, ib = cell
    mq = mod["m_q"]
    mc, ic = 0.5 * (ma + mb), 0.5 * (ia + ib)
    uc = 1 / (mq + mc)
    c = mod["coef"]  # A0, A_m, A_u, A_i, A_mi, A_ui
    Ac = _model(mod, mc, uc, ic)
    # A - A_c = dm (A_m + ic A_mi) + du (A_u + ic A_ui) + di (A_i + mc A_mi + uc A_ui)
    #           + dm di A_mi + du di A_ui; on the cell du = u'(mc) dm + e_u with
    #           |e_u| <= max|u''| hm^2/2 = hm^2/(mq + ma)^3 (u = 1/(mq + m) is convex)
    hm, hi = 0.5 * (mb - ma), 0.5 * (ib - ia)
    hu = max(abs(1 / (mq + ma) - uc), abs(1 / (mq + mb) - uc))
    du = -uc**2
    he = hm**2 / (mq + ma) ** 3
    Bu = c[2] + ic * c[5]
    Bs = [c[1] + ic * c[4] + du * Bu, Bu, c[3] + mc * c[4] + uc * c[5], c[4], c[5]]
    blocks, rest = _factors(Bs, [hm, he, hi, hm * hi, hu * hi])
    r = 10 * mod["r_fit"] + rest
    lam = np.linalg.eigvals(Ac)
    poles = _swing_poles(Ac, names)
    z_c = min(-z.real / abs(z) for z in poles)
    groups = [poles] if abs(poles[0] - poles[1]) < 1e-6 * abs(poles[0]) else [[p] for p in
                                                                             poles]
    out = math.inf
    for grp in groups:
        cen = sum(grp) / len(grp)
        gap = np.sort(np.abs(lam - cen))[len(grp)]  # distance to the nearest other pole
        th_c = math.acos(max(-1.0, min(1.0, -cen.real / abs(cen))))
        rho_t = abs(cen) * math.sin(max(math.acos(target) - th_c, 0.0))
        ok = False
        rho_max = min(rho_t, 0.45 * gap)
        for rho in rho_max * np.array([1.0, 0.6, 0.35, 0.2]):
            if rho <= 0 or np.sum(np.abs(lam - cen) < rho) != len(grp):
                continue
            if not _gain_on_circle(Ac, blocks, r, cen, rho):
                continue
            out = min(out, math.cos(min(th_c + math.asin(rho / abs(cen)), math.pi)))
            ok = True
            break
        if not ok:
            return None, z_c
    return out, z_c


def box_certificate(ks: dict, lim, plant, gains, n0: int = 8, max_depth: int = 4,
                    target: float | None = None, n_sample: int = 9, box=None,
                    model: dict | None = None) -> dict:
    """The least hover swing damping of the full loop over the whole box, certified
    (module docstring), beside the sampled minimum on an n_sample x n_sample grid of the
    linearisation itself.

    Parameters
    ----------
    ks : dict
        Swing gains ``{"x": (k_angle, k_rate), "y": (...)}``.
    lim : SwingLimits
    plant : PlantParams
    gains : Gains
    n0 : int
        Initial cells per side of the (m_L, 1/l) grid.
    max_depth : int
        Largest number of splits of a cell.
    target : float
        The damping to certify: a cell is split while its bound is below it (or fails), up to
        ``max_depth``. Default: the sampled minimum less 0.03, rounded down to 0.01, and at
        least ``lim.zeta_min``.
    n_sample : int
        Points per side of the sampled grid (uniform in m_L and l).
    box : tuple or None
        ``((m_lo, m_hi), (l_lo, l_hi))``, a sub-box to certify (default the limits' box; the
        model is identified on the limits' box).
    model : dict or None
        :func:`identify_box_model`'s result, to reuse.

    Returns
    -------
    dict
        ``certified_min_damping`` (None when a cell cannot be bounded at ``max_depth``),
        ``sampled_min_damping``, ``argmin`` ({m_l, l} of the sampled minimum), ``method``,
        ``cells`` (number of leaf cells), ``uncertified_cells``, ``fit_residual``
        (relative), ``sample_grid``, ``meets_spec`` (certified minimum >= zeta_min),
        ``certified_points`` (the leaf cells' centres, m_L and l, with their bounds).
    """
    (m0, m1), (l0, l1) = box or (lim.m_l_range, lim.l_range)
    samples = []
    for m in np.linspace(m0, m1, n_sample):
        for l in np.linspace(l0, l1, n_sample):
            samples.append((swing_damping_at(ks, plant, gains, m, l), float(m), float(l)))
    zs, ms, ls = min(samples)
    if target is None:  # a margin of 0.03 below the sampled minimum, at least the spec
        target = max(lim.zeta_min, math.floor(100 * (zs - 0.03)) / 100)
    mod = model or identify_box_model(ks, lim, plant, gains)
    names = mod["names"]
    i0, i1 = 1 / l1, 1 / l0
    me, ie = np.linspace(m0, m1, n0 + 1), np.linspace(i0, i1, n0 + 1)
    todo = [(me[a], me[a + 1], ie[b], ie[b + 1], 0) for a in range(n0) for b in range(n0)]
    leaves, failed, worst, pts = 0, 0, math.inf, []
    worst_cell = None
    while todo:
        ma, mb, ia, ib, d = todo.pop()
        zb, zc = _cell_bound(mod, (ma, mb, ia, ib), names, target)
        if (zb is None or zb < target) and d < max_depth:
            mm, im = 0.5 * (ma + mb), 0.5 * (ia + ib)
            todo += [(ma, mm, ia, im, d + 1), (mm, mb, ia, im, d + 1),
                     (ma, mm, im, ib, d + 1), (mm, mb, im, ib, d + 1)]
            continue
        leaves += 1
        if zb is None:
            failed += 1
            continue
        pts.append({"m_l": 0.5 * (ma + mb), "l": 2 / (ia + ib), "bound": zb,
                    "cell": {"m_l": [ma, mb], "l": [1 / ib, 1 / ia]}})
        if zb < worst:
            worst, worst_cell = zb, {"m_l": [ma, mb], "l": [1 / ib, 1 / ia]}
    cert = None if failed else worst
    return {"certified_min_damping": cert, "sampled_min_damping": zs,
            "argmin": {"m_l": ms, "l": ls}, "certified_argmin_cell": worst_cell,
            "method": METHOD, "cells": leaves, "uncertified_cells": failed,
            "fit_residual": mod["r_fit_rel"], "sample_grid": [n_sample, n_sample],
            "meets_spec": bool(cert is not None and cert >= lim.zeta_min),
            "zeta_min": lim.zeta_min, "target": target, "certified_points": pts,
            "box": {"m_l": [m0, m1], "l": [l0, l1]}}


def tune_swing_box(lim=None, plant=None, gains=None, max_rounds: int = 3) -> dict:
    """:func:`analysis.design.swing.tune_swing` with the full loop's hover swing damping certified
    over the continuum of the payload box (:func:`box_certificate`, key ``box``): while the
    certified minimum is below ``zeta_min`` the sampled minimiser is added to the synthesis
    points and the gains are synthesised again, at most ``max_rounds`` rounds; then
    :class:`~analysis.design.swing.InfeasibleSwingSpec` names the certified and sampled minima.

    Parameters
    ----------
    lim : SwingLimits or None
    plant : PlantParams or None
    gains : Gains or None
        The paper's gains (held).
    max_rounds : int

    Returns
    -------
    dict
        :func:`~analysis.design.swing.tune_swing`'s record plus ``box``: ``certified_min_damping``,
        ``sampled_min_damping``, ``argmin`` {m_l, l}, ``method``, ``target``, ``cells``,
        ``synthesis_rounds``, ...
    """


    lim = lim or SwingLimits()
    plant = plant or PlantParams()
    gains = gains or Gains()
    extra = []
    for _ in range(max_rounds):
        out = tune_swing(lim, plant, gains, extra_points=extra)
        ks = {ax: (g["k_angle"], g["k_rate"]) for ax, g in out["gains"].items()}
        cert = box_certificate(ks, lim, plant, gains)
        if cert["meets_spec"]:
            break
        extra.append((cert["argmin"]["m_l"], cert["argmin"]["l"]))
    else:
        raise InfeasibleSwingSpec(
            f"swing spec not certified over the box: certified least damping "
            f"{cert['certified_min_damping']} < zeta_min = {lim.zeta_min:g} after "
            f"{max_rounds} rounds (sampled least {cert['sampled_min_damping']:.4g} at m_L = "
            f"{cert['argmin']['m_l']:.3g} kg, l = {cert['argmin']['l']:.3g} m)")
    box = {k: cert[k] for k in (
        "certified_min_damping", "sampled_min_damping", "argmin", "method", "target",
        "cells", "uncertified_cells", "fit_residual", "sample_grid", "meets_spec")}
    box["synthesis_rounds"] = len(extra) + 1
    box["synthesis_extra_points"] = [{"m_l": m, "l": l} for m, l in extra]
    return out.replace(box=box)
