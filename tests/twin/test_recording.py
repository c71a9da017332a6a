"""Issue 17, second part: what the recording holds, read back by Rerun's own reader (`rerun rrd print`).

The robot drawn per link from its MJCF geoms and posed per sample; the arc's fixed geoms; both cameras'
pinholes at their poses; the images with the blob, the band of rows searched, the centroid and the true
target through the calibration; the thesis's printed states; trails; joint speeds with their limits; the
vision state as one lane per state; the latency timeline, one lane per stage with a point for every frame.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import pytest

from twin.experiment.metrics import STAGES
from vision.filters import State

RERUN = Path(sys.executable).parent / "rerun"


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from twin.experiment.loop import run
    from twin.experiment.scenario import VisionSettings, scenario

    if not RERUN.exists():
        pytest.skip("the rerun command is not installed beside this interpreter")
    sc = scenario("thesis-demo")
    sc = sc.with_(duration_s=6.0, scene=replace(sc.scene, optics=sc.scene.optics.at_width(320)),
                  vision=VisionSettings(sc.vision.preset, "truth"))
    out = tmp_path_factory.mktemp("rec")
    m = run(sc, out, record=True, make_plots=False)
    p = subprocess.run([str(RERUN), "rrd", "print", str(out / "run.rrd")], capture_output=True, text=True, check=True)
    entities: dict[str, set[str]] = defaultdict(set)
    rows: dict[tuple[str, str], int] = defaultdict(int)
    for n, path, cols in re.findall(r"with (\d+) rows .*? - (/\S+) - data columns: \[([^\]]*)\]", p.stdout):
        archetypes = {c.split(":")[0] for c in cols.split()}
        entities[path].update(archetypes)
        for a in archetypes:
            rows[path, a] += int(n)
    return sc, m, entities, rows, out


def test_the_robot_is_drawn_per_link_from_its_geoms(recording):
    sc, _, entities, rows, _ = recording
    from twin.world.scene import Scene

    scene = Scene.build(sc.scene)
    m = scene.model
    for link in scene.robot.link_names:
        assert "Transform3D" in entities[f"/world/robot/{link}"], link
        assert rows[f"/world/robot/{link}", "Transform3D"] > 5  # posed per sample, not once
        geoms = [m.geom(g).name for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name == link]
        for g in geoms:
            shapes = entities[f"/world/robot/{link}/{g}"] & {"Boxes3D", "Cylinders3D", "Capsules3D", "Ellipsoids3D"}
            assert shapes, (link, g)
    for g in ("arc_post_left", "arc_post_right", "arc_beam"):
        assert "Boxes3D" in entities[f"/station/geoms/{g}"]


def test_cameras_images_and_lanes(recording):
    _, m, entities, rows, out = recording
    for cam in ("cam_left", "cam_right"):
        assert "Transform3D" in entities[f"/station/{cam}"]
        assert {"Pinhole", "EncodedImage"} <= entities[f"/station/{cam}/image"]
    assert "Boxes2D" in entities["/station/cam_left/image/blob"]  # the detected blob
    assert "Boxes2D" in entities["/station/cam_right/image/band"]  # the +-4 rows searched
    for cam in ("cam_left", "cam_right"):  # the centroid, and the true target through the calibration
        assert "Points2D" in entities[f"/station/{cam}/image/centroid"]
        assert "Points2D" in entities[f"/station/{cam}/image/true_target"]
    assert "TextLog" in entities["/log/thesis"]  # what the MATLAB prints
    assert "LineStrips3D" in entities["/world/target_path"] and "LineStrips3D" in entities["/world/tcp_path"]
    for j in range(1, 7):
        assert "Scalars" in entities[f"/plots/joints/speed_{j}_rad_s"] and "SeriesLines" in entities[f"/plots/joints/limit_{j}_rad_s"]
    for state in State:
        assert "SeriesPoints" in entities[f"/lanes/state/{state.value.replace(' ', '_')}"], state
    n_frames = m["latency"]["frames"]
    assert (out / "latency.csv").read_text().count("\n") == n_frames + 1
    for i, stage in enumerate(STAGES):
        path = f"/lanes/latency/{i:02d}_{stage.replace(' ', '_')}"
        assert "SeriesPoints" in entities[path]
        assert rows[path, "Scalars"] == n_frames, stage  # a point for every frame
