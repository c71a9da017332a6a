"""Controller room (RAPID language, built-ins): World Zones (option 608-1) — shapes (WZBoxDef, WZCylDef,
WZSphDef), a limited zone (WZLimSup) and an output zone (WZDOSet), temporary zones enabled, disabled and freed
(WZEnable, WZDisable, WZFree), after the RAPID reference manual's instructions of those names; the supervision
itself is the controller's (`controller.irc5.worldzones`). Joint-space zones (WZHomeJointDef, WZLimJointDef)
load and are named as not emulated when they run."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.irc5.worldzones import POLL_S, Shape, Zone
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.interrupts import WORLD_ZONE_POLL
from controller.rapid.lang.builtins.registry import P, builtin, not_emulated

_SIDE = [P("Inside", "switch", optional=True, switch=True), P("Outside", "switch", optional=True, switch=True)]
_KIND = [P("Temp", "switch", optional=True, switch=True), P("Stat", "switch", optional=True, switch=True)]


def _inside(a, name: str) -> bool:
    if ("inside" in a) == ("outside" in a):
        raise RapidError("ERR_ARGVALUE", f"{name}: give exactly one of \\Inside and \\Outside")
    return "inside" in a


def _pos(rec) -> tuple:
    return tuple(float(x) for x in rec.values)


def _define(a, shape: Shape) -> None:
    a["shape"].set(V.ObjectValue("shapedata", shape))


@builtin("WZBoxDef", "proc", [*_SIDE, P("Shape", "shapedata", "var"), P("LowPoint", "pos"), P("HighPoint", "pos")])
def _box(task, a):
    lo, hi = _pos(a["lowpoint"]), _pos(a["highpoint"])
    if any(x == y for x, y in zip(lo, hi)):
        raise RapidError("ERR_ARGVALUE", f"WZBoxDef: the box {list(lo)}-{list(hi)} mm has no volume (a side of 0)")
    _define(a, Shape("box", lo, hi, inside=_inside(a, "WZBoxDef")))


@builtin("WZCylDef", "proc", [*_SIDE, P("Shape", "shapedata", "var"), P("CentrePoint", "pos"), P("Radius", "num"),
                               P("Height", "num")])
def _cylinder(task, a):
    if a["radius"] <= 0 or a["height"] == 0:
        raise RapidError("ERR_ARGVALUE", "WZCylDef: the radius is > 0 mm and the height not 0")
    _define(a, Shape("cylinder", _pos(a["centrepoint"]), r=a["radius"], h=a["height"], inside=_inside(a, "WZCylDef")))


@builtin("WZSphDef", "proc", [*_SIDE, P("Shape", "shapedata", "var"), P("CentrePoint", "pos"), P("Radius", "num")])
def _sphere(task, a):
    if a["radius"] <= 0:
        raise RapidError("ERR_ARGVALUE", "WZSphDef: the radius is > 0 mm")
    _define(a, Shape("sphere", _pos(a["centrepoint"]), r=a["radius"], inside=_inside(a, "WZSphDef")))


def _install(task, a, name: str, kind: str, **extra) -> Zone:
    """A zone of the shape, its number written into the WorldZone data (wztemporary or wzstationary)."""
    if ("temp" in a) == ("stat" in a):
        raise RapidError("ERR_ARGVALUE", f"{name}: give exactly one of \\Temp and \\Stat")
    shape = a["shape"].obj if isinstance(a["shape"], V.ObjectValue) else None
    if not isinstance(shape, Shape):
        raise RapidError("ERR_ARGVALUE", f"{name}: the shape is not defined (WZBoxDef, WZCylDef or WZSphDef first)")
    ref = a["worldzone"]
    data = ref.get()
    want = "wztemporary" if "temp" in a else "wzstationary"
    if not isinstance(data, V.Rec) or data.type != want:
        raise RapidError("ERR_ARGVALUE", f"{name} \\{'Temp' if 'temp' in a else 'Stat'}: WorldZone is a {want}")
    zones = task.c.world_zones
    zone = zones.add(Zone(zones.new_number(), ref.cell.name, shape, kind, stationary="stat" in a, owner=task.name,
                          **extra))
    ref.set(V.Rec(want, [float(zone.number)]))
    return zone


@builtin("WZLimSup", "proc", [*_KIND, P("WorldZone", "anytype", "inout"), P("Shape", "shapedata")])
def _lim_sup(task, a):
    """A limited zone: the robot's TCP may not enter it; a move that would is ERR_WORLDZONE."""
    _install(task, a, "WZLimSup", "limit")


@builtin("WZDOSet", "proc", [*_KIND, P("WorldZone", "anytype", "inout"), P("Inside", "switch", optional=True, switch=True),
                              P("Before", "switch", optional=True, switch=True), P("Shape", "shapedata"),
                              P("Signal", "signaldo"), P("SetValue", "dionum")])
def _do_set(task, a):
    """An output zone: Signal is SetValue while the TCP is in it (\\Inside) or about to enter it (\\Before)."""
    if ("inside" in a) == ("before" in a):
        raise RapidError("ERR_ARGVALUE", "WZDOSet: give exactly one of \\Inside and \\Before")
    if a["setvalue"] not in (0.0, 1.0):
        raise RapidError("ERR_ARGVALUE", "WZDOSet: SetValue is 0 or 1")
    _install(task, a, "WZDOSet", "output", before="before" in a, signal=a["signal"].name, value=a["setvalue"])
    if not any(tm[1] == WORLD_ZONE_POLL for tm in task.timers):
        task.timers.append([task.c.now, WORLD_ZONE_POLL, POLL_S])  # the outputs follow the TCP from now on
    from controller.rapid.lang.builtins.interrupts import poll_world_zones

    poll_world_zones(task, task.c.now)


def _zone(task, a, name: str) -> Zone:
    data = a["worldzone"].get()
    zone = task.c.world_zones.zones.get(int(data.values[0])) if isinstance(data, V.Rec) else None
    if zone is None:
        raise RapidError("ERR_ARGVALUE", f"{name}: the world zone is not installed (WZLimSup or WZDOSet first)")
    if zone.stationary:
        raise RapidError("ERR_ARGVALUE", f"{name}: {zone.name} is a stationary zone: always active")
    return zone


@builtin("WZEnable", "proc", [P("WorldZone", "wztemporary", "inout")])
def _enable(task, a):
    _zone(task, a, "WZEnable").enabled = True


@builtin("WZDisable", "proc", [P("WorldZone", "wztemporary", "inout")])
def _disable(task, a):
    _zone(task, a, "WZDisable").enabled = False


@builtin("WZFree", "proc", [P("WorldZone", "wztemporary", "inout")])
def _free(task, a):
    zone = _zone(task, a, "WZFree")
    del task.c.world_zones.zones[zone.number]
    a["worldzone"].set(V.Rec("wztemporary", [0.0]))


not_emulated("WZHomeJointDef", "proc", [*_SIDE, P("Shape", "shapedata", "var"), P("MiddleJointVal", "jointtarget"),
                                         P("DeltaJointVal", "jointtarget")], why="a zone in joint space")
not_emulated("WZLimJointDef", "proc", [*_SIDE, P("Shape", "shapedata", "var"), P("LowJointVal", "jointtarget"),
                                        P("HighJointVal", "jointtarget")], why="a zone in joint space")
