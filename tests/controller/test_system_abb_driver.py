"""ROS-Industrial's abb_driver, run by its own kind of client as its users do: its RAPID (ROS_common.sys,
ROS_socket.sys, ROS_messages.sys, ROS_motion.mod, ROS_motionServer.mod, ROS_stateServer.mod) as the three tasks
its install guide configures (T_ROB1 the motion task, ROS_MotionServer and ROS_StateServer semistatic), on the
wall clock, driven over real sockets by a simple_message client written here from the protocol's published wire
format: a joint trajectory streamed to the motion server (port 11000, each point a service request answered),
every point reached, the joint state streamed back by the state server (port 11002).

The robot files are that project's code: they are never in this repository. The test reads them from the folder
named by ``TWIN_ABB_DRIVER_RAPID`` (the six files, as the project's ``abb_driver/rapid/`` holds them) and skips,
with its reason, where it is not set.

simple_message [doc: ROS-Industrial's simple_message package, its byte layout as the RAPID packs it]: a frame is
an int32 length (of what follows), then msg_type, comm_type and reply_code (int32), then the body, little-endian.
JOINT_TRAJ_PT (11): sequence int32, ten joints float32 (rad; m for linear axes), velocity and duration float32 —
sequence -1 begins a trajectory, -3 ends it. JOINT (10): sequence int32, ten joints float32 (rad). STATUS (13):
seven int32. comm_type 1 topic, 2 service request, 3 service reply; reply_code 1 success.
"""

from __future__ import annotations

import os
import shutil
import socket
import struct
import threading
from pathlib import Path

import numpy as np
import pytest

from tests.controller.rapid.test_tasks_and_interrupts import make_system
from tests.controller.waiting import connect_when_listening, wait_for

ENV = "TWIN_ABB_DRIVER_RAPID"
FILES = ("ROS_common.sys", "ROS_socket.sys", "ROS_messages.sys", "ROS_motion.mod", "ROS_motionServer.mod",
         "ROS_stateServer.mod")
MOTION_PORT, STATE_PORT = 11000, 11002  # the modules' own (LOCAL CONST server_port)
BOUND_S = 90.0  # a bound on a hang only
ZONE_MM = 10.0  # ROS_motion's DEFAULT_CORNER_DIST z10: a point between others is passed within its zone
SAMPLE_MM = 5.0  # the state server's 10 Hz samples of a TCP moving at under 100 mm/s: half a sample's travel

JOINT, JOINT_TRAJ_PT, STATUS = 10, 11, 13
TOPIC, REQUEST, REPLY = 1, 2, 3
START, END = -1, -3

# the install guide's configuration: the three common modules in every task, one program module per task
TASKS = ('      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n\n'
         '      -Name "ROS_StateServer" -Type "SEMISTATIC"\n\n'
         '      -Name "ROS_MotionServer" -Type "SEMISTATIC"\n')
MODULES = ('      -File "HOME:/ROS_common.sys" -AllTask\n\n      -File "HOME:/ROS_socket.sys" -AllTask\n\n'
           '      -File "HOME:/ROS_messages.sys" -AllTask\n\n      -File "HOME:/ROS_motion.mod" -Task "T_ROB1"\n\n'
           '      -File "HOME:/ROS_stateServer.mod" -Task "ROS_StateServer"\n\n'
           '      -File "HOME:/ROS_motionServer.mod" -Task "ROS_MotionServer"\n')
# the signals the state server reads, as the guide has them configured (system outputs)
SIGNALS = "".join(f'      -Name "{n}" -SignalType "DO"\n\n' for n in (
    "signalRobotEStop", "signalMotorOn", "signalMotionPossible", "signalRobotActive", "signalRobotNotMoving",
    "signalExecutionError"))
SYSOUT = '      -Status "MotorOn" -Signal "signalMotorOn"\n'


def _robot_files() -> Path:
    where = os.environ.get(ENV)
    if not where:
        pytest.skip(f"{ENV} is not set: it names a folder with abb_driver's RAPID files ({', '.join(FILES)}), which "
                    "are that project's code and not in this repository")
    folder = Path(where)
    missing = [f for f in FILES if not (folder / f).is_file()]
    if missing:
        pytest.skip(f"{ENV}={where} lacks {', '.join(missing)}")
    return folder


def frame(msg_type: int, comm_type: int, body: bytes, reply: int = 0) -> bytes:
    payload = struct.pack("<iii", msg_type, comm_type, reply) + body
    return struct.pack("<i", len(payload)) + payload


