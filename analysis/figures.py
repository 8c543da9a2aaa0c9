"""The paper's Figures 3-11, re-made from scenario runs; each function returns a Figure.

Colours are fixed per controller across every figure of the toolkit (``COLORS``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from quadload.io import atomic_path, ensure_writable_dir  # noqa: E402
from quadload.scenarios import ScenarioRun  # noqa: E402

__all__ = ["COLORS", "LABELS", "figure_functions", "write_scenario_outputs", "save_figure"]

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
}
LABELS = {
    "designed": "designed (NDO + mass law)",
    "with_convergence": "with convergence term",
    "without_convergence": "without convergence term",
    "ado": "adaptive disturbance observer",
    "adoa": "ADOA",
    "none": "no observer",
    "smc": "SMC",
}
AXIS_LABELS = {"x": "x [m]", "y": "y [m]", "z": "z [m]", "psi": "psi [rad]"}


def _rows(run, i):
    return run.result.valid_rows(i)


def _series(run, name, i):
    n = _rows(run, i)
    return run.result.t[:n], run.result.series(name)[i, :n]


def _legend_title(run):
    tm = run.result.meta.get("thrust_model", "")
    return f"seed {run.seeds[0]}, thrust model {tm}"


def fig_wind(run: ScenarioRun):
    """Fig. 3: the Dryden gust velocities and rates of the first run."""
    t, g = _series(run, "gust", 0)
    fig, axs = plt.subplots(2, 1, figsize=(7.5, 5), sharex=True, constrained_layout=True)
    for k, lab in enumerate(("V_x", "V_y", "V_z")):
        axs[0].plot(t, g[:, k], lw=0.8, label=lab)
    for k, lab in enumerate(("p", "q", "r")):
        axs[1].plot(t, g[:, 3 + k], lw=0.8, label=lab)
    axs[0].set_ylabel("gust velocity [m/s]")
    axs[1].set_ylabel("gust rate [rad/s]")
    axs[1].set_xlabel("time t [s]")
    for a in axs:
        a.legend(ncol=3, fontsize=8)
        a.grid(alpha=0.3)
    axs[0].set_title(f"Dryden wind (Fig. 3), {_legend_title(run)}")
    return fig


def fig_tracking(run: ScenarioRun, title: str):
    """Figs. 4, 9: the trajectory in 3-D for each controller against the reference."""
    fig = plt.figure(figsize=(7.5, 5.5), constrained_layout=True)
    ax = fig.add_subplot(111, projection="3d")
    t, ref = _series(run, "reference", 0)
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color=COLORS["reference"], ls="--", lw=1,
            label="reference")
    for name in run.names:
        i = run.index(name)
        _, q = _series(run, "q", i)
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color=COLORS[name], lw=1,
                label=LABELS[name] + ("" if run.result.status[i] == 1 else " (diverged)"))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_errors(run: ScenarioRun, title: str, axes=("x", "y", "z", "psi")):
    """Figs. 7, 10: tracking errors over time per controller."""
    fig, axs = plt.subplots(len(axes), 1, figsize=(7.5, 1.7 * len(axes) + 1), sharex=True,
                            constrained_layout=True, squeeze=False)
    idx = {"x": ("e_xi1", 0), "y": ("e_xi1", 1), "z": ("e_xi1", 2), "psi": ("e_eta1", 2)}
    for a, axn in zip(axs[:, 0], axes):
        ser, k = idx[axn]
        for name in run.names:
            t, e = _series(run, ser, run.index(name))
            a.plot(t, e[:, k], color=COLORS[name], lw=0.9, label=LABELS[name])
        a.set_ylabel("error " + AXIS_LABELS[axn])
        a.axvspan(*run.result.window, color="0.9", zorder=-1)
        a.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8)
    axs[-1, 0].set_xlabel("time t [s] (shaded: metric window)")
    axs[0, 0].set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_disturbance_estimation(run: ScenarioRun, title="Disturbance estimation error (Fig. 5)"):
    """Fig. 5: d_w_xi - d_hat_w_xi for each controller with an observer."""
    fig, axs = plt.subplots(3, 1, figsize=(7.5, 5.5), sharex=True, constrained_layout=True)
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
            axs[k].plot(t, d[:, k] - dh[:, k], color=COLORS[name], lw=0.8, label=LABELS[name])
    for k, lab in enumerate("xyz"):
        axs[k].set_ylabel(f"d_{lab} - d_hat_{lab} [m/s^2]")
        axs[k].grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    axs[-1].set_xlabel("time t [s]")
    axs[0].set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_mass(run: ScenarioRun, title="Payload-mass estimation error (Fig. 6)"):
    """Fig. 6: m_L - m_hat_L over time."""
    fig, ax = plt.subplots(figsize=(7.5, 3.5), constrained_layout=True)
    for name in run.names:
        if run.scenario.controllers[name].mass_law == "fixed":
            continue
        t, mh = _series(run, "m_hat", run.index(name))
        _, ml = _series(run, "m_l", run.index(name))
        ax.plot(t, ml[:, 0] - mh[:, 0], color=COLORS[name], lw=1, label=LABELS[name])
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("m_L - m_hat_L [kg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_swing(run: ScenarioRun, title="Swing angles (Fig. 8)"):
    fig, axs = plt.subplots(2, 1, figsize=(7.5, 4.5), sharex=True, constrained_layout=True)
    for name in run.names:
        t, q = _series(run, "q", run.index(name))
        for k in range(2):
            axs[k].plot(t, q[:, 3 + k], color=COLORS[name], lw=0.9, label=LABELS[name])
    axs[0].set_ylabel("alpha [rad]")
    axs[1].set_ylabel("beta [rad]")
    axs[1].set_xlabel("time t [s]")
    for a in axs:
        a.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    axs[0].set_title(f"{title}, {_legend_title(run)}")
    return fig


def fig_estimates(run: ScenarioRun, name="designed",
                  title="Estimates of the observer and the mass law (Fig. 11)"):
    """Fig. 11: d_hat against d and m_hat against m_L for one controller."""
    i = run.index(name)
    fig, axs = plt.subplots(4, 1, figsize=(7.5, 7), sharex=True, constrained_layout=True)
    t, fw = _series(run, "wind_force", i)
    _, ml = _series(run, "m_l", i)
    _, dh = _series(run, "d_hat_xi", i)
    _, mh = _series(run, "m_hat", i)
    d = fw[:, :3] / (run.scenario.plant.m_q + ml)
    for k, lab in enumerate("xyz"):
        axs[k].plot(t, d[:, k], color="k", lw=0.7, label=f"d_{lab} (wind)")
        axs[k].plot(t, dh[:, k], color=COLORS[name], lw=0.8, label=f"d_hat_{lab}")
        axs[k].set_ylabel("[m/s^2]")
        axs[k].legend(fontsize=7, ncol=2)
        axs[k].grid(alpha=0.3)
    axs[3].plot(t, ml[:, 0], color="k", lw=1, label="m_L")
    axs[3].plot(t, mh[:, 0], color=COLORS[name], lw=1, label="m_hat_L")
    axs[3].set_ylabel("mass [kg]")
    axs[3].set_xlabel("time t [s]")
    axs[3].legend(fontsize=7)
    axs[3].grid(alpha=0.3)
    axs[0].set_title(f"{title}: {LABELS[name]}, {_legend_title(run)}")
    return fig


def figure_functions(run: ScenarioRun) -> dict:
    """The paper-equivalent figures of the scenario of ``run``: {file stem: callable}."""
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


def save_figure(fig, path) -> str:
    """Save atomically and close."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format=Path(path).suffix.lstrip("."))
    plt.close(fig)
    return str(path)


def write_scenario_outputs(run: ScenarioRun, out_dir: Path) -> list:
    """Traces (one npz for the batch, one csv per controller's first seed) and figures (PNG)."""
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
