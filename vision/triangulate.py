"""Vision room: triangulation of matched image points into the left-camera frame.

Three methods, selectable by name (`triangulate`):

- ``midpoint`` — the thesis's `stereo_triangulation` (Bouguet's, appendix A.6): the midpoint of the
  common perpendicular of the two viewing rays.
- ``dlt`` — linear triangulation of the undistorted points (``cv2.triangulatePoints``).
- ``optimal`` — the matches first corrected to the epipolar constraint (``cv2.correctMatches``,
  Hartley-Sturm), then DLT. Corrections are made in ideal (undistorted) pixel coordinates, where the
  image noise lives.

All return 3xN points in the units of ``T`` (mm for the thesis's calibration).
"""

from __future__ import annotations

import cv2
import numpy as np

from functools import lru_cache

from vision.camera import THESIS_ITERATIONS, BouguetCamera, StereoRig, _as_2xn, _oulu_one, normalize_pixel
from vision.errors import SettingsError

METHODS = ("midpoint", "dlt", "optimal")


def stereo_triangulation(
    xL, xR, om, T, fc_left, cc_left, kc_left, alpha_c_left, fc_right, cc_right, kc_right, alpha_c_right,
    iterations: int = THESIS_ITERATIONS,
):
    """The thesis's midpoint triangulation; returns ``(XL, XR)``, 3xN in the frames of each camera.

    ``om, T``: the motion from the left to the right camera, ``X_R = R(om) X_L + T`` (Bouguet).
    """
    xt = normalize_pixel(xL, fc_left, cc_left, kc_left, alpha_c_left, iterations=iterations)
    xtt = normalize_pixel(xR, fc_right, cc_right, kc_right, alpha_c_right, iterations=iterations)
    if xt.shape != xtt.shape:
        raise SettingsError(f"left and right point sets differ in size: {xt.shape[1]} vs {xtt.shape[1]}")
    xt = np.vstack([xt, np.ones(xt.shape[1])])
    xtt = np.vstack([xtt, np.ones(xtt.shape[1])])
    R = cv2.Rodrigues(np.asarray(om, dtype=float).reshape(3))[0]
    T = np.asarray(T, dtype=float).reshape(3, 1)
    u = R @ xt
    n_xt2 = np.sum(xt * xt, axis=0)
    n_xtt2 = np.sum(xtt * xtt, axis=0)
    dot_uxtt = np.sum(u * xtt, axis=0)
    DD = n_xt2 * n_xtt2 - dot_uxtt**2  # zero only for parallel rays
    dot_uT = np.sum(u * T, axis=0)
    dot_xttT = np.sum(xtt * T, axis=0)
    Zt = (dot_uxtt * dot_xttT - n_xtt2 * dot_uT) / DD
    Ztt = (n_xt2 * dot_xttT - dot_uT * dot_uxtt) / DD
    X1 = xt * Zt
    X2 = R.T @ (xtt * Ztt - T)
    XL = 0.5 * (X1 + X2)
    XR = R @ XL + T
    return XL, XR


@lru_cache(maxsize=64)
def _rotation(om: tuple[float, float, float]) -> np.ndarray:
    """``cv2.Rodrigues`` of a rig's ``om``, as `stereo_triangulation` computes it (read-only, kept per ``om``)."""
    R = cv2.Rodrigues(np.asarray(om, dtype=float).reshape(3))[0]
    R.setflags(write=False)
    return R


@lru_cache(maxsize=64)
def _distorted(kc: tuple[float, ...]) -> bool:
    return bool(np.linalg.norm(kc) != 0)  # normalize_pixel's test, as it makes it


def _normalize_one(cam: BouguetCamera, u: float, v: float, iterations: int) -> tuple[float, float] | None:
    """`normalize_pixel` of one pixel of a camera, on Python floats (each step the same IEEE operation as the array
    form's), or None where the array form is needed (a division by zero in the iteration)."""
    (fx, fy), (cx, cy) = cam.fc, cam.cc
    x0, x1 = (u - cx) / fx, (v - cy) / fy  # fc > 0: the camera checked it
    x0 = x0 - cam.alpha_c * x1
    if not _distorted(cam.kc):
        return x0, x1
    k1, k2, p1, p2, k3 = cam.kc
    got = _oulu_one(x0, x1, k1, k2, p1, p2, k3, iterations, 0.0, numpy_cube=k3 != 0.0)
    return None if got is None else (float(got[0][0, 0]), float(got[0][1, 0]))


