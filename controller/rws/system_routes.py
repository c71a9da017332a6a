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

from controller.rws.resources import RwsError, state

DEVICE_VARS = ("$RAMDISK", "$TEMP", "$HOME")
TASK_TYPE_RWS = {"NORMAL": "norm", "STATIC": "stat", "SEMISTATIC": "semi"}


def _task_item(r, i: int) -> dict:
    exc = {"running": "started", "ready": "ready", "stopped": "stopped", "error": "stopped"}[r.state]
    return {"_type": "rap-task-li", "_title": r.config.name, "name": r.config.name,
            "type": TASK_TYPE_RWS[r.config.type], "taskstate": "started" if r.state == "running" else "linked",
            "excstate": exc, "active": "On" if r.active else "Off",
            "motiontask": "TRUE" if r.config.motion else "FALSE", "tasktype": r.config.type.capitalize(),
            "trust": r.config.trust, "taskID": str(i + 1), "prodentrypt": r.config.entry}


def route(handler, ctrl, path: str, q: dict, form: dict) -> bool:
    """Serve ``path`` when it is one of a system's resources; False to let the server's own routes take it."""
    system = ctrl.system
    m = handler.command
    action = q.get("action", [None])[0]
    now = ctrl.now()
    if path == "rw/rapid/execution":
        if m == "GET":
            handler._reply(200, state({"_type": "rap-execution", "_title": "execution",
                                        "ctrlexecstate": "running" if system.executing else "stopped",
                                        "cycle": system.cycle}))
            return True
        if m == "POST" and action == "start":
            cycle = form.get("cycle", "asis")
            if cycle not in ("once", "forever", "asis"):
                raise RwsError(400, f"cycle {cycle[:20]!r}: once, forever or asis")
            if any(r.state == "error" for r in system.runs if r.normal and r.active):
                raise RwsError(409, "a task is stopped by an error: resetpp first", -1073445857)
            system.start(now, None if cycle == "asis" else cycle)
            handler._reply(204)
            return True
        if m == "POST" and action == "stop":
            system.stop(now)
            handler._reply(204)
            return True
        if m == "POST" and action == "resetpp":
            if system.executing:
                raise RwsError(409, "stop the tasks before resetpp", -1073445857)
            system.resetpp(now)
            handler._reply(204)
            return True
        return False
    if path == "rw/rapid/tasks" and m == "GET":
        handler._reply(200, state(*(_task_item(r, i) for i, r in enumerate(system.runs))))
        return True
    if path.startswith("rw/rapid/tasks/") and m == "POST" and action in ("activate", "deactivate"):
        name = path.split("/")[3] if len(path.split("/")) > 3 else ""
        try:
            r = system.run(name)
        except KeyError:
            raise RwsError(404, f"no task {name[:40]!r}: the controller has "
                           f"{', '.join(x.config.name for x in system.runs)}") from None
        if not r.normal:
            raise RwsError(400, f"task {r.config.name} is {r.config.type}: only NORMAL tasks are (de)activated")
        if system.executing:
            raise RwsError(409, "stop the tasks before changing the task selection", -1073445857)
        r.active = action == "activate"
        handler._reply(204)
        return True
    if path.startswith("rw/iosystem/signals/"):
        name = path.split("/")[-1]
        sig = system.io.signals.get(name.lower())
        if sig is None:
            names = ", ".join(s.name for s in system.io.signals.values()) or "none"
            raise RwsError(404, f"signal {name[:40]!r} not found: the controller has {names[:400]}")
        if m == "GET":
            handler._reply(200, state({"_type": "ios-signal-li", "_title": sig.name, "name": sig.name,
                                        "type": sig.kind, "lvalue": f"{sig.value:g}", "lstate": "not simulated"}))
            return True
        if m == "POST" and action == "set":
            from controller.irc5.controller import RapidError

            from controller.errors import RapidDataError
            from controller.rapid.literals import parse_num

            try:
                v = parse_num(form.get("lvalue", ""))
            except RapidDataError as exc:
                raise RwsError(400, f"lvalue: {exc}") from None
            try:
                system.io.set(sig.name, v, by="client")
            except PermissionError as exc:
                raise RwsError(403, str(exc)) from None
            except RapidError as exc:
                raise RwsError(400, exc.message) from None
            handler._reply(204)
            return True
        return False
    if path in ("ctrl/$RAMDISK", "ctrl/$TEMP", "ctrl/$HOME") and m == "GET":
        var = path.split("/", 1)[1]
        handler._reply(200, state({"_type": "ctrl-env-var", "_title": var, "_value": var}))
        return True
    for var in ("$RAMDISK", "$TEMP"):
        prefix = "fileservice/" + var
        if path == prefix or path.startswith(prefix + "/"):
            folder = ctrl.devices.get(var)
            if folder is None:
                raise RwsError(404, f"the controller has no {var}")
            handler._files(path[len(prefix):].lstrip("/"), handler._body, q, home=folder)
            return True
    return False
