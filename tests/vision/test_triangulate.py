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
