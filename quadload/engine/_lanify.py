"""Lane versions of kernels generated from their source: one source for each equation.

:func:`lane_block` takes a kernel written on 1-D arrays (the closed-loop right-hand side with
its controller law and reference) and returns a compiled kernel with the same parameters that
evaluates it for every lane of a block stored as structure of arrays (each array ``a`` of the
kernel becomes ``a[i, l]``: the variable first, the lane ``l`` last)::

    def f__block(<f's parameters>):
        for l in range(L):
            <f's body, every kernel it calls inlined, a[i] -> a[i, l]>

The transform is an AST rewrite of the kernels' ``py_func`` sources:

* every call of another kernel (a numba dispatcher) is inlined at the source level (its
  locals renamed, its array parameters replaced by the caller's arrays, its returns turned into
  assignments), recursively, so the lane loop body is one flat piece of code with no calls and
  no array variables (numba's reference counting of arrays passed between kernels would put
  library calls into the loop, which stops LLVM's vectoriser);
* ``a[idx]`` on a lane array becomes ``a[idx, l]``; a *uniform* slot (``uniform={"P": slots}``,
  the mode codes a block holds one value of) becomes ``a[idx, 0]``, a loop invariant LLVM can
  unswitch; a lane scalar ``x`` becomes ``x[l]``;
* ``np.sin``, ``np.cos``, ``np.arcsin``, ``np.arctan2``, ``np.tan`` and ``%`` become the
  branch-free kernels of ``math_ns`` (default :mod:`quadload.engine._lanemath`).

The generated source is kept (``kernel.lane_source``) for inspection. A construct the transform
cannot map (a lane array used whole, sliced or aliased, a return inside a loop, a closure, a
function without source) raises :class:`NotLanifiable` with the reason; the simulator then runs
that controller on the scalar path and says so once.
"""

from __future__ import annotations

import ast
import builtins
import copy
import inspect
import textwrap
import types

from .. import _gencache, _jit
from .._jit import HAVE_NUMBA, numba
from . import _innermost, _lanemath

__all__ = ["lane_block", "uniform_plan", "NotLanifiable", "DEFAULT_FASTMATH", "MATH_NAMES"]

#: LLVM fast-math flags of the lane kernels: no ``nnan``/``ninf`` (the divergence check tests
#: non-finite values) and no ``reassoc`` (it would let the vectorised and the scalar remainder
#: code of one loop round differently, and a run's numbers must not depend on its lane).
DEFAULT_FASTMATH = frozenset({"nsz", "contract"})

#: numpy functions replaced in lane kernels -> name of the replacement in the maths namespace.
MATH_NAMES = {"sin": "sin", "cos": "cos", "arcsin": "asin", "arctan2": "atan2", "tan": "tan",
              "asin": "asin", "atan2": "atan2"}
_LANE = "_l"
_WIDTH = "_LANES"
_FLAT = "__flat"
_MATH = "_lane_math"
_MAX_DEPTH = 24


def _enable_noalias() -> bool:
    """Let ``numba.njit(noalias=True)`` mark a kernel's array arguments ``noalias`` (numba's
    own flag, used by its parallel gufuncs, not exposed as a jit option): the block kernel's
    arrays are distinct buffers, and without the promise LLVM would need a run-time overlap
    check per pair of arrays -- more than its vectoriser allows -- and leave the lane loop
    scalar."""
    if not HAVE_NUMBA:  # pragma: no cover
        return False
    try:
        from numba.core import cpu
        from numba.core.options import TargetOptions

        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = TargetOptions.Mapping("noalias")
        return True
    except Exception:  # noqa: BLE001 - an other numba: compile without the promise
        return False


NOALIAS = _enable_noalias()


class NotLanifiable(Exception):
    """A kernel the lane transform cannot map; the message says why."""


def _py(fn):
    return getattr(fn, "py_func", fn)


def _is_kernel(obj) -> bool:
    return HAVE_NUMBA and isinstance(obj, numba.core.registry.CPUDispatcher)


def _fdef(py):
    if py.__closure__:
        raise NotLanifiable(f"{py.__qualname__} is a closure (free variables "
                            f"{py.__code__.co_freevars}); define it at module level")
    try:
        src = textwrap.dedent(inspect.getsource(py))
    except (OSError, TypeError) as exc:
        raise NotLanifiable(f"{py.__qualname__}: no source ({exc})") from None
    node = ast.parse(src).body[0]
    if not isinstance(node, ast.FunctionDef):
        raise NotLanifiable(f"{py.__qualname__} is not a def (a lambda?)")
    a = node.args
    if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
        raise NotLanifiable(f"{py.__qualname__}: only plain positional parameters are mapped")
    return _unborrow(node, py)


