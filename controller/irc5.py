"""Controller room: the emulated ABB IRC5 — a small RAPID controller API, the thesis's program, both clocks.

The program (`thesis_main`) is a generator written against `IRC5`'s API, one call per RAPID instruction
(``move_j``, ``move_l``, ``crobt``, ``is_file``, ``remove_file``, ``copy_file``, ``open``, ``read_str``,
``str_to_val``, ``close``, ``wait_time``): blocking instructions are ``yield from`` calls that yield
`Wait` requests, so a driver decides what time is. `run_simpy` drives it in a SimPy environment
(simulated time), `run_wall` on the wall clock; a RAPID interpreter could drive the same API.

Semantics (reference sections 1-3): an unhandled error stops the program, logs an event and leaves the
program pointer on the faulty instruction; ``StrToVal`` leaves its variable unchanged on failure (a
warning event, counted); ``CopyFile`` onto an existing semaphoreB raises ERR_FILEEXIST; ``ReadStr`` reads
up to a delimiter or a line feed, at most 80 characters, and returns ``EOF`` at the end of the file;
``CRobT`` reads the measured state without waiting for standstill. Motion is `controller.motion`.

The thesis's program as printed would not load (``\\delim=``, ``pActual``/``pCurrent``); `thesis_main`
runs it as intended. ``strict=True`` is the variant that validates the frame with the protocol's parser
(`controller.link.parse_frame`) and checks the parse flags (reading with ``\\RemoveCR``), skipping a bad
frame without moving, with an event that names the problem; it also handles a buffer that cannot be
opened. Both variants stop on ERR_FILEEXIST.
"""

from __future__ import annotations

import logging
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller.errors import ConfigurationError, ControllerError, JointLimitError, KinematicsError, OutsideReachError
from controller.kinematics import Kinematics
from controller.link import (
    MAX_FRAME_BYTES,
    FrameError,
    LinkNames,
    UnsafeFile,
    copy_exclusive,
    is_plain_name,
    parse_frame,
    read_bounded,
)
from controller.motion import MotionError, MotionPlanner, MotionProfile
from controller.rapid import (
    TOOL0,
    RobTarget,
    SpeedData,
    WobjData,
    ZoneData,
    offs,
    speed,
    thesis_phome,
    thesis_wobj_camera,
    zone,
)

log = logging.getLogger(__name__)

#: Where the emulated robot stands when the controller starts: the calibration pose with axis 5 at 30 deg
#: (the calibration pose itself is a wrist singularity, through which no MoveL can start).
START_JOINTS = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 6, 0.0])
#: RAPID's ReadStr returns at most this many characters per call.
READSTR_MAX = 80
EOF = "EOF"

# Event codes. [reference]: 50050, 50027, 50080, 50024 (reference section 3, "likely").
# [ABB, likely]: 10010/10011 motors off/on, 10002 program pointer reset, 40xxx execution errors.
# [twin]: 9xxxx — events of the emulation that have no ABB number.
EV_MOTORS_OFF = 10010
EV_MOTORS_ON = 10011
EV_PROGRAM_START = 10002
EV_EXECUTION_ERROR = 40000
EV_OUTSIDE_REACH = 50050
EV_JOINT_OUT_OF_RANGE = 50027
EV_NOT_COMPATIBLE = 50080
EV_CORNER_PATH = 50024
EV_STRTOVAL_FAILED = 90001
EV_FRAME_SKIPPED = 90002
EV_WORLD_ZONE = 90003
EV_PROGRAM_STOPPED = 90004


@dataclass(frozen=True)
class Event:
    seq: int
    t: float
    code: int
    title: str
    description: str
    severity: str = "info"  # info, warning, error

    def line(self) -> str:
        return f"{self.seq:6d} {self.t:10.4f} {self.severity:7s} {self.code:5d} {self.title}: {self.description}"


