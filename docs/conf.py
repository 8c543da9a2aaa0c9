"""Sphinx configuration of the quadload documentation.

Three pages are generated at every build, from the code, so they cannot drift from it:
the API list (``api.rst``, from :mod:`_api`, which walks the packages), the command-line
reference (from :func:`quadload.cli.build_parser`) and the TOML reference (from
:data:`quadload.schema.FILES` and the dataclasses' fields). See ``_generate.py``.
"""

import os
import re
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import _generate  # noqa: E402
from _api import ENGINE_DOCSTRINGS_PENDING, ENGINE_METHODS_UNDOCUMENTED  # noqa: E402

_generate.write_all(HERE)

project = "quadload"
author = "the quadload authors"
copyright = "the quadload authors, MIT licence"
release = version = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "**.ipynb_checkpoints", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip"]
root_doc = "index"
# option names such as --config stay two hyphens (no en dash)
smartquotes = False

# ---- API from the docstrings
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = False
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# every documented object has a docstring (GL08); that every public function documents its
# parameters and its return value is checked by the fast docs test (tests/test_docs.py), which
# applies GL08's rule to the public methods too
numpydoc_validation_checks = {"GL08"}
# (a class's __init__ is documented by the class; the engine's pending names are the docs
# test's temporary lists, which the lead empties)
# (and a dataclass field documented by a ``#:`` comment, which numpydoc's validator cannot read;
# and the mapping methods a record inherits from collections.abc.Mapping, whose source Python
# does not ship: documented by quadload.records.Record)
numpydoc_validation_exclude = {r"\.__init__$", r"^quadload\.scenarios\.Scenario\.base$",
                               r"Record\.(get|items|keys|values)$"} | {
    "^" + re.escape(name) + "$"
    for name in ENGINE_DOCSTRINGS_PENDING + ENGINE_METHODS_UNDOCUMENTED}

# ---- gallery: examples/gallery/plot_*.py, executed at every build
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
}
warnings.filterwarnings("ignore", category=UserWarning,
                        message="Matplotlib is currently using agg")
# numpydoc's Python warning for a section it does not know ("Example"): the text still renders
warnings.filterwarnings("ignore", category=UserWarning, message="Unknown section")

# ---- HTML
html_theme = "pydata_sphinx_theme"
html_title = "quadload"
html_static_path = []
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "navbar_align": "left",
    "header_links_before_dropdown": 6,
}
html_show_sourcelink = False


# ---- docstrings are plain text that writes |x| for a magnitude: keep it literal (outside
# ``code``), not a reStructuredText substitution
def _literal_bars(app, what, name, obj, options, lines):
    parts = "\n".join(lines).split("``")  # a literal may span lines
    for j in range(0, len(parts), 2):
        parts[j] = re.sub(r"(?<!\\)\|", r"\\|", parts[j])
    lines[:] = "``".join(parts).split("\n")


def setup(app):
    app.connect("autodoc-process-docstring", _literal_bars, priority=100)