class _Unborrow(ast.NodeTransformer):
    """``borrowed(a)`` -> ``a``: the scalar path's ownership hint (:func:`quadload._jit.borrowed`)
    means nothing in a lane block, whose arrays are flat and indexed element by element."""

    def __init__(self, names):
        self.names = names

    def visit_Call(self, node):
        self.generic_visit(node)
        if (isinstance(node.func, ast.Name) and node.func.id in self.names
                and len(node.args) == 1 and not node.keywords):
            return node.args[0]
        return node


def _unborrow(fdef, py):
    """``fdef`` without :func:`~quadload._jit.borrowed` calls, and without the ``a = a``
    statements that leaves."""
    names = {n for n, v in py.__globals__.items() if v is _jit.borrowed}
    if not names:
        return fdef
    fdef = _Unborrow(names).visit(fdef)

    def keep(st):
        return not (isinstance(st, ast.Assign) and len(st.targets) == 1
                    and isinstance(st.targets[0], ast.Name) and isinstance(st.value, ast.Name)
                    and st.targets[0].id == st.value.id)

    for node in ast.walk(fdef):
        for field in ("body", "orelse", "finalbody"):
            stmts = getattr(node, field, None)
            if isinstance(stmts, list) and stmts and isinstance(stmts[0], ast.stmt):
                kept = [st for st in stmts if keep(st)]
                setattr(node, field, kept or [ast.Pass()])
    return ast.fix_missing_locations(fdef)


def _assigned(body):
    """Local names of a function body (targets of assignments, loops, ...)."""
    out = set()
    for node in ast.walk(ast.Module(body=body, type_ignores=[])):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            out.add(node.id)
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            raise NotLanifiable("global/nonlocal statements are not mapped")
        elif isinstance(node, (ast.FunctionDef, ast.Lambda, ast.ClassDef)):
            raise NotLanifiable("nested functions or lambdas are not mapped")
    return out


def _has_return(stmts):
    return any(isinstance(n, ast.Return) for s in stmts for n in ast.walk(s))


def _lower_returns(stmts, ret, owner):
    """Single exit: each ``return v`` becomes ``ret = v`` with the statements after it (on that
    path) dropped; an ``if`` holding a return takes the rest of the block into its branches."""
    out = []
    for i, st in enumerate(stmts):
        if isinstance(st, ast.Return):
            if st.value is not None and ret is not None:
                out.append(ast.Assign(targets=[ast.Name(id=ret, ctx=ast.Store())],
                                      value=st.value))
            return out
        if isinstance(st, ast.If) and _has_return([st]):
            rest = stmts[i + 1:]
            body = _lower_returns(list(st.body) + copy.deepcopy(rest), ret, owner)
            orelse = _lower_returns(list(st.orelse) + copy.deepcopy(rest), ret, owner)
            out.append(ast.If(test=st.test, body=body or [ast.Pass()],
                              orelse=orelse or []))
            return out
        if _has_return([st]):
            raise NotLanifiable(f"{owner}: a return inside a loop or a with block")
        out.append(st)
    return out


class _Rename(ast.NodeTransformer):
    def __init__(self, mapping):
        self.mapping = mapping

    def visit_Name(self, node):
        new = self.mapping.get(node.id)
        if new is None:
            return node
        if isinstance(new, str):
            return ast.copy_location(ast.Name(id=new, ctx=node.ctx), node)
        return ast.copy_location(copy.deepcopy(new), node)  # an expression (a constant)


