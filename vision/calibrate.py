"""Vision room: stereo calibration from chessboard image pairs, as the thesis did it with Bouguet's toolbox,
done with OpenCV (no MuJoCo: runs on a user's own photographs).

Corners by ``cv2.findChessboardCornersSB``, or, where it fails on a view, the classic
``cv2.findChessboardCorners`` refined by ``cv2.cornerSubPix`` (the report says which found each view); each
camera by ``cv2.calibrateCameraExtended`` (with the standard deviations of the intrinsics and the per-view
errors) and the pair by ``cv2.stereoCalibrate``. The standard deviations of R and T come from the spread of
the per-view relative poses (OpenCV gives none for the pair). What the views cannot determine is said in
``warnings``: a focal length whose standard deviation is a large share of it, boards all nearly
fronto-parallel or all at one distance, with the views to add. Distortion models (``model``): ``k1k2`` (radial 2), ``k1k2p`` (radial 2 +
tangential: Bouguet's default, k3 fixed at 0), ``full`` (k1, k2, p1, p2, k3), and ``thesis``: the thesis's
settings (section 2.4.3.1) — skew and the sixth-order radial term estimated, and of the views given the
``THESIS_DROPPED`` with the highest reprojection error dropped. OpenCV does not estimate skew, so for
``thesis`` each camera is refined by a bundle adjustment of Bouguet's model (`refine_with_skew`, scipy) and
the pair is solved on the normalised points; the other models leave ``alpha_c`` at 0, as Bouguet's default
``est_alpha = 0`` does.
"""

from __future__ import annotations
import json
import logging
import math
import os
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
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
    "thesis": 0,  # k1, k2, p1, p2, k3 and the skew alpha_c (refined with the Bouguet model, see `refine_with_skew`)
}
#: The thesis's calibration (section 2.4.3.1): 30 views, the 3 with the highest reprojection error dropped.
THESIS_VIEWS, THESIS_DROPPED = 30, 3


#: The sector-based detector's flags: ACCURACY (the image upsampled against aliasing) for a user's photographs; the
#: exhaustive search only where the quick one finds no board (where both find it, the corners are the same: 20 of
#: 20 rendered views compared, and 1.2 times faster).
SB_FLAGS = cv2.CALIB_CB_ACCURACY
#: The same without ACCURACY: the rendered station's views (`twin.studies.calibration`). Against the true corners of
#: 16 rendered 1280 x 960 views, 0.178 px RMS against ACCURACY's 0.161, in a quarter of the time (95 against 370 ms
#: an image on one thread); the station's calibration stays well inside the suite's tolerances (T 0.05 mm from the
#: truth, the rotation 0.01 degree, the focal lengths 0.4 px, the principal points 0.5 px, the RMS 0.11 px).
SB_QUICK_FLAGS = 0
#: Rendered views at least this wide are searched at half size first (``accuracy=False``): the sector-based detector's
#: time goes with the pixels, so a quarter of them is about 8 times faster (55 against 150 ms a 1280 x 960 station
#: view on one thread); the corners are scaled back (a half-size pixel's centre x is full-size ``2 x + 0.5``). Against
#: the true corners of 56 rendered station views, 0.217 px RMS against the full-size search's 0.172; the station's
#: calibration stays inside the suite's tolerances (`docs/how-to/calibrate.md` has the figures). Where the half-size
#: search finds no board, or its squares are under `HALF_SIZE_MIN_SQUARE_PX` there (a board that small loses its
#: corners' accuracy: 0.24 px RMS at 20 px squares against 0.07-0.09 at 25-45 px, synthetic boards), the full-size
#: search runs.
HALF_SIZE_FROM_PX = 1280
HALF_SIZE_MIN_SQUARE_PX = 24.0


class CalibrationFailed(CalibrationError):
    """Too few usable views, or OpenCV's calibration did not converge."""


#: A focal length whose standard deviation exceeds this share of it is "not determined by the views".
FOCAL_STD_SHARE = 0.01
#: Views whose boards all lie within this tilt of the image plane (deg) are "nearly fronto-parallel".
FRONTO_PARALLEL_DEG = 8.0
#: Boards whose distances all lie within this share of their median are "all at one distance".
ONE_DISTANCE_SHARE = 0.05
#: The classic detector's corner refinement.
SUBPIX_WINDOW = (11, 11)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)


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
    view_reports: list = field(default_factory=list)  # one dict per pair given: name, used, reason, detectors, errors
    std: dict = field(default_factory=dict)  # standard deviations: fc/cc/kc per camera (px, -), om (rad), T (mm)
    warnings: list = field(default_factory=list)  # what the views cannot determine, and what to add


