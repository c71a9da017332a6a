"""Controller room (RAPID language): RobotWare options — which data types and routines each option adds, so
that a module using them loads only where the option is installed, as on a real controller ("option X is not
installed" at load, naming the option and the name that needs it).

The installed options come from the system folder (``BACKINFO/system.xml``'s option names, as a controller's
backup lists them) or from ``--options``; without either, every option the twin emulates is taken as installed
(the twin's default: a module checked alone loads as it did). Names are matched without their number and case
(``"608-1 World Zones"``, ``"World Zones"`` and ``"world zones"`` are one option). The table lists what the twin
knows of each option [doc: the RAPID reference manual names each instruction's option]; an option's names the
twin does not list load as any unknown name does.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Option:
    code: str
    name: str
    types: frozenset
    routines: frozenset

    @property
    def title(self) -> str:
        return f"{self.code} {self.name}"


def _o(code, name, types=(), routines=()):
    return Option(code, name, frozenset(t.lower() for t in types), frozenset(r.lower() for r in routines))


OPTIONS = (
    _o("608-1", "World Zones", ("shapedata", "wztemporary", "wzstationary"),
       ("WZBoxDef", "WZCylDef", "WZSphDef", "WZLimSup", "WZDOSet", "WZEnable", "WZDisable", "WZFree",
        "WZHomeJointDef", "WZLimJointDef")),
    _o("689-1", "Externally Guided Motion", ("egmident", "egmstopmode", "egmframetype", "egmstate", "egm_minmax"),
       ("EGMGetId", "EGMSetupUC", "EGMActJoint", "EGMActPose", "EGMRunJoint", "EGMRunPose", "EGMStop", "EGMReset",
        "EGMGetState", "EGMActMove", "EGMMoveL", "EGMMoveC")),
    _o("623-1", "Multitasking", ("syncident", "tasks"), ("WaitSyncTask",)),
    _o("633-4", "Arc", ("welddata", "seamdata", "weavedata", "trackdata", "arcdata"),
       ("ArcL", "ArcC", "ArcLStart", "ArcLEnd", "ArcCStart", "ArcCEnd")),
)

BY_TYPE = {t: o for o in OPTIONS for t in o.types}
BY_ROUTINE = {r: o for o in OPTIONS for r in o.routines}


def _key(name: str) -> str:
    return re.sub(r"^\s*\d+-\d+\s+", "", name).strip().lower()


def installed(names) -> frozenset:
    """The options (their `Option.name`, lower case) that ``names`` install; unknown names are kept as given
    (a real system lists many the twin has no table for)."""
    return frozenset(_key(n) for n in names if n and n.strip())


def missing(option: Option, have: frozenset | None) -> bool:
    return have is not None and option.name.lower() not in have


#: the most of a system.xml the twin reads for its options
MAX_SYSTEM_XML = 1_000_000


def options_of_system_xml(text: str) -> list[str]:
    """The option names a backup's ``BACKINFO/system.xml`` lists (``<Option name="608-1 World Zones"/>`` or
    ``<Option>...</Option>``): read with a pattern, never an XML parser (no entities are expanded)."""
    out = re.findall(r"<\s*Option\b[^>]*\bname\s*=\s*\"([^\"<>]{1,200})\"", text[:MAX_SYSTEM_XML], re.IGNORECASE)
    out += re.findall(r"<\s*Option\s*>([^<>]{1,200})<\s*/\s*Option\s*>", text[:MAX_SYSTEM_XML], re.IGNORECASE)
    return [o.strip() for o in out]