class _Gen:
    """One generation: the flat body, the globals it needs, counters for unique names."""

    def __init__(self, math_ns, bindings):
        self.math_ns = math_ns
        self.bindings = bindings
        self.globals = {_MATH: math_ns}
        self.module_tag = {}
        self.n = 0

    def fresh(self, base):
        self.n += 1
        return f"{base}__{self.n}"

    def gname(self, py, name):
        """Unique global name for ``name`` as ``py`` sees it (two modules may use one name)."""
        g = dict(py.__globals__)
        g.update(self.bindings.get(py, {}))
        if name not in g:
            if hasattr(builtins, name):
                return name
            raise NotLanifiable(f"{py.__qualname__}: name {name!r} is not defined")
        val = g[name]
        if isinstance(val, types.ModuleType) or _is_kernel(val) or callable(val):
            key = ("obj", id(val))
        else:
            key = ("val", id(py.__globals__), name, name in self.bindings.get(py, {}))
        if key not in self.module_tag:
            self.module_tag[key] = f"{name}__g{len(self.module_tag)}"
            self.globals[self.module_tag[key]] = val
        return self.module_tag[key]

    def body(self, py, arg_map, depth):
        """``py``'s body with its calls inlined; ``arg_map`` maps its parameters to caller
        names or expressions. Returns (statements, name of the return value or None)."""
        if depth > _MAX_DEPTH:
            raise NotLanifiable(f"{py.__qualname__}: kernels nested deeper than {_MAX_DEPTH}")
        fdef = _fdef(py)
        params = [a.arg for a in fdef.args.args]
        locals_ = _assigned(fdef.body) | set(params)
        mapping = {}
        pre = []
        for p in params:
            v = arg_map[p]
            if self._stored(fdef, p):
                # a parameter the kernel assigns to: a local copy (scalars only)
                new = self.fresh(p)
                pre.append(ast.Assign(targets=[ast.Name(id=new, ctx=ast.Store())],
                                      value=ast.Name(id=v, ctx=ast.Load())
                                      if isinstance(v, str) else v))
                mapping[p] = new
            else:
                mapping[p] = v
        for n in sorted(locals_ - set(params)):  # sorted: the same source in every process
            mapping[n] = self.fresh(n)
        # globals: every other name it loads
        for node in ast.walk(fdef):
            if isinstance(node, ast.Name) and node.id not in mapping:
                mapping[node.id] = self.gname(py, node.id)
        ret = self.fresh(f"ret_{py.__name__}") if _has_return(fdef.body) else None
        body = [st for st in fdef.body if not (isinstance(st, ast.Expr) and isinstance(
            st.value, ast.Constant) and isinstance(st.value.value, str))]  # docstrings
        stmts = _lower_returns(body, ret, py.__qualname__)
        stmts = [_Rename(mapping).visit(s) for s in stmts]
        stmts = self.inline_calls(stmts, py, depth)
        return pre + stmts, ret

    @staticmethod
    def _stored(fdef, name):
        return any(isinstance(n, ast.Name) and n.id == name and isinstance(n.ctx, ast.Store)
                   for n in ast.walk(fdef))

    def kernel_of(self, node):
        """The kernel a call node calls (after renaming), or None."""
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            val = self.globals.get(node.func.id)
            if _is_kernel(val) and val not in self.math_values():
                return val
        return None

    def math_values(self):
        return {getattr(self.math_ns, n, None) for n in ("sin", "cos", "asin", "atan2", "tan",
                                                        "fmod_py", "sincos")}

    def inline_calls(self, stmts, owner_py, depth):
        out = []
        for st in stmts:
            hoisted = []
            hoist = _Hoist(self, hoisted, depth)
            if isinstance(st, (ast.If, ast.For, ast.While)):
                st.body = self.inline_calls(st.body, owner_py, depth)
                st.orelse = self.inline_calls(st.orelse, owner_py, depth)
                if isinstance(st, ast.If):
                    st.test = hoist.visit(st.test)
                elif isinstance(st, ast.For):
                    st.iter = hoist.visit(st.iter)
                elif hoist.visit(st.test) is not None and hoisted:
                    raise NotLanifiable(f"{owner_py.__qualname__}: a kernel call in a while "
                                        "condition")
            elif isinstance(st, ast.Expr) and self.kernel_of(st.value) is not None:
                stmts_, _ = self.inline_one(st.value, depth)
                hoisted.extend(stmts_)
                st = None
            elif isinstance(st, (ast.With, ast.Try)):
                raise NotLanifiable(f"{owner_py.__qualname__}: with/try blocks are not mapped")
            else:
                st = hoist.visit(st)
            out.extend(hoisted)
            if st is not None:
                out.append(st)
        return out

    def inline_one(self, call, depth):
        """Statements computing ``call`` (a kernel call) and the name holding its value."""
        kern = self.kernel_of(call)
        py = _py(kern)
        params = list(inspect.signature(py).parameters)
        if call.keywords or len(call.args) != len(params):
            raise NotLanifiable(f"call of {py.__qualname__} with keywords or "
                                f"{len(call.args)} arguments (it takes {len(params)})")
        pre = []
        arg_map = {}
        for p, a in zip(params, call.args):
            a = _Hoist(self, pre, depth).visit(a)  # kernel calls in the arguments first
            if isinstance(a, ast.Name):
                arg_map[p] = a.id
            elif isinstance(a, ast.Constant):
                arg_map[p] = a
            else:
                tmp = self.fresh(p)
                pre.append(ast.Assign(targets=[ast.Name(id=tmp, ctx=ast.Store())], value=a))
                arg_map[p] = tmp
        stmts, ret = self.body(py, arg_map, depth + 1)
        return pre + stmts, ret