def find_corners(gray: np.ndarray, pattern: tuple[int, int], accuracy: bool = True) -> tuple[np.ndarray | None, str]:
    """Inner corners (N x 2, row-major, canonical order) and the detector that found them ("sb" or "classic"),
    or (None, "") when neither finds the board. ``accuracy=False``: the sector-based detector without its
    upsampling (`SB_QUICK_FLAGS`: rendered views)."""
    sb = SB_FLAGS if accuracy else SB_QUICK_FLAGS
    if not accuracy and gray.shape[1] >= HALF_SIZE_FROM_PX:
        (H, W), (h, w) = gray.shape, (gray.shape[0] // 2, gray.shape[1] // 2)
        ok, c = cv2.findChessboardCornersSB(cv2.resize(gray, (w, h), interpolation=cv2.INTER_AREA), pattern, flags=sb)
        if ok and _square_px(c.reshape(-1, 2), pattern) >= HALF_SIZE_MIN_SQUARE_PX:
            full = (c.reshape(-1, 2).astype(np.float64) + 0.5) * (W / w, H / h) - 0.5  # pixel centres, full size
            return canonical(full.astype(np.float32), pattern), "sb"
    for flags in (sb, sb | cv2.CALIB_CB_EXHAUSTIVE):
        ok, c = cv2.findChessboardCornersSB(gray, pattern, flags=flags)
        if ok:
            return canonical(c.reshape(-1, 2), pattern), "sb"
    ok, c = cv2.findChessboardCorners(gray, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if ok:
        c = cv2.cornerSubPix(gray, c.astype(np.float32), SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA)
        return canonical(c.reshape(-1, 2), pattern), "classic"
    return None, ""


def _square_px(c: np.ndarray, pattern: tuple[int, int]) -> float:
    """The median side of a found grid's squares, px (neighbours along its rows and its columns)."""
    g = c.reshape(pattern[1], pattern[0], 2)
    sides = np.concatenate([np.linalg.norm(np.diff(g, axis=1), axis=2).ravel(),
                            np.linalg.norm(np.diff(g, axis=0), axis=2).ravel()])
    return float(np.median(sides))


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class CornerSearch:
    """`find_corners` of images as they come, one image per core at a time (OpenCV lets go of Python's lock while it
    searches; its own threads are off meanwhile: on 2 cores, 0.25 s an image against 0.44 s with OpenCV's threads on
    one image at a time), or each at once where OpenCV is held to one thread (a worker of twin tune's pool, one per
    core, stays on one). A context: `submit` gives a future of the image's ``(corners, detector)``, the same as
    found alone; OpenCV's thread count is given back at the end. The caller may go on meanwhile (the rendered
    station renders its next view while the last ones are searched)."""

    def __init__(self, pattern: tuple[int, int], accuracy: bool = True, workers: int | None = None,
                 most: int | None = None):
        """``workers``: the threads (default: one per core, or 1 where OpenCV is held to one thread); ``most``: no more
        than this (the images there are)."""
        self.pattern, self.accuracy = pattern, accuracy
        n = workers or (cores() if cv2.getNumThreads() > 1 else 1)
        self.workers = max(1, min(n, most)) if most is not None else n
        self._pool = None
        self._threads = None

    def __enter__(self) -> "CornerSearch":
        if self.workers > 1:
            self._threads = cv2.getNumThreads()
            cv2.setNumThreads(1)
            self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="corners")
        return self

    def submit(self, gray: np.ndarray) -> Future:
        if self._pool is not None:
            return self._pool.submit(find_corners, gray, self.pattern, self.accuracy)
        done: Future = Future()
        try:
            done.set_result(find_corners(gray, self.pattern, self.accuracy))
        except Exception as exc:  # raised where its result is taken, as the pool's
            done.set_exception(exc)
        return done

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)
            self._pool = None
            cv2.setNumThreads(self._threads)


