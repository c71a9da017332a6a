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

from controller.transport.base import ProgramLink, Transport, WallOptions
from controller.transport.files import format_frame
from controller.transport.safedir import LinkError

SETTLE_S = 1.0


def turned(q_wxyz, rxyz_deg) -> tuple[float, float, float, float]:
    """The orientation ``q`` (w, x, y, z) turned by a frame's rotation (RX, RY, RZ: ZYX Euler degrees, in the same
    frame): ``Rz Ry Rx * q``, unit, scalar first, w >= 0."""
    from scipy.spatial.transform import Rotation

    rx, ry, rz = (float(a) for a in rxyz_deg)
    r = Rotation.from_euler("ZYX", [rz, ry, rx], degrees=True) * Rotation.from_quat(q_wxyz, scalar_first=True)
    w, x, y, z = (float(a) for a in r.as_quat(scalar_first=True, canonical=True))
    return w, x, y, z


class EgmLink(ProgramLink):
    """The program's side: the sensor's address (the UDP device EGMSensor), a folder for HOME:, the targets sent."""

    transport, carries = "EGM", "targets streamed to an EGM module (egm-pose)"

    def __init__(self, directory: Path | str, sensor_addr: tuple[str, int]):
        super().__init__()
        self.dir = Path(directory)
        self.uc_devices = {"egmsensor": sensor_addr}
        self.sink: EgmSensorSink | None = None

    def bootstrap(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)

    def egm_settle(self, robot_read: int) -> float:
        """Real seconds the robot may wait for a reply the sensor has already sent (it has read ``robot_read``)."""
        s = self.sink
        return SETTLE_S if s is not None and s.replies > robot_read else 0.0


class _Targets:
    """The sensor's targets, on either clock: each frame's vector added to the pose the robot reported last
    (`feedback`), and the pose to stream (`goal`): the target, or the robot's own pose until a frame came."""

    def __init__(self, digits: int = 0):
        self.digits = digits
        self.sent = 0
        self.unbased = 0  # frames that came before the robot's first EgmRobot: no pose to add them to
        self.robot_pos: np.ndarray | None = None
        self.robot_orient = None
        self.orient0 = None
        self.target: np.ndarray | None = None
        self.target_orient = None  # the streamed target's orientation, once a pose vector came (else orient0)
        self.link: EgmLink | None = None
        self._fb_pos: np.ndarray | None = None  # the position feedback() last gave the producer
        self._fb_orient = None  # and the orientation reported with it

    def in_flight(self) -> bool:
        return False

    def _observe(self, pos, orient) -> None:
        self.robot_pos = np.array(pos, dtype=float)
        self.robot_orient = tuple(float(x) for x in orient)
        if self.orient0 is None:
            self.orient0 = self.robot_orient

    def _goal(self):
        """(position, orientation) to stream: the target, or the robot's own reported pose (a hold)."""
        p = self.target if self.target is not None else self.robot_pos
        o = self.target_orient if self.target_orient is not None else self.orient0
        return p, o

    def _forget(self) -> None:
        """A new EGM run on the controller: the old target is not the robot's any more; hold until the next frame."""
        self.target = self.target_orient = None
        self.orient0 = self.robot_orient
        self._fb_pos = self._fb_orient = None

    def feedback(self):
        if self.robot_pos is None:
            return None
        self._fb_pos = self.robot_pos.copy()
        self._fb_orient = self.robot_orient
        return tuple(float(x) for x in self.robot_pos), self.sent

    def _aim(self, v) -> str:
        text = format_frame(v, self.digits or None)
        base = self._fb_pos if self._fb_pos is not None else self.robot_pos  # absolute mode: the feedback it used
        v = np.asarray(v, dtype=float)
        if base is not None:
            self.target = base + v[:3]
            if v.shape[0] == 6:
                o = self._fb_orient if self._fb_pos is not None else self.robot_orient
                self.target_orient = turned(o, v[3:])
        else:
            self.unbased += 1
        self.sent += 1
        if self.link is not None:
            self.link.received.append(text)
        return text

    def send_steps(self, v):
        """No handshake: the vector becomes the streamed target at once (returns its text)."""
        return self._aim(v)
        yield  # a generator without pauses


