"""Controller room (Robot Web Services): what the server's routes share — the error an answer carries and the
``_embedded/_state`` envelope of RWS 1.0 answers (both routers build them: `controller.rws.server`, whose own
routes serve a program, and `controller.rws.system_routes`, a system folder's)."""

from __future__ import annotations


class RwsError(Exception):
    def __init__(self, status: int, message: str, code: int = -1073445865):
        super().__init__(message)
        self.status, self.message, self.code = status, message, code


def state(*items) -> dict:
    return {"_embedded": {"_state": list(items)}}
