"""Parameters of the plant, the wind and the controller, with the paper's defaults.

Every dataclass is frozen and validates itself on construction: a bad value raises
``ValueError`` naming the field, the value and the valid range, before any work starts.
All quantities are SI (kg, m, s, rad, N).

Defaults come from the paper's Tables 1-3; the choices the paper leaves open are listed in
``ASSUMPTIONS`` with the value used, and each is a field that can be changed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ._layout import Layout
from .schema import build, show

__all__ = ["PlantParams", "RotorParams", "PLANT_LEVELS", "WindParams", "Gains",
           "ASSUMPTIONS", "CABLE_MODELS", "check_positive", "check_range", "RANGES"]


def _show(value) -> str:
    return show(value)


def _finite(name: str, value) -> float:
    # strict: a bool or a string is not a number (float("0.3") and float(True) would pass)
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name}={_show(value)} is not a number; valid range: finite real")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={_show(value)} is not a number; valid range: finite real") \
            from None
    if not math.isfinite(v):
        raise ValueError(f"{name}={_show(value)} is not finite; valid range: finite real")
    return v


def check_positive(name: str, value, *, allow_zero: bool = False) -> float:
    """``float(value)``, or ``ValueError`` naming ``name`` if it is not (strictly) positive.

    Parameters
    ----------
    name : str
        The field, for the message.
    value : number
    allow_zero : bool
        Accept 0.

    Returns
    -------
    float
    """
    v = _finite(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise ValueError(f"{name}={_show(v)} is out of range; valid range: {rng}")
    return v


def check_range(name: str, value, lo: float, hi: float, unit: str = "", *,
                lo_open: bool = False) -> float:
    """``float(value)``, or ``ValueError`` naming ``name``, the value and the valid range
    ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``) in ``unit``.

    The ranges of the physical fields are wide on purpose (a tenth of a gram to tonnes): they
    only refuse values no quadrotor, payload or wind has, which would otherwise run into
    overflow or a stiff loop far from anything the model describes.

    Parameters
    ----------
    name : str
        The field, for the message.
    value : number
    lo, hi : float
        The valid range.
    unit : str
        Its unit, for the message.
    lo_open : bool
        ``lo`` itself excluded.

    Returns
    -------
    float

    Examples
    --------
    >>> try:
    ...     check_range("span", 1e9, 0.01, 100.0, "m")
    ... except ValueError as e:
    ...     print(e)
    span=1000000000.0 m is out of range; valid range: [0.01, 100] m
    """
    v = _finite(name, value)
    if v < lo or v > hi or (lo_open and v == lo):
        u = f" {unit}" if unit else ""
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{u}"
        raise ValueError(f"{name}={_show(v)}{u} is out of range; valid range: {rng}")
    return v


#: Physical ranges of the plant, wind and gain fields: (low, high, unit, low excluded).
RANGES = {
    "m_q": (1e-3, 1e4, "kg", False), "m_l": (1e-3, 1e4, "kg", False),
    "l": (1e-6, 1e3, "m", False), "g": (0.1, 300.0, "m/s^2", False),
    "inertia": (1e-7, 1e4, "kg m^2", False),
    "w20": (0.0, 120.0, "m/s", False), "airspeed": (0.1, 400.0, "m/s", False),
    "span": (0.01, 100.0, "m", False), "mean_wind": (0.0, 120.0, "m/s", False),
    "drag": (0.0, 1e3, "", False), "rolloff_tau": (0.0, 100.0, "s", False),
    "gain": (0.0, 1e9, "", True), "swing_gain": (-1e9, 1e9, "", False),
    # the sliding-mode baseline: switching gains (position [m/s^2], attitude [rad/s^2]) and
    # boundary layers ([m/s], [rad/s])
    "smc_kappa": (0.0, 1e4, "m/s^2 (position) or rad/s^2 (attitude)", False),
    "smc_eps": (1e-6, 1e3, "m/s (position) or rad/s (attitude)", False),
}


def _ranged(name: str, value, key: str | None = None) -> float:
    lo, hi, unit, lo_open = RANGES[key or name]
    return check_range(name, value, lo, hi, unit, lo_open=lo_open)


def _ranged_vector(name: str, value, n: int, key: str) -> tuple:
    vals = _vector(name, value, n, positive=False)
    return tuple(_ranged(f"{name}[{i}]", v, key) for i, v in enumerate(vals))


def _vector(name: str, value, n: int, *, positive=True, allow_zero=False) -> tuple:
    if isinstance(value, (str, bytes)) or any(
            isinstance(x, (str, bytes, bool, np.bool_)) for x in np.atleast_1d(
                np.asarray(value, dtype=object)).reshape(-1)):
        raise ValueError(f"{name}={_show(value)} is not a vector of {n} numbers")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={_show(value)} is not a vector of {n} numbers") from None
    if arr.size != n:
        raise ValueError(f"{name}={_show(np.asarray(value).tolist())} has {arr.size} entries; "
                         f"it needs exactly {n}")
    out = []
    for i, v in enumerate(arr.tolist()):
        if positive:
            out.append(check_positive(f"{name}[{i}]", v, allow_zero=allow_zero))
        else:
            out.append(_finite(f"{name}[{i}]", v))
    return tuple(out)


class _Validated:
    """Mixin: ``replace`` and ``to_dict`` for frozen, validated dataclasses."""

    def replace(self, **changes):
        """A copy with ``changes``, checked again; an unknown field is refused, naming it."""
        names = {f.name for f in fields(self)}
        for k in changes:
            if k not in names:
                raise ValueError(f"unknown field {k!r} for {type(self).__name__}; "
                                 f"valid fields: {sorted(names)}")
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """The fields as a plain dict (tuples as lists), as a TOML table holds them."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "", path: str = "") -> "_Validated":
        """Build from a parsed TOML table, checked by :mod:`quadload.schema` (strict types,
        unknown keys refused); errors read ``"SOURCE: PATHfield=value ...; valid ..."``."""
        return build(cls, data, source=source, path=path)


