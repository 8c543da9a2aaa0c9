"""Dryden low-altitude turbulence: intensities, scales, spectra (Eq. 7), filters (Eq. 8),
exact discrete generation, and the drag map (Eq. 9), with the corrections of ERRATA.md.

Density convention (used everywhere in this module and in the report): **two-sided** power
spectral densities in rad/s, ``Phi(omega)`` with ``integral_{-inf}^{inf} Phi(omega) d omega =
sigma^2``. The standards print one-sided forms (twice these, integrated over (0, inf)). The filters
``G`` satisfy ``|G(j omega)|^2 = Phi(omega)`` and are driven by white noise of two-sided density 1,
i.e. of covariance ``2 pi delta(t - s)``; that intensity is what the exact discretisation uses, so
a generated series has standard deviation sigma at any step.

Scale lengths: the formulas are written once with MIL-HDBK-1797 lengths (as the paper prints
them); MIL-F-8785C lengths are converted to their 1797 equivalents (``L_v/2``, ``L_w/2``) before
use, which reproduces the 8785C spectra exactly (each standard's spectra with its own lengths
describe the same turbulence).

Feet appear only inside :func:`turbulence_intensities` and :func:`turbulence_scales`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ._jit import kernel
from ._layout import Layout
from .params import WindParams, check_positive

#: The Dryden filters' output (wind frame): gust velocities u (along the mean wind), v, w
#: [m/s] and rates p, q, r [rad/s].
WIND_OUTPUT_LAYOUT = Layout([("u", 1), ("v", 1), ("w", 1), ("p", 1), ("q", 1), ("r", 1)])
#: Axes of the drag coefficients of Eq. (9): lambda_xi (x, y, z), lambda_eta (phi, theta,
#: psi), lambda_sigma (alpha, beta).
DRAG_XI = Layout([("x", 1), ("y", 1), ("z", 1)]).at
DRAG_ETA = Layout([("phi", 1), ("theta", 1), ("psi", 1)]).at
DRAG_SIGMA = Layout([("alpha", 1), ("beta", 1)]).at
#: The wind force F_w of Eq. (9) as the simulator holds and logs it (generalised forces on
#: x, y, z, alpha, beta and the body torques).
WIND_FORCE_LAYOUT = Layout([("F_x", 1), ("F_y", 1), ("F_z", 1), ("F_alpha", 1), ("F_beta", 1),
                            ("tau_phi", 1), ("tau_theta", 1), ("tau_psi", 1)])
#: The gust as the simulator logs it: inertial V_x, V_y, V_z [m/s] and p, q, r [rad/s].
GUST_LAYOUT = Layout([("V_x", 1), ("V_y", 1), ("V_z", 1), ("p", 1), ("q", 1), ("r", 1)])

__all__ = [
    "WIND_FORCE_LAYOUT",
    "GUST_LAYOUT",
    "FT",
    "COMPONENTS",
    "PSD_CONVENTION",
    "altitude_used",
    "van_loan",
    "turbulence_intensities",
    "turbulence_scales",
    "spectra",
    "filter_coefficients",
    "DiscreteWind",
    "discretise",
    "generate",
    "drag_force",
    "wind_force",
]

FT = 0.3048  # m per ft
COMPONENTS = ("u", "v", "w", "p", "q", "r")
PSD_CONVENTION = "two-sided"
_TEN_FT = 10.0
_MAX_FT = 1000.0  # top of the low-altitude model; above it the medium/high-altitude model holds


def _altitude_ft(h: float, low_altitude: str) -> float:
    hf = check_positive("altitude h", h) / FT
    if hf > _MAX_FT:
        raise ValueError(f"altitude h={float(h)!r} m is above 1000 ft (304.8 m), the top of the "
                         "low-altitude Dryden model (the medium/high-altitude model is not "
                         "implemented); valid range: (0, 304.8] m")
    if hf < _TEN_FT:
        if low_altitude == "clamp":
            return _TEN_FT
        if low_altitude == "error":
            raise ValueError(f"altitude h={float(h)!r} m is below 10 ft (3.048 m), where the "
                             "standards' figures start; valid range: [3.048, inf) with "
                             "low_altitude='error'")
        if low_altitude != "extrapolate":
            raise ValueError(f"low_altitude={low_altitude!r} is not valid; valid values: "
                             "['clamp', 'extrapolate', 'error']")
    return hf


def altitude_used(h: float, low_altitude: str = "clamp") -> float:
    """The altitude [m] at which the intensities and scales are evaluated for altitude ``h``:
    ``h`` itself, or 10 ft (3.048 m) when ``h`` is below it and ``low_altitude="clamp"``.

    Parameters
    ----------
    h : float
        Altitude [m].
    low_altitude : {"clamp", "extrapolate", "error"}
        What to do below 10 ft: evaluate at 10 ft, use ``h``, or refuse.

    Returns
    -------
    float
        Altitude [m].

    Examples
    --------
    >>> altitude_used(1.0)
    3.048
    >>> altitude_used(1.0, "extrapolate")
    1.0
    """
    return round(_altitude_ft(h, low_altitude) * FT, 12)


def turbulence_intensities(h: float, w20: float, low_altitude: str = "clamp"):
    """Low-altitude turbulence intensities (MIL-F-8785C / MIL-HDBK-1797, paper Section 2.2).

    ``sigma_w = 0.1 u_0``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h_ft)^0.4``
    (ERRATA: the constant is per foot of altitude).

    Parameters
    ----------
    h : float
        Altitude [m], > 0.
    w20 : float
        Wind speed at 20 ft (6.096 m) [m/s], >= 0.
    low_altitude : {"clamp", "extrapolate", "error"}
        Rule below 10 ft: evaluate at 10 ft, use the formula as is, or refuse.

    Returns
    -------
    sigma_u, sigma_v, sigma_w : float
        [m/s].

    Examples
    --------
    >>> round(turbulence_intensities(6.096, 10.0)[2], 6)
    1.0
    """
    w20 = check_positive("w20", w20, allow_zero=True)
    hf = _altitude_ft(h, low_altitude)
    sw = 0.1 * w20
    su = sw / (0.177 + 0.000823 * hf) ** 0.4
    return su, su, sw


def turbulence_scales(h: float, form: str = "mil-hdbk-1797", low_altitude: str = "clamp"):
    """Low-altitude turbulence scale lengths [m].

    MIL-F-8785C: ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h_ft)^1.2``.
    MIL-HDBK-1797 (printed in the paper): ``2 L_w = h``, ``L_u = 2 L_v`` = the same expression.

    Parameters
    ----------
    h : float
        Altitude [m], > 0.
    form : {"mil-hdbk-1797", "mil-f-8785c"}
    low_altitude : {"clamp", "extrapolate", "error"}

    Returns
    -------
    L_u, L_v, L_w : float
    """
    hf = _altitude_ft(h, low_altitude)
    lu = hf / (0.177 + 0.000823 * hf) ** 1.2 * FT
    hm = hf * FT
    if form == "mil-f-8785c":
        return lu, lu, hm
    if form == "mil-hdbk-1797":
        return lu, lu / 2.0, hm / 2.0
    raise ValueError(f"form={form!r} is not valid; valid values: ['mil-hdbk-1797', 'mil-f-8785c']")


def _lengths_1797(wind: WindParams):
    lu, lv, lw = turbulence_scales(wind.altitude, wind.scales, wind.low_altitude)
    if wind.scales == "mil-f-8785c":
        lv, lw = lv / 2.0, lw / 2.0
    return lu, lv, lw


def _sigmas(wind: WindParams):
    return turbulence_intensities(wind.altitude, wind.w20, wind.low_altitude)


def spectra(omega, wind: WindParams):
    """The six Dryden spectra of Eq. (7), corrected, two-sided, in rad/s.

    ``Phi_u = s_u^2 L_u/(pi V) / (1 + (L_u w/V)^2)``;
    ``Phi_v = s_v^2 L_v/(pi V) (1 + 12 (L_v w/V)^2) / (1 + 4 (L_v w/V)^2)^2`` (likewise w);
    ``Phi_p = s_w^2 0.2/(L_w V) (pi L_w/(2 r))^(1/3) / (1 + (4 r w/(pi V))^2)``;
    ``Phi_q = (w/V)^2 Phi_w / (1 + (4 r w/(pi V))^2)``;
    ``Phi_r = (w/V)^2 Phi_v / (1 + (3 r w/(pi V))^2)``.
    All lengths are MIL-HDBK-1797's. ERRATA: the paper's q/r time constants are swapped and its
    q uses Phi_v; its Phi_p carries the one-sided factor 0.4 while u, v, w are two-sided (we use
    0.2, the two-sided value consistent with the other components).

    Parameters
    ----------
    omega : array_like
        Angular frequency [rad/s].
    wind : WindParams

    Returns
    -------
    dict
        ``{"u", "v", "w": [m^2/s^2 per rad/s], "p", "q", "r": [rad^2/s^2 per rad/s],
        "convention": "two-sided"}``.
    """
    w = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(w)):
        raise ValueError("omega contains non-finite values; valid range: finite reals")
    V = wind.airspeed_used
    su, sv, sw = _sigmas(wind)
    lu, lv, lw = _lengths_1797(wind)
    r = wind.span

    def phi_vw(s, L):
        x = (L * w / V) ** 2
        return s**2 * L / (math.pi * V) * (1 + 12 * x) / (1 + 4 * x) ** 2

    out = {
        "u": su**2 * lu / (math.pi * V) / (1 + (lu * w / V) ** 2),
        "v": phi_vw(sv, lv),
        "w": phi_vw(sw, lw),
        "p": sw**2 * 0.2 / (lw * V) * (math.pi * lw / (2 * r)) ** (1 / 3)
        / (1 + (4 * r * w / (math.pi * V)) ** 2),
    }
    out["q"] = (w / V) ** 2 * out["w"] / (1 + (4 * r * w / (math.pi * V)) ** 2)
    out["r"] = (w / V) ** 2 * out["v"] / (1 + (3 * r * w / (math.pi * V)) ** 2)
    out["convention"] = PSD_CONVENTION
    return out


def filter_coefficients(wind: WindParams, form: str | None = None):
    """The Eq. (8) filters as polynomial coefficient pairs ``(num, den)`` in s, highest power first.

    Parameters
    ----------
    wind : WindParams
    form : {"exact", "paper"} or None
        ``None`` uses ``wind.form``. ``"paper"``: first-order u, v, w as printed;
        ``"exact"``: second-order spectral factors for v and w,
        ``sigma sqrt(L/(pi V)) (1 + 2 sqrt(3) L s/V) / (1 + 2 L s/V)^2``. In both forms
        ``G_p = K_p/(T_p s + 1)``, ``G_q = S_q(s) G_w``, ``G_r = S_r(s) G_v`` with
        ``T_q = 4r/(pi V)`` and ``T_r = 3r/(pi V)``. The rate stage ``S`` follows
        ``wind.rate_form``: ``"standards"`` ``(s/V)/(T s + 1)`` (ERRATA: it gives Eq. 7's
        (omega/V)^2), ``"printed"`` ``(1/V)/(T s + 1)``, Eq. (8) as printed (no s).

    Returns
    -------
    dict
        ``{component: (num, den)}`` plus ``"stage_q"`` and ``"stage_r"``, the rate stages that
        turn G_w, G_v into G_q, G_r.

    Example
    -------
    >>> filter_coefficients(WindParams(rate_form="printed"))["stage_r"][0]
    array([0.1])
    """
    form = wind.form if form is None else form
    if form not in ("exact", "paper"):
        raise ValueError(f"form={form!r} is not valid; valid values: ['exact', 'paper']")
    V = wind.airspeed_used
    su, sv, sw = _sigmas(wind)
    lu, lv, lw = _lengths_1797(wind)
    r = wind.span

    def first(K, T):
        return np.array([K]), np.array([T, 1.0])

    def second(s, L):
        K = s * math.sqrt(L / (math.pi * V))
        b = 2 * L / V
        return K * np.array([2 * math.sqrt(3) * L / V, 1.0]), np.array([b * b, 2 * b, 1.0])

    out = {"u": first(su * math.sqrt(lu / (math.pi * V)), lu / V)}
    if form == "paper":
        out["v"] = first(sv * math.sqrt(lv / (math.pi * V)), 2 * lv / (math.sqrt(3) * V))
        out["w"] = first(sw * math.sqrt(lw / (math.pi * V)), 2 * lw / (math.sqrt(3) * V))
    else:
        out["v"] = second(sv, lv)
        out["w"] = second(sw, lw)
    kp = sw * math.sqrt(0.2 / (lw * V) * (math.pi * lw / (2 * r)) ** (1 / 3))
    out["p"] = first(kp, 4 * r / (math.pi * V))
    tq, tr = 4 * r / (math.pi * V), 3 * r / (math.pi * V)
    num = np.array([1.0 / V, 0.0]) if wind.rate_form == "standards" else np.array([1.0 / V])
    out["stage_q"] = (num, np.array([tq, 1.0]))
    out["stage_r"] = (num.copy(), np.array([tr, 1.0]))
    out["q"] = (np.polymul(out["stage_q"][0], out["w"][0]), np.polymul(out["stage_q"][1],
                                                                      out["w"][1]))
    out["r"] = (np.polymul(out["stage_r"][0], out["v"][0]), np.polymul(out["stage_r"][1],
                                                                      out["v"][1]))
    return out


def _canonical(num, den):
    """Controllable canonical realisation of a strictly proper num/den (highest power first)."""
    den = np.asarray(den, float)
    num = np.asarray(num, float)
    a = den / den[0]
    b = num / den[0]
    n = len(a) - 1
    b = np.concatenate([np.zeros(n - len(b)), b]) if len(b) < n else b
    if len(b) > n:
        raise ValueError("filter is not strictly proper")
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -a[::-1][:-1]
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = b[::-1].reshape(1, n)
    return A, B, C


def _combined_state_space(wind: WindParams, form: str | None = None):
    """One state space for all six components: ``x' = A x + B n``, ``y = C x``.

    Inputs ``n = [n_u, n_v, n_w, n_p]`` are independent white noises of two-sided density 1;
    q and r share the w and v filter states, as in the standards. With
    ``wind.rolloff_tau > 0`` six states ``z_j' = (y_j - z_j)/tau`` are appended and the
    outputs are the smoothed ``z_j`` (``C = [0 | I6]``, assumption A21).
    """
    co = filter_coefficients(wind, form)
    blocks = {k: _canonical(*co[k]) for k in ("u", "v", "w", "p")}
    sizes = {k: blocks[k][0].shape[0] for k in blocks}
    nx = sum(sizes.values()) + 2
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 4))
    C = np.zeros((6, nx))
    off = {}
    i = 0
    for j, k in enumerate(("u", "v", "w", "p")):
        Ak, Bk, Ck = blocks[k]
        n = sizes[k]
        A[i:i + n, i:i + n] = Ak
        B[i:i + n, j] = Bk[:, 0]
        C[j, i:i + n] = Ck[0]
        off[k] = slice(i, i + n)
        i += n
    # q = stage_q(G_w n_w), r = stage_r(G_v n_v); a stage with denominator T s + 1 has state
    # x' = (y - x)/T; the standards' (s/V)/(T s + 1) outputs (y - x)/(V T), the printed
    # (1/V)/(T s + 1) outputs x/V.
    for row, comp, src in ((4, "q", "w"), (5, "r", "v")):
        num, den = co["stage_" + comp]
        T = den[0]
        V = 1.0 / num[0]
        Cy = C[{"w": 2, "v": 1}[src]]
        A[i, :] += Cy / T
        A[i, i] += -1.0 / T
        if len(num) == 2:  # standards: s/V
            C[row, :] = Cy / (V * T)
            C[row, i] += -1.0 / (V * T)
        else:  # printed: 1/V
            C[row, i] = 1.0 / V
        i += 1
    tau = wind.rolloff_tau
    if tau > 0:  # smoothed wind (A21): z_j' = (y_j - z_j)/tau, outputs z_j
        Aa = np.zeros((nx + 6, nx + 6))
        Aa[:nx, :nx] = A
        Aa[nx:, :nx] = C / tau
        Aa[nx:, nx:] = -np.eye(6) / tau
        B = np.vstack([B, np.zeros((6, 4))])
        C = np.hstack([np.zeros((6, nx)), np.eye(6)])
        A = Aa
    return A, B, C


@dataclass(frozen=True)
class DiscreteWind:
    """Exact discrete-time equivalent of the Dryden filters at step ``dt``.

    ``x_{k+1} = Ad x_k + Ld n_k``, ``y_k = C x_k + y_mean`` with ``n_k ~ N(0, I)``; the initial
    state is drawn from the stationary distribution, ``x_0 = L0 n_0``. Output order
    ``[u, v, w, p, q, r]`` in the wind frame [m/s, rad/s].
    """

    Ad: np.ndarray
    Ld: np.ndarray
    C: np.ndarray
    L0: np.ndarray
    y_mean: np.ndarray
    dt: float
    direction: float

    @property
    def n_states(self) -> int:
        """Number of filter states."""
        return self.Ad.shape[0]


def _sqrtm_psd(Q):
    """The symmetric square root ``S = V diag(sqrt(lam)) V^T`` of a covariance ``Q`` (S S^T = Q).

    It is unique, so it does not depend on the signs or the basis the eigensolver picks for the
    eigenvectors: those depend on the LAPACK/BLAS kernels of the CPU (two of OpenBLAS's kernel
    sets give other signs), and a factor ``V diag(sqrt(lam))`` would map the same
    seed's normal draws to another (equally distributed) wind on another CPU.
    """
    Q = 0.5 * (Q + Q.T)
    lam, vec = np.linalg.eigh(Q)
    S = (vec * np.sqrt(np.clip(lam, 0.0, None))) @ vec.T
    return 0.5 * (S + S.T)


def van_loan(A, Qc, h: float) -> tuple:
    """Exact discretisation of ``dx = A x dt + dw``, ``E[dw dw^T] = Qc dt``, over a step ``h``
    (Van Loan, 1978): ``x_{k+1} = Ad x_k + w_k`` with ``Cov(w_k) = Qd``.

    Parameters
    ----------
    A, Qc : ndarray (n, n)
    h : float
        Step [s].

    Returns
    -------
    (Ad, Qd) : ndarray (n, n)
        ``Ad = exp(A h)``, ``Qd = int_0^h exp(A s) Qc exp(A^T s) ds``.

    Example
    -------
    >>> Ad, Qd = van_loan(np.array([[-1.0]]), np.array([[2.0]]), 0.5)
    >>> round(float(Ad[0, 0]), 6), round(float(Qd[0, 0]), 6)  # e^-0.5, 1 - e^-1
    (0.606531, 0.632121)
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    F = linalg.expm(M * h)
    Ad = F[n:, n:].T
    return Ad, Ad @ F[:n, n:]


