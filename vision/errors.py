"""Vision room: the root exception of the `vision` package and its named subclasses."""

from __future__ import annotations


class VisionError(Exception):
    """Root of every error raised by the `vision` package."""
