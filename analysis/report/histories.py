"""Time histories over all the seeds a scenario ran (median and 5-95 % band), control effort
against the rotors' limits, and the readings compared, drawn from the report's records.

Each function takes a :class:`quadload.scenarios.ScenarioRun` (every seed of every controller
is in its result) or the reproduction record and returns a Figure; nothing is simulated here.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogLocator, NullFormatter  # noqa: E402

from analysis.report.evidence import ctl_name  # noqa: E402
from analysis.report.figures import (  # noqa: E402
    AXIS_TEX,
    COLORS,
    LABELS,
    WIDTH,
    legend_below,
    shade_window,
)

__all__ = ["envelope_growth", "GROWTH", "seed_band", "fig_error_bands", "fig_swing_bands",
           "fig_effort", "rotor_limits", "fig_readings", "fig_ecdf", "error_psd",
           "fig_error_psd"]

_ERR = {"x": ("e_xi1", 0, "m"), "y": ("e_xi1", 1, "m"), "z": ("e_xi1", 2, "m"),
        "psi": ("e_eta1", 2, "rad")}


#: an error envelope that grows by more than this factor over the metric window is reported as
#: a growing error (an oscillation the window's maximum alone does not show)
GROWTH = 2.0


def envelope_growth(run, name: str, seed_index: int = 0):
    """The largest tracking error |(e_x, e_y, e_z)| in the last quarter of the metric window
    over the largest in its first quarter, for one controller's run; None for a diverged run
    or an empty window.

    Parameters
    ----------
    run : ScenarioRun
    name : str
    seed_index : int

    Returns
    -------
    float or None
    """
    res = run.result
    i = run.index(name, seed_index)
    if res.status[i] != 1:
        return None
    t0, t1 = res.window
    q = (t1 - t0) / 4.0
    e = np.linalg.norm(res.series("e_xi1")[i], axis=-1)
    first = e[(res.t >= t0) & (res.t <= t0 + q)]
    last = e[(res.t >= t1 - q) & (res.t <= t1)]
    if first.size == 0 or last.size == 0 or first.max() <= 0:
        return None
    return float(last.max() / first.max())


def seed_band(run, name: str, series: str, col: int):
    """Median and 5-95 % band over the finished seeds of one controller's ``series[:, col]``
    (absolute value), and the number of seeds it rests on.

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run over its seeds.
    name : str
        The controller.
    series : str
        A series of the run's result (``"e_xi1"`` tracking error [m], ``"q"`` the generalised
        coordinates, ...).
    col : int
        The column of that series (e.g. 0, 1, 2 for x, y, z; 3, 4 of ``"q"`` for alpha, beta).

    Returns
    -------
    (t, median, p5, p95, n) or None when no seed finished
    """
    res = run.result
    rows = [i for i in run.runs_of(name) if res.status[i] == 1]
    if not rows:
        return None
    x = np.abs(res.series(series)[rows, :, col])
    p5, med, p95 = np.percentile(x, [5, 50, 95], axis=0)
    return res.t, med, p5, p95, len(rows)


def _diverged(run, name):
    return sum(run.result.status[i] != 1 for i in run.runs_of(name))


def _band_plot(a, run, name, series, col):
    b = seed_band(run, name, series, col)
    c = COLORS.get(name, "k")
    nd = _diverged(run, name)
    lab = LABELS.get(name, name) + (f" ({nd} seed{'s' if nd != 1 else ''} diverged, left out)"
                                    if nd else "")
    if b is None and len(run.seeds) == 1:  # the one run: drawn up to its divergence
        i = run.index(name)
        n = run.result.valid_rows(i)
        a.plot(run.result.t[:n], np.abs(run.result.series(series)[i, :n, col]), color=c,
               lw=0.9, label=LABELS.get(name, name) + f" (diverged at t = "
                                                      f"{run.result.t_end[i]:.2f} s)")
        return
    if b is None:
        a.plot([], [], color=c, label=LABELS.get(name, name) + ": every seed diverged")
        return
    t, med, lo, hi, n = b
    a.fill_between(t, lo, hi, color=c, alpha=0.18, lw=0)
    a.plot(t, med, color=c, lw=0.9, label=lab)


def fig_error_bands(run, axes=("x", "y", "z", "psi")):
    """|e| per axis over time: median (line) and 5-95 % band (shaded) over the seeds.

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run over its seeds; every controller of it is drawn.
    axes : sequence of str
        The axes, one panel each, of "x", "y", "z" (position error [m]) and "psi" (yaw error
        [rad]).

    Returns
    -------
    matplotlib.figure.Figure
        One log-scale panel per axis against time [s], the metric window shaded.
    """
    fig, axs = plt.subplots(len(axes), 1, figsize=(WIDTH, 1.35 * len(axes) + 1.0), sharex=True,
                            constrained_layout=True, squeeze=False)
    for a, ax in zip(axs[:, 0], axes):
        ser, k, unit = _ERR[ax]
        for name in run.names:
            _band_plot(a, run, name, ser, k)
        a.set_yscale("log")
        a.set_ylabel(f"$|{AXIS_TEX[ax]}|$ [{unit}]")
        shade_window(a, run)
    legend_below(fig, axs[0, 0], ncol=3)
    axs[-1, 0].set_xlabel("time t [s] (grey: metric window)")
    axs[0, 0].set_title(f"Tracking errors over {len(run.seeds)} seeds: median and 5-95 % band")
    return fig


def fig_swing_bands(run, extra=()):
    """|alpha| and |beta| of every controller: median and 5-95 % band over the seeds;
    ``extra``: more runs on the same seeds (the swing-damping controller) drawn beside.

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run over its seeds; its metric window is shaded.
    extra : sequence of ScenarioRun
        More runs whose controllers are drawn in the same panels.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, |alpha| and |beta| [rad] against time [s].
    """
    fig, axs = plt.subplots(2, 1, figsize=(WIDTH, 3.6), sharex=True, constrained_layout=True)
    for a, (col, sym) in zip(axs, ((3, r"\alpha"), (4, r"\beta"))):
        for rr in (run, *extra):
            for name in rr.names:
                _band_plot(a, rr, name, "q", col)
        a.set_ylabel(f"$|{sym}|$ [rad]")
        shade_window(a, run)
    legend_below(fig, axs[0], ncol=2)
    axs[-1].set_xlabel("time t [s] (grey: metric window)")
    axs[0].set_title(f"Swing angles over {len(run.seeds)} seeds: median and 5-95 % band"
                     if len(run.seeds) > 1 else "Swing angles, the one deterministic run")
    return fig


def rotor_limits(plant) -> dict:
    """The limits of the "+" rotor set of ``plant.rotors``: total thrust [N] in [0, 4 T_max];
    roll and pitch torque |tau| <= arm T_max [N m] (one rotor pair at full differential);
    yaw |tau_psi| <= 2 (k_m / k_f) T_max [N m] (the two rotors of one spin direction at full
    thrust, the others stopped).

    Parameters
    ----------
    plant : object
        The plant's parameters: ``plant.rotors`` (``thrust_max_per_rotor`` [N],
        ``arm_length`` [m], ``k_drag``, ``k_thrust``) and ``plant.level``.

    Returns
    -------
    dict
        ``{"thrust_N": (0.0, 4 T_max) [N], "torque_rp_Nm": float [N m], "torque_yaw_Nm":
        float [N m], "level": plant.level}`` (the torque limits are bounds on |tau|).
    """
    r = plant.rotors
    tm = r.thrust_max_per_rotor
    return {"thrust_N": (0.0, 4 * tm), "torque_rp_Nm": r.arm_length * tm,
            "torque_yaw_Nm": 2 * r.k_drag / r.k_thrust * tm, "level": plant.level}


def fig_effort(run):
    """Thrust |U| and the three torques of every controller on the first seed, with the rotor
    set's limits (enforced only at the plant level "rotors"; said in the legend).

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run; each controller's first seed is drawn (up to its last valid row),
        the limits from ``run.scenario.plant`` (:func:`rotor_limits`).

    Returns
    -------
    matplotlib.figure.Figure
        Four panels against time [s]: |U| [N] and tau_phi, tau_theta, tau_psi [N m], the
        limits dashed.
    """
    res = run.result
    lim = rotor_limits(run.scenario.plant)
    note = "" if lim["level"] == "rotors" else " (not enforced at plant level " \
        f"{lim['level']})"
    fig, axs = plt.subplots(4, 1, figsize=(WIDTH, 6.0), sharex=True, constrained_layout=True)
    for name in run.names:
        i = run.index(name)
        n = res.valid_rows(i)
        t = res.t[:n]
        c = COLORS.get(name, "k")
        axs[0].plot(t, np.linalg.norm(res.series("thrust")[i, :n], axis=-1), color=c,
                    label=LABELS.get(name, name))
        for k in range(3):
            axs[k + 1].plot(t, res.series("torque")[i, :n, k], color=c)
    axs[0].axhline(lim["thrust_N"][1], color="#d62728", ls="--", lw=0.8,
                   label=f"rotor limit 4 × {lim['thrust_N'][1] / 4:g} N{note}")
    for k, (sym, v) in enumerate(((r"\tau_\phi", lim["torque_rp_Nm"]),
                                  (r"\tau_\theta", lim["torque_rp_Nm"]),
                                  (r"\tau_\psi", lim["torque_yaw_Nm"]))):
        for s in (-1, 1):
            axs[k + 1].axhline(s * v, color="#d62728", ls="--", lw=0.8)
        axs[k + 1].set_ylabel(f"${sym}$ [N m]")
        top = max(abs(x) for ln in axs[k + 1].get_lines()[:-2] for x in ln.get_ydata()) \
            if axs[k + 1].get_lines()[:-2] else v
        axs[k + 1].set_ylim(-1.15 * max(v, top), 1.15 * max(v, top))
    axs[0].set_ylabel("|U| [N]")
    for a in axs:
        shade_window(a, run)
    legend_below(fig, axs[0], ncol=2)
    axs[-1].set_xlabel("time t [s] (grey: metric window)")
    who = f"seed {run.seeds[0]}" if run.scenario.wind is not None else "the one (windless) run"
    axs[0].set_title(f"Thrust and torques, {who}, against the rotor set's limits (dashed)")
    return fig


def fig_readings(data, axes=("x", "y", "z", "psi")):
    """Table 4 under each reading over the paper's value (log scale): a dot per controller and
    axis, the band 0.5-2x shaded; a diverged median is a cross at the top.

    Parameters
    ----------
    data : ReproductionRecord or Mapping
        The reproduction record (:func:`analysis.study.reproduce.reproduce`): ``"paper"``
        ``["table4"]`` ({controller: {axis: maximum absolute error}}) and ``"readings"``
        ({name: {``"table4"``: the same, None where the median diverged}}).
    axes : sequence of str
        The axes per controller, of "x", "y", "z" [m] and "psi" [rad].

    Returns
    -------
    matplotlib.figure.Figure
        The ratios reading / paper [-] on a log scale, one column per controller and axis.
    """
    names = list(data["readings"])
    paper = data["paper"]["table4"]
    rows = [(c, ax) for c in paper for ax in axes]
    fig, a = plt.subplots(figsize=(WIDTH, 3.4), constrained_layout=True)
    a.axhspan(0.5, 2.0, color="0.92", lw=0)
    a.axhline(1.0, color="0.5", lw=0.6)
    width = 0.8 / max(len(names), 1)
    top = 1.0
    for j, n in enumerate(names):
        xs, ys, xd = [], [], []
        for k, (c, ax) in enumerate(rows):
            row = data["readings"][n]["table4"].get(c)
            x = k - 0.4 + width * (j + 0.5)
            if row is None:
                continue
            if row[ax] is None:
                xd.append(x)
            else:
                xs.append(x)
                ys.append(row[ax] / paper[c][ax])
        top = max([top] + ys)
        h = a.plot(xs, ys, "o", ms=3.5, label=f"reading {n}")[0]
        if xd:
            a.plot(xd, [top * 2] * len(xd), "x", color=h.get_color(), ms=5)
    a.set_yscale("log")
    a.set_xticks(range(len(rows)), [ctl_name(c).replace(" ", "\n") + "\n" +
                                    (r"$\psi$" if ax == "psi" else ax) for c, ax in rows],
                 fontsize=6)
    a.set_ylabel("reading / paper [-]")
    legend_below(fig, a, ncol=len(names))
    a.set_title("Table 4 under each reading against the paper (grey: within 0.5-2x; x: the "
                "median diverged)", fontsize=8)
    return fig


def fig_ecdf(run, axes=("x", "y", "z", "psi")):
    """Empirical distribution over the seeds of each controller's max |e| in the window, per
    axis (a step per seed; a diverged seed is left out and counted in the legend).

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run over its seeds; every controller of it is drawn.
    axes : sequence of str
        The axes, one panel each, of "x", "y", "z" (max |e| [m]) and "psi" ([rad]).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per axis: the fraction of seeds [-] against max |e| in the metric window.
    """
    fig, axs = plt.subplots(1, len(axes), figsize=(WIDTH, 2.6), constrained_layout=True,
                            sharey=True)
    for a, ax in zip(axs, axes):
        unit = _ERR[ax][2]
        for name in run.names:
            v = np.sort([run.summary(i)["max_abs_error"][ax] for i in run.runs_of(name)
                         if run.result.status[i] == 1])
            nd = len(run.runs_of(name)) - len(v)
            if v.size == 0:
                continue
            a.step(np.r_[v[0], v], np.r_[0.0, np.arange(1, v.size + 1) / v.size], where="post",
                   color=COLORS.get(name, "k"), lw=0.9,
                   label=LABELS.get(name, name) + (f" ({nd} diverged)" if nd else ""))
        lo, hi = a.dataLim.x0, a.dataLim.x1
        if lo > 0 and hi / lo > 10:  # over decades: log, labelled at the decades only
            a.set_xscale("log")
            a.xaxis.set_minor_formatter(NullFormatter())
            a.xaxis.set_major_locator(LogLocator(base=10, numticks=4))
        else:
            a.locator_params(axis="x", nbins=3)
        a.set_xlabel(f"max $|{AXIS_TEX[ax]}|$ [{unit}]", fontsize=7)
        a.tick_params(labelsize=6.5)
    axs[0].set_ylabel("fraction of seeds [-]", fontsize=7)
    legend_below(fig, axs[0], ncol=3)
    fig.suptitle(f"Distribution of the window's max |e| over {len(run.seeds)} seeds (ECDF)",
                 fontsize=8)
    return fig


def error_psd(run, wind_to_error: dict, name: str = "designed", axis: int = 0) -> dict:
    """The measured PSD of one tracking-error axis in the metric window (Welch, Hann, averaged
    over the finished seeds) and the one the linearised loop predicts from the run's own wind
    force: |G_F->e(j omega)|^2 times the measured PSD of that force component (one-sided, per
    Hz, both by the same estimator).

    Parameters
    ----------
    run : ScenarioRun
    wind_to_error : dict
        ``loops_summary(...)["wind_to_error"]`` (``omega_rad_s``, ``with_observer``).
    name : str
        Controller.
    axis : int
        0, 1, 2 for x, y, z.

    Returns
    -------
    dict
        ``{"f_hz", "error", "predicted", "force", "seeds", "nperseg"}`` (None without a
        finished seed or a window shorter than 64 samples).
    """
    from scipy.signal import welch

    res = run.result
    dt = float(res.t[1] - res.t[0])
    sel = (res.t >= res.window[0]) & (res.t <= res.window[1])
    rows = [i for i in run.runs_of(name) if res.status[i] == 1]
    n = int(sel.sum())
    if not rows or n < 64:
        return None
    nper = min(512, 2 ** int(np.log2(n // 2)))
    e = res.series("e_xi1")[rows][:, sel, axis]
    F = res.series("wind_force")[rows][:, sel, axis]
    f, pe = welch(e, fs=1 / dt, nperseg=nper, axis=-1)
    _, pf = welch(F, fs=1 / dt, nperseg=nper, axis=-1)
    pe, pf = pe.mean(axis=0), pf.mean(axis=0)
    w = np.asarray(wind_to_error["omega_rad_s"])
    g = np.asarray(wind_to_error["with_observer"]["xyz"[axis]])
    keep = f > 0
    G = np.exp(np.interp(np.log(2 * np.pi * f[keep]), np.log(w), np.log(g)))
    return {"f_hz": f[keep], "error": pe[keep], "predicted": G ** 2 * pf[keep],
            "force": pf[keep], "seeds": len(rows), "nperseg": nper}


def fig_error_psd(run, wind_to_error: dict, name: str = "designed"):
    """:func:`error_psd` of x, y, z: measured error PSD against the loop's prediction.

    Parameters
    ----------
    run : ScenarioRun
        The scenario's run over its seeds.
    wind_to_error : dict
        ``loops_summary(...)["wind_to_error"]`` (``omega_rad_s`` [rad/s], ``with_observer``).
    name : str
        The controller.

    Returns
    -------
    matplotlib.figure.Figure
        Three log-log panels (e_x, e_y, e_z): PSD [m^2/Hz] against frequency [Hz]; a panel
        whose window is shorter than 64 samples or has no finished seed says so instead.
    """
    fig, axs = plt.subplots(1, 3, figsize=(WIDTH, 2.7), constrained_layout=True, sharey=True)
    for k, a in enumerate(axs):
        d = error_psd(run, wind_to_error, name, k)
        if d is None:
            a.text(0.5, 0.5, "window too short", ha="center", transform=a.transAxes)
            continue
        a.loglog(d["f_hz"], d["error"], color=COLORS.get(name, "k"), lw=0.9,
                 label=f"measured, {d['seeds']} seed" + ("s" if d["seeds"] != 1 else ""))
        a.loglog(d["f_hz"], d["predicted"], color="k", ls="--", lw=0.8,
                 label=r"$|G_{F\to e}|^2\,\Phi_F$ predicted")
        a.set_xlabel("frequency f [Hz]", fontsize=7)
        a.set_title(f"$e_{'xyz'[k]}$", fontsize=8)
        a.tick_params(labelsize=6.5)
    axs[0].set_ylabel("PSD of e [m$^2$/Hz]", fontsize=7)
    axs[0].legend(fontsize=6, loc="lower left")
    fig.suptitle(f"Error PSD in the metric window, {name}, against the hover loop's prediction",
                 fontsize=8)
    return fig
