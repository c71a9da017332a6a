"""Controller room: the thesis's file-semaphore protocol, both ends, in one directory (chapter 3, A.5, B).

Producer (MATLAB ``Communication.m``): wait for semaphoreB, remove it, write the buffer, create
semaphoreA. Consumer (the RAPID loop): wait for semaphoreA, remove it, read the buffer, create semaphoreB
by copying ``Copy.txt`` (RAPID cannot create an empty file).

The twin's additions, all on the safe side of the thesis's behaviour:
- the buffer is written atomically (a temporary file renamed in the same directory), so a reader never
  sees half a frame;
- every file is opened through `controller.transport.safedir.SafeDir`: never through a symlink, only a
  regular file, read with a bound, created exclusively; no configured name may leave the directory;
- the buffer's text is written to a temporary file before semaphoreB is removed, so a full disk is found
  while the handshake is still whole (the producer keeps semaphoreB and reports `DiskFull`);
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
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from controller.numbers import NUM_MAX, in_num_range
from controller.transport.safedir import (  # noqa: F401 - re-exported: the link's errors and names live there
    DiskFull,
    LinkError,
    SafeDir,
    UnsafeFile,
    is_plain_name,
)

log = logging.getLogger(__name__)

#: A frame is three numbers; anything longer than this is refused unread.
MAX_FRAME_BYTES = 256
PRODUCER_POLL_S = 0.1  # MATLAB's pause(0.1)
CONSUMER_POLL_S = 0.01  # RAPID's WaitTime 0.01
#: Copy.txt (empty in the thesis) and any file RAPID's CopyFile copies: refused above this size.
COPY_MAX_BYTES = 1 << 20
JOURNAL_MAX_BYTES = 4096
#: The lost-semaphore rule: neither semaphore for this long (50 of MATLAB's polls) and the consumer re-creates
#: semaphoreB. A producer takes milliseconds from removing semaphoreB to creating semaphoreA.
LOST_S = 5.0
#: The consumer's lock file beside the semaphores (`Consumer.hold_lock`).
CONSUMER_LOCK = ".twin-consumer.lock"


class FrameError(LinkError):
    """A buffer whose content is not a frame ``X:Y:Z`` of three finite numbers (mm), or, where a pose is taken,
    ``X:Y:Z:RX:RY:RZ`` (`POSE_FIELDS`)."""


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


#: ASCII digits only (RAPID's StrToVal reads no other digits; Python's \d would take Arabic-Indic ones).
_NUMBER = re.compile(r"^[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$", re.ASCII)


#: A pose frame's fields after X:Y:Z (issue 26): the relative rotation as ZYX Euler angles in degrees, in the order
#: ``RX:RY:RZ`` on the wire and ``OrientZYX(RZ, RY, RX)`` in RAPID, R = Rz(RZ) Ry(RY) Rx(RX), expressed in the same
#: frame as the position (Wobj_camera, the left camera's) and turning the tool about its TCP:
#: R_tcp_new = R * R_tcp [the RAPID manual's OrientZYX: rotation about z, then the new y, then the new x].
POSE_FIELDS = ("X", "Y", "Z", "RX", "RY", "RZ")


def _fields(text: str, counts: tuple[int, ...], accepted: str) -> list[float]:
    if text.startswith("\ufeff"):
        raise FrameError(f"frame starts with a byte-order mark; {accepted}")
    body = text[:-2] if text.endswith("\r\n") else text[:-1] if text.endswith("\n") else text
    if body.strip() == "":
        raise FrameError(f"frame is empty; {accepted}")
    fields = body.split(":")
    if len(fields) not in counts:
        raise FrameError(f"frame has {len(fields)} field(s) {body[:40]!r}; {accepted}")
    out = []
    for i, f in enumerate(fields):
        if not _NUMBER.fullmatch(f):
            raise FrameError(f"field {i + 1} {f[:20]!r} is not a number; {accepted}")
        v = float(f)
        if not math.isfinite(v):
            raise FrameError(f"field {i + 1} {f[:20]!r} is not finite; {accepted}")
        if not in_num_range(v):  # the controller's StrToVal would refuse it
            raise FrameError(f"field {i + 1} {f[:20]!r} is beyond RAPID's num range (+-{NUM_MAX:.8g}); {accepted}")
        out.append(v)
    return out


def parse_frame(text: str) -> tuple[float, float, float]:
    """``X:Y:Z`` (mm) as MATLAB's ``dlmwrite`` writes it: integers, decimals, exponents, a final LF or CRLF.

    Raises `FrameError` naming what is wrong (empty, field count, a field that is not a number, not
    finite) and what is accepted.
    """
    accepted = "accepted: three finite numbers separated by ':' (e.g. 12:-3.5:1e2), optionally ending in LF or CRLF"
    x, y, z = _fields(text, (3,), accepted)
    return x, y, z


def parse_pose_frame(text: str) -> tuple[float, float, float, float, float, float]:
    """``X:Y:Z`` or ``X:Y:Z:RX:RY:RZ`` (mm, degrees; `POSE_FIELDS`): six numbers, the rotation zero for a
    3-field frame. Raises `FrameError` as `parse_frame` does."""
    accepted = ("accepted: X:Y:Z (mm) or X:Y:Z:RX:RY:RZ (mm, ZYX Euler degrees), finite numbers separated by ':' "
                "(e.g. 12:-3.5:1e2:0:0:5), optionally ending in LF or CRLF")
    v = _fields(text, (3, 6), accepted)
    if len(v) == 3:
        v += [0.0, 0.0, 0.0]
    return tuple(v)  # type: ignore[return-value]


def format_frame(v, precision: int | None = None) -> str:
    """Three numbers (``X:Y:Z``) or six (``X:Y:Z:RX:RY:RZ``, `POSE_FIELDS`) as a frame and a line feed, as
    ``dlmwrite`` writes one row.

    ``precision=None`` writes the shortest text that reads back to the same float (exact); an integer gives
    ``%.{precision}g`` like dlmwrite's ``'precision'`` option (MATLAB's default is 5 significant digits, what
    the thesis's Communication.m writes).
    """
    vals = [float(x) for x in v]
    if len(vals) not in (3, 6) or not all(math.isfinite(x) for x in vals):
        raise FrameError(f"a frame is three finite numbers (X:Y:Z) or six (X:Y:Z:RX:RY:RZ), got {v!r}")
    if precision is None:
        return ":".join(repr(x) for x in vals) + "\n"
    return ":".join(f"{x:.{precision}g}" for x in vals) + "\n"


def read_feedback(sd: SafeDir, name: str) -> tuple[tuple[float, float, float], int] | None:
    """The robot's reported position ``X:Y:Z:N`` (mm, frame count N) from the feedback file, or None."""
    try:
        raw = sd.read_limited(name, MAX_FRAME_BYTES)
    except FileNotFoundError:
        return None
    except (OSError, LinkError) as exc:
        log.warning("feedback file %s cannot be read: %s", name, exc)
        return None
    try:
        *xyz, n = raw.decode("ascii").strip().split(":")
        return parse_frame(":".join(xyz)), int(n)
    except (UnicodeDecodeError, ValueError, FrameError):
        log.warning("feedback file %s is malformed: %r", name, raw[:40])
        return None


