"""Vision room: Bouguet's camera model (as the thesis's calibration toolbox writes it) and OpenCV's twin.

Bouguet's parameters: focal lengths ``fc = [fx, fy]`` (px), principal point ``cc = [cx, cy]`` (px),
skew ``alpha_c`` (so that ``u = fx (xd + alpha_c yd) + cx``), distortion ``kc = [k1, k2, p1, p2, k3]``
(radial and tangential, the "Oulu" model). OpenCV's ``K = [[fx, alpha_c fx, cx], [0, fy, cy], [0, 0, 1]]``
with ``dist = [k1, k2, p1, p2, k3]`` is the same model exactly, so the conversion is a rearrangement.

Pixel convention: the centre of the top-left pixel is (0, 0), as in OpenCV and Bouguet's toolbox. The
thesis's MATLAB centroid (`CofG`) counts rows and columns from 1 and feeds that to the 0-based model: the
`thesis` detection preset keeps that (``pixel_origin=1``) and says so; the others use 0.

The thesis's helpers keep their names and their 2xN array shapes: `normalize_pixel` and
`comp_distortion_oulu`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from vision.errors import CalibrationError

log = logging.getLogger(__name__)

#: comp_distortion_oulu's iteration count in the thesis (appendix A.8).
THESIS_ITERATIONS = 20
#: Without a tolerance, a last step at or below this (normalised units, ~1e-9 px) counts as converged.
CONVERGED_STEP = 1e-12


def _finite_vector(value, n: int, name: str) -> tuple[float, ...]:
    if value.__class__ is tuple and len(value) == n and all(v.__class__ is float and math.isfinite(v) for v in value):
        return value  # a camera's own values (its fields are tuples of floats): the check without numpy
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{name} must be {n} numbers, got {value!r}") from exc
    if arr.size != n:
        raise CalibrationError(f"{name} must have {n} values, got {arr.size}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class BouguetCamera:
    """Intrinsics of one camera in Bouguet's form. Image size is optional (needed only for bounds)."""

    fc: tuple[float, float]
    cc: tuple[float, float]
    kc: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    alpha_c: float = 0.0
    image_size: tuple[int, int] | None = None  # (width, height) px

    def __post_init__(self):
        object.__setattr__(self, "fc", _finite_vector(self.fc, 2, "fc"))
        object.__setattr__(self, "cc", _finite_vector(self.cc, 2, "cc"))
        kc = np.asarray(self.kc, dtype=float).reshape(-1) if self.kc is not None else np.zeros(0)
        if kc.size in (1, 2, 4):  # Bouguet writes shorter kc for reduced models: pad with zeros
            kc = np.concatenate([kc, np.zeros(5 - kc.size)])
        object.__setattr__(self, "kc", _finite_vector(kc, 5, "kc [k1, k2, p1, p2, k3]"))
        object.__setattr__(self, "alpha_c", _finite_vector([self.alpha_c], 1, "alpha_c")[0])
        if min(self.fc) <= 0:
            raise CalibrationError(f"fc must be positive focal lengths in pixels, got {list(self.fc)}")
        if self.image_size is not None:
            w, h = (int(v) for v in self.image_size)
            if w <= 0 or h <= 0:
                raise CalibrationError(f"image_size must be (width, height) > 0, got {self.image_size!r}")
            object.__setattr__(self, "image_size", (w, h))

    # ------------------------------------------------------------------ OpenCV form
    @property
    def K(self) -> np.ndarray:
        fx, fy = self.fc
        return np.array([[fx, self.alpha_c * fx, self.cc[0]], [0.0, fy, self.cc[1]], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        """OpenCV's distortion vector ``[k1, k2, p1, p2, k3]``."""
        return np.array(self.kc)

    @classmethod
    def from_opencv(cls, K, dist, image_size=None) -> "BouguetCamera":
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise CalibrationError(f"K must be a finite 3x3 matrix, got shape {K.shape}")
        if abs(K[1, 0]) > 0 or abs(K[2, 0]) > 0 or abs(K[2, 1]) > 0 or K[2, 2] != 1.0:
            raise CalibrationError(f"K must be upper triangular with K[2,2] = 1, got {K.tolist()}")
        d = np.asarray(dist, dtype=float).reshape(-1)
        if d.size > 5 and np.any(d[5:] != 0):
            raise CalibrationError(
                f"only the 5-coefficient model [k1, k2, p1, p2, k3] maps to Bouguet's kc; got {d.size} coefficients"
            )
        d = np.concatenate([d[:5], np.zeros(max(0, 5 - d.size))])
        return cls((K[0, 0], K[1, 1]), (K[0, 2], K[1, 2]), tuple(d), K[0, 1] / K[0, 0], image_size)

    # ------------------------------------------------------------------ model
    def distort(self, xn: np.ndarray) -> np.ndarray:
        """Normalised undistorted 2xN -> normalised distorted 2xN (the Oulu model)."""
        xn = _as_2xn(xn, "normalised points")
        k1, k2, p1, p2, k3 = self.kc
        x, y = xn
        r2 = x * x + y * y
        radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.vstack([x * radial + dx, y * radial + dy])

    def to_pixels(self, xd: np.ndarray) -> np.ndarray:
        """Normalised distorted 2xN -> pixels 2xN (focal lengths, skew, principal point)."""
        xd = _as_2xn(xd, "normalised points")
        fx, fy = self.fc
        return np.vstack([fx * (xd[0] + self.alpha_c * xd[1]) + self.cc[0], fy * xd[1] + self.cc[1]])

    def project(self, X: np.ndarray) -> np.ndarray:
        """Points 3xN in the camera frame -> pixels 2xN, with distortion."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[0] != 3:
            raise CalibrationError(f"points must be a 3xN array, got shape {X.shape}")
        if np.any(X[2] <= 0):
            raise CalibrationError("points must lie in front of the camera (z > 0)")
        return self.to_pixels(self.distort(X[:2] / X[2]))

    def normalize(self, x_px: np.ndarray, iterations: int = THESIS_ITERATIONS) -> np.ndarray:
        """Pixels 2xN -> normalised undistorted 2xN (`normalize_pixel` with this camera's parameters)."""
        return normalize_pixel(x_px, self.fc, self.cc, self.kc, self.alpha_c, iterations=iterations)


@dataclass(frozen=True)
class StereoRig:
    """Two cameras and the rigid motion between them, Bouguet's ``om, T``: ``X_R = R(om) X_L + T``.

    ``T`` is in the units of the calibration (mm in the thesis's .mat file).
    """

    left: BouguetCamera
    right: BouguetCamera
    om: tuple[float, float, float]
    T: tuple[float, float, float]

    def __post_init__(self):
        object.__setattr__(self, "om", _finite_vector(self.om, 3, "om"))
        object.__setattr__(self, "T", _finite_vector(self.T, 3, "T"))
        if not isinstance(self.left, BouguetCamera) or not isinstance(self.right, BouguetCamera):
            raise CalibrationError("left and right must be BouguetCamera values")
        if np.linalg.norm(self.T) == 0:
            raise CalibrationError("T is zero: the two cameras are at the same place, no triangulation possible")

    @property
    def R(self) -> np.ndarray:
        return cv2.Rodrigues(np.array(self.om))[0]

    @property
    def baseline(self) -> float:
        return float(np.linalg.norm(self.T))

    def to_right(self, X_left: np.ndarray) -> np.ndarray:
        """Points of the left camera's frame, (3,) or 3 x N, in the right one's: ``R X + T`` (T's units)."""
        X = np.asarray(X_left, dtype=float)
        T = np.array(self.T)
        return self.R @ X + (T if X.ndim == 1 else T.reshape(3, 1))


def _as_2xn(x, what: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 1 and x.size == 2:
        x = x.reshape(2, 1)
    if x.ndim != 2 or x.shape[0] != 2:
        raise CalibrationError(f"{what} must be a 2xN array, got shape {x.shape}")
    return x


@dataclass(frozen=True)
class ConvergenceReport:
    """How `comp_distortion_oulu` ended: iterations run and the last step (max over points, normalised)."""

    iterations: int
    last_step: float
    converged: bool


def comp_distortion_oulu(xd, k, iterations: int = THESIS_ITERATIONS, tol: float = 0.0, report: bool = False):
    """Undo the Oulu distortion by fixed-point iteration, as Bouguet's toolbox and the thesis do.

    ``xd``: 2xN distorted normalised points; ``k``: ``[k1, k2, p1, p2, k3]`` (a single ``k1`` is also
    accepted). The initial guess is ``xd`` itself; each iteration computes
    ``x = (xd - delta_tangential(x)) / radial(x)``. ``iterations`` defaults to the thesis's 20; ``tol``
    > 0 stops early once the step is below it. With ``report=True`` returns ``(x, ConvergenceReport)``.
    """
    xd = _as_2xn(xd, "distorted points")
    k = np.asarray(k, dtype=float).reshape(-1)
    if k.size == 1:
        k = np.array([k[0], 0.0, 0.0, 0.0, 0.0])
    if k.size != 5 or not np.all(np.isfinite(k)):
        raise CalibrationError(f"k must be 5 finite coefficients [k1, k2, p1, p2, k3], got {k.tolist()}")
    if not isinstance(iterations, int) or iterations < 1:
        raise CalibrationError(f"iterations must be a whole number >= 1, got {iterations!r}")
    k1, k2, p1, p2, k3 = k
    few = _oulu_few(xd, float(k1), float(k2), float(p1), float(p2), float(k3), iterations, tol) \
        if xd.shape[1] <= FEW_POINTS else None
    if few is not None:
        x, n, step = few
        if report:
            return x, ConvergenceReport(n, step, bool(step <= (tol if tol > 0 else CONVERGED_STEP)))
        return x
    x, n, step = _oulu_arrays(xd, float(k1), float(k2), float(p1), float(p2), float(k3), iterations, tol)
    if report:
        return x, ConvergenceReport(n, step, bool(step <= (tol if tol > 0 else CONVERGED_STEP)))
    return x


def _oulu_arrays(xd: np.ndarray, k1: float, k2: float, p1: float, p2: float, k3: float, iterations: int, tol: float):
    """`comp_distortion_oulu`'s iteration on arrays, each step written into buffers kept across the iterations (a
    1280 x 960 map's 2.5 million values a step were new arrays, a third of the time). The operations are the
    thesis's, in its order, each numpy's same ufunc::

        r2 = x0 ** 2 + x1 ** 2                       (a ** 2 is a * a)
        radial = 1 + k1 r2 + k2 r2 ** 2 + k3 r2 ** 3   (the cube by numpy's power)
        dx = 2 p1 x0 x1 + p2 (r2 + 2 x0 ** 2);  dy = p1 (r2 + 2 x1 ** 2) + 2 p2 x0 x1
        x = ((xd0 - dx) / radial, (xd1 - dy) / radial);  step = max |x - x_before|

    Returns (x, iterations run, last step); `tests/vision/test_camera.py` holds it to that literal form."""
    n_pts = xd.shape[1]
    x, new = xd.copy(), np.empty_like(xd)
    r2, t, radial, dx, dy = (np.empty(n_pts) for _ in range(5))
    a, b = 2.0 * p1, 2.0 * p2  # Python's left-to-right: (2 p1) x0 x1
    step, n = math.inf, 0
    for n in range(1, iterations + 1):
        x0, x1 = x[0], x[1]
        np.multiply(x0, x0, out=r2)
        np.multiply(x1, x1, out=t)
        np.add(r2, t, out=r2)
        np.multiply(k1, r2, out=radial)
        np.add(1.0, radial, out=radial)
        np.multiply(r2, r2, out=t)
        np.multiply(k2, t, out=t)
        np.add(radial, t, out=radial)
        np.power(r2, 3, out=t)
        np.multiply(k3, t, out=t)
        np.add(radial, t, out=radial)
        _cross(a, x0, x1, dx)  # dx = (2 p1) x0 x1 + p2 (r2 + 2 x0 ** 2)
        np.add(dx, _tangential(p2, r2, x0, t), out=dx)
        _tangential(p1, r2, x1, dy)  # dy = p1 (r2 + 2 x1 ** 2) + (2 p2) x0 x1
        np.add(dy, _cross(b, x0, x1, t), out=dy)
        np.subtract(xd[0], dx, out=new[0])
        np.divide(new[0], radial, out=new[0])
        np.subtract(xd[1], dy, out=new[1])
        np.divide(new[1], radial, out=new[1])
        np.subtract(new, x, out=x)  # the old x is not needed past its step
        np.abs(x, out=x)
        step = float(np.max(x)) if x.size else 0.0
        x, new = new, x
        if tol > 0 and step < tol:
            break
    return x, n, step


def _cross(c: float, x0: np.ndarray, x1: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``c * x0 * x1`` into ``out`` (Python's order: ``(c * x0) * x1``)."""
    np.multiply(c, x0, out=out)
    return np.multiply(out, x1, out=out)


def _tangential(c: float, r2: np.ndarray, xi: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``c * (r2 + 2.0 * xi ** 2)`` into ``out`` (``xi ** 2`` is ``xi * xi``)."""
    np.multiply(xi, xi, out=out)
    np.multiply(2.0, out, out=out)
    np.add(r2, out, out=out)
    return np.multiply(c, out, out=out)


#: Up to this many points, `comp_distortion_oulu` iterates on Python floats (a pair's two centroids cost 20 x
#: 30 array operations otherwise, 0.6 ms each call on this 2-core machine).
FEW_POINTS = 4


def _oulu_few(xd: np.ndarray, k1: float, k2: float, p1: float, p2: float, k3: float, iterations: int, tol: float):
    """`comp_distortion_oulu`'s iteration on a few points, operation for operation the array form's (same
    order, same roundings: ``a ** 2`` of an array is ``a * a``; the cube goes through numpy's power, whose
    vectorised form may differ from libm's ``pow`` in the last bit). Returns (x, iterations, last step), or
    None when a division by zero needs the array form's inf and nan."""
    cube = (lambda r2: float(np.power(np.array([r2]), 3)[0])) if k3 != 0.0 else (lambda r2: r2 * r2 * r2)  # noqa: E731
    pts = [(float(a), float(b)) for a, b in zip(xd[0], xd[1])]
    if len(pts) == 1:  # one point (a centroid): the same loop, unrolled
        return _oulu_one(pts[0][0], pts[0][1], k1, k2, p1, p2, k3, iterations, tol, numpy_cube=k3 != 0.0)
    cur = list(pts)
    step, n = math.inf, 0
    try:
        for n in range(1, iterations + 1):
            new, step = [], 0.0
            for (xd0, xd1), (x0, x1) in zip(pts, cur):
                r2 = x0 * x0 + x1 * x1
                radial = 1.0 + k1 * r2 + k2 * (r2 * r2) + k3 * cube(r2)
                dx = 2.0 * p1 * x0 * x1 + p2 * (r2 + 2.0 * (x0 * x0))
                dy = p1 * (r2 + 2.0 * (x1 * x1)) + 2.0 * p2 * x0 * x1
                q = ((xd0 - dx) / radial, (xd1 - dy) / radial)
                for d in (abs(q[0] - x0), abs(q[1] - x1)):
                    if d != d or step != step:
                        step = math.nan  # np.max propagates a NaN
                    elif d > step:
                        step = d
                new.append(q)
            cur = new
            if tol > 0 and step < tol:
                break
    except ZeroDivisionError:
        return None
    return np.array(cur, dtype=float).T.reshape(2, len(pts)), n, step if pts else 0.0


def _oulu_one(xd0: float, xd1: float, k1: float, k2: float, p1: float, p2: float, k3: float, iterations: int,
              tol: float, numpy_cube: bool = False):
    """`_oulu_few` for one point, operation for operation (``numpy_cube``: the cube by numpy's power on an array, as
    there where k3 is not 0; else ``r2 * r2 * r2``); a third to two thirds of its time."""
    x0, x1 = xd0, xd1
    step, n = math.inf, 0
    r2a, c3a = (np.empty(1), np.empty(1)) if numpy_cube else (None, None)  # numpy's power on an array (its
    # vectorised pow, not libm's), as `_oulu_few`'s cube
    try:
        for n in range(1, iterations + 1):
            r2 = x0 * x0 + x1 * x1
            if not numpy_cube:
                c3 = r2 * r2 * r2
            else:
                r2a[0] = r2
                c3 = float(np.power(r2a, 3, out=c3a)[0])
            radial = 1.0 + k1 * r2 + k2 * (r2 * r2) + k3 * c3
            dx = 2.0 * p1 * x0 * x1 + p2 * (r2 + 2.0 * (x0 * x0))
            dy = p1 * (r2 + 2.0 * (x1 * x1)) + 2.0 * p2 * x0 * x1
            q0, q1 = (xd0 - dx) / radial, (xd1 - dy) / radial
            a, b = abs(q0 - x0), abs(q1 - x1)
            step = math.nan if (a != a or b != b) else (b if b > a else a)  # np.max's, NaN first
            x0, x1 = q0, q1
            if tol > 0 and step < tol:
                break
    except ZeroDivisionError:
        return None
    return np.array([[x0], [x1]]), n, step


def normalize_pixel(x_kk, fc, cc, kc=None, alpha_c: float = 0.0, iterations: int = THESIS_ITERATIONS):
    """Pixels 2xN -> normalised undistorted 2xN, as the thesis's ``normalize_pixel.m`` (appendix A.7).

    Subtract the principal point, divide by the focal lengths, undo the skew, then undo the distortion
    with `comp_distortion_oulu` when any coefficient is non-zero.
    """
    x_kk = _as_2xn(x_kk, "pixel coordinates")
    fc = _finite_vector(fc, 2, "fc")
    cc = _finite_vector(cc, 2, "cc")
    kc = np.zeros(5) if kc is None else np.asarray(kc, dtype=float).reshape(-1)
    x_distort = np.vstack([(x_kk[0] - cc[0]) / fc[0], (x_kk[1] - cc[1]) / fc[1]])
    x_distort[0] = x_distort[0] - alpha_c * x_distort[1]
    if np.linalg.norm(kc) != 0:
        return comp_distortion_oulu(x_distort, kc, iterations=iterations)
    return x_distort
