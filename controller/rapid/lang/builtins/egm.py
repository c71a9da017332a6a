"""Controller room (RAPID language): the EGM instructions (position guidance), after the Application manual
"Externally Guided Motion": EGMGetId, EGMSetupUC, EGMActJoint, EGMActPose, EGMRunJoint, EGMRunPose, EGMStop,
EGMReset, EGMGetState; path correction (EGMActMove, EGMMoveL, EGMMoveC) is refused by name. The robot's side of
the protocol is `controller.egm.robot`."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.common import wobj_arg
from controller.rapid.lang.builtins.registry import P, builtin, not_emulated

#: EGM's predefined data [doc names; the numbers are the twin's, assumed]
EGM_PREDEFINED = {
    "rob_1": ("mecunit", "ROB_1"),
    "egm_stop_hold": ("egmstopmode", 0.0), "egm_stop_ramp_down": ("egmstopmode", 1.0),
    "egm_frame_base": ("egmframetype", 0.0), "egm_frame_tool": ("egmframetype", 1.0),
    "egm_frame_wobj": ("egmframetype", 2.0), "egm_frame_world": ("egmframetype", 3.0),
    "egm_frame_joint": ("egmframetype", 4.0),
    "egm_state_disconnected": ("egmstate", 0.0), "egm_state_connected": ("egmstate", 1.0),
    "egm_state_running": ("egmstate", 2.0),
}
EGM_STATES = {"disconnected": 0.0, "connected": 1.0, "running": 2.0}
AXES = ("J1", "J2", "J3", "J4", "J5", "J6")
POSE_AXES = ("x", "y", "z", "rx", "ry", "rz")


def _egm(task):
    from controller.egm.robot import EgmRobot

    c = task.c
    if getattr(c, "egm", None) is None:
        c.egm = EgmRobot(c, getattr(c, "uc_devices", None))
        task.open_objects.append(c.egm)
    return c.egm


def _bounds(a, names) -> dict:
    out = {}
    for i, n in enumerate(names):
        v = a.get(n.lower())
        if isinstance(v, V.Rec):
            lo, hi = (float(x) for x in v.values)
            if lo > hi:
                raise RapidError("ERR_ARGVALUE", f"\\{n}: egm_minmax [{lo:g}, {hi:g}] has min above max")
            out[i] = (lo, hi)
    return out


@builtin("EGMGetId", "proc", [P("EGMid", "egmident", "var")])
def _get_id(task, a):
    a["egmid"].set(float(_egm(task).get_id()))


@builtin("EGMSetupUC", "proc", [P("MecUnit", "mecunit"), P("EGMid", "egmident", "var"), P("ExtConfigName", "string"),
                                P("UCDevice", "string"), P("Joint", "switch", optional=True, switch=True),
                                P("Pose", "switch", optional=True, switch=True),
                                P("PathCorr", "switch", optional=True, switch=True),
                                P("APTR", "switch", optional=True, switch=True),
                                P("CommTimeout", "num", optional=True)])
def _setup_uc(task, a):
    if "aptr" in a:
        raise RapidError("ERR_NOT_EMULATED", "EGMSetupUC \\APTR (path correction with time) is not emulated; "
                         "use \\PathCorr")
    modes = [m for m in ("joint", "pose", "pathcorr") if m in a]
    if len(modes) != 1:
        raise RapidError("ERR_ARGVALUE", "EGMSetupUC needs one of \\Joint, \\Pose or \\PathCorr")
    _egm(task).setup(a["egmid"].get(), a["ucdevice"], modes[0], a.get("commtimeout"))


def _activate(task, a, names):
    from controller.rapid.tables import TOOL0

    s = _egm(task).session(a["egmid"].get())
    s.wobj = wobj_arg(a)
    s.tool = V.to_tool(a["tool"]) if "tool" in a else TOOL0
    if "lpfilter" in a:
        if not 0 < a["lpfilter"] <= 1000:
            raise RapidError("ERR_ARGVALUE", "\\LpFilter is a bandwidth in Hz, in (0, 1000]")
        s.lp_hz = a["lpfilter"]
    if "maxspeeddeviation" in a:  # degrees per second [doc]
        import math

        if not a["maxspeeddeviation"] > 0:
            raise RapidError("ERR_ARGVALUE", "\\MaxSpeedDeviation must be > 0 (degrees per second)")
        s.max_speed_dev = math.radians(a["maxspeeddeviation"])
    s.bounds = _bounds(a, names)
    return s


_ACT = [P("EGMid", "egmident", "var"), P("StreamStart", "switch", optional=True, switch=True),
        P("Tool", "tooldata", optional=True), P("WObj", "wobjdata", optional=True), P("TLoad", "loaddata", optional=True)]
_TAIL = [P("LpFilter", "num", optional=True), P("SampleRate", "num", optional=True),
         P("MaxPosDeviation", "num", optional=True), P("MaxSpeedDeviation", "num", optional=True)]


@builtin("EGMActJoint", "proc", _ACT + [P(n, "egm_minmax", optional=True) for n in AXES] + _TAIL)
def _act_joint(task, a):
    s = _activate(task, a, AXES)
    if s.mode != "joint":
        raise RapidError("ERR_ARGVALUE", "EGMActJoint on an identity set up for poses (EGMSetupUC \\Pose)")


@builtin("EGMActPose", "proc", _ACT + [P("CorrFrame", "pose"), P("CorrFrType", "egmframetype"),
                                       P("SensorFrame", "pose"), P("SensorFrType", "egmframetype")]
         + [P(n, "egm_minmax", optional=True) for n in POSE_AXES] + _TAIL)
def _act_pose(task, a):
    s = _activate(task, a, POSE_AXES)
    if s.mode != "pose":
        raise RapidError("ERR_ARGVALUE", "EGMActPose on an identity set up for joints (EGMSetupUC \\Joint)")
    frame_type = int(a["corrfrtype"])
    if frame_type not in (0, 2):
        raise RapidError("ERR_NOT_EMULATED", "EGMActPose: the twin corrects in EGM_FRAME_BASE or EGM_FRAME_WOBJ")
    corr = V.to_pose(a["corrframe"])
    if frame_type == 0:  # in the base: the work object does not apply
        from controller.rapid.data import WobjData

        s.wobj = WobjData()
    s.corr_frame = corr


def _run(names):
    def impl(task, a):
        ident = a["egmid"].get()
        if "nowaitcond" in a:
            raise RapidError("ERR_NOT_EMULATED", "\\NoWaitCond (a run that goes on beside the program) is not emulated")
        cond = a.get("condtime", 1.0)
        ramp = a.get("rampintime", 0.0)
        gain = a.get("poscorrgain", 1.0)
        if cond < 0 or ramp < 0:
            raise RapidError("ERR_ARGVALUE", "\\CondTime and \\RampInTime must be >= 0 s")
        if not 0.0 <= gain <= 1.0:
            raise RapidError("ERR_ARGVALUE", "\\PosCorrGain must be in [0, 1]")
        # \RampOutTime: the run ends in a hold at the last reference [assumed: no ramp-out motion is emulated]
        yield from _egm(task).run(ident, cond, ramp, gain)
    return impl


_RUN_TAIL = [P("NoWaitCond", "switch", optional=True, switch=True), P("CondTime", "num", optional=True), P("RampInTime", "num", optional=True),
             P("RampOutTime", "num", optional=True), P("Offset", "pose", optional=True),
             P("PosCorrGain", "num", optional=True)]
builtin("EGMRunJoint", "proc", [P("EGMid", "egmident", "var"), P("Mode", "egmstopmode")]
        + [P(n, "switch", optional=True, switch=True) for n in AXES] + _RUN_TAIL, waits=True)(_run(AXES))
builtin("EGMRunPose", "proc", [P("EGMid", "egmident", "var"), P("Mode", "egmstopmode")]
        + [P(n, "switch", optional=True, switch=True) for n in ("X", "Y", "Z", "Rx", "Ry", "Rz")] + _RUN_TAIL,
        waits=True)(_run(POSE_AXES))


@builtin("EGMStop", "proc", [P("EGMid", "egmident", "var"), P("Mode", "egmstopmode"),
                             P("RampOutTime", "num", optional=True)])
def _stop(task, a):
    _egm(task).session(a["egmid"].get()).state = "connected"


@builtin("EGMReset", "proc", [P("EGMid", "egmident", "var")])
def _reset(task, a):
    _egm(task).reset(a["egmid"].get())


@builtin("EGMGetState", "func", [P("EGMid", "egmident", "var")], "egmstate")
def _get_state(task, a):
    s = _egm(task).sessions.get(int(a["egmid"].get()))
    return EGM_STATES[s.state] if s is not None else 0.0


@builtin("EGMActMove", "proc", [P("EGMid", "egmident", "var"), P("SensorFrame", "pose"),
                                P("SampleRate", "num", optional=True), P("LpFilter", "num", optional=True)])
def _act_move(task, a):
    s = _egm(task).session(a["egmid"].get())
    if s.mode != "pathcorr":
        raise RapidError("ERR_ARGVALUE", "EGMActMove on an identity not set up with EGMSetupUC \\PathCorr")
    if "lpfilter" in a:
        s.lp_hz = a["lpfilter"]
    s.path_active = True


@builtin("EGMMoveL", "proc", [P("EGMid", "egmident", "var"), P("ToPoint", "robtarget"), P("Speed", "speeddata"),
                              P("Zone", "zonedata"), P("Tool", "tooldata"), P("WObj", "wobjdata", optional=True),
                              P("NoCorr", "switch", optional=True, switch=True)], waits=True)
def _egm_move_l(task, a):
    wobj = wobj_arg(a)
    yield from _egm(task).move_l(a["egmid"].get(), V.to_robtarget(a["topoint"]), V.to_speed(a["speed"]),
                                 V.to_zone(a["zone"]), wobj, V.to_tool(a["tool"]))


not_emulated("EGMMoveC", "proc", [P("EGMid", "egmident", "var"), P("CirPoint", "robtarget"), P("ToPoint", "robtarget"),
                                  P("Speed", "speeddata"), P("Zone", "zonedata"), P("Tool", "tooldata"),
                                  P("WObj", "wobjdata", optional=True), P("NoCorr", "switch", optional=True, switch=True)],
             why="path correction on a circle; use EGMMoveL")
not_emulated("EGMStreamStart", "proc", [P("EGMid", "egmident", "var"), P("SampleRate", "num", optional=True)],
             why="EGM position streaming without a motion (the twin streams while EGM moves the robot)")
not_emulated("EGMStreamStop", "proc", [P("EGMid", "egmident", "var")],
             why="EGM position streaming without a motion (the twin streams while EGM moves the robot)")

