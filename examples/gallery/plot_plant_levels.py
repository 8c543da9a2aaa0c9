"""
Plant levels: the paper's model, a rigid body, four rotors
==========================================================

The same controller (the paper's, unchanged) on the three plant levels of
:mod:`quadload.plant`, selected by :class:`quadload.params.PlantParams` ``level``:

* ``"paper"``: Eq. (5)-(6), the commanded thrust vector drives the translation;
* ``"rigid"``: a rigid body, thrust ``|U|`` along body z, Euler's equations in body rates;
* ``"rotors"``: ``rigid`` on four rotors with motor lag and thrust limits
  (:class:`quadload.params.RotorParams`).

The payload is the paper's on every level; :func:`quadload.plant.cable.cable_series` reads the
rigid cable's tension from the log (and the first time it would have to push, where the rigid
cable's premise ``T >= 0`` fails). 4 s of the paper's helix in Dryden wind, one seed.
"""

import matplotlib.pyplot as plt
import numpy as np

from quadload.controllers import make_controller
from quadload.params import PlantParams, WindParams
from quadload.plant.cable import cable_series
from quadload.simulate import simulate

wind = WindParams(w20=10.0)
runs = {}
for level in ("paper", "rigid", "rotors"):
    plant = PlantParams(level=level)
    res = simulate(make_controller("designed"), plant=plant, wind=wind, t_final=4.0,
                   window=(0.0, 4.0), seeds=1)
    runs[level] = (plant, res)
    print(f"{level:>6}: {res.reason(0)}")

# %%
# Tracking error, swing angle and cable tension on each level.

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
for level, (plant, res) in runs.items():
    log, lay = res.logs[0], res.layout
    axes[0].plot(res.t, np.linalg.norm(log[:, lay["e_xi1"]], axis=1), label=level)
    axes[1].plot(res.t, log[:, lay["q"]][:, 3], label=level)
    cable = cable_series(res, plant, 0)
    axes[2].plot(res.t, cable.tension, label=level)
axes[0].set_ylabel(r"$\|e_\xi\|$ [m]")
axes[1].set_ylabel(r"swing $\alpha$ [rad]")
axes[2].set_ylabel("cable tension [N]")
axes[2].set_xlabel("t [s]")
axes[0].legend(fontsize=8)
fig.tight_layout()

# %%
# The rotor level's own states: body rates p, q, r, then the four rotor speeds.

plant, res = runs["rotors"]
w = res.logs[0][:, res.layout["level_states"]][:, 3:]
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(res.t, w)
ax.set_xlabel("t [s]")
ax.set_ylabel("rotor speed [rad/s]")
ax.legend([f"rotor {k + 1}" for k in range(4)], fontsize=8, ncol=4)
fig.tight_layout()
