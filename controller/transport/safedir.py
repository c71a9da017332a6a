"""Controller room: one shared directory, opened safely — the only way the twin touches a handshake directory.

The handshake directory may be shared with another machine (NFS in the thesis) and the twin often runs as
root, so anything in it may be hostile. `SafeDir` opens the directory once and every file in it relative to
that descriptor (``dir_fd``), by a plain name that cannot leave it, and:

- never follows a symbolic link (``O_NOFOLLOW``; the entry is looked at with ``lstat`` first and the open
  descriptor checked with ``fstat`` to be the same regular file, so a file swapped in between is caught);
- never opens anything but a regular file: a FIFO, a device, a socket or a directory is refused before it
  is opened (``O_NONBLOCK`` as well, so a FIFO swapped in after the check cannot block the open);
- refuses a file with more than one hard link (it would reach a file elsewhere);
- reads at most a bound and says when a file holds more;
- creates with ``O_CREAT | O_EXCL`` (never truncating what is there) and replaces by a temporary file of
  its own, made exclusively, renamed over the name; a half-written file is removed when the write fails
  (a full disk leaves nothing behind);
- reports a directory it cannot search (EACCES) instead of reading it as "no such file".

Every refusal is an `UnsafeFile` (a `LinkError`) naming the file, what it is and what is accepted.
"""

from __future__ import annotations

import errno
import os
import re
import stat
from pathlib import Path

from controller.errors import ControllerError


class LinkError(ControllerError):
    """The handshake directory or one of its files is not usable."""


class UnsafeFile(LinkError):
    """A file in the shared directory that is a symbolic link or not a regular file: never followed or read."""


class DiskFull(LinkError):
    """A write in the shared directory failed for want of space (or quota): nothing half-written is left."""


_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NOCTTY = getattr(os, "O_NOCTTY", 0)
_DIRECTORY = getattr(os, "O_DIRECTORY", 0)


def is_plain_name(name) -> bool:
    """A file name of letters, digits, '_', '-' and '.' that stays inside its directory."""
    return isinstance(name, str) and bool(_NAME.fullmatch(name)) and name not in (".", "..")


def kind_of(mode: int) -> str:
    """What a file is, in words, from its ``st_mode``."""
    for test, word in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISREG, "a regular file")):
        if test(mode):
            return word
    return "not a regular file"


ACCEPTED = "a regular file in the directory (no symbolic link, FIFO, device or directory)"


