"""The paper's adaptive backstepping law, Eq. (10)-(18), with its observer and mass-law options.

Choices where the paper is silent (each a field, each listed in the report):

* algebraic loop ``a <- sigma_ddot <- U``: sigma_ddot is predicted by the swing equation of
  Eq. (6) driven by the commanded acceleration ``xi_ddot_c`` (which the law makes the model's
  acceleration exactly, whatever ``a`` is), so ``a`` needs no U: the loop is broken without delay;
* eta_d_dot, eta_d_ddot: a second-order command filter on the extracted phi_d, theta_d
  (natural frequency ``filter_wn``, damping ``filter_zeta``), started at zero attitude;
* desired attitude: the exact inverse of ``U = T R e3`` (ERRATA), with the vehicle's yaw.

The observer (:data:`quadload.observers.OBSERVERS`) and the mass law
(:data:`quadload.observers.MASS_LAWS`) are small kernels of :mod:`quadload.observers` that the
law composes; the SMC baseline (:mod:`.smc`) is the same law with a reaching term instead of the
``e1`` cross term, sharing :func:`paper_law`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from .._layout import Layout
from ..dynamics import N_PLANT_STATES, STATE_LAYOUT, payload_accel, swing_accel
from ..observers import (
    MASS_LAWS,
    OBSERVERS,
    mass_estimate,
    mass_observer,
    mass_rate,
    mass_reference,
    observer_estimate,
    observer_rate,
)
from ..params import RANGES, Gains, PlantParams, _Validated, _vector, check_range
from ..trajectory import REF_LAYOUT
from .common import desired_attitude, sat
from .interface import MODEL_FIELDS, Controller, model_values, output_layout
from .modes import paper_modes

__all__ = ["Backstepping", "backstepping_law", "paper_law", "PAPER_STATES", "PAPER_DIAGNOSTICS",
           "PAPER_LAYOUT", "SMC_LAYOUT", "UBAR_FORMS", "EXTRACTION_YAW", "BUILTIN_KINDS"]

UBAR_FORMS = {"printed": 0, "proof": 1}
EXTRACTION_YAW = {"actual": 0, "desired": 1}
#: Codes of the built-in laws in the packed header (the built-in dispatcher reads them).
BUILTIN_KINDS = {"backstepping": 0, "smc": 1, "open_loop": 2, "swing_damping": 3}

#: The law's states: payload-mass estimate, observer states (the NDO's internal z of Eq. 15/16,
#: or the adaptive observer's estimate itself), command filter of phi_d and theta_d.
PAPER_STATES = ("m_hat", "obs_x", "obs_y", "obs_z", "obs_phi", "obs_theta", "obs_psi",
                "phi_f", "phi_f_dot", "theta_f", "theta_f_dot")
_XL = Layout([(n, 1) for n in PAPER_STATES], start=N_PLANT_STATES)
_X = _XL.at
#: Diagnostics after thrust and torque, in order.
PAPER_DIAGNOSTICS = {
    "m_hat": 1,
    "d_hat_xi": 3,
    "d_hat_eta": 3,
    "attitude_cmd": 2,  # phi_d, theta_d extracted from U
    "attitude_ref": 3,  # filtered phi_d, theta_d and psi_d: eta_d of Eq. (11)
    "saturated": 2,  # thrust, tilt (1 when the limit binds)
    "ubar_la": 3,  # U_bar + l a of Eq. (13)
    "e_xi1": 3,
    "e_xi2": 3,
    "e_eta1": 3,
    "e_eta2": 3,
}
_A = output_layout(PAPER_DIAGNOSTICS).at
PAPER_LAYOUT = Layout((("kind", 1), ("c1", 3), ("k1", 3), ("c2", 3), ("k2", 3), ("k3", 3),
                       ("k4", 3), ("gamma1", 1), ("gamma2", 1), ("delta1", 3), ("delta2", 3),
                       ("observer", 1), ("mass_law", 1), ("nominal_mass", 1), ("m_prior", 1),
                       ("filter_wn", 1), ("filter_zeta", 1), ("thrust_max", 1), ("tilt_max", 1),
                       ("ubar_form", 1),
                       ("extraction_yaw", 1)) + MODEL_FIELDS)
SMC_LAYOUT = PAPER_LAYOUT.extend((("kappa1", 3), ("kappa2", 3), ("eps1", 1), ("eps2", 1)))
_P = SMC_LAYOUT.at
_VARIANTS = min(MASS_LAWS["composite"], MASS_LAWS["prior"])
assert _VARIANTS > max(MASS_LAWS["convergence"], MASS_LAWS["no_convergence"], MASS_LAWS["fixed"])
_S = STATE_LAYOUT.at
_R = REF_LAYOUT.at


@dataclass(frozen=True)
class _PaperParams(_Validated):
    """Fields shared by the backstepping law and the SMC baseline (see :class:`Backstepping`)."""

    observer: str = "ndo"
    mass_law: str = "convergence"
    gains: Gains = Gains()
    delta1: tuple = (10.0, 10.0, 10.0)
    delta2: tuple = (10.0, 10.0, 10.0)
    nominal_mass: float = 1.5
    m_prior: float = 1.5
    m_hat0: float | None = None
    filter_wn: float = 40.0
    filter_zeta: float = 1.0
    thrust_max: float = math.inf
    tilt_max: float = math.pi / 2
    ubar_form: str = "printed"
    extraction_yaw: str = "actual"

    states = PAPER_STATES
    diagnostics = PAPER_DIAGNOSTICS

    def __post_init__(self):
        for name, allowed in (("observer", OBSERVERS), ("mass_law", MASS_LAWS),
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
        for name in ("delta1", "delta2"):
            s(self, name, _vector(name, getattr(self, name), 3, allow_zero=True))
        hi_m = RANGES["m_l"][1]  # the physical ranges (quadload.params.RANGES)
        s(self, "nominal_mass", check_range("nominal_mass", self.nominal_mass, 0.0, hi_m, "kg"))
        s(self, "m_prior", check_range("m_prior", self.m_prior, 0.0, hi_m, "kg"))
        if self.m_hat0 is not None:
            s(self, "m_hat0", check_range("m_hat0", self.m_hat0, 0.0, hi_m, "kg"))
        s(self, "filter_wn", check_range("filter_wn", self.filter_wn, 0.0, 1e6, "rad/s",
                                         lo_open=True))
        s(self, "filter_zeta", check_range("filter_zeta", self.filter_zeta, 0.0, 1e3,
                                           lo_open=True))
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

    @property
    def label(self) -> str:
        """``observer/mass_law``, the label of the run in results."""
        return f"{self.observer}/{self.mass_law}"

    def _paper_values(self, plant: PlantParams) -> dict:
        g = self.gains
        return dict(c1=g.c1, k1=g.k1, c2=g.c2, k2=g.k2, k3=g.k3, k4=g.k4, gamma1=g.gamma1,
                    gamma2=g.gamma2, delta1=self.delta1, delta2=self.delta2,
                    observer=OBSERVERS[self.observer], mass_law=MASS_LAWS[self.mass_law],
                    nominal_mass=self.nominal_mass, m_prior=self.m_prior,
                    filter_wn=self.filter_wn,
                    filter_zeta=self.filter_zeta, thrust_max=self.thrust_max,
                    tilt_max=self.tilt_max, ubar_form=UBAR_FORMS[self.ubar_form],
                    extraction_yaw=EXTRACTION_YAW[self.extraction_yaw], **model_values(plant))

    def switching_gain(self, loop: str) -> tuple:
        """What a reaching term adds to loop ``loop``'s gain k per axis (none here; the SMC
        baseline's kappa/eps)."""
        return (0.0, 0.0, 0.0)

    def modes(self, plant: PlantParams, reference=None) -> list:
        """The loop's modes (:func:`~quadload.controllers.modes.paper_modes`)."""
        return paper_modes(self, plant, reference)

    def initial_state(self, q0, qd0, plant: PlantParams, m_l0: float) -> np.ndarray:
        """States at t = 0: estimates zero, ``m_hat0``, command filter at rest at 0."""
        xc = np.zeros(len(PAPER_STATES))
        o = N_PLANT_STATES
        xc[_X.m_hat - o] = ((m_l0 if self.m_hat0 is None else self.m_hat0)
                            if self.mass_law != "fixed" else self.nominal_mass)
        if self.observer == "ndo" or (self.observer == "none" and self.mass_law == "composite"):
            # d_hat(0) = z(0) + k v(0) = 0
            v = np.asarray(qd0, float)
            for i, ax in enumerate(("x", "y", "z")):
                xc[_X[1 + i] - o] = -self.gains.k3[i] * v[STATE_LAYOUT[ax].start]
            for i, ax in enumerate(("phi", "theta", "psi")):
                xc[_X[4 + i] - o] = -self.gains.k4[i] * v[STATE_LAYOUT[ax].start]
        return xc


