"""Controller room (RAPID language): the predefined routines and data a vision-guided cell uses, with their
signatures (for the load-time check) and their semantics (after ABB's RAPID reference manuals; details they
leave open are tagged [assumed]).

A routine's implementation is ``impl(task, args)``: ``args`` maps each parameter's lower-case name to its
value (an `LRef` for VAR/INOUT parameters; absent optional parameters are missing, switches are True).
Instructions that wait (moves, WaitTime) are generators, as the drivers expect (`controller.irc5.drivers`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from controller.irc5.controller import RapidError
from controller.numbers import in_num_range
from controller.rapid import offs
from controller.rapid.data import Pose, RobTarget, WobjData
from controller.rapid.lang import values as V
from controller.rapid.lang.errors import ERR_NUMBERS
from controller.rapid.tables import SPEEDS, TOOL0, ZONES


@dataclass
class P:
    """A parameter: name as written, type ("anytype" for any), access, optional, switch."""

    name: str
    type: str
    access: str = "in"  # in, var, inout
    optional: bool = False
    switch: bool = False
    array: int = 0  # an open array parameter {*} (user routines)


@dataclass
class Sig:
    name: str
    kind: str  # proc or func
    params: list = field(default_factory=list)
    returns: str | None = None
    impl: object = None
    waits: bool = False

    @property
    def required(self) -> list:
        return [p for p in self.params if not p.optional]

    @property
    def optional(self) -> dict:
        return {p.name.lower(): p for p in self.params if p.optional}


    noun: str = "argument"  # what a message calls an optional one: "argument" (predefined), "parameter" (user)


def routine_sig(r) -> Sig:
    """A user routine (`controller.rapid.lang.ast.Routine`) as a signature, for the check and the evaluator."""
    params = [P(p.name, p.type, p.access, p.optional, p.type.lower() == "switch", p.array) for p in r.params]
    return Sig(r.name, r.kind, params, r.rtype, noun="parameter")


def match_args(sig: Sig, args):
    """The arguments of a call against a signature: required ones by position, optional ones by name.

    Returns ``(pairs, problems)``: ``(parameter, argument)`` for each argument that matches, and
    ``(argument or None, message)`` for each that does not, and for a missing required one."""
    req, opt = sig.required, sig.optional
    pairs, problems = [], []
    ri = 0
    for a in args:
        if a.kind == "req":
            if ri >= len(req):
                problems.append((a, f"{sig.name} takes {len(req)} required argument(s); this one is too many"))
                continue
            pairs.append((req[ri], a))
            ri += 1
        else:
            p = opt.get(a.name.lower())
            if p is None:
                names = [x.name for x in opt.values()]
                valid = ", ".join("\\" + n for n in names) or "none"
                problems.append((a, f"{sig.name} has no optional {sig.noun} \\{a.name} (it has {valid})"))
                continue
            pairs.append((p, a))
    if ri < len(req):
        problems.append((None, f"{sig.name}: the required argument {req[ri].name} ({req[ri].type}) is missing"))
    return pairs, problems


BUILTINS: dict[str, Sig] = {}
#: predefined data the chapter modules add (name -> (type, value)), merged by `predefined_data`
PREDEFINED: dict[str, tuple] = {}


def builtin(name, kind, params=(), returns=None, waits=False):
    def deco(fn):
        BUILTINS[name.lower()] = Sig(name, kind, list(params), returns, fn, waits)
        return fn
    return deco


def not_emulated(name: str, kind: str, params=(), returns=None, why: str = ""):
    def impl(task, a):
        raise RapidError("ERR_NOT_EMULATED", f"{name} is not emulated by the twin{': ' + why if why else ''}")
    BUILTINS[name.lower()] = Sig(name, kind, list(params), returns, impl)


# ---------------------------------------------------------------------- predefined data
def predefined_data() -> dict:
    """tool0, wobj0, load0, the speeddata and zonedata tables, TRUE/FALSE, pi, ERR_* and the string sets."""
    d = {"true": ("bool", True), "false": ("bool", False), "pi": ("num", math.pi),
         "tool0": ("tooldata", V.from_tool(TOOL0)), "wobj0": ("wobjdata", V.from_wobj(WobjData())),
         "load0": ("loaddata", V.Rec("loaddata", [0.001, V.Rec("pos", [0.0, 0.0, 0.001]),
                                                   V.Rec("orient", [1.0, 0.0, 0.0, 0.0]), 0.0, 0.0, 0.0])),
         "eof_num": ("num", 9.998e36), "str_digit": ("string", "0123456789"),
         "str_upper": ("string", "ABCDEFGHIJKLMNOPQRSTUVWXYZ"), "str_lower": ("string", "abcdefghijklmnopqrstuvwxyz"),
         "str_white": ("string", " \t\n\r"), "errno": ("errnum", 0.0)}
    d["wait_max"] = ("num", 8388608.0)  # WAIT_MAX [doc]: wait for ever
    from controller.rapid.lang.egm_builtins import EGM_PREDEFINED

    d.update(EGM_PREDEFINED)
    for name, s in SPEEDS.items():
        d[name.lower()] = ("speeddata", V.from_speed(s))
    for name, z in ZONES.items():
        d[name.lower()] = ("zonedata", V.from_zone(z))
    for name, num in ERR_NUMBERS.items():
        d[name] = ("errnum", float(num))
    d.update(PREDEFINED)
    return d


# ---------------------------------------------------------------------- helpers
def _whole(x: float, what: str) -> int:
    if x != int(x):
        raise RapidError("ERR_NOTINTVAL", f"{what} must be a whole number, got {V.format_num(x)}")
    return int(x)


def _str(task, s: str) -> str:
    if len(s) > V.STRING_MAX:
        raise RapidError("ERR_STRTOOLONG", f"a string holds at most {V.STRING_MAX} characters, got {len(s)}")
    return s


# ---------------------------------------------------------------------- motion
_MOVE = [P("ToPoint", "robtarget"), P("ID", "num", optional=True), P("Speed", "speeddata"),
         P("V", "num", optional=True), P("T", "num", optional=True), P("Zone", "zonedata"),
         P("Z", "num", optional=True), P("Inpos", "anytype", optional=True), P("Tool", "tooldata"),
         P("WObj", "wobjdata", optional=True), P("Conc", "switch", optional=True, switch=True),
         P("Corr", "switch", optional=True, switch=True)]


def _joints_rad(rec: V.Rec):
    import numpy as np

    return np.radians([float(x) for x in rec.values[0].values])


def wobj_arg(a) -> WobjData:
    """A routine's \\WObj argument, or wobj0 (the base frame) without it."""
    return V.to_wobj(a["wobj"]) if "wobj" in a else WobjData()


