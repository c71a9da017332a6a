"""Twin room: C270-like cameras — distortion, grayscale with brightness and contrast, sequential capture.

MuJoCo (and pyrender) render ideal pinholes. A `C270Camera` renders an oversized pinhole image with the
same focal length, wide enough that every output pixel has a source, and remaps it through the exact
inverse of Bouguet's distortion model: for each output (distorted) pixel, the undistorted direction is
found by the fixed-point iteration of `vision.camera.comp_distortion_oulu` run to convergence (not
OpenCV's default 5 iterations), and the pinhole image is sampled there (bilinear). The map is computed
once per camera.

Grayscale: OpenCV's luma weights, then the camera's affine response to its brightness and contrast
settings (`twin.station.lens.RESPONSES`: by default the UVC scale, on which the thesis's 53 / 57 darken
and steepen the image so that only white passes the 0.6 threshold), optional Gaussian sensor noise and
motion blur (the mean of renders spread over the exposure).

Capture is sequential, as in the thesis: left at t, right at t + 0.071 s; at most 30 frames per second.
"""

from __future__ import annotations
import math
import time
from dataclasses import dataclass
from typing import Callable
import cv2
import numpy as np
from twin.errors import ConfigError, RenderError
from twin.world.render import MujocoBackend, make_backend
from twin.station.config import CAMERA_NAMES
from twin.world.scene import Scene
from vision.camera import StereoRig, comp_distortion_oulu
from twin.station.lens import CaptureSettings, LensModel, MAP_MAX_ITERATIONS, MAP_TOLERANCE
from twin.station.truth import lens_camera, stereo_truth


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


#: Bump when the inverse distortion map's recipe changes: cached maps of another recipe are not reused.
MAP_VERSION = 1

#: How a camera's image is made: "full" renders every frame whole; "region" re-renders only the window
#: where something moved (`twin.world.region`, exact).
RENDER_MODES = ("full", "region")


class C270Camera:
    """One rendered C270: true intrinsics, distortion map, grayscale formation."""

    def __init__(self, scene: Scene, name: str, lens: LensModel, backend, window=None):
        """``window``: the rig's `twin.world.region.WindowRenderer` to render by region, or None (whole frames)."""
        self.scene, self.name, self.lens, self.backend = scene, name, lens, backend
        o = scene.cfg.optics
        self.width, self.height = o.width_px, o.height_px
        self.bouguet = lens_camera(o, lens)
        mx, my = self._build_map()
        self.region = None
        if window is not None:
            from twin.world.region import RegionCache

            self.region = RegionCache(scene, name, self.src_size, self.bouguet.fc[0], self._maps, mx, my,
                                      (self.width, self.height), window)

    @property
    def distorted(self) -> bool:
        return any(self.lens.kc) or self.lens.alpha_c != 0.0 or any(self.lens.cc_offset_px)

    def _build_map(self):
        """Set the remap maps, the pinhole image's size and the map's report; return the float maps (None, None
        without distortion), which the region renderer needs once."""
        W, H = self.width, self.height
        if not self.distorted:
            self.src_size, self._maps, self.map_report = (W, H), None, None
            return None, None
        mx, my, src, report = self._cached_map(W, H)
        self.map_report = report
        self.src_size = src
        self._maps = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        return mx, my

    def _cached_map(self, W: int, H: int):
        """The inverse distortion map (float32 source columns and rows per output pixel), the pinhole image's
        size and the convergence report: read from the user's cache (`twin.cache`) when this lens at this size
        was mapped before (1.6 s for both cameras at 1280 x 960 on this 2-core machine), else computed and kept."""
        from twin.cache import cache_dir, key_of, load_arrays, save_arrays
        from vision.camera import ConvergenceReport

        cam = self.bouguet
        key = key_of({"v": MAP_VERSION, "size": [W, H], "fc": list(cam.fc), "cc": list(cam.cc), "kc": list(cam.kc),
                      "alpha_c": cam.alpha_c, "iterations": MAP_MAX_ITERATIONS, "tol": MAP_TOLERANCE})
        path = cache_dir() / "maps" / f"{key}.npz"
        got = load_arrays(path, {"mx": ((H, W), "float32"), "my": ((H, W), "float32"), "src": ((2,), "int64"),
                                 "report": ((2,), "float64")})
        if got is not None and got["src"].min() > 0 and 0 < got["report"][0] <= MAP_MAX_ITERATIONS:
            rep = ConvergenceReport(int(got["report"][0]), float(got["report"][1]), True)
            return got["mx"], got["my"], (int(got["src"][0]), int(got["src"][1])), rep
        mx, my, src, report = self._compute_map(W, H)
        save_arrays(path, {"mx": mx, "my": my, "src": np.array(src, np.int64),
                           "report": np.array([report.iterations, report.last_step], np.float64)})
        return mx, my, src, report

    def _compute_map(self, W: int, H: int):
        cam = self.bouguet
        f = cam.fc[0]
        u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        yd = (v - cam.cc[1]) / cam.fc[1]
        xd = (u - cam.cc[0]) / cam.fc[0] - cam.alpha_c * yd
        xn, report = comp_distortion_oulu(np.vstack([xd.ravel(), yd.ravel()]), cam.kc,
                                          iterations=MAP_MAX_ITERATIONS, tol=MAP_TOLERANCE, report=True)
        if not report.converged:
            raise RenderError(f"{self.name}: the inverse distortion map did not converge "
                              f"(last step {report.last_step:.2e} after {report.iterations} iterations)")
        # the pinhole image: same focal length, centred, wide enough for every source point (+2 px margin)
        half_w = int(math.ceil(np.max(np.abs(xn[0])) * f)) + 2
        half_h = int(math.ceil(np.max(np.abs(xn[1])) * f)) + 2
        sw, sh = 2 * half_w, 2 * half_h
        mx = (xn[0] * f + (sw - 1) / 2.0).reshape(H, W).astype(np.float32)
        my = (xn[1] * f + (sh - 1) / 2.0).reshape(H, W).astype(np.float32)
        return mx, my, (sw, sh), report

    def render_gray(self, dtype=np.uint8) -> np.ndarray:
        """The distorted grayscale image (uint8, or float32 for averaging) before gain, offset and noise."""
        gray = self._gray(dtype)
        return gray.copy() if self.region is not None and dtype == np.uint8 else gray

    def _gray(self, dtype=np.uint8) -> np.ndarray:
        """`render_gray` without the copy: in the region mode, a view of the camera's cache, valid until the
        next frame (the capture path forms a new image from it at once)."""
        if self.region is not None:
            gray = self.region.image()
            return gray if dtype == np.uint8 else gray.astype(dtype)
        sw, sh = self.src_size
        rgb = self.backend.rgb(self.name, sw, sh, self.bouguet.fc[0])
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if dtype != np.uint8:
            gray = gray.astype(dtype)
        if self._maps is None:
            return gray
        return cv2.remap(gray, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0)


