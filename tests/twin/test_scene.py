"""The world under the arc: rendered with MuJoCo, checked against the thesis's detection rules."""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
import pytest

from controller.programs.thesis_data import thesis_wobj_camera
from tests import tolerances as tol
from twin.world.cameras import MujocoCameras
from twin.errors import ConfigError
from twin.station.config import CAMERA_NAMES, WOBJ_SITE, Distractor, SceneConfig
from twin.station.optics import C270Optics
from twin.world.scene import Scene, mujoco_warnings
from twin.station.mounting import MountingErrors

#: These tests check the cameras and the scene as drawn; the mounting errors are tested on their own.
DRAWN = MountingErrors.none()


def _blobs(gray: np.ndarray) -> list[int]:
    """Areas of the 8-connected blobs above the thesis's threshold."""
    n, _, stats, _ = cv2.connectedComponentsWithStats((gray > tol.GREY_THRESHOLD).astype(np.uint8), connectivity=8)
    return sorted(int(a) for a in stats[1:, cv2.CC_STAT_AREA])


@pytest.fixture(scope="module")
def default_scene():
    scene = Scene.build(SceneConfig(mounting=DRAWN))
    cams = MujocoCameras(scene)
    yield scene, cams
    cams.close()


def test_thesis_station_is_the_default():
    """As drawn, the default station is the thesis's; its real cameras carry the mounting errors, which the
    drawing does not: the rig is no longer a standard one, by a few tenths of a degree and about a millimetre."""
    from scipy.spatial.transform import Rotation

    from twin.station.mounting import MountingErrors

    cfg = SceneConfig()
    assert cfg.wobj_camera() == thesis_wobj_camera()
    assert np.allclose(np.array(cfg.T_drawnL_drawnR.translation), [0.070, 0, 0])
    # the drawn left camera 2 m above the floor, looking down
    T = cfg.T_world_drawnL
    assert math.isclose(T.translation[2], 2.0) and np.allclose(np.array(T.rotation)[:, 2], [0, 0, -1])
    real = cfg.T_camL_camR
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(np.array(real.rotation)).as_rotvec()))
    assert 0.05 < angle < 3.0 and 0.0 < np.linalg.norm(np.array(real.translation) - [0.070, 0, 0]) < 0.01
    assert SceneConfig().T_camL_camR == real, "the same station every run (seeded)"
    assert SceneConfig(mounting=MountingErrors(seed=1)).T_camL_camR != real, "another seed, another station"
    ideal = SceneConfig(mounting=MountingErrors.none())
    assert np.array_equal(np.array(ideal.T_camL_camR.translation), np.array(cfg.T_drawnL_drawnR.translation))
    assert ideal.T_world_camL == ideal.T_world_drawnL


def test_target_is_the_only_blob_in_both_images(default_scene):
    scene, cams = default_scene
    scene.set_target(np.array(scene.cfg.target_start_mm) / 1000.0)
    for name in CAMERA_NAMES:
        areas = _blobs(cams.gray(name))
        assert len(areas) == 1, f"{name}: blobs {areas}"
        assert areas[0] > tol.TARGET_MIN_AREA_PX


@pytest.mark.parametrize("depth", [1.1, 1.5, 2.0])
def test_target_area_exceeds_the_threshold(default_scene, depth):
    scene, cams = default_scene
    cfg = scene.cfg
    # the worst place is the corner of the thesis's workspace box, where the ball is seen obliquely
    for xy in ((0.0, 0.0), (-0.3, 0.3), (0.28, -0.38)):
        p = np.array([*xy, depth])
        scene.set_target(p)
        for name in CAMERA_NAMES:
            areas = _blobs(cams.gray(name))
            assert len(areas) == 1 and areas[0] > tol.TARGET_MIN_AREA_PX, (name, p, areas)
    # and on the axis the area is the disc the pinhole predicts, within 2 %
    scene.set_target(np.array([0.0, 0.0, depth]))
    r_px = cfg.optics.f_px * cfg.target_diameter_mm / 2000.0 / depth
    assert abs(_blobs(cams.gray(CAMERA_NAMES[0]))[0] / (math.pi * r_px**2) - 1.0) < 0.02


def test_rendered_centroid_is_the_projected_centre(default_scene):
    """The camera intrinsics in pixels are those the scene states (a coarse check; issue 5 tightens it)."""
    scene, cams = default_scene
    K = scene.cfg.optics.K
    p = np.array([0.12, -0.08, 1.6])
    scene.set_target(p)
    ys, xs = np.nonzero(cams.gray(CAMERA_NAMES[0]) > tol.GREY_THRESHOLD)
    uv = (K @ p)[:2] / p[2]
    assert np.hypot(xs.mean() - uv[0], ys.mean() - uv[1]) < 1.0
    # the right camera sees the same point shifted by the disparity f B / Z
    ys, xs = np.nonzero(cams.gray(CAMERA_NAMES[1]) > tol.GREY_THRESHOLD)
    disparity = K[0, 0] * scene.cfg.baseline_mm / 1000.0 / p[2]
    assert abs(xs.mean() - (uv[0] - disparity)) < 1.0


