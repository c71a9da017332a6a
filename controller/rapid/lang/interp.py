"""Controller room (RAPID language): the evaluator — a loaded program run as the generator the drivers step.

`load(texts)` parses and checks RAPID modules (`LoadError` with every diagnostic) into a `Program`;
`Program.task(c, ...)` binds it to an emulated controller (`controller.irc5.IRC5`), a disk (the file
devices, `Mounts`) and the teach pendant's output, and `Task.run()` is a generator of the controller's
`Wait`s: the same code path under SimPy and the wall clock (`controller.irc5.drivers`).

Semantics (RAPID kernel reference): value semantics for assignment and IN parameters, references for
VAR/INOUT/PERS parameters; ERROR handlers take the errors of their routine's statements (with ERRNO), and
end with RETRY (the statement again, at most `MAX_RETRIES` times), TRYNEXT (the next statement), RETURN or
RAISE (to the caller's handler); an error no handler takes stops the program with an event naming the error,
the routine and the line. Expressions do not wait; a FUNC called in an expression that would wait is an
error [assumed]. The program pointer is a source position (``Module/routine line N: text``).
"""

from __future__ import annotations

import math
import sys
import time
import os
from dataclasses import dataclass
from pathlib import Path

from controller.errors import RapidDataError
from controller.irc5.controller import IRC5, NUM_MAX, RapidError, Wait
from controller.irc5.events import EventCode
from controller.irc5.files import RapidFiles
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import BUILTINS, match_args, predefined_data, routine_sig
from controller.rapid.lang.errors import ERR_BY_NUMBER, errno_of
from controller.rapid.lang.multitask import ExitCycle
from controller.rapid.lang.parser import LoadError, parse_text, read_module_file

MAX_RETRIES = 4  # system parameter "No Of Retry" [doc: default 4]
MAX_CALL_DEPTH = 100  # [assumed]: the controller's stack limit is not documented
#: files and sockets a task may hold open at once [assumed: the manuals name no number the twin could find; a
#: module that opens one per cycle and never closes it gets ERR_FILEOPEN / ERR_SOCK_UNSPEC, not the host's limit]
MAX_OPEN = {"file": 64, "socket": 64}
#: the part of a socket frame kept before its line feed: a frame module takes lines of at most 80 characters
#: (SocketReceive \\Str), so a longer line is kept only this far (and dropped by the module as before)
SOCKET_PARTIAL_MAX = 1024
#: from this many routine calls deep, each call looks at the host's own stack (a call nested in expressions
#: costs many Python frames: ten calls of a FUNC in its RETURN, 95 deep, reached Python's RecursionError)
STACK_CHECK_DEPTH = 12
#: the interpreter's guard keeps this many of Python's frames free below its recursion limit
STACK_MARGIN = 350


def _host_stack_deep() -> bool:
    """Whether the interpreter's Python stack is within `STACK_MARGIN` frames of the recursion limit (a walk of
    at most that many frames, done only for calls `STACK_CHECK_DEPTH` deep or more)."""
    try:
        sys._getframe(max(1, sys.getrecursionlimit() - STACK_MARGIN))
    except ValueError:
        return False
    return True


#: A statement takes no simulated time, but a loop that never waits must not stop the clock: after
#: TICK_STATEMENTS statements without a wait, the program yields STATEMENT_S per statement [assumed: the
#: IRC5's execution speed is not documented]. Programs that wait (every motion program) are unaffected.
TICK_STATEMENTS = 1000
STATEMENT_S = 20e-6
#: A FUNC called in an expression cannot wait; one that runs this many statements is stopped [assumed].
FUNC_STATEMENT_LIMIT = 1_000_000


class _Tick(Wait):
    """The clock's advance for statements executed without a wait (not a wait of the program's)."""


class _Slice(_Tick):
    """The end of a task's turn on the wall clock (`controller.irc5.system.System.step`): the others have
    theirs, and the task goes on at once; no clock advance, no statements counted."""


# ---------------------------------------------------------------------- control flow signals
class _Return(Exception):
    def __init__(self, value=None):
        self.value = value


class _Goto(Exception):
    def __init__(self, label: str, node):
        self.label, self.node = label, node


class _Propagate(Exception):
    """An error leaving a routine (no handler, or its handler's RAISE): the caller's handler may take it."""

    def __init__(self, err: RapidError):
        self.err = err


class _Retry(Exception):
    pass


class _TryNext(Exception):
    pass


class ProgramExit(Exception):
    """EXIT or Stop: the program ends (its cycle does not restart)."""


# ---------------------------------------------------------------------- storage
class Cell:
    __slots__ = ("value", "type", "storage", "name")

    def __init__(self, value, type_: str, storage: str, name: str):
        self.value, self.type, self.storage, self.name = value, type_, storage, name


class LRef:
    """A place a value can be written: a cell and a path of components / indices."""

    __slots__ = ("cell", "path")

    def __init__(self, cell: Cell, path=()):
        self.cell, self.path = cell, tuple(path)

    def get(self):
        v = self.cell.value
        for kind, k in self.path:
            v = v.values[k] if kind == "f" else _index(v, k)
        return v

    def set(self, value) -> None:
        if not self.path:
            self.cell.value = value
            return
        v = self.cell.value
        for kind, k in self.path[:-1]:
            v = v.values[k] if kind == "f" else _index(v, k)
        kind, k = self.path[-1]
        if kind == "f":
            v.values[k] = value
        else:
            _set_index(v, k, value)


def _index(arr, idx):
    v = arr
    for i in idx:
        if not isinstance(v, V.Arr) and not isinstance(v, list):
            raise RapidError("ERR_NOTARR", "indexing a value that is not an array")
        vals = v.values if isinstance(v, V.Arr) else v
        if not (i == int(i) and 1 <= i <= len(vals)):
            raise RapidError("ERR_OUTOFBND", f"index {V.format_num(i)} is outside 1..{len(vals)}")
        v = vals[int(i) - 1]
    return v


def _set_index(arr, idx, value):
    parent = _index(arr, idx[:-1]) if len(idx) > 1 else arr
    vals = parent.values if isinstance(parent, V.Arr) else parent
    i = idx[-1]
    if not (i == int(i) and 1 <= i <= len(vals)):
        raise RapidError("ERR_OUTOFBND", f"index {V.format_num(i)} is outside 1..{len(vals)}")
    vals[int(i) - 1] = value


