"""Twin room (station, no MuJoCo): the C270's optics — resolution, focal length, field of view and its reading."""

from __future__ import annotations
import math
from dataclasses import dataclass
import numpy as np
from twin.errors import ConfigError, unknown_name


FOV_READINGS = ("diagonal", "horizontal")


@dataclass(frozen=True)
class C270Optics:
    """Pinhole optics of a Logitech C270 (thesis section 2.7.1; reference section 5).

    Defaults: 1280 x 960 px, 4 mm focal length, 60 deg field of view read as the diagonal one (Logitech's
    reading); ``fov_reading="horizontal"`` gives the thesis's reading of the same 60 deg. The principal
    point is the image centre in OpenCV's pixel convention (pixel centres on integers).
    """

    width_px: int = 1280
    height_px: int = 960
    focal_mm: float = 4.0
    fov_deg: float = 60.0
    fov_reading: str = "diagonal"

    def __post_init__(self):
        if self.fov_reading not in FOV_READINGS:
            raise unknown_name("fov_reading (the field-of-view reading)", str(self.fov_reading), FOV_READINGS)
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if not isinstance(v, int) or not 16 <= v <= 8192:
                raise ConfigError(f"{name} must be a whole number of pixels in 16..8192, got {v!r}")
        if not 0.0 < self.focal_mm < 100.0:
            raise ConfigError(f"focal_mm must be in (0, 100) mm, got {self.focal_mm!r}")
        if not 1.0 <= self.fov_deg <= 170.0:
            raise ConfigError(f"fov_deg must be in [1, 170] degrees, got {self.fov_deg!r}")

    @property
    def f_px(self) -> float:
        """Focal length in pixels from the field of view and its reading."""
        half = self.width_px / 2.0 if self.fov_reading == "horizontal" else math.hypot(self.width_px, self.height_px) / 2.0
        return half / math.tan(math.radians(self.fov_deg) / 2.0)

    @property
    def cc_px(self) -> tuple[float, float]:
        """Principal point (OpenCV pixel convention)."""
        return ((self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0)

    @property
    def pixel_pitch_mm(self) -> float:
        return self.focal_mm / self.f_px

    @property
    def K(self) -> np.ndarray:
        f = self.f_px
        cx, cy = self.cc_px
        return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

    def at_width(self, width_px: int) -> "C270Optics":
        """The same optics (same field of view) sampled at another resolution, aspect kept."""
        height = round(width_px * self.height_px / self.width_px)
        return C270Optics(width_px, height, self.focal_mm, self.fov_deg, self.fov_reading)
