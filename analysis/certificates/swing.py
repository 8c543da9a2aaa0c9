"""The peak bounds of :mod:`analysis.certificates.peak` (L1 impulse-response bound primary, LMI
ellipsoid cross-check) applied to the swing-damping controller
(:mod:`quadload.controllers.swing_damping`, Eq. S1).

The error model with the swing feedback (per horizontal axis)
-------------------------------------------------------------
Notation of :mod:`analysis.certificates.peak` (the corrected error model): ``e1 = xi_d - xi``,
``e2 = e1' + c1 e1``, ``d_tilde = d - d_hat`` and the mass input ``w_m = m_tilde phi/m +
m_L l (a_t - a_c)/m`` (mass error and payload-acceleration mismatch, recomputed from the log by
:func:`analysis.certificates.errors.axis_states`). ``sigma`` is the swing angle that moves the
payload along the axis (beta on x, alpha on y, Eq. 1), ``sigma_r`` and ``rho`` the controller's
reference
swing and reference swing rate (Eq. S1', :func:`quadload.controllers.swing_damping.
reference_swing`; zero at hover). The law (S1) adds
``u_s = -(k_angle (sigma - sigma_r) + k_rate (sigma_dot - rho))`` to the acceleration feedforward
xi_d_ddot of Eq. (18); the plant's acceleration then carries u_s and the observer's model
acceleration carries it too, so it cancels in ``d_tilde'`` and enters ``e2'`` with the sign
of ``-xi_ddot``. With the state ``x = (e1, e2, d_tilde, s1, s2)``, ``s1 = sigma - sigma_r``,
``s2 = sigma_dot - rho``::

    e1'      = -c1 e1 + e2                                                          (S7)
    e2'      = -e1 - k1 e2 - d_tilde + k_angle s1 + k_rate s2 + w_m                 (S8)
    d_tilde' = -k3 d_tilde + d_dot + k3 w_m                                         (S9)
    s1'      = s2 - r,                  r = sigma_r' - rho                          (S10)
    l s2'    = -g s1 + e1'' + w_s,      e1'' = e2' - c1 e2 + c1^2 e1                (S11)

(S7)-(S9) are the per-axis model of :mod:`analysis.certificates.peak` plus the swing feedback in
(S8). (S10) is the definition of s1 (r: how far the law's rate reference is from the true rate of
its reference swing; with the
quasi-static reference rho = 0 and r is the reference swing's whole rate). (S11) is the
linearised pendulum ``l sigma'' + g sigma = -xi''`` (Eq. 5 at small swing, the cable tension
m_L g: it reproduces Eq. (S2) of :mod:`analysis.design.swing`) written in the error
coordinates with ``xi'' = xi_d'' - e1''`` and ``g sigma_r + l rho' = -xi_d''`` (the reference
swing solves the linear pendulum: exact in the linear model for the conical reference on the
helix, approximate for the quasi-static one); everything the linearisation leaves out (the
swing's nonlinearity, the wind force on the payload, the reference swing's model error) is the
residual

    w_s = l sigma'' - l rho' + g s1 - e1''                                          (S12)

recomputed exactly from the log (sigma'' and xi'' from Eq. (5)/(6) with the logged q, qd, U,
F_w, :func:`quadload.dynamics.plant_accel`). So ``x' = A x + B w`` with ``w = (d_dot, w_m, r,
w_s)`` is an identity along a run, not an approximation; the cable's pull on the vehicle is in
w_m (through a_t - a_c), as in :mod:`analysis.certificates.peak`. The bounds of
:mod:`analysis.certificates.peak` then apply verbatim
(:func:`analysis.certificates.peak.axis_certificate`): for ``|w_j| <= w_j,max``,
``|x_k(t)| <= |(e^(A t) x0)_k| + sum_j w_j,max ||e_k' e^(A t) b_j||_1`` (the L1 bound, exact
per component), and the LMI ellipsoid as a cross-check. With the conical reference on the helix
r and w_s are small (the reference swing is the pendulum's periodic solution), with the
quasi-static one they carry the fought swing: the bound shows the difference.

The swing block of A has stiffness ``(g - k_angle)/l`` and damping ``-k_rate/l`` (with the
design's negative gains): A is Hurwitz for every l > 0 when ``k_angle < g`` and
``k_rate < 0``. A does not contain the cable's pull (it is the exogenous w_m), so A's swing
damping is not the closed loop's designed one (:mod:`analysis.design.swing`); the bound is a bound,
the design's damping is checked elsewhere.

What is certified, and for what
-------------------------------
As in :mod:`analysis.certificates.peak` the input bounds are taken from the run (after-the-fact):
d_dot from the run's own wind draws at its step (Assumption 4 fails for the Dryden filters, so this
is a property
of the step), w_m, r and w_s as the sup of their logged values. The z axis and the attitude
axes have no swing feedback and keep the three-state models of :mod:`analysis.certificates.peak`.
"""

