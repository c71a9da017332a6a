"""Controller room (RAPID language): the motion instructions beyond MoveJ/MoveL — ``MoveC``, ``TriggL``,
``TriggJ``, ``TriggC``, ``MoveAbsJ`` (external axes refused by name), ``WaitRob``, ``StopMove``/``StartMove``,
``GripLoad``, ``CirPathMode``, ``SetSysData``/``GetSysData``, ``GetNextMechUnit``.

The twin has one robot (ROB_1, an IRB 120) and no external axes; only the motion task moves it. MultiMove
(``SyncMoveOn``/``SyncMoveOff``) is named as not emulated.
"""

from __future__ import annotations

import math

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.common import MOVE_PARAMS, wobj_arg
from controller.rapid.lang.builtins.interrupts import arm_triggers
from controller.rapid.lang.builtins.registry import PREDEFINED, P, builtin, not_emulated

#: CirPathMode's switches [doc: RAPID reference, CirPathMode]; the twin turns the tool evenly from start to end
#: in every mode [assumed], and keeps the mode for GetSysData-like reads
CIRPATH_MODES = ("pathframe", "objectframe", "cirpointori", "wrist45", "wrist46", "wrist56")
NO_AXIS = 9e9


def _motion_task(task, what: str) -> None:
    if not task.is_motion:
        raise RapidError("ERR_NORUNUNIT", f"{what}: task {task.name} is not the motion task "
                         f"({task.shared.motion_task}): only it moves the robot")


def _extax(rec: V.Rec, what: str) -> None:
    """The twin's robot has no external axes: a value other than 9E9 (none) or 0 is refused by name [assumed:
    a controller without the axis ignores 0, as abb_motion_program_exec's examples send]."""
    for (name, _), x in zip(V.RECORDS["extjoint"], rec.values):
        if x not in (NO_AXIS, 0.0) and abs(x) < 8.9e9:
            raise RapidError("ERR_EXTAX", f"{what}: external axis {name} = {V.format_num(x)}, but the IRB 120 of "
                             "the twin has no external axes (give 9E9)")


def _speed(a):
    spd = V.to_speed(a["speed"])
    if "v" in a:
        spd = type(spd)(a["v"], spd.v_ori, spd.v_leax, spd.v_reax)
    return spd


def _time(a, name: str) -> float | None:
    """A move's \\T: its time (s) in place of its speed [doc], > 0."""
    if "t" not in a:
        return None
    if not a["t"] > 0:
        raise RapidError("ERR_ARGVALUE", f"{name}: \\T is the move's time, > 0 s; got {V.format_num(a['t'])}")
    return float(a["t"])


def _triggers(a) -> list:
    out = []
    for k in ("trigg_1", "t2", "t3", "t4", "t5", "t6", "t7", "t8"):
        if k in a:
            v = a[k]
            if not isinstance(v, V.ObjectValue) or v.obj is None:
                raise RapidError("ERR_ARGVALUE", f"the triggdata {k} was not set (TriggInt, TriggIO or TriggEquip first)")
            out.append(v.obj)
    return out


def _last_segment(task, before: int):
    pl = task.c.planner
    return pl.segments[-1] if pl.segments and pl.segments[-1] is not before else None


def _move(kind: str, circular: bool = False, trigg: bool = False):
    def impl(task, a):
        name = ("Trigg" if trigg else "Move") + ("C" if circular else {"joint": "J", "linear": "L"}[kind])
        _motion_task(task, name)
        target = V.to_robtarget(a["topoint"])
        _extax(a["topoint"].values[3], name)
        spd, zn = _speed(a), V.to_zone(a["zone"])
        wobj, tool = wobj_arg(a), V.to_tool(a["tool"])
        task.last_target = None if zn.is_fine else target
        c = task.c
        before = c.planner.segments[-1] if c.planner.segments else None
        if circular:
            _extax(a["cirpoint"].values[3], name)
            gen = c.move_c(V.to_robtarget(a["cirpoint"]), target, spd, zn, wobj, tool)
        else:
            gen = (c.move_j if kind == "joint" else c.move_l)(target, spd, zn, wobj, tool, duration_s=_time(a, name))
        first = next(gen)  # the move is planned when the instruction runs: its triggers are armed then
        if trigg:
            arm_triggers(task, _triggers(a), _last_segment(task, before))
        yield first
        yield from gen
    return impl


