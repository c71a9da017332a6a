"""Controller room (RWS): the application — `RwsApp.handle(request) -> Response`, a pure function of the request
and the controller's state, testable without a socket; `controller.rws.httpd` is its socket adapter (HTTP,
authentication, the WebSocket's bytes).

One table, `ROUTES`, for both backends: a route names its method, its path (``{name}`` one segment, ``{rest*}``
the rest of the path), the ``?action=`` it answers (None: any) and what serves it. What differs between the one
program's controller and a system folder's is behind `controller.rws.resources.Resources`
(``ctrl.resources``); everything else is `controller.rws.server.RwsController`'s own. A route's ``prepare`` runs
before the controller's lock is taken (a client's literal parsed, a module read and checked: the program runs on
meanwhile); ``serve`` runs under it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable
from urllib.parse import parse_qs, urlsplit

from controller.rws import files
from controller.rws.resources import RwsError, parse_client_literal, state
from controller.rws.subscriptions import Subscriptions, opened_page, requested

DEFAULT_CODE = -1073445865


@dataclass
class Request:
    """An authenticated request: its method, its target as sent (``/path?query``), its body, the ``Host`` it
    named (for the subscription's address) and the session it belongs to."""

    method: str
    target: str
    body: bytes = b""
    host: str = ""
    session: str | None = None


@dataclass
class Response:
    """``status`` with a JSON ``payload`` or ``raw`` bytes; ``websocket``: the subscription whose WebSocket the
    adapter is to serve on this connection (the answer to ``GET poll/{id}``)."""

    status: int
    payload: object = None
    raw: bytes | None = None
    content_type: str = "application/json"
    websocket: str | None = None

    def body(self) -> bytes:
        if self.raw is not None:
            return self.raw
        return json.dumps(self.payload).encode() if self.payload is not None else b""


def error(exc) -> Response:
    """The answer to an `RwsError` (or an `controller.rws.httpd.BodyError`): RWS 1.0's status envelope."""
    return Response(exc.status, {"_embedded": {"status": {"code": getattr(exc, "code", DEFAULT_CODE),
                                                          "msg": exc.message}}})


@dataclass
class Call:
    """What a route's functions are given: the request, the path's parameters, the query, the form (a POST's
    body as ``key=value``), the ``action`` and what ``prepare`` returned."""

    request: Request
    path: str
    params: dict
    query: dict
    form: dict
    action: str | None
    prepared: object = None


@dataclass(frozen=True)
class Route:
    method: str  # GET, POST, PUT, DELETE, or * (the function looks at the method itself)
    pattern: str
    action: str | None
    serve: Callable  # (app, call) -> Response
    prepare: Callable | None = None  # (app, call) -> prepared, outside the lock
    locked: bool = True  # whether serve runs under the controller's lock
    segments: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.pattern.split("/")))

    def match(self, parts: list[str]) -> dict | None:
        params = {}
        for i, seg in enumerate(self.segments):
            if seg.endswith("*}"):
                rest = "/".join(parts[i:])
                if not rest:
                    return None
                params[seg[1:-2]] = rest
                return params
            if i >= len(parts):
                return None
            if seg.startswith("{"):
                params[seg[1:-1]] = parts[i]
            elif seg != parts[i]:
                return None
        return params if len(parts) == len(self.segments) else None


# ---------------------------------------------------------------------- the routes' functions
def _ok(status: int = 204, payload=None) -> Response:
    return Response(status, payload)


def _execution(app, call):
    return _ok(200, app.ctrl.resources.execution())


def _execute(app, call):
    app.ctrl.resources.execute(call.action, call.form)
    return _ok()


def _tasks(app, call):
    return _ok(200, app.ctrl.resources.tasks())


def _read_module(app, call):
    return app.ctrl.read_module(call.form.get("modulepath", ""))


def _loadmod(app, call):
    app.ctrl.loadmod(call.prepared)
    return _ok()


def _select_task(app, call):
    app.ctrl.resources.select_task(call.params["rest"].split("/")[0], call.action == "activate")
    return _ok()


def _get_symbol(app, call):
    return _ok(200, app.ctrl.get_symbol(call.params["rest"]))


def _parse_value(app, call):
    if "value" not in call.form:
        raise RwsError(400, "set needs a value")
    return parse_client_literal(call.form["value"])


def _set_symbol(app, call):
    app.ctrl.set_symbol(call.params["rest"], call.prepared)
    return _ok()


def _symbols(app, call):
    return _ok(200, app.ctrl.symbols())


def _ctrlstate(app, call):
    return _ok(200, state({"_type": "pnl-ctrlstate", "ctrlstate": "motoron" if app.ctrl.c.motors_on else "motoroff"}))


def _opmode(app, call):
    return _ok(200, state({"_type": "pnl-opmode", "opmode": "AUTO"}))


def _speedratio(app, call):
    return _ok(200, state({"_type": "pnl-speedratio", "speedratio": f"{app.ctrl.speedratio:g}"}))


def _set_speedratio(app, call):
    try:
        v = float(call.form.get("speed-ratio", ""))
    except ValueError:
        raise RwsError(400, "speed-ratio must be a number 0..100") from None
    if not 0 <= v <= 100:
        raise RwsError(400, "speed-ratio must be in 0..100")
    app.ctrl.speedratio = v
    return _ok()


