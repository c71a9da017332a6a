"""The EGM sensor on the wall clock (`controller.transport.egm.EgmSensorStream`, on abb-robot-client's EGM class)
against datagrams built with the robot side's own `egm.proto` reader (`controller.egm.messages`), real UDP on the
loopback; and the two message definitions against each other (the library's generated `egm_pb2`)."""

from __future__ import annotations

import socket

import numpy as np
import pytest

egm_pb2 = pytest.importorskip("abb_robot_client._egm_protobuf.egm_pb2")

from controller.egm.messages import EgmRobot, EgmSensor  # noqa: E402
from controller.transport.egm import EgmSensorStream  # noqa: E402
from tests.controller.waiting import wait_for  # noqa: E402

Q = (0.978243, -0.000442788, -0.00037621, 0.207462)


def _fields(desc, prefix=""):
    out = {}
    for f in desc.fields:
        repeated = f.is_repeated if hasattr(f, "is_repeated") else f.label == f.LABEL_REPEATED  # protobuf 6 has no label
        out[prefix + f.name] = (f.number, f.type, repeated)
        if f.message_type is not None and prefix.count(".") < 4:
            out.update(_fields(f.message_type, f"{prefix}{f.name}."))
    return out


@pytest.mark.parametrize("name", ["EgmRobot", "EgmSensor", "EgmSensorPathCorr"])
def test_the_robot_sides_reader_builds_the_librarys_messages(name):
    """Every field the library's generated message has, ours has with the same number, type and repetition (the
    wire format), nested messages included."""
    from controller.egm import messages

    ours, theirs = _fields(getattr(messages, name).DESCRIPTOR), _fields(getattr(egm_pb2, name).DESCRIPTOR)
    assert theirs and {k: ours.get(k) for k in theirs} == theirs


def _robot_message(seq: int, pos) -> bytes:
    m = EgmRobot()
    m.header.seqno, m.header.tm, m.header.mtype = seq, seq * 4, 2
    m.feedBack.joints.joints.extend([0.0] * 6)
    c = m.feedBack.cartesian
    c.pos.x, c.pos.y, c.pos.z = pos
    c.orient.u0, c.orient.u1, c.orient.u2, c.orient.u3 = Q
    return m.SerializeToString()


def _answer(robot: socket.socket):
    robot.settimeout(5.0)
    data, _ = robot.recvfrom(65536)
    m = EgmSensor()
    m.ParseFromString(data)
    p = m.planned.cartesian.pos
    return m.header.seqno, np.array([p.x, p.y, p.z])




