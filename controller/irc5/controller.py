"""Controller room: the emulated IRC5's API a RAPID program calls — motion, CRobT, waits, supervision, faults.

A program is a generator written against `IRC5`, one call per RAPID instruction (``move_j``, ``move_l``,
``crobt``, ``wait_time``, ``str_to_val``): blocking instructions are ``yield from`` calls that yield `Wait`
requests, so a driver (`controller.irc5.drivers`) decides what time is. Frames come from a transport
(`controller.transport.base.FrameSource`), not from the controller: the thesis's files are RAPID's file
instructions in `controller.irc5.files`.

Semantics (reference sections 1-3): an unhandled error stops the program, logs an event and leaves the
program pointer on the faulty instruction; ``StrToVal`` leaves its variable unchanged on failure (a
warning event, counted); ``CRobT`` reads the measured state without waiting for standstill. Motion is
`controller.motion`. The servo I/O is injected: ``measure(t)`` returns the measured joints at time t (the
ideal servo, the planner's reference, unless a world is connected).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from controller.errors import (
    ConfigurationError,
    ControllerError,
    JointLimitError,
    KinematicsError,
    OutsideReachError,
)
from controller.irc5.events import EventCode, EventLog
from controller.irc5.worldzones import WorldZones
from controller.kinematics import Kinematics
from controller.motion import MotionError, MotionPlanner, MotionProfile
from controller.numbers import NUM_MAX  # noqa: F401 - RAPID's num range, re-exported for the controller's users
from controller.rapid import (
    TOOL0,
    ToolData,
    RobTarget,
    SpeedData,
    WobjData,
    ZoneData,
)



class RapidError(ControllerError):
    """A RAPID run-time error (ERR_FILEACC, ERR_FILEEXIST, ERR_FILEOPEN, ERR_OUTSIDE_REACH, ...)."""

    def __init__(self, name: str, message: str, code: int = EventCode.EXECUTION_ERROR):
        super().__init__(f"{name}: {message}")
        self.name = name
        self.message = message
        self.code = code


@dataclass(frozen=True)
class Wait:
    """A blocking instruction's request to its driver: resume at absolute time ``until`` (s)."""

    until: float


class MoveWait(Wait):
    """A move instruction's wait: until the controller's current release of the move (`IRC5.release_at`), which
    StopMove holds (for ever) and StartMove sets anew; read each time a driver asks."""

    def __init__(self, c: "IRC5"):  # noqa: D107 - the field ``until`` is the property below
        object.__setattr__(self, "c", c)

    @property
    def until(self) -> float:  # type: ignore[override]
        return self.c.release_at

    def __repr__(self) -> str:
        return f"MoveWait(until={self.until})"


@dataclass(frozen=True)
class WorldZone:
    """A box (mm, in the base) the TCP must stay in; a target outside it is refused."""

    lo_mm: tuple[float, float, float] = (-1200.0, -1200.0, -100.0)  # twin default: the cell around the robot
    hi_mm: tuple[float, float, float] = (1200.0, 1200.0, 1300.0)

    def contains(self, p_m: np.ndarray) -> bool:
        p = np.asarray(p_m) * 1000.0
        return bool(np.all(p >= self.lo_mm) and np.all(p <= self.hi_mm))


_RAPID_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


#: the networks a module's sockets reach by default: the loopback only
LOOPBACK_NETWORKS = ("127.0.0.0/8",)
#: A move's target with |axis 5| below this is near the wrist singularity (axes 4 and 6 aligned): event 50026 when a
#: move enters the band [assumed: the twin's threshold; ABB does not publish its own].
WRIST_SINGULAR_DEG = 5.0