#: Plant levels (:mod:`quadload.plant`): the paper's model, a rigid body, a rigid body on rotors.
PLANT_LEVELS = ("paper", "rigid", "rotors")
#: Cable models (:mod:`quadload.plant.slack`): rigid (Eq. 5-6), or taut/slack (a hybrid).
CABLE_MODELS = ("rigid", "taut_slack")


@dataclass(frozen=True)
class RotorParams(_Validated):
    """Four rotors in "+" configuration, read by the ``rotors`` plant level (``[plant.rotors]``).

    Rotor i sits on the body axis at angle ``(i - 1) pi/2`` from body x (rotor 1 on +x, 2 on
    +y, 3 on -x, 4 on -y), rotors 1 and 3 spin clockwise seen from above, 2 and 4
    counter-clockwise. Defaults (a choice; the paper has no rotors): the arm length of the
    1.78 kg, 0.225 m-arm quadrotor of the UPenn MEAM 620 ``flightsim`` parameters
    (``drone_params.py``: k_thrust 4.45e-6, k_drag 2.225e-7, 1000 rad/s), with larger rotors
    (k_thrust 1.1e-5, so four rotors at about 1350 rad/s lift 2.5 times the 3.3 kg of the
    paper's vehicle with its 1.5 kg payload) and a drag-to-thrust ratio k_m/k_f of 0.016 m;
    a 20 ms motor lag.

    Parameters
    ----------
    arm_length : float
        Distance from the centre of mass to each rotor axis [m]. Default 0.225 (the span A5).
    k_thrust : float
        Thrust coefficient k_f: rotor thrust ``k_f w^2`` [N s^2/rad^2]. Default 1.1e-5 (hover of
        3.3 kg at about 865 rad/s per rotor).
    k_drag : float
        Drag-torque coefficient k_m: reaction torque ``k_m w^2`` [N m s^2/rad^2]. Default
        1.76e-7 (k_m / k_f = 0.016 m).
    tau_motor : float
        First-order motor time constant of the rotor speed [s], > 0. Default 0.02. The
        simulator refuses a step ``dt > 2.5 tau_motor`` (RK4's stability limit is 2.785).
    thrust_max_per_rotor : float
        Largest thrust of one rotor [N]; ``inf`` = no upper limit (thrust is never negative).
        Default 20 (thrust-to-weight about 2.5 with a 1.5 kg payload).
    """

    arm_length: float = 0.225
    k_thrust: float = 1.1e-5
    k_drag: float = 1.76e-7
    tau_motor: float = 0.02
    thrust_max_per_rotor: float = 20.0

    def __post_init__(self):
        s = object.__setattr__
        s(self, "arm_length", check_positive("arm_length", self.arm_length))
        s(self, "k_thrust", check_positive("k_thrust", self.k_thrust))
        s(self, "k_drag", check_positive("k_drag", self.k_drag))
        s(self, "tau_motor", check_positive("tau_motor", self.tau_motor))
        v = self.thrust_max_per_rotor
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v == math.inf):
            v = check_positive("thrust_max_per_rotor", v)
        s(self, "thrust_max_per_rotor", float(v))


