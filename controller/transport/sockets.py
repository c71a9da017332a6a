"""Controller room: the thesis's frames over a TCP socket — the way forward its conclusion names (RAPID socket
messaging) — for the RAPID module ``thesis-socket`` (`controller/programs/rapid/thesis_socket.mod`).

The robot is the server (SocketBind/SocketListen/SocketAccept on loopback); the producer connects and sends
one frame ``X:Y:Z`` and a line feed, exactly the file protocol's text; the module answers ``ACK`` once it holds
the vector, which is semaphore B's role: the producer sends the next frame only after the ACK of the last.

`SocketProducer` is the producer's end (a `controller.transport.base.FrameSink`). `SocketLink` is what the
RAPID module's controller sees of the transport: the port its SocketBind uses, a folder for its file
devices, the frames it received (for the run's metrics). Under a simulated clock both ends live in one
process; each tells the other when data is on its way (`expects`), so that a poll which would see it a few
microseconds later waits for it instead, and the simulated run stays deterministic.
"""

from __future__ import annotations

import logging
import select
import socket
from pathlib import Path

from controller.transport.base import ProgramLink, Transport, WallOptions
from controller.transport.files import format_frame
from controller.transport.safedir import LinkError

log = logging.getLogger(__name__)

ACK = b"ACK"
#: How long (real s) an end blocks for data the other end has already sent (loopback delivers at once).
SETTLE_S = 1.0


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class SocketLink(ProgramLink):
    """The program's side: the port, a folder for HOME:/pc1:, what the module received."""

    socket_frames = True  # the interpreter counts what SocketReceive returns as frames
    transport, carries = "socket", "frames for a RAPID module (thesis-socket)"

    def __init__(self, directory: Path | str, port: int, host: str = "127.0.0.1"):
        super().__init__()
        self.dir = Path(directory)
        self.port, self.host = port, host
        self.acks_sent = 0
        self.producer: SocketProducer | None = None

    def bootstrap(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)

    def on_ack(self, text: str) -> None:
        if text.startswith(ACK.decode()):
            self.acks_sent += 1

    def expects(self, what: str) -> float:
        pr = self.producer
        if pr is None:
            return 0.0
        if what == "SocketAccept" and pr.connected and not pr.accepted_hint:
            pr.accepted_hint = True
            return SETTLE_S
        if what == "SocketReceive" and pr.sent > len(self.received):
            return SETTLE_S
        return 0.0


#: Reconnection: the pause after a refused or dropped connection doubles from the poll period up to this (s).
BACKOFF_MAX_S = 2.0


class SocketProducer:
    """The producer's end: connect (again while refused, the pause doubling up to `BACKOFF_MAX_S`), wait for the last
    frame's ACK, send the next. A connection the controller drops is connected again; a frame it held unacknowledged
    is not sent again (the module may have moved by it: at most once), and is counted in ``dropped``. With
    ``timeout_s`` a controller that refuses the connection for that long is a `LinkError` naming its address."""

    def __init__(self, port: int, host: str = "127.0.0.1", poll_s: float = 0.01, digits: int = 0,
                 link: SocketLink | None = None, timeout_s: float | None = None):
        self.addr = (host, port)
        self.poll_s, self.digits = poll_s, digits
        self.timeout_s = timeout_s
        self.sock: socket.socket | None = None
        self.sent = 0
        self.acked = 0
        self.dropped = 0  # frames sent on a connection that was lost before their ACK
        self.connected = False
        self.accepted_hint = False
        self.link = link
        if link is not None:
            link.producer = self

    def _connect(self) -> bool:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(SETTLE_S)
        try:
            s.connect(self.addr)
        except OSError:
            s.close()
            return False
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        self.sock, self.connected = s, True
        return True

    def _read_acks(self) -> None:
        wait = SETTLE_S if self.link is not None and self.link.acks_sent > self.acked else 0.0
        r, _, _ = select.select([self.sock], [], [], wait)
        if not r:
            return
        try:
            data = self.sock.recv(4096)
        except OSError:
            data = b""
        if not data:
            self._dropped()
            return
        self.acked += data.count(ACK)

    def _dropped(self) -> None:
        """The controller closed the connection: the frame in flight, if any, is not sent again."""
        lost = self.sent - self.acked
        log.warning("the controller at %s:%d closed the connection%s; connecting again", *self.addr,
                    f" with {lost} frame(s) unacknowledged (not sent again)" if lost else "")
        self.dropped += lost
        self.acked = self.sent
        self.sock.close()
        self.sock, self.connected = None, False

    def _connect_steps(self):
        """Pauses until connected: the pause doubles up to `BACKOFF_MAX_S`; `LinkError` after ``timeout_s``."""
        pause, waited = self.poll_s, 0.0
        while not self._connect():
            if self.timeout_s and waited >= self.timeout_s:
                raise LinkError(f"the controller at {self.addr[0]}:{self.addr[1]} refused the connection for "
                                f"{waited:.0f} s: is its socket module (thesis-socket) running and listening there?")
            yield pause
            waited += pause
            pause = min(BACKOFF_MAX_S, pause * 2.0) if self.timeout_s is not None else pause

    def in_flight(self) -> bool:
        return self.sent > self.acked

    def feedback(self):
        return None

    def send_steps(self, v):
        """Poll pauses (s) until connected and the last frame is acknowledged; then send: returns the text."""
        text = format_frame(v, self.digits or None)
        while True:
            if not self.connected:
                yield from self._connect_steps()
            self._read_acks()
            if not self.connected:
                continue
            if self.acked >= self.sent:
                break
            yield self.poll_s
        self.sent += 1
        try:
            self.sock.sendall(text.encode("latin-1"))
        except OSError:  # the connection went between the ACK and this frame: the frame is lost with it (counted
            self._dropped()  # in `dropped`, not sent again), the next frame connects again
        return text

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()


class SocketTransport(Transport):
    name = "socket"
    help = "frames over TCP to the module's SocketBind (program thesis-socket; thesis-pose-socket for the pose target)"
    programs = {"ball": "thesis-socket", "strict": "thesis-socket", "pose": "thesis-pose-socket"}
    default_port = 1025  # thesis-socket's SocketBind

    def simulated(self, directory, names, feedback, producer_poll_s, consumer_poll_s, digits):
        if feedback is not None:
            raise LinkError("the socket transport carries no feedback: use the files for the absolute-target mode")
        port = free_port()
        link = SocketLink(directory, port)
        return SocketProducer(port, poll_s=producer_poll_s, digits=digits, link=link), link

    def producer_sink(self, o: WallOptions, early):
        if o.absolute:
            raise LinkError("the absolute-target mode needs the robot's position: the socket carries none; use "
                            "--transport files with a relative preset's counterpart, or a relative preset")
        host, port = o.controller or ("127.0.0.1", self.default_port)
        port = self.default_port if port is None else port
        sink = SocketProducer(port, host, poll_s=0.01, digits=o.digits, timeout_s=o.timeout_s)
        return sink, f"the controller at {host}:{port} (socket)", None

    def summary(self, sink) -> str:
        return f", {sink.dropped} on connections the controller dropped before its ACK" if sink.dropped else ""

    def consumer_link(self, o: WallOptions):
        return SocketLink(o.directory, o.socket_port)

    def consumer_where(self, o: WallOptions) -> str:
        return f"listening on 127.0.0.1:{o.socket_port} (socket)"

    port_kind = "tcp"

    def command_options(self, directory, port):
        return (["--dir", str(directory), "--transport", self.name, "--socket-port", str(port)],
                ["--transport", self.name, "--controller", f"127.0.0.1:{port}"])


SOCKET = SocketTransport()
