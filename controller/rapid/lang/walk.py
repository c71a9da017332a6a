"""Controller room (RAPID language): walking the syntax tree — the blocks a statement holds, and every call of a
routine (its instructions and the functions in its expressions), for the load-time check."""

from __future__ import annotations

from controller.rapid.lang import ast
from controller.rapid.lang.builtins import BUILTINS


def children(st):
    if isinstance(st, ast.If):
        out = [b for _, b in st.branches]
        if st.orelse is not None:
            out.append(st.orelse)
        return out
    if isinstance(st, (ast.While, ast.For)):
        return [st.body]
    if isinstance(st, ast.Test):
        out = [b for _, b in st.cases]
        if st.default is not None:
            out.append(st.default)
        return out
    return []


def statements(r: ast.Routine):
    """Every statement of the routine, nested blocks and handlers included."""
    def block(stmts):
        for st in stmts or ():
            yield st
            for body in children(st):
                yield from block(body)

    for part in (r.body, r.error, r.backward, r.undo):
        yield from block(part)


def expressions(st):
    """The expressions a statement holds (its arguments, its condition or value, its FOR bounds, its cases)."""
    if isinstance(st, ast.ProcCall):
        yield from (a.expr for a in st.args if a.expr is not None)
        if st.late is not None:
            yield st.late
    for name in ("expr", "cond", "start", "stop", "step"):
        e = getattr(st, name, None)
        if e is not None and not isinstance(e, (str, list)):
            yield e
    if isinstance(st, ast.If):
        yield from (cond for cond, _ in st.branches)
    if isinstance(st, ast.Test):
        yield from (x for values, _ in st.cases for x in values)


def nodes(e):
    """``e`` and every expression inside it."""
    yield e
    if isinstance(e, ast.Call):
        for a in e.args:
            if a.expr is not None:
                yield from nodes(a.expr)
    elif isinstance(e, ast.BinOp):
        yield from nodes(e.left)
        yield from nodes(e.right)
    elif isinstance(e, ast.UnOp):
        yield from nodes(e.operand)
    elif isinstance(e, ast.Aggregate):
        for x in e.items:
            yield from nodes(x)
    elif isinstance(e, ast.Ref):
        for sel in e.selectors:
            for x in getattr(sel, "exprs", ()):
                yield from nodes(x)


def calls_in(r: ast.Routine):
    """``(call node, its arguments)`` of every instruction call and function call in the routine (its body and
    handlers, nested blocks and expressions)."""
    for st in statements(r):
        if isinstance(st, ast.ProcCall):
            yield st, st.args
        for e in expressions(st):
            for n in nodes(e):
                if isinstance(n, ast.Call):
                    yield n, n.args


def refs_in(r: ast.Routine):
    """Every name the routine's expressions read (`ast.Ref`)."""
    for st in statements(r):
        for e in expressions(st):
            for n in nodes(e):
                if isinstance(n, ast.Ref):
                    yield n


def has_ucall(e, routines) -> bool:
    """Whether an expression may call a user routine: a call of a name that is not a predefined function (the
    answer does not depend on a task's routines: a shared module's nodes serve every task). Nothing is stored on
    the nodes (an attribute added to some instances only would slow every attribute read of their class)."""
    if isinstance(e, ast.Call):
        v = e.key not in BUILTINS or any(a.expr is not None and has_ucall(a.expr, routines) for a in e.args)
    elif isinstance(e, ast.BinOp):
        v = has_ucall(e.left, routines) or has_ucall(e.right, routines)
    elif isinstance(e, ast.UnOp):
        v = has_ucall(e.operand, routines)
    elif isinstance(e, ast.Aggregate):
        v = any(has_ucall(x, routines) for x in e.items)
    else:
        v = False
    return v
