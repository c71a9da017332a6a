"""Controller room: the transport seam — what a producer sends frames into and what a RAPID program takes
them from, in the generator style of the file protocol (a wait is a generator the driver of a clock steps).

Three protocols; a transport provides a pair of ends (a `FrameSink` for the producer, a `FrameSource` for
the controller's program) and may carry the robot's position back (`Feedback`):

- `FrameSink.send_steps(v)`: a generator of poll pauses (s) that delivers the relative vector ``v`` (mm) and
  returns the text it sent;
  ``sent`` counts the frames delivered, ``in_flight()`` says whether one is written and not yet taken, and
  ``feedback()`` is the robot's last reported position (mm, work object) with the number of frames the
  controller had read then, or None.
- `FrameSource` (used by a RAPID program): ``bootstrap()`` before the program starts; ``take(c)`` a
  generator that yields the controller's `Wait` requests until a frame is there and returns it as an open
  RAPID file device (`controller.irc5.files.IODev`, read with ReadStr); ``release(c)`` tells the producer
  the frame is consumed; ``report(c, p, frames)`` carries the robot's position back (a no-op without
  feedback); ``received`` holds the text of every frame taken, in order.
- `Feedback`: ``read()`` the last report, or None.

The thesis's files are `controller.transport.files` (producer) and `controller.irc5.files` (the program's
side, through RAPID's file instructions). A transport in a few lines lives in the tests
(``tests/controller/test_transport_seam.py``): nothing in the controller API or the loop changes for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Protocol, runtime_checkable

from controller.transport.safedir import LinkError


@runtime_checkable
class Feedback(Protocol):
    def read(self) -> tuple[tuple[float, float, float], int] | None: ...


@runtime_checkable
class FrameSink(Protocol):
    sent: int

    def send_steps(self, v) -> Iterator[float]: ...

    def in_flight(self) -> bool: ...

    def feedback(self) -> tuple[tuple[float, float, float], int] | None: ...


@runtime_checkable
class FrameSource(Protocol):
    received: list[str]

    def bootstrap(self) -> None: ...

    def take(self, c): ...

    def release(self, c) -> None: ...

    def report(self, c, p, frames: int) -> None: ...


class ProgramLink:
    """What an interpreted RAPID program (`controller.rapid.lang.interp.Task`) tells the transport it runs
    beside, and asks of it: a concrete base whose every hook does nothing, so that a transport overrides only
    what it carries and a program may run with no link at all (the task then holds a plain `ProgramLink`).

    - ``names``: the handshake's file names (`controller.transport.files.LinkNames`), or None: opening
      ``names.buffer`` counts a frame (its text appended to ``received``), finding ``names.semaphore_a`` stamps
      its latency;
    - ``received``: the frames' texts, in order;
    - ``socket_frames``: True when every SocketReceive line is a frame (the thesis-socket program);
    - ``uc_devices``: the UDP unicast devices the transport provides (EGM's sensor), by name;
    - ``expects(what)``: how long (real s) a socket poll may block because a frame is on its way (0 keeps a
      simulated run deterministic);
    - ``on_ack(text)``: the program answered on its socket (SocketSend);
    - ``report(c, p, frames)``: the robot's position after each CRobT, for a producer's feedback;
    - ``egm_settle(robot_read)``: how EGM's run waits for its first target (`controller.egm.robot`);
    - ``take(c)`` / ``release(c)``: the Python programs' frames (`controller.programs`) — only a `FrameSource`
      (the thesis's files, `controller.irc5.files.RapidFileSource`) has them; here they refuse with the reason.
    A controller built from a system folder (`controller.irc5.system`) runs its tasks with no link.
    """

    names = None
    socket_frames = False
    #: what the refusal of take() says: the transport, and what it carries
    transport = "this"
    carries = "frames for a RAPID module"

    def __init__(self):
        self.received: list[str] = []
        self.uc_devices: dict[str, tuple[str, int]] = {}

    def bootstrap(self):
        return None

    def expects(self, what: str) -> float:
        return 0.0

    def on_ack(self, text: str) -> None:
        return None

    def report(self, c, p, frames: int) -> None:
        return None

    def egm_settle(self, robot_read: int) -> float:
        return 0.0

    def take(self, c):
        from controller.errors import ControllerError

        raise ControllerError(f"the {self.transport} transport carries {self.carries}; the Python programs read files")

    def release(self, c) -> None:
        return None


@dataclass(frozen=True)
class WallOptions:
    """What a command on the wall clock gives a transport (`twin producer`, `twin consumer`): the handshake
    folder and the buffer's name (the files'), the robot's position file, the controller's address (a host and
    perhaps a port) and the address the producer listens on (EGM's sensor), how long to wait, the frames' digits,
    whether the preset is the absolute-target mode, and where to tell what happened."""

    directory: Path | None = None
    buffer: str = "Coordinates.txt"
    feedback: str | None = None
    controller: tuple | None = None
    listen: tuple | None = None
    timeout_s: float | None = None
    poll_s: float = 0.2
    digits: int = 0
    absolute: bool = False
    socket_port: int = 1025
    sensor: tuple | None = None
    on_event: Callable[[str], None] | None = None


class Transport:
    """One way frames go from the vision to the controller: a name, what it carries, and how each side makes its
    end — in simulated time (`simulated`: both ends, for `twin.experiment.loop`), and on the wall clock (the
    producer's sink and the consumer's link, for `twin producer` and `twin consumer`). Every command reads the
    transports from `controller.transport.registry.TRANSPORTS`; a new transport is a subclass in a file of its
    own and its line in the registry."""

    name = ""
    help = ""  # one line for --help: what it is and its default program
    feedback = False  # it carries the robot's position back (the absolute-target mode needs it)
    #: the default program: for the ball, the ball with strict frames, the pose target
    programs = {"ball": "thesis", "strict": "thesis-strict", "pose": "thesis-pose"}

    def default_program(self, pose: bool = False, strict: bool = False) -> str:
        return self.programs["pose" if pose else "strict" if strict else "ball"]

    def simulated(self, directory: Path, names, feedback: str | None, producer_poll_s: float,
                  consumer_poll_s: float, digits: int):
        """The producer's `FrameSink` and the program's link, both in simulated time."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the wall clock
    def check(self, o: WallOptions) -> None:
        """Refuse options this transport does not take (`LinkError`), before any rendering or calibration."""
        if o.feedback and not self.feedback:
            raise LinkError(f"--feedback is the files' (the robot's position beside the buffer): {self.name} "
                            "carries its own or none")
        if o.listen and not self.listens:
            raise LinkError(f"--listen is the EGM sensor's address: {self.name} does not listen")

    listens = False  # the producer's end listens on an address (--listen)
    watched = False  # the consumer's end is the files' handshake: bootstrapped, watched, its module's names checked

    def check_producer(self, o: WallOptions) -> None:
        """`check`, and what the producer's end needs (a folder, a name), before any rendering or calibration."""
        self.check(o)

    def open_early(self, o: WallOptions):
        """An end the producer opens before it lowers its priority (a thread that must keep a cycle), or None."""
        return None

    def producer_sink(self, o: WallOptions, early):
        """The producer's sink on the wall clock and where it sends, in words."""
        raise NotImplementedError

    def wait_ready(self, sink, timeout_s: float | None) -> None:
        """Before the first frame (EGM: the robot's first message)."""
        return None

    def summary(self, sink) -> str:
        """What the producer's end counted, for the end of a run ("" for nothing more than the frames sent)."""
        return ""

    def consumer_link(self, o: WallOptions):
        """The program's link on the wall clock (`twin consumer`)."""
        raise NotImplementedError

    def command_options(self, directory: Path, port: int | None) -> tuple[list[str], list[str]]:
        """The options that join `twin consumer` and `twin producer` over this transport (the folder, and the port
        where ``port_kind`` asks for one): (the consumer's, the producer's)."""
        return ["--dir", str(directory), "--transport", self.name], ["--dir", str(directory), "--transport", self.name]

    #: the port a pair of commands needs: None, "tcp" or "udp"
    port_kind: str | None = None

    def consumer_where(self, o: WallOptions) -> str:
        """Where the consumer's program takes its frames, in words."""
        return str(o.directory)
