"""Controller room (RAPID language, interpreter): execution — a block of statements run one after the other
through a dispatch table (`EXECUTE`: a statement's class to its method), the clock's advance for statements
that do not wait, GOTO within the block, and a routine's ERROR handler (RETRY, TRYNEXT, RAISE, RETURN)."""

from __future__ import annotations

import time

from controller.errors import RapidDataError
from controller.irc5.controller import RapidError
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import BUILTINS
from controller.rapid.lang.builtins.interrupts import connect
from controller.rapid.lang.calls import data_error, value_error
from controller.rapid.lang.errors import ERR_BY_NUMBER, LONG_JMP_ALL_ERR, errno_of
from controller.rapid.lang.evaluate import equal, type_of
from controller.rapid.lang.flow import (
    MAX_RETRIES,
    STATEMENT_S,
    TICK_STATEMENTS,
    Frame,
    Goto,
    ProgramExit,
    Propagate,
    Retry,
    Return,
    Slice,
    Tick,
    TryNext,
)
from controller.rapid.lang.walk import has_ucall
from controller.rapid.lang.storage import Cell, LRef


class Where:
    """A task's program pointer: the statement it is at and its frame, formatted when read."""

    __slots__ = ("task", "stmt", "frame")

    def __init__(self, task):
        self.task, self.stmt, self.frame = task, None, None

    def __str__(self) -> str:
        s, fr = self.stmt, self.frame
        if s is None:
            return "main"
        src = self.task.source_line(fr.module, s.line)
        return f"{fr.module.name}/{fr.routine.name if fr.routine else '-'} line {s.line}: {src}"