_TRIGG = [P("ToPoint", "robtarget"), P("ID", "num", optional=True), P("Speed", "speeddata"),
          P("T", "num", optional=True), P("Trigg_1", "triggdata"), *[P(f"T{i}", "triggdata", optional=True)
                                                                      for i in range(2, 9)],
          P("Zone", "zonedata"), P("Inpos", "anytype", optional=True), P("Tool", "tooldata"),
          P("WObj", "wobjdata", optional=True), P("Corr", "switch", optional=True, switch=True)]
_CIR = [P("CirPoint", "robtarget")]

builtin("MoveJ", "proc", MOVE_PARAMS, waits=True)(_move("joint"))
builtin("MoveL", "proc", MOVE_PARAMS, waits=True)(_move("linear"))
builtin("MoveC", "proc", _CIR + MOVE_PARAMS, waits=True)(_move("linear", circular=True))
builtin("TriggJ", "proc", _TRIGG, waits=True)(_move("joint", trigg=True))
builtin("TriggL", "proc", _TRIGG, waits=True)(_move("linear", trigg=True))
builtin("TriggC", "proc", _CIR + _TRIGG, waits=True)(_move("linear", circular=True, trigg=True))


@builtin("MoveAbsJ", "proc", [P("ToJointPos", "jointtarget"), P("ID", "num", optional=True), P("Speed", "speeddata"),
                              P("V", "num", optional=True), P("T", "num", optional=True), P("Zone", "zonedata"),
                              P("Z", "num", optional=True), P("Inpos", "anytype", optional=True), P("Tool", "tooldata"),
                              P("WObj", "wobjdata", optional=True), P("Conc", "switch", optional=True, switch=True),
                              P("NoEOffs", "switch", optional=True, switch=True)], waits=True)
def _move_abs_j(task, a):
    """A joint move to joint angles: the emulation moves to their forward kinematics with their confdata, which
    the inverse kinematics takes back to the same angles [assumed: equivalent without external axes]."""
    import numpy as np

    _motion_task(task, "MoveAbsJ")
    jt = a["tojointpos"]
    _extax(jt.values[1], "MoveAbsJ")
    tool, wobj = V.to_tool(a["tool"]), wobj_arg(a)
    q = np.radians([float(x) for x in jt.values[0].values])
    if not task.c.kin.within_limits(q):
        raise RapidError("ERR_ROBLIMIT", f"MoveAbsJ: joints {[round(float(x), 3) for x in jt.values[0].values]} deg "
                         "are outside the IRB 120's axis limits")
    target = task.c.crobt(wobj, tool, q=q)
    zn = V.to_zone(a["zone"])
    task.last_target = None if zn.is_fine else target
    yield from task.c.move_j(target, _speed(a), zn, wobj, tool, duration_s=_time(a, "MoveAbsJ"))


@builtin("WaitRob", "proc", [P("InPos", "switch", optional=True, switch=True),
                             P("ZeroSpeed", "switch", optional=True, switch=True)], waits=True)
def _wait_rob(task, a):
    """Until the robot stands still at its last programmed point (\\InPos) or its speed is zero (\\ZeroSpeed):
    the same moment for the twin's ideal servo [assumed]."""
    from controller.irc5.controller import Wait

    t = task.c.planner.standstill_time()
    if t > task.c.now:
        yield Wait(t)


@builtin("StopMove", "proc", [P("Quick", "switch", optional=True, switch=True),
                              P("AllMotionTasks", "switch", optional=True, switch=True)])
def _stop_move(task, a):
    """The robot stops on its path and the move instruction being executed waits; StartMove goes on to its
    target [doc]. Used from a trap or another task (the motion task itself is in its move)."""
    task.c.stop_move()


@builtin("StartMove", "proc", [P("AllMotionTasks", "switch", optional=True, switch=True)])
def _start_move(task, a):
    task.c.start_move()


@builtin("IsMechUnitActive", "func", [P("MechUnit", "mecunit")], "bool")
def _is_mech_unit_active(task, a):
    """Whether a mechanical unit is active [doc]: the twin's one unit, ROB_1, is; it has no other."""
    return str(a["mechunit"]).upper() == "ROB_1"