@dataclass(frozen=True)
class PlantParams(_Validated):
    """Physical parameters of the quadrotor and payload (paper Table 1).

    Parameters
    ----------
    m_q : float
        Quadrotor mass m_Q [kg]. Table 1: 1.8.
    m_l : float
        Payload mass m_L [kg]. Table 1 omits it; 1.5 kg is the first payload of Scenario 2 and
        is used for Scenario 1 (assumption A1).
    l : float
        Cable length [m]. Table 1: 1.5.
    g : float
        Gravitational acceleration [m/s^2]. Table 1: 9.81.
    inertia : tuple of 3 float
        Principal moments of inertia (I_x, I_y, I_z) [kg m^2]. Table 1: 0.03 each.
    level : {"paper", "rigid", "rotors"}
        Plant level (:mod:`quadload.plant`). ``"paper"`` (default): Eq. (5)-(6), the attitude
        three Euler-angle double integrators. ``"rigid"``: the quadrotor a rigid body (thrust
        ``|U|`` along body z, Euler's rotational equations in body rates). ``"rotors"``:
        ``"rigid"`` driven by four rotors (``rotors``).
    rotors : RotorParams
        The rotors of the ``"rotors"`` level (``[plant.rotors]``); the other levels ignore it.
    cable : {"rigid", "taut_slack"}
        Cable model (``[cable] model`` in a scenario file), on every level. ``"rigid"``
        (default): Eq. (5)-(6), the payload at distance ``l``. ``"taut_slack"``: the rigid cable
        while its tension is positive, a free point-mass payload while slack
        (:mod:`quadload.plant.slack`).

    Examples
    --------
    >>> PlantParams().m_total
    3.3
    """

    m_q: float = 1.8
    m_l: float = 1.5
    l: float = 1.5
    g: float = 9.81
    inertia: tuple = (3e-2, 3e-2, 3e-2)
    level: str = field(default="paper", metadata={"choices": PLANT_LEVELS})
    rotors: RotorParams = RotorParams()
    cable: str = field(default="rigid", metadata={"choices": CABLE_MODELS})

    def __post_init__(self):
        if self.level not in PLANT_LEVELS:
            raise ValueError(f"level={_show(self.level)} is not valid; valid values: "
                             f"{list(PLANT_LEVELS)}")
        if self.cable not in CABLE_MODELS:
            raise ValueError(f"cable={_show(self.cable)} is not valid; valid values: "
                             f"{list(CABLE_MODELS)}")
        if isinstance(self.rotors, dict):
            object.__setattr__(self, "rotors", RotorParams(**self.rotors))
        elif not isinstance(self.rotors, RotorParams):
            raise ValueError(f"rotors={_show(self.rotors)} is not a RotorParams")
        for name in ("m_q", "m_l", "l", "g"):
            object.__setattr__(self, name, _ranged(name, getattr(self, name)))
        object.__setattr__(self, "inertia", _ranged_vector("inertia", self.inertia, 3,
                                                           "inertia"))

    @property
    def m_total(self) -> float:
        """m_Q + m_L [kg]."""
        return self.m_q + self.m_l

    def swing_frequency(self) -> float:
        """Hover swing natural frequency sqrt(g (m_Q + m_L) / (m_Q l)) [rad/s] (ERRATA)."""
        return math.sqrt(self.g * self.m_total / (self.m_q * self.l))


SPECTRUM_FORMS = ("paper", "exact")
SCALE_CONVENTIONS = ("mil-hdbk-1797", "mil-f-8785c")
DRAG_FORMS = ("signed", "literal")
LOW_ALTITUDE_RULES = ("clamp", "extrapolate", "error")
RATE_FORMS = ("standards", "printed")
LOW_ALTITUDE_MAX_M = 1000 * 0.3048  # 1000 ft: top of the low-altitude Dryden model [m]


