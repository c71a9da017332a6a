"""The closed loop with the pose target (issue 26): the tag's orientation guides the tool's. Rendered tag, the
pose pipeline, frames X:Y:Z:RX:RY:RZ through the thesis's files, the module thesis-pose turning the tool, MuJoCo
following: the TCP's orientation change since the start follows the target's (orientation_deg), a hand over the
tag holds the robot, and the face-on plate gives no flip."""

from __future__ import annotations

import numpy as np
import pytest

from controller.transport.files import parse_pose_frame
from twin.experiment.loop import run, simulate
from twin.experiment.metrics import compute
from twin.experiment.scenario import VisionSettings, scenario


def pose_scenario(name: str, seconds: float):
    """A registered pose scenario for seconds, the vision on the cameras' true calibration (a rendered one at
    1280 x 960 would cost the suite a calibration of its own; `twin run` uses the rendered one)."""
    sc = scenario(name)
    return sc.with_(duration_s=seconds, vision=VisionSettings(sc.vision.preset, "truth"))


def _run(tmp_path, name, seconds):
    sc = pose_scenario(name, seconds)
    m = run(sc, tmp_path / name, record=False, make_plots=False)
    return sc, m


def test_the_tool_turns_with_the_tag(tmp_path):
    sc, m = _run(tmp_path, "pose-demo", 14.0)
    o = m["orientation_deg"]
    assert o["target_turn_max"] > 15.0, "the operator turned the tag"
    assert o["tcp_turn_max"] > 0.7 * o["target_turn_max"], "the tool turned with it"
    assert o["rms"] < 6.0 and o["rms_at_lag"] < 4.0, o
    assert m["pose_deg"]["filtered"]["flips"] == 0 and m["pose_deg"]["detection_rate"] == 1.0
    log = (tmp_path / "pose-demo" / "events.log").read_text()
    assert "program thesis-pose" in log and " error " not in log
    assert m["frames"]["lost"] == 0 and m["frames"]["sent"] > 40 and m["controller_fault"] is None


def test_a_hand_over_the_tag_holds_the_robot(tmp_path):
    sc = pose_scenario("pose-occlusion", 18.0)
    log, irc5, _ = simulate(sc, tmp_path)
    m = compute(log, irc5, sc, pending_frame=False)
    assert m["pose_deg"]["states"].get("lost", 0) >= 10 and m["controller_fault"] is None
    lost = [c for c in log.cycles if c["state"] == "marker lost"]
    assert len(lost) == m["vision"]["states"]["marker lost"] >= 10
    assert all(c["sent"] == [0.0] * 6 for c in lost), "while the tag is hidden every frame is zeros: the robot holds"
    assert all(12.0 - 0.5 <= c["t_left"] <= 15.0 + 0.5 for c in lost), "lost only while the hand is there"
    after = [c for c in log.cycles if c["t_left"] > 15.5]
    assert after and all(c["state"] == "triangulating" for c in after), "the tag is found again"
    texts = [parse_pose_frame(t) for t in log.received_texts]
    assert texts and any(np.any(np.array(v[3:]) != 0) for v in texts), "the frames carry rotations"
    assert all(t.count(":") == 5 for t in log.received_texts)
    # the tag turned while hidden; found again, the tool catches up (at most 10 deg a frame) within a second or so
    from scipy.spatial.transform import Rotation

    t = np.array(log.t)
    i0 = int(np.searchsorted(t, m["movement_start_s"]))
    tcp = Rotation.from_quat(np.array(log.tcp_q[i0:]), scalar_first=True)
    tgt = Rotation.from_quat(np.array(log.target_q[i0:]), scalar_first=True)
    err = np.degrees(((tcp * tcp[0].inv()) * (tgt * tgt[0].inv()).inv()).magnitude())
    hidden = (t[i0:] > 14.0) & (t[i0:] < 15.0)
    caught = t[i0:] > 16.5
    assert err[hidden].max() > 15.0, "while hidden the tool held and the tag turned away"
    assert err[caught].max() < 8.0, f"found again, the tool caught up: {err[caught].max():.1f} deg"


@pytest.mark.parametrize("name", ["pose-face-on"])  # pose-rotate-axes: the registry's repeatability run and the README
def test_the_face_on_plate(tmp_path, name):
    """The face-on plate is this rig's worst case: the vision's pose flips (counted in pose_deg: the two IPPE
    solutions fit both images alike), the tool does not (a restart of the rotation filter re-references it)."""
    sc, m = _run(tmp_path, name, 14.0)
    o = m["orientation_deg"]
    assert o["target_turn_max"] > 15.0 and o["tcp_turn_max"] > 0.6 * o["target_turn_max"], o
    assert o["rms_at_lag"] < 5.0 and o["max"] < 10.0, f"the tool jumped or lagged: {o}"
    flips = m["pose_deg"]["pair"]["flips"]
    assert isinstance(flips, int) and m["pose_deg"]["states"].get("ambiguous", 0) > 0