def _jointtarget(app, call):
    return _ok(200, app.ctrl.jointtarget())


def _robtarget(app, call):
    return _ok(200, app.ctrl.robtarget(call.query))


def _signal(app, call):
    return _ok(200, app.ctrl.resources.signal(call.params["rest"].split("/")[-1]))


def _set_signal(app, call):
    app.ctrl.resources.set_signal(call.params["rest"].split("/")[-1], call.form.get("lvalue", ""))
    return _ok()


def _elog(app, call):
    return _ok(200, app.ctrl.elog())


def _env_var(app, call):
    return _ok(200, app.ctrl.resources.env_var(call.params["var"]))


def _files(app, call):
    device, _, rel = call.params["rest"].partition("/")
    folder = app.ctrl.resources.device(device)
    status, payload, raw = files.serve(folder, rel.lstrip("/"), call.request.method, call.request.body,
                                       follow=app.ctrl.follow)
    return Response(status, payload, raw, "application/octet-stream" if raw is not None else "application/json")


def _no_device(app, call):
    raise RwsError(403, "the file service reaches $HOME only")


def _subscribe(app, call):
    sid = app.subs.open(requested(call.request.body), call.request.session)
    return Response(201, raw=opened_page(call.request.host, sid), content_type="application/xhtml+xml;v=2.0")


def _unsubscribe(app, call):
    sid = call.params["sid"]
    if not app.subs.free(sid):
        raise RwsError(404, f"no subscription {sid[:20]!r}")
    return Response(200)


def _poll(app, call):
    sid = call.params["sid"]
    if app.subs.get(sid) is None:
        raise RwsError(404, f"no subscription {sid[:20]!r} to poll")
    return Response(101, websocket=sid)


SYMBOL_DATA = "rw/rapid/symbol/data/RAPID/{rest*}"
SIGNAL = "rw/iosystem/signals/{rest*}"

ROUTES: tuple[Route, ...] = (
    Route("GET", "rw/rapid/execution", None, _execution),
    Route("POST", "rw/rapid/execution", "start", _execute),
    Route("POST", "rw/rapid/execution", "stop", _execute),
    Route("POST", "rw/rapid/execution", "resetpp", _execute),
    Route("GET", "rw/rapid/tasks", None, _tasks),
    Route("POST", "rw/rapid/tasks/T_ROB1", "loadmod", _loadmod, prepare=_read_module),
    Route("POST", "rw/rapid/tasks/{rest*}", "activate", _select_task),
    Route("POST", "rw/rapid/tasks/{rest*}", "deactivate", _select_task),
    Route("GET", SYMBOL_DATA, None, _get_symbol),
    Route("POST", SYMBOL_DATA, "set", _set_symbol, prepare=_parse_value),
    Route("*", "rw/rapid/symbols", "search-symbols", _symbols),
    Route("GET", "rw/panel/ctrlstate", None, _ctrlstate),
    Route("GET", "rw/panel/opmode", None, _opmode),
    Route("GET", "rw/panel/speedratio", None, _speedratio),
    Route("POST", "rw/panel/speedratio", "setspeedratio", _set_speedratio),
    Route("GET", "rw/motionsystem/mechunits/ROB_1/jointtarget", None, _jointtarget),
    Route("GET", "rw/motionsystem/mechunits/ROB_1/robtarget", None, _robtarget),
    Route("GET", SIGNAL, None, _signal),
    Route("POST", SIGNAL, "set", _set_signal),
    Route("GET", "rw/elog/0", None, _elog),
    Route("GET", "ctrl/{var}", None, _env_var),
    Route("*", "fileservice/{rest*}", None, _files),
    Route("*", "fileservice", None, _no_device),
    Route("POST", "subscription", None, _subscribe),
    Route("DELETE", "subscription/{sid}", None, _unsubscribe),
    Route("GET", "poll/{sid}", None, _poll, locked=False),  # a long-lived WebSocket: it takes the lock per poll
)


class RwsApp:
    """The RWS application of one controller (`controller.rws.server.RwsController`): its routes and its
    subscriptions."""

    def __init__(self, ctrl, routes: tuple[Route, ...] = ROUTES, subs: Subscriptions | None = None):
        self.ctrl, self.routes = ctrl, routes
        self.subs = subs or Subscriptions()

    def route(self, method: str, path: str, action: str | None):
        parts = path.split("/")
        for r in self.routes:
            if r.method not in ("*", method) or (r.action is not None and r.action != action):
                continue
            params = r.match(parts)
            if params is not None:
                return r, params
        return None, None

    def handle(self, request: Request) -> Response:
        """The answer to an authenticated ``request`` (never raises for a client's fault: an `RwsError` is its
        status envelope)."""
        try:
            url = urlsplit(request.target)
            path, query = url.path.strip("/"), parse_qs(url.query)
            action = query.get("action", [None])[0]
            route, params = self.route(request.method, path, action)
            if route is None:
                raise RwsError(404, f"no resource {request.method} /{path[:120]}")
            form = ({k: v[0] for k, v in parse_qs(request.body.decode("latin-1")).items()}
                    if request.method == "POST" else {})
            call = Call(request, path, params, query, form, action)
            if route.prepare is not None:
                call.prepared = route.prepare(self, call)
            if not route.locked:
                return route.serve(self, call)
            with self.ctrl.lock:
                return route.serve(self, call)
        except RwsError as exc:
            return error(exc)