# ---------------------------------------------------------------------- file devices
class Mounts:
    """RAPID's file devices (``HOME:``, ``pc1:``...) as folders; the longest matching prefix wins. A path must
    name a plain file in its folder (ERR_FILEACC otherwise: nothing outside the folders is reachable)."""

    def __init__(self, table: dict[str, Path | str], follow: bool = True):
        self.table = sorted(((k.rstrip("/").lower(), Path(v)) for k, v in table.items()), key=lambda kv: -len(kv[0]))
        self._files: dict[Path, RapidFiles] = {}
        self.follow = follow  # False: a device's folder that is a symbolic link is refused (a system folder's)

    def resolve(self, path: str) -> tuple[RapidFiles, str]:
        p = path.replace("\\", "/")
        low = p.lower()
        for prefix, folder in self.table:
            if low.startswith(prefix) and (len(low) == len(prefix) or low[len(prefix)] in "/:" or prefix.endswith(":")):
                rest = p[len(prefix):].lstrip("/")
                if folder not in self._files:
                    self._files[folder] = RapidFiles(folder, follow=self.follow)
                return self._files[folder], rest
        raise RapidError("ERR_FILEACC", f"{path!r}: no such device; the controller has "
                         f"{', '.join(k for k, _ in self.table) or 'no devices'}")


class _WriteDev:
    """A file a program writes (``Open ... \\Write`` / ``\\Append``), on a descriptor `RapidFiles.open_write` gave;
    ``\\Bin`` adds WriteRawBytes, WriteBin and WriteStrBin (bytes as they are)."""

    def __init__(self, fd: int, binary: bool = False, files: RapidFiles | None = None):
        self.f = os.fdopen(fd, "a", encoding="latin-1", newline="")
        self.files = files  # the device whose write quota the bytes are charged to
        if binary:
            self.write_bytes = self._write_bytes

    def _write_bytes(self, b: bytes) -> None:
        if self.files is not None:
            self.files.charge(len(b), "WriteRawBytes")
        try:
            self.f.flush()
            self.f.buffer.write(b)
            self.f.buffer.flush()
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"Write: {exc.strerror}") from None

    def write(self, s: str) -> None:
        if self.files is not None:
            self.files.charge(len(s), "Write")
        try:
            self.f.write(s)
            self.f.flush()
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"Write: {exc.strerror}") from None

    def close(self) -> None:
        self.f.close()


# ---------------------------------------------------------------------- the program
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

    def task(self, c: IRC5, mounts: Mounts | None = None, out=None, link=None, shared=None,
             name: str = "T_ROB1") -> "Task":
        return Task(self, c, mounts or Mounts({}), out, link, shared, name)


def load(sources, check: bool = True, extra: dict | None = None, parsed: dict | None = None) -> Program:
    """Modules from ``sources`` (paths, or ``(text, name)`` pairs), parsed and checked: a `Program`, or a
    `LoadError` with every diagnostic of every module. ``extra`` (name -> (type, storage, spelling)) is what
    the system adds to the task's names (its I/O signals); ``parsed`` (name -> modules) reuses modules already
    parsed (a shared module, parsed once for all tasks)."""
    from controller.rapid.lang.check import check_program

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
        problems = check_program(prog, extra)
        if problems:
            raise LoadError(problems)
    return prog


def mark_calls(modules) -> None:
    """``st.uc`` on every statement: whether its expressions may call a user FUNC (which then runs as the
    statement's steps, `Task._prefetch`); set once at load, so a statement pays one attribute read for it."""
    def walk(stmts):
        for st in stmts or ():
            if isinstance(st, ast.Assign):
                st.uc = _has_ucall(st.expr, None)
            elif isinstance(st, ast.ProcCall):
                st.uc = any(a.expr is not None and _has_ucall(a.expr, None) for a in st.args)
            elif isinstance(st, ast.If):
                st.uc = any(_has_ucall(cond, None) for cond, _ in st.branches)
                for _, body in st.branches:
                    walk(body)
                walk(st.orelse)
            elif isinstance(st, ast.While):
                st.uc = _has_ucall(st.cond, None)
                walk(st.body)
            elif isinstance(st, ast.For):
                walk(st.body)
            elif isinstance(st, ast.Test):
                st.uc = _has_ucall(st.expr, None)
                for _, body in st.cases:
                    walk(body)
                walk(st.default)
            elif isinstance(st, ast.Return):
                st.uc = st.expr is not None and _has_ucall(st.expr, None)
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


class _Frame:
    __slots__ = ("routine", "module", "locals", "errno", "in_handler", "retries", "args_present", "fetched", "handled")

    def __init__(self, routine, module):
        self.routine, self.module = routine, module
        self.fetched = None  # id(Call node) -> the value of a FUNC run before its expression (`Task._prefetch`)
        self.handled = None  # the error the ERROR handler is taking (RAISE; passes it on as it is)
        self.locals: dict[str, Cell | LRef] = {}
        self.errno = 0.0
        self.in_handler = False
        self.retries = 0
        self.args_present: set[str] = set()


class _TaskState:
    """A task's interrupts and system data beyond its hot flags (`Task.pending`, `int_enabled`, ...)."""

    __slots__ = ("traps", "asleep", "trap_data", "intno_now", "error_subs", "rmq_subs", "rmq_current", "exit_cycle",
                 "signal_subs", "timed_outputs", "sysdata", "lost")

    def __init__(self):
        self.traps: dict[float, str] = {}  # intno -> the trap's key (CONNECT)
        self.asleep: set = set()  # ISleep'd interrupt numbers
        self.trap_data = None  # the trapdata of the trap running (GetTrapData)
        self.intno_now = 0.0  # INTNO
        self.error_subs: dict[float, tuple] = {}  # IError: intno -> (domain, type, id)
        self.rmq_subs: dict[tuple, float] = {}  # IRMQMessage: (datatype, dims) -> intno
        self.rmq_current = None  # the message RMQGetMessage took in this trap
        self.exit_cycle = False
        self.signal_subs: dict = {}  # ISignal*: intno -> [unsubscribe]
        self.timed_outputs: list = []  # [(t, signal, value)]: TriggIO, PulseDO, SetDO \SDelay
        self.sysdata: dict = {}  # SetSysData, GripLoad, CirPathMode
        self.lost = 0  # interrupts lost to a full queue (`controller.rapid.lang.interrupts.MAX_PENDING`)


