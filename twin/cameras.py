"""Twin room: C270-like cameras — distortion, grayscale with brightness and contrast, sequential capture.

MuJoCo (and pyrender) render ideal pinholes. A `C270Camera` renders an oversized pinhole image with the
same focal length, wide enough that every output pixel has a source, and remaps it through the exact
inverse of Bouguet's distortion model: for each output (distorted) pixel, the undistorted direction is
found by the fixed-point iteration of `vision.camera.comp_distortion_oulu` run to convergence (not
OpenCV's default 5 iterations), and the pinhole image is sampled there (bilinear). The map is computed
once per camera.

Grayscale: OpenCV's luma weights, then an affine gain and offset standing for the thesis's driver settings
(contrast 57 -> gain 57/50 = 1.14 around mid-grey, brightness 53 -> offset (53 - 50) x 2.55 = +7.65 grey
levels) [assumed mapping: the DirectShow driver's scales are not documented], optional Gaussian sensor
noise and motion blur (the mean of renders spread over the exposure).

Capture is sequential, as in the thesis: left at t, right at t + 0.071 s; at most 30 frames per second.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from twin.errors import ConfigError, RenderError
from twin.render import MujocoBackend, make_backend
from twin.scene import CAMERA_NAMES, Scene
from vision.camera import BouguetCamera, StereoRig, comp_distortion_oulu

log = logging.getLogger(__name__)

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


@dataclass(frozen=True)
class Frame:
    """One capture: the image, when it was taken, and where the target truly was (left-camera frame, m)."""

    image: np.ndarray
    t: float
    p_camL_target: np.ndarray


@dataclass(frozen=True)
class StereoFrame:
    left: Frame
    right: Frame


def lens_camera(optics, lens: LensModel) -> BouguetCamera:
    """The true Bouguet model of a C270 with these optics and this lens (principal point off the centre)."""
    f = optics.f_px
    cx = (optics.width_px - 1) / 2.0 + lens.cc_offset_px[0]
    cy = (optics.height_px - 1) / 2.0 + lens.cc_offset_px[1]
    return BouguetCamera((f, f), (cx, cy), lens.kc, lens.alpha_c, (optics.width_px, optics.height_px))


def stereo_truth(cfg, left: BouguetCamera, right: BouguetCamera, units: str = "mm") -> StereoRig:
    """The station's stereo calibration in Bouguet's form (``X_R = R X_L + T``), T in mm or m."""
    T_R_L = cfg.T_camL_camR.inverse()
    om = cv2.Rodrigues(np.array(T_R_L.rotation))[0].ravel()
    scale = 1000.0 if units == "mm" else 1.0
    return StereoRig(left, right, tuple(om), tuple(np.array(T_R_L.translation) * scale))


class C270Camera:
    """One rendered C270: true intrinsics, distortion map, grayscale formation."""

    def __init__(self, scene: Scene, name: str, lens: LensModel, backend):
        self.scene, self.name, self.lens, self.backend = scene, name, lens, backend
        o = scene.cfg.optics
        self.width, self.height = o.width_px, o.height_px
        self.bouguet = lens_camera(o, lens)
        self._build_map()

    @property
    def distorted(self) -> bool:
        return any(self.lens.kc) or self.lens.alpha_c != 0.0 or any(self.lens.cc_offset_px)

    def _build_map(self) -> None:
        W, H = self.width, self.height
        cam = self.bouguet
        f = cam.fc[0]
        if not self.distorted:
            self.src_size, self._maps, self.map_report = (W, H), None, None
            return
        u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        yd = (v - cam.cc[1]) / cam.fc[1]
        xd = (u - cam.cc[0]) / cam.fc[0] - cam.alpha_c * yd
        xn, report = comp_distortion_oulu(np.vstack([xd.ravel(), yd.ravel()]), cam.kc,
                                          iterations=MAP_MAX_ITERATIONS, tol=MAP_TOLERANCE, report=True)
        if not report.converged:
            raise RenderError(f"{self.name}: the inverse distortion map did not converge "
                              f"(last step {report.last_step:.2e} after {report.iterations} iterations)")
        self.map_report = report
        # the pinhole image: same focal length, centred, wide enough for every source point (+2 px margin)
        half_w = int(math.ceil(np.max(np.abs(xn[0])) * f)) + 2
        half_h = int(math.ceil(np.max(np.abs(xn[1])) * f)) + 2
        sw, sh = 2 * half_w, 2 * half_h
        self.src_size = (sw, sh)
        mx = (xn[0] * f + (sw - 1) / 2.0).reshape(H, W).astype(np.float32)
        my = (xn[1] * f + (sh - 1) / 2.0).reshape(H, W).astype(np.float32)
        self._maps = cv2.convertMaps(mx, my, cv2.CV_16SC2)

    def render_gray(self, dtype=np.uint8) -> np.ndarray:
        """The distorted grayscale image (uint8, or float32 for averaging) before gain, offset and noise."""
        sw, sh = self.src_size
        rgb = self.backend.rgb(self.name, sw, sh, self.bouguet.fc[0])
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if dtype != np.uint8:
            gray = gray.astype(dtype)
        if self._maps is None:
            return gray
        return cv2.remap(gray, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0)


def sphere_silhouette(cam: BouguetCamera, center_m: np.ndarray, radius_m: float, n: int = 720) -> np.ndarray:
    """Pixels 2 x n of a sphere's outline (its circle of tangency with the viewing cone), distorted."""
    c = np.asarray(center_m, dtype=float)
    d = float(np.linalg.norm(c))
    if d <= radius_m:
        raise ConfigError("the camera is inside the sphere")
    axis = c / d
    e1 = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    rho = radius_m * math.sqrt(d * d - radius_m * radius_m) / d
    pts = axis[:, None] * (d * d - radius_m * radius_m) / d + rho * (np.outer(e1, np.cos(th)) + np.outer(e2, np.sin(th)))
    return cam.project(pts)


