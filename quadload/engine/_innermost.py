"""The lane transform with the lane loop innermost: for a step's array phases (the RK4 stage
combination, the wind filters' update, the log row, the end-of-step bookkeeping).

:func:`quadload.engine._lanify.lane_block` wraps a kernel's whole body in one lane loop,
``for l in range(L): <body>``: right for the right-hand side, whose body is straight-line
code. A phase that loops over the state (``for i in range(n): tmp[i] = s[i] + h * kk[i]``)
would then run its loop inside the lane loop, one lane at a time, with the lanes ``L`` apart
in memory. Here the lanes are written out instead, inside the innermost loop: every leaf
statement (an assignment) becomes ``L`` copies, one per lane (a constant), next to each other;
an elementwise loop runs over the block's flat entries::

    for i in range(nx):                     for i in range(nx):
        acc = 0.0                               acc__L0 = 0.0  ...  acc__L7 = 0.0
        for j in range(nx):           ->        for j in range(nx):
            acc += A[i, j] * x[j]                   acc__L0 += A[i, j] * x__flat[j * L + 0]
        xn[i] = acc                                 ...
                                                xn__flat[i * L + 0] = acc__L0  ...
    for i in range(n):                      for i in range(n * L):
        tmp[i] = s[i] + h * kk[i]     ->        tmp__flat[i] = s__flat[i] + h * kk__flat[i]

The order of one lane's operations is the scalar kernel's, so the numbers are its numbers.
This is valid because lanes share nothing they write: loop bounds and ``if`` tests that do
not depend on the lane stay as they are; a local that depends on the lane gets one copy per lane
(``acc`` -> ``acc__L0 ... acc__L7``); an ``if`` whose test depends on the lane is written out
whole once per lane (each lane's scalar code: where such a branch is rare, as a run stopping, a
branch is cheaper than a select on every entry); an array that is neither a lane array nor
indexed by the lane index (``lane_index``, the scalar path's run index ``b``: ``status[b]`` ->
``status[l]``) must not be written. An elementwise loop (``for i in range(n)`` storing only
``a[i]`` of lane arrays) runs over the block's flat entries, ``range(n * L)``: LLVM's loop
vectoriser takes such a loop whole, while it leaves short, fully unrolled lane copies scalar.
Anything else raises :class:`NotMapped` (the lane transform's
:class:`~quadload.engine._lanify.NotLanifiable`).
"""

from __future__ import annotations

import ast
import copy

__all__ = ["innermost", "NotMapped"]


class NotMapped(Exception):
    """A construct the innermost transform cannot map (the lane transform reports it as
    :class:`~quadload.engine._lanify.NotLanifiable`)."""




def _names(node):
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


class _Shape(ast.NodeTransformer):
    """``a.shape[0]`` of a lane array (flat, ``n * L``) -> ``a.shape[0] // L``: the scalar
    kernel's length ``n``."""

    def __init__(self, lane_arrays, width):
        self.lane_arrays = lane_arrays
        self.width = width

    def visit_Subscript(self, node):
        v = node.value
        if (isinstance(v, ast.Attribute) and v.attr == "shape" and isinstance(v.value, ast.Name)
                and v.value.id in self.lane_arrays):
            return ast.copy_location(ast.BinOp(left=node, op=ast.FloorDiv(),
                                               right=ast.Name(id=self.width, ctx=ast.Load())),
                                     node)
        return self.generic_visit(node)


class _PerLane(ast.NodeTransformer):
    """One lane's copy of a statement already mapped by ``_ToLanes``: the lane variable and
    the lane index -> the constant ``lane``, lane-dependent locals -> their copy."""

    def __init__(self, lane, lane_var, lane_index, dependent):
        self.lane = lane
        self.lane_var = lane_var
        self.lane_index = lane_index
        self.dependent = dependent

    def visit_Name(self, node):
        if node.id == self.lane_var or node.id in self.lane_index:
            return ast.copy_location(ast.Constant(value=self.lane), node)
        if node.id in self.dependent:
            return ast.copy_location(ast.Name(id=f"{node.id}__L{self.lane}", ctx=node.ctx), node)
        return node


