"""Twin room (studies): the thesis's calibration on rendered images — the 1 x 1 m board (10 x 10 squares of
100 mm) in seeded poses that fill the view of both C270 models, calibrated by `vision.calibrate` and
compared with the ground truth."""

from __future__ import annotations
import math
import numpy as np
import pinocchio as pin
from tqdm import tqdm
from twin.world.cameras import C270Rig
from twin.station.lens import CaptureSettings
from twin.errors import ConfigError
from twin.station.config import BOARD_SQUARE_M, BOARD_SQUARES, CAMERA_NAMES, SceneConfig, board_corners_board_frame
from twin.world.scene import Scene
from vision.camera import StereoRig
from vision.calibrate import CalibrationFailed, CalibrationResult, calibrate_pairs


def board_poses(n: int, rng: np.random.Generator, cfg: SceneConfig, truth: StereoRig, margin_px: float = 25.0):
    """Seeded board poses (SE3, board in the left-camera frame) whose 81 corners lie inside both images."""
    P = board_corners_board_frame()
    W, H = cfg.optics.width_px, cfg.optics.height_px
    poses, tries = [], 0
    while len(poses) < n:
        tries += 1
        if tries > 200 * n:
            raise CalibrationFailed(f"could not place {n} board poses inside both views")
        depth = rng.uniform(1.3, 1.7)
        R = pin.utils.rpyToMatrix(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4))
        R = R @ pin.utils.rotate("x", math.pi)  # the tiles face the camera
        t = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-0.18, 0.18), depth])
        X = P @ R.T + t
        if np.any(X[:, 2] < 0.5):
            continue
        ok = True
        for cam, Xc in ((truth.left, X), (truth.right, X @ truth.R.T + np.array(truth.T) / 1000.0)):
            uv = cam.project(Xc.T)
            if np.any(uv < margin_px) or np.any(uv[0] > W - 1 - margin_px) or np.any(uv[1] > H - 1 - margin_px):
                ok = False
        if ok:
            poses.append(pin.SE3(R, t))
    return poses


def render_pairs(scene: Scene, rig: C270Rig, poses) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for T in poses:
        scene.set_board(T)
        out.append((rig.image(CAMERA_NAMES[0], 0.0), rig.image(CAMERA_NAMES[1], 0.0)))
    return out


def calibrate_rendered(cfg: SceneConfig | None = None, views: int = 28, seed: int = 0, model: str = "k1k2p",
                       renderer: str = "mujoco", progress: bool = False) -> tuple[CalibrationResult, StereoRig]:
    """The thesis's calibration on rendered images; returns the result and the ground truth (T in mm)."""
    if not 6 <= views <= 200:
        raise ConfigError(f"views must be in 6..200, got {views}")
    base = cfg or SceneConfig()
    cfg = SceneConfig(**{**base.__dict__, "calibration_board": True})
    scene = Scene.build(cfg)
    scene.set_target(np.array([0.0, 0.0, -3.0]))  # the ball out of sight, behind the cameras
    rng = np.random.default_rng(seed)
    with C270Rig(scene, settings=CaptureSettings(), renderer=renderer, rng=rng) as rig:
        truth = rig.true_rig("mm")
        truth_m = rig.true_rig("m")
        poses = board_poses(views, rng, cfg, truth_m)
        pairs = render_pairs(scene, rig, tqdm(poses, desc="render", disable=not progress, unit="pose"))
    size = (cfg.optics.width_px, cfg.optics.height_px)
    result = calibrate_pairs(pairs, (BOARD_SQUARES - 1, BOARD_SQUARES - 1), BOARD_SQUARE_M * 1000.0, size, model,
                             progress)
    return result, truth
