"""Controller room: RAPID's file instructions on the controller's disk, and the thesis's file transport as a
RAPID program performs it.

`RapidFiles` is the disk (reference section 3): ``IsFile``, ``RemoveFile``, ``CopyFile`` (refusing an existing
destination: ERR_FILEEXIST), ``Open ... \\Read`` (never through a symlink, at most `MAX_FRAME_BYTES` read)
and ``ReadStr`` (up to a delimiter or a line feed, at most 80 characters, ``EOF`` at the end); every name
must be a plain name inside the directory (ERR_FILEACC otherwise).

`RapidFileSource` is the program's side of the thesis's protocol, a `controller.transport.base.FrameSource`:
``take`` polls ``IsFile semaphoreA`` with ``WaitTime`` (0.01 s in the thesis), removes it and opens the
buffer; ``release`` is ``CopyFile Copy.txt, semaphoreB.txt``; ``report`` writes the feedback file of the
absolute-target mode (off by default: the thesis's protocol is unchanged). Every step moves the program
pointer to the instruction it performs, so an error names it.
"""

from __future__ import annotations

import os

from pathlib import Path

from controller.irc5.controller import IRC5, RapidError
from controller.transport.base import ProgramLink
from controller.transport.files import (
    CONSUMER_POLL_S,
    COPY_MAX_BYTES,
    MAX_FRAME_BYTES,
    Consumer,
    DiskFull,
    LinkError,
    LinkNames,
    SafeDir,
    UnsafeFile,
    is_plain_name,
    write_feedback,
)

#: RAPID's ReadStr returns at most this many characters per call.
READSTR_MAX = 80
EOF = "EOF"


class IODev:
    """An open file: a bounded prefix of its bytes as ISO-8859-1 text (RAPID's strings) and a read position."""

    def __init__(self, text: str, size: int):
        self.text = text
        self.size = size  # the file's size in bytes (the text holds at most MAX_FRAME_BYTES of them)
        self.pos = 0

    def close(self) -> None:
        self.text = ""


def read_str(dev: IODev, delim: str = ":", remove_cr: bool = False) -> str:
    """``ReadStr(dev \\Delim:=":" [\\RemoveCR])``."""
    if dev.pos >= len(dev.text):
        return EOF
    out = []
    while dev.pos < len(dev.text) and len(out) < READSTR_MAX:
        ch = dev.text[dev.pos]
        dev.pos += 1
        if ch == "\n" or ch in delim:
            break
        out.append(ch)
    s = "".join(out)
    if remove_cr and s.endswith("\r"):
        s = s[:-1]
    return s


#: a file opened \\Read\\Bin is read at most this far [assumed: the controller's limit is its disk's]
MAX_BIN_BYTES = 64_000_000


class BinDev:
    """A file opened ``\\Read\\Bin``: its bytes and a read position (ReadRawBytes, ReadBin)."""

    def __init__(self, data: bytes):
        self.data = data
        self.pos = 0

    def read_bytes(self, n: int) -> bytes:
        b = self.data[self.pos:self.pos + n]
        self.pos += len(b)
        return b

    def close(self) -> None:
        self.data = b""


#: what a program may keep on one device (bytes), its writes charged against it [assumed: a controller's RAMDISK
#: and HOME are small disks of their own; the twin's bound keeps a module that writes without end from filling
#: the host's]; the environment variable TWIN_RAPID_DEVICE_QUOTA_MB sets another
DEVICE_QUOTA_BYTES = int(float(os.environ.get("TWIN_RAPID_DEVICE_QUOTA_MB", "") or 256) * 1_000_000)