class _Hoist(ast.NodeTransformer):
    """Replace the kernel calls of an expression (or a simple statement) by the names of their
    inlined values; the inlined statements go into ``hoisted``, before the statement."""

    def __init__(self, gen, hoisted, depth):
        self.gen = gen
        self.hoisted = hoisted
        self.depth = depth

    def visit_Call(self, node):
        if self.gen.kernel_of(node) is None:
            return self.generic_visit(node)
        stmts, ret = self.gen.inline_one(node, self.depth)
        self.hoisted.extend(stmts)
        if ret is None:
            raise NotLanifiable(f"the value of {node.func.id.split('__g')[0]!r} (which returns "
                                "nothing) is used")
        return ast.Name(id=ret, ctx=ast.Load())


def _const_eval(expr, glb):
    """Value of an expression of constants and globals (raises if it has anything else)."""
    code = compile(ast.fix_missing_locations(ast.Expression(copy.deepcopy(expr))), "<c>", "eval")
    return eval(code, dict(glb))  # noqa: S307 - our own generated expressions


def _unroll(stmts, glb, owner, limit=32):
    """``for i in range(N)`` with a constant ``N <= limit`` (and no break/continue) written out
    N times: the lane loop must be the innermost loop for LLVM's vectoriser."""
    out = []
    for st in stmts:
        for field in ("body", "orelse"):
            if hasattr(st, field) and isinstance(getattr(st, field), list):
                setattr(st, field, _unroll(getattr(st, field), glb, owner, limit))
        if (isinstance(st, ast.For) and isinstance(st.target, ast.Name) and not st.orelse
                and isinstance(st.iter, ast.Call) and isinstance(st.iter.func, ast.Name)
                and st.iter.func.id == "range" and 1 <= len(st.iter.args) <= 2
                and not any(isinstance(n, (ast.Break, ast.Continue)) for b in st.body
                            for n in ast.walk(b))):
            try:
                bounds = [int(_const_eval(a, glb)) for a in st.iter.args]
            except Exception:  # noqa: BLE001 - not a constant range: keep the loop
                bounds = None
            if bounds is not None:
                lo, hi = (0, bounds[0]) if len(bounds) == 1 else bounds
                if 0 <= hi - lo <= limit:
                    for i in range(lo, hi):
                        out.extend(_Rename({st.target.id: ast.Constant(value=i)}).visit(
                            copy.deepcopy(b)) for b in st.body)
                    continue
        out.append(st)
    return out


def _prune(stmts, glb):
    """Fold the branches a block's constants decide (mode codes compiled in, ``if smc``):
    locals assigned once from constant expressions are propagated, ``if`` statements whose test
    is then constant keep the branch taken. Less code for numba and LLVM to compile."""
    mod = ast.Module(body=stmts, type_ignores=[])
    stores = {}
    for node in ast.walk(mod):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            stores[node.id] = stores.get(node.id, 0) + 1
    known = {}
    env = dict(glb)
    env["__builtins__"] = builtins

    def const(expr):
        names = {n.id for n in ast.walk(expr) if isinstance(n, ast.Name)}
        if any(n not in known and n not in glb and not hasattr(builtins, n) for n in names):
            return None
        if any(isinstance(n, (ast.Subscript, ast.Call)) and not (
                isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
                and n.func.id in ("int", "float", "bool", "abs")) for n in ast.walk(expr)):
            return None
        try:
            return (_const_eval(expr, {**env, **known}),)
        except Exception:  # noqa: BLE001 - not constant
            return None

    def walk(body):
        out = []
        for st in body:
            if (isinstance(st, ast.Assign) and len(st.targets) == 1
                    and isinstance(st.targets[0], ast.Name) and stores[st.targets[0].id] == 1):
                v = const(st.value)
                if v is not None and isinstance(v[0], (bool, int, float)):
                    known[st.targets[0].id] = v[0]
            if isinstance(st, ast.If):
                v = const(st.test)
                if v is not None:
                    out.extend(walk(st.body if v[0] else st.orelse))
                    continue
                st.body = walk(st.body) or [ast.Pass()]
                st.orelse = walk(st.orelse)
            elif isinstance(st, (ast.For, ast.While)):
                st.body = walk(st.body) or [ast.Pass()]
            out.append(st)
        return out

    return walk(stmts)


