"""Controller room: the emulated IRC5 — events, the API a RAPID program calls, RAPID's file layer, drivers."""

from controller.irc5.controller import IRC5, RapidError, Wait, WorldZone
from controller.irc5.drivers import run_simpy, run_wall, step_program
from controller.irc5.events import Event, EventCode, EventLog
from controller.irc5.files import EOF, IODev, RapidFiles, RapidFileSource, read_str

__all__ = [
    "EOF", "IRC5", "Event", "EventCode", "EventLog", "IODev", "RapidError", "RapidFileSource",
    "RapidFiles", "Wait", "WorldZone", "read_str", "run_simpy", "run_wall", "step_program",
]
