"""Controller room: the emulated IRC5's API a RAPID program calls — motion, CRobT, waits, supervision, faults."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.errors import (
    ConfigurationError,
    ControllerError,
    JointLimitError,
    KinematicsError,
    OutsideReachError,
)
from controller.irc5.events import EventCode, EventLog
from controller.irc5.files import EOF, READSTR_MAX, IODev
from controller.kinematics import Kinematics
from controller.motion import MotionError, MotionPlanner, MotionProfile
from controller.rapid import (
    TOOL0,
    RobTarget,
    SpeedData,
    WobjData,
    ZoneData,
)
from controller.transport.files import (
    MAX_FRAME_BYTES,
    LinkNames,
    UnsafeFile,
    copy_exclusive,
    is_plain_name,
    read_bounded,
)

#: Where the emulated robot stands when the controller starts: the calibration pose with axis 5 at 30 deg
#: (the calibration pose itself is a wrist singularity, through which no MoveL can start).
START_JOINTS = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 6, 0.0])


class RapidError(ControllerError):
    """A RAPID run-time error (ERR_FILEACC, ERR_FILEEXIST, ERR_FILEOPEN, ERR_OUTSIDE_REACH, ...)."""

    def __init__(self, name: str, message: str, code: int = EventCode.EXECUTION_ERROR):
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
        if wobj is None:  # the thesis's Wobj_camera (imported here: programs import this module)
            from controller.programs.thesis_data import thesis_wobj_camera

            wobj = thesis_wobj_camera()
        self.wobj = wobj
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
        from controller.transport.files import Consumer

        Consumer(self.dir, self.names).start()

    def write_feedback(self, p: RobTarget) -> None:
        """``X:Y:Z:N`` (mm in the work object, N = frames read so far) beside the buffer, replaced atomically."""
        tmp = self._path(f".{self.feedback}.tmp")
        tmp.write_text(f"{p.trans[0]!r}:{p.trans[1]!r}:{p.trans[2]!r}:{self.counters['frames']}\n")
        os.replace(tmp, self._path(self.feedback))

    def set_motors(self, on: bool) -> None:
        self.motors_on = on
        self.events.add(self.now, EventCode.MOTORS_ON if on else EventCode.MOTORS_OFF, "Motors ON state" if on else "Motors OFF state", "")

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
        self.events.add(self.now, EventCode.STRTOVAL_FAILED, "StrToVal failed",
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
                             f"is outside the world zone {self.world_zone}", EventCode.WORLD_ZONE)
        q_now = self.planner.sample(self.now)[0]
        try:
            sol = self.kin.solve(T, q_now, conf=target.robconf)
        except OutsideReachError as exc:
            raise RapidError("ERR_OUTSIDE_REACH", str(exc), EventCode.OUTSIDE_REACH) from exc
        except JointLimitError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.JOINT_OUT_OF_RANGE) from exc
        except ConfigurationError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.NOT_COMPATIBLE) from exc
        except KinematicsError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc)) from exc
        try:
            release = self.planner.submit(kind, T, sol.q, spd, zn, self.now)
        except MotionError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.CORNER_PATH) from exc
        self.counters["moves"] += 1
        yield Wait(release)

    # ------------------------------------------------------------------ faults
    def handle_fault(self, err: RapidError) -> None:
        """An unhandled error: stop the robot smoothly, log, leave the program pointer where it is."""
        self.fault = err
        self.running = False
        self.planner.stop(self.now)
        self.events.add(self.now, err.code, err.name, f"{err} (at {self.program_pointer})", "error")
        self.events.add(self.now, EventCode.PROGRAM_STOPPED, "Program stopped", f"program pointer at {self.program_pointer}",
                        "error")
