"""Controller room: the IRC5's event log — codes as an IntEnum with ABB's numbers, events, the log."""

from __future__ import annotations

import enum
import os
import logging
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger(__name__)


class EventCode(enum.IntEnum):
    """Event numbers. [reference]: 50050, 50027, 50080, 50024 (reference section 3, "likely").
    [ABB, likely]: 10010/10011 motors off/on, 10002 program pointer reset, 40xxx execution errors.
    [twin]: 9xxxx — events of the emulation that have no ABB number."""

    PROGRAM_START = 10002
    MOTORS_OFF = 10010
    MOTORS_ON = 10011
    EXECUTION_ERROR = 40000
    CORNER_PATH = 50024
    CLOSE_TO_SINGULARITY = 50026  # [likely: ABB's "Close to singularity"] a move's target with axis 5 near zero
    JOINT_OUT_OF_RANGE = 50027
    OUTSIDE_REACH = 50050
    NOT_COMPATIBLE = 50080
    USER_ERROR = 80001  # ErrWrite [assumed: ABB's numbers for ErrWrite's events]
    USER_WARNING = 80002  # ErrWrite \W
    USER_INFO = 80003  # ErrWrite \I
    STRTOVAL_FAILED = 90001
    FRAME_SKIPPED = 90002
    WORLD_ZONE = 90003
    PROGRAM_STOPPED = 90004
    EGM_STARTED = 90010
    EGM_STOPPED = 90011
    EGM_TIMEOUT = 90012  # the sensor stopped sending
    EGM_REJECTED = 90013  # a datagram refused (malformed, unknown sender, burst, bad target)
    NO_FRAME = 90020  # no frame for the watch's idle time (controller.transport.watch)
    SEMAPHORE_RECREATED = 90021  # the lost-semaphore rule re-created semaphoreB
    LINK_REFUSED = 90022  # a file of the handshake directory refused (a link, a FIFO, a device, ...)
    TIME_LIMIT = 90023  # the run reached --seconds
    LINK_RECOVERED = 90024  # the consumer found the handshake stopped mid-way at its start, and finished it
    FRAME_LIMIT = 90025  # the run reached --max-frames: that many frames taken and their moves ended
    CONFIG_CHANGE = 90030  # a move with ConfJ/ConfL \Off ends in another quarter turn of axis 4 or 6 (cf4, cf6)
    PROCESS = 90032  # a process option's instruction (ArcL...) moved as its base instruction, its process not run
    CFG_WRITTEN = 90031  # WriteCfgData: a configuration value kept in memory (the file is not written)

    def __format__(self, spec: str) -> str:  # the number, in logs and files
        return format(int(self), spec)


@dataclass(frozen=True)
class Event:
    seq: int
    t: float
    code: EventCode
    title: str
    description: str
    severity: str = "info"  # info, warning, error
    args: tuple = ()  # the event's arguments (ErrWrite: header, reason, RL2-RL4), as RWS lists them

    def line(self) -> str:
        return f"{self.seq:6d} {self.t:10.4f} {self.severity:7s} {self.code:5d} {self.title}: {self.description}"


#: the events kept in memory at most (twice this before the oldest half goes) [assumed: a controller's event log
#: keeps a fixed number per domain too]; the file keeps them all up to `MAX_EVENT_FILE_BYTES`
MAX_EVENTS_KEPT = 10_000
MAX_EVENT_FILE_BYTES = 64_000_000


@dataclass
class EventLog:
    """The events, in memory and appended to ``path`` as they come: the file is opened once, never through a
    symbolic link and only if it is a regular file (`controller.transport.safedir`), so a log that is made
    a link, a FIFO or a directory is refused when the log starts (`LinkError`, one line) and one swapped
    later is never written through."""

    events: list[Event] = field(default_factory=list)
    path: Path | None = None  # appended to as events come, when given

    def __post_init__(self):
        self._fd = -1
        self.total = len(self.events)  # events ever added: the next one's sequence number is total + 1
        self._file_bytes = 0
        self.listeners: list = []  # f(event), after each event (IError interrupts, the system outputs)
        if self.path is not None:
            from controller.transport.safedir import LinkError, SafeDir

            self.path = Path(self.path)
            try:
                sd = SafeDir(self.path.parent)
                try:
                    self._fd = sd.open_append(self.path.name)
                finally:
                    sd.close()
            except LinkError as exc:
                raise LinkError(f"event log {self.path}: {exc}") from None
            except OSError as exc:
                raise LinkError(f"event log {self.path} cannot be opened: {exc.strerror}") from None

    def add(self, t: float, code: int, title: str, description: str, severity: str = "info",
            args: tuple = ()) -> Event:
        self.total += 1
        ev = Event(self.total, t, code, title, description, severity, tuple(args))
        self.events.append(ev)
        if len(self.events) > 2 * MAX_EVENTS_KEPT:  # a module that logs every cycle never grows the controller
            del self.events[:MAX_EVENTS_KEPT]
        for f in list(self.listeners):
            f(ev)
        (log.warning if severity != "info" else log.info)("%s", ev.line())
        if self._fd >= 0:
            line = (ev.line() + "\n").encode("utf-8")
            self._file_bytes += len(line)
            if self._file_bytes > MAX_EVENT_FILE_BYTES:
                line = (f"{ev.seq:6d} {t:10.4f} warning     0 Event log full: {MAX_EVENT_FILE_BYTES} bytes written; "
                        "later events are kept in memory only\n").encode("utf-8")
            try:
                os.write(self._fd, line)
                if self._file_bytes > MAX_EVENT_FILE_BYTES:
                    self.close()
            except OSError as exc:  # a full disk, a device gone: keep the events in memory, say so once
                log.warning("event log %s cannot be written (%s): events stay in memory", self.path, exc.strerror)
                self.close()
        return ev

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    @property
    def dropped(self) -> int:
        """The oldest events no longer kept in memory (`MAX_EVENTS_KEPT`)."""
        return self.total - len(self.events)

    def since(self, seq: int) -> list[Event]:
        """The events kept whose sequence number is above ``seq`` (a reader's cursor that survives the oldest
        events being dropped)."""
        if not self.events:
            return []
        first = self.events[0].seq
        return self.events[max(0, seq - first + 1):]

    def codes(self) -> list[int]:
        return [e.code for e in self.events]

    def count(self, code: int) -> int:
        return sum(1 for e in self.events if e.code == code)
