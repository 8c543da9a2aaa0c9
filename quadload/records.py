"""Records: a computation's result as frozen data with one JSON form.

The analysis computes, records and renders: the rooms that compute return a :class:`Record`
(a frozen dataclass whose fields are the result's top-level entries), and only the report and
the command line turn records into text. A record reads like the mapping the renderers were
written against (``rec["verdict"]``, ``rec.get("lmi")``, ``"lmi" in rec``), cannot be changed
in place (:meth:`Record.replace` makes a new one), and :meth:`Record.to_json` gives the strict
JSON form the CLI's ``--json`` prints (numpy scalars and arrays as numbers and lists,
non-finite floats as ``null``, nested records in their JSON form).

An optional entry a result does not carry is :data:`ABSENT`: it is neither a key nor in the
JSON, so a record's JSON equals the dict it replaces.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["Record", "ABSENT", "jsonable"]


class _Absent:
    """The value of an optional field a record does not carry."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "ABSENT"

    def __bool__(self) -> bool:
        return False


#: The value of an optional field that a record does not carry (not a key, not in the JSON).
ABSENT = _Absent()


def jsonable(obj):
    """``obj`` in strict JSON form.

    Parameters
    ----------
    obj : object
        A record, mapping, sequence, numpy scalar or array, path, or a JSON scalar.

    Returns
    -------
    object
        Dicts, lists, str, int, float (finite) and None only.

    Examples
    --------
    >>> jsonable({"a": np.float64(1.5), "b": np.array([1, 2]), "c": float("nan")})
    {'a': 1.5, 'b': [1, 2], 'c': None}
    """
    if isinstance(obj, Record):
        return obj.to_json()
    if isinstance(obj, Mapping):
        return {str(k) if not isinstance(k, str) else k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


@dataclasses.dataclass(frozen=True)
class Record(Mapping):
    """Base of every result record: subclasses are frozen dataclasses declaring the fields.

    The mapping protocol runs over the fields whose value is not :data:`ABSENT`, in
    declaration order.

    Examples
    --------
    >>> @dataclasses.dataclass(frozen=True)
    ... class Point(Record):
    ...     x: float
    ...     note: str = ABSENT
    >>> p = Point(1.0)
    >>> p["x"], "note" in p, p.to_json()
    (1.0, False, {'x': 1.0})
    """

    def _names(self):
        return [f.name for f in dataclasses.fields(self)
                if getattr(self, f.name) is not ABSENT]

    def __getitem__(self, key):
        if isinstance(key, str) and key in self.__dataclass_fields__:
            v = getattr(self, key)
            if v is not ABSENT:
                return v
        raise KeyError(key)

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def to_json(self) -> dict:
        """The record in strict JSON form (:func:`jsonable` of every present field).

        Returns
        -------
        dict
        """
        return {k: jsonable(getattr(self, k)) for k in self._names()}

    def replace(self, **changes) -> "Record":
        """A new record of the same type with ``changes`` applied.

        Parameters
        ----------
        **changes
            Field values.

        Returns
        -------
        Record
        """
        return dataclasses.replace(self, **changes)

    @classmethod
    def of(cls, data: Mapping) -> "Record":
        """The record of a result assembled as a mapping (every key a declared field).

        Parameters
        ----------
        data : Mapping

        Returns
        -------
        Record

        Raises
        ------
        TypeError
            Naming the keys that are not fields of the record.
        """
        names = set(cls.__dataclass_fields__)
        extra = [k for k in data if k not in names]
        if extra:
            raise TypeError(f"{cls.__name__} has no fields {extra}; fields: {sorted(names)}")
        return cls(**data)
