"""Controller room (RAPID language, built-ins): the kernel's chapter — robot positions and their functions
(CRobT, Offs, RelTool, CalcRobT, CalcJointT...), WaitTime and WaitUntil, the teach pendant, Stop, strings and
values (StrToVal, StrPart...), mathematics, clocks and Present (after ABB's RAPID reference manuals; details
they leave open are tagged [assumed])."""

from __future__ import annotations

import math

from controller.irc5.controller import RapidError
from controller.numbers import in_num_range
from controller.rapid import offs
from controller.rapid.data import Pose, RobTarget
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.common import (
    checked_str,
    joints_rad,
    whole,
    wobj_arg,
)
from controller.rapid.lang.builtins.registry import PREDEFINED, P, builtin, not_emulated
from controller.rapid.tables import TOOL0


@builtin("CalcRobT", "func", [P("Joint_target", "jointtarget"), P("Tool", "tooldata"), P("WObj", "wobjdata", optional=True)],
         "robtarget")
def _calc_robt_f(task, a):
    return V.from_robtarget(task.c.crobt(wobj_arg(a), V.to_tool(a["tool"]), q=joints_rad(a["joint_target"])))


@builtin("CalcJointT", "func", [P("Rob_target", "robtarget"), P("Tool", "tooldata"), P("WObj", "wobjdata", optional=True)],
         "jointtarget")
def _calc_joint_t(task, a):
    """The joints of a robtarget (its confdata chosen), nearest the current ones: ERR_ROBLIMIT or
    ERR_OUTSIDE_REACH when there are none [doc]."""
    import math as m

    from controller.errors import KinematicsError, OutsideReachError

    target, tool, wobj = V.to_robtarget(a["rob_target"]), V.to_tool(a["tool"]), wobj_arg(a)
    T = wobj.to_base(target) * tool.tframe.to_se3().inverse()
    try:
        sol = task.c.kin.solve(T, task.c.measure(), conf=target.robconf)
    except OutsideReachError as exc:
        raise RapidError("ERR_OUTSIDE_REACH", str(exc)) from exc
    except KinematicsError as exc:
        raise RapidError("ERR_ROBLIMIT", str(exc)) from exc
    return V.Rec("jointtarget", [V.Rec("robjoint", [m.degrees(x) for x in sol.q]), V.Rec("extjoint", [9e9] * 6)])


@builtin("Offs", "func", [P("Point", "robtarget"), P("XOffset", "num"), P("YOffset", "num"), P("ZOffset", "num")],
         "robtarget")
def _offs(task, a):
    return V.from_robtarget(offs(V.to_robtarget(a["point"]), a["xoffset"], a["yoffset"], a["zoffset"]))


@builtin("RelTool", "func", [P("Point", "robtarget"), P("Dx", "num"), P("Dy", "num"), P("Dz", "num"),
                              P("Rx", "num", optional=True), P("Ry", "num", optional=True), P("Rz", "num", optional=True)],
         "robtarget")
def _reltool(task, a):
    """The point displaced in its own (tool) frame, then rotated about its x axis, the new y and the new z
    [doc: RelTool, "first around the x-axis, then around the new y-axis, and then around the new z-axis"]."""
    from scipy.spatial.transform import Rotation

    p = V.to_robtarget(a["point"])
    T = p.pose
    d = Pose((a["dx"], a["dy"], a["dz"]), tuple(Rotation.from_euler(
        "XYZ", [a.get("rx", 0.0), a.get("ry", 0.0), a.get("rz", 0.0)], degrees=True).as_quat(scalar_first=True)))
    q = T * d
    return V.from_robtarget(RobTarget(q.trans, q.rot, p.robconf, p.extax))


@builtin("CRobT", "func", [P("TaskRef", "anytype", optional=True), P("TaskName", "string", optional=True),
                           P("Tool", "tooldata", optional=True), P("WObj", "wobjdata", optional=True)], "robtarget")
def _crobt(task, a):
    wobj = wobj_arg(a)
    tool = V.to_tool(a["tool"]) if "tool" in a else TOOL0
    p = task.c.crobt(wobj, tool)
    task.on_crobt(p)
    return V.from_robtarget(p)