def _share_maths(body, lane_arrays, glb):
    """Evaluate each transcendental function once per value, and sine and cosine of one angle
    by one ``sincos`` (one range reduction): after inlining, the law and the plant both take
    sin/cos of the swing angles. Two calls share a value when their arguments are the same
    expression of single-assignment locals and of arrays the kernel never writes (so the
    values are equal, bit for bit)."""
    stores = {}
    written = set()
    for node in ast.walk(ast.Module(body=body, type_ignores=[])):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            stores[node.id] = stores.get(node.id, 0) + 1
        if (isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Store)
                and isinstance(node.value, ast.Name)):
            written.add(node.value.id)
    defs = {}  # single-assignment top-level locals -> canonical value

    def canon(expr):
        bad = [False]

        class C(ast.NodeTransformer):
            def visit_Name(self, n):
                if n.id in defs:
                    d = defs[n.id]
                    return d if isinstance(d, ast.Name) else self.visit(copy.deepcopy(d))
                if n.id in stores:  # a local assigned twice or under a branch
                    bad[0] = True
                return n

            def visit_Subscript(self, n):
                if isinstance(n.value, ast.Name) and n.value.id in written:
                    bad[0] = True
                return self.generic_visit(n)

            def visit_Attribute(self, n):  # offsets of two modules' layouts: by value
                try:
                    v = _const_eval(n, glb)
                except Exception:  # noqa: BLE001 - not a constant
                    return self.generic_visit(n)
                return ast.Constant(value=v) if isinstance(v, (int, float)) else n

        out = C().visit(copy.deepcopy(expr))
        return None if bad[0] else ast.dump(out)

    seen = {}  # (function, canonical argument) -> local holding the value
    out = []
    for st in body:
        if (isinstance(st, ast.Assign) and len(st.targets) == 1
                and isinstance(st.targets[0], ast.Name) and stores.get(st.targets[0].id) == 1):
            name = st.targets[0].id
            v = st.value
            if (isinstance(v, ast.Call) and isinstance(v.func, ast.Attribute)
                    and isinstance(v.func.value, ast.Name) and v.func.value.id == _MATH
                    and v.func.attr in ("sin", "cos", "asin", "atan2") and not v.keywords):
                key = canon(ast.Tuple(elts=v.args, ctx=ast.Load()))
                if key is not None:
                    if (v.func.attr, key) in seen:
                        st = ast.Assign(targets=st.targets,
                                        value=ast.Name(id=seen[(v.func.attr, key)],
                                                       ctx=ast.Load()))
                    else:
                        seen[(v.func.attr, key)] = name
            defs[name] = st.value if not isinstance(st.value, ast.Call) else ast.Name(
                id=name, ctx=ast.Load())
        out.append(st)
    # sin and cos of one argument -> one sincos at the first of the two
    pairs = {}
    for (f, key), name in seen.items():
        if f in ("sin", "cos"):
            pairs.setdefault(key, {})[f] = name
    first = {}
    for d in pairs.values():
        if "sin" in d and "cos" in d:
            first[d["sin"]] = (d["sin"], d["cos"])
            first[d["cos"]] = (d["sin"], d["cos"])
    result, done = [], set()
    for st in out:
        tgt = st.targets[0].id if isinstance(st, ast.Assign) and isinstance(
            st.targets[0], ast.Name) else None
        if tgt in first and isinstance(st.value, ast.Call):
            sn, cn = first[tgt]
            if (sn, cn) in done:
                continue
            done.add((sn, cn))
            result.append(ast.Assign(
                targets=[ast.Tuple(elts=[ast.Name(id=sn, ctx=ast.Store()),
                                         ast.Name(id=cn, ctx=ast.Store())], ctx=ast.Store())],
                value=ast.Call(func=ast.Attribute(value=ast.Name(id=_MATH, ctx=ast.Load()),
                                                  attr="sincos", ctx=ast.Load()),
                               args=st.value.args, keywords=[])))
            continue
        result.append(st)
    return result


