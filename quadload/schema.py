"""One declarative schema for every TOML file the toolkit reads.

A table's schema is derived from a dataclass: each field's type annotation gives the TOML type
it accepts, so a field added to a dataclass is accepted (and type-checked) in its file with no
further code. The rules, strict on purpose:

* ``float`` -> a TOML integer or float (a bool or a string is not a number);
* ``int`` -> a TOML integer (a float such as ``1.7`` is refused, not truncated);
* ``bool`` -> true/false; ``str`` -> a string;
* ``tuple`` -> an array, of numbers or, when the default holds strings or is empty, of strings;
* a dataclass -> a table, checked by that dataclass's schema;
* ``X | None`` -> X (``None`` only from Python, TOML has no null).

Unknown keys are refused. A field's ``metadata`` may add a range (``gt``, ``ge``, ``lt``,
``le``, ``finite``, also applied to array items), ``choices``, ``length`` or ``min_length`` of
an array, ``toml`` (override of the derived type: ``"numbers"``, ``"strings"``, ...),
``optional`` (may be absent though the dataclass has no default) or ``toml=False`` (not in the
table). Ranges the dataclasses check themselves in ``__post_init__`` are not repeated here: the
dataclass is built from the checked values and its ``ValueError`` is re-worded with the file and
the table.

Every message names the file, the field (``table.field[index]``), the value as TOML spells it
(plain numbers, never a numpy repr) and the valid type or range. The file-level layouts are
:data:`FILES`.

Examples
--------
>>> from quadload.params import Gains
>>> build(Gains, {"gamma1": 0.4}, source="g.toml", path="gains.").gamma1
0.4
>>> try:
...     build(Gains, {"gamma1": True}, source="g.toml", path="gains.")
... except ValueError as e:
...     print(e)
g.toml: gains.gamma1=true is a bool; valid type: number
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import math
import typing
from pathlib import Path  # noqa: F401 (used by the doctests)

from .io import read_toml

__all__ = ["SchemaError", "show", "field_specs", "check_table", "build", "load_table",
           "load_file", "FILES", "register_file"]


class SchemaError(ValueError):
    """A TOML value of the wrong type, out of range, or an unknown key."""


# ----------------------------------------------------------------------------- plain values
def show(v) -> str:
    """``v`` as TOML spells it: ``true``, ``"abc"``, ``0.5``, ``[1, 2]`` (never a numpy repr).

    Parameters
    ----------
    v : object

    Returns
    -------
    str
    """
    if hasattr(v, "item") and not isinstance(v, (list, tuple, dict, str)):
        try:
            v = v.item()  # numpy scalar -> Python scalar
        except (TypeError, ValueError):
            pass
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(show(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {show(x)}" for k, x in v.items()) + "}"
    if v is None:
        return "none"
    return str(v)


def _kind_of(v) -> str:
    if isinstance(v, bool):
        return "a bool"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a float"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, (list, tuple)):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    return f"a {type(v).__name__}"


# ----------------------------------------------------------------------------- field specs
@dataclasses.dataclass(frozen=True)
class Spec:
    """The TOML shape of one field: ``kind`` and its limits."""

    name: str
    kind: str  # number, integer, bool, string, numbers, strings, table, any
    table: type | None = None  # the dataclass of a nested table
    required: bool = False
    nullable: bool = False
    meta: dict = dataclasses.field(default_factory=dict)

    def expected(self) -> str:
        text = {"number": "number", "integer": "integer", "bool": "bool (true/false)",
                "string": "string", "numbers": "array of numbers",
                "strings": "array of strings", "table": "table", "any": "any"}[self.kind]
        rng = _range_text(self.meta)
        if self.kind in ("numbers", "strings"):
            n = self.meta.get("length")
            if n is not None:
                text = f"array of {n} " + text.split(" of ")[1]
            elif self.meta.get("min_length"):
                text = f"non-empty {text}"
            if rng:
                text += f", each {rng}"
        elif rng:
            text += f" {rng}"
        if "choices" in self.meta:
            text += f", one of {list(self.meta['choices'])}"
        return text


def _range_text(meta) -> str:
    parts = []
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in meta:
            parts.append(f"{op} {show(meta[key])}")
    return " and ".join(parts)


def _in_range(v, meta) -> bool:
    return not (("gt" in meta and not v > meta["gt"]) or ("ge" in meta and not v >= meta["ge"])
                or ("lt" in meta and not v < meta["lt"]) or ("le" in meta and not v <= meta["le"]))


def _derive_kind(hint, f) -> tuple[str, type | None, bool]:
    """(kind, nested dataclass, nullable) of a resolved annotation."""
    nullable = False
    args = typing.get_args(hint)
    if args and type(None) in args:  # X | None
        rest = [a for a in args if a is not type(None)]
        nullable = True
        hint = rest[0] if len(rest) == 1 else typing.Any
    origin = typing.get_origin(hint) or hint
    if hint is bool:
        return "bool", None, nullable
    if hint is int:
        return "integer", None, nullable
    if hint is float:
        return "number", None, nullable
    if hint is str:
        return "string", None, nullable
    if origin in (tuple, list):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else ())
        items = list(default) if isinstance(default, (tuple, list)) else []
        numeric = bool(items) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                      for x in items)
        return ("numbers" if numeric else "strings"), None, nullable
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return "table", hint, nullable
    if origin is dict:
        return "table", None, nullable
    return "any", None, nullable


@functools.cache
def field_specs(cls) -> dict:
    """``{name: Spec}`` of the TOML fields of dataclass ``cls`` (derived from its annotations)."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # an annotation that does not resolve: fall back on the defaults' types
        hints = {}
    out = {}
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        toml = meta.pop("toml", None)
        if toml is False or f.name.startswith("_"):
            continue
        hint = hints.get(f.name)
        if hint is None:
            hint = type(f.default) if f.default not in (dataclasses.MISSING, None) else typing.Any
        kind, nested, nullable = _derive_kind(hint, f)
        if isinstance(toml, str):
            kind, nested = toml, None
        has_default = (f.default is not dataclasses.MISSING
                       or f.default_factory is not dataclasses.MISSING)
        required = not has_default and not meta.pop("optional", False)
        meta.pop("optional", None)
        out[f.name] = Spec(f.name, kind, nested, required, nullable, meta)
    return out


