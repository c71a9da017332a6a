"""Controller room (RWS): the file service — ``fileservice/{device}/[name]``: list (GET on the device), read
(GET), upload (PUT) and delete (DELETE) plain file names of a device's folder, which may be the shared handshake
folder: through `controller.transport.safedir.SafeDir` (regular files only, never a link, a FIFO or a device)."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import unquote

from controller.rws.resources import RwsError, state
from controller.transport.safedir import LinkError, SafeDir

MAX_FILE_BYTES = 1_000_000  # a file read through the service (an upload is bounded by the request body's limit)


def plain_name(folder: Path, rel: str) -> Path:
    """A plain file name in ``folder`` (no separators, no '..', no hidden name, no symlink): its path, the folder
    itself for an empty name, or a 403."""
    name = unquote(rel)
    if name in ("", "."):
        return folder
    if "/" in name or "\\" in name or name in ("..",) or name.startswith(".") or "\x00" in name:
        raise RwsError(403, f"{rel[:80]!r}: the file service reaches plain file names of its devices only")
    p = folder / name
    if p.is_symlink():
        raise RwsError(403, f"{name}: symbolic links are refused")
    return p


def serve(folder: Path, rel: str, method: str, body: bytes, follow: bool):
    """The answer to ``method`` on ``rel`` of ``folder``: ``(status, payload, raw)``. ``follow``: whether the
    folder itself may be a symbolic link (the user's own choice of folder; a system's devices may not)."""
    folder = Path(folder)
    p = plain_name(folder, rel)
    try:
        sd = SafeDir(folder, follow=follow)
    except LinkError as exc:
        raise RwsError(403 if not follow else 500, str(exc)) from None
    try:
        if method == "GET":
            if p == folder:
                items = [{"_type": "fs-dir" if is_dir else "fs-file", "_title": name}
                         for name, is_dir in sd.entries()]
                return 200, state(*items), None
            try:
                return 200, None, sd.read_limited(p.name, MAX_FILE_BYTES)
            except FileNotFoundError:
                raise RwsError(404, f"{rel}: no such file") from None
        if method == "PUT":
            if p == folder:
                raise RwsError(403, "a file name is needed")
            sd.replace(p.name, body)
            return 201, None, None
        if method == "DELETE":
            try:
                sd.remove(p.name)
            except FileNotFoundError:
                raise RwsError(404, f"{rel}: no such file") from None
            return 204, None, None
    except LinkError as exc:
        raise RwsError(403, str(exc)) from None
    except OSError as exc:
        raise RwsError(500, f"{p.name}: {exc.strerror}") from None
    finally:
        sd.close()
    raise RwsError(405, f"{method} is not allowed on the file service")
