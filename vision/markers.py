"""Vision room: the pose target — a square fiducial marker (AprilTag 36h11 by default, or an ArUco dictionary)
detected with OpenCV's `cv2.aruco.ArucoDetector`, its pose per camera by IPPE (`cv2.solvePnPGeneric` with
`SOLVEPNP_IPPE_SQUARE`: both solutions of a planar square and their reprojection errors), and the stereo pair's
choice between them: the combination of one solution per camera that agrees once the right camera's is taken
into the left camera's frame (`vision.camera.StereoRig`: ``X_R = R X_L + T``), refined jointly on both images.
When the two solutions cannot be told apart (the plate face-on, or far) the previous pose breaks the tie, and
without one the result says so (`Pose.state`).

Facts used (`../shared/reference/pose-markers.md`): OpenCV 5 has `ArucoDetector` only (the free
``detectMarkers``/``estimatePoseSingleMarkers`` are gone) and an empty detection is an empty array; IPPE_SQUARE
wants the corners in the marker's own order, ``(-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2)`` in its
plane; AprilTag-style corner refinement removes ArUco's sub-pixel depth bias at a cost in time.

No MuJoCo here: the marker is found in any image (rendered, recorded or a webcam's).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from vision.camera import BouguetCamera, StereoRig

FAMILIES = {
    "apriltag_36h11": cv2.aruco.DICT_APRILTAG_36h11,
    "apriltag_25h9": cv2.aruco.DICT_APRILTAG_25h9,
    "aruco_4x4_50": cv2.aruco.DICT_4X4_50,
    "aruco_5x5_100": cv2.aruco.DICT_5X5_100,
    "aruco_6x6_250": cv2.aruco.DICT_6X6_250,
}
#: ChArUco boards (a chessboard whose white squares hold ArUco markers): the pose from every chessboard corner the
#: detector interpolates, not from one square's four. The board is ``board_squares`` a side, ``size_mm`` across; its
#: markers fill (m + 2) / (m + 4) of a square (m: the dictionary's bits a side), so that every module is a whole
#: number of the board's pixels when it is printed or built.
BOARDS = {"charuco_4x4_50": cv2.aruco.DICT_4X4_50, "charuco_5x5_100": cv2.aruco.DICT_5X5_100,
          "charuco_6x6_250": cv2.aruco.DICT_6X6_250}
REFINEMENTS = {"none": cv2.aruco.CORNER_REFINE_NONE, "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
               "contour": cv2.aruco.CORNER_REFINE_CONTOUR, "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG}
#: two IPPE solutions whose reprojection errors are within this ratio are not told apart by one camera
AMBIGUOUS_RATIO = 0.8
#: the window a tag is looked for in first: its last box grown by this share of its side on each side, at least
#: ROI_MIN_PX (a hand moves the tag a few of its sides a second; a pair is 0.2 s)
ROI_GROW, ROI_MIN_PX = 0.6, 48
#: a ChArUco board gives a pose from this many of its corners at least (the planar IPPE needs four; six keep a
#: board seen by one row apart)
MIN_BOARD_CORNERS = 6
#: a stereo combination is consistent when its two rotations agree within this (deg)
CONSISTENT_DEG = 5.0


class MarkerError(ValueError):
    """A marker specification that cannot be used (one line: what is wrong and what is accepted)."""


class Observed(np.ndarray):
    """A detection's image points (N x 2, px) that carry their points on the target (``object_points``, N x 3, mm):
    a ChArUco board's corners are the ones the detector found, not a fixed four."""

    def __new__(cls, image_points, object_points):
        out = np.asarray(image_points, dtype=float).reshape(-1, 2).view(cls)
        out.object_points = np.asarray(object_points, dtype=float).reshape(-1, 3)
        return out

    def __array_finalize__(self, obj):
        self.object_points = getattr(obj, "object_points", None)