# ----------------------------------------------------------------------------- checking
def _fail(source, path, v, problem, expected) -> SchemaError:
    pre = f"{source}: " if source else ""
    return SchemaError(f"{pre}{path}={show(v)} {problem}; {expected}")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(spec: Spec, v, source, path):
    """The checked (and converted) value of one field."""
    k, meta = spec.kind, spec.meta
    exp = f"valid type: {spec.expected()}"
    if type(v).__module__ == "numpy" and hasattr(v, "tolist"):  # from Python, not TOML
        v = v.tolist()
    if v is None and spec.nullable:
        return None
    if k == "any":
        return v
    if k == "bool":
        if not isinstance(v, bool):
            raise _fail(source, path, v, f"is {_kind_of(v)}", exp)
        return v
    if k == "string":
        if not isinstance(v, str):
            raise _fail(source, path, v, f"is {_kind_of(v)}", exp)
        if "choices" in meta and v not in meta["choices"]:
            raise _fail(source, path, v, "is not valid", f"valid values: {list(meta['choices'])}")
        return v
    if k in ("number", "integer"):
        if k == "integer" and not (isinstance(v, int) and not isinstance(v, bool)):
            raise _fail(source, path, v, f"is {_kind_of(v)}", exp)
        if not _number(v):
            raise _fail(source, path, v, f"is {_kind_of(v)}", exp)
        if isinstance(v, int) and not -2**63 <= v < 2**63:  # TOML integers are 64-bit
            raise _fail(source, path, v, "is outside the 64-bit integer range of TOML",
                        "valid range: [-2^63, 2^63 - 1]"
                        + (f" and {_range_text(meta)}" if _range_text(meta) else ""))
        if isinstance(v, float) and math.isnan(v):
            raise _fail(source, path, v, "is not a number", exp)
        if meta.get("finite") and not math.isfinite(v):
            raise _fail(source, path, v, "is not finite", f"valid range: finite, "
                                                          f"{_range_text(meta) or 'real'}")
        if not _in_range(v, meta):
            raise _fail(source, path, v, "is out of range", f"valid range: {_range_text(meta)}")
        if "choices" in meta and v not in meta["choices"]:
            raise _fail(source, path, v, "is not valid", f"valid values: {list(meta['choices'])}")
        return float(v) if k == "number" else int(v)
    if k in ("numbers", "strings"):
        if not isinstance(v, (list, tuple)):
            raise _fail(source, path, v, f"is {_kind_of(v)}", exp)
        n = meta.get("length")
        if n is not None and len(v) != n:
            raise _fail(source, path, v, f"has {len(v)} entries", exp)
        if len(v) < meta.get("min_length", 0):
            raise _fail(source, path, v, "is empty", exp)
        item = Spec(spec.name, "number" if k == "numbers" else "string",
                    meta={m: meta[m] for m in ("gt", "ge", "lt", "le", "choices", "finite")
                          if m in meta})
        return tuple(_check_value(item, x, source, f"{path}[{i}]") for i, x in enumerate(v))
    if k == "table":
        if not isinstance(v, dict):
            raise _fail(source, path, v, f"is {_kind_of(v)}", f"valid type: table [{path}]")
        if spec.table is not None:
            return check_table(spec.table, v, source=source, path=f"{path}.")
        return v
    raise AssertionError(k)  # pragma: no cover


