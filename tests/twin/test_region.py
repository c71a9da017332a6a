"""Issue 16: region rendering (`twin.world.region`) against the full render, frame by frame.

Seeded random target paths (with the operator's hand, near and far depths, to the image borders) and a scene
with distractors: every grey level of every image is the full render's, the images the vision sees (gain and
offset) are the full frame's, and the detection (centroids, areas, outcome; binary and grey-level weighted)
is identical on every frame. Every registered scenario's run by region has the full render's metrics.json.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import scaled
from twin.station.config import Distractor, SceneConfig
from twin.station.optics import C270Optics
from twin.world.cameras import C270Rig
from twin.world.scene import TARGET_GEOM, Scene
from vision.detect import DetectionSettings, Detector

THRESHOLD = 0.6 * 255


def _paths(rng, n, start):
    """A random walk of the target (mm, left-camera frame) with jumps to the borders and the depth limits."""
    p = np.array(start, float)
    out = []
    for k in range(n):
        if k % 7 == 6:
            p = np.array([rng.choice([-600, 600]), rng.uniform(-450, 450), rng.uniform(1000, 1950)])
        else:
            p = p + rng.normal(0, 20, 3)
        p[2] = np.clip(p[2], 900, 1950)
        out.append(p.copy())
    return out


@pytest.mark.parametrize("case", ["hand", "distractors"])
def test_region_render_equals_the_full_render(rng, case):
    cfg = SceneConfig(optics=C270Optics().at_width(640), operator_hand=(case == "hand"),
                      distractors=(Distractor((150.0, 100.0, 1700.0), 90.0),) if case == "distractors" else ())
    scene = Scene.build(cfg)
    full = C270Rig(scene, render="full")
    region = C270Rig(scene, render="region")
    detectors = {(mode, centroid): Detector(DetectionSettings(roi_margin_px=0, centroid=centroid))
                 for mode in ("full", "region") for centroid in ("binary", "weighted")}
    n = scaled(60)
    try:
        for p in _paths(rng, n, cfg.target_start_mm):
            scene.set_target(p / 1000.0)
            a = [full.cameras[c].render_gray() for c in full.cameras]
            b = [region.cameras[c].render_gray() for c in region.cameras]
            # the images the vision sees: gain and offset applied to the whole frame, and by region to what changed
            formed_a = [full._form(x) for x in a]
            formed_b = [region._form_changed(c, y, region.cameras[c].region.changed) for c, y in zip(region.cameras, b)]
            for x, y, fx, fy in zip(a, b, formed_a, formed_b):
                assert np.array_equal(x, y), f"{np.count_nonzero(x != y)} grey levels differ at target {p}"
                assert np.array_equal(fx, fy), f"the formed images differ at target {p}"
            for centroid in ("binary", "weighted"):
                da = detectors["full", centroid].detect(*formed_a)
                db = detectors["region", centroid].detect(*formed_b)
                assert (da.outcome, da.xL, da.xR, da.left_area, da.right_area) == \
                    (db.outcome, db.xL, db.xR, db.left_area, db.right_area), f"detection differs at target {p}"
        counts = region.render_counts()
        left_out = sum(cam.region.left_out for cam in region.cameras.values())
    finally:
        full.close()
        region.close()
    assert left_out > 0  # the windows' renders left out the moving geoms their boxes missed (the robot's links)
    assert counts["region"] >= 0.25 * 2 * n, counts  # windows did part of the work (jumps need full frames)
    assert counts["fallback"] == 2  # the first frame of each camera


def test_a_moving_geom_at_the_static_depth_is_rendered_whole(rng):
    """The composite decides by depth; a tie would be decided by the draw order, so that frame is whole."""
    from twin.world.region import RegionCache

    scene = Scene.build(SceneConfig(optics=C270Optics().at_width(320)))
    with C270Rig(scene, render="region") as rig:
        cache: RegionCache = rig.left.region
        rig.left.render_gray()
        bg_gray, bg_depth = cache._bg
        cache._bg = (bg_gray, np.zeros_like(bg_depth))  # everything static "in front": not a tie, static wins
        scene.set_target(np.array(SceneConfig().target_start_mm) / 1000.0 + 0.01)
        img = rig.left.render_gray()
        assert cache.counts["region"] == 1
        cache._bg = (bg_gray, bg_depth)
        truth = bg_depth.copy()
        scene.set_target(np.array(SceneConfig().target_start_mm) / 1000.0 + 0.02)
        x0, y0, x1, y1 = cache._box_now()
        _, depth = cache.window.render(scene.data, cache.cid, cache.sw, cache.sh, cache.f, cache.static,
                                            x0, y0, x1 - x0, y1 - y0)
        covered = np.nonzero(depth < 1.0)
        truth[y0 + covered[0][0], x0 + covered[1][0]] = depth[covered[0][0], covered[1][0]]
        cache._bg = (bg_gray, truth)
        before = cache.counts["fallback"]
        rig.left.render_gray()
        assert cache.counts["fallback"] == before + 1
    assert img is not None


def _registered():
    """Every registered scenario, of the pose target's the one that moves most (the occluding hand as well)."""
    from twin.experiment.scenario import REGISTRY

    return sorted(n for n in REGISTRY if not n.startswith("pose-") or n == "pose-occlusion")


