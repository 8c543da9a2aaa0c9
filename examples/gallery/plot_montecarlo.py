"""
Monte Carlo, locally and on a Dask cluster
==========================================

A :class:`analysis.study.montecarlo.Study` draws wind seeds and a constant payload mass
``m_L ~ U(0.2, 2.5) kg`` for each run of Scenario 3 (``quadload montecarlo --vary
wind,payload``); :func:`analysis.study.montecarlo.run_study` runs it in chunks on local threads, or
sends the chunks to a Dask distributed scheduler (``scheduler=ADDRESS``). Same seed, same
numbers: the two executions below agree bit for bit. 16 runs of 3 s here; a study of the
report holds hundreds of runs of 40 s.
"""

import matplotlib.pyplot as plt
import numpy as np
from dask.distributed import LocalCluster

from analysis.study.montecarlo import Study, run_study, statistics
from quadload.simulate import METRICS

study = Study(scenario=3, runs=16, vary=("wind", "payload"), t_final=3.0, window=(1.0, 3.0))
local = run_study(study, chunk=4, workers=2)
stats = statistics(study, local)
print(f"{stats['completed']} runs, {stats['failures']} failures; max error p50 / p90: "
      f"{stats['percentiles']['max_error_m']['p50']:.3f} / "
      f"{stats['percentiles']['max_error_m']['p90']:.3f} m")

# %%
# The same study on a local Dask cluster (two single-threaded workers in this process).

with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                  dashboard_address=None) as cluster:
    on_dask = run_study(study, chunk=4, scheduler=cluster.scheduler_address)
same = np.array_equal(local["metrics"], on_dask["metrics"], equal_nan=True)
print("local and Dask results bit-identical:", same)

# %%
# The largest position error of each run in the window, against its payload mass.

err = local["metrics"][:, METRICS["max_abs_error"]][:, :3]  # x, y, z [m]
fig, ax = plt.subplots(figsize=(6, 4))
for k, axis in enumerate("xyz"):
    ax.plot(local["m_l"], err[:, k], "o", label=f"max |e_{axis}|")
ax.set_xlabel("payload mass $m_L$ [kg]")
ax.set_ylabel("max error over 1-3 s [m]")
ax.legend(fontsize=8)
fig.tight_layout()
