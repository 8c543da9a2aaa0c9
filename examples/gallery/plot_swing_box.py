"""
Swing-damping design over the payload box
=========================================

Beyond the paper: the ``swing_damping`` controller adds a swing feedback to the reference
acceleration (Eq. S1, ``xi_d_ddot - (k_angle angle + k_rate angle_dot)`` per axis).
:func:`analysis.design.swing.tune_swing` (``quadload tune --objective swing``) synthesises its
gains by D-stability LMIs at the vertices of the box payload 0.2-2.5 kg x cable 0.5-2 m and
verifies
them on the full loop; :func:`analysis.design.swing_box.box_certificate` then bounds the full loop's
hover swing damping from below over the *continuum* of the box (cells of the (m_L, 1/l) grid,
a structured small-gain bound per cell), not at sample points.
"""

import matplotlib.pyplot as plt
import numpy as np

from analysis.design.swing import SwingLimits, tune_swing
from analysis.design.swing_box import box_certificate, swing_damping_at
from quadload.params import Gains, PlantParams

lim, plant, gains = SwingLimits(), PlantParams(), Gains()
design = tune_swing(lim, plant, gains)
ks = {ax: (g["k_angle"], g["k_rate"]) for ax, g in design["gains"].items()}
print("swing gains [m/s^2 per rad, per rad/s]:", ks, " verified at the vertices:",
      design["verified"])

# %%
# The certificate over the whole box, asked for a damping of at least 0.32 (a coarse grid to
# keep this page fast; ``quadload tune --objective swing`` certifies to the sampled minimum
# less 0.03).

cert = box_certificate(ks, lim, plant, gains, n0=4, max_depth=3, target=0.32, n_sample=5)
print(f"certified minimum damping over the box: {cert['certified_min_damping']:.3f} "
      f"({cert['cells']} cells, {cert['uncertified_cells']} uncertified); "
      f"sampled minimum {cert['sampled_min_damping']:.3f} at {cert['argmin']}; "
      f"spec zeta_min = {lim.zeta_min} met: {cert['meets_spec']}")

# %%
# The hover swing damping on a grid of the box, without the swing feedback (the paper's
# controller) and with it; the dots are the certificate's cells, coloured by their bound.

m_grid = np.linspace(*lim.m_l_range, 10)
l_grid = np.linspace(*lim.l_range, 10)
none = {"x": (0.0, 0.0), "y": (0.0, 0.0)}
fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
for ax, (title, k) in zip(axes, [("paper's controller", none), ("with swing feedback", ks)]):
    zeta = np.array([[swing_damping_at(k, plant, gains, m, ll) for m in m_grid] for ll in l_grid])
    cs = ax.contourf(m_grid, l_grid, zeta, levels=12, cmap="viridis")
    ax.contour(m_grid, l_grid, zeta, levels=[lim.zeta_min], colors="w", linewidths=1.5)
    fig.colorbar(cs, ax=ax, label="swing damping ratio")
    ax.set_title(title)
    ax.set_xlabel("payload $m_L$ [kg]")
pts = cert["certified_points"]
axes[1].scatter([p["m_l"] for p in pts], [p["l"] for p in pts], c=[p["bound"] for p in pts],
                s=6, cmap="magma", edgecolors="none")
axes[0].set_ylabel("cable $l$ [m]")
fig.tight_layout()