@pytest.mark.parametrize("name", _registered())
def test_a_run_with_region_rendering_has_the_full_renders_metrics(tmp_path, name):
    """Every registered scenario (the operator's hand, distractors, grey objects, tremor, a fast operator):
    the whole run's metrics.json by region equals the full render's."""
    from dataclasses import replace

    from twin.experiment.loop import run
    from twin.experiment.scenario import VisionSettings, scenario

    sc = scenario(name)
    sc = sc.with_(duration_s=8.0, scene=replace(sc.scene, optics=sc.scene.optics.at_width(480)),
                  vision=VisionSettings(sc.vision.preset, "truth"))
    metrics = {}
    for mode in ("full", "region"):
        m = run(sc.with_(cameras=replace(sc.cameras, render=mode)), tmp_path / mode, record=False, make_plots=False)
        metrics[mode] = m
    timing = metrics["region"].pop("timing")
    metrics["full"].pop("timing")
    assert metrics["region"] == metrics["full"]
    assert timing["capture"]["render"] == "region" and timing["capture"]["region"] > 0


def test_a_light_changed_mid_run_re_renders_the_static_scene():
    """The static scene's image is rendered again when the lighting changes: the next frame is the full
    render's with the new light."""
    scene = Scene.build(SceneConfig(optics=C270Optics().at_width(320)))
    start = np.array(SceneConfig().target_start_mm) / 1000.0
    with C270Rig(scene, render="full") as full, C270Rig(scene, render="region") as region:
        for k, step in enumerate((0.0, 0.01, 0.02)):
            if k == 2:
                scene.model.light_diffuse[0] *= 0.5
            scene.set_target(start + step)
            assert np.array_equal(full.left.render_gray(), region.left.render_gray()), k
        assert region.left.region.counts["fallback"] == 2  # the first frame and the one after the light changed


@pytest.mark.parametrize("blocker", ["a transparent geom", "a light that casts shadows"])
def test_a_transparent_geom_or_a_shadow_renders_every_frame_whole(blocker):
    """A scene whose pixels depend on more than the nearest surface renders every frame whole — by the window's
    renderer at the frame's size, the backend's image pixel for pixel (the full mode's, as the vision sees it)."""
    scene = Scene.build(SceneConfig(optics=C270Optics().at_width(320)))
    if blocker == "a transparent geom":
        scene.model.geom_rgba[scene.model.geom("arc_beam").id, 3] = 0.5
    else:
        scene.model.light_castshadow[0] = True
    with C270Rig(scene, render="region") as rig, C270Rig(scene, render="full") as full:
        assert rig.left.region.blockers == [blocker]
        for step in (0.0, 0.01):
            scene.set_target(np.array(SceneConfig().target_start_mm) / 1000.0 + step)
            assert np.array_equal(rig.left.render_gray(), full.left.render_gray()), step
        assert rig.left.region.counts == {"region": 0, "full": 2, "fallback": 0}


def test_a_frame_where_nothing_moved_is_the_last_one_and_any_change_of_a_moving_geom_is_rendered():
    """A frame whose moving geoms stand where they stood, looking as they looked, is the last frame, unrendered;
    a moving geom that changes its colour, its size or its pose is rendered again: every frame is the full
    render's."""
    scene = Scene.build(SceneConfig(optics=C270Optics().at_width(320)))
    m = scene.model
    ball = m.geom(TARGET_GEOM).id
    start = np.array(SceneConfig().target_start_mm) / 1000.0

    def colour():
        m.geom_rgba[ball, :3] = 0.8

    def size():
        m.geom_size[ball, 0] *= 1.2

    changes = [None, None, colour, None, size, lambda: scene.set_target(start + 0.004)]
    with C270Rig(scene, render="full") as full, C270Rig(scene, render="region") as region:
        scene.set_target(start)
        rendered = []
        for k, change in enumerate(changes):
            if change is not None:
                change()
            assert np.array_equal(full.left.render_gray(), region.left.render_gray()), k
            rendered.append(region.left.region.changed != ())  # () : nothing in the image was rendered again
        assert rendered == [True, False, True, False, True, True]
