"""Maths of the lane kernels (:mod:`quadload.engine._lanify` replaces numpy's functions by these).

``sin``, ``cos``, ``asin``, ``atan2`` come from :mod:`quadload.vecmath` (branch-free polynomials
that LLVM vectorises; numpy's would put a library call per lane into the lane loop and keep it
scalar). ``tan = sin / cos``; ``fmod_py`` is Python's float ``%`` (the
result takes the sign of the divisor) as ``a - b floor(a / b)``, branch-free.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..vecmath import asin, atan2, cos, sin, sincos  # noqa: F401

__all__ = ["sin", "cos", "sincos", "asin", "atan2", "tan", "fmod_py"]


@kernel(inline=True)
def tan(x):
    """``sin(x) / cos(x)``."""
    return sin(x) / cos(x)


@kernel(inline=True)
def fmod_py(a, b):
    """Python's ``a % b`` for floats: ``a - b floor(a / b)`` (sign of ``b``)."""
    return a - b * np.floor(a / b)
