"""The report's own figures (energy check, Theorem 1, bounds, loops); each returns a Figure.

They share :data:`analysis.report.figures.STYLE` (one style for every figure of the toolkit).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import math  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.linear.spectra import filter_psd, welch_psd  # noqa: E402
from analysis.report.figures import COLORS, WIDTH, legend_below, save_figure  # noqa: E402
from quadload.params import WindParams  # noqa: E402
from quadload.wind import COMPONENTS, generate, spectra  # noqa: E402

__all__ = ["fig_energy", "fig_theorem", "fig_bounds", "fig_loops", "fig_sensitivity",
           "fig_wind_psd"]


def fig_energy(m):
    """Swing angles and the relative drift of E - U.xi under constant thrust.

    Parameters
    ----------
    m : dict
        The model stage's result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axs = plt.subplots(2, 1, figsize=(WIDTH, 4.0), sharex=True, constrained_layout=True)
    axs[0].plot(m["t"], m["q"][:, 3], label=r"$\alpha$")
    axs[0].plot(m["t"], m["q"][:, 4], label=r"$\beta$")
    axs[0].set_ylabel("swing angle [rad]")
    legend_below(fig, axs[0], ncol=2)
    axs[1].plot(m["t"], m["drift"], color="k", lw=0.8)
    axs[1].set_ylabel(r"$(E - U\cdot\xi)$ drift [-]")
    axs[1].set_xlabel("time t [s]")
    axs[0].set_title(f"Energy check under constant thrust, RK4 dt = 1 ms; "
                     f"max |drift| = {m['max_drift']:.2e}")
    return fig


def fig_wind_psd(wind, quick: bool):
    """The six Dryden spectra against the filters and a Welch estimate (analysis.linear.spectra).

    Parameters
    ----------
    wind : WindParams
    quick : bool
        Fewer samples.

    Returns
    -------
    matplotlib.figure.Figure
    """

    fig = plot_wind(wind, None, samples=2**15 if quick else 2**16, dt=1e-2, seed=1)
    fig.set_size_inches(WIDTH, 5.4)
    for a in fig.axes:
        _sparse_log_ticks(a)
        a.tick_params(labelsize=7)
        a.xaxis.label.set_size(7.5)
        a.yaxis.label.set_size(7)
    fig.axes[0].legend(fontsize=6, loc="lower left")
    fig._suptitle.set_size(9)
    return fig


def _sparse_log_ticks(ax, numticks=5):
    """A few labelled decades and no minor ticks on log axes: readable, and fast to draw."""
    from matplotlib.ticker import LogLocator, NullLocator

    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale == "log":
            axis.set_major_locator(LogLocator(base=10, numticks=numticks))
            axis.set_minor_locator(NullLocator())


def fig_theorem(th):
    """Theorem 1's e(t) along a run against its ultimate bound 2b/a.

    Parameters
    ----------
    th : dict
        The Theorem 1 stage's result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(WIDTH, 3.2), constrained_layout=True)
    t = np.asarray(th["series"]["t"])
    e = np.asarray(th["series"]["e"])
    ax.semilogy(t, e, color=COLORS["designed"], lw=0.9,
                label="e(t), designed, Scenario 3 (every 10th step)")
    top = (th.get("empirical") or {}).get("max_e")
    if top is not None and np.isfinite(top):  # the table's maximum, over every step
        ax.axhline(top, color=COLORS["designed"], ls="-.", lw=0.7,
                   label=f"max e = {top:.4g} over every step")
    a4 = th.get("assumptions", {}).get("4", {}).get("holds", True)
    for key, ls, color in (("printed", "--", "#d62728"), ("corrected", ":", "#8a5a00")):
        rd = th.get(key, {"bound": th.get("bound")} if key == "printed" else None)
        b = None if rd is None else rd.get("bound")
        if b is not None and np.isfinite(b):
            na = "" if a4 else ", not applicable: Assumption 4 fails"
            ax.axhline(b, color=color, ls=ls, label=f"{key} 2b/a = {b:.4g}{na}")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"e(t) [SI$^2$: sum of squared SI errors]")
    ax.grid(alpha=0.3, which="both")
    legend_below(fig, ax, ncol=2)
    ax.set_title("Theorem 1: error along a run against the ultimate bound")
    return fig


def fig_bounds(tu):
    """Bounds on e (2b/a, LMI) and the simulated peak, paper against tuned gains.

    Parameters
    ----------
    tu : dict
        The tuning stage's result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(WIDTH, 3.0), constrained_layout=True)
    labels = ["2b/a", "L1 peak bound", "LMI bound", "simulated peak e"]
    p = [tu["bound_paper"], tu.get("l1_bound_paper"), tu["lmi_bound_paper"],
         tu["simulated_peak_error_paper"]]
    q = [tu["bound_tuned"], tu.get("l1_bound_tuned"), tu["lmi_bound_tuned"],
         tu["simulated_peak_error_tuned"]]
    p, q = ([np.nan if v is None else v for v in x] for x in (p, q))  # a diverged run: no bar
    x = np.arange(len(labels))
    ax.bar(x - 0.2, p, 0.4, label="paper gains (Table 3)", color=COLORS["designed"])
    ax.bar(x + 0.2, q, 0.4, label="tuned gains", color=COLORS["smc"])
    ax.set_yscale("log")
    ax.set_xticks(x, labels)
    ax.set_ylabel(r"bound on / peak of e [SI$^2$]")
    ax.grid(False)
    ax.grid(alpha=0.3, axis="y", which="major")
    ax.legend()
    ax.set_title("Bounds after the fact and simulated peak, Scenario 3")
    return fig