def check_table(cls, data, *, source: str = "", path: str = "") -> dict:
    """Check ``data`` against the schema of dataclass ``cls``; the converted values.

    Parameters
    ----------
    cls : dataclass type
    data : dict
        The parsed TOML table.
    source : str
        File name for the messages.
    path : str
        Prefix of the field names in the messages (``"plant."``).

    Returns
    -------
    dict
        The values, arrays as tuples, numbers as floats, nested tables as dicts of such values.

    Raises
    ------
    SchemaError
        Naming the file, the field, the value and the valid type or range.
    """
    where = path.rstrip(".") or cls.__name__
    if not isinstance(data, dict):
        raise _fail(source, where, data, f"is {_kind_of(data)}", f"valid type: table [{where}]")
    specs = field_specs(cls)
    for key in data:
        if key not in specs:
            raise _fail(source, f"{path}{key}", data[key], "is not a known field",
                        f"valid fields of [{where}]: {sorted(specs)}")
    for name, spec in specs.items():
        if spec.required and name not in data:
            raise SchemaError(f"{source + ': ' if source else ''}{path}{name} is missing; "
                              f"valid type: {spec.expected()}")
    return {k: _check_value(specs[k], v, source, f"{path}{k}") for k, v in data.items()}


def build(cls, data, *, source: str = "", path: str = "", base=None):
    """``cls(**checked data)`` (over the fields of ``base`` if given), errors re-worded.

    A ``ValueError`` of the dataclass's own range checks (``"m_l=-1.0 is out of range ..."``) is
    re-raised as ``"FILE: plant.m_l=-1.0 is out of range ..."``.

    Parameters
    ----------
    cls : type
        A dataclass.
    data : dict
        Its TOML table.
    source : str
        The file, for messages.
    path : str
        The table's dotted prefix (``"plant."``), for messages.
    base : dataclass instance, optional
        Values of the fields ``data`` leaves out.

    Returns
    -------
    instance of cls
    """
    vals = check_table(cls, data, source=source, path=path)
    for name, spec in field_specs(cls).items():  # nested tables become their dataclasses
        if spec.table is not None and isinstance(vals.get(name), dict):
            sub_base = getattr(base, name, None) if base is not None else None
            vals[name] = build(spec.table, data[name], source=source, path=f"{path}{name}.",
                               base=sub_base)
    try:
        if base is not None:
            return dataclasses.replace(base, **vals)
        return cls(**vals)
    except (ValueError, TypeError) as exc:
        pre = f"{source}: " if source else ""
        raise SchemaError(f"{pre}{path}{exc}") from None


# ----------------------------------------------------------------------------- files
def _resolve(ref):
    if isinstance(ref, str):
        mod, _, name = ref.partition(":")
        return getattr(importlib.import_module(mod), name)
    return ref