@dataclass(frozen=True)
class Backstepping(_PaperParams, Controller):
    """The paper's controller, Eq. (10)-(18), with every parameter the paper leaves open.

    Parameters
    ----------
    observer : {"ndo", "ado", "none"}
        Eq. (15)-(16); Scenario 1's adaptive observer ``d_hat_dot = -delta e_2``; none.
    mass_law : {"convergence", "no_convergence", "fixed", "composite", "prior"}
        Eq. (13) with gamma2 (the literal law, default); with gamma2 = 0; a fixed nominal mass;
        or one of the toolkit's variants, which are NOT the paper's law: Eq. (13)'s convergence
        term ``-gamma2 m_hat |v|^2`` (``v = U_bar + l a``) is a leakage towards 0, which with an
        observer that carries the payload weight drives m_hat to 0. The variants leak towards a
        reference instead, ``m_hat_dot = gamma1 e_xi2 . v - gamma2 (m_hat - m_ref) |v|^2``:
        ``"composite"``, ``m_ref = m_hat + m_tilde_hat`` read off the Eq. (15) observer
        (:func:`quadload.observers.mass_error_estimate`; with ``observer="none"`` an Eq. (15)
        observer runs for the mass law alone, its estimate not fed to U; ``"ado"`` is refused);
        ``"prior"``, ``m_ref = m_prior`` (sigma-modification).
    gains : Gains
        Table 3: c1, k1, c2, k2, k3, k4, gamma1, gamma2.
    delta1, delta2 : tuple of 3 float
        Adaptive observer gains (Scenario 1; paper silent). Default 10 per axis.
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

    Example
    -------
    >>> Backstepping(observer="ado").pack(PlantParams())[PAPER_LAYOUT["observer"]].tolist()
    [2.0]
    """

    law = "backstepping"

    def pack(self, plant: PlantParams) -> np.ndarray:
        """Packed parameters (``PAPER_LAYOUT``) read by :func:`backstepping_law`."""
        return PAPER_LAYOUT.pack(kind=BUILTIN_KINDS["backstepping"], **self._paper_values(plant))


