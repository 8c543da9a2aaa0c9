"""The paper's adaptive backstepping controller (Eq. 10-18) and its baselines, behind one interface.

Interface
---------
A controller is a :class:`ControllerConfig`. :meth:`ControllerConfig.pack` turns it (with the
plant's known parameters) into a float vector ``P``; the compiled kernel :func:`control_law`
reads ``P``, the closed-loop state ``s = [q (8), qd (8), xc (N_CTRL_STATES)]`` and the reference
(12 values, :mod:`quadload.trajectory`), and writes the controller-state rates ``ds[16:]`` and
the auxiliary outputs (thrust, torque, estimates; layout ``AUX``). The whole state is passed,
not slices of it, because every array view costs a reference count in the compiled loop.
Every controller, the paper's and the baselines, uses this one kernel; a scenario names a
controller by a string of ``REGISTRY``.

Controller state ``xc``: ``[m_hat, obs_xi(3), obs_eta(3), phi_f, phi_f_dot, theta_f,
theta_f_dot]``. ``obs_*`` is the NDO internal state ``z`` (Eq. 15/16) or the adaptive observer's
estimate itself.

Choices where the paper is silent (each a field, each listed in the report):

* algebraic loop ``a <- sigma_ddot <- U``: sigma_ddot is predicted by the swing equation of
  Eq. (6) driven by the commanded acceleration ``xi_ddot_c`` (which the law makes the model's
  acceleration exactly, whatever ``a`` is), so ``a`` needs no U: the loop is broken without delay;
* eta_d_dot, eta_d_ddot: a second-order command filter on the extracted phi_d, theta_d
  (natural frequency ``filter_wn``, damping ``filter_zeta``), started at zero attitude;
* desired attitude: the exact inverse of ``U = T R e3`` (ERRATA), with psi_d;
* SMC baseline: surface ``s = e_2`` of Eq. (10)/(11), nominal payload mass, reaching law
  ``k s + kappa sat(s/eps)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .dynamics import payload_accel, swing_accel
from .observers import ado_rate, mass_error_estimate, mass_law_rate, ndo_estimate, ndo_rate
from .params import Gains, PlantParams, _Validated, _vector, check_positive

__all__ = [
    "ControllerConfig",
    "REGISTRY",
    "make_controller",
    "control_law",
    "desired_attitude",
    "N_CTRL_STATES",
    "AUX",
    "N_AUX",
    "N_PARAMS",
]

N_CTRL_STATES = 11
AUX = {
    "thrust": slice(0, 3),
    "torque": slice(3, 6),
    "m_hat": slice(6, 7),
    "d_hat_xi": slice(7, 10),
    "d_hat_eta": slice(10, 13),
    "attitude_cmd": slice(13, 15),  # phi_d, theta_d extracted from U
    "attitude_ref": slice(15, 18),  # filtered phi_d, theta_d and psi_d: eta_d of Eq. (11)
    "saturated": slice(18, 20),  # thrust, tilt (1 when the limit binds)
    "ubar_la": slice(20, 23),  # U_bar + l a of Eq. (13)
    "e_xi1": slice(23, 26),
    "e_xi2": slice(26, 29),
    "e_eta1": slice(29, 32),
    "e_eta2": slice(32, 35),
}
N_AUX = 35
N_PARAMS = 57

LAWS = {"backstepping": 0, "smc": 1, "open_loop": 2}
OBSERVERS = {"none": 0, "ndo": 1, "ado": 2}
MASS_LAWS = {"convergence": 0, "no_convergence": 1, "fixed": 2, "composite": 3, "prior": 4}
_MASS_REF = {"composite": 1, "prior": 2}  # P[50]: which leakage target (0: the literal 0)
UBAR_FORMS = {"printed": 0, "proof": 1}
EXTRACTION_YAW = {"actual": 0, "desired": 1}


@dataclass(frozen=True)
class ControllerConfig(_Validated):
    """A controller: the paper's or a baseline, with every parameter the paper leaves open.

    Parameters
    ----------
    law : {"backstepping", "smc", "open_loop"}
        Position/attitude law: Eq. (18); the SMC baseline; or constant inputs (tests).
    observer : {"ndo", "ado", "none"}
        Eq. (15)-(16); Scenario 1's adaptive observer ``d_hat_dot = -delta e_2``; none.
    mass_law : {"convergence", "no_convergence", "fixed", "composite", "prior"}
        Eq. (13) with gamma2 (the literal law, default); with gamma2 = 0; a fixed nominal mass;
        or one of the toolkit's variants, which are NOT the paper's law: Eq. (13)'s convergence
        term ``-gamma2 m_hat |v|^2`` (``v = U_bar + l a``) is a leakage towards 0, which with an
        observer that carries the payload weight drives m_hat to 0. The variants leak towards a
        reference instead, ``m_hat_dot = gamma1 e_xi2 . v - gamma2 (m_hat - m_ref) |v|^2``:

        * ``"composite"``: ``m_ref = m_hat + m_tilde_hat``, so the term is
          ``+gamma2 m_tilde_hat |v|^2`` with ``m_tilde_hat = -(m_Q + m_hat) d_hat . (W + l a) /
          |W + l a|^2`` read off the Eq. (15) observer
          (:func:`quadload.observers.mass_error_estimate`; with no wind d_hat settles at
          ``-m_tilde (W + l a)/(m_Q + m_L)``). With ``observer="none"`` an Eq. (15) observer
          (gain k3) runs for the mass law alone, its estimate not fed to U; ``"ado"`` is refused
          (its slow estimate makes the loop diverge). Wind along ``W + l a`` biases it.
        * ``"prior"``: ``m_ref = m_prior``, the textbook sigma-modification: bounded estimates,
          but biased towards the prior whenever the excitation is weak.
    gains : Gains
    delta1, delta2 : tuple of 3 float
        Adaptive observer gains (Scenario 1; paper silent). Default 10 per axis.
    smc_kappa1, smc_kappa2 : tuple of 3 float
        SMC switching gains [m/s^2], [rad/s^2] (paper silent). Default 1 per axis.
    smc_eps1, smc_eps2 : float
        SMC boundary layers [m/s], [rad/s]. Default 0.1.
    nominal_mass : float
        Payload mass used by ``mass_law="fixed"`` [kg]. Default 1.5.
    m_prior : float
        Prior payload mass of ``mass_law="prior"`` [kg]. Default 1.5 (Table 1's payload).
    m_hat0 : float or None
        Initial payload-mass estimate [kg]; ``None`` uses the plant's initial payload mass.
    filter_wn, filter_zeta : float
        Command filter for phi_d, theta_d [rad/s], [-]. Default 40, 1.
    thrust_max : float
        Thrust magnitude limit [N]; ``inf`` (default) is off, as in the paper.
    tilt_max : float
        Tilt limit of the thrust vector [rad], in (0, pi/2]; ``pi/2`` (default) is off.
    ubar_form : {"printed", "proof"}
        U_bar of Eq. (13) as printed, or the bracket of Eq. (18) that the proof's cancellation
        needs.
    extraction_yaw : {"actual", "desired"}
        Yaw used to extract phi_d, theta_d from U: the vehicle's (default; then
        ``T R(phi_d, theta_d, psi) e3 = U`` holds for the vehicle as it is) or psi_d.
    open_loop_thrust, open_loop_torque : tuple of 3 float
        Inputs of ``law="open_loop"`` [N], [N m].
    swing_feedback : bool
        Not the paper's: the swing-damping law (``REGISTRY["swing_damping"]``, Eq. S1 of
        :mod:`analysis.swing`): the acceleration feedforward xi_d_ddot of Eq. (18) (and of the
        printed U_bar of Eq. 13) becomes ``xi_d_ddot - (k_angle (sigma - sigma_r) + k_rate
        sigma_dot)`` with sigma = beta on x and alpha on y, gains ``gains.swing_angle``,
        ``gains.swing_rate``, and sigma_r the quasi-static swing of the reference acceleration
        (cable along ``-(xi_d_ddot + g e3)``: ``beta_r = asin(-a_x/|a + g e3|)``,
        ``alpha_r = atan2(-a_y, a_z + g)``; zero at hover). Default False (the paper's law,
        bit for bit).
    """

    law: str = "backstepping"
    observer: str = "ndo"
    mass_law: str = "convergence"
    gains: Gains = Gains()
    delta1: tuple = (10.0, 10.0, 10.0)
    delta2: tuple = (10.0, 10.0, 10.0)
    smc_kappa1: tuple = (1.0, 1.0, 1.0)
    smc_kappa2: tuple = (1.0, 1.0, 1.0)
    smc_eps1: float = 0.1
    smc_eps2: float = 0.1
    nominal_mass: float = 1.5
    m_prior: float = 1.5
    m_hat0: float | None = None
    filter_wn: float = 40.0
    filter_zeta: float = 1.0
    thrust_max: float = math.inf
    tilt_max: float = math.pi / 2
    ubar_form: str = "printed"
    extraction_yaw: str = "actual"
    open_loop_thrust: tuple = (0.0, 0.0, 0.0)
    open_loop_torque: tuple = (0.0, 0.0, 0.0)
    swing_feedback: bool = False

    def __post_init__(self):
        for name, allowed in (("law", LAWS), ("observer", OBSERVERS), ("mass_law", MASS_LAWS),
                              ("ubar_form", UBAR_FORMS), ("extraction_yaw", EXTRACTION_YAW)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r} is not valid; valid values: "
                                 f"{sorted(allowed)}")
        if self.mass_law == "composite" and self.observer == "ado":
            raise ValueError("mass_law='composite' needs observer 'ndo' or 'none' (the adaptive "
                             "observer's slow estimate makes the composite loop unstable); "
                             f"got observer={self.observer!r}")
        if not isinstance(self.gains, Gains):
            if isinstance(self.gains, dict):
                object.__setattr__(self, "gains", Gains.from_dict(self.gains))
            else:
                raise ValueError(f"gains={self.gains!r} must be a Gains or a dict of gains")
        s = object.__setattr__
        for name in ("delta1", "delta2", "smc_kappa1", "smc_kappa2"):
            s(self, name, _vector(name, getattr(self, name), 3, allow_zero=True))
        s(self, "smc_eps1", check_positive("smc_eps1", self.smc_eps1))
        s(self, "smc_eps2", check_positive("smc_eps2", self.smc_eps2))
        s(self, "nominal_mass", check_positive("nominal_mass", self.nominal_mass,
                                               allow_zero=True))
        s(self, "m_prior", check_positive("m_prior", self.m_prior, allow_zero=True))
        if self.m_hat0 is not None:
            s(self, "m_hat0", check_positive("m_hat0", self.m_hat0, allow_zero=True))
        s(self, "filter_wn", check_positive("filter_wn", self.filter_wn))
        s(self, "filter_zeta", check_positive("filter_zeta", self.filter_zeta))
        tm = float(self.thrust_max)
        if not (tm > 0):
            raise ValueError(f"thrust_max={self.thrust_max!r} is out of range; valid range: "
                             "(0, inf]")
        s(self, "thrust_max", tm)
        tl = float(self.tilt_max)
        if not (0 < tl <= math.pi / 2):
            raise ValueError(f"tilt_max={self.tilt_max!r} is out of range; valid range: "
                             "(0, pi/2]")
        s(self, "tilt_max", tl)
        s(self, "open_loop_thrust", _vector("open_loop_thrust", self.open_loop_thrust, 3,
                                            positive=False))
        s(self, "open_loop_torque", _vector("open_loop_torque", self.open_loop_torque, 3,
                                            positive=False))

    def pack(self, plant: PlantParams) -> np.ndarray:
        """Parameter vector ``P`` (N_PARAMS,) read by :func:`control_law`."""
        g = self.gains
        P = np.zeros(N_PARAMS)
        P[0:3], P[3:6], P[6:9], P[9:12] = g.c1, g.k1, g.c2, g.k2
        P[12:15], P[15:18] = g.k3, g.k4
        P[18] = g.gamma1
        P[19] = g.gamma2 if self.mass_law in ("convergence", "composite", "prior") else 0.0
        P[20:23], P[23:26] = self.delta1, self.delta2
        P[26] = LAWS[self.law]
        P[27] = OBSERVERS[self.observer]
        P[28] = 1.0 if self.mass_law == "fixed" else 0.0
        P[29:32], P[32:35] = self.smc_kappa1, self.smc_kappa2
        P[35], P[36] = self.smc_eps1, self.smc_eps2
        P[37], P[38] = self.filter_wn, self.filter_zeta
        P[39], P[40] = self.thrust_max, self.tilt_max
        P[41], P[42], P[43] = plant.m_q, plant.l, plant.g
        P[44:47] = plant.inertia
        P[47] = UBAR_FORMS[self.ubar_form]
        P[48] = self.nominal_mass
        P[49] = EXTRACTION_YAW[self.extraction_yaw]
        P[50] = _MASS_REF.get(self.mass_law, 0)
        P[51] = self.m_prior
        P[52] = 1.0 if self.swing_feedback else 0.0  # swing-damping law (Eq. S1)
        P[53:55] = g.swing_angle
        P[55:57] = g.swing_rate
        if self.law == "open_loop":  # the open-loop inputs take the adaptive-observer slots
            P[20:23], P[23:26] = self.open_loop_thrust, self.open_loop_torque
        return P

    def initial_state(self, q0, qd0, plant: PlantParams, m_l0: float) -> np.ndarray:
        """Controller state at t = 0: estimates zero, ``m_hat0``, command filter at rest at 0."""
        xc = np.zeros(N_CTRL_STATES)
        xc[0] = (m_l0 if self.m_hat0 is None else self.m_hat0) if self.mass_law != "fixed" \
            else self.nominal_mass
        if self.observer == "ndo" or (self.observer == "none" and self.mass_law == "composite"):
            # d_hat(0) = z(0) + k v(0) = 0
            xc[1:4] = -np.asarray(self.gains.k3) * np.asarray(qd0[0:3])
            xc[4:7] = -np.asarray(self.gains.k4) * np.asarray(qd0[5:8])
        return xc


REGISTRY = {
    # Scenario 1
    "designed": dict(law="backstepping", observer="ndo", mass_law="convergence"),
    "ado": dict(law="backstepping", observer="ado", mass_law="convergence"),
    "none": dict(law="backstepping", observer="none", mass_law="convergence"),
    # Scenario 2
    "with_convergence": dict(law="backstepping", observer="ndo", mass_law="convergence"),
    "without_convergence": dict(law="backstepping", observer="ndo", mass_law="no_convergence"),
    # Scenario 3
    "adoa": dict(law="backstepping", observer="ado", mass_law="no_convergence"),
    "smc": dict(law="smc", observer="none", mass_law="fixed"),
    # beyond the paper: the paper's law plus swing feedback (analysis/swing.py)
    "swing_damping": dict(law="backstepping", observer="ndo", mass_law="convergence",
                          swing_feedback=True),
    # tests and benchmarks
    "open_loop": dict(law="open_loop", observer="none", mass_law="fixed"),
}


def make_controller(name: str, **overrides) -> ControllerConfig:
    """The controller registered as ``name``, with field overrides.

    Examples
    --------
    >>> make_controller("adoa").mass_law
    'no_convergence'
    """
    if name not in REGISTRY:
        raise ValueError(f"controller={name!r} is not known; valid names: {sorted(REGISTRY)}")
    return ControllerConfig(**{**REGISTRY[name], **overrides})


@kernel
def desired_attitude(ux, uy, uz, psi):
    """Exact inverse of ``U = T R(phi, theta, psi) e3`` with ZYX angles (ERRATA, Section 3).

    ``phi_d = arcsin((U_x s_psi - U_y c_psi) / T)``, ``theta_d = atan2(U_x c_psi + U_y s_psi,
    U_z)``. The paper's printed form lacks the division by T and has the signs of another frame.
    Returns ``(0, 0)`` for T = 0 (python-control's interconnect calls with zero inputs).
    """
    T = np.sqrt(ux * ux + uy * uy + uz * uz)
    if T < 1e-12:
        return 0.0, 0.0
    sp = np.sin(psi)
    cp = np.cos(psi)
    arg = (ux * sp - uy * cp) / T
    if arg > 1.0:
        arg = 1.0
    elif arg < -1.0:
        arg = -1.0
    return np.arcsin(arg), np.arctan2(ux * cp + uy * sp, uz)


@kernel
def _sat(x):
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


@kernel
def control_law(s, ref, P, ds, aux):
    """One evaluation of the controller on the closed-loop state ``s = [q, qd, xc]`` (27,):
    writes the controller-state rates into ``ds[16:27]`` and ``aux`` (N_AUX,).

    Position law Eq. (10), (18): ``U = (m_Q + m_hat) W + m_hat l a`` with
    ``W = xi_d_ddot + (c1 + k1) e2 + e1 - c1^2 e1 + g e3 - d_hat`` (c1 diagonal, so c1^T c1 =
    c1^2); attitude law Eq. (11), (18): ``tau = I (eta_d_ddot + (c2 + k2) e2 + e1 - c2^2 e1 -
    d_hat) + eta_dot x I eta_dot``; mass law Eq. (13); observers Eq. (15)-(16) or the adaptive
    observer of Scenario 1. SMC replaces the ``e1`` cross term by ``kappa sat(e2/eps)``.
    """
    law = int(P[26])
    mq = P[41]
    l = P[42]
    g = P[43]
    ix = P[44]
    iy = P[45]
    iz = P[46]
    if law == 2:  # open loop: constant inputs stored in P[20:26] by pack()
        for i in range(N_CTRL_STATES):
            ds[16 + i] = 0.0
        for i in range(N_AUX):
            aux[i] = 0.0
        for i in range(3):
            aux[i] = P[20 + i]
            aux[3 + i] = P[23 + i]
        return
    obs = int(P[27])
    fixed_mass = P[28] > 0.5
    m_hat = P[48] if fixed_mass else s[16]
    smc = law == 1
    cross = 0.0 if smc else 1.0

    sa = np.sin(s[3])
    ca = np.cos(s[3])
    sb = np.sin(s[4])
    cb = np.cos(s[4])
    ad = s[11]
    bd = s[12]

    # --- acceleration feedforward, with the swing feedback of the swing-damping law (Eq. S1)
    r6 = ref[6]
    r7 = ref[7]
    if P[52] > 0.5:
        # swing measured from the quasi-static swing of the reference acceleration (the cable
        # along -(xi_d_ddot + g e3)): the swing a manoeuvre needs is not fought, only the rest
        nx = ref[6]
        ny = ref[7]
        nz = ref[8] + P[43]
        nrm = np.sqrt(nx * nx + ny * ny + nz * nz)
        beta_r = np.arcsin(-nx / nrm)
        alpha_r = np.arctan2(-ny, nz)
        r6 -= P[53] * (s[4] - beta_r) + P[55] * bd
        r7 -= P[54] * (s[3] - alpha_r) + P[56] * ad

    # --- position errors (Eq. 10), disturbance estimate, commanded acceleration
    e1x = ref[0] - s[0]
    e1y = ref[1] - s[1]
    e1z = ref[2] - s[2]
    e2x = ref[3] - s[8] + P[0] * e1x
    e2y = ref[4] - s[9] + P[1] * e1y
    e2z = ref[5] - s[10] + P[2] * e1z
    if obs == 1:
        dx = ndo_estimate(s[17], P[12], s[8])
        dy = ndo_estimate(s[18], P[13], s[9])
        dz = ndo_estimate(s[19], P[14], s[10])
    elif obs == 2:
        dx = s[17]
        dy = s[18]
        dz = s[19]
    else:
        dx = 0.0
        dy = 0.0
        dz = 0.0
    ax = r6 + (P[0] + P[3]) * e2x + (cross - P[0] * P[0]) * e1x
    ay = r7 + (P[1] + P[4]) * e2y + (cross - P[1] * P[1]) * e1y
    az = ref[8] + (P[2] + P[5]) * e2z + (cross - P[2] * P[2]) * e1z
    if smc:
        ax += P[29] * _sat(e2x / P[35])
        ay += P[30] * _sat(e2y / P[35])
        az += P[31] * _sat(e2z / P[35])
    # (ax, ay, az) is the commanded acceleration xi_ddot_c: with U below, the model gives
    # xi_ddot = xi_ddot_c whatever a is, so sigma_ddot (hence a) is predicted from it.
    add, bdd = swing_accel(sa, ca, sb, cb, ad, bd, ax, ay, az, 0.0, 0.0, 1.0, l, g)
    a1, a2, a3 = payload_accel(sa, ca, sb, cb, ad, bd, add, bdd)
    wx = ax - dx
    wy = ay - dy
    wz = az + g - dz
    ux = (mq + m_hat) * wx + m_hat * l * a1
    uy = (mq + m_hat) * wy + m_hat * l * a2
    uz = (mq + m_hat) * wz + m_hat * l * a3

    # --- optional actuator limits (off by default)
    sat_t = 0.0
    sat_tilt = 0.0
    tmag = np.sqrt(ux * ux + uy * uy + uz * uz)
    if tmag > P[39]:
        fac = P[39] / tmag
        ux *= fac
        uy *= fac
        uz *= fac
        sat_t = 1.0
    if P[40] < 0.5 * np.pi:
        uh = np.sqrt(ux * ux + uy * uy)
        uh_max = max(uz, 0.0) * np.tan(P[40])
        if uh > uh_max:
            fac = uh_max / uh
            ux *= fac
            uy *= fac
            sat_tilt = 1.0

    # --- mass law (Eq. 13)
    if P[47] > 0.5:  # U_bar as the bracket of Eq. (18)
        bx, by, bz = wx, wy, wz
    else:  # as printed: xi_d_ddot + k1 e2 + c1 (e2 + c1 e1) + g e3
        bx = r6 + P[3] * e2x + P[0] * (e2x + P[0] * e1x)
        by = r7 + P[4] * e2y + P[1] * (e2y + P[1] * e1y)
        bz = ref[8] + P[5] * e2z + P[2] * (e2z + P[2] * e1z) + g
    vx = bx + l * a1
    vy = by + l * a2
    vz = bz + l * a3
    mass_ref = int(P[50])
    if fixed_mass:
        ds[16] = 0.0
    elif mass_ref == 0:
        ds[16] = mass_law_rate(m_hat, e2x * vx + e2y * vy + e2z * vz, vx * vx + vy * vy + vz * vz,
                               P[18], P[19])
    else:  # the toolkit's variants: leakage towards m_ref (see ControllerConfig.mass_law)
        if mass_ref == 1:  # composite: m_ref = m_hat + m_tilde_hat from the Eq. (15) observer
            if obs == 0:  # an observer for the mass law alone (not in U)
                nx = ndo_estimate(s[17], P[12], s[8])
                ny = ndo_estimate(s[18], P[13], s[9])
                nz = ndo_estimate(s[19], P[14], s[10])
            else:
                nx, ny, nz = dx, dy, dz
            w1 = wx + l * a1
            w2 = wy + l * a2
            w3 = wz + l * a3
            m_ref = m_hat + mass_error_estimate(mq + m_hat, nx * w1 + ny * w2 + nz * w3,
                                                w1 * w1 + w2 * w2 + w3 * w3)
        else:  # prior
            m_ref = P[51]
        ds[16] = mass_law_rate(m_hat - m_ref, e2x * vx + e2y * vy + e2z * vz,
                               vx * vx + vy * vy + vz * vz, P[18], P[19])

    # --- position observer (Eq. 15 or adaptive)
    inv_m = 1.0 / (mq + m_hat)
    if obs == 1:
        ds[17] = ndo_rate(s[17], P[12], s[8], (ux - m_hat * l * a1) * inv_m)
        ds[18] = ndo_rate(s[18], P[13], s[9], (uy - m_hat * l * a2) * inv_m)
        ds[19] = ndo_rate(s[19], P[14], s[10], (uz - m_hat * l * a3) * inv_m - g)
    elif obs == 2:
        ds[17] = ado_rate(P[20], e2x)
        ds[18] = ado_rate(P[21], e2y)
        ds[19] = ado_rate(P[22], e2z)
    elif mass_ref == 1 and not fixed_mass:  # composite mass law's own Eq. (15) observer
        ds[17] = ndo_rate(s[17], P[12], s[8], (ux - m_hat * l * a1) * inv_m)
        ds[18] = ndo_rate(s[18], P[13], s[9], (uy - m_hat * l * a2) * inv_m)
        ds[19] = ndo_rate(s[19], P[14], s[10], (uz - m_hat * l * a3) * inv_m - g)
    else:
        ds[17] = 0.0
        ds[18] = 0.0
        ds[19] = 0.0

    # --- desired attitude and command filter
    psi_d = ref[9]
    # the tilt is extracted with the yaw the vehicle has, so that T R(phi_d, theta_d, psi) e3 = U
    # holds for the vehicle as it is; with psi_d it fails by the yaw error (P[49] = 1 selects it)
    phi_c, theta_c = desired_attitude(ux, uy, uz, psi_d if P[49] > 0.5 else s[7])
    wn = P[37]
    zeta = P[38]
    phi_f = s[23]
    phi_fd = s[24]
    th_f = s[25]
    th_fd = s[26]
    phi_fdd = wn * wn * (phi_c - phi_f) - 2.0 * zeta * wn * phi_fd
    th_fdd = wn * wn * (theta_c - th_f) - 2.0 * zeta * wn * th_fd
    ds[23] = phi_fd
    ds[24] = phi_fdd
    ds[25] = th_fd
    ds[26] = th_fdd

    # --- attitude errors (Eq. 11) and law
    pd = s[13]
    td = s[14]
    sd = s[15]
    e_psi = psi_d - s[7]
    if e_psi > np.pi or e_psi < -np.pi:  # wrap to [-pi, pi)
        e_psi = (e_psi + np.pi) % (2.0 * np.pi) - np.pi
    f1 = phi_f - s[5]
    f2 = th_f - s[6]
    g1 = phi_fd - pd + P[6] * f1
    g2 = th_fd - td + P[7] * f2
    g3 = ref[10] - sd + P[8] * e_psi
    if obs == 1:
        hx = ndo_estimate(s[20], P[15], pd)
        hy = ndo_estimate(s[21], P[16], td)
        hz = ndo_estimate(s[22], P[17], sd)
    elif obs == 2:
        hx = s[20]
        hy = s[21]
        hz = s[22]
    else:
        hx = 0.0
        hy = 0.0
        hz = 0.0
    # eta_dot x (I eta_dot)
    cx = td * (iz * sd) - sd * (iy * td)
    cy = sd * (ix * pd) - pd * (iz * sd)
    cz = pd * (iy * td) - td * (ix * pd)
    rx = phi_fdd + (P[6] + P[9]) * g1 + (cross - P[6] * P[6]) * f1 - hx
    ry = th_fdd + (P[7] + P[10]) * g2 + (cross - P[7] * P[7]) * f2 - hy
    rz = ref[11] + (P[8] + P[11]) * g3 + (cross - P[8] * P[8]) * e_psi - hz
    if smc:
        rx += P[32] * _sat(g1 / P[36])
        ry += P[33] * _sat(g2 / P[36])
        rz += P[34] * _sat(g3 / P[36])
    tx = ix * rx + cx
    ty = iy * ry + cy
    tz = iz * rz + cz

    # --- attitude observer (Eq. 16 or adaptive)
    if obs == 1:
        ds[20] = ndo_rate(s[20], P[15], pd, (tx - cx) / ix)
        ds[21] = ndo_rate(s[21], P[16], td, (ty - cy) / iy)
        ds[22] = ndo_rate(s[22], P[17], sd, (tz - cz) / iz)
    elif obs == 2:
        ds[20] = ado_rate(P[23], g1)
        ds[21] = ado_rate(P[24], g2)
        ds[22] = ado_rate(P[25], g3)
    else:
        ds[20] = 0.0
        ds[21] = 0.0
        ds[22] = 0.0

    aux[0] = ux
    aux[1] = uy
    aux[2] = uz
    aux[3] = tx
    aux[4] = ty
    aux[5] = tz
    aux[6] = m_hat
    aux[7] = dx
    aux[8] = dy
    aux[9] = dz
    aux[10] = hx
    aux[11] = hy
    aux[12] = hz
    aux[13] = phi_c
    aux[14] = theta_c
    aux[15] = phi_f
    aux[16] = th_f
    aux[17] = psi_d
    aux[18] = sat_t
    aux[19] = sat_tilt
    aux[20] = vx
    aux[21] = vy
    aux[22] = vz
    aux[23] = e1x
    aux[24] = e1y
    aux[25] = e1z
    aux[26] = e2x
    aux[27] = e2y
    aux[28] = e2z
    aux[29] = f1
    aux[30] = f2
    aux[31] = e_psi
    aux[32] = g1
    aux[33] = g2
    aux[34] = g3
