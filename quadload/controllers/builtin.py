"""The kernel the built-in controllers share, so one cached compiled batch serves them all.

Each built-in law is its own kernel (:func:`~.backstepping.backstepping_law`,
:func:`~.smc.smc_law`, :func:`~.open_loop.open_loop_law`); :func:`builtin_law` only selects one
by the ``kind`` slot every built-in layout starts with. A run of a single law (a lane block, the
loop analysis) calls that law's kernel directly (``law_kernel``).
"""

from __future__ import annotations

from .._jit import kernel
from .backstepping import BUILTIN_KINDS, PAPER_LAYOUT, Backstepping, paper_law
from .open_loop import OPEN_LOOP_LAYOUT, OpenLoop, open_loop_law
from .smc import SMC_LAYOUT, SlidingMode
from .swing_damping import SWING_LAYOUT, SwingDamping, swing_correction

__all__ = ["builtin_law", "BUILTINS"]

_KIND = PAPER_LAYOUT.at.kind
assert _KIND == SMC_LAYOUT.at.kind == OPEN_LOOP_LAYOUT.at.kind == SWING_LAYOUT.at.kind
_BS = BUILTIN_KINDS["backstepping"]
_SMC = BUILTIN_KINDS["smc"]
_SW = BUILTIN_KINDS["swing_damping"]

#: law name -> parameter class of the built-in controllers
BUILTINS = {"backstepping": Backstepping, "smc": SlidingMode, "open_loop": OpenLoop,
            "swing_damping": SwingDamping}


@kernel(inline=True)
def builtin_law(t, s, ref, P, ds, aux):
    """Controller interface for every built-in: dispatch on the packed ``kind``.

    The backstepping law and the SMC baseline are one :func:`paper_law` with the SMC term
    switched by a flag (what :func:`backstepping_law` and :func:`smc_law` fix): one copy of it
    in the batch kernel, not two, keeps the compile time of the default set.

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
    kind = int(P[_KIND])
    if kind == _BS or kind == _SMC or kind == _SW:
        # the swing-damping law is the paper's with its swing feedback added to the reference's
        # acceleration feedforward (Eq. S1)
        cx = 0.0
        cy = 0.0
        if kind == _SW:
            cx, cy = swing_correction(s, ref, P)
        paper_law(s, ref, P, ds, aux, kind == _SMC, kind == _SW, cx, cy)
    else:
        open_loop_law(t, s, ref, P, ds, aux)


for _cls in BUILTINS.values():
    _cls.kernel = staticmethod(builtin_law)