class Task:
    """One program bound to a controller: its data, its routines' frames, its devices and output; ``link`` is the
    transport it runs beside (`controller.transport.base.ProgramLink`, every member optional), ``shared`` what
    it shares with the other tasks of its controller (`controller.rapid.lang.shared.Shared`)."""

    StopSignal = ProgramExit

    def __init__(self, program: Program, c: IRC5, mounts: Mounts, out, link, shared=None, name: str = "T_ROB1"):
        from controller.rapid.lang.shared import Shared

        self.program, self.c, self.mounts, self.link = program, c, mounts, link
        self.socket_partial = ""  # a socket frame's text received before its line feed
        self.name = name
        self.shared = shared if shared is not None else Shared()
        if name.upper() not in self.shared.tasks:
            self.shared.add_task(name, self, motion=True)
        else:
            self.shared.tasks[name.upper()] = self
        self.is_motion = self.shared.motion_task is not None and self.shared.motion_task.upper() == name.upper()
        self.pointer = "main"
        self._at = c.at if self.is_motion else self._set_pointer
        # interrupts (controller.rapid.lang.interrupts): the hot flags here, the rest in `irq` (a Task keeps under
        # 30 attributes: beyond, CPython's instance dicts stop sharing keys and every attribute read slows)
        self.pending: list = []  # [(intno, trapdata)], FIFO
        self.int_enabled = True  # IEnable / IDisable
        self.in_trap = False
        self.in_expr = 0  # FUNCs being evaluated in an expression: no trap runs inside one
        self.slice_end: float | None = None  # the host's time (perf_counter) when this turn ends (wall clock)
        self.timers: list = []  # [[t, intno, period or None]]: ITimer, triggers on the path
        self.irq = _TaskState()
        self.out = out if out is not None else c.tp
        self.predefined = predefined_data()
        # constants: one cell each, read in place (a CONST is never written, and values are copied when stored)
        self.predefined_cells = {k: Cell(v, V.canonical(t), "const", k) for k, (t, v) in self.predefined.items()}
        self.records = dict(V.RECORDS)
        self.routines: dict[str, tuple[ast.Routine, ast.Module]] = {}
        self.globals: dict[str, Cell] = {}
        self.lazy: dict = {}
        self.last_target = None
        self.depth = 0
        self.steps = 0  # statements since the last wait
        self.sources = program.sources or {}
        self.socket_port: int | None = None  # twin rapid run --socket-port: the port for a socket bound to port 0
        self.open_objects: list = []  # files opened for writing and sockets: closed by close()
        for m in program.modules:
            for rec in m.records:
                self.records[rec.name.lower()] = [(n.lower(), t.lower()) for t, n in rec.fields]
            for r in m.routines:
                self.routines[r.key] = (r, m)
        pers = self.shared.pers
        for m in program.modules:
            frame = _Frame(None, m)
            for d in m.data:
                if d.storage == "pers" and d.key in pers:  # PERS shared by name with the other tasks [doc]
                    cell = pers[d.key]
                    if cell.type != V.canonical(d.type):
                        raise RapidError("ERR_SYM_ACCESS", f"PERS {d.name} is a {d.type} in task {name} and a "
                                         f"{cell.type} in another task: a persistent has one type")
                    self.globals[d.key] = cell
                    continue
                cell = self._declare(d, frame)
                self.globals[d.key] = cell
                if d.storage == "pers":
                    pers[d.key] = cell

    # ------------------------------------------------------------------ hooks of the station
    def tpwrite(self, s: str | None) -> None:
        if s is None:
            return
        if callable(self.out):
            self.out(s)
        else:
            self.out.append(s)
            if self.out is self.c.tp and self.c.tp_echo is not None:
                self.c.tp_echo(s)

    def close(self) -> None:
        """Close what the program left open (files it writes, sockets)."""
        for obj in self.open_objects:
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - closing at the end: nothing to report
                pass
        self.open_objects.clear()

    def resolve(self, path: str):
        return self.mounts.resolve(path)

    def open_write(self, files: RapidFiles, name: str, append: bool, binary: bool = False):
        self.may_open("file")
        dev = _WriteDev(files.open_write(name, append), binary, files)
        self.open_objects.append(dev)
        return dev

    def may_open(self, kind: str) -> None:
        """Refuse a file or a socket beyond the task's bound (`MAX_OPEN`): the RAPID error the module's handler
        takes, never the host's descriptors exhausted (which would starve RWS and the other tasks)."""
        n = sum(1 for o in self.open_objects if getattr(o, "open_kind", "file") == kind)
        if n >= MAX_OPEN[kind]:
            raise RapidError("ERR_FILEOPEN" if kind == "file" else "ERR_SOCK_UNSPEC",
                             f"the task has {n} {kind}s open, the most it may (close one first) [assumed bound]")

    def forget(self, obj) -> None:
        """A file or socket the program closed: no longer held by the task (its memory freed)."""
        for i, o in enumerate(self.open_objects):
            if o is obj:
                del self.open_objects[i]
                return

    def on_open(self, files, name, dev) -> None:
        link = self.link
        if link is not None and getattr(link, "names", None) is not None and name == link.names.buffer:
            link.received.append(dev.text)
            dev.is_frame = True

    def on_close(self, dev) -> None:
        if getattr(dev, "is_frame", False):
            self.c.frame_read()

    def on_is_file(self, name: str, found: bool) -> None:
        link = self.link
        if found and link is not None and getattr(link, "names", None) is not None and name == link.names.semaphore_a:
            self.c.stamp("semaphore seen")

    def link_expects(self, what: str) -> float:
        """How long (real s) a socket poll may block because the link knows data is on its way (a frame the
        producer sent under the simulated clock), else 0: the simulated run stays deterministic."""
        f = getattr(self.link, "expects", None)
        return f(what) if f is not None else 0.0

    def on_socket_send(self, text: str) -> None:
        f = getattr(self.link, "on_ack", None)
        if f is not None:
            f(text)

    def on_socket_receive(self, text: str | None) -> None:
        """What SocketReceive gave; a frame is counted at its line feed (TCP may split it). None: the connection
        closed, and a part of a frame it carried is dropped (the frame modules drop it too)."""
        if not getattr(self.link, "socket_frames", False):
            return
        if text is None:
            self.socket_partial = ""
            return
        if "\n" not in text:  # linear in the bytes: only the new text is searched, and the part kept is bounded
            if len(self.socket_partial) < SOCKET_PARTIAL_MAX:
                self.socket_partial = (self.socket_partial + text)[:SOCKET_PARTIAL_MAX]
            return
        self.socket_partial += text
        while "\n" in self.socket_partial:
            frame, _, self.socket_partial = self.socket_partial.partition("\n")
            self.link.received.append(frame[:SOCKET_PARTIAL_MAX] + "\n")
            self.c.frame_read()  # counted, and stamped as the files' buffer read is
        self.socket_partial = self.socket_partial[:SOCKET_PARTIAL_MAX]

    def on_crobt(self, p) -> None:
        self.c.record_shortfall(self.last_target, p)
        if self.link is not None and hasattr(self.link, "report"):
            self.link.report(self.c, p, self.c.counters["frames"])

    def _set_pointer(self, where: str) -> None:
        self.pointer = where

    # ------------------------------------------------------------------ running
    def run(self, entry: str = "main"):
        """The program from ``entry`` (PROC main): a generator of `Wait`s for the drivers."""
        r = self.routines.get(entry.lower())
        if r is None or r[0].kind != "proc":
            raise RapidError("ERR_REFUNKPRC", f"the program has no PROC {entry}()", EventCode.EXECUTION_ERROR)
        gen = self._call(r[0], r[1], [], None, r[0])
        try:
            w = next(gen)
            while True:
                if not isinstance(w, _Tick):
                    self.steps = 0
                if self.timers or self.pending:
                    yield from self._serve_wait(w)
                else:
                    yield w
                    if self.pending or self.timers:
                        yield from self._serve_wait(w, resumed=True)
                w = next(gen)
        except StopIteration:
            return
        except _Propagate as p:
            raise p.err from None
        except ProgramExit:
            return
        except ExitCycle:
            self.irq.exit_cycle = True
            return

    def ready(self) -> bool:
        """An interrupt waits to run its trap: a driver resumes the task now, not at its wait's end."""
        return bool(self.pending) and self.int_enabled and not self.in_trap

    def _serve_wait(self, w, resumed: bool = False):
        """The wait ``w``, during which the task's traps run as their interrupts come [doc: a trap may run any
        time during a waiting instruction or a move]; timed interrupts (ITimer, triggers) wake it early."""
        from controller.rapid.lang.interrupts import fire_timers

        while True:
            if not resumed:
                due = min((tm[0] for tm in self.timers), default=None)
                yield Wait(due) if due is not None and due < w.until else w
            resumed = False
            fire_timers(self, self.c.now)
            if self.ready():
                yield from self._deliver()
            if self.c.now >= w.until:
                return

    def _deliver(self):
        """Run the traps of the interrupts raised, in their order (FIFO), between two instructions."""
        while self.pending and self.int_enabled and not self.in_trap:
            intno, data = self.pending.pop(0)
            key = self.irq.traps.get(intno)
            if key is None:  # deleted after it was raised
                continue
            r, m = self.routines[key]
            self.in_trap = True
            self.irq.trap_data, self.irq.intno_now, self.irq.rmq_current = data, intno, None
            saved = self.steps
            gen = self._call(r, m, [], None, r)
            try:
                for w in gen:
                    if not isinstance(w, _Tick):  # [assumed, as issue 25 has it: a trap runs to its end at once]
                        raise RapidError("ERR_TRAP_WAIT", f"TRAP {r.name} waits (a WaitTime, a move, a wait for a "
                                         "signal): a trap routine runs between two instructions and cannot wait; "
                                         "set a flag for the task's own code to wait on")
                    yield w
            except _Propagate as p:
                raise p.err from None
            finally:
                gen.close()
                self.in_trap = False
                self.steps = saved

    def literal(self, text, type_name: str, parsed: bool = False):
        """A value of ``type_name`` from a RAPID literal (StrToVal of a record, RWS ``symbol data set``): numbers,
        TRUE/FALSE, strings and aggregates of them, never an expression or a call (`parse_literal`). ``parsed``:
        ``text`` is what `parse_literal` already made of it (RWS parses outside the controller's lock)."""
        from controller.rapid.literals import parse_literal

        if not parsed:
            try:
                text = parse_literal(text)
            except RapidDataError as exc:
                raise RapidError("ERR_ARGVALUE", f"{exc}; a value is a literal (a number, TRUE/FALSE, a \"string\" "
                                 "or an aggregate [...] of them)") from None
        return self._coerce(text, type_name)

    # ------------------------------------------------------------------ declarations
    def _declare(self, d: ast.DataDecl, frame) -> Cell:
        t = V.canonical(d.type)
        if d.dims:
            dims = [int(self.eval(e, frame)) for e in d.dims]
            n = V.elements(dims)
            if n > V.DATA_BUDGET_ELEMENTS:
                raise RapidError("ERR_ARRAY_SIZE", f"{d.name} would hold {n} elements; a task's data holds at most "
                                 f"{V.DATA_BUDGET_ELEMENTS} (TWIN_RAPID_DATA_ELEMENTS sets the budget)")
            value = self._array(t, dims)
            if d.init is not None:
                value = self._coerce_array(self.eval(d.init, frame), t, dims, d)
        elif d.init is not None:
            value = self._coerce(self.eval(d.init, frame), t)
        else:
            value = V.default_value(t, self.records)
        return Cell(value, t, d.storage, d.name)

    def _array(self, t, dims):
        if len(dims) == 1:
            return V.Arr(t, [V.default_value(t, self.records) for _ in range(dims[0])])
        return V.Arr(t, [self._array(t, dims[1:]) for _ in range(dims[0])])

    def _coerce_array(self, v, t, dims, node):
        if not isinstance(v, list) or len(v) != dims[0]:
            raise RapidError("ERR_ARRAY_SIZE", f"{node.name}: the aggregate does not have {dims[0]} elements")
        if len(dims) == 1:
            return V.Arr(t, [self._coerce(x, t) for x in v])
        return V.Arr(t, [self._coerce_array(x, t, dims[1:], node) for x in v])

    def _coerce(self, v, t: str):
        """An aggregate (a Python list) made into a record of type t; other values checked against t."""
        t = V.canonical(t)
        if t == "anytype":
            return V.copy_value(v)
        if isinstance(v, list):
            fields = self.records.get(t)
            if fields is None:
                raise RapidError("ERR_ARGVALUE", f"an aggregate cannot be a {t}")
            if len(v) != len(fields):
                raise RapidError("ERR_ARGVALUE", f"a {t} has {len(fields)} components, the aggregate {len(v)}")
            return V.Rec(t, [self._coerce(x, ft) for x, (_, ft) in zip(v, fields)])
        if t in ("num", "dnum"):
            if isinstance(v, bool) or not isinstance(v, float):
                raise RapidError("ERR_ARGVALUE", f"a {t} was expected, got {_type_of(v)}")
            return v
        if t == "bool" and not isinstance(v, bool):
            raise RapidError("ERR_ARGVALUE", f"a bool was expected, got {_type_of(v)}")
        if t == "string":
            if not isinstance(v, str):
                raise RapidError("ERR_ARGVALUE", f"a string was expected, got {_type_of(v)}")
            if len(v) > V.STRING_MAX:
                raise RapidError("ERR_STRTOOLONG", f"a string holds at most {V.STRING_MAX} characters, got {len(v)}")
        if isinstance(v, V.Rec) and t in self.records and v.type != t:
            raise RapidError("ERR_ARGVALUE", f"a {t} was expected, got a {v.type}")
        return V.copy_value(v)

    # ------------------------------------------------------------------ names
    def _lookup(self, name: str, frame: _Frame):
        k = name.lower()
        if k in frame.locals:
            return frame.locals[k]
        if k in self.globals:
            return self.globals[k]
        if k == "errno":
            return Cell(frame.errno, "num", "const", name)
        if k == "intno":
            return Cell(self.irq.intno_now, "num", "const", name)
        cell = self.predefined_cells.get(k)
        if cell is not None:
            return cell
        sig = self.shared.io.signals.get(k)
        if sig is not None:
            return SignalCell(sig)
        raise RapidError("ERR_REFUNKDAT", f"{name} is not declared")

    def signal(self, expr, want: str):
        """The signal an argument names (a signal-typed parameter: SetDO's Signal)."""
        if not isinstance(expr, ast.Ref) or expr.selectors:
            raise RapidError("ERR_NO_ALIASIO_DEF", f"a {want} argument is a signal's name")
        sig = self.shared.io.signals.get(expr.key)
        if sig is None:
            raise RapidError("ERR_SIG_NAME", f"no signal {expr.name!r} is configured (EIO.cfg)")
        if sig.rapid_type != want:
            raise RapidError("ERR_ARGVALUE", f"{expr.name} is a {sig.rapid_type}; a {want} was expected")
        return sig

    def _place(self, ref: ast.Ref, frame: _Frame) -> LRef:
        base = self._lookup(ref.name, frame)
        path = list(base.path) if isinstance(base, LRef) else []
        cell = base.cell if isinstance(base, LRef) else base
        return self._select(cell, path, ref.selectors, frame, ref.name)

    def _select(self, cell: Cell, path: list, selectors, frame: _Frame, name: str) -> LRef:
        """The place ``cell`` + ``path`` followed by the components and indices of ``selectors``."""
        cur = LRef(cell, path).get()
        for sel in selectors:
            if isinstance(sel, ast.Field):
                if not isinstance(cur, V.Rec):
                    raise RapidError("ERR_ARGVALUE", f"{name} has no component {sel.name}")
                names = [n for n, _ in self.records[cur.type]]
                try:
                    i = names.index(sel.name.lower())
                except ValueError:
                    raise RapidError("ERR_ARGVALUE", f"a {cur.type} has no component {sel.name}") from None
                path.append(("f", i))
                cur = cur.values[i]
            else:
                idx = tuple(self._num(self.eval(e, frame), "an index") for e in sel.exprs)
                path.append(("i", idx))
                cur = _index(cur, idx)
        return LRef(cell, path)

    # ------------------------------------------------------------------ expressions
    def eval(self, e, frame: _Frame):
        if isinstance(e, ast.Num):
            return e.value
        if isinstance(e, ast.Str):
            return e.value
        if isinstance(e, ast.Ref):
            if not e.selectors:
                base = self._lookup(e.name, frame)
                return base.get() if isinstance(base, LRef) else base.value
            return self._place(e, frame).get()
        if isinstance(e, ast.BinOp):
            return self._binop(e, frame)
        if isinstance(e, ast.UnOp):
            v = self.eval(e.operand, frame)
            if e.op == "not":
                if not isinstance(v, bool):
                    raise RapidError("ERR_ARGVALUE", f"NOT needs a bool, got {_type_of(v)}")
                return not v
            if isinstance(v, float):
                return -v if e.op == "-" else v
            if isinstance(v, V.Rec) and v.type == "pos":
                return V.Rec("pos", [-x if e.op == "-" else x for x in v.values])
            raise RapidError("ERR_ARGVALUE", f"unary {e.op} needs a num, got {_type_of(v)}")
        if isinstance(e, ast.Aggregate):
            return [self.eval(x, frame) for x in e.items]
        if isinstance(e, ast.Call):
            v = self._call_function(e, frame)
            if e.selectors:  # CRobT().trans.x: the components of the value returned
                return self._select(Cell(v, "", "var", e.name), [], e.selectors, frame, e.name).get()
            return v
        raise RapidError("ERR_ARGVALUE", f"cannot evaluate {type(e).__name__}")

    @staticmethod
    def _num(v, what: str) -> float:
        if isinstance(v, bool) or not isinstance(v, float):
            raise RapidError("ERR_ARGVALUE", f"{what} must be a num, got {_type_of(v)}")
        return v

    def _binop(self, e: ast.BinOp, frame):
        op = e.op
        a = self.eval(e.left, frame)
        if op in ("and", "or", "xor"):
            b = self.eval(e.right, frame)
            if not (isinstance(a, bool) and isinstance(b, bool)):
                raise RapidError("ERR_ARGVALUE", f"{op.upper()} needs two bools")
            return (a and b) if op == "and" else (a or b) if op == "or" else (a != b)
        b = self.eval(e.right, frame)
        if op in ("=", "<>"):
            eq = _equal(a, b)
            return eq if op == "=" else not eq
        if isinstance(a, str) and isinstance(b, str) and op == "+":
            s = a + b
            if len(s) > V.STRING_MAX:
                raise RapidError("ERR_STRTOOLONG", f"the joined string has {len(s)} characters; at most {V.STRING_MAX}")
            return s
        if isinstance(a, V.Rec) or isinstance(b, V.Rec):
            return _pos_op(op, a, b)
        a = self._num(a, f"the left operand of {op.upper()}")
        b = self._num(b, f"the right operand of {op.upper()}")
        if op == "+":
            r = a + b
        elif op == "-":
            r = a - b
        elif op == "*":
            r = a * b
        elif op == "/":
            if b == 0:
                raise RapidError("ERR_DIVZERO", f"division by zero ({V.format_num(a)} / 0)")
            r = a / b
        elif op in ("div", "mod"):
            if a != int(a) or b != int(b):
                raise RapidError("ERR_NOTINTVAL", f"{op.upper()} needs whole numbers, got {V.format_num(a)} and {V.format_num(b)}")
            if b == 0:
                raise RapidError("ERR_DIVZERO", f"division by zero ({V.format_num(a)} {op.upper()} 0)")
            q = abs(int(a)) // abs(int(b)) * (1 if (a >= 0) == (b > 0) else -1)  # truncated [assumed]
            r = float(q) if op == "div" else float(int(a) - q * int(b))
        elif op in ("<", ">", "<=", ">="):
            return {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b}[op]
        else:
            raise RapidError("ERR_ARGVALUE", f"unknown operator {op}")
        if not math.isfinite(r) or abs(r) > NUM_MAX:
            raise RapidError("ERR_OVERFLOW", f"{V.format_num(a)} {op} {V.format_num(b)} is beyond RAPID's num range")
        return r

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
            elif key == "cond":
                out[key] = None
                self.lazy["cond"] = (a.expr, frame)
            elif p.access in ("var", "inout"):
                if not isinstance(a.expr, ast.Ref):
                    raise RapidError("ERR_ARGNOTVAR", f"{sig.name}: the argument {p.name} must be a variable")
                out[key] = self._place(a.expr, frame)
            else:
                v = self.eval(a.expr, frame) if a.expr is not None else None
                out[key] = self._coerce(v, p.type) if p.type != "anytype" else v
        return out

    def _prefetch(self, e, fr: _Frame):
        """Run the user FUNCs an expression calls, children first and left to right, as the statement's steps
        (generators: such a FUNC may move the robot or wait, as abb_motion_program_exec's do [code]); `eval` then
        takes their values from ``fr.fetched``. Both operands of AND and OR are evaluated, as `_binop` does."""
        if isinstance(e, ast.Call):
            for a in e.args:
                if a.expr is not None and _has_ucall(a.expr, None):
                    yield from self._prefetch(a.expr, fr)
            if e.key in self.routines:
                r, m = self.routines[e.key]
                if r.kind != "func":
                    raise RapidError("ERR_CALLPROC", f"{r.name} is a {r.kind.upper()}, not a FUNC")
                gen = self._call(r, m, e.args, fr, e)
                ticks = 0  # statements without a wait, in thousands: an endless loop is stopped as in eval
                try:
                    w = next(gen)
                    while True:
                        if isinstance(w, _Slice):
                            yield w
                        elif isinstance(w, _Tick):  # statements without a wait run at once, as in an expression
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
                except _Propagate as p:
                    raise p.err from None
                if fr.fetched is None:
                    fr.fetched = {}
                fr.fetched[id(e)] = v
        elif isinstance(e, ast.BinOp):
            for x in (e.left, e.right):
                if _has_ucall(x, None):
                    yield from self._prefetch(x, fr)
        elif isinstance(e, ast.UnOp):
            yield from self._prefetch(e.operand, fr)
        elif isinstance(e, ast.Aggregate):
            for x in e.items:
                if _has_ucall(x, None):
                    yield from self._prefetch(x, fr)

    def _call_function(self, e: ast.Call, frame):
        k = e.key
        if frame.fetched and id(e) in frame.fetched:
            return frame.fetched.pop(id(e))
        if k == "present":
            if len(e.args) != 1 or not isinstance(e.args[0].expr, ast.Ref):
                raise RapidError("ERR_ARGNAME", "Present needs one optional parameter")
            return e.args[0].expr.key in frame.args_present
        if k in self.routines:
            r, m = self.routines[k]
            if r.kind != "func":
                raise RapidError("ERR_CALLPROC", f"{r.name} is a PROC, not a FUNC")
            gen = self._call(r, m, e.args, frame, e)
            ticks = 0
            self.in_expr += 1
            try:
                while True:
                    w = next(gen)
                    if isinstance(w, _Slice):
                        continue
                    if isinstance(w, _Tick):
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
            except _Propagate as p:
                raise p.err from None
            finally:
                self.in_expr -= 1
        sig = BUILTINS.get(k)
        if sig is None or sig.kind != "func":
            raise RapidError("ERR_REFUNKFUN", f"{e.name} is not a function")
        try:
            v = sig.impl(self, self._bind_builtin(sig, e.args, frame, e))
        except RapidDataError as exc:
            raise _data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:  # Python's arithmetic: the program's error
            raise _value_error(sig.name, exc) from None
        if v.__class__ is float and not -NUM_MAX <= v <= NUM_MAX:  # `in_num_range`, inline on the call's path
            raise RapidError("ERR_OVERFLOW", f"{sig.name}: the result is beyond RAPID's num range")
        return v

    def _call(self, r: ast.Routine, m: ast.Module, args, caller: _Frame | None, node):
        """Run a user routine; returns its value (FUNC). Errors leave it as `_Propagate`."""
        if self.depth >= MAX_CALL_DEPTH:
            raise RapidError("ERR_STACKOVERFLOW", f"{r.name}: more than {MAX_CALL_DEPTH} routine calls deep "
                             "(recursion without end?)")
        if self.depth >= STACK_CHECK_DEPTH and _host_stack_deep():
            raise RapidError("ERR_STACKOVERFLOW", f"{r.name}: {self.depth} routine calls deep, their expressions "
                             "nested so deeply that the interpreter's own stack is nearly full (the controller's "
                             "stack is a bound too)")
        fr = _Frame(r, m)
        self._bind_user(r, args, caller, fr, node)
        for d in r.decls:
            fr.locals[d.key] = self._declare(d, fr)
        self.depth += 1
        try:
            yield from self._block(r.body, fr)
        except _Return as ret:
            if r.kind == "func":
                return self._coerce(ret.value, r.rtype)
            return None
        except _Goto as g:
            raise _Propagate(RapidError("ERR_ARGNAME", f"GOTO {g.label}: no such label in {r.name}")) from None
        finally:
            self.depth -= 1
        if r.kind == "func":
            raise _Propagate(RapidError("ERR_FNCNORET", f"FUNC {r.name} ended without RETURN"))
        return None

    def _bind_user(self, r: ast.Routine, args, caller, fr: _Frame, node):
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

    # ------------------------------------------------------------------ statements
    def _pointer(self, s, fr: _Frame) -> None:
        src = self.source_line(fr.module, s.line)
        self._at(f"{fr.module.name}/{fr.routine.name if fr.routine else '-'} line {s.line}: {src}")

    def source_line(self, m: ast.Module, line: int) -> str:
        lines = self.sources.get(m.source)
        return lines[line - 1].strip() if lines and 0 < line <= len(lines) else ""

    def _slice_over(self) -> bool:
        """On the wall clock (`slice_end` set by `controller.irc5.system.System.step`), the task's turn has spent
        its slice of the host's time (checked every 32 statements), outside a FUNC in an expression: the others have
        theirs before it goes on."""
        return not self.in_expr and time.perf_counter() > self.slice_end

    def _block(self, stmts, fr: _Frame):
        i, n = 0, len(stmts)
        while i < n:
            s = stmts[i]
            if self.pending and self.int_enabled and not self.in_trap and not self.in_expr:
                yield from self._deliver()  # traps run between instructions [doc]
            self.steps += 1  # inline (the hot path): every TICK_STATEMENTS the clock's advance; see `_slice_over`
            if self.steps >= TICK_STATEMENTS:
                self.steps = 0
                yield _Tick(self.c.now + TICK_STATEMENTS * STATEMENT_S)
            elif not self.steps & 31 and self.slice_end is not None and self._slice_over():
                yield _Slice(self.c.now)
            try:
                yield from self._stmt(s, fr)
            except _Goto as g:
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

    def _handle(self, err: RapidError, fr: _Frame):
        """The routine's ERROR handler for an error of one of its statements: "retry" or "trynext", or it
        leaves the routine (_Return / _Propagate)."""
        r = fr.routine
        num = getattr(err, "errno", None) or errno_of(err.name)
        if r is None or r.error is None or fr.in_handler:
            raise _Propagate(err)
        if r.error_numbers:
            wanted = [self.eval(x, fr) for x in r.error_numbers]
            if num not in wanted:
                raise _Propagate(err)
        fr.errno = num
        fr.handled = err
        fr.in_handler = True
        try:
            yield from self._block(r.error, fr)
        except _Retry:
            fr.retries += 1
            if fr.retries > MAX_RETRIES:
                raise _Propagate(RapidError("ERR_EXCRTYMAX", f"more than {MAX_RETRIES} RETRY for {err.name} "
                                            f"in {r.name}: {err}")) from None
            return "retry"
        except _TryNext:
            return "trynext"
        finally:
            fr.in_handler = False
        raise _Return(None)  # the handler's end: the routine returns [assumed]

    def _stmt(self, s, fr: _Frame):
        if isinstance(s, ast.Assign):
            self._pointer(s, fr)
            place = self._place(s.target, fr)
            if place.cell.storage in ("const", "in-const", "signal") or place.cell.storage == "loop":
                raise RapidError("ERR_SYM_ACCESS", f"{s.target.name} is a {place.cell.storage.upper()}: it cannot be assigned")
            if s.uc:
                yield from self._prefetch(s.expr, fr)
            v = self.eval(s.expr, fr)
            cur = place.get()
            place.set(self._coerce(v, cur.type if isinstance(cur, V.Rec) else _type_of(cur)) if not isinstance(cur, (V.ObjectValue, V.Arr)) else V.copy_value(v))
            return
        if isinstance(s, ast.ProcCall):
            self._pointer(s, fr)
            yield from self._proc_call(s, fr)
            return
        if isinstance(s, ast.If):
            for cond, body in s.branches:
                self._pointer(s, fr)
                if s.uc and _has_ucall(cond, None):
                    yield from self._prefetch(cond, fr)
                if self._bool(self.eval(cond, fr), "IF"):
                    yield from self._block(body, fr)
                    return
            if s.orelse is not None:
                yield from self._block(s.orelse, fr)
            return
        if isinstance(s, ast.While):
            while True:
                self.steps += 1
                if self.steps >= TICK_STATEMENTS:
                    self.steps = 0
                    yield _Tick(self.c.now + TICK_STATEMENTS * STATEMENT_S)
                elif not self.steps & 31 and self.slice_end is not None and self._slice_over():
                    yield _Slice(self.c.now)
                self._pointer(s, fr)
                if s.uc:
                    yield from self._prefetch(s.cond, fr)
                if not self._bool(self.eval(s.cond, fr), "WHILE"):
                    return
                yield from self._block(s.body, fr)
        if isinstance(s, ast.For):
            self._pointer(s, fr)
            a = self._num(self.eval(s.start, fr), "FROM")
            b = self._num(self.eval(s.stop, fr), "TO")
            step = self._num(self.eval(s.step, fr), "STEP") if s.step is not None else (1.0 if a <= b else -1.0)
            if step == 0:
                raise RapidError("ERR_ARGVALUE", "FOR with STEP 0 never ends")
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
            return
        if isinstance(s, ast.Test):
            self._pointer(s, fr)
            if s.uc:
                yield from self._prefetch(s.expr, fr)
            v = self.eval(s.expr, fr)
            for values, body in s.cases:
                if any(_equal(v, self.eval(x, fr)) for x in values):
                    yield from self._block(body, fr)
                    return
            if s.default is not None:
                yield from self._block(s.default, fr)
            return
        if isinstance(s, ast.Return):
            self._pointer(s, fr)
            if s.uc:
                yield from self._prefetch(s.expr, fr)
            raise _Return(self.eval(s.expr, fr) if s.expr is not None else None)
        if isinstance(s, ast.Raise):
            self._pointer(s, fr)
            if s.expr is None:
                if not fr.in_handler:
                    raise RapidError("ERR_ILLRAISE", "RAISE without a number outside an ERROR handler")
                again = fr.handled  # the error itself goes on to the caller, with its message and event code
                if again is None:
                    again = RapidError(ERR_BY_NUMBER.get(int(fr.errno), f"ERRNO {int(fr.errno)}"), "raised again")
                again.errno = fr.errno
                raise _Propagate(again)
            n = self._num(self.eval(s.expr, fr), "RAISE's error number")
            name = ERR_BY_NUMBER.get(int(n), f"ERRNO {V.format_num(n)}")
            err = RapidError(name, f"RAISE {V.format_num(n)}")
            err.errno = n
            if fr.in_handler:
                raise _Propagate(err)
            raise err
        if isinstance(s, ast.Retry):
            if not fr.in_handler:
                raise RapidError("ERR_ILLRAISE", "RETRY outside an ERROR handler")
            raise _Retry()
        if isinstance(s, ast.TryNext):
            if not fr.in_handler:
                raise RapidError("ERR_ILLRAISE", "TRYNEXT outside an ERROR handler")
            raise _TryNext()
        if isinstance(s, ast.Exit):
            raise ProgramExit("EXIT")
        if isinstance(s, ast.Goto):
            raise _Goto(s.label.lower(), s)
        if isinstance(s, ast.Label):
            return
        if isinstance(s, ast.Connect):
            self._pointer(s, fr)
            from controller.rapid.lang.interrupts import connect

            connect(self, self._place(s.target, fr), s.trap)
            return
        raise RapidError("ERR_ARGVALUE", f"cannot execute {type(s).__name__}")

    @staticmethod
    def _bool(v, what: str) -> bool:
        if not isinstance(v, bool):
            raise RapidError("ERR_ARGVALUE", f"{what} needs a bool condition, got {_type_of(v)}")
        return v

    def _proc_call(self, s: ast.ProcCall, fr: _Frame):
        k = s.key
        if s.uc:
            for a in s.args:
                if a.expr is not None and _has_ucall(a.expr, None):
                    yield from self._prefetch(a.expr, fr)
        if s.late is not None:  # %"name"%: the procedure named by the string, found now
            name = self.eval(s.late, fr)
            if not isinstance(name, str):
                raise RapidError("ERR_ARGVALUE", f"a late-bound call names its procedure with a string, got {_type_of(name)}")
            k = name.lower()
            if k not in self.routines and k not in BUILTINS:
                raise RapidError("ERR_REFUNKPRC", f"%{name!r}%: the task has no procedure {name}")
        if k in self.routines:
            r, m = self.routines[k]
            if r.kind != "proc":
                raise RapidError("ERR_CALLPROC", f"{r.name} is a {r.kind.upper()}, not a PROC")
            try:
                yield from self._call(r, m, s.args, fr, s)
            except _Propagate as p:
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
            raise _data_error(exc) from None
        except (OverflowError, ValueError, ZeroDivisionError) as exc:  # Python's arithmetic: the program's error
            raise _value_error(sig.name, exc) from None


