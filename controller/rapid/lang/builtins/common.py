"""Controller room (RAPID language, built-ins): helpers the chapters share (whole numbers, strings within the
limit, the move instructions' parameters, a routine's \\WObj)."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.rapid.data import WobjData
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import P


# ---------------------------------------------------------------------- helpers
def whole(x: float, what: str) -> int:
    if x != int(x):
        raise RapidError("ERR_NOTINTVAL", f"{what} must be a whole number, got {V.format_num(x)}")
    return int(x)


def checked_str(task, s: str) -> str:
    if len(s) > V.STRING_MAX:
        raise RapidError("ERR_STRTOOLONG", f"a string holds at most {V.STRING_MAX} characters, got {len(s)}")
    return s


# ---------------------------------------------------------------------- motion
MOVE_PARAMS = [P("ToPoint", "robtarget"), P("ID", "num", optional=True), P("Speed", "speeddata"),
         P("V", "num", optional=True), P("T", "num", optional=True), P("Zone", "zonedata"),
         P("Z", "num", optional=True), P("Inpos", "anytype", optional=True), P("Tool", "tooldata"),
         P("WObj", "wobjdata", optional=True), P("Conc", "switch", optional=True, switch=True),
         P("Corr", "switch", optional=True, switch=True)]


def joints_rad(rec: V.Rec):
    import numpy as np

    return np.radians([float(x) for x in rec.values[0].values])


def wobj_arg(a) -> WobjData:
    """A routine's \\WObj argument, or wobj0 (the base frame) without it."""
    return V.to_wobj(a["wobj"]) if "wobj" in a else WobjData()