def find_all_corners(images, pattern: tuple[int, int], workers: int | None = None, progress: bool = False,
                     desc: str = "corners", accuracy: bool = True) -> list[tuple[np.ndarray | None, str]]:
    """`find_corners` of every image (`CornerSearch`: one image per core at a time). Each image's corners are the
    same as found alone."""
    images = list(images)
    bar = tqdm(total=len(images), desc=desc, disable=not progress, unit="image")
    try:
        with CornerSearch(pattern, accuracy, workers, most=len(images)) as search:
            futures = [search.submit(g) for g in images]
            for f in futures:
                f.add_done_callback(lambda _: bar.update())
            return [f.result() for f in futures]
    finally:
        bar.close()


def detect(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Inner corners (N x 2, row-major) in a canonical order, or None when the board is not found."""
    return find_corners(gray, pattern)[0]


#: Inner-corner sizes ``--board auto`` tries, the common printed boards first.
COMMON_BOARDS = ((9, 6), (8, 6), (7, 6), (9, 7), (7, 5), (6, 5), (5, 4), (8, 5), (10, 7), (11, 8), (9, 9), (8, 8),
                 (7, 7), (6, 6), (6, 4), (4, 3))


def detect_board_size(grays, candidates=COMMON_BOARDS, tries: int = 3) -> tuple[int, int]:
    """The first candidate found by the classic detector in one of the first ``tries`` images (either
    orientation); a `CalibrationFailed` naming the sizes tried when none is."""
    for gray in list(grays)[:tries]:
        for cols, rows in candidates:
            for pat in ((cols, rows), (rows, cols)) if cols != rows else ((cols, rows),):
                ok, _ = cv2.findChessboardCorners(gray, pat, flags=cv2.CALIB_CB_ADAPTIVE_THRESH
                                                  | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK)
                if ok:
                    return pat
    raise CalibrationFailed("no board size found: tried " + ", ".join(f"{c}x{r}" for c, r in candidates)
                            + " inner corners; give --board COLSxROWS")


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
                    model: str = "k1k2p", progress: bool = False, names=None, min_pairs: int = 6,
                    strict: bool = False, accuracy: bool = True, found=None) -> CalibrationResult:
    """Calibrate each camera and the pair from grayscale image pairs of a chessboard (``accuracy``: `find_corners`'s;
    ``found``: each image's `find_corners`, left then right of each pair, when they were searched already).

    A pair where either board is not found is skipped (one log line naming it; ``strict`` refuses instead);
    fewer than ``min_pairs`` usable pairs is a `CalibrationFailed`.

    The linear algebra runs on one BLAS thread: a multi-threaded BLAS sums in an order that depends on its thread
    count, which moved a 640 px station's calibration in the fourth decimal of T (0.1793 against 0.1791 mm with
    OPENBLAS_NUM_THREADS=1, as a Dask worker has it), and a closed loop amplifies that; on one thread the same
    images give the same calibration on any pool."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _calibrate_pairs(pairs, pattern, square_mm, image_size, model, progress, names, min_pairs, strict,
                                accuracy, found)


def _calibrate_pairs(pairs, pattern, square_mm, image_size, model, progress, names, min_pairs, strict, accuracy=True,
                     found=None):
    if model not in MODELS:
        raise SettingsError(f"unknown distortion model {model!r}: valid are {', '.join(MODELS)}")
    pairs = list(pairs)
    names = list(names) if names is not None else [f"pair {k + 1}" for k in range(len(pairs))]
    obj, img_l, img_r, used, reports = [], [], [], [], []
    if found is None:
        found = find_all_corners([g for pair in pairs for g in pair], pattern, progress=progress, accuracy=accuracy)
    elif len(found) != 2 * len(pairs):
        raise SettingsError(f"found must hold 2 searches a pair ({2 * len(pairs)}), got {len(found)}")
    for k, name in enumerate(names[:len(pairs)]):
        (cl, dl), (cr, dr) = found[2 * k], found[2 * k + 1]
        rep = {"name": name, "used": False, "detector_left": dl, "detector_right": dr}
        if cl is None or cr is None:
            sides = " and ".join(s for s, c in (("left", cl), ("right", cr)) if c is None)
            rep["reason"] = f"board of {pattern[0]}x{pattern[1]} inner corners not found in the {sides} image"
            if strict:
                raise CalibrationFailed(f"{name}: {rep['reason']} (--strict refuses a pair it cannot use)")
            log.info("%s skipped: %s", name, rep["reason"])  # in the report; `twin calibrate` prints each
            reports.append(rep)
            continue
        rep.update(used=True, reason="")
        reports.append(rep)
        used.append(rep)
        obj.append(object_points(pattern, square_mm))
        img_l.append(cl.astype(np.float32))
        img_r.append(cr.astype(np.float32))
    if len(obj) < max(3, min_pairs):
        raise CalibrationFailed(f"only {len(obj)} pair(s) with the board found in both images; at least "
                                f"{max(3, min_pairs)} are needed")
    with ThreadPoolExecutor(2, thread_name_prefix="calibrate") as pool:
        return _solve(pool, obj, img_l, img_r, used, reports, image_size, model, min_pairs)