@dataclass
class EventLog:
    events: list[Event] = field(default_factory=list)
    path: Path | None = None  # appended to as events come, when given

    def add(self, t: float, code: int, title: str, description: str, severity: str = "info") -> Event:
        ev = Event(len(self.events) + 1, t, code, title, description, severity)
        self.events.append(ev)
        (log.warning if severity != "info" else log.info)("%s", ev.line())
        if self.path is not None:
            with open(self.path, "a", encoding="utf-8") as fh:
                fh.write(ev.line() + "\n")
        return ev

    def codes(self) -> list[int]:
        return [e.code for e in self.events]

    def count(self, code: int) -> int:
        return sum(1 for e in self.events if e.code == code)


class RapidError(ControllerError):
    """A RAPID run-time error (ERR_FILEACC, ERR_FILEEXIST, ERR_FILEOPEN, ERR_OUTSIDE_REACH, ...)."""

    def __init__(self, name: str, message: str, code: int = EV_EXECUTION_ERROR):
        super().__init__(f"{name}: {message}")
        self.name = name
        self.code = code


@dataclass(frozen=True)
class Wait:
    """A blocking instruction's request to its driver: resume at absolute time ``until`` (s)."""

    until: float


@dataclass(frozen=True)
class WorldZone:
    """A box (mm, in the base) the TCP must stay in; a target outside it is refused."""

    lo_mm: tuple[float, float, float] = (-1200.0, -1200.0, -100.0)  # twin default: the cell around the robot
    hi_mm: tuple[float, float, float] = (1200.0, 1200.0, 1300.0)

    def contains(self, p_m: np.ndarray) -> bool:
        p = np.asarray(p_m) * 1000.0
        return bool(np.all(p >= self.lo_mm) and np.all(p <= self.hi_mm))


class IODev:
    """An open file: a bounded prefix of its bytes as ISO-8859-1 text (RAPID's strings) and a read position."""

    def __init__(self, text: str, size: int):
        self.text = text
        self.size = size  # the file's size in bytes (the text holds at most MAX_FRAME_BYTES of them)
        self.pos = 0


_RAPID_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
#: RAPID's num is a 32-bit float: a literal beyond this does not convert.
NUM_MAX = 3.4028234663852886e38


