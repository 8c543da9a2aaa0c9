"""Lane versions of kernels generated from their source: one source for each equation.

:func:`lanify` takes a kernel written on 1-D arrays (a controller law ``law(t, s, ref, P, ds,
aux)``, the closed-loop right-hand side, the reference) and returns a compiled copy that works on
a block of runs stored as structure of arrays (each array ``a`` becomes ``a[i, l]``: the variable
first, the lane ``l`` last). The transform is an AST rewrite of the kernel's ``py_func``:

* ``a[idx]`` on a lane array parameter becomes ``a[idx, l]`` (loads and stores);
* a lane scalar parameter ``x`` (one value per lane, e.g. the payload mass) becomes ``x[l]``;
* a call to another kernel (a numba dispatcher) becomes a call to that kernel's own lane version
  (recursively; the parameters that receive a lane array become lane arrays there); a kernel that
  receives no lane array is copied with only the maths replaced;
* ``np.sin``, ``np.cos``, ``np.arcsin``, ``np.arctan2``, ``np.tan`` and ``%`` are replaced by
  the branch-free kernels of ``math_ns`` (default :mod:`quadload._lanemath`), so that the lane
  loop has no library calls and LLVM can vectorise it;
* the lane index ``l`` is appended to the signature.

Every generated kernel is compiled with ``inline='always'``, so
``for l in range(L): f_lane(..., l)`` is one straight loop body over the lanes. The generated
source is kept (``fn.lane_source``) for inspection.

A construct the transform cannot map (a lane array used other than by a subscript or passed to a
kernel, slicing, a closure, a function without source) raises :class:`NotLanifiable` with the
reason; the simulator then runs that controller on the scalar path and says so once.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
import types

from ._jit import HAVE_NUMBA, numba

__all__ = ["lanify", "NotLanifiable", "DEFAULT_FASTMATH", "MATH_NAMES"]

#: LLVM fast-math flags of the lane kernels: no ``nnan``/``ninf`` (the divergence check tests
#: non-finite values) and no ``reassoc`` (it would let the vectorised and the scalar remainder
#: code of one loop round differently, and a run's numbers must not depend on its lane).
DEFAULT_FASTMATH = frozenset({"nsz", "contract"})

#: numpy functions replaced in lane kernels -> name of the replacement in the maths namespace.
MATH_NAMES = {"sin": "sin", "cos": "cos", "arcsin": "asin", "arctan2": "atan2", "tan": "tan"}


class NotLanifiable(Exception):
    """A kernel the lane transform cannot map; the message says why."""


def _py(fn):
    return getattr(fn, "py_func", fn)


def _is_kernel(obj) -> bool:
    return HAVE_NUMBA and isinstance(obj, numba.core.registry.CPUDispatcher)


class _Rewrite(ast.NodeTransformer):
    def __init__(self, owner, lane_arrays, lane_scalars, lane_var, resolve_call, math_ns_name):
        self.owner = owner
        self.lane_arrays = set(lane_arrays)
        self.lane_scalars = set(lane_scalars)
        self.l = lane_var
        self.resolve_call = resolve_call
        self.math = math_ns_name
        self.globals_needed = {}

    def _fail(self, node, why):
        raise NotLanifiable(f"{self.owner}, line {getattr(node, 'lineno', '?')}: {why}")

    def visit_Subscript(self, node):
        base = node.value
        if isinstance(base, ast.Name) and base.id in self.lane_arrays:
            idx = self.visit(node.slice)
            if isinstance(idx, (ast.Slice, ast.Tuple)):
                self._fail(node, f"array {base.id!r} is sliced or indexed by a tuple; lanes "
                                 "need one scalar index per access")
            new = ast.Subscript(value=ast.Name(id=base.id, ctx=ast.Load()),
                                slice=ast.Tuple(elts=[idx, ast.Name(id=self.l, ctx=ast.Load())],
                                                ctx=ast.Load()), ctx=node.ctx)
            return ast.copy_location(new, node)
        return self.generic_visit(node)

    def visit_Attribute(self, node):
        # a.shape[0] keeps its meaning (the first axis is the variable's); other attributes of
        # a lane array (a.copy(), a.size, ...) do not
        if isinstance(node.value, ast.Name) and node.value.id in self.lane_arrays:
            if node.attr != "shape":
                self._fail(node, f"attribute {node.attr!r} of array {node.value.id!r}")
            return node
        return self.generic_visit(node)

    def visit_Name(self, node):
        if node.id in self.lane_arrays:
            self._fail(node, f"array {node.id!r} used as a whole (only a[i] reads/writes and "
                             "passing it to a kernel map onto lanes)")
        if node.id in self.lane_scalars:
            if not isinstance(node.ctx, ast.Load):
                self._fail(node, f"assignment to lane scalar parameter {node.id!r}")
            return ast.copy_location(ast.Subscript(
                value=ast.Name(id=node.id, ctx=ast.Load()),
                slice=ast.Name(id=self.l, ctx=ast.Load()), ctx=ast.Load()), node)
        return node

    def visit_BinOp(self, node):
        node = self.generic_visit(node)
        if isinstance(node.op, ast.Mod):
            self.globals_needed[self.math] = None
            return ast.copy_location(ast.Call(
                func=ast.Attribute(value=ast.Name(id=self.math, ctx=ast.Load()), attr="fmod_py",
                                   ctx=ast.Load()), args=[node.left, node.right], keywords=[]),
                node)
        return node

    def visit_Call(self, node):
        f = node.func
        if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                and f.value.id in ("np", "numpy") and f.attr in MATH_NAMES):
            self.globals_needed[self.math] = None
            args = [self.visit(a) for a in node.args]
            return ast.copy_location(ast.Call(
                func=ast.Attribute(value=ast.Name(id=self.math, ctx=ast.Load()),
                                   attr=MATH_NAMES[f.attr], ctx=ast.Load()),
                args=args, keywords=[]), node)
        if isinstance(f, ast.Name):
            lane_pos = [i for i, a in enumerate(node.args)
                        if isinstance(a, ast.Name) and a.id in self.lane_arrays]
            if node.keywords:
                self._fail(node, f"keyword arguments in the call of {f.id!r}")
            new_name = self.resolve_call(f.id, tuple(lane_pos), node)
            if new_name is not None:
                args = []
                for i, a in enumerate(node.args):
                    args.append(ast.Name(id=a.id, ctx=ast.Load()) if i in lane_pos
                                else self.visit(a))
                if lane_pos:
                    args.append(ast.Name(id=self.l, ctx=ast.Load()))
                return ast.copy_location(ast.Call(func=ast.Name(id=new_name, ctx=ast.Load()),
                                                  args=args, keywords=[]), node)
        return self.generic_visit(node)


class _Lanifier:
    """One generation pass: a cache of the lane versions made so far (kernel, lane params)."""

    def __init__(self, math_ns, fastmath, bindings):
        self.math_ns = math_ns
        self.fastmath = set(fastmath) if fastmath else False
        self.bindings = bindings
        self.done = {}
        self.count = 0

    def make(self, fn, lane_params, lane_scalars=()):
        py = _py(fn)
        key = (py, frozenset(lane_params), frozenset(lane_scalars))
        if key in self.done:
            return self.done[key]
        if py.__closure__:
            raise NotLanifiable(f"{py.__qualname__}: a closure (its free variables "
                                f"{py.__code__.co_freevars} cannot be rebound); define it at "
                                "module level")
        try:
            src = textwrap.dedent(inspect.getsource(py))
        except (OSError, TypeError) as exc:
            raise NotLanifiable(f"{py.__qualname__}: no source ({exc})") from None
        tree = ast.parse(src)
        fdef = tree.body[0]
        if not isinstance(fdef, ast.FunctionDef):
            raise NotLanifiable(f"{py.__qualname__}: not a def (a lambda?)")
        fdef.decorator_list = []
        params = [a.arg for a in fdef.args.args]
        missing = set(lane_params) - set(params)
        assert not missing, missing
        g = dict(py.__globals__)
        g.update(self.bindings.get(py, {}))
        self.count += 1
        name = f"{py.__name__}__lane{self.count}"
        lane_var = "_lane_l"
        math_name = "_lane_math"

        def resolve_call(callee, lane_pos, node):
            obj = g.get(callee)
            if obj is None or not (_is_kernel(obj) or isinstance(obj, types.FunctionType)):
                return None
            if not _is_kernel(obj) and not lane_pos:
                return None
            cpy = _py(obj)
            cparams = list(inspect.signature(cpy).parameters)
            if len(node.args) != len(cparams):
                raise NotLanifiable(f"{py.__qualname__}: call of {callee!r} with "
                                    f"{len(node.args)} arguments; it takes {len(cparams)}")
            sub = self.make(obj, [cparams[i] for i in lane_pos])
            alias = f"_lane_fn_{sub.__name__}"
            g[alias] = sub.dispatcher
            return alias

        rw = _Rewrite(py.__qualname__, lane_params, lane_scalars, lane_var, resolve_call,
                      math_name)
        fdef.body = [rw.visit(st) for st in fdef.body]
        fdef.name = name
        if lane_params or lane_scalars:
            fdef.args.args.append(ast.arg(arg=lane_var))
        ast.fix_missing_locations(tree)
        code_src = ast.unparse(tree)
        g[math_name] = self.math_ns
        ns = {}
        exec(compile(code_src, f"<lane {py.__module__}.{py.__qualname__}>", "exec"), g, ns)
        f = ns[name]
        f.__globals__.update(g)  # exec defines f with g as its globals already
        if HAVE_NUMBA:
            disp = numba.njit(inline="always", error_model="numpy",
                              fastmath=self.fastmath)(f)
        else:  # pragma: no cover
            disp = f
        entry = types.SimpleNamespace(__name__=name, dispatcher=disp, source=code_src)
        self.done[key] = entry
        return entry


def lanify(fn, lane_params, lane_scalars=(), *, math_ns=None, fastmath=DEFAULT_FASTMATH,
           bindings=None):
    """Lane version of kernel ``fn``: ``fn_lane(*args, l)`` on structure-of-arrays data.

    Parameters
    ----------
    fn : numba dispatcher or function
        The kernel on 1-D arrays (its ``py_func`` source is transformed).
    lane_params : sequence of str
        Its array parameters that become ``(n, L)`` arrays indexed ``a[i, l]``.
    lane_scalars : sequence of str
        Its scalar parameters that become ``(L,)`` arrays indexed ``x[l]``.
    math_ns : namespace, optional
        Provides ``sin``, ``cos``, ``asin``, ``atan2``, ``tan``, ``fmod_py`` as numba kernels
        (default :mod:`quadload._lanemath`).
    fastmath : set of str or bool
        LLVM fast-math flags of the generated kernels.
    bindings : dict, optional
        ``{py_function: {global name: value}}`` rebinding globals of a kernel before the
        transform (e.g. the ``LAW`` the right-hand side calls).

    Returns
    -------
    numba dispatcher
        Compiled with ``inline='always'``; its ``lane_sources`` attribute maps each generated
        kernel's name to its source.

    Example
    -------
    >>> from quadload.trajectory import helix_reference
    >>> ref_lane = lanify(helix_reference, ["p", "out"])  # doctest: +SKIP
    """
    if math_ns is None:
        from . import _lanemath as math_ns
    gen = _Lanifier(math_ns, fastmath, bindings or {})
    entry = gen.make(fn, list(lane_params), list(lane_scalars))
    disp = entry.dispatcher
    try:
        disp.lane_sources = {e.__name__: e.source for e in gen.done.values()}
    except AttributeError:  # pragma: no cover
        pass
    return disp
