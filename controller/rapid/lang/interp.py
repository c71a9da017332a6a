"""Controller room (RAPID language): the evaluator — a loaded program run as the generator the drivers step.

`load(texts)` parses and checks RAPID modules (`LoadError` with every diagnostic) into a `Program`;
`bind(program, c, ...)` binds it to an emulated controller (`controller.irc5.IRC5`), a disk (the file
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

from collections import ChainMap

from controller.irc5.controller import IRC5, RapidError
from controller.irc5.devices import Mounts, WriteDev
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import predefined_data
from controller.rapid.lang.calls import Calls
from controller.rapid.lang.evaluate import Evaluator
from controller.rapid.lang.execute import EXECUTE, Executor, Where
from controller.rapid.lang.flow import Frame, ProgramExit
from controller.rapid.lang.hooks import Hooks
from controller.rapid.lang.load import Program, load
from controller.transport.base import ProgramLink
from controller.rapid.lang.scheduler import Scheduler
from controller.rapid.lang.shared import Shared
from controller.rapid.lang.storage import Cell, LRef, SignalCell

#: what other modules import from here (the interpreter's front door)
__all__ = ["Cell", "EXECUTE", "LRef", "Mounts", "Program", "ProgramExit", "SignalCell", "Task", "WriteDev", "load"]


class _TaskState:
    """A task's interrupts and system data beyond its hot flags (`Task.pending`, `int_enabled`, ...)."""

    __slots__ = ("traps", "asleep", "trap_data", "intno_now", "error_subs", "exit_cycle",
                 "signal_subs", "timed_outputs", "sysdata", "lost")

    def __init__(self):
        self.traps: dict[float, str] = {}  # intno -> the trap's key (CONNECT)
        self.asleep: set = set()  # ISleep'd interrupt numbers
        self.trap_data = None  # the trapdata of the trap running (GetTrapData)
        self.intno_now = 0.0  # INTNO
        self.error_subs: dict[float, tuple] = {}  # IError: intno -> (domain, type, id)
        self.exit_cycle = False
        self.signal_subs: dict = {}  # ISignal*: intno -> [unsubscribe]
        self.timed_outputs: list = []  # [(t, signal, value)]: TriggIO, PulseDO, SetDO \SDelay
        self.sysdata: dict = {}  # SetSysData, GripLoad, CirPathMode
        self.lost = 0  # interrupts lost to a full queue (`controller.rapid.lang.builtins.interrupts.MAX_PENDING`)


