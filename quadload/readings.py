"""Readings: named bundles of the paper's open choices, applied on top of a scenario.

A reading is a TOML file with a ``[reading]`` table (``name``, ``description``,
``assumptions``) and any of the scenario file's ``[wind]``, ``[plant]``, ``[gains]`` and
``[controller.NAME]`` tables; its fields are ordinary scenario-file fields (for instance
``[wind] rate_form = "printed"``, ``[controller.designed] mass_law = "composite"``), merged into
each scenario: ``[wind]`` only where the scenario has wind, ``[controller.NAME]`` only where the
scenario runs NAME. The built-in readings (``quadload/scenario_data/readings``):

* ``project``: the toolkit's defaults (changes nothing);
* ``printed``: Eq. (8) as printed (first-order v, w; G_q, G_r without the s), Eq. (9) literal
  ``lambda V^2``, Eq. (13) literal;
* ``printed+composite``: as ``printed``, with the composite mass law (not the paper's);
* ``body``: as ``project``, with the rotors' thrust along the body axis, ``|U| R(eta) e3``
  (``[scenario] thrust_model = "body"``; the other readings keep the scenario's
  ``"commanded"``).

A reading's ``[scenario]`` table may set ``thrust_model`` only (:class:`ReadingScenario`).

Every field is checked against every built-in scenario by :func:`load_reading` before anything
runs; an error names the file, the field and the valid values.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

from .controllers import REGISTRY, make_controller
from .params import Gains, PlantParams, WindParams

__all__ = ["Reading", "BUILTIN_READINGS", "load_reading", "load_readings", "apply_reading"]

BUILTIN_READINGS = ("project", "printed", "printed+composite", "body")
# each [controller.NAME]: that controller's own dataclass; [scenario]: ReadingScenario
_TABLES = {"reading": None, "scenario": None, "wind": WindParams, "plant": PlantParams,
           "gains": Gains, "controller": None}
_READING_KEYS = ("name", "description", "assumptions")


@dataclass(frozen=True)
class Reading:
    """A reading: its name, what it says, and the scenario-file tables it overlays."""

    name: str
    description: str
    assumptions: tuple
    overlay: dict
    source: str

    def to_dict(self) -> dict:
        """The reading as a plain dict (name, description, assumptions, overlay, source)."""
        return {"name": self.name, "description": self.description,
                "assumptions": list(self.assumptions), "overlay": copy.deepcopy(self.overlay),
                "source": self.source}


@dataclass(frozen=True)
class ReadingScenario:
    """The ``[scenario]`` table of a reading file: the scenario settings a reading may set."""

    thrust_model: str = field(default="commanded",
                              metadata={"choices": ("commanded", "body")})


def _names(cls):
    return sorted(f.name for f in fields(cls))


def _check_keys(data: dict, source: str) -> None:
    bad = set(data) - set(_TABLES)
    if bad:
        raise ValueError(f"{source}: unknown table(s) {sorted(bad)}; valid tables: "
                         f"{sorted(_TABLES)}")
    for key, val in data.items():
        if not isinstance(val, dict):
            raise ValueError(f"{source}: [{key}] must be a table")
    rd = data.get("reading", {})
    bad = set(rd) - set(_READING_KEYS)
    if bad:
        raise ValueError(f"{source}: unknown field(s) reading.{sorted(bad)}; valid fields: "
                         f"{list(_READING_KEYS)}")
    for key in ("wind", "plant", "gains"):
        bad = set(data.get(key, {})) - set(_names(_TABLES[key]))
        if bad:
            raise ValueError(f"{source}: unknown field(s) {key}.{sorted(bad)}; valid fields: "
                             f"{_names(_TABLES[key])}")
    for name, tab in data.get("controller", {}).items():
        if name not in REGISTRY:
            raise ValueError(f"{source}: [controller.{name}] names an unknown controller; valid "
                             f"names: {sorted(REGISTRY)}")
        if not isinstance(tab, dict):
            raise ValueError(f"{source}: [controller.{name}] must be a table")
        valid = _names(type(make_controller(name)))
        bad = set(tab) - set(valid)
        if bad:
            raise ValueError(f"{source}: unknown field(s) controller.{name}.{sorted(bad)}; "
                             f"valid fields: {valid}")


@dataclass(frozen=True)
class ReadingInfo:
    """The ``[reading]`` table of a reading file (its schema, :mod:`quadload.schema`)."""

    name: str = ""
    description: str = ""
    assumptions: tuple = ()


def _from_dict(data: dict, source: str, default_name: str) -> Reading:
    from .schema import check_file

    check_file(data, "reading file", source=source)  # types strict, tables, unknown keys
    _check_keys(data, source)
    rd = data.get("reading", {})
    assumptions = rd.get("assumptions", [])
    if not isinstance(assumptions, list) or not all(isinstance(a, str) for a in assumptions):
        raise ValueError(f"{source}: reading.assumptions must be a list of strings")
    reading = Reading(name=str(rd.get("name", default_name)),
                      description=str(rd.get("description", "")),
                      assumptions=tuple(assumptions),
                      overlay={k: v for k, v in data.items() if k != "reading"}, source=source)
    from .scenarios import builtin_scenario

    for n in (1, 2, 3):  # every value checked by the dataclasses, before any run
        apply_reading(builtin_scenario(n), reading)
    return reading


def load_reading(name_or_path) -> Reading:
    """A built-in reading by name, or a reading TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        One of ``BUILTIN_READINGS``, or a path to a ``.toml`` file.

    Returns
    -------
    Reading

    Raises
    ------
    ValueError
        Unknown name, unreadable file, unknown table or field, or a value that a scenario
        rejects: one line naming the file, the field and the valid values.

    Example
    -------
    >>> load_reading("printed").overlay["wind"]["rate_form"]
    'printed'
    """
    s = str(name_or_path)
    if s in BUILTIN_READINGS:
        res = resources.files("quadload").joinpath("scenario_data", "readings", f"{s}.toml")
        return _from_dict(tomllib.loads(res.read_text()), f"{s}.toml", s)
    if s.endswith(".toml") or Path(s).exists():
        from .io import read_toml

        return _from_dict(read_toml(s, "reading file"), s, Path(s).stem)
    raise ValueError(f"reading={s!r} is not known; valid values: {list(BUILTIN_READINGS)} or a "
                     "path to a reading .toml file")


def load_readings(names) -> list:
    """:func:`load_reading` of each name (a list, or a comma-separated string); all are checked
    before the first is returned.

    Parameters
    ----------
    names : str or list of str
        Reading names or files.

    Returns
    -------
    list of Reading
    """
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    if not names:
        raise ValueError(f"readings={names!r} is empty; valid values: {list(BUILTIN_READINGS)}")
    out = [load_reading(n) for n in names]
    seen = [r.name for r in out]
    if len(set(seen)) != len(seen):
        raise ValueError(f"readings: names {seen} repeat; each reading must be named once")
    return out


def apply_reading(sc, reading: Reading):
    """The scenario ``sc`` with the reading's tables merged into its file's tables.

    Parameters
    ----------
    sc : quadload.scenarios.Scenario
    reading : Reading

    Returns
    -------
    Scenario
        Rebuilt (and so validated) from the merged tables; ``source`` names both.
    """
    from .scenarios import scenario_from_dict

    data = copy.deepcopy(sc.raw)
    ov = reading.overlay
    for key in ("plant", "gains", "scenario"):
        if key in ov:
            data[key] = {**data.get(key, {}), **ov[key]}
    if "wind" in ov and "wind" in data:
        data["wind"] = {**data["wind"], **ov["wind"]}
    names = data.get("scenario", {}).get("controllers", [])
    for name, tab in ov.get("controller", {}).items():
        if name in names:
            ctl = data.setdefault("controller", {})
            ctl[name] = {**ctl.get(name, {}), **tab}
    out = scenario_from_dict(data, source=f"{reading.source} on {sc.source}")
    return out.with_overrides(seed=sc.seed)
