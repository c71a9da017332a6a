"""Controller room: a controller built from a system folder, as RobotStudio would have it — the tasks of
``SYS.cfg`` (``CAB_TASKS``, ``CAB_TASK_MODULES``), the signals of ``EIO.cfg`` (``EIO_SIGNAL``, ``SYSSIG_OUT``),
the modules in ``HOME:`` — and the scheduler that steps its tasks on the controller's clock.

The folder: ``SYS.cfg`` and ``EIO.cfg`` in it, or in its ``config_params/``, ``SYSPAR/`` or ``config/``; its
modules in ``HOME/`` when there is one, else in the folder itself (the layout of abb_motion_program_exec's
``robot/`` folder and of a RobotStudio backup both load). ``RAMDISK:`` and ``TEMP:`` are folders of their own,
empty when the controller starts (a RAM disk does not survive a restart).

Tasks [doc: the kernel facts, section 2]: each has its program pointer and its data; PERS of one name are one
datum for all tasks; a ``-Shared`` module is loaded into every task. Types: NORMAL tasks are started and
stopped by the user (RWS ``start``/``stop``), with the cycle "once" or "forever"; STATIC and SEMISTATIC ones
run from the controller's start and are not stopped by ``stop``. A task with no ``-Type`` is SEMISTATIC
[assumed: RobotStudio's default; abb_motion_program_exec's logger and error_reporter only work so]. One task is
the motion task (``-MotionTask``). The scheduler resumes every task whose wait is over, or that has an
interrupt to serve, in the order of SYS.cfg, until none can go on at this moment (round robin).
"""

from __future__ import annotations

import math
import os
import time

from dataclasses import dataclass, field
from pathlib import Path

from controller.irc5.cfg import CfgFile, Instance
from controller.irc5.controller import IRC5, RapidError, Wait
from controller.irc5.events import EventCode
from controller.irc5.io import ACCESS, GROUP_BITS_MAX, SIGNAL_KINDS, IOSystem, Signal
from controller.rapid.lang.parser import Diagnostic, LoadError

TASK_TYPES = ("NORMAL", "STATIC", "SEMISTATIC")
DEFAULT_TASK_TYPE = "SEMISTATIC"
RMQ_TYPES = ("None", "Internal", "Remote")
CFG_FOLDERS = ("", "config_params", "SYSPAR", "config")
#: the configuration topics read beside SYS.cfg and EIO.cfg when the folder has them (for ReadCfgData)
OPTIONAL_TOPICS = ("MOC", "PROC", "SIO", "MMC")
#: a task is resumed at most this many times at one moment (a loop of zero waits cannot hold the clock)
MAX_PASSES = 1000
#: on the wall clock: a task's turn lasts at most this long on the host before the others have theirs (s) ...
SLICE_S = 0.002
#: ... and a step returns after this long, its requests (RWS) and its time limit served between steps (s)
STEP_S = 0.02


@dataclass
class TaskConfig:
    name: str
    type: str = DEFAULT_TASK_TYPE
    entry: str = "main"
    motion: bool = False
    rmq_type: str = "None"
    trust: str = "None"
    modules: list = field(default_factory=list)  # paths, in the order of CAB_TASK_MODULES


@dataclass
class SystemConfig:
    folder: Path
    home: Path
    tasks: list  # [TaskConfig]
    shared: list  # paths of the -Shared modules
    signals: list  # [Signal]
    sysout: list  # [(status, signal name, arg1, arg2)]
    files: dict = field(default_factory=dict)  # what was read: name -> path
    texts: dict = field(default_factory=dict)  # module path -> its text, read through the sandbox at load
    #: the configuration's topics as read (domain -> `CfgFile`: SYS, EIO, and MOC, PROC, SIO, MMC when the folder
    #: has them), for ReadCfgData/WriteCfgData; a topic file beside them that does not parse is named in
    #: ``cfg_problems`` (domain -> message) and refused when a module reads it, not at load
    cfg: dict = field(default_factory=dict)
    cfg_problems: dict = field(default_factory=dict)
    #: the installed options (BACKINFO/system.xml's; `controller.rapid.lang.options`), None: every option the twin has
    options: frozenset | None = None

    def sources(self, paths) -> list:
        """The modules of ``paths`` as `load` takes them: ``(text, name)`` as read at load, never read again."""
        return [(self.texts[p], p.name) if p in self.texts else p for p in paths]

    def task(self, name: str) -> TaskConfig:
        for t in self.tasks:
            if t.name.upper() == name.upper():
                return t
        raise KeyError(name)


