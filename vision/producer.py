"""Vision room: the ONE producer actor — a stereo capture, the pipeline, a frame sink, on any clock.

The thesis's MATLAB main loop (appendix A.1), written once for both clocks (DESIGN: "two clocks, one code
path"): `ProducerActor.steps(now)` is a generator of pauses (s) that a driver sleeps — SimPy's
``env.timeout`` in simulated time (`twin run`), ``time.sleep`` on the wall clock (`twin producer`). One
cycle:

1. the left image at t0 (`StereoCapture.left`), then the acquisition's ``skew_s`` (the thesis: 0.071 s);
2. the right image at t1, then the acquisition's ``skew_s`` again;
3. the pipeline's decision (`vision.pipeline.VisualServoing.step`, with the left capture time for skew
   compensation and, in the absolute-target mode, the robot's expected position from the sink's feedback),
   then ``processing_s`` (the computation's cost in simulated time [assumed 0.05 s: the thesis gives none]);
4. when the decision sends, the frame sink's handshake (`controller.transport.base.FrameSink.send_steps`,
   which returns the text it sent).

On the wall clock each pause is shortened by the time the work before it took, so a cycle keeps the same
timing on both clocks (in simulated time the work takes no time and the pauses are exact). The actor stops
when the capture has no more images.

Overlapped (``overlap=True``, in simulated time, with a capture that has a ``worker``: a rig rendering on its own
thread, `twin.world.worker`): each image is asked for at its instant and rendered on the worker, and the
decision is computed there too, after both images; the actor takes it when ``processing_s`` has passed, so the
simulation steps on while the images are rendered. The inputs are taken at the same simulated instants (the
world's copy at each image's, the sink's feedback at the decision's), so the cycles are the same.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from vision.errors import SettingsError
from vision.pipeline import Decision, VisualServoing
from vision.sources import StereoCapture

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ProducerTiming:
    """The producer's cycle; defaults are the thesis's (A.2: 0.071 s per acquisition) and the twin's model."""

    skew_s: float = 0.071  # each acquisition, left then right
    processing_s: float = 0.05  # detection + triangulation + filters per pair [assumed: not measured]

    def __post_init__(self):
        for name in ("skew_s", "processing_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 5.0):
                raise SettingsError(f"{name} must be in [0, 5] s, got {v!r}")


@dataclass
class Cycle:
    """One cycle as the actor saw it (the loop's log and the recorder read it)."""

    k: int
    t_left: float
    t_right: float
    left: np.ndarray
    right: np.ndarray
    decision: Decision
    text: str | None = None  # the frame's text, when one was sent
    # when the sink began the step that hands the frame over (the files' commit, the socket's send): on the wall
    # clock the consumer may read the frame before that step returns, so the stamp is taken before it
    t_sent: float | None = None


class ProducerActor:
    """The producer: ``steps(now)`` drives it on a clock; ``cycles`` counts them, ``sent`` holds the vectors.

    ``home_mm``: where the robot starts in the work object (the absolute-target mode's reference until the
    first feedback). ``on_decision(cycle)`` is called after the decision, before the frame is sent;
    ``on_cycle(cycle)`` at the end of each cycle, with the text the sink sent (its ``send_steps`` returns it).
    """

    def __init__(self, capture: StereoCapture, pipeline: VisualServoing, sink, timing: ProducerTiming | None = None,
                 home_mm=None, on_decision: Callable[[Cycle], None] | None = None,
                 on_cycle: Callable[[Cycle], None] | None = None, overlap: bool = False):
        self.capture, self.pipeline, self.sink = capture, pipeline, sink
        self.worker = getattr(capture, "worker", None) if overlap else None
        self.timing = timing or ProducerTiming()
        self.home_mm = None if home_mm is None else np.asarray(home_mm, dtype=float).reshape(3)
        if pipeline.settings.absolute and self.home_mm is None:
            raise SettingsError("the absolute-target mode needs home_mm, the robot's start in the work object")
        self.on_decision, self.on_cycle = on_decision, on_cycle
        self.sent: list[np.ndarray] = []
        self.cycles = 0
        self.wall = {"capture": 0.0, "vision": 0.0, "protocol": 0.0}  # wall-clock seconds per stage

    def robot_expected(self) -> np.ndarray | None:
        """Absolute mode: the last reported position plus the vectors sent since that frame; else None."""
        if not self.pipeline.settings.absolute:
            return None
        fb = self.sink.feedback()
        moves = [v[:3] for v in self.sent]  # a pose frame's rotation fields do not move the position
        if fb is None:
            return self.home_mm + (np.sum(moves, axis=0) if moves else 0.0)
        p, n = fb
        later = moves[n - 1:]
        return np.array(p) + (np.sum(later, axis=0) if later else 0.0)

    def _capture(self, side: str, t: float):
        w = time.perf_counter()
        if self.worker is not None:
            img = getattr(self.capture, side)(t, later=True)  # a future of the worker
        else:
            img = getattr(self.capture, side)(t)
        self.wall["capture"] += time.perf_counter() - w
        return img

    def _step(self, left, right, expected, t0: float):
        """The pipeline's decision on the pair, timed (the stage "vision")."""
        w = time.perf_counter()
        decision = self.pipeline.step(left, right, expected, t0)
        self.wall["vision"] += time.perf_counter() - w
        return decision

    def _decide(self, left, right, expected, t0: float):
        """The worker's decision on the pair's images (futures the worker made before this call: done)."""
        left, right = self.worker.take(left), self.worker.take(right)
        return left, right, self._step(left, right, expected, t0)

    def steps(self, now: Callable[[], float]) -> Iterator[float]:
        """The actor as a generator of pauses (s) on the clock ``now``."""
        timing = self.timing
        k = 0
        while True:
            t0 = now()
            left = self._capture("left", t0)
            if left is None:
                return
            yield max(0.0, timing.skew_s - (now() - t0))
            t1 = now()
            right = self._capture("right", t1)
            if right is None:
                return
            yield max(0.0, timing.skew_s - (now() - t1))
            t2 = now()
            if self.worker is not None:
                job = self.worker.submit(self._decide, left, right, self.robot_expected(), t0)
                yield max(0.0, timing.processing_s - (now() - t2))
                left, right, decision = self.worker.take(job)
            else:
                decision = self._step(left, right, self.robot_expected(), t0)
                yield max(0.0, timing.processing_s - (now() - t2))
            cycle = Cycle(k, t0, t1, left, right, decision)
            if self.on_decision is not None:
                self.on_decision(cycle)
            if decision.send is not None:
                w = time.perf_counter()
                steps = self.sink.send_steps(decision.send)
                while True:
                    t_step = now()
                    try:
                        pause = next(steps)
                    except StopIteration as done:  # the sink returns the text it sent
                        cycle.text = done.value
                        break
                    self.wall["protocol"] += time.perf_counter() - w
                    yield pause
                    w = time.perf_counter()
                self.wall["protocol"] += time.perf_counter() - w
                self.sent.append(np.array(decision.send, dtype=float))
                cycle.t_sent = t_step
            log.debug("cycle %d at %.3f s: %s %s", k, t0, decision.state.value, decision.send)
            if self.on_cycle is not None:
                self.on_cycle(cycle)
            self.cycles += 1
            k += 1


def run_on_clock(actor: ProducerActor, clock, seconds: float | None = None, until=None, started=None) -> None:
    """Drive the actor on a clock with ``now()`` and ``sleep(s)`` (the wall clock) until it ends, ``seconds``
    or ``until()`` is true (``twin producer --max-frames``: an end on an event). ``started(t)`` is told the
    clock's time that is the actor's t = 0 (a record converts the actor's times with it)."""
    t_start = clock.now()
    if started is not None:
        started(t_start)
    now = lambda: clock.now() - t_start  # noqa: E731
    for pause in actor.steps(now):
        if until is not None and until():
            return
        if seconds is not None and now() + pause >= seconds:
            return
        if pause > 0:
            clock.sleep(pause)
