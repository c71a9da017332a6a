"""Twin room (station, no MuJoCo): the C270's lens and image formation settings — distortion, skew,
principal point, brightness and contrast, noise, blur, the 71 ms capture skew."""

from __future__ import annotations
import math
from dataclasses import dataclass
from twin.errors import ConfigError


#: Default lens distortion, like a cheap webcam: a visible barrel (k1 < 0) and small tangential terms.
#: Chosen values, not a measured C270 [assumed]; the right camera differs a little, as two webcams do.
DEFAULT_KC = {
    "cam_left": (-0.12, 0.08, 6e-4, -4e-4, 0.0),
    "cam_right": (-0.135, 0.09, -3e-4, 5e-4, 0.0),
}


#: Principal points off centre (px). The rows differ by 2.5 px between the cameras: within the thesis's
#: +-4-row band, which assumes a nearly rectified rig (standard configuration, section 2.7.2.1).
DEFAULT_CC_OFFSET = {"cam_left": (4.0, -1.5), "cam_right": (-5.0, 1.0)}


MAP_TOLERANCE = 1e-13  # normalised units, the inverse map's convergence criterion


MAP_MAX_ITERATIONS = 200


@dataclass(frozen=True)
class LensModel:
    """One camera's truth beyond the pinhole: distortion ``kc``, skew, principal-point offset from the centre."""

    kc: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    alpha_c: float = 0.0
    cc_offset_px: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        kc = tuple(float(v) for v in self.kc)
        if len(kc) != 5 or not all(math.isfinite(v) for v in kc):
            raise ConfigError(f"kc must be 5 finite coefficients [k1, k2, p1, p2, k3], got {self.kc!r}")
        if abs(kc[0]) > 0.6:
            raise ConfigError(f"|k1| must be at most 0.6 for a webcam-like lens, got {kc[0]}")
        object.__setattr__(self, "kc", kc)
        if not (math.isfinite(self.alpha_c) and abs(self.alpha_c) < 0.05):
            raise ConfigError(f"alpha_c (skew) must be finite and below 0.05, got {self.alpha_c!r}")

    @classmethod
    def webcam(cls, camera: str) -> "LensModel":
        return cls(DEFAULT_KC[camera], 0.0, DEFAULT_CC_OFFSET[camera])

    @classmethod
    def ideal(cls) -> "LensModel":
        return cls()


@dataclass(frozen=True)
class CaptureSettings:
    """Image formation and timing; defaults are the thesis's (A.2, section 2.7.1)."""

    brightness: float = 53.0  # thesis: set(vid.DeviceProperties, 'Brightness', 53)
    contrast: float = 57.0  # thesis: 'Contrast', 57
    noise_sigma: float = 0.0  # grey levels, Gaussian
    exposure_s: float = 0.0  # motion blur over this exposure (0: off)
    blur_samples: int = 5
    skew_s: float = 0.071  # thesis: 0.071 s per acquisition, left then right
    max_fps: float = 30.0  # C270

    def __post_init__(self):
        for name in ("brightness", "contrast"):
            v = getattr(self, name)
            if not 0.0 <= v <= 100.0:
                raise ConfigError(f"{name} must be in [0, 100] (the driver's scale), got {v!r}")
        if self.noise_sigma < 0 or self.exposure_s < 0 or self.skew_s < 0:
            raise ConfigError("noise_sigma, exposure_s and skew_s must be >= 0")
        if not isinstance(self.blur_samples, int) or self.blur_samples < 1:
            raise ConfigError(f"blur_samples must be a whole number >= 1, got {self.blur_samples!r}")
        if not 0 < self.max_fps <= 120:
            raise ConfigError(f"max_fps must be in (0, 120], got {self.max_fps!r}")

    @property
    def gain(self) -> float:
        return self.contrast / 50.0

    @property
    def offset(self) -> float:
        return (self.brightness - 50.0) * 2.55