class Task(Hooks, Scheduler, Executor, Calls, Evaluator):
    """One program bound to a controller: its data, its routines' frames, its devices and output; ``link`` is the
    transport it runs beside (`controller.transport.base.ProgramLink`, whose hooks do nothing where it carries
    nothing), ``shared`` what it shares with the other tasks of its controller (`controller.rapid.lang.shared.Shared`)."""

    StopSignal = ProgramExit

    def __init__(self, program: Program, c: IRC5, mounts: Mounts, out, link, shared=None, name: str = "T_ROB1"):
        self.program, self.c, self.mounts = program, c, mounts
        self.link = link if link is not None else ProgramLink()  # no link: every hook a no-op
        self.socket_partial = ""  # a socket frame's text received before its line feed
        self.name = name
        self.shared = shared if shared is not None else Shared()
        if name.upper() not in self.shared.tasks:
            self.shared.add_task(name, self, motion=True)
        else:
            self.shared.tasks[name.upper()] = self
        self.is_motion = self.shared.motion_task is not None and self.shared.motion_task.upper() == name.upper()
        self.where = Where(self)  # the program pointer (`Executor.pointer`)
        # interrupts (controller.rapid.lang.builtins.interrupts): the hot flags here, the rest in `irq` (a Task keeps under
        # 30 attributes: beyond, CPython's instance dicts stop sharing keys and every attribute read slows)
        self.pending: list = []  # [(intno, trapdata)], FIFO
        self.int_enabled = True  # IEnable / IDisable
        self.in_trap = False
        self.in_expr = 0  # FUNCs being evaluated in an expression: no trap runs inside one
        self.slice_end: float | None = None  # the host's time (perf_counter) when this turn ends (wall clock)
        self.timers: list = []  # [[t, intno, period or None]]: ITimer, triggers on the path
        self.irq = _TaskState()
        self.chapter_states: dict = {}  # a chapter's state class -> its instance for this task (`state`)
        self.out = out if out is not None else c.tp
        self.predefined = predefined_data()
        # constants: one cell each, read in place (a CONST is never written, and values are copied when stored)
        self.predefined_cells = {k: Cell(v, V.canonical(t), "const", k) for k, (t, v) in self.predefined.items()}
        self.records = dict(V.RECORDS)
        self.routines: dict[str, tuple[ast.Routine, ast.Module]] = {}
        self.globals: dict[str, Cell] = {}
        self.last_target = None
        self.depth = 0
        self.steps = 0  # statements since the last wait
        self.sources = program.sources or {}
        self.socket_port: int | None = None  # twin rapid run --socket-port: the port for a socket bound to port 0
        self.open_objects: list = []  # files opened for writing and sockets: closed by close()
        for m in program.modules:
            for rec in m.records:
                self.records[rec.name.lower()] = [(n.lower(), t.lower()) for t, n in rec.fields]
        # LOCAL routines and data [doc: the kernel manual's scope rules]: visible in their module, where they hide
        # a global of the same name; the task's tables hold the globals (and a LOCAL no other module names)
        local_routines: dict[int, dict] = {}
        local_data: dict[int, dict] = {}
        for m in program.modules:
            for r in m.routines:
                (local_routines.setdefault(id(m), {}) if r.local else self.routines)[r.key] = (r, m)
        for table in local_routines.values():
            for k, v in table.items():
                self.routines.setdefault(k, v)
        pers = self.shared.pers
        for m in program.modules:
            own = local_data.setdefault(id(m), {})
            routines = {**self.routines, **local_routines[id(m)]} if id(m) in local_routines else self.routines
            frame = Frame(None, m, None, ChainMap(own, self.globals) if any(d.local for d in m.data) else self.globals,
                          routines)
            for d in m.data:
                if d.storage == "pers" and d.key in pers:  # PERS shared by name with the other tasks [doc]
                    cell = pers[d.key]
                    if cell.type != V.canonical(d.type):
                        raise RapidError("ERR_SYM_ACCESS", f"PERS {d.name} is a {d.type} in task {name} and a "
                                         f"{cell.type} in another task: a persistent has one type")
                    self.globals[d.key] = cell
                    continue
                cell = self._declare(d, frame)
                (own if d.local else self.globals)[d.key] = cell
                if d.storage == "pers":
                    pers[d.key] = cell
        for table in local_data.values():
            for k, v in table.items():
                self.globals.setdefault(k, v)
        #: id(module) -> (the data, the routines) its routines see: the task's, or its LOCAL ones over them
        self.scopes = {id(m): ({**self.globals, **local_data[id(m)]} if local_data[id(m)] else self.globals,
                               {**self.routines, **local_routines[id(m)]} if id(m) in local_routines else self.routines)
                       for m in program.modules}

    def scopes_by_name(self) -> dict:
        """Module name (lower case) -> the data its routines see (the task's, its LOCAL ones over them)."""
        return {m.name.lower(): self.scopes[id(m)][0] for m in self.program.modules}

    def state(self, cls):
        """The state the chapter of ``cls`` (a `registry.ChapterState`) keeps for this task, made on first use."""
        st = self.chapter_states.get(cls)
        if st is None:
            st = self.chapter_states[cls] = cls()
        return st


def bind(program: Program, c: IRC5, mounts: Mounts | None = None, out=None, link=None, shared=None,
         name: str = "T_ROB1") -> Task:
    """``program`` (a loaded `Program`) bound to the controller ``c`` as a task: its disk ``mounts`` (none by
    default), the teach pendant's ``out`` (a list or a callable), the station's ``link``."""
    return Task(program, c, mounts or Mounts({}), out, link, shared, name)