@dataclass(frozen=True)
class MarkerSpec:
    family: str = "apriltag_36h11"
    tag_id: int = 0
    size_mm: float = 150.0  # the black square's side (a ChArUco board: the board's side)
    refine: str = "subpix"
    board_squares: int = 5  # a ChArUco board's squares a side (a single tag: not used)

    def __post_init__(self):
        if self.family not in FAMILIES and self.family not in BOARDS:
            raise MarkerError(f"marker family {self.family!r}: one of {', '.join([*FAMILIES, *BOARDS])}")
        if not isinstance(self.board_squares, int) or not 3 <= self.board_squares <= 12:
            raise MarkerError(f"board_squares {self.board_squares!r}: a whole number from 3 to 12")
        if self.refine not in REFINEMENTS:
            raise MarkerError(f"corner refinement {self.refine!r}: one of {', '.join(REFINEMENTS)}")
        if not (np.isfinite(self.size_mm) and 1.0 <= self.size_mm <= 2000.0):
            raise MarkerError(f"marker size {self.size_mm!r} mm: 1 to 2000")
        if not 0 <= int(self.tag_id) < self.dictionary().bytesList.shape[0]:
            raise MarkerError(f"tag id {self.tag_id} is not in {self.family} "
                              f"(0..{self.dictionary().bytesList.shape[0] - 1})")

    @property
    def is_board(self) -> bool:
        return self.family in BOARDS

    def dictionary(self):
        return cv2.aruco.getPredefinedDictionary({**FAMILIES, **BOARDS}[self.family])

    def modules(self) -> int:
        """The target's modules a side: a tag's bits and border; a board's squares of (m + 4) modules."""
        m = self.dictionary().markerSize
        return self.board_squares * (m + 4) if self.is_board else m + 2

    def board(self):
        """The ChArUco board (mm), for a board family."""
        n, m = self.board_squares, self.dictionary().markerSize
        square = self.size_mm / n
        return cv2.aruco.CharucoBoard((n, n), square, square * (m + 2) / (m + 4), self.dictionary())

    def image(self, side_px: int, border_px: int | None = None) -> np.ndarray:
        """The target as a grey image with a white quiet zone of ``border_px`` (a module's width by default)."""
        if self.is_board:
            art = self.board().generateImage((int(side_px), int(side_px)), marginSize=0, borderBits=1)
        else:
            art = cv2.aruco.generateImageMarker(self.dictionary(), int(self.tag_id), int(side_px), borderBits=1)
        b = side_px // self.modules() if border_px is None else border_px
        return cv2.copyMakeBorder(art, b, b, b, b, cv2.BORDER_CONSTANT, value=255)

    def object_points(self) -> np.ndarray:
        """The corners in the target's frame (mm; x right and y up in the printed image, z out of its face): a tag's
        four in IPPE_SQUARE's (and cv2.aruco's) order; a board's chessboard corners in its ids' order."""
        h = self.size_mm / 2.0
        if self.is_board:
            return self.to_target(self.board().getChessboardCorners())
        return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])

    def to_target(self, board_points) -> np.ndarray:
        """A ChArUco board's points (OpenCV's board frame: from the top-left corner, y down) in the target's frame."""
        p = np.asarray(board_points, dtype=float).reshape(-1, 3)
        h = self.size_mm / 2.0
        return np.column_stack([p[:, 0] - h, h - p[:, 1], np.zeros(len(p))])


@dataclass
class Candidate:
    R: np.ndarray  # marker -> camera
    t: np.ndarray  # mm, the marker's centre in the camera
    error_px: float  # RMS reprojection error


@dataclass
class Pose:
    """The marker's pose in the left camera's frame, or why there is none."""

    state: str  # "ok", "ambiguous" (two solutions fit; the previous pose chose, or none could), "lost"
    R: np.ndarray | None = None
    t: np.ndarray | None = None
    error_px: float = float("nan")
    cameras: int = 0  # cameras that saw the marker
    alternatives: list = field(default_factory=list)  # the other solutions, for a caller that wants them