@dataclass(frozen=True)
class WindParams(_Validated):
    """Dryden wind and drag parameters (paper Section 2.2, Table 2).

    Parameters
    ----------
    w20 : float
        Wind speed u_0 at 20 ft (6.096 m) [m/s]. Paper: 10.
    altitude : float
        Altitude h at which intensities and scale lengths are evaluated [m]. The paper does not
        say; default 4 m, the mean altitude of the Section 5 helix (assumption A3).
    airspeed : float or None
        Airspeed V in the Dryden filters [m/s]. ``None`` (default) uses the wind speed ``w20``:
        frozen turbulence advected past a slow vehicle (assumption A4).
    span : float
        Quadrotor span r (the standards' wingspan b) for the p, q, r gusts [m]. Default 0.45 m,
        a 450 mm frame (assumption A5).
    form : {"exact", "paper"}
        ``"exact"``: the true spectral factors (second order for v, w). ``"paper"``: the
        first-order filters printed in Eq. (8).
    scales : {"mil-hdbk-1797", "mil-f-8785c"}
        Scale-length convention. The paper prints MIL-HDBK-1797 lengths.
    mean_wind : float
        Mean wind speed added to the turbulence along ``direction`` [m/s]. Default 0: the paper
        shows turbulence only (assumption A6).
    direction : float
        Heading of the along-wind axis u in the inertial x-y plane [rad]. Default 0 (u along x).
    drag_xi : tuple of 3 float
        Translational drag coefficients lambda_1i [N s^2/m^2]. Table 2: 0.4 each.
    drag_eta : tuple of 3 float
        Attitude torque coefficients [N m s^2/rad^2]. Table 2 (eta row): (0.1, 0.2, 0.1).
    drag_sigma : tuple of 2 float
        Swing generalised-force coefficients [N m s/m]. Table 2 (sigma row): (0.0025, 0.0025).
    drag_form : {"signed", "literal"}
        ``"signed"`` (default): F = lambda V |V|, keeping the wind's sign. ``"literal"``: the
        printed F = lambda V^2, always positive (Eq. 9, ERRATA).
    low_altitude : {"clamp", "extrapolate", "error"}
        Rule below 10 ft, where the standards' figures start: evaluate at 10 ft (default), use
        the formulas as they are, or refuse.
    rate_form : {"standards", "printed"}
        Stage that turns G_w, G_v into the gust rates q, r (Eq. 8). ``"standards"`` (default):
        ``(s/V)/(T s + 1)``, which gives the (omega/V)^2 of Eq. (7) (ERRATA).
        ``"printed"``: ``K/(T s + 1)``, ``K = 1/V``, as Eq. (8) prints it (no s); it does not
        match Eq. (7) and makes r several times smaller (assumption A19).
    rolloff_tau : float
        Smoothed wind [s]: an extra first-order roll-off ``1/(tau s + 1)`` on every gust output
        (assumption A21). 0 (default) = off, the plain Dryden filters.
    """

    w20: float = 10.0
    altitude: float = 4.0
    airspeed: float | None = None
    span: float = 0.45
    form: str = "exact"
    scales: str = "mil-hdbk-1797"
    mean_wind: float = 0.0
    direction: float = 0.0
    drag_xi: tuple = (0.4, 0.4, 0.4)
    drag_eta: tuple = (0.1, 0.2, 0.1)
    drag_sigma: tuple = (0.0025, 0.0025)
    drag_form: str = "signed"
    low_altitude: str = "clamp"
    rate_form: str = "standards"
    rolloff_tau: float = 0.0

    def __post_init__(self):
        s = object.__setattr__
        s(self, "w20", _ranged("w20", self.w20))
        s(self, "altitude", check_positive("altitude", self.altitude))
        if self.altitude > LOW_ALTITUDE_MAX_M:
            raise ValueError(f"altitude={_show(self.altitude)} m is above 1000 ft, the top of the "
                             "low-altitude Dryden model (the medium/high-altitude model is not "
                             f"implemented); valid range: (0, {LOW_ALTITUDE_MAX_M:g}] m")
        if self.airspeed is not None:
            s(self, "airspeed", _ranged("airspeed", self.airspeed))
        elif self.w20 == 0:
            pass  # no turbulence at all; the filters are not needed
        s(self, "span", _ranged("span", self.span))
        for name, allowed in (("form", SPECTRUM_FORMS), ("scales", SCALE_CONVENTIONS),
                              ("drag_form", DRAG_FORMS), ("low_altitude", LOW_ALTITUDE_RULES),
                              ("rate_form", RATE_FORMS)):
            val = getattr(self, name)
            if val not in allowed:
                raise ValueError(f"{name}={val!r} is not valid; valid values: {list(allowed)}")
        s(self, "mean_wind", _ranged("mean_wind", self.mean_wind))
        s(self, "direction", _finite("direction", self.direction))
        s(self, "drag_xi", _ranged_vector("drag_xi", self.drag_xi, 3, "drag"))
        s(self, "drag_eta", _ranged_vector("drag_eta", self.drag_eta, 3, "drag"))
        s(self, "drag_sigma", _ranged_vector("drag_sigma", self.drag_sigma, 2, "drag"))
        s(self, "rolloff_tau", _ranged("rolloff_tau", self.rolloff_tau))

    @property
    def airspeed_used(self) -> float:
        """The airspeed V the filters use [m/s]: ``airspeed`` or, if None, ``w20``."""
        v = self.airspeed if self.airspeed is not None else self.w20
        if v <= 0:
            raise ValueError(f"airspeed={v!r} is out of range; valid range: (0, inf) "
                             "(set airspeed, or a positive w20)")
        return v