def test_the_recording_draws_the_frames_and_the_corners(tmp_path):
    from tests.twin.rrd import RERUN, entities, rows_by_archetype, values

    if not RERUN.exists():
        pytest.skip("the rerun command is not installed beside this interpreter")
    sc = pose_scenario("pose-demo", 5.0)
    m = run(sc, tmp_path, record=True, make_plots=False)
    ents = entities(rows_by_archetype(tmp_path / "run.rrd"))
    v = values(tmp_path / "run.rrd")
    for path in ("/world/target_frame", "/world/vision_frame", "/world/tcp_frame"):
        assert "Transform3D" in ents[path] and "Arrows3D" in ents[f"{path}/axes"], path
    # the latency timeline has the pose stage, between the right exposure and the end of the vision
    assert "SeriesPoints" in ents["/lanes/latency/02_pose_done"]
    gaps = m["latency"]["intervals_ms"]
    assert gaps["right exposure -> pose done"]["median"] == pytest.approx(1000 * (0.071 + sc.timing.pose_s), abs=1e-6)
    assert "pose_done_s" in (tmp_path / "latency.csv").read_text().splitlines()[0]
    corners = [p for _, p in v["/station/cam_left/image/tag_corners"]["Points2D:positions"] if p]
    assert len(corners) == m["vision"]["cycles"] and all(len(c) == 4 for c in corners), "four corners every pair"
    # the seen frame is the true one within the pose's error: their rotations, read back
    mats = lambda path: {t: np.asarray(r, float).reshape(3, 3).T for t, r in v[path]["Transform3D:mat3x3"] if t}  # noqa: E731
    seen, true = mats("/world/vision_frame"), mats("/world/target_frame")
    near = [(a, min(true, key=lambda b: abs(b - a))) for a in seen]
    pairs = [(seen[a], true[b]) for a, b in near if abs(a - b) < 0.05]
    assert len(pairs) > 5
    errs = [np.degrees(np.arccos(np.clip((np.trace(A.T @ B) - 1) / 2, -1, 1))) for A, B in pairs]
    assert np.median(errs) < 3.0, f"the seen frame is {np.median(errs):.1f} deg from the true one (median)"


@pytest.mark.parametrize("transport, program", [("socket", "thesis-pose-socket"), ("egm", "egm-pose")])
def test_the_pose_frames_over_a_socket_and_egm(tmp_path, transport, program):
    """The same frames over loopback TCP to the module thesis-pose-socket, and as EGM's target poses (the quaternion
    turned by each frame's rotation) to egm-pose: the tool turns with the tag too."""
    from dataclasses import replace as dc_replace

    sc = pose_scenario("pose-demo", 9.0)
    sc = sc.with_(controller=dc_replace(sc.controller, transport=transport))
    m = run(sc, tmp_path, record=False, make_plots=False)
    assert f"program {program}" in (tmp_path / "events.log").read_text()
    o = m["orientation_deg"]
    assert o["target_turn_max"] > 10.0 and o["tcp_turn_max"] > 0.7 * o["target_turn_max"] and o["rms"] < 6.0, o
    assert m["frames"]["lost"] == 0 and m["controller_fault"] is None


def test_a_charuco_board_in_the_scene_and_a_preset_that_does_not_match(tmp_path):
    """The vision is told the plate the scene carries (as --tag-* tells it a printed one): a ChArUco board guides
    the tool as the tag does; a pose preset without a tag, or a tag with the ball's preset, is one line."""
    from dataclasses import replace as dc_replace

    from twin.errors import ConfigError
    from twin.station.config import TagTarget

    sc = pose_scenario("pose-demo", 10.0)
    sc = sc.with_(scene=dc_replace(sc.scene, tag=TagTarget(family="charuco_5x5_100", size_mm=250.0, margin_mm=20.0)))
    m = run(sc, tmp_path / "board", record=False, make_plots=False)
    assert m["pose_deg"]["detection_rate"] == 1.0 and m["pose_deg"]["pair"]["flips"] == 0
    assert m["orientation_deg"]["tcp_turn_max"] > 0.7 * m["orientation_deg"]["target_turn_max"] > 5.0
    with pytest.raises(ConfigError, match="the scene's target is a tag but the vision preset looks for the white ball"):
        run(sc.with_(vision=VisionSettings("thesis", "truth")), tmp_path / "ball-preset", record=False, make_plots=False)
    with pytest.raises(ConfigError, match="the vision preset looks for a tag but the scene's target is the ball"):
        run(scenario("thesis-demo").with_(vision=VisionSettings("thesis-pose", "truth"), duration_s=1.0),
            tmp_path / "tag-preset", record=False, make_plots=False)