class IRC5:
    """The emulated controller: RAPID API, event log, supervision, motion; time comes from a driver."""

    def __init__(self, directory: Path | str, kin: Kinematics | None = None, q0: np.ndarray | None = None,
                 names: LinkNames | None = None, strict: bool = False, wobj: WobjData | None = None,
                 world_zone: WorldZone | None = None, profile: MotionProfile | None = None,
                 event_file: Path | str | None = None, feedback: str | None = None):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise ControllerError(f"controller directory {self.dir} does not exist")
        self.kin = kin or Kinematics()
        self.names = names or LinkNames()
        self.strict = strict
        # the absolute-target mode's feedback file (off by default: the thesis's protocol is unchanged)
        self.feedback = feedback
        self.wobj = wobj or thesis_wobj_camera()
        self.world_zone = world_zone or WorldZone()
        self.events = EventLog(path=Path(event_file) if event_file else None)
        q0 = START_JOINTS if q0 is None else np.asarray(q0, dtype=float)
        self.planner = MotionPlanner(self.kin, q0, 0.0, profile)
        self.now = 0.0  # set by the driver before each resumption
        self.measure = lambda: self.planner.sample(self.now)[0]  # measured joints: ideal servo unless replaced
        self.program_pointer = "main"
        self.running = False
        self.motors_on = False
        self.fault: RapidError | None = None
        self.counters = {"frames": 0, "moves": 0, "strtoval_failed": 0, "frames_skipped": 0}
        self.received: list[str] = []  # the buffer's text of every frame read, in order
        # what CRobT's "where the robot is now" dropped of the previous move: the previous target minus the
        # position CRobT read, summed (mm, work object); the relative-vector design loses this
        self.crobt_shortfall_mm = np.zeros(3)
        self._last_target: RobTarget | None = None

    # ------------------------------------------------------------------ state
    def q_ref(self, t: float) -> np.ndarray:
        return self.planner.sample(t)[0]

    def bootstrap(self) -> None:
        """Prepare the directory as `controller.link.Consumer.start` documents (Copy.txt, first semaphoreB)."""
        from controller.link import Consumer

        Consumer(self.dir, self.names).start()

    def write_feedback(self, p: RobTarget) -> None:
        """``X:Y:Z:N`` (mm in the work object, N = frames read so far) beside the buffer, replaced atomically."""
        tmp = self._path(f".{self.feedback}.tmp")
        tmp.write_text(f"{p.trans[0]!r}:{p.trans[1]!r}:{p.trans[2]!r}:{self.counters['frames']}\n")
        os.replace(tmp, self._path(self.feedback))

    def set_motors(self, on: bool) -> None:
        self.motors_on = on
        self.events.add(self.now, EV_MOTORS_ON if on else EV_MOTORS_OFF, "Motors ON state" if on else "Motors OFF state", "")

    @property
    def motion_pointer(self) -> str:
        """The movement being executed at ``now``: its index, kind and target (mm, base), or 'standstill'."""
        pl = self.planner
        if pl.idle(self.now) or not pl.segments:
            return "standstill"
        seg = pl._segment_at(self.now)
        i = pl.segments.index(seg)
        p = np.round(np.array(seg.target.translation) * 1000.0, 2).tolist()
        return f"segment {i} ({seg.kind}) toward {p} mm"

    def at(self, instruction: str) -> None:
        """Move the program pointer (for error reports)."""
        self.program_pointer = instruction

    def _path(self, name: str) -> Path:
        if not is_plain_name(name):
            raise RapidError("ERR_FILEACC", f"{name!r} is not a plain file name inside {self.dir}")
        return self.dir / name

    # ------------------------------------------------------------------ files (reference section 3)
    def is_file(self, name: str) -> bool:
        return os.path.lexists(self._path(name))

    def remove_file(self, name: str) -> None:
        try:
            os.remove(self._path(name))
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"RemoveFile {name}: {exc.strerror}") from exc

    def copy_file(self, src: str, dst: str) -> None:
        try:
            copy_exclusive(self._path(src), self._path(dst))
        except FileExistsError as exc:
            raise RapidError("ERR_FILEEXIST", f"CopyFile: {dst} already exists") from exc
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"CopyFile: cannot read {src}: {exc.strerror}") from exc

    def open(self, name: str) -> IODev:
        """``Open ... \\Read``: never through a symlink, and at most `MAX_FRAME_BYTES` are read.

        Three ReadStr calls consume at most 3 x 81 bytes, so the bound changes nothing the program sees.
        """
        try:
            raw, size = read_bounded(self._path(name), MAX_FRAME_BYTES)
        except UnsafeFile as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc} (symbolic links are refused)") from exc
        except OSError as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc.strerror}") from exc
        return IODev(raw[:MAX_FRAME_BYTES].decode("latin-1"), size)

    @staticmethod
    def read_str(dev: IODev, delim: str = ":", remove_cr: bool = False) -> str:
        """``ReadStr(dev \\Delim:=":" [\\RemoveCR])``."""
        if dev.pos >= len(dev.text):
            return EOF
        out = []
        while dev.pos < len(dev.text) and len(out) < READSTR_MAX:
            ch = dev.text[dev.pos]
            dev.pos += 1
            if ch == "\n" or ch in delim:
                break
            out.append(ch)
        s = "".join(out)
        if remove_cr and s.endswith("\r"):
            s = s[:-1]
        return s

    def str_to_val(self, s: str, old: float) -> tuple[bool, float]:
        """``ok := StrToVal(s, val)``: (True, value) on success; (False, old) otherwise (val unchanged)."""
        if _RAPID_NUM.fullmatch(s):
            v = float(s)
            if math.isfinite(v) and abs(v) <= NUM_MAX:
                return True, v
        self.counters["strtoval_failed"] += 1
        self.events.add(self.now, EV_STRTOVAL_FAILED, "StrToVal failed",
                        f"{s[:30]!r} is not a num; the variable keeps {old!r}", "warning")
        return False, old

    # ------------------------------------------------------------------ robot
    def crobt(self, wobj: WobjData | None = None) -> RobTarget:
        """``CRobT(\\Tool:=tool0 \\WObj:=wobj)``: the measured TCP, robconf from the current axes."""
        q = self.measure()
        return (wobj or self.wobj).from_base(self.kin.forward(q), self.kin.confdata(q))

    def wait_time(self, seconds: float):
        yield Wait(self.now + max(0.0, float(seconds)))

    def move_j(self, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None = None):
        yield from self._move("joint", target, spd, zn, wobj)

    def move_l(self, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None = None):
        yield from self._move("linear", target, spd, zn, wobj)

    def _move(self, kind: str, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None):
        if not self.motors_on:
            raise RapidError("ERR_MOTIONSUP", "motors are off")
        T = (wobj or self.wobj).to_base(target) * TOOL0.tframe.to_se3()
        if not self.world_zone.contains(np.array(T.translation)):
            raise RapidError("ERR_WORLDZONE", f"target {np.round(np.array(T.translation) * 1000, 1).tolist()} mm "
                             f"is outside the world zone {self.world_zone}", EV_WORLD_ZONE)
        q_now = self.planner.sample(self.now)[0]
        try:
            sol = self.kin.solve(T, q_now, conf=target.robconf)
        except OutsideReachError as exc:
            raise RapidError("ERR_OUTSIDE_REACH", str(exc), EV_OUTSIDE_REACH) from exc
        except JointLimitError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EV_JOINT_OUT_OF_RANGE) from exc
        except ConfigurationError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EV_NOT_COMPATIBLE) from exc
        except KinematicsError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc)) from exc
        try:
            release = self.planner.submit(kind, T, sol.q, spd, zn, self.now)
        except MotionError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EV_CORNER_PATH) from exc
        self.counters["moves"] += 1
        yield Wait(release)

    # ------------------------------------------------------------------ faults
    def handle_fault(self, err: RapidError) -> None:
        """An unhandled error: stop the robot smoothly, log, leave the program pointer where it is."""
        self.fault = err
        self.running = False
        self.planner.stop(self.now)
        self.events.add(self.now, err.code, err.name, f"{err} (at {self.program_pointer})", "error")
        self.events.add(self.now, EV_PROGRAM_STOPPED, "Program stopped", f"program pointer at {self.program_pointer}",
                        "error")


