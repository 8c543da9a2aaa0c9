"""Pages generated from the code at every build (they are git-ignored, never edited by hand).

* ``reference/api.rst``: the API list, from :func:`_api.public_modules`;
* ``reference/cli.rst``: the command line, from :func:`quadload.cli.build_parser`;
* ``reference/toml.rst``: every TOML file, table and field, from :data:`quadload.schema.FILES`
  and :func:`quadload.schema.field_specs`.
"""

import argparse
import dataclasses
import importlib
import math
from pathlib import Path

from _api import public_modules

GENERATED = "reference"


def _title(text, char):
    return f"{text}\n{char * len(text)}\n"


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header, rows):
    """An RST list-table."""
    out = [".. list-table::", "   :header-rows: 1", ""]
    for row in [header] + rows:
        out.append("   * - " + _cell(row[0]))
        out.extend("     - " + _cell(c) for c in row[1:])
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------- API
def api_page():
    """The API index: one autosummary of every public module.

    Returns
    -------
    str
        reStructuredText.
    """
    mods = public_modules()
    lines = [_title("API reference", "="),
             "Generated from the docstrings. Every public module of the packages ``quadload`` "
             "(the system) and ``analysis`` (the checks) is listed; a module's public names are "
             "its ``__all__``.\n",
             ".. autosummary::", "   :toctree: generated", ""]
    lines += [f"   {m}" for m in mods]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- CLI
def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def _option_rows(parser):
    rows = []
    for a in parser._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        names = ", ".join(a.option_strings) if a.option_strings else a.dest
        if a.metavar is not None:
            meta = a.metavar if isinstance(a.metavar, str) else " ".join(a.metavar)
        elif a.choices is not None:
            meta = "{" + ",".join(str(c) for c in a.choices) + "}"
        elif a.nargs == 0:
            meta = ""
        else:
            meta = a.dest.upper()
        names = f"``{names}{' ' + meta if meta and a.option_strings else ''}``"
        default = "" if a.default in (None, False, argparse.SUPPRESS) or a.nargs == 0 \
            else f"``{a.default}``"
        rows.append([names, a.help or "", default])
    return rows


def cli_page():
    """The command-line reference, read from the argparse parser the program uses.

    Returns
    -------
    str
        reStructuredText: each sub-command's usage, description and options.
    """
    from quadload.cli import build_parser

    parser = build_parser()
    lines = [_title("Command-line reference", "="),
             "Generated from the program's own argument parser "
             "(``quadload.cli.build_parser``), so it is the ``--help`` of each command. "
             "Exit codes and the behaviour common to every command are in "
             ":doc:`../guide/cli`.\n",
             "::\n", "   " + parser.format_usage().strip(), ""]
    sub = _subparsers(parser)
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name, sp in sub.choices.items():
        lines.append(f".. _cli-{name}:\n")
        lines.append(_title(f"quadload {name}", "-"))
        lines.append((sp.description or helps.get(name) or "") + "\n")
        lines.append("::\n")
        lines.append("\n".join("   " + ln for ln in sp.format_usage().strip().splitlines()))
        lines.append("")
        rows = _option_rows(sp)
        if rows:
            lines.append(_table(["option", "meaning", "default"], rows))
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- TOML
def _load(ref):
    if not isinstance(ref, str):  # a kind declared by its module (schema.register_file)
        return ref
    mod, _, name = ref.partition(":")
    return getattr(importlib.import_module(mod), name)


def _default(f):
    if f.default is not dataclasses.MISSING:
        v = f.default
    elif f.default_factory is not dataclasses.MISSING:
        v = f.default_factory()
    else:
        return "(no default; may be absent)"
    if dataclasses.is_dataclass(v):
        return "(table)"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    from quadload.schema import show

    return show(v)


def table_rows(cls, prefix):
    """Rows ``[key, type and range, default]`` of dataclass `cls`, nested tables included.

    Parameters
    ----------
    cls : type
        A dataclass the schema reads a TOML table into.
    prefix : str
        The table's dotted name (``plant``), prepended to each key.

    Returns
    -------
    list of tuple
        ``(dotted key, row)``, a nested table's fields after the table's own.
    """
    from quadload.params import RANGES
    from quadload.schema import field_specs

    fields = {f.name: f for f in dataclasses.fields(cls)}
    rows, nested = [], []
    for name, spec in field_specs(cls).items():
        key = f"{prefix}.{name}"
        kind = spec.expected()
        if name in RANGES:
            lo, hi, unit, lo_open = RANGES[name]
            kind += f"; {'(' if lo_open else '['}{lo:g}, {hi:g}] {unit}".rstrip()
        if spec.table is not None:
            nested += table_rows(spec.table, key)
            kind = f"table [{key}]"
        rows.append((key, [f"``{key}``", kind, "required" if spec.required
                           else _default(fields[name])]))
    return rows + nested


def toml_page():
    """The TOML reference: every file kind, its tables and their fields, from the schema.

    Returns
    -------
    str
        reStructuredText.
    """
    import analysis.design.tuning  # noqa: F401  (declares the limits file to the schema)
    from quadload.schema import FILES

    lines = [_title("TOML reference", "="),
             "Generated from the one schema (``quadload.schema.FILES`` and the dataclasses' "
             "fields, read by ``quadload.schema.field_specs``): what a file may hold is exactly "
             "what this page lists. Types are TOML's (a number is an integer or a float, never "
             "a bool or a string); unknown keys are refused. Ranges that a dataclass checks "
             "itself are shown where they are declared in ``quadload.params.RANGES`` under the "
             "field's own name; the others are named by the error message and by the class's "
             "docstring. How to write these files: :doc:`../guide/toml`.\n"]
    for kind, lay in FILES.items():
        lines.append(_title(kind[:1].upper() + kind[1:], "-"))
        bare = lay.get("bare")
        req = lay.get("required", ())
        note = []
        if bare:
            note.append(f"The keys of ``[{bare}]`` may also stand at the top level of the file.")
        if req:
            note.append("Required tables: " + ", ".join(f"``[{r}]``" for r in req) + ".")
        if note:
            lines.append(" ".join(note) + "\n")
        for table, ref in lay["tables"].items():
            if isinstance(ref, tuple):
                lines.append(f"``[{table}.NAME]``: one table per controller, checked against "
                             "that controller's own dataclass (its fields are its parameters, "
                             "see :mod:`quadload.controllers`).\n")
                continue
            cls = _load(ref)
            lines.append(f"``[{table}]``: :class:`{cls.__module__}.{cls.__qualname__}`\n")
            lines.append(_table(["key", "type and range", "default"],
                                [row for _, row in table_rows(cls, table)]))
    return "\n".join(lines) + "\n"


def write_all(docs_dir):
    """Write the generated pages under ``docs_dir/reference`` (only when they changed).

    Parameters
    ----------
    docs_dir : path-like
        The ``docs`` folder.

    Returns
    -------
    list of pathlib.Path
        The pages written.
    """
    out = Path(docs_dir) / GENERATED
    out.mkdir(exist_ok=True)
    written = []
    for name, text in (("api.rst", api_page()), ("cli.rst", cli_page()),
                       ("toml.rst", toml_page())):
        path = out / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written