class _Innermost:
    def __init__(self, lanes, lane_arrays, lane_scalars, lane_index, to_lanes, lane_var,
                 width):
        self.width = width
        self.lanes = int(lanes)
        self.lane_arrays = set(lane_arrays)
        self.lane_scalars = set(lane_scalars)
        self.lane_index = set(lane_index)
        self.to_lanes = to_lanes
        self.lane_var = lane_var
        self.dependent = set()

    # which locals depend on the lane ---------------------------------------------------
    def _depends(self, expr) -> bool:
        for n in ast.walk(expr):
            if isinstance(n, ast.Name) and (n.id in self.lane_scalars or n.id in self.lane_index
                                            or n.id in self.dependent):
                return True
            if (isinstance(n, ast.Subscript) and isinstance(n.value, ast.Name)
                    and n.value.id in self.lane_arrays):
                return True
        return False

    def find_dependent(self, stmts):
        """Fixpoint: a local is lane-dependent when one of its assignments reads the lane or
        happens under a lane-dependent test."""
        changed = True
        while changed:
            changed = False
            for st, guarded in self._assignments(stmts, False):
                tgt = st.target if isinstance(st, ast.AugAssign) else st.targets[0]
                if not isinstance(tgt, ast.Name) or tgt.id in self.dependent:
                    continue
                if guarded or self._depends(st.value) or (
                        isinstance(st, ast.AugAssign) and tgt.id in self.dependent):
                    self.dependent.add(tgt.id)
                    changed = True

    def _assignments(self, stmts, guarded):
        for st in stmts:
            if isinstance(st, (ast.Assign, ast.AugAssign)):
                if isinstance(st, ast.Assign) and len(st.targets) != 1:
                    raise NotMapped("multiple assignment targets")
                yield st, guarded
            elif isinstance(st, ast.For):
                yield from self._assignments(st.body, guarded)
            elif isinstance(st, ast.If):
                g = guarded or self._depends(st.test)
                yield from self._assignments(st.body, g)
                yield from self._assignments(st.orelse, g)

    # the transform ----------------------------------------------------------------------
    def block(self, stmts):
        out = []
        for st in stmts:
            out.extend(self.stmt(st))
        return out

    def stmt(self, st):
        if isinstance(st, (ast.While, ast.Break, ast.Continue, ast.Return, ast.With, ast.Try)):
            raise NotMapped(f"a {type(st).__name__.lower()} statement")
        if isinstance(st, ast.For):
            if not (isinstance(st.target, ast.Name)) or st.orelse:
                raise NotMapped("a loop with a tuple target or an else")
            if self._depends(st.iter):
                raise NotMapped("a loop whose bounds depend on the lane")
            flat = self._flat_loop(st)
            if flat is not None:
                return [flat]
            new = copy.copy(st)
            new.iter = self.to_lanes.visit(copy.deepcopy(st.iter))
            new.body = self.block(st.body) or [ast.Pass()]
            return [new]
        if isinstance(st, ast.If):
            if not self._depends(st.test):
                new = copy.copy(st)
                new.test = self.to_lanes.visit(copy.deepcopy(st.test))
                new.body = self.block(st.body) or [ast.Pass()]
                new.orelse = self.block(st.orelse)
                return [new]
            # a test that depends on the lane: the whole statement once per lane, in lane
            # order (the scalar code of each lane; a branch is cheap where it is rare)
            self._check_stores(st)
            return self._copies(self.to_lanes.visit(copy.deepcopy(st)))
        if isinstance(st, (ast.Assign, ast.AugAssign, ast.Expr)):
            return self.leaf(st)
        raise NotMapped(f"a {type(st).__name__} statement")

    def _check_stores(self, st):
        for node in ast.walk(st):
            if isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Store):
                arr = node.value.id if isinstance(node.value, ast.Name) else None
                if arr not in self.lane_arrays and not (_names(node.slice) & self.lane_index):
                    raise NotMapped(f"a store to {ast.unparse(node)}, an array no lane owns")
            if isinstance(node, (ast.While, ast.Break, ast.Continue, ast.Return)):
                raise NotMapped(f"a {type(node).__name__.lower()} statement")

    def _flat_loop(self, st):
        """``for i in range(n)`` whose body only stores ``a[i]`` of lane arrays from ``b[i]``
        of lane arrays and lane-invariant values (an elementwise phase): the lanes' entries
        are the block's flat entries ``i * L + l``, so the loop runs over ``range(n * L)``
        on the flat arrays -- one long loop LLVM's loop vectoriser takes whole."""
        i = st.target.id
        if len(st.iter.args) != 1 or not isinstance(st.iter.func, ast.Name):
            return None
        for leaf in st.body:
            if not isinstance(leaf, (ast.Assign, ast.AugAssign)):
                return None
            tgt = leaf.target if isinstance(leaf, ast.AugAssign) else leaf.targets[0]
            if not (isinstance(tgt, ast.Subscript) and isinstance(tgt.value, ast.Name)
                    and tgt.value.id in self.lane_arrays):
                return None
        uses = {"ok": True}

        class Flat(ast.NodeTransformer):
            def visit_Subscript(s_, node):
                if (isinstance(node.value, ast.Name) and node.value.id in self.lane_arrays
                        and isinstance(node.slice, ast.Name) and node.slice.id == i):
                    return ast.copy_location(ast.Subscript(
                        value=ast.Name(id=node.value.id + "__flat", ctx=ast.Load()),
                        slice=ast.Name(id=i, ctx=ast.Load()), ctx=node.ctx), node)
                s_.generic_visit(node)
                return node

            def visit_Name(s_, node):
                if (node.id == i or node.id in self.lane_arrays or node.id in self.lane_scalars
                        or node.id in self.lane_index or node.id in self.dependent):
                    uses["ok"] = False
                return node

        body = [Flat().visit(copy.deepcopy(b)) for b in st.body]
        if not uses["ok"]:
            return None
        body = [self.to_lanes.visit(b) for b in body]
        n_flat = ast.BinOp(left=self.to_lanes.visit(copy.deepcopy(st.iter.args[0])),
                           op=ast.Mult(), right=ast.Name(id=self.width, ctx=ast.Load()))
        return ast.For(target=ast.Name(id=i, ctx=ast.Store()),
                       iter=ast.Call(func=ast.Name(id="range", ctx=ast.Load()), args=[n_flat],
                                     keywords=[]), body=body, orelse=[])

    def leaf(self, st):
        tgt = st.target if isinstance(st, ast.AugAssign) else (
            st.targets[0] if isinstance(st, ast.Assign) else None)
        if isinstance(tgt, ast.Name) and tgt.id not in self.dependent:
            # a lane-invariant local: once, for every lane
            return [self.to_lanes.visit(copy.deepcopy(st))]
        self._check_stores(st)
        return self._copies(self.to_lanes.visit(copy.deepcopy(st)))

    def _copies(self, st):
        return [_PerLane(lane, self.lane_var, self.lane_index, self.dependent).visit(
            copy.deepcopy(st)) for lane in range(self.lanes)]


