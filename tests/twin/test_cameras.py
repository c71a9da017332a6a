"""Rendered C270 cameras against their own ground truth: centroids, distortion, borders, capture timing."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tests import tolerances as tol
from twin.world.cameras import C270Rig
from twin.station.lens import CaptureSettings, LensModel
from twin.station.truth import sphere_image_centroid, sphere_silhouette
from twin.errors import RenderError
from twin.station.optics import C270Optics
from twin.station.config import Distractor, SceneConfig
from twin.world.scene import Scene
from twin.station.mounting import MountingErrors

#: These tests check the cameras and the scene as drawn; the mounting errors are tested on their own.
DRAWN = MountingErrors.none()

# target positions (left-camera frame, m) spread over the image and the working depth
SPREAD = [(0.0, 0.0, 1.5), (0.3, 0.25, 1.3), (-0.35, -0.3, 1.9), (0.4, -0.28, 1.6), (-0.3, 0.22, 1.1), (0.05, -0.1, 2.0)]


def blob_centroid(img: np.ndarray) -> np.ndarray:
    n, _, stats, cents = cv2.connectedComponentsWithStats((img > 0.6 * 255).astype(np.uint8), connectivity=8)
    assert n >= 2, "no blob"
    return cents[1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))]


@pytest.fixture(scope="module")
def full_res():
    scene = Scene.build(SceneConfig(mounting=DRAWN))
    rig = C270Rig(scene)
    yield scene, rig
    rig.close()


def test_rendered_centroid_is_the_centroid_of_the_spheres_image(full_res, record_property):
    scene, rig = full_res
    cam = rig.left.bouguet
    worst, bias = 0.0, 0.0
    for p in SPREAD:
        p = np.array(p)
        scene.set_target(p)
        c = blob_centroid(rig.image("cam_left", 0.0))
        geometric = sphere_image_centroid(cam, p, scene.cfg.target_diameter_mm / 2000.0)
        centre = cam.project(p.reshape(3, 1)).ravel()
        worst = max(worst, float(np.linalg.norm(c - geometric)))
        b = geometric - centre
        bias = max(bias, float(np.linalg.norm(b)))
        # the perspective bias points away from the principal point
        if np.linalg.norm(centre - cam.cc) > 100:
            assert b @ (centre - np.array(cam.cc)) > 0
    record_property("render_vs_silhouette_worst_px", worst)
    record_property("perspective_bias_max_px", bias)
    assert worst < tol.CENTROID_VS_SILHOUETTE_PX
    assert 0.5 < bias < 1.5, "a 120 mm ball at 1.1 m near the corner: its centroid is ~0.9 px off its centre"


def test_both_renderers_agree():
    scene = Scene.build(SceneConfig(mounting=DRAWN, optics=C270Optics().at_width(640)))
    with C270Rig(scene, renderer="mujoco") as a, C270Rig(scene, renderer="pyrender") as b:
        for p in SPREAD[:4]:
            scene.set_target(np.array(p))
            ca, cb = blob_centroid(a.image("cam_left", 0.0)), blob_centroid(b.image("cam_left", 0.0))
            assert np.linalg.norm(ca - cb) < tol.RENDERERS_AGREE_PX, (p, ca, cb)
            geometric = sphere_image_centroid(b.left.bouguet, np.array(p), 0.06)
            assert np.linalg.norm(cb - geometric) < tol.CENTROID_VS_SILHOUETTE_PX


def test_distorted_markers_land_where_opencv_projects_them():
    """80 mm self-luminous markers: MuJoCo point-samples pixel centres (no multisampling), which moves a
    ~1000 px disc's centroid by up to 0.1 px by aliasing alone (checked against an exact point-sampled
    oracle); at ~4000 px it stays under 0.05 px, leaving the 0.1 px bound to the distortion path."""
    markers = [(x, y, 1.6) for x in (-0.45, 0.0, 0.45) for y in (-0.32, 0.0, 0.32)]
    cfg = SceneConfig(mounting=DRAWN, distractors=tuple(Distractor((x * 1000, y * 1000, z * 1000), 80.0, marker=True) for x, y, z in markers))
    scene = Scene.build(cfg)
    scene.set_target(np.array([0.0, 0.0, -3.0]))
    with C270Rig(scene) as rig:
        img = rig.image("cam_left", 0.0)
        cam = rig.left.bouguet
        n, _, stats, cents = cv2.connectedComponentsWithStats((img > 153).astype(np.uint8))
        assert n - 1 == len(markers)
        # grey-level centroids (background subtracted): free of the binary mask's quantisation
        bg = float(np.median(img))
        w = np.clip(img.astype(float) - bg, 0, None)
        cents = np.array([[np.sum(w[y:y + h, x:x + ww] * np.arange(x, x + ww)[None, :]) / np.sum(w[y:y + h, x:x + ww]),
                           np.sum(w[y:y + h, x:x + ww] * np.arange(y, y + h)[:, None]) / np.sum(w[y:y + h, x:x + ww])]
                          for x, y, ww, h, _ in (stats[i] + np.array([-3, -3, 6, 6, 0]) for i in range(1, n))])
        cents = np.vstack([[np.nan, np.nan], cents])
        for p in markers:
            # the marker's outline through OpenCV's projection, and the centroid of that polygon
            outline = sphere_silhouette(cam, np.array(p), 0.04).T
            rays = np.column_stack([cv2.undistortPoints(outline.reshape(-1, 1, 2), cam.K, cam.dist,
                                                        criteria=(cv2.TERM_CRITERIA_COUNT, 100, 0)).reshape(-1, 2),
                                    np.ones(len(outline))])
            proj = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), cam.K, cam.dist)[0].reshape(-1, 2)
            assert np.max(np.abs(proj - outline)) < 1e-6, "our projection is OpenCV's"
            x, y = proj[:, 0], proj[:, 1]
            x2, y2 = np.roll(x, -1), np.roll(y, -1)
            cr = x * y2 - x2 * y
            expected = np.array([((x + x2) * cr).sum(), ((y + y2) * cr).sum()]) / (3.0 * cr.sum())
            got = cents[1:][np.argmin(np.linalg.norm(cents[1:] - expected, axis=1))]
            assert np.linalg.norm(got - expected) < tol.MARKER_PX, (p, got, expected)


def test_no_black_border_and_a_visible_barrel(full_res):
    scene, rig = full_res
    scene.set_target(np.array([0.0, 0.0, -3.0]))
    img = rig.left.render_gray()  # before the response (the thesis's settings take the floor to black)
    assert img.min() > 0, "every output pixel has a source in the oversized render"
    assert rig.left.map_report.converged and rig.left.map_report.last_step < 1e-13
    W, H = rig.left.src_size
    assert W > 1280 and H > 960, "barrel distortion needs a wider pinhole image"


def test_gain_and_offset_are_the_thesis_settings(full_res):
    """The UVC response at brightness 53 / contrast 57: gain 57 / 32 about mid-grey, offset 53 - 128; the target's
    white saturates and the floor's grey goes to black."""
    scene, rig = full_res
    s = CaptureSettings()
    assert s.gain == pytest.approx(57 / 32) and s.offset == pytest.approx(53 - 128)
    scene.set_target(np.array([0.0, 0.0, 1.5]))
    raw = rig.left.render_gray()
    img = rig.image("cam_left", 0.0)
    expect = np.clip(np.rint((raw.astype(float) - 128) * s.gain + 128 + s.offset), 0, 255)
    assert np.abs(img.astype(float) - expect).max() <= 1
    assert img.max() == 255 and np.median(img) == 0 < np.median(raw)