class _ToLanes(ast.NodeTransformer):
    """``a[i]`` -> ``a[i, l]`` (or ``a[i, 0]`` on a uniform slot), ``x`` -> ``x[l]``, numpy
    maths -> the lane maths, ``%`` -> ``fmod_py``."""

    def __init__(self, owner, lane_arrays, lane_scalars, uniform, glb):
        self.owner = owner
        self.lane_arrays = set(lane_arrays)
        self.lane_scalars = set(lane_scalars)
        self.uniform = dict(uniform or {})  # (array, slot) -> value
        self.glb = glb
        self.modules = {k for k, v in glb.items() if isinstance(v, types.ModuleType)
                        and v.__name__ in ("numpy", "math")}

    def _fail(self, node, why):
        raise NotLanifiable(f"{self.owner}: {why}")

    def _slot(self, idx):
        try:
            return int(_const_eval(idx, self.glb))
        except Exception:  # noqa: BLE001 - not a constant index
            return None

    def visit_Subscript(self, node):
        # a[idx] -> a_flat[idx * L + l]: with the block width L a compile-time constant, the
        # distance between two rows is known, so LLVM needs no run-time overlap checks
        base = node.value
        if isinstance(base, ast.Name) and base.id in self.lane_arrays:
            idx = self.visit(node.slice)
            if isinstance(idx, (ast.Slice, ast.Tuple)):
                self._fail(node, f"array {base.id!r} is sliced or indexed by a tuple; lanes need "
                                 "one scalar index per access")
            key = (base.id, self._slot(idx))
            if key in self.uniform and self.uniform[key] is None:
                # uniform but not compiled in: lane 0's value, a loop invariant
                row = ast.BinOp(left=idx, op=ast.Mult(),
                                right=ast.Name(id=_WIDTH, ctx=ast.Load()))
                return ast.copy_location(ast.Subscript(
                    value=ast.Name(id=base.id + _FLAT, ctx=ast.Load()), slice=row,
                    ctx=node.ctx), node)
            if key in self.uniform:
                # a mode code the block holds one value of: a constant of the kernel, so
                # its branches fold away at compile time
                if not isinstance(node.ctx, ast.Load):
                    self._fail(node, f"store to the uniform slot {key}")
                return ast.copy_location(ast.Constant(value=float(self.uniform[key])), node)
            row = ast.BinOp(left=idx, op=ast.Mult(), right=ast.Name(id=_WIDTH, ctx=ast.Load()))
            flat = ast.BinOp(left=row, op=ast.Add(), right=ast.Name(id=_LANE, ctx=ast.Load()))
            new = ast.Subscript(value=ast.Name(id=base.id + _FLAT, ctx=ast.Load()), slice=flat,
                                ctx=node.ctx)
            return ast.copy_location(new, node)
        return self.generic_visit(node)

    def visit_Attribute(self, node):
        if isinstance(node.value, ast.Name) and node.value.id in self.lane_arrays:
            if node.attr != "shape":
                self._fail(node, f"attribute {node.attr!r} of array {node.value.id!r}")
            return node
        return self.generic_visit(node)

    def visit_Name(self, node):
        if node.id in self.lane_arrays:
            self._fail(node, f"array {node.id!r} is used whole (passed to a function that is "
                             "not a kernel, aliased or returned); lanes map a[i] reads/writes")
        if node.id in self.lane_scalars:
            if not isinstance(node.ctx, ast.Load):
                self._fail(node, f"assignment to the lane scalar {node.id!r}")
            return ast.copy_location(ast.Subscript(
                value=ast.Name(id=node.id, ctx=ast.Load()),
                slice=ast.Name(id=_LANE, ctx=ast.Load()), ctx=ast.Load()), node)
        return node

    def visit_BinOp(self, node):
        node = self.generic_visit(node)
        if isinstance(node.op, ast.Mod):
            return ast.copy_location(ast.Call(
                func=ast.Attribute(value=ast.Name(id=_MATH, ctx=ast.Load()), attr="fmod_py",
                                   ctx=ast.Load()), args=[node.left, node.right], keywords=[]),
                node)
        return node

    def visit_Call(self, node):
        f = node.func
        if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                and f.value.id in self.modules and f.attr in MATH_NAMES):
            args = [self.visit(a) for a in node.args]
            return ast.copy_location(ast.Call(
                func=ast.Attribute(value=ast.Name(id=_MATH, ctx=ast.Load()),
                                   attr=MATH_NAMES[f.attr], ctx=ast.Load()),
                args=args, keywords=[]), node)
        return self.generic_visit(node)