class EgmSensorSink(_Targets):
    """The sensor in simulated time: its own UDP socket, stepped by SimPy (`process`)."""

    def __init__(self, poll_s: float = 0.004, digits: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = self.sock.getsockname()
        self.poll_s = poll_s
        super().__init__(digits)
        self.replies = 0
        self.robot_addr = None
        self.robot_sent = None  # callable: how many EgmRobot the robot has sent (in-process)
        self.robot_messages = 0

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
            self._observe((c.pos.x, c.pos.y, c.pos.z), (c.orient.u0, c.orient.u1, c.orient.u2, c.orient.u3))

    def _reply(self) -> None:
        from controller.egm.messages import EgmSensor

        if self.robot_addr is None or self.robot_pos is None:
            return
        p, o = self._goal()
        m = EgmSensor()
        m.header.seqno = self.replies + 1
        m.header.mtype = 3  # MSGTYPE_CORRECTION
        m.planned.cartesian.pos.x, m.planned.cartesian.pos.y, m.planned.cartesian.pos.z = (float(x) for x in p)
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


#: The sensor's port the thesis-era examples and abb-robot-client use (the UDPUC device's remote port) [doc: the
#: library's default; the controller's device is configured to it].
EGM_PORT = 6510
#: The robot stream silent this long is named once by the sensor (the controller's cycle is 4 ms) [assumed].
SILENT_S = 0.5


class EgmSensorStream(_Targets):
    """The EGM sensor on the wall clock (`twin producer --transport egm`), built on abb-robot-client's `EGM` class:
    its parsing of `EgmRobot` and its `send_to_robot_cart`. A thread answers each `EgmRobot` at once with the pose to
    stream (the target, or the robot's own reported pose: a hold), so the controller sees one `EgmSensor` a cycle
    however long the vision takes; the producer's `send_steps` only moves the target.

    What the library leaves to its user is done here:

    - the socket is bound to ``listen`` (the loopback by default; the library binds every interface);
    - only datagrams from ``controller`` (a host) are the robot's: another sender's (which the library would answer,
      and send every later target to) is counted and named, and the robot's address is kept; while the stream lives
      its address and port are pinned: a datagram from another port of the same host is a stranger's too, counted
      and never answered, until the stream has been silent ``silent_s`` (then it is a restarted controller's);
    - a datagram that is not an `EgmRobot` is counted and named, not raised out of the thread;
    - the sequence numbers go 1, 2, 3, ... (the library's `send_to_robot_cart` counts two a message);
    - the controller's own watchdog is its CommTimeout: this answers every cycle, vision or none; the sensor's is
      ``silent_s``: a stream silent that long is named, and a stream that comes back from another port, or with
      its sequence number started again, is a new EGM run: the old target is dropped and the robot held where it
      reports itself until the next frame (a restarted controller is not sent a target made for the old one).

    ``events``: (monotonic s, text) of what was named, each also given to ``on_event``.
    """

    def __init__(self, listen: tuple[str, int] = ("127.0.0.1", EGM_PORT), controller: str = "127.0.0.1",
                 digits: int = 0, silent_s: float = SILENT_S, on_event=None):
        import threading
        import time

        from abb_robot_client.egm import EGM

        class BoundEGM(EGM):  # the library's class on a socket bound where the user said
            def __init__(self, addr):
                self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                try:
                    self.socket.bind(addr)
                except OSError as exc:
                    self.socket.close()
                    raise LinkError(f"the EGM sensor cannot listen on {addr[0]}:{addr[1]} ({exc.strerror}): "
                                    "give a free local address with --listen HOST:PORT") from None
                self.send_sequence_number = 0
                self.egm_addr = None
                self.count = 0

        super().__init__(digits)
        self.egm = BoundEGM(listen)
        self.addr = self.egm.socket.getsockname()
        self.controller = socket.gethostbyname(controller)
        self.silent_s = silent_s
        self.on_event = on_event
        self.events: list[tuple[float, str]] = []
        self.replies = self.robot_messages = self.foreign = self.malformed = self.restarts = 0
        self.pinned = 0  # of the foreign: from the controller's host, another port, while its stream lived
        self.robot_addr: tuple[str, int] | None = None
        self.robot_seq: int | None = None
        self.last_rx: float | None = None
        self.silent = False
        from controller.egm.robot import CycleStats

        self.arrivals = CycleStats()  # the robot's period as the sensor sees it
        self.latency_s: list[float] = []  # a frame to the first EgmRobot whose planned pose moved (the reference)
        self._planned = None  # the planned position of the last EgmRobot
        self._pending = None  # (monotonic s, planned position then) of the frame not yet seen in the reference
        self.first = threading.Event()  # the robot's first EgmRobot came
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._clock = time.monotonic
        self._thread = threading.Thread(target=self._serve, name="egm-sensor", daemon=True)
        self._thread.start()

    def _event(self, text: str) -> None:
        self.events.append((self._clock(), text))
        if self.on_event is not None:
            self.on_event(text)

    def wait_for_robot(self, timeout_s: float | None) -> None:
        """Until the controller's first `EgmRobot` (`LinkError` naming the address after ``timeout_s``)."""
        if not self.first.wait(timeout_s):
            raise LinkError(f"no EgmRobot from the controller ({self.controller}) at {self.addr[0]}:{self.addr[1]} in "
                            f"{timeout_s:g} s: is an EGM module running (egm-pose), its UDP device EGMSensor set to this "
                            "address, and --controller its host?")

    def send_steps(self, v):
        with self._lock:
            text = self._aim(v)
            if self._planned is not None and np.any(np.asarray(v, dtype=float)[:3]):
                self._pending = (self._clock(), self._planned)
            return text
        yield  # a generator without pauses

    def feedback(self):
        with self._lock:
            return super().feedback()

    def _serve(self) -> None:
        egm = self.egm
        while not self._stop.is_set():
            try:
                ok, st = egm.receive_from_robot(timeout=0.05)
            except Exception:  # noqa: BLE001 - protobuf's DecodeError and others on a datagram that is not EgmRobot
                self.malformed += 1
                egm.egm_addr = self.robot_addr
                if self.malformed in (1, 10, 100, 1000):
                    self._event(f"EGM: a datagram that is not an EgmRobot message refused ({self.malformed} so far)")
                continue
            now = self._clock()
            if not ok:
                if self.last_rx is not None and not self.silent and now - self.last_rx > self.silent_s:
                    self.silent = True
                    self._event(f"EGM: the controller's stream has been silent for {self.silent_s:g} s")
                continue
            addr = egm.egm_addr
            if addr is None or addr[0] != self.controller:
                self.foreign += 1
                egm.egm_addr = self.robot_addr
                if self.foreign in (1, 10, 100, 1000):
                    self._event(f"EGM: a datagram from {addr[0] if addr else '?'}:{addr[1] if addr else '?'} refused: "
                                f"not the controller {self.controller} ({self.foreign} so far)")
                continue
            if st.cartesian is None:
                self.malformed += 1
                continue
            seq = int(st.robot_message.header.seqno)
            live = self.robot_addr is not None and self.last_rx is not None and now - self.last_rx <= self.silent_s
            if live and addr != self.robot_addr:  # the stream is pinned while it lives: another port is a stranger
                self.foreign += 1
                self.pinned += 1
                egm.egm_addr = self.robot_addr
                if self.pinned in (1, 10, 100, 1000):
                    self._event(f"EGM: a datagram from {addr[0]}:{addr[1]} refused: the controller's stream comes from "
                                f"{self.robot_addr[0]}:{self.robot_addr[1]} ({self.pinned} so far; another port is "
                                f"taken only after {self.silent_s:g} s of silence)")
                continue
            with self._lock:
                self._observe(*st.cartesian)
                if self.robot_addr is not None and (addr != self.robot_addr or seq <= self.robot_seq):
                    self.restarts += 1
                    self._forget()
                    self._event(f"EGM: a new stream from {addr[0]}:{addr[1]} (the controller's EGM run started again):"
                                " the old target dropped, the robot held where it is until the next frame")
                elif self.silent:
                    self._event("EGM: the controller's stream is back")
                self.silent = False
                self.robot_addr, self.robot_seq, self.last_rx = addr, seq, now
                self.robot_messages += 1
                self.arrivals.tick(now)
                if st.cartesian_planned is not None:
                    self._planned = st.cartesian_planned[0]
                    if self._pending is not None and np.abs(self._planned - self._pending[1]).max() > 1e-3:
                        self.latency_s.append(now - self._pending[0])
                        self._pending = None
                pos, orient = self._goal()
            egm.send_sequence_number = self.replies  # the library adds one before and one after the message's
            egm.send_to_robot_cart(pos, orient)
            self.replies += 1
            self.first.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.egm.close()


class EgmTransport(Transport):
    name = "egm"
    help = "the vision's targets streamed over EGM, UDP on the controller's 4 ms cycle (program egm-pose)"
    programs = {"ball": "egm-pose", "strict": "egm-pose", "pose": "egm-pose"}
    listens = True

    def simulated(self, directory, names, feedback, producer_poll_s, consumer_poll_s, digits):
        sink = EgmSensorSink(digits=digits)
        link = EgmLink(directory, sink.addr)
        link.sink, sink.link = sink, link
        return sink, link

    def open_early(self, o: WallOptions):
        """The sensor's thread answers the 4 ms cycle: it starts before the producer lowers its priority."""
        return EgmSensorStream(o.listen or ("127.0.0.1", EGM_PORT),
                               o.controller[0] if o.controller else "127.0.0.1", on_event=o.on_event)

    def producer_sink(self, o: WallOptions, early):
        early.digits = o.digits
        return early, (f"the controller {early.controller}'s EGM stream at {early.addr[0]}:{early.addr[1]} (the UDP "
                       "device EGMSensor); waiting for its first EgmRobot"), None

    def wait_ready(self, sink, timeout_s: float | None) -> None:
        sink.wait_for_robot(timeout_s)

    def summary(self, sink) -> str:
        text = (f"; EGM: {sink.replies} EgmRobot answered, {sink.restarts} restart(s) of the stream, {sink.unbased} "
                f"frame(s) before the robot's first pose, {sink.foreign} datagram(s) from other senders, "
                f"{sink.malformed} malformed")
        if sink.arrivals.n:
            lat = np.array(sink.latency_s) * 1000.0
            text += (f"\nEGM at the sensor: the robot's {sink.arrivals.line()}"
                     + (f"; a frame to the robot's reference: p50 {np.percentile(lat, 50):.1f} ms, max {lat.max():.1f} "
                        f"ms over {lat.size} frame(s)" if lat.size else ""))
        return text

    def consumer_link(self, o: WallOptions):
        """The module's own files in the folder (RapidFileSource: HOME:), the sensor a UDP device of the controller."""
        from controller.irc5.files import RapidFileSource
        from controller.transport.files import LinkNames

        link = RapidFileSource(o.directory, LinkNames(buffer=o.buffer), poll_s=o.poll_s)
        link.uc_devices = {"egmsensor": o.sensor or ("127.0.0.1", EGM_PORT)}
        return link

    def consumer_where(self, o: WallOptions) -> str:
        host, port = o.sensor or ("127.0.0.1", EGM_PORT)
        return f"streaming EGM to the sensor {host}:{port} (the UDP device EGMSensor)"

    port_kind = "udp"

    def command_options(self, directory, port):
        return (["--dir", str(directory), "--transport", self.name, "--egm", f"127.0.0.1:{port}"],
                ["--transport", self.name, "--listen", f"127.0.0.1:{port}"])


EGM = EgmTransport()