@kernel(inline=True)
def _position_stage(s, ref, P, aux, smc, swing, cx, cy):
    """The paper's law, position stage (Eq. 10, 18): errors, disturbance estimate, the thrust
    U with its optional limits; writes thrust, ``m_hat``, ``d_hat_xi``, ``saturated``,
    ``e_xi1``, ``e_xi2`` into ``aux`` and returns ``W`` (3), the payload term ``a`` (3) and
    the x, y reference accelerations (with the swing correction)."""
    mq = P[_P.m_q]
    l = P[_P.l]
    g = P[_P.g]
    obs = int(P[_P.observer])
    mlaw = int(P[_P.mass_law])
    m_hat = mass_estimate(mlaw, s[_X.m_hat], P[_P.nominal_mass])
    cross = 0.0 if smc else 1.0
    c1x = P[_P.c1]
    c1y = P[_P.c1 + 1]
    c1z = P[_P.c1 + 2]
    k1x = P[_P.k1]
    k1y = P[_P.k1 + 1]
    k1z = P[_P.k1 + 2]

    sa = np.sin(s[_S.alpha])
    ca = np.cos(s[_S.alpha])
    sb = np.sin(s[_S.beta])
    cb = np.cos(s[_S.beta])
    ad = s[_S.alpha_dot]
    bd = s[_S.beta_dot]
    vx0 = s[_S.x_dot]
    vy0 = s[_S.y_dot]
    vz0 = s[_S.z_dot]

    # --- position errors (Eq. 10), disturbance estimate, commanded acceleration
    e1x = ref[_R.xi_d] - s[_S.x]
    e1y = ref[_R.xi_d + 1] - s[_S.y]
    e1z = ref[_R.xi_d + 2] - s[_S.z]
    e2x = ref[_R.xi_d_dot] - vx0 + c1x * e1x
    e2y = ref[_R.xi_d_dot + 1] - vy0 + c1y * e1y
    e2z = ref[_R.xi_d_dot + 2] - vz0 + c1z * e1z
    zx = s[_X.obs_x]
    zy = s[_X.obs_y]
    zz = s[_X.obs_z]
    k3x = P[_P.k3]
    k3y = P[_P.k3 + 1]
    k3z = P[_P.k3 + 2]
    dx, dy, dz = observer_estimate(obs, zx, zy, zz, k3x, k3y, k3z, vx0, vy0, vz0)
    xdd_dx = ref[_R.xi_d_ddot] + cx if swing else ref[_R.xi_d_ddot]
    xdd_dy = ref[_R.xi_d_ddot + 1] + cy if swing else ref[_R.xi_d_ddot + 1]
    ax = xdd_dx + (c1x + k1x) * e2x + (cross - c1x * c1x) * e1x
    ay = xdd_dy + (c1y + k1y) * e2y + (cross - c1y * c1y) * e1y
    az = ref[_R.xi_d_ddot + 2] + (c1z + k1z) * e2z + (cross - c1z * c1z) * e1z
    if smc:
        ax += P[_P.kappa1] * sat(e2x / P[_P.eps1])
        ay += P[_P.kappa1 + 1] * sat(e2y / P[_P.eps1])
        az += P[_P.kappa1 + 2] * sat(e2z / P[_P.eps1])
    # (ax, ay, az) is the commanded acceleration xi_ddot_c: with U below, the model gives
    # xi_ddot = xi_ddot_c whatever a is, so sigma_ddot (hence a) is predicted from it.
    add, bdd = swing_accel((sa, ca, sb, cb), (ad, bd), (ax, ay, az), (0.0, 0.0), 1.0, l, g)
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
    tmax = P[_P.thrust_max]
    if tmag > tmax:
        fac = tmax / tmag
        ux *= fac
        uy *= fac
        uz *= fac
        sat_t = 1.0
    tilt_max = P[_P.tilt_max]
    if tilt_max < 0.5 * np.pi:
        uh = np.sqrt(ux * ux + uy * uy)
        uh_max = max(uz, 0.0) * np.tan(tilt_max)
        if uh > uh_max:
            fac = uh_max / uh
            ux *= fac
            uy *= fac
            sat_tilt = 1.0

    aux[_A.thrust] = ux
    aux[_A.thrust + 1] = uy
    aux[_A.thrust + 2] = uz
    aux[_A.m_hat] = m_hat
    aux[_A.d_hat_xi] = dx
    aux[_A.d_hat_xi + 1] = dy
    aux[_A.d_hat_xi + 2] = dz
    aux[_A.saturated] = sat_t
    aux[_A.saturated + 1] = sat_tilt
    aux[_A.e_xi1] = e1x
    aux[_A.e_xi1 + 1] = e1y
    aux[_A.e_xi1 + 2] = e1z
    aux[_A.e_xi2] = e2x
    aux[_A.e_xi2 + 1] = e2y
    aux[_A.e_xi2 + 2] = e2z
    return wx, wy, wz, a1, a2, a3, xdd_dx, xdd_dy


