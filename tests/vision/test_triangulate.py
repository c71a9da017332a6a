"""Triangulation: the thesis's midpoint, DLT and optimal, against exact synthetic stereo and noise theory."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import scaled
from vision.camera import BouguetCamera, StereoRig
from vision.errors import VisionError
from vision.triangulate import METHODS, stereo_triangulation, triangulate

F_PX = 800 / np.tan(np.radians(30))  # C270, 60 deg diagonal at 1280 x 960


def _project(cam: BouguetCamera, X, om=np.zeros(3), T=np.zeros(3)):
    return cv2.projectPoints(X.T, np.asarray(om, float), np.asarray(T, float), cam.K, cam.dist)[0].reshape(-1, 2).T


@pytest.fixture
def distorted_rig():
    L = BouguetCamera((1385.0, 1381.0), (641.0, 478.0), (-0.21, 0.06, 1e-3, -8e-4, 0.0))
    R = BouguetCamera((1390.0, 1386.0), (633.0, 471.0), (-0.25, 0.04, -5e-4, 1e-3, 0.0))
    return StereoRig(L, R, (0.01, -0.02, 0.005), (-70.0, 0.5, 1.0))


@pytest.mark.parametrize("method", METHODS)
def test_noise_free_points_are_recovered(distorted_rig, rng, method):
    rig = distorted_rig
    n = scaled(200)
    X = np.vstack([rng.uniform(-400, 400, n), rng.uniform(-300, 300, n), rng.uniform(1100, 2000, n)])
    xL, xR = _project(rig.left, X), _project(rig.right, X, rig.om, rig.T)
    Y = triangulate(rig, xL, xR, method, iterations=60)
    assert np.max(np.abs(Y - X)) < tol.TRIANGULATION_NOISE_FREE_MM


def test_stereo_triangulation_signature_returns_both_frames(distorted_rig):
    rig, X = distorted_rig, np.array([[100.0], [-50.0], [1500.0]])
    L, R = rig.left, rig.right
    XL, XR = stereo_triangulation(_project(L, X), _project(R, X, rig.om, rig.T), rig.om, rig.T,
                                  L.fc, L.cc, L.kc, L.alpha_c, R.fc, R.cc, R.kc, R.alpha_c, iterations=60)
    assert np.allclose(XL, X, atol=1e-6)
    assert np.allclose(XR, rig.R @ X + np.array(rig.T).reshape(3, 1), atol=1e-6)


@pytest.mark.parametrize("Z", [1100.0, 1500.0, 2000.0])
@pytest.mark.parametrize("method", METHODS)
def test_depth_noise_follows_first_order_theory(rng, Z, method):
    """sigma_Z = Z^2 / (f B) sigma_d with sigma_d = sqrt(2) sigma for independent centroid noise."""
    cam = BouguetCamera((F_PX, F_PX), (639.5, 479.5))
    B = 70.0
    rig = StereoRig(cam, cam, (0.0, 0.0, 0.0), (-B, 0.0, 0.0))
    n, sigma = scaled(4000), 0.3
    X = np.tile([[30.0], [-20.0], [Z]], (1, n))
    xL = _project(cam, X) + rng.normal(0, sigma, (2, n))
    xR = _project(cam, X, T=rig.T) + rng.normal(0, sigma, (2, n))
    Y = triangulate(rig, xL, xR, method)
    rms = np.sqrt(np.mean((Y[2] - Z) ** 2))
    predicted = Z**2 / (F_PX * B) * np.sqrt(2.0) * sigma
    assert abs(rms / predicted - 1.0) < tol.DEPTH_RMS_REL, (rms, predicted)


def test_bad_method_and_shapes_are_named(distorted_rig):
    with pytest.raises(VisionError, match="valid are midpoint, dlt, optimal"):
        triangulate(distorted_rig, np.zeros((2, 1)), np.zeros((2, 1)), "sgbm")
    with pytest.raises(VisionError, match="2xN"):
        triangulate(distorted_rig, np.zeros((3, 1)), np.zeros((2, 1)))


def test_one_pairs_midpoint_is_the_array_forms_bit_for_bit(distorted_rig, rng):
    """The pipeline's one pair a frame takes a scalar path (`_midpoint_one`); it gives `stereo_triangulation`'s
    left point bit for bit: random rigs (k3 zero and not, skew, rotated, any baseline), pixels over and beyond the
    image, 1-based and 0-based, a NaN (the thesis's empty right band), with 20 iterations and with others."""
    from vision.triangulate import _midpoint_one

    rigs = [distorted_rig]
    for _ in range(scaled(12)):
        cams = [BouguetCamera(tuple(rng.uniform(600, 1800, 2)), tuple(rng.uniform(300, 700, 2)),
                              (rng.normal(0, 0.2), rng.normal(0, 0.05), rng.normal(0, 2e-3), rng.normal(0, 2e-3),
                               rng.choice([0.0, rng.normal(0, 0.02)])), rng.choice([0.0, rng.normal(0, 1e-3)]))
                for _ in range(2)]
        rigs.append(StereoRig(*cams, tuple(rng.normal(0, 0.05, 3)), tuple(rng.normal(0, 30, 3) + (-70, 0, 0))))
    checked = 0
    for rig in rigs:
        L, R = rig.left, rig.right
        for k in range(scaled(60)):
            xl = rng.uniform(-200, 1500, (2, 1)).round(k % 3)
            xr = xl + rng.normal((-40, 0), (30, 3)).reshape(2, 1)
            if k == 7:
                xr[:] = np.nan
            its = (20, 1, 50)[k % 3]
            ours = _midpoint_one(rig, xl, xr, its)
            ref = stereo_triangulation(xl, xr, rig.om, rig.T, L.fc, L.cc, L.kc, L.alpha_c, R.fc, R.cc, R.kc,
                                       R.alpha_c, iterations=its)[0]
            assert ours is not None and ours.shape == (3, 1)
            assert np.array_equal(ours, ref, equal_nan=True), (rig, xl, xr, its, ours - ref)
            assert np.array_equal(triangulate(rig, xl, xr, iterations=its), ref, equal_nan=True)
            checked += 1
    assert checked == len(rigs) * scaled(60)