from __future__ import annotations

import numpy as np

from analysis.certificates.errors import axis_states
from analysis.certificates.peak import (
    _rate_bounds,
    axis_certificate,
    free_response,
    l1_peak_bound,
    lmi_check,
)
from quadload.controllers.swing_damping import reference_swing
from quadload.dynamics import plant_accel
from quadload.trajectory import REF_LAYOUT

__all__ = ["swing_axis_system", "swing_axis_states", "swing_check", "INPUTS"]

#: the inputs of (S7)-(S11), in B's column order
INPUTS = ("d_dot", "w_m", "r", "w_s")
#: horizontal axis -> (index into the gain vectors, index of its swing angle in q)
_SWING_AXES = {"x": (0, 4), "y": (1, 3)}


def swing_axis_system(c1: float, k1: float, k3: float, k_angle: float, k_rate: float,
                      l: float, g: float = 9.81):
    """(A, B) of the horizontal-axis error model (S7)-(S11) with the swing feedback.

    State ``(e1, e2, d_tilde, sigma - sigma_r, sigma_dot - rho)``; inputs ``(d_dot, w_m, r, w_s)``
    (:data:`INPUTS`).

    Parameters
    ----------
    c1, k1, k3 : float
        The paper's position and observer gains of the axis.
    k_angle, k_rate : float
        Swing gains of Eq. (S1) [m/s^2/rad, m/s^2/(rad/s)].
    l, g : float
        Cable length [m] and gravity [m/s^2].

    Returns
    -------
    A : ndarray (5, 5)
    B : ndarray (5, 4)

    Example
    -------
    >>> A, B = swing_axis_system(1.0, 1.0, 20.0, 0.0, 0.0, 1.0)
    >>> A[4, 3], B[3, 2]  # the free pendulum -g/l; s1' = s2 - r
    (-9.81, -1.0)
    """
    e2_row = np.array([-1.0, -k1, -1.0, k_angle, k_rate])                       # (S8)
    A = np.zeros((5, 5))
    A[0] = [-c1, 1.0, 0.0, 0.0, 0.0]                                            # (S7)
    A[1] = e2_row
    A[2, 2] = -k3                                                               # (S9)
    A[3, 4] = 1.0                                                               # (S10)
    A[4] = (e2_row + np.array([c1 * c1, -c1, 0.0, -g, 0.0])) / l                # (S11)
    B = np.zeros((5, 4))
    B[2, 0] = 1.0
    B[:, 1] = [0.0, 1.0, k3, 0.0, 1.0 / l]
    B[3, 2] = -1.0
    B[4, 3] = 1.0 / l
    return A, B


def _reference_swing(reference, t, P):
    """(beta_r, alpha_r, rate_x, rate_y), each (N,), of the controller's Eq. (S1') at times t
    (:func:`quadload.controllers.swing_damping.reference_swing`, its Python function)."""

    refs = reference.evaluate(np.asarray(t, float))
    return np.array([reference_swing.py_func(r, P) for r in refs]).T


def swing_axis_states(res, i: int, plant, ctrl, reference) -> dict:
    """Along run i, per horizontal axis the state of (S7)-(S11) (N, 5) and its inputs
    ``w_m``, ``r``, ``w_s`` (N,) (module docstring; w_s by Eq. (S12)).

    Parameters
    ----------
    res : SimResult
    i : int
        Run index.
    plant : PlantParams
        The true plant (m_Q, l, g; the payload mass is the logged m_L(t)).
    ctrl : SwingDamping
        The run's controller (its swing gains and the paper's gains).
    reference : Helix
        The run's reference (sigma_r and rho are recomputed from it, their rates by central
        differences with a 1e-5 s step).

    Returns
    -------
    dict
        ``{"t", "axes": {"x": {"x", "w_m", "r", "w_s", "A", "B"}, "y": {...}}}``.
    """

    P = ctrl.pack(plant)
    base = axis_states(res, i, plant, ctrl)
    rows = res.valid_rows(i)
    s = lambda n: res.series(n)[i, :rows]  # noqa: E731
    t = base["t"]
    q, qd, u, fw = s("q"), s("qd"), s("thrust"), s("wind_force")
    m_l = s("m_l")[:, 0]
    g, l = plant.g, plant.l
    xdd, ydd, _, add, bdd = plant_accel.py_func(
        (q[:, 3], q[:, 4]), (qd[:, 3], qd[:, 4]), tuple(u[:, :3].T), tuple(fw[:, :5].T),
        plant.m_q, m_l, l, g)
    a_ref = reference.evaluate(t)[:, REF_LAYOUT["xi_d_ddot"]]
    h = 1e-5
    sig_r = _reference_swing(reference, t, P)
    sig_p, sig_m = _reference_swing(reference, t + h, P), _reference_swing(reference, t - h, P)
    gn = ctrl.gains
    out = {}
    for ax, (j, qi) in _SWING_AXES.items():
        sig, sigd = q[:, qi], qd[:, qi]
        sigdd = (bdd, add)[j]
        s1 = sig - sig_r[j]
        e1dd = a_ref[:, j] - (xdd, ydd)[j]
        A, B = swing_axis_system(gn.c1[j], gn.k1[j], gn.k3[j], gn.swing_angle[j],
                                 gn.swing_rate[j], l, g)
        rho = sig_r[2 + j]
        rho_dot = (sig_p[2 + j] - sig_m[2 + j]) / (2 * h)
        out[ax] = {"x": np.column_stack([base["axes"][ax]["x"], s1, sigd - rho]),
                   "w_m": base["axes"][ax]["w_m"],
                   "r": (sig_p[j] - sig_m[j]) / (2 * h) - rho,
                   "w_s": l * sigdd - l * rho_dot + g * s1 - e1dd, "A": A, "B": B}
    return {"t": t, "axes": out}


