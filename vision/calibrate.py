"""Vision room: stereo calibration from chessboard image pairs, as the thesis did it with Bouguet's toolbox,
done with OpenCV (no MuJoCo: runs on a user's own photographs).

Corners by ``cv2.findChessboardCornersSB``, each camera by ``cv2.calibrateCamera`` and the pair by
``cv2.stereoCalibrate``. Distortion models (``model``): ``k1k2`` (radial 2), ``k1k2p`` (radial 2 +
tangential: Bouguet's default, k3 fixed at 0), ``full`` (k1, k2, p1, p2, k3). OpenCV does not estimate
skew: ``alpha_c`` is 0 in the result, as with Bouguet's default ``est_alpha = 0``.
"""

from __future__ import annotations
import json
import logging
from dataclasses import dataclass
from pathlib import Path
import cv2
import numpy as np
from tqdm import tqdm
from vision.errors import CalibrationError, SettingsError
from vision.calibration import save_mat, save_yaml
from vision.camera import BouguetCamera, StereoRig

log = logging.getLogger(__name__)


MODELS = {
    "k1k2": cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
    "k1k2p": cv2.CALIB_FIX_K3,
    "full": 0,
}


SB_FLAGS = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY


class CalibrationFailed(CalibrationError):
    """Too few usable views, or OpenCV's calibration did not converge."""


@dataclass
class CalibrationResult:
    rig: StereoRig
    image_size: tuple[int, int]
    rms_left: float
    rms_right: float
    rms_stereo: float
    views: int
    residuals: np.ndarray  # N x 2 px, both cameras, for the plot
    points: np.ndarray  # N x 2 px, where the residuals are