def test_capture_skew_displaces_a_moving_target():
    scene = Scene.build(SceneConfig(mounting=DRAWN))
    speed = np.array([0.5, 0.0, 0.0])  # m/s along the left camera's x
    p0 = np.array([-0.1, 0.05, 1.5])
    target_at = lambda t: p0 + speed * t  # noqa: E731
    with C270Rig(scene, lenses={n: LensModel.ideal() for n in ("cam_left", "cam_right")}) as rig:
        frame = rig.capture(0.0, lambda t: scene.set_target(target_at(t)), target_at)
        assert frame.right.t - frame.left.t == pytest.approx(0.071)
        moving = blob_centroid(frame.right.image)
        scene.set_target(p0)
        still = blob_centroid(rig.image("cam_right", 0.0))
    expected_px = rig.right.bouguet.fc[0] * speed[0] * 0.071 / p0[2]
    assert abs((moving[0] - still[0]) - expected_px) < tol.SKEW_DISPLACEMENT_PX
    assert np.allclose(frame.right.p_camL_target, target_at(0.071))


def test_capture_rate_is_limited_to_30_fps():
    scene = Scene.build(SceneConfig(mounting=DRAWN, optics=C270Optics().at_width(320)))
    with C270Rig(scene) as rig:
        rig.capture(0.0, lambda t: None, lambda t: np.zeros(3))
        with pytest.raises(RenderError, match="at most 30 frames per second"):
            rig.capture(0.02, lambda t: None, lambda t: np.zeros(3))
        rig.capture(1 / 30, lambda t: None, lambda t: np.zeros(3))


def test_motion_blur_spreads_the_target():
    scene = Scene.build(SceneConfig(mounting=DRAWN, optics=C270Optics().at_width(640)))
    # the camera as it comes: the thesis's steep response would cut most of the smear away again
    settings = CaptureSettings.driver_defaults(exposure_s=0.03)
    with C270Rig(scene, settings=settings) as blurred, C270Rig(scene, settings=CaptureSettings.driver_defaults()) as sharp:
        move = lambda t: scene.set_target(np.array([2.0 * t, 0.0, 1.5]))  # noqa: E731
        a = blurred.image("cam_left", 0.0, move)
        move(0.0)
        b = sharp.image("cam_left", 0.0)
    width = lambda img: np.ptp(np.nonzero(img > 100)[1])  # noqa: E731
    assert width(a) > width(b) + 10, "a 2 m/s target smears over 60 mm in 30 ms"


@pytest.mark.parametrize("render", ["region", "full"])
def test_mujoco_imported_before_twin_without_a_gl_platform_is_one_line(render):
    """A program that imports mujoco before twin, with MUJOCO_GL unset and no display, has MuJoCo's GLFW: the rig's
    first image is a `RenderError` naming the cause and the remedy (GLFW would abort the process in native code)."""
    import os
    import subprocess
    import sys

    code = ("import mujoco\nimport twin\nfrom twin.world.scene import Scene\nfrom twin.world.cameras import C270Rig\n"
            "from twin.station.config import SceneConfig\nfrom twin.station.optics import C270Optics\n"
            "scene = Scene.build(SceneConfig(optics=C270Optics().at_width(320)))\n"
            "try:\n"
            f"    with C270Rig(scene, render={render!r}) as rig:\n"
            "        rig.image('cam_left', 0.0)\n"
            "except twin.RenderError as e:\n"
            "    print('ERROR', e)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    line = [x for x in r.stdout.splitlines() if x.startswith("ERROR")]
    assert len(line) == 1 and "MuJoCo chose GLFW" in line[0] and "import twin before mujoco" in line[0], r.stdout
