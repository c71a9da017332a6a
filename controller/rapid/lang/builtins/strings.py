"""Controller room (RAPID language): strings, time and frames — ``StrMatch``, ``StrMemb``, ``StrOrder``,
``StrMap``, ``StrFormat``, ``NumToStr`` (with ``\\Exp``), ``DecToHex``, ``HexToDec``, ``CDate``, ``CTime``,
``GetTime``, ``OrientZYX``, ``EulerZYX``, ``NOrient``, ``PoseMult``, ``PoseInv``, ``PoseVect``.

After the RAPID reference manual (Functions); where it is silent the choice is tagged [assumed]. CDate is
"YYYY-MM-DD" and CTime "HH:MM:SS" [code: public modules slice them so]; both are the host's local time.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.common import checked_str, whole
from controller.rapid.lang.builtins.registry import P, builtin


@builtin("StrMatch", "func", [P("Str", "string"), P("ChPos", "num"), P("Pattern", "string")], "num")
def _str_match(task, a):
    """The position of ``Pattern`` in ``Str`` from ChPos, or StrLen + 1 when it is not there [doc]."""
    s, pos = a["str"], whole(a["chpos"], "ChPos")
    if pos < 1 or pos > len(s) + 1:
        raise RapidError("ERR_OUTOFBND", f"StrMatch: ChPos {pos} is outside the string")
    i = s.find(a["pattern"], pos - 1)
    return float(i + 1) if i >= 0 else float(len(s) + 1)


@builtin("StrMemb", "func", [P("Str", "string"), P("ChPos", "num"), P("Set", "string")], "bool")
def _str_memb(task, a):
    s, pos = a["str"], whole(a["chpos"], "ChPos")
    if pos < 1 or pos > len(s):
        raise RapidError("ERR_OUTOFBND", f"StrMemb: ChPos {pos} is outside the string")
    return s[pos - 1] in a["set"]


@builtin("StrOrder", "func", [P("Str1", "string"), P("Str2", "string"), P("Order", "string")], "bool")
def _str_order(task, a):
    """TRUE when Str1 comes before Str2 (or equals it) in the order of the characters of Order; characters not
    in Order come after those in it, by their code [doc]."""
    order = {ch: i for i, ch in enumerate(a["order"])}

    def key(s):
        return [(order[ch], 0) if ch in order else (len(order), ord(ch)) for ch in s]
    return key(a["str1"]) <= key(a["str2"])


@builtin("StrMap", "func", [P("Str", "string"), P("FromMap", "string"), P("ToMap", "string")], "string")
def _str_map(task, a):
    fm, tm = a["frommap"], a["tomap"]
    if len(fm) != len(tm):
        raise RapidError("ERR_ARGVALUE", "StrMap: FromMap and ToMap have the same length")
    table = {f: t for f, t in zip(fm, tm)}
    return "".join(table.get(ch, ch) for ch in a["str"])


@builtin("StrFormat", "func", [P("FormatStr", "string"), *[P(f"Arg{i}", "string", optional=True) for i in range(1, 11)]],
         "string")
def _str_format(task, a):
    """``{1}``..``{10}`` in FormatStr replaced by \\Arg1..\\Arg10 [code: abb_motion_program_exec]; an argument
    not given leaves its place empty [assumed]."""
    out = a["formatstr"]
    for i in range(10, 0, -1):
        out = out.replace("{" + str(i) + "}", a.get(f"arg{i}", ""))
    return checked_str(task, out)


@builtin("NumToStr", "func", [P("Val", "num"), P("Dec", "num"), P("Exp", "switch", optional=True, switch=True)],
         "string")
def _num_to_str(task, a):
    dec = whole(a["dec"], "NumToStr's Dec")
    if dec < 0:
        raise RapidError("ERR_ARGVALUE", "NumToStr's Dec must be >= 0")
    if "exp" in a:
        return checked_str(task, f"{a['val']:.{dec}E}".replace("E+0", "E+").replace("E-0", "E-"))  # 1.23E+2 [assumed]
    f = 10.0 ** dec
    x = math.floor(abs(a["val"]) * f + 0.5) / f * (1 if a["val"] >= 0 else -1)  # half away from zero [assumed]
    return checked_str(task, f"{x:.{dec}f}")


@builtin("DecToHex", "func", [P("Str", "string")], "string")
def _dec_to_hex(task, a):
    s = a["str"]
    if not s.isdigit():
        raise RapidError("ERR_ARGVALUE", f"DecToHex: {s!r} is not a decimal number (digits only)")
    n = int(s)
    if n > 0xFFFFFFFF:
        raise RapidError("ERR_ARGVALUE", "DecToHex: at most 4294967295")
    return f"{n:X}"


@builtin("HexToDec", "func", [P("Str", "string")], "string")
def _hex_to_dec(task, a):
    s = a["str"]
    try:
        n = int(s, 16)
    except ValueError:
        raise RapidError("ERR_ARGVALUE", f"HexToDec: {s!r} is not a hexadecimal number") from None
    if n < 0 or n > 0xFFFFFFFF:
        raise RapidError("ERR_ARGVALUE", "HexToDec: at most FFFFFFFF")
    return str(n)


builtin("CDate", "func", [], "string")(lambda task, a: time.strftime("%Y-%m-%d"))
builtin("CTime", "func", [], "string")(lambda task, a: time.strftime("%H:%M:%S"))


@builtin("GetTime", "func", [P(k, "switch", optional=True, switch=True) for k in ("WDay", "Hour", "Min", "Sec")], "num")
def _get_time(task, a):
    """\\WDay 1 (Monday) .. 7, \\Hour, \\Min, \\Sec of the host's clock [doc; Monday = 1 assumed]."""
    t = time.localtime()
    keys = [k for k in ("wday", "hour", "min", "sec") if k in a]
    if len(keys) != 1:
        raise RapidError("ERR_ARGVALUE", "GetTime takes one of \\WDay, \\Hour, \\Min, \\Sec")
    return float({"wday": t.tm_wday + 1, "hour": t.tm_hour, "min": t.tm_min, "sec": t.tm_sec}[keys[0]])


