"""Controller room (RAPID language, interpreter): loading — modules parsed and checked into a `Program`, with
what the interpreter needs to know of the tree computed once (aliases resolved, which statements may call a
user FUNC)."""

from __future__ import annotations

from dataclasses import dataclass

from controller.rapid.lang import ast
from controller.rapid.lang.check import check_program
from controller.rapid.lang.parser import LoadError, parse_text, read_module_file
from controller.rapid.lang.walk import has_ucall


@dataclass
class Program:
    modules: list
    sources: dict = None  # file name -> its lines (for the program pointer)
    warnings: list = None  # the check's warnings (unresolved references)

    @property
    def name(self) -> str:
        return self.modules[0].name if self.modules else "?"

    def routine(self, name: str) -> ast.Routine | None:
        for m in self.modules:
            for r in m.routines:
                if r.key == name.lower():
                    return r
        return None


def load(sources, check: bool = True, extra: dict | None = None, parsed: dict | None = None,
         signals_known: bool = False, options=None) -> Program:
    """Modules from ``sources`` (paths, or ``(text, name)`` pairs), parsed and checked: a `Program`, or a
    `LoadError` with every diagnostic of every module. ``extra`` (name -> (type, storage, spelling)) is what
    the system adds to the task's names (its I/O signals); ``parsed`` (name -> modules) reuses modules already
    parsed (a shared module, parsed once for all tasks); ``signals_known``: the task's signals are all in ``extra``
    (an EIO.cfg), else a name given to a signal parameter is taken as a signal; ``options``: the installed
    RobotWare options (`controller.rapid.lang.options.installed`), None for every option the twin has."""
    modules, diags, texts = [], [], {}
    for src in sources:
        try:
            text, name = (src if isinstance(src, tuple) else read_module_file(src))
            texts[name] = text.splitlines()
            if parsed is not None and name in parsed:
                modules.extend(parsed[name])
            else:
                mods = parse_text(text, name)
                modules.extend(mods)
                if parsed is not None:
                    parsed[name] = mods
        except LoadError as exc:
            diags.extend(exc.diagnostics)
    if diags:
        raise LoadError(diags)
    resolve_aliases(modules)
    mark_calls(modules)
    prog = Program(modules, texts)
    if check:
        problems = check_program(prog, extra, signals_known, options)
        if problems:
            raise LoadError(problems)
    return prog


def mark_calls(modules) -> None:
    """``st.uc`` on every statement: whether its expressions may call a user FUNC (which then runs as the
    statement's steps, `Task._prefetch`); set once at load, so a statement pays one attribute read for it."""
    def walk(stmts):
        for st in stmts or ():
            if isinstance(st, ast.Assign):
                st.uc = has_ucall(st.expr, None)
            elif isinstance(st, ast.ProcCall):
                st.uc = any(a.expr is not None and has_ucall(a.expr, None) for a in st.args)
            elif isinstance(st, ast.If):
                st.uc = any(has_ucall(cond, None) for cond, _ in st.branches)
                for _, body in st.branches:
                    walk(body)
                walk(st.orelse)
            elif isinstance(st, ast.While):
                st.uc = has_ucall(st.cond, None)
                walk(st.body)
            elif isinstance(st, ast.For):
                walk(st.body)
            elif isinstance(st, ast.Test):
                st.uc = has_ucall(st.expr, None)
                for _, body in st.cases:
                    walk(body)
                walk(st.default)
            elif isinstance(st, ast.Return):
                st.uc = st.expr is not None and has_ucall(st.expr, None)
    for m in modules:
        for r in m.routines:
            for part in (r.body, r.error, r.backward, r.undo):
                walk(part)


def resolve_aliases(modules) -> None:
    """``ALIAS num level;``: every use of the alias's name as a type becomes its base type."""
    aliases = {name.lower(): base for m in modules for name, base in m.aliases}
    if not aliases:
        return
    for m in modules:
        for d in m.data:
            d.type = aliases.get(d.type.lower(), d.type)
        for r in m.routines:
            if r.rtype:
                r.rtype = aliases.get(r.rtype.lower(), r.rtype)
            for p in r.params:
                p.type = aliases.get(p.type.lower(), p.type)
            for d in r.decls:
                d.type = aliases.get(d.type.lower(), d.type)
