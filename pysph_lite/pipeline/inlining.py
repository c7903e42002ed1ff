"""Pair functions written into the loop: unrolled for the dimension, with i-side sums in registers.

A term's ``pair(i, j, dx, r, W, F, P, prm, acc)`` is plain Python with small
loops over the axes (``for k in range(len(dx))``) and in-place sums into
arrays (``P.a[i, k] += ...``, ``acc[i, c] += ...``). Called as a function from
the pair loop, every such sum goes through memory at every pair: the compiler
cannot keep ``P.a[i, k]`` in a register, because it cannot prove that the
``P.a[j, k]`` written next to it is another element. :func:`specialise`
rewrites the function's body, at the source level, into straight-line code
for one dimension:

* ``len(dx)`` (and a name bound to it) is the dimension; loops over a
  constant range are unrolled, constant index arithmetic folded, and
  ``dx[k]`` becomes the loop's separation component ``d{k}``;
* the function's local names get a prefix of the term, so that several
  bodies share one loop;
* a sum into row ``i`` at a constant index, ``X[i, c] += e`` or
  ``X[i] -= e`` (``X`` a field ``P.name`` or the term's ``acc``), becomes a
  sum into a local variable, added to ``X[i, c]`` once after the particle's
  pairs -- provided no pair function of the loop reads ``X`` (which would
  then see a partial sum in another order);
* a sum into row ``j`` of such an ``X`` keeps its place in the order of the
  sums but is stored after the body's other statements, so that the stores
  do not stand between the pair's loads and arithmetic.

For a gather (a phase of mirrored terms, :func:`pysph_lite.pipeline.loops.sweep_source`)
every store into row ``j`` is left out instead: the loop visits each pair
from both ends.

Anything the rewrite does not understand (a ``return``, a nested function,
a global that is not a compiled function, a number or the ``math`` or
``numpy`` module) leaves the function as it was: it is called, as before.
The numbers are the same up to the order of the floating-point sums.
"""

from __future__ import annotations

import ast
import copy
import inspect
import math
import operator
import textwrap
import types
from collections.abc import Callable
from typing import Any

import attrs
import numpy as np

#: The pair function's arguments, in order, as the loop names them.
PAIR_ARGS = ("i", "j", "dx", "r", "W", "F", "P", "prm", "acc")
_BUILTINS = frozenset({"range", "len", "min", "max", "abs", "float", "int", "bool", "True",
                       "False", "None"})
_MAX_UNROLL = 27
#: Integer index arithmetic folded to constants.
_INT_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
            ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod}


@attrs.frozen
class Inlined:
    """A pair body as loop source.

    Attributes
    ----------
    lines:
        Statements, unindented, using the loop's names (``i``, ``j``, ``d0``.., ``r``,
        ``W``, ``F``, ``P``, ``prm{k}``, ``acc{k}``).
    registers:
        ``(local, target)``: the local to set to 0 before the particle's pairs and the
        element it is added to after them (e.g. ``("_r0_a_1", "P.a[i, 1]")``).
    globals:
        Names the body uses that the loop's module must define, with their objects.
    """

    lines: tuple[str, ...]
    registers: tuple[tuple[str, str], ...]
    globals: tuple[tuple[str, Any], ...]


def _function_def(fn: Callable[..., Any]) -> ast.FunctionDef | None:
    try:
        src = textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn)))
        tree = ast.parse(src)
    except (OSError, TypeError, SyntaxError, IndentationError):
        return None
    if len(tree.body) != 1 or not isinstance(tree.body[0], ast.FunctionDef):
        return None
    fdef = tree.body[0]
    a = fdef.args
    if (len(a.args) != len(PAIR_ARGS) or a.vararg or a.kwarg or a.kwonlyargs
            or a.posonlyargs or a.defaults):
        return None
    return fdef