def sphere_image_centroid(cam: BouguetCamera, center_m: np.ndarray, radius_m: float) -> np.ndarray:
    """The area centroid (px) of a sphere's image through the camera model: the geometric truth for a
    thresholded blob, which differs from the projected centre by the perspective bias."""
    x, y = sphere_silhouette(cam, center_m, radius_m)
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y2 - x2 * y
    area = cross.sum() / 2.0
    return np.array([((x + x2) * cross).sum() / (6.0 * area), ((y + y2) * cross).sum() / (6.0 * area)])


class C270Rig:
    """The two cameras of the arc with their ground truth, and the thesis's sequential stereo capture."""

    def __init__(self, scene: Scene, lenses: dict[str, LensModel] | None = None,
                 settings: CaptureSettings | None = None, renderer: str = "mujoco",
                 rng: np.random.Generator | None = None):
        self.scene = scene
        self.settings = settings or CaptureSettings()
        self.backend = make_backend(renderer, scene)
        lenses = lenses if lenses is not None else {n: LensModel.webcam(n) for n in CAMERA_NAMES}
        missing = set(CAMERA_NAMES) - set(lenses)
        if missing:
            raise ConfigError(f"lenses must be given for {', '.join(CAMERA_NAMES)}; missing {', '.join(sorted(missing))}")
        self.cameras = {n: C270Camera(scene, n, lenses[n], self.backend) for n in CAMERA_NAMES}
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._last_capture: float | None = None
        g, b = self.settings.gain, 128.0 * (1.0 - self.settings.gain) + self.settings.offset
        self._lut = np.clip(np.rint(np.arange(256) * g + b), 0, 255).astype(np.uint8)

    # ------------------------------------------------------------------ ground truth
    @property
    def left(self) -> C270Camera:
        return self.cameras[CAMERA_NAMES[0]]

    @property
    def right(self) -> C270Camera:
        return self.cameras[CAMERA_NAMES[1]]

    def true_rig(self, units: str = "mm") -> StereoRig:
        """The true stereo calibration in Bouguet's form (``X_R = R X_L + T``), T in mm or m."""
        return stereo_truth(self.scene.cfg, self.left.bouguet, self.right.bouguet, units)

    def truth(self) -> dict:
        """Every true parameter, in Bouguet's names (lengths in mm) and OpenCV's (K, dist, R, T)."""
        rig = self.true_rig("mm")
        out = {"om": np.array(rig.om), "T": np.array(rig.T), "R": rig.R}
        for side, cam in (("left", rig.left), ("right", rig.right)):
            out.update({f"fc_{side}": np.array(cam.fc), f"cc_{side}": np.array(cam.cc), f"kc_{side}": np.array(cam.kc),
                        f"alpha_c_{side}": cam.alpha_c, f"K_{side}": cam.K, f"dist_{side}": cam.dist})
        return out

    # ------------------------------------------------------------------ images
    def _form(self, gray: np.ndarray) -> np.ndarray:
        """Gain and offset around mid-grey, noise, rounding and saturation to 8 bits."""
        s = self.settings
        beta = 128.0 * (1.0 - s.gain) + s.offset
        if gray.dtype == np.uint8 and s.noise_sigma == 0:
            return cv2.LUT(gray, self._lut)
        img = gray.astype(np.float32) * np.float32(s.gain) + np.float32(beta)
        if s.noise_sigma > 0:
            img += self.rng.normal(0.0, s.noise_sigma, img.shape).astype(np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def image(self, camera: str, t: float, state_at: Callable[[float], None] | None = None) -> np.ndarray:
        """One camera's 8-bit image at time t (``state_at(t)`` poses the world, when given)."""
        cam = self.cameras[camera]
        s = self.settings
        if s.exposure_s > 0 and state_at is not None:
            acc = np.zeros((cam.height, cam.width), np.float32)
            for k in range(s.blur_samples):
                state_at(t + (k + 0.5) / s.blur_samples * s.exposure_s - s.exposure_s / 2.0)
                acc += cam.render_gray(np.float32)
            return self._form(acc / s.blur_samples)
        if state_at is not None:
            state_at(t)
        return self._form(cam.render_gray())

    def capture(self, t: float, state_at: Callable[[float], None], target_at: Callable[[float], np.ndarray]) -> StereoFrame:
        """Left at t, right at t + skew, as the thesis's `Acquisition` does; refuses more than max_fps."""
        s = self.settings
        if self._last_capture is not None and t - self._last_capture < 1.0 / s.max_fps - 1e-12:
            raise RenderError(f"capture at {t:.4f} s is {t - self._last_capture:.4f} s after the last one; "
                              f"the C270 gives at most {s.max_fps:g} frames per second")
        self._last_capture = t
        left = Frame(self.image(CAMERA_NAMES[0], t, state_at), t, np.array(target_at(t)))
        t2 = t + s.skew_s
        right = Frame(self.image(CAMERA_NAMES[1], t2, state_at), t2, np.array(target_at(t2)))
        return StereoFrame(left, right)

    def close(self) -> None:
        self.backend.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class MujocoCameras:
    """Ideal pinhole views of the scene's cameras at their own resolution (no lens, no gain): for checks."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.backend = MujocoBackend(scene)
        o = scene.cfg.optics
        self._size = (o.width_px, o.height_px, o.f_px)

    def rgb(self, camera: str) -> np.ndarray:
        return self.backend.rgb(camera, *self._size)

    def gray(self, camera: str) -> np.ndarray:
        return cv2.cvtColor(self.rgb(camera), cv2.COLOR_RGB2GRAY)

    def pair(self) -> tuple[np.ndarray, np.ndarray]:
        return self.gray(CAMERA_NAMES[0]), self.gray(CAMERA_NAMES[1])

    def segmentation(self, camera: str) -> np.ndarray:
        return self.backend.segmentation(camera, *self._size)

    def close(self) -> None:
        self.backend.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


__all__ = ["C270Camera", "C270Rig", "CaptureSettings", "Frame", "LensModel", "MujocoCameras", "StereoFrame"]
