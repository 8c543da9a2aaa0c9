"""Maths of the lane kernels (:mod:`quadload._lanify` replaces numpy's functions by these).

``sin``, ``cos``, ``asin``, ``atan2`` come from :mod:`quadload.vecmath` (branch-free polynomials
that LLVM vectorises) when it is present, else from numpy (correct, but a library call per lane
keeps the lane loop scalar). ``tan = sin / cos``; ``fmod_py`` is Python's float ``%`` (the
result takes the sign of the divisor) as ``a - b floor(a / b)``, branch-free.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel

__all__ = ["sin", "cos", "sincos", "asin", "atan2", "tan", "fmod_py", "SOURCE"]

try:  # pragma: no cover - depends on the branch that provides it
    from .vecmath import asin, atan2, cos, sin, sincos  # noqa: F401

    SOURCE = "quadload.vecmath"
except ImportError:  # pragma: no cover
    SOURCE = "numpy"

    @kernel(inline=True)
    def sin(x):
        return np.sin(x)

    @kernel(inline=True)
    def cos(x):
        return np.cos(x)

    @kernel(inline=True)
    def asin(x):
        return np.arcsin(x)

    @kernel(inline=True)
    def atan2(y, x):
        return np.arctan2(y, x)

    @kernel(inline=True)
    def sincos(x):
        return np.sin(x), np.cos(x)


@kernel(inline=True)
def tan(x):
    """``sin(x) / cos(x)``."""
    return sin(x) / cos(x)


@kernel(inline=True)
def fmod_py(a, b):
    """Python's ``a % b`` for floats: ``a - b floor(a / b)`` (sign of ``b``)."""
    return a - b * np.floor(a / b)