@builtin("ClearPath", "proc", [])
def _clear_path(task, a):
    """The robot's path is cleared: the move it holds or makes stops where the robot is and is not resumed (the
    move instruction waiting for it ends there) [doc: ClearPath removes the movements of the current path level;
    assumed: the twin ends the waiting instruction at once]."""
    task.c.clear_path()


@builtin("IsStopMoveAct", "func", [P("FromMoveTask", "switch", optional=True, switch=True),
                                   P("FromNonMoveTask", "switch", optional=True, switch=True)], "bool")
def _is_stop_move_act(task, a):
    """Whether a StopMove holds the robot [doc]; the twin does not keep which task gave it: both switches ask
    the same [assumed]."""
    if ("frommovetask" in a) == ("fromnonmovetask" in a):
        raise RapidError("ERR_ARGVALUE", "IsStopMoveAct: give one of \\FromMoveTask and \\FromNonMoveTask")
    return task.c.stop_move_active()


@builtin("GripLoad", "proc", [P("Load", "loaddata")])
def _grip_load(task, a):
    """The payload the robot holds: kept (the twin's motion limits do not depend on the load) [assumed]."""
    mass = a["load"].values[0]
    if mass < 0:
        raise RapidError("ERR_ARGVALUE", f"GripLoad: a mass is >= 0 kg, got {V.format_num(mass)}")
    task.irq.sysdata["grip_load"] = V.copy_value(a["load"])


@builtin("CirPathMode", "proc", [P(m, "switch", optional=True, switch=True) for m in
                                 ("PathFrame", "ObjectFrame", "CirPointOri", "Wrist45", "Wrist46", "Wrist56")])
def _cirpathmode(task, a):
    modes = [m for m in CIRPATH_MODES if m in a]
    if len(modes) > 1:
        raise RapidError("ERR_ARGVALUE", "CirPathMode takes one of \\PathFrame, \\ObjectFrame, \\CirPointOri, "
                         "\\Wrist45, \\Wrist46, \\Wrist56")
    task.irq.sysdata["cirpathmode"] = modes[0] if modes else "pathframe"


@builtin("SetSysData", "proc", [P("SourceObject", "anytype"), P("ObjectName", "string", optional=True)])
def _set_sys_data(task, a):
    """The active tool or work object (tooldata, wobjdata, loaddata) [doc]."""
    v = a["sourceobject"]
    if not isinstance(v, V.Rec) or v.type not in ("tooldata", "wobjdata", "loaddata"):
        raise RapidError("ERR_ARGVALUE", "SetSysData takes a tooldata, wobjdata or loaddata")
    task.irq.sysdata[v.type] = V.copy_value(v)


@builtin("GetSysData", "proc", [P("DestObject", "anytype", "var"), P("ObjectName", "string", "var", optional=True)])
def _get_sys_data(task, a):
    cur = a["destobject"].get()
    if not isinstance(cur, V.Rec) or cur.type not in ("tooldata", "wobjdata", "loaddata"):
        raise RapidError("ERR_ARGVALUE", "GetSysData takes a tooldata, wobjdata or loaddata variable")
    have = task.irq.sysdata.get(cur.type)
    if have is None:
        have = task.predefined[{"tooldata": "tool0", "wobjdata": "wobj0", "loaddata": "load0"}[cur.type]][1]
    a["destobject"].set(V.copy_value(have))


@builtin("GetNextMechUnit", "func", [P("ListNumber", "num", "inout"), P("UnitName", "string", "inout"),
                                     P("MecRef", "anytype", "inout", optional=True),
                                     P("TCPRob", "bool", "inout", optional=True),
                                     P("NoOfAxes", "num", "inout", optional=True),
                                     P("MecTaskNo", "num", "inout", optional=True),
                                     P("MotPlanNo", "num", "inout", optional=True),
                                     P("Active", "bool", "inout", optional=True)], "bool")
