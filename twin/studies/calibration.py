"""Twin room (studies): the thesis's calibration on rendered images — the 1 x 1 m board (10 x 10 squares of
100 mm) in seeded poses that fill the view of both C270 models, calibrated by `vision.calibrate` and
compared with the ground truth."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import pinocchio as pin
from tqdm import tqdm
from twin.cache import cache_dir, key_of  # cache_dir re-exported: the calibration cache lives there
from twin.world.cameras import C270Rig
from twin.station.lens import CaptureSettings, LensModel
from twin.errors import ConfigError
from twin.station.config import BOARD_SQUARE_M, BOARD_SQUARES, CAMERA_NAMES, SceneConfig, board_corners_board_frame
from twin.world.scene import Scene
from vision.camera import StereoRig
from vision.calibrate import CalibrationFailed, CalibrationResult, CornerSearch, calibrate_pairs

log = logging.getLogger(__name__)


def board_poses(n: int, rng: np.random.Generator, cfg: SceneConfig, truth: StereoRig, margin_px: float = 25.0):
    """Seeded board poses (SE3, board in the left-camera frame, m) whose 81 corners lie inside both images; ``truth``
    in metres (`C270Rig.true_rig` ``("m")``)."""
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
        for cam, Xc in ((truth.left, X), (truth.right, X @ truth.R.T + np.array(truth.T))):
            uv = cam.project(Xc.T)
            if np.any(uv < margin_px) or np.any(uv[0] > W - 1 - margin_px) or np.any(uv[1] > H - 1 - margin_px):
                ok = False
        if ok:
            poses.append(pin.SE3(R, t))
    return poses


def render_pairs(scene: Scene, rig: C270Rig, poses) -> list[tuple[np.ndarray, np.ndarray]]:
    return list(iter_pairs(scene, rig, poses))


def iter_pairs(scene: Scene, rig: C270Rig, poses):
    """The rig's (left, right) images of the board at each pose, a pair at a time as they are rendered."""
    for T in poses:
        scene.set_board(T)
        yield rig.image(CAMERA_NAMES[0], 0.0), rig.image(CAMERA_NAMES[1], 0.0)


def calibrate_rendered(cfg: SceneConfig | None = None, views: int = 28, seed: int = 0, model: str = "k1k2p",
                       renderer: str = "mujoco", progress: bool = False, lens: str = "webcam",
                       capture: CaptureSettings | None = None) -> tuple[CalibrationResult, StereoRig]:
    """The thesis's calibration on rendered images; returns the result and the ground truth (T in mm)."""
    if not 6 <= views <= 200:
        raise ConfigError(f"views must be in 6..200, got {views}")
    base = cfg or SceneConfig()
    cfg = dataclasses.replace(base, calibration_board=True)
    scene = Scene.build(cfg)
    scene.set_target(np.array([0.0, 0.0, -3.0]))  # the ball out of sight, behind the cameras
    rng = np.random.default_rng(seed)
    lenses = {n: LensModel.webcam(n) if lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES}
    pattern = (BOARD_SQUARES - 1, BOARD_SQUARES - 1)
    # rendered views: the quick detector (`SB_QUICK_FLAGS`), each view's boards searched while the next is rendered
    with C270Rig(scene, lenses=lenses, settings=capture or CaptureSettings(), renderer=renderer, rng=rng) as rig, \
            CornerSearch(pattern, accuracy=False) as search:
        truth = rig.true_rig("mm")
        truth_m = rig.true_rig("m")
        poses = board_poses(views, rng, cfg, truth_m)
        pairs, searches = [], []
        for pair in iter_pairs(scene, rig, tqdm(poses, desc="render", disable=not progress, unit="pose")):
            pairs.append(pair)
            searches += [search.submit(g) for g in pair]
        found = [f.result() for f in searches]
    size = (cfg.optics.width_px, cfg.optics.height_px)
    result = calibrate_pairs(pairs, pattern, BOARD_SQUARE_M * 1000.0, size, model, progress, accuracy=False,
                             found=found)
    return result, truth


#: Bump when the station calibration's recipe changes: cached results of another recipe are not reused.
CACHE_VERSION = 7  # 2: the camera response (uvc) in the key and in the images; 3: made on one BLAS thread;
# 4: the skew refinement with its Jacobian in closed form (the same minimum to 1e-4 mm of T, not bit for bit);
# 5: the corners by the sector-based detector without its upsampling (vision.calibrate.SB_QUICK_FLAGS); 6: the
# boards placed inside the right view too (its baseline had been divided by 1000 twice: 4 of 30 views fell off it);
# 7: views of 1280 px and more searched at half size (vision.calibrate.HALF_SIZE_FROM_PX)
STATION_VIEWS, STATION_SEED, STATION_MODEL = 30, 0, "thesis"


