"""The house rules, read from the source (:mod:`tests.architecture`): imports flow one way
(``quadload`` never imports ``analysis``; only ``quadload/cli.py``, the composition root, may),
no import cycles counting the imports inside functions, the analysis in its rooms, functions of
a readable size and signature, no history in the code's text."""

import ast
import re

import pytest
from architecture import ROOT, cycles, functions, import_graph, source_files

GRAPH = import_graph()

#: the rooms of the analysis and what each may import from the others (the one-way flow)
ROOMS = {
    "analysis.certificates": set(),
    "analysis.linear": set(),
    "analysis.design": {"analysis.certificates", "analysis.linear"},
    "analysis.study": {"analysis.certificates", "analysis.linear", "analysis.design"},
    "analysis.report": {"analysis.certificates", "analysis.linear", "analysis.design",
                        "analysis.study"},
}


def _room(mod: str):
    return next((r for r in ROOMS if mod == r or mod.startswith(r + ".")), None)


def test_the_graph_reader_sees_imports_inside_functions_and_finds_a_planted_cycle(tmp_path):
    """The reader is not blind: a planted pair of modules importing each other, one of them
    only inside a function, is a cycle; a one-way pair is none."""
    import architecture as arch

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import f\n")
    (pkg / "b.py").write_text("def f():\n    from . import a\n    return a\n")
    (pkg / "c.py").write_text("import pkg.a\n")
    old = arch.ROOT
    try:
        arch.ROOT = tmp_path
        g = arch.import_graph(("pkg",))
    finally:
        arch.ROOT = old
    assert g["pkg.b"] == {"pkg.a": 2}
    assert cycles(g) == [["pkg.a", "pkg.b"]]
    assert "pkg.c" not in sum(cycles(g), [])


def test_no_import_cycles_in_quadload_or_analysis():
    found = cycles(GRAPH)
    assert not found, "import cycles (imports inside functions counted): " + "; ".join(
        " <-> ".join(c) for c in found)


def test_the_core_never_imports_the_analysis():
    bad = sorted((m, t) for m, ts in GRAPH.items() if m.startswith("quadload")
                 and m != "quadload.cli" for t in ts if t.startswith("analysis"))
    assert not bad, f"quadload modules importing analysis: {bad}"


def test_the_core_names_no_analysis_module_in_strings():
    """No dodge through ``importlib``: no module of ``quadload`` but the CLI names an
    ``analysis`` module in a string it could import."""
    bad = []
    for path in source_files(("quadload",)):
        if path.name == "cli.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and re.fullmatch(r"analysis(\.\w+)+(:\w+)?", node.value)):
                bad.append(f"{path.relative_to(ROOT)}: {node.value!r}")
    assert not bad, bad


def test_every_analysis_module_lives_in_a_room():
    loose = sorted(m for m in GRAPH if m.startswith("analysis.") and _room(m) is None)
    assert not loose, f"analysis modules outside the rooms {sorted(ROOMS)}: {loose}"


def test_imports_between_rooms_flow_one_way():
    bad = []
    for m, ts in GRAPH.items():
        r = _room(m)
        if r is None:
            continue
        for t in ts:
            rt = _room(t)
            if rt is not None and rt != r and rt not in ROOMS[r]:
                bad.append(f"{m} -> {t}")
    assert not bad, "imports against the flow certificates/linear -> design -> study -> " \
                    "report: " + ", ".join(sorted(bad))


@pytest.mark.parametrize("room", ["analysis.certificates", "analysis.study", "analysis.design",
                                  "analysis.linear"])
def test_only_the_report_writes_figures_or_terminal_text(room):
    """matplotlib and print belong to analysis/report (and the CLI)."""
    bad = []
    for path in source_files(("analysis",)):
        mod = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        if not mod.startswith(room):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                bad.append(f"{mod}:{node.lineno} print")
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", "") or ""]
                if any(n.startswith("matplotlib") for n in names):
                    bad.append(f"{mod}:{node.lineno} imports matplotlib")
    assert not bad, bad


def test_no_function_over_120_lines_outside_the_cli():
    long = [f"{f}:{name} ({n} lines)" for f, name, n, _ in functions()
            if n > 120 and not f.endswith("cli.py")]
    assert not long, long


def test_no_signature_of_more_than_12_positional_parameters():
    wide = [f"{f}:{name} ({npos} positional)" for f, name, _, npos in functions() if npos > 12]
    assert not wide, wide


HISTORY = re.compile(r"\b[Ii]ssues? ?#?\d+\b|\b20\d\d-\d\d-\d\d\b|\bthis machine\b|"
                     r"\bAMD\b|\bIntel\b|\bZen ?\d\b|\bSkylake|\b\d+(\.\d+)? s here\b")


def test_no_history_in_docstrings_and_comments():
    """Issue numbers, dates, machine names and timings belong to the history and to
    benchmarks/README.md, not to the code's text."""
    bad = []
    for path in source_files():
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if HISTORY.search(line):
                bad.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:80]}")
    assert not bad, bad


def test_every_certificate_of_the_registry_is_a_check_on_a_run():
    """The registry is the one place a certificate is added: every entry has a key, a title,
    a check and an applicability rule, and the summary asks the registry (no certificate
    called by name elsewhere)."""
    import inspect

    from analysis.certificates import registry, summary

    for c in registry.CERTIFICATES:
        assert c.key and c.title and callable(c.check) and callable(c.applies)
        assert len(inspect.signature(c.check).parameters) == 5
    tree = ast.parse(inspect.getsource(summary))
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    used |= {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    for name in ("lmi_check", "swing_check", "dt_free_summary", "dt_free_with_premises"):
        assert name not in used, f"summary calls {name} by name, not through the registry"