@dataclass(frozen=True)
class Gains(_Validated):
    """Controller and observer gains (paper Table 3), one entry per axis.

    Parameters
    ----------
    c1, k1 : tuple of 3 float
        Position backstepping gains (x, y, z). Table 3: c1 = (1, 1, 2), k1 = (1, 1, 2).
    c2, k2 : tuple of 3 float
        Attitude backstepping gains (phi, theta, psi). Table 3: c2 = (2, 2, 1), k2 = (2, 2, 1)
        (Table 3 prints the attitude k's as "k_11.." : an OCR slip for k_21..).
    k3, k4 : tuple of 3 float
        Disturbance observer gains, Eq. (15), (16). Table 3: k3 = 20, k4 = 7 on each axis.
    gamma1, gamma2 : float
        Adaptive mass law gains, Eq. (13). Table 3: 0.3, 0.5. gamma2 = 0 removes the
        convergence term.
    swing_angle, swing_rate : tuple of 2 float
        Not the paper's: swing-feedback gains (k_angle, k_rate) of the ``swing_damping``
        controller for the x axis (fed by beta) and the y axis (fed by alpha), Eq. (S1) of
        :mod:`analysis.design.swing` [m/s^2 per rad, m/s^2 per rad/s]; designed by
        ``quadload tune --objective swing``. Default: that command's design at its default
        spec (damping >= 0.3, decay >= 0.3 1/s over m_L 0.2-2.5 kg, l 0.5-2 m), (-6.32, -2.0)
        per axis; the paper's controllers do not read them.
    """

    c1: tuple = (1.0, 1.0, 2.0)
    k1: tuple = (1.0, 1.0, 2.0)
    c2: tuple = (2.0, 2.0, 1.0)
    k2: tuple = (2.0, 2.0, 1.0)
    k3: tuple = (20.0, 20.0, 20.0)
    k4: tuple = (7.0, 7.0, 7.0)
    gamma1: float = 0.3
    gamma2: float = 0.5
    swing_angle: tuple = (-6.32, -6.32)
    swing_rate: tuple = (-2.0, -2.0)

    def __post_init__(self):
        for name in ("c1", "k1", "c2", "k2", "k3", "k4"):
            object.__setattr__(self, name, _ranged_vector(name, getattr(self, name), 3, "gain"))
        for name in ("swing_angle", "swing_rate"):
            object.__setattr__(self, name, _ranged_vector(name, getattr(self, name), 2,
                                                          "swing_gain"))
        object.__setattr__(self, "gamma1", _ranged("gamma1", self.gamma1, "gain"))
        object.__setattr__(self, "gamma2", check_range("gamma2", self.gamma2, 0.0, 1e9))

    def as_vector(self) -> np.ndarray:
        """The paper's 20 gains as one array in ``GAINS_LAYOUT`` order: c1, k1, c2, k2, k3, k4
        (3 each), gamma1, gamma2 (the swing gains, not the paper's, are not in it)."""
        return GAINS_LAYOUT.pack(**{n: getattr(self, n) for n, _ in GAINS_LAYOUT.fields})

    @classmethod
    def from_vector(cls, v, base: "Gains | None" = None) -> "Gains":
        """The inverse of :meth:`as_vector` (``GAINS_LAYOUT``); the fields outside the vector
        (the swing gains) are ``base``'s (default: their defaults)."""
        v = np.asarray(v, dtype=float)
        if v.shape != (GAINS_LAYOUT.size,):
            raise ValueError(f"gain vector has shape {v.shape}; it needs ({GAINS_LAYOUT.size},)")
        return replace(base or cls(), **GAINS_LAYOUT.unpack(v))