def field_reads(fn: Callable[..., Any]) -> set[str] | None:
    """Fields ``P.name`` (and ``"acc"``) that pair function ``fn`` reads other than as the
    target of an in-place sum; None if its source cannot be read (then: any)."""
    fdef = _function_def(fn)
    if fdef is None:
        return None
    names = [arg.arg for arg in fdef.args.args]
    p_name, acc_name = names[6], names[8]
    targets: set[int] = set()
    for node in ast.walk(fdef):
        if isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Subscript):
            targets.add(id(node.target.value))
    reads: set[str] = set()
    for node in ast.walk(fdef):
        if id(node) in targets:
            continue
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id == p_name):
            reads.add(node.attr)
        elif isinstance(node, ast.Name) and node.id == acc_name and id(node) not in targets:
            reads.add("acc")
    return reads


class _Rewrite(ast.NodeTransformer):
    """Constant dimension, unrolling, folding, renaming (module docstring)."""

    def __init__(self, dim: int, k: int, args: dict[str, str], consts: dict[str, int],
                 local_names: set[str]):
        self.dim = dim
        self.k = k
        self.args = args
        self.consts = dict(consts)
        self.local_names = local_names
        self.failed = False

    # names -------------------------------------------------------------------------
    def visit_Name(self, node: ast.Name) -> ast.AST:
        if isinstance(node.ctx, ast.Load) and node.id in self.consts:
            return ast.copy_location(ast.Constant(self.consts[node.id]), node)
        if node.id in self.args:
            new = self.args[node.id]
        elif node.id in self.local_names:
            new = f"_t{self.k}_{node.id}"
        else:
            new = node.id
        return ast.copy_location(ast.Name(new, node.ctx), node)

    # len(dx), constant folding -------------------------------------------------------
    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        if (isinstance(node.func, ast.Name) and node.func.id == "len" and len(node.args) == 1
                and isinstance(node.args[0], ast.Name) and node.args[0].id == "dx"):
            return ast.copy_location(ast.Constant(self.dim), node)
        return node

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        op = _INT_OPS.get(type(node.op))
        if (op is not None and isinstance(node.left, ast.Constant)
                and isinstance(node.right, ast.Constant)
                and type(node.left.value) is int and type(node.right.value) is int):
            try:
                value = op(node.left.value, node.right.value)
            except ArithmeticError:  # leave what cannot be folded (e.g. a division by 0)
                return node
            return ast.copy_location(ast.Constant(value), node)
        return node

    def visit_Subscript(self, node: ast.Subscript) -> ast.AST:
        self.generic_visit(node)
        if (isinstance(node.value, ast.Name) and node.value.id == "dx"
                and isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, int)
                and 0 <= node.slice.value < self.dim and isinstance(node.ctx, ast.Load)):
            return ast.copy_location(ast.Name(f"d{node.slice.value}", ast.Load()), node)
        return node

    # unrolling -------------------------------------------------------------------------
    def visit_For(self, node: ast.For) -> Any:
        bounds = self._constant_range(node)
        if bounds is None or node.orelse or _has_jump(node.body) \
                or not isinstance(node.target, ast.Name) \
                or _assigns(node.body, node.target.id):
            return self.generic_visit(node)
        var = node.target.id
        out: list[ast.stmt] = []
        for value in range(*bounds):
            saved = self.consts.get(var)
            self.consts[var] = value
            for stmt in node.body:
                new = self.visit(_clone(stmt))
                out.extend(new if isinstance(new, list) else [new])
            if saved is None:
                self.consts.pop(var, None)
            else:
                self.consts[var] = saved
        return out or ast.Pass()

    def _constant_range(self, node: ast.For) -> tuple[int, ...] | None:
        it = node.iter
        if not (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                and it.func.id == "range" and not it.keywords and 1 <= len(it.args) <= 3):
            return None
        values = []
        for arg in it.args:
            folded = self.visit(_clone(arg))
            if not (isinstance(folded, ast.Constant) and isinstance(folded.value, int)):
                return None
            values.append(folded.value)
        if len(range(*values)) > _MAX_UNROLL:
            return None
        return tuple(values)

    def generic_visit(self, node: ast.AST) -> ast.AST:
        if isinstance(node, (ast.Return, ast.Yield, ast.YieldFrom, ast.Global, ast.Nonlocal,
                             ast.FunctionDef, ast.Lambda, ast.ClassDef, ast.AsyncFunctionDef,
                             ast.Try, ast.With)):
            self.failed = True
        return super().generic_visit(node)


