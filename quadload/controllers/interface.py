"""The controller interface every controller implements, built-in or a user's.

See :mod:`quadload.controllers` for the description of the law's signature. This module holds
the base class, the layouts shared by every law (closed-loop state, reference, the plant model a
controller is given, the output block) and the one-line checks run before a batch starts.
"""

from __future__ import annotations

import numpy as np

from .._layout import Layout
from ..dynamics import N_PLANT_STATES, STATE_LAYOUT
from ..params import PlantParams
from ..trajectory import REF_LAYOUT, REF_SIZE

__all__ = ["Controller", "ControllerError", "MODEL_FIELDS", "OUTPUT_FIELDS", "STATE_LAYOUT",
           "REF_LAYOUT", "N_PLANT_STATES", "output_layout", "model_values"]

#: What every controller is told about the plant, appended to its own packed parameters:
#: quadrotor mass, nominal (initial) payload mass, cable length, gravity, inertia.
MODEL_FIELDS = (("m_q", 1), ("m_l", 1), ("l", 1), ("g", 1), ("inertia", 3))
#: The first outputs of every law: the inertial thrust vector U [N] and the torque tau [N m].
OUTPUT_FIELDS = (("thrust", 3), ("torque", 3))


class ControllerError(ValueError):
    """A controller that does not meet the interface; the message is one line naming it."""


def model_values(plant: PlantParams) -> dict:
    """Values of :data:`MODEL_FIELDS` for ``plant``.

    Parameters
    ----------
    plant : PlantParams

    Returns
    -------
    dict
        ``{field: value}``: ``m_q``, ``m_l``, ``l``, ``g``, ``inertia``.
    """
    return dict(m_q=plant.m_q, m_l=plant.m_l, l=plant.l, g=plant.g, inertia=plant.inertia)


def output_layout(diagnostics) -> Layout:
    """The law's output vector: thrust (3), torque (3), then the declared diagnostics.

    Parameters
    ----------
    diagnostics : dict
        ``{name: width}`` of the declared diagnostics.

    Returns
    -------
    Layout
    """
    return Layout(OUTPUT_FIELDS + tuple((str(n), int(w)) for n, w in dict(diagnostics).items()))


class Controller:
    """Base of every controller: what the simulator needs from it.

    A subclass (usually also a frozen dataclass holding its parameters) provides

    ``kernel``
        the compiled law ``law(t, s, ref, P, ds, aux)`` (see :mod:`quadload.controllers`);
    ``states``
        names of its own states (each one float), ``n_states = len(states)``;
    ``diagnostics``
        ``{name: width}`` of the outputs after thrust and torque, in order;
    :meth:`pack`
        its packed parameter vector (layout generated from named fields);
    :meth:`initial_state`
        its states at t = 0.

    Runs whose controllers share one ``kernel`` are advanced together in one compiled batch.
    """

    kernel = None
    states: tuple = ()
    diagnostics: dict = {}
    label: str = "controller"

    @property
    def n_states(self) -> int:
        """Number of the controller's own states."""
        return len(self.states)

    @property
    def outputs(self) -> Layout:
        """Layout of the law's outputs: thrust, torque, then the declared diagnostics."""
        return output_layout(self.diagnostics)

    def pack(self, plant: PlantParams) -> np.ndarray:  # pragma: no cover - abstract
        """The packed parameter row the law reads, the plant model of ``plant`` appended."""
        raise NotImplementedError

    def initial_state(self, q0, qd0, plant: PlantParams, m_l0: float) -> np.ndarray:
        """The controller's own states at t = 0 (zeros unless a controller says otherwise)."""
        return np.zeros(self.n_states)

    def modes(self, plant: PlantParams, reference=None) -> list:
        """The closed-loop modes this controller adds, ``[(description, eigenvalue), ...]``:
        the pre-run check (:func:`quadload.checks.rk4_step_limit`) refuses a step that would
        make one of them (or the payload swing) unstable under RK4. None by default; the
        built-ins declare theirs (:func:`quadload.controllers.modes.paper_modes`)."""
        return []

    def check(self, plant: PlantParams, reference, q0=None, qd0=None) -> None:
        """Evaluate the law once at t = 0 and raise :class:`ControllerError` (one line naming the
        controller, what is wrong and what the interface expects) if it fails."""
        check_law(self, plant, reference, q0, qd0)


class _Named(np.ndarray):
    """An array that names itself in an out-of-range index (for the trial's message only)."""

    def _check(self, key, verb):
        if isinstance(key, (int, np.integer)) and not -self.shape[0] <= key < self.shape[0]:
            raise IndexError(f"{verb} {self._name}[{int(key)}], past its {self.shape[0]} "
                             "declared slots")

    def __getitem__(self, key):
        self._check(key, "reads")
        return np.ndarray.__getitem__(self, key)

    def __setitem__(self, key, value):
        self._check(key, "writes")
        np.ndarray.__setitem__(self, key, value)


def _named(a, name):
    v = np.array(a, dtype=float).view(_Named)
    v._name = name
    return v


_TRIALS: dict = {}