def _conf(attr):
    def impl(task, a):
        """``\\On`` (the default): the move keeps its target's confdata (ERR_ROBLIMIT when it cannot); ``\\Off``: the
        nearest configuration is taken [doc]."""
        if "on" in a and "off" in a:
            raise RapidError("ERR_ARGVALUE", "give \\On or \\Off, not both")
        setattr(task.c, attr, "off" not in a)
    return impl


for _name, _attr in (("ConfJ", "conf_joint"), ("ConfL", "conf_linear")):
    builtin(_name, "proc", [P("On", "switch", optional=True, switch=True),
                            P("Off", "switch", optional=True, switch=True)])(_conf(_attr))
builtin("SingArea", "proc", [P("Wrist", "switch", optional=True, switch=True),
                             P("LockAxis4", "switch", optional=True, switch=True),
                             P("Off", "switch", optional=True, switch=True)])(lambda task, a: None)
builtin("AccSet", "proc", [P("Acc", "num"), P("Ramp", "num")])(lambda task, a: None)
builtin("VelSet", "proc", [P("Override", "num"), P("Max", "num")])(lambda task, a: None)


@builtin("WaitTime", "proc", [P("InPos", "switch", optional=True, switch=True), P("Time", "num")], waits=True)
def _wait_time(task, a):
    t = a["time"]
    if t < 0:
        raise RapidError("ERR_ARGVALUE", f"WaitTime needs a time >= 0 s, got {V.format_num(t)}")
    yield from task.c.wait_time(t)


@builtin("WaitUntil", "proc", [P("InPos", "switch", optional=True, switch=True), P("Cond", "bool", lazy=True),
                               P("MaxTime", "num", optional=True), P("TimeFlag", "bool", access="var", optional=True),
                               P("PollRate", "num", optional=True)], waits=True)
def _wait_until(task, a):
    """``Cond`` is re-evaluated every PollRate (0.1 s by default) until TRUE [doc]."""
    expr, frame = a["cond"]
    poll = a.get("pollrate", 0.1)
    start = task.c.now
    while not task.eval(expr, frame):
        if "maxtime" in a and task.c.now - start >= a["maxtime"]:
            if "timeflag" in a:
                a["timeflag"].set(True)
                return
            raise RapidError("ERR_WAIT_MAXTIME", f"WaitUntil: not true within {V.format_num(a['maxtime'])} s")
        yield from task.c.wait_time(poll)
    if "timeflag" in a:
        a["timeflag"].set(False)


# ---------------------------------------------------------------------- teach pendant, program flow
@builtin("TPWrite", "proc", [P("String", "string"), P("Num", "num", optional=True), P("Bool", "bool", optional=True),
                             P("Pos", "pos", optional=True), P("Orient", "orient", optional=True),
                             P("Dnum", "dnum", optional=True)])
def _tpwrite(task, a):
    s = a["string"]
    for k in ("num", "bool", "pos", "orient", "dnum"):
        if k in a:
            s += V.format_value(a[k])
    task.tpwrite(s)


builtin("TPErase", "proc")(lambda task, a: task.tpwrite(None))


@builtin("ErrWrite", "proc", [P("W", "switch", optional=True, switch=True), P("I", "switch", optional=True, switch=True),
                              P("Header", "string"), P("Reason", "string"), P("RL2", "string", optional=True),
                              P("RL3", "string", optional=True), P("RL4", "string", optional=True)])
def _errwrite(task, a):
    """An event in the controller's log: an error, or a warning (\\W) or information (\\I). A warning titled
    "Frame skipped" is counted as a skipped frame (the twin's counter, as the built-in programs report it)."""
    from controller.irc5.events import EventCode

    code, sev = ((EventCode.USER_WARNING, "warning") if "w" in a else (EventCode.USER_INFO, "info") if "i" in a
                 else (EventCode.USER_ERROR, "error"))
    reason = " ".join(a[k] for k in ("reason", "rl2", "rl3", "rl4") if k in a)
    # the event's arguments, as RWS gives them: the header, the reason and RL2-RL4 [code: abb_motion_program_exec
    # reads them so]
    args = (a["header"], a["reason"]) + tuple(a.get(k, "") for k in ("rl2", "rl3", "rl4"))
    task.c.events.add(task.c.now, code, a["header"], reason, sev, args=args)
    if sev == "warning" and a["header"] == "Frame skipped":
        task.c.frame_skipped()


