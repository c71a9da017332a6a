"""Controller room: the thesis's file-semaphore protocol, both ends, in one directory (chapter 3, A.5, B).

Producer (MATLAB ``Communication.m``): wait for semaphoreB, remove it, write the buffer, create
semaphoreA. Consumer (the RAPID loop): wait for semaphoreA, remove it, read the buffer, create semaphoreB
by copying ``Copy.txt`` (RAPID cannot create an empty file).

The twin's additions, all on the safe side of the thesis's behaviour:
- the buffer is written atomically (a temporary file renamed in the same directory), so a reader never
  sees half a frame;
- the buffer is never followed through a symlink, never read past `MAX_FRAME_BYTES`, and no configured
  name may leave the directory;
- waits take a clock (`WallClock` or a simulated one), a poll period and a timeout.

Bootstrap (the thesis creates the first semaphoreB by hand): `Consumer.start` creates ``Copy.txt`` if it is
missing and, when neither semaphore exists, the first semaphoreB. A semaphoreA found at start is a frame
written before the consumer came up: it is kept and consumed first (logged). Both semaphores at start is
an inconsistent state: semaphoreB is removed, the pending frame kept (logged as a warning).
This module is a first part of issue 4 (the emulated IRC5 builds on it).
"""

from __future__ import annotations

import logging
import math
import os
import re
import stat
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from controller.errors import ControllerError

log = logging.getLogger(__name__)

#: A frame is three numbers; anything longer than this is refused unread.
MAX_FRAME_BYTES = 256
PRODUCER_POLL_S = 0.1  # MATLAB's pause(0.1)
CONSUMER_POLL_S = 0.01  # RAPID's WaitTime 0.01


class LinkError(ControllerError):
    """The handshake directory or one of its files is not usable."""


class FrameError(LinkError):
    """A buffer whose content is not a frame ``X:Y:Z`` of three finite numbers (mm)."""


class LinkTimeout(LinkError):
    """A wait for a semaphore ran past its timeout."""