# file kind -> {top-level key: dataclass (a table of its fields) or ("map", dataclass): a table of
# named tables}; "bare" names the table whose fields may also stand at the top level.
FILES = {
    "scenario file": {"tables": {"scenario": "quadload.scenarios:Scenario",
                                 "plant": "quadload.params:PlantParams",
                                 "wind": "quadload.params:WindParams",
                                 "mass_schedule": "quadload.trajectory:MassSchedule",
                                 "reference": "quadload.trajectory:Helix",
                                 "gains": "quadload.params:Gains",
                                 "control": "quadload.plant.sampling:ControlParams",
                                 "sensors": "quadload.plant.sampling:SensorParams",
                                 "cable": "quadload.plant.slack:CableTable",
                                 "initial": "quadload.plant.slack:InitialTable",
                                 "controller": ("map", None)},
                      "required": ("scenario",)},
    "gains file": {"tables": {"gains": "quadload.params:Gains"}, "bare": "gains"},
    "report config": {"tables": {"plant": "quadload.params:PlantParams",
                                 "wind": "quadload.params:WindParams",
                                 "gains": "quadload.params:Gains"}},
    # a reading overlays scenario-file tables; [controller.NAME] is checked against that
    # controller's own dataclass by quadload.readings
    "reading file": {"tables": {"reading": "quadload.readings:ReadingInfo",
                                "scenario": "quadload.readings:ReadingScenario",
                                "plant": "quadload.params:PlantParams",
                                "wind": "quadload.params:WindParams",
                                "gains": "quadload.params:Gains",
                                "controller": ("map", None)}},
}



def register_file(kind: str, layout: dict) -> None:
    """Add a file kind to :data:`FILES`: how a module outside the core (the analysis' gain
    limits) declares its TOML file, so the core never names it.

    Parameters
    ----------
    kind : str
        The file kind (used in messages, e.g. ``"limits file"``).
    layout : dict
        ``{"tables": {name: dataclass}, "bare": name}`` as the entries of :data:`FILES`.

    Returns
    -------
    None
    """
    FILES[kind] = layout

def check_file(data: dict, kind: str, *, source: str = "") -> dict:
    """Check the layout of a parsed TOML file of ``kind`` (a key of :data:`FILES`) and the
    types of every table; the checked tables ``{name: dict}`` (a ``bare`` file's top-level keys
    become its table)."""
    lay = FILES[kind]
    tables = lay["tables"]
    bare = lay.get("bare")
    if bare and bare not in data:
        data = {bare: data}
    for key in data:
        if key not in tables:
            raise _fail(source, key, data[key], "is not a known table",
                        f"valid tables of a {kind}: {sorted(tables)}")
    for req in lay.get("required", ()):
        if req not in data:
            raise SchemaError(f"{source}: table [{req}] is missing; a {kind} needs it")
    out = {}
    for key, v in data.items():
        ref = tables[key]
        if isinstance(ref, tuple):  # a table of named tables: [controller.NAME]
            cls = _resolve(ref[1]) if ref[1] is not None else None
            if not isinstance(v, dict):
                raise _fail(source, key, v, f"is {_kind_of(v)}",
                            f"valid type: tables [{key}.NAME]")
            out[key] = {}
            for name, sub in v.items():
                if cls is None:  # each named table is checked by its owner (a controller's
                    # own parameter dataclass: quadload.scenarios.scenario_from_dict)
                    if not isinstance(sub, dict):
                        raise _fail(source, f"{key}.{name}", sub, f"is {_kind_of(sub)}",
                                    f"valid type: a table [{key}.{name}]")
                    out[key][name] = dict(sub)
                    continue
                out[key][name] = check_table(cls, sub, source=source, path=f"{key}.{name}.")
        else:
            out[key] = check_table(_resolve(ref), v, source=source, path=f"{key}.")
    return out


def load_file(path, kind: str) -> dict:
    """Read the TOML file ``path`` and check it as a ``kind`` file (see :func:`check_file`).

    Returns the raw tables (as parsed; :func:`build` turns one into its dataclass).

    Parameters
    ----------
    path : path-like
    kind : str
        A key of :data:`FILES`.

    Returns
    -------
    dict
        ``{table: dict}``.
    """
    data = read_toml(path, kind)
    lay = FILES[kind]
    check_file(data, kind, source=str(path))
    bare = lay.get("bare")
    if bare and bare not in data:
        data = {bare: data}
    return data


def load_table(path, kind: str):
    """The dataclass of a one-table file (``gains file``, ``limits file``), checked and built.

    Parameters
    ----------
    path : path-like
    kind : str
        ``"gains file"`` or ``"limits file"``.

    Returns
    -------
    dataclass instance

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "g.toml")
    >>> _ = Path(p).write_text("[gains]\\ngamma1 = 0.4\\n")
    >>> load_table(p, "gains file").gamma1
    0.4
    """
    data = load_file(path, kind)
    name = FILES[kind]["bare"]
    cls = _resolve(FILES[kind]["tables"][name])
    return build(cls, data[name], source=str(path), path=f"{name}.")