def discretise(wind: WindParams, dt: float, form: str | None = None) -> DiscreteWind:
    """Exact (Van Loan) discretisation of the Dryden filters, not Euler.

    Parameters
    ----------
    wind : WindParams
    dt : float
        Step [s], > 0.
    form : {"exact", "paper"} or None

    Returns
    -------
    DiscreteWind
    """
    dt = check_positive("dt", dt)
    A, B, C = _combined_state_space(wind, form)
    Qc = 2.0 * math.pi * (B @ B.T)  # white noise of two-sided density 1 has covariance 2 pi delta
    Ad, Qd = van_loan(A, Qc, dt)
    P = linalg.solve_continuous_lyapunov(A, -Qc)
    y_mean = np.zeros(WIND_OUTPUT_LAYOUT.size)
    y_mean[WIND_OUTPUT_LAYOUT.at.u] = wind.mean_wind
    c = np.ascontiguousarray
    return DiscreteWind(Ad=c(Ad), Ld=c(_sqrtm_psd(Qd)), C=c(C), L0=c(_sqrtm_psd(P)), y_mean=y_mean,
                        dt=dt, direction=wind.direction)


def generate(wind: WindParams, n: int, dt: float, seed=0, *, batch: int | None = None,
             form: str | None = None):
    """Generate Dryden gust series by exact discretisation.

    Parameters
    ----------
    wind : WindParams
    n : int
        Number of samples, >= 1.
    dt : float
        Step [s].
    seed : int or sequence of int
        One integer seed per realisation (``batch`` of them: ``seed, seed+1, ...`` when an int
        is given with ``batch``). Each realisation draws from its own
        ``numpy.random.default_rng(seed)``, in the same order as the simulator does.
    batch : int or None
        Number of independent realisations; ``None`` for a single one (no batch axis).
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).

    Returns
    -------
    ndarray, shape (n, 6) or (batch, n, 6)
        ``[u, v, w, p, q, r]`` in the wind frame (u along ``wind.direction``), mean wind added
        to u [m/s, rad/s].
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n={n!r} is out of range; valid range: integers >= 1")
    dw = discretise(wind, dt, form)
    seeds = _seed_list(seed, batch)
    out = np.empty((len(seeds), int(n), 6))
    for b, s in enumerate(seeds):
        st = WindStream(dw, s)
        _filter_series(dw.Ad, dw.Ld, dw.C, st.x.copy(), st.noise(int(n)), out[b])
    out += dw.y_mean
    return out[0] if batch is None else out


@kernel(inline=True)
def filter_update(Ad, Ld, x, nz, xn):
    """Exact discrete update of the filter state, ``x <- Ad x + Ld nz``, with this step's
    draws ``nz`` (the one source of the update: the step loops and the lane engine's wind
    phase run it).

    Parameters
    ----------
    Ad, Ld : ndarray
        The filters' discrete transition and noise matrices (:class:`DiscreteWind`).
    x : ndarray
        The filter state, updated in place.
    nz : ndarray
        This step's standard normal draws.
    xn : ndarray
        Scratch of ``len(x)``.
    """
    nx = x.shape[0]
    for i in range(nx):
        acc = 0.0
        for j in range(nx):
            acc += Ad[i, j] * x[j] + Ld[i, j] * nz[j]
        xn[i] = acc
    for i in range(nx):
        x[i] = xn[i]


@kernel(inline=True)
def wind_step(Ad, Ld, x, noise, k, xn):
    """:func:`filter_update` with the draws ``noise[k]`` (``xn`` is scratch)."""
    filter_update(Ad, Ld, x, noise[k], xn)


@kernel
def _filter_series(Ad, Ld, C, x, noise, out):
    xn = np.empty(x.shape[0])
    for k in range(out.shape[0]):
        for i in range(out.shape[1]):
            acc = 0.0
            for j in range(x.shape[0]):
                acc += C[i, j] * x[j]
            out[k, i] = acc
        wind_step(Ad, Ld, x, noise, k, xn)


def _seed_list(seed, batch):
    if batch is None:
        return [int(seed)]
    if np.ndim(seed) == 0:
        return [int(seed) + i for i in range(int(batch))]
    seeds = [int(s) for s in seed]
    if len(seeds) != batch:
        raise ValueError(f"seed has {len(seeds)} entries; batch={batch} needs as many")
    return seeds


class WindStream:
    """The random draws of one wind realisation: initial state, then chunks of step noise."""

    def __init__(self, dw: DiscreteWind, seed: int):
        self.rng = np.random.default_rng(int(seed))
        self.x = dw.L0 @ self.rng.standard_normal(dw.n_states)
        self.nx = dw.n_states

    def noise(self, n_steps: int) -> np.ndarray:
        return self.rng.standard_normal((n_steps, self.nx))

    def noise_into(self, out: np.ndarray) -> None:
        """The next ``out.shape[0]`` steps of noise, drawn into ``out`` (C-contiguous,
        ``(n_steps, nx)``): the same numbers as :meth:`noise`."""
        self.rng.standard_normal(out=out)


def draw_noise(jobs, threads: int = 1) -> None:
    """Draw each ``(stream, out)`` of ``jobs`` (:meth:`WindStream.noise_into`) over ``threads``
    Python threads: numpy releases the GIL while it fills an array, and each stream's draws stay
    in its own order, so the numbers do not depend on the thread count.

    Example
    -------
    >>> dw = discretise(WindParams(w20=6.0), 1e-3)
    >>> a, b = WindStream(dw, 1), WindStream(dw, 1)
    >>> out = np.empty((2, 5, dw.n_states))
    >>> draw_noise([(a, out[0]), (WindStream(dw, 2), out[1])], threads=2)
    >>> bool(np.array_equal(out[0], b.noise(5)))
    True
    """
    if threads <= 1 or len(jobs) < 2:
        for st, out in jobs:
            st.noise_into(out)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(min(int(threads), len(jobs))) as pool:
        for f in [pool.submit(st.noise_into, out) for st, out in jobs]:
            f.result()


@kernel(inline=True)
def drag_force(vx, vy, vz, p, q, r, lam_xi, lam_eta, lam_sigma, signed):
    """Eq. (9): generalised wind force F_w (8 components) from the wind velocity and rates.

    ``signed`` (default form): ``F = lambda V |V|``; the swing forces
    ``F_alpha = lambda_sigma1 sgn(V_y) sqrt(V_y^2 + V_z^2)``,
    ``F_beta = lambda_sigma2 sgn(V_x) sqrt(V_x^2 + V_z^2)`` take the sign of the horizontal wind
    in the plane each angle swings in. Literal: ``F = lambda V^2`` as printed (always >= 0).
    ERRATA: Table 2 gives (0.1, 0.2, 0.1) for the attitude torques and 0.0025 for the swing.

    Parameters
    ----------
    vx, vy, vz : float
        Inertial wind velocity [m/s].
    p, q, r : float
        Gust angular rates [rad/s].
    lam_xi, lam_eta, lam_sigma : array of 3, 3, 2
    signed : bool

    Returns
    -------
    tuple of 8 float
        ``(F_x, F_y, F_z, F_alpha, F_beta, tau_phi, tau_theta, tau_psi)`` [N, N m].
    """
    if signed:
        fx = lam_xi[DRAG_XI.x] * vx * abs(vx)
        fy = lam_xi[DRAG_XI.y] * vy * abs(vy)
        fz = lam_xi[DRAG_XI.z] * vz * abs(vz)
        fa = lam_sigma[DRAG_SIGMA.alpha] * np.sign(vy) * np.sqrt(vy * vy + vz * vz)
        fb = lam_sigma[DRAG_SIGMA.beta] * np.sign(vx) * np.sqrt(vx * vx + vz * vz)
        tp = lam_eta[DRAG_ETA.phi] * p * abs(p)
        tq = lam_eta[DRAG_ETA.theta] * q * abs(q)
        tr = lam_eta[DRAG_ETA.psi] * r * abs(r)
    else:
        fx = lam_xi[DRAG_XI.x] * vx * vx
        fy = lam_xi[DRAG_XI.y] * vy * vy
        fz = lam_xi[DRAG_XI.z] * vz * vz
        fa = lam_sigma[DRAG_SIGMA.alpha] * np.sqrt(vy * vy + vz * vz)
        fb = lam_sigma[DRAG_SIGMA.beta] * np.sqrt(vx * vx + vz * vz)
        tp = lam_eta[DRAG_ETA.phi] * p * p
        tq = lam_eta[DRAG_ETA.theta] * q * q
        tr = lam_eta[DRAG_ETA.psi] * r * r
    return fx, fy, fz, fa, fb, tp, tq, tr


def to_inertial(gust, direction):
    """Rotate ``[u, v, w, p, q, r]`` (wind frame) to inertial ``[V_x, V_y, V_z, p, q, r]``."""
    g = np.asarray(gust, float)
    c, s = math.cos(direction), math.sin(direction)
    out = g.copy()
    out[..., 0] = c * g[..., 0] - s * g[..., 1]
    out[..., 1] = s * g[..., 0] + c * g[..., 1]
    return out


def wind_force(gust, wind: WindParams):
    """Generalised wind force F_w (..., 8) of Eq. (9) for gusts (..., 6) in the wind frame.

    Parameters
    ----------
    gust : array (..., 6)
        ``[u, v, w, p, q, r]`` [m/s, rad/s].
    wind : WindParams
        Its drag coefficients and drag form.

    Returns
    -------
    ndarray (..., 8)
        ``[F_x, F_y, F_z, F_alpha, F_beta, tau_phi, tau_theta, tau_psi]`` [N, N m].
    """
    v = to_inertial(gust, wind.direction)
    lx, le, ls = (np.asarray(wind.drag_xi), np.asarray(wind.drag_eta),
                  np.asarray(wind.drag_sigma))
    f = drag_force.py_func(v[..., 0], v[..., 1], v[..., 2], v[..., 3], v[..., 4], v[..., 5],
                           lx, le, ls, wind.drag_form == "signed")
    return np.stack(f, axis=-1)
