"""Controller room (RAPID language): the check at load time, with the controller's kind of messages — what is
wrong, where, and the fix.

It finds: undeclared names; unknown data types, instructions and functions (with the closest known name);
wrong argument names, counts and types; an optional argument written ``\\Name=value`` (``:=`` missing); a
CONST, a predefined constant or a FOR variable assigned; a FUNC used as a procedure and a PROC as a function;
RETURN with or without a value in the wrong kind of routine; RETRY/TRYNEXT outside an ERROR handler; GOTO to
a missing label; names declared twice.
"""

from __future__ import annotations

import re

from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import BUILTINS, match_args, predefined_data, routine_sig
from controller.rapid.lang.options import BY_ROUTINE, BY_TYPE, missing
from controller.rapid.lang.parser import Diagnostic, closest
from controller.rapid.lang.walk import calls_in, children, refs_in

_PREDEF = None


def _predef():
    global _PREDEF
    if _PREDEF is None:
        _PREDEF = {k: V.canonical(t) for k, (t, _) in predefined_data().items()}
    return _PREDEF


class _Scope:
    def __init__(self, check, module, routine):
        self.check, self.module, self.routine = check, module, routine
        self.names: dict[str, tuple[str, str, str]] = {}  # key -> (type, storage, spelling)
        self.loops: list[str] = []
        self.in_handler = False

    def lookup(self, name: str):
        k = name.lower()
        if k in self.loops:
            return ("num", "loop", name)
        if k in self.names:
            return self.names[k]
        if k in self.check.globals:
            return self.check.globals[k]
        if k in _predef():
            return (_predef()[k], "const", name)
        return None

    def visible(self) -> list[str]:
        return list(self.names) + list(self.check.globals) + self.loops


