"""Vision room: images and camera models to target positions and filtered relative vectors (no MuJoCo)."""

from vision.errors import CalibrationError, ImageError, SettingsError, VisionError

__all__ = ["CalibrationError", "ImageError", "SettingsError", "VisionError"]