class Clock(Protocol):
    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class WallClock:
    """The real clock, for the real-time mode (`twin consumer`, `twin producer`)."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        time.sleep(seconds)


_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


def is_plain_name(name) -> bool:
    """A file name of letters, digits, '_', '-' and '.' that stays inside its directory."""
    return isinstance(name, str) and bool(_NAME.fullmatch(name)) and name not in (".", "..")


class UnsafeFile(LinkError):
    """A protocol file that is a symbolic link or not a regular file: it is never followed or read."""


def read_bounded(path: Path, limit: int) -> tuple[bytes, int]:
    """At most ``limit + 1`` bytes of a regular file, never through a symlink, and the file's size.

    Raises `UnsafeFile` for a link or a non-regular file; a missing file raises FileNotFoundError.
    """
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeFile(f"{Path(path).name} is a symbolic link; protocol files must be regular files")
    if not stat.S_ISREG(st.st_mode):
        raise UnsafeFile(f"{Path(path).name} is not a regular file")
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "rb") as fh:
        return fh.read(limit + 1), st.st_size


def copy_exclusive(src: Path, dst: Path) -> None:
    """Copy ``src`` to a new file ``dst`` (RAPID's CopyFile): FileExistsError if ``dst`` exists, OSError
    if ``src`` cannot be read."""
    data = Path(src).read_bytes()
    fd = os.open(dst, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)


@dataclass(frozen=True)
class LinkNames:
    """File names of the protocol; defaults are the RAPID program's (the MATLAB writes ``Coordenadas.txt``)."""

    semaphore_a: str = "semaphoreA.txt"
    semaphore_b: str = "semaphoreB.txt"
    buffer: str = "Coordinates.txt"
    copy: str = "Copy.txt"

    def __post_init__(self):
        names = [self.semaphore_a, self.semaphore_b, self.buffer, self.copy]
        for n in names:
            if not is_plain_name(n):
                raise LinkError(
                    f"file name {n!r} is not allowed: a plain name of letters, digits, '_', '-' and '.', "
                    "that stays inside the handshake directory"
                )
        if len(set(names)) != 4:
            raise LinkError(f"the four protocol files need four different names, got {names}")


_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def parse_frame(text: str) -> tuple[float, float, float]:
    """``X:Y:Z`` (mm) as MATLAB's ``dlmwrite`` writes it: integers, decimals, exponents, a final LF or CRLF.

    Raises `FrameError` naming what is wrong (empty, field count, a field that is not a number, not
    finite) and what is accepted.
    """
    accepted = "accepted: three finite numbers separated by ':' (e.g. 12:-3.5:1e2), optionally ending in LF or CRLF"
    if text.startswith("\ufeff"):
        raise FrameError(f"frame starts with a byte-order mark; {accepted}")
    body = text[:-2] if text.endswith("\r\n") else text[:-1] if text.endswith("\n") else text
    if body.strip() == "":
        raise FrameError(f"frame is empty; {accepted}")
    fields = body.split(":")
    if len(fields) != 3:
        raise FrameError(f"frame has {len(fields)} field(s) {body[:40]!r}; {accepted}")
    out = []
    for i, f in enumerate(fields):
        if not _NUMBER.fullmatch(f):
            raise FrameError(f"field {i + 1} {f[:20]!r} is not a number; {accepted}")
        v = float(f)
        if not math.isfinite(v):
            raise FrameError(f"field {i + 1} {f[:20]!r} is not finite; {accepted}")
        out.append(v)
    return out[0], out[1], out[2]


def format_frame(v, precision: int | None = None) -> str:
    """Three numbers as a frame ``X:Y:Z`` and a line feed, as ``dlmwrite`` writes one row.

    ``precision=None`` writes the shortest text that reads back to the same float (exact); an integer gives
    ``%.{precision}g`` like dlmwrite's ``'precision'`` option (MATLAB's default is 5 significant digits, what
    the thesis's Communication.m writes).
    """
    vals = [float(x) for x in v]
    if len(vals) != 3 or not all(math.isfinite(x) for x in vals):
        raise FrameError(f"a frame is three finite numbers, got {v!r}")
    if precision is None:
        return ":".join(repr(x) for x in vals) + "\n"
    return ":".join(f"{x:.{precision}g}" for x in vals) + "\n"


def read_feedback(path: Path) -> tuple[tuple[float, float, float], int] | None:
    """The robot's reported position ``X:Y:Z:N`` (mm, frame count N) from the feedback file, or None."""
    try:
        raw, _ = read_bounded(path, MAX_FRAME_BYTES)
    except (OSError, UnsafeFile):
        return None
    try:
        *xyz, n = raw.decode("ascii").strip().split(":")
        return parse_frame(":".join(xyz)), int(n)
    except (UnicodeDecodeError, ValueError, FrameError):
        log.warning("feedback file %s is malformed: %r", path, raw[:40])
        return None


class _End:
    def __init__(self, directory: Path | str, names: LinkNames | None, clock: Clock | None, poll_s: float, timeout_s):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise LinkError(f"handshake directory {self.dir} does not exist or is not a directory")
        self.names = names or LinkNames()
        self.clock = clock or WallClock()
        if not poll_s > 0:
            raise LinkError(f"poll period must be > 0 s, got {poll_s!r}")
        self.poll_s = poll_s
        self.timeout_s = timeout_s

    def path(self, name: str) -> Path:
        return self.dir / name

    def _wait_for(self, name: str) -> None:
        for pause in self.wait_steps(name):
            self.clock.sleep(pause)

    def wait_steps(self, name: str):
        """The wait for a file as a generator of poll pauses (s): a driver sleeps them on its own clock.

        The timeout counts the pauses, so the same code times out alike in simulated and wall time.
        """
        waited = 0.0
        while not os.path.lexists(self.path(name)):
            if self.timeout_s is not None and waited >= self.timeout_s:
                raise LinkTimeout(f"no {name} in {self.dir} after {self.timeout_s} s")
            waited += self.poll_s
            yield self.poll_s


def write_feedback(directory: Path, name: str, p_mm, frames: int) -> None:
    """``X:Y:Z:N`` (mm in the work object, N = frames read so far) in ``directory/name``, replaced atomically."""
    if not is_plain_name(name):
        raise LinkError(f"feedback file name {name!r} is not a plain name inside {directory}")
    tmp = Path(directory) / f".{name}.tmp"
    tmp.write_text(f"{p_mm[0]!r}:{p_mm[1]!r}:{p_mm[2]!r}:{frames}\n")
    os.replace(tmp, Path(directory) / name)


class Producer(_End):
    """The vision side, a `controller.transport.base.FrameSink`: one `send` per frame.

    ``feedback``: the name of the file beside the buffer where the controller reports the robot's position
    (the absolute-target mode; None, the thesis's protocol, has none).
    """

    def __init__(self, directory, names=None, clock=None, poll_s: float = PRODUCER_POLL_S, timeout_s=None,
                 feedback: str | None = None, digits: int = 0):
        super().__init__(directory, names, clock, poll_s, timeout_s)
        if not isinstance(digits, int) or not 0 <= digits <= 17:
            raise LinkError(f"digits must be 0 (exact text) or 1..17 significant digits, got {digits!r}")
        self.digits = digits  # the frame's text: 0 exact, else %.{digits}g as MATLAB's dlmwrite (5 by default)
        if feedback is not None and (not is_plain_name(feedback) or feedback in (
                self.names.semaphore_a, self.names.semaphore_b, self.names.buffer, self.names.copy)):
            raise LinkError(f"feedback file name {feedback!r} must be a plain name, not one of the protocol's files")
        self.feedback_name = feedback
        self.sent = 0

    def in_flight(self) -> bool:
        """A frame is written and the consumer has not taken it yet (semaphoreA is there)."""
        return os.path.lexists(self.path(self.names.semaphore_a))

    def feedback(self) -> tuple[tuple[float, float, float], int] | None:
        """The robot's last reported position (mm) and frame count, or None (no feedback file, or none yet)."""
        if self.feedback_name is None:
            return None
        return read_feedback(self.path(self.feedback_name))

    def send(self, v) -> None:
        """Send one frame, sleeping on the producer's clock while semaphoreB is missing."""
        for pause in self.send_steps(v):
            self.clock.sleep(pause)

    def send_steps(self, v):
        """`send` as a generator of poll pauses, for a simulated-time driver (``text = yield from ...``): it
        returns the frame's text."""
        text = format_frame(v, self.digits or None)
        yield from self.wait_steps(self.names.semaphore_b)
        os.remove(self.path(self.names.semaphore_b))
        tmp = self.path(f".{self.names.buffer}.tmp")
        with open(tmp, "w", newline="") as fh:
            fh.write(text)
        os.replace(tmp, self.path(self.names.buffer))
        with open(self.path(self.names.semaphore_a), "w"):
            pass
        self.sent += 1
        return text


class Consumer(_End):
    """The controller side, as the RAPID loop does it: `receive` returns the buffer's raw text."""

    def __init__(self, directory, names=None, clock=None, poll_s: float = CONSUMER_POLL_S, timeout_s=None):
        super().__init__(directory, names, clock, poll_s, timeout_s)
        self.received = 0

    def start(self) -> None:
        """Bootstrap the directory (see the module docstring)."""
        n = self.names
        if not os.path.lexists(self.path(n.copy)):
            self.path(n.copy).write_bytes(b"")
            log.info("created %s", n.copy)
        a, b = os.path.lexists(self.path(n.semaphore_a)), os.path.lexists(self.path(n.semaphore_b))
        if a and b:
            log.warning("both %s and %s exist at start: removing %s, the pending frame is kept",
                        n.semaphore_a, n.semaphore_b, n.semaphore_b)
            os.remove(self.path(n.semaphore_b))
        elif a:
            log.info("%s exists at start: a frame written before this consumer started is consumed first", n.semaphore_a)
        elif not b:
            self.copy_semaphore_b()
            log.info("created the first %s", n.semaphore_b)

    def copy_semaphore_b(self) -> None:
        """RAPID's ``CopyFile Copy.txt, semaphoreB.txt``: refuses to overwrite (ERR_FILEEXIST)."""
        src, dst = self.path(self.names.copy), self.path(self.names.semaphore_b)
        try:
            copy_exclusive(src, dst)
        except FileExistsError as exc:
            raise LinkError(f"ERR_FILEEXIST: {dst.name} already exists") from exc
        except OSError as exc:
            raise LinkError(f"ERR_FILEACC: cannot read {src}: {exc}") from exc

    def read_buffer(self) -> str:
        """The buffer's text: never through a symlink, never more than `MAX_FRAME_BYTES`, decoded as UTF-8."""
        p = self.path(self.names.buffer)
        try:
            raw, size = read_bounded(p, MAX_FRAME_BYTES)
        except FileNotFoundError as exc:
            raise FrameError(f"{p.name} is missing") from exc
        except UnsafeFile as exc:
            raise FrameError(str(exc)) from exc
        if size > MAX_FRAME_BYTES:
            raise FrameError(f"{p.name} holds {size} bytes; a frame is at most {MAX_FRAME_BYTES}")
        if len(raw) > MAX_FRAME_BYTES:
            raise FrameError(f"{p.name} grew past {MAX_FRAME_BYTES} bytes while read")
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise FrameError(f"{p.name} is not text (byte {exc.start} is {raw[exc.start]:#04x})") from exc

    def receive(self) -> str:
        """Wait for semaphoreA, remove it, read the buffer, create semaphoreB; the raw text, or a FrameError.

        The thesis's order (RAPID program). semaphoreB is created even when the buffer is bad, so the
        producer is never left waiting. Not crash-safe: see `JournaledConsumer`.
        """
        self._wait_for(self.names.semaphore_a)
        os.remove(self.path(self.names.semaphore_a))
        try:
            text = self.read_buffer()
        finally:
            self.copy_semaphore_b()
            self.received += 1
        return text


class JournaledConsumer(Consumer):
    """A consumer that survives being killed at any instant, speaking the same protocol to the producer.

    Recovery guarantee: every frame is delivered at least once, numbered 1, 2, 3, ... in the order the
    producer wrote them; a frame is delivered again only after a restart, and then with the same number,
    so a caller that keeps the number of the last frame it acted on gets every frame exactly once.

    How: the frame is read while semaphoreA still exists, and the journal (``.NAME.journal`` beside the
    buffer, replaced atomically) records its number and text in three states: ``taken`` (before
    semaphoreA is removed), ``released`` (semaphoreA removed, semaphoreB about to be created) and ``done``.
    On `start` after a restart, the last journaled frame is delivered again (the caller may not have acted
    on it) once its handshake is finished: a kill before ``taken`` left semaphoreA in place, so that frame
    is simply read again later; in ``taken``, semaphoreA (still ours: the producer had no semaphoreB) is
    removed and semaphoreB created; in ``released`` or ``done``, a semaphoreA or semaphoreB present means
    the handshake went on, and with neither present the consumer waits ``grace_s`` for the producer to
    finish a write in progress before it creates semaphoreB.
    Assumption: a producer goes from removing semaphoreB to creating semaphoreA within ``grace_s``.
    """

    def __init__(self, directory, names=None, clock=None, poll_s: float = CONSUMER_POLL_S, timeout_s=None,
                 grace_s: float = 1.0, durable: bool = False):
        super().__init__(directory, names, clock, poll_s, timeout_s)
        self.durable = durable  # fsync the journal: survives power loss, not only a killed process
        self.journal = self.path(f".{self.names.buffer}.journal")
        self.grace_s = grace_s
        self.number, self._state, self._text = self._read_journal()
        self._pending: str | None = None

    def _read_journal(self) -> tuple[int, str, str]:
        try:
            raw = self.journal.read_text(encoding="utf-8")
        except FileNotFoundError:
            return 0, "done", ""
        head, _, text = raw.partition("\n")
        try:
            number_s, state = head.split(" ")
            number = int(number_s)
            if state not in ("taken", "released", "done"):
                raise ValueError(state)
        except ValueError as exc:
            raise LinkError(f"journal {self.journal} is corrupt (first line {head[:40]!r}); remove it to start afresh") from exc
        return number, state, text

    def _write_journal(self, number: int, state: str, text: str) -> None:
        tmp = self.journal.with_name(self.journal.name + ".tmp")
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(f"{number} {state}\n{text}")
            if self.durable:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, self.journal)

    def start(self) -> None:
        n = self.names
        if self.number == 0:  # no journal: a fresh directory or a fresh consumer
            super().start()
            return
        log.warning("restart after frame %d (%s): finishing its handshake, delivering it again",
                    self.number, self._state)
        if not os.path.lexists(self.path(n.copy)):
            self.path(n.copy).write_bytes(b"")
        if self._state == "taken":
            if os.path.lexists(self.path(n.semaphore_a)):
                os.remove(self.path(n.semaphore_a))  # still ours: the producer had no semaphoreB
            if not os.path.lexists(self.path(n.semaphore_b)):
                self.copy_semaphore_b()
        elif not any(os.path.lexists(self.path(x)) for x in (n.semaphore_a, n.semaphore_b)):
            # semaphoreB was created, or was about to be: with neither present a producer may be writing
            start = self.clock.now()
            while not os.path.lexists(self.path(n.semaphore_a)) and self.clock.now() - start < self.grace_s:
                self.clock.sleep(self.poll_s)
            if not os.path.lexists(self.path(n.semaphore_a)):
                self.copy_semaphore_b()
        self._pending = self._text
        self._write_journal(self.number, "done", self._text)
        self._state = "done"

    def receive_numbered(self) -> tuple[int, str]:
        """``(number, text)`` of the next frame; after a restart, first the frame that was in hand.

        A buffer that cannot be read (`FrameError`) still takes its number and releases the producer;
        its text is then the error message prefixed with NUL, which no frame can contain.
        """
        if self._pending is not None:
            text, self._pending = self._pending, None
            return self.number, text
        self._wait_for(self.names.semaphore_a)
        try:
            text = self.read_buffer()
        except FrameError as exc:
            text = f"\0{exc}"
        number = self.number + 1
        self._write_journal(number, "taken", text)
        os.remove(self.path(self.names.semaphore_a))
        self._write_journal(number, "released", text)
        self.copy_semaphore_b()
        self._write_journal(number, "done", text)
        self.number = number
        self.received += 1
        return number, text