def _value_error(name: str, exc: Exception) -> RapidError:
    """Python's arithmetic failing inside a built-in (a number too large for an integer, a math domain error)
    as the RAPID error a program's handler can take: ERR_OVERFLOW beyond the range, ERR_ARGVALERR otherwise."""
    if isinstance(exc, OverflowError):
        return RapidError("ERR_OVERFLOW", f"{name}: a value is beyond RAPID's range ({exc})")
    return RapidError("ERR_ARGVALERR", f"{name}: an argument has a value it cannot take ({str(exc)[:80]})")


def _data_error(exc) -> RapidError:
    """A `RapidDataError` of the robot's data (``"ERR_ILLQUAT: ..."``) as the RAPID error it names."""
    text = str(exc)
    name, sep, rest = text.partition(": ")
    if sep and name.startswith("ERR_") and name.isupper():
        return RapidError(name, rest)
    return RapidError("ERR_ARGVALUE", text)


def _has_ucall(e, routines) -> bool:
    """Whether an expression may call a user routine: a call of a name that is not a predefined function (the
    answer does not depend on a task's routines: a shared module's nodes serve every task). Nothing is stored on
    the nodes (an attribute added to some instances only would slow every attribute read of their class)."""
    if isinstance(e, ast.Call):
        v = e.key not in BUILTINS or any(a.expr is not None and _has_ucall(a.expr, routines) for a in e.args)
    elif isinstance(e, ast.BinOp):
        v = _has_ucall(e.left, routines) or _has_ucall(e.right, routines)
    elif isinstance(e, ast.UnOp):
        v = _has_ucall(e.operand, routines)
    elif isinstance(e, ast.Aggregate):
        v = any(_has_ucall(x, routines) for x in e.items)
    else:
        v = False
    return v