def traj_point(seq: int, q: np.ndarray, duration: float) -> bytes:
    joints = list(q) + [0.0] * 4
    return frame(JOINT_TRAJ_PT, REQUEST, struct.pack("<i10fff", seq, *joints, 0.5, duration))


class Reader:
    """The frames of one connection, as they come (a frame may arrive in parts, or several in one read)."""

    def __init__(self, sock: socket.socket):
        self.sock, self.buf = sock, b""

    def next(self) -> tuple[int, int, int, bytes]:
        while True:
            if len(self.buf) >= 4:
                (n,) = struct.unpack_from("<i", self.buf)
                if len(self.buf) >= 4 + n:
                    payload, self.buf = self.buf[4:4 + n], self.buf[4 + n:]
                    t, c, r = struct.unpack_from("<iii", payload)
                    return t, c, r, payload[12:]
            self.sock.settimeout(BOUND_S)
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            self.buf += chunk


def _connect(port: int) -> socket.socket:
    return connect_when_listening(port, BOUND_S, f"abb_driver's server on port {port}")


def test_abb_driver_streams_a_trajectory_reaches_every_point_and_streams_the_joints_back(tmp_path):
    from controller.irc5 import IRC5
    from controller.irc5.drivers import run_system_wall
    from controller.irc5.system import System, load_system
    from controller.rapid.lang.interp import Mounts

    robot = _robot_files()
    folder = make_system(tmp_path, TASKS, MODULES, {}, signals=SIGNALS, sysout=SYSOUT)
    for f in FILES:
        shutil.copy(robot / f, folder / "HOME" / f)
    cfg = load_system(folder)
    c = IRC5()
    system = System(cfg, c, Mounts({"HOME:": cfg.home}))
    system.cycle = "forever"  # ROS_motion restarts its cycle (ExitCycle) when a new trajectory comes
    done = threading.Event()
    ended: list = []
    runner = threading.Thread(target=lambda: ended.append(run_system_wall(
        system, seconds=BOUND_S, start=True, until=lambda s, now: "the client is done" if done.is_set() else None)),
        daemon=True)
    runner.start()
    motion, state = _connect(MOTION_PORT), _connect(STATE_PORT)
    states: list[np.ndarray] = []
    statuses: list[tuple] = []
    stop_reading = threading.Event()

    def read_states():
        r = Reader(state)
        while not stop_reading.is_set():
            try:
                t, _, _, body = r.next()
            except (OSError, ConnectionError):
                return
            if t == JOINT:
                states.append(np.array(struct.unpack_from("<i10f", body)[1:7]))
            elif t == STATUS:
                statuses.append(struct.unpack_from("<7i", body))

    reader = threading.Thread(target=read_states, daemon=True)
    reader.start()
    try:
        q0 = wait_for(lambda: [states[-1]] if states else None, BOUND_S, "the first joint state")[0]
        points = [q0 + np.array(dq) for dq in ([0.15, 0, 0, 0, 0, 0], [0.15, 0.1, -0.1, 0, 0.1, 0],
                                                    [0.0, 0.1, -0.1, 0, 0.1, 0.2])]
        replies = Reader(motion)
        seqs = [START] + list(range(1, len(points))) + [END]
        for seq, q in zip(seqs, [q0] + points):
            motion.sendall(traj_point(seq, q, 0.0 if seq == START else 1.0))
            t, comm, reply, _ = replies.next()
            assert (t, comm, reply) == (JOINT_TRAJ_PT, REPLY, 1), (t, comm, reply)

        def arrived():
            return bool(states) and np.max(np.abs(states[-1] - points[-1])) < 1e-3
        wait_for(arrived, BOUND_S, "the joint state at the trajectory's last point")
        from controller.kinematics import Kinematics

        kin = Kinematics()
        tcp = [np.array(kin.forward(q).translation) * 1000.0 for q in states]
        for i, q in enumerate(points):  # every point reached: the driver's corner zone z10 rounds the ones between
            p = np.array(kin.forward(q).translation) * 1000.0
            gap = min(float(np.linalg.norm(x - p)) for x in tcp)
            assert gap < ZONE_MM + SAMPLE_MM, f"point {i + 1}: the TCP passed {gap:.1f} mm from it"
        assert statuses and all(s[0] == 1 for s in statuses[-3:]), "the status says the drives are powered"
    finally:
        done.set()
        stop_reading.set()
        motion.close()
        state.close()
    runner.join(BOUND_S)
    assert ended == ["the client is done"], ended
    assert system.run("T_ROB1").fault is None, system.run("T_ROB1").fault
    system.close()
