"""The documentation's promises, checked without building it (no Sphinx run here).

* every public function (``__all__`` of the public modules, found by the same walk the API
  pages use) has a numpydoc docstring with Parameters and Returns sections;
* the generated reference pages cover what they are generated from: every field of every
  TOML table of the schema (read from the dataclasses' own fields, not from the generator's
  helper) and every option of every sub-command;
* every link in README.md, the docs' pages and the gallery's scripts resolves inside the
  repository or is an https address;
* the errata page carries every entry of ``quadload.params.ASSUMPTIONS``;
* the gallery's scripts use only public names.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GALLERY = ROOT / "examples" / "gallery"
sys.path.insert(0, str(DOCS))

import _api  # noqa: E402
import _generate  # noqa: E402


# ----------------------------------------------------------------------------- the rule itself
def _good(a, b=1):
    """Summary.

    Parameters
    ----------
    a : int
        First.
    b : int
        Second.

    Returns
    -------
    int
    """
    return a + b


def _no_params(a):
    """Summary.

    Returns
    -------
    int
    """
    return a


def _one_missing(a, b):
    """Summary.

    Parameters
    ----------
    a : int

    Returns
    -------
    int
    """
    return a + b


def _writes_only(a, out):
    """Summary.

    Parameters
    ----------
    a, out : ndarray
        Input and output.
    """
    out[:] = a


def _returns_undocumented(a):
    """Summary.

    Parameters
    ----------
    a : int
    """
    return a


def _generator(n):
    """Summary.

    Parameters
    ----------
    n : int
    """
    yield n


def _context(path, _hook=None):
    """Summary.

    Parameters
    ----------
    path : str
    """
    yield


def _undocumented(a):
    return a


@pytest.mark.parametrize("func, expected", [
    (_good, []),
    (_writes_only, []),
    (_context, []),  # a bare yield returns nothing; a private _hook needs no entry
    (_no_params, ["no Parameters section"]),
    (_one_missing, ["Parameters lacks b"]),
    (_returns_undocumented, ["no Returns section"]),
    (_generator, ["no Returns section"]),
    (_undocumented, ["no docstring"]),
])
def test_docstring_rule_on_constructed_cases(func, expected):
    assert _api.docstring_problems(func) == expected


# ----------------------------------------------------------------------------- the public API
@pytest.fixture(scope="module")
def public_functions():
    return _api.public_functions()


def test_walk_finds_the_public_modules_and_skips_private_ones():
    mods = _api.public_modules()
    assert {"quadload.simulate", "quadload.controllers", "quadload.plant.rotors",
            "analysis.report"} <= set(mods)
    assert not [m for m in mods if any(p.startswith("_") for p in m.split("."))]
    for pkg in ("quadload", "analysis"):  # every module file on disk is listed or private
        for path in (ROOT / pkg).rglob("*.py"):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if not any(p.startswith("_") for p in parts):
                assert ".".join(parts) in mods, path


def test_every_public_function_has_parameters_and_returns(public_functions):
    failing = {name: problems for name, func in public_functions.items()
               if name not in _api.ENGINE_DOCSTRINGS_PENDING
               and (problems := _api.docstring_problems(func))}
    assert not failing, "\n".join(f"{k}: {', '.join(v)}" for k, v in failing.items())


def test_engine_pending_list_holds_only_functions_that_still_fail(public_functions):
    """The temporary list of the engine's docstrings: each entry exists and still fails (a
    fixed one must leave the list, so the list only shrinks to empty)."""
    for name in _api.ENGINE_DOCSTRINGS_PENDING:
        assert name in public_functions, f"{name} is no public function: remove it"
        assert _api.docstring_problems(public_functions[name]), f"{name} passes: remove it"


# ----------------------------------------------------------------------------- generated pages
def _toml_keys(cls, prefix):
    """Every TOML key of dataclass ``cls`` from its own fields (nested dataclasses too)."""
    keys = []
    for f in dataclasses.fields(cls):
        if f.name.startswith("_") or f.metadata.get("toml") is False:
            continue
        key = f"{prefix}.{f.name}"
        keys.append(key)
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        if dataclasses.is_dataclass(default):
            keys += _toml_keys(type(default), key)
    return keys


def test_toml_reference_covers_every_field_of_every_file():
    import analysis.design.tuning  # noqa: F401  (declares the limits file to the schema)
    from quadload.schema import FILES

    page = _generate.toml_page()
    missing = []
    for kind, layout in FILES.items():
        assert kind[:1].upper() + kind[1:] in page
        for table, ref in layout["tables"].items():
            if isinstance(ref, tuple):  # [controller.NAME]: each controller's own dataclass
                assert f"``[{table}.NAME]``" in page
                continue
            if isinstance(ref, str):
                mod, _, name = ref.partition(":")
                cls = getattr(importlib.import_module(mod), name)
            else:  # a kind declared by its module (schema.register_file)
                cls = ref
            missing += [k for k in _toml_keys(cls, table) if f"``{k}``" not in page]
    assert not missing, missing


def test_cli_reference_covers_every_option_of_every_command():
    from quadload.cli import build_parser

    page = _generate.cli_page()
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 8
    for name, parser in sub.choices.items():
        assert f"quadload {name}\n" in page, name
        for action in parser._actions:
            for opt in action.option_strings:
                if opt not in ("-h", "--help"):
                    assert opt in page, f"quadload {name} {opt}"


# ----------------------------------------------------------------------------- links
_MD_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_RST_LINK = re.compile(r"`[^`<]*<([^>`]+)>`_")
_RST_DOC = re.compile(r":doc:`(?:[^`<]*<([^>`]+)>|([^`<]+))`")
_RST_FILE = re.compile(r"^\s*\.\. (?:image|figure|literalinclude|include)::\s*(\S+)", re.M)
_GENERATED = {"reference/api", "reference/cli", "reference/toml"}


def _without_code_blocks(text):
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def _inside_repo(path: Path) -> bool:
    try:
        path.resolve().relative_to(ROOT)
    except ValueError:
        return False
    return path.exists()


def _doc_exists(target: str, base: Path) -> bool:
    """A Sphinx document name: a page under docs/, a generated reference page, or a gallery
    page made from its script."""
    doc = (DOCS / target.lstrip("/")) if target.startswith("/") else (base / target)
    rel = doc.resolve().relative_to(DOCS.resolve()).as_posix() if DOCS.resolve() in \
        doc.resolve().parents else None
    if rel is None:
        return False
    if doc.with_suffix(".rst").exists() or rel in _GENERATED:
        return True
    if rel == "auto_examples/index":
        return (GALLERY / "README.rst").exists()
    if rel.startswith("auto_examples/"):
        return (GALLERY / (rel.split("/", 1)[1] + ".py")).exists()
    return False


def _link_problems(path: Path, text: str, doc_base: Path) -> list:
    bad = []
    if path.suffix == ".md":
        targets = _MD_LINK.findall(_without_code_blocks(text))
    else:
        targets = _RST_LINK.findall(text) + _RST_FILE.findall(text)
    for t in targets:
        if t.startswith("#"):
            continue
        if re.match(r"[a-z][a-z0-9+.-]*:", t):
            if not t.startswith("https://"):
                bad.append(f"{path.name}: {t} (not an https address)")
            continue
        if not _inside_repo(path.parent / t.split("#")[0]):
            bad.append(f"{path.name}: {t} (not a file of the repository)")
    for named, bare in _RST_DOC.findall(text):
        target = (named or bare).strip()
        if not _doc_exists(target, doc_base):
            bad.append(f"{path.name}: :doc:`{target}` (no such page)")
    return bad


def _doc_sources():
    yield ROOT / "README.md", ROOT
    for p in sorted(DOCS.rglob("*.rst")):
        if not {"_build", "auto_examples", "reference"} & set(p.relative_to(DOCS).parts):
            yield p, p.parent
    for p in sorted(GALLERY.glob("*.py")):  # their docstrings become the gallery's pages
        yield p, DOCS / "auto_examples"
    yield GALLERY / "README.rst", DOCS / "auto_examples"


def test_every_link_resolves_in_the_repository_or_is_https():
    bad = []
    for path, base in _doc_sources():
        bad += _link_problems(path, path.read_text(encoding="utf-8"), base)
    assert not bad, "\n".join(bad)


def test_readme_names_no_file_outside_the_repository():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert not re.findall(r"\.\./[\w./-]+", text)


@pytest.mark.parametrize("text, n_bad", [
    ("[a](https://example.org) ![b](docs/report-page.png)", 0),
    ("[a](http://example.org)", 1),
    ("[a](../shared/ERRATA.md)", 1),
    ("[a](docs/no-such-file.png)", 1),
])
def test_link_check_on_constructed_cases(text, n_bad):
    assert len(_link_problems(ROOT / "README.md", text, ROOT)) == n_bad


def test_doc_check_on_constructed_cases():
    base = DOCS / "guide"
    assert _doc_exists("errata", base) and _doc_exists("../reference/toml", base)
    assert _doc_exists("/auto_examples/plot_scenario", base)
    assert not _doc_exists("no-such-page", base)
    assert not _doc_exists("../auto_examples/plot_no_such_example", base)


# ----------------------------------------------------------------------------- errata page
def _plain(rst: str) -> str:
    return " ".join(re.sub(r"\\(.)", r"\1", rst).split())


def test_errata_page_carries_every_assumption():
    from quadload.params import ASSUMPTIONS

    page = _plain((DOCS / "guide" / "errata.rst").read_text(encoding="utf-8"))
    missing = [a.key for a in ASSUMPTIONS
               if f"* - {a.key} - {_plain(a.text)} - {_plain(a.value)}" not in page]
    assert not missing, f"errata.rst lacks (or has another text for) {missing}"


# ----------------------------------------------------------------------------- gallery
def _gallery_scripts():
    return sorted(GALLERY.glob("plot_*.py"))


def test_gallery_has_eight_examples_each_with_a_title_and_a_figure():
    scripts = _gallery_scripts()
    assert len(scripts) >= 8
    for path in scripts:
        text = path.read_text(encoding="utf-8")
        doc = ast.get_docstring(ast.parse(text)) or ""
        lines = doc.strip().splitlines()
        assert len(lines) >= 3 and set(lines[1]) == {"="}, f"{path.name}: no title"
        assert re.search(r"plt\.(subplots|figure)\(|_plot\(", text), f"{path.name}: no figure"


def test_gallery_uses_only_public_names():
    bad = []
    for path in _gallery_scripts():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and \
                    node.module.split(".")[0] in _api.PACKAGES:
                public = set(_api.public_names(importlib.import_module(node.module)))
                bad += [f"{path.name}: {node.module}.{a.name}" for a in node.names
                        if a.name not in public]
    assert not bad, bad


# ----------------------------------------------------------------------------- one command
def test_docs_build_command_is_the_same_in_readme_tox_and_ci():
    cmd = "python -m sphinx -W -b html docs docs/_build/html"
    for name in ("README.md", "tox.ini", ".ci/run"):
        assert cmd in (ROOT / name).read_text(encoding="utf-8"), name


def test_every_public_method_has_a_docstring():
    """What Sphinx's numpydoc check (GL08) asks of the classes' pages, without building them;
    the engine's temporary list only shrinks."""
    import inspect

    methods = _api.public_methods()
    missing = [name for name, func in methods.items()
               if name not in _api.ENGINE_METHODS_UNDOCUMENTED and not inspect.getdoc(func)]
    assert not missing, missing
    for name in _api.ENGINE_METHODS_UNDOCUMENTED:
        assert name in methods and not inspect.getdoc(methods[name]), f"{name}: remove it"
