"""Controller room (RAPID language, interpreter): the task's run as the generator the drivers step — its
entry routine, its waits, and the traps of its interrupts delivered between instructions and during waits."""

from __future__ import annotations

from controller.irc5.controller import RapidError, Wait
from controller.irc5.events import EventCode
from controller.rapid.lang.builtins.multitask import ExitCycle
from controller.rapid.lang.flow import ProgramExit, Propagate, Tick


class Scheduler:
    """The task's run (a part of `controller.rapid.lang.interp.Task`)."""

    def run(self, entry: str = "main"):
        """The program from ``entry`` (PROC main): a generator of `Wait`s for the drivers."""
        r = self.routines.get(entry.lower())
        if r is None or r[0].kind != "proc":
            raise RapidError("ERR_REFUNKPRC", f"the program has no PROC {entry}()", EventCode.EXECUTION_ERROR)
        if self.c.world_zones.zones:
            self.c.world_zones.erase_temporary(self.name)
        gen = self._call(r[0], r[1], [], None, r[0])
        try:
            w = next(gen)
            while True:
                if not isinstance(w, Tick):
                    self.steps = 0
                if self.timers or self.pending:
                    yield from self._serve_wait(w)
                else:
                    yield w
                    if self.pending or self.timers:
                        yield from self._serve_wait(w, resumed=True)
                w = next(gen)
        except StopIteration:
            return
        except Propagate as p:
            raise p.err from None
        except ProgramExit:
            return
        except ExitCycle:
            self.irq.exit_cycle = True
            return

    def ready(self) -> bool:
        """An interrupt waits to run its trap: a driver resumes the task now, not at its wait's end."""
        return bool(self.pending) and self.int_enabled and not self.in_trap

    def _serve_wait(self, w, resumed: bool = False):
        """The wait ``w``, during which the task's traps run as their interrupts come [doc: a trap may run any
        time during a waiting instruction or a move]; timed interrupts (ITimer, triggers) wake it early."""
        from controller.rapid.lang.builtins.interrupts import fire_timers

        while True:
            if not resumed:
                due = min((tm[0] for tm in self.timers), default=None)
                yield Wait(due) if due is not None and due < w.until else w
            resumed = False
            fire_timers(self, self.c.now)
            if self.ready():
                yield from self._deliver()
            if self.c.now >= w.until or self.c.move_released(w):
                return

    def _deliver(self):
        """Run the traps of the interrupts raised, in their order (FIFO), between two instructions."""
        while self.pending and self.int_enabled and not self.in_trap:
            intno, data = self.pending.pop(0)
            key = self.irq.traps.get(intno)
            if key is None:  # deleted after it was raised
                continue
            r, m = self.routines[key]
            self.in_trap = True
            self.irq.trap_data, self.irq.intno_now = data, intno
            for st in self.chapter_states.values():
                st.trap_starts()
            saved = self.steps
            gen = self._call(r, m, [], None, r)
            try:
                for w in gen:
                    if not isinstance(w, Tick):  # [assumed, as issue 25 has it: a trap runs to its end at once]
                        raise RapidError("ERR_TRAP_WAIT", f"TRAP {r.name} waits (a WaitTime, a move, a wait for a "
                                         "signal): a trap routine runs between two instructions and cannot wait; "
                                         "set a flag for the task's own code to wait on")
                    yield w
            except Propagate as p:
                raise p.err from None
            finally:
                gen.close()
                self.in_trap = False
                self.steps = saved