class _Sandbox:
    """A system folder opened as a sandbox: the folder the user names (taken as given, a link to it included),
    and every folder and file the controller opens inside it (``HOME/``, ``config_params/``, ``SYSPAR/``,
    ``config/``, each CFG and module file) opened relative to it without following a link, as the handshake's
    `SafeDir` does; a link, or anything but a regular file or folder, is refused at load by name, and no
    message quotes what such an entry leads to."""

    def __init__(self, folder: Path, diags: list):
        from controller.transport.safedir import LinkError, SafeDir

        try:
            self.root = SafeDir(folder, what="system folder")
        except LinkError as exc:
            raise LoadError([Diagnostic(str(folder), 0, 0, f"{exc}: give a system folder (SYS.cfg, EIO.cfg, HOME/)")]) from None
        self.folder, self.diags = folder, diags
        self.subs: dict[str, object] = {"": self.root}

    def sub(self, name: str):
        """The folder ``name`` of the system folder (a SafeDir), None when missing or refused (refusal noted)."""
        from controller.transport.safedir import LinkError

        if name not in self.subs:
            try:
                self.subs[name] = self.root.sub(name, what=f"the system folder's {name}/:")
            except LinkError as exc:
                self.diags.append(Diagnostic(str(self.folder / name), 0, 0, str(exc)))
                self.subs[name] = None
        return self.subs[name]

    def find(self, name: str):
        """``(SafeDir, name)`` of the first folder of `CFG_FOLDERS` that holds an entry ``name``, or None."""
        for sub in CFG_FOLDERS:
            sd = self.sub(sub)
            if sd is not None and sd.exists(name):
                return sd, name
        return None

    def read(self, where, limit: int) -> tuple[str, Path]:
        """The text (ISO-8859-1) of a regular file of the sandbox, read with a bound; `LoadError` naming it
        (a link, a FIFO, a file over ``limit``) without a word of what it holds or leads to."""
        from controller.transport.safedir import LinkError

        sd, name = where
        path = sd.path / name
        try:
            raw = sd.read_limited(name, limit)
        except FileNotFoundError:
            raise LoadError([Diagnostic(str(path), 0, 0, "no such file")]) from None
        except LinkError as exc:
            raise LoadError([Diagnostic(str(path), 0, 0, f"{exc}; nothing outside the system folder is read")]) from None
        except OSError as exc:
            raise LoadError([Diagnostic(str(path), 0, 0, f"cannot read it: {exc.strerror}")]) from None
        return raw.decode("latin-1"), path

    def close(self) -> None:
        for sd in self.subs.values():
            if sd is not None:
                sd.close()


def _read_cfg(box: _Sandbox, where) -> CfgFile:
    from controller.irc5.cfg import MAX_CFG_BYTES, parse_cfg

    text, path = box.read(where, MAX_CFG_BYTES)
    return parse_cfg(text, path.name)


def _map_width(dm: str) -> int | None:
    """How many bits a ``-DeviceMap`` such as ``"0-7"`` or ``"0-3,8-11"`` maps, counted without building
    anything of that size; None when it is not of that form (the group then keeps 32 bits, as before)."""
    total = 0
    for part in dm.split(","):
        a, sep, b = part.strip().partition("-")
        if not a.isdigit() or (sep and not b.isdigit()):
            return None
        if len(a) > 9 or len(b) > 9:  # a bit number beyond any device's: far wider than a group can be
            return 10 ** 9
        total += abs(int(b) - int(a)) + 1 if sep else 1
    return total


def _err(cfg: CfgFile, inst: Instance, message: str) -> Diagnostic:
    return Diagnostic(cfg.file, inst.line, 1, message)