# ---------------------------------------------------------------------- the thesis's program
def thesis_main(c: IRC5, home: RobTarget | None = None, spd: SpeedData | None = None, zn: ZoneData | None = None):
    """Appendix B's PROC main, as intended (``pCurrent := CRobT(...)``). ``c.strict`` selects the variant."""
    n = c.names
    home = home or thesis_phome()
    spd = spd or speed("v100")
    zn = zn or zone("z5")
    c.at("MoveL pHome, v100, fine, tool0 \\WObj:=Wobj_camera")
    yield from c.move_l(home, speed("v100"), zone("fine"))
    X = Y = Z = 0.0
    while True:
        update = 0
        ok = (True, True, True)
        while update == 0:
            c.at(f"IsFile {n.semaphore_a}")
            if not c.is_file(n.semaphore_a):
                c.at("WaitTime 0.01")
                yield from c.wait_time(0.01)
                continue
            c.at(f"RemoveFile {n.semaphore_a}")
            c.remove_file(n.semaphore_a)
            c.at(f"Open {n.buffer}")
            try:
                dev = c.open(n.buffer)
            except RapidError as err:
                if not c.strict:
                    raise
                c.events.add(c.now, EV_FRAME_SKIPPED, "Frame skipped", str(err), "warning")
                c.counters["frames_skipped"] += 1
                c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
                c.copy_file(n.copy, n.semaphore_b)
                continue
            if c.strict:
                try:
                    if dev.size > MAX_FRAME_BYTES:
                        raise FrameError(f"{n.buffer} holds {dev.size} bytes; a frame is at most {MAX_FRAME_BYTES}")
                    for i, v in enumerate(parse_frame(dev.text), start=1):
                        if abs(v) > NUM_MAX:
                            raise FrameError(f"field {i} ({v:g}) is beyond RAPID's num range (+-{NUM_MAX:.3g})")
                except FrameError as err:
                    c.received.append(dev.text)
                    c.events.add(c.now, EV_FRAME_SKIPPED, "Frame skipped", f"{err}: the robot does not move", "warning")
                    c.counters["frames_skipped"] += 1
                    c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
                    c.copy_file(n.copy, n.semaphore_b)
                    continue
            c.received.append(dev.text)
            c.at("ReadStr")
            s1 = c.read_str(dev, ":", remove_cr=c.strict)
            s2 = c.read_str(dev, ":", remove_cr=c.strict)
            s3 = c.read_str(dev, ":", remove_cr=c.strict)
            c.at("StrToVal")
            ok1, X = c.str_to_val(s1, X)
            ok2, Y = c.str_to_val(s2, Y)
            ok3, Z = c.str_to_val(s3, Z)
            ok = (ok1, ok2, ok3)
            c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
            c.copy_file(n.copy, n.semaphore_b)
            c.counters["frames"] += 1
            update = 1
        if c.strict and not all(ok):
            c.events.add(c.now, EV_FRAME_SKIPPED, "Frame skipped", f"parse flags {ok}: the robot does not move", "warning")
            c.counters["frames_skipped"] += 1
            continue
        c.at("pCurrent := CRobT(\\Tool:=tool0 \\WObj:=Wobj_camera)")
        p_current = c.crobt()
        if c._last_target is not None:
            c.crobt_shortfall_mm += np.array(c._last_target.trans) - np.array(p_current.trans)
        if c.feedback:
            c.write_feedback(p_current)
        c.at(f"MoveJ Offs(pCurrent, {X:g}, {Y:g}, {Z:g}), v100, z5, tool0 \\WObj:=Wobj_camera")
        target = offs(p_current, X, Y, Z)
        c._last_target = target
        yield from c.move_j(target, spd, zn)