def _both(pool: ThreadPoolExecutor, fn, left_args: tuple, right_args: tuple):
    """``fn`` of the left camera's and of the right one's arguments side by side (OpenCV and most of numpy let go of
    Python's lock; each result is the one computed alone)."""
    right = pool.submit(fn, *right_args)
    return fn(*left_args), right.result()


def _calibrate_cameras(pool, obj, img_l, img_r, image_size, flags, crit):
    """OpenCV's extended calibration of the left camera and of the right one, side by side (`_both`)."""
    def one(img):
        return cv2.calibrateCameraExtended(obj, img, image_size, None, None, flags=flags, criteria=crit)

    return _both(pool, one, (img_l,), (img_r,))


def _solve(pool, obj, img_l, img_r, used, reports, image_size, model, min_pairs) -> CalibrationResult:
    flags = MODELS[model]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    ((rms_l, K1, d1, rv_l, tv_l, sd_l, _, pv_l),
     (rms_r, K2, d2, rv_r, tv_r, sd_r, _, pv_r)) = _calibrate_cameras(pool, obj, img_l, img_r, image_size, flags, crit)
    if model == "thesis" and len(obj) - THESIS_DROPPED >= max(3, min_pairs):
        worst = set(np.argsort(-(pv_l.ravel() + pv_r.ravel()))[:THESIS_DROPPED].tolist())
        for k in sorted(worst):
            used[k].update(used=False, reason="dropped: one of the 3 views with the highest reprojection error "
                           "(the thesis's calibration)")
        keep = [k for k in range(len(obj)) if k not in worst]
        obj, img_l, img_r, used = ([x[k] for k in keep] for x in (obj, img_l, img_r, used))
        ((rms_l, K1, d1, rv_l, tv_l, sd_l, _, pv_l),
         (rms_r, K2, d2, rv_r, tv_r, sd_r, _, pv_r)) = _calibrate_cameras(pool, obj, img_l, img_r, image_size, flags,
                                                                          crit)
    rms, K1, d1, K2, d2, R, T, _, _ = cv2.stereoCalibrate(
        obj, img_l, img_r, K1, d1, K2, d2, image_size, flags=flags | cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
    left = BouguetCamera.from_opencv(K1, d1.ravel()[:5], image_size)
    right = BouguetCamera.from_opencv(K2, d2.ravel()[:5], image_size)
    if model == "thesis":  # skew: a bundle adjustment of Bouguet's model per camera, then the pair
        (left, pv_l, rv_l, tv_l), (right, pv_r, rv_r, tv_r) = _both(
            pool, refine_with_skew, (obj, img_l, K1, d1, rv_l, tv_l, image_size),
            (obj, img_r, K2, d2, rv_r, tv_r, image_size))
        rms_l, rms_r = float(np.sqrt(np.mean(pv_l ** 2))), float(np.sqrt(np.mean(pv_r ** 2)))
        R, T = stereo_from_normalised(obj, img_l, img_r, left, right, image_size)
        K1, d1, K2, d2 = left.K, left.dist, right.K, right.dist
    rig = StereoRig(left, right, tuple(cv2.Rodrigues(R)[0].ravel()), tuple(T.ravel()))
    res, pts = [], []
    rel_om, rel_T = [], []
    for k, (o, cl, cr) in enumerate(zip(obj, img_l, img_r)):
        ok, rv, tv = cv2.solvePnP(o, cl, K1, d1)
        proj = cv2.projectPoints(o, rv, tv, K1, d1)[0].reshape(-1, 2)
        res.append(cl - proj)
        pts.append(cl)
        Rl = cv2.Rodrigues(rv)[0]
        rv_rr = cv2.Rodrigues(R @ Rl)[0]
        tv_rr = R @ tv + T
        proj_r = cv2.projectPoints(o, rv_rr, tv_rr, K2, d2)[0].reshape(-1, 2)
        res.append(cr - proj_r)
        pts.append(cr)
        used[k]["rms_left_px"], used[k]["rms_right_px"] = float(pv_l.ravel()[k]), float(pv_r.ravel()[k])
        # the pair's relative pose as this view alone gives it (for the spread of R and T)
        ok_r, rvr, tvr = cv2.solvePnP(o, cr, K2, d2)
        Rr = cv2.Rodrigues(rvr)[0]
        rel_om.append(cv2.Rodrigues(Rr @ Rl.T)[0].ravel())
        rel_T.append((tvr - Rr @ Rl.T @ tv).ravel())
    n = len(obj)
    std = {}
    for side, sd in (("left", sd_l.ravel()), ("right", sd_r.ravel())):
        std[f"fc_{side}"] = [float(sd[0]), float(sd[1])]
        std[f"cc_{side}"] = [float(sd[2]), float(sd[3])]
        std[f"kc_{side}"] = [float(sd[4]), float(sd[5]), float(sd[6]), float(sd[7]), float(sd[8])]
    # R and T: the spread of the per-view relative poses (the noise), and what the intrinsics' own
    # uncertainty moves them by (each of fx, fy, cx, cy, k1, k2 of each camera by one standard deviation, the
    # pair re-solved with the intrinsics fixed), in quadrature
    var_om = (np.std(rel_om, axis=0, ddof=1) / math.sqrt(n)) ** 2
    var_T = (np.std(rel_T, axis=0, ddof=1) / math.sqrt(n)) ** 2
    om0 = cv2.Rodrigues(R)[0].ravel()
    moved = []  # the pair re-solved with one intrinsic moved, two at a time (each as alone), summed in this order
    for cam, (K, d, sd) in enumerate(((K1, d1, sd_l.ravel()), (K2, d2, sd_r.ravel()))):
        for j, (where, idx) in enumerate(((0, (0, 0)), (1, (1, 1)), (2, (0, 2)), (3, (1, 2)), (4, 0), (5, 1))):
            if not sd[where] > 0:
                continue
            Kp, dp = K.copy(), d.copy()
            if j < 4:
                Kp[idx] += sd[where]
            else:
                dp.ravel()[idx] += sd[where]
            args = (Kp, dp, K2, d2) if cam == 0 else (K1, d1, Kp, dp)
            moved.append(pool.submit(cv2.stereoCalibrate, obj, img_l, img_r, *args, image_size,
                                     flags=cv2.CALIB_FIX_INTRINSIC, criteria=crit))
    for f in moved:
        _, _, _, _, _, Rp, Tp, _, _ = f.result()
        var_om += (cv2.Rodrigues(Rp)[0].ravel() - om0) ** 2
        var_T += (Tp.ravel() - T.ravel()) ** 2
    std["om"] = np.sqrt(var_om).tolist()
    std["T"] = np.sqrt(var_T).tolist()
    result = CalibrationResult(rig, image_size, float(rms_l), float(rms_r), float(rms), n,
                               np.vstack(res), np.vstack(pts), reports, std)
    result.warnings = _warnings(result, rv_l, tv_l, obj[0].mean(axis=0))
    for w in result.warnings:
        log.warning("%s", w)
    return result


def _bouguet_residuals(x, P, U, n: int, jacobian: bool = False):
    """The reprojection errors of Bouguet's model (fc, cc, alpha_c, kc of 5: ``x[:10]``, then each view's rvec and
    tvec) over every corner of every view, ``(u - U, v - V)`` interleaved per corner, view after view; with
    ``jacobian``, also their derivatives (a sparse matrix, rows as the errors, columns as ``x``).

    P: n x m x 3 board points, U: n x m x 2 corners. The derivatives are the chain rule through the projection,
    the distortion and Rodrigues' formula (OpenCV's ``Rodrigues`` gives dR/drvec), checked against finite
    differences in the tests."""
    from scipy.sparse import csr_matrix

    fx, fy, cx, cy, alpha = x[:5]
    k1, k2, p1, p2, k3 = x[5:10]
    poses = x[10:].reshape(n, 6)
    Rs, dR = [], []
    for rv in poses[:, :3]:
        R, J = cv2.Rodrigues(np.ascontiguousarray(rv))
        Rs.append(R)
        dR.append(J.reshape(3, 3, 3))  # dR[k, a, b] = d R[a, b] / d rvec[k]
    Rs = np.array(Rs)
    Xc = np.einsum("nab,nmb->nma", Rs, P) + poses[:, None, 3:]
    X, Y, Z = Xc[..., 0], Xc[..., 1], Xc[..., 2]
    xn, yn = X / Z, Y / Z
    r2 = xn * xn + yn * yn
    rad = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
    xd = xn * rad + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn)
    yd = yn * rad + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn
    res = np.stack([fx * (xd + alpha * yd) + cx - U[..., 0], fy * yd + cy - U[..., 1]], axis=-1)  # n x m x 2
    if not jacobian:
        return res.ravel()
    m = P.shape[1]
    # each error depends on the 10 intrinsics and its own view's 6 pose terms: 16 columns a row (sparse: the
    # dense matrix would grow with the square of the views a user's folder holds)
    B = np.empty((n, m, 2, 16))
    B[..., 0, 0] = xd + alpha * yd
    B[..., 0, 1] = 0.0
    B[..., 0, 2] = 1.0
    B[..., 0, 3] = 0.0
    B[..., 0, 4] = fx * yd
    B[..., 1, 0] = 0.0
    B[..., 1, 1] = yd
    B[..., 1, 2] = 0.0
    B[..., 1, 3] = 1.0
    B[..., 1, 4] = 0.0
    # the distortion: d(xd, yd) / d(k1, k2, p1, p2, k3)
    dxd = np.stack([xn * r2, xn * r2 * r2, 2 * xn * yn, r2 + 2 * xn * xn, xn * r2 ** 3], axis=-1)
    dyd = np.stack([yn * r2, yn * r2 * r2, r2 + 2 * yn * yn, 2 * xn * yn, yn * r2 ** 3], axis=-1)
    B[..., 0, 5:10] = fx * (dxd + alpha * dyd)
    B[..., 1, 5:10] = fy * dyd
    # the pose: through the normalised point (xn, yn) and the camera-frame point X
    g = k1 + 2 * k2 * r2 + 3 * k3 * r2 * r2
    dxd_dxn = rad + 2 * g * xn * xn + 2 * p1 * yn + 6 * p2 * xn
    dxd_dyn = 2 * g * xn * yn + 2 * p1 * xn + 2 * p2 * yn
    dyd_dxn = dxd_dyn
    dyd_dyn = rad + 2 * g * yn * yn + 6 * p1 * yn + 2 * p2 * xn
    du_dxn, du_dyn = fx * (dxd_dxn + alpha * dyd_dxn), fx * (dxd_dyn + alpha * dyd_dyn)
    dv_dxn, dv_dyn = fy * dyd_dxn, fy * dyd_dyn
    iz = 1.0 / Z
    # d(xn, yn) / dX: xn = X/Z, yn = Y/Z
    dn_dX = np.zeros((n, m, 2, 3))
    dn_dX[..., 0, 0] = iz
    dn_dX[..., 0, 2] = -xn * iz
    dn_dX[..., 1, 1] = iz
    dn_dX[..., 1, 2] = -yn * iz
    duv_dn = np.stack([np.stack([du_dxn, du_dyn], -1), np.stack([dv_dxn, dv_dyn], -1)], -2)  # n x m x 2 x 2
    duv_dX = np.einsum("nmij,nmjk->nmik", duv_dn, dn_dX)  # n x m x 2 x 3
    dX_drv = np.einsum("nkab,nmb->nmak", np.array(dR), P)  # n x m x 3 (a) x 3 (k)
    B[..., 10:13] = np.einsum("nmia,nmak->nmik", duv_dX, dX_drv)
    B[..., 13:16] = duv_dX
    rows = n * m * 2
    view_cols = 10 + 6 * np.repeat(np.arange(n), m * 2)[:, None] + np.arange(6)
    indices = np.hstack([np.broadcast_to(np.arange(10), (rows, 10)), view_cols]).ravel()
    return res.ravel(), csr_matrix((B.reshape(-1), indices, np.arange(0, 16 * rows + 1, 16)), shape=(rows, x.size))


