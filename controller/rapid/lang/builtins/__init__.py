"""Controller room (RAPID language): the predefined routines and data, one module per chapter of the manual.

`registry` holds the signatures and implementations and imports no chapter; each chapter registers its own
(`registry.builtin`); this package imports the chapters in `CHAPTERS`, explicitly, so that importing it makes
every routine known. Adding an instruction is a function in its chapter (or a new chapter listed here) and a
test. `predefined_data` is every predefined data object (tool0, the speed and zone tables, TRUE/FALSE, pi,
the error numbers, and what the chapters add to `registry.PREDEFINED`).
"""

from __future__ import annotations

import math

from controller.rapid.data import WobjData
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins import (
    config,
    core,
    egm,
    fileio,
    interrupts,
    iosignals,
    motion,
    multitask,
    rawbytes,
    rmq,
    sockets,
    strings,
    worldzones,
)
from controller.rapid.lang.builtins.registry import (
    BUILTINS,
    PREDEFINED,
    P,
    Sig,
    builtin,
    match_args,
    not_emulated,
    routine_sig,
)
from controller.rapid.lang.errors import ERR_NUMBERS
from controller.rapid.tables import SPEEDS, TOOL0, ZONES

from controller.rapid.lang.builtins.registry import recognise  # noqa: E402
from controller.rapid.lang.reference import reference  # noqa: E402

#: the chapters, in the manual's order of topics (each module registers its routines when imported)
CHAPTERS = (core, motion, iosignals, fileio, strings, sockets, rawbytes, interrupts, multitask, rmq, egm, config, worldzones)

# the manuals' other routines: recognised (they load), not emulated (ERR_NOT_EMULATED when they run)
for _kind, _names in (("proc", reference().instructions), ("func", reference().functions)):
    for _name in _names:
        if _name.lower() not in BUILTINS:
            recognise(_name, _kind)

__all__ = ["BUILTINS", "CHAPTERS", "PREDEFINED", "P", "Sig", "builtin", "match_args", "not_emulated",
           "predefined_data", "routine_sig"]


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
    d.update(egm.EGM_PREDEFINED)
    for name, s in SPEEDS.items():
        d[name.lower()] = ("speeddata", V.from_speed(s))
    for name, z in ZONES.items():
        d[name.lower()] = ("zonedata", V.from_zone(z))
    for name, num in ERR_NUMBERS.items():
        d[name] = ("errnum", float(num))
    d.update(PREDEFINED)
    for name, t, number in reference().constants:  # the manuals' enumeration constants the chapters do not define
        d.setdefault(name.lower(), (t, number))
    return d