@builtin("Stop", "proc", [P("NoRegain", "switch", optional=True, switch=True),
                          P("AllMoveTasks", "switch", optional=True, switch=True)])
def _stop(task, a):
    raise task.StopSignal("Stop")


# ---------------------------------------------------------------------- strings
@builtin("StrToVal", "func", [P("Str", "string"), P("Val", "anytype", "var")], "bool")
def _str_to_val(task, a):
    ref = a["val"]
    old = ref.get()
    if isinstance(old, float):
        ok, v = task.c.str_to_val(a["str"], old)
        if ok:
            ref.set(v)
        return ok
    if isinstance(old, bool):
        s = a["str"].strip().upper()
        if s in ("TRUE", "FALSE"):
            ref.set(s == "TRUE")
            return True
        return False
    if isinstance(old, str):
        ref.set(a["str"])
        return True
    try:
        v = task.literal(a["str"], old.type)
    except Exception:  # noqa: BLE001 - any malformed text is "does not convert"
        return False
    ref.set(v)
    return True


@builtin("ValToStr", "func", [P("Val", "anytype")], "string")
def _val_to_str(task, a):
    return checked_str(task, V.format_value(a["val"]))


@builtin("StrLen", "func", [P("Str", "string")], "num")
def _strlen(task, a):
    return float(len(a["str"]))


@builtin("StrPart", "func", [P("Str", "string"), P("ChPos", "num"), P("Len", "num")], "string")
def _strpart(task, a):
    s, pos, n = a["str"], whole(a["chpos"], "ChPos"), whole(a["len"], "Len")
    if pos < 1 or n < 0 or pos - 1 + n > len(s):
        raise RapidError("ERR_OUTOFBND", f"StrPart({s!r}, {pos}, {n}): the part is outside the string")
    return s[pos - 1:pos - 1 + n]


@builtin("StrFind", "func", [P("Str", "string"), P("ChPos", "num"), P("Set", "string"),
                             P("NotInSet", "switch", optional=True, switch=True)], "num")
def _strfind(task, a):
    s, pos, chars = a["str"], whole(a["chpos"], "ChPos"), a["set"]
    if pos < 1 or pos > len(s) + 1:
        raise RapidError("ERR_OUTOFBND", f"StrFind: ChPos {pos} is outside the string")
    for i in range(pos - 1, len(s)):
        if (s[i] in chars) != ("notinset" in a):
            return float(i + 1)
    return float(len(s) + 1)


# ---------------------------------------------------------------------- numbers
def _math(name, fn, params=("Value",)):
    builtin(name, "func", [P(p, "num") for p in params], "num")(lambda task, a: float(fn(*[a[p.lower()] for p in params])))


_math("Abs", abs)
_math("Sqrt", lambda x: math.sqrt(x) if x >= 0 else _raise("ERR_ARGVALUE", "Sqrt of a negative number"))
_math("Sin", lambda x: math.sin(math.radians(x)), ("Angle",))
_math("Cos", lambda x: math.cos(math.radians(x)), ("Angle",))
_math("Tan", lambda x: math.tan(math.radians(x)), ("Angle",))
_math("ATan2", lambda y, x: math.degrees(math.atan2(y, x)), ("Y", "X"))
_math("Pow", lambda b, e: math.pow(b, e), ("Base", "Exponent"))
_math("Exp", math.exp, ("Exponent",))


def _raise(name, msg):
    raise RapidError(name, msg)


@builtin("Round", "func", [P("Val", "num"), P("Dec", "num", optional=True)], "num")
def _round(task, a):
    dec = int(a.get("dec", 0.0))
    f = 10.0 ** dec
    x = a["val"] * f
    return float(math.floor(abs(x) + 0.5) * (1 if x >= 0 else -1)) / f  # half away from zero [assumed]


@builtin("Trunc", "func", [P("Val", "num"), P("Dec", "num", optional=True)], "num")
def _trunc(task, a):
    f = 10.0 ** int(a.get("dec", 0.0))
    return float(math.trunc(a["val"] * f)) / f