class RapidFiles:
    """The controller's disk as RAPID's file instructions see it: one directory."""

    def __init__(self, directory: Path | str, follow: bool = True, quota: int | None = None):
        self.dir = Path(directory)
        self.quota = DEVICE_QUOTA_BYTES if quota is None else quota
        self.charged: int | None = None  # bytes on the device as last counted, plus the writes since
        try:
            self.sd = SafeDir(self.dir, follow=follow, what="controller device folder")
        except LinkError as exc:
            raise RapidError("ERR_FILEACC", f"controller directory: {exc}") from None

    def usage(self) -> int:
        """The bytes the device's regular files hold now (read through the directory's descriptor)."""
        total = 0
        with os.scandir(self.sd.fd) as it:
            for e in it:
                try:
                    if e.is_file(follow_symlinks=False):
                        total += e.stat(follow_symlinks=False).st_size
                except OSError:
                    continue
        return total

    def charge(self, n: int, what: str) -> None:
        """Charge a write of ``n`` bytes to the device's quota: ERR_FILEACC when the device would hold more. The
        device is counted again only when the writes since the last count reach the quota (files removed by a
        client meanwhile are then seen), so a write costs an addition."""
        if self.charged is None or self.charged + n > self.quota:
            self.charged = self.usage()
            if self.charged + n > self.quota:
                raise RapidError("ERR_FILEACC", f"{what}: the device {self.dir.name} holds {self.charged} bytes; "
                                 f"{n} more would pass its quota of {self.quota} (TWIN_RAPID_DEVICE_QUOTA_MB)")
        self.charged += n

    def path(self, name: str) -> Path:
        if not is_plain_name(name):
            raise RapidError("ERR_FILEACC", f"{name!r} is not a plain file name inside {self.dir}")
        return self.dir / name

    def is_file(self, name: str) -> bool:
        self.path(name)
        try:
            return self.sd.exists(name)
        except LinkError as exc:
            raise RapidError("ERR_FILEACC", f"IsFile {name}: {exc}") from None

    def remove_file(self, name: str) -> None:
        self.path(name)
        try:
            self.sd.remove(name)
        except LinkError as exc:
            raise RapidError("ERR_FILEACC", f"RemoveFile {name}: {exc}") from None
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"RemoveFile {name}: {exc.strerror}") from exc

    def copy_file(self, src: str, dst: str) -> None:
        self.path(src), self.path(dst)
        try:
            data = self.sd.read_limited(src, COPY_MAX_BYTES)  # SafeDir.copy's two halves, the quota between them
            self.charge(len(data), "CopyFile")
            self.sd.create(dst, data)
        except FileExistsError as exc:
            raise RapidError("ERR_FILEEXIST", f"CopyFile: {dst} already exists") from exc
        except DiskFull as exc:
            raise RapidError("ERR_FILEACC", f"CopyFile: cannot create {dst}: {exc}") from None
        except LinkError as exc:
            raise RapidError("ERR_FILEACC", f"CopyFile {src}: {exc}") from None
        except FileNotFoundError as exc:
            raise RapidError("ERR_FILEACC", f"CopyFile: cannot read {src}: it is missing") from exc
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"CopyFile {src} to {dst}: {exc.strerror}") from exc

    def open_write(self, name: str, append: bool):
        """``Open ... \\Write`` or ``\\Append``: a descriptor on a regular file (never a link, FIFO or device)."""
        self.path(name)
        try:
            if append:
                return self.sd.open_append(name)
            if self.sd.check_regular(name):
                self.sd.remove(name)  # \\Write starts a new file; the old one goes, whatever links to it
            return self.sd.open_append(name)
        except LinkError as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc}") from None
        except OSError as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc.strerror}") from exc

    def open_bin(self, name: str) -> BinDev:
        """``Open ... \\Read\\Bin``: the file's bytes (never through a symlink, at most `MAX_BIN_BYTES`)."""
        self.path(name)
        try:
            raw, size = self.sd.read(name, MAX_BIN_BYTES)
        except (UnsafeFile, LinkError) as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc}") from exc
        except FileNotFoundError:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: no such file") from None
        except OSError as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc.strerror}") from exc
        if size > MAX_BIN_BYTES:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {size} bytes; the twin reads at most {MAX_BIN_BYTES}")
        return BinDev(bytes(raw))

    def open(self, name: str) -> IODev:
        """``Open ... \\Read``: never through a symlink, and at most `MAX_FRAME_BYTES` are read.

        Three ReadStr calls consume at most 3 x 81 bytes, so the bound changes nothing the program sees.
        """
        self.path(name)
        try:
            raw, size = self.sd.read(name, MAX_FRAME_BYTES)
        except (UnsafeFile, LinkError) as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc}") from exc
        except OSError as exc:
            raise RapidError("ERR_FILEOPEN", f"Open {name}: {exc.strerror}") from exc
        return IODev(raw[:MAX_FRAME_BYTES].decode("latin-1"), size)


class RapidFileSource(ProgramLink):
    """The thesis's file protocol on the program's side (see the module docstring): the frame source of the
    Python programs (take/release) and the link of a RAPID module reading the same files (names)."""

    transport, carries = "files", "the thesis's files"

    def __init__(self, directory: Path | str, names: LinkNames | None = None, poll_s: float = CONSUMER_POLL_S,
                 feedback: str | None = None):
        super().__init__()
        self.files = RapidFiles(directory)
        self.names = names or LinkNames()
        if not poll_s > 0:
            raise RapidError("ERR_ARGVALUE", f"WaitTime of the polling loop must be > 0 s, got {poll_s!r}")
        self.poll_s = poll_s
        if feedback is not None:
            self.files.path(feedback)  # a plain name, or ERR_FILEACC now rather than at the first frame
        self.feedback = feedback
        self.received: list[str] = []  # the buffer's text of every frame opened, in order

    @property
    def dir(self) -> Path:
        return self.files.dir

    def bootstrap(self) -> str:
        """Prepare the directory as `controller.transport.files.Consumer.start` documents (Copy.txt, first
        semaphoreB); what it found, in words."""
        self.consumer = Consumer(self.dir, self.names)  # kept: it holds the directory's consumer lock
        return self.consumer.start()

    def take(self, c: IRC5):
        """Wait for semaphoreA (IsFile, WaitTime), remove it, open the buffer: the open device."""
        n = self.names
        while True:
            c.at(f"IsFile {n.semaphore_a}")
            if self.files.is_file(n.semaphore_a):
                break
            c.at(f"WaitTime {self.poll_s:g}")
            yield from c.wait_time(self.poll_s)
        c.at(f"RemoveFile {n.semaphore_a}")
        self.files.remove_file(n.semaphore_a)
        c.at(f"Open {n.buffer}")
        return self.files.open(n.buffer)

    def release(self, c: IRC5) -> None:
        n = self.names
        c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
        self.files.copy_file(n.copy, n.semaphore_b)

    def report(self, c: IRC5, p, frames: int) -> None:
        """The absolute-target mode's feedback ``X:Y:Z:N`` beside the buffer (nothing without it)."""
        if self.feedback:
            try:
                write_feedback(self.files.sd, self.feedback, p.trans, frames)
            except (OSError, LinkError) as exc:
                raise RapidError("ERR_FILEACC", f"feedback {self.feedback}: {getattr(exc, 'strerror', None) or exc}") from None