class LostSemaphoreRule:
    """Who may re-create which file, after how long, when a side died between two steps of the handshake.

    The handshake has one state with neither semaphore: a producer between removing semaphoreB and creating
    semaphoreA (milliseconds), or a consumer between removing semaphoreA and copying semaphoreB (no wait in
    the RAPID program). A side killed there (or stopped by a full disk) leaves both waiting forever. The rule:

    - only the consumer re-creates, and only semaphoreB (by its own CopyFile, as it always does);
    - only after neither semaphore has been seen for ``lost_s`` seconds without a break (default `LOST_S`);
    - the producer never re-creates anything: a restarted producer waits for semaphoreB (with its timeout).

    A frame the dead producer had written but not announced is not delivered (it was never sent); the frame
    the consumer had taken is delivered (the consumer's own state). Assumption: neither side spends
    ``lost_s`` between its two steps; on NFS, choose ``lost_s`` above the mount's attribute-cache time.
    """

    def __init__(self, lost_s: float | None = LOST_S):
        if lost_s is not None and not (isinstance(lost_s, (int, float)) and math.isfinite(lost_s) and lost_s > 0):
            raise LinkError(f"lost-semaphore time must be a finite number of seconds > 0 or None, got {lost_s!r}")
        self.lost_s = lost_s
        self.since: float | None = None
        self.recreated = 0

    def step(self, sd: SafeDir, names: "LinkNames", now: float) -> bool:
        """Look at the directory at time ``now``; True when semaphoreB was re-created by the rule."""
        if self.lost_s is None or sd.exists(names.semaphore_a) or sd.exists(names.semaphore_b):
            self.since = None
            return False
        if self.since is None:
            self.since = now
            return False
        if now - self.since < self.lost_s:
            return False
        self.since = None
        try:
            sd.copy(names.copy, names.semaphore_b, COPY_MAX_BYTES)
        except FileExistsError:  # the producer's turn came back meanwhile
            return False
        self.recreated += 1
        log.warning("neither %s nor %s for %.1f s: %s re-created (lost-semaphore rule)",
                    names.semaphore_a, names.semaphore_b, self.lost_s, names.semaphore_b)
        return True


