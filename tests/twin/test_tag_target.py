"""The pose target in the MuJoCo world (issue 26): an AprilTag 36h11 plate rendered by the real renderer is found
by `cv2.aruco` where OpenCV projects the true corners, and posed by the stereo pair within a degree; a hand over a
corner hides it; its configuration errors are one line."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.tolerances import TAG_CORNER_PX, TAG_FACE_ON_DEG, TAG_POSITION_MM, TAG_ROTATION_DEG
from twin.errors import ConfigError
from twin.station.config import SceneConfig, TagTarget
from twin.station.lens import LensModel
from twin.station.mounting import MountingErrors
from twin.station.orientation import FACE_UP, occluder_pose
from twin.world.cameras import C270Rig
from twin.world.scene import Scene
from vision.markers import MarkerDetector, geodesic_deg, stereo_pose

import cv2

def _rig(tag: TagTarget, occluder: bool = False):
    cfg = SceneConfig(target="tag", tag=tag, mounting=MountingErrors.none(), occluder=occluder)  # 1280 x 960
    scene = Scene.build(cfg)
    lenses = {n: LensModel.ideal() for n in ("cam_left", "cam_right")}
    return scene, C270Rig(scene, lenses=lenses)


def _tilted(tilt_deg: float, axis_deg: float) -> Rotation:
    a = np.radians(axis_deg)
    return Rotation.from_rotvec(np.radians(tilt_deg) * np.array([np.cos(a), np.sin(a), 0.0])) * FACE_UP


@pytest.mark.parametrize("family, size, cases", [
    ("apriltag_36h11", 150.0, [(0, 0, 1500), (20, 0, 1300), (35, 60, 1700), (45, 200, 1800), (10, 90, 1100)]),
    ("apriltag_36h11", 100.0, [(25, 300, 1400), (40, 150, 1200)]),
    ("aruco_6x6_250", 150.0, [(30, 20, 1500)]),
    ("charuco_5x5_100", 250.0, [(0, 0, 1500), (25, 0, 1400), (40, 120, 1700)]),
])
def test_a_rendered_tag_is_where_opencv_projects_it_and_posed_by_the_pair(family, size, cases):
    tag = TagTarget(family=family, size_mm=size, margin_mm=20.0)
    scene, rig = _rig(tag)
    with rig:
        true = rig.true_rig("mm")
        spec = tag.spec()
        det = MarkerDetector(spec)
        for tilt, axis, depth in cases:
            R = _tilted(tilt, axis).as_matrix()
            p = np.array([-120.0, 90.0, float(depth)])
            scene.set_target_pose(p / 1000.0, R)
            left, right = rig.image("cam_left", 0.0), rig.image("cam_right", 0.1)
            cl, cr = det.corners(left), det.corners(right)
            assert cl is not None and cr is not None, f"tag {size:g} mm at tilt {tilt}, depth {depth}: not found"
            obj = getattr(cl, "object_points", None)
            obj = spec.object_points() if obj is None else obj  # a board's: the corners it found
            want, _ = cv2.projectPoints(obj, cv2.Rodrigues(R)[0], p, true.left.K, true.left.dist)
            off = np.abs(cl - want.reshape(-1, 2)).max()
            assert off < TAG_CORNER_PX, f"corners {off:.2f} px from OpenCV's projection of the truth"
            pose = stereo_pose(cl, cr, true, spec)
            assert pose.cameras == 2 and pose.state in ("ok", "ambiguous")
            err = geodesic_deg(pose.R, R)
            assert err < (TAG_FACE_ON_DEG if tilt < 8 else TAG_ROTATION_DEG), f"tilt {tilt}, depth {depth}: rotation off by {err:.2f} deg"
            assert np.linalg.norm(pose.t - p) < TAG_POSITION_MM, f"position off by {pose.t - p} mm"


def test_a_hand_over_a_corner_hides_the_tag():
    tag = TagTarget()
    scene, rig = _rig(tag, occluder=True)
    with rig:
        det = MarkerDetector(tag.spec())
        R = _tilted(20, 0)
        p = np.array([-100.0, 80.0, 1500.0]) / 1000.0
        scene.set_target_pose(p, R.as_matrix())
        scene.set_occluder(None)
        assert det.corners(rig.image("cam_left", 0.0)) is not None
        scene.set_occluder(*occluder_pose(R, p, tag.size_mm))
        assert det.corners(rig.image("cam_left", 0.1)) is None, "a corner under the hand: the tag is not found"


@pytest.mark.parametrize("kw, says", [
    ({"family": "qr"}, "marker family 'qr': one of apriltag_36h11"),
    ({"tag_id": 5000}, "tag id 5000 is not in apriltag_36h11"),
    ({"margin_mm": 1.0}, "margin_mm must be in [18.8, 500]"),
])
def test_a_bad_tag_is_one_line(kw, says):
    with pytest.raises(ConfigError) as exc:
        TagTarget(**kw)
    assert says in str(exc.value) and "\n" not in str(exc.value)


def test_the_scene_refuses_an_occluder_without_a_tag():
    with pytest.raises(ConfigError, match="occluder covers part of a tag"):
        SceneConfig(occluder=True)


def test_the_operators_orientation_names_are_the_orientations():
    """A scenario is read without scipy: its orientation names are listed beside the rotations, and stay equal."""
    from twin.station.operator import ORIENTATION_NAMES, OperatorSettings
    from twin.station.orientation import ORIENTATIONS

    assert tuple(ORIENTATIONS) == ORIENTATION_NAMES
    with pytest.raises(ConfigError, match="did you mean 'wobble'"):
        OperatorSettings("hold", orientation="wobbel")
