"""Synthetic grayscale images for the vision tests: discs with soft edges on a dark noisy background."""

from __future__ import annotations

import numpy as np


def disc_image(shape, discs, rng=None, noise=3.0, fg=235.0, bg=45.0) -> np.ndarray:
    """uint8 image with discs ``(cx, cy, radius)`` (0-based pixel centres), edge coverage approximated linearly."""
    H, W = shape
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    img = np.full(shape, bg)
    for cx, cy, r in discs:
        cover = np.clip(r - np.hypot(xx - cx, yy - cy) + 0.5, 0.0, 1.0)
        img = np.maximum(img, bg + (fg - bg) * cover)
    if rng is not None and noise > 0:
        img = img + rng.normal(0.0, noise, shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def radius_for_area(area_px: float) -> float:
    return float(np.sqrt(area_px / np.pi))


def board_image(K, rvec, tvec, squares=(7, 6), square_mm=30.0, size=(640, 480), ss=4) -> np.ndarray:
    """A chessboard of ``squares`` (cols, rows) seen by a pinhole camera, drawn with OpenCV (supersampled
    ``ss`` times); the board's inner corners are ``(cols - 1) x (rows - 1)``; its outer corner is at the origin."""
    import cv2

    W, H = size
    Kss = np.array(K, float).copy()
    Kss[:2] *= ss
    Kss[0, 2], Kss[1, 2] = (K[0][2] + 0.5) * ss - 0.5, (K[1][2] + 0.5) * ss - 0.5
    img = np.full((H * ss, W * ss), 40, np.uint8)
    cols, rows = squares
    m = 1.0  # a white margin of one square around the board
    quad = np.array([[-m, -m, 0], [cols + m, -m, 0], [cols + m, rows + m, 0], [-m, rows + m, 0]])
    pts = cv2.projectPoints(quad * square_mm, rvec, tvec, Kss, None)[0].reshape(-1, 2)
    cv2.fillConvexPoly(img, np.round(pts * 16).astype(np.int32), 230, cv2.LINE_AA, 4)
    for j in range(rows):
        for i in range(cols):
            if (i + j) % 2:
                continue
            sq = np.array([[i, j, 0], [i + 1, j, 0], [i + 1, j + 1, 0], [i, j + 1, 0]], float) * square_mm
            p = cv2.projectPoints(sq, rvec, tvec, Kss, None)[0].reshape(-1, 2)
            cv2.fillConvexPoly(img, np.round(p * 16).astype(np.int32), 20, cv2.LINE_AA, 4)
    return cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)


def write_board_pairs(folder, views: int = 8, baseline_mm: float = 70.0, seed: int = 0, tilt_deg: float = 30.0,
                      depth_mm: tuple[float, float] = (450.0, 650.0)):
    """``folder/left/NN.png`` and ``folder/right/NN.png``: a 7 x 6-square board (6 x 5 inner corners, 30 mm)
    in seeded poses tilted up to ``tilt_deg`` about x and y, at depths in ``depth_mm``, seen by two 640 x 480
    pinholes (f = 800 px, principal point at the centre, no distortion) ``baseline_mm`` apart along x."""
    import cv2
    from pathlib import Path

    rng = np.random.default_rng(seed)
    K = np.array([[800.0, 0, 319.5], [0, 800.0, 239.5], [0, 0, 1]])
    folder = Path(folder)
    (folder / "left").mkdir(parents=True, exist_ok=True)
    (folder / "right").mkdir(parents=True, exist_ok=True)
    for k in range(views):
        ang = np.radians(rng.uniform(-tilt_deg, tilt_deg, 3) * np.array([1, 1, 0.3]))
        R = cv2.Rodrigues(ang)[0]
        centre = np.array([3.5, 3.0, 0.0]) * 30.0
        t = np.array([rng.uniform(-40, 40), rng.uniform(-30, 30), rng.uniform(*depth_mm)]) - R @ centre
        rv = cv2.Rodrigues(R)[0]
        cv2.imwrite(str(folder / "left" / f"{k:02d}.png"), board_image(K, rv, t))
        cv2.imwrite(str(folder / "right" / f"{k:02d}.png"), board_image(K, rv, t - np.array([baseline_mm, 0, 0])))
