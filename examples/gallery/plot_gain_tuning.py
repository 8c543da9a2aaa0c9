"""
Gain tuning: minimising Theorem 1's bound with cvxpy
====================================================

:func:`analysis.design.tuning.tune_summary` (``quadload tune --json``) searches the backstepping
gains that minimise the printed bound 2b/a of Theorem 1 within the limits of
:class:`analysis.design.tuning.Limits` (a cvxpy problem; among the optimal gains the one of least
normalised norm), then recomputes the bound, the LMI and L1 peak bounds and the simulated peak
error on the tuned gains' own run, after the fact. Beside it, a search on the corrected reading
(``corrected_search``). The horizon is cut to 3 s here; the report uses the paper's 40 s.
"""

import matplotlib.pyplot as plt
import numpy as np

from analysis.design.tuning import Limits, tune_summary
from quadload.params import Gains

out = tune_summary(Limits(), t_final=3.0)
print("binding constraints of the corrected search:")
for line in out["corrected_search"]["binding_constraints"][:6]:
    print("  ", line)

# %%
# The paper's gains (from the scenario) against the tuned ones, per gain and axis.

tuned = out["gains"]
names = ["c1", "k1", "c2", "k2", "k3", "k4"]
ref = Gains()
x = np.arange(3 * len(names))
fig, ax = plt.subplots(figsize=(8, 3.5))
ax.bar(x - 0.2, np.concatenate([np.asarray(getattr(ref, n), float) for n in names]), 0.4,
       label="paper")
ax.bar(x + 0.2, np.concatenate([np.asarray(tuned[n], float) for n in names]), 0.4,
       label="tuned (least 2b/a)")
ax.set_xticks(x, [f"{n}[{i}]" for n in names for i in range(3)], rotation=60, fontsize=7)
ax.set_ylabel("gain")
ax.legend(fontsize=8)
fig.tight_layout()

# %%
# The bounds before and after, and what the simulation says of the same two gain sets.

rows = [("2b/a (printed)", out["bound_paper"], out["bound_tuned"]),
        ("LMI bound", out["lmi_bound_paper"], out["lmi_bound_tuned"]),
        ("L1 bound", out["l1_bound_paper"], out["l1_bound_tuned"]),
        ("simulated peak", out["simulated_peak_error_paper"], out["simulated_peak_error_tuned"])]
fig, ax = plt.subplots(figsize=(7, 3.5))
x = np.arange(len(rows))
ax.bar(x - 0.2, [r[1] for r in rows], 0.4, label="paper gains")
ax.bar(x + 0.2, [r[2] for r in rows], 0.4, label="tuned gains")
ax.set_yscale("log")
ax.set_xticks(x, [r[0] for r in rows])
ax.legend(fontsize=8)
fig.tight_layout()
print(out["bounds_label"])