class Checker:
    def __init__(self, program, extra: dict | None = None, signals_known: bool = False, options=None):
        self.program = program
        #: the installed options (`controller.rapid.lang.options.installed`), None: every option the twin has
        self.options = options
        self._option_noted: set = set()
        #: whether the task's signals are known (a system's EIO.cfg, `twin rapid check --eio FILE`): a name given
        #: where a signal is expected and not configured is then an error; without them (a module checked alone)
        #: it is taken as a signal of that kind, with one warning, in every use alike
        self.signals_known = signals_known
        self.diags: list[Diagnostic] = []
        self.records = dict(V.RECORDS)
        # the system's names (I/O signals, and what other tasks share): key -> (type, storage, spelling)
        self.globals: dict[str, tuple[str, str, str]] = dict(extra or {})
        self.routines: dict[str, ast.Routine] = {}
        self.warnings: list[Diagnostic] = []

    def error(self, module, node, message: str) -> None:
        self.diags.append(Diagnostic(module.source or module.name, node.line, node.col, message))

    def unresolved(self, module, node, what: str, err: str, near: str) -> None:
        """A call of a routine no module of the task declares: the task links, and the call raises ``err`` when it
        runs [assumed: the kernel manual has ERR_REFUNKPRC "at linking time or at run time", and
        abb_motion_program_exec calls its optional EGM module's routines so]. A name close to one of RAPID's own
        routines is a typo, an error (see the callers)."""
        self.warnings.append(Diagnostic(module.source or module.name, node.line, node.col,
                                        f"warning: no {what} {node.name!r} in the task (unresolved reference: the "
                                        f"call raises {err} when it runs){near}"))

    # ------------------------------------------------------------------ types
    def known_type(self, t: str) -> bool:
        return V.known_type(t, self.records) or t.lower() == "anytype"

    def type_error(self, module, node, t: str) -> None:
        names = list(V.ATOMIC) + list(self.records) + list(V.OBJECT_TYPES) + list(V.ALIASES)
        self.error(module, node, f"unknown data type {t!r}{closest(t, names)}")

    # ------------------------------------------------------------------ the program
    def run(self) -> list[Diagnostic]:
        for m in self.program.modules:
            for rec in m.records:
                self.records[rec.name.lower()] = [(n.lower(), t.lower()) for t, n in rec.fields]
        for m in self.program.modules:
            for name, base in m.aliases:
                if not self.known_type(base):
                    self.error(m, m, f"ALIAS {base} {name}: {base} is not a data type")
        # LOCAL data and routines are visible in their module only, and there hide a global of the same name
        # [doc: the kernel manual's scope rules]: two globals of one name are an error, as two names of one module
        local_data: dict[int, dict] = {}
        local_routines: dict[int, dict] = {}
        for m in self.program.modules:
            own_data, own_routines = local_data.setdefault(id(m), {}), local_routines.setdefault(id(m), {})
            mine = set()  # the module's own names, global and local
            for d in m.data:
                if d.key in mine or (not d.local and d.key in self.globals and self.globals[d.key][1] != "signal"):
                    self.error(m, d, f"{d.name} is declared twice in the {'module' if d.key in mine else 'task'}: "
                               "rename one (or make one LOCAL to its module)")
                if not self.known_type(d.type):
                    self.type_error(m, d, d.type)
                self.option(m, d, d.type, BY_TYPE)
                mine.add(d.key)
                (own_data if d.local else self.globals)[d.key] = (V.canonical(d.type), d.storage, d.name)
            for r in m.routines:
                if r.key in mine or (not r.local and r.key in self.routines):
                    self.error(m, r, f"the routine {r.name} is declared twice in the "
                               f"{'module' if r.key in mine else 'task'}: rename one (or make one LOCAL to its module)")
                mine.add(r.key)
                (own_routines if r.local else self.routines)[r.key] = r
        task_data, task_routines = self.globals, self.routines
        if not self.signals_known:
            self._assume_signals(local_data)
        for m in self.program.modules:
            # the names a module sees: the task's, its own LOCAL ones over them
            self.globals = {**task_data, **local_data[id(m)]} if local_data[id(m)] else task_data
            self.routines = {**task_routines, **local_routines[id(m)]} if local_routines[id(m)] else task_routines
            scope = _Scope(self, m, None)
            for d in m.data:
                self._size(m, d)
                if d.init is not None:
                    self.expr(d.init, scope)
            for r in m.routines:
                self.routine(m, r)
        self.globals, self.routines = task_data, task_routines
        return self.diags

    def _assume_signals(self, local_data: dict) -> None:
        """A module checked without its EIO.cfg: every name given to a signal parameter (SetDO's Signal,
        TestDI's, WaitDI's...) that nothing declares is taken as a signal of that parameter's kind for the whole
        task — in expressions too — with one warning naming it [assumed: what a module's own controller has
        in its EIO.cfg]."""
        declared = {k for table in local_data.values() for k in table} | set(self.globals) | set(_predef())
        for m in self.program.modules:
            for r in m.routines:
                own = {p.key for p in r.params} | {d.key for d in r.decls}
                for call, args in calls_in(r):
                    sig = BUILTINS.get(call.key)
                    if sig is None or call.key in self.routines:
                        continue
                    pairs, _ = match_args(sig, args)
                    for p, a in pairs:
                        want = V.canonical(p.type)
                        unit = p.type.lower() == "mecunit"
                        if (want not in V.SIGNAL_TYPES and not unit) or not isinstance(a.expr, ast.Ref) \
                                or a.expr.selectors:
                            continue
                        k = a.expr.key
                        if k in declared or k in own:
                            continue
                        declared.add(k)
                        if unit:  # a mechanical unit of the module's own MOC.cfg (STN1, a positioner...)
                            self.globals[k] = (want, "const", a.expr.name)
                            self._assumed(m, a, f"{a.expr.name} is not a mechanical unit of the twin (ROB_1): taken "
                                          "as one of the module's MOC.cfg (it is not declared when the module runs)")
                            continue
                        self.globals[k] = (want, "signal", a.expr.name)
                        self._assumed(m, a, f"{a.expr.name} is not in EIO.cfg: taken as a {want} (its instructions raise "
                                      "ERR_SIG_NAME when they run without it; --eio FILE checks against a configuration)")
                # a name no one declares, read in an expression, that is written as signals are named (di1, DO_16,
                # aiLevel, goCode: di/do/ai/ao/gi/go, then a digit, "_" or a capital) is taken as that signal
                for ref in refs_in(r):
                    k = ref.key
                    if ref.selectors or k in declared or k in own:
                        continue
                    kind = _signal_by_name(ref.name)
                    if kind is None:
                        continue
                    declared.add(k)
                    self.globals[k] = (kind, "signal", ref.name)
                    self._assumed(m, ref, f"{ref.name} is not in EIO.cfg: taken as a {kind} by its name (--eio FILE "
                                  "checks against a configuration)")

    def _assumed(self, m, node, text: str) -> None:
        self.warnings.append(Diagnostic(m.source or m.name, node.line, node.col, "warning: " + text))

    def _size(self, m, d) -> None:
        """An array whose sizes are numbers and that holds more than the task's data budget: a load error here,
        before anything is built (sizes given by expressions are checked when declared, `Task._declare`)."""
        if d.dims and all(isinstance(e, ast.Num) for e in d.dims):
            n = V.elements(e.value for e in d.dims)
            if n > V.DATA_BUDGET_ELEMENTS:
                self.error(m, d, f"{d.name} has {n} elements; a task's data holds at most {V.DATA_BUDGET_ELEMENTS} "
                           "(TWIN_RAPID_DATA_ELEMENTS sets the budget)")

    def routine(self, m, r: ast.Routine) -> None:
        s = _Scope(self, m, r)
        for p in r.params:
            if not self.known_type(p.type):
                self.type_error(m, p, p.type)
            self.option(m, p, p.type, BY_TYPE)
            s.names[p.key] = (V.canonical(p.type), "param-" + p.access, p.name)
        for d in r.decls:
            if d.key in s.names:
                self.error(m, d, f"{d.name} is declared twice in {r.name}: rename one")
            if not self.known_type(d.type):
                self.type_error(m, d, d.type)
            self.option(m, d, d.type, BY_TYPE)
            self._size(m, d)
            if d.init is not None:
                self.expr(d.init, s)
            s.names[d.key] = (V.canonical(d.type), d.storage, d.name)
        labels = set()
        self._labels(r.body, labels)
        s.labels = labels
        self.block(r.body, s)
        if r.error is not None:
            s.in_handler = True
            self._labels(r.error, labels)
            self.block(r.error, s)
            s.in_handler = False
        for extra in (r.backward, r.undo):
            if extra:
                self.block(extra, s)

    def _labels(self, stmts, out: set) -> None:
        for st in stmts:
            if isinstance(st, ast.Label):
                out.add(st.name.lower())
            for sub in children(st):
                self._labels(sub, out)

    # ------------------------------------------------------------------ statements
    def block(self, stmts, s: _Scope) -> None:
        for st in stmts:
            self.stmt(st, s)

    def stmt(self, st, s: _Scope) -> None:
        m = s.module
        if isinstance(st, ast.Assign):
            info = s.lookup(st.target.name)
            if info is None:
                self.undeclared(st.target, s)
            else:
                t, storage, spelling = info
                if storage == "const":
                    self.error(m, st.target, f"{spelling} is a constant (CONST): it cannot be assigned; declare it "
                               "VAR or PERS to change it")
                elif storage == "loop":
                    self.error(m, st.target, f"{spelling} is the FOR loop's variable: it cannot be assigned in the loop")
                target_t = self.ref_type(st.target, s, report=False)
                vt = self.expr(st.expr, s)
                if target_t and vt and not _compatible(target_t, vt):
                    self.error(m, st, f"{spelling} is a {target_t}; the value assigned is a {vt}")
            for sel in st.target.selectors:
                if isinstance(sel, ast.Index):
                    for e in sel.exprs:
                        self.expr(e, s)
        elif isinstance(st, ast.ProcCall):
            self.proc_call(st, s)
        elif isinstance(st, ast.If):
            for cond, body in st.branches:
                self.cond(cond, s, "IF")
                self.block(body, s)
            if st.orelse is not None:
                self.block(st.orelse, s)
        elif isinstance(st, ast.While):
            self.cond(st.cond, s, "WHILE")
            self.block(st.body, s)
        elif isinstance(st, ast.For):
            for e in (st.start, st.stop, st.step):
                if e is not None:
                    t = self.expr(e, s)
                    if t and t not in ("num", "dnum"):
                        self.error(m, e, f"FOR's limits and STEP are num; this is a {t}")
            s.loops.append(st.var.lower())
            self.block(st.body, s)
            s.loops.pop()
        elif isinstance(st, ast.Test):
            self.expr(st.expr, s)
            for vals, body in st.cases:
                for v in vals:
                    self.expr(v, s)
                self.block(body, s)
            if st.default is not None:
                self.block(st.default, s)
        elif isinstance(st, ast.Return):
            r = s.routine
            if r is not None and r.kind == "func" and st.expr is None and not s.in_handler:
                self.error(m, st, f"FUNC {r.name} must RETURN a {r.rtype} value")
            if r is not None and r.kind != "func" and st.expr is not None:
                self.error(m, st, f"{r.kind.upper()} {r.name} returns no value: write RETURN; alone")
            if st.expr is not None:
                t = self.expr(st.expr, s)
                if r is not None and r.kind == "func" and t and not _compatible(V.canonical(r.rtype), t):
                    self.error(m, st, f"FUNC {r.name} returns a {r.rtype}; this value is a {t}")
        elif isinstance(st, ast.Raise):
            if st.expr is not None:
                self.expr(st.expr, s)
        elif isinstance(st, (ast.Retry, ast.TryNext)):
            if not s.in_handler:
                self.error(m, st, f"{type(st).__name__.upper()} is allowed only in an ERROR handler")
        elif isinstance(st, ast.Goto):
            if st.label.lower() not in getattr(s, "labels", set()):
                self.error(m, st, f"GOTO {st.label}: no label {st.label}: in this routine")
        elif isinstance(st, ast.Connect):
            info = s.lookup(st.target.name)
            if info is None:
                self.undeclared(st.target, s)
            elif info[0] != "intnum" and V.canonical(info[0]) != "num":
                self.error(m, st.target, f"CONNECT needs an intnum variable; {info[2]} is a {info[0]}")
            elif info[1] not in ("var", "param-var", "param-inout") and not info[1].startswith("task"):
                self.error(m, st.target, f"CONNECT {info[2]}: an interrupt number is a VAR (ERR_CNTNOTVAR); "
                           f"{info[2]} is a {info[1].upper()}")
            r = self.routines.get(st.trap.lower())
            if r is None or r.kind != "trap":
                traps = [x.name for x in self.routines.values() if x.kind == "trap"]
                what = "no routine" if r is None else f"a {r.kind.upper()}, not a TRAP"
                self.error(m, st, f"CONNECT ... WITH {st.trap}: {what}{closest(st.trap, traps)}")

    def cond(self, e, s, what: str) -> None:
        t = self.expr(e, s)
        if t and t != "bool":
            self.error(s.module, e, f"{what} needs a bool condition; this is a {t}")

    def undeclared(self, ref, s: _Scope) -> None:
        self.error(s.module, ref, f"{ref.name!r} is not declared: declare it (VAR <type> {ref.name};) or use a declared "
                   f"name{closest(ref.name, s.visible() + list(_predef()))}")

    def proc_call(self, st: ast.ProcCall, s: _Scope) -> None:
        m = s.module
        k = st.key
        if st.late is not None:  # %"name"%: the procedure is found when the call runs
            t = self.expr(st.late, s)
            if t and t != "string":
                self.error(m, st, f"a late-bound call %...% names its procedure with a string; this is a {t}")
            for a in st.args:
                if a.expr is not None:
                    self.expr(a.expr, s)
            return
        r = self.routines.get(k)
        if r is not None:
            if r.kind != "proc":
                self.error(m, st, f"{r.name} is a {r.kind.upper()}: call it in an expression "
                           f"(x := {r.name}(...);), not as an instruction")
            self.args_user(r, st.args, s, st)
            return
        sig = BUILTINS.get(k)
        if sig is None:
            if s.lookup(st.name) is not None:
                self.error(m, st, f"{st.name} is data, not an instruction; to assign it write {st.name} := ...;")
            else:
                names = [b.name for b in BUILTINS.values() if b.kind == "proc"]
                near = closest(st.name, names)
                if near:  # a misspelt instruction of RAPID's
                    self.error(m, st, f"unknown instruction {st.name!r}{near}")
                else:
                    self.unresolved(m, st, "procedure", "ERR_REFUNKPRC",
                                    closest(st.name, [x.name for x in self.routines.values()]))
            for a in st.args:
                if a.expr is not None:
                    self.expr(a.expr, s)
            return
        if sig.kind != "proc":
            self.error(m, st, f"{sig.name} is a function: use its value (x := {sig.name}(...);), not as an instruction")
        self.args_builtin(sig, st.args, s, st)

    def option(self, m, node, name: str, table: dict) -> None:
        """A data type or routine of an option that is not installed: one load error per module and option,
        naming both."""
        opt = table.get(name.lower())
        if opt is None or not missing(opt, self.options) or (id(m), opt.code) in self._option_noted:
            return
        self._option_noted.add((id(m), opt.code))
        self.error(m, node, f"option {opt.title} is not installed: {name} needs it (the system's options: "
                   f"{', '.join(sorted(self.options)) or 'none'})")

    def args_builtin(self, sig, args, s: _Scope, node) -> None:
        """Arguments against a signature (a predefined routine's, or a user routine's through `routine_sig`)."""
        self.option(s.module, node, sig.name, BY_ROUTINE)
        m = s.module
        if sig.recognised_only:  # the manuals' routine the twin does not emulate: its arguments' names still read
            if (id(m), sig.name) not in self._option_noted:
                self._option_noted.add((id(m), sig.name))
                self._assumed(m, node, f"{sig.name} is RAPID's and not emulated by the twin: the module loads, and "
                              "the instruction raises ERR_NOT_EMULATED when it runs")
            for a in args:
                if a.expr is not None and not (isinstance(a.expr, ast.Ref) and s.lookup(a.expr.name) is None
                                               and _signal_by_name(a.expr.name)):
                    self.expr(a.expr, s)
            return
        pairs, problems = match_args(sig, args)
        for a, message in problems:
            if a is not None and a.kind != "req" and sig.optional:
                message += closest(a.name, [x.name for x in sig.optional.values()])
            self.error(m, a if a is not None else node, message)
            if a is not None and a.expr is not None:
                self.expr(a.expr, s)
        for p, a in pairs:
            if a.kind == "opt_eq":
                self.error(m, a, f"missing ':=' in the optional argument \\{a.name}: write \\{p.name}:={_text(a.expr)}")
            elif a.kind == "opt" and p.switch and a.expr is not None:
                self.error(m, a, f"\\{p.name} of {sig.name} is a switch: write \\{p.name} without a value")
            elif a.kind == "opt" and not p.switch and a.expr is None:
                self.error(m, a, f"\\{p.name} of {sig.name} needs a value: write \\{p.name}:=<{p.type}>")
            self.arg_value(sig.name, p, a, s)

    def args_user(self, r: ast.Routine, args, s: _Scope, node) -> None:
        self.args_builtin(routine_sig(r), args, s, node)

    def arg_value(self, routine: str, p, a, s: _Scope) -> None:
        if a.expr is None:
            return
        m = s.module
        if p.access in ("var", "inout", "pers") and not isinstance(a.expr, ast.Ref):
            self.error(m, a, f"{routine}: the argument {p.name} must be a variable (it is written)")
        if p.access in ("var", "inout") and isinstance(a.expr, ast.Ref):
            info = s.lookup(a.expr.name)
            if info is not None and info[1] == "const":
                self.error(m, a, f"{routine}: {a.expr.name} is a constant; the argument {p.name} is written: pass a VAR")
        want = V.canonical(p.type)
        if want in V.SIGNAL_TYPES:
            named = isinstance(a.expr, ast.Ref) and not a.expr.selectors
            info = s.lookup(a.expr.name) if named else None
            if named and info is None:  # the configuration is known (`_assume_signals` otherwise): not in it
                self.error(m, a, f"{routine}: no signal {a.expr.name!r} in EIO.cfg: configure it (EIO_SIGNAL "
                           f"-Name \"{a.expr.name}\") or use a configured signal")
            elif info is None or info[0] not in V.SIGNAL_TYPES:
                self.error(m, a, f"{routine}: the argument {p.name} is a {want}: give the name of a configured "
                           "signal (EIO.cfg)")
            elif info[0] != want and not (want, info[0]) in V.SIGNAL_READS:
                self.error(m, a, f"{routine}: the argument {p.name} is a {want}; {info[2]} is a {info[0]}")
            return
        t = self.expr(a.expr, s)
        if t and want not in ("anytype", "switch") and not _compatible(want, t):
            self.error(m, a, f"{routine}: the argument {p.name} is a {want}; this is a {t}")

    # ------------------------------------------------------------------ expressions
    def ref_type(self, ref: ast.Ref, s: _Scope, report: bool = True) -> str | None:
        info = s.lookup(ref.name)
        if info is None:
            if report:
                self.undeclared(ref, s)
            return None
        return self.select(info[0], ref.selectors, s, ref)

    def select(self, t: str | None, selectors, s, node) -> str | None:
        for sel in selectors:
            if t is None:
                return None
            if isinstance(sel, ast.Field):
                fields = self.records.get(t)
                if fields is None:
                    self.error(s.module, sel, f"a {t} has no components (.{sel.name})")
                    return None
                ft = dict(fields).get(sel.name.lower())
                if ft is None:
                    self.error(s.module, sel, f"a {t} has no component {sel.name}: it has "
                               f"{', '.join(n for n, _ in fields)}{closest(sel.name, [n for n, _ in fields])}")
                    return None
                t = ft
            else:
                for e in sel.exprs:
                    it = self.expr(e, s)
                    if it and it != "num":
                        self.error(s.module, e, f"an index is a num; this is a {it}")
        return t

    def expr(self, e, s: _Scope) -> str | None:
        m = s.module
        if isinstance(e, ast.Num):
            return "num"
        if isinstance(e, ast.Str):
            if len(e.value) > V.STRING_MAX:
                self.error(m, e, f"a string holds at most {V.STRING_MAX} characters; this one has {len(e.value)}")
            return "string"
        if isinstance(e, ast.Ref):
            t = self.ref_type(e, s)
            return "num" if t in V.SIGNAL_TYPES else t
        if isinstance(e, ast.Aggregate):
            for x in e.items:
                self.expr(x, s)
            return None
        if isinstance(e, ast.UnOp):
            t = self.expr(e.operand, s)
            if e.op == "not":
                if t and t != "bool":
                    self.error(m, e, f"NOT needs a bool; this is a {t}")
                return "bool"
            if t and t not in ("num", "dnum", "pos"):
                self.error(m, e, f"unary {e.op} needs a num; this is a {t}")
            return t
        if isinstance(e, ast.BinOp):
            a, b = self.expr(e.left, s), self.expr(e.right, s)
            if e.op in ("and", "or", "xor"):
                for t, x in ((a, e.left), (b, e.right)):
                    if t and t != "bool":
                        self.error(m, x, f"{e.op.upper()} needs bools; this is a {t}")
                return "bool"
            if e.op in ("=", "<>"):
                if a and b and not _compatible(a, b):
                    self.error(m, e, f"comparing a {a} with a {b}")
                return "bool"
            if e.op in ("<", ">", "<=", ">="):
                for t, x in ((a, e.left), (b, e.right)):
                    if t and t not in ("num", "dnum"):
                        self.error(m, x, f"{e.op} compares numbers; this is a {t}")
                return "bool"
            if e.op == "+" and (a == "string" or b == "string"):
                if a and b and a != b:
                    self.error(m, e, f"+ joins two strings; this is a {a} and a {b}")
                return "string"
            if a == "pos" or b == "pos":
                return "pos"
            if e.op == "*" and (a == "orient" or b == "orient"):  # linking of rotations: orient * orient only
                for t, x in ((a, e.left), (b, e.right)):
                    if t and t != "orient":
                        self.error(m, x, f"* links two orients; this is a {t}")
                return "orient"
            for t, x in ((a, e.left), (b, e.right)):
                if t and t not in ("num", "dnum"):
                    self.error(m, x, f"{e.op.upper()} needs numbers; this is a {t}")
            return "num"
        if isinstance(e, ast.Call):
            return self.call(e, s)
        return None

    def call(self, e: ast.Call, s: _Scope) -> str | None:
        m = s.module
        k = e.key
        sig = BUILTINS.get(k)
        if sig is not None and sig.check is not None and k not in self.routines:
            problem = sig.check(s.routine, e.args)
            if problem:
                self.error(m, e, problem)
                return sig.returns
        r = self.routines.get(k)
        if r is not None:
            if r.kind != "func":
                self.error(m, e, f"{r.name} is a {r.kind.upper()}: call it as an instruction ({r.name} ...;), "
                           "not in an expression")
                return None
            self.args_user(r, e.args, s, e)
            return self.select(V.canonical(r.rtype), e.selectors, s, e)
        sig = BUILTINS.get(k)
        if sig is None:
            info = s.lookup(e.name)
            if info is not None:
                self.error(m, e, f"{e.name} is data, not a function")
            else:
                near = closest(e.name, [b.name for b in BUILTINS.values() if b.kind == "func"])
                if near:
                    self.error(m, e, f"unknown function {e.name!r}{near}")
                else:
                    self.unresolved(m, e, "function", "ERR_REFUNKFUN",
                                    closest(e.name, [x.name for x in self.routines.values() if x.kind == "func"]))
            for a in e.args:
                if a.expr is not None:
                    self.expr(a.expr, s)
            return None
        if sig.kind != "func":
            self.error(m, e, f"{sig.name} is an instruction: write it as a statement ({sig.name} ...;)")
            return None
        self.args_builtin(sig, e.args, s, e)
        return self.select(V.canonical(sig.returns), e.selectors, s, e) if sig.returns else None


_SIGNAL_NAME = re.compile(r"^(?P<kind>[dag][io])(?:[0-9_]|[A-Z])")


def _signal_by_name(name: str) -> str | None:
    """The signal type a name written as signals are named stands for (``di_1``/``DI_1``/``diStart`` a signaldi,
    ``DO_16`` a signaldo...), or None."""
    m = _SIGNAL_NAME.match(name[:2].lower() + name[2:])
    return f"signal{m.group('kind')}" if m else None


def _compatible(want: str, got: str) -> bool:
    nums = ("num", "dnum")
    return want == got or (want in nums and got in nums)


def _text(e) -> str:
    if isinstance(e, ast.Str):
        return '"' + e.value.replace('"', '""') + '"'
    if isinstance(e, ast.Num):
        return e.text
    if isinstance(e, ast.Ref):
        return e.name
    return "..."


def check_program(program, extra: dict | None = None, signals_known: bool = False, options=None) -> list[Diagnostic]:
    """The errors of the program; its warnings (unresolved references) go to ``program.warnings``."""
    ch = Checker(program, extra, signals_known, options)
    diags = ch.run()
    program.warnings = ch.warnings
    return diags
