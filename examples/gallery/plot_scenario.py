"""
A scenario run and its time histories
=====================================

Scenario 1 of the paper (a helix, payload mass changing in flight) run with every controller
it names, over a short horizon. :func:`quadload.scenarios.run_scenario` returns a
:class:`~quadload.scenarios.ScenarioRun`; its ``result`` is the simulator's
:class:`~quadload.simulate.SimResult`: log times ``t`` [s] and, per run (controller x seed),
the logged channels named by ``result.layout`` (SI units).
"""

import matplotlib.pyplot as plt

from quadload.scenarios import builtin_scenario, run_scenario

sc = builtin_scenario(1)
run = run_scenario(sc, runs=1, t_final=8.0)
res = run.result
lay = res.layout
print("controllers:", run.names, " status:", [int(s) for s in res.status])

# %%
# Position error, payload swing and the payload-mass estimate of each controller.

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
for name in run.names:
    i = run.index(name)
    log = res.logs[i]
    axes[0].plot(res.t, log[:, lay["e_xi1"]][:, 2], label=name)
    axes[1].plot(res.t, log[:, lay["q"]][:, 3], label=name)
    axes[2].plot(res.t, log[:, lay["m_hat"]][:, 0], label=name)
axes[2].plot(res.t, res.logs[0][:, lay["m_l"]][:, 0], "k--", label="true $m_L$")
axes[0].set_ylabel("$e_z$ [m]")
axes[1].set_ylabel(r"swing $\alpha$ [rad]")
axes[2].set_ylabel(r"$\hat m_L$ [kg]")
axes[2].set_xlabel("t [s]")
axes[0].legend(fontsize=8)
axes[2].legend(fontsize=8)
fig.tight_layout()

# %%
# The per-controller summary the CLI prints (``quadload scenario 1``) is a plain dict.

summary = run.summary(0)
print(summary["status"], summary["max_abs_error_whole_run"])
