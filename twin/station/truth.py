"""Twin room (station, no MuJoCo): the rendered cameras' ground truth in the vision's terms — Bouguet
cameras and the stereo rig, and the exact image of a sphere (the centroid oracle)."""

from __future__ import annotations
import math
import cv2
import numpy as np
from twin.errors import ConfigError
from vision.camera import BouguetCamera, StereoRig
from twin.station.lens import LensModel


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