#: Up to this many entries (errors x parameters) the refinement's Jacobian is solved dense and exactly (a station's
#: 27 views: 0.75 million, converged in 8 evaluations); beyond it, sparse by LSMR, whose memory grows with the views
#: and not with their square (a user's folder of a few hundred photographs).
DENSE_JACOBIAN_MAX = 4_000_000


def refine_with_skew(obj, img, K, d, rvecs, tvecs, image_size,
                     dense_max: int = DENSE_JACOBIAN_MAX) -> tuple[BouguetCamera, np.ndarray, list, list]:
    """Bouguet's full model (fc, cc, alpha_c, kc of 5) and the views' poses refined together from OpenCV's
    estimate, by least squares on the reprojection error (scipy's trust-region reflective method with the
    Jacobian in closed form, `_bouguet_residuals`; dense and exact up to ``dense_max`` entries, else sparse).

    Returns the camera, the per-view RMS (px) and the refined rvecs and tvecs."""
    from scipy.optimize import least_squares

    n = len(obj)
    x0 = np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2], 0.0], np.asarray(d, float).ravel()[:5],
                         *[np.concatenate([np.ravel(r), np.ravel(t)]) for r, t in zip(rvecs, tvecs)]])
    P = np.array([np.asarray(o, float).reshape(-1, 3) for o in obj])
    U = np.array([np.asarray(u, float).reshape(-1, 2) for u in img])
    dense = U.size * x0.size <= dense_max
    sol = least_squares(lambda x: _bouguet_residuals(x, P, U, n), x0,
                        jac=lambda x: (lambda J: J.toarray() if dense else J)(_bouguet_residuals(x, P, U, n, True)[1]),
                        method="trf", tr_solver="exact" if dense else "lsmr",
                        # LSMR's own tolerances at scipy's defaults leave the steps inexact: 200 evaluations did
                        # not reach the minimum that these reach in 25 (the exact solver's)
                        tr_options={} if dense else {"atol": 1e-12, "btol": 1e-12},
                        x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    x = sol.x
    cam = BouguetCamera((x[0], x[1]), (x[2], x[3]), tuple(x[5:10]), float(x[4]), image_size)
    r = _bouguet_residuals(x, P, U, n).reshape(n, -1)
    per_view = np.sqrt(np.mean(r ** 2, axis=1) * 2.0)  # RMS of the corner distances, px
    return cam, per_view, [x[10 + 6 * i:13 + 6 * i] for i in range(n)], [x[13 + 6 * i:16 + 6 * i] for i in range(n)]


def stereo_from_normalised(obj, img_l, img_r, left: BouguetCamera, right: BouguetCamera, image_size):
    """R and T of the pair with both cameras fixed (any model, skew included): OpenCV's stereo calibration on
    the points normalised and undistorted by each camera, with identity intrinsics."""
    nl = [left.normalize(np.asarray(u, float).reshape(-1, 2).T, iterations=50).T.astype(np.float32) for u in img_l]
    nr = [right.normalize(np.asarray(u, float).reshape(-1, 2).T, iterations=50).T.astype(np.float32) for u in img_r]
    eye, zero = np.eye(3), np.zeros(5)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    rms, _, _, _, _, R, T, _, _ = cv2.stereoCalibrate(obj, nl, nr, eye, zero, eye, zero, image_size,
                                                      flags=cv2.CALIB_FIX_INTRINSIC, criteria=crit)
    return R, T


def _warnings(r: CalibrationResult, rvecs, tvecs, centre) -> list[str]:
    """What the views cannot determine (see the module docstring), with the views to add."""
    out = []
    for side in ("left", "right"):
        cam = getattr(r.rig, side)
        share = max(s / f for s, f in zip(r.std[f"fc_{side}"], cam.fc))
        if share > FOCAL_STD_SHARE:
            out.append(f"the {side} focal length is not determined by these views: its standard deviation is "
                       f"{share:.1%} of it; add views with the board tilted 20-45 deg about both axes, near the "
                       "image corners")
        fx, fy = cam.fc
        sx, sy = r.std[f"fc_{side}"]
        if abs(fx - fy) > 3.0 * math.hypot(sx, sy):
            out.append(f"the {side} camera's pixels are not square: fx = {fx:.2f}, fy = {fy:.2f} px "
                       f"(differ by {abs(fx - fy):.2f} px, more than 3 standard deviations of {math.hypot(sx, sy):.2f})")
    tilts = [math.degrees(math.acos(min(1.0, abs(float(cv2.Rodrigues(rv)[0][2, 2]))))) for rv in rvecs]
    if max(tilts) < FRONTO_PARALLEL_DEG:
        out.append(f"all {len(tilts)} boards are nearly fronto-parallel (tilt at most {max(tilts):.1f} deg): the focal "
                   "length and the distance cannot be told apart; add views tilted 20-45 deg")
    dist = np.array([float(np.linalg.norm(cv2.Rodrigues(rv)[0] @ centre + t.ravel())) for rv, t in zip(rvecs, tvecs)])
    if np.ptp(dist) < ONE_DISTANCE_SHARE * np.median(dist):
        out.append(f"all {len(dist)} boards are at one distance ({np.median(dist):.0f} mm, within "
                   f"{np.ptp(dist) / np.median(dist):.1%}): add views nearer and farther")
    return out


def read_pairs(folder: Path | str, strict: bool = False, suffixes=(".png", ".bmp", ".tif", ".tiff", ".jpg", ".jpeg",
                                                                  ".pgm")) -> tuple[list, list, list[dict]]:
    """The pairs of ``folder/left/NAME`` and ``folder/right/NAME`` a user photographed, as grayscale, in name order.

    Returns (names, pairs, skipped): an unmatched name, a file that does not decode as an image (or is empty)
    and a pair whose two images differ in size are skipped, each with one log line naming the file and the
    reason; ``strict`` refuses the folder at the first one instead."""
    folder = Path(folder)
    left_dir, right_dir = folder / "left", folder / "right"
    if not left_dir.is_dir() or not right_dir.is_dir():
        raise CalibrationFailed(f"{folder} must hold the subfolders left/ and right/ with image pairs of the same names")
    listing = {side: {q.name for q in d.iterdir() if q.suffix.lower() in suffixes and not q.name.startswith(".")}
               for side, d in (("left", left_dir), ("right", right_dir))}
    skipped: list[dict] = []

    def skip(name: str, reason: str) -> None:
        if strict:
            raise CalibrationFailed(f"{name}: {reason} (--strict refuses the folder)")
        log.warning("%s skipped: %s", name, reason)
        skipped.append({"name": name, "used": False, "reason": reason})

    for side, other in (("left", "right"), ("right", "left")):
        for name in sorted(listing[side] - listing[other]):
            skip(f"{side}/{name}", f"no {other}/{name} to pair it with")
    names, pairs = [], []
    for name in sorted(listing["left"] & listing["right"]):
        imgs = []
        for side in ("left", "right"):
            path = folder / side / name
            img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() and not path.is_symlink() else None
            if img is None or img.size == 0:
                skip(f"{side}/{name}", "cannot be read as an image (unreadable, empty, a link or not an image)")
                break
            imgs.append(img)
        else:
            if imgs[0].shape != imgs[1].shape:
                skip(name, f"left is {imgs[0].shape[1]}x{imgs[0].shape[0]} px, right {imgs[1].shape[1]}x{imgs[1].shape[0]}")
                continue
            names.append(name)
            pairs.append((imgs[0], imgs[1]))
    return names, pairs, skipped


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
    save_mat(out / "Calib_stereo_Results.mat", result.rig, result.image_size)  # the name the thesis's A.1 loads
    residual_plot(out / "residuals.png", result)
    report = {"views": result.views, "rms_left_px": result.rms_left, "rms_right_px": result.rms_right,
              "rms_stereo_px": result.rms_stereo, "baseline_mm": result.rig.baseline, "std": result.std,
              "warnings": result.warnings, "pairs": result.view_reports}
    if truth is not None:
        report["errors_vs_truth"] = compare(result.rig, truth)
    (out / "report.json").write_text(json.dumps(report, indent=2))
    return report
