"""Controller room (Robot Web Services): what the routes share — the error an answer carries, the
``_embedded/_state`` envelope of RWS 1.0 answers, a client's values read before the controller's lock is taken,
and `Resources`, the protocol of what differs between the two backends (`controller.rws.program`, one program's
controller; `controller.rws.system`, a system folder's). The route table (`controller.rws.app`) calls these and
`controller.rws.server.RwsController`'s shared resources, never a backend's internals."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class RwsError(Exception):
    def __init__(self, status: int, message: str, code: int = -1073445865):
        super().__init__(message)
        self.status, self.message, self.code = status, message, code


def state(*items) -> dict:
    return {"_embedded": {"_state": list(items)}}


@dataclass(frozen=True)
class Literal:
    """A client's value already parsed (`parse_client_literal`): its nested lists, numbers, bools and strings."""

    value: object


def parse_client_literal(text: str) -> Literal:
    """A ``symbol data set`` value as `controller.rapid.literals.parse_literal` reads it, or a 400 that says
    what is accepted: done before the controller's lock is taken, in linear time, with a bound."""
    from controller.errors import RapidDataError
    from controller.rapid.literals import parse_literal

    try:
        return Literal(parse_literal(text))
    except RapidDataError as exc:
        raise RwsError(400, f"value: {str(exc)[:200]}; a value is a literal of the symbol's type (a number, "
                       "TRUE/FALSE, a \"string\" or an aggregate [...] of them), not an expression") from None


def client_number(text: str, what: str) -> float:
    """A client's number (a signal's ``lvalue``) as `controller.rapid.literals.parse_num` takes it, or a 400."""
    from controller.errors import RapidDataError
    from controller.rapid.literals import parse_num

    try:
        return parse_num(text)
    except RapidDataError as exc:
        raise RwsError(400, f"{what}: {exc}") from None


class Resources(Protocol):
    """What a backend serves its own way (each method answers an RWS 1.0 resource, or raises `RwsError`)."""

    def execution(self) -> dict:
        """``GET rw/rapid/execution``: ``ctrlexecstate`` and ``cycle``."""

    def execute(self, action: str, form: dict) -> None:
        """``POST rw/rapid/execution?action=start|stop|resetpp``."""

    def tasks(self) -> dict:
        """``GET rw/rapid/tasks``."""

    def select_task(self, name: str, active: bool) -> None:
        """``POST rw/rapid/tasks/{task}?action=activate|deactivate`` (the task selection panel)."""

    def signal(self, name: str) -> dict:
        """``GET rw/iosystem/signals/.../NAME``."""

    def set_signal(self, name: str, lvalue: str) -> None:
        """``POST rw/iosystem/signals/.../NAME?action=set`` with the client's ``lvalue`` text."""

    def env_var(self, var: str) -> dict:
        """``GET ctrl/$RAMDISK`` (``$TEMP``, ``$HOME``): the device's name for the file service."""

    def device(self, var: str):
        """The folder of the file service's device ``var`` (``$HOME``, ``$RAMDISK``, ``$TEMP``)."""