class MarkerDetector:
    """One detector per marker specification (the ArucoDetector is built once)."""

    def __init__(self, spec: MarkerSpec):
        self.spec = spec
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = REFINEMENTS[spec.refine]
        if spec.is_board:
            self._board = spec.board()
            self._det = cv2.aruco.CharucoDetector(self._board, cv2.aruco.CharucoParameters(), params)
        else:
            self._det = cv2.aruco.ArucoDetector(spec.dictionary(), params)

    def corners(self, gray: np.ndarray, near: np.ndarray | None = None) -> np.ndarray | None:
        """The 4 x 2 corners (px) of the specified tag in the image, or None. ``near``: the tag's corners in the
        previous image: the tag is looked for in a window around them first (`ROI_GROW` times their box, at least
        `ROI_MIN_PX` more on each side), then, if it is not there, in the whole image."""
        if gray.ndim == 3:
            gray = cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)
        if near is not None:
            lo, hi = np.min(near, axis=0), np.max(near, axis=0)
            pad = max(ROI_MIN_PX, ROI_GROW * float(np.max(hi - lo)))
            x0, y0 = (int(max(0, np.floor(v - pad))) for v in lo)
            x1, y1 = int(min(gray.shape[1], np.ceil(hi[0] + pad))), int(min(gray.shape[0], np.ceil(hi[1] + pad)))
            if x1 - x0 >= 16 and y1 - y0 >= 16:
                found = self._find(gray[y0:y1, x0:x1])
                if found is not None:
                    return found + np.array([x0, y0], dtype=float)
        return self._find(gray)

    def _find(self, gray: np.ndarray) -> np.ndarray | None:
        if self.spec.is_board:
            cc, ci, _, _ = self._det.detectBoard(gray)
            if ci is None or len(ci) < MIN_BOARD_CORNERS:
                return None
            obj, img = self._board.matchImagePoints(cc, ci)
            return Observed(img.reshape(-1, 2), self.spec.to_target(obj))
        corners, ids, _ = self._det.detectMarkers(gray)
        if ids is None or len(ids) == 0:
            return None
        for c, i in zip(corners, np.asarray(ids).reshape(-1)):
            if int(i) == int(self.spec.tag_id):
                return np.asarray(c, dtype=float).reshape(4, 2)
        return None


def candidates(corners: np.ndarray, cam: BouguetCamera, spec: MarkerSpec) -> list[Candidate]:
    """Both IPPE solutions of one camera's corners, the better first (a board's by the general planar IPPE)."""
    obj = object_points_of(corners, spec)
    flags = cv2.SOLVEPNP_IPPE if spec.is_board else cv2.SOLVEPNP_IPPE_SQUARE
    n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, np.asarray(corners, float).reshape(-1, 1, 2),
                                                cam.K, cam.dist, flags=flags)
    out = [Candidate(cv2.Rodrigues(r)[0], np.asarray(t, float).reshape(3), float(np.asarray(e).reshape(-1)[0]))
           for r, t, e in zip(rvecs, tvecs, np.asarray(errs).reshape(-1, 1))]
    return sorted(out, key=lambda c: c.error_px)


def object_points_of(corners, spec: MarkerSpec) -> np.ndarray:
    """The target's points a detection saw (a board's: those it carries), in the target's frame (mm)."""
    obj = getattr(corners, "object_points", None)
    return spec.object_points() if obj is None else obj


