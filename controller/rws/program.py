"""Controller room (RWS): the resources of the one-program controller (``twin consumer --rws``): T_ROB1, two
signals of the twin's own (``DO_Gripper``, ``DI_Ready``), the home folder as the only file device. Start, stop
and resetpp are queued for the wall-clock driver (`controller.irc5.drivers`), which takes them at its next step."""

from __future__ import annotations

from controller.rws.resources import RwsError, client_number, state


class ProgramResources:
    """`controller.rws.resources.Resources` for an `controller.rws.server.RwsController` without a system."""

    def __init__(self, ctrl):
        self.ctrl = ctrl

    def execution(self) -> dict:
        return state({"_type": "rap-execution", "_title": "execution",
                      "ctrlexecstate": "running" if self.ctrl.c.running else "stopped", "cycle": "forever"})

    def execute(self, action: str, form: dict) -> None:
        self.ctrl.requests.append(action)

    def tasks(self) -> dict:
        ctrl = self.ctrl
        return state({"_type": "rap-task-li", "_title": "T_ROB1", "name": "T_ROB1", "type": "normal",
                      "taskstate": "started" if ctrl.task is not None else "linked",
                      "excstate": "started" if ctrl.c.running else "stopped", "active": "On", "motiontask": "TRUE"})

    def select_task(self, name: str, active: bool) -> None:
        raise RwsError(400, "the one program's controller has T_ROB1 only: tasks are (de)activated on a system "
                       "folder's (twin consumer --system DIR --rws)")

    def _known(self, name: str) -> str:
        if name not in self.ctrl.signals:
            raise RwsError(404, f"signal {name[:40]!r} not found: the controller has {', '.join(self.ctrl.signals)}")
        return name

    def signal(self, name: str) -> dict:
        v = self.ctrl.signals[self._known(name)]
        return state({"_type": "ios-signal-li", "name": name, "lvalue": f"{v:g}"})

    def set_signal(self, name: str, lvalue: str) -> None:
        self.ctrl.signals[self._known(name)] = client_number(lvalue, "lvalue")

    def env_var(self, var: str) -> dict:
        if var != "$HOME":
            raise RwsError(404, f"the controller has no {var}: the one program's controller has $HOME only")
        return state({"_type": "ctrl-env-var", "_title": var, "_value": var})

    def device(self, var: str):
        if var != "$HOME":
            raise RwsError(403, "the file service reaches $HOME only")
        return self.ctrl.home