@kernel(inline=True)
def _mass_stage(s, ref, P, ds, aux, w, a, xdd_dx, xdd_dy):
    """The paper's law, mass stage: the mass law (Eq. 13) and the position observer (Eq. 15 or
    adaptive) rates into ``ds``, ``ubar_la`` into ``aux``; ``w`` = W and ``a`` the payload term
    of :func:`_position_stage`, which wrote the thrust and the errors read here."""
    wx, wy, wz = w
    a1, a2, a3 = a
    mq = P[_P.m_q]
    l = P[_P.l]
    g = P[_P.g]
    obs = int(P[_P.observer])
    mlaw = int(P[_P.mass_law])
    obs_m = mass_observer(obs, mlaw)  # kind of the position observer's states
    m_hat = aux[_A.m_hat]
    c1x = P[_P.c1]
    c1y = P[_P.c1 + 1]
    c1z = P[_P.c1 + 2]
    k1x = P[_P.k1]
    k1y = P[_P.k1 + 1]
    k1z = P[_P.k1 + 2]
    vx0 = s[_S.x_dot]
    vy0 = s[_S.y_dot]
    vz0 = s[_S.z_dot]
    e1x = aux[_A.e_xi1]
    e1y = aux[_A.e_xi1 + 1]
    e1z = aux[_A.e_xi1 + 2]
    e2x = aux[_A.e_xi2]
    e2y = aux[_A.e_xi2 + 1]
    e2z = aux[_A.e_xi2 + 2]
    ux = aux[_A.thrust]
    uy = aux[_A.thrust + 1]
    uz = aux[_A.thrust + 2]
    zx = s[_X.obs_x]
    zy = s[_X.obs_y]
    zz = s[_X.obs_z]
    k3x = P[_P.k3]
    k3y = P[_P.k3 + 1]
    k3z = P[_P.k3 + 2]

    # --- mass law (Eq. 13)
    if P[_P.ubar_form] > 0.5:  # U_bar as the bracket of Eq. (18)
        bx, by, bz = wx, wy, wz
    else:  # as printed: xi_d_ddot + k1 e2 + c1 (e2 + c1 e1) + g e3
        bx = xdd_dx + k1x * e2x + c1x * (e2x + c1x * e1x)
        by = xdd_dy + k1y * e2y + c1y * (e2y + c1y * e1y)
        bz = ref[_R.xi_d_ddot + 2] + k1z * e2z + c1z * (e2z + c1z * e1z) + g
    vx = bx + l * a1
    vy = by + l * a2
    vz = bz + l * a3
    m_ref = 0.0
    if mlaw >= _VARIANTS:  # the toolkit's variants: the leakage target (see Backstepping)
        w1 = wx + l * a1
        w2 = wy + l * a2
        w3 = wz + l * a3
        nx, ny, nz = observer_estimate(obs_m, zx, zy, zz, k3x, k3y, k3z, vx0, vy0, vz0)
        m_ref = mass_reference(mlaw, m_hat, mq + m_hat, nx * w1 + ny * w2 + nz * w3,
                               w1 * w1 + w2 * w2 + w3 * w3, P[_P.m_prior])
    ds[_X.m_hat] = mass_rate(mlaw, m_hat, e2x * vx + e2y * vy + e2z * vz,
                             vx * vx + vy * vy + vz * vz, P[_P.gamma1], P[_P.gamma2], m_ref)

    # --- position observer (Eq. 15 or adaptive)
    inv_m = 1.0 / (mq + m_hat)
    ds[_X.obs_x], ds[_X.obs_y], ds[_X.obs_z] = observer_rate(
        obs_m, (zx, zy, zz), (k3x, k3y, k3z), (vx0, vy0, vz0),
        ((ux - m_hat * l * a1) * inv_m, (uy - m_hat * l * a2) * inv_m,
         (uz - m_hat * l * a3) * inv_m - g),
        (P[_P.delta1], P[_P.delta1 + 1], P[_P.delta1 + 2]), (e2x, e2y, e2z))

    aux[_A.ubar_la] = vx
    aux[_A.ubar_la + 1] = vy
    aux[_A.ubar_la + 2] = vz


