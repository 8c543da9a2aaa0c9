"""python-control adapters: a ``control.NonlinearIOSystem`` as a controller, and any controller
as a ``control.NonlinearIOSystem``. ``control`` is imported only when these are used.

The slower path: :class:`IOSystemController` runs the system's Python update and output
functions once per right-hand-side evaluation (four per RK4 step) from inside the compiled
simulator (numba object mode), and its runs advance serially. Expect roughly the cost of
``control.input_output_response`` per evaluation, against microseconds for a numba law.
"""

from __future__ import annotations

import types

import numpy as np

from .._jit import HAVE_NUMBA, numba
from ..dynamics import N_PLANT_STATES, STATE_LAYOUT
from ..params import PlantParams
from ..trajectory import REF_LAYOUT, REF_SIZE, helix_reference
from .interface import Controller, ControllerError, output_layout

__all__ = ["IOSystemController", "to_iosys", "IOSYS_INPUTS", "IOSYS_OUTPUTS"]

_Q = [n for n, _ in STATE_LAYOUT.fields]
#: Input names of a controller I/O system: the measured state, then the reference.
IOSYS_INPUTS = _Q + [f"{n}[{i}]" if w > 1 else n for n, w in REF_LAYOUT.fields for i in
                     range(w)]
#: Output names: the inertial thrust vector and the torque.
IOSYS_OUTPUTS = ["U_x", "U_y", "U_z", "tau_phi", "tau_theta", "tau_psi"]
_N_OUT = output_layout({}).size


_CALLBACKS = {}


def _call_iosys(key, t, s, ref, P, ds, aux):
    _CALLBACKS[key](t, s, ref, P, ds, aux)


def _iosys_law_template(t, s, ref, P, ds, aux):
    key = _KEY  # noqa: F821 - a constant bound per system
    with numba.objmode():
        _call_iosys(key, t, s, ref, P, ds, aux)


class IOSystemController(Controller):
    """A ``control.NonlinearIOSystem`` on the controller interface (slower path).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Inputs ``[q (8), q_dot (8), ref (12)]`` (28, ``IOSYS_INPUTS`` order), outputs
        ``[U (3), tau (3)]`` (6), its own states (any number).
    x0 : array_like, optional
        Its initial state (default zeros).
    params : dict, optional
        Passed to the system's functions as ``params``.
    name : str, optional
        Label in results (default the system's name).
    """

    serial = True

    def __init__(self, sys, *, x0=None, params=None, name=None):
        self.sys = sys
        self.label = str(name or getattr(sys, "name", "iosys"))
        n_in, n_out = int(sys.ninputs), int(sys.noutputs)
        if n_in != len(IOSYS_INPUTS) or n_out != _N_OUT:
            raise ControllerError(
                f"controller {self.label!r}: the python-control system has {n_in} inputs and "
                f"{n_out} outputs; the interface expects {len(IOSYS_INPUTS)} inputs [q (8), "
                f"q_dot (8), ref ({REF_SIZE})] and {_N_OUT} outputs [U (3), tau (3)]")
        self.states = tuple(getattr(sys, "state_labels", None) or
                            [f"x{i}" for i in range(sys.nstates)])
        self.diagnostics = {}
        self.params = dict(params or {})
        x0 = np.zeros(len(self.states)) if x0 is None else np.asarray(x0, float).reshape(-1)
        if x0.size != len(self.states):
            raise ControllerError(f"controller {self.label!r}: x0 has {x0.size} values; the "
                                  f"system has {len(self.states)} states")
        self.x0 = x0
        n = len(self.states)
        ns = N_PLANT_STATES
        system = sys
        prm = self.params

        def _callback(t, s, ref, P, ds, aux):
            u = np.concatenate([s[:ns], ref])
            x = s[ns:ns + n]
            if n:
                ds[ns:ns + n] = system.dynamics(t, x, u, prm)
            aux[:_N_OUT] = np.asarray(system.output(t, x, u, prm), float).reshape(-1)[:_N_OUT]

        self._callback = _callback
        if HAVE_NUMBA:
            key = len(_CALLBACKS)
            _CALLBACKS[key] = _callback
            g = dict(_iosys_law_template.__globals__)
            g["_KEY"] = key
            name = f"iosys_law_{key}"  # a symbol name of its own (see simulate._rebind)
            code = _iosys_law_template.__code__.replace(co_name=name, co_qualname=name)
            f = types.FunctionType(code, g, name)
            f.__qualname__ = name
            self.kernel = numba.njit(f)
        else:  # pragma: no cover
            self.kernel = _callback

    def with_params(self, **changes) -> "IOSystemController":
        """The same system with its ``params`` updated by ``changes``."""
        return IOSystemController(self.sys, x0=self.x0, params={**self.params, **changes},
                                  name=self.label) if changes else self

    def pack(self, plant: PlantParams) -> np.ndarray:
        """A placeholder row: the system keeps its own parameters."""
        return np.zeros(1)

    def initial_state(self, q0, qd0, plant, m_l0) -> np.ndarray:
        """The system's initial state ``x0``."""
        return self.x0.copy()


def to_iosys(ctrl: Controller, plant: PlantParams, reference, name: str = "controller"):
    """Any controller as a ``control.NonlinearIOSystem``: inputs the measured state
    (``q``, ``q_dot`` by name), outputs U and tau (``IOSYS_OUTPUTS``), states the controller's
    own; the reference is ``reference`` evaluated at t (what :mod:`analysis.linear.loops` closes the
    loop with).

    Parameters
    ----------
    ctrl : Controller
        Any controller.
    plant : PlantParams
        The plant model its parameters are packed with.
    reference : Helix
        The reference evaluated at t.
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem

    Example
    -------
    >>> from quadload.controllers import make_controller  # doctest: +SKIP
    >>> K = to_iosys(make_controller("designed"), PlantParams(), Helix())  # doctest: +SKIP
    """
    import control

    if isinstance(ctrl, IOSystemController):
        law = None
    else:
        law = ctrl.kernel
    P = np.asarray(ctrl.pack(plant), float)
    tp = reference.pack()
    n = ctrl.n_states
    n_aux = ctrl.outputs.size

    def _eval(t, x, u):
        ref = np.empty(REF_SIZE)
        helix_reference(float(t), tp, ref)
        s = np.concatenate([np.asarray(u, dtype=float)[:N_PLANT_STATES],
                            np.asarray(x, dtype=float)])
        ds = np.zeros(N_PLANT_STATES + n)
        aux = np.zeros(n_aux)
        if law is None:
            ctrl._callback(float(t), s, ref, P, ds, aux)
        else:
            law(float(t), s, ref, P, ds, aux)
        return ds[N_PLANT_STATES:], aux

    return control.nlsys(lambda t, x, u, p: _eval(t, x, u)[0],
                         lambda t, x, u, p: _eval(t, x, u)[1][:_N_OUT],
                         inputs=_Q, outputs=IOSYS_OUTPUTS,
                         states=list(ctrl.states) or 0, name=name)