def geodesic_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The angle of the rotation between two rotations (deg)."""
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def refine_stereo(R, t, corners_l, corners_r, rig: StereoRig, spec: MarkerSpec, iterations: int = 10):
    """The pose (left frame) that fits both images' corners: Gauss-Newton on the 16 reprojection residuals,
    with the Jacobians of `cv2.projectPoints`; returns ``(R, t, rms_px)``."""
    Rr, Tr = rig.R, np.array(rig.T)
    rvec = cv2.Rodrigues(R)[0].reshape(3)
    tvec = np.asarray(t, float).reshape(3)

    def residuals(rv, tv):
        res, jac = [], []
        for cam, corners, to_right in ((rig.left, corners_l, False), (rig.right, corners_r, True)):
            if corners is None:
                continue
            obj = object_points_of(corners, spec)
            npts = len(obj)
            Rl = cv2.Rodrigues(rv)[0]
            if to_right:  # the marker in the right camera: R_r R_l, R_r t + T
                Rc, tc = Rr @ Rl, Rr @ tv + Tr
            else:
                Rc, tc = Rl, tv
            x, J = cv2.projectPoints(obj, cv2.Rodrigues(Rc)[0], tc.reshape(3, 1), cam.K, cam.dist)
            res.append((x.reshape(-1, 2) - np.asarray(corners).reshape(-1, 2)).reshape(-1))
            Jr, Jt = J[:, 0:3], J[:, 3:6]  # d x / d rvec_c, d x / d t_c
            if to_right:  # chain: rvec_c(rv) numerically, t_c = R_r t + T
                Jrv = np.zeros((2 * npts, 3))
                for k in range(3):
                    d = np.zeros(3)
                    d[k] = 1e-7
                    Rc2 = Rr @ cv2.Rodrigues(rv + d)[0]
                    Jrv[:, k] = ((cv2.projectPoints(obj, cv2.Rodrigues(Rc2)[0], tc.reshape(3, 1), cam.K, cam.dist)[0]
                                  .reshape(-1) - x.reshape(-1)) / 1e-7)
                jac.append(np.hstack([Jrv, Jt @ Rr]))
            else:
                jac.append(np.hstack([Jr, Jt]))
        return np.concatenate(res), np.vstack(jac)

    for _ in range(iterations):
        r, J = residuals(rvec, tvec)
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        rvec, tvec = rvec + step[:3], tvec + step[3:]
        if np.linalg.norm(step) < 1e-9:
            break
    r, _ = residuals(rvec, tvec)
    return cv2.Rodrigues(rvec)[0], tvec, float(np.sqrt(np.mean(r ** 2)))


def stereo_pose(corners_l, corners_r, rig: StereoRig, spec: MarkerSpec, previous: Pose | None = None) -> Pose:
    """The marker's pose in the left camera from the corners of each camera (either may be None)."""
    seen = [c for c in (corners_l, corners_r) if c is not None]
    if not seen:
        return Pose("lost")
    cl = candidates(corners_l, rig.left, spec) if corners_l is not None else []
    cr = candidates(corners_r, rig.right, spec) if corners_r is not None else []
    Rr, Tr = rig.R, np.array(rig.T)
    # every solution in the left frame: the right camera's taken back through the rig
    options = [(c.R, c.t, "left") for c in cl]
    options += [(Rr.T @ c.R, Rr.T @ (c.t - Tr), "right") for c in cr]
    scored = []
    for R, t, _ in options:
        Rf, tf, rms = refine_stereo(R, t, corners_l, corners_r, rig, spec)
        scored.append((rms, Rf, tf))
    scored.sort(key=lambda x: x[0])
    best = scored[0]
    # the distinct solutions (those that converged to another rotation)
    distinct = [best] + [s for s in scored[1:] if geodesic_deg(s[1], best[1]) > CONSISTENT_DEG]
    state = "ok"
    if len(distinct) > 1 and distinct[0][0] > AMBIGUOUS_RATIO * distinct[1][0]:
        state = "ambiguous"  # both fit the images about as well
        if previous is not None and previous.R is not None:
            best = min(distinct[:2], key=lambda s: geodesic_deg(s[1], previous.R))
    others = [(s[1], s[2], s[0]) for s in distinct if s is not best]
    return Pose(state, best[1], best[2], best[0], len(seen), others)
