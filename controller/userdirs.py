"""Controller room: the user's own folders — the one cache folder the twin keeps things in between runs (the RAPID
grammar's built parser here, the station's calibrations and distortion maps in `twin.cache`).

``$TWIN_CACHE_DIR`` when set, else the platform's user cache folder for ``irb120-twin`` (platformdirs: on Linux
``$XDG_CACHE_HOME/irb120-twin``, or ``~/.cache/irb120-twin``)."""

from __future__ import annotations

import os
from pathlib import Path

from platformdirs import user_cache_dir

APP = "irb120-twin"


def cache_root() -> Path:
    """The user's cache folder for the twin (not made here)."""
    if os.environ.get("TWIN_CACHE_DIR"):
        return Path(os.environ["TWIN_CACHE_DIR"])
    return Path(user_cache_dir(APP, appauthor=False))
