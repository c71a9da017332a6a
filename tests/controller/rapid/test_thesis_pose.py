"""The pose program (`thesis-pose`, issue 26): frames X:Y:Z:RX:RY:RZ through the thesis's semaphores turn the tool
by the frame's rotation (ZYX Euler degrees in Wobj_camera, about the TCP), a 3-field frame stays a position move,
and the wrist is supervised: a rotation past a joint limit or into the singular band is not applied (a named
event), another axis 4/6 quarter turn is a named event; never a jump. The oracle: scipy's rotations and
pinocchio's forward kinematics of the joints the robot ends at, with Wobj_camera written out here from appendix B.
"""

from __future__ import annotations

import numpy as np
import pytest
import simpy
from scipy.spatial.transform import Rotation

from controller.irc5 import IRC5, RapidFileSource, run_simpy
from controller.irc5.events import EventCode
from controller.programs.modules import module_program
from controller.rapid.lang.interp import load
from controller.transport.files import FrameError, format_frame, parse_frame, parse_pose_frame
from tests.controller.rapid.helpers import module, run_module
from tests.controller.test_irc5 import Q_HOME, _handover, _raw

POSE = module_program(["thesis-pose"])
#: Wobj_camera's object frame [thesis appendix B]: 2000 mm up, turned 180 deg about (1, 1, 0)/sqrt(2)
OBJ_ROT = Rotation.from_quat([0, 0.707106781, 0.707106781, 0], scalar_first=True)
OBJ_TRANS_MM = np.array([0.0, 0.0, 2000.0])
SETTLE_S = 4.0  # simulated seconds per frame: every move of these frames ends well within it (v100)


def tcp_in_wobj(c: IRC5, q) -> tuple[np.ndarray, Rotation]:
    """tool0 in Wobj_camera at joints q (mm, rotation): pinocchio's forward kinematics, the frame by scipy."""
    T = c.kin.forward(q)
    p = OBJ_ROT.inv().apply(np.array(T.translation) * 1000.0 - OBJ_TRANS_MM)
    return p, OBJ_ROT.inv() * Rotation.from_matrix(np.array(T.rotation))


def run_pose(tmp_path, frames: list[str]):
    """Run the pose module on the thesis's files in simulated time; the joints after each frame's move."""
    c = IRC5(q0=Q_HOME)
    link = RapidFileSource(tmp_path)
    link.bootstrap()
    env = simpy.Environment()
    env.process(run_simpy(env, c, POSE(c, link), name="pose"))
    after: list[np.ndarray] = []

    def producer(env):
        yield env.timeout(SETTLE_S)
        after.append(c.q_ref(env.now))  # at home
        for f in frames:
            yield from _handover(tmp_path, env, _raw(f.encode("ascii")))
            yield env.timeout(SETTLE_S)
            after.append(c.q_ref(env.now))

    env.process(producer(env))
    env.run(until=SETTLE_S * (len(frames) + 2))
    assert c.fault is None, c.fault
    assert len(after) == len(frames) + 1
    return c, after


def _events(c: IRC5, code: int) -> list:
    return [e for e in c.events.events if e.code == code]


def test_pose_frames_parse_and_format():
    assert parse_pose_frame("1:2:3\n") == (1, 2, 3, 0, 0, 0)
    assert parse_pose_frame("1:2:3:4:-5:6e1\r\n") == (1, 2, 3, 4, -5, 60)
    assert parse_pose_frame(format_frame((1.5, 2, 3, 0.25, -7, 9))) == (1.5, 2, 3, 0.25, -7, 9)
    for bad in ("1:2:3:4", "1:2:3:4:5", "1:2:3:4:5:6:7", "1:2:3:4:nan:6", "1:2:3:4:5:x"):
        with pytest.raises(FrameError, match="accepted: X:Y:Z"):
            parse_pose_frame(bad)
    with pytest.raises(FrameError, match="6 field"):
        parse_frame("1:2:3:4:5:6")  # the position programs' parser stays three fields
    with pytest.raises(FrameError, match="six"):
        format_frame((1, 2, 3, 4))


def test_a_frame_turns_the_tool_by_its_rotation_about_the_tcp(tmp_path):
    rot = (12.0, -8.0, 25.0)  # RX, RY, RZ (deg)
    c, (q0, q1) = run_pose(tmp_path, [f"10:-5:20:{rot[0]}:{rot[1]}:{rot[2]}\n"])
    p0, r0 = tcp_in_wobj(c, q0)
    p1, r1 = tcp_in_wobj(c, q1)
    rel = Rotation.from_euler("ZYX", [rot[2], rot[1], rot[0]], degrees=True)  # OrientZYX(RZ, RY, RX)
    err = np.degrees(((rel * r0).inv() * r1).magnitude())
    assert err < 1e-3, f"the tool's orientation is {err:.4f} deg from Rz Ry Rx * R_home"
    assert np.allclose(p1 - p0, [10, -5, 20], atol=0.01), "the TCP moves by the frame's position, not by the turn"
    assert c.counters["frames"] == 1 and not _events(c, EventCode.USER_WARNING)