def _cameras_at_once(view, lenses: dict[str, LensModel], backend, window) -> dict[str, C270Camera]:
    """The rig's cameras, made side by side on two threads: a camera's first making computes its inverse distortion
    map (0.6-0.8 s at 1280 x 960, in numpy's array operations, which let go of Python's lock), so the first run on a
    new machine maps both lenses at once. Each camera is the one made alone (no GL call is made here)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(len(CAMERA_NAMES), thread_name_prefix="camera") as pool:
        made = [pool.submit(C270Camera, view, n, lenses[n], backend, window) for n in CAMERA_NAMES]
        return {n: f.result() for n, f in zip(CAMERA_NAMES, made)}


class C270Rig:
    """The two cameras of the arc with their ground truth, and the thesis's sequential stereo capture."""

    def __init__(self, scene: Scene, lenses: dict[str, LensModel] | None = None,
                 settings: CaptureSettings | None = None, renderer: str = "mujoco",
                 rng: np.random.Generator | None = None, render: str = "full", background: bool = False):
        """``background``: render on a thread of the rig's own (`twin.world.worker`), from a copy of the data
        taken at each image's instant: `image_later` returns at once, `image` waits; the images are the same."""
        self.scene = scene
        self.settings = settings or CaptureSettings()
        lenses = lenses if lenses is not None else {n: LensModel.webcam(n) for n in CAMERA_NAMES}
        missing = set(CAMERA_NAMES) - set(lenses)
        if missing:
            raise ConfigError(f"lenses must be given for {', '.join(CAMERA_NAMES)}; missing {', '.join(sorted(missing))}")
        if render not in RENDER_MODES:
            raise ConfigError(f"unknown render mode {render!r}: valid are {', '.join(RENDER_MODES)}")
        self.worker = self._snapshots = None
        self.worker_render_s = 0.0  # wall seconds the worker spent on images (`image_later`), all runs told
        view = scene
        if background:
            from twin.world.worker import RenderWorker, Snapshots

            self.worker, self._snapshots = RenderWorker(), Snapshots(scene.model)
            view = _SceneView(scene)
        self._view = view  # what the renderers read: the scene, or the worker's view of the capture's data
        self.backend = self._on_worker(make_backend, renderer, view)
        self._window = None
        try:
            if render == "region" and getattr(self.backend, "name", "") == "mujoco":  # MuJoCo only; else whole frames
                from twin.world.region import WindowRenderer

                # the window buffer, shared by both cameras (its GL context made where it is used)
                self._window = self._on_worker(WindowRenderer, view.model, 160, 160)
            self.cameras = _cameras_at_once(view, lenses, self.backend, self._window)
        except BaseException:
            self.close()
            raise
        if self.worker is not None:
            view.data = None  # between the worker's images the view shows no data (a stray read fails, not races)
        g, b = self.settings.gain, self.settings.beta
        self._lut = np.clip(np.rint(np.arange(256) * g + b), 0, 255).astype(np.uint8)
        self.reset(rng)

    def _on_worker(self, fn, *args):
        return fn(*args) if self.worker is None else self.worker.call(fn, *args)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """A new rig's state on the same cameras: this noise generator, no capture yet, no frame kept (the next
        images are first frames); the renderers, the distortion maps and their GL contexts stay
        (`twin.world.kept`)."""
        if self.worker is not None:
            self.worker.drain(raise_first=False)  # nothing of the last run still rendering (its run raised its failure)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._last_capture: float | None = None
        self._formed: dict[str, np.ndarray] = {}  # per camera, the last formed image (region rendering)
        for cam in self.cameras.values():
            if cam.region is not None:
                cam.region.reset()

    def render_counts(self) -> dict:
        """Frames rendered by region, as full frames (a window too large, a scene the region renderer refuses)
        and as fallbacks (first frame, a geom across the near or far plane, a depth tie, a scene change), summed
        over the cameras; empty in the full mode."""
        out: dict[str, int] = {}
        for cam in self.cameras.values():
            for k, v in (cam.region.counts.items() if cam.region is not None else ()):
                out[k] = out.get(k, 0) + v
        return out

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
        beta = s.beta
        if gray.dtype == np.uint8 and s.noise_sigma == 0:
            return cv2.LUT(gray, self._lut)
        img = gray.astype(np.float32) * np.float32(s.gain) + np.float32(beta)
        if s.noise_sigma > 0:
            img += self.rng.normal(0.0, s.noise_sigma, img.shape).astype(np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def image(self, camera: str, t: float, state_at: Callable[[float], None] | None = None) -> np.ndarray:
        """One camera's 8-bit image at time t (``state_at(t)`` poses the world, when given)."""
        if self.worker is not None:
            return self.worker.take(self.image_later(camera, t, state_at))
        return self._image(camera, t, state_at)

    def image_later(self, camera: str, t: float, state_at: Callable[[float], None] | None = None):
        """`image` rendered on the rig's worker (``background=True``): the world is posed and copied now, and a
        `concurrent.futures.Future` of the image returned at once (take it with ``rig.worker.take``)."""
        if self.worker is None:
            raise RenderError("image_later needs a rig made with background=True (a render thread of its own)")
        data = self.scene.data
        if self._blurred(state_at):
            snaps = []
            for tk in self._exposure_times(t):
                state_at(tk)
                snaps.append(self._snapshots.take(data))
            return self.worker.submit(self._image_of, camera, snaps, True)
        if state_at is not None:
            state_at(t)
        return self.worker.submit(self._image_of, camera, [self._snapshots.take(data)], False)

    def _image_of(self, camera: str, snaps: list, blurred: bool) -> np.ndarray:
        """The worker's image of copies of the data (one, or one per blur sample), each given back."""
        view = self._view
        w = time.perf_counter()

        def pose_each():
            for d in snaps:
                view.data = d
                yield

        try:
            if blurred:
                return self._mean_image(camera, pose_each())
            view.data = snaps[0]
            return self._formed_image(camera)
        finally:
            view.data = None
            for d in snaps:
                self._snapshots.give(d)
            self.worker_render_s += time.perf_counter() - w

    def _blurred(self, state_at) -> bool:
        return self.settings.exposure_s > 0 and state_at is not None

    def _exposure_times(self, t: float) -> list[float]:
        s = self.settings
        return [t + (k + 0.5) / s.blur_samples * s.exposure_s - s.exposure_s / 2.0 for k in range(s.blur_samples)]

    def _image(self, camera: str, t: float, state_at: Callable[[float], None] | None = None) -> np.ndarray:
        if self._blurred(state_at):
            return self._mean_image(camera, (state_at(tk) for tk in self._exposure_times(t)))
        if state_at is not None:
            state_at(t)
        return self._formed_image(camera)

    def _mean_image(self, camera: str, pose_each) -> np.ndarray:
        """The mean of renders over the exposure (motion blur), formed: one render each time ``pose_each`` has
        posed the world."""
        cam = self.cameras[camera]
        acc = np.zeros((cam.height, cam.width), np.float32)
        n = 0
        for _ in pose_each:
            acc += cam._gray(np.float32)
            n += 1
        return self._form(acc / n)

    def _formed_image(self, camera: str) -> np.ndarray:
        cam = self.cameras[camera]
        gray = cam._gray()
        if cam.region is not None and self.settings.noise_sigma == 0:
            return self._form_changed(camera, gray, cam.region.changed)
        return self._form(gray)

    def _form_changed(self, camera: str, gray: np.ndarray, changed) -> np.ndarray:
        """`_form` of a region-rendered image: the camera's last formed image, re-formed only where the region
        cache changed it (the gain is per pixel, so the result is `_form`'s), and copied out."""
        formed = self._formed.get(camera)
        if formed is None or changed is None:
            formed = self._formed[camera] = cv2.LUT(gray, self._lut)
        elif changed:
            u0, v0, u1, v1 = changed
            formed[v0:v1, u0:u1] = cv2.LUT(gray[v0:v1, u0:u1], self._lut)
        return formed.copy()

    def capture(self, t: float, state_at: Callable[[float], None], target_at: Callable[[float], np.ndarray]) -> StereoFrame:
        """Left at t, right at t + skew, as the thesis's `Acquisition` does; refuses more than max_fps."""
        s = self.settings
        self.check_rate(t)
        left = Frame(self.image(CAMERA_NAMES[0], t, state_at), t, np.array(target_at(t)))
        t2 = t + s.skew_s
        right = Frame(self.image(CAMERA_NAMES[1], t2, state_at), t2, np.array(target_at(t2)))
        return StereoFrame(left, right)

    def check_rate(self, t: float) -> None:
        """A stereo capture at t: refused when closer than 1 / max_fps to the previous one (the C270's limit)."""
        s = self.settings
        if self._last_capture is not None and t - self._last_capture < 1.0 / s.max_fps - 1e-12:
            raise RenderError(f"capture at {t:.4f} s is {t - self._last_capture:.4f} s after the last one; "
                              f"the C270 gives at most {s.max_fps:g} frames per second")
        self._last_capture = t

    def close(self) -> None:
        """Free the renderers (on the worker, where their contexts are current) and stop the worker."""
        if self.worker is not None and self.worker.closed:
            return
        if self.worker is not None:
            self.worker.drain(raise_first=False)
        try:
            self._on_worker(self._free)
        finally:
            if self.worker is not None:
                self.worker.close()

    def _free(self) -> None:
        for cam in getattr(self, "cameras", {}).values():
            if cam.region is not None:
                cam.region.close()
        if self._window is not None:
            self._window.close()
        if getattr(self, "backend", None) is not None:
            self.backend.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _SceneView:
    """The scene as a rig's worker sees it: the same model and configuration, and the data of the capture being
    rendered (a copy, `twin.world.worker.Snapshots`) in place of the simulation's (the simulation's while the rig
    is made, the simulation waiting; none between images)."""

    def __init__(self, scene: Scene):
        self._scene = scene
        self.model, self.cfg, self.data = scene.model, scene.cfg, scene.data

    def __getattr__(self, name):
        return getattr(self._scene, name)


class RigCapture:
    """The rig as the producer actor's `vision.sources.StereoCapture`: each image at its own time, with the
    world advanced to it and the target posed there (and over the exposure, when motion blur is on); at most
    ``max_fps`` left images per second, as the C270 gives.

    With a rig that renders on its own thread (``C270Rig(background=True)``), ``later`` gives the image as a
    future of ``worker`` (`vision.producer.ProducerActor` takes it when the vision needs it)."""

    def __init__(self, rig: C270Rig, world):
        self.rig, self.world = rig, world
        self.main_s = 0.0  # wall-clock seconds of the capture on the simulation's thread (the world's stepping apart)
        self._worker_s0 = rig.worker_render_s  # a kept rig's images of earlier runs

    @property
    def worker(self):
        return self.rig.worker

    @property
    def render_s(self) -> float:
        """Wall-clock seconds spent rendering: on the simulation's thread, and on the rig's worker."""
        return self.main_s + (self.rig.worker_render_s - self._worker_s0)

    def _image(self, camera: str, t: float, later: bool = False):
        self.world.advance_to(t)
        rig, worker = self.rig, self.rig.worker
        w, waited = time.perf_counter(), worker.waited_s if worker is not None else 0.0
        img = (rig.image_later if later else rig.image)(camera, t, self.world.pose_target)
        self.main_s += time.perf_counter() - w - ((worker.waited_s - waited) if worker is not None else 0.0)
        return img

    def left(self, t: float, later: bool = False):
        self.rig.check_rate(t)
        return self._image(CAMERA_NAMES[0], t, later)

    def right(self, t: float, later: bool = False):
        return self._image(CAMERA_NAMES[1], t, later)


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
