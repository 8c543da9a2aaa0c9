"""Linearised loop analysis with python-control: the plant, the controller and the closed loop as
``control.NonlinearIOSystem`` objects with named signals, built on the toolkit's own kernels
(:func:`quadload.dynamics.forward_dynamics`, the controllers' kernels), their linearisation at
hover and along the helix, poles, swing damping, loop margins at the actuators, sensitivities
and the wind-to-error transfer.

Conventions: loops are broken at one plant input channel at a time (the other five closed);
``L_i = -w/v`` for an injection v at the plant input i and the controller's output w on that
channel, so the loop closes as ``1 + L_i = 0`` (negative feedback). Margins come from
``control.stability_margins`` and are cross-checked by ``control.disk_margins`` and by the
minimum of |1 + L| on a dense grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import optimize

from analysis.linear.level_loops import level_equilibrium, level_plant_iosys
from quadload._layout import Layout
from quadload.controllers import Controller, to_iosys
from quadload.dynamics import N_PLANT_STATES, STATE_LAYOUT, forward_dynamics
from quadload.params import Gains, PlantParams
from quadload.records import ABSENT, Record
from quadload.simulate import THRUST_MODELS, applied_thrust, rhs_for
from quadload.trajectory import REF_SIZE, Helix, MassSchedule

__all__ = ["LoopsRecord", "Q_NAMES", "plant_iosys", "controller_iosys", "interconnected_loop",
           "closed_loop_iosys", "hover_reference", "equilibrium", "linearize_loop",
           "loop_transfer", "margins", "modes", "participation_factors", "loops_summary",
           "verified_gain_margins", "hover_mass_estimate"]

Q_NAMES = ["x", "y", "z", "alpha", "beta", "phi", "theta", "psi"]
QD_NAMES = [n + "_dot" for n in Q_NAMES]
U_NAMES = ["U_x", "U_y", "U_z", "tau_phi", "tau_theta", "tau_psi"]
F_NAMES = ["F_x", "F_y", "F_z", "F_alpha", "F_beta", "tau_w_phi", "tau_w_theta", "tau_w_psi"]
#: The plant I/O system's input vector: U [N], tau [N m], the wind force F_w (Eq. 5).
PLANT_INPUTS = Layout([("thrust", 3), ("torque", 3), ("wind_force", len(F_NAMES))])
_IN = PLANT_INPUTS.slices
_Q = slice(0, STATE_LAYOUT.at.x_dot)
_QD = slice(STATE_LAYOUT.at.x_dot, N_PLANT_STATES)
_S = STATE_LAYOUT.at
XC_NAMES = ["m_hat", "obs_x", "obs_y", "obs_z", "obs_phi", "obs_theta", "obs_psi",
            "phi_f", "phi_f_dot", "theta_f", "theta_f_dot"]



@dataclass(frozen=True)
class LoopsRecord(Record):
    """The loop analysis of one controller (:func:`loops_summary`; ``quadload loops --json``).

    Attributes
    ----------
    at : str
        ``"hover"`` or the frozen-time points along the trajectory.
    controller : str
    gains : dict
    thrust_model : str or None
        The paper level's thrust model (None on another level).
    plant_level : str
    linearisation : str
    open_loop_poles : list
        ``[re, im]`` of the plant's poles [rad/s].
    points : list of dict
        Per linearisation point: poles, modes, swing mode, margins, stability.
    closed_loop_poles, swing_mode, margins, stable
        The first point's (``stable``: every point's).
    wind_to_error, observer_vs_loop : dict, optional
        At hover: the wind-to-error responses with and without the observers, and the
        observer bandwidths beside the loops' natural frequencies.
    """

    at: str
    controller: str
    gains: dict
    thrust_model: str
    plant_level: str
    linearisation: str
    open_loop_poles: list
    points: list
    closed_loop_poles: list
    swing_mode: dict
    margins: dict
    stable: bool
    wind_to_error: dict = ABSENT
    observer_vs_loop: dict = ABSENT

def hover_reference(z0: float = 2.0, psi: float = 2.0) -> Helix:
    """A constant reference: hover at altitude ``z0`` with yaw ``psi``.

    Parameters
    ----------
    z0 : float
        Altitude [m].
    psi : float
        Yaw [rad].

    Returns
    -------
    Helix
    """
    return Helix(radius=0.0, rate=0.0, z0=z0, climb=0.0, psi=psi)


def plant_iosys(plant: PlantParams, thrust_model: str = "commanded", mass_schedule=None,
                name: str = "plant") -> control.NonlinearIOSystem:
    """The plant, Eq. (5)/(6): inputs U (inertial thrust), tau, F_w; outputs q and q_dot. On
    the ``rigid`` and ``rotors`` levels (``plant.level``) the level's plant
    (:func:`analysis.linear.level_loops.level_plant_iosys`; ``thrust_model`` does not apply).

    Parameters
    ----------
    plant : PlantParams
    thrust_model : {"commanded", "body"}
    mass_schedule : MassSchedule, optional
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
    """
    if plant.level != "paper":
        if mass_schedule is not None:
            raise ValueError(f"mass_schedule is not supported on plant level {plant.level!r} "
                             "by the loop analysis; valid: None")
        return level_plant_iosys(plant, Q_NAMES, QD_NAMES, U_NAMES, F_NAMES, name=name)
    body = THRUST_MODELS[thrust_model] == 0

    def upd(t, x, u, params):
        p = plant if mass_schedule is None else plant.replace(m_l=float(mass_schedule.at(t)))
        U = u[_IN["thrust"]]
        if body:
            U = np.array(applied_thrust(*U, x[_S.phi], x[_S.theta], x[_S.psi]))
        return np.concatenate([x[_QD], forward_dynamics(x[_Q], x[_QD], U, u[_IN["torque"]],
                                                        u[_IN["wind_force"]], p)])

    return control.nlsys(upd, lambda t, x, u, params: x, inputs=U_NAMES + F_NAMES,
                         outputs=Q_NAMES + QD_NAMES, states=Q_NAMES + QD_NAMES, name=name)


def controller_iosys(ctrl: Controller, plant: PlantParams, reference: Helix,
                     name: str = "controller") -> control.NonlinearIOSystem:
    """Any controller (the paper's Eq. (10)-(18) with its observers, mass law and command
    filter, a baseline or a user's) as an I/O system: inputs q and q_dot, outputs U and tau,
    its own states (``quadload.controllers.to_iosys``).

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams
    reference : Helix
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
    """
    return to_iosys(ctrl, plant, reference, name=name)


def interconnected_loop(ctrl: Controller, plant: PlantParams, reference: Helix,
                        thrust_model: str = "commanded", mass_schedule=None):
    """Plant and controller joined by signal name with ``control.interconnect``; input F_w,
    outputs q (and the thrust/torque commands).

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams
    reference : Helix
    thrust_model : {"commanded", "body"}
    mass_schedule : MassSchedule, optional

    Returns
    -------
    control.InterconnectedSystem
    """
    P = plant_iosys(plant, thrust_model, mass_schedule)
    K = controller_iosys(ctrl, plant, reference)
    return control.interconnect([P, K], inplist=F_NAMES, outlist=Q_NAMES + U_NAMES,
                                name="closed_loop")


def _compiled_loop(ctrl: Controller, plant: PlantParams, reference: Helix, thrust_model):
    """``f(t, x, m_l, fw) -> x_dot`` of the closed loop through the simulator's compiled
    right-hand side for ``ctrl`` (``quadload.simulate.rhs_for``)."""
    rhs = rhs_for(ctrl)
    P = np.asarray(ctrl.pack(plant), dtype=float)
    tp = reference.pack()
    pp = np.array([plant.m_q, plant.l, plant.g, *plant.inertia, THRUST_MODELS[thrust_model]])
    ref = np.empty(REF_SIZE)
    aux = np.empty(ctrl.outputs.size)
    n = N_PLANT_STATES + ctrl.n_states

    def f(t, x, m_l, fw):
        ds = np.empty(n)
        rhs(float(t), np.ascontiguousarray(x, dtype=float), m_l, fw, P, tp, pp, ref, ds, aux)
        return ds

    return f


def closed_loop_iosys(ctrl: Controller, plant: PlantParams, reference: Helix,
                      mass_schedule: MassSchedule | None = None, thrust_model="commanded"):
    """The closed loop as one ``NonlinearIOSystem`` around the simulator's compiled right-hand
    side (the same equations as :func:`interconnected_loop`, one callback per evaluation).

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams
    reference : Helix
    mass_schedule : MassSchedule, optional
    thrust_model : {"commanded", "body"}

    Returns
    -------
    control.NonlinearIOSystem
    """
    f = _compiled_loop(ctrl, plant, reference, thrust_model)

    def upd(t, x, u, params):
        fw = np.zeros(len(F_NAMES))
        fw[:] = u
        ml = plant.m_l if mass_schedule is None else float(mass_schedule.at(t))
        return f(t, x, ml, fw)

    return control.nlsys(upd, lambda t, x, u, p: x[:8], inputs=F_NAMES, outputs=Q_NAMES,
                         states=Q_NAMES + QD_NAMES + list(ctrl.states),
                         name="closed_loop_compiled")


def hover_mass_estimate(ctrl: Controller, plant: PlantParams) -> float:
    """The mass estimate's fixed point at hover (e = 0), the root solve's initial guess: the
    convergence term of Eq. (13) leaks to 0 (the observer carries the payload's weight); the
    prior law (sigma-modification) to ``m_prior``; the composite law to the true payload
    ``m_l``; a fixed law sits at ``nominal_mass``; the gradient law alone (no_convergence) keeps
    any value, taken as ``m_l``.

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams

    Returns
    -------
    float
        Mass [kg].

    Example
    -------
    >>> from quadload.controllers import make_controller
    >>> hover_mass_estimate(make_controller("designed", mass_law="prior", m_prior=0.7),
    ...                     PlantParams())
    0.7
    """
    law = getattr(ctrl, "mass_law", None)
    if law == "convergence":
        return 0.0
    if law == "fixed":
        return float(ctrl.nominal_mass)
    if law == "prior":
        return float(ctrl.m_prior)
    return float(plant.m_l)


def equilibrium(ctrl: Controller, plant: PlantParams, reference: Helix,
                thrust_model="commanded") -> np.ndarray:
    """Closed-loop equilibrium at a constant (hover) reference: load straight down, the
    controller's states at their fixed point (found by a root solve of the compiled loop).

    The initial guess: the plant at the reference; for a controller with a mass estimate
    (state ``m_hat``) the estimate's fixed point of :func:`hover_mass_estimate` and, with an
    observer (``observer`` "ndo"/"ado", state ``obs_z``), the disturbance it then carries; any
    other controller state starts at 0. On the ``rigid`` and ``rotors`` levels, the paper
    level's with the body thrust model (at level attitude the same equilibrium;
    :func:`linearize_loop` adds the level's states).

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams
    reference : Helix
        A constant reference.
    thrust_model : {"commanded", "body"}

    Returns
    -------
    ndarray
        The closed-loop state at equilibrium.
    """
    if plant.level != "paper":
        plant, thrust_model = plant.replace(level="paper"), "body"
    f0 = _compiled_loop(ctrl, plant, reference, thrust_model)
    fw = np.zeros(len(F_NAMES))
    g = plant.g
    names = Q_NAMES + QD_NAMES + list(ctrl.states)
    at = {nm: i for i, nm in enumerate(names)}
    x0 = np.zeros(N_PLANT_STATES + ctrl.n_states)
    x0[at["z"]] = reference.z0
    x0[at["psi"]] = reference.psi
    if "m_hat" in at:
        mh = hover_mass_estimate(ctrl, plant)
        x0[at["m_hat"]] = mh
        if getattr(ctrl, "observer", None) in ("ndo", "ado") and "obs_z" in at:
            x0[at["obs_z"]] = g - plant.m_total * g / (plant.m_q + mh)

    def f(x):
        return f0(0.0, x, plant.m_l, fw)

    with np.errstate(all="ignore"):  # gains far out of range overflow: no root, said below
        sol = optimize.root(f, x0, method="hybr", tol=1e-13)
        resid = float(np.max(np.abs(f(sol.x))))
    if not sol.success or not resid <= 1e-8:
        name = getattr(ctrl, "label", type(ctrl).__name__)
        raise ValueError(f"controller {name!r}: no closed-loop equilibrium found near hover "
                         f"(residual {resid:.3g}: {' '.join(str(sol.message).split())}); the "
                         "loop cannot be linearised there: check the gains and the law")
    return sol.x


def linearize_loop(ctrl, plant, reference, xeq, t=0.0, thrust_model="commanded", own=None):
    """Linearise the interconnected loop at ``xeq`` (``[q, q_dot, controller states]``); returns
    (closed-loop StateSpace from F_w to q and commands, plant StateSpace, controller StateSpace)
    with signal names kept. On the ``rigid``/``rotors`` levels the level's plant.

    Parameters
    ----------
    ctrl : Controller
    plant : PlantParams
    reference : Helix
    xeq : ndarray
        The operating point (closed-loop state).
    t : float
        Time of the reference [s].
    thrust_model : {"commanded", "body"}
    own : ndarray, optional
        The level's own states (body rates, rotor speeds); default: hover
        (:func:`analysis.linear.level_loops.level_equilibrium`).

    Returns
    -------
    lin, Pl, Kl : control.StateSpace
    """
    cl = interconnected_loop(ctrl, plant, reference, thrust_model)
    Pn = plant_iosys(plant, thrust_model)
    Kn = controller_iosys(ctrl, plant, reference)
    # the plant input at the equilibrium is the controller's output there
    xp, xc = xeq[:N_PLANT_STATES], xeq[N_PLANT_STATES:]
    u_eq = Kn.output(t, xc, xp)
    if plant.level != "paper":
        xl = level_equilibrium(plant, xp, u_eq)
        if own is not None:
            xl[len(xl) - len(own):] = own
        xp = xl
        xeq = np.concatenate([xp, xc])
    lin = control.linearize(cl, xeq, np.zeros(8), t=t, copy_names=True)
    Pl = control.linearize(Pn, xp, np.concatenate([u_eq, np.zeros(len(F_NAMES))]), t=t,
                           copy_names=True)
    Kl = control.linearize(Kn, xc, Pn.output(t, xp, np.zeros(Pn.ninputs)), t=t,
                           copy_names=True)
    return lin, Pl, Kl


def loop_transfer(Pl: control.StateSpace, Kl: control.StateSpace, channel: int):
    """``L_i`` broken at plant input ``channel`` (0-5: U_x, U_y, U_z, tau_phi, tau_theta,
    tau_psi) with the other channels closed; negative-feedback convention.

    Parameters
    ----------
    Pl : control.StateSpace
        The linearised plant.
    Kl : control.StateSpace
        The linearised controller.
    channel : int
        The plant input the loop is broken at.

    Returns
    -------
    control.StateSpace
        ``L_i``.
    """
    Ap, Bp, Cp = Pl.A, Pl.B[:, :6], Pl.C
    Ak, Bk, Ck, Dk = Kl.A, Kl.B, Kl.C, Kl.D
    e = np.zeros((6, 1))
    e[channel, 0] = 1.0
    S = np.eye(6) - e @ e.T
    A = np.block([[Ap + Bp @ S @ Dk @ Cp, Bp @ S @ Ck], [Bk @ Cp, Ak]])
    B = np.vstack([Bp @ e, np.zeros((Ak.shape[0], 1))])
    C = np.hstack([e.T @ Dk @ Cp, e.T @ Ck])
    return control.ss(A, B, -C, 0.0, name=f"L_{U_NAMES[channel]}")


def siso_response(L, omega, chunk: int = 1000) -> np.ndarray:
    """L(j w) = C (j w I - A)^-1 B + D of a SISO system on the grid ``omega``, with the
    solves batched over frequencies (the same numbers as ``control.frequency_response``, which
    solves one frequency at a time)."""
    omega = np.asarray(omega, dtype=float).reshape(-1)
    ss = control.ss(L)
    D = complex(np.asarray(ss.D).item())
    if ss.nstates == 0:
        return np.full(omega.shape, D)
    A, B, C = (np.asarray(x, dtype=float) for x in (ss.A, ss.B, ss.C))
    eye = np.eye(A.shape[0])
    out = np.empty(omega.size, dtype=complex)
    for k in range(0, omega.size, chunk):
        w = omega[k:k + chunk]
        M = 1j * w[:, None, None] * eye[None] - A[None]
        x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (w.size,) + B.shape))
        out[k:k + chunk] = (C @ x)[:, 0, 0] + D
    return out


def disk_margin(resp) -> tuple:
    """Balanced (skew 0) disk margin from a frequency response: ``alpha = 1/max |S - 1/2|``
    with ``S = 1/(1 + L)`` (Seiler, Packard, Gahinet 2020, Eq. 9 at sigma = 0), its gain margin
    ``20 log10((2 + alpha)/(2 - alpha))`` dB (inf for alpha >= 2) and phase margin
    ``2 atan(alpha/2)`` deg; the same figures as ``control.disk_margins(L, omega, skew=0)``."""
    S = 1.0 / (1.0 + np.asarray(resp))
    alpha = float(1.0 / np.max(np.abs(S - 0.5)))
    gdb = 20 * math.log10((2 + alpha) / (2 - alpha)) if alpha < 2 else math.inf
    return alpha, gdb, math.degrees(2 * math.atan(alpha / 2))


def _delay_at(L, w: float) -> float:
    """Smallest delay tau >= 0 that puts L(j w) e^{-j w tau} on -1 at a gain crossover w:
    ``tau = ((arg L(j w) + pi) mod 2 pi) / w``."""
    r = complex(np.asarray(control.frequency_response(L, [w]).complex).reshape(-1)[0])
    return float(((np.angle(r) + math.pi) % (2 * math.pi)) / w)


def _cl_unstable(L, k: float) -> bool:
    """Is the loop closed as ``1 + k L = 0`` unstable? (closed-loop eigenvalues of the state-space
    feedback ``A - k B (1 + k D)^-1 C``, a pole counted unstable when Re > 1e-9 (1 + |p|))."""
    ss = control.ss(L)
    A, B, C, D = (np.atleast_2d(np.asarray(x, float)) for x in (ss.A, ss.B, ss.C, ss.D))
    den = 1.0 + k * float(D[0, 0])
    if abs(den) < 1e-12:
        return True
    p = np.linalg.eigvals(A - (k / den) * B @ C)
    return bool(np.any(p.real > 1e-9 * (1 + np.abs(p))))


def verified_gain_margins(L, candidates_db=(), span_db: float = 60.0, n: int = 241) -> dict:
    """Lower and upper gain margins found by closing the loop (closed-loop eigenvalues, not the
    frequency response): the gains k < 1 and k > 1 nearest 1 at which ``1 + k L`` loses
    stability, scanned on a log grid of ``n`` points per side within ``+/- span_db`` and refined
    by bisection to 1e-4 relative; a frequency-response candidate (``candidates_db``) within
    0.1 dB of the refined gain replaces it (more precise). ``-inf``/``inf``: none within the
    span. ``nominal_stable`` False (the loop at k = 1 is unstable): both None.

    Parameters
    ----------
    L : control.LTI
        The loop.
    candidates_db : sequence of float
        Gain margins from the frequency response [dB].
    span_db : float
        Search span [dB].
    n : int
        Grid points per side.

    Returns
    -------
    dict
        ``lower_db``, ``upper_db`` and how each was found.
    """
    if _cl_unstable(L, 1.0):
        return {"lower_db": None, "upper_db": None, "nominal_stable": False}
    out = {"nominal_stable": True}
    for side, ks in (("upper_db", np.geomspace(1.0, 10 ** (span_db / 20), n)[1:]),
                     ("lower_db", np.geomspace(1.0, 10 ** (-span_db / 20), n)[1:])):
        prev, hit = 1.0, None
        for k in ks:
            if _cl_unstable(L, float(k)):
                hit = float(k)
                break
            prev = float(k)
        if hit is None:
            out[side] = math.inf if side == "upper_db" else -math.inf
            continue
        lo, hi = prev, hit  # stable at lo, unstable at hi
        while abs(hi / lo - 1) > 1e-4:
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if _cl_unstable(L, mid) else (mid, hi)
        db = 20 * math.log10(math.sqrt(lo * hi))
        near = [c for c in candidates_db if np.isfinite(c) and abs(c - db) < 0.1]
        out[side] = float(min(near, key=lambda c: abs(c - db))) if near else float(db)
    return out


def margins(L, omega=None) -> dict:
    """Gain, phase, delay and disk margins of a SISO loop ``L`` (closed as ``1 + L = 0``).

    * ``delay_s`` is the minimum over *all* gain crossovers w_c (|L(j w_c)| = 1, from
      ``control.stability_margins(..., returnall=True)``) of ``((arg L + pi) mod 2 pi) / w_c``,
      the smallest pure delay that brings the Nyquist curve onto -1. The crossover with the
      smallest phase margin need not be the binding one: a crossover at a higher frequency with a
      larger phase margin can give a smaller delay margin (U_x at hover: 0.067 s at 22 rad/s,
      against 0.297 s at 2.4 rad/s). ``delay_crossover_rad_s`` names the binding crossover.
    * ``gain_lower_db`` (<= 0) and ``gain_upper_db`` (>= 0): the gain reduction and increase
      that destabilise the loop, verified by closing the loop with the gain
      (:func:`verified_gain_margins`: closed-loop eigenvalues; the frequency response's phase
      crossovers are kept as ``gain_candidates_db`` -- near lightly damped zeros some are
      numerical artefacts), ``-inf``/``inf`` when there is none within +/-60 dB.
      ``gain_db`` is the one of the two nearest 0 dB, ``gain_kind`` says which.
    * ``phase_deg``: the smallest phase change, lag or lead, that puts a gain crossover on -1
      (``|PM|`` wrapped to [0, 180] deg, minimum over the crossovers).
    * ``disk``: balanced (skew 0) disk margin (:func:`disk_margin`, the figures of
      ``control.disk_margins``, which returns the gain margin already in dB:
      ``20 log10((2 + alpha)/(2 - alpha))``; it is not converted again).
    * ``min_abs_1_plus_L``: the vector margin min |1 + L(j w)| on the grid ``omega``.

    A margin that does not exist (no crossover) is ``inf``; ``note`` explains degenerate cases.

    Parameters
    ----------
    L : control.LTI
        The loop.
    omega : array, optional
        Frequency grid [rad/s].

    Returns
    -------
    dict

    Example
    -------
    >>> import control
    >>> m = margins(control.tf([4], [1, 3, 3, 1]))
    >>> round(m["disk"]["gain_db"], 2)
    3.32
    """
    omega = np.logspace(-3, 4, 20000) if omega is None else np.asarray(omega)
    gms, pms, _, wpcs, wgcs, _ = (np.atleast_1d(np.asarray(v, dtype=float))
                                  for v in control.stability_margins(L, returnall=True))
    resp = siso_response(L, omega)
    vm = float(np.min(np.abs(1 + resp)))
    dm, dgm_db, dpm = disk_margin(resp)
    ok = np.isfinite(gms) & (gms > 0)
    low = gms[ok & (gms < 1)]
    up = gms[ok & (gms > 1)]
    g_low = 20 * math.log10(low.max()) if low.size else -math.inf
    g_up = 20 * math.log10(up.min()) if up.size else math.inf
    cand = [20 * math.log10(v) for v in gms[ok]]
    ver = None
    if np.max(np.abs(resp)) >= 1e-12:
        # phase crossovers of the frequency response can be numerical artefacts (|L| ~ 1e-5
        # near a lightly damped zero): report the margins of the closed loop itself
        ver = verified_gain_margins(L, cand)
        if ver["nominal_stable"]:
            g_low, g_up = ver["lower_db"], ver["upper_db"]
    kind = "lower" if -g_low <= g_up else "upper"
    gain_db = g_low if kind == "lower" else g_up
    wpc = None
    if np.isfinite(gain_db):
        target = 10 ** (gain_db / 20)
        wpc = float(wpcs[ok][int(np.argmin(np.abs(gms[ok] - target)))])
    wg = wgcs[np.isfinite(wgcs) & (wgcs > 0)]
    delays = [_delay_at(L, float(w)) for w in wg]
    if delays:
        kd = int(np.argmin(delays))
        delay, w_delay = delays[kd], float(wg[kd])
        # the phase change (lag or lead) that reaches -1 at each crossover, wrapped to [0, 180]
        pm_all = np.abs((pms[np.isfinite(wgcs) & (wgcs > 0)] + 180.0) % 360.0 - 180.0)
        kp = int(np.argmin(pm_all))
        pm, wgc = float(pm_all[kp]), float(wg[kp])
    else:
        delay, w_delay, pm, wgc = math.inf, None, math.inf, None
    poles = L.poles()
    note = ""
    if np.max(np.abs(resp)) < 1e-12:
        note = ("this channel does not reach the plant (L = 0): with the body thrust model the "
                "horizontal components of U enter only through |U|, to second order at hover")
    elif np.any(np.abs(poles.real) < 1e-7 * (1 + np.abs(poles))):
        note = ("open-loop poles on the imaginary axis (undamped swing or integrator): "
                "|L| is unbounded there, so crossover-based margins are taken away from it; "
                "the disk and vector margins are the robust figures")
    if ver is not None and not ver["nominal_stable"]:
        note = (note + "; " if note else "") + ("the loop closed at unit gain is unstable: the "
                                                "gain margins are the frequency response's, "
                                                "unverified")
    return {"gain_db": float(gain_db), "gain_kind": kind,
            "gain_lower_db": float(g_low), "gain_upper_db": float(g_up),
            "gain_verified": bool(ver is not None and ver["nominal_stable"]),
            "gain_candidates_db": cand,
            "gain_note": "lower/upper gain margins verified by closed-loop eigenvalues within "
                         "+/-60 dB (inf: none within +/-60 dB); gain_candidates_db are the "
                         "frequency response's phase crossovers, some of them numerical",
            "phase_deg": pm, "delay_s": float(delay), "crossover_rad_s": wgc,
            "delay_crossover_rad_s": w_delay,
            "gain_crossovers_rad_s": [float(w) for w in wg],
            "delays_at_crossovers_s": [float(d) for d in delays],
            "phase_crossover_rad_s": wpc,
            "min_abs_1_plus_L": vm,
            "disk": {"alpha": float(dm),
                     "gain_db": float(dgm_db) if np.isfinite(dgm_db) else math.inf,
                     "phase_deg": float(dpm)},
            "note": note}


SWING_STATES = ("alpha", "beta", "alpha_dot", "beta_dot")


def participation_factors(A) -> tuple:
    """Eigenvalues and scaled participation factors of ``A``.

    ``p[i, k] = |w_k[i] v_k[i]|`` with v_k the right and w_k the left eigenvector of mode k
    (``W = V^-1``, so ``sum_i w_k[i] v_k[i] = 1``), scaled so each mode's column sums to 1.
    Unlike eigenvector magnitudes, participation factors do not depend on the units of the states
    (Perez-Arriaga, Verghese, Schweppe 1982).

    Parameters
    ----------
    A : ndarray (n, n)

    Returns
    -------
    eigenvalues : ndarray (n,)
    factors : ndarray (n, n)
        Scaled so that each mode's factors sum to 1 in magnitude.
    """
    lam, V = np.linalg.eig(A)
    try:
        W = np.linalg.inv(V)
    except np.linalg.LinAlgError:  # a defective A (chains of integrators): exactly singular V
        W = np.linalg.pinv(V)
    p = np.abs(V * W.T)
    p = p / np.maximum(p.sum(axis=0, keepdims=True), 1e-300)
    return lam, p


def modes(A, state_names, swing=SWING_STATES) -> list:
    """Eigenvalues with natural frequency, damping and the states that participate most.

    ``swing_participation`` is the sum of the scaled participation factors
    (:func:`participation_factors`) of the swing angles and their rates: the share of the mode
    that lives in the payload swing (1 = pure swing).

    Parameters
    ----------
    A : ndarray (n, n)
        Closed-loop state matrix.
    state_names : list of str
    swing : tuple of str
        The states that mark the swing mode.

    Returns
    -------
    list of dict
        Per eigenvalue: its value, natural frequency [rad/s], damping, main states.
    """
    lam, p = participation_factors(A)
    out = []
    idx = [state_names.index(s) for s in swing if s in state_names]
    for k in np.argsort(lam.real)[::-1]:
        lk = lam[k]
        wn = float(abs(lk))
        zeta = float(-lk.real / wn) if wn > 0 else 1.0
        dom = [state_names[i] for i in np.argsort(p[:, k])[::-1][:3]]
        share = float(p[idx, k].sum()) if idx else 0.0
        out.append({"re": float(lk.real), "im": float(lk.imag), "wn_rad_s": wn, "zeta": zeta,
                    "dominant_states": dom, "swing_participation": share})
    return out


def _swing_mode(mode_list):
    cand = [m for m in mode_list if m["im"] > 0]
    if not cand:
        return None
    return max(cand, key=lambda m: m["swing_participation"])


def open_loop_hover(plant: PlantParams):
    """Open-loop plant linearised at hover (U = (m_Q + m_L) g e3): StateSpace 16 states (on
    the ``rigid``/``rotors`` levels the level plant's states)."""
    P = plant_iosys(plant)
    u = np.zeros(PLANT_INPUTS.size)
    u[_IN["thrust"].start + 2] = plant.m_total * plant.g  # U_z: hover thrust
    x = np.zeros(N_PLANT_STATES)
    if plant.level != "paper":
        x = level_equilibrium(plant, x, u[:6])
    return control.linearize(P, x, u, copy_names=True)


def wind_to_error(lin, omega):
    """|transfer| from the wind forces F_x, F_y, F_z to the position errors, per axis."""
    out = {}
    for i, ax in enumerate("xyz"):
        sub = lin[i, i]  # output q_i from input F_i (error = -q_i at a constant reference)
        out[ax] = np.abs(np.asarray(control.frequency_response(sub, omega).complex)).reshape(-1)
    return out


def _observer_effect(lin_d, lin_n, omega, gains) -> dict:
    """``wind_to_error`` with and without the observers (hover loops ``lin_d``, ``lin_n``) and
    ``observer_vs_loop``: the observers' bandwidths beside the loops' natural frequencies."""
    wd, wn_ = wind_to_error(lin_d, omega), wind_to_error(lin_n, omega)
    return {"wind_to_error": {
        "omega_rad_s": omega.tolist(),
        "with_observer": {k: v.tolist() for k, v in wd.items()},
        "without_observer": {k: v.tolist() for k, v in wn_.items()},
        "dc_gain_m_per_N": {"with_observer": {k: float(v[0]) for k, v in wd.items()},
                            "without_observer": {k: float(v[0]) for k, v in wn_.items()}}},
        "observer_vs_loop": {
            "observer_bandwidth_xi_rad_s": list(gains.k3),
            "observer_bandwidth_eta_rad_s": list(gains.k4),
            "position_loop_wn_rad_s": [math.sqrt(c * k + 1) for c, k in zip(gains.c1, gains.k1)],
            "attitude_loop_wn_rad_s": [math.sqrt(c * k + 1)
                                       for c, k in zip(gains.c2, gains.k2)]}}


def loops_summary(gains: Gains | None = None, plant: PlantParams | None = None, at="hover",
                  controller="designed", times=(10.0, 20.0, 30.0),
                  omega=None, return_systems: bool = False, thrust_model: str = "commanded"):
    """Everything ``quadload loops --json`` reports, at hover or at points along the helix.

    Along the helix the loop is linearised at the logged state of a nominal run at each time: a
    *frozen-time* linearisation of a time-varying loop, whose poles and margins describe the
    loop frozen at that instant; they do not certify the time-varying loop (slowly varying, it
    is only heuristic).

    Parameters
    ----------
    gains, plant : Gains, PlantParams, optional
        The paper's by default.
    at : {"hover", "helix"}
    controller : str or Controller
        A registered name (built-ins take ``gains``) or a user's :class:`Controller`, used as it
        is (``gains`` then set only the ``observer_vs_loop`` figures and the built-in ``none``).
    times, omega : sequence of float, optional
        Points along the helix [s] (``at="helix"``); frequency grid [rad/s].
    return_systems : bool
        Also the linearised closed loop, plant and controller of the first point.
    thrust_model : {"commanded", "body"}
        The plant receives the inertial vector U (as the paper's analysis assumes), or the
        rotors push along the body z axis with |U| (the attitude loop inside the translation).

    Returns
    -------
    dict or (dict, tuple)
        The summary; with ``return_systems`` ``(summary, (lin, Pl, Kl))``.
    """
    from quadload.controllers import make_controller

    gains = gains or Gains()
    plant = plant or PlantParams()
    if isinstance(controller, Controller):
        ctrl = controller
        controller = ctrl.label
    else:
        ctrl = make_controller(controller, gains=gains)
    omega = np.logspace(-2, 3, 600) if omega is None else omega
    ol = open_loop_hover(plant)
    ol_modes = modes(ol.A, list(ol.state_labels))
    points = []
    if at == "hover":
        ref = hover_reference()
        points.append(("hover", 0.0, ref, equilibrium(ctrl, plant, ref, thrust_model), None))
    elif at == "helix":
        from quadload.simulate import simulate

        ref = Helix()
        r = simulate(ctrl, plant=plant, reference=ref, t_final=max(times), log_every=1,
                     thrust_model=thrust_model)
        for tk in times:
            xs = _state_at(r, tk)
            points.append((f"helix t={tk:g} s (frozen-time)", tk, ref, xs,
                           _level_at(r, tk)))
    else:
        raise ValueError(f"at={at!r} is not valid; valid values: ['hover', 'helix']")
    out = {"at": at, "controller": controller, "gains": gains.to_dict(),
           "thrust_model": thrust_model if plant.level == "paper" else None,
           "plant_level": plant.level,
           "linearisation": "equilibrium (time-invariant)" if at == "hover" else
           "frozen-time: the time-varying loop linearised about the nominal run and frozen at "
           "each t; poles/margins do not certify the time-varying loop",
           "open_loop_poles": [[m["re"], m["im"]] for m in ol_modes],
           "points": []}
    systems = None
    for label, tk, ref, xeq, own in points:
        lin, Pl, Kl = linearize_loop(ctrl, plant, ref, xeq, t=tk, thrust_model=thrust_model,
                                     own=own)
        systems = systems or (lin, Pl, Kl)
        names = list(Pl.state_labels) + list(ctrl.states)
        cl_modes = modes(lin.A, names)
        sw = _swing_mode(cl_modes)
        stable = bool(np.all(lin.poles().real < -1e-9))
        mg = {}  # margins measure how far a stable loop is from instability: none otherwise
        for ch in range(6 if stable else 0):
            mg[U_NAMES[ch]] = margins(loop_transfer(Pl, Kl, ch))
        pt = {"label": label, "t": tk, "frozen_time": at != "hover",
              "closed_loop_poles": [[m["re"], m["im"]] for m in cl_modes],
              "modes": cl_modes,
              "swing_mode": {"open_loop_rad_s": plant.swing_frequency(),
                             "closed_loop_rad_s": sw["wn_rad_s"] if sw else None,
                             "closed_loop_damping": sw["zeta"] if sw else None,
                             "closed_loop_pole": [sw["re"], sw["im"]] if sw else None,
                             "swing_participation": sw["swing_participation"] if sw else None,
                             "identified_by": "largest scaled participation factor of "
                                              "(alpha, beta, alpha_dot, beta_dot)"},
              "margins": mg, "stable": stable,
              "margins_note": None if stable else (
                  "no margins: the closed loop is unstable (max Re(pole) = "
                  f"{float(lin.poles().real.max()):.4g} 1/s); a margin measures a stable "
                  "loop's distance from instability"),
              "max_real_pole": float(lin.poles().real.max()),
              "equilibrium": _equilibrium_states(ctrl, xeq)}
        out["points"].append(pt)
    first = out["points"][0]
    out.update({k: first[k] for k in ("closed_loop_poles", "swing_mode", "margins", "stable")})
    out["stable"] = all(p["stable"] for p in out["points"])
    if at == "hover":
        nctrl = make_controller("none", gains=gains)
        ref = hover_reference()
        lin_d, Pl, Kl = systems
        lin_n = linearize_loop(nctrl, plant, ref, equilibrium(nctrl, plant, ref, thrust_model),
                               thrust_model=thrust_model)[0]
        out.update(_observer_effect(lin_d, lin_n, omega, gains))
    rec = LoopsRecord.of(out)
    return (rec, systems) if return_systems else rec


def _equilibrium_states(ctrl, xeq) -> dict:
    """The controller's states at the operating point by name; the paper's law reports its mass
    estimate and vertical disturbance estimate (``m_hat``, ``d_hat_z``) as before."""
    own = dict(zip(ctrl.states, (float(v) for v in xeq[N_PLANT_STATES:])))
    if "m_hat" in own and "obs_z" in own:
        return {"m_hat": own["m_hat"], "d_hat_z": own["obs_z"]}
    return own


def _level_at(r, tk):
    """The level's own states logged at time tk (``None`` on the paper level)."""
    if "level_states" not in r.layout:
        return None
    k = int(np.argmin(np.abs(r.t - tk)))
    return r.logs[0, k, r.layout["level_states"]]


def _state_at(r, tk):
    """The full closed-loop state (plant and controller) logged at time tk."""
    k = int(np.argmin(np.abs(r.t - tk)))
    return np.concatenate([r.logs[0, k, :N_PLANT_STATES], r.logs[0, k, r.layout["xc"]]])