@kernel(inline=True)
def _attitude_stage(s, ref, P, ds, aux, smc):
    """The paper's law, attitude stage: desired attitude from the thrust in ``aux``, the command
    filter, the attitude law (Eq. 11, 18) and the attitude observer (Eq. 16 or adaptive); writes
    the filter's and the observer's rates into ``ds`` and the torque, ``d_hat_eta``, the
    attitude command and reference and the attitude errors into ``aux``."""
    ix = P[_P.inertia]
    iy = P[_P.inertia + 1]
    iz = P[_P.inertia + 2]
    obs = int(P[_P.observer])
    cross = 0.0 if smc else 1.0
    ux = aux[_A.thrust]
    uy = aux[_A.thrust + 1]
    uz = aux[_A.thrust + 2]

    # --- desired attitude and command filter
    psi = s[_S.psi]
    psi_d = ref[_R.psi_d]
    # the tilt is extracted with the yaw the vehicle has, so that T R(phi_d, theta_d, psi) e3 = U
    # holds for the vehicle as it is; with psi_d it fails by the yaw error
    phi_c, theta_c = desired_attitude(ux, uy, uz,
                                      psi_d if P[_P.extraction_yaw] > 0.5 else psi)
    wn = P[_P.filter_wn]
    zeta = P[_P.filter_zeta]
    phi_f = s[_X.phi_f]
    phi_fd = s[_X.phi_f_dot]
    th_f = s[_X.theta_f]
    th_fd = s[_X.theta_f_dot]
    phi_fdd = wn * wn * (phi_c - phi_f) - 2.0 * zeta * wn * phi_fd
    th_fdd = wn * wn * (theta_c - th_f) - 2.0 * zeta * wn * th_fd
    ds[_X.phi_f] = phi_fd
    ds[_X.phi_f_dot] = phi_fdd
    ds[_X.theta_f] = th_fd
    ds[_X.theta_f_dot] = th_fdd

    # --- attitude errors (Eq. 11) and law
    c2x = P[_P.c2]
    c2y = P[_P.c2 + 1]
    c2z = P[_P.c2 + 2]
    pd = s[_S.phi_dot]
    td = s[_S.theta_dot]
    sd = s[_S.psi_dot]
    e_psi = psi_d - psi
    if e_psi > np.pi or e_psi < -np.pi:  # wrap to [-pi, pi)
        e_psi = (e_psi + np.pi) % (2.0 * np.pi) - np.pi
    f1 = phi_f - s[_S.phi]
    f2 = th_f - s[_S.theta]
    g1 = phi_fd - pd + c2x * f1
    g2 = th_fd - td + c2y * f2
    g3 = ref[_R.psi_d_dot] - sd + c2z * e_psi
    zp = s[_X.obs_phi]
    zt = s[_X.obs_theta]
    zs = s[_X.obs_psi]
    k4x = P[_P.k4]
    k4y = P[_P.k4 + 1]
    k4z = P[_P.k4 + 2]
    hx, hy, hz = observer_estimate(obs, zp, zt, zs, k4x, k4y, k4z, pd, td, sd)
    # eta_dot x (I eta_dot)
    cx = td * (iz * sd) - sd * (iy * td)
    cy = sd * (ix * pd) - pd * (iz * sd)
    cz = pd * (iy * td) - td * (ix * pd)
    rx = phi_fdd + (c2x + P[_P.k2]) * g1 + (cross - c2x * c2x) * f1 - hx
    ry = th_fdd + (c2y + P[_P.k2 + 1]) * g2 + (cross - c2y * c2y) * f2 - hy
    rz = ref[_R.psi_d_ddot] + (c2z + P[_P.k2 + 2]) * g3 + (cross - c2z * c2z) * e_psi - hz
    if smc:
        rx += P[_P.kappa2] * sat(g1 / P[_P.eps2])
        ry += P[_P.kappa2 + 1] * sat(g2 / P[_P.eps2])
        rz += P[_P.kappa2 + 2] * sat(g3 / P[_P.eps2])
    tx = ix * rx + cx
    ty = iy * ry + cy
    tz = iz * rz + cz

    # --- attitude observer (Eq. 16 or adaptive)
    ds[_X.obs_phi], ds[_X.obs_theta], ds[_X.obs_psi] = observer_rate(
        obs, (zp, zt, zs), (k4x, k4y, k4z), (pd, td, sd),
        ((tx - cx) / ix, (ty - cy) / iy, (tz - cz) / iz),
        (P[_P.delta2], P[_P.delta2 + 1], P[_P.delta2 + 2]), (g1, g2, g3))

    aux[_A.torque] = tx
    aux[_A.torque + 1] = ty
    aux[_A.torque + 2] = tz
    aux[_A.d_hat_eta] = hx
    aux[_A.d_hat_eta + 1] = hy
    aux[_A.d_hat_eta + 2] = hz
    aux[_A.attitude_cmd] = phi_c
    aux[_A.attitude_cmd + 1] = theta_c
    aux[_A.attitude_ref] = phi_f
    aux[_A.attitude_ref + 1] = th_f
    aux[_A.attitude_ref + 2] = psi_d
    aux[_A.e_eta1] = f1
    aux[_A.e_eta1 + 1] = f2
    aux[_A.e_eta1 + 2] = e_psi
    aux[_A.e_eta2] = g1
    aux[_A.e_eta2 + 1] = g2
    aux[_A.e_eta2 + 2] = g3