def swing_check(run, i: int, ctrl, plant) -> dict:
    """:func:`analysis.certificates.peak.lmi_check` for the swing-damping controller: x and y by
    the model
    (S7)-(S11) with the swing feedback, z and the attitude axes by the per-axis models of
    :mod:`analysis.certificates.peak`.

    Per horizontal axis, beside the fields of :func:`analysis.certificates.peak.axis_certificate`:
    ``inputs`` (the four sup-bounds), ``position_error_bound_m`` (the L1 bound of |e1| over the
    run: ``max_t |(e^(A t) x0)_1| + p_1``) against ``position_error_simulated_m``, and the same
    for the swing error (``swing_error_bound_rad``, ``swing_error_simulated_rad``).

    Returns
    -------
    dict
        The shape of :func:`analysis.certificates.peak.lmi_check` (``holds``, ``status``, ``axes``,
        ...), with ``model`` naming the x/y model.

    Parameters
    ----------
    run : ScenarioRun
        The runs.
    i : int
        Run index.
    ctrl : Controller
        A ``swing_damping`` controller.
    plant : PlantParams
        The true plant.
    """

    res = run.result
    if int(res.status[i]) != 1:
        return lmi_check(run, i, ctrl, plant)  # its "diverged at t (reason)", no numbers
    exi, eeta = _rate_bounds(run, i, plant)
    out = lmi_check(run, i, ctrl, plant, E_xi=exi, E_eta=eeta, only=("z", "phi", "theta", "psi"))
    st = swing_axis_states(res, i, plant, ctrl, run.scenario.reference)
    t = st["t"]
    axes = {}
    for j, ax in enumerate(("x", "y")):
        a = st["axes"][ax]
        wmax = [float(exi[j])] + [float(np.nanmax(np.abs(a[k]))) for k in INPUTS[1:]]
        held = {0: run.scenario.dt}  # the wind is held over each step: d_dot an impulse train
        c = axis_certificate(a["A"], a["B"], wmax, a["x"], t, held=held)
        c["inputs"] = dict(zip((n + "_max" for n in INPUTS), wmax))
        l1 = l1_peak_bound(a["A"], a["B"], wmax, held=held)
        free = np.abs(free_response(a["A"], a["x"][0], t - t[0]))
        for k, name, unit in ((0, "position_error", "m"), (3, "swing_error", "rad")):
            c[f"{name}_bound_{unit}"] = float(np.max(free[:, k]) + l1["peaks"][k])
            c[f"{name}_simulated_{unit}"] = float(np.nanmax(np.abs(a["x"][:, k])))
        axes[ax] = c
    out["axes"] = {**axes, **out["axes"]}
    out["holds"] = all(v["holds"] for v in out["axes"].values())
    out["model"] = ("x, y: (e1, e2, d_tilde, sigma - sigma_r, sigma_dot - rho), Eq. (S7)-(S11) of "
                    "analysis/certificates/swing.py (swing feedback in the loop; inputs d_dot, "
                    "w_m, "
                    "r = sigma_r' - rho, w_s); z, phi, theta, psi: the per-axis (e1, e2, d_tilde)")
    out["quantity"] = ("x, y: |(e1, e2, d_tilde, sigma - sigma_r, sigma_dot - rho)|^2; z and "
                       "attitude: |(e1, e2, d_tilde)|^2")
    return out