def _clone(node: ast.AST) -> Any:
    return copy.deepcopy(node)


def _has_jump(body: list[ast.stmt]) -> bool:
    """A break or continue that belongs to this loop (not to a loop inside it)."""
    stack = list(body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Break, ast.Continue)):
            return True
        if isinstance(node, (ast.For, ast.While)):
            continue
        stack.extend(ast.iter_child_nodes(node))
    return False


def _assigns(body: list[ast.stmt], name: str) -> bool:
    for stmt in body:
        for node in ast.walk(stmt):
            if isinstance(node, ast.Name) and node.id == name and isinstance(node.ctx, ast.Store):
                return True
    return False


def _row_j_store(node: ast.AST) -> bool:
    """Whether ``node`` stores into row ``j`` of an array (``X[j, ...] = e``, ``... += e``)."""
    if isinstance(node, ast.AugAssign):
        targets = [node.target]
    elif isinstance(node, (ast.Assign, ast.AnnAssign)):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    else:
        return False
    for tgt in targets:
        if isinstance(tgt, ast.Subscript):
            idx = tgt.slice.elts if isinstance(tgt.slice, ast.Tuple) else [tgt.slice]
            if idx and isinstance(idx[0], ast.Name) and idx[0].id == "j":
                return True
    return False


class _DropRowJ(ast.NodeTransformer):
    """Leaves out every store into row ``j`` (a gather loop makes only row ``i``'s sums)."""

    def visit(self, node: ast.AST) -> Any:
        if _row_j_store(node):
            return None
        node = self.generic_visit(node)
        if isinstance(getattr(node, "body", None), list) and not node.body:
            node.body = [ast.Pass()]  # an `if` or loop whose body held only such stores
        return node


def _register_target(node: ast.AugAssign, p_name: str, acc_name: str, row: str = "i"
                     ) -> tuple[str, str] | None:
    """``(label, columns)`` if ``node`` is ``X[row, <int>...] (+|-)= e`` or ``X[row] ...``."""
    if not isinstance(node.op, (ast.Add, ast.Sub)) or not isinstance(node.target, ast.Subscript):
        return None
    tgt = node.target
    if isinstance(tgt.value, ast.Attribute) and isinstance(tgt.value.value, ast.Name) \
            and tgt.value.value.id == p_name:
        label = tgt.value.attr
    elif isinstance(tgt.value, ast.Name) and tgt.value.id == acc_name:
        label = "acc"
    else:
        return None
    idx = tgt.slice.elts if isinstance(tgt.slice, ast.Tuple) else [tgt.slice]
    if not (isinstance(idx[0], ast.Name) and idx[0].id == row):
        return None
    rest = []
    for e in idx[1:]:
        if not (isinstance(e, ast.Constant) and isinstance(e.value, int)):
            return None
        rest.append(e.value)
    return label, "_".join(str(c) for c in rest)


