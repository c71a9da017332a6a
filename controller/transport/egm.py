"""Controller room: the vision's targets streamed over EGM — the sensor's side of `controller.egm.robot`, as a
producer transport for the closed loop (`twin run --transport egm --program egm-pose`).

`EgmSensorSink` is the producer's end (a `controller.transport.base.FrameSink`): each vision decision's vector
``v`` (mm, in Wobj_camera) is added to the robot's position last reported in `EgmRobot`, which makes it an
absolute target (the absolute-target mode; with the thesis's relative preset it is CRobT + Offs, as the files
do); `feedback()` is that reported position. Its `process(env)` is the sensor's 4 ms loop under SimPy: read the
robot's `EgmRobot` datagrams, answer each cycle with an `EgmSensor` holding the target pose, or the robot's own pose
until the vision has a target. A 3-component vector keeps the orientation the robot had when EGM started; a pose
vector ``(X, Y, Z, RX, RY, RZ)`` (`controller.transport.files.POSE_FIELDS`: ZYX Euler degrees in Wobj_camera) turns
the orientation the robot reported with the position it was added to: the target's quaternion is
``OrientZYX(RZ, RY, RX) * q_reported``, scalar first, normalised, in the hemisphere q1 >= 0. `EgmLink` is what the
controller sees: the UDP unicast device ``EGMSensor`` at the sensor's address, a folder for its file devices.
Both ends live in one process under SimPy; each says when a datagram is on its way, so the run is deterministic.
"""

from __future__ import annotations

import select
import socket
from pathlib import Path

import numpy as np

from controller.transport.files import format_frame

SETTLE_S = 1.0


def turned(q_wxyz, rxyz_deg) -> tuple[float, float, float, float]:
    """The orientation ``q`` (w, x, y, z) turned by a frame's rotation (RX, RY, RZ: ZYX Euler degrees, in the same
    frame): ``Rz Ry Rx * q``, unit, scalar first, w >= 0."""
    from scipy.spatial.transform import Rotation

    rx, ry, rz = (float(a) for a in rxyz_deg)
    r = Rotation.from_euler("ZYX", [rz, ry, rx], degrees=True) * Rotation.from_quat(q_wxyz, scalar_first=True)
    w, x, y, z = (float(a) for a in r.as_quat(scalar_first=True, canonical=True))
    return w, x, y, z


class EgmLink:
    socket_frames = False

    def __init__(self, directory: Path | str, sensor_addr: tuple[str, int]):
        self.dir = Path(directory)
        self.uc_devices = {"egmsensor": sensor_addr}
        self.received: list[str] = []
        self.sink: EgmSensorSink | None = None

    def bootstrap(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)

    def report(self, c, p, frames: int) -> None:
        return None

    def egm_settle(self, robot_read: int) -> float:
        """Real seconds the robot may wait for a reply the sensor has already sent (it has read ``robot_read``)."""
        s = self.sink
        return SETTLE_S if s is not None and s.replies > robot_read else 0.0

    def take(self, c):
        from controller.errors import ControllerError

        raise ControllerError("the EGM transport streams targets to an EGM module (egm-pose); the Python programs "
                              "read files")


class EgmSensorSink:
    def __init__(self, poll_s: float = 0.004, digits: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = self.sock.getsockname()
        self.poll_s, self.digits = poll_s, digits
        self.sent = 0
        self.replies = 0
        self.robot_addr = None
        self.robot_sent = None  # callable: how many EgmRobot the robot has sent (in-process)
        self.robot_pos: np.ndarray | None = None
        self.robot_orient = None
        self.orient0 = None
        self.target: np.ndarray | None = None
        self.link: EgmLink | None = None
        self.robot_messages = 0
        self._fb_pos: np.ndarray | None = None  # the position feedback() last gave the producer
        self._fb_orient = None  # and the orientation reported with it
        self.target_orient = None  # the streamed target's orientation, once a pose vector came (else orient0)

    def in_flight(self) -> bool:
        return False

    def feedback(self):
        if self.robot_pos is None:
            return None
        self._fb_pos = self.robot_pos.copy()
        self._fb_orient = self.robot_orient
        return tuple(float(x) for x in self.robot_pos), self.sent

    def send_steps(self, v):
        """No handshake: the vector becomes the streamed target at once (returns its text)."""
        text = format_frame(v, self.digits or None)
        base = self._fb_pos if self._fb_pos is not None else self.robot_pos  # absolute mode: the feedback it used
        v = np.asarray(v, dtype=float)
        if base is not None:
            self.target = base + v[:3]
            if v.shape[0] == 6:
                o = self._fb_orient if self._fb_pos is not None else self.robot_orient
                self.target_orient = turned(o, v[3:])
        self.sent += 1
        if self.link is not None:
            self.link.received.append(text)
        return text
        yield  # a generator without pauses

    def _read(self) -> None:
        from controller.egm.messages import EgmRobot

        wait = SETTLE_S if self.robot_sent is not None and self.robot_sent() > self.robot_messages else 0.0
        while True:
            r, _, _ = select.select([self.sock], [], [], wait)
            if not r:
                return
            wait = 0.0
            data, addr = self.sock.recvfrom(65536)
            m = EgmRobot()
            m.ParseFromString(data)
            self.robot_messages += 1
            self.robot_addr = addr
            c = m.feedBack.cartesian
            self.robot_pos = np.array([c.pos.x, c.pos.y, c.pos.z])
            self.robot_orient = (c.orient.u0, c.orient.u1, c.orient.u2, c.orient.u3)
            if self.orient0 is None:
                self.orient0 = self.robot_orient

    def _reply(self) -> None:
        from controller.egm.messages import EgmSensor

        if self.robot_addr is None or self.robot_pos is None:
            return
        p = self.target if self.target is not None else self.robot_pos
        m = EgmSensor()
        m.header.seqno = self.replies + 1
        m.header.mtype = 3  # MSGTYPE_CORRECTION
        m.planned.cartesian.pos.x, m.planned.cartesian.pos.y, m.planned.cartesian.pos.z = (float(x) for x in p)
        o = self.target_orient if self.target_orient is not None else self.orient0
        m.planned.cartesian.orient.u0, m.planned.cartesian.orient.u1 = o[0], o[1]
        m.planned.cartesian.orient.u2, m.planned.cartesian.orient.u3 = o[2], o[3]
        self.sock.sendto(m.SerializeToString(), self.robot_addr)
        self.replies += 1

    def process(self, env):
        """The sensor's loop under SimPy: every 4 ms, read the robot and answer."""
        while True:
            self._read()
            self._reply()
            yield env.timeout(self.poll_s)

    def close(self) -> None:
        self.sock.close()
