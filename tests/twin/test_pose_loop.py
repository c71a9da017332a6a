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
from twin.experiment.scenario import scenario


def _run(tmp_path, name, seconds, **kw):
    sc = scenario(name).with_(duration_s=seconds, **kw)
    m = run(sc, tmp_path / name, record=False, make_plots=False)
    return sc, m


def test_the_tool_turns_with_the_tag(tmp_path):
    sc, m = _run(tmp_path, "pose-demo", 16.0)
    o = m["orientation_deg"]
    assert o["target_turn_max"] > 15.0, "the operator turned the tag"
    assert o["tcp_turn_max"] > 0.7 * o["target_turn_max"], "the tool turned with it"
    assert o["rms"] < 6.0 and o["rms_at_lag"] < 4.0, o
    assert m["pose_deg"]["filtered"]["flips"] == 0 and m["pose_deg"]["detection_rate"] == 1.0
    log = (tmp_path / "pose-demo" / "events.log").read_text()
    assert "program thesis-pose" in log and " error " not in log
    assert m["frames"]["lost"] == 0 and m["frames"]["sent"] > 40 and m["controller_fault"] is None


def test_a_hand_over_the_tag_holds_the_robot(tmp_path):
    sc = scenario("pose-occlusion").with_(duration_s=17.0)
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


@pytest.mark.parametrize("name", ["pose-face-on", "pose-rotate-axes"])
def test_the_face_on_plate_and_each_axis(tmp_path, name):
    """The face-on plate is this rig's worst case: the vision's pose flips (counted in pose_deg: the two IPPE
    solutions fit both images alike), the tool does not (a restart of the rotation filter re-references it)."""
    sc, m = _run(tmp_path, name, 20.0)
    o = m["orientation_deg"]
    assert o["target_turn_max"] > 15.0 and o["tcp_turn_max"] > 0.6 * o["target_turn_max"], o
    assert o["rms_at_lag"] < 5.0 and o["max"] < 10.0, f"the tool jumped or lagged: {o}"
    flips = m["pose_deg"]["pair"]["flips"]
    if name == "pose-rotate-axes":
        assert flips == 0, m["pose_deg"]
    else:
        assert isinstance(flips, int) and m["pose_deg"]["states"].get("ambiguous", 0) > 0