_COUNT = [0]


def _flatten(fn, lane_arrays, lane_scalars, math_ns, bindings):
    py = _py(fn)
    gen = _Gen(math_ns, bindings or {})
    fdef = _fdef(py)
    params = [a.arg for a in fdef.args.args]
    missing = (set(lane_arrays) | set(lane_scalars)) - set(params)
    if missing:
        raise NotLanifiable(f"{py.__qualname__} has no parameters {sorted(missing)}")
    if _has_return(fdef.body):
        raise NotLanifiable(f"{py.__qualname__}: a block kernel returns nothing")
    stmts, _ = gen.body(py, {p: p for p in params}, 0)
    return py, gen, fdef, stmts


def uniform_plan(fn, param_arrays, *, bindings=None):
    """Slots of ``fn``'s parameter arrays (after inlining every kernel it calls) that decide a
    branch: read through ``int(a[slot])``, compared in an ``if`` test, or read into a name an
    ``if`` tests. Runs that agree on them share a block, and the block kernel takes their
    values as constants.

    Returns
    -------
    list of (str, int)
        ``(array parameter, slot)``, sorted.
    """
    math_ns = _lanemath
    py, gen, fdef, stmts = _flatten(fn, param_arrays, (), math_ns, bindings)
    tf = _ToLanes(py.__qualname__, param_arrays, (), None, gen.globals)
    mod = ast.Module(body=stmts, type_ignores=[])
    reads = {}  # local name -> (array, slot) it was assigned from
    found = set()

    def slot_of(node):
        if (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
                and node.value.id in param_arrays):
            sl = tf._slot(node.slice)
            if sl is not None:
                return (node.value.id, sl)
        return None

    for node in ast.walk(mod):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                node.targets[0], ast.Name):
            k = slot_of(node.value)
            if k is not None:
                reads[node.targets[0].id] = k
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "int" and len(node.args) == 1):
            k = slot_of(node.args[0])
            if k is not None:
                found.add(k)
    for node in ast.walk(mod):
        if isinstance(node, (ast.If, ast.IfExp)):
            for sub in ast.walk(node.test):
                k = slot_of(sub)
                if k is not None:
                    found.add(k)
                if isinstance(sub, ast.Name) and sub.id in reads:
                    found.add(reads[sub.id])
    return sorted(found)


def _lane_loop(stmts, lanes_tf, lane_arrays, math_ns, glb):
    """``for l in range(L): <stmts, lane-mapped>``, its constant branches folded and its
    transcendental functions shared."""
    body = [lanes_tf.visit(s) for s in stmts]
    for _ in range(4):  # a folded branch can make more locals single-assignment constants
        n_before = sum(1 for st in body for _ in ast.walk(st))
        body = _prune(body, glb)
        if sum(1 for st in body for _ in ast.walk(st)) == n_before:
            break
    if hasattr(math_ns, "sincos"):
        body = _share_maths(body, lane_arrays, glb)
    return ast.For(target=ast.Name(id=_LANE, ctx=ast.Store()),
                   iter=ast.Call(func=ast.Name(id="range", ctx=ast.Load()),
                                 args=[ast.Name(id=_WIDTH, ctx=ast.Load())], keywords=[]),
                   body=body or [ast.Pass()], orelse=[])


