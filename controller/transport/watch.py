"""Controller room: the consumer's watch over a handshake directory on the wall clock — no silent wait.

`LinkWatch` runs between the steps of the controller's program (`controller.irc5.drivers.run_wall`), at most
every ``period_s``, whatever the program is (the thesis's RAPID module, a user's): it raises an event when
no frame has arrived for ``idle_s`` (and again each time the wait doubles), saying which side the handshake
waits for, and applies the lost-semaphore rule (`controller.transport.files.LostSemaphoreRule`), with an event
when it re-creates semaphoreB. Both are the twin's additions [twin]: a real IRC5 running the thesis's program
waits silently.
"""

from __future__ import annotations

import logging
import math

from controller.irc5.events import EventCode
from controller.transport.files import LOST_S, LinkError, LostSemaphoreRule

log = logging.getLogger(__name__)

IDLE_S = 10.0


class LinkWatch:
    def __init__(self, link, idle_s: float | None = IDLE_S, lost_s: float | None = LOST_S, period_s: float = 0.1):
        if idle_s is not None and not (isinstance(idle_s, (int, float)) and math.isfinite(idle_s) and idle_s > 0):
            raise LinkError(f"idle time must be a finite number of seconds > 0, got {idle_s!r}")
        self.link = link
        self.sd = link.files.sd
        self.names = link.names
        self.idle_s = idle_s
        self.rule = LostSemaphoreRule(lost_s)
        self.period_s = period_s
        self._next = 0.0
        self._frames = -1
        self._last_frame = 0.0
        self._next_idle = idle_s
        self._refusal_said = False

    def state(self) -> str:
        n = self.names
        a, b = self.sd.exists(n.semaphore_a), self.sd.exists(n.semaphore_b)
        if a and b:
            return f"both {n.semaphore_a} and {n.semaphore_b} exist (two producers, or a stale file)"
        if b:
            return f"{n.semaphore_b} is there: waiting for the producer (is it running?)"
        if a:
            return f"{n.semaphore_a} is there: the program has not taken it (is it polling {n.semaphore_a}?)"
        return f"neither {n.semaphore_a} nor {n.semaphore_b}: a side stopped mid-handshake"

    def __call__(self, c, now: float) -> None:
        if now < self._next:
            return
        self._next = now + self.period_s
        frames = c.counters["frames"]
        if frames != self._frames:
            self._frames, self._last_frame, self._next_idle = frames, now, self.idle_s
        try:
            if self.rule.step(self.sd, self.names, now):
                c.events.add(now, EventCode.SEMAPHORE_RECREATED, "Semaphore re-created",
                             f"neither semaphore for {self.rule.lost_s:g} s: {self.names.semaphore_b} re-created "
                             "(the lost-semaphore rule)", "warning")
            if self.idle_s is not None and now - self._last_frame >= self._next_idle:
                c.events.add(now, EventCode.NO_FRAME, "No frame",
                             f"no frame for {now - self._last_frame:.0f} s; {self.state()}", "warning")
                self._next_idle *= 2
        except (LinkError, OSError) as exc:
            if not self._refusal_said:
                self._refusal_said = True
                c.events.add(now, EventCode.LINK_REFUSED, "Handshake directory refused", str(exc), "warning")