class _End:
    def __init__(self, directory: Path | str, names: LinkNames | None, clock: Clock | None, poll_s: float, timeout_s):
        self.dir = Path(directory)
        self.sd = SafeDir(self.dir)
        self.names = names or LinkNames()
        self.clock = clock or WallClock()
        if not poll_s > 0:
            raise LinkError(f"poll period must be > 0 s, got {poll_s!r}")
        self.poll_s = poll_s
        if timeout_s is not None and not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s)
                                          and timeout_s >= 0):
            raise LinkError(f"timeout must be a finite number of seconds >= 0 or None, got {timeout_s!r}")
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
        while not self.sd.exists(name):
            if self.timeout_s is not None and waited >= self.timeout_s:
                raise LinkTimeout(f"no {name} in {self.dir} after {self.timeout_s:g} s: is the other side running?")
            waited += self.poll_s
            yield self.poll_s


def write_feedback(sd: SafeDir, name: str, p_mm, frames: int) -> None:
    """``X:Y:Z:N`` (mm in the work object, N = frames read so far) in the directory's ``name``, replaced atomically."""
    sd.replace(name, f"{p_mm[0]!r}:{p_mm[1]!r}:{p_mm[2]!r}:{frames}\n".encode("ascii"))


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
        return self.sd.exists(self.names.semaphore_a)

    def feedback(self) -> tuple[tuple[float, float, float], int] | None:
        """The robot's last reported position (mm) and frame count, or None (no feedback file, or none yet)."""
        if self.feedback_name is None:
            return None
        return read_feedback(self.sd, self.feedback_name)

    def send(self, v) -> None:
        """Send one frame, sleeping on the producer's clock while semaphoreB is missing."""
        for pause in self.send_steps(v):
            self.clock.sleep(pause)

    def send_steps(self, v):
        """`send` as a generator of poll pauses, for a simulated-time driver (``text = yield from ...``): it
        returns the frame's text."""
        n, sd = self.names, self.sd
        text = format_frame(v, self.digits or None)
        yield from self.wait_steps(n.semaphore_b)
        if sd.exists(n.semaphore_a):
            sd.check_regular(n.semaphore_a)  # a hostile entry is named as what it is
            raise LinkError(f"{n.semaphore_a} and {n.semaphore_b} both exist: the consumer has not taken the last "
                            f"frame, or another producer writes into {self.dir}; this frame is not sent")
        try:  # the frame is on disk before the turn is taken: a full disk leaves semaphoreB in place
            tmp = sd.prepare(n.buffer, text.encode("ascii"))
        except DiskFull as exc:
            raise DiskFull(f"frame not sent: {exc}; {n.semaphore_b} is kept, the next frame tries again") from None
        except OSError as exc:
            raise LinkError(f"frame not sent: {exc.strerror} writing into {self.dir}") from None
        try:
            sd.remove(n.semaphore_b)
        except (OSError, LinkError):
            sd.discard(tmp)
            raise
        try:
            sd.commit(tmp, n.buffer)
            sd.create(n.semaphore_a)
        except FileExistsError:
            raise LinkError(f"{n.semaphore_a} appeared while this frame was written: another producer writes into "
                            f"{self.dir}; this frame is not announced") from None
        except (OSError, LinkError) as exc:
            self._restore_semaphore_b()
            if isinstance(exc, LinkError):
                raise
            raise LinkError(f"frame not sent: {exc.strerror or exc} writing into {self.dir}") from None
        self.sent += 1
        return text

    def _restore_semaphore_b(self) -> None:
        """After a failed write, give the turn back (this producer removed semaphoreB itself); if even that
        fails, the consumer's lost-semaphore rule re-creates it (`controller.transport.watch`)."""
        try:
            self.sd.create(self.names.semaphore_b)
        except (OSError, LinkError) as exc:
            log.warning("%s could not be restored (%s): the consumer re-creates it after its lost-semaphore time",
                        self.names.semaphore_b, exc)


