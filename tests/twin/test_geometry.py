"""The geometry study: its formulas against the camera model, its Monte Carlo, rendering and the real pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from twin.world.cameras import C270Rig
from twin.station.truth import sphere_image_centroid
from twin.studies.geometry import TARGET_RADIUS_M, Geometry, evaluate, jacobian, monte_carlo_calibration, monte_carlo_pixels, probe_points, sigma_from_calibration, sigma_from_pixels, sphere_points, visible
from twin.station.config import CAMERA_NAMES, Distractor, SceneConfig
from twin.world.scene import Scene
from vision.detect import DetectionSettings, Detector
from vision.triangulate import triangulate

CHECKED = [Geometry(), Geometry(150, 2500, 0.0), Geometry(300, 3000, 5.0, "horizontal")]


def test_depth_resolution_of_the_thesis_geometry():
    g = Geometry(distortion=False)
    rig = g.rig()
    f = rig.left.fc[0]
    assert evaluate(g).values["depth_res_far_mm_px"] == pytest.approx(2000.0 ** 2 / (f * 70.0), rel=1e-12)
    # measured with the model: one pixel less of disparity at Z = 2 m moves the triangulated depth by Z^2/(fB)
    X = np.array([[35.0], [0.0], [2000.0]])
    uL = rig.left.project(X)
    uR = rig.right.project(rig.R @ X + np.array(rig.T).reshape(3, 1))
    Z0 = triangulate(rig, uL, uR)[2, 0]
    Z1 = triangulate(rig, uL, uR + np.array([[0.5], [0.0]]))[2, 0]  # half a pixel each way around the point
    Z2 = triangulate(rig, uL, uR - np.array([[0.5], [0.0]]))[2, 0]
    assert Z0 == pytest.approx(2000.0, abs=1e-6)
    assert abs(Z1 - Z2) == pytest.approx(2000.0 ** 2 / (f * 70.0), rel=0.002)


@pytest.mark.parametrize("g", CHECKED, ids=lambda g: f"B{g.baseline_mm:g}-H{g.arc_height_mm:g}-toe{g.toe_in_deg:g}")
def test_monte_carlo_agrees_with_first_order(g, rng):
    rig = g.rig()
    P = probe_points(g)
    lin = sigma_from_pixels(rig, P, 0.5)
    mc = monte_carlo_pixels(rig, P, 0.5, 6000, rng)
    assert np.all(np.abs(mc / lin - 1.0) < 0.10), (lin, mc)
    lin_c = sigma_from_calibration(rig, P)
    mc_c = monte_carlo_calibration(rig, P, 3000, rng)
    big = lin_c > 0.05  # components that matter (mm)
    assert np.all(np.abs(mc_c[big] / lin_c[big] - 1.0) < 0.10), (lin_c, mc_c)


@pytest.mark.parametrize("g", CHECKED, ids=lambda g: f"B{g.baseline_mm:g}-H{g.arc_height_mm:g}-toe{g.toe_in_deg:g}")
def test_rendered_captures_through_the_pipeline_match_the_prediction(g, rng):
    """Targets rendered at known points, found by the real detector, triangulated: the error that the
    centroid noise causes (rendered centroid minus the exact centroid of the sphere's image) is predicted by
    first-order propagation of the measured centroid noise (its 4 x 4 covariance over uL, vL, uR, vR: the
    two images' errors are correlated, both seeing the same ball under the same lamp) within 20 %. The
    perspective bias (a fixed offset of each exact centroid from the projected centre) is apart, and the
    area threshold is lowered so that the far points of the high arcs are detected."""
    cfg = g.scene_config(1280)
    scene = Scene.build(cfg)
    det = Detector(DetectionSettings(round_centroid=False, pixel_origin=0, right_mode="blob", band_rows=12,
                                     centroid="binary", min_blob_px=200, min_target_px=300))
    pts = sphere_points(g, 400, rng)
    with C270Rig(scene) as cams:
        rig = cams.true_rig("mm")
        ok = visible(rig, pts, 3.0 * rig.left.fc[0] * TARGET_RADIUS_M * 1000 / np.maximum(pts[2], 1))
        ok &= (pts[2] > 900) & (pts[2] < g.arc_height_mm - 150)
        pts = pts[:, ok][:, :24]
        assert pts.shape[1] >= 15
        actual, dev = [], []
        for X in pts.T:
            scene.set_target(X / 1000.0)
            d = det.detect(cams.image(CAMERA_NAMES[0], 0.0), cams.image(CAMERA_NAMES[1], 0.0))
            det.reset()
            assert d.xL is not None and d.xR is not None, X
            exact_l = sphere_image_centroid(rig.left, X / 1000.0, TARGET_RADIUS_M)
            XR = rig.R @ X + np.array(rig.T)
            exact_r = sphere_image_centroid(rig.right, XR / 1000.0, TARGET_RADIUS_M)
            got = triangulate(rig, np.array(d.xL).reshape(2, 1), np.array(d.xR).reshape(2, 1))[:, 0]
            ref = triangulate(rig, exact_l.reshape(2, 1), exact_r.reshape(2, 1))[:, 0]
            actual.append(got - ref)
            dev.append(np.concatenate([np.array(d.xL) - exact_l, np.array(d.xR) - exact_r]))
    dev = np.array(dev)
    cov = dev.T @ dev / len(dev)
    J = jacobian(rig, pts)
    predicted = np.sqrt(np.mean(np.einsum("nij,jk,nik->ni", J, cov, J), axis=0))
    rms = np.sqrt(np.mean(np.square(actual), axis=0))
    assert abs(rms[2] / predicted[2] - 1.0) < 0.20, (rms, predicted, np.sqrt(np.diag(cov)))


def test_coverage_is_confirmed_by_rendering(rng):
    """Markers where the study says covered are seen whole in both images; the others are missing in one."""
    g = Geometry()
    width = 320
    cfg = g.scene_config(width)
    probe = SceneConfig(**{**cfg.__dict__})
    rig = Geometry().rig(width)
    r_m = 0.03
    pts = sphere_points(g, 3000, rng)
    rad = rig.left.fc[0] * r_m * 1000 / np.maximum(pts[2], 1)
    inside = visible(rig, pts, rad + 2)
    outside = ~visible(rig, pts, -(rad + 2))
    chosen = np.concatenate([np.nonzero(inside)[0][:12], np.nonzero(outside & (pts[2] > 300))[0][:12]])
    scene = Scene.build(SceneConfig(**{**probe.__dict__, "distractors": tuple(
        Distractor(tuple(pts[:, i]), 2000 * r_m, marker=True) for i in chosen)}))
    scene.set_target(np.array([0.0, 0.0, -3.0]))
    from twin.world.render import MujocoBackend

    b = MujocoBackend(scene)
    seen = []
    for cam in CAMERA_NAMES:
        ids = b.segmentation(cam, cfg.optics.width_px, cfg.optics.height_px, cfg.optics.f_px)
        seen.append({scene.model.geom(f"distractor_{k}_geom").id for k in range(len(chosen))} & set(np.unique(ids)))
    b.close()
    for k, i in enumerate(chosen):
        gid = scene.model.geom(f"distractor_{k}_geom").id
        in_both = gid in seen[0] and gid in seen[1]
        assert in_both == bool(inside[i]), (k, pts[:, i], inside[i])
    assert len(chosen) >= 20


def test_reach_sample_honours_the_seed():
    """The reach cache is keyed by the seed too: another seed samples other joints (issue 11)."""
    from twin.studies.geometry import Geometry, reach_points

    g = Geometry()
    a, b, a2 = reach_points(g, 200, 0), reach_points(g, 200, 1), reach_points(g, 200, 0)
    assert not np.allclose(a, b)
    assert np.array_equal(a, a2)


def test_verdict_states_the_study_settings():
    """The verdict names the depth range and the speed it was computed for, not fixed figures."""
    from twin.studies.geometry import Constraints, Geometry, StudySettings, evaluate, verdict

    s = StudySettings(speed_m_s=0.25, coverage_samples=300)
    row = evaluate(Geometry(arc_height_mm=2500.0), s)
    text = verdict([row], Constraints(), row)
    assert "capture skew at 0.25 m/s" in text
    z0, z1 = Geometry(arc_height_mm=2500.0).depth_range_m
    assert f"at {z0:.1f} m to" in text and f"at {z1:.1f} m" in text and "arc 2500 mm" in text