# ---------------------------------------------------------------------- arithmetic instructions [doc: Incr, Decr, Add, Clear]
def _bump(a, by: float) -> None:
    ref = a["name"]
    v = ref.get()
    if isinstance(v, bool) or not isinstance(v, float):
        raise RapidError("ERR_ARGVALUE", "the argument Name must be a num")
    r = v + by
    if not in_num_range(r):
        raise RapidError("ERR_OVERFLOW", f"{V.format_num(v)} + {V.format_num(by)} is beyond RAPID's num range")
    ref.set(r)


builtin("Incr", "proc", [P("Name", "num", "inout")])(lambda task, a: _bump(a, 1.0))
builtin("Decr", "proc", [P("Name", "num", "inout")])(lambda task, a: _bump(a, -1.0))
builtin("Add", "proc", [P("Name", "num", "inout"), P("AddValue", "num")])(lambda task, a: _bump(a, a["addvalue"]))
builtin("Clear", "proc", [P("Name", "num", "inout")])(lambda task, a: _bump(a, -a["name"].get()))

# ---------------------------------------------------------------------- the operating mode [doc: OpMode, opnum]
#: opnum's constants; the emulated controller runs in automatic mode [assumed: no key switch to turn]
OPNUM = {"op_undef": 0.0, "op_auto": 1.0, "op_man_prog": 2.0, "op_man_test": 3.0}
PREDEFINED.update({k: ("opnum", v) for k, v in OPNUM.items()})
PREDEFINED["stempty"] = ("string", "")  # the empty string [doc: stEmpty]
builtin("OpMode", "func", [], "opnum")(lambda task, a: OPNUM["op_auto"])

# ---------------------------------------------------------------------- clocks
class Clock:
    def __init__(self):
        self.acc = 0.0
        self.started: float | None = None


def _clock(task, a) -> Clock:
    ref = a["clock"]
    v = ref.get()
    if v.obj is None:
        v.obj = Clock()
    return v.obj


@builtin("ClkReset", "proc", [P("Clock", "clock", "var")])
def _clk_reset(task, a):
    c = _clock(task, a)
    c.acc, c.started = 0.0, (task.c.now if c.started is not None else None)


@builtin("ClkStart", "proc", [P("Clock", "clock", "var")])
def _clk_start(task, a):
    c = _clock(task, a)
    if c.started is None:
        c.started = task.c.now


@builtin("ClkStop", "proc", [P("Clock", "clock", "var")])
def _clk_stop(task, a):
    c = _clock(task, a)
    if c.started is not None:
        c.acc += task.c.now - c.started
        c.started = None


@builtin("ClkRead", "func", [P("Clock", "clock", "var"), P("HighRes", "switch", optional=True, switch=True)], "num")
def _clk_read(task, a):
    c = _clock(task, a)
    t = c.acc + (task.c.now - c.started if c.started is not None else 0.0)
    return round(t, 6 if "highres" in a else 3)  # ms resolution, µs with \HighRes [doc]


def _present_check(routine, args) -> str | None:
    """Present's argument names an optional parameter of the routine it is called in [doc]."""
    if len(args) != 1 or not isinstance(args[0].expr, ast.Ref) or args[0].expr.selectors:
        return "Present takes one optional parameter of this routine: Present(name)"
    name = args[0].expr.key
    if routine is None or not any(p.key == name and p.optional for p in routine.params):
        return f"Present({args[0].expr.name}): not an optional parameter of this routine"
    return None


@builtin("Present", "func", [P("OptPar", "anytype", lazy=True)], "bool", check=_present_check)
def _present(task, a):
    """Whether the calling routine's optional parameter was given (it reads the parameter, not its value)."""
    expr, frame = a["optpar"]
    if not isinstance(expr, ast.Ref):
        raise RapidError("ERR_ARGNAME", "Present needs one optional parameter")
    return expr.key in frame.args_present


not_emulated("TPReadFK", "proc", [P("TPAnswer", "num", "var"), P("TPText", "string"),
                                  *[P(f"TPFK{i}", "string") for i in range(1, 6)],
                                  P("MaxTime", "num", optional=True), P("DIBreak", "signaldi", optional=True),
                                  P("DOBreak", "signaldo", optional=True), P("BreakFlag", "errnum", "var", optional=True)],
             why="the twin has no operator at a FlexPendant to press a key")
