"""Controllers behind one interface: the paper's (Eq. 10-18), its baselines, and users' own.

The controller interface
------------------------
A controller is an object (:class:`Controller`) with

* a frozen, validated **parameter dataclass** (the controller itself for the built-ins:
  :class:`Backstepping`, :class:`SlidingMode`, :class:`OpenLoop`; ``params`` of a user's
  :class:`NumbaController`). Its packed float vector ``P`` has a layout *generated* from named
  fields (:class:`quadload._layout.Layout`); kernels read it through named offsets
  (``P[_P.c1 + 2]``), never literal indices. Every layout ends with the plant model the
  controller is given (``MODEL_FIELDS``: m_q, m_l (nominal payload), l, g, inertia);
* a **compiled law** with one fixed signature::

      law(t, s, ref, P, ds, aux) -> None

  ``t`` time [s]; ``s`` the closed-loop state, ``[q (8), q_dot (8), own states]``
  (``STATE_LAYOUT``, own states from offset ``N_PLANT_STATES`` = 16); ``ref`` the reference
  (``REF_LAYOUT``: xi_d, xi_d_dot, xi_d_ddot, psi_d, psi_d_dot, psi_d_ddot); ``P`` its packed
  parameters. It writes its state rates into ``ds[16:16 + n_states]`` and its outputs into
  ``aux``: the inertial thrust vector U [N] (3), the torque tau [N m] (3), then the diagnostics
  it declares (``{name: width}``, logged under those names). It writes nothing else;
* its number of states (``states``, their names) and its **initial state**
  (``initial_state(q0, qd0, plant, m_l0)``).

For speed (and for the lane loop of the batch simulator): the arrays are whole buffers, never
views; a law reads what it needs into local variables first, computes on scalars and writes each
output once; a law without data-dependent branches can be inlined into a loop over lanes.

Built-ins, by registered name (``REGISTRY``; the scenario files use these names): ``designed``,
``ado``, ``none`` (Scenario 1), ``with_convergence``, ``without_convergence`` (Scenario 2),
``adoa``, ``smc`` (Scenario 3), ``open_loop``. They are separate small kernels
(:mod:`.backstepping`, :mod:`.smc`, :mod:`.open_loop`) composing the observer and mass-law
kernels of :mod:`quadload.observers`; :mod:`.builtin` selects among them so that one cached
compiled batch serves every built-in.

Users' controllers, two ways:

* *fast*: :class:`NumbaController` (a nopython function on the signature above), registered with
  one call, ``register("pd", pd_law, params=PD())``, or named in a scenario file as
  ``"module:object"`` with its parameters in the ``[controller.NAME]`` table
  (``examples/custom_controller.py``);
* *python-control*: a ``control.NonlinearIOSystem`` with inputs ``[q, q_dot, ref]``
  (16 + 12), outputs ``[U, tau]`` (6) and its own states, wrapped by
  :class:`IOSystemController` (a slower path: one Python call per evaluation, runs serially).

:func:`to_iosys` turns any controller into a ``control.NonlinearIOSystem`` (for the loop
analysis).
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path

from ..dynamics import N_PLANT_STATES, STATE_LAYOUT
from ..params import Gains
from ..trajectory import REF_LAYOUT
from .backstepping import Backstepping, backstepping_law
from .builtin import BUILTINS, builtin_law
from .common import desired_attitude
from .interface import MODEL_FIELDS, Controller, ControllerError
from .iosys import IOSystemController, to_iosys
from .open_loop import OpenLoop, open_loop_law
from .smc import SlidingMode, smc_law
from .user import NumbaController, output_offsets, param_layout, param_offsets, state_offsets

__all__ = [
    "Controller", "ControllerError", "Backstepping", "SlidingMode", "OpenLoop",
    "NumbaController", "IOSystemController", "ControllerConfig", "REGISTRY", "make_controller",
    "register", "as_controller", "resolve", "scenario_controller", "to_iosys", "param_layout",
    "param_offsets", "state_offsets", "output_offsets", "STATE", "REF", "MODEL_FIELDS",
    "N_PLANT_STATES", "builtin_law", "backstepping_law", "smc_law", "open_loop_law",
    "desired_attitude",
]

#: Offsets of the plant's states in ``s`` (``STATE.x``, ..., ``STATE.psi_dot``).
STATE = STATE_LAYOUT.at
#: Offsets of the reference (``REF.xi_d``, ``REF.xi_d_dot``, ``REF.xi_d_ddot``, ``REF.psi_d``...).
REF = REF_LAYOUT.at

_BUILTIN_REGISTRY = {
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
    # beyond the paper: the paper's law plus swing feedback (analysis/design/swing.py)
    "swing_damping": dict(law="swing_damping", observer="ndo", mass_law="convergence"),
    # tests and benchmarks
    "open_loop": dict(law="open_loop"),
}
#: name -> built-in settings (dict) or a registered user controller
REGISTRY: dict = dict(_BUILTIN_REGISTRY)


def _builtin(law: str = "backstepping", **fields) -> Controller:
    if law not in BUILTINS:
        raise ValueError(f"law={law!r} is not valid; valid values: {sorted(BUILTINS)}")
    cls = BUILTINS[law]
    if cls is OpenLoop:
        fields = {k: v for k, v in fields.items() if not (k == "observer" and v == "none")
                  and not (k == "mass_law" and v == "fixed")}
    try:
        return cls(**fields)
    except TypeError as exc:
        raise ValueError(f"{cls.__name__}: {exc}") from None


def _config_fields():
    seen = {"law": (str, "backstepping")}
    for cls in (Backstepping, SlidingMode, OpenLoop):
        for f in dataclasses.fields(cls):
            seen.setdefault(f.name, (f.type, f.default))
    return [(n, t, dataclasses.field(default=d)) for n, (t, d) in seen.items()]


class _ControllerConfigBase:
    def __new__(cls, law: str = "backstepping", **fields):
        return _builtin(law, **fields)


#: The built-in controllers' fields in one table (what a scenario file's ``[controller.NAME]``
#: of a built-in may set): calling it returns the :class:`Backstepping`, :class:`SlidingMode`
#: or :class:`OpenLoop` that ``law`` names, e.g. ``ControllerConfig("smc").label == "smc"``.
ControllerConfig = dataclasses.make_dataclass("ControllerConfig", _config_fields(),
                                              bases=(_ControllerConfigBase,), frozen=True)
ControllerConfig.__module__ = __name__


def make_controller(name: str, **overrides) -> Controller:
    """The controller registered as ``name``, with field (or parameter) overrides.

    Parameters
    ----------
    name : str
        A registered controller (``REGISTRY``).
    **overrides
        Fields (built-ins) or parameters (a user's controller) to change.

    Returns
    -------
    Controller

    Examples
    --------
    >>> make_controller("adoa").mass_law
    'no_convergence'
    """
    if name not in REGISTRY:
        raise ValueError(f"controller={name!r} is not known; valid names: {sorted(REGISTRY)}")
    entry = REGISTRY[name]
    if isinstance(entry, dict):
        if entry.get("law") == "open_loop":
            overrides = {k: v for k, v in overrides.items() if k != "gains"}
        return _builtin(**{**entry, **overrides})
    overrides = {k: v for k, v in overrides.items() if k != "gains"}
    return entry.with_params(**overrides) if overrides else entry


def register(name: str, law, **kw) -> Controller:
    """Register a controller under ``name`` (scenario files and ``make_controller`` then know it).

    ``law`` is a :class:`Controller` (e.g. a :class:`NumbaController`), a
    ``control.NonlinearIOSystem``, or a law function, in which case ``kw`` are the arguments of
    :class:`NumbaController` (``params``, ``states``, ``diagnostics``, ``initial_state``).

    Parameters
    ----------
    name : str
        A new name (not a built-in's).
    law : Controller, control.NonlinearIOSystem or callable
        The controller or its law.
    **kw
        Arguments of :class:`NumbaController` when ``law`` is a function.

    Returns
    -------
    Controller
        The registered controller.

    Example
    -------
    >>> register("my_pd", my_pd_law, params=MyPD())  # doctest: +SKIP
    """
    if name in _BUILTIN_REGISTRY:
        raise ControllerError(f"controller name {name!r} is a built-in; choose another name")
    ctrl = as_controller(law, name=name, **kw)
    REGISTRY[name] = ctrl
    return ctrl


def as_controller(obj, name=None, **kw) -> Controller:
    """``obj`` as a :class:`Controller`: itself, a python-control system wrapped by
    :class:`IOSystemController`, or a law function wrapped by :class:`NumbaController`.

    Parameters
    ----------
    obj : Controller, control.NonlinearIOSystem or callable
        What to wrap.
    name : str, optional
        Its label in results.
    **kw
        Arguments of :class:`NumbaController` when ``obj`` is a law function.

    Returns
    -------
    Controller
    """
    if isinstance(obj, Controller):
        if kw:
            raise ControllerError(f"controller {name or obj.label!r}: arguments {sorted(kw)} "
                                  "apply to a law function, not to a controller object")
        return obj
    if type(obj).__name__ in ("NonlinearIOSystem", "InterconnectedSystem") or hasattr(
            obj, "ninputs") and hasattr(obj, "noutputs"):
        return IOSystemController(obj, name=name, **kw)
    if callable(obj):
        return NumbaController(obj, name=name, **kw)
    raise ControllerError(f"controller {name or obj!r}: {type(obj).__name__} is not a "
                          "controller; the interface expects a Controller, a numba-compatible "
                          "law(t, s, ref, P, ds, aux) or a control.NonlinearIOSystem")


def resolve(spec: str, base_dir=None) -> Controller:
    """The controller ``spec`` names: a registered name, or ``"module:object"`` (imported,
    with ``base_dir`` -- the scenario file's folder -- searched first).

    Parameters
    ----------
    spec : str
        A registered name or ``"module:object"``.
    base_dir : path-like, optional
        A folder searched first for the module.

    Returns
    -------
    Controller
    """
    if spec in REGISTRY:
        return make_controller(spec)
    if ":" not in spec:
        raise ControllerError(f"controller={spec!r} is not known; valid: a registered name "
                              f"{sorted(REGISTRY)} or 'module:object'")
    mod_name, _, attr = spec.partition(":")
    added = False
    if base_dir is not None and str(base_dir) not in sys.path:
        sys.path.insert(0, str(base_dir))
        added = True
    try:
        mod = importlib.import_module(mod_name)
    except Exception as exc:  # noqa: BLE001 - reported in one line
        raise ControllerError(f"controller={spec!r}: cannot import module {mod_name!r} "
                              f"({type(exc).__name__}: {exc})") from None
    finally:
        if added:
            sys.path.remove(str(base_dir))
    obj = mod
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ControllerError(f"controller={spec!r}: module {mod_name!r} has no "
                                  f"attribute {attr!r}")
        obj = getattr(obj, part)
    ctrl = as_controller(obj, name=attr)
    return ctrl


def scenario_controller(name: str, table: dict, gains: Gains, source: str = "") -> Controller:
    """The controller a scenario names as ``name`` with its ``[controller.NAME]`` table:
    a built-in with field overrides (``gains`` merged with the scenario's), a registered user
    controller, or ``module:object`` (in ``name`` or in the table's ``object`` field) with its
    parameters.

    Parameters
    ----------
    name : str
        The controller's name in the scenario.
    table : dict
        Its ``[controller.NAME]`` table (may be empty).
    gains : Gains
        The scenario's gains.
    source : str
        The file, for messages.

    Returns
    -------
    Controller
    """
    table = dict(table or {})
    spec = table.pop("object", None)
    base = Path(source).parent if source and Path(source).is_file() else None
    if spec is None and name in REGISTRY and isinstance(REGISTRY[name], dict):
        g = table.pop("gains", None)
        gg = Gains.from_dict({**gains.to_dict(), **g}) if g else gains
        return make_controller(name, gains=gg, **table)
    ctrl = resolve(str(spec or name), base_dir=base)
    ctrl = ctrl.with_params(**table) if table else ctrl
    if spec is not None or ":" in name:
        ctrl = _relabel(ctrl, name)
    return ctrl


def _relabel(ctrl, name):
    if getattr(ctrl, "label", None) == name:
        return ctrl
    new = object.__new__(type(ctrl))
    new.__dict__.update(ctrl.__dict__)
    new.label = name
    return new