def station_key(cfg: SceneConfig, lens: str, capture: CaptureSettings) -> str:
    """What a station calibration depends on: the cameras, their mounting and the image formation (not the
    target, the distractors or the operator)."""
    import dataclasses

    cams = {k: v for k, v in dataclasses.asdict(cfg).items()
            if k in ("arc_height_mm", "baseline_mm", "toe_in_deg", "station_offset_mm", "optics", "lamp_above_arc_mm",
                     "wobj_literal", "mjcf", "mounting")}
    cap = {k: v for k, v in dataclasses.asdict(capture).items() if k in ("brightness", "contrast", "noise_sigma", "response")}
    doc = {"v": CACHE_VERSION, "station": cams, "lens": lens, "capture": cap, "views": STATION_VIEWS,
           "seed": STATION_SEED, "model": STATION_MODEL}
    return key_of(doc)


def station_calibration(cfg: SceneConfig, lens: str = "webcam", capture: CaptureSettings | None = None,
                        progress: bool = False) -> tuple[StereoRig, dict]:
    """The vision's calibration of a station, as the thesis made it: ``twin calibrate`` on rendered board views
    (the thesis's model: 30 views, the 3 worst dropped), computed once per station and cached (`cache_dir`).

    Returns the rig (T in mm) and a short report (views used, RMS). The cache is written atomically, so two
    processes calibrating the same station at once both end with the same file; a lock beside it makes the
    others wait for the first instead of calibrating too."""
    capture = capture or CaptureSettings()
    key = station_key(cfg, lens, capture)
    d = cache_dir() / "calibration" / key
    yaml, rep = d / "stereo.yaml", d / "report.json"
    cached = _cached(yaml, rep, d)
    if cached is not None:
        return cached
    d.parent.mkdir(parents=True, exist_ok=True)
    with _station_lock(d.parent / f".{key}.lock"):  # one process calibrates a station; the others wait and read it
        cached = _cached(yaml, rep, d)
        if cached is not None:
            return cached
        return _calibrate_station(cfg, lens, capture, progress, d, yaml, rep)


#: Station calibrations this process has made (not read from the cache): `twin tune` counts its cache's hits by it.
MADE = [0]


def _cached(yaml, rep, d):
    import json

    from vision.calibration import load_stereo

    if yaml.is_file() and rep.is_file():
        try:
            return load_stereo(yaml), json.loads(rep.read_text())
        except (OSError, ValueError) as exc:  # a corrupt cache entry is recomputed, not trusted
            log.warning("station calibration cache %s is unreadable (%s): calibrating again", d, exc)
    return None


class _station_lock:
    """An exclusive lock on a file beside the cache entry (``fcntl.flock``: the workers of one machine, or of a shared
    path whose file system supports it; where it does not, two workers may both calibrate and both write the same
    file atomically, which is only wasted work)."""

    def __init__(self, path):
        self.path = path
        self.fh = None

    def __enter__(self):
        try:
            import fcntl

            self.fh = open(self.path, "a")
            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except (OSError, ImportError) as exc:
            log.info("no lock on %s (%s): calibrating without one", self.path, exc)
        return self

    def __exit__(self, *exc):
        if self.fh is not None:
            self.fh.close()  # closing releases the lock


def _calibrate_station(cfg, lens, capture, progress, d, yaml, rep):
    import json
    import os

    from vision.calibration import load_stereo

    MADE[0] += 1
    log.info("calibrating the station (rendered board, %d views, model %s): once per station", STATION_VIEWS,
             STATION_MODEL)
    result, _ = calibrate_rendered(cfg, views=STATION_VIEWS, seed=STATION_SEED, model=STATION_MODEL, lens=lens,
                                   capture=capture, progress=progress)
    report = {"views_used": result.views, "views": STATION_VIEWS, "model": STATION_MODEL,
              "rms_stereo_px": round(result.rms_stereo, 6)}
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / f".stereo.{os.getpid()}.yaml"
    from vision.calibration import save_yaml

    save_yaml(tmp, result.rig, result.image_size, result.rms_stereo)
    rig = load_stereo(tmp)  # what every later run reads back, exactly
    os.replace(tmp, yaml)
    tmp_r = d / f".report.{os.getpid()}.json"
    tmp_r.write_text(json.dumps(report))
    os.replace(tmp_r, rep)
    return rig, report
