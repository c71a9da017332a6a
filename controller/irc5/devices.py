"""Controller room (IRC5): the file devices a RAPID task reads and writes (``HOME:``, ``RAMDISK:``, ``pc1:``...)
as folders (`controller.irc5.files.RapidFiles`), and a file a program opened for writing."""

from __future__ import annotations

import os
from pathlib import Path

from controller.irc5.controller import RapidError
from controller.irc5.files import RapidFiles


class Mounts:
    """RAPID's file devices (``HOME:``, ``pc1:``...) as folders; the longest matching prefix wins. A path must
    name a plain file in its folder (ERR_FILEACC otherwise: nothing outside the folders is reachable)."""

    def __init__(self, table: dict[str, Path | str], follow: bool = True):
        self.table = sorted(((k.rstrip("/").lower(), Path(v)) for k, v in table.items()), key=lambda kv: -len(kv[0]))
        self._files: dict[Path, RapidFiles] = {}
        self.follow = follow  # False: a device's folder that is a symbolic link is refused (a system folder's)

    def resolve(self, path: str) -> tuple[RapidFiles, str]:
        p = path.replace("\\", "/")
        low = p.lower()
        for prefix, folder in self.table:
            if low.startswith(prefix) and (len(low) == len(prefix) or low[len(prefix)] in "/:" or prefix.endswith(":")):
                rest = p[len(prefix):].lstrip("/")
                if folder not in self._files:
                    self._files[folder] = RapidFiles(folder, follow=self.follow)
                return self._files[folder], rest
        raise RapidError("ERR_FILEACC", f"{path!r}: no such device; the controller has "
                         f"{', '.join(k for k, _ in self.table) or 'no devices'}")


class WriteDev:
    """A file a program writes (``Open ... \\Write`` / ``\\Append``), on a descriptor `RapidFiles.open_write` gave;
    ``\\Bin`` adds WriteRawBytes, WriteBin and WriteStrBin (bytes as they are)."""

    def __init__(self, fd: int, binary: bool = False, files: RapidFiles | None = None):
        self.f = os.fdopen(fd, "a", encoding="latin-1", newline="")
        self.files = files  # the device whose write quota the bytes are charged to
        if binary:
            self.write_bytes = self._write_bytes

    def _write_bytes(self, b: bytes) -> None:
        if self.files is not None:
            self.files.charge(len(b), "WriteRawBytes")
        try:
            self.f.flush()
            self.f.buffer.write(b)
            self.f.buffer.flush()
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"Write: {exc.strerror}") from None

    def write(self, s: str) -> None:
        if self.files is not None:
            self.files.charge(len(s), "Write")
        try:
            self.f.write(s)
            self.f.flush()
        except OSError as exc:
            raise RapidError("ERR_FILEACC", f"Write: {exc.strerror}") from None

    def close(self) -> None:
        self.f.close()
