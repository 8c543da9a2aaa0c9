"""The lane transform with the lane loop innermost: for a step's array phases (the RK4 stage
combination, the wind filters' update, the log row, the end-of-step bookkeeping).

:func:`quadload.engine._lanify.lane_block` wraps a kernel's whole body in one lane loop,
``for l in range(L): <body>``: right for the right-hand side, whose body is straight-line
code. A phase that loops over the state (``for i in range(n): tmp[i] = s[i] + h * kk[i]``)
would then run its loop inside the lane loop, one lane at a time, with the lanes ``L`` apart
in memory. Here the lanes are written out instead, inside the innermost loop: every leaf
statement (an assignment) becomes ``L`` copies, one per lane (a constant), next to each other,
which LLVM's straight-line vectoriser packs into vector instructions::

    for i in range(n):                  for i in range(n):
        tmp[i] = s[i] + h * kk[i]   ->      tmp__flat[i * L + 0] = s__flat[i * L + 0] + h * ...
                                            ...
                                            tmp__flat[i * L + 7] = s__flat[i * L + 7] + h * ...

The order of one lane's operations is the scalar kernel's, so the numbers are its numbers.
This is valid because lanes share nothing they write: loop bounds and ``if`` tests that do not
depend on the lane stay as they are; a local that depends on the lane gets one copy per lane
(``acc`` -> ``acc__L0 ... acc__L7``); an ``if`` whose test depends on the lane is evaluated once
per lane into a guard local and guards that lane's copies of the statements under it; an array
that is neither a lane array nor indexed by the lane index (``lane_index``, the scalar path's
run index ``b``: ``status[b]`` -> ``status[l]``) must not be written. Anything else raises
:class:`~quadload.engine._lanify.NotLanifiable`.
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
    def __init__(self, lanes, lane_arrays, lane_scalars, lane_index, to_lanes, lane_var):
        self.lanes = int(lanes)
        self.lane_arrays = set(lane_arrays)
        self.lane_scalars = set(lane_scalars)
        self.lane_index = set(lane_index)
        self.to_lanes = to_lanes
        self.lane_var = lane_var
        self.dependent = set()
        self.n_guards = 0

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
    def block(self, stmts, guard):
        out = []
        for st in stmts:
            out.extend(self.stmt(st, guard))
        return out

    def stmt(self, st, guard):
        if isinstance(st, (ast.While, ast.Break, ast.Continue, ast.Return, ast.With, ast.Try)):
            raise NotMapped(f"a {type(st).__name__.lower()} statement")
        if isinstance(st, ast.For):
            if not (isinstance(st.target, ast.Name)) or st.orelse:
                raise NotMapped("a loop with a tuple target or an else")
            if self._depends(st.iter):
                raise NotMapped("a loop whose bounds depend on the lane")
            new = copy.copy(st)
            new.iter = self.to_lanes.visit(copy.deepcopy(st.iter))
            new.body = self.block(st.body, guard) or [ast.Pass()]
            return [new]
        if isinstance(st, ast.If):
            if not self._depends(st.test):
                new = copy.copy(st)
                new.test = self.to_lanes.visit(copy.deepcopy(st.test))
                new.body = self.block(st.body, guard) or [ast.Pass()]
                new.orelse = self.block(st.orelse, guard)
                return [new]
            return self._guarded_if(st, guard)
        if isinstance(st, (ast.Assign, ast.AugAssign, ast.Expr)):
            return self.leaf(st, guard)
        raise NotMapped(f"a {type(st).__name__} statement")

    def _guarded_if(self, st, guard):
        """An ``if`` whose test depends on the lane: its test once per lane into two guard
        locals (taken, not taken; each and-ed with the enclosing guard), then both branches
        with those guards."""
        self.n_guards += 1
        yes, no = f"_guard{self.n_guards}_y", f"_guard{self.n_guards}_n"
        self.dependent.update((yes, no))
        test = self.to_lanes.visit(copy.deepcopy(st.test))
        outer = ast.Name(id=guard, ctx=ast.Load()) if guard else None
        out = []
        tests = [(yes, test)]
        if st.orelse:
            tests.append((no, ast.UnaryOp(op=ast.Not(), operand=copy.deepcopy(test))))
        for tgt, value in tests:
            if outer is not None:
                value = ast.BoolOp(op=ast.And(), values=[copy.deepcopy(outer), value])
            out.extend(self._copies(ast.Assign(targets=[ast.Name(id=tgt, ctx=ast.Store())],
                                               value=value), None))
        return out + self.block(st.body, yes) + self.block(st.orelse, no)

    def leaf(self, st, guard):
        tgt = st.target if isinstance(st, ast.AugAssign) else (
            st.targets[0] if isinstance(st, ast.Assign) else None)
        if isinstance(tgt, ast.Name) and tgt.id not in self.dependent:
            # a lane-invariant local: once, for every lane
            return [self.to_lanes.visit(copy.deepcopy(st))]
        if isinstance(tgt, ast.Subscript):
            arr = tgt.value.id if isinstance(tgt.value, ast.Name) else None
            if arr not in self.lane_arrays and not (_names(tgt.slice) & self.lane_index):
                raise NotMapped(f"a store to {ast.unparse(tgt)}, an array no lane owns")
        mapped = self.to_lanes.visit(copy.deepcopy(st))
        return self._copies(mapped, guard)

    def _copies(self, st, guard):
        out = []
        for lane in range(self.lanes):
            c = _PerLane(lane, self.lane_var, self.lane_index, self.dependent).visit(
                copy.deepcopy(st))
            if guard:
                c = _guarded(c, ast.Name(id=f"{guard}__L{lane}", ctx=ast.Load()))
            out.append(c)
        return out


def _guarded(st, g):
    """``st`` done only where guard ``g`` holds: a store to an array as a select (``a[i] = v
    if g else a[i]``, the same value written back where it does not hold: branch-free, so the
    lanes' copies vectorise), anything else under ``if g``."""
    tgt = st.target if isinstance(st, ast.AugAssign) else (
        st.targets[0] if isinstance(st, ast.Assign) else None)
    if not isinstance(tgt, ast.Subscript):
        return ast.If(test=g, body=[st], orelse=[])
    old = copy.deepcopy(tgt)
    old.ctx = ast.Load()
    value = st.value if isinstance(st, ast.Assign) else ast.BinOp(
        left=copy.deepcopy(old), op=st.op, right=st.value)
    return ast.Assign(targets=[tgt], value=ast.IfExp(test=g, body=value, orelse=old))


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
    tf = _Innermost(lanes, lane_arrays, lane_scalars, lane_index, to_lanes, lane_var)
    try:
        tf.find_dependent(stmts)
        return tf.block(stmts, None)
    except NotMapped as exc:
        raise NotMapped(f"{owner}: {exc} (lanes innermost)") from None
