"""EGM against hostile datagrams, over real UDP: a malformed message, a datagram from an unknown address, a burst of
10,000 datagrams, joint targets beyond the limits and a sensor that stops — each a named event in the controller's
log, and the robot's joints never outside their limits."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest

egm_pb2 = pytest.importorskip("abb_robot_client._egm_protobuf.egm_pb2")

LIMITS_DEG = np.array([[-165, 165], [-110, 110], [-110, 70], [-160, 160], [-120, 120], [-400, 400]], float)


def test_hostile_datagrams_are_named_events_and_the_robot_stays_in_its_limits(tmp_path):
    sensor = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sensor.bind(("127.0.0.1", 0))
    port = sensor.getsockname()[1]
    sensor.settimeout(30)
    proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(tmp_path), "--program",
                             "egm-joint", "--egm", f"127.0.0.1:{port}", "--seconds", "30"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    feedback = []
    try:
        data, robot = sensor.recvfrom(65536)

        def answer(joints, n=1):
            m = egm_pb2.EgmSensor()
            m.header.mtype = egm_pb2.EgmHeader.MSGTYPE_CORRECTION
            m.planned.joints.joints.extend(list(joints))
            for _ in range(n):
                sensor.sendto(m.SerializeToString(), robot)

        def listen(seconds, joints=None):
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                buf, _ = sensor.recvfrom(65536)
                r = egm_pb2.EgmRobot()
                r.ParseFromString(buf)
                feedback.append(list(r.feedBack.joints.joints))
                if joints is not None:
                    answer(joints)

        def logged(what, bound_s=30.0):
            """Listen (the robot's cycles go on) until ``what`` is in the event log: one hostile datagram at a time,
            so none shares a 4 ms cycle with the next (where only the newest is read), whatever the host's load."""
            t_end = time.monotonic() + bound_s
            log = tmp_path / "events.log"
            while not (log.is_file() and what in log.read_text()):
                assert time.monotonic() < t_end, f"{what!r} never came to the event log"
                listen(0.004)

        listen(0.3)
        q0 = np.array(feedback[-1])
        sensor.sendto(b"\xff\x00garbage, not protobuf\x13\x37", robot)  # malformed
        logged("not an EgmSensor message")
        answer([1.0, 2.0])  # the wrong number of joints
        logged("2 joint values")
        answer([float("nan")] * 6)  # not finite
        logged("6 joint values")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:  # an unknown sender
            m = egm_pb2.EgmSensor()
            m.planned.joints.joints.extend([90.0] * 6)
            stranger.sendto(m.SerializeToString(), robot)
        logged("not the sensor")
        listen(0.3, q0)
        answer(q0 + 1.0, n=10000)  # a burst
        listen(0.5, q0 + 1.0)
        beyond = q0.copy()
        beyond[0] = 500.0  # axis 1 beyond +165 degrees
        listen(2.5, beyond)
        # and then silence: the controller times out after the program's CommTimeout (2 s)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        sensor.close()
    log = (tmp_path / "events.log").read_text()
    for what in ("EGM datagram refused", "not an EgmSensor message", "2 joint values", "6 joint values",
                 "not the sensor", "EGM target beyond the joint limits", "EGM communication timeout", "EGM stopped"):
        assert what in log, f"{what!r} not in the event log:\n{log}"
    q = np.array(feedback)
    assert np.all(q >= LIMITS_DEG[:, 0] - 1e-6) and np.all(q <= LIMITS_DEG[:, 1] + 1e-6)
    assert np.max(q[:, 0]) == pytest.approx(165.0, abs=0.05), "clamped at the limit, not beyond"
    assert np.max(np.abs(q[-50:, 1:] - q0[1:])) < 0.05, "the other axes follow their part of the target"
    assert "EGM: the sensor stopped sending" in out and proc.returncode == 0, err
