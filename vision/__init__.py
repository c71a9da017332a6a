"""Vision room: images and camera models to target positions and filtered relative vectors (no MuJoCo)."""

from vision.errors import VisionError

__all__ = ["VisionError"]