class SafeDir:
    """A directory and the file operations the protocols need, none of which can reach outside it."""

    def __init__(self, path: Path | str, follow: bool = True, *, _fd: int | None = None, what: str = "handshake directory"):
        """``follow=False``: the directory itself may not be a symbolic link either (``O_NOFOLLOW`` on its last
        component): a folder inside a sandbox (a system folder's ``HOME/``), which a link would lead out of."""
        self.path = Path(path)
        self.fd = -1
        if _fd is not None:
            self.fd = _fd
        else:
            flags = os.O_RDONLY | _DIRECTORY | _CLOEXEC | (0 if follow else _NOFOLLOW)
            try:
                self.fd = os.open(self.path, flags)
            except FileNotFoundError:
                raise LinkError(f"{what} {self.path} does not exist") from None
            except OSError as exc:
                if exc.errno == errno.ELOOP or (not follow and os.path.islink(self.path)):
                    raise LinkError(f"{what} {self.path} is a symbolic link: refused (a link would lead out of "
                                    "the folder); make it a folder") from None
                if exc.errno == errno.ENOTDIR:
                    raise LinkError(f"{what} {self.path} is not a directory") from None
                raise LinkError(f"{what} {self.path} cannot be opened: {exc.strerror}") from None
        self.lstat_or_none(".")  # a directory without search permission fails here, with its name

    def sub(self, name: str, what: str = "folder") -> "SafeDir | None":
        """The folder ``name`` inside this one, opened without following a link (a link, or anything but a
        directory, is a `LinkError` naming it); None when there is no such entry."""
        st = self.lstat_or_none(name)
        if st is None:
            return None
        if not stat.S_ISDIR(st.st_mode):
            raise UnsafeFile(f"{what} {self.path / name} is {kind_of(st.st_mode)}: refused (a link would lead out "
                             f"of {self.path}); accepted: a folder inside it")
        try:
            fd = os.open(name, os.O_RDONLY | _DIRECTORY | _NOFOLLOW | _CLOEXEC, dir_fd=self.fd)
        except OSError as exc:
            raise LinkError(f"{what} {self.path / name} cannot be opened: {exc.strerror}") from None
        fst = os.fstat(fd)
        if (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino):
            os.close(fd)
            raise UnsafeFile(f"{what} {self.path / name} was replaced while opened; refused")
        return SafeDir(self.path / name, _fd=fd)

    def entries(self) -> list[tuple[str, bool]]:
        """The names in the directory that are regular files or folders (never a link), with whether each
        is a folder; read through the descriptor, so a link in place of the directory is not followed."""
        out = []
        with os.scandir(self.fd) as it:
            for e in it:
                try:
                    if e.is_symlink():
                        continue
                    if e.is_dir(follow_symlinks=False) or e.is_file(follow_symlinks=False):
                        out.append((e.name, e.is_dir(follow_symlinks=False)))
                except OSError:
                    continue
        return sorted(out)

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    def _name(self, name: str) -> str:
        """A name that stays in the directory: no '/', no NUL, not '.' or '..' (the protocol's own names are
        stricter, `is_plain_name`, checked where they are configured)."""
        if not isinstance(name, str) or not name or "/" in name or "\0" in name or name in (".", ".."):
            raise LinkError(f"file name {name!r} is not allowed: a name without '/' that stays inside {self.path}")
        return name

    # ------------------------------------------------------------------ looking
    def lstat_or_none(self, name: str):
        """The entry's ``lstat``, or None when it does not exist; a directory that cannot be searched is an error."""
        try:
            return os.lstat(name if name == "." else self._name(name), dir_fd=self.fd)
        except FileNotFoundError:
            return None
        except PermissionError:
            raise LinkError(f"cannot look into {self.path}: permission denied (the directory needs search "
                            "permission for this user)") from None
        except OSError as exc:
            raise LinkError(f"cannot look at {name} in {self.path}: {exc.strerror}") from None

    def exists(self, name: str) -> bool:
        """Whether the name is there, whatever it is (RAPID's IsFile, the semaphores' test)."""
        return self.lstat_or_none(name) is not None

    def check_regular(self, name: str, what: str = "") -> bool:
        """True if the name is a regular file, False if it is missing; `UnsafeFile` if it is anything else."""
        st = self.lstat_or_none(name)
        if st is None:
            return False
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFile(f"{what or name} is {kind_of(st.st_mode)}; accepted: {ACCEPTED}")
        return True

    # ------------------------------------------------------------------ reading
    def _open_regular(self, name: str, flags: int):
        st = self.lstat_or_none(name)
        if st is None:
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", name)
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFile(f"{name} is {kind_of(st.st_mode)}; accepted: {ACCEPTED}")
        try:
            fd = os.open(name, flags | _NOFOLLOW | _NONBLOCK | _CLOEXEC | _NOCTTY, dir_fd=self.fd)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise UnsafeFile(f"{name} became a symbolic link; accepted: {ACCEPTED}") from None
            raise
        fst = os.fstat(fd)
        if not stat.S_ISREG(fst.st_mode) or (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino):
            os.close(fd)
            raise UnsafeFile(f"{name} was replaced while opened (now {kind_of(fst.st_mode)}); accepted: {ACCEPTED}")
        if fst.st_nlink > 1:  # a hard link to a file elsewhere would let a write or a read reach it
            os.close(fd)
            raise UnsafeFile(f"{name} has {fst.st_nlink} hard links; accepted: {ACCEPTED} with one link")
        return fd, fst

    def read(self, name: str, limit: int) -> tuple[bytes, int]:
        """At most ``limit + 1`` bytes of a regular file and its size; FileNotFoundError when it is missing."""
        fd, st = self._open_regular(name, os.O_RDONLY)
        try:
            chunks, got = [], 0
            while got <= limit:
                b = os.read(fd, limit + 1 - got)
                if not b:
                    break
                chunks.append(b)
                got += len(b)
            return b"".join(chunks), st.st_size
        finally:
            os.close(fd)

    def read_limited(self, name: str, limit: int) -> bytes:
        """The whole file, which must hold at most ``limit`` bytes (`UnsafeFile` otherwise)."""
        raw, size = self.read(name, limit)
        if size > limit or len(raw) > limit:
            raise UnsafeFile(f"{name} holds {max(size, len(raw))} bytes; accepted: at most {limit}")
        return raw

    # ------------------------------------------------------------------ writing
    def _write_all(self, fd: int, data: bytes, durable: bool = False) -> None:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
        if durable:
            os.fsync(fd)

    def create(self, name: str, data: bytes = b"", mode: int = 0o644, durable: bool = False) -> None:
        """A new file (``O_EXCL``): FileExistsError when the name is taken, whatever it is; `DiskFull` when
        it cannot be written whole (the partial file is removed)."""
        name = self._name(name)
        try:
            fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | _NOCTTY, mode, dir_fd=self.fd)
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                raise self._write_error(name, exc) from None
            raise
        try:
            self._write_all(fd, data, durable)
        except OSError as exc:
            os.close(fd)
            self._unlink_quietly(name)
            raise self._write_error(name, exc) from None
        os.close(fd)

    def replace(self, name: str, data: bytes, durable: bool = False) -> None:
        """Put ``data`` under ``name`` atomically (a temporary file of our own renamed over it). An existing
        ``name`` that is not a regular file is refused, not replaced."""
        self.commit(self.prepare(name, data, durable), name)

    def prepare(self, name: str, data: bytes, durable: bool = False) -> str:
        """The first half of `replace`: ``data`` in a new temporary file of our own; its name."""
        name = self._name(name)
        self.check_regular(name)
        tmp = f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
        try:
            self.create(tmp, data, durable=durable)
        except FileExistsError:  # 32 random bits and our pid: someone is guessing names
            raise UnsafeFile(f"temporary file {tmp} already exists in {self.path}; refused") from None
        return tmp

    def commit(self, tmp: str, name: str) -> None:
        """The second half of `replace`: rename the prepared file over ``name`` (refused if ``name`` is not a
        regular file; the temporary file is removed on any failure)."""
        try:
            self.check_regular(name)
            os.replace(tmp, name, src_dir_fd=self.fd, dst_dir_fd=self.fd)
        except (OSError, LinkError) as exc:
            self._unlink_quietly(tmp)
            if isinstance(exc, IsADirectoryError):
                raise UnsafeFile(f"{name} is a directory; accepted: {ACCEPTED}") from None
            raise

    def discard(self, tmp: str) -> None:
        """Remove a prepared file that will not be committed."""
        self._unlink_quietly(tmp)

    def append(self, name: str, data: bytes) -> None:
        """Append to a regular file, creating it if missing."""
        fd = self.open_append(name)
        try:
            self._write_all(fd, data)
        except OSError as exc:
            raise self._write_error(name, exc) from None
        finally:
            os.close(fd)

    def open_append(self, name: str) -> int:
        """A descriptor open for appending to a regular file (created if missing); the caller closes it."""
        name = self._name(name)
        if self.check_regular(name):
            fd, _ = self._open_regular(name, os.O_WRONLY | os.O_APPEND)
            return fd
        try:
            return os.open(name, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | _NOCTTY,
                           0o644, dir_fd=self.fd)
        except FileExistsError:  # created between our look and the open: look again, once
            fd, _ = self._open_regular(name, os.O_WRONLY | os.O_APPEND)
            return fd

    def copy(self, src: str, dst: str, limit: int) -> None:
        """RAPID's CopyFile: ``src`` (a regular file of at most ``limit`` bytes) to a new file ``dst``."""
        self.create(dst, self.read_limited(src, limit))

    def remove(self, name: str) -> None:
        """Remove a regular file; anything else under the name (a link, a FIFO, a device, a directory) is
        refused and left as it is, so that it is seen and named rather than taken for a semaphore."""
        name = self._name(name)
        if not self.check_regular(name):
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", name)
        try:
            os.unlink(name, dir_fd=self.fd)
        except FileNotFoundError:
            raise
        except OSError as exc:
            raise LinkError(f"{name} cannot be removed from {self.path}: {exc.strerror}") from None

    def lock(self, name: str, who: str) -> int:
        """Hold an exclusive lock on ``name`` (a regular file, created if missing) for as long as the returned
        descriptor is open (the kernel releases it when the process dies). `LinkError` naming the holder when
        another process has it. On a local disk it is exclusive; on NFS only if the server runs a lock manager
        (NLM or NFSv4 locks), otherwise two machines may each take it."""
        import fcntl

        fd = self.open_append(name)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = b""
            try:
                holder = self.read_limited(name, 256)
            except (OSError, LinkError):
                pass
            os.close(fd)
            raise LinkError(f"{self.path} is held by another {who} ({holder.decode('ascii', 'replace').strip() or 'unknown'});"
                            f" one {who} per directory (the lock file is {name})") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode("ascii"))
        return fd

    def _unlink_quietly(self, name: str) -> None:
        try:
            os.unlink(name, dir_fd=self.fd)
        except OSError:
            pass

    def _write_error(self, name: str, exc: OSError) -> Exception:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            return DiskFull(f"{name} cannot be written in {self.path}: {exc.strerror}; nothing half-written is left")
        return exc
