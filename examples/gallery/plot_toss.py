"""
A slack cable: the payload tossed upwards
=========================================

With :class:`quadload.params.PlantParams` ``cable="taut_slack"`` the cable can go slack: the
payload is then a point mass in ballistic flight (its own states, after the controller's), the
tension is zero, and when the cable is taut again the payload is jerked along it (inelastic,
momentum conserved). Transitions are located within the integration step.

The paper's controller holds hover at 2 m; at t = 0 the payload is thrown upwards at 3 m/s
(and 0.5 m/s sideways) relative to the quadrotor with ``payload_velocity``. A rigid cable could
not show this: the tension it computes would go negative (the cable pushing).
"""

import matplotlib.pyplot as plt
import numpy as np

from quadload.controllers import make_controller
from quadload.params import PlantParams
from quadload.plant.slack import CABLE_STATES
from quadload.simulate import simulate
from quadload.trajectory import Helix

plant = PlantParams(cable="taut_slack")
hover = Helix(radius=0.0, rate=0.0, z0=2.0, climb=0.0, psi=0.0)
q0 = np.zeros(8)
q0[2] = 2.0
res = simulate(make_controller("designed"), plant=plant, wind=None, reference=hover,
               t_final=4.0, log_every=1, q0=q0, payload_velocity=(0.5, 0.0, 3.0))
print(res.reason(0))

# %%
# Tension, the quadrotor-payload distance against the cable length, and the altitude error.

n = res.valid_rows(0)
t = res.t[:n]
q = res.series("q")[0, :n]
payload = res.series("payload_position")[0, :n]
taut = res.series("cable_states")[0, :n, CABLE_STATES.at.taut]
distance = np.linalg.norm(payload - q[:, :3], axis=1)
changes = t[1:][np.diff(taut) != 0]
print("slack/taut transitions at t =", np.round(changes, 4), "s")

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
axes[0].plot(t, res.series("tension")[0, :n, 0])
axes[0].set_ylabel("tension [N]")
axes[1].plot(t, distance, label="distance")
axes[1].axhline(plant.l, color="k", lw=0.8, ls="--", label="cable length l")
axes[1].set_ylabel("distance [m]")
axes[1].legend(fontsize=8)
axes[2].plot(t, 2.0 - q[:, 2])
axes[2].set_ylabel("z error [m]")
axes[2].set_xlabel("t [s]")
for ax in axes:
    for tc in changes:
        ax.axvline(tc, color="0.7", lw=0.6)
fig.tight_layout()
