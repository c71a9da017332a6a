"""Controller room (RAPID language, interpreter): calls — arguments matched to parameters (optional ones,
conditional ``\\A?B``, switches, references, lazy ones), user routines run in their frames, built-ins called
through the registry, user FUNCs in an expression run as the statement's steps (`Calls._prefetch`)."""

from __future__ import annotations

from controller.errors import RapidDataError
from controller.irc5.controller import NUM_MAX, RapidError, Wait
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import BUILTINS, match_args, routine_sig
from controller.rapid.lang.evaluate import type_of
from controller.rapid.lang.flow import (
    FUNC_STATEMENT_LIMIT,
    MAX_CALL_DEPTH,
    STACK_CHECK_DEPTH,
    TICK_STATEMENTS,
    Frame,
    Goto,
    Propagate,
    Return,
    Slice,
    Tick,
    host_stack_deep,
)
from controller.rapid.lang.walk import has_ucall
from controller.rapid.lang.storage import Cell


class Calls:
    """The task's calls of routines (a part of `controller.rapid.lang.interp.Task`)."""

    # ------------------------------------------------------------------ calls
    @staticmethod
    def _match(sig, args):
        """`match_args`, with the first problem raised as the controller's ERR_ARGNAME."""
        pairs, problems = match_args(sig, args)
        if problems:
            raise RapidError("ERR_ARGNAME", problems[0][1])
        return pairs

    @staticmethod
    def _conditional(args, frame):
        """A call's arguments with each ``\\A?B`` resolved: ``\\A:=B`` when the calling routine's optional
        parameter B is present, nothing when it is absent."""
        present = frame.args_present if frame is not None else ()
        return [ast.Arg(a.line, a.col, "opt", a.name, a.expr) if a.kind == "opt_cond" else a
                for a in args if a.kind != "opt_cond" or a.expr.key in present]

    def _bind_builtin(self, sig, args, frame, node):
        out = {}
        if args.__class__ is ast.CondArgs:
            args = self._conditional(args, frame)
        for p, a in self._match(sig, args):
            key = p.name.lower()
            if p.switch:
                out[key] = True
            elif p.type in V.SIGNAL_TYPES:
                out[key] = self.signal(a.expr, p.type)
            elif p.lazy:
                out[key] = (a.expr, frame)
            elif p.access in ("var", "inout"):
                if not isinstance(a.expr, ast.Ref):
                    raise RapidError("ERR_ARGNOTVAR", f"{sig.name}: the argument {p.name} must be a variable")
                out[key] = self._place(a.expr, frame)
            else:
                v = self.eval(a.expr, frame) if a.expr is not None else None
                out[key] = self._coerce(v, p.type) if p.type != "anytype" else v
        return out

    def _prefetch(self, e, fr: Frame):
        """Run the user FUNCs an expression calls, children first and left to right, as the statement's steps
        (generators: such a FUNC may move the robot or wait, as abb_motion_program_exec's do [code]); `eval` then
        takes their values from ``fr.fetched``. Both operands of AND and OR are evaluated, as `_binop` does."""
        if isinstance(e, ast.Call):
            for a in e.args:
                if a.expr is not None and has_ucall(a.expr, None):
                    yield from self._prefetch(a.expr, fr)
            if e.key in fr.routines:
                r, m = fr.routines[e.key]
                if r.kind != "func":
                    raise RapidError("ERR_CALLPROC", f"{r.name} is a {r.kind.upper()}, not a FUNC")
                gen = self._call(r, m, e.args, fr, e)
                ticks = 0  # statements without a wait, in thousands: an endless loop is stopped as in eval
                try:
                    w = next(gen)
                    while True:
                        if isinstance(w, Slice):
                            yield w
                        elif isinstance(w, Tick):  # statements without a wait run at once, as in an expression
                            ticks += 1
                            if ticks * TICK_STATEMENTS >= FUNC_STATEMENT_LIMIT:
                                raise RapidError("ERR_EXECPHR", f"FUNC {r.name} ran {FUNC_STATEMENT_LIMIT} statements "
                                                 "without returning or waiting (an endless loop?) [assumed limit]")
                        else:
                            ticks = 0
                            yield w
                        w = next(gen)
                except StopIteration as stop:
                    v = stop.value
                except Propagate as p:
                    raise p.err from None
                if fr.fetched is None:
                    fr.fetched = {}
                fr.fetched[id(e)] = v
        elif isinstance(e, ast.BinOp):
            for x in (e.left, e.right):
                if has_ucall(x, None):
                    yield from self._prefetch(x, fr)
        elif isinstance(e, ast.UnOp):
            yield from self._prefetch(e.operand, fr)
        elif isinstance(e, ast.Aggregate):
            for x in e.items:
                if has_ucall(x, None):
                    yield from self._prefetch(x, fr)

    def _call_function(self, e: ast.Call, frame):
        k = e.key
        if frame.fetched and id(e) in frame.fetched:
            return frame.fetched.pop(id(e))
        if k in frame.routines:
            r, m = frame.routines[k]
            if r.kind != "func":
                raise RapidError("ERR_CALLPROC", f"{r.name} is a PROC, not a FUNC")
            gen = self._call(r, m, e.args, frame, e)
            ticks = 0
            self.in_expr += 1
            try:
                while True:
                    w = next(gen)
                    if isinstance(w, Slice):
                        continue
                    if isinstance(w, Tick):
                        ticks += 1
                        if ticks * TICK_STATEMENTS >= FUNC_STATEMENT_LIMIT:
                            raise RapidError("ERR_EXECPHR", f"FUNC {r.name} ran {FUNC_STATEMENT_LIMIT} statements "
                                             "without returning (an endless loop?) [assumed limit]")
                        continue
                    if isinstance(w, Wait):
                        raise RapidError("ERR_CALLPROC", f"FUNC {r.name} waits; a function called in an "
                                         "expression cannot wait [assumed]")
            except StopIteration as stop:
                return stop.value
            except Propagate as p:
                raise p.err from None
            finally:
                self.in_expr -= 1
        sig = BUILTINS.get(k)
        if sig is None or sig.kind != "func":
            raise RapidError("ERR_REFUNKFUN", f"{e.name} is not a function")
        try:
            v = sig.impl(self, self._bind_builtin(sig, e.args, frame, e))
        except RapidDataError as exc:
            raise data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:  # Python's arithmetic: the program's error
            raise value_error(sig.name, exc) from None
        if v.__class__ is float and not -NUM_MAX <= v <= NUM_MAX:  # `in_num_range`, inline on the call's path
            raise RapidError("ERR_OVERFLOW", f"{sig.name}: the result is beyond RAPID's num range")
        return v

    def _call(self, r: ast.Routine, m: ast.Module, args, caller: Frame | None, node):
        """Run a user routine; returns its value (FUNC). Errors leave it as `Propagate`."""
        if self.depth >= MAX_CALL_DEPTH:
            raise RapidError("ERR_STACKOVERFLOW", f"{r.name}: more than {MAX_CALL_DEPTH} routine calls deep "
                             "(recursion without end?)")
        if self.depth >= STACK_CHECK_DEPTH and host_stack_deep():
            raise RapidError("ERR_STACKOVERFLOW", f"{r.name}: {self.depth} routine calls deep, their expressions "
                             "nested so deeply that the interpreter's own stack is nearly full (the controller's "
                             "stack is a bound too)")
        fr = Frame(r, m, caller, *self.scopes[id(m)])
        self._bind_user(r, args, caller, fr, node)
        for d in r.decls:
            fr.locals[d.key] = self._declare(d, fr)
        self.depth += 1
        try:
            yield from self._block(r.body, fr)
        except Return as ret:
            if r.kind == "func":
                return self._coerce(ret.value, r.rtype)
            return None
        except Goto as g:
            raise Propagate(RapidError("ERR_ARGNAME", f"GOTO {g.label}: no such label in {r.name}")) from None
        finally:
            self.depth -= 1
        if r.kind == "func":
            raise Propagate(RapidError("ERR_FNCNORET", f"FUNC {r.name} ended without RETURN"))
        return None

    def _bind_user(self, r: ast.Routine, args, caller, fr: Frame, node):
        if args.__class__ is ast.CondArgs:
            args = self._conditional(args, caller)
        for p, a in self._match(routine_sig(r), args):
            key = p.name.lower()
            fr.args_present.add(key)
            if p.switch:
                fr.locals[key] = Cell(True, "bool", "const", p.name)
            elif p.access in ("var", "inout", "pers"):
                if not isinstance(a.expr, ast.Ref):
                    raise RapidError("ERR_ARGNOTVAR", f"{r.name}: the argument {p.name} must be a variable")
                fr.locals[key] = self._place(a.expr, caller)
            else:
                v = self.eval(a.expr, caller)
                fr.locals[key] = Cell(self._coerce(v, p.type) if not p.array else V.copy_value(v),
                                      V.canonical(p.type), "in", p.name)

    def _proc_call(self, s: ast.ProcCall, fr: Frame):
        k = s.key
        if s.uc:
            for a in s.args:
                if a.expr is not None and has_ucall(a.expr, None):
                    yield from self._prefetch(a.expr, fr)
        if s.late is not None:  # %"name"%: the procedure named by the string, found now
            name = self.eval(s.late, fr)
            if not isinstance(name, str):
                raise RapidError("ERR_ARGVALUE", f"a late-bound call names its procedure with a string, got {type_of(name)}")
            k = name.lower()
            if k not in fr.routines and k not in BUILTINS:
                raise RapidError("ERR_REFUNKPRC", f"%{name!r}%: the task has no procedure {name}")
        if k in fr.routines:
            r, m = fr.routines[k]
            if r.kind != "proc":
                raise RapidError("ERR_CALLPROC", f"{r.name} is a {r.kind.upper()}, not a PROC")
            try:
                yield from self._call(r, m, s.args, fr, s)
            except Propagate as p:
                raise p.err from None
            return
        sig = BUILTINS.get(k)
        if sig is None or sig.kind != "proc":
            raise RapidError("ERR_REFUNKPRC", f"{s.name} is not a procedure")
        a = self._bind_builtin(sig, s.args, fr, s)
        try:
            res = sig.impl(self, a)
            if sig.waits and res is not None:
                yield from res
        except RapidDataError as exc:  # a value the robot's data refuses (a quaternion of norm 0, ...)
            raise data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:  # Python's arithmetic: the program's error
            raise value_error(sig.name, exc) from None

    def _builtin_steps(self, sig, res):
        """The steps of a built-in that waits (a move, WaitTime...), its errors as the program's."""
        try:
            yield from res
        except RapidDataError as exc:
            raise data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:
            raise value_error(sig.name, exc) from None


def value_error(name: str, exc: Exception) -> RapidError:
    """Python's arithmetic failing inside a built-in (a number too large for an integer, a math domain error)
    as the RAPID error a program's handler can take: ERR_OVERFLOW beyond the range, ERR_ARGVALERR otherwise."""
    if isinstance(exc, OverflowError):
        return RapidError("ERR_OVERFLOW", f"{name}: a value is beyond RAPID's range ({exc})")
    return RapidError("ERR_ARGVALERR", f"{name}: an argument has a value it cannot take ({str(exc)[:80]})")


def data_error(exc) -> RapidError:
    """A `RapidDataError` of the robot's data (``"ERR_ILLQUAT: ..."``) as the RAPID error it names."""
    text = str(exc)
    name, sep, rest = text.partition(": ")
    if sep and name.startswith("ERR_") and name.isupper():
        return RapidError(name, rest)
    return RapidError("ERR_ARGVALUE", text)