def test_robot_is_not_visible_at_the_default_offset(default_scene):
    scene, cams = default_scene
    robot = scene.robot_geom_ids()
    for name in CAMERA_NAMES:
        assert not np.isin(cams.segmentation(name), robot).any()


def test_robot_is_visible_with_the_arc_over_it():
    """The same probe does see the robot when the station stands over it (the test above can fail)."""
    scene = Scene.build(SceneConfig(mounting=DRAWN, station_offset_mm=(0, 0, 0), optics=C270Optics().at_width(320)))
    with MujocoCameras(scene) as cams:
        seen = np.isin(cams.segmentation(CAMERA_NAMES[0]), scene.robot_geom_ids()).sum()
        assert seen > 1000
        assert len(_blobs(cams.gray(CAMERA_NAMES[0]))) >= 1


def test_distractor_gives_a_second_blob():
    cfg = SceneConfig(mounting=DRAWN, optics=C270Optics().at_width(640), distractors=(Distractor((200.0, -150.0, 1600.0)),))
    scene = Scene.build(cfg)
    with MujocoCameras(scene) as cams:
        assert len(_blobs(cams.gray(CAMERA_NAMES[0]))) == 2


def test_compiled_xml_reloads_and_steps_without_warnings(default_scene):
    scene, _ = default_scene
    model = mujoco.MjModel.from_xml_string(scene.to_xml())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("pHome").id)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert mujoco_warnings(data) == {}
    assert np.max(np.abs(data.qpos - model.key("pHome").qpos)) < 1e-6, "the servos hold pHome"
    names = [model.geom(i).name for i in range(model.ngeom)] + [model.body(i).name for i in range(1, model.nbody)]
    assert all(names), "every geom and body is named"
    assert model.site(WOBJ_SITE).id >= 0


def test_wobj_site_is_the_work_object(default_scene):
    scene, _ = default_scene
    T = thesis_wobj_camera().T_base_obj
    assert np.allclose(scene.data.site(WOBJ_SITE).xpos, T.translation)
    assert np.allclose(scene.data.site(WOBJ_SITE).xmat.reshape(3, 3), T.rotation)


def test_geometry_options_move_the_cameras():
    cfg = SceneConfig(mounting=DRAWN, arc_height_mm=2500, baseline_mm=150, toe_in_deg=5)
    assert math.isclose(cfg.T_world_camL.translation[2], 2.5)
    d = np.array(cfg.T_world_camR.translation - cfg.T_world_camL.translation)
    assert math.isclose(np.linalg.norm(d), 0.150)
    # the optical axes converge: the angle between them is twice the toe-in
    zl, zr = np.array(cfg.T_world_camL.rotation)[:, 2], np.array(cfg.T_world_camR.rotation)[:, 2]
    assert math.isclose(math.degrees(math.acos(zl @ zr)), 10.0, rel_tol=1e-9)
    assert np.allclose(cfg.wobj_camera().T_base_obj.homogeneous, cfg.T_world_camL.homogeneous - np.pad(
        np.array(cfg.station_offset_mm)[:, None] / 1000, ((0, 1), (3, 0))))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"baseline_mm": -5}, "baseline_mm"),
        ({"arc_height_mm": float("nan")}, "arc_height_mm"),
        ({"station_offset_mm": (0, 0)}, "station_offset_mm"),
        ({"toe_in_deg": 60}, "toe_in_deg"),
        ({"wobj_literal": "[FALSE,TRUE"}, "RAPID literal"),
    ],
)
def test_bad_scene_settings_are_named(kwargs, message):
    with pytest.raises(Exception, match=message):
        SceneConfig(mounting=DRAWN, **kwargs)


def test_bad_optics_suggest_the_valid_names():
    with pytest.raises(ConfigError, match="did you mean 'diagonal'"):
        C270Optics(fov_reading="diagonl")


def test_fov_readings():
    assert math.isclose(C270Optics().f_px, 800 / math.tan(math.radians(30)))
    assert math.isclose(C270Optics(fov_reading="horizontal").f_px, 640 / math.tan(math.radians(30)))
    assert math.isclose(C270Optics().at_width(320).f_px * 4, C270Optics().f_px)
