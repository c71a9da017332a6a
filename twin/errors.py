"""Twin room: the root exception of the `twin` package and its named subclasses."""

from __future__ import annotations

import difflib


class TwinError(Exception):
    """Root of every error raised by the `twin` package."""


class ConfigError(TwinError):
    """A scene, scenario or command-line setting that is out of range or unknown."""


class RenderError(TwinError):
    """Offscreen rendering could not be set up or failed."""


def unknown_name(kind: str, name: str, valid) -> ConfigError:
    """A `ConfigError` for an unknown name that lists the valid ones and suggests the closest."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"unknown {kind} {name!r}: valid are {', '.join(valid)}{hint}")


def read_toml(path, what: str) -> dict:
    """A TOML file as a dict, or a `ConfigError` that says which file and what is wrong with it
    (`vision.config.read_toml`, the one reader, with the twin's error)."""
    from vision.config import read_toml as read

    return read(path, what, ConfigError)
