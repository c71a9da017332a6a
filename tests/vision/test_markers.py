"""The pose target's detection (issue 26, first step): an AprilTag drawn into two C270-like images by its exact
homography (OpenCV's own projection: an oracle independent of the detector), found by `ArucoDetector`, its pose
by IPPE per camera and the stereo pair's joint refinement, against the pose it was drawn at."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision.camera import BouguetCamera, StereoRig
from vision.markers import MarkerDetector, MarkerError, MarkerSpec, geodesic_deg, stereo_pose

W, H = 1280, 960
CAM = BouguetCamera((1386.0, 1386.0), (640.0, 480.0), image_size=(W, H))  # the rig's optics (reference)
RIG = StereoRig(CAM, CAM, (0.0, 0.0, 0.0), (-70.0, 0.0, 0.0))  # the thesis's 70 mm baseline


def draw(spec: MarkerSpec, R: np.ndarray, t: np.ndarray, cam: BouguetCamera, side_px: int = 400) -> np.ndarray:
    """The tag at pose (R, t) (marker -> camera, mm) in a grey image, by the plane's homography."""
    tag = spec.image(side_px)
    b = (tag.shape[0] - side_px) // 2
    s = spec.size_mm / side_px
    A = np.array([[s, 0.0, -(b + side_px / 2) * s], [0.0, -s, (b + side_px / 2) * s], [0.0, 0.0, 1.0]])
    Hm = cam.K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
    img = cv2.warpPerspective(tag, Hm, (W, H), flags=cv2.INTER_AREA, borderValue=128)
    return img


def facing(tilt_deg: float, axis_deg: float) -> np.ndarray:
    """The marker facing the camera, tilted by ``tilt_deg`` about an in-plane axis at ``axis_deg``."""
    R0 = cv2.Rodrigues(np.array([np.pi, 0.0, 0.0]))[0]  # its z toward the camera, its y up in the image
    a = np.radians(axis_deg)
    return R0 @ cv2.Rodrigues(np.radians(tilt_deg) * np.array([np.cos(a), np.sin(a), 0.0]))[0]


@pytest.mark.parametrize("tilt, axis, depth, size", [
    (20, 0, 1500, 150), (35, 60, 1800, 150), (45, 200, 2000, 150), (15, 120, 1100, 100), (30, 300, 2000, 100),
])
def test_a_tilted_tag_is_found_and_posed_within_a_degree(tilt, axis, depth, size):
    spec = MarkerSpec(size_mm=float(size))
    R = facing(tilt, axis)
    t_l = np.array([60.0, -40.0, float(depth)])
    det = MarkerDetector(spec)
    cl = det.corners(draw(spec, R, t_l, CAM))
    R_r, t_r = RIG.R @ R, RIG.to_right(t_l)
    cr = det.corners(draw(spec, R_r, t_r, CAM))
    assert cl is not None and cr is not None
    p = stereo_pose(cl, cr, RIG, spec)
    assert p.state == "ok" and p.cameras == 2
    assert geodesic_deg(p.R, R) < 1.0, f"rotation off by {geodesic_deg(p.R, R):.2f} deg"
    assert np.linalg.norm(p.t - t_l) < 15.0, f"translation off by {p.t - t_l} mm"
    assert p.error_px < 1.0


def test_one_camera_alone_gives_a_pose_too():
    spec = MarkerSpec()
    R, t = facing(30, 45), np.array([0.0, 0.0, 1600.0])
    cl = MarkerDetector(spec).corners(draw(spec, R, t, CAM))
    p = stereo_pose(cl, None, RIG, spec)
    assert p.cameras == 1 and p.state in ("ok", "ambiguous")
    assert geodesic_deg(p.R, R) < 2.0 or any(geodesic_deg(a[0], R) < 2.0 for a in p.alternatives)


def test_face_on_the_previous_pose_breaks_the_tie():
    """Face-on at 2 m, the rig's worst case for a planar marker: the true pose is the answer or, when two fit,
    the state says so and the previous pose chooses."""
    spec = MarkerSpec(size_mm=150.0)
    R, t = facing(2, 0), np.array([0.0, 0.0, 2000.0])
    det = MarkerDetector(spec)
    cl = det.corners(draw(spec, R, t, CAM))
    cr = det.corners(draw(spec, RIG.R @ R, RIG.to_right(t), CAM))
    p = stereo_pose(cl, cr, RIG, spec)
    assert p.state in ("ok", "ambiguous")
    if p.state == "ambiguous":
        q = stereo_pose(cl, cr, RIG, spec, previous=type(p)("ok", R, t))
        assert geodesic_deg(q.R, R) < 3.0
    else:
        assert geodesic_deg(p.R, R) < 3.0


def test_no_tag_is_lost_not_an_error():
    spec = MarkerSpec()
    blank = np.full((H, W), 128, np.uint8)
    det = MarkerDetector(spec)
    assert det.corners(blank) is None
    assert stereo_pose(None, None, RIG, spec).state == "lost"


@pytest.mark.parametrize("kw, what", [({"family": "qr"}, "marker family"), ({"refine": "magic"}, "refinement"),
                                      ({"size_mm": 0.0}, "marker size"), ({"tag_id": 100000}, "tag id")])
def test_a_bad_marker_specification_is_one_line(kw, what):
    with pytest.raises(MarkerError, match=what):
        MarkerSpec(**kw)


def test_the_window_around_the_last_corners_finds_what_the_whole_image_does():
    spec = MarkerSpec()
    det = MarkerDetector(spec)
    img = draw(spec, facing(25, 30), np.array([-150.0, 100.0, 1500.0]), CAM)
    whole = det.corners(img)
    near = det.corners(img, whole + 3.0)  # the last pair's corners, a few pixels off
    assert np.abs(near - whole).max() < 0.05
    far = det.corners(img, np.array([[50.0, 50.0], [60.0, 50.0], [60.0, 60.0], [50.0, 60.0]]))  # not there
    assert far is not None and np.abs(far - whole).max() < 0.05, "not in the window: the whole image is searched"


def test_a_charuco_board_is_posed_from_every_corner_it_shows():
    spec = MarkerSpec(family="charuco_5x5_100", size_mm=250.0)
    det = MarkerDetector(spec)
    for tilt, axis, depth in ((0, 0, 1500), (30, 70, 1700)):
        R, t_l = facing(tilt, axis), np.array([-80.0, 40.0, float(depth)])
        cl = det.corners(draw(spec, R, t_l, CAM))
        cr = det.corners(draw(spec, RIG.R @ R, RIG.to_right(t_l), CAM))
        assert cl is not None and len(cl) == (spec.board_squares - 1) ** 2 == len(cl.object_points)
        p = stereo_pose(cl, cr, RIG, spec)
        assert geodesic_deg(p.R, R) < 1.5 and np.linalg.norm(p.t - t_l) < 5.0, (geodesic_deg(p.R, R), p.t - t_l)
    with pytest.raises(MarkerError, match="board_squares 2"):
        MarkerSpec(family="charuco_5x5_100", board_squares=2)
