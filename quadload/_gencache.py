"""Generated kernels that numba can cache on disk.

numba caches a compiled function (``njit(cache=True)``) only when its source lives in a file,
and it keys the cache on the function's qualified name and that file's time stamp -- not on the
values of the globals the function reads, which it compiles in as constants. The lane kernels
(:mod:`quadload.engine.lanes`) are generated at run time from the controllers' own sources, so here
they get both things numba needs:

* the generated source is written once to ``<NUMBA_CACHE_DIR>/generated/<name>.py`` (the
  folder is already keyed on a digest of the package's sources, :mod:`quadload._jit`) and
  executed as that file, so numba finds the source and its stamp;
* the name carries a digest of everything the compiled code depends on (:func:`digest`): the
  generated source (the controllers' laws are inlined into it), the values of the plain
  globals and arrays it reads, the compile options. Two kernels that differ in any of these
  never share a name, so numba never loads one in place of the other.

A global the digest cannot vouch for (an object from outside this package, numpy and numba
that is not a number, string, tuple or array) makes :func:`digest` return None; the kernel is
then compiled in memory, once per process, as before.
"""

from __future__ import annotations

import ast
import hashlib
import os
import sys
import tempfile
import types
from pathlib import Path

import numpy as np

from ._jit import _source_digest

__all__ = ["digest", "define", "generated_dir", "note_llvm_option"]

_PLAIN = (bool, int, float, complex, str, bytes, type(None))
#: Process-wide LLVM options in force (they change the code of every kernel compiled after
#: them, so they are part of every digest).
_LLVM_OPTIONS: list = []


def note_llvm_option(option: str) -> None:
    """Record a process-wide LLVM option (e.g. ``-force-vector-width=8``) set with
    ``llvmlite.binding.set_option``: digests taken after it differ from those before."""
    _LLVM_OPTIONS.append(str(option))


def generated_dir() -> Path:
    """The folder of generated sources: beside numba's cache files, keyed like them."""
    return Path(os.environ["NUMBA_CACHE_DIR"]) / "generated"


def _home(obj) -> str:
    """The module an object (a module, class, function or kernel) comes from."""
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    mod = getattr(obj, "__module__", None)
    if mod is None and (hasattr(obj, "py_func") or isinstance(obj, types.FunctionType)):
        return ""  # a function or kernel made by exec: from no module, so not trusted
    return mod if isinstance(mod, str) else type(obj).__module__


def _trusted(mod: str) -> bool:
    """This package (the cache folder's digest covers it) or a library numba pins."""
    return mod.split(".")[0] in ("quadload", "numpy", "math", "cmath", "numba")


def _named(val, mod: str) -> bool:
    """Whether ``val`` is what its module and qualified name give back: a module-level
    definition, not a copy made at run time under a counter's name (the simulator's rebound
    kernels, an I/O-system law), which a name would not tell apart across processes."""
    if isinstance(val, types.ModuleType):
        return True
    qual = getattr(val, "__qualname__", None) or getattr(
        getattr(val, "py_func", None), "__qualname__", "")
    obj = sys.modules.get(mod)
    for part in qual.split("."):
        obj = getattr(obj, part, None) if obj is not None else None
    return obj is not None and obj is val


def _value_key(val, depth=0):
    """A string fixing ``val`` as compiled code sees it, or None when it cannot be fixed."""
    if depth > 4:
        return None
    if isinstance(val, _PLAIN):
        return f"{type(val).__name__}:{val!r}"
    if isinstance(val, np.generic):
        return f"{val.dtype.str}:{val.tobytes().hex()}"
    if isinstance(val, np.ndarray):
        a = np.ascontiguousarray(val)
        return (f"ndarray:{a.dtype.str}:{a.shape}:"
                f"{hashlib.sha256(a.tobytes()).hexdigest()}")
    if isinstance(val, tuple):  # a layout's offsets (a namedtuple): names and values
        parts = [_value_key(v, depth + 1) for v in val]
        if None in parts:
            return None
        return f"{getattr(val, '_fields', '')}(" + ",".join(parts) + ")"
    if isinstance(val, (types.ModuleType, type, types.FunctionType, types.BuiltinFunctionType)) \
            or hasattr(val, "py_func"):
        mod = _home(val)
        if _trusted(mod) and _named(val, mod):
            return f"{mod}:{getattr(val, '__qualname__', getattr(val, '__name__', ''))}"
    return None  # a user's object or kernel the generated code reads: not fixed by its name


def digest(source: str, glb: dict, options) -> str | None:
    """Digest of a generated kernel: ``source``, the globals of ``glb`` it reads (values of
    plain ones and arrays; modules and kernels of this package or of numpy/numba by name) and
    the compile ``options``; None when one of those globals cannot be fixed that way (a user's
    object or a user's kernel it calls without inlining): the kernel is then not cached on
    disk.

    Examples
    --------
    >>> digest("def f(x):\n    return x * K", {"K": 2.0}, ()) != digest(
    ...     "def f(x):\n    return x * K", {"K": 3.0}, ())
    True
    """
    h = hashlib.sha256(source.encode())
    # the package's sources: what "trusted by name" below relies on, also when the cache
    # folder is not the digest-keyed default (NUMBA_CACHE_DIR set by the user)
    h.update(_source_digest().encode())
    h.update(repr((options, _LLVM_OPTIONS)).encode())
    used = {n.id for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Name)}
    for name in sorted(k for k in glb if k in used and not k.startswith("__")):
        key = _value_key(glb[name])
        if key is None:
            return None
        h.update(f"\n{name}={key}".encode())
    return h.hexdigest()[:20]


def define(source: str, glb: dict, name: str):
    """The function ``name`` of ``source`` executed as a file of :func:`generated_dir`, with
    the globals ``glb``; None when the folder cannot be written (the caller then compiles in
    memory).

    The file is written once (atomically: a temporary file renamed into place), and never
    rewritten while its content is unchanged, so numba's cache of it stays valid across
    processes.
    """
    folder = generated_dir()
    path = folder / f"{name}.py"
    text = "# generated by quadload (quadload._gencache); safe to delete\n" + source
    try:
        if not path.is_file() or path.read_text() != text:
            folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            os.replace(tmp, path)
    except OSError:
        return None
    mod = types.ModuleType(f"quadload._generated.{name}")
    mod.__file__ = str(path)
    mod.__dict__.update(glb)
    mod.__dict__["__name__"] = mod.__name__
    exec(compile(text, str(path), "exec"), mod.__dict__)
    # importable by name: numba's cached code rebuilds its environment from the module
    sys.modules[mod.__name__] = mod
    return mod.__dict__[name]
