"""
Loop analysis at hover: Bode, Nyquist and margins
=================================================

The paper's controller and plant as python-control systems, linearised about the hover
equilibrium (:func:`analysis.linear.loops.loops_summary`, as ``quadload loops --json``). Each loop
is broken at one plant input with the others closed (:func:`analysis.linear.loops.loop_transfer`,
negative-feedback convention); python-control draws its Bode and Nyquist plots, and
:func:`analysis.linear.loops.margins` gives the gain margins (verified by closing the loop with the
gain), the phase margin, the delay margin over every gain crossover and the disk margin.
"""

import control
import matplotlib.pyplot as plt
import numpy as np

from analysis.linear.loops import loop_transfer, loops_summary, margins

summary, (lin, Pl, Kl) = loops_summary(at="hover", return_systems=True)
print("closed-loop poles with the largest real parts:",
      np.sort_complex(np.linalg.eigvals(lin.A))[-4:])

# %%
# The loops broken at the thrust input U_x and at the roll torque.

channels = {"U_x": 0, "tau_phi": 3}
loops = {name: loop_transfer(Pl, Kl, ch) for name, ch in channels.items()}
omega = np.logspace(-2, 3, 600)
plt.figure(figsize=(7, 6))
control.bode_plot(list(loops.values()), omega, label=list(loops))

# %%
# Nyquist curve of the U_x loop on python-control's own contour: the loop has poles at the
# origin (to round-off), so the contour goes round them and the parts of
# large magnitude are drawn compressed onto a circle (dashed and dotted); the -1 point is
# the red cross.

plt.figure(figsize=(6, 5))
control.nyquist_plot(loops["U_x"], label="U_x")

# %%
# The margins of each loop, as the report tabulates them.

for name, L in loops.items():
    m = margins(L, omega)
    print(f"{name}: gain margins {m['gain_lower_db']:.1f} / {m['gain_upper_db']:.1f} dB, "
          f"phase {m['phase_deg']:.1f} deg, delay {m['delay_s']:.3f} s "
          f"(crossover {m['delay_crossover_rad_s']:.2f} rad/s)")
