"""Issue 16, first part: region rendering (`twin.world.region`) against the full render, frame by frame.

Seeded random target paths (with the operator's hand, near and far depths, to the image borders) and a scene
with distractors: the thesis's binarised image is identical, grey levels differ by at most 1 on at most
0.1 % of the pixels but for edge pixels covered in one render and not the other (at most 1 in 100,000), and
the vision's detection (centroids, areas, outcome) is identical on every frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import scaled
from twin.station.config import Distractor, SceneConfig
from twin.station.optics import C270Optics
from twin.world.cameras import C270Rig
from twin.world.scene import Scene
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
    det_full = Detector(DetectionSettings(roi_margin_px=0))
    det_region = Detector(DetectionSettings(roi_margin_px=0))
    n = scaled(40)
    off_pixels, flipped, total = 0, 0, 0
    try:
        for p in _paths(rng, n, cfg.target_start_mm):
            scene.set_target(p / 1000.0)
            a = [full.cameras[c].render_gray() for c in full.cameras]
            b = [region.cameras[c].render_gray() for c in region.cameras]
            # the images the vision sees: gain and offset applied to the whole frame, and by region to what changed
            formed_a = [full._form(x) for x in a]
            formed_b = [region._form_changed(c, y, region.cameras[c].region.changed) for c, y in zip(region.cameras, b)]
            for x, y, fx, fy in zip(a, b, formed_a, formed_b):
                assert np.array_equal(fy, region._form(y)), "the image formed by region is not the one formed whole"
                assert np.array_equal(fx > THRESHOLD, fy > THRESHOLD), f"formed images binarise differently at {p}"
                d = np.abs(x.astype(int) - y.astype(int))
                off_pixels += int(np.count_nonzero(d))
                flipped += int(np.count_nonzero(d > 1))
                total += d.size
                assert np.array_equal(x > THRESHOLD, y > THRESHOLD), f"binarised images differ at target {p}"
            da, db = det_full.detect(*formed_a), det_region.detect(*formed_b)
            assert (da.outcome, da.xL, da.xR, da.left_area, da.right_area) == \
                (db.outcome, db.xL, db.xR, db.left_area, db.right_area), f"detection differs at target {p}"
        counts = region.render_counts()
    finally:
        full.close()
        region.close()
    assert off_pixels <= 0.001 * total
    assert flipped <= 1e-5 * total, f"{flipped} edge pixels of {total}"
    assert counts["region"] >= 0.25 * 2 * n, counts  # windows did part of the work (jumps need full frames)
    assert counts["fallback"] == 2  # the first frame of each camera


def _registered():
    from twin.experiment.scenario import REGISTRY

    return sorted(REGISTRY)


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
