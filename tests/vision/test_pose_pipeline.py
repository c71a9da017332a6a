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


def test_twin_vision_on_recorded_pairs_of_a_printed_tag(tmp_path):
    """The user's case: pairs of a printed 100 mm tag from two webcams in a folder, `twin vision --preset
    thesis-pose --tag-size-mm 100`; the CSV holds each pair's pose and the six-field frame."""
    import csv
    import subprocess
    import sys

    import cv2

    from vision.calibration import save_yaml
    from vision.markers import MarkerSpec

    spec = MarkerSpec(size_mm=100.0)
    R0 = facing(30, 45)
    for side in ("left", "right"):
        (tmp_path / "frames" / side).mkdir(parents=True)
    truth = []
    for k in range(10):
        R = Rotation.from_euler("y", 2.0 * k, degrees=True).as_matrix() @ R0
        p = INITIAL + np.array([3.0 * k, 0.0, 0.0])
        left, right = _pair(spec, R, p)
        cv2.imwrite(str(tmp_path / "frames" / "left" / f"f{k:03d}.png"), left)
        cv2.imwrite(str(tmp_path / "frames" / "right" / f"f{k:03d}.png"), right)
        truth.append((p, R))
    save_yaml(tmp_path / "stereo.yaml", RIG, (1280, 960))
    cmd = [sys.executable, "-m", "twin.cli", "vision", "--images", str(tmp_path / "frames"), "--calibration",
           str(tmp_path / "stereo.yaml"), "--out", str(tmp_path / "frames.csv"), "--preset", "thesis-pose"]
    r = subprocess.run([*cmd, "--tag-size-mm", "100"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "pose target: the tag seen in 10 of 10 pair(s)" in r.stdout
    with open(tmp_path / "frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 10 and all(row["pose_state"] in ("ok", "ambiguous") for row in rows)
    for row, (p, R) in zip(rows, truth):
        got = np.array([float(row[f"{a}_mm"]) for a in "xyz"])
        assert np.linalg.norm(got - p) < 15.0, (got, p)
        assert len(row["corners_left"].split()) == 8
        # the pair's own rotation, as measured (what a user compares with their ground truth), before any filter
        q = [float(row[f"pair_q{a}"]) for a in "wxyz"]
        angle = (Rotation.from_quat(q, scalar_first=True).inv() * Rotation.from_matrix(R)).magnitude()
        assert np.degrees(angle) < 3.0, (row, np.degrees(angle))
        assert 0 <= float(row["error_px"]) < 2.0
    assert any(row["sent_rx_deg"] != "" for row in rows)
    # the wrong size is a wrong depth: the tag's scale gives its distance (the 70 mm baseline pulls it back only a
    # little: 41 mm of depth per pixel of disparity at 2 m)
    r = subprocess.run(cmd, capture_output=True, text=True)
    with open(tmp_path / "frames.csv", newline="") as fh:
        z150 = float(next(csv.DictReader(fh))["z_mm"])
    assert z150 > 1.3 * INITIAL[2], z150
    bad = subprocess.run([*cmd[:-1], "thesis", "--tag-size-mm", "100"], capture_output=True, text=True)
    assert bad.returncode != 0 and "describe a pose target: choose a pose preset" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_a_printed_tag_drives_a_consumer_on_the_wall_clock(tmp_path):
    """`twin producer --images ... --vision-preset thesis-pose` and `twin consumer --program thesis-pose`, two
    processes around a directory on the wall clock: the robot ends turned by the frames the producer sent, composed
    as the module composes them (OrientZYX(RZ, RY, RX) * the orientation it last commanded, from pHome's)."""
    import csv
    import subprocess
    import sys

    import cv2

    from controller.programs import thesis_phome
    from vision.calibration import save_yaml
    from vision.markers import MarkerSpec

    spec = MarkerSpec(size_mm=100.0)
    R0 = facing(30, 45)
    for side in ("left", "right"):
        (tmp_path / "frames" / side).mkdir(parents=True)
    for k in range(16):
        R = Rotation.from_euler("z", 0.0 if k < 8 else 2.0 * (k - 7), degrees=True).as_matrix() @ R0
        left, right = _pair(spec, R, INITIAL)
        cv2.imwrite(str(tmp_path / "frames" / "left" / f"f{k:03d}.png"), left)
        cv2.imwrite(str(tmp_path / "frames" / "right" / f"f{k:03d}.png"), right)
    save_yaml(tmp_path / "stereo.yaml", RIG, (1280, 960))
    work = tmp_path / "handshake"
    work.mkdir()
    consumer = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(work), "--program",
                                 "thesis-pose", "--seconds", "120", "--max-frames", "16"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)  # every pair is at the initial point: 16 frames
    try:
        consumer.stdout.readline()  # the banner: the directory is bootstrapped
        p = subprocess.run([sys.executable, "-m", "twin.cli", "producer", "--dir", str(work), "--images",
                            str(tmp_path / "frames"), "--vision-preset", "thesis-pose", "--tag-size-mm", "100",
                            "--calibration", str(tmp_path / "stereo.yaml"), "--processing-s", "0.05",
                            "--frames", str(tmp_path / "sent.csv")], capture_output=True, text=True, timeout=180)
        assert p.returncode == 0, p.stderr
        with open(tmp_path / "sent.csv", newline="") as fh:
            sent = [r["sent"] for r in csv.DictReader(fh) if r["sent"]]
        out, err = consumer.communicate(timeout=120)  # it ends once the 16th frame's move has ended
    finally:
        if consumer.poll() is None:
            consumer.kill()
            consumer.communicate()
    assert consumer.returncode == 0, err
    assert len(sent) == 16 and all(s.count(":") == 5 for s in sent)
    want = Rotation.from_quat(thesis_phome().rot, scalar_first=True)
    for s in sent:
        rx, ry, rz = (float(v) for v in s.split(":")[3:])
        want = Rotation.from_euler("ZYX", [rz, ry, rx], degrees=True) * want
    line = next(ln for ln in out.splitlines() if ln.startswith("robot TCP at "))
    q = [float(v) for v in line.split("orient ")[1].split()[0].split(":")]
    got = Rotation.from_quat(q, scalar_first=True)
    assert np.degrees((got * want.inv()).magnitude()) < 0.5, (line, sent)
    assert np.degrees(want.magnitude()) > 5.0, "the tag turned the tool"
