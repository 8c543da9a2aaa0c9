"""Dryden filters as python-control transfer functions, checked against the analytic spectra,
and generated samples checked against both (Welch PSD with chi-square bands, sample variance).

Density convention: two-sided, rad/s (see :mod:`quadload.wind`). Welch estimates (one-sided, per
Hz, from scipy) are converted inside :func:`welch_psd`: ``Phi(w) = S(f) / (2 * 2 pi)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import signal, stats

from quadload.params import WindParams
from quadload.records import ABSENT, Record
from quadload.wind import (
    COMPONENTS,
    PSD_CONVENTION,
    _combined_state_space,
    discretise,
    filter_coefficients,
    generate,
    spectra,
    turbulence_intensities,
    turbulence_scales,
)

__all__ = ["WindRecord", "transfer_functions", "filter_psd", "filter_mismatch",
           "filter_variances", "welch_psd", "aliased_spectrum", "sample_variance_band",
           "psd_check", "wind_summary"]



@dataclass(frozen=True)
class WindRecord(Record):
    """The Dryden wind model's figures (:func:`wind_summary`; ``quadload wind --json``).

    Attributes
    ----------
    altitude_m, w20_m_s, airspeed_m_s, span_m : float
        Altitude [m], wind speed at 20 ft [m/s], airspeed [m/s], span [m].
    scales_convention, form : str
    sigma, sigma_rates, scale : dict
        Intensities [m/s], rate intensities [rad/s], scale lengths [m] per component.
    psd_convention, psd_units : str
    psd : dict
        ``omega`` [rad/s] and each component's PSD.
    filter_mismatch : dict
        The printed filters against the standard's.
    samples : dict, optional
        Standard deviations of a generated record against ``sigma``.
    """

    altitude_m: float
    w20_m_s: float
    airspeed_m_s: float
    span_m: float
    scales_convention: str
    form: str
    sigma: dict
    sigma_rates: dict
    scale: dict
    psd_convention: str
    psd_units: str
    psd: dict
    filter_mismatch: dict
    samples: dict = ABSENT

def transfer_functions(wind: WindParams, form: str | None = None) -> dict:
    """Each Eq. (8) filter as a ``control.TransferFunction`` (input: white noise of two-sided
    density 1; output: gust [m/s] or [rad/s]).

    Parameters
    ----------
    wind : WindParams
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).

    Returns
    -------
    dict
        ``{component: control.TransferFunction}``.

    Examples
    --------
    >>> G = transfer_functions(WindParams())
    >>> sorted(G)
    ['p', 'q', 'r', 'u', 'v', 'w']
    """
    co = filter_coefficients(wind, form)
    return {k: control.tf(co[k][0], co[k][1], name=f"G_{k}", inputs="n", outputs=k)
            for k in COMPONENTS}


def filter_psd(wind: WindParams, omega, form: str | None = None) -> dict:
    """``|G(j w)|^2`` of each filter from ``control.frequency_response``.

    Parameters
    ----------
    wind : WindParams
    omega : array
        Frequencies [rad/s].
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).

    Returns
    -------
    dict
        ``{component: array}``.
    """
    omega = np.asarray(omega, float)
    out = {}
    for k, G in transfer_functions(wind, form).items():
        resp = control.frequency_response(G, omega)
        out[k] = np.abs(np.asarray(resp.complex).reshape(-1)) ** 2
    return out


def filter_variances(wind: WindParams, form: str | None = None) -> np.ndarray:
    """Stationary variances of the six filter outputs, ``diag(C P C^T)`` with P from the
    Lyapunov equation (exact, no frequency grid).

    Parameters
    ----------
    wind : WindParams
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).

    Returns
    -------
    ndarray (6,)
    """
    from scipy import linalg

    A, B, C = _combined_state_space(wind, form)
    P = linalg.solve_continuous_lyapunov(A, -2 * math.pi * B @ B.T)
    return np.diag(C @ P @ C.T)


def filter_mismatch(wind: WindParams, form: str = "paper", omega=None) -> dict:
    """Mismatch of a filter form against the analytic spectrum, per component.

    Returns ``{comp: {"max_db", "min_db", "worst_omega_rad_s", "variance_ratio"}}``, where
    ``max_db`` is the largest |10 log10(|G|^2 / Phi)| on the grid (signed value in ``worst_db``)
    and ``variance_ratio`` the filter's output variance over the spectrum's (exact).

    Parameters
    ----------
    wind : WindParams
    form : {"exact", "paper"}
        The filters.
    omega : array, optional
        Frequencies [rad/s].

    Returns
    -------
    dict
        Per component the largest mismatch [dB] and the variance ratio.
    """
    omega = np.logspace(-3, 3, 2001) if omega is None else np.asarray(omega, float)
    phi = spectra(omega, wind)
    g2 = filter_psd(wind, omega, form)
    var_f = filter_variances(wind, form)
    var_e = filter_variances(wind, "exact")
    out = {}
    for i, k in enumerate(COMPONENTS):
        db = 10 * np.log10(g2[k] / phi[k])
        j = int(np.argmax(np.abs(db)))
        out[k] = {"max_db": float(np.abs(db[j])), "worst_db": float(db[j]),
                  "worst_omega_rad_s": float(omega[j]),
                  "variance_ratio": float(var_f[i] / var_e[i])}
    return out


def aliased_spectrum(omega, wind: WindParams, dt: float, n_alias: int = 200) -> dict:
    """Spectrum of the sampled process: ``sum_k Phi(w + k 2 pi / dt)`` (two-sided, rad/s).

    Samples of a continuous process (which the exact discretisation gives) have this density on
    (-pi/dt, pi/dt); it equals Phi far below the Nyquist frequency.

    Parameters
    ----------
    omega : array
        Frequencies [rad/s].
    wind : WindParams
    dt : float
        Sampling step [s].
    n_alias : int
        Aliases summed on each side.

    Returns
    -------
    dict
        ``{component: array}``.
    """
    ws = 2 * math.pi / dt
    omega = np.asarray(omega, float)
    acc = {k: np.zeros_like(omega) for k in COMPONENTS}
    for m in range(-n_alias, n_alias + 1):
        s = spectra(omega + m * ws, wind)
        for k in COMPONENTS:
            acc[k] += s[k]
    return acc


def welch_psd(x, dt: float, nperseg: int):
    """Welch PSD (Hann window, no overlap) as a two-sided density in rad/s, with its dof.

    With no overlap each of the K segments contributes 2 degrees of freedom per frequency bin,
    so ``nu = 2 K`` (chi-square). Returns ``(omega, Phi_hat, nu)``; ``x`` may be (..., n): the
    estimates of the leading realisations are averaged and their dofs added.

    Parameters
    ----------
    x : array (..., n)
        Samples.
    dt : float
        Step [s].
    nperseg : int
        Segment length.

    Returns
    -------
    omega : ndarray
        Frequencies [rad/s].
    Phi_hat : ndarray
        Two-sided density.
    nu : int
        Degrees of freedom.
    """
    x = np.atleast_2d(np.asarray(x, float))
    f, S = signal.welch(x, fs=1 / dt, window="hann", nperseg=nperseg, noverlap=0,
                        return_onesided=True, detrend="constant", axis=-1)
    k_seg = x.shape[-1] // nperseg
    S = S.reshape(-1, S.shape[-1]).mean(axis=0)
    nu = 2 * k_seg * x.reshape(-1, x.shape[-1]).shape[0]
    return 2 * math.pi * f, S / (4 * math.pi), nu


def psd_check(wind: WindParams, dt: float, *, n: int = 2**17, batch: int = 8, nperseg=None,
              seed: int = 0, form: str | None = None, level: float = 0.99,
              band=(None, None)) -> dict:
    """Welch PSD of generated samples against the (aliased) analytic spectrum.

    The fraction of frequencies at which the analytic density lies inside the ``level``
    chi-square confidence interval of the estimate is reported per component. The band defaults
    to [4 resolution bins, 0.25 Nyquist].

    Parameters
    ----------
    wind : WindParams
    dt : float
        Step [s].
    n : int
        Samples per realisation.
    batch : int
        Realisations.
    nperseg : int, optional
        Welch segment length.
    seed : int
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).
    level : float
        Confidence level.
    band : (float, float)
        Frequency band [rad/s] (None: the default ends).

    Returns
    -------
    dict
        Per component ``fraction_inside``, ``n_freq``, ``dof``, ``level``.
    """
    form = wind.form if form is None else form
    x = generate(wind.replace(form=form), n, dt, seed, batch=batch)
    nperseg = nperseg or min(n, 2**12)
    out = {}
    omega_e = None
    for i, k in enumerate(COMPONENTS):
        om, ph, nu = welch_psd(x[:, :, i], dt, nperseg)
        lo = band[0] or 4 * om[1]
        hi = band[1] or 0.25 * math.pi / dt
        sel = (om >= lo) & (om <= hi)
        if omega_e is None:
            omega_e = om[sel]
            ref_all = aliased_spectrum(omega_e, wind.replace(form="exact"), dt)
        ref = ref_all[k]
        if form == "paper":
            g2 = filter_psd(wind, om[sel], "paper")[k]
            ex = spectra(om[sel], wind)[k]
            ref = ref * g2 / ex  # the paper filter's own density, aliased like the exact one
        a = (1 - level) / 2
        lo_ci = ph[sel] * nu / stats.chi2.ppf(1 - a, nu)
        hi_ci = ph[sel] * nu / stats.chi2.ppf(a, nu)
        inside = (ref >= lo_ci) & (ref <= hi_ci)
        out[k] = {"fraction_inside": float(inside.mean()), "n_freq": int(sel.sum()),
                  "dof": int(nu), "level": level}
    return out


def sample_variance_band(wind: WindParams, dt: float, n: int, batch: int = 1,
                         form: str | None = None, z: float = 4.0) -> dict:
    """Expected sample variance and a ``z``-sigma band for it, from the exact autocovariance.

    For a stationary Gaussian series with autocovariance R(k), the sample variance of N samples
    has variance ``(2/N) sum_{|k|<N} (1 - |k|/N) R(k)^2`` (to leading order); with ``batch``
    independent series it is divided by ``batch``. R(k) = C Ad^k P C^T is exact for the
    discretised filters.

    Parameters
    ----------
    wind : WindParams
    dt : float
        Step [s].
    n : int
        Samples per realisation.
    batch : int
        Realisations.
    form : {"exact", "paper"}, optional
        The filters (default ``wind.form``).
    z : float
        Width of the band in standard deviations.

    Returns
    -------
    dict
        Per component ``variance`` and ``band``.
    """
    dw = discretise(wind, dt, form)
    P = dw.L0 @ dw.L0.T
    C = dw.C
    var = np.diag(C @ P @ C.T)
    kmax = n
    acc = np.zeros(6)
    X = P @ C.T  # (nx, 6)
    for k in range(kmax):
        Rk = np.einsum("ij,ji->i", C, X)  # R_ii(k)
        w = 1.0 if k == 0 else 2.0 * (1 - k / n)
        acc += w * Rk**2
        X = dw.Ad @ X
        if k > 10 and np.all(np.abs(Rk) < 1e-12 * var):
            break
    sd = np.sqrt(2 * acc / n / batch)
    return {k: {"variance": float(var[i]), "sd_of_sample_variance": float(sd[i]),
                "band": (float(var[i] - z * sd[i]), float(var[i] + z * sd[i])), "z": z}
            for i, k in enumerate(COMPONENTS)}


def wind_summary(wind: WindParams, omega=None, samples=None, dt=None, seed: int = 0) -> WindRecord:
    """What ``quadload wind --json`` prints (SI units).

    Parameters
    ----------
    wind : WindParams
    omega : array, optional
        Frequencies [rad/s].
    samples : int, optional
        Generate and check that many samples.
    dt : float, optional
        Their step [s].
    seed : int

    Returns
    -------
    dict
    """
    su, sv, sw = turbulence_intensities(wind.altitude, wind.w20, wind.low_altitude)
    lu, lv, lw = turbulence_scales(wind.altitude, wind.scales, wind.low_altitude)
    om = np.logspace(-2, 2, 41) if omega is None else np.asarray(omega, float)
    if np.any(om < 0):
        raise ValueError("omega must be >= 0 rad/s")
    ph = spectra(om, wind)
    var_e = filter_variances(wind, "exact")
    out = {
        "altitude_m": wind.altitude, "w20_m_s": wind.w20, "airspeed_m_s": wind.airspeed_used,
        "span_m": wind.span, "scales_convention": wind.scales, "form": wind.form,
        "sigma": {"u": su, "v": sv, "w": sw},
        "sigma_rates": {k: float(math.sqrt(var_e[i])) for i, k in enumerate(COMPONENTS)
                        if k in "pqr"},
        "scale": {"u": lu, "v": lv, "w": lw},
        "psd_convention": PSD_CONVENTION,
        "psd_units": "m^2/s^2 per rad/s (u, v, w); rad^2/s^2 per rad/s (p, q, r)",
        "psd": {"omega": om.tolist(), **{k: ph[k].tolist() for k in COMPONENTS}},
        "filter_mismatch": filter_mismatch(wind, "paper"),
    }
    if samples is not None:
        if dt is None or not dt > 0:
            raise ValueError(f"dt={dt!r} is out of range; --samples needs --dt > 0")
        if samples < 2:
            raise ValueError(f"samples={samples!r} is out of range; valid range: >= 2")
        x = generate(wind, int(samples), dt, seed)
        out["samples"] = {"n": int(samples), "dt": dt, "seed": seed, "form": wind.form,
                          "std": {k: float(x[:, i].std()) for i, k in enumerate(COMPONENTS)}}
    return WindRecord.of(out)