class SignalCell:
    """A configured signal named in an expression: it reads as its value (a num) and cannot be assigned."""

    __slots__ = ("sig",)
    storage = "signal"

    def __init__(self, sig):
        self.sig = sig

    @property
    def value(self) -> float:
        return self.sig.value

    @property
    def type(self) -> str:
        return "num"

    @property
    def name(self) -> str:
        return self.sig.name


def _type_of(v) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, float):
        return "num"
    if isinstance(v, str):
        return "string"
    if isinstance(v, V.Rec):
        return v.type
    if isinstance(v, list):
        return "an aggregate"
    if isinstance(v, V.ObjectValue):
        return v.type
    return type(v).__name__


def _equal(a, b) -> bool:
    if isinstance(a, V.Rec) and isinstance(b, list):
        b = V.Rec(a.type, b) if len(b) == len(a.values) else b
    if isinstance(a, V.Rec) and isinstance(b, V.Rec):
        return a.type == b.type and len(a.values) == len(b.values) and all(_equal(x, y) for x, y in zip(a.values, b.values))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if type(a) is not type(b):
        raise RapidError("ERR_ARGVALUE", f"comparing a {_type_of(a)} with a {_type_of(b)}")
    return a == b


def _orient_product(a, b):
    """``a * b``: the rotation b, then a (the quaternions' product), normalised, q1 >= 0."""
    from controller.rapid.lang.strings import _orient, _quat

    return _orient(_quat(a) * _quat(b))


def _pos_op(op, a, b):
    def is_pos(x):
        return isinstance(x, V.Rec) and x.type == "pos"

    if op in ("+", "-") and is_pos(a) and is_pos(b):
        return V.Rec("pos", [x + y if op == "+" else x - y for x, y in zip(a.values, b.values)])
    if op == "*" and is_pos(a) and isinstance(b, float):
        return V.Rec("pos", [x * b for x in a.values])
    if op == "*" and isinstance(a, float) and is_pos(b):
        return V.Rec("pos", [a * y for y in b.values])
    if op == "*" and is_pos(a) and is_pos(b):  # the vector product [doc: RAPID's pos * pos]
        x1, y1, z1 = a.values
        x2, y2, z2 = b.values
        return V.Rec("pos", [y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2])
    if op == "*" and all(isinstance(x, V.Rec) and x.type == "orient" for x in (a, b)):
        return _orient_product(a, b)  # linking of rotations [doc: RAPID's orient * orient]
    raise RapidError("ERR_ARGVALUE", f"{op} is not defined for {_type_of(a)} and {_type_of(b)}")
