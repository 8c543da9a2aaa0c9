"""Frequency-domain figures of the loop chapter, drawn from recorded loop responses: Bode
magnitude and phase, and Nyquist, each channel with its margins marked.

The responses are a record (:func:`analysis.report.stages.stage_loop_response`: per actuator
channel the loop transfer L(j omega) with the loop broken there); the margins are those of
:func:`analysis.linear.loops.loops_summary`. Nothing here computes a response.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.linear.loops import (  # noqa: E402
    U_NAMES,
    equilibrium,
    hover_reference,
    linearize_loop,
    loop_transfer,
    wind_to_error,
)
from analysis.report.figures import CHANNEL_TEX, WIDTH, save_figure  # noqa: E402
from quadload.controllers import make_controller  # noqa: E402
from quadload.io import ensure_writable_dir  # noqa: E402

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
            # below right of the circle: the phase rises through it, so the curve is above there
            ap.annotate(f"PM {mg['phase_deg']:.0f}°", (w[i], ph[i]), fontsize=6,
                        xytext=(5, -10), textcoords="offset points", color="#d62728")
        gl = mg.get("gain_lower_db")
        if wp and gl is not None and np.isfinite(gl):
            i = int(np.argmin(np.abs(w - wp)))
            am.plot([w[i]], [mag[i]], "s", mfc="none", color="#2ca02c", ms=5)
            ap.plot([w[i]], [ph[i]], "s", mfc="none", color="#2ca02c", ms=5)
            # below left of the square: |L| falls with frequency, so the curve is above there
            am.annotate(f"GM− {gl:.1f} dB", (w[i], mag[i]), fontsize=6, xytext=(-5, -10),
                        textcoords="offset points", color="#2ca02c", ha="right")
        am.set_title(f"broken at {CHANNEL_TEX.get(ch, ch)}", fontsize=8)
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
        a.set_title(f"broken at {CHANNEL_TEX.get(ch, ch)}", fontsize=8)
        a.tick_params(labelsize=6.5)
        if k % 3 == 0:
            a.set_ylabel("Im L [-]", fontsize=7)
        if k >= 3:
            a.set_xlabel("Re L [-]", fontsize=7)
    fig.suptitle("Nyquist plots of L near −1 (+); dotted: radius min|1 + L| about −1",
                 fontsize=7.5)
    return fig


def plot_loops(Pl, Kl, lin_d, lin_n, omega, plot_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    d = ensure_writable_dir(plot_dir)
    files = []
    # per channel group: magnitude, phase (shared frequency axis), then Nyquist
    fig = plt.figure(figsize=(11, 16), constrained_layout=True)
    gs = fig.add_gridspec(6, 3, height_ratios=[1, 1, 1.4, 1, 1, 1.4])
    axs = np.empty((4, 3), dtype=object)
    axs_n = np.empty((2, 3), dtype=object)
    for g in range(2):
        for c in range(3):
            axs[2 * g, c] = fig.add_subplot(gs[3 * g, c])
            axs[2 * g + 1, c] = fig.add_subplot(gs[3 * g + 1, c], sharex=axs[2 * g, c])
            axs_n[g, c] = fig.add_subplot(gs[3 * g + 2, c])
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    for ch in range(6):
        a, ap = axs[2 * (ch // 3), ch % 3], axs[2 * (ch // 3) + 1, ch % 3]
        L = loop_transfer(Pl, Kl, ch)
        r = np.asarray(control.frequency_response(L, omega).complex).reshape(-1)
        S = 1 / (1 + r)
        T = r / (1 + r)
        a.loglog(omega, np.abs(r), label="|L|")
        a.loglog(omega, np.abs(S), label="|S|")
        a.loglog(omega, np.abs(T), label="|T|")
        a.axhline(1, color="0.7", lw=0.7)
        a.set_title(f"loop broken at {U_NAMES[ch]}")
        a.set_ylabel("magnitude [-]")
        a.grid(alpha=0.3, which="both")
        ph = np.degrees(np.unwrap(np.angle(r)))
        ph = ph - 360.0 * np.ceil(ph[0] / 360.0)
        ap.semilogx(omega, ph, color="k")
        lo, hi = float(ph.min()) - 30.0, float(ph.max()) + 30.0
        for c in np.arange(-180.0 + 360.0 * np.floor((lo + 180.0) / 360.0), hi, 360.0):
            if lo <= c <= hi:
                ap.axhline(c, color="0.6", lw=0.6, ls="--")  # the -180 deg line(s)
        ap.set_ylim(lo, hi)
        ap.set_ylabel("phase of L [deg]")
        ap.grid(alpha=0.3, which="both")
        an = axs_n.flat[ch]
        an.plot(r.real, r.imag, color="k", lw=0.9)
        an.plot(r.real, -r.imag, color="k", lw=0.6, ls="--")
        an.plot(circle.real, circle.imag, color="0.7", lw=0.6)
        an.plot([-1], [0], "+", color="#d62728", ms=9)
        an.set_xlim(-3, 3)
        an.set_ylim(-3, 3)
        an.set_aspect("equal")
        an.set_xlabel("Re L [-]")
        an.set_ylabel("Im L [-]")
        an.set_title(f"Nyquist, loop broken at {U_NAMES[ch]}")
        an.grid(alpha=0.3)
    for a in axs[[1, 3]].flat:
        a.set_xlabel("omega [rad/s]")
    axs[0, 0].legend(fontsize=8)
    files.append(save_figure(fig, d / "loops_sensitivity.png"))
    fig, axs = plt.subplots(1, 3, figsize=(11, 3.5), constrained_layout=True)
    wd, wn_ = wind_to_error(lin_d, omega), wind_to_error(lin_n, omega)
    for a, ax in zip(axs, "xyz"):
        a.loglog(omega, wd[ax], color="#1f77b4", label="with observer (designed)")
        a.loglog(omega, wn_[ax], color="#7f7f7f", label="without observer")
        a.set_title(f"F_{ax} -> e_{ax}")
        a.set_xlabel("omega [rad/s]")
        a.set_ylabel("|e / F| [m/N]")
        a.grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=8)
    files.append(save_figure(fig, d / "loops_wind_to_error.png"))
    fig, a = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    p = lin_d.poles()
    a.plot(p.real, p.imag, "x", color="#1f77b4", label="closed loop (designed)")
    a.axvline(0, color="k", lw=0.6)
    a.set_xlabel("Re [1/s]")
    a.set_ylabel("Im [rad/s]")
    a.set_xscale("symlog", linthresh=1)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    files.append(save_figure(fig, d / "loops_poles.png"))
    return files


def write_loop_plots(systems, gains, plant, thrust_model: str, omega, plot_dir) -> list:
    """The loop figures of ``quadload loops --plot`` (PNG) from a hover loop analysis.

    Parameters
    ----------
    systems : (StateSpace, StateSpace, StateSpace)
        The linearised closed loop, plant and controller (``loops_summary(...,
        return_systems=True)``).
    gains : Gains
    plant : PlantParams
    thrust_model : {"commanded", "body"}
    omega : array
        Frequencies [rad/s].
    plot_dir : path-like
        The folder written.

    Returns
    -------
    list of str
        The files written.
    """
    lin_d, Pl, Kl = systems
    nctrl = make_controller("none", gains=gains)
    ref = hover_reference()
    lin_n = linearize_loop(nctrl, plant, ref, equilibrium(nctrl, plant, ref, thrust_model),
                           thrust_model=thrust_model)[0]
    return plot_loops(Pl, Kl, lin_d, lin_n, np.asarray(omega, float), plot_dir)