def test_rotations_accumulate_and_a_three_field_frame_keeps_the_orientation(tmp_path):
    c, qs = run_pose(tmp_path, ["0:0:0:10:0:0\n"] * 3 + ["5:0:0\n", "0:0:0:0:0:-15\n"])
    _, r0 = tcp_in_wobj(c, qs[0])
    _, r3 = tcp_in_wobj(c, qs[3])
    p3, _ = tcp_in_wobj(c, qs[3])
    p4, r4 = tcp_in_wobj(c, qs[4])
    _, r5 = tcp_in_wobj(c, qs[5])
    assert np.degrees((Rotation.from_euler("x", 30, degrees=True) * r0 * r3.inv()).magnitude()) < 1e-3
    assert np.degrees((r4 * r3.inv()).magnitude()) < 1e-3, "X:Y:Z keeps the tool's orientation"
    assert np.allclose(p4 - p3, [5, 0, 0], atol=0.01)
    assert np.degrees((Rotation.from_euler("z", -15, degrees=True) * r4 * r5.inv()).magnitude()) < 1e-3


def test_a_turn_past_axis_5_limit_is_not_applied_and_named(tmp_path):
    c, (q0, q1) = run_pose(tmp_path, ["0:0:10:0:60:0\n"])  # axis 5 would pass its +120 deg (the home has 80)
    p0, r0 = tcp_in_wobj(c, q0)
    p1, r1 = tcp_in_wobj(c, q1)
    warned = _events(c, EventCode.USER_WARNING)
    assert [e.title for e in warned] == ["Pose frame: rotation past a joint limit"]
    assert np.degrees((r1 * r0.inv()).magnitude()) < 1e-3 and np.allclose(p1 - p0, [0, 0, 10], atol=0.01)
    assert np.all(q1 <= c.kin.upper) and np.all(q1 >= c.kin.lower)


def _frame_to(c: IRC5, q_from, q_to) -> str:
    """The frame that takes the TCP from its pose at q_from to its pose at q_to."""
    p0, r0 = tcp_in_wobj(c, q_from)
    p1, r1 = tcp_in_wobj(c, q_to)
    rz, ry, rx = (r1 * r0.inv()).as_euler("ZYX", degrees=True)
    return format_frame((*(p1 - p0), rx, ry, rz))


@pytest.mark.parametrize("axis5_deg,applied", [(1.0, False), (4.0, True)])
def test_the_wrist_singularity_is_named_before_the_move(tmp_path, axis5_deg, applied):
    c0 = IRC5(q0=Q_HOME)
    q_home = c0.kin.robot.home_joints()
    q_near = q_home.copy()
    q_near[4] = np.radians(axis5_deg)
    c, (q0, q1) = run_pose(tmp_path, [_frame_to(c0, q_home, q_near)])
    _, r0 = tcp_in_wobj(c, q0)
    _, r1 = tcp_in_wobj(c, q1)
    sing = _events(c, EventCode.CLOSE_TO_SINGULARITY)
    refused = [e for e in _events(c, EventCode.USER_WARNING) if "wrist singularity" in e.title]
    if applied:  # inside the controller's 5 deg band, outside the module's 2 deg: moved there, named
        assert len(sing) == 1 and not refused and abs(np.degrees(q1[4])) == pytest.approx(axis5_deg, abs=0.01)
    else:  # the module refuses the turn and moves by the position alone
        assert len(refused) == 1 and np.degrees((r1 * r0.inv()).magnitude()) < 1e-3
    # never a jump: the joints' path between the frames is the planner's, within the joint limits
    assert np.all(np.abs(q1 - q0) < np.radians(180))


def test_a_quarter_turn_of_axis_6_is_a_named_configuration_change(tmp_path):
    c, (q0, q1) = run_pose(tmp_path, ["0:0:0:0:0:40\n"])  # about Wobj z: axis 6, 53.7 -> 93.7 deg at the home
    changes = _events(c, EventCode.CONFIG_CHANGE)
    assert len(changes) == 1 and "cf6 0 -> 1" in changes[0].description
    assert np.degrees(q1[5] - q0[5]) == pytest.approx(40.0, abs=0.5)


def test_orient_product_and_reltool_follow_the_manual(tmp_path):
    """``orient * orient`` links rotations (b, then a); RelTool turns about x, then the new y, then the new z."""
    body = ('VAR orient o;\nVAR robtarget p;\no := OrientZYX(30, 0, 0) * OrientZYX(0, 20, 0);\nTPWrite "" \\Orient:=o;\n'
            'p := RelTool(p0, 0, 0, 0 \\Rx:=30 \\Ry:=20 \\Rz:=-10);\nTPWrite "" \\Orient:=p.rot;')
    data = ('CONST robtarget p0 := [[100,0,500],[0.978243,-0.000442788,-0.00037621,0.207462],[-1,0,0,0],'
            '[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];')
    out, c = run_module(module(body, data=data), tmp_path)
    assert c.fault is None
    got = [Rotation.from_quat([float(x) for x in s.strip("[]").split(",")], scalar_first=True) for s in out]
    want = Rotation.from_euler("z", 30, degrees=True) * Rotation.from_euler("y", 20, degrees=True)
    assert np.degrees((got[0] * want.inv()).magnitude()) < 1e-3
    r0 = Rotation.from_quat([0.978243, -0.000442788, -0.00037621, 0.207462], scalar_first=True)
    want = r0 * Rotation.from_euler("XYZ", [30, 20, -10], degrees=True)  # intrinsic: the new axes
    assert np.degrees((got[1] * want.inv()).magnitude()) < 1e-3


def test_the_static_check_takes_orient_products_only_between_orients():
    load([(module('VAR orient o;\no := OrientZYX(1, 2, 3) * OrientZYX(0, 0, 1);'), "ok.mod")])
    with pytest.raises(Exception, match="links two orients"):
        load([(module('VAR orient o;\no := OrientZYX(1, 2, 3) * 2;'), "bad.mod")])
