"""
Theorem 1 and the peak bounds beside a simulated error
======================================================

:func:`analysis.certificates.summary.theorem_summary` (``quadload theorem --json``) checks Theorem
1's gain conditions in two readings (as printed, and corrected: see :doc:`/guide/errata`), computes
the ultimate bound 2b/a of each, and with ``lmi=True`` the per-axis L1 (impulse-response) and
invariant-ellipsoid (LMI) peak bounds of the error model. Every certificate lists its premises
and checks them on the run: here the Dryden gusts come from white-noise-driven filters, so
Assumption 4 (a bounded disturbance rate) fails and the verdict says "not applicable", naming
it, whatever the numbers.
"""

import matplotlib.pyplot as plt
import numpy as np

from analysis.certificates.summary import theorem_summary

out = theorem_summary(scenario=3, t_final=5.0, lmi=True)
print("printed reading:  ", out["verdict"]["printed"])
print("corrected reading:", out["verdict"]["corrected"])
print("LMI/L1 record:    ", out["lmi"]["verdict"])

# %%
# The Lyapunov error of the run against the two readings' ultimate bounds 2b/a.

t, e = np.asarray(out["series"]["t"]), np.asarray(out["series"]["e"])
fig, ax = plt.subplots(figsize=(7, 4))
ax.semilogy(t, e, label="simulated error (Theorem 1's e)")
ax.axhline(out["printed"]["bound"], color="C1", ls="--", label="2b/a, as printed")
ax.axhline(out["corrected"]["bound"], color="C2", ls="--", label="2b/a, corrected")
ax.set_xlabel("t [s]")
ax.set_ylabel("e")
ax.legend(fontsize=8)
fig.tight_layout()

# %%
# Per axis: the simulated peak of ``|(e1, e2, d_tilde)|^2`` beside the L1 and LMI bounds
# (inputs bounded by this run's own peaks: an after-the-fact certificate).

axes = out["lmi"]["axes"]
names = [k for k in axes if "simulated_peak" in axes[k]]
x = np.arange(len(names))
fig, ax = plt.subplots(figsize=(7, 4))
for j, (key, label) in enumerate([("simulated_peak", "simulated peak"),
                                  ("l1_bound", "L1 bound"), ("bound", "LMI bound")]):
    ax.bar(x + (j - 1) * 0.27, [axes[k][key] for k in names], 0.27, label=label)
ax.set_yscale("log")
ax.set_xticks(x, names)
ax.set_ylabel(r"peak of $|(e_1, e_2, \tilde d)|^2$")
ax.legend(fontsize=8)
fig.tight_layout()