@builtin("CalcRobT", "func", [P("Joint_target", "jointtarget"), P("Tool", "tooldata"), P("WObj", "wobjdata", optional=True)],
         "robtarget")
def _calc_robt_f(task, a):
    return V.from_robtarget(task.c.crobt(wobj_arg(a), V.to_tool(a["tool"]), q=_joints_rad(a["joint_target"])))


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


@builtin("WaitUntil", "proc", [P("InPos", "switch", optional=True, switch=True), P("Cond", "bool"),
                               P("MaxTime", "num", optional=True), P("TimeFlag", "bool", access="var", optional=True),
                               P("PollRate", "num", optional=True)], waits=True)
def _wait_until(task, a):
    """``Cond`` is re-evaluated every PollRate (0.1 s by default) until TRUE [doc]."""
    expr, frame = task.lazy["cond"]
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
    return _str(task, V.format_value(a["val"]))


@builtin("StrLen", "func", [P("Str", "string")], "num")
def _strlen(task, a):
    return float(len(a["str"]))


@builtin("StrPart", "func", [P("Str", "string"), P("ChPos", "num"), P("Len", "num")], "string")
def _strpart(task, a):
    s, pos, n = a["str"], _whole(a["chpos"], "ChPos"), _whole(a["len"], "Len")
    if pos < 1 or n < 0 or pos - 1 + n > len(s):
        raise RapidError("ERR_OUTOFBND", f"StrPart({s!r}, {pos}, {n}): the part is outside the string")
    return s[pos - 1:pos - 1 + n]


@builtin("StrFind", "func", [P("Str", "string"), P("ChPos", "num"), P("Set", "string"),
                             P("NotInSet", "switch", optional=True, switch=True)], "num")
def _strfind(task, a):
    s, pos, chars = a["str"], _whole(a["chpos"], "ChPos"), a["set"]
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


@builtin("Present", "func", [P("OptPar", "anytype")], "bool")
def _present(task, a):  # handled by the interpreter (it needs the parameter, not its value)
    raise AssertionError("Present is evaluated by the interpreter")



# the chapters of the manual, each registering its instructions and functions
from controller.rapid.lang import egm_builtins as _egm_builtins  # noqa: E402,F401
from controller.rapid.lang import fileio as _fileio  # noqa: E402,F401
from controller.rapid.lang import sockets as _sockets  # noqa: E402,F401
from controller.rapid.lang import interrupts as _interrupts  # noqa: E402,F401
from controller.rapid.lang import iosignals as _iosignals  # noqa: E402,F401
from controller.rapid.lang import motion as _motion  # noqa: E402,F401
from controller.rapid.lang import multitask as _multitask  # noqa: E402,F401
from controller.rapid.lang import rawbytes as _rawbytes  # noqa: E402,F401
from controller.rapid.lang import rmq as _rmq  # noqa: E402,F401
from controller.rapid.lang import strings as _strings  # noqa: E402,F401
