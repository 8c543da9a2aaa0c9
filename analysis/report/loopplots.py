"""Frequency-domain figures of the loop chapter, drawn from recorded loop responses: Bode
magnitude and phase, and Nyquist, each channel with its margins marked.

The responses are a record (:func:`analysis.report.stages.stage_loop_response`: per actuator
channel the loop transfer L(j omega) with the loop broken there); the margins are those of
:func:`analysis.linear.loops.loops_summary`. Nothing here computes a response.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.report.figures import WIDTH  # noqa: E402

__all__ = ["fig_bode", "fig_nyquist"]


def _L(resp, ch):
    r = resp["channels"][ch]
    return np.asarray(resp["omega_rad_s"]), np.asarray(r["re"]) + 1j * np.asarray(r["im"])


def _phase_deg(L):
    """The unwrapped phase of L [deg], shifted by whole turns so it starts in (-360, 0]."""
    ph = np.degrees(np.unwrap(np.angle(L)))
    return ph - 360.0 * np.ceil(ph[0] / 360.0)


def fig_bode(resp: dict, margins: dict):
    """Bode magnitude [dB] and phase [deg] of L per channel; the gain crossover where the
    phase margin is taken (a circle, "PM") and the phase crossover of the gain margin (a
    square, "GM") marked on both.

    Parameters
    ----------
    resp : dict
        ``{"omega_rad_s": [...], "channels": {name: {"re": [...], "im": [...]}}}``.
    margins : dict
        ``{name: margins}`` of :func:`analysis.linear.loops.loops_summary`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(resp["channels"])
    fig, axs = plt.subplots(4, 3, figsize=(WIDTH, 7.6), sharex=True, constrained_layout=True)
    for k, ch in enumerate(names):
        am, ap = axs[2 * (k // 3), k % 3], axs[2 * (k // 3) + 1, k % 3]
        w, L = _L(resp, ch)
        mag = 20 * np.log10(np.abs(L))
        ph = _phase_deg(L)
        am.semilogx(w, mag, color="k", lw=0.8)
        am.axhline(0, color="0.6", lw=0.6)
        ap.semilogx(w, ph, color="#1f77b4", lw=0.8)
        lo, hi = float(ph.min()) - 30.0, float(ph.max()) + 30.0
        for c in np.arange(-180.0 + 360.0 * np.floor((lo + 180.0) / 360.0), hi, 360.0):
            if lo <= c <= hi:
                ap.axhline(c, color="0.6", lw=0.6, ls="--")
        ap.set_ylim(lo, hi)
        mg = margins.get(ch, {})
        wc, wp = mg.get("crossover_rad_s"), mg.get("phase_crossover_rad_s")
        if wc:
            i = int(np.argmin(np.abs(w - wc)))
            am.plot([w[i]], [mag[i]], "o", mfc="none", color="#d62728", ms=5)
            ap.plot([w[i]], [ph[i]], "o", mfc="none", color="#d62728", ms=5)
            ap.annotate(f"PM {mg['phase_deg']:.0f}°", (w[i], ph[i]), fontsize=6,
                        xytext=(3, 4), textcoords="offset points", color="#d62728")
        gl = mg.get("gain_lower_db")
        if wp and gl is not None and np.isfinite(gl):
            i = int(np.argmin(np.abs(w - wp)))
            am.plot([w[i]], [mag[i]], "s", mfc="none", color="#2ca02c", ms=5)
            ap.plot([w[i]], [ph[i]], "s", mfc="none", color="#2ca02c", ms=5)
            am.annotate(f"GM− {gl:.1f} dB", (w[i], mag[i]), fontsize=6, xytext=(3, -9),
                        textcoords="offset points", color="#2ca02c")
        am.set_title(f"broken at {ch.replace('_', ' ')}", fontsize=8)
        for a in (am, ap):
            a.tick_params(labelsize=6.5)
            a.grid(alpha=0.3, which="major")
        if k % 3 == 0:
            am.set_ylabel("|L| [dB]", fontsize=7)
            ap.set_ylabel("phase of L [deg]", fontsize=7)
    for a in axs[-1]:
        a.set_xlabel(r"$\omega$ [rad/s]", fontsize=7)
    fig.suptitle("Bode plots of L per actuator channel at hover (o: phase margin, □: gain "
                 "margin)", fontsize=7.5)
    return fig


def fig_nyquist(resp: dict, margins: dict, radius: float = 3.0):
    """Nyquist plot of L per channel (positive frequencies solid, their mirror dashed) near
    the critical point -1: the unit circle, the disk margin's circle of radius min|1 + L| about
    -1, and the phase-margin point.

    Parameters
    ----------
    resp, margins : dict
        As :func:`fig_bode`.
    radius : float
        Half-width of the view about the origin.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(resp["channels"])
    fig, axs = plt.subplots(2, 3, figsize=(WIDTH, 4.8), constrained_layout=True)
    th = np.linspace(0, 2 * np.pi, 200)
    for k, (ch, a) in enumerate(zip(names, axs.flat)):
        w, L = _L(resp, ch)
        keep = np.abs(L) < 50 * radius
        a.plot(L.real[keep], L.imag[keep], color="k", lw=0.8)
        a.plot(L.real[keep], -L.imag[keep], color="k", lw=0.6, ls="--")
        a.plot(np.cos(th), np.sin(th), color="0.7", lw=0.5)
        a.plot([-1], [0], "+", color="#d62728", ms=8, mew=1.5)
        mg = margins.get(ch, {})
        r = mg.get("min_abs_1_plus_L")
        if r:
            a.plot(-1 + r * np.cos(th), r * np.sin(th), color="#d62728", lw=0.6, ls=":")
        wc = mg.get("crossover_rad_s")
        if wc:
            i = int(np.argmin(np.abs(w - wc)))
            a.plot([L.real[i]], [L.imag[i]], "o", mfc="none", color="#d62728", ms=5)
        a.set_xlim(-radius, radius)
        a.set_ylim(-radius, radius)
        a.set_aspect("equal")
        a.set_title(f"broken at {ch.replace('_', ' ')}", fontsize=8)
        a.tick_params(labelsize=6.5)
        if k % 3 == 0:
            a.set_ylabel("Im L [-]", fontsize=7)
        if k >= 3:
            a.set_xlabel("Re L [-]", fontsize=7)
    fig.suptitle("Nyquist plots of L near −1 (+); dotted: radius min|1 + L| about −1",
                 fontsize=7.5)
    return fig
