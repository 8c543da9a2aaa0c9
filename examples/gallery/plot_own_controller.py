"""
Bring your own controller: numba and python-control
===================================================

A PD law with gravity compensation, written twice on the controller interface
(:mod:`quadload.controllers`):

* as a numba law ``law(t, s, ref, P, ds, aux)`` wrapped by
  :class:`~quadload.controllers.NumbaController`: it is compiled into the simulator's batch
  kernel and runs at the built-ins' speed;
* as a ``control.NonlinearIOSystem`` with inputs ``[q, q_dot, ref]`` (28) and outputs
  ``[U, tau]`` (6), wrapped by :class:`~quadload.controllers.IOSystemController`: the slower
  path (its Python functions are called at every right-hand-side evaluation).

Both run in :func:`quadload.simulate.simulate` beside the paper's controller, on the same
helix, and track it with the same numbers.
"""

from dataclasses import dataclass

import control
import matplotlib.pyplot as plt
import numpy as np

from quadload.controllers import (
    REF,
    STATE,
    IOSystemController,
    NumbaController,
    make_controller,
    output_offsets,
    param_offsets,
)
from quadload.controllers.iosys import IOSYS_INPUTS
from quadload.params import PlantParams
from quadload.simulate import simulate


@dataclass(frozen=True)
class PDGains:
    """Position PD [1/s^2, 1/s] and attitude PD [1/s^2, 1/s], per axis."""

    kp: tuple = (4.0, 4.0, 4.0)
    kd: tuple = (4.0, 4.0, 4.0)
    kp_att: tuple = (400.0, 400.0, 400.0)
    kd_att: tuple = (40.0, 40.0, 40.0)


O = param_offsets(PDGains)  # offsets of the gains and of the plant model (O.m_q, O.g, ...)
U = output_offsets()  # U.thrust, U.torque


def pd_law(t, s, ref, P, ds, aux):
    m = P[O.m_q] + P[O.m_l]
    for i in range(3):
        e = ref[REF.xi_d + i] - s[STATE.x + i]
        e_dot = ref[REF.xi_d_dot + i] - s[STATE.x_dot + i]
        aux[U.thrust + i] = m * (ref[REF.xi_d_ddot + i] + P[O.kp + i] * e + P[O.kd + i] * e_dot)
    aux[U.thrust + 2] += m * P[O.g]
    for i in range(3):
        target = ref[REF.psi_d] if i == 2 else 0.0
        e = target - s[STATE.phi + i]
        aux[U.torque + i] = P[O.inertia + i] * (P[O.kp_att + i] * e
                                                - P[O.kd_att + i] * s[STATE.phi_dot + i])


pd_numba = NumbaController(pd_law, params=PDGains(), name="pd (numba)")

# %%
# The same law as a python-control system with no states of its own. Its inputs are named
# ``IOSYS_INPUTS``: the 16 plant states, then the 12 reference entries.

plant = PlantParams()
gains = PDGains()
kp, kd, kpa, kda = gains.kp, gains.kd, gains.kp_att, gains.kd_att
inertia = np.asarray(plant.inertia, float)
m = plant.m_q + plant.m_l
i_xi, i_xid = slice(0, 3), slice(8, 11)
i_eta, i_etad = slice(5, 8), slice(13, 16)
r0 = 16  # the reference: xi_d (3), xi_d_dot (3), xi_d_ddot (3), psi_d, psi_d_dot, psi_d_ddot


def pd_output(t, x, u, params):
    e, e_dot = u[r0:r0 + 3] - u[i_xi], u[r0 + 3:r0 + 6] - u[i_xid]
    thrust = m * (u[r0 + 6:r0 + 9] + np.multiply(kp, e) + np.multiply(kd, e_dot))
    thrust[2] += m * plant.g
    target = np.array([0.0, 0.0, u[r0 + 9]])
    torque = inertia * (np.multiply(kpa, target - u[i_eta]) - np.multiply(kda, u[i_etad]))
    return np.concatenate([thrust, torque])


pd_sys = control.nlsys(None, pd_output, inputs=IOSYS_INPUTS, outputs=6, name="pd_io")
pd_io = IOSystemController(pd_sys, name="pd (python-control)")

# %%
# Simulate the three side by side (no wind, 3 s of the paper's helix) and compare.

res = simulate([make_controller("designed"), pd_numba, pd_io], plant=plant, t_final=3.0,
               window=(0.0, 3.0))
lay = res.layout
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
for i, label in enumerate(res.labels):
    # measured from the state and the reference, whatever diagnostics the law declares
    err = res.logs[i][:, lay["reference"]][:, :3] - res.logs[i][:, lay["q"]][:, :3]
    axes[0].plot(res.t, np.linalg.norm(err, axis=1), label=label, ls="--" if i == 2 else "-")
    axes[1].plot(res.t, res.logs[i][:, lay["thrust"]][:, 2], ls="--" if i == 2 else "-")
axes[0].set_ylabel(r"$\|\xi_d - \xi\|$ [m]")
axes[1].set_ylabel("$U_z$ [N]")
axes[1].set_xlabel("t [s]")
axes[0].legend(fontsize=8)
fig.tight_layout()

gap = np.nanmax(np.abs(res.logs[1][:, lay["q"]] - res.logs[2][:, lay["q"]]))
print(f"largest state difference numba vs python-control: {gap:.2e}")
