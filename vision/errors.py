"""Vision room: the root exception of the `vision` package and its named subclasses."""

from __future__ import annotations


class VisionError(Exception):
    """Root of every error raised by the `vision` package."""


class CalibrationError(VisionError):
    """Camera or stereo parameters that are missing, not finite, or of the wrong shape."""


class ImageError(VisionError):
    """An image that the pipeline cannot use: wrong shape or dtype, empty, saturated, or a mismatched pair."""


class SettingsError(VisionError):
    """A detection, filter or pipeline setting out of range, or an unknown preset name."""