def lane_block(fn, lane_arrays, lane_scalars=(), *, lanes=8, uniform=None, math_ns=None,
               fastmath=DEFAULT_FASTMATH, bindings=None, cache=True, innermost=False,
               lane_index=()):
    """Block version of kernel ``fn``: the same parameters, its body run for every lane.

    Parameters
    ----------
    fn : numba dispatcher or function
        The kernel on 1-D arrays (its ``py_func`` source and those of the kernels it calls are
        transformed).
    lane_arrays : sequence of str
        Its array parameters that become ``(n, L)`` arrays indexed ``a[i, l]``.
    lane_scalars : sequence of str
        Its scalar parameters that become ``(L,)`` arrays indexed ``x[l]``.
    lanes : int
        The block width L (a compile-time constant of the kernel; its lane arrays must be
        C-contiguous ``(n, L)``).
    uniform : dict, optional
        ``{(array parameter, slot): value}``: slots every lane of a block shares (mode codes,
        :func:`uniform_plan`), compiled in as constants; a value ``None`` reads lane 0 (one
        kernel for every value, the branches left to LLVM).
    math_ns : namespace, optional
        ``sin``, ``cos``, ``asin``, ``atan2``, ``tan``, ``fmod_py`` as numba kernels (default
        :mod:`quadload.engine._lanemath`).
    fastmath : set of str or bool
        LLVM fast-math flags.
    bindings : dict, optional
        ``{py_function: {global name: value}}``: globals rebound before the transform (the
        ``LAW`` the right-hand side calls).
    cache : bool
        Whether the compiled kernel may be cached on disk.
    innermost : bool
        Write the lanes out inside the innermost loops instead of one lane loop around the
        body (:mod:`quadload.engine._innermost`): for the array phases of a step.
    lane_index : sequence of str
        With ``innermost``: scalar parameters that stand for the lane's position (the scalar
        path's run index ``b``; ``status[b]`` becomes lane ``l``'s entry).

    Returns
    -------
    numba dispatcher
        ``f__block(*fn's arguments)``; ``.lane_source`` is its generated source.

    Example
    -------
    >>> from quadload.trajectory import helix_reference
    >>> ref_block = lane_block(helix_reference, ["p", "out"])  # doctest: +SKIP
    """
    if math_ns is None:
        math_ns = _lanemath
    py, gen, fdef, stmts = _flatten(fn, lane_arrays, lane_scalars, math_ns, bindings)
    if not innermost:  # the lane loop innermost: short constant loops written out
        stmts = _unroll(stmts, gen.globals, py.__qualname__)
    lanes_tf = _ToLanes(py.__qualname__, lane_arrays, lane_scalars, uniform, gen.globals)
    if innermost:
        try:
            lane_loop = _innermost.innermost(
                stmts, lanes=lanes, lane_arrays=lane_arrays, lane_scalars=lane_scalars,
                lane_index=lane_index, to_lanes=lanes_tf, lane_var=_LANE, width_name=_WIDTH,
                owner=py.__qualname__)
        except _innermost.NotMapped as exc:
            raise NotLanifiable(str(exc)) from None
    else:
        lane_loop = [_lane_loop(stmts, lanes_tf, lane_arrays, math_ns, gen.globals)]
    # the lane arrays arrive flat (n * L,), C order of (n, L): a reshape inside would be an
    # opaque call through which LLVM loses the arrays' noalias
    prologue = [ast.Assign(targets=[ast.Name(id=a + _FLAT, ctx=ast.Store())],
                           value=ast.Name(id=a, ctx=ast.Load())) for a in lane_arrays]
    new = ast.FunctionDef(name="_", args=copy.deepcopy(fdef.args),
                          body=prologue + (lane_loop or [ast.Pass()]),
                          decorator_list=[], returns=None, type_comment=None)
    mod = ast.fix_missing_locations(ast.Module(body=[new], type_ignores=[]))
    g = dict(gen.globals)
    g[_WIDTH] = int(lanes)
    opts = dict(error_model="numpy", fastmath=set(fastmath) if fastmath else False)
    if NOALIAS:
        opts["noalias"] = True  # callers pass distinct buffers (see _enable_noalias)
    key = _gencache.digest(ast.unparse(mod), g, sorted((k, sorted(v) if isinstance(v, set)
                                                         else v) for k, v in opts.items()))
    f = None
    if key is not None and cache and HAVE_NUMBA:
        # named by its digest, written to a file: numba caches it on disk
        new.name = f"{py.__name__}__block_{key}"
        src = ast.unparse(mod)
        f = _gencache.define(src, g, new.name)
    if f is None:  # compiled in memory, once per process
        _COUNT[0] += 1
        new.name = f"{py.__name__}__block{_COUNT[0]}"
        src = ast.unparse(mod)
        g["__builtins__"] = builtins
        exec(compile(src, f"<lane block of {py.__module__}.{py.__qualname__}>", "exec"), g)
        f = g[new.name]
        key = None
    disp = numba.njit(cache=key is not None, **opts)(f) if HAVE_NUMBA else f
    disp.lane_key = key
    disp.lane_source = src
    return disp
