"""The user's cache: what takes seconds to compute and depends only on its key — station calibrations
(`twin.studies.calibration`) and the cameras' inverse distortion maps (`twin.world.cameras`).

``$TWIN_CACHE_DIR``, else the user's cache folder (`controller.userdirs.cache_root`: ``~/.cache/irb120-twin``). Every entry is
named by a hash of everything it depends on, written atomically (a temporary file renamed over the name),
and checked when read: a file that is missing, truncated, of another shape or type, or larger than its
entry can be is recomputed and written again, never trusted. A cache that cannot be written (read-only, a
full disk) costs the time of computing again, not the run.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import threading
import zipfile
from pathlib import Path

import numpy as np

from controller.userdirs import cache_root

log = logging.getLogger(__name__)


def cache_dir() -> Path:
    """Where cached results are kept (see the module docstring)."""
    return cache_root()


def key_of(doc: dict) -> str:
    """A short hash of a JSON-able description of what an entry depends on."""
    return hashlib.sha1(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def load_arrays(path: Path, expect: dict[str, tuple[tuple[int, ...], str]]) -> dict[str, np.ndarray] | None:
    """The arrays of an ``.npz`` entry when every name in ``expect`` is there with its shape and dtype and all
    are finite; None otherwise (and the reason is logged)."""
    path = Path(path)
    try:
        st = path.lstat()
    except OSError:
        return None
    limit = sum(int(np.prod(s)) * np.dtype(d).itemsize for s, d in expect.values()) * 2 + 65536
    if not path.is_file() or path.is_symlink() or st.st_size > limit:
        log.warning("cache entry %s is not a regular file of at most %d bytes: recomputing it", path, limit)
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            out = {}
            for name, (shape, dtype) in expect.items():
                a = z[name]
                if a.shape != tuple(shape) or a.dtype != np.dtype(dtype) or not np.all(np.isfinite(a)):
                    log.warning("cache entry %s holds %s as %s %s, expected %s %s: recomputing it", path, name,
                                a.shape, a.dtype, tuple(shape), np.dtype(dtype))
                    return None
                out[name] = a
            return out
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        log.warning("cache entry %s cannot be read (%s): recomputing it", path, exc)
        return None


def save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an ``.npz`` entry whole or not at all; a cache that cannot be written is logged and skipped."""
    path = Path(path)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")  # a writer's own, thread too
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "xb") as fh:
            fh.write(buf.getvalue())
        os.replace(tmp, path)
    except OSError as exc:
        log.warning("cannot write the cache entry %s (%s): it will be computed again next time", path, exc)
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
