"""Twin room: the geometry study's pose target (issue 26) — the orientation error this rig should give a tag of a
given size at a given depth and tilt, predicted from the corners' pixel noise.

First-order propagation: the Jacobian of the tag's corner pixels (4 in the left image, 4 more in the right) with
respect to its pose (rotation vector and translation, in the left camera's frame), by `cv2.projectPoints` through
the rig; with independent corner noise ``sigma_px`` per coordinate the pose's covariance is
``sigma^2 (J^T J)^-1`` (the Gauss-Newton estimate's, as `vision.markers.refine_stereo` computes it). The rotation's
block gives the geodesic error's RMS (``sqrt(trace)``) and, by sampling that Gaussian, its median and p95. What
the first order leaves out: the face-on ambiguity (the two IPPE solutions; `pose_deg`'s flips in a run) and
biased corners. `tests/twin/test_tag_geometry.py` checks the prediction against OpenCV's own solution of noisy
corners and against rendered tags. No MuJoCo here.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vision.camera import StereoRig

#: The corner noise the study assumes by default (px, per coordinate) [assumed: cv2.aruco's sub-pixel corners on a
#: sharp, noise-free 8-bit image; Romero-Ramirez et al. 2018 measured 0.14 px of jitter for ArUco's]
SIGMA_PX = 0.15
SIZES_MM = (100.0, 150.0, 200.0)
DEPTHS_MM = (1100.0, 1400.0, 1700.0, 2000.0)
TILTS_DEG = (10.0, 25.0, 45.0)


def tag_corners(size_mm: float) -> np.ndarray:
    h = size_mm / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def _pixels(rig: StereoRig, size_mm: float, rvec: np.ndarray, tvec: np.ndarray, stereo: bool) -> np.ndarray:
    obj = tag_corners(size_mm)
    xl, _ = cv2.projectPoints(obj, rvec, tvec, rig.left.K, rig.left.dist)
    if not stereo:
        return xl.reshape(-1)
    R = cv2.Rodrigues(rvec)[0]
    Rr, tr = rig.R @ R, rig.R @ tvec + np.asarray(rig.T, float)
    xr, _ = cv2.projectPoints(obj, cv2.Rodrigues(Rr)[0], tr, rig.right.K, rig.right.dist)
    return np.concatenate([xl.reshape(-1), xr.reshape(-1)])


def pose_covariance(rig: StereoRig, size_mm: float, R: np.ndarray, t_mm, sigma_px: float = SIGMA_PX,
                    stereo: bool = True) -> np.ndarray:
    """The 6 x 6 covariance of (rotation vector, rad; translation, mm) of the tag's pose from its corners."""
    rvec = cv2.Rodrigues(np.asarray(R, float))[0].reshape(3)
    tvec = np.asarray(t_mm, float).reshape(3)
    x0 = _pixels(rig, size_mm, rvec, tvec, stereo)
    J = np.zeros((x0.size, 6))
    for k in range(6):
        h = 1e-6 if k < 3 else 1e-3
        d = np.zeros(6)
        d[k] = h
        J[:, k] = (_pixels(rig, size_mm, rvec + d[:3], tvec + d[3:], stereo)
                   - _pixels(rig, size_mm, rvec - d[:3], tvec - d[3:], stereo)) / (2 * h)
    return sigma_px ** 2 * np.linalg.inv(J.T @ J)


@dataclass(frozen=True)
class TagPrediction:
    size_mm: float
    depth_mm: float
    tilt_deg: float
    stereo: bool
    rms_deg: float
    median_deg: float
    p95_deg: float
    depth_sigma_mm: float


def facing_tilted(tilt_deg: float, axis_deg: float = 0.0) -> np.ndarray:
    """A tag facing the cameras (its z toward them), tilted by ``tilt_deg`` about an in-plane axis."""
    R0 = cv2.Rodrigues(np.array([np.pi, 0.0, 0.0]))[0]
    a = np.radians(axis_deg)
    return R0 @ cv2.Rodrigues(np.radians(tilt_deg) * np.array([np.cos(a), np.sin(a), 0.0]))[0]


def predict(rig: StereoRig, size_mm: float, depth_mm: float, tilt_deg: float, sigma_px: float = SIGMA_PX,
            stereo: bool = True, offset_mm=(-220.0, 175.0), samples: int = 4000, seed: int = 0) -> TagPrediction:
    """The predicted rotation error (geodesic, deg) of a tag at ``depth_mm`` under the thesis's initial point's
    offset, tilted by ``tilt_deg`` (averaged over the tilt's in-plane direction)."""
    rng = np.random.default_rng(seed)
    angles, depth_var = [], []
    for axis in (0.0, 90.0, 180.0, 270.0):
        cov = pose_covariance(rig, size_mm, facing_tilted(tilt_deg, axis), (*offset_mm, depth_mm), sigma_px, stereo)
        draws = rng.multivariate_normal(np.zeros(3), cov[:3, :3], samples // 4)
        angles.append(np.degrees(np.linalg.norm(draws, axis=1)))
        depth_var.append(cov[5, 5])
    a = np.concatenate(angles)
    return TagPrediction(size_mm, depth_mm, tilt_deg, stereo, float(np.sqrt(np.mean(a ** 2))), float(np.median(a)),
                         float(np.percentile(a, 95)), float(np.sqrt(np.mean(depth_var))))


def table(rig: StereoRig, sigma_px: float = SIGMA_PX, sizes=SIZES_MM, depths=DEPTHS_MM, tilts=TILTS_DEG) -> list[TagPrediction]:
    return [predict(rig, s, d, tl, sigma_px, stereo) for s in sizes for d in depths for tl in tilts
            for stereo in (False, True)]


def write_csv(path: Path, rows: list[TagPrediction]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["tag_mm", "depth_mm", "tilt_deg", "cameras", "rotation_rms_deg", "rotation_median_deg",
                    "rotation_p95_deg", "depth_sigma_mm"])
        for r in rows:
            w.writerow([f"{r.size_mm:g}", f"{r.depth_mm:g}", f"{r.tilt_deg:g}", 2 if r.stereo else 1,
                        f"{r.rms_deg:.4f}", f"{r.median_deg:.4f}", f"{r.p95_deg:.4f}", f"{r.depth_sigma_mm:.3f}"])