class Consumer(_End):
    """The controller side, as the RAPID loop does it: `receive` returns the buffer's raw text."""

    def __init__(self, directory, names=None, clock=None, poll_s: float = CONSUMER_POLL_S, timeout_s=None,
                 lost_s: float | None = LOST_S):
        super().__init__(directory, names, clock, poll_s, timeout_s)
        self.received = 0
        self.lost = LostSemaphoreRule(lost_s)
        self.grace_s = 1.0  # how long `start` waits for a producer between its two steps

    def hold_lock(self) -> None:
        """One consumer per directory: a second one (another process) is refused with the holder's pid."""
        if getattr(self, "_lock_fd", None) is None:
            self._lock_fd = self.sd.lock(CONSUMER_LOCK, "consumer")

    def release_lock(self) -> None:
        fd, self._lock_fd = getattr(self, "_lock_fd", None), None
        if fd is not None:
            import os

            os.close(fd)

    def _wait_for(self, name: str) -> None:
        """Wait for semaphoreA, applying the lost-semaphore rule while waiting."""
        for pause in self.wait_steps(name):
            self.lost.step(self.sd, self.names, self.clock.now())
            self.clock.sleep(pause)

    def start(self) -> str:
        """Bootstrap the directory (see the module docstring); returns what it found, in words: "fresh" (no
        Copy.txt: a new directory), "resumed" (semaphoreB there: the last consumer stopped between frames),
        or a sentence for a state a stop mid-handshake leaves (the caller makes it an event)."""
        n, sd = self.names, self.sd
        fresh = self._take_directory()
        a, b = sd.exists(n.semaphore_a), sd.exists(n.semaphore_b)
        if a and b:
            log.warning("both %s and %s exist at start: removing %s, the pending frame is kept",
                        n.semaphore_a, n.semaphore_b, n.semaphore_b)
            sd.remove(n.semaphore_b)
            return f"both {n.semaphore_a} and {n.semaphore_b} at start: {n.semaphore_b} removed, the pending frame kept"
        if a:
            log.info("%s exists at start: a frame written before this consumer started is consumed first", n.semaphore_a)
            return f"{n.semaphore_a} at start: the frame written before this consumer started is taken first"
        if b:
            return "resumed"
        if not fresh and self._producer_was_writing():
            return f"{n.semaphore_a} came within {self.grace_s:g} s of the start: a producer was writing"
        self.copy_semaphore_b()
        log.info("created the first %s", n.semaphore_b)
        return "fresh" if fresh else (f"neither semaphore at start (a side stopped mid-handshake): {n.semaphore_b} "
                                      "created; a frame the last consumer had taken and not acted on is lost")

    def _take_directory(self) -> bool:
        """The start-up steps of every consumer: the lock, no hostile protocol file, a Copy.txt; whether the
        directory was fresh (no Copy.txt yet)."""
        n, sd = self.names, self.sd
        self.hold_lock()
        for name in (n.semaphore_a, n.semaphore_b, n.buffer, n.copy):
            sd.check_regular(name)  # a hostile entry stops the consumer before it starts
        fresh = not sd.exists(n.copy)
        if fresh:
            sd.create(n.copy)
            log.info("created %s", n.copy)
        return fresh

    def _producer_was_writing(self) -> bool:
        """With neither semaphore, a producer may be between its two steps: wait ``grace_s`` for semaphoreA."""
        t0 = self.clock.now()
        while not self.sd.exists(self.names.semaphore_a):
            if self.clock.now() - t0 >= self.grace_s:
                return False
            self.clock.sleep(self.poll_s)
        return True

    def copy_semaphore_b(self) -> None:
        """RAPID's ``CopyFile Copy.txt, semaphoreB.txt``: refuses to overwrite (ERR_FILEEXIST)."""
        src, dst = self.names.copy, self.names.semaphore_b
        try:
            self.sd.copy(src, dst, COPY_MAX_BYTES)
        except FileExistsError as exc:
            raise LinkError(f"ERR_FILEEXIST: {dst} already exists") from exc
        except DiskFull as exc:
            raise LinkError(f"ERR_FILEACC: cannot create {dst}: {exc}") from exc
        except UnsafeFile as exc:
            raise LinkError(f"ERR_FILEACC: {exc}") from exc
        except FileNotFoundError as exc:
            raise LinkError(f"ERR_FILEACC: cannot read {src}: it is missing") from exc
        except OSError as exc:
            raise LinkError(f"ERR_FILEACC: CopyFile {src} to {dst}: {exc.strerror}") from exc

    def read_buffer(self) -> str:
        """The buffer's text: never through a symlink, never more than `MAX_FRAME_BYTES`, decoded as UTF-8."""
        p = self.path(self.names.buffer)
        try:
            raw, size = self.sd.read(p.name, MAX_FRAME_BYTES)
        except FileNotFoundError as exc:
            raise FrameError(f"{p.name} is missing") from exc
        except UnsafeFile as exc:
            raise FrameError(str(exc)) from exc
        except OSError as exc:
            raise FrameError(f"{p.name} cannot be read: {exc.strerror}") from exc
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
        self.sd.remove(self.names.semaphore_a)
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
                 grace_s: float = 1.0, durable: bool = False, lost_s: float | None = LOST_S):
        super().__init__(directory, names, clock, poll_s, timeout_s, lost_s)
        self.durable = durable  # fsync the journal: survives power loss, not only a killed process
        self.journal_name = f".{self.names.buffer}.journal"
        self.journal = self.path(self.journal_name)
        self.grace_s = grace_s
        self.number, self._state, self._text = self._read_journal()
        self._pending: str | None = None

    def _read_journal(self) -> tuple[int, str, str]:
        try:
            raw = self.sd.read_limited(self.journal_name, JOURNAL_MAX_BYTES).decode("utf-8")
        except FileNotFoundError:
            return 0, "done", ""
        except (UnsafeFile, UnicodeDecodeError) as exc:
            raise LinkError(f"journal {self.journal} is not usable ({exc}); remove it to start afresh") from None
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
        self.sd.replace(self.journal_name, f"{number} {state}\n{text}".encode("utf-8"), durable=self.durable)

    def start(self) -> str:
        n, sd = self.names, self.sd
        if self.number == 0:  # no journal: a fresh directory or a fresh consumer
            return super().start()
        log.warning("restart after frame %d (%s): finishing its handshake, delivering it again",
                    self.number, self._state)
        self._take_directory()
        if self._state == "taken":
            if sd.exists(n.semaphore_a):
                sd.remove(n.semaphore_a)  # still ours: the producer had no semaphoreB
            if not sd.exists(n.semaphore_b):
                self.copy_semaphore_b()
        elif not any(sd.exists(x) for x in (n.semaphore_a, n.semaphore_b)):
            # semaphoreB was created, or was about to be: with neither present a producer may be writing
            if not self._producer_was_writing():
                self.copy_semaphore_b()
        self._pending = self._text
        state, self._state = self._state, "done"
        self._write_journal(self.number, "done", self._text)
        return f"restart after frame {self.number} ({state}): its handshake finished, the frame delivered again"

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
        self.sd.remove(self.names.semaphore_a)
        self._write_journal(number, "released", text)
        self.copy_semaphore_b()
        self._write_journal(number, "done", text)
        self.number = number
        self.received += 1
        return number, text