class IRC5:
    """The emulated controller: RAPID API, event log, supervision, motion; time comes from a driver."""

    def __init__(self, kin: Kinematics | None = None, q0: np.ndarray | None = None, wobj: WobjData | None = None,
                 world_zone: WorldZone | None = None, profile: MotionProfile | None = None,
                 event_file: Path | str | None = None, measure: Callable[[float], np.ndarray] | None = None,
                 name: str = "T_ROB1"):
        self.kin = kin or Kinematics()
        self.name = name
        if wobj is None:  # the thesis's Wobj_camera (imported here: programs import this module)
            from controller.programs.thesis_data import thesis_wobj_camera

            wobj = thesis_wobj_camera()
        self.wobj = wobj
        self.world_zone = world_zone or WorldZone()
        #: World Zones (option 608-1): the zones the program defined (`controller.irc5.worldzones`)
        self.world_zones = WorldZones()
        self.active_tool = TOOL0
        self.move_wait = None  # the wait of the move instruction under way (`move_released`)  # the tool of the last move (the TCP the zones supervise)
        self.events = EventLog(path=Path(event_file) if event_file else None)
        # where the robot stands when the controller starts: its description's start_joints
        q0 = self.kin.robot.q_start if q0 is None else np.asarray(q0, dtype=float)
        self.planner = MotionPlanner(self.kin, q0, 0.0, profile)
        self.now = 0.0  # set by the driver before each resumption
        self._measure = measure
        #: the system's configuration topics (domain -> `controller.irc5.cfg.CfgFile`) for ReadCfgData and
        #: WriteCfgData; empty for a module run alone (`controller.irc5.system.System` fills it)
        self.cfg: dict = {}
        self.cfg_problems: dict = {}
        self._pointer_at = "main"  # a string, or a RAPID task's `Where` (formatted only when read)
        self.program_name = ""
        self.running = False
        self.motors_on = False
        self.fault: RapidError | None = None
        self.counters = {"frames": 0, "moves": 0, "strtoval_failed": 0, "frames_skipped": 0}
        #: the networks a module's sockets may bind and connect in (`controller.rapid.lang.builtins.sockets`): the loopback
        #: unless the user allows more (twin consumer --network CIDR)
        self.networks = LOOPBACK_NETWORKS
        #: when set to a list, the controller's side of each frame's latency is appended to it as (stage, t, what):
        #: "semaphore seen" (IsFile found semaphoreA), "buffer read" (the frame's Close), "move planned" (the
        #: planner's segment: its start, zone entry and end are read when the run is over), "frame skipped"
        self.latency: list | None = None
        #: on the wall clock, the clock itself (s since the run's start): a stamp is the moment of its event, not the
        #: start of the program's step (``now``), which a loaded machine can leave milliseconds behind
        self.wall_now: Callable[[], float] | None = None
        # what CRobT's "where the robot is now" dropped of the previous move: the previous target minus the
        # position CRobT read, summed (mm, work object); the relative-vector design loses this
        self.crobt_shortfall_mm = np.zeros(3)
        self.egm_reference: Callable[[float], np.ndarray] | None = None  # set while EGM streams (controller.egm)
        self.egm = None  # controller.egm.robot.EgmRobot, made by the first EGM instruction
        self.uc_devices: dict[str, tuple[str, int]] = {}  # UDP unicast devices by name: (host, port)
        self.release_at = 0.0  # when the move being executed releases the program (MoveWait); inf while StopMove holds it
        self.resume_move = None  # what StartMove submits again after a StopMove: the held move's plan arguments
        self.last_plan = None  # the last move's plan arguments (kind, flange pose, joints, speed, zone, circle point)
        self.conf_joint = True  # ConfJ \\On (the default): a MoveJ keeps its target's confdata
        self.conf_linear = True  # ConfL \\On
        self.near_singular = False  # the last move's target was inside the wrist's singular band (WRIST_SINGULAR_DEG)
        self.tp: list[str] = []  # the teach pendant's lines (TPWrite)
        self.tp_echo: Callable[[str], None] | None = None  # and where else they go (twin consumer: stdout)

    # ------------------------------------------------------------------ state
    def q_ref(self, t: float) -> np.ndarray:
        """The joint reference at time t: what the servos are told to follow (EGM's while it streams)."""
        if self.egm_reference is not None:
            return np.array(self.egm_reference(t))
        return self.planner.position(t)

    def q_refs(self, times, out: np.ndarray) -> None:
        """``out[k] = q_ref(times[k])`` for each time, in one call (a world's advance: `twin.world.physics`)."""
        if self.egm_reference is not None:
            for k, t in enumerate(times):
                out[k] = self.egm_reference(t)
            return
        self.planner.positions(times, out)

    def measure(self) -> np.ndarray:
        """The measured joints now: the connected servo's, or the ideal servo's (the reference)."""
        if self._measure is not None:
            return np.asarray(self._measure(self.now), dtype=float)
        return self.q_ref(self.now)

    def connect_servo(self, measure: Callable[[float], np.ndarray]) -> None:
        """Read the measured joints from ``measure(t)`` (a world whose servos follow `q_ref`)."""
        self._measure = measure

    def set_motors(self, on: bool) -> None:
        self.motors_on = on
        self.events.add(self.now, EventCode.MOTORS_ON if on else EventCode.MOTORS_OFF,
                        "Motors ON state" if on else "Motors OFF state", "")

    @property
    def motion_pointer(self) -> str:
        """The movement being executed at ``now``: its index, kind and target (mm, base), or 'standstill'."""
        pl = self.planner
        if pl.idle(self.now) or not pl.segments:
            return "standstill"
        seg = pl.segment_at(self.now)
        i = pl.segments.index(seg)
        p = np.round(np.array(seg.target.translation) * 1000.0, 2).tolist()
        return f"segment {i} ({seg.kind}) toward {p} mm"

    def at(self, instruction) -> None:
        """Move the program pointer (for error reports): a string, or an object whose ``str`` is the instruction
        (a RAPID task's statement, formatted only when someone reads it)."""
        self._pointer_at = instruction

    @property
    def program_pointer(self) -> str:
        return str(self._pointer_at)

    @program_pointer.setter
    def program_pointer(self, instruction: str) -> None:
        self._pointer_at = instruction

    # ------------------------------------------------------------------ strings (reference section 3)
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
    def crobt(self, wobj: WobjData | None = None, tool: ToolData = TOOL0, q: np.ndarray | None = None) -> RobTarget:
        """``CRobT(\\Tool:=tool \\WObj:=wobj)``: the measured TCP, robconf from the current axes (or those of
        joints ``q``: ``CalcRobT``)."""
        q = self.measure() if q is None else np.asarray(q, dtype=float)
        T = self.kin.forward(q) * tool.tframe.to_se3()
        return (wobj or self.wobj).from_base(T, self.kin.confdata(q))

    def record_shortfall(self, previous_target: RobTarget | None, current: RobTarget) -> None:
        """Account what CRobT dropped of the previous move (`crobt_shortfall_mm`)."""
        if previous_target is not None:
            self.crobt_shortfall_mm += np.array(previous_target.trans) - np.array(current.trans)

    def wait_time(self, seconds: float):
        yield Wait(self.now + max(0.0, float(seconds)))

    def move_j(self, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None = None,
               tool: ToolData = TOOL0, duration_s: float | None = None):
        yield from self._move("joint", target, spd, zn, wobj, tool, duration_s=duration_s)

    def move_l(self, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None = None,
               tool: ToolData = TOOL0, duration_s: float | None = None):
        yield from self._move("linear", target, spd, zn, wobj, tool, duration_s=duration_s)

    def move_c(self, cir: RobTarget, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None = None,
               tool: ToolData = TOOL0):
        """``MoveC cir, to, ...``: the circle from where the robot is through ``cir`` to ``target`` (a stop point
        at its end, as the twin's MoveL) [assumed: the TCP's orientation turns evenly from start to end]."""
        T_cir = (wobj or self.wobj).to_base(cir) * tool.tframe.to_se3().inverse()
        yield from self._move("linear", target, spd, zn, wobj, tool, via=np.array(T_cir.translation))

    def take_over_reference(self) -> None:
        """A standing external reference (EGM's last path correction) ends: the planner rests where it left the
        robot, so the next move starts there without a jump."""
        if self.egm_reference is not None:
            q = self.q_ref(self.now)
            self.egm_reference = None
            self.planner.hold(q, self.now)

    def _move(self, kind: str, target: RobTarget, spd: SpeedData, zn: ZoneData, wobj: WobjData | None,
              tool: ToolData, keep_reference: bool = False, via: np.ndarray | None = None,
              duration_s: float | None = None):
        if not self.motors_on:
            raise RapidError("ERR_MOTIONSUP", "motors are off")
        if not keep_reference:
            self.take_over_reference()
        # the flange pose that puts the tool's TCP on the target
        T = (wobj or self.wobj).to_base(target) * tool.tframe.to_se3().inverse()
        if not self.world_zone.contains(np.array(T.translation)):
            raise RapidError("ERR_WORLDZONE", f"target {np.round(np.array(T.translation) * 1000, 1).tolist()} mm "
                             f"is outside the world zone {self.world_zone}", EventCode.WORLD_ZONE)
        q_now = self.planner.sample(self.now)[0]
        try:
            # ConfJ/ConfL \\Off: any configuration, the nearest one [doc: the robot may change its configuration]
            check_conf = self.conf_joint if kind == "joint" else self.conf_linear
            sol = self.kin.solve(T, q_now, conf=target.robconf if check_conf else None)
        except OutsideReachError as exc:
            raise RapidError("ERR_OUTSIDE_REACH", str(exc), EventCode.OUTSIDE_REACH) from exc
        except JointLimitError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.JOINT_OUT_OF_RANGE) from exc
        except ConfigurationError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.NOT_COMPATIBLE) from exc
        except KinematicsError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc)) from exc
        self._wrist_events(q_now, sol, check_conf)
        self.active_tool = tool
        if self.world_zones.zones:
            self._zone_check(kind, T, sol.q, q_now, tool, via)
        if duration_s is not None and kind == "linear":  # \T: the speed that takes the line in that time
            length_mm = float(np.linalg.norm(np.array(T.translation) - self.planner.tcp(q_now))) * 1000.0
            spd = SpeedData(max(length_mm / duration_s, 0.01), spd.v_ori, spd.v_leax, spd.v_reax)
        try:
            release = self.planner.submit(kind, T, sol.q, spd, zn, self.now, via=via, ready_at=self.wall_now,
                                          duration_s=duration_s if kind == "joint" else None)
        except MotionError as exc:
            raise RapidError("ERR_ROBLIMIT", str(exc), EventCode.CORNER_PATH) from exc
        self.counters["moves"] += 1
        self.stamp("move planned", self.planner.segments[-1] if self.planner.segments else None)
        self.release_at, self.resume_move = release, None
        self.last_plan = (kind, T, sol.q, spd, zn, via)
        self.move_wait = Wait(release)
        yield self.move_wait  # as it always was: one wait, unless a StopMove comes during it
        # StopMove holds the instruction (inf); StartMove planned the rest (later); 1 ns: a driver's clock arithmetic
        while self.now + 1e-9 < self.release_at:
            yield MoveWait(self)

    def tcp_mm(self, q: np.ndarray, tool: ToolData | None = None) -> np.ndarray:
        """The TCP of ``tool`` (the last move's by default) in the base frame, mm, for the joints ``q``."""
        tf = (tool or self.active_tool).tframe.to_se3()
        return np.array((self.kin.forward(q) * tf).translation) * 1000.0

    def _zone_check(self, kind: str, T, q_goal: np.ndarray, q_now: np.ndarray, tool: ToolData, via) -> None:
        """A move whose programmed path would take the TCP into a limited world zone (WZLimSup) is refused before
        it starts: ERR_WORLDZONE [approximation: a controller stops the robot at the zone's boundary]."""
        from controller.irc5.worldzones import path_points

        if not self.world_zones.limits():
            return
        moving = not self.planner.idle(self.now) and self.planner.segments
        q0 = self.planner.segments[-1].q_goal if moving else q_now
        p0 = self.tcp_mm(q0, tool)
        p1 = self.tcp_mm(q_goal, tool)
        via_mm = None if via is None else np.asarray(via) * 1000.0 + (p1 - np.array(T.translation) * 1000.0)
        try:
            points = path_points(kind, p0, p1, q0, q_goal, lambda q: self.tcp_mm(q, tool), via_mm)
        except MotionError:
            points = np.array([p0, p1])
        hit = self.world_zones.entered(points)
        if hit is not None:
            zone, p = hit
            self.counters["world_zone_stops"] = self.counters.get("world_zone_stops", 0) + 1
            raise RapidError("ERR_WORLDZONE", f"the move would take the TCP into world zone {zone.name} "
                             f"({zone.shape.describe()}) at {np.round(p, 1).tolist()} mm: WZLimSup stops the robot "
                             "before it enters [approximation: the move is refused before it starts]",
                             EventCode.WORLD_ZONE)

    def _wrist_events(self, q_now: np.ndarray, sol, check_conf: bool) -> None:
        """Name what a move does to the wrist: another quarter turn of axis 4 or 6 (only possible with ConfJ/ConfL
        \\Off), and entering the singular band of axis 5. The move itself is joint-interpolated, never a jump."""
        if not check_conf:
            before, after = self.kin.confdata(q_now), sol.conf
            if before[1:3] != after[1:3]:
                self.events.add(self.now, EventCode.CONFIG_CHANGE, "Axis configuration change",
                                f"cf4 {before[1]} -> {after[1]}, cf6 {before[2]} -> {after[2]} "
                                f"(axis 4 {math.degrees(q_now[3]):.1f} -> {math.degrees(sol.q[3]):.1f} deg, "
                                f"axis 6 {math.degrees(q_now[5]):.1f} -> {math.degrees(sol.q[5]):.1f} deg)")
        near = abs(math.degrees(sol.q[4])) < WRIST_SINGULAR_DEG
        if near and not self.near_singular:
            self.events.add(self.now, EventCode.CLOSE_TO_SINGULARITY, "Close to singularity",
                            f"axis 5 at {math.degrees(sol.q[4]):.2f} deg (within {WRIST_SINGULAR_DEG:g} deg of the "
                            f"wrist singularity: axes 4 and 6 aligned)", "warning")
        self.near_singular = near

    def stop_move(self) -> None:
        """StopMove: the robot stops on its path; the move instruction waits until StartMove [doc]."""
        if self.planner.idle(self.now):
            return
        self.planner.stop(self.now)
        self.resume_move = self.last_plan
        self.release_at = math.inf

    def stop_move_active(self) -> bool:
        """Whether a StopMove holds the robot (until StartMove or ClearPath)."""
        return self.resume_move is not None

    def clear_path(self) -> None:
        """ClearPath: the path is cleared — the robot stops where it is, a held move is dropped, and the move
        instruction waiting for the path ends now [assumed]."""
        if not self.planner.idle(self.now):
            self.planner.stop(self.now)
        self.resume_move = None
        self.release_at = self.now

    def move_released(self, w) -> bool:
        """Whether ``w`` is the wait of the move under way and the path was cleared (ClearPath) during it: the move
        instruction ends now, not at the time it was planned to."""
        return w is self.move_wait and self.release_at <= self.now

    def start_move(self) -> None:
        """StartMove: the held move goes on to its target from where the robot stopped [assumed: the twin plans it
        anew from there, a joint or linear move as programmed]."""
        args, self.resume_move = self.resume_move, None
        if args is None:
            return
        kind, T, q_goal, spd, zn, via = args
        try:
            self.release_at = self.planner.submit(kind, T, q_goal, spd, zn, self.now, via=via)
        except MotionError as exc:
            self.release_at = self.now
            raise RapidError("ERR_ROBLIMIT", f"StartMove: {exc}", EventCode.CORNER_PATH) from exc

    def frame_read(self) -> None:
        """The program has read a frame's buffer and closed it: counted and stamped ("buffer read")."""
        self.counters["frames"] += 1
        self.stamp("buffer read")

    def frame_skipped(self) -> None:
        """The program dropped a frame (its event is the program's): counted and stamped ("frame skipped")."""
        self.counters["frames_skipped"] += 1
        self.stamp("frame skipped")

    def stamp(self, stage: str, what=None) -> None:
        """One stage of a frame's latency at the controller's clock (when `latency` is a list)."""
        if self.latency is not None:
            self.latency.append((stage, self.now if self.wall_now is None else max(self.now, self.wall_now()), what))

    # ------------------------------------------------------------------ faults
    def handle_fault(self, err: RapidError) -> None:
        """An unhandled error: stop the robot smoothly, log, leave the program pointer where it is."""
        self.fault = err
        self.running = False
        self.planner.stop(self.now)
        self.events.add(self.now, err.code, err.name, f"{err.message} (at {self.program_pointer})", "error")
        self.events.add(self.now, EventCode.PROGRAM_STOPPED, "Program stopped",
                        f"program pointer at {self.program_pointer}", "error")
