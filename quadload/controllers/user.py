"""Users' own controllers, fast path: a numba (nopython) function on the controller interface.

Write the law as a plain Python function ``law(t, s, ref, P, ds, aux)`` using only what numba's
nopython mode supports, with its parameters in a frozen dataclass of floats and tuples of floats;
:class:`NumbaController` compiles it, generates the packed layout from the dataclass fields (plus
the plant model of ``MODEL_FIELDS``) and gives the offsets to read them by name::

    @dataclass(frozen=True)
    class PD:
        kp: float = 4.0
        kd: float = 3.0

    O = param_offsets(PD)            # O.kp, O.kd, O.m_q, O.m_l, O.g, ...

    def pd_law(t, s, ref, P, ds, aux):
        ...  # aux[U.thrust + i] = ..., reading P[O.kp], s[S.x], ref[R.xi_d]

    register("pd", pd_law, params=PD())

The simulator compiles the law into its batch kernel once per process (built-ins are cached on
disk) and runs it at built-in speed.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np

from .._jit import HAVE_NUMBA, numba
from .._layout import Layout
from ..dynamics import N_PLANT_STATES
from ..params import PlantParams
from ..schema import show
from .interface import MODEL_FIELDS, Controller, ControllerError, model_values, output_layout

__all__ = ["NumbaController", "param_layout", "param_offsets", "state_offsets",
           "output_offsets"]

_LAW_ARGS = ("t", "s", "ref", "P", "ds", "aux")


def _field_width(cls, f) -> int:
    d = f.default if f.default is not dataclasses.MISSING else (
        f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
    if d is None:
        raise ControllerError(f"parameter class {cls.__name__}: field {f.name!r} needs a "
                              "default (a float or a tuple of floats) so its width is known")
    if isinstance(d, (bool, int, float)):
        return 1
    if isinstance(d, (tuple, list)) and d and all(isinstance(v, (int, float)) for v in d):
        return len(d)
    raise ControllerError(f"parameter class {cls.__name__}: field {f.name}={d!r} is not a "
                          "float or a non-empty tuple of floats")


def param_layout(cls) -> Layout:
    """Packed layout of a parameter dataclass: its fields in order, then ``MODEL_FIELDS``.

    Returns
    -------
    Layout

    Example
    -------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class K:
    ...     kp: float = 1.0
    ...     kd: tuple = (1.0, 2.0)
    >>> param_layout(K).at.kd, param_layout(K).at.m_q
    (1, 3)
    """
    if cls is None:
        return Layout(MODEL_FIELDS)
    if not dataclasses.is_dataclass(cls):
        raise ControllerError(f"parameters {cls!r} must be a dataclass of floats / tuples")
    return Layout([(f.name, _field_width(cls, f)) for f in dataclasses.fields(cls)]
                  + list(MODEL_FIELDS))


def param_offsets(cls):
    """Offsets (a namedtuple of ints, compile-time constants in a kernel) of ``param_layout``.

    Returns
    -------
    namedtuple
        ``{field: offset}`` as attributes.
    """
    return param_layout(cls).at


def state_offsets(names):
    """Offsets of a controller's own states in the closed-loop state ``s``.

    Parameters
    ----------
    names : sequence of str
        The controller's states, in order.

    Returns
    -------
    namedtuple
        Their offsets in ``s`` (after the plant's 16 entries).
    """
    return Layout([(n, 1) for n in names], start=N_PLANT_STATES).at


def output_offsets(diagnostics=None):
    """Offsets of ``thrust``, ``torque`` and the declared diagnostics in ``aux``.

    Parameters
    ----------
    diagnostics : dict, optional
        ``{name: width}`` of the declared diagnostics.

    Returns
    -------
    namedtuple
        The offsets.
    """
    return output_layout(diagnostics or {}).at


class NumbaController(Controller):
    """A user's controller law compiled with numba.

    Parameters
    ----------
    law : callable
        ``law(t, s, ref, P, ds, aux)``, nopython-compatible (a plain function, or one already
        decorated with ``numba.njit``, whose Python function is recompiled to be inlined into
        the simulator's kernel). It reads the closed-loop state ``s`` (``STATE_LAYOUT``
        then its own states from offset 16), the reference ``ref`` (``REF_LAYOUT``) and its
        packed parameters ``P`` (:func:`param_layout`), and writes its state rates
        ``ds[16:16 + n_states]`` and its outputs ``aux`` (thrust 3, torque 3, diagnostics).
    params : dataclass instance, optional
        Its parameters (a frozen dataclass of floats / tuples of floats).
    states : sequence of str
        Names of its states.
    diagnostics : dict, optional
        ``{name: width}`` of its outputs after thrust and torque.
    initial_state : callable, optional
        ``initial_state(q0, qd0, plant, m_l0, params) -> array (n_states,)``; default zeros.
    name : str, optional
        Its label in results (default the function's name).
    modes : callable, optional
        ``modes(plant, reference, params) -> [(description, eigenvalue), ...]``: the
        closed-loop modes the law adds (e.g. its error dynamics), so that the pre-run check
        refuses a step ``dt`` RK4 cannot integrate them at, naming the mode; default none (then
        only the payload swing is checked).

    Example
    -------
    >>> c = NumbaController(lambda t, s, ref, P, ds, aux: None, name="nothing")  # doctest: +SKIP
    """

    def __init__(self, law, *, params=None, states=(), diagnostics=None, initial_state=None,
                 name=None, modes=None):
        self.py_law = getattr(law, "py_func", law)
        self.label = str(name or getattr(self.py_law, "__name__", "user_controller"))
        if not callable(self.py_law):
            raise ControllerError(f"controller {self.label!r}: law {law!r} is not callable; the "
                                  "interface expects law(t, s, ref, P, ds, aux)")
        try:
            sig = inspect.signature(self.py_law)
            n_args = len([p for p in sig.parameters.values()
                          if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)])
            ok = n_args == len(_LAW_ARGS) and all(
                p.default is p.empty for p in sig.parameters.values())
        except (TypeError, ValueError):
            sig, ok = "?", False
        if not ok:
            raise ControllerError(f"controller {self.label!r}: law{sig} has the wrong signature; "
                                  "the interface expects law(t, s, ref, P, ds, aux) (6 "
                                  "positional arguments)")
        self.states = tuple(str(n) for n in states)
        diagnostics = dict(diagnostics or {})
        for k, w in diagnostics.items():
            if not isinstance(w, (int, np.integer)) or isinstance(w, bool) or w < 1:
                raise ControllerError(f"controller {self.label!r}: diagnostic {k!r} has width "
                                      f"{w!r}; the interface expects {{name: int >= 1}}")
            if k in ("thrust", "torque"):
                raise ControllerError(f"controller {self.label!r}: diagnostic name {k!r} is "
                                      "reserved for the law's first outputs")
        self.diagnostics = diagnostics
        self.params = params
        self.layout = param_layout(type(params) if params is not None else None)
        self._init = initial_state
        self._modes = modes
        if HAVE_NUMBA:
            # inlined into the simulator's right-hand side (as the built-ins are): no call
            # boundary, so no reference counting of the six arrays per evaluation
            self.kernel = numba.njit(error_model="numpy", inline="always")(self.py_law)
        else:  # pragma: no cover
            self.kernel = self.py_law

    def modes(self, plant, reference=None) -> list:
        """The modes the user declared (see ``modes`` above); none by default."""
        return list(self._modes(plant, reference, self.params)) if self._modes else []

    def with_params(self, **changes) -> "NumbaController":
        """The same controller with parameter fields changed (the kernel is shared)."""
        if not changes:
            return self
        if self.params is None:
            raise ControllerError(f"controller {self.label!r} has no parameters; got "
                                  f"{sorted(changes)}")
        names = [f.name for f in dataclasses.fields(self.params)]
        bad = sorted(set(changes) - set(names))
        if bad:
            raise ControllerError(f"controller {self.label!r}: unknown parameter(s) {bad}; "
                                  f"valid: {names}")
        for k, v in changes.items():
            self._check_param(k, v)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.params = dataclasses.replace(self.params, **changes)
        return new

    def _check_param(self, name: str, value) -> None:
        """``ControllerError`` naming the parameter, its value and the type its default has
        (a number, or an array of that many numbers) when ``value`` does not fit the layout."""
        f = next(f for f in dataclasses.fields(self.params) if f.name == name)
        default = getattr(self.params, f.name)
        scalar = isinstance(default, (int, float)) and not isinstance(default, bool)
        width = 1 if scalar else len(default)
        want = "a number" if scalar else f"an array of {width} numbers"

        def num(x):
            return isinstance(x, (int, float)) and not isinstance(x, bool) and not math.isnan(x)

        ok = num(value) if scalar else (isinstance(value, (list, tuple)) and len(value) == width
                                        and all(num(x) for x in value))
        if not ok:
            raise ControllerError(f"controller {self.label!r}: parameter {name}={show(value)} "
                                  f"does not fit; valid type: {want}")

    def replace(self, **changes) -> "NumbaController":
        """Same as :meth:`with_params`."""
        return self.with_params(**changes)

    def pack(self, plant: PlantParams) -> np.ndarray:
        """The parameters packed by their layout, the plant model of ``plant`` appended."""
        vals = {} if self.params is None else {f.name: getattr(self.params, f.name)
                                               for f in dataclasses.fields(self.params)}
        for k, v in vals.items():
            a = np.asarray(v, dtype=float).reshape(-1)
            if not np.all(np.isfinite(a)) and not all(math.isinf(x) for x in a):
                raise ControllerError(f"controller {self.label!r}: parameter {k}={v!r} is not "
                                      "finite")
        try:
            return self.layout.pack(**vals, **model_values(plant))
        except ValueError as exc:
            raise ControllerError(f"controller {self.label!r}: {exc}") from None

    def initial_state(self, q0, qd0, plant, m_l0) -> np.ndarray:
        """The law's states at t = 0: its ``initial_state`` function's, else zeros."""
        if self._init is None:
            return np.zeros(self.n_states)
        return np.asarray(self._init(q0, qd0, plant, m_l0, self.params), dtype=float)

    def __repr__(self):
        return f"NumbaController({self.label!r}, params={self.params!r})"
