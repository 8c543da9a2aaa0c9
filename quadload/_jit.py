"""The one place that decides whether kernels are compiled with numba.

``kernel`` compiles a function with ``numba.njit(cache=True)``; the plain Python function stays
available as ``.py_func`` so the same source serves numpy-vectorised public functions. Set the
environment variable ``QUADLOAD_NO_JIT=1`` to run everything as plain Python (slow; for
debugging and coverage).
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=1)
def _source_digest() -> str:
    """Hash of every module of the package and its subpackages: numba's cache only tracks the
    file a kernel is defined in, not the kernels it calls from other files, so the cache folder
    is keyed on all."""
    h = hashlib.sha256()
    root = Path(__file__).parent
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


if "NUMBA_CACHE_DIR" not in os.environ:
    _base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(_base, "quadload", "numba-" + _source_digest())

try:  # pragma: no cover - exercised implicitly
    if os.environ.get("QUADLOAD_NO_JIT", "") not in ("", "0"):
        raise ImportError
    import numba

    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False


def kernel(fn=None, *, parallel: bool = False, inline: bool = False, nogil: bool = False):
    """Decorator: compile ``fn`` with numba when available, else return it unchanged.

    ``inline=True`` inlines it into its callers at numba's level (no call boundary): for thin
    dispatchers and laws in the hot loop. Its array arguments become local aliases, which
    numba still reference-counts (atomically) unless they are :func:`borrowed`.
    ``nogil=True`` releases the GIL while it runs (called from several Python threads)."""

    def wrap(f):
        if HAVE_NUMBA:
            return numba.njit(cache=True, parallel=parallel, error_model="numpy", nogil=nogil,
                              inline="always" if inline else "never")(f)
        f.py_func = f
        return f

    return wrap(fn) if fn is not None else wrap


def prange(*args):
    """``numba.prange`` inside compiled kernels, ``range`` otherwise."""
    return range(*args)


if HAVE_NUMBA:
    prange = numba.prange  # noqa: F811


def borrowed(a):
    """``a`` without ownership (inside compiled kernels): the same data, shape and strides with
    a null memory-info pointer, so numba's reference counting of every alias of it (each
    argument of an inlined kernel is one) compiles to nothing. Only for arrays that outlive
    every use of the borrowed one (a kernel's arguments, or rows of them); plain Python: ``a``.
    """
    return a


if HAVE_NUMBA:
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def _borrowed(typingctx, arr):
        def codegen(context, builder, sig, args):
            ary = cgutils.create_struct_proxy(sig.args[0])(context, builder, value=args[0])
            ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
            return ary._getvalue()

        return arr(arr), codegen

    def _borrow(a):
        return _borrowed(a)

    _borrow.__doc__ = borrowed.__doc__
    borrowed = numba.njit(inline="always")(_borrow)  # noqa: F811
