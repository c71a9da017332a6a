"""Controller room: the I/O system — the signals of EIO.cfg (``EIO_SIGNAL``), read and written by RAPID and by
RWS (``rw/iosystem/signals``), and the system outputs (``SYSSIG_OUT``) that follow the tasks' state.

Semantics [doc: RAPID reference, SetDO/SetAO/SetGO, and the system parameters' EIO_SIGNAL]: a digital signal
is 0 or 1, a group signal a whole number of its bits, an analog one a num between its limits; a signal starts
at its ``-Default`` (0 without one). ``-Access "All"`` lets any client (RWS) write it; "Default" (the default)
lets only RAPID and the controller write it, "ReadOnly" nobody but the controller [assumed: what "Default"
grants an RWS client is not in the files we have; the twin refuses it]. Listeners (``ISignalDO`` and kin) are
called after each change with the old and the new value.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field
from typing import Callable

from controller.irc5.controller import RapidError

SIGNAL_KINDS = ("DI", "DO", "AI", "AO", "GI", "GO")
ACCESS = ("Default", "All", "ReadOnly")
#: a group signal of the twin has at most this many bits (a GO of 32 bits is the usual limit) [assumed]
GROUP_BITS_MAX = 32


@dataclass
class Signal:
    name: str
    kind: str  # DI, DO, AI, AO, GI, GO
    default: float = 0.0
    access: str = "Default"
    bits: int = 1  # group signals: from -DeviceMap "a-b" [assumed 32 without one]
    min_log: float = -3.4e38
    max_log: float = 3.4e38
    value: float = 0.0
    listeners: list = field(default_factory=list)  # f(signal, old, new)

    @property
    def rapid_type(self) -> str:
        return "signal" + self.kind.lower()

    def check(self, v: float) -> float:
        v = float(v)
        if not math.isfinite(v):
            raise RapidError("ERR_ARGVALUE", f"{self.name}: {v} is not a finite number")
        if self.kind in ("DI", "DO"):
            if v not in (0.0, 1.0):
                raise RapidError("ERR_ARGVALUE", f"{self.name} is a digital signal: 0 or 1, got {v:g}")
        elif self.kind in ("GI", "GO"):
            if v != int(v) or not 0 <= v < 2 ** self.bits:
                raise RapidError("ERR_ARGVALUE", f"{self.name} is a group of {self.bits} bit(s): 0..{2 ** self.bits - 1}, "
                                 f"got {v:g}")
        elif not self.min_log <= v <= self.max_log:
            raise RapidError("ERR_AO_LIM", f"{self.name}: {v:g} is outside {self.min_log:g}..{self.max_log:g}")
        return v


class IOSystem:
    """The controller's signals by name (case-insensitive, as RAPID names are)."""

    def __init__(self, signals=()):
        self.signals: dict[str, Signal] = {}
        for s in signals:
            self.add(s)

    def add(self, s: Signal) -> None:
        s.value = s.check(s.default) if s.kind not in ("AI", "AO") else float(s.default)
        self.signals[s.name.lower()] = s

    def get(self, name: str) -> Signal:
        s = self.signals.get(name.lower())
        if s is None:
            raise RapidError("ERR_SIG_NAME", f"no signal {name!r} is configured (EIO.cfg)")
        return s

    def value(self, name: str) -> float:
        return self.get(name).value

    def set(self, name: str, v: float, by: str = "rapid") -> None:
        """Write a signal: ``by`` is "rapid" (a program), "system" (the controller) or "client" (RWS)."""
        s = self.get(name)
        if by == "client" and s.access != "All":
            raise PermissionError(f"{s.name} has -Access {s.access!r}: a client may write only signals with "
                                  "-Access \"All\"")
        if by == "rapid" and s.kind in ("DI", "AI", "GI"):
            raise RapidError("ERR_ARGVALUE", f"{s.name} is an input ({s.kind}): RAPID does not set it")
        new = s.check(v)
        old, s.value = s.value, new
        if old != new:
            for f in list(s.listeners):
                f(s, old, new)

    def listen(self, name: str, f: Callable) -> Callable:
        s = self.get(name)
        s.listeners.append(f)
        return lambda: s.listeners.remove(f) if f in s.listeners else None