def detect(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Inner corners (N x 2, row-major) in a canonical order, or None when the board is not found."""
    ok, c = cv2.findChessboardCornersSB(gray, pattern, flags=SB_FLAGS)
    if not ok:
        return None
    return canonical(c.reshape(-1, 2), pattern)


def canonical(c: np.ndarray, pattern: tuple[int, int]) -> np.ndarray:
    """The grid's symmetric orderings reduced to one: first corner top-left, rows running to the right.

    Both cameras of a near-parallel rig then number the same physical corner alike.
    """
    cols, rows = pattern
    g = c.reshape(rows, cols, 2)
    cands = [g, g[::-1], g[:, ::-1], g[::-1, ::-1]]
    if cols == rows:
        cands += [np.transpose(x, (1, 0, 2)) for x in cands]

    def key(x):
        row_dir = x[0, -1] - x[0, 0]
        return (abs(row_dir[1]) > abs(row_dir[0]) or row_dir[0] < 0, float(x[0, 0].sum()))

    return min(cands, key=key).reshape(-1, 2)


def object_points(pattern: tuple[int, int], square_mm: float) -> np.ndarray:
    cols, rows = pattern
    return np.array([(i * square_mm, j * square_mm, 0.0) for j in range(rows) for i in range(cols)], np.float32)


def calibrate_pairs(pairs, pattern: tuple[int, int], square_mm: float, image_size: tuple[int, int],
                    model: str = "k1k2p", progress: bool = False) -> CalibrationResult:
    """Calibrate each camera and the pair from grayscale image pairs of a chessboard."""
    if model not in MODELS:
        raise SettingsError(f"unknown distortion model {model!r}: valid are {', '.join(MODELS)}")
    obj, img_l, img_r = [], [], []
    for left, right in tqdm(pairs, desc="corners", disable=not progress, unit="pair"):
        cl, cr = detect(left, pattern), detect(right, pattern)
        if cl is None or cr is None:
            log.info("board not found in a pair: skipped")
            continue
        obj.append(object_points(pattern, square_mm))
        img_l.append(cl.astype(np.float32))
        img_r.append(cr.astype(np.float32))
    if len(obj) < 6:
        raise CalibrationFailed(f"only {len(obj)} pair(s) with the board found in both images; at least 6 are needed")
    flags = MODELS[model]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rms_l, K1, d1, _, _ = cv2.calibrateCamera(obj, img_l, image_size, None, None, flags=flags, criteria=crit)
    rms_r, K2, d2, _, _ = cv2.calibrateCamera(obj, img_r, image_size, None, None, flags=flags, criteria=crit)
    rms, K1, d1, K2, d2, R, T, _, _ = cv2.stereoCalibrate(
        obj, img_l, img_r, K1, d1, K2, d2, image_size, flags=flags | cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
    left = BouguetCamera.from_opencv(K1, d1.ravel()[:5], image_size)
    right = BouguetCamera.from_opencv(K2, d2.ravel()[:5], image_size)
    rig = StereoRig(left, right, tuple(cv2.Rodrigues(R)[0].ravel()), tuple(T.ravel()))
    res, pts = [], []
    for o, cl, cr in zip(obj, img_l, img_r):
        ok, rv, tv = cv2.solvePnP(o, cl, K1, d1)
        proj = cv2.projectPoints(o, rv, tv, K1, d1)[0].reshape(-1, 2)
        res.append(cl - proj)
        pts.append(cl)
        Rl = cv2.Rodrigues(rv)[0]
        rv_r = cv2.Rodrigues(R @ Rl)[0]
        tv_r = R @ tv + T
        proj_r = cv2.projectPoints(o, rv_r, tv_r, K2, d2)[0].reshape(-1, 2)
        res.append(cr - proj_r)
        pts.append(cr)
    return CalibrationResult(rig, image_size, float(rms_l), float(rms_r), float(rms), len(obj),
                             np.vstack(res), np.vstack(pts))


def compare(result: StereoRig, truth: StereoRig) -> dict[str, float]:
    """Errors of an estimated rig against the truth: focal (relative), principal point (px), distortion,
    baseline (mm), rotation (deg)."""
    out = {}
    for side in ("left", "right"):
        e, t = getattr(result, side), getattr(truth, side)
        out[f"fc_{side}_rel"] = float(np.max(np.abs(np.array(e.fc) / np.array(t.fc) - 1.0)))
        out[f"cc_{side}_px"] = float(np.max(np.abs(np.array(e.cc) - np.array(t.cc))))
        out[f"kc_{side}_abs"] = float(np.max(np.abs(np.array(e.kc) - np.array(t.kc))))
    out["baseline_mm"] = float(abs(result.baseline - truth.baseline))
    out["T_mm"] = float(np.max(np.abs(np.array(result.T) - np.array(truth.T))))
    out["rotation_deg"] = float(np.degrees(np.linalg.norm(cv2.Rodrigues(result.R.T @ truth.R)[0])))
    return out


def residual_plot(path: Path, result: CalibrationResult, scale: float = 200.0) -> None:
    """A PNG of the reprojection residuals: each corner's residual as a line, magnified ``scale`` times."""
    W, H = result.image_size
    img = np.full((H, W, 3), 255, np.uint8)
    for (x, y), (dx, dy) in zip(result.points, result.residuals):
        p0 = (int(round(x)), int(round(y)))
        p1 = (int(round(x + scale * dx)), int(round(y + scale * dy)))
        cv2.line(img, p0, p1, (200, 60, 20), 1, cv2.LINE_AA)
        cv2.circle(img, p0, 2, (30, 30, 30), -1)
    cv2.putText(img, f"reprojection residuals x{scale:g}  RMS {result.rms_stereo:.3f} px  ({result.views} views)",
                (20, 36), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (0, 0, 0), 2, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


def write_outputs(out: Path, result: CalibrationResult, truth: StereoRig | None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(out / "stereo.yaml", result.rig, result.image_size, result.rms_stereo)
    save_mat(out / "Calib_Results_stereo.mat", result.rig, result.image_size)
    residual_plot(out / "residuals.png", result)
    report = {"views": result.views, "rms_left_px": result.rms_left, "rms_right_px": result.rms_right,
              "rms_stereo_px": result.rms_stereo, "baseline_mm": result.rig.baseline}
    if truth is not None:
        report["errors_vs_truth"] = compare(result.rig, truth)
    (out / "report.json").write_text(json.dumps(report, indent=2))
    return report
