"""Packed-vector layouts generated from named fields: the one way the toolkit indexes a packed
parameter, state or output vector.

A :class:`Layout` is an ordered list of ``(name, width)`` fields. It gives each field an offset,
packs values into a float vector by name (every field must be given, with its width), and
exposes the offsets as a namedtuple of ints (:attr:`Layout.at`) that compiled kernels read as
compile-time constants: ``P[_P.c1 + 2]`` instead of ``P[2]``.

Example
-------
>>> L = Layout([("c1", 3), ("gamma1", 1)])
>>> L.at.gamma1, L.size
(3, 4)
>>> L.pack(c1=(1, 2, 3), gamma1=0.5).tolist()
[1.0, 2.0, 3.0, 0.5]
"""

from __future__ import annotations

from collections import namedtuple
from functools import lru_cache

import numpy as np

__all__ = ["Layout"]


@lru_cache(maxsize=None)
def _offsets_type(names: tuple):
    """The offsets' namedtuple class for field ``names``: made once (making one costs about
    0.3 ms, and a simulation builds its controllers' layouts on every call)."""
    return namedtuple("Offsets", names)


class Layout:
    """Named fields of a packed float vector.

    Parameters
    ----------
    fields : sequence of (str, int)
        Field names (valid identifiers, unique) and widths (>= 1), in order.
    start : int
        Offset of the first field (default 0).
    """

    def __init__(self, fields, start: int = 0):
        self.fields = tuple((str(n), int(w)) for n, w in fields)
        names = [n for n, _ in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"layout field names repeat: {names}")
        for n, w in self.fields:
            if not n.isidentifier() or w < 1:
                raise ValueError(f"layout field {n!r} of width {w}: names must be identifiers "
                                 "and widths >= 1")
        self.start = int(start)
        off = self.start
        self.slices = {}
        for n, w in self.fields:
            self.slices[n] = slice(off, off + w)
            off += w
        self.size = off - self.start
        self.stop = off
        self.at = _offsets_type(tuple(names) or ("empty",))(
            *([s.start for s in self.slices.values()] or [self.start]))

    @property
    def widths(self) -> dict:
        return dict(self.fields)

    def __contains__(self, name) -> bool:
        return name in self.slices

    def __getitem__(self, name) -> slice:
        return self.slices[name]

    def extend(self, fields) -> "Layout":
        """This layout followed by ``fields``."""
        return Layout(self.fields + tuple(fields), self.start)

    def pack(self, out=None, **values) -> np.ndarray:
        """Vector (``size``,) holding ``values`` by name; every field is required."""
        missing = [n for n, _ in self.fields if n not in values]
        extra = sorted(set(values) - set(self.slices))
        if missing or extra:
            raise ValueError(f"layout pack: missing fields {missing}, unknown fields {extra}")
        P = np.zeros(self.stop) if out is None else out
        for n, w in self.fields:
            v = np.asarray(values[n], dtype=float).reshape(-1)
            if v.size != w:
                raise ValueError(f"layout pack: field {n!r} has {v.size} values; its width is {w}")
            P[self.slices[n]] = v
        return P

    def unpack(self, P) -> dict:
        """Values by name (floats for width 1, arrays otherwise)."""
        out = {}
        for n, w in self.fields:
            v = np.asarray(P[self.slices[n]], dtype=float)
            out[n] = float(v[0]) if w == 1 else v
        return out

    def __repr__(self):
        return f"Layout({list(self.fields)!r}, start={self.start})"
