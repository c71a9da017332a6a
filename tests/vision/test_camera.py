"""Bouguet's camera model against OpenCV: projection, conversion, and the thesis's iterative undistortion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import scaled
from vision.camera import BouguetCamera, StereoRig, comp_distortion_oulu, normalize_pixel
from vision.errors import CalibrationError, VisionError

W, H = 1280, 960


def random_camera(rng, k1_max=0.4) -> BouguetCamera:
    f = rng.uniform(1000, 1600)
    return BouguetCamera(
        fc=(f, f * rng.uniform(0.98, 1.02)),
        cc=(W / 2 + rng.uniform(-30, 30), H / 2 + rng.uniform(-30, 30)),
        kc=(rng.uniform(-k1_max, k1_max), rng.uniform(-0.1, 0.1), rng.uniform(-2e-3, 2e-3),
            rng.uniform(-2e-3, 2e-3), rng.uniform(-0.02, 0.02)),
        alpha_c=rng.uniform(-2e-3, 2e-3),
        image_size=(W, H),
    )


def test_projection_agrees_with_opencv(rng):
    worst = 0.0
    for _ in range(10):
        cam = random_camera(rng)
        n = scaled(1000)
        X = np.vstack([rng.uniform(-0.4, 0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.0, 2.5, n)])
        ours = cam.project(X)
        # cv2.projectPoints ignores K's skew term: take OpenCV's distorted normalised points (K = I) and
        # apply the full K, skew included, as a matrix product.
        xd = cv2.projectPoints(X.T, np.zeros(3), np.zeros(3), np.eye(3), cam.dist)[0].reshape(-1, 2).T
        ref = (cam.K @ np.vstack([xd, np.ones(n)]))[:2]
        worst = max(worst, float(np.max(np.abs(ours - ref))))
        no_skew = BouguetCamera(cam.fc, cam.cc, cam.kc, 0.0)
        ref0 = cv2.projectPoints(X.T, np.zeros(3), np.zeros(3), no_skew.K, no_skew.dist)[0].reshape(-1, 2).T
        worst = max(worst, float(np.max(np.abs(no_skew.project(X) - ref0))))
    assert worst < tol.PROJECTION_PX


def test_opencv_round_trip_is_exact(rng):
    cam = random_camera(rng)
    back = BouguetCamera.from_opencv(cam.K, cam.dist, cam.image_size)
    assert back == cam
    with pytest.raises(CalibrationError, match="5-coefficient"):
        BouguetCamera.from_opencv(cam.K, np.r_[cam.dist, 0.1, 0, 0])


@pytest.mark.parametrize("k1", [-0.4, 0.4])
def test_normalize_pixel_inverts_the_projection_over_the_image(rng, k1, record_property):
    cam = BouguetCamera((1385.6, 1385.6), (639.5, 479.5), (k1, 0.05, 1e-3, -1e-3, 0.0), 1e-3, (W, H))
    u, v = np.meshgrid(np.arange(0, W, 8.0), np.arange(0, H, 8.0))
    x = np.vstack([u.ravel(), v.ravel()])
    xn, report = comp_distortion_oulu(
        np.vstack([(x[0] - 639.5) / 1385.6 - 1e-3 * (x[1] - 479.5) / 1385.6, (x[1] - 479.5) / 1385.6]),
        cam.kc, iterations=50, report=True,
    )
    assert report.converged
    ours = normalize_pixel(x, cam.fc, cam.cc, cam.kc, cam.alpha_c, iterations=50)
    assert np.allclose(ours, xn, rtol=0, atol=1e-15)
    err = np.hypot(*(cam.to_pixels(cam.distort(ours)) - x))
    assert err.max() < tol.UNDISTORT_REPROJECTED_PX
    # the thesis's 20 iterations, and OpenCV's default 5, measured over the same grid (OpenCV's
    # undistortPoints ignores skew, so it is measured on the same camera without skew)
    err20 = np.hypot(*(cam.to_pixels(cam.distort(cam.normalize(x, 20))) - x))
    flat = BouguetCamera(cam.fc, cam.cc, cam.kc, 0.0)
    cvn = cv2.undistortPoints(x.T.reshape(-1, 1, 2), flat.K, flat.dist).reshape(-1, 2).T
    err_cv = np.hypot(*(flat.to_pixels(flat.distort(cvn)) - x))
    r = np.hypot(x[0] - 639.5, x[1] - 479.5)
    worse = r[err_cv > 0.01]
    record_property("thesis_20_iterations_max_px", float(err20.max()))
    record_property("opencv_default_max_px", float(err_cv.max()))
    record_property("opencv_worse_than_0.01px_from_radius_px", float(worse.min()) if worse.size else None)
    assert err_cv.max() > 100 * err.max(), "OpenCV's 5 iterations are less accurate at the image corners"
    assert worse.size and worse.min() > 300, "the inaccuracy of OpenCV's default lies toward the corners"


def test_convergence_report_and_iteration_count():
    xd = np.array([[0.4], [0.3]])
    _, rep5 = comp_distortion_oulu(xd, [-0.3, 0, 0, 0, 0], iterations=5, report=True)
    _, rep_tol = comp_distortion_oulu(xd, [-0.3, 0, 0, 0, 0], iterations=200, tol=1e-14, report=True)
    assert rep5.iterations == 5 and not rep5.converged
    assert rep_tol.converged and rep_tol.iterations < 200
    with pytest.raises(CalibrationError, match="iterations"):
        comp_distortion_oulu(xd, [0.1], iterations=0)


def test_the_few_points_iteration_is_the_array_iteration_bit_for_bit(rng, monkeypatch):
    """A pair's centroids are undistorted on Python floats (`_oulu_few`, `_oulu_one`): the same operations in the same
    order as the array form, so every bit, the iteration count and the last step are the array form's,
    with k3 (numpy's power) and without, with and without a tolerance, and through a division by zero."""
    import vision.camera as vc

    cases = []
    for i in range(scaled(400)):
        k = rng.normal(0, 0.3, 5) * np.array([1, 1, 0.02, 0.02, 1])
        k[4] = 0.0 if i % 3 == 0 else k[4]
        cases.append((rng.uniform(-0.7, 0.7, (2, int(rng.integers(1, vc.FEW_POINTS + 1)))), k,
                      int(rng.integers(1, 40)), (0.0, 1e-12, 1e-6)[i % 3]))
    cases.append((np.array([[1.0], [0.0]]), np.array([-1.0, 0, 0, 0, 0]), 3, 0.0))  # radial 0: inf, then nan
    for xd, k, iterations, tol_ in cases:
        with np.errstate(all="ignore"):  # the array form's division by zero warns (the few points fall back to it)
            a, ra = comp_distortion_oulu(xd, k, iterations, tol_, report=True)
            monkeypatch.setattr(vc, "FEW_POINTS", 0)
            b, rb = comp_distortion_oulu(xd, k, iterations, tol_, report=True)
        monkeypatch.setattr(vc, "FEW_POINTS", 4)
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), (xd, k)
        assert ra.iterations == rb.iterations and ra.converged == rb.converged
        assert ra.last_step == rb.last_step or (np.isnan(ra.last_step) and np.isnan(rb.last_step))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"fc": (float("nan"), 1000.0)}, "fc must be finite"),
        ({"fc": (1000.0,)}, "fc must have 2 values"),
        ({"fc": (-5.0, 1000.0)}, "positive"),
        ({"cc": None}, "cc must have 2 values"),
        ({"kc": (0.1, 0.2, 0.3)}, "kc"),
        ({"alpha_c": float("inf")}, "alpha_c must be finite"),
    ],
)
def test_bad_calibration_values_are_named(kwargs, message):
    args = {"fc": (1000.0, 1000.0), "cc": (640.0, 480.0)} | kwargs
    with pytest.raises(VisionError, match=message):
        BouguetCamera(**args)


