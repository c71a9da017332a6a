"""Controller room (RWS): Robot Web Services 1.0, the subset clients use, on a real HTTP server.

HTTP digest authentication (RFC 7616, MD5, qop "auth": `controller.rws.auth`, nonces that expire, ``nc`` never
replayed, the ``uri`` the request's own) with the controller's default user (``Default User`` / ``robotics``);
a 401 on every resource without it, decided before any body is read (an unauthenticated body is discarded,
never kept). Bound to the loopback address unless told otherwise, and refused on any other address with the
public default password; a server no client can hold (`controller.rws.httpd`: a connection cap, a deadline
for a whole request, timeouts on every read and write); request bodies at most `MAX_BODY_BYTES`, with a
``Content-Length`` of digits (no chunked bodies). The JSON forms (``?json=1``) are RobotWare 6's: a resource's state is
``{"_embedded": {"_state": [...]}}``, an error ``{"_embedded": {"status": {"code": ..., "msg": ...}}}``
[the shapes as RobotWare 6 clients read them; `abb-robot-client` is tested against this server].

Resources: ``rw/rapid/execution`` (state; start, stop, resetpp), ``rw/rapid/tasks``,
``rw/rapid/symbol/data/RAPID/T_ROB1/[Module/]name`` (get, set), ``rw/rapid/symbols?action=search-symbols``,
``rw/panel/ctrlstate``, ``rw/panel/opmode``, ``rw/panel/speedratio``,
``rw/motionsystem/mechunits/ROB_1/jointtarget`` and ``/robtarget``, ``rw/iosystem/signals/Local/DRV_1/NAME``,
``rw/elog/0``, ``fileservice/$HOME/...`` (list, read, upload, delete: plain names in the controller's home
folder only), ``logout``, and ``subscription``: a WebSocket (subprotocol ``robapi2_subscription``, RFC 6455
framing by `websockets`' sans-I/O `ServerProtocol`: masked client frames only, reserved bits and control
frames checked, `MAX_WS_MESSAGE`) that pushes the execution state, persistent variables and new event-log
entries as RobotWare 6's XHTML fragments (every value escaped), polled every `SUBSCRIPTION_POLL_S`; at most
`MAX_SUBSCRIPTIONS` live at once, freed by ``DELETE /subscription/{id}``, when their WebSocket closes, and with
their session (``logout``).

The controller's state is read and written from the server's threads under `RwsController.lock`, which the
wall-clock driver holds while it steps the program.
"""

from __future__ import annotations

import html
import ipaddress
import itertools
import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

from controller.errors import ControllerError
from controller.rws.auth import DEFAULT_PASSWORD, DEFAULT_USER, DigestAuth, Sessions
from controller.rws.httpd import IDLE_S, MAX_CONNECTIONS, TIMEOUT_S, BodyError, BoundedHandler, BoundedHTTPServer
from controller.rws import system_routes
from controller.rws.resources import RwsError, state

SUBSCRIPTION_POLL_S = 0.05
MAX_SUBSCRIPTIONS = 16
MAX_BODY_BYTES = 1_000_000
MAX_WS_MESSAGE = 65536  # a client's WebSocket message beyond this closes the socket (1009); clients send none


class RwsConfigError(ControllerError):
    """A server that must not be started as asked (a public address with the public default password)."""


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_address(host: str, password: str) -> None:
    """Refuse (`RwsConfigError`) a server that anyone could enter: off the loopback with the public default
    password, or with no password at all."""
    if not password:
        raise RwsConfigError("an empty RWS password is not accepted")
    if not is_loopback(host) and password == DEFAULT_PASSWORD:
        raise RwsConfigError(f"RWS on {host} would let anyone who can reach it in with ABB's public default "
                             "password: give a password of your own (--rws-password-file), or serve on 127.0.0.1")


def _esc(v) -> str:
    return html.escape(str(v), quote=True)