class Executor:
    """The task's execution of statements (a part of `controller.rapid.lang.interp.Task`)."""

    def _recovers(self, fr: Frame, num: float) -> bool:
        """Whether the handler of ``fr``'s routine, with its error list, takes the error ``num`` (the list names
        it, or LONG_JMP_ALL_ERR: every error)."""
        wanted = [self.eval(x, fr) for x in fr.routine.error_numbers]
        return num in wanted or LONG_JMP_ALL_ERR in wanted

    def _long_jump(self, err: RapidError, fr: Frame) -> RapidError:
        """A RAISE in ``fr``'s ERROR handler: ``err`` goes to the nearest routine up the call chain whose handler
        is an error recovery point taking it (an error list with its number or LONG_JMP_ALL_ERR), in one step,
        past the handlers between [doc: RAISE in an error handler "can be used for long jump ... from a deep
        nested call chain to a higher level in one step"]; without such a point, to the caller's handler as
        before. Within one execution level: a trap's chain ends at the trap."""
        num = getattr(err, "errno", None) or errno_of(err.name)
        up = fr.caller
        while up is not None:
            r = up.routine
            if r is not None and r.error is not None and r.error_numbers and not up.in_handler and \
                    self._recovers(up, num):
                err.long_jump = up
                break
            up = up.caller
        return err

    def _pointer(self, s, fr: Frame) -> None:
        """The program pointer on ``s``: kept as the statement and its frame, written out only when read
        (`Where`; a statement pays two stores for it, not a formatted string)."""
        w = self.where
        w.stmt, w.frame = s, fr
        if self.is_motion:
            self.c._pointer_at = w

    @property
    def pointer(self) -> str:
        """``Module/routine line N: text`` of the statement the task is at (``main`` before the first)."""
        return str(self.where)

    def source_line(self, m: ast.Module, line: int) -> str:
        lines = self.sources.get(m.source)
        return lines[line - 1].strip() if lines and 0 < line <= len(lines) else ""

    def _slice_over(self) -> bool:
        """On the wall clock (`slice_end` set by `controller.irc5.system.System.step`), the task's turn has spent
        its slice of the host's time (checked every 32 statements), outside a FUNC in an expression: the others have
        theirs before it goes on."""
        return not self.in_expr and time.perf_counter() > self.slice_end

    def _block(self, stmts, fr: Frame):
        table = EXECUTE
        i, n = 0, len(stmts)
        while i < n:
            s = stmts[i]
            if self.pending and self.int_enabled and not self.in_trap and not self.in_expr:
                yield from self._deliver()  # traps run between instructions [doc]
            self.steps += 1  # inline (the hot path): every TICK_STATEMENTS the clock's advance; see `_slice_over`
            if self.steps >= TICK_STATEMENTS:
                self.steps = 0
                yield Tick(self.c.now + TICK_STATEMENTS * STATEMENT_S)
            elif not self.steps & 31 and self.slice_end is not None and self._slice_over():
                yield Slice(self.c.now)
            try:
                g = table.get(s.__class__, _unknown)(self, s, fr)
                if g is not None:  # a statement that waits, or holds a block or a user routine's call: its steps
                    yield from g
            except Goto as g:
                j = next((k for k, x in enumerate(stmts) if isinstance(x, ast.Label) and x.name.lower() == g.label), None)
                if j is None:
                    raise
                i = j + 1
                continue
            except RapidError as err:
                action = yield from self._handle(err, fr)
                if action == "retry":
                    continue
            i += 1

    def _handle(self, err: RapidError, fr: Frame):
        """The routine's ERROR handler for an error of one of its statements: "retry" or "trynext", or it
        leaves the routine (Return / Propagate)."""
        r = fr.routine
        num = getattr(err, "errno", None) or errno_of(err.name)
        if r is None or r.error is None or fr.in_handler:
            raise Propagate(err)
        jump = getattr(err, "long_jump", None)
        if jump is not None:
            if jump is not fr:  # a long jump passes the handlers between the RAISE and its recovery point [doc]
                raise Propagate(err)
            err.long_jump = None
        if r.error_numbers and not self._recovers(fr, num):
            raise Propagate(err)
        fr.errno = num
        fr.handled = err
        fr.in_handler = True
        try:
            yield from self._block(r.error, fr)
        except Retry:
            fr.retries += 1
            if fr.retries > MAX_RETRIES:
                raise Propagate(RapidError("ERR_EXCRTYMAX", f"more than {MAX_RETRIES} RETRY for {err.name} "
                                            f"in {r.name}: {err}")) from None
            return "retry"
        except TryNext:
            return "trynext"
        finally:
            fr.in_handler = False
        raise Return(None)  # the handler's end: the routine returns [assumed]

    # ------------------------------------------------------------------ the statements, one method each
    # Each returns None when it is done at once (most statements: an assignment, a built-in that does not wait,
    # the branch of an IF chosen), or the generator of its steps (a wait, a block, a user routine's call).
    def _assign(self, s: ast.Assign, fr: Frame):
        self._pointer(s, fr)
        target = s.target
        if not target.selectors and not s.uc:  # a whole data object (the common case): no reference built
            cell = self._lookup(target.name, fr)
            if cell.__class__ is Cell:
                if cell.storage in _NOT_ASSIGNED:
                    raise RapidError("ERR_SYM_ACCESS", f"{target.name} is a {cell.storage.upper()}: it cannot be "
                                     "assigned")
                v = self.eval(s.expr, fr)
                if v.__class__ is float and cell.value.__class__ is float:  # a num to a num: nothing to convert
                    cell.value = v
                else:
                    self._store(LRef(cell), v)
                return None
        place = self._place(target, fr)
        if place.cell.storage in ("const", "in-const", "signal") or place.cell.storage == "loop":
            raise RapidError("ERR_SYM_ACCESS", f"{s.target.name} is a {place.cell.storage.upper()}: it cannot be assigned")
        if s.uc:
            return self._assign_after_calls(s, fr, place)
        self._store(place, self.eval(s.expr, fr))
        return None

    def _assign_after_calls(self, s: ast.Assign, fr: Frame, place):
        yield from self._prefetch(s.expr, fr)
        self._store(place, self.eval(s.expr, fr))

    def _store(self, place, v) -> None:
        cur = place.get()
        place.set(self._coerce(v, cur.type if isinstance(cur, V.Rec) else type_of(cur))
                  if not isinstance(cur, (V.ObjectValue, V.Arr)) else V.copy_value(v))

    def _proc(self, s: ast.ProcCall, fr: Frame):
        self._pointer(s, fr)
        if s.uc or s.late is not None or s.key in fr.routines:
            return self._proc_call(s, fr)
        sig = BUILTINS.get(s.key)
        if sig is None or sig.kind != "proc":
            raise RapidError("ERR_REFUNKPRC", f"{s.name} is not a procedure")
        a = self._bind_builtin(sig, s.args, fr, s)
        try:
            res = sig.impl(self, a)
        except RapidDataError as exc:  # a value the robot's data refuses (a quaternion of norm 0, ...)
            raise data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:  # Python's arithmetic: the program's error
            raise value_error(sig.name, exc) from None
        if sig.waits and res is not None:
            return self._builtin_steps(sig, res)
        return None

    def _if(self, s: ast.If, fr: Frame):
        if s.uc:
            return self._if_steps(s, fr)
        for cond, body in s.branches:
            self._pointer(s, fr)
            if self._bool(self.eval(cond, fr), "IF"):
                return self._block(body, fr)
        return self._block(s.orelse, fr) if s.orelse is not None else None

    def _if_steps(self, s: ast.If, fr: Frame):
        for cond, body in s.branches:
            self._pointer(s, fr)
            if has_ucall(cond, None):
                yield from self._prefetch(cond, fr)
            if self._bool(self.eval(cond, fr), "IF"):
                yield from self._block(body, fr)
                return
        if s.orelse is not None:
            yield from self._block(s.orelse, fr)

    def _while(self, s: ast.While, fr: Frame):
        while True:
            self.steps += 1
            if self.steps >= TICK_STATEMENTS:
                self.steps = 0
                yield Tick(self.c.now + TICK_STATEMENTS * STATEMENT_S)
            elif not self.steps & 31 and self.slice_end is not None and self._slice_over():
                yield Slice(self.c.now)
            self._pointer(s, fr)
            if s.uc:
                yield from self._prefetch(s.cond, fr)
            if not self._bool(self.eval(s.cond, fr), "WHILE"):
                return
            yield from self._block(s.body, fr)

    def _for(self, s: ast.For, fr: Frame):
        self._pointer(s, fr)
        a = self._num(self.eval(s.start, fr), "FROM")
        b = self._num(self.eval(s.stop, fr), "TO")
        step = self._num(self.eval(s.step, fr), "STEP") if s.step is not None else (1.0 if a <= b else -1.0)
        if step == 0:
            raise RapidError("ERR_ARGVALUE", "FOR with STEP 0 never ends")
        return self._for_steps(s, fr, a, b, step)

    def _for_steps(self, s: ast.For, fr: Frame, a: float, b: float, step: float):
        k = s.var.lower()
        saved = fr.locals.get(k)
        cell = Cell(a, "num", "loop", s.var)
        fr.locals[k] = cell
        try:
            while (cell.value <= b) if step > 0 else (cell.value >= b):
                yield from self._block(s.body, fr)
                cell.value += step
        finally:
            if saved is None:
                fr.locals.pop(k, None)
            else:
                fr.locals[k] = saved

    def _test(self, s: ast.Test, fr: Frame):
        self._pointer(s, fr)
        if s.uc:
            return self._test_steps(s, fr)
        return self._case(s, fr, self.eval(s.expr, fr))

    def _test_steps(self, s: ast.Test, fr: Frame):
        yield from self._prefetch(s.expr, fr)
        g = self._case(s, fr, self.eval(s.expr, fr))
        if g is not None:
            yield from g

    def _case(self, s: ast.Test, fr: Frame, v):
        for values, body in s.cases:
            if any(equal(v, self.eval(x, fr)) for x in values):
                return self._block(body, fr)
        return self._block(s.default, fr) if s.default is not None else None

    def _return(self, s: ast.Return, fr: Frame):
        self._pointer(s, fr)
        if s.uc:
            return self._return_steps(s, fr)
        raise Return(self.eval(s.expr, fr) if s.expr is not None else None)

    def _return_steps(self, s: ast.Return, fr: Frame):
        yield from self._prefetch(s.expr, fr)
        raise Return(self.eval(s.expr, fr))

    def _raise(self, s: ast.Raise, fr: Frame):
        self._pointer(s, fr)
        if s.expr is None:
            if not fr.in_handler:
                raise RapidError("ERR_ILLRAISE", "RAISE without a number outside an ERROR handler")
            again = fr.handled  # the error itself goes on to the caller, with its message and event code
            if again is None:
                again = RapidError(ERR_BY_NUMBER.get(int(fr.errno), f"ERRNO {int(fr.errno)}"), "raised again")
            again.errno = fr.errno
            raise Propagate(self._long_jump(again, fr))
        n = self._num(self.eval(s.expr, fr), "RAISE's error number")
        name = ERR_BY_NUMBER.get(int(n), f"ERRNO {V.format_num(n)}")
        err = RapidError(name, f"RAISE {V.format_num(n)}")
        err.errno = n
        if fr.in_handler:
            raise Propagate(self._long_jump(err, fr))
        raise err

    def _retry(self, s, fr: Frame):
        if not fr.in_handler:
            raise RapidError("ERR_ILLRAISE", "RETRY outside an ERROR handler")
        raise Retry()

    def _trynext(self, s, fr: Frame):
        if not fr.in_handler:
            raise RapidError("ERR_ILLRAISE", "TRYNEXT outside an ERROR handler")
        raise TryNext()

    def _exit(self, s, fr: Frame):
        raise ProgramExit("EXIT")

    def _goto(self, s: ast.Goto, fr: Frame):
        raise Goto(s.label.lower(), s)

    def _label(self, s, fr: Frame):
        return None

    def _connect(self, s: ast.Connect, fr: Frame):
        self._pointer(s, fr)
        connect(self, self._place(s.target, fr), s.trap)
        return None

    @staticmethod
    def _bool(v, what: str) -> bool:
        if not isinstance(v, bool):
            raise RapidError("ERR_ARGVALUE", f"{what} needs a bool condition, got {type_of(v)}")
        return v


#: the storage of data an assignment may not write
_NOT_ASSIGNED = frozenset(("const", "in-const", "signal", "loop"))


def _unknown(task, s, fr):
    raise RapidError("ERR_ARGVALUE", f"cannot execute {type(s).__name__}")


#: the statement classes of the syntax tree and the methods that execute them: a new statement is a class in
#: `controller.rapid.lang.ast`, its rule in the parser and a line here
EXECUTE = {
    ast.Assign: Executor._assign, ast.ProcCall: Executor._proc, ast.If: Executor._if, ast.While: Executor._while,
    ast.For: Executor._for, ast.Test: Executor._test, ast.Return: Executor._return, ast.Raise: Executor._raise,
    ast.Retry: Executor._retry, ast.TryNext: Executor._trynext, ast.Exit: Executor._exit, ast.Goto: Executor._goto,
    ast.Label: Executor._label, ast.Connect: Executor._connect,
}