def test_rig_refuses_zero_baseline():
    cam = BouguetCamera((1000, 1000), (640, 480))
    with pytest.raises(CalibrationError, match="T is zero"):
        StereoRig(cam, cam, (0, 0, 0), (0, 0, 0))


def test_to_right_is_bouguets_rigid_motion(rng):
    """``X_R = R(om) X_L + T``, against OpenCV's own rotation of the points (cv2.Rodrigues + cv2.transform)."""
    cam = BouguetCamera((800.0, 800.0), (320.0, 240.0), (0.0,) * 5, 0.0, (640, 480))
    rig = StereoRig(cam, cam, tuple(rng.normal(0, 0.1, 3)), (-70.0, 0.5, -1.0))
    X = rng.normal(0, 300, (3, 7)) + np.array([[0], [0], [2000]])
    M = np.hstack([cv2.Rodrigues(np.array(rig.om))[0], np.array(rig.T).reshape(3, 1)])
    expected = cv2.transform(X.T.reshape(-1, 1, 3), M).reshape(-1, 3).T
    np.testing.assert_allclose(rig.to_right(X), expected, atol=1e-9)
    np.testing.assert_allclose(rig.to_right(X[:, 0]), expected[:, 0], atol=1e-9)
    assert rig.to_right(X[:, 0]).shape == (3,)