def innermost(stmts, *, lanes, lane_arrays, lane_scalars, lane_index, to_lanes, lane_var,
              width_name, owner):
    """The statements of a flattened kernel body with the lanes written out innermost.

    Parameters
    ----------
    stmts : list of ast.stmt
        The body, every kernel call inlined and constant loops unrolled
        (:mod:`quadload.engine._lanify`).
    lanes : int
        The block width L.
    lane_arrays, lane_scalars : sequence of str
        As :func:`quadload.engine._lanify.lane_block`.
    lane_index : sequence of str
        Scalar parameters that stand for the lane's position (the scalar path's run index):
        each copy reads its lane's number.
    to_lanes : ast.NodeTransformer
        The lane mapping of array reads and writes (``a[i]`` -> ``a__flat[i * L + l]``).
    lane_var, width_name : str
        The names the mapping uses for the lane and for L.
    owner : str
        The kernel's name, for the message of a construct not mapped.

    Returns
    -------
    list of ast.stmt
        The body to compile, without a lane loop.

    Raises
    ------
    NotMapped
        Naming the kernel and the construct the transform cannot map.
    """
    stmts = [_Shape(set(lane_arrays), width_name).visit(s) for s in stmts]
    tf = _Innermost(lanes, lane_arrays, lane_scalars, lane_index, to_lanes, lane_var,
                    width_name)
    try:
        tf.find_dependent(stmts)
        return tf.block(stmts)
    except NotMapped as exc:
        raise NotMapped(f"{owner}: {exc} (lanes innermost)") from None
