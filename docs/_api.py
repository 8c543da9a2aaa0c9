"""The one list of the public API the docs and the docs test read.

The public modules are found by walking the packages ``quadload`` and ``analysis`` recursively,
skipping every module or package whose name starts with ``_``; a module's public names are its
``__all__`` when it has one, otherwise the classes and functions it defines whose names do not
start with ``_``. Moving a module inside these packages changes nothing here.
"""

import importlib
import inspect
import pkgutil

#: The packages whose modules make the public API.
PACKAGES = ("quadload", "analysis")


def public_modules(packages=PACKAGES):
    """Names of the public modules of `packages`, walked recursively, sorted.

    Parameters
    ----------
    packages : tuple of str
        Top-level package names.

    Returns
    -------
    list of str
        Dotted module names, none with a component starting with ``_``.
    """
    names = []
    for top in packages:
        pkg = importlib.import_module(top)
        names.append(top)
        for info in pkgutil.walk_packages(pkg.__path__, prefix=top + "."):
            if any(part.startswith("_") for part in info.name.split(".")):
                continue
            names.append(info.name)
    return sorted(names)


def public_names(module):
    """Public names of `module`: its ``__all__``, or the classes and functions it defines.

    Parameters
    ----------
    module : module
        An imported module.

    Returns
    -------
    list of str
        Names, in ``__all__`` order or sorted.
    """
    if hasattr(module, "__all__"):
        return list(module.__all__)
    out = []
    for name, obj in vars(module).items():
        if name.startswith("_") or not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        if getattr(obj, "__module__", None) == module.__name__:
            out.append(name)
    return sorted(out)


def public_functions(packages=PACKAGES):
    """Every public function of the public modules, where it is defined.

    A name re-exported by a package (``quadload.controllers``) is listed once, under the
    module that defines it.

    Parameters
    ----------
    packages : tuple of str
        Top-level package names.

    Returns
    -------
    dict
        ``{"module.function": function}``, functions (and compiled kernels that wrap a
        Python function) only.
    """
    found = {}
    for modname in public_modules(packages):
        mod = importlib.import_module(modname)
        for name in public_names(mod):
            obj = getattr(mod, name, None)
            func = getattr(obj, "py_func", obj)  # a numba dispatcher wraps its Python function
            if not inspect.isfunction(func):
                continue
            home = getattr(func, "__module__", modname)
            if home.split(".")[0] not in packages:
                continue
            found.setdefault(f"{home}.{func.__name__}", obj)
    return dict(sorted(found.items()))


def _returns_value(func):
    """Whether `func`'s own body returns or yields a value (a bare ``yield`` does not)."""
    import ast
    import textwrap

    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return True
    body = tree.body[0]
    stack = list(ast.iter_child_nodes(body))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.YieldFrom) or (isinstance(node, ast.Yield)
                                                and node.value is not None):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def numpydoc_sections(doc):
    """The sections of a numpydoc docstring: a title line underlined by dashes opens one.

    A plain parser (no Sphinx, no numpydoc import), so the docs test runs in the test venv.

    Parameters
    ----------
    doc : str
        A cleaned docstring (:func:`inspect.getdoc`).

    Returns
    -------
    dict
        ``{title: [lines]}``; the text before the first section under ``""``.
    """
    lines = doc.splitlines()
    out, title, k = {"": []}, "", 0
    while k < len(lines):
        nxt = lines[k + 1].strip() if k + 1 < len(lines) else ""
        if lines[k].strip() and nxt and set(nxt) == {"-"} and not lines[k].startswith(" "):
            title = lines[k].strip()
            out[title] = []
            k += 2
            continue
        out[title].append(lines[k])
        k += 1
    return out


def _entry_names(section):
    """Parameter names of a Parameters section: its unindented lines, before any `` : ``."""
    names = set()
    for line in section:
        if line.strip() and not line[:1].isspace():
            for name in line.split(" : ")[0].split(","):
                names.add(name.strip().lstrip("*"))
    return names


def docstring_problems(obj):
    """What a public function's numpydoc docstring lacks.

    The rule: a docstring; a Parameters section naming every parameter of the signature
    (``self``, ``*args``, ``**kwargs`` and private ``_name`` test hooks excepted; the section
    may be absent when there is none); a Returns (or Yields) section when the function's body
    returns a value.

    Parameters
    ----------
    obj : callable
        A function, or a compiled kernel wrapping one (``py_func``).

    Returns
    -------
    list of str
        One line per problem; empty when the docstring passes.
    """
    func = getattr(obj, "py_func", obj)
    doc = inspect.getdoc(func)
    if not doc:
        return ["no docstring"]
    problems = []
    sections = numpydoc_sections(doc)
    params = [p.name for p in inspect.signature(func).parameters.values()
              if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name not in ("self", "cls")
              and not p.name.startswith("_")]
    documented = _entry_names(sections.get("Parameters", []) + sections.get("Other Parameters", []))
    missing = [p for p in params if p not in documented]
    if params and not documented:
        problems.append("no Parameters section")
    elif missing:
        problems.append("Parameters lacks " + ", ".join(missing))
    has_returns = any(line.strip() for name in ("Returns", "Yields")
                      for line in sections.get(name, []))
    if _returns_value(func) and not has_returns:
        problems.append("no Returns section")
    return problems


#: TEMPORARY, for the lead to empty: public functions of the engine (quadload/simulate.py,
#: quadload/lanes.py, quadload/_lanify.py, quadload/_lanemath.py) whose docstrings fail
#: :func:`docstring_problems`. They are being rewritten with the engine, so the docs test skips
#: exactly these names (and Sphinx's numpydoc validation excludes them); every other public
#: function must pass.
ENGINE_DOCSTRINGS_PENDING = ()

#: TEMPORARY, for the lead to empty: methods of the engine's public classes
#: (quadload/simulate.py) without a docstring; Sphinx's numpydoc check excludes exactly these.
ENGINE_METHODS_UNDOCUMENTED = ()


def public_methods(packages=PACKAGES):
    """Every public method and property of the public classes, under the class that defines it.

    Parameters
    ----------
    packages : tuple of str
        Top-level package names.

    Returns
    -------
    dict
        ``{"module.Class.member": member}``, for members defined in these packages.
    """
    found = {}
    for modname in public_modules(packages):
        mod = importlib.import_module(modname)
        for name in public_names(mod):
            cls = getattr(mod, name, None)
            if not inspect.isclass(cls) or cls.__module__.split(".")[0] not in packages:
                continue
            for owner in cls.__mro__:
                if owner.__module__.split(".")[0] not in packages:
                    continue
                for member, obj in vars(owner).items():
                    if member.startswith("_"):
                        continue
                    func = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
                    if inspect.isfunction(func):
                        found.setdefault(f"{owner.__module__}.{owner.__qualname__}.{member}", func)
    return dict(sorted(found.items()))
