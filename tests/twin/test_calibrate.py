"""Stereo calibration from rendered images of the thesis's board, against the rendered cameras' truth."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.io import loadmat

from tests import tolerances as tol
from twin.studies.calibration import calibrate_rendered
from vision.calibrate import canonical, compare, write_outputs
from vision.calibration import MAT_FIELDS, load_stereo


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("calib")
    result, truth = calibrate_rendered(views=25, seed=3)
    report = write_outputs(out, result, truth)
    return out, result, truth, report


def test_calibration_recovers_the_rendered_cameras(calibrated):
    _, result, truth, report = calibrated
    e = compare(result.rig, truth)
    assert result.views >= 20
    assert e["fc_left_rel"] < tol.CALIB_FOCAL_REL and e["fc_right_rel"] < tol.CALIB_FOCAL_REL
    assert e["cc_left_px"] < tol.CALIB_PRINCIPAL_PX and e["cc_right_px"] < tol.CALIB_PRINCIPAL_PX
    assert e["baseline_mm"] < tol.CALIB_BASELINE_MM
    assert e["rotation_deg"] < tol.CALIB_ROTATION_DEG
    assert result.rms_stereo < tol.CALIB_RMS_PX
    assert report["errors_vs_truth"] == e


def test_mat_file_has_the_thesis_names_in_mm(calibrated):
    out, result, truth, _ = calibrated
    data = loadmat(str(out / "Calib_Results_stereo.mat"))
    for name in MAT_FIELDS:
        assert name in data, name
    assert data["T"].shape == (3, 1) and data["fc_left"].shape == (2, 1) and data["kc_left"].shape == (5, 1)
    assert abs(np.linalg.norm(data["T"]) - truth.baseline) < 0.5, "T in mm, as Bouguet's toolbox writes it"
    rig = load_stereo(out / "Calib_Results_stereo.mat")
    assert np.allclose(rig.T, result.rig.T) and np.allclose(rig.left.kc, result.rig.left.kc)


def test_yaml_round_trips_exactly(calibrated, tmp_path):
    out, result, _, _ = calibrated
    rig = load_stereo(out / "stereo.yaml")
    assert rig.left.K.tolist() == result.rig.left.K.tolist()
    assert rig.right.dist.tolist() == result.rig.right.dist.tolist()
    assert list(rig.T) == list(result.rig.T)
    assert np.array_equal(rig.R, result.rig.R)
    from vision.calibration import save_yaml

    save_yaml(tmp_path / "again.yaml", rig, result.image_size, result.rms_stereo)
    assert (tmp_path / "again.yaml").read_text() == (out / "stereo.yaml").read_text()
    assert (out / "residuals.png").stat().st_size > 1000


def test_canonical_corner_order_is_the_same_for_every_numbering():
    g = np.array([(x + 0.1 * y, y + 0.05 * x) for y in range(4) for x in range(4)], float) * 50 + 100
    grid = g.reshape(4, 4, 2)
    for variant in (grid, grid[::-1], grid[:, ::-1], grid.transpose(1, 0, 2), grid[::-1, ::-1].transpose(1, 0, 2)):
        assert np.array_equal(canonical(variant.reshape(-1, 2), (4, 4)), g)


def test_calibrate_command_on_user_images(tmp_path, calibrated):
    """`twin calibrate --images`: the user's own pairs (here: rendered ones written to disk), no truth."""
    import cv2

    from twin.studies.calibration import board_poses, render_pairs
    from twin.world.cameras import C270Rig
    from twin.station.optics import C270Optics
    from twin.world.scene import Scene
    from twin.station.config import SceneConfig

    cfg = SceneConfig(optics=C270Optics().at_width(640), calibration_board=True)
    scene = Scene.build(cfg)
    scene.set_target(np.array([0.0, 0.0, -3.0]))
    with C270Rig(scene) as rig:
        pairs = render_pairs(scene, rig, board_poses(12, np.random.default_rng(5), cfg, rig.true_rig("m")))
    for side in ("left", "right"):
        (tmp_path / "pairs" / side).mkdir(parents=True)
    for k, (left, right) in enumerate(pairs):
        cv2.imwrite(str(tmp_path / "pairs" / "left" / f"{k:03d}.png"), left)
        cv2.imwrite(str(tmp_path / "pairs" / "right" / f"{k:03d}.png"), right)
    r = subprocess.run([sys.executable, "-m", "twin.cli", "calibrate", "--images", str(tmp_path / "pairs"),
                        "--board", "9x9", "--square", "100", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "baseline" in r.stdout and "ground truth" not in r.stdout
    rig = load_stereo(tmp_path / "out" / "stereo.yaml")
    assert abs(rig.baseline - 70.0) < 2.0  # 640 x 480 and 12 views: coarser, still right


def test_the_thesis_calibration_model_estimates_skew_and_k3_and_drops_three_views(tmp_path):
    """Section 2.4.3.1 as the `thesis` model: 30 views, the 3 with the highest reprojection error dropped, skew
    and the sixth-order radial term estimated; both .mat names written (A.1 loads Calib_stereo_Results.mat)."""
    from twin.station.config import SceneConfig
    from vision.calibrate import write_outputs
    from vision.calibration import load_stereo

    cfg = SceneConfig(optics=SceneConfig().optics.at_width(640))
    result, truth = calibrate_rendered(cfg, views=30, seed=1, model="thesis")
    dropped = [v for v in result.view_reports if "dropped" in v.get("reason", "")]
    assert len(dropped) == 3
    worst_kept = max(max(v["rms_left_px"], v["rms_right_px"]) for v in result.view_reports if v["used"])
    assert result.views == 30 - 3 - sum(1 for v in result.view_reports if "not found" in v.get("reason", ""))
    assert abs(result.rig.left.alpha_c) < 1e-3 and abs(result.rig.right.alpha_c) < 1e-3, "true skew is 0"
    assert result.rig.left.alpha_c != 0.0, "the skew is estimated, not fixed"
    assert result.rig.left.kc[4] != 0.0, "k3 is estimated"
    assert abs(result.rig.baseline - truth.baseline) < 0.5 and worst_kept < 0.5
    write_outputs(tmp_path, result, truth)
    a, b = load_stereo(tmp_path / "Calib_stereo_Results.mat"), load_stereo(tmp_path / "Calib_Results_stereo.mat")
    assert a.left.alpha_c == b.left.alpha_c == result.rig.left.alpha_c


def test_the_board_poses_lie_inside_both_views():
    """Every corner of every seeded board pose projects inside both cameras' images with the margin, the right one
    through the rig's motion in metres (once its baseline was divided by 1000 twice: a board could leave the right
    view, and 4 of the station's 30 views were lost there)."""
    from twin.station.config import SceneConfig, board_corners_board_frame
    from twin.station.optics import C270Optics
    from twin.studies.calibration import board_poses
    from twin.world.cameras import C270Rig
    from twin.world.scene import Scene

    cfg = SceneConfig(optics=C270Optics().at_width(640), calibration_board=True)
    with C270Rig(Scene.build(cfg)) as rig:
        truth = rig.true_rig("m")
    W, H, margin = cfg.optics.width_px, cfg.optics.height_px, 10.0
    P = board_corners_board_frame()
    for seed in range(3):
        for T in board_poses(30, np.random.default_rng(seed), cfg, truth, margin_px=margin):
            X = P @ T.rotation.T + T.translation
            for cam, Xc in ((truth.left, X), (truth.right, X @ truth.R.T + np.array(truth.T))):
                uv = cam.project(Xc.T)
                assert uv.min() >= margin and uv[0].max() <= W - 1 - margin and uv[1].max() <= H - 1 - margin
