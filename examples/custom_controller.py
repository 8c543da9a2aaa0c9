"""Bring your own controller: a PD + gravity-compensation law on the quadload interface.

Run it from Python (prints its summary beside the paper's controller)::

    python examples/custom_controller.py

or through the CLI with the scenario file beside this one::

    quadload scenario 3 --config examples/custom_controller.toml
"""

from dataclasses import dataclass

from quadload.controllers import REF, STATE, NumbaController, output_offsets, param_offsets


@dataclass(frozen=True)
class PDGains:
    """Position PD [1/s^2, 1/s] and attitude PD [1/s^2, 1/s], per axis."""

    kp: tuple = (4.0, 4.0, 4.0)
    kd: tuple = (4.0, 4.0, 4.0)
    kp_att: tuple = (400.0, 400.0, 400.0)
    kd_att: tuple = (40.0, 40.0, 40.0)


O = param_offsets(PDGains)  # O.kp, O.kd, ..., and the plant model O.m_q, O.m_l, O.g, O.inertia
U = output_offsets()  # U.thrust, U.torque


def pd_law(t, s, ref, P, ds, aux):
    """U = (m_Q + m_L) (xi_d_ddot + kp e + kd e_dot + g e3); tau = I (kp_att e_eta - kd_att
    eta_dot) towards level attitude and psi_d. No states, no diagnostics."""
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


PD = NumbaController(pd_law, params=PDGains(), name="pd")


def main():
    from pathlib import Path

    from quadload.scenarios import controller_summary, load_scenario, run_scenario

    sc = load_scenario(Path(__file__).with_suffix(".toml"))
    run = run_scenario(sc)
    for name in run.names:
        s = controller_summary(run, run.index(name))
        e = s["max_abs_error"]
        print(f"{name:<10} {s['status']:<9} max |e| over {sc.window[0]:g}-{sc.window[1]:g} s: "
              f"x {e['x']:.4f} m, y {e['y']:.4f} m, z {e['z']:.4f} m, psi {e['psi']:.4f} rad; "
              f"max swing {max(s['max_swing_rad'].values()):.3f} rad")


if __name__ == "__main__":
    main()
