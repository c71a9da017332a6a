"""The pose pipeline (issue 26): a tag drawn into both images by its exact homography turns slowly; the frames the
pipeline sends carry X:Y:Z:RX:RY:RZ, and the rotations they carry, applied one after the other as the RAPID
program applies them (OrientZYX(RZ, RY, RX) * the tool's), add up to the tag's turn since the start (scipy's
rotations as the oracle). A lost tag holds the robot: state "marker lost", a frame of zeros."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from tests.vision.test_markers import RIG, draw, facing
from vision.filters import State
from vision.pipeline import THESIS_STATE_TEXT, VisualServoing
from vision.pose import RotationSettings, zyx_deg

INITIAL = np.array([-220.0, 175.0, 1500.0])  # the thesis's initial point (the start gate)


def _pair(spec, R, t):
    return draw(spec, R, t, RIG.left), draw(spec, RIG.R @ R, RIG.to_right(t), RIG.right)


def test_the_sent_rotations_add_up_to_the_tags_turn():
    vs = VisualServoing(RIG, "thesis-pose")
    spec = vs.settings.pose.marker
    R0 = facing(25, 0)
    turn = Rotation.identity()
    total = Rotation.identity()  # the sent rotations, applied as RAPID applies them
    states = []
    for k in range(40):
        angle = 0.0 if k < 12 else min(30.0, 1.5 * (k - 12))  # hold at the start, then turn 1.5 deg a pair about z
        turn = Rotation.from_euler("z", angle, degrees=True)
        R = turn.as_matrix() @ R0
        left, right = _pair(spec, R, INITIAL)
        d = vs.step(left, right, t=0.2 * k)
        states.append(d.state)
        if d.send is not None:
            assert d.send.shape == (6,), "a pose target's frame has six fields"
            rx, ry, rz = d.send[3:]
            total = Rotation.from_euler("ZYX", [rz, ry, rx], degrees=True) * total
    assert State.TRIANGULATING in states
    err = np.degrees((total * turn.inv()).magnitude())
    assert err < 1.0, f"the frames turned the tool {np.degrees(total.magnitude()):.2f} deg, the tag {30.0} deg"


def test_a_lost_tag_holds_the_robot():
    vs = VisualServoing(RIG, "thesis-pose")
    blank = np.full((960, 1280), 128, np.uint8)
    d = vs.step(blank, blank, t=0.0)
    assert d.state is State.MARKER_LOST and np.array_equal(d.send, np.zeros(6))
    assert THESIS_STATE_TEXT[d.state] == "Marker lost: the robot holds"


def test_a_turn_is_limited_per_frame_and_zyx_is_orientzyx():
    r = Rotation.from_euler("ZYX", [30.0, -10.0, 5.0], degrees=True)
    assert np.allclose(zyx_deg(r.as_quat(scalar_first=True)), [5.0, -10.0, 30.0])
    s = RotationSettings()
    assert s.max_turn_deg == 10.0
    vs = VisualServoing(RIG, "thesis-pose")
    spec = vs.settings.pose.marker
    R0 = facing(25, 0)
    sent = []
    for k in range(16):
        R = (Rotation.from_euler("x", 40.0, degrees=True).as_matrix() if k >= 12 else np.eye(3)) @ R0
        d = vs.step(*_pair(spec, R, INITIAL), t=0.2 * k)
        if d.send is not None and k >= 12:
            sent.append(np.degrees(Rotation.from_euler("ZYX", d.send[3:][::-1], degrees=True).magnitude()))
    assert sent and max(sent) <= s.max_turn_deg + 1e-6, f"turns per frame {sent}"