def _get_next_mech_unit(task, a):
    """The mechanical units one by one: the twin has ROB_1 (a TCP robot of 6 axes), list number 0 [doc]."""
    n = a["listnumber"].get()
    if n > 0:
        return False
    a["listnumber"].set(1.0)
    a["unitname"].set("ROB_1")
    if "tcprob" in a:
        a["tcprob"].set(True)
    if "noofaxes" in a:
        a["noofaxes"].set(6.0)
    if "mectaskno" in a:
        a["mectaskno"].set(1.0)
    if "motplanno" in a:
        a["motplanno"].set(1.0)
    if "active" in a:
        a["active"].set(True)
    return True


def _task_arg(task, a, what: str) -> None:
    """CRobT/CJointT of another task (\\TaskRef, \\TaskName): that task must move the twin's one robot."""
    other = a.get("taskname") or (a.get("taskref") if isinstance(a.get("taskref"), str) else None)
    if other is not None:
        motion = task.shared.motion_task or task.name
        task.shared.task(other)  # ERR_TASKNAME for an unknown task
        if other.upper() != motion.upper():
            raise RapidError("ERR_NORUNUNIT", f"{what}: task {other} moves no robot (the twin's robot is moved by "
                             f"{motion})")


@builtin("CJointT", "func", [P("TaskRef", "anytype", optional=True), P("TaskName", "string", optional=True)],
         "jointtarget")
def _cjointt(task, a):
    _task_arg(task, a, "CJointT")
    q = task.c.measure()
    deg = [math.degrees(x) for x in q]
    return V.Rec("jointtarget", [V.Rec("robjoint", deg[:6]), V.Rec("extjoint", [NO_AXIS] * 6)])


not_emulated("SyncMoveOn", "proc", [P("SyncID", "syncident", "var"), P("TaskList", "tasks", "pers")],
             why="MultiMove (one robot in the twin)")
not_emulated("SyncMoveOff", "proc", [P("SyncID", "syncident", "var"), P("TimeOut", "num", optional=True)],
             why="MultiMove (one robot in the twin)")
builtin("IsSyncMoveOn", "func", [], "bool")(lambda task, a: False)

PREDEFINED["rob_1"] = ("mecunit", "ROB_1")
PREDEFINED["t_rob1id"] = ("taskid", "T_ROB1")  # <task>Id of every configured task: the system adds the others


# ---------------------------------------------------------------------- process options (Arc, 633-4)
def _process_move(name: str, kind: str, circular: bool = False, phase: str | None = None):
    """A process instruction moved as its base instruction (ArcL as MoveL, ArcC as MoveC), its process named in
    the event log [approximation: no arc, no weld data read, no seam tracking]."""
    base = _move(kind, circular)

    def impl(task, a):
        from controller.irc5.events import EventCode

        what = {"start": "the process starts", "end": "the process ends"}.get(phase, "the process goes on")
        task.c.events.add(task.c.now, EventCode.PROCESS, name, f"{what}; moved as Move{'C' if circular else 'L'} "
                          "[approximation: the twin runs no welding process]")
        yield from base(task, a)
    return impl


_ARC = [P("On", "switch", optional=True, switch=True), P("Off", "switch", optional=True, switch=True),
        P("ToPoint", "robtarget"), P("ID", "num", optional=True), P("Speed", "speeddata"),
        P("T", "num", optional=True), P("Seam", "seamdata"), P("Weld", "welddata"),
        P("Weave", "weavedata", optional=True), P("Zone", "zonedata"), P("Z", "num", optional=True),
        P("Inpos", "anytype", optional=True), P("Tool", "tooldata"), P("WObj", "wobjdata", optional=True),
        P("Corr", "switch", optional=True, switch=True), P("Track", "trackdata", optional=True),
        P("SeamName", "string", optional=True), P("TLoad", "loaddata", optional=True)]
for _name, _circ, _phase in (("ArcL", False, None), ("ArcLStart", False, "start"), ("ArcLEnd", False, "end"),
                             ("ArcC", True, None), ("ArcCStart", True, "start"), ("ArcCEnd", True, "end")):
    builtin(_name, "proc", (_CIR if _circ else []) + _ARC, waits=True)(_process_move(_name, "linear", _circ, _phase))

# recognised, not emulated: they load, and raise ERR_NOT_EMULATED naming themselves when they run
not_emulated("StorePath", "proc", [P("KeepSync", "switch", optional=True, switch=True)],
             why="a trap's moves on a path level of their own")
not_emulated("RestoPath", "proc", [], why="a trap's moves on a path level of their own")