def _str_attr(cfg, inst, name, diags, required=False, choices=None, default=None):
    v = inst.get(name)
    if v is None:
        if required:
            diags.append(_err(cfg, inst, f"-{name} is missing: give it as -{name} \"...\""))
        return default
    if not isinstance(v, str):
        diags.append(_err(cfg, inst, f"-{name} is a quoted string, got {v!r}"))
        return default
    if choices is not None:
        match = next((c for c in choices if c.lower() == v.lower()), None)
        if match is None:
            diags.append(_err(cfg, inst, f"-{name} \"{v}\" is not one of {', '.join(choices)}"))
            return default
        return match
    return v


def _module_path(box: _Sandbox, home, spec: str, cfg, inst, diags) -> Path | None:
    """``HOME:/x.mod`` (or ``HOME:x.mod``) as a regular file of the HOME folder (never a link); other devices
    are refused."""
    from controller.transport.safedir import LinkError

    dev, sep, rest = spec.partition(":")
    if not sep or dev.upper() != "HOME":
        diags.append(_err(cfg, inst, f"-File \"{spec}\": the twin loads modules from HOME: only (HOME:/name.mod)"))
        return None
    rest = rest.lstrip("/")
    if not rest or "/" in rest or "\\" in rest or rest.startswith(".") or "\x00" in rest:
        diags.append(_err(cfg, inst, f"-File \"{spec}\": a module is a plain file name in HOME:"))
        return None
    try:
        found = home is not None and home.check_regular(rest)
    except LinkError as exc:
        diags.append(_err(cfg, inst, f"-File \"{spec}\": {exc}"))
        return None
    if not found:
        diags.append(_err(cfg, inst, f"-File \"{spec}\": there is no {rest} in HOME: ({box.folder / 'HOME'})"))
        return None
    return home.path / rest


def load_system(folder: Path | str) -> SystemConfig:
    """The system of ``folder``: its tasks, modules and signals, or a `LoadError` with every problem found."""
    folder = Path(folder)
    diags: list[Diagnostic] = []
    box = _Sandbox(folder, diags)
    try:
        cfg = _load_system(box, folder, diags)
    finally:
        box.close()
    return cfg