# ---------------------------------------------------------------------- drivers
def step_program(c: IRC5, program, t: float):
    """Resume the program at time t until its next wait; returns the Wait, or None when it ended/faulted."""
    c.now = t
    try:
        return next(program)
    except StopIteration:
        c.running = False
        return None
    except RapidError as err:
        c.handle_fault(err)
        return None


def run_simpy(env, c: IRC5, program=None):
    """A SimPy process running the program in simulated time: ``env.process(run_simpy(env, c))``."""
    program = program if program is not None else thesis_main(c)
    c.running = True
    c.now = env.now
    if not c.motors_on:
        c.set_motors(True)
    c.events.add(env.now, EV_PROGRAM_START, "Program started", f"strict={c.strict}, directory {c.dir}")
    while True:
        w = step_program(c, program, env.now)
        if w is None:
            return
        yield env.timeout(max(0.0, w.until - env.now))


def run_wall(c: IRC5, seconds: float | None = None, clock=None, program=None) -> None:
    """Run the program on the wall clock for ``seconds`` (None: until it ends or faults)."""
    from controller.link import WallClock

    clock = clock or WallClock()
    program = program if program is not None else thesis_main(c)
    t0 = clock.now()
    c.running = True
    c.now = 0.0
    if not c.motors_on:
        c.set_motors(True)
    c.events.add(0.0, EV_PROGRAM_START, "Program started", f"strict={c.strict}, directory {c.dir}")
    while True:
        w = step_program(c, program, clock.now() - t0)
        if w is None:
            return
        if seconds is not None and w.until >= seconds:
            c.now = seconds
            c.running = False
            return
        delay = w.until - (clock.now() - t0)
        if delay > 0:
            clock.sleep(delay)


__all__ = [
    "EOF", "Event", "EventLog", "IODev", "IRC5", "RapidError", "Wait", "WorldZone",
    "run_simpy", "run_wall", "step_program", "thesis_main",
]
