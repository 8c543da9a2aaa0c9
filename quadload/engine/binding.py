"""Binding a law (and a plant level's or a sampler's step) into a kernel: the engine's one
mechanism.

A kernel of the engine reads the pieces it is built from as *globals*: the right-hand side calls
``LAW``, the RK4 step calls ``_rhs``, the step loop calls ``rk4_step``, the lane step loop
``RHS_BLOCK`` and ``METRICS_BLOCK``. The module-level kernels read the built-in law and the paper
level, and numba caches them on disk. Any other combination is :func:`bind`: the same function
code on a copy of its globals with some names rebound, compiled as a kernel of its own name.
numba compiles the bound values in as constants (a law is inlined where its caller inlines it),
so a bound kernel runs as fast as a module-level one.

Names: numba's symbol names are the qualified name plus a per-process counter, so a copy named
like the original could take the place of the disk-cached original when that is loaded later in
the process. Every bound kernel therefore gets a name of its own: ``<name>__user<n>`` (compiled
in memory, once per process) or, when the caller vouches that a tag stands for one fixed set of
bindings (a plant level's kernels on the built-in law, a lane kernel named by its digest),
``<name>__<tag>``, cached on disk like a module-level kernel.
"""

from __future__ import annotations

import itertools
import types

from .._jit import HAVE_NUMBA, numba

__all__ = ["bind", "rebind"]

_COUNTER = itertools.count(1)


def bind(fn, name: str, namespace: dict, *, cache: bool = False, parallel: bool = False,
         inline: bool = False, nogil: bool = False, fastmath=False):
    """``fn``'s code as the kernel ``name`` reading its globals from ``namespace``.

    Parameters
    ----------
    fn : function or numba dispatcher
        The source kernel (its ``py_func`` when a dispatcher).
    name : str
        The bound kernel's name (unique to ``namespace``'s bindings when ``cache``).
    namespace : dict
        Its globals; kernels bound together may share one dict (a name bound in it later,
        before the first call, is seen: numba reads globals when it compiles).
    cache : bool
        Cache on disk (sound only when ``name`` stands for one fixed ``namespace``: numba keys
        its cache on the name and the source file, not on the globals).
    parallel, inline, nogil, fastmath
        numba's options (``inline``: into every caller).

    Returns
    -------
    numba dispatcher (the plain function without numba)
    """
    py = getattr(fn, "py_func", fn)
    code = py.__code__.replace(co_name=name, co_qualname=name)
    f = types.FunctionType(code, namespace, name)
    f.__qualname__ = name
    if not HAVE_NUMBA:  # pragma: no cover
        return f
    return numba.njit(parallel=parallel, error_model="numpy", nogil=nogil, cache=cache,
                      fastmath=fastmath, inline="always" if inline else "never")(f)


def rebind(fn, cache_as: str | None = None, *, parallel: bool = False, inline: bool = False,
           nogil: bool = False, **bindings):
    """``fn`` compiled on its own module's globals with ``bindings`` rebound (a controller's
    kernel for ``LAW``, and the kernels rebuilt on it).

    Parameters
    ----------
    fn : numba dispatcher or function
    cache_as : str, optional
        A tag standing for this one set of bindings: the kernel is ``<name>__<tag>`` and cached
        on disk; without it ``<name>__user<n>``, compiled once per process.
    parallel, inline, nogil : bool
        numba's options.
    **bindings
        Global name -> value.

    Returns
    -------
    numba dispatcher
    """
    py = getattr(fn, "py_func", fn)
    g = dict(py.__globals__)
    g.update(bindings)
    tag = f"user{next(_COUNTER)}" if cache_as is None else cache_as
    return bind(py, f"{py.__name__}__{tag}", g, cache=cache_as is not None, parallel=parallel,
                inline=inline, nogil=nogil)
