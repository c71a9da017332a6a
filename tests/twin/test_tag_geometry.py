"""The geometry study's pose target (issue 26): the predicted rotation error of a tag, first order in the corners'
pixel noise, against two oracles — OpenCV's own solution (IPPE, `cv2.solvePnPGeneric`) of noisy projected corners
(Monte Carlo), and the tags MuJoCo renders (the corners' measured error taken as the noise)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from twin.studies.geometry import Geometry
from twin.studies.tag_geometry import facing_tilted, pose_covariance, predict, tag_corners
from vision.markers import geodesic_deg

RIG = Geometry(distortion=False).rig()


def test_the_first_order_error_is_opencvs_on_noisy_corners():
    rng = np.random.default_rng(3)
    R, t, size, sigma = facing_tilted(30.0, 40.0), np.array([-100.0, 80.0, 1500.0]), 150.0, 0.3
    cov = pose_covariance(RIG, size, R, t, sigma, stereo=False)
    predicted = np.degrees(np.sqrt(np.trace(cov[:3, :3])))
    obj = tag_corners(size)
    x, _ = cv2.projectPoints(obj, cv2.Rodrigues(R)[0], t, RIG.left.K, RIG.left.dist)
    errs = []
    for _ in range(400):
        noisy = x.reshape(4, 1, 2) + rng.normal(0.0, sigma, (4, 1, 2))
        _, rvecs, _, rep = cv2.solvePnPGeneric(obj, noisy, RIG.left.K, RIG.left.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        errs.append(geodesic_deg(cv2.Rodrigues(rvecs[0])[0], R))
    measured = float(np.sqrt(np.mean(np.square(errs))))
    assert measured == pytest.approx(predicted, rel=0.2), (measured, predicted)


def test_two_cameras_predict_less_and_a_bigger_nearer_tag_less_again():
    one = predict(RIG, 150.0, 1500.0, 25.0, stereo=False)
    two = predict(RIG, 150.0, 1500.0, 25.0, stereo=True)
    big = predict(RIG, 200.0, 1100.0, 25.0, stereo=True)
    small = predict(RIG, 100.0, 2000.0, 25.0, stereo=True)
    assert two.rms_deg < one.rms_deg and big.rms_deg < two.rms_deg < small.rms_deg
    assert small.p95_deg > small.median_deg > 0


def test_the_prediction_holds_for_rendered_tags():
    """Rendered 150 mm tags at 1.5 m, tilted 25 deg in eight directions: the corners' error against OpenCV's
    projection of the truth is the noise put into the prediction; the measured rotation error (the pair's) is of
    the predicted size (within a factor 2.5: the rendered corners' error is partly a bias the first order treats as
    noise)."""
    from twin.station.config import SceneConfig
    from twin.station.lens import LensModel
    from twin.station.mounting import MountingErrors
    from twin.world.cameras import C270Rig
    from twin.world.scene import Scene
    from vision.markers import MarkerDetector, stereo_pose

    cfg = SceneConfig(target="tag", mounting=MountingErrors.none())
    scene = Scene.build(cfg)
    spec = cfg.tag.spec()
    det = MarkerDetector(spec)
    corner_err, rot_err = [], []
    with C270Rig(scene, lenses={n: LensModel.ideal() for n in ("cam_left", "cam_right")}) as rig:
        true = rig.true_rig("mm")
        for k in range(8):
            R = facing_tilted(25.0, 45.0 * k)
            p = np.array([-220.0, 175.0, 1500.0])
            scene.set_target_pose(p / 1000.0, R)
            cl, cr = det.corners(rig.image("cam_left", 0.1 * k)), det.corners(rig.image("cam_right", 0.1 * k + 0.05))
            x, _ = cv2.projectPoints(spec.object_points(), cv2.Rodrigues(R)[0], p, true.left.K, true.left.dist)
            corner_err.append(cl - x.reshape(4, 2))
            rot_err.append(geodesic_deg(stereo_pose(cl, cr, true, spec).R, R))
    sigma = float(np.sqrt(np.mean(np.square(corner_err))))
    pred = predict(true, 150.0, 1500.0, 25.0, sigma_px=sigma, stereo=True)
    measured = float(np.sqrt(np.mean(np.square(rot_err))))
    assert pred.rms_deg / 2.5 < measured < pred.rms_deg * 2.5, (measured, pred.rms_deg, sigma)