def test_the_sensor_answers_holds_refuses_strangers_and_forgets_a_target_made_for_an_old_stream():
    # silent_s: the stream is pinned while it lives; 2 s is far longer than the test's pauses between datagrams
    sensor = EgmSensorStream(("127.0.0.1", 0), silent_s=2.0)
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    p0 = np.array([-277.49, 158.75, 1495.41])
    try:
        for k in range(1, 4):  # before any frame: the robot's own pose streamed back (a hold), seqno 1, 2, 3
            robot.sendto(_robot_message(k, p0), sensor.addr)
            seq, p = _answer(robot)
            assert seq == k and np.allclose(p, p0)
        assert sensor.first.is_set() and sensor.feedback()[0] == pytest.approx(tuple(p0))
        text = next(iter(sensor.send_steps(np.array([10.0, -5.0, 2.0]))), None)  # no pause: the target moves
        assert text is None and sensor.sent == 1
        robot.sendto(_robot_message(4, p0), sensor.addr)
        assert np.allclose(_answer(robot)[1], p0 + [10.0, -5.0, 2.0])
        robot.sendto(b"\x08\x01garbage", sensor.addr)  # not an EgmRobot: named, not answered
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:  # another host's datagram (by address)
            stranger.bind(("127.0.0.2", 0))
            stranger.sendto(_robot_message(5, p0 + 100.0), sensor.addr)
            wait_for(lambda: sensor.foreign == 1 and sensor.malformed == 1, 60.0, "the two refused datagrams",
                     poll_s=0.005)
            stranger.settimeout(0.2)
            with pytest.raises(socket.timeout):
                stranger.recvfrom(65536)  # the stranger is not answered
        robot.sendto(_robot_message(5, p0), sensor.addr)
        assert np.allclose(_answer(robot)[1], p0 + [10.0, -5.0, 2.0]), "the robot's address was kept"
        # another process on the controller's host, another port, while the stream lives: a stranger, never answered
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as local:
            local.bind(("127.0.0.1", 0))
            robot.sendto(_robot_message(6, p0), sensor.addr)
            local.sendto(_robot_message(1, p0 + 500.0), sensor.addr)
            _answer(robot)
            wait_for(lambda: sensor.foreign == 2, 60.0, "the local stranger refused", poll_s=0.005)
            local.settimeout(0.2)
            with pytest.raises(socket.timeout):
                local.recvfrom(65536)
            assert sensor.restarts == 0 and sensor.feedback()[0] == pytest.approx(tuple(p0))
        # the controller restarted: silent, then another port, its seqno from 1, the robot elsewhere: the old target
        # is dropped
        wait_for(lambda: sensor.silent, 60.0, "the stream silent for silent_s", poll_s=0.01)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
            again.bind(("127.0.0.1", 0))
            p1 = p0 + [0.0, 0.0, -30.0]
            again.sendto(_robot_message(1, p1), sensor.addr)
            _, p = _answer(again)
            assert np.allclose(p, p1) and sensor.restarts == 1
            next(iter(sensor.send_steps(np.array([1.0, 2.0, 3.0]))), None)
            again.sendto(_robot_message(2, p1), sensor.addr)
            assert np.allclose(_answer(again)[1], p1 + [1.0, 2.0, 3.0])
    finally:
        sensor.close()
        robot.close()
    said = " | ".join(t for _, t in sensor.events)
    for what in ("not an EgmRobot", "from 127.0.0.2", "the controller's stream comes from", "a new stream from"):
        assert what in said, said


def test_a_sensor_that_cannot_listen_and_a_controller_that_never_streams_are_one_line():
    from controller.transport.files import LinkError

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        with pytest.raises(LinkError, match="cannot listen on 127.0.0.1"):
            EgmSensorStream(taken.getsockname())
    sensor = EgmSensorStream(("127.0.0.1", 0))
    try:
        with pytest.raises(LinkError, match=r"no EgmRobot from the controller .* in 0.2 s"):
            sensor.wait_for_robot(0.2)
    finally:
        sensor.close()


def test_the_robot_side_bounds_its_work_per_cycle_whoever_floods_it():
    """Issue 35, item 8: 3,000 datagrams from a foreign address waiting in the robot's socket — one cycle's read
    stops at the per-cycle bound (and its bounded drain), as for the sensor's own datagrams; before, a foreign
    datagram was skipped before the bound was counted, so a flood was read whole, in one cycle, for ever."""
    from controller.egm.robot import MAX_DATAGRAMS_PER_CYCLE, MAX_DRAIN_PER_CYCLE, EgmRobot as Robot
    from controller.irc5 import IRC5

    c = IRC5()
    robot = Robot(c, {"EGMSensor": ("127.0.0.1", 1)})  # the sensor's port: nobody's
    ident = robot.get_id()
    robot.setup(ident, "EGMSensor", "pose", None)
    s = robot.session(ident)
    s.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as flood:
        flood.bind(("127.0.0.1", 0))
        for _ in range(3000):
            flood.sendto(b"x" * 16, s.sock.getsockname())
    try:
        robot._read(s, 0.0)
        first = s.stats["foreign"]
        assert first == MAX_DATAGRAMS_PER_CYCLE and s.stats["bursts"] == 1, s.stats
        robot._read(s, 0.004)  # the next cycle reads the next share, no more
        assert 0 < s.stats["foreign"] - first <= MAX_DATAGRAMS_PER_CYCLE and s.stats["received"] == 0, s.stats
        assert MAX_DRAIN_PER_CYCLE < MAX_DATAGRAMS_PER_CYCLE  # what a burst drains unread is bounded too
    finally:
        s.close()
