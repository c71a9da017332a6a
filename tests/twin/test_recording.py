"""Issue 17: what the recording holds, read back by Rerun's own reader (`rerun.chunk.RrdReader`: the entities,
their archetypes and rows, and the values), checked against independent sources: MuJoCo's model
for the cameras' poses and intrinsics, the run's samples.csv and metrics.json for the trails, the frames and
the states.

The robot drawn per link from its MJCF geoms and posed per sample; the arc's fixed geoms; both cameras'
pinholes at their true poses with the true intrinsics; the images with the blob, the band of rows searched,
the centroid and the true target through the calibration; the thesis's printed states; trails in segments;
joint speeds with their limits; the vision state as a categorical lane; frames sent, received and skipped;
the latency timeline, one lane per stage with a point for every frame.
"""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest

from tests.twin.rrd import RERUN, entities, rows_by_archetype, values
from twin.experiment.metrics import STAGES
from twin.experiment.record import TRAIL_SEGMENT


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
    rows = rows_by_archetype(out / "run.rrd")
    return sc, m, entities(rows), rows, out, values(out / "run.rrd")


def _mat(flat) -> np.ndarray:
    """Rerun's 3 x 3 matrices are stored column-major."""
    return np.asarray(flat, dtype=float).reshape(3, 3).T


def test_the_robot_is_drawn_per_link_from_its_geoms(recording):
    sc, _, entities, rows, _, _ = recording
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


def test_the_cameras_are_at_their_true_poses_with_the_true_intrinsics(recording):
    """Against MuJoCo's own cameras (the ones that rendered the images): pose from ``cam_xpos``/``cam_xmat``
    (MuJoCo looks down -z with y up; the pinhole's camera frame looks down +z with y down), focal length from
    ``cam_fovy`` and the image's height, principal point the image's centre plus the lens's offset."""
    import mujoco

    from twin.station.lens import LensModel
    from twin.world.scene import Scene

    sc, _, _, _, _, v = recording
    scene = Scene.build(sc.scene)
    m, d = scene.model, scene.data
    mujoco.mj_kinematics(m, d)
    mujoco.mj_camlight(m, d)
    W, H = sc.scene.optics.width_px, sc.scene.optics.height_px
    k = 0.5  # the recording's image scale
    for name in ("cam_left", "cam_right"):
        cid = m.camera(name).id
        R_cv = d.cam_xmat[cid].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        pose = v[f"/station/{name}"]
        np.testing.assert_allclose(pose["Transform3D:translation"][0][1][0], d.cam_xpos[cid], atol=1e-6)
        np.testing.assert_allclose(_mat(pose["Transform3D:mat3x3"][0][1][0]), R_cv, atol=1e-6)
        f = (H / 2) / np.tan(np.radians(m.cam_fovy[cid]) / 2)
        lens = LensModel.webcam(name)
        cx, cy = (W - 1) / 2 + lens.cc_offset_px[0], (H - 1) / 2 + lens.cc_offset_px[1]
        K = _mat(v[f"/station/{name}/image"]["Pinhole:image_from_camera"][0][1][0])
        np.testing.assert_allclose(K, [[f * k, 0, (cx + 0.5) * k], [0, f * k, (cy + 0.5) * k], [0, 0, 1]], rtol=1e-6)
        assert v[f"/station/{name}/image"]["Pinhole:resolution"][0][1][0] == [W * k, H * k]
    # the mounting errors are in the poses: the two cameras are not the drawing's parallel pair
    Rl = _mat(v["/station/cam_left"]["Transform3D:mat3x3"][0][1][0])
    Rr = _mat(v["/station/cam_right"]["Transform3D:mat3x3"][0][1][0])
    assert np.degrees(np.arccos(np.clip((np.trace(Rl.T @ Rr) - 1) / 2, -1, 1))) > 0.01