def _oulu_literal(xd, k, iterations, tol):
    """The thesis's iteration as the array form once wrote it, a new array each step (the oracle of `_oulu_arrays`)."""
    k1, k2, p1, p2, k3 = k
    x, step, n = xd.copy(), np.inf, 0
    for n in range(1, iterations + 1):
        r2 = x[0] ** 2 + x[1] ** 2
        radial = 1.0 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2.0 * p1 * x[0] * x[1] + p2 * (r2 + 2.0 * x[0] ** 2)
        dy = p1 * (r2 + 2.0 * x[1] ** 2) + 2.0 * p2 * x[0] * x[1]
        new = np.vstack([(xd[0] - dx) / radial, (xd[1] - dy) / radial])
        step = float(np.max(np.abs(new - x))) if x.size else 0.0
        x = new
        if tol > 0 and step < tol:
            break
    return x, n, step


def test_the_array_iteration_in_buffers_is_the_literal_one_bit_for_bit(rng):
    """`comp_distortion_oulu` on many points (a camera's inverse distortion map, a calibration's corners) writes each
    step into kept buffers: every bit, the iteration count and the last step are the literal form's — a 1280 x 960
    map of the webcam lens, random lenses and points (k3 zero and not, with and without a tolerance), points far
    outside (an overflow to inf, then NaN), a NaN point and no point at all."""
    u, v = np.meshgrid(np.arange(1280.0), np.arange(960.0))
    cases = [(np.vstack([((u - 641.3) / 1382.0).ravel(), ((v - 478.9) / 1379.0).ravel()]),
              np.array([-0.1217, 0.0973, 6.5e-4, -4.5e-4, -0.0501]), 100, 1e-13)]
    for i in range(scaled(40)):
        k = rng.normal(0, 0.3, 5) * np.array([1, 1, 0.02, 0.02, 1])
        k[4] = 0.0 if i % 3 == 0 else k[4]
        cases.append((rng.uniform(-0.9, 0.9, (2, int(rng.integers(5, 3000)))), k, int(rng.integers(1, 40)),
                      (0.0, 1e-12, 1e-6)[i % 3]))
    cases.append((np.array([[0.1, 1e80, np.nan, 0.3, -0.2], [0.2, 1e80, 0.1, -0.4, 0.05]]),
                  np.array([-0.2, 0.05, 1e-3, 1e-3, 0.01]), 20, 0.0))
    cases.append((np.zeros((2, 0)), np.array([-0.2, 0.05, 0.0, 0.0, 0.0]), 20, 0.0))
    for xd, k, iterations, tol_ in cases:
        with np.errstate(all="ignore"):
            x, rep = comp_distortion_oulu(xd, k, iterations, tol_, report=True)
            want, n, step = _oulu_literal(xd, k, iterations, tol_)
        assert np.array_equal(x, want, equal_nan=True) and x.shape == want.shape
        assert rep.iterations == n and (rep.last_step == step or (np.isnan(rep.last_step) and np.isnan(step)))