@kernel
def paper_law(s, ref, P, ds, aux, smc, swing, cx, cy):
    """One evaluation of the paper's law on the closed-loop state ``s``: writes the state rates
    ``ds[N_PLANT_STATES:]`` and the outputs ``aux`` (thrust, torque, ``PAPER_DIAGNOSTICS``).

    Position law Eq. (10), (18): ``U = (m_Q + m_hat) W + m_hat l a`` with
    ``W = xi_d_ddot + (c1 + k1) e2 + e1 - c1^2 e1 + g e3 - d_hat`` (c1 diagonal, so c1^T c1 =
    c1^2); attitude law Eq. (11), (18): ``tau = I (eta_d_ddot + (c2 + k2) e2 + e1 - c2^2 e1 -
    d_hat) + eta_dot x I eta_dot``; mass law Eq. (13); observers Eq. (15)-(16) or the adaptive
    observer of Scenario 1. ``smc`` (the SMC baseline) replaces the ``e1`` cross term by
    ``kappa sat(e2/eps)``; the kappa/eps slots are read only then. ``swing`` (the swing-damping
    law, Eq. S1) adds ``cx, cy`` to xi_d_ddot's x and y (``ref`` itself is not written: the
    law's inputs stay read-only).

    Three named stages: :func:`_position_stage` (Eq. 10, 18: the thrust U and its limits),
    :func:`_mass_stage` (Eq. 13 and the position observer) and :func:`_attitude_stage` (the
    command filter, Eq. 11, 18: the torque, and the attitude observer); each reads what an
    earlier one wrote from ``aux``. The stages are inlined into this kernel at numba's level:
    as called kernels they made the scalar path measurably slower (``benchmarks/README.md``).

    A called kernel, not inlined at numba's level: the arrays arrive borrowed (null reference
    counts, :func:`quadload._jit.borrowed`), and inlining its IR into the dispatcher costs more
    cold-compile time than it saves in a run (``benchmarks/README.md``).

    Parameters
    ----------
    s : ndarray
        Closed-loop state: the plant's 16 entries (``STATE`` offsets), then the controller's own
        states.
    ref : ndarray
        Reference at the evaluation time (``REF`` offsets); read only.
    P : ndarray
        The controller's packed parameters, the plant model appended.
    ds : ndarray
        State rates, written at the controller's own states (``ds[N_PLANT_STATES:]``).
    aux : ndarray
        Outputs, written: thrust U [N] (3), torque tau [N m] (3), then ``PAPER_DIAGNOSTICS``.
    smc : bool
        The SMC baseline: ``kappa sat(e2/eps)`` in place of the ``e1`` cross term.
    swing : bool
        The swing-damping law (Eq. S1): add ``cx, cy`` to the reference acceleration.
    cx, cy : float
        Swing-damping corrections to xi_d_ddot's x and y [m/s^2]; read only when ``swing``.
    """
    wx, wy, wz, a1, a2, a3, xdd_dx, xdd_dy = _position_stage(s, ref, P, aux, smc, swing, cx, cy)
    _mass_stage(s, ref, P, ds, aux, (wx, wy, wz), (a1, a2, a3), xdd_dx, xdd_dy)
    _attitude_stage(s, ref, P, ds, aux, smc)


@kernel
def backstepping_law(t, s, ref, P, ds, aux):
    """The paper's law on the controller interface (:func:`paper_law` without the SMC term).

    Parameters
    ----------
    t : float
        Time [s].
    s : ndarray
        Closed-loop state: the plant's 16 entries (``STATE`` offsets), then the controller's own
        states.
    ref : ndarray
        Reference at ``t`` (``REF`` offsets).
    P : ndarray
        The controller's packed parameters, the plant model appended.
    ds : ndarray
        State rates, written at the controller's own states.
    aux : ndarray
        Outputs, written: thrust U [N] (3), torque tau [N m] (3), then the declared diagnostics.
    """
    paper_law(s, ref, P, ds, aux, False, False, 0.0, 0.0)


Backstepping.kernel = None  # set by quadload.controllers.builtin (the shared built-in kernel)
Backstepping.law_kernel = staticmethod(backstepping_law)
