"""Controller room (RWS): the resources of a controller built from a system folder (`controller.irc5.system`) —
several tasks, configured signals with their access levels, the file devices ``$RAMDISK`` and ``$TEMP``.

- ``rw/rapid/execution``: ``ctrlexecstate`` is "running" while a NORMAL task executes; ``start`` (with its
  ``cycle``: once, forever, asis), ``stop`` and ``resetpp`` are done at once, under the controller's lock, so
  that a client that reads the state right after its start sees the tasks running.
- ``rw/rapid/tasks``: every task (``type`` norm/stat/semi, ``excstate``, ``active``, ``motiontask``);
  ``rw/rapid/tasks/{task}?action=activate|deactivate`` (NORMAL tasks: the task selection panel).
- ``rw/iosystem/signals/[Local/DRV_1/]NAME``: ``lvalue``; ``action=set`` only for a signal with ``-Access "All"``
  (403 otherwise) and within its kind's values (400).
- ``ctrl/$RAMDISK`` and ``ctrl/$TEMP``: the device's name for the file service [assumed: RobotWare's value is
  not in the files we have; the twin answers the variable itself, which its file service takes].
- ``fileservice/$RAMDISK/...`` and ``fileservice/$TEMP/...``: as ``$HOME``, plain names in their folders only.
"""

from __future__ import annotations

from controller.rws.resources import RwsError, client_number, state

DEVICE_VARS = ("$RAMDISK", "$TEMP", "$HOME")
TASK_TYPE_RWS = {"NORMAL": "norm", "STATIC": "stat", "SEMISTATIC": "semi"}
BUSY = -1073445857  # the code RobotWare answers a request the controller's state refuses [assumed]


def _task_item(r, i: int) -> dict:
    exc = {"running": "started", "ready": "ready", "stopped": "stopped", "error": "stopped"}[r.state]
    return {"_type": "rap-task-li", "_title": r.config.name, "name": r.config.name,
            "type": TASK_TYPE_RWS[r.config.type], "taskstate": "started" if r.state == "running" else "linked",
            "excstate": exc, "active": "On" if r.active else "Off",
            "motiontask": "TRUE" if r.config.motion else "FALSE", "tasktype": r.config.type.capitalize(),
            "trust": r.config.trust, "taskID": str(i + 1), "prodentrypt": r.config.entry}


class SystemResources:
    """`controller.rws.resources.Resources` for an `controller.rws.server.RwsController` with a system."""

    def __init__(self, ctrl):
        self.ctrl = ctrl
        self.system = ctrl.system

    def execution(self) -> dict:
        return state({"_type": "rap-execution", "_title": "execution",
                      "ctrlexecstate": "running" if self.system.executing else "stopped", "cycle": self.system.cycle})

    def execute(self, action: str, form: dict) -> None:
        system, now = self.system, self.ctrl.now()
        if action == "start":
            cycle = form.get("cycle", "asis")
            if cycle not in ("once", "forever", "asis"):
                raise RwsError(400, f"cycle {cycle[:20]!r}: once, forever or asis")
            if any(r.state == "error" for r in system.runs if r.normal and r.active):
                raise RwsError(409, "a task is stopped by an error: resetpp first", BUSY)
            system.start(now, None if cycle == "asis" else cycle)
        elif action == "stop":
            system.stop(now)
        else:
            if system.executing:
                raise RwsError(409, "stop the tasks before resetpp", BUSY)
            system.resetpp(now)

    def tasks(self) -> dict:
        return state(*(_task_item(r, i) for i, r in enumerate(self.system.runs)))

    def select_task(self, name: str, active: bool) -> None:
        system = self.system
        try:
            r = system.run(name)
        except KeyError:
            raise RwsError(404, f"no task {name[:40]!r}: the controller has "
                           f"{', '.join(x.config.name for x in system.runs)}") from None
        if not r.normal:
            raise RwsError(400, f"task {r.config.name} is {r.config.type}: only NORMAL tasks are (de)activated")
        if system.executing:
            raise RwsError(409, "stop the tasks before changing the task selection", BUSY)
        r.active = active

    def _signal(self, name: str):
        sig = self.system.io.signals.get(name.lower())
        if sig is None:
            names = ", ".join(s.name for s in self.system.io.signals.values()) or "none"
            raise RwsError(404, f"signal {name[:40]!r} not found: the controller has {names[:400]}")
        return sig

    def signal(self, name: str) -> dict:
        sig = self._signal(name)
        return state({"_type": "ios-signal-li", "_title": sig.name, "name": sig.name, "type": sig.kind,
                      "lvalue": f"{sig.value:g}", "lstate": "not simulated"})

    def set_signal(self, name: str, lvalue: str) -> None:
        from controller.irc5.controller import RapidError

        sig = self._signal(name)
        v = client_number(lvalue, "lvalue")
        try:
            self.system.io.set(sig.name, v, by="client")
        except PermissionError as exc:
            raise RwsError(403, str(exc)) from None
        except RapidError as exc:
            raise RwsError(400, exc.message) from None

    def env_var(self, var: str) -> dict:
        if var not in DEVICE_VARS:
            raise RwsError(404, f"no variable {var[:20]!r}: the controller has {', '.join(DEVICE_VARS)}")
        return state({"_type": "ctrl-env-var", "_title": var, "_value": var})

    def device(self, var: str):
        if var not in DEVICE_VARS:
            raise RwsError(403, f"the file service reaches {', '.join(DEVICE_VARS)} only")
        folder = self.ctrl.devices.get(var)
        if folder is None:
            raise RwsError(404, f"the controller has no {var}")
        return folder
