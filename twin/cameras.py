"""Twin room: offscreen rendering of the station's cameras (MuJoCo renderer, ideal pinhole for now)."""

from __future__ import annotations

import logging
import os

import cv2
import mujoco
import numpy as np

from twin.errors import RenderError
from twin.scene import CAMERA_NAMES, Scene

log = logging.getLogger(__name__)


class MujocoCameras:
    """Renders the scene's cameras with MuJoCo's offscreen renderer at the cameras' own resolution."""

    def __init__(self, scene: Scene):
        self._mujoco = mujoco
        self.scene = scene
        o = scene.cfg.optics
        try:
            self._renderer = mujoco.Renderer(scene.model, height=o.height_px, width=o.width_px)
        except Exception as exc:  # the GL context can fail in many ways; say which backend was tried
            raise RenderError(
                f"cannot create an offscreen {o.width_px}x{o.height_px} MuJoCo renderer with MUJOCO_GL="
                f"{os.environ.get('MUJOCO_GL')}: {exc}. Install libegl1, libegl-mesa0 and libgl1-mesa-dri."
            ) from exc

    def rgb(self, camera: str) -> np.ndarray:
        """H x W x 3 uint8 image of one camera at the scene's current state."""
        if camera not in CAMERA_NAMES:
            raise RenderError(f"unknown camera {camera!r}: the scene has {', '.join(CAMERA_NAMES)}")
        self._renderer.update_scene(self.scene.data, camera=camera)
        return self._renderer.render()

    def gray(self, camera: str) -> np.ndarray:
        """H x W uint8 grayscale image (OpenCV's luma weights)."""
        return cv2.cvtColor(self.rgb(camera), cv2.COLOR_RGB2GRAY)

    def pair(self) -> tuple[np.ndarray, np.ndarray]:
        """Left and right grayscale images of the same instant."""
        return self.gray(CAMERA_NAMES[0]), self.gray(CAMERA_NAMES[1])

    def segmentation(self, camera: str) -> np.ndarray:
        """H x W geom ids seen by a camera (-1 where nothing is)."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._renderer.update_scene(self.scene.data, camera=camera)
            seg = self._renderer.render()
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = seg[:, :, 0].astype(np.int64)
        types = seg[:, :, 1]
        ids[types != int(self._mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
