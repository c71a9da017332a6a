"""Run a small RAPID module on the emulated IRC5 in simulated time and collect its TPWrite lines."""

from __future__ import annotations

import simpy

from controller.irc5 import IRC5, run_simpy
from controller.programs.modules import mounts_for
from controller.rapid.lang.interp import bind, load
from tests.controller.test_irc5 import Q_HOME


def run_module(text: str, directory, until: float = 30.0, entry: str = "main", keep: bool = False, networks=None,
               listen=None):
    """(TPWrite lines, controller) after running ``text``'s PROC main for at most ``until`` simulated s; with
    ``keep``, (lines, controller, task) with the task not closed (its files and sockets still held: the caller
    closes it). ``networks``: the controller's network policy; ``listen``: told every event as it comes."""
    prog = load([(text, "test.mod")])
    c = IRC5(q0=Q_HOME)
    if networks is not None:
        c.networks = networks
    if listen is not None:
        c.events.listeners.append(listen)
    out: list[str] = []
    task = bind(prog, c, mounts_for(directory), out=out)
    env = simpy.Environment()
    env.process(run_simpy(env, c, task.run(entry), name=prog.name))
    try:
        env.run(until=until)
    finally:
        if not keep:
            task.close()
    return (out, c, task) if keep else (out, c)


def module(body: str, data: str = "", routines: str = "") -> str:
    """A module with ``data`` at module level, PROC main holding ``body``, and more ``routines``."""
    return f"MODULE T\n{data}\nPROC main()\n{body}\nENDPROC\n{routines}\nENDMODULE\n"