#: The packed gain vector of :meth:`Gains.as_vector` (generated from the fields, in order).
GAINS_LAYOUT = Layout([("c1", 3), ("k1", 3), ("c2", 3), ("k2", 3), ("k3", 3), ("k4", 3),
                       ("gamma1", 1), ("gamma2", 1)])


@dataclass(frozen=True)
class Assumption:
    key: str
    text: str
    value: str


ASSUMPTIONS: tuple[Assumption, ...] = (
    Assumption("A1", "Payload mass in Scenario 1 (Table 1 omits m_L)", "1.5 kg"),
    Assumption("A2", "Attitude model: Eq. (6), eta_ddot = I^-1 (tau - eta_dot x I eta_dot) + d",
               "Euler-angle rates used as body rates, as the paper does"),
    Assumption("A3", "Altitude for the Dryden intensities and scales", "4 m (mean of the helix)"),
    Assumption("A4", "Airspeed V in the Dryden filters", "V = w20 (frozen turbulence)"),
    Assumption("A5", "Span r for the p, q, r gusts", "0.45 m"),
    Assumption("A6", "Mean wind added to the turbulence", "none (turbulence only)"),
    Assumption("A7", "Drag map Eq. (9)", "sign-preserving lambda V|V|; swing terms take the "
               "sign of the horizontal wind in the swing plane"),
    Assumption("A8", "Algebraic loop a <- sigma_ddot <- U", "sigma_ddot predicted by the swing "
               "equation of Eq. (6) from the commanded acceleration (exact for the nominal model)"),
    Assumption("A9", "eta_d_dot, eta_d_ddot of the extracted phi_d, theta_d",
               "second-order command filter, wn = 40 rad/s, zeta = 1"),
    Assumption("A10", "Integration", "fixed-step RK4, dt = 1e-3 s, over plant + controller + "
               "observer + command-filter states as one ODE; wind force and payload mass held "
               "over each step"),
    Assumption("A11", "Adaptive disturbance observer gains delta_1, delta_2 (Scenario 1)",
               "delta_1 = delta_2 = 10 on each axis"),
    Assumption("A12", "SMC baseline (Scenario 3)", "sliding surface e_2 of Eq. (10)-(11), "
               "nominal payload 1.5 kg, switching gain 1 m/s^2 (1 rad/s^2), boundary layer 0.1"),
    Assumption("A13", "U_bar in the mass law Eq. (13)", "as printed"),
    Assumption("A14", "Initial payload-mass estimate", "the true initial payload mass"),
    Assumption("A15", "How U reaches the translation", "scenarios: 'commanded', U drives xi "
               "directly as Eq. (6) reads; 'body' (|U| R(eta) e3) is reported as a check"),
    Assumption("A16", "Yaw used to extract phi_d, theta_d", "the vehicle's yaw psi"),
    Assumption("A17", "Observers in Scenario 2", "both mass laws run with the designed "
               "observers Eq. (15)-(16)"),
    Assumption("A18", "Dryden spectra convention", "two-sided densities in rad/s; Phi_p halved "
               "to 0.2 (the paper prints the one-sided 0.4)"),
    Assumption("A19", "Rate stage of G_q, G_r in Eq. (8)", "the standards' (s/V)/(T s + 1) "
               "(matches Eq. 7); the printed K_q/(T_q s + 1) without s is [wind] rate_form = "
               "'printed' (readings 'printed', 'printed+composite')"),
    Assumption("A20", "Altitudes outside the low-altitude Dryden model", "above 1000 ft "
               "(304.8 m) refused (the medium/high-altitude model is not implemented); below "
               "10 ft evaluated at 10 ft by default and reported as the altitude used"),
    Assumption("A21", "Smoothed wind ([wind] rolloff_tau)", "an extra first-order roll-off "
               "1/(tau s + 1) on every gust output, off by default (tau = 0); a modelling "
               "choice used to give Assumption 4 a model where it holds"),
)