def _midpoint_one(rig: StereoRig, xL: np.ndarray, xR: np.ndarray, iterations: int) -> np.ndarray | None:
    """`stereo_triangulation`'s left point (3x1) for one pair of pixels, bit for bit, at a fifth of its small-array
    operations' cost: the elementwise steps on Python floats (IEEE's either way), numpy's sums over the three rows
    written out in its order (left to right), and the two products by R left to numpy (its BLAS may fuse a
    multiply and an add where Python cannot). None where the array form is needed (a zero divisor: numpy's inf or
    NaN; an iteration count the array form refuses). `tests/vision/test_triangulate.py` holds the two forms equal."""
    if iterations.__class__ is not int or iterations < 1:
        return None
    a = _normalize_one(rig.left, float(xL[0, 0]), float(xL[1, 0]), iterations)
    b = _normalize_one(rig.right, float(xR[0, 0]), float(xR[1, 0]), iterations)
    if a is None or b is None:
        return None
    (a0, a1), (b0, b1) = a, b
    T0, T1, T2 = rig.T
    R = _rotation(rig.om)
    u0, u1, u2 = (float(v) for v in (R @ np.array([[a0], [a1], [1.0]]))[:, 0])
    n_xt2 = (a0 * a0 + a1 * a1) + 1.0
    n_xtt2 = (b0 * b0 + b1 * b1) + 1.0
    dot_uxtt = (u0 * b0 + u1 * b1) + u2
    DD = n_xt2 * n_xtt2 - dot_uxtt * dot_uxtt
    dot_uT = (u0 * T0 + u1 * T1) + u2 * T2
    dot_xttT = (b0 * T0 + b1 * T1) + T2
    try:
        Zt = (dot_uxtt * dot_xttT - n_xtt2 * dot_uT) / DD
        Ztt = (n_xt2 * dot_xttT - dot_uT * dot_uxtt) / DD
    except ZeroDivisionError:
        return None
    X2 = R.T @ np.array([[b0 * Ztt - T0], [b1 * Ztt - T1], [Ztt - T2]])
    return 0.5 * (np.array([[a0 * Zt], [a1 * Zt], [Zt]]) + X2)


def _projections(rig: StereoRig, ideal_pixels: bool):
    R, T = rig.R, np.array(rig.T).reshape(3, 1)
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = np.hstack([R, T])
    if ideal_pixels:
        P1 = rig.left.K @ P1
        P2 = rig.right.K @ P2
    return P1, P2


def _dlt(P1, P2, a, b) -> np.ndarray:
    Xh = cv2.triangulatePoints(P1, P2, np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float))
    return Xh[:3] / Xh[3]


def triangulate(rig: StereoRig, xL, xR, method: str = "midpoint", iterations: int = THESIS_ITERATIONS) -> np.ndarray:
    """Pixels 2xN in each image -> 3xN in the left-camera frame, by the named method."""
    if method not in METHODS:
        raise SettingsError(f"unknown triangulation method {method!r}: valid are {', '.join(METHODS)}")
    xL = _as_2xn(xL, "left pixel coordinates")
    xR = _as_2xn(xR, "right pixel coordinates")
    if method == "midpoint":
        if xL.shape == (2, 1) == xR.shape:  # one pair, the pipeline's every frame
            one = _midpoint_one(rig, xL, xR, iterations)
            if one is not None:
                return one
        L, Rc = rig.left, rig.right
        return stereo_triangulation(
            xL, xR, rig.om, rig.T, L.fc, L.cc, L.kc, L.alpha_c, Rc.fc, Rc.cc, Rc.kc, Rc.alpha_c, iterations=iterations
        )[0]
    nL = rig.left.normalize(xL, iterations=iterations)
    nR = rig.right.normalize(xR, iterations=iterations)
    if method == "dlt":
        return _dlt(*_projections(rig, ideal_pixels=False), nL, nR)
    # optimal: ideal pixel coordinates, fundamental matrix of the undistorted rig
    iL = (rig.left.K @ np.vstack([nL, np.ones(nL.shape[1])]))[:2]
    iR = (rig.right.K @ np.vstack([nR, np.ones(nR.shape[1])]))[:2]
    R, T = rig.R, np.array(rig.T)
    Tx = np.array([[0, -T[2], T[1]], [T[2], 0, -T[0]], [-T[1], T[0], 0]])
    F = np.linalg.inv(rig.right.K).T @ (Tx @ R) @ np.linalg.inv(rig.left.K)
    cL, cR = cv2.correctMatches(F, iL.T.reshape(1, -1, 2), iR.T.reshape(1, -1, 2))
    return _dlt(*_projections(rig, ideal_pixels=True), cL.reshape(-1, 2).T, cR.reshape(-1, 2).T)