def client_number(text: str, what: str) -> float:
    """A client's number (a signal's ``lvalue``) as `controller.rapid.literals.parse_num` takes it, or a 400."""
    from controller.errors import RapidDataError
    from controller.rapid.literals import parse_num

    try:
        return parse_num(text)
    except RapidDataError as exc:
        raise RwsError(400, f"{what}: {exc}") from None


@dataclass(frozen=True)
class Literal:
    """A client's value already parsed (`_literal`): its nested lists, numbers, bools and strings."""

    value: object


def _literal(text: str) -> Literal:
    """A ``symbol data set`` value as `controller.rapid.literals.parse_literal` reads it, or a 400 that says
    what is accepted: done before the controller's lock is taken, in linear time, with a bound."""
    from controller.errors import RapidDataError
    from controller.rapid.literals import parse_literal

    try:
        return Literal(parse_literal(text))
    except RapidDataError as exc:
        raise RwsError(400, f"value: {str(exc)[:200]}; a value is a literal of the symbol's type (a number, "
                       "TRUE/FALSE, a \"string\" or an aggregate [...] of them), not an expression") from None


class RwsController:
    """What RWS serves: the emulated controller, its program, its home folder and signals; ``lock`` guards it."""

    def __init__(self, c, home: Path, loader=None, system=None, devices: dict | None = None, now=None):
        self.c, self.home = c, Path(home)
        # a controller built from a system folder (controller.irc5.system.System): its tasks, signals and devices
        # ($RAMDISK, $TEMP: folders) are served by controller.rws.system_routes; now() is the controller's clock
        self.system = system
        # a system folder's devices are sandboxed: a folder that is a symbolic link is refused, never followed
        self.follow = system is None
        self.devices = {"$HOME": self.home, **{k: Path(v) for k, v in (devices or {}).items()}}
        self.now = now or (lambda: self.c.now)
        self.loader = loader  # path -> (() -> a fresh run of that module): set by twin consumer
        self.lock = threading.RLock()
        self.requests: list[str] = []  # "start" / "stop" / "resetpp" for the driver
        self.speedratio = 100.0
        self.signals = {"DO_Gripper": 0.0, "DI_Ready": 1.0}
        self.started_wall = time.time()

    @property
    def task(self):
        """The RAPID interpreter's task of the running program (`controller.rapid.lang.interp.Task`), if any."""
        if self.system is not None:
            r = self.system.motion_run or self.system.runs[0]
            return r.task
        return getattr(self.c, "rapid_task", None)

    def task_named(self, name: str):
        """A task by name (a system's), or the one program's T_ROB1; a 404 otherwise."""
        if self.system is not None:
            try:
                return self.system.run(name).task
            except KeyError:
                raise RwsError(404, f"unknown task {name[:40]!r}: the controller has "
                               f"{', '.join(r.config.name for r in self.system.runs)}") from None
        if name.upper() != "T_ROB1":
            raise RwsError(404, f"unknown task {name[:40]!r}: the controller has T_ROB1")
        return self.task

    # ------------------------------------------------------------------ resources
    def execution(self):
        return state({"_type": "rap-execution", "_title": "execution",
                      "ctrlexecstate": "running" if self.c.running else "stopped", "cycle": "forever"})

    def tasks(self):
        return state({"_type": "rap-task-li", "_title": "T_ROB1", "name": "T_ROB1", "type": "normal",
                      "taskstate": "started" if self.task is not None else "linked",
                      "excstate": "started" if self.c.running else "stopped", "active": "On", "motiontask": "TRUE"})

    def _cell(self, path: str):
        if self.task is None:
            raise RwsError(404, "no program is loaded")
        parts = [p for p in path.split("/") if p]
        if not parts:
            raise RwsError(404, f"no task in {path[:80]!r}: RAPID/<task>/[<module>/]<name>")
        task = self.task_named(parts[0])
        name = parts[-1].lower()
        cell = task.globals.get(name) if task is not None else None
        if cell is None:
            raise RwsError(404, f"symbol {parts[-1][:40]!r} not found in {parts[0][:40]}", -1073442809)
        return cell

    def get_symbol(self, path: str):
        from controller.rapid.lang.values import format_value

        cell = self._cell(path)
        v = cell.value
        text = f'"{v}"' if isinstance(v, str) else format_value(v)
        return state({"_type": "rap-data", "_title": path, "value": text})

    def set_symbol(self, path: str, text):
        """Set a symbol to a literal of its type: ``text`` as the client sent it, or as `_literal` parsed it
        (outside the lock); never an expression or a call, which a real controller does not take either."""
        from controller.irc5.controller import RapidError

        cell = self._cell(path)
        if cell.storage == "const":
            raise RwsError(400, f"{cell.name} is a CONST: it cannot be set", -1073442806)
        parsed = text.value if isinstance(text, Literal) else _literal(text).value
        try:
            value = self.task.literal(parsed, cell.type, parsed=True)
        except (RapidError, Exception) as exc:  # noqa: BLE001 - any value that is not one of the type
            raise RwsError(400, f"the value is not a {cell.type}: {str(exc)[:200]}") from None
        cell.value = value

    def symbols(self):
        out = []
        if self.task is not None:
            for m in self.task.program.modules:
                for d in m.data:
                    out.append({"_type": "rap-symproprecord", "_title": f"RAPID/T_ROB1/{m.name}/{d.name}",
                                "name": d.name, "symtyp": {"pers": "per", "task pers": "per", "var": "var",
                                                           "const": "con"}[d.storage],
                                "dattyp": d.type, "ndim": str(len(d.dims or []))})
        return state(*out)

    def jointtarget(self):
        import numpy as np

        q = np.degrees(self.c.measure())
        s = {"_type": "ms-jointtarget", "_title": "ROB_1"}
        s.update({f"rax_{i + 1}": f"{q[i]:.6f}" for i in range(6)})
        s.update({f"eax_{x}": "9E+09" for x in "abcdef"})
        return state(s)

    def robtarget(self, query: dict):
        from controller.rapid.data import WobjData

        wobj = WobjData()
        name = query.get("wobj", ["wobj0"])[0].lower()
        if name not in ("wobj0", "") and self.task is not None and name in self.task.globals:
            from controller.rapid.lang.values import to_wobj

            wobj = to_wobj(self.task.globals[name].value)
        p = self.c.crobt(wobj)
        s = {"_type": "ms-robtargets", "_title": "ROB_1"}
        s.update(dict(zip("xyz", (f"{v:.6f}" for v in p.trans))))
        s.update({f"q{i + 1}": f"{v:.9f}" for i, v in enumerate(p.rot)})
        s.update(dict(zip(("cf1", "cf4", "cf6", "cfx"), (str(v) for v in p.robconf))))
        s.update({f"eax{x}": "9E+09" for x in "abcdef"})
        return state(s)

    def elog(self):
        items = []
        for e in reversed(self.c.events.events):
            ts = time.strftime("%Y-%m-%d T  %H:%M:%S", time.localtime(self.started_wall + e.t))
            item = {"_type": "elog-message-li", "_title": f"/rw/elog/0/{e.seq}",
                    "msgtype": {"info": "1", "warning": "2", "error": "3"}[e.severity], "code": str(int(e.code)),
                    "tstamp": ts, "title": e.title, "desc": e.description, "conseqs": "", "causes": "",
                    "actions": "", "argc": str(len(e.args))}
            if e.args:
                item["argv"] = [{"type": "STRING", "value": str(a)} for a in e.args]
            items.append(item)
        return state(*items)

    MAX_MODULE_BYTES = 2_000_000

    def read_module(self, modulepath: str) -> tuple[str, str]:
        """A module file of $HOME, read once through `SafeDir` (a regular file, never through a link, at most
        `MAX_MODULE_BYTES`) and parsed and checked (no lock held: the controller runs on meanwhile): its
        ``(text, name)``, or a 400/403/404."""
        from controller.rapid.lang.interp import load
        from controller.rapid.lang.parser import LoadError
        from controller.transport.safedir import LinkError, SafeDir, UnsafeFile

        if not modulepath.startswith("$HOME/"):
            raise RwsError(400, f"modulepath {modulepath[:80]!r}: modules are loaded from $HOME/<name>.mod")
        p = self.home_path(modulepath[len("$HOME/"):])
        if p == self.home:
            raise RwsError(400, "modulepath names no file: $HOME/<name>.mod")
        try:
            sd = SafeDir(self.home, follow=self.follow)
        except LinkError as exc:
            raise RwsError(500, str(exc)) from None
        try:
            raw = sd.read_limited(p.name, self.MAX_MODULE_BYTES)
        except FileNotFoundError:
            raise RwsError(404, f"{modulepath}: no such file") from None
        except (LinkError, UnsafeFile) as exc:
            raise RwsError(403, str(exc)) from None
        except OSError as exc:
            raise RwsError(500, f"{p.name}: {exc.strerror}") from None
        finally:
            sd.close()
        text = raw.decode("latin-1")  # RAPID text is ISO 8859-1
        try:
            load([(text, p.stem)])
        except LoadError as exc:
            raise RwsError(400, "the module does not load: " + "; ".join(str(d) for d in exc.diagnostics[:5]),
                           -1073442814) from None
        return text, p.stem

    def loadmod(self, module: tuple[str, str]) -> None:
        """Take a module read by `read_module` in place of the program (under `lock`; the program must be
        stopped): the driver takes it at its next step, and the next start runs it from main."""
        if self.c.running:
            raise RwsError(409, "stop the program before loading a module (rw/rapid/execution?action=stop)")
        self.requests.append(("loadmod", module))

    # ------------------------------------------------------------------ files
    def home_path(self, rel: str, home: Path | None = None) -> Path:
        """A plain file name in the home folder (or ``home``: a device's) (no separators, no '..', no symlink), or
        a 403/404."""
        home = self.home if home is None else home
        name = unquote(rel)
        if name in ("", "."):
            return home
        if "/" in name or "\\" in name or name in ("..",) or name.startswith(".") or "\x00" in name:
            raise RwsError(403, f"{rel[:80]!r}: the file service reaches plain file names of its devices only")
        p = home / name
        if p.is_symlink():
            raise RwsError(403, f"{name}: symbolic links are refused")
        return p