def _load_system(box: _Sandbox, folder: Path, diags: list) -> SystemConfig:
    has_home = box.root.lstat_or_none("HOME") is not None
    home_sd = box.sub("HOME") if has_home else box.root
    if has_home and home_sd is None:
        raise LoadError(diags)  # HOME/ is a link or not a folder: named, and nothing in it is touched
    real = Path(os.path.realpath(folder))  # the folder as the user named it; inside it, nothing is followed
    home = real / "HOME" if has_home else real
    sys_at, eio_at = box.find("SYS.cfg"), box.find("EIO.cfg")
    if sys_at is None:
        diags.append(Diagnostic(str(folder), 0, 0, "no SYS.cfg in the folder (nor in config_params/, SYSPAR/): "
                                "the tasks and their modules are configured there"))
        raise LoadError(diags)
    sys_path = sys_at[0].path / sys_at[1]
    sys_cfg = _read_cfg(box, sys_at)
    if sys_cfg.domain != "SYS":
        diags.append(Diagnostic(sys_cfg.file, 1, 1, f"the header says {sys_cfg.domain}; SYS.cfg is SYS:CFG_1.0:..."))
    tasks: list[TaskConfig] = []
    for inst in sys_cfg.instances("CAB_TASKS"):
        name = _str_attr(sys_cfg, inst, "Name", diags, required=True)
        if name is None:
            continue
        if any(t.name.upper() == name.upper() for t in tasks):
            diags.append(_err(sys_cfg, inst, f"task {name} is configured twice"))
            continue
        t = TaskConfig(name)
        t.type = _str_attr(sys_cfg, inst, "Type", diags, choices=TASK_TYPES, default=DEFAULT_TASK_TYPE)
        t.entry = _str_attr(sys_cfg, inst, "Entry", diags, default="main")
        t.motion = inst.get("MotionTask") is True
        t.rmq_type = _str_attr(sys_cfg, inst, "RmqType", diags, choices=RMQ_TYPES, default="None")
        t.trust = _str_attr(sys_cfg, inst, "TrustLevel", diags, default="None")
        tasks.append(t)
    if not tasks:
        diags.append(Diagnostic(sys_cfg.file, 1, 1, "CAB_TASKS configures no task"))
    motion = [t for t in tasks if t.motion]
    if len(motion) > 1:
        diags.append(Diagnostic(sys_cfg.file, 1, 1, f"tasks {', '.join(t.name for t in motion)} are all -MotionTask: "
                                "the twin has one robot, moved by one task (MultiMove is not emulated)"))
    shared: list[Path] = []
    for inst in sys_cfg.instances("CAB_TASK_MODULES"):
        spec = _str_attr(sys_cfg, inst, "File", diags, required=True)
        if spec is None:
            continue
        p = _module_path(box, home_sd, spec, sys_cfg, inst, diags)
        if p is None:
            continue
        if inst.get("Shared") is True:
            shared.append(p)
        elif inst.get("AllTask") is True or inst.get("AllMotionTask") is True:
            for t in tasks:
                if inst.get("AllTask") is True or t.motion:
                    t.modules.append(p)
        else:
            tname = _str_attr(sys_cfg, inst, "Task", diags, required=True)
            t = next((x for x in tasks if tname and x.name.upper() == tname.upper()), None)
            if tname and t is None:
                diags.append(_err(sys_cfg, inst, f"-Task \"{tname}\" is not a task of CAB_TASKS "
                                  f"({', '.join(x.name for x in tasks)})"))
            elif t is not None:
                t.modules.append(p)
    signals: list[Signal] = []
    sysout: list = []
    files = {"SYS.cfg": sys_path}
    if eio_at is not None:
        files["EIO.cfg"] = eio_at[0].path / eio_at[1]
        eio = _read_cfg(box, eio_at)
        if eio.domain != "EIO":
            diags.append(Diagnostic(eio.file, 1, 1, f"the header says {eio.domain}; EIO.cfg is EIO:CFG_1.0:..."))
        signals, sysout = eio_signals(eio, diags)
    from controller.rapid.lang.parser import MAX_MODULE_BYTES

    texts: dict = {}
    for p in dict.fromkeys([*shared, *(m for t in tasks for m in t.modules)]):
        try:  # read now, through the sandbox: what is loaded is what was checked, never a link swapped in later
            texts[p] = box.read((home_sd, p.name), MAX_MODULE_BYTES)[0]
        except LoadError as exc:
            diags.extend(exc.diagnostics)
    topics = {"SYS": sys_cfg}
    if eio_at is not None:
        topics["EIO"] = eio
    problems: dict = {}
    for domain in OPTIONAL_TOPICS:
        at = box.find(f"{domain}.cfg")
        if at is None:
            continue
        try:
            topics[domain] = _read_cfg(box, at)
            files[f"{domain}.cfg"] = at[0].path / at[1]
        except LoadError as exc:
            d = exc.diagnostics[0]
            problems[domain] = f"{domain}.cfg line {d.line}: {d.message}"
    from controller.rapid.lang.options import MAX_SYSTEM_XML, installed, options_of_system_xml

    options = None
    backinfo = box.sub("BACKINFO")
    if backinfo is not None and backinfo.exists("system.xml"):
        try:
            options = installed(options_of_system_xml(box.read((backinfo, "system.xml"), MAX_SYSTEM_XML * 4)[0]))
            files["system.xml"] = backinfo.path / "system.xml"
        except LoadError as exc:
            diags.extend(exc.diagnostics)
    if diags:
        raise LoadError(diags)
    return SystemConfig(folder, home, tasks, shared, signals, sysout, files, texts, topics, problems, options)


