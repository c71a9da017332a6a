"""Controller room: RAPID — data types, predefined tables and literals (room for the parser and interpreter)."""

from controller.errors import RapidDataError
from controller.rapid.data import (
    EXTAX_UNUSED,
    ConfData,
    Pose,
    RobTarget,
    SpeedData,
    ToolData,
    WobjData,
    ZoneData,
    offs,
)
from controller.rapid.literals import parse_aggregate
from controller.rapid.tables import SPEEDS, TOOL0, ZONES, speed, zone

__all__ = [
    "EXTAX_UNUSED", "SPEEDS", "TOOL0", "ZONES", "ConfData", "Pose", "RapidDataError", "RobTarget", "SpeedData",
    "ToolData", "WobjData", "ZoneData", "offs", "parse_aggregate", "speed", "zone",
]