def test_images_overlays_and_the_thesis_log(recording):
    from twin.experiment.loop import _vision_settings

    sc, m, entities, rows, _, v = recording
    band_rows = _vision_settings(sc).detection.band_rows  # the thesis's +-4 at 1280 px, scaled with the width
    n_cycles = m["vision"]["cycles"]
    for cam in ("cam_left", "cam_right"):
        assert {"Pinhole", "EncodedImage"} <= entities[f"/station/{cam}/image"]
        assert rows[f"/station/{cam}/image", "EncodedImage"] == n_cycles + 1  # a picture per cycle (+ the static type)
        assert "Points2D" in entities[f"/station/{cam}/image/centroid"]
        assert "Points2D" in entities[f"/station/{cam}/image/true_target"]
    assert "Boxes2D" in entities["/station/cam_left/image/blob"]  # the detected blob
    band = [b for _, b in v["/station/cam_right/image/band"]["Boxes2D:half_sizes"] if b]
    assert band and all(abs(b[0][1] * 2 - (2 * band_rows + 1) * 0.5) < 1e-6 for b in band)  # at half scale
    # with the true calibration, the true target's reprojection sits on the detected centroid (a pixel or so)
    cen = {t: p[0] for t, p in v["/station/cam_left/image/centroid"]["Points2D:positions"] if p}
    tru = {t: p[0] for t, p in v["/station/cam_left/image/true_target"]["Points2D:positions"] if p}
    both = sorted(set(cen) & set(tru))
    assert len(both) > 5
    assert np.median([np.hypot(*np.subtract(cen[t], tru[t])) for t in both]) < 1.0
    texts = [t[0] for _, t in v["/log/thesis"]["TextLog:text"]]
    assert len(texts) == n_cycles and texts[0]  # what the MATLAB prints, every cycle


def test_trails_in_segments_follow_the_samples(recording):
    """The TCP's trail, in segments that join, is the TCP of samples.csv (there in Wobj_camera, mm) taken to the
    robot's base through the recorded work object."""
    _, _, _, _, out, v = recording
    segs = sorted(p for p in v if p.startswith("/world/tcp_path/"))
    assert len(segs) >= 2
    strips = [[np.asarray(s[0]) for _, s in v[p]["LineStrips3D:strips"]] for p in segs]
    for a, b in zip(strips, strips[1:]):
        np.testing.assert_allclose(a[-1][-1], b[-1][0], atol=1e-6)  # no gap between segments
        assert len(a[-1]) <= TRAIL_SEGMENT + 1
    trail = np.concatenate([strips[0][-1]] + [s[-1][1:] for s in strips[1:]])
    times = [t for p in segs for t, _ in v[p]["LineStrips3D:strips"]]
    T = v["/world/wobj_camera"]
    R, p0 = _mat(T["Transform3D:mat3x3"][0][1][0]), np.asarray(T["Transform3D:translation"][0][1][0])
    with open(out / "samples.csv") as fh:
        samples = {round(float(r["t_s"]), 3): [float(r[f"tcp_{a}_mm"]) for a in "xyz"] for r in csv.DictReader(fh)}
    expected = np.array([R @ (np.asarray(samples[round(t, 3)]) / 1000.0) + p0 for t in times])
    assert len(trail) == len(expected)
    np.testing.assert_allclose(trail, expected, atol=1e-5)  # float32 in the recording


