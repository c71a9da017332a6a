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

from typing import Iterator, Protocol, runtime_checkable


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


class ProgramLink(Protocol):
    """What an interpreted RAPID program (`controller.rapid.lang.interp.Task`) asks of the transport it runs
    beside, every member optional (the Task reads each with a default, so a program may run with no link):

    - ``names``: the handshake's file names (`controller.transport.files.LinkNames`): opening ``names.buffer``
      counts a frame (its text appended to ``received``), finding ``names.semaphore_a`` stamps its latency;
    - ``received``: the frames' texts, in order;
    - ``socket_frames``: True when every SocketReceive is a frame (the thesis-socket program);
    - ``expects(what)``: how long (real s) a socket poll may block because a frame is on its way (0 keeps a
      simulated run deterministic);
    - ``on_ack(text)``: the program answered on its socket (SocketSend);
    - ``report(c, p, frames)``: the robot's position after each CRobT, for a producer's feedback;
    - ``egm_settle``: how EGM's run waits for its first target (`controller.egm.robot`).
    A controller built from a system folder (`controller.irc5.system`) runs its tasks with no link.
    """

    received: list[str]
