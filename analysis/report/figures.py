"""The paper's Figures 3-11, re-made from scenario runs; each function returns a Figure.

One style for every figure of the toolkit (``STYLE``, applied on import; sizes fit an A4 text
column, so the fonts print at their size); colours fixed per controller (``COLORS``). Every
time plot shades the metric window, and a diverged run ends in a cross at its divergence time,
named "diverged at t = ... s" in the legend.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quadload.io import atomic_path, ensure_writable_dir  # noqa: E402
from quadload.scenarios import ScenarioRun  # noqa: E402

__all__ = ["COLORS", "LABELS", "STYLE", "WIDTH", "figure_functions", "write_scenario_outputs",
           "save_figure", "run_label", "mark_divergence", "shade_window"]

WIDTH = 6.3  # [in]: the A4 text column of the report
STYLE = {
    "font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5, "ytick.labelsize": 7.5, "lines.linewidth": 0.9,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5, "legend.framealpha": 0.85,
    "axes.spines.top": False, "axes.spines.right": False, "figure.dpi": 100,
    "svg.fonttype": "path", "svg.hashsalt": "quadload", "pdf.fonttype": 42,
    "axes.formatter.limits": (-3, 4), "axes.formatter.use_mathtext": True,
}
matplotlib.rcParams.update(STYLE)

COLORS = {
    "reference": "#000000",
    "designed": "#1f77b4",
    "with_convergence": "#1f77b4",
    "ado": "#ff7f0e",
    "adoa": "#d62728",
    "none": "#7f7f7f",
    "without_convergence": "#9467bd",
    "smc": "#2ca02c",
    "paper": "#8c564b",
    "swing_damping": "#e377c2",
}
LABELS = {
    "designed": "designed (NDO + mass law)",
    "with_convergence": "with convergence term",
    "without_convergence": "without convergence term",
    "ado": "adaptive disturbance observer",
    "adoa": "ADOA",
    "none": "no observer",
    "smc": "SMC",
    "swing_damping": "swing damping (beyond the paper)",
}
AXIS_LABELS = {"x": "x [m]", "y": "y [m]", "z": "z [m]", "psi": r"$\psi$ [rad]"}
#: an axis's error symbol in a plot's mathtext
AXIS_TEX = {"x": "e_x", "y": "e_y", "z": "e_z", "psi": r"e_\psi"}
#: an actuator channel's symbol in a plot's mathtext
CHANNEL_TEX = {"U_x": "$U_x$", "U_y": "$U_y$", "U_z": "$U_z$", "tau_phi": r"$\tau_\phi$",
               "tau_theta": r"$\tau_\theta$", "tau_psi": r"$\tau_\psi$"}


def _rows(run, i):
    return run.result.valid_rows(i)


def _series(run, name, i):
    n = _rows(run, i)
    return run.result.t[:n], run.result.series(name)[i, :n]


def run_label(run, name: str) -> str:
    """The legend label of a controller's first run: "diverged at t = ... s" if it diverged.

    Parameters
    ----------
    run : ScenarioRun
    name : str
        The controller.

    Returns
    -------
    str
    """
    i = run.index(name)
    lab = LABELS.get(name, name)
    if run.result.status[i] != 1:
        lab += f" (diverged at t = {run.result.t_end[i]:.2f} s)"
    return lab


def mark_divergence(ax, run, name: str, x, y, z=None):
    """A cross at the last finite point of a diverged run (nothing for a finished one).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    run : ScenarioRun
    name : str
        The controller.
    x, y : ndarray
        The plotted series of its first run.
    z : ndarray, optional
        The third coordinate of a 3-D plot.
    """
    i = run.index(name)
    if run.result.status[i] == 1 or len(x) == 0:
        return
    kw = dict(marker="x", ms=8, mew=2, color=COLORS.get(name, "k"), ls="none", zorder=5)
    if z is None:
        ax.plot([x[-1]], [y[-1]], **kw)
    else:
        ax.plot([x[-1]], [y[-1]], [z[-1]], **kw)


def shade_window(ax, run):
    """Shade the metric window (the interval the tables' maxima are taken over).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    run : ScenarioRun
    """
    ax.axvspan(*run.result.window, color="0.92", zorder=-1, lw=0)


def _legend_title(run):
    tm = run.result.meta.get("thrust_model", "")
    who = f"seed {run.seeds[0]}" if run.scenario.wind is not None else "windless (one run)"
    return f"{who}, thrust model {tm}"


def legend_below(fig, *axes, ncol=None, fontsize=7):
    """One legend under the figure's axes (never over the data) of the lines of ``axes``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure with the constrained layout (it makes room for the legend).
    *axes : matplotlib.axes.Axes
        The axes whose labelled lines the legend lists (a label once).
    ncol : int or None
        Columns (default: up to 4 entries a row).
    fontsize : float
    """
    seen = {}
    for a in axes:
        for h, lab in zip(*a.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center",
                   ncol=ncol or min(len(seen), 4), fontsize=fontsize, frameon=False)


def _finish(fig, axs, run, title, legend_ax=None, ncol=None):
    """Title, legend (of ``legend_ax``, under the axes) and the time label, the same on every
    time plot."""
    axs = list(np.atleast_1d(axs).ravel())
    legend_below(fig, *(np.atleast_1d(legend_ax) if legend_ax is not None else axs[:1]),
                 ncol=ncol)
    axs[-1].set_xlabel("time t [s] (shaded: metric window)")
    axs[0].set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_wind(run: ScenarioRun):
    """Fig. 3: the Dryden gust velocities and rates of the first run."""
    t, g = _series(run, "gust", 0)
    fig, axs = plt.subplots(2, 1, figsize=(WIDTH, 4.2), sharex=True, constrained_layout=True)
    for k, lab in enumerate(("$V_x$", "$V_y$", "$V_z$")):
        axs[0].plot(t, g[:, k], lw=0.7, label=lab)
    for k, lab in enumerate(("$p$", "$q$", "$r$")):
        axs[1].plot(t, g[:, 3 + k], lw=0.7, label=lab)
    axs[0].set_ylabel("gust velocity [m/s]")
    axs[1].set_ylabel("gust rate [rad/s]")
    for a in axs:
        shade_window(a, run)
    return _finish(fig, axs, run, "Dryden wind (Fig. 3)", legend_ax=axs, ncol=6)


def fig_tracking(run: ScenarioRun, title: str):
    """Figs. 4, 9: the trajectory in 3-D for each controller against the reference."""
    fig = plt.figure(figsize=(WIDTH, 4.6), constrained_layout=True)
    ax = fig.add_subplot(111, projection="3d")
    t, ref = _series(run, "reference", 0)
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color=COLORS["reference"], ls="--", lw=1,
            label="reference")
    for name in run.names:
        _, q = _series(run, "q", run.index(name))
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color=COLORS[name], lw=1, label=run_label(run, name))
        mark_divergence(ax, run, name, q[:, 0], q[:, 1], q[:, 2])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left")
    ax.set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_errors(run: ScenarioRun, title: str, axes=("x", "y", "z", "psi")):
    """Figs. 7, 10: tracking errors over time per controller."""
    fig, axs = plt.subplots(len(axes), 1, figsize=(WIDTH, 1.4 * len(axes) + 0.9), sharex=True,
                            constrained_layout=True, squeeze=False)
    idx = {"x": ("e_xi1", 0), "y": ("e_xi1", 1), "z": ("e_xi1", 2), "psi": ("e_eta1", 2)}
    for a, axn in zip(axs[:, 0], axes):
        ser, k = idx[axn]
        for name in run.names:
            t, e = _series(run, ser, run.index(name))
            a.plot(t, e[:, k], color=COLORS[name], label=run_label(run, name))
            mark_divergence(a, run, name, t, e[:, k])
        a.set_ylabel("error " + AXIS_LABELS[axn])
        shade_window(a, run)
    return _finish(fig, axs[:, 0], run, title)


def fig_disturbance_estimation(run: ScenarioRun, title="Disturbance estimation error (Fig. 5)"):
    """Fig. 5: d_w_xi - d_hat_w_xi for each controller with an observer."""
    fig, axs = plt.subplots(3, 1, figsize=(WIDTH, 4.8), sharex=True, constrained_layout=True)
    m_q = run.scenario.plant.m_q
    for name in run.names:
        cfg = run.scenario.controllers[name]
        if cfg.observer == "none":
            continue
        i = run.index(name)
        t, fw = _series(run, "wind_force", i)
        _, ml = _series(run, "m_l", i)
        _, dh = _series(run, "d_hat_xi", i)
        d = fw[:, :3] / (m_q + ml)
        for k in range(3):
            axs[k].plot(t, d[:, k] - dh[:, k], color=COLORS[name], lw=0.7,
                        label=run_label(run, name))
            mark_divergence(axs[k], run, name, t, d[:, k] - dh[:, k])
    for k, lab in enumerate("xyz"):
        axs[k].set_ylabel(f"$d_{lab} - \\hat d_{lab}$ [m/s$^2$]")
        shade_window(axs[k], run)
    return _finish(fig, axs, run, title)


def fig_mass(run: ScenarioRun, title="Payload-mass estimation error (Fig. 6)"):
    """Fig. 6: m_L - m_hat_L over time."""
    fig, ax = plt.subplots(figsize=(WIDTH, 3.0), constrained_layout=True)
    for name in run.names:
        if run.scenario.controllers[name].mass_law == "fixed":
            continue
        t, mh = _series(run, "m_hat", run.index(name))
        _, ml = _series(run, "m_l", run.index(name))
        ax.plot(t, ml[:, 0] - mh[:, 0], color=COLORS[name], lw=1, label=run_label(run, name))
        mark_divergence(ax, run, name, t, ml[:, 0] - mh[:, 0])
    ax.axhline(0, color="k", lw=0.5)
    ax.set_ylabel("$m_L - \\hat m_L$ [kg]")
    shade_window(ax, run)
    return _finish(fig, ax, run, title)


def fig_swing(run: ScenarioRun, title="Swing angles (Fig. 8)"):
    fig, axs = plt.subplots(2, 1, figsize=(WIDTH, 3.8), sharex=True, constrained_layout=True)
    for name in run.names:
        t, q = _series(run, "q", run.index(name))
        for k in range(2):
            axs[k].plot(t, q[:, 3 + k], color=COLORS[name], label=run_label(run, name))
            mark_divergence(axs[k], run, name, t, q[:, 3 + k])
    axs[0].set_ylabel("swing $\\alpha$ [rad]")
    axs[1].set_ylabel("swing $\\beta$ [rad]")
    for a in axs:
        shade_window(a, run)
    return _finish(fig, axs, run, title)


def fig_estimates(run: ScenarioRun, name="designed",
                  title="Estimates (Fig. 11)"):
    """Fig. 11: d_hat against d and m_hat against m_L for one controller."""
    i = run.index(name)
    fig, axs = plt.subplots(4, 1, figsize=(WIDTH, 6.2), sharex=True, constrained_layout=True)
    t, fw = _series(run, "wind_force", i)
    _, ml = _series(run, "m_l", i)
    _, dh = _series(run, "d_hat_xi", i)
    _, mh = _series(run, "m_hat", i)
    d = fw[:, :3] / (run.scenario.plant.m_q + ml)
    for k, lab in enumerate("xyz"):
        axs[k].plot(t, d[:, k], color="k", lw=0.6, label=f"$d_{lab}$ (wind)")
        axs[k].plot(t, dh[:, k], color=COLORS[name], lw=0.8, label=f"$\\hat d_{lab}$")
        mark_divergence(axs[k], run, name, t, dh[:, k])
        axs[k].set_ylabel(f"$d_{lab}$ [m/s$^2$]")
        axs[k].legend(ncol=2, loc="best")
    axs[3].plot(t, ml[:, 0], color="k", lw=1, label="$m_L$")
    axs[3].plot(t, mh[:, 0], color=COLORS[name], lw=1, label="$\\hat m_L$")
    mark_divergence(axs[3], run, name, t, mh[:, 0])
    axs[3].set_ylabel("mass [kg]")
    axs[3].legend(loc="best")
    for a in axs:
        shade_window(a, run)
    axs[-1].set_xlabel("time t [s] (shaded: metric window)")
    axs[0].set_title(f"{title}: {run_label(run, name)}, {_legend_title(run)}")
    return fig


def figure_functions(run: ScenarioRun) -> dict:
    """The paper-equivalent figures of the scenario of ``run``: {file stem: callable}.

    Parameters
    ----------
    run : ScenarioRun

    Returns
    -------
    dict
        ``{file stem: callable returning a Figure}``.
    """
    n = run.scenario.number
    figs = {}
    if n == 1:
        figs["fig03_wind"] = lambda: fig_wind(run)
        figs["fig04_tracking"] = lambda: fig_tracking(run, "Trajectory tracking in wind (Fig. 4)")
        figs["fig05_disturbance_error"] = lambda: fig_disturbance_estimation(run)
        figs["fig04b_errors"] = lambda: fig_errors(run, "Tracking errors in wind (Table 4)")
    elif n == 2:
        figs["fig06_mass_error"] = lambda: fig_mass(run)
        figs["fig07_altitude_error"] = lambda: fig_errors(run, "Altitude error (Fig. 7)", ("z",))
    elif n == 3:
        figs["fig08_swing"] = lambda: fig_swing(run)
        figs["fig09_tracking"] = lambda: fig_tracking(
            run, "Tracking with payload changes and wind (Fig. 9)")
        figs["fig10_errors"] = lambda: fig_errors(run, "Tracking errors (Fig. 10)")
        if "designed" in run.names:
            figs["fig11_estimates"] = lambda: fig_estimates(run)
    else:
        figs["errors"] = lambda: fig_errors(run, f"Scenario {n}: tracking errors")
        figs["swing"] = lambda: fig_swing(run)
    return figs


def _meta(path):
    # no timestamp in vector files: same run, same bytes
    ext = Path(path).suffix.lower()
    return {"Date": None} if ext in (".svg", ".pdf") else None


def save_figure(fig, path) -> str:
    """Save atomically and close.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like

    Returns
    -------
    str
        The path written.
    """
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format=Path(path).suffix.lstrip("."), metadata=_meta(path))
    plt.close(fig)
    return str(path)


def write_scenario_outputs(run: ScenarioRun, out_dir: Path) -> list:
    """Traces (one npz for the batch, one csv per controller's first seed) and figures (PNG).

    Parameters
    ----------
    run : ScenarioRun
    out_dir : pathlib.Path
        The output folder.

    Returns
    -------
    list of str
        The files written.
    """
    d = ensure_writable_dir(out_dir)
    n = run.scenario.number
    files = []
    p = d / f"scenario{n}.npz"
    run.result.to_npz(p)
    files.append(str(p))
    for name in run.names:
        p = d / f"scenario{n}_{name}.csv"
        run.result.to_csv(p, run=run.index(name))
        files.append(str(p))
    for stem, make in figure_functions(run).items():
        files.append(save_figure(make(), d / f"scenario{n}_{stem}.png"))
    return files
