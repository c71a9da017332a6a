"""Controller room (RAPID language): RAPID's data types and values.

Atomic values are Python values (num and dnum: float [assumed: held in double precision; the controller's
num is a 32-bit float, exact for whole numbers up to 2^23], bool, string of at most 80 characters). A record
is a `Rec` (its type and its components in order); an array is an `Arr`. Assignment copies (RAPID's value
semantics). Object types (iodev, socketdev, clock) hold a Python object the routines use.

The records are those of RAPID's data types reference, component names and order as there; conversions to
and from the controller's dataclasses (`controller.rapid.data`) are at the boundary with the motion API.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass

from controller.rapid.data import Pose, RobTarget, SpeedData, ToolData, WobjData, ZoneData

#: the most elements one array of a task's data may hold (its records counted as one each): a controller's
#: RAPID memory is a budget too [assumed: an IRC5 has a few MB of program memory; 10^6 elements is about 100 MB
#: of the twin's]. The environment variable TWIN_RAPID_DATA_ELEMENTS sets another.
DATA_BUDGET_ELEMENTS = int(os.environ.get("TWIN_RAPID_DATA_ELEMENTS", "") or 1_000_000)



def elements(dims) -> int:
    """How many elements an array of sizes ``dims`` holds (a negative size holds none), to compare with the
    budget before anything is built."""
    n = 1
    for k in dims:
        n *= max(0, int(k))
    return n


STRING_MAX = 80  # RAPID's string holds at most 80 characters

ATOMIC = {"num": 0.0, "dnum": 0.0, "bool": False, "string": ""}
ALIASES = {"errnum": "num", "intnum": "num", "tpnum": "num", "triggmode": "num", "identno": "num",
           "errdomain": "num", "errtype": "num", "socketstatus": "num", "opnum": "num", "byte": "num",
           "egmident": "num", "egmstopmode": "num", "egmframetype": "num", "egmstate": "num",
           "mecunit": "string", "inttypes": "num", "pathframe": "num", "syncident": "string",
           "taskid": "string", "rmqslot": "num",
           "aiotrigg": "num", "dionum": "num", "errstr": "string", "cirpathmode": "num",
           # the manuals' enumeration types, each an alias of num (their constants: `reference.toml`'s [constants])
           "symnum": "num", "event_type": "num", "handler_type": "num", "exec_level": "num", "icondata": "num",
           "buttondata": "num", "btnres": "num", "cfgdomain": "num", "signalorigin": "num", "opcalc": "num",
           "tunetype": "num", "sensorstate": "num"}
#: I/O signals (EIO.cfg): a name of one of these types reads as its value in an expression
SIGNAL_TYPES = ("signaldi", "signaldo", "signalai", "signalao", "signalgi", "signalgo")
SIGNAL_READS: set = set()  # (parameter type, signal type) pairs accepted besides equal types
OBJECT_TYPES = ("iodev", "socketdev", "clock", "dir", "rawbytes", "rmqmessage", "trapdata", "triggdata", "datapos",
                "shapedata") + SIGNAL_TYPES

RECORDS: dict[str, list[tuple[str, str]]] = {
    "pos": [("x", "num"), ("y", "num"), ("z", "num")],
    "orient": [("q1", "num"), ("q2", "num"), ("q3", "num"), ("q4", "num")],
    "pose": [("trans", "pos"), ("rot", "orient")],
    "confdata": [("cf1", "num"), ("cf4", "num"), ("cf6", "num"), ("cfx", "num")],
    "extjoint": [(f"eax_{c}", "num") for c in "abcdef"],
    "robjoint": [(f"rax_{i}", "num") for i in range(1, 7)],
    "robtarget": [("trans", "pos"), ("rot", "orient"), ("robconf", "confdata"), ("extax", "extjoint")],
    "jointtarget": [("robax", "robjoint"), ("extax", "extjoint")],
    "loaddata": [("mass", "num"), ("cog", "pos"), ("aom", "orient"), ("ix", "num"), ("iy", "num"), ("iz", "num")],
    "tooldata": [("robhold", "bool"), ("tframe", "pose"), ("tload", "loaddata")],
    "wobjdata": [("robhold", "bool"), ("ufprog", "bool"), ("ufmec", "string"), ("uframe", "pose"), ("oframe", "pose")],
    "speeddata": [("v_tcp", "num"), ("v_ori", "num"), ("v_leax", "num"), ("v_reax", "num")],
    "egm_minmax": [("min", "num"), ("max", "num")],
    "tasks": [("taskname", "string")],
    # World Zones (option 608-1): a zone's identity, set by WZLimSup/WZDOSet [doc: a record of one num, wz]
    "wztemporary": [("wz", "num")],
    "wzstationary": [("wz", "num")],
    "rmqheader": [("datatype", "string"), ("ndim", "num"), ("dim1", "num"), ("dim2", "num"), ("dim3", "num"),
                  ("dim4", "num"), ("dim5", "num")],
    "zonedata": [("finep", "bool"), ("pzone_tcp", "num"), ("pzone_ori", "num"), ("pzone_eax", "num"),
                 ("zone_ori", "num"), ("zone_leax", "num"), ("zone_reax", "num")],
}


def canonical(type_name: str) -> str:
    t = type_name.lower()
    return ALIASES.get(t, t)


#: the process options' data (Arc, 633-4): held as the aggregates a module writes, their components not read
#: [approximation: the twin moves ArcL as MoveL and runs no welding process]
PROCESS_TYPES = ("welddata", "seamdata", "weavedata", "trackdata", "arcdata")


def held_types() -> frozenset:
    """The data types held as the aggregates a module writes, their components not read: the process options'
    (`PROCESS_TYPES`) and every other type of the manuals (`controller.rapid.lang.reference`) the twin does not
    model (a module declaring one loads; an instruction that would use it is not emulated)."""
    global _HELD
    if _HELD is None:
        from controller.rapid.lang.reference import reference

        modelled = set(ATOMIC) | set(RECORDS) | set(OBJECT_TYPES) | set(ALIASES) | {"switch"}
        _HELD = frozenset(PROCESS_TYPES) | frozenset(t for t in reference().types if t not in modelled)
    return _HELD


_HELD = None


def known_type(type_name: str, user_records: dict | None = None) -> bool:
    t = canonical(type_name)
    return (t in ATOMIC or t in RECORDS or t in OBJECT_TYPES or t == "switch" or t in held_types()
            or bool(user_records and t in user_records))


@dataclass
class Rec:
    type: str
    values: list

    def fields(self, records=None) -> list[tuple[str, str]]:
        return (records or RECORDS)[self.type]

    def __repr__(self) -> str:
        return format_value(self)


@dataclass
class Arr:
    type: str
    values: list  # nested lists for more than one dimension

    def __repr__(self) -> str:
        return format_value(self)


class ObjectValue:
    """An iodev, socketdev or clock: a Python object behind a RAPID variable (never copied)."""

    def __init__(self, type_name: str, obj=None):
        self.type = type_name
        self.obj = obj

    def __deepcopy__(self, memo):
        return self

    def __repr__(self) -> str:
        return f"<{self.type}>"


def default_value(type_name: str, records: dict | None = None):
    """The value a VAR of this type starts with (0, FALSE, "", records of those)."""
    records = records or RECORDS
    t = canonical(type_name)
    if t in ATOMIC:
        return ATOMIC[t]
    if t in OBJECT_TYPES:
        return ObjectValue(t)
    if t in held_types():
        return []
    if t in records:
        return Rec(t, [default_value(ft, records) for _, ft in records[t]])
    raise KeyError(t)


def copy_value(v):
    """A value as an assignment copies it: records and arrays anew, all the way down (an object value, a
    number, a string or a bool is shared: it is never changed in place)."""
    if isinstance(v, Rec):
        return Rec(v.type, [_copy_item(x) for x in v.values])
    if isinstance(v, Arr):
        return Arr(v.type, [_copy_item(x) for x in v.values])
    return v


def _copy_item(x):
    if isinstance(x, (Rec, Arr)):
        return copy_value(x)
    if isinstance(x, list):  # an array's further dimensions
        return [_copy_item(y) for y in x]
    if isinstance(x, ObjectValue):
        return x
    return copy.deepcopy(x) if not isinstance(x, (int, float, str, bool, type(None))) else x


def format_num(x: float) -> str:
    """A num as RAPID writes it: whole numbers without decimals, others with up to 6 significant digits
    [assumed: TPWrite's default formatting]."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.6g}"


def format_value(v) -> str:
    if isinstance(v, bool):
        return "TRUE" if v else "FALSE"
    if isinstance(v, float):
        return format_num(v)
    if isinstance(v, str):
        return v
    if isinstance(v, Rec):
        return "[" + ",".join(format_value(x) if not isinstance(x, str) else f'"{x}"' for x in v.values) + "]"
    if isinstance(v, Arr):
        return "{" + ",".join(format_value(x) for x in v.values) + "}"
    return repr(v)


# ---------------------------------------------------------------------- to and from the motion API
def _nums(rec: Rec) -> list[float]:
    return [float(x) for x in rec.values]


def to_pose(rec: Rec) -> Pose:
    return Pose(tuple(_nums(rec.values[0])), tuple(_nums(rec.values[1])))


def from_pose(p: Pose) -> Rec:
    return Rec("pose", [Rec("pos", [float(x) for x in p.trans]), Rec("orient", [float(x) for x in p.rot])])


def to_robtarget(rec: Rec) -> RobTarget:
    return RobTarget(tuple(_nums(rec.values[0])), tuple(_nums(rec.values[1])),
                     tuple(int(x) for x in _nums(rec.values[2])), tuple(_nums(rec.values[3])))


def from_robtarget(p: RobTarget) -> Rec:
    return Rec("robtarget", [Rec("pos", [float(x) for x in p.trans]), Rec("orient", [float(x) for x in p.rot]),
                             Rec("confdata", [float(x) for x in p.robconf]), Rec("extjoint", [float(x) for x in p.extax])])


def to_speed(rec: Rec) -> SpeedData:
    return SpeedData(*_nums(rec))


def from_speed(s: SpeedData) -> Rec:
    return Rec("speeddata", [float(s.v_tcp), float(s.v_ori), float(s.v_leax), float(s.v_reax)])


def to_zone(rec: Rec) -> ZoneData:
    return ZoneData(bool(rec.values[0]), *[float(x) for x in rec.values[1:]])


def from_zone(z: ZoneData) -> Rec:
    return Rec("zonedata", [bool(z.finep), float(z.pzone_tcp), float(z.pzone_ori), float(z.pzone_eax),
                            float(z.zone_ori), float(z.zone_leax), float(z.zone_reax)])


def to_wobj(rec: Rec) -> WobjData:
    v = rec.values
    return WobjData(bool(v[0]), bool(v[1]), str(v[2]), to_pose(v[3]), to_pose(v[4]))


def from_wobj(w: WobjData) -> Rec:
    return Rec("wobjdata", [bool(w.robhold), bool(w.ufprog), str(w.ufmec), from_pose(w.uframe), from_pose(w.oframe)])


def to_tool(rec: Rec) -> ToolData:
    v = rec.values
    mass = float(v[2].values[0]) if isinstance(v[2], Rec) else 0.001
    return ToolData(bool(v[0]), to_pose(v[1]), mass)


def from_tool(t: ToolData) -> Rec:
    load = Rec("loaddata", [float(t.mass_kg), Rec("pos", [0.0, 0.0, 0.0]), Rec("orient", [1.0, 0.0, 0.0, 0.0]),
                            0.0, 0.0, 0.0])
    return Rec("tooldata", [bool(t.robhold), from_pose(t.tframe), load])
