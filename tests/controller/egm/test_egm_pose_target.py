"""EGM with orientation (issue 26): a pose vector (X, Y, Z, RX, RY, RZ) sent into the sensor's end becomes a target
pose whose quaternion is the reported orientation turned by the frame's rotation (scalar first, unit), streamed in
real UDP datagrams to the module egm-pose, and the robot's tool takes that orientation. Oracle: scipy's rotations
and pinocchio's forward kinematics of the joints the robot ends at."""

from __future__ import annotations

import numpy as np
import simpy
from scipy.spatial.transform import Rotation

from controller.irc5 import IRC5, run_simpy
from controller.programs.modules import module_program
from controller.transport.egm import EgmLink, EgmSensorSink, turned
from tests.controller.rapid.test_thesis_pose import tcp_in_wobj
from tests.controller.test_irc5 import Q_HOME


def test_turned_is_the_frames_rotation_applied_in_the_work_object():
    q0 = (0.978243, -0.000442788, -0.00037621, 0.207462)
    w, x, y, z = turned(q0, (10.0, -20.0, 30.0))
    assert abs(np.linalg.norm([w, x, y, z]) - 1) < 1e-12 and w >= 0
    want = Rotation.from_euler("ZYX", [30, -20, 10], degrees=True) * Rotation.from_quat(q0, scalar_first=True)
    assert np.degrees((Rotation.from_quat([w, x, y, z], scalar_first=True) * want.inv()).magnitude()) < 1e-9


def test_a_pose_vector_over_egm_turns_the_tool(tmp_path):
    c = IRC5(q0=Q_HOME)
    sink = EgmSensorSink()
    link = EgmLink(tmp_path, sink.addr)
    link.sink, sink.link = sink, link
    program = module_program(["egm-pose"])
    env = simpy.Environment()
    env.process(run_simpy(env, c, program(c, link), name="egm"))
    env.process(sink.process(env))
    seen = {}

    def vision(env):
        while sink.robot_pos is None or env.now < 3.0:  # the robot streams once EGM runs
            yield env.timeout(0.1)
        seen["q0"] = c.measure()
        assert sink.feedback() is not None
        yield from sink.send_steps((5.0, 0.0, -5.0, 0.0, 0.0, 15.0))

    env.process(vision(env))
    try:
        env.run(until=8.0)
    finally:
        sink.close()
    assert c.fault is None, c.fault
    assert sink.sent == 1 and link.received == ["5.0:0.0:-5.0:0.0:0.0:15.0\n"]
    p0, r0 = tcp_in_wobj(c, seen["q0"])
    p1, r1 = tcp_in_wobj(c, c.measure())
    want = Rotation.from_euler("z", 15, degrees=True) * r0
    assert np.degrees((r1 * want.inv()).magnitude()) < 0.2, "the tool follows the streamed orientation"
    assert np.allclose(p1 - p0, [5, 0, -5], atol=0.5)