def eio_signals(eio: CfgFile, diags: list) -> tuple[list, list]:
    """The signals (EIO_SIGNAL) and system outputs (SYSSIG_OUT) of an EIO.cfg, each problem a diagnostic."""
    signals: list[Signal] = []
    sysout: list = []
    seen = set()
    for inst in eio.instances("EIO_SIGNAL"):
        name = _str_attr(eio, inst, "Name", diags, required=True)
        kind = _str_attr(eio, inst, "SignalType", diags, required=True, choices=SIGNAL_KINDS)
        if name is None or kind is None:
            continue
        if name.lower() in seen:
            diags.append(_err(eio, inst, f"signal {name} is configured twice"))
            continue
        seen.add(name.lower())
        access = _str_attr(eio, inst, "Access", diags, choices=ACCESS, default="Default")
        default = inst.get("Default", 0.0)
        if not isinstance(default, float) or not math.isfinite(default):
            diags.append(_err(eio, inst, f"-Default of {name} is a finite number, got {str(default)[:40]}"))
            default = 0.0
        sig = Signal(name, kind, default, access)
        dm = inst.get("DeviceMap")
        if kind in ("GI", "GO"):
            sig.bits = GROUP_BITS_MAX
            width = _map_width(dm) if isinstance(dm, str) else None
            if width is not None and width > GROUP_BITS_MAX:
                diags.append(_err(eio, inst, f"-DeviceMap \"{dm[:40]}\" of {name} maps {'over a billion' if width >= 10 ** 9 else width} bits: a group "
                                  f"signal maps 1 to {GROUP_BITS_MAX} bits (as \"0-7\")"))
            elif width is not None:
                sig.bits = width
        for attr, slot in (("MinLog", "min_log"), ("MaxLog", "max_log")):
            v = inst.get(attr)
            if isinstance(v, float) and math.isfinite(v):
                setattr(sig, slot, v)
            elif v is not None:
                diags.append(_err(eio, inst, f"-{attr} of {name} is a finite number, got {str(v)[:40]}"))
        try:
            sig.check(default)
        except RapidError as exc:
            diags.append(_err(eio, inst, f"-Default: {exc.message}"))
            sig.default = 0.0
        signals.append(sig)
    for inst in eio.instances("SYSSIG_OUT"):
        status = _str_attr(eio, inst, "Status", diags, required=True)
        signal = _str_attr(eio, inst, "Signal", diags, required=True)
        if status is None or signal is None:
            continue
        if signal.lower() not in seen:
            diags.append(_err(eio, inst, f"SYSSIG_OUT -Signal \"{signal}\" is not an EIO_SIGNAL"))
            continue
        sysout.append((status, signal, inst.get("Arg1"), inst.get("Arg2")))
    return signals, sysout


def check_names(cfg: SystemConfig) -> dict:
    """The names the system adds to every task (its signals, the tasks' ids) for the load-time check."""
    out = {s.name.lower(): (s.rapid_type, "signal", s.name) for s in cfg.signals}
    for t in cfg.tasks:
        out[f"{t.name}id".lower()] = ("taskid", "const", f"{t.name}Id")
    return out


# ---------------------------------------------------------------------- the running controller
@dataclass
class TaskRun:
    config: TaskConfig
    task: object = None  # controller.rapid.lang.interp.Task
    gen: object = None  # its generator while it executes
    wait: Wait = Wait(0.0)  # what it waits for (its end read each time: a move's can change)
    state: str = "ready"  # ready (program pointer at the entry), running, stopped, error
    active: bool = True  # the task selection panel (RWS activate/deactivate): NORMAL tasks only
    fault: RapidError | None = None

    @property
    def normal(self) -> bool:
        return self.config.type == "NORMAL"