# ---------------------------------------------------------------------- frames (quaternions q1 = w)
def _quat(rec: V.Rec) -> pin.Quaternion:
    q1, q2, q3, q4 = rec.values
    return pin.Quaternion(q1, q2, q3, q4)


def _orient(q: pin.Quaternion) -> V.Rec:
    q = q.normalized()
    if q.w < 0:
        q = pin.Quaternion(-q.w, -q.x, -q.y, -q.z)
    return V.Rec("orient", [float(q.w), float(q.x), float(q.y), float(q.z)])


def _check_unit(rec: V.Rec) -> None:
    n = math.sqrt(sum(x * x for x in rec.values))
    if abs(n - 1.0) > 1e-3:
        raise RapidError("ERR_ILLQUAT", f"the orient {V.format_value(rec)} is not normalised (|q| = {n:.4f}): NOrient it")


@builtin("OrientZYX", "func", [P("ZAngle", "num"), P("YAngle", "num"), P("XAngle", "num")], "orient")
def _orient_zyx(task, a):
    """The rotation about z, then the new y, then the new x (degrees) [doc]."""
    R = (pin.utils.rotate("z", math.radians(a["zangle"])) @ pin.utils.rotate("y", math.radians(a["yangle"]))
         @ pin.utils.rotate("x", math.radians(a["xangle"])))
    return _orient(pin.Quaternion(R))


@builtin("EulerZYX", "func", [P("X", "switch", optional=True, switch=True), P("Y", "switch", optional=True, switch=True),
                              P("Z", "switch", optional=True, switch=True), P("Rotation", "orient")], "num")
def _euler_zyx(task, a):
    keys = [k for k in "xyz" if k in a]
    if len(keys) != 1:
        raise RapidError("ERR_ARGVALUE", "EulerZYX takes one of \\X, \\Y, \\Z")
    _check_unit(a["rotation"])
    R = _quat(a["rotation"]).normalized().toRotationMatrix()
    y = math.asin(-max(-1.0, min(1.0, R[2, 0])))
    if abs(R[2, 0]) < 1 - 1e-12:
        z, x = math.atan2(R[1, 0], R[0, 0]), math.atan2(R[2, 1], R[2, 2])
    else:  # gimbal lock: all of the rotation about z [assumed]
        z, x = math.atan2(-R[0, 1], R[1, 1]), 0.0
    return math.degrees({"x": x, "y": y, "z": z}[keys[0]])


@builtin("NOrient", "func", [P("Rotation", "orient")], "orient")
def _norient(task, a):
    n = math.sqrt(sum(x * x for x in a["rotation"].values))
    if n < 1e-9:
        raise RapidError("ERR_ILLQUAT", "NOrient: the orient is zero")
    return V.Rec("orient", [x / n for x in a["rotation"].values])


def _se3(rec: V.Rec) -> pin.SE3:
    t = np.array(rec.values[0].values, dtype=float)
    _check_unit(rec.values[1])
    return pin.SE3(_quat(rec.values[1]).normalized().toRotationMatrix(), t)


def _pose(T: pin.SE3) -> V.Rec:
    return V.Rec("pose", [V.Rec("pos", [float(x) for x in T.translation]), _orient(pin.Quaternion(T.rotation))])


builtin("PoseMult", "func", [P("Pose1", "pose"), P("Pose2", "pose")], "pose")(
    lambda task, a: _pose(_se3(a["pose1"]) * _se3(a["pose2"])))
builtin("PoseInv", "func", [P("Pose", "pose")], "pose")(lambda task, a: _pose(_se3(a["pose"]).inverse()))


@builtin("PoseVect", "func", [P("Pose", "pose"), P("Pos", "pos")], "pos")
def _pose_vect(task, a):
    p = _se3(a["pose"]).act(np.array(a["pos"].values, dtype=float))
    return V.Rec("pos", [float(x) for x in p])
