"""The import graph of the project's packages, read from the source (every import, those inside
functions included), and the size rules of its functions.

Used by :mod:`tests.test_architecture`; runnable as ``python tests/architecture.py`` to print
the cycles and the rule breaches.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("quadload", "analysis")


def module_name(path: Path) -> str:
    """Dotted module name of a source file under :data:`ROOT`."""
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def source_files(packages=PACKAGES):
    """Every ``.py`` file of ``packages`` (sorted)."""
    out = []
    for pkg in packages:
        out += sorted((ROOT / pkg).rglob("*.py"))
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".")
    if not is_pkg:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(path: Path, known: set) -> dict:
    """Modules of ``known`` that ``path`` imports -> the line of the first such import.

    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module of
    ``known``, else ``pkg``; a module's import of its own package's ``__init__`` through a
    relative ``from . import x`` counts as importing ``x``.
    """
    mod = module_name(path)
    is_pkg = path.name == "__init__.py"
    tree = ast.parse(path.read_text(), str(path))
    found = {}

    def add(target, line):
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != mod:
            found.setdefault(target, line)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                add(a.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(mod, is_pkg, node)
            for a in node.names:
                full = f"{base}.{a.name}" if base else a.name
                add(full if full in known else base, node.lineno)
    return found


def import_graph(packages=PACKAGES) -> dict:
    """``{module: {imported module: line}}`` over ``packages``."""
    files = source_files(packages)
    known = {module_name(p) for p in files}
    return {module_name(p): imports_of(p, known) for p in files}


def cycles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def functions(packages=PACKAGES):
    """``(file, qualified name, lines, positional parameters)`` of every function."""
    out = []
    for path in source_files(packages):
        tree = ast.parse(path.read_text(), str(path))

        def walk(node, prefix, path=path):
            for ch in ast.iter_child_nodes(node):
                if isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    name = f"{prefix}{ch.name}"
                    a = ch.args
                    npos = len(a.posonlyargs) + len(a.args)
                    if a.args and a.args[0].arg in ("self", "cls"):
                        npos -= 1
                    out.append((path.relative_to(ROOT).as_posix(), name,
                                ch.end_lineno - ch.lineno + 1, npos))
                    walk(ch, name + ".", path)
                elif isinstance(ch, ast.ClassDef):
                    walk(ch, f"{prefix}{ch.name}.", path)

        walk(tree, "")
    return out


if __name__ == "__main__":
    g = import_graph()
    for c in cycles(g):
        print("cycle:", c)
        for m in c:
            for t, line in g[m].items():
                if t in c:
                    print(f"   {m} -> {t} (line {line})")
    for f, name, n, npos in functions():
        if (n > 120 and not f.endswith("cli.py")) or npos > 12:
            print(f"{f}:{name}: {n} lines, {npos} positional")
    core_to_analysis = [(m, t) for m, ts in g.items() if m.startswith("quadload")
                        for t in ts if t.startswith("analysis") and not m.endswith("cli")]
    print("core -> analysis:", core_to_analysis)