def specialise(fn: Callable[..., Any], k: int, dim: int, registers: set[str],
               gather: bool = False) -> Inlined | None:
    """The body of pair function ``fn`` of term ``k`` as loop source for ``dim`` (module
    docstring), with i-side sums into ``registers`` (field names, ``"acc"``) kept in
    locals; None if the body cannot be rewritten.

    With ``gather`` (a mirrored term, see :attr:`~pysph_lite.pipeline.terms.Term.mirrored`)
    every store into row ``j`` is left out: the loop visits each pair from both ends and
    each visit makes only particle ``i``'s sums.
    """
    fdef = _function_def(fn)
    if fdef is None:
        return None
    py = getattr(fn, "py_func", fn)
    g = getattr(py, "__globals__", {})
    given = [arg.arg for arg in fdef.args.args]
    args = dict(zip(given, PAIR_ARGS, strict=True))
    args[given[7]] = f"prm{k}"
    args[given[8]] = f"acc{k}"
    body = fdef.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]  # the docstring
    # Names bound to len(dx) at the top level, never rebound: the dimension.
    consts: dict[str, int] = {}
    stores: dict[str, int] = {}
    for node in ast.walk(ast.Module(body=body, type_ignores=[])):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            stores[node.id] = stores.get(node.id, 0) + 1
    kept = []
    for stmt in body:
        if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
                and isinstance(stmt.targets[0], ast.Name) and stores[stmt.targets[0].id] == 1
                and isinstance(stmt.value, ast.Call) and isinstance(stmt.value.func, ast.Name)
                and stmt.value.func.id == "len" and len(stmt.value.args) == 1
                and isinstance(stmt.value.args[0], ast.Name)
                and stmt.value.args[0].id == given[2]):
            consts[stmt.targets[0].id] = dim
            continue
        kept.append(stmt)
    local_names = {n for n in stores if n not in given and n not in consts}
    # Globals: compiled functions and numbers are handed to the loop's module; math and
    # numpy are there already.
    loaded = {node.id for stmt in kept for node in ast.walk(stmt)
              if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load)}
    rename: dict[str, str] = {}
    extra: list[tuple[str, Any]] = []
    for name in sorted(loaded - set(given) - local_names - set(consts) - _BUILTINS):
        if name not in g:
            return None
        obj = g[name]
        if obj is math:
            rename[name] = "math"
        elif obj is np:
            rename[name] = "np"
        elif (isinstance(obj, (int, float)) and not isinstance(obj, bool)) \
                or hasattr(obj, "py_func") or isinstance(obj, types.FunctionType):
            rename[name] = f"_g{k}_{name}"
            extra.append((rename[name], obj))
        else:
            return None
    args.update(rename)
    rw = _Rewrite(dim, k, args, consts, local_names)
    new_body: list[ast.stmt] = []
    for stmt in kept:
        out = rw.visit(stmt)
        new_body.extend(out if isinstance(out, list) else [out])
    if rw.failed:
        return None
    if gather:
        new_body = [stmt for stmt in (_DropRowJ().visit(s) for s in new_body)
                    if stmt is not None]
    # i-side sums into registers
    regs: dict[str, str] = {}
    p_name, acc_name = "P", f"acc{k}"

    class _Registers(ast.NodeTransformer):
        def visit_AugAssign(self, node: ast.AugAssign) -> ast.AST:
            found = _register_target(node, p_name, acc_name)
            if found is None or found[0] not in registers:
                return self.generic_visit(node)
            label, cols = found
            name = f"_r{k}_{label}" + (f"_{cols}" if cols else "")
            regs[name] = ast.unparse(node.target)
            return ast.copy_location(
                ast.AugAssign(ast.Name(name, ast.Store()), node.op, node.value), node)

    # j-side sums of the body's top level: the value is computed in place, the store is made
    # after the body's last statement. The pair's stores into row j then no longer sit
    # between its loads and i-side sums, and the compiler can schedule them freely (no pair
    # function reads X, so no statement in between sees the difference).
    deferred: list[ast.stmt] = []
    kept_body: list[ast.stmt] = []
    for stmt in new_body:
        found = (_register_target(stmt, p_name, acc_name, row="j")
                 if isinstance(stmt, ast.AugAssign) else None)
        if found is None or found[0] not in registers:
            kept_body.append(_Registers().visit(stmt))
            continue
        assert isinstance(stmt, ast.AugAssign)
        name = f"_j{k}_{len(deferred)}"
        kept_body.append(ast.copy_location(
            ast.Assign([ast.Name(name, ast.Store())], stmt.value), stmt))
        deferred.append(ast.AugAssign(stmt.target, stmt.op, ast.Name(name, ast.Load())))
    lines: list[str] = []
    for stmt in kept_body + deferred:
        lines.extend(ast.unparse(ast.fix_missing_locations(stmt)).split("\n"))
    return Inlined(lines=tuple(lines), registers=tuple(regs.items()), globals=tuple(extra))


__all__ = ["PAIR_ARGS", "Inlined", "field_reads", "specialise"]
