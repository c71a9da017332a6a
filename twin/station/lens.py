"""Twin room (station, no MuJoCo): the C270's lens and image formation settings — distortion, skew,
principal point, brightness and contrast, noise, blur, the 71 ms capture skew."""

from __future__ import annotations
import math
from dataclasses import dataclass
from twin.errors import ConfigError, unknown_name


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


#: The camera's response to its brightness and contrast controls, by name (`CaptureSettings.response`).
#:
#: ``"uvc"`` (default): the C270 is a UVC camera whose processing unit takes brightness and contrast on a
#: 0-255 scale with defaults 128 and 32 [assumed: the values v4l2-ctl commonly lists for a C270; the thesis
#: set them through MATLAB's winvideo adaptor, which passes the driver's scale]. Contrast is a gain about
#: mid-grey, contrast / 32; brightness an offset of one grey level per step about its default [assumed].
#: The thesis's 53 / 57 are then darker and steeper than the driver's defaults: offset -75, gain 1.78, so a
#: pixel passes im2bw's 0.6 (> 153) only when its grey level would have been above 184 - what section
#: 2.8.2.2 says the settings are for: "remove non-white objects from the image". At the defaults (128 / 32)
#: the response is the identity.
#:
#: ``"midgrey"``: the twin's first mapping, kept for runs recorded with it (tests/data/frozen): contrast / 50
#: about mid-grey and (brightness - 50) x 2.55 grey levels, on a 0-100 scale [assumed]. At 53 / 57 it
#: brightens greys a little: the direction opposite to the thesis's.
RESPONSES = {
    "uvc": {"scale": (0.0, 255.0), "brightness_default": 128.0, "contrast_default": 32.0, "offset_per_step": 1.0},
    "midgrey": {"scale": (0.0, 100.0), "brightness_default": 50.0, "contrast_default": 50.0, "offset_per_step": 2.55},
}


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
    response: str = "uvc"  # how brightness and contrast act on the image: a name in RESPONSES

    def __post_init__(self):
        if self.response not in RESPONSES:
            raise unknown_name("camera response", str(self.response), tuple(RESPONSES))
        lo, hi = RESPONSES[self.response]["scale"]
        for name in ("brightness", "contrast"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and lo <= v <= hi):
                raise ConfigError(f"{name} must be in [{lo:g}, {hi:g}] (the {self.response!r} driver scale), got {v!r}")
        if not (isinstance(self.max_fps, (int, float)) and 0 < self.max_fps <= 120):
            raise ConfigError(f"max_fps must be in (0, 120], got {self.max_fps!r}")
        for name, hi, why in (("noise_sigma", 255.0, "grey levels"), ("skew_s", 10.0, "s per acquisition"),
                              ("exposure_s", 1.0 / self.max_fps, f"s: a frame's exposure cannot outlast the frame at "
                                                                 f"max_fps {self.max_fps:g}")):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 <= v <= hi):  # NaN fails both comparisons
                raise ConfigError(f"{name} must be in [0, {hi:.4g}] ({why}), got {v!r}")
        if not isinstance(self.blur_samples, int) or isinstance(self.blur_samples, bool) or not 1 <= self.blur_samples <= 100:
            raise ConfigError(f"blur_samples must be a whole number in [1, 100], got {self.blur_samples!r}")

    @classmethod
    def driver_defaults(cls, **kw) -> "CaptureSettings":
        """The camera as it comes, brightness and contrast at the driver's defaults (no settings applied)."""
        r = RESPONSES[kw.get("response", "uvc")]
        return cls(brightness=r["brightness_default"], contrast=r["contrast_default"], **kw)

    @property
    def gain(self) -> float:
        """Grey levels out per grey level in, about mid-grey (128)."""
        return self.contrast / RESPONSES[self.response]["contrast_default"]

    @property
    def offset(self) -> float:
        """Grey levels added by the brightness setting."""
        r = RESPONSES[self.response]
        return (self.brightness - r["brightness_default"]) * r["offset_per_step"]

    @property
    def beta(self) -> float:
        """The affine response's intercept: ``out = gain * in + beta`` before noise, rounding and saturation."""
        return 128.0 * (1.0 - self.gain) + self.offset

    def input_level_passing(self, level: float = 0.6) -> float:
        """The rendered grey level above which a pixel passes ``im2bw(I, level)`` after these settings."""
        return (255.0 * level - self.beta) / self.gain
