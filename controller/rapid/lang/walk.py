"""Controller room (RAPID language): walking the syntax tree — the blocks a statement holds, and every call of a
routine (its instructions and the functions in its expressions), for the load-time check."""

from __future__ import annotations

from controller.rapid.lang import ast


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


def calls_in(r: ast.Routine):
    """``(call node, its arguments)`` of every instruction call and function call in the routine (its body and
    handlers, nested blocks and expressions)."""
    def exprs(e):
        if isinstance(e, ast.Call):
            yield e, e.args
            for a in e.args:
                if a.expr is not None:
                    yield from exprs(a.expr)
        elif isinstance(e, ast.BinOp):
            yield from exprs(e.left)
            yield from exprs(e.right)
        elif isinstance(e, ast.UnOp):
            yield from exprs(e.operand)
        elif isinstance(e, ast.Aggregate):
            for x in e.items:
                yield from exprs(x)

    def block(stmts):
        for st in stmts or ():
            if isinstance(st, ast.ProcCall):
                yield st, st.args
                for a in st.args:
                    if a.expr is not None:
                        yield from exprs(a.expr)
            for name in ("expr", "cond"):
                if getattr(st, name, None) is not None:
                    yield from exprs(getattr(st, name))
            if isinstance(st, ast.If):
                for cond, _ in st.branches:
                    yield from exprs(cond)
            for body in children(st):
                yield from block(body)

    for part in (r.body, r.error, r.backward, r.undo):
        yield from block(part)