class System:
    """The tasks of a `SystemConfig` on one emulated IRC5 (its robot moved by the motion task)."""

    def __init__(self, cfg: SystemConfig, c: IRC5, mounts, out=None):
        from controller.rapid.lang.builtins import interrupts
        from controller.rapid.lang.interp import load
        from controller.rapid.lang.shared import Shared

        self.cfg, self.c, self.mounts, self.out = cfg, c, mounts, out
        c.cfg, c.cfg_problems = dict(cfg.cfg), dict(cfg.cfg_problems)
        self.io = IOSystem(cfg.signals)
        self.shared = Shared(self.io)
        self.cycle = "forever"
        extra = check_names(cfg)
        parsed: dict = {}
        diags: list = []
        self.programs = {}
        for t in cfg.tasks:
            try:
                self.programs[t.name] = load(cfg.sources(list(cfg.shared) + list(t.modules)), extra=extra, parsed=parsed,
                                             signals_known="EIO.cfg" in cfg.files, options=cfg.options)
            except LoadError as exc:
                diags.extend(Diagnostic(d.file, d.line, d.col, f"[task {t.name}] {d.message}") for d in exc.diagnostics)
        if diags:
            raise LoadError(diags)
        self.runs = [TaskRun(t) for t in cfg.tasks]
        c.events.listeners.append(lambda ev: interrupts.on_event(self.shared, ev))
        for r in self.runs:
            self._new_task(r)
        self.warnings = [w for p in self.programs.values() for w in (p.warnings or [])]

    def _new_task(self, r: TaskRun) -> None:
        """The task's data as loaded (its program pointer at the entry): PERS keep their values."""
        from controller.rapid.lang.interp import Task

        t = r.config
        shared = self.shared
        if t.name.upper() not in shared.tasks:
            shared.add_task(t.name, None, motion=t.motion, rmq=t.rmq_type != "None")
        # a task's interrupts, traps and VAR data start anew; what was shared (PERS, queues) stays
        r.task = Task(self.programs[t.name], self.c, self.mounts, self.out, None, shared, t.name)
        for other in self.cfg.tasks:
            r.task.predefined_cells.setdefault(f"{other.name}id".lower(), _const_cell(other.name))
        r.gen, r.state, r.fault = None, "ready", None

    # ------------------------------------------------------------------ state
    def run(self, name: str) -> TaskRun:
        for r in self.runs:
            if r.config.name.upper() == name.upper():
                return r
        raise KeyError(name)

    @property
    def executing(self) -> bool:
        """ctrlexecstate "running": a NORMAL task executes [doc: PC SDK ExecutionState]."""
        return any(r.normal and r.state == "running" for r in self.runs)

    @property
    def motion_run(self) -> TaskRun | None:
        return next((r for r in self.runs if r.config.motion), None)

    def _sysout(self) -> None:
        for status, signal, _arg1, arg2 in self.cfg.sysout:
            runs = [r for r in self.runs if arg2 is None or r.config.name.upper() == str(arg2).upper()]
            if status.lower() == "taskexecuting":
                v = 1.0 if any(r.state == "running" for r in runs) else 0.0
            elif status.lower() == "error":
                v = 1.0 if any(r.state == "error" for r in runs) else 0.0
            elif status.lower() == "cycleon":
                v = 1.0 if self.executing else 0.0
            elif status.lower() in ("motoron", "motonstate"):
                v = 1.0 if self.c.motors_on else 0.0
            else:
                continue  # other system outputs are not emulated: the signal keeps its value
            self.io.set(signal, v, by="system")

    # ------------------------------------------------------------------ control (RWS, the command line)
    def start_background(self, now: float) -> None:
        """The STATIC and SEMISTATIC tasks start with the controller."""
        for r in self.runs:
            if not r.normal and r.state in ("ready", "stopped"):
                self._start(r, now)
        self._sysout()

    def start(self, now: float, cycle: str | None = None) -> list[str]:
        """Start (or go on with) the active NORMAL tasks; the names started."""
        if cycle is not None:
            self.cycle = cycle
        started = []
        if not self.c.motors_on:
            self.c.set_motors(True)
        for r in self.runs:
            if r.normal and r.active and r.state in ("ready", "stopped"):
                self._start(r, now)
                started.append(r.config.name)
        self._sysout()
        return started

    def _start(self, r: TaskRun, now: float) -> None:
        if r.gen is None:
            r.gen = r.task.run(r.config.entry)
        r.state, r.wait = "running", Wait(now)
        self.c.events.add(now, EventCode.PROGRAM_START, "Program started", f"task {r.config.name}, "
                          f"{r.config.entry} ({r.config.type.lower()})")

    def stop(self, now: float) -> None:
        """Stop the NORMAL tasks (their program pointers stay); the robot stops on its path."""
        stopped = False
        for r in self.runs:
            if r.normal and r.state == "running":
                r.state = "stopped"
                stopped = True
        if stopped:
            self.c.planner.stop(now)
            self.c.events.add(now, EventCode.PROGRAM_STOPPED, "Program stopped", "the normal tasks stopped")
        self._sysout()

    def resetpp(self, now: float) -> None:
        """Program pointers of the NORMAL tasks to their entries (their VAR data as loaded)."""
        for r in self.runs:
            if r.normal and r.state != "running":
                if r.gen is not None:
                    r.gen.close()
                    r.task.close()
                self._new_task(r)
        self.c.fault = None
        self._sysout()

    # ------------------------------------------------------------------ the clock
    def step(self, now: float, clock=None) -> float:
        """Resume every task that can go on at ``now``; the time of the next wait's end (inf when none waits).

        On the wall clock (``clock()``: the run's seconds now), each task is resumed at the clock's reading of
        its turn, a turn is a slice of at most `SLICE_S` of the host's time (`Task.slice_end`), and the step
        returns after `STEP_S` with what is left for the next: a task that has fallen behind (a 4 ms logger
        catching up in a loop without a wait) then never holds the others past their timers and traps, and its
        clock reads advance between its turns, as on a controller whose tasks share the processor. In simulated
        time (no ``clock``) every turn of a step is at ``now`` and ends at a wait or a tick, as always."""
        c = self.c
        deadline = time.perf_counter() + STEP_S if clock is not None else None
        for _ in range(MAX_PASSES):
            progressed = False
            for r in self.runs:
                if r.state != "running" or r.gen is None:
                    continue
                if clock is not None:
                    now = max(now, clock())
                if r.wait.until > now and not r.task.ready():  # read each time: a MoveWait's end moves
                    continue
                c.now = now
                progressed = True
                if deadline is not None:
                    r.task.slice_end = time.perf_counter() + SLICE_S
                try:
                    r.wait = next(r.gen)
                except StopIteration:
                    self._cycle_end(r, now)
                except RapidError as err:
                    self._fault(r, err, now)
                except Exception as exc:  # noqa: BLE001 - a defect of the twin: the task stops, the controller goes on
                    self._fault(r, RapidError("ERR_EXECPHR", f"internal error: {type(exc).__name__}: {exc}"), now)
                finally:
                    if r.task is not None:
                        r.task.slice_end = None
            if not progressed or (deadline is not None and time.perf_counter() > deadline):
                break
        self._sysout()
        return min((r.wait.until for r in self.runs if r.state == "running" and r.gen is not None),
                   default=float("inf"))

    def _cycle_end(self, r: TaskRun, now: float) -> None:
        if r.normal and self.cycle == "once":
            r.gen = None
            r.state = "ready"
            r.task.close()
            self._new_task(r)
            self.c.events.add(now, EventCode.PROGRAM_STOPPED, "Cycle ended", f"task {r.config.name}: its entry "
                              f"{r.config.entry} returned (cycle once)")
        else:
            r.gen = r.task.run(r.config.entry)
            r.wait = Wait(now)

    def _fault(self, r: TaskRun, err: RapidError, now: float) -> None:
        r.gen = None
        r.state = "error"
        r.fault = err
        where = r.task.pointer if not r.task.is_motion else self.c.program_pointer
        if r.task.is_motion:
            self.c.fault = err
            self.c.planner.stop(now)
        self.c.events.add(now, err.code, err.name, f"task {r.config.name}: {err.message} (at {where})", "error",
                          args=(err.message, where))
        self.c.events.add(now, EventCode.PROGRAM_STOPPED, "Program stopped",
                          f"task {r.config.name}: program pointer at {where}")

    def close(self) -> None:
        for r in self.runs:
            if r.gen is not None:
                r.gen.close()
            if r.task is not None:
                r.task.close()


def _const_cell(value: str):
    from controller.rapid.lang.interp import Cell

    return Cell(value, "string", "const", value)