def _trial_kernel(ctrl):
    """The law compiled for the trial with numba's bounds checking (any index past an array's
    end raises ``IndexError`` instead of writing memory), cached per law; the plain function
    without numba."""
    kern = ctrl.kernel
    py = getattr(ctrl, "py_law", None) or getattr(kern, "py_func", None)
    from .._jit import HAVE_NUMBA, numba

    if py is None or not HAVE_NUMBA:
        return py or kern, py
    if py not in _TRIALS:
        _TRIALS[py] = numba.njit(error_model="numpy", boundscheck=True)(py)
    return _TRIALS[py], py


def _index_culprit(py, args) -> str:
    """Which array the law indexes past its end (a pure-Python call on self-naming arrays):
    ``"writes aux[50], past its 6 declared slots"``, or ``""`` if that call does not show it."""
    names = ("s", "ref", "P", "ds", "aux")
    try:
        py(args[0], *[_named(a, n) for a, n in zip(args[1:], names)])
    except IndexError as exc:
        msg = str(exc)
        return msg if msg.startswith(("reads ", "writes ")) else ""
    except Exception:  # noqa: BLE001 - only a better message is sought here
        return ""
    return ""


def check_law(ctrl: Controller, plant: PlantParams, reference, q0=None, qd0=None) -> None:
    """One trial evaluation of the law at t = 0, compiled with bounds checking on arrays of
    exactly the sizes the simulator gives it: it compiles, indexes nothing past the ends of
    its arrays (whatever the offset; a negative index counts from the end, as in numpy and
    in the simulator), writes all its declared state rates and outputs, and they are finite.
    The simulator's kernel is never run on a law that fails here."""
    name = getattr(ctrl, "label", type(ctrl).__name__)
    n = ctrl.n_states
    outs = ctrl.outputs
    expect = (f"the interface expects law(t, s, ref, P, ds, aux) writing ds[{N_PLANT_STATES}:"
              f"{N_PLANT_STATES + n}] ({n} state rates) and aux[0:{outs.size}] (thrust 3, "
              f"torque 3, diagnostics {dict(ctrl.diagnostics)})")
    q0 = np.zeros(8) if q0 is None else np.asarray(q0, float)
    qd0 = np.zeros(8) if qd0 is None else np.asarray(qd0, float)
    try:
        xc = np.asarray(ctrl.initial_state(q0, qd0, plant, plant.m_l), dtype=float).reshape(-1)
    except Exception as exc:  # noqa: BLE001 - any failure is reported the same way
        raise ControllerError(f"controller {name!r}: initial_state failed ({exc}); "
                              f"{expect}") from None
    if xc.size != n:
        raise ControllerError(f"controller {name!r}: initial_state has {xc.size} values but "
                              f"the controller declares {n} states; {expect}")
    P = np.asarray(ctrl.pack(plant), dtype=float)
    s = np.concatenate([q0, qd0, xc])
    ref = np.empty(REF_SIZE)
    from ..trajectory import helix_reference

    helix_reference(0.0, reference.pack(), ref)
    sentinel = -7.77e307
    ds = np.full(N_PLANT_STATES + n, sentinel)
    aux = np.full(outs.size, sentinel)
    trial, py = _trial_kernel(ctrl)
    args = (0.0, s.copy(), ref.copy(), P.copy(), ds.copy(), aux.copy())
    try:
        trial(0.0, s, ref, P, ds, aux)
    except Exception as exc:  # noqa: BLE001
        first = str(exc).strip().splitlines()
        why = next((ln.strip() for ln in first if ln.strip()), type(exc).__name__)
        kind = type(exc).__name__
        if "Typing" in kind or "Lowering" in kind or "Unsupported" in kind:
            raise ControllerError(f"controller {name!r}: the law is not nopython-compilable "
                                  f"({kind}: {why[:160]}); {expect}") from None
        if isinstance(exc, IndexError):
            where = (_index_culprit(py, args) if py is not None else "") or (
                f"indexes an array past its end ({why[:80]})")
            raise ControllerError(f"controller {name!r}: the law {where}; {expect}") from None
        raise ControllerError(f"controller {name!r}: the law fails at t = 0 ({kind}: "
                              f"{why[:160]}); {expect}") from None
    unset = [i for i in range(N_PLANT_STATES, N_PLANT_STATES + n) if ds[i] == sentinel]
    unseta = [i for i in range(outs.size) if aux[i] == sentinel]
    if unset or unseta:
        where = f"ds[{unset[0]}]" if unset else f"aux[{unseta[0]}]"
        raise ControllerError(f"controller {name!r}: the law does not write {where}; "
                              f"{expect}")
    bad = ~np.isfinite(np.concatenate([ds[N_PLANT_STATES:N_PLANT_STATES + n], aux[:outs.size]]))
    if bad.any():
        raise ControllerError(f"controller {name!r}: non-finite outputs at t = 0 (state rates "
                              f"{ds[N_PLANT_STATES:N_PLANT_STATES + n].tolist()}, outputs "
                              f"{aux[:outs.size].tolist()}); the interface expects finite "
                              "state rates, thrust and torque")