def test_the_tracking_error_is_the_metrics_one(recording):
    """The plotted error is the error of displacements since the movement start (metrics.json's), computed
    here again from samples.csv at the recorded times; its RMS over them is near the metrics' RMS."""
    _, m, _, _, out, v = recording
    with open(out / "samples.csv") as fh:
        rows = [{k: float(x) for k, x in r.items()} for r in csv.DictReader(fh)]
    t = np.array([r["t_s"] for r in rows])
    tcp = np.array([[r[f"tcp_{a}_mm"] for a in "xyz"] for r in rows])
    target = np.array([[r[f"target_{a}_mm"] for a in "xyz"] for r in rows])
    i0 = int(np.searchsorted(t, m["movement_start_s"]))
    err = (tcp - tcp[i0]) - (target - target[i0])
    for k, axis in enumerate("xyz"):
        got = v[f"/plots/error/{axis}_mm"]["Scalars:scalars"]
        assert got and min(tt for tt, _ in got) >= m["movement_start_s"]
        idx = np.searchsorted(t, [tt - 1e-9 for tt, _ in got])
        np.testing.assert_allclose([x[0] for _, x in got], err[idx, k], atol=1e-3)  # samples.csv has 4 decimals
    norm = [x[0] for _, x in v["/plots/error/norm_mm"]["Scalars:scalars"]]
    assert abs(np.sqrt(np.mean(np.square(norm))) - m["tracking_mm"]["rms"]) < 0.2 * m["tracking_mm"]["rms"] + 1.0


def test_state_lane_frames_and_joint_speeds(recording):
    _, m, entities, rows, _, v = recording
    changes = [s[0] for _, s in v["/vision/state"]["StateChange:state"]]
    assert changes[0] == "waiting for start"
    assert all(a != b for a, b in zip(changes, changes[1:]))  # a span per state: changes only
    assert set(changes) == {k for k, n in m["vision"]["states"].items() if n}
    assert v["/vision/state"]["StateConfiguration:values"]  # the lane's colours
    last = {name: v[f"/plots/frames/{name}"]["Scalars:scalars"][-1][1][0]
            for name in ("sent", "received", "skipped_by_the_controller", "cycles_without_a_frame")}
    assert last["sent"] == m["frames"]["sent"]
    assert last["received"] == m["frames"]["received"]
    assert last["skipped_by_the_controller"] == 0
    assert last["sent"] + last["cycles_without_a_frame"] == m["vision"]["cycles"]
    for j in range(1, 7):
        assert "Scalars" in entities[f"/plots/joints/speed_{j}_rad_s"] and "SeriesLines" in entities[f"/plots/joints/limit_{j}_rad_s"]


def test_the_latency_timeline_has_a_point_per_frame_and_stage(recording):
    _, m, entities, rows, out, v = recording
    n_frames = m["latency"]["frames"]
    assert (out / "latency.csv").read_text().count("\n") == n_frames + 1
    with open(out / "latency.csv") as fh:
        table = list(csv.DictReader(fh))
    for i, stage in enumerate(STAGES):
        path = f"/lanes/latency/{i:02d}_{stage.replace(' ', '_')}"
        assert "SeriesPoints" in entities[path]
        assert rows[path, "Scalars"] == n_frames, stage  # a point for every frame
        times = [t for t, _ in v[path]["Scalars:scalars"]]
        np.testing.assert_allclose(times, sorted(float(r[f"{stage.replace(' ', '_')}_s"]) for r in table), atol=1e-6)


def test_a_recording_that_cannot_be_written_is_one_line(tmp_path):
    """The writer's process failing (here: its file cannot be made) is reported in one line with its reason;
    a run.rrd that is a folder or a link is refused before the run starts."""
    import subprocess
    import sys

    from twin.errors import TwinError
    from twin.experiment.rrd_writer import SPEC, RrdWriter

    w = RrdWriter(tmp_path / "missing" / "run.rrd", "x")
    w.log("a", SPEC.Points3D([[0, 0, 0]]), static=True)
    with pytest.raises(TwinError, match=r"the recording's writer ended \(exit 1\): .*(No such file|os error 2)"):
        w.flush()
        w.close()
    for make in (lambda p: p.mkdir(), lambda p: p.symlink_to(tmp_path)):
        out = tmp_path / f"out{make.__code__.co_firstlineno}{id(make)}"
        out.mkdir()
        make(out / "run.rrd")
        r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--seconds", "1", "--width", "160", "--calibration", "truth",
                            "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "run.rrd is not a regular file" in r.stderr
        assert not (out / "metrics.json").exists()