def _symlog_ticks(ax, values, linthresh=1.0):
    """Major ticks at 0 and at +-10^k over the data only: no cluster of labels near 0."""
    v = np.abs(np.asarray(values))
    top = int(np.ceil(np.log10(max(v.max(), linthresh * 10))))
    neg = [-(10.0 ** k) for k in range(top, -1, -1)] if np.any(np.asarray(values) < 0) else []
    pos = [10.0 ** k for k in range(0, top + 1)] if np.any(np.asarray(values) > linthresh) else []
    ticks = neg + [0.0] + pos
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_locator(plt.NullLocator())


def fig_loops(lp):
    """Poles at hover (symmetric-log real axis) and wind force to position error.

    Parameters
    ----------
    lp : dict
        The loops stage's result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axs = plt.subplots(1, 2, figsize=(WIDTH, 3.3), constrained_layout=True)
    p = np.array(lp["closed_loop_poles"])
    o = np.array(lp["open_loop_poles"])
    axs[0].plot(o[:, 0], o[:, 1], "o", mfc="none", color="0.5", label="open loop")
    axs[0].plot(p[:, 0], p[:, 1], "x", color=COLORS["designed"], label="closed loop")
    sw = lp["swing_mode"]["closed_loop_pole"]
    if sw:
        axs[0].plot([sw[0]], [sw[1]], "s", mfc="none", color="#d62728", ms=9,
                    label="swing mode")
    axs[0].axvline(0, color="k", lw=0.6)
    axs[0].set_xscale("symlog", linthresh=1.0)
    _symlog_ticks(axs[0], np.concatenate([p[:, 0], o[:, 0]]))
    axs[0].set_xlabel("Re(s) [1/s] (symmetric log)")
    axs[0].set_ylabel("Im(s) [rad/s]")
    axs[0].legend(loc="upper left", fontsize=6.5)
    axs[0].set_title("poles at hover")
    w = np.asarray(lp["wind_to_error"]["omega_rad_s"])
    for ax_, c in zip("xyz", ("-", "--", ":")):
        axs[1].loglog(w, lp["wind_to_error"]["with_observer"][ax_], c, color=COLORS["designed"],
                      label=f"{ax_}, with observer")
        axs[1].loglog(w, lp["wind_to_error"]["without_observer"][ax_], c, color=COLORS["none"],
                      label=f"{ax_}, without observer")
    axs[1].set_xlabel(r"$\omega$ [rad/s]")
    axs[1].set_ylabel("|position error / wind force| [m/N]")
    _sparse_log_ticks(axs[1], 6)
    axs[1].legend(fontsize=6, loc="lower left")
    axs[1].set_title("wind force to position error")
    return fig


def fig_sensitivity(resp):
    """|L|, |S|, |T| with the loop broken at each actuator channel, from the recorded loop
    responses (:func:`analysis.report.stages.stage_loop_response`).

    Parameters
    ----------
    resp : dict
        The recorded loop responses.

    Returns
    -------
    matplotlib.figure.Figure
    """
    om = np.asarray(resp["omega_rad_s"])
    fig, axs = plt.subplots(2, 3, figsize=(WIDTH, 4.6), sharex=True, constrained_layout=True)
    for (ch, rr), a in zip(resp["channels"].items(), axs.flat):
        r = np.asarray(rr["re"]) + 1j * np.asarray(rr["im"])
        a.loglog(om, np.abs(r), label="|L|", color="k")
        a.loglog(om, np.abs(1 / (1 + r)), label="|S|", color="#1f77b4")
        a.loglog(om, np.abs(r / (1 + r)), label="|T|", color="#ff7f0e")
        a.axhline(1, color="0.6", lw=0.6)
        _sparse_log_ticks(a, 5)
        a.set_title(f"broken at {ch.replace('_', ' ')}", fontsize=8)
        a.grid(alpha=0.3, which="both")
    for a in axs[-1]:
        a.set_xlabel(r"$\omega$ [rad/s]")
    for a in axs[:, 0]:
        a.set_ylabel("magnitude [-]")
    axs[0, 0].legend(fontsize=6.5, loc="lower left")
    fig.suptitle("Loop, sensitivity and complementary sensitivity per actuator channel (hover)",
                 fontsize=9)
    return fig


def plot_wind(wind: WindParams, path, samples: int = 2**16, dt: float = 1e-2, seed: int = 0,
              fig=None):
    """Phi, |G|^2 (exact and paper forms) and a Welch estimate per component, log-log.

    Parameters
    ----------
    wind : WindParams
    path : path-like or None
        The figure's file; None returns the figure instead of writing it.
    samples : int
        Samples of the Welch estimate.
    dt : float
        Their step [s].
    seed : int
    fig : object, optional
        Not used (the figure is made here).

    Returns
    -------
    str or matplotlib.figure.Figure
        The path written, or the figure when ``path`` is None.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    om = np.logspace(-3, 3, 600)
    ph = spectra(om, wind)
    ge = filter_psd(wind, om, "exact")
    gp = filter_psd(wind, om, "paper")
    x = generate(wind, samples, dt, seed)
    fig, axs = plt.subplots(2, 3, figsize=(11, 6.5), constrained_layout=True)
    lin, ang = r"m$^2$ s$^{-2}$ per rad/s", r"rad$^2$ s$^{-2}$ per rad/s"
    units = {"u": lin, "v": lin, "w": lin, "p": ang, "q": ang, "r": ang}
    for a, (i, k) in zip(axs.flat, enumerate(COMPONENTS)):
        w_, p_, nu = welch_psd(x[:, i], dt, min(samples, 2**12))
        a.loglog(w_[1:], p_[1:], color="0.6", lw=0.8, label=f"Welch ({wind.form}, dt = {dt:g} s)")
        a.loglog(om, ph[k], "k", lw=1.5, label=r"$\Phi$ (Eq. 7, two-sided)")
        a.loglog(om, ge[k], "--", color="#1f77b4", lw=1, label=r"$|G|^2$ exact")
        a.loglog(om, gp[k], ":", color="#d62728", lw=1.2, label=r"$|G|^2$ paper")
        a.axvline(math.pi / dt, color="0.8", lw=0.8)
        a.set_title(k)
        a.set_xlabel(r"$\omega$ [rad/s]")
        a.set_ylabel(rf"$\Phi_{k}$ [{units[k]}]")
        a.grid(alpha=0.3, which="both")
        lo = max(ph[k][ph[k] > 0].min(), ph[k].max() * 1e-8)
        a.set_ylim(lo, ph[k].max() * 10)
    legend_below(fig, axs[0, 0], ncol=4)
    fig.suptitle(f"Dryden PSD: h = {wind.altitude:g} m, $u_0$ = {wind.w20:g} m/s (at 20 ft), "
                 f"V = {wind.airspeed_used:g} m/s, {wind.scales.upper()}")
    if path is None:
        return fig

    return save_figure(fig, path)
