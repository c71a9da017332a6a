"""Controller room: RAPID's predefined data — the speeddata and zonedata tables, tool0."""

from __future__ import annotations

from controller.errors import RapidDataError
from controller.rapid.data import SpeedData, ToolData, ZoneData


def _speed_table() -> dict[str, SpeedData]:
    """Predefined ``vN = [N, 500, 5000, 1000]`` and ``vmax`` (reference section 2)."""
    table = {f"v{n}": SpeedData(float(n)) for n in (5, 10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, 400,
                                                     500, 600, 800, 1000, 1500, 2000, 2500, 3000, 4000, 5000,
                                                     6000, 7000)}
    table["vmax"] = SpeedData(10000.0)
    return table


#: Predefined zones (reference section 2, ABB's table).
ZONES: dict[str, ZoneData] = {
    "fine": ZoneData(True, 0, 0, 0, 0, 0, 0),
    "z0": ZoneData(False, 0.3, 0.3, 0.3, 0.03, 0.3, 0.03),
    "z1": ZoneData(False, 1, 1, 1, 0.1, 1, 0.1),
    "z5": ZoneData(False, 5, 8, 8, 0.8, 8, 0.8),
    "z10": ZoneData(False, 10, 15, 15, 1.5, 15, 1.5),
    "z15": ZoneData(False, 15, 23, 23, 2.3, 23, 2.3),
    "z20": ZoneData(False, 20, 30, 30, 3, 30, 3),
    "z30": ZoneData(False, 30, 45, 45, 4.5, 45, 4.5),
    "z40": ZoneData(False, 40, 60, 60, 6, 60, 6),
    "z50": ZoneData(False, 50, 75, 75, 7.5, 75, 7.5),
    "z60": ZoneData(False, 60, 90, 90, 9, 90, 9),
    "z80": ZoneData(False, 80, 120, 120, 12, 120, 12),
    "z100": ZoneData(False, 100, 150, 150, 15, 150, 15),
    "z150": ZoneData(False, 150, 225, 225, 23, 225, 23),
    "z200": ZoneData(False, 200, 300, 300, 30, 300, 30),
}


SPEEDS: dict[str, SpeedData] = _speed_table()


def _lookup(table: dict, kind: str, name: str):
    if name in table:
        return table[name]
    import difflib

    close = difflib.get_close_matches(name, table, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise RapidDataError(f"unknown {kind} {name!r}: predefined are {', '.join(table)}{hint}")


def speed(name: str) -> SpeedData:
    return _lookup(SPEEDS, "speeddata", name)


def zone(name: str) -> ZoneData:
    return _lookup(ZONES, "zonedata", name)


TOOL0 = ToolData()