class Subscriptions:
    """The live subscriptions: ``id -> (resources, session)``, at most `MAX_SUBSCRIPTIONS`, ids never reused."""

    def __init__(self, max_live: int = MAX_SUBSCRIPTIONS):
        self.max = max_live
        self._live: dict[str, tuple[list[str], str | None]] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def open(self, resources: list[str], session: str | None) -> str:
        with self._lock:
            if len(self._live) >= self.max:
                raise RwsError(503, f"at most {self.max} subscriptions at once: DELETE /subscription/{{id}} one")
            sid = str(next(self._ids))
            self._live[sid] = (resources, session)
            return sid

    def get(self, sid: str):
        with self._lock:
            item = self._live.get(sid)
        return None if item is None else item[0]

    def free(self, sid: str) -> bool:
        with self._lock:
            return self._live.pop(sid, None) is not None

    def free_session(self, session: str) -> None:
        with self._lock:
            for sid in [s for s, (_, owner) in self._live.items() if owner == session]:
                del self._live[sid]


class _Handler(BoundedHandler):
    server_version = "IRC5-twin-RWS/1.0"

    # ------------------------------------------------------------------ auth
    def _session_cookie(self) -> str | None:
        for part in self.headers.get("Cookie", "").split(";"):
            k, _, v = part.strip().partition("=")
            if k == "ABBCX" and v:
                return v
        return None

    def _auth(self) -> str:
        """``session`` (a live cookie), ``digest`` (a valid answer), ``stale`` or ``bad``."""
        srv = self.server
        cookie = self._session_cookie()
        if cookie is not None and srv.sessions.valid(cookie):
            return "session"
        h = self.headers.get("Authorization", "")
        if not h:
            return "bad"
        verdict = srv.auth.check(self.command, self.path, h)
        return "digest" if verdict == "ok" else verdict

    def _challenge(self, stale: bool = False):
        body = b'{"_embedded": {"status": {"code": -1073445865, "msg": "401 Unauthorized: digest authentication required"}}}'
        self.send_response(401)
        self.send_header("WWW-Authenticate", self.server.auth.challenge(stale=stale))
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        self.wfile.write(body)

    # ------------------------------------------------------------------ plumbing
    def _reply(self, status: int, payload=None, raw: bytes | None = None, content_type="application/json"):
        body = raw if raw is not None else (json.dumps(payload).encode() if payload is not None else b"")
        self.send_response(status)
        if self._new_session:
            self.send_header("Set-Cookie", f"ABBCX={self._new_session}; Path=/")
        if body:
            self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if body:
            self.wfile.write(body)

    def _error(self, exc) -> None:
        self._reply(exc.status, {"_embedded": {"status": {"code": getattr(exc, "code", -1073445865), "msg": exc.message}}})

    def _handle(self):
        """Length, then authentication, then the body (read only when authenticated), then the resource."""
        self._new_session = None
        try:
            n = self.content_length(MAX_BODY_BYTES)
        except BodyError as exc:
            self.close_connection = True  # where this request's body ends is unknown: the connection cannot go on
            return self._error(exc)
        verdict = self._auth()
        if verdict not in ("session", "digest"):
            self.discard_body(n)  # read and forgotten (bounded, under the request's deadline): never kept
            self.handling()
            return self._challenge(stale=verdict == "stale")
        body = self.read_body(n)
        self.handling()
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        path = url.path.strip("/")
        if path == "logout":
            if verdict == "session":
                self.server.sessions.end(self._session_cookie())  # and its subscriptions with it
            return self._reply(204)
        if verdict == "digest":
            self._new_session = self.server.sessions.new()
        self._session = self._new_session or self._session_cookie()  # the session this request belongs to
        try:
            if path.startswith("poll/") and self.command == "GET":
                return self._poll(path.split("/", 1)[1])  # a long-lived WebSocket: it takes the lock per poll itself
            form = {k: v[0] for k, v in parse_qs(body.decode("latin-1")).items()} if self.command == "POST" else {}
            module = None
            if "value" in form and path.startswith("rw/rapid/symbol/data/RAPID/") and "set" in query.get("action", []):
                form["value"] = _literal(form["value"])  # parsed here, outside the controller's lock
            if path == "rw/rapid/tasks/T_ROB1" and self.command == "POST" and "loadmod" in query.get("action", []):
                module = self.server.ctrl.read_module(form.get("modulepath", ""))  # outside the lock
            self._body = body
            with self.server.ctrl.lock:
                if self.server.ctrl.system is not None and system_routes.route(self, self.server.ctrl, path, query, form):
                    return
                self._route(path, query, body, form, module)
        except RwsError as exc:
            self._error(exc)

    do_GET = do_POST = do_PUT = do_DELETE = lambda self: self._handle()  # noqa: E731

    def _route(self, path: str, q: dict, body: bytes, form: dict, module=None):
        ctrl: RwsController = self.server.ctrl
        m = self.command
        action = q.get("action", [None])[0]
        if path == "rw/rapid/execution":
            if m == "GET":
                return self._reply(200, ctrl.execution())
            if action in ("start", "stop", "resetpp"):
                ctrl.requests.append(action)
                return self._reply(204)
        elif path == "rw/rapid/tasks" and m == "GET":
            return self._reply(200, ctrl.tasks())
        elif path == "rw/rapid/tasks/T_ROB1" and m == "POST" and action == "loadmod":
            ctrl.loadmod(module)  # read and parsed by _handle before the lock was taken
            return self._reply(204)
        elif path.startswith("rw/rapid/symbol/data/RAPID/"):
            sym = path[len("rw/rapid/symbol/data/RAPID/"):]
            if m == "GET":
                return self._reply(200, ctrl.get_symbol(sym))
            if m == "POST" and action == "set":
                if "value" not in form:
                    raise RwsError(400, "set needs a value")
                ctrl.set_symbol(sym, form["value"])
                return self._reply(204)
        elif path == "rw/rapid/symbols" and action == "search-symbols":
            return self._reply(200, ctrl.symbols())
        elif path == "rw/panel/ctrlstate" and m == "GET":
            return self._reply(200, state({"_type": "pnl-ctrlstate", "ctrlstate": "motoron" if ctrl.c.motors_on
                                           else "motoroff"}))
        elif path == "rw/panel/opmode" and m == "GET":
            return self._reply(200, state({"_type": "pnl-opmode", "opmode": "AUTO"}))
        elif path == "rw/panel/speedratio":
            if m == "GET":
                return self._reply(200, state({"_type": "pnl-speedratio", "speedratio": f"{ctrl.speedratio:g}"}))
            if action == "setspeedratio":
                try:
                    v = float(form.get("speed-ratio", ""))
                except ValueError:
                    raise RwsError(400, "speed-ratio must be a number 0..100") from None
                if not 0 <= v <= 100:
                    raise RwsError(400, "speed-ratio must be in 0..100")
                ctrl.speedratio = v
                return self._reply(204)
        elif path == "rw/motionsystem/mechunits/ROB_1/jointtarget" and m == "GET":
            return self._reply(200, ctrl.jointtarget())
        elif path == "rw/motionsystem/mechunits/ROB_1/robtarget" and m == "GET":
            return self._reply(200, ctrl.robtarget(q))
        elif path.startswith("rw/iosystem/signals/"):
            name = path.split("/")[-1]
            if name not in ctrl.signals:
                raise RwsError(404, f"signal {name[:40]!r} not found: the controller has {', '.join(ctrl.signals)}")
            if m == "GET":
                v = ctrl.signals[name]
                return self._reply(200, state({"_type": "ios-signal-li", "name": name, "lvalue": f"{v:g}"}))
            if action == "set":
                ctrl.signals[name] = client_number(form.get("lvalue", ""), "lvalue")
                return self._reply(204)
        elif path.rstrip("/") in ("rw/elog/0",) and m == "GET":
            return self._reply(200, ctrl.elog())
        elif path == "fileservice/$HOME" or path.startswith("fileservice/$HOME/"):
            return self._files(path[len("fileservice/$HOME"):].lstrip("/"), body, q)
        elif path.startswith("fileservice"):
            raise RwsError(403, "the file service reaches $HOME only")
        elif path == "subscription" and m == "POST":
            return self._subscribe(body)
        elif path.startswith("subscription/") and m == "DELETE":
            if not self.server.subs.free(path.split("/", 1)[1]):
                raise RwsError(404, f"no subscription {path.split('/', 1)[1][:20]!r}")
            return self._reply(200)
        raise RwsError(404, f"no resource {m} /{path[:120]}")

    # ------------------------------------------------------------------ subscriptions
    def _subscribe(self, body: bytes):
        srv = self.server
        form = parse_qs(body.decode("latin-1"))
        resources = []
        for i in form.get("resources", []):
            r = form.get(i, [None])[0]
            if r is None:
                raise RwsError(400, f"resource {i[:20]!r} is named in resources but not given")
            if not (r == "/rw/rapid/execution;ctrlexecstate" or r == "/rw/elog/0" or
                    (r.startswith("/rw/rapid/symbol/data/RAPID/") and r.endswith(";value") and len(r) < 256)):
                raise RwsError(400, f"{r[:80]!r}: the twin subscribes to /rw/rapid/execution;ctrlexecstate, "
                               "/rw/rapid/symbol/data/RAPID/<task>/<name>;value and /rw/elog/0")
            resources.append(r)
        if not resources:
            raise RwsError(400, "a subscription needs at least one resource")
        if len(resources) > 64:
            raise RwsError(400, "at most 64 resources in one subscription")
        sid = srv.subs.open(resources, self._session)
        host = _esc(self.headers.get("Host", f"{srv.server_address[0]}:{srv.server_address[1]}")[:255])
        page = (f'<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
                f'<base href="http://{host}/"/></head><body><div class="status">'
                f'<a href="ws://{host}/poll/{sid}" rel="self">poll</a></div></body></html>')
        return self._reply(201, raw=page.encode(), content_type="application/xhtml+xml;v=2.0")

    def _poll(self, sid: str):
        """The subscription's WebSocket: the handshake and every frame through `websockets`' sans-I/O protocol."""
        import select

        from websockets.http11 import Request
        from websockets.server import ServerProtocol

        srv = self.server
        resources = srv.subs.get(sid)
        if resources is None:
            raise RwsError(404, f"no subscription {sid[:20]!r} to poll")
        proto = ServerProtocol(subprotocols=["robapi2_subscription"], max_size=MAX_WS_MESSAGE)
        # the request head as http.server parsed it, given to the protocol as bytes (its parser then goes on with
        # the frames); accept() checks the handshake (Upgrade, Connection, the key, version 13, the subprotocol)
        head = f"GET {self.path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in self.headers.items()) + "\r\n"
        proto.receive_data(head.encode("latin-1", "replace"))
        requests_in = [e for e in proto.events_received() if isinstance(e, Request)]
        if not requests_in:
            raise RwsError(400, "not a WebSocket handshake")
        response = proto.accept(requests_in[0])
        proto.send_response(response)
        self.close_connection = True
        sock = self.connection
        if not self._ws_flush(sock, proto) or response.status_code != 101:
            return
        srv.mark(self.request, "websocket")
        last: dict = {}
        ctrl: RwsController = srv.ctrl
        seen = ctrl.c.events.total  # a cursor by sequence number: the oldest events may be dropped meanwhile
        text = [None]  # the incremental UTF-8 decoder of the text message in progress
        try:
            while not srv.closing and srv.subs.get(sid) is not None:
                r, _, _ = select.select([sock], [], [], SUBSCRIPTION_POLL_S)
                if r:
                    try:
                        data = sock.recv(65536)
                    except OSError:
                        return
                    if data:
                        proto.receive_data(data)
                    else:
                        proto.receive_eof()
                    # pings are answered and closes acknowledged by the protocol itself; a client's data (RWS clients
                    # send none) is read and dropped, a text message checked as UTF-8 as RFC 6455 requires
                    for frame in proto.events_received():
                        if not self._ws_text_ok(frame, text):
                            proto.fail(1007, "a text message that is not UTF-8")
                    if not self._ws_flush(sock, proto) or proto.close_expected() or proto.state.name != "OPEN":
                        return
                items = []
                with ctrl.lock:
                    for res in resources:
                        if res.startswith("/rw/rapid/execution"):
                            v = "running" if ctrl.c.running else "stopped"
                            if last.get(res) != v:
                                items.append(f'<li class="rap-ctrlexecstate-ev" title="execution"><a href="{_esc(res)}" '
                                             f'rel="self"/><span class="ctrlexecstate">{v}</span></li>')
                        elif res == "/rw/elog/0":
                            for e in ctrl.c.events.since(seen):
                                items.append(f'<li class="elog-message-ev" title="message"><a href="/rw/elog/0/{e.seq}" '
                                             f'rel="self"/><span class="seqnum">{e.seq}</span></li>')
                            seen = ctrl.c.events.total
                            v = seen
                        else:
                            sym = res[len("/rw/rapid/symbol/data/RAPID/"):-len(";value")]
                            try:
                                v = ctrl.get_symbol(sym)["_embedded"]["_state"][0]["value"]
                            except RwsError:
                                v = None
                            if v is not None and last.get(res) != v:
                                items.append(f'<li class="rap-data" title="{_esc(sym)}"><a href="{_esc(res)}" rel="self"/>'
                                             f'<span class="value">{_esc(v)}</span></li>')
                        last[res] = v
                for item in items:
                    page = ('<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
                            '</head><body><div class="state"><a href="/subscription/' + sid + '" rel="group"></a><ul>'
                            + item + '</ul></div></body></html>')
                    proto.send_text(page.encode())
                if items and not self._ws_flush(sock, proto):
                    return
        finally:
            srv.subs.free(sid)  # a subscription lives as long as its WebSocket

    @staticmethod
    def _ws_text_ok(frame, text: list) -> bool:
        """Whether a client's data frame keeps its text message valid UTF-8 (``text[0]``: the decoder)."""
        import codecs

        from websockets.frames import Opcode

        if frame.opcode is Opcode.TEXT:
            text[0] = codecs.getincrementaldecoder("utf-8")()
        elif frame.opcode is not Opcode.CONT or text[0] is None:
            return True
        try:
            text[0].decode(frame.data, final=frame.fin)
        except UnicodeDecodeError:
            return False
        if frame.fin:
            text[0] = None
        return True

    @staticmethod
    def _ws_flush(sock, proto) -> bool:
        """Send what the protocol has to send; False when the connection is over (or cannot be written)."""
        try:
            for chunk in proto.data_to_send():
                if chunk == b"":  # the protocol's end of the stream
                    return False
                sock.sendall(chunk)
        except OSError:
            return False
        return True

    def _files(self, rel: str, body: bytes, q: dict, home: Path | None = None):
        """The file service on the controller's home (or ``home``, a device's folder), which may be the shared
        handshake folder: through `controller.transport.safedir.SafeDir` (regular files only, never a link, a
        FIFO or a device)."""
        from controller.transport.safedir import LinkError, SafeDir

        ctrl: RwsController = self.server.ctrl
        folder = ctrl.home if home is None else Path(home)
        p = ctrl.home_path(rel, folder)
        m = self.command
        try:
            sd = SafeDir(folder, follow=ctrl.follow)
        except LinkError as exc:
            raise RwsError(403 if not ctrl.follow else 500, str(exc)) from None
        try:
            if m == "GET":
                if p == folder:
                    items = [{"_type": "fs-dir" if is_dir else "fs-file", "_title": name}
                             for name, is_dir in sd.entries()]
                    return self._reply(200, state(*items))
                try:
                    data = sd.read_limited(p.name, MAX_BODY_BYTES)
                except FileNotFoundError:
                    raise RwsError(404, f"{rel}: no such file") from None
                return self._reply(200, raw=data, content_type="application/octet-stream")
            if m == "PUT":
                if p == folder:
                    raise RwsError(403, "a file name is needed")
                sd.replace(p.name, body)
                return self._reply(201)
            if m == "DELETE":
                try:
                    sd.remove(p.name)
                except FileNotFoundError:
                    raise RwsError(404, f"{rel}: no such file") from None
                return self._reply(204)
        except LinkError as exc:
            raise RwsError(403, str(exc)) from None
        except OSError as exc:
            raise RwsError(500, f"{p.name}: {exc.strerror}") from None
        finally:
            sd.close()
        raise RwsError(405, f"{m} is not allowed on the file service")


class RwsServer:
    """The HTTP server in a thread: ``start()``, ``close()``; ``port`` is the bound port (0 picks one).

    A host other than the loopback is refused with the public default password (`RwsConfigError`)."""

    def __init__(self, ctrl: RwsController, host: str = "127.0.0.1", port: int = 0,
                 user: str = DEFAULT_USER, password: str = DEFAULT_PASSWORD,
                 max_connections: int = MAX_CONNECTIONS, timeout_s: float = TIMEOUT_S, idle_s: float = IDLE_S):
        check_address(host, password)
        self.httpd = BoundedHTTPServer((host, port), _Handler, max_connections=max_connections, timeout_s=timeout_s,
                                       idle_s=idle_s)
        self.httpd.ctrl = ctrl
        self.httpd.auth = DigestAuth(user, password)
        self.httpd.sessions = Sessions()
        self.httpd.subs = Subscriptions()
        self.httpd.sessions.on_end = self.httpd.subs.free_session
        self.httpd.closing = False
        self.host, self.port = self.httpd.server_address[:2]
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="rws", daemon=True)

    def start(self) -> "RwsServer":
        self.thread.start()
        return self

    def close(self) -> None:
        self.httpd.closing = True
        self.httpd.shutdown()
        self.httpd.server_close()
