"""Twin room: a rig's render thread — every GL call of a rig made on one thread, in the order it was asked, so
that an image can be rendered (and the vision run on it) while the simulation goes on.

The simulated loop is one Python thread; the software rasteriser and OpenCV release the interpreter's lock
while they work. A capture takes a copy of MuJoCo's data at its instant (`Snapshots`, 5 us) on the simulation's
thread and hands the rendering to the worker (`RenderWorker.submit`); the simulation steps on and collects the
image (or the vision's decision) when its simulated time comes. The worker does what the simulation's thread did,
on an identical copy, in the same order: the images, the noise drawn and the decisions are the same bit for bit
(``tests/twin/test_worker.py``).

A GL context is current in one thread at a time: a rig with a worker makes its contexts on the worker and uses
them only there. A worker does not survive a fork (its thread and its contexts stay in the parent): it refuses,
in one line, to be used in a forked child.
"""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor

import mujoco

from twin.errors import RenderError


class RenderWorker:
    """One thread running submitted calls in order; a call's failure is raised where its result is taken
    (`take`), or by `drain` when nobody took it (a capture the run ended before using still fails the run,
    as it would have on the simulation's thread)."""

    def __init__(self, name: str = "twin-render"):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)
        self._pid = os.getpid()
        self._pending: set[Future] = set()
        self._lock = threading.Lock()
        self.busy_s = 0.0  # wall seconds the thread spent in calls
        self.waited_s = 0.0  # wall seconds the caller's thread spent waiting in `take`

    def _timed(self, fn, args):
        w = time.perf_counter()
        try:
            return fn(*args)
        finally:
            self.busy_s += time.perf_counter() - w

    def submit(self, fn, *args) -> Future:
        if os.getpid() != self._pid:
            raise RenderError("a rig's render thread does not survive a fork (its GL contexts stay in the parent "
                              "process): make the rig in the process that renders, or start processes with spawn")
        if self._pool is None:
            raise RenderError("the rig's render thread is closed")
        f = self._pool.submit(self._timed, fn, args)
        with self._lock:
            self._pending.add(f)
        return f

    def take(self, f: Future):
        """The call's result (its exception raised here), waited for."""
        with self._lock:
            self._pending.discard(f)
        if f.done():
            return f.result()
        w = time.perf_counter()  # (on the worker itself a call takes only earlier calls' results: done)
        try:
            return f.result()
        finally:
            self.waited_s += time.perf_counter() - w

    def call(self, fn, *args):
        """``fn(*args)`` on the worker, waited for."""
        return self.take(self.submit(fn, *args))

    @property
    def closed(self) -> bool:
        return self._pool is None

    def drain(self, raise_first: bool = True) -> None:
        """Wait for every call nobody took; raise the first one's failure (``raise_first``)."""
        with self._lock:
            pending, self._pending = list(self._pending), set()
        first = None
        for f in pending:
            exc = f.exception()
            if exc is not None and first is None:
                first = exc
        if first is not None and raise_first:
            raise first

    def close(self) -> None:
        if self._pool is None:
            return
        self.drain(raise_first=False)
        if os.getpid() == self._pid:
            self._pool.shutdown(wait=True)
        self._pool = None


class Snapshots:
    """Copies of a model's data, taken at a capture's instant on the simulation's thread and given back by the
    worker once rendered: as many as are in flight (2 for a stereo pair, more under motion blur)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self._free: list[mujoco.MjData] = []
        self._lock = threading.Lock()

    def take(self, data: mujoco.MjData) -> mujoco.MjData:
        with self._lock:
            d = self._free.pop() if self._free else None
        if d is None:
            d = mujoco.MjData(self.model)
        mujoco.mj_copyData(d, self.model, data)
        return d

    def give(self, d: mujoco.MjData) -> None:
        with self._lock:
            self._free.append(d)
