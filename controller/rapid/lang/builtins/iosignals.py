"""Controller room (RAPID language): I/O instructions and functions — ``SetDO``, ``SetAO``, ``SetGO``,
``PulseDO``, ``Reset``/``Set``, ``InvertDO``, ``WaitDI``, ``WaitDO``, ``WaitAI``/``WaitAO``, ``DInput``,
``DOutput``, ``AInput``, ``AOutput``, ``GInput``, ``GOutput``, on the configured signals
(`controller.irc5.io`). A signal's name in an expression reads as its value, as on the controller.
"""

from __future__ import annotations

from controller.irc5.controller import RapidError, Wait
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import PREDEFINED, P, builtin

#: WaitDI/WaitDO poll the signal this often [assumed; the controller reacts to the change itself]
POLL_S = 0.004
PREDEFINED.update({"high": ("dionum", 1.0), "low": ("dionum", 0.0)})


def _set(task, sig, value) -> None:
    task.shared.io.set(sig.name, value, by="rapid")


def _delayed(task, a, sig, value):
    if "sdelay" in a:
        d = a["sdelay"]
        if not 0 < d <= 2000:
            raise RapidError("ERR_ARGVALUE", "\\SDelay is 0.001-2000 s")
        from controller.rapid.lang.builtins.interrupts import _schedule_output

        _schedule_output(task, task.c.now + d, sig, value)
    else:
        _set(task, sig, value)


_SD = [P("SDelay", "num", optional=True), P("Sync", "switch", optional=True, switch=True)]


@builtin("SetDO", "proc", [*_SD, P("Signal", "signaldo"), P("Value", "dionum")])
def _set_do(task, a):
    _delayed(task, a, a["signal"], a["value"])


@builtin("SetAO", "proc", [P("Signal", "signalao"), P("Value", "num")])
def _set_ao(task, a):
    _set(task, a["signal"], a["value"])


@builtin("SetGO", "proc", [P("SDelay", "num", optional=True), P("Signal", "signalgo"), P("Value", "num")])
def _set_go(task, a):
    _delayed(task, a, a["signal"], a["value"])


builtin("Set", "proc", [P("Signal", "signaldo")])(lambda task, a: _set(task, a["signal"], 1.0))
builtin("Reset", "proc", [P("Signal", "signaldo")])(lambda task, a: _set(task, a["signal"], 0.0))
builtin("InvertDO", "proc", [P("Signal", "signaldo")])(lambda task, a: _set(task, a["signal"], 1.0 - a["signal"].value))


@builtin("PulseDO", "proc", [P("High", "switch", optional=True, switch=True), P("PLength", "num", optional=True),
                             P("Signal", "signaldo")])
def _pulse_do(task, a):
    """A pulse of \\PLength s (0.2 s by default, 0.001-2000) [doc]; the program goes on during it."""
    from controller.rapid.lang.builtins.interrupts import _schedule_output

    length = a.get("plength", 0.2)
    if not 0.001 <= length <= 2000:
        raise RapidError("ERR_ARGVALUE", "PulseDO's \\PLength is 0.001-2000 s")
    sig = a["signal"]
    before = sig.value
    _set(task, sig, 1.0 if ("high" in a or before == 0.0) else 0.0)
    _schedule_output(task, task.c.now + length, sig, before if "high" not in a else 0.0)


def _wait_value(kind: str):
    def impl(task, a):
        sig, want = a["signal"], a["value"]
        start = task.c.now
        while sig.value != want:
            if "maxtime" in a and task.c.now - start >= a["maxtime"]:
                if "timeflag" in a:
                    a["timeflag"].set(True)
                    return
                raise RapidError("ERR_WAIT_MAXTIME", f"Wait{kind}: {sig.name} did not become {V.format_num(want)} "
                                 f"within {V.format_num(a['maxtime'])} s")
            yield Wait(task.c.now + POLL_S)
        if "timeflag" in a:
            a["timeflag"].set(False)
    return impl


_MAX = [P("MaxTime", "num", optional=True), P("TimeFlag", "bool", "var", optional=True)]
builtin("WaitDI", "proc", [P("Signal", "signaldi"), P("Value", "dionum"), *_MAX], waits=True)(_wait_value("DI"))
builtin("WaitDO", "proc", [P("Signal", "signaldo"), P("Value", "dionum"), *_MAX], waits=True)(_wait_value("DO"))
builtin("WaitGI", "proc", [P("Signal", "signalgi"), P("Value", "num"), *_MAX], waits=True)(_wait_value("GI"))
builtin("WaitGO", "proc", [P("Signal", "signalgo"), P("Value", "num"), *_MAX], waits=True)(_wait_value("GO"))

for _name, _t in (("DInput", "signaldi"), ("DOutput", "signaldo"), ("AInput", "signalai"), ("AOutput", "signalao"),
                  ("GInput", "signalgi"), ("GOutput", "signalgo")):
    builtin(_name, "func", [P("Signal", _t)], "num")(lambda task, a: a["signal"].value)


@builtin("TestDI", "func", [P("Signal", "signaldi")], "bool")
def _test_di(task, a):
    """Whether a digital input is set (1) [doc]."""
    return a["signal"].value == 1.0
