"""Controller room (RWS): Robot Web Services 1.0, the subset clients use, on a real HTTP server.

HTTP digest authentication (RFC 7616, MD5, qop "auth") with the controller's default user (``Default User`` /
``robotics``); a 401 on every resource without it. Bound to the loopback address unless told otherwise;
request bodies at most `MAX_BODY_BYTES`. The JSON forms (``?json=1``) are RobotWare 6's: a resource's state is
``{"_embedded": {"_state": [...]}}``, an error ``{"_embedded": {"status": {"code": ..., "msg": ...}}}``
[the shapes as RobotWare 6 clients read them; `abb-robot-client` is tested against this server].

Resources: ``rw/rapid/execution`` (state; start, stop, resetpp), ``rw/rapid/tasks``,
``rw/rapid/symbol/data/RAPID/T_ROB1/[Module/]name`` (get, set), ``rw/rapid/symbols?action=search-symbols``,
``rw/panel/ctrlstate``, ``rw/panel/opmode``, ``rw/panel/speedratio``,
``rw/motionsystem/mechunits/ROB_1/jointtarget`` and ``/robtarget``, ``rw/iosystem/signals/Local/DRV_1/NAME``,
``rw/elog/0``, ``fileservice/$HOME/...`` (list, read, upload, delete: plain names in the controller's home
folder only), ``logout``, and ``subscription``: a WebSocket (subprotocol ``robapi2_subscription``, RFC 6455
framing) that pushes the execution state, persistent variables and new event-log entries as RobotWare 6's
XHTML fragments, polled every `SUBSCRIPTION_POLL_S`.

The controller's state is read and written from the server's threads under `RwsController.lock`, which the
wall-clock driver holds while it steps the program.
"""

from __future__ import annotations

import hashlib
import json
import secrets
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

REALM = "validusers@robotcontroller.com"
SUBSCRIPTION_POLL_S = 0.05
WS_GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"  # RFC 6455
MAX_SUBSCRIPTIONS = 16
DEFAULT_USER, DEFAULT_PASSWORD = "Default User", "robotics"
MAX_BODY_BYTES = 1_000_000


class RwsError(Exception):
    def __init__(self, status: int, message: str, code: int = -1073445865):
        super().__init__(message)
        self.status, self.message, self.code = status, message, code


def _md5(s: str) -> str:
    return hashlib.md5(s.encode("utf-8")).hexdigest()


def _parse_digest(header: str) -> dict:
    out = {}
    for part in _split_params(header[len("Digest "):]):
        k, _, v = part.strip().partition("=")
        out[k.strip().lower()] = v.strip().strip('"')
    return out


def _split_params(s: str):
    cur, quoted = "", False
    for ch in s:
        if ch == '"':
            quoted = not quoted
        if ch == "," and not quoted:
            yield cur
            cur = ""
        else:
            cur += ch
    if cur:
        yield cur


def state(*items) -> dict:
    return {"_embedded": {"_state": list(items)}}


class RwsController:
    """What RWS serves: the emulated controller, its program, its home folder and signals; ``lock`` guards it."""

    def __init__(self, c, home: Path, loader=None):
        self.c, self.home = c, Path(home)
        self.loader = loader  # path -> (() -> a fresh run of that module): set by twin consumer
        self.lock = threading.RLock()
        self.requests: list[str] = []  # "start" / "stop" / "resetpp" for the driver
        self.speedratio = 100.0
        self.signals = {"DO_Gripper": 0.0, "DI_Ready": 1.0}
        self.started_wall = time.time()

    @property
    def task(self):
        """The RAPID interpreter's task of the running program (`controller.rapid.lang.interp.Task`), if any."""
        return getattr(self.c, "rapid_task", None)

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
        if not parts or parts[0].upper() != "T_ROB1":
            raise RwsError(404, f"unknown task in {path!r}: the controller has T_ROB1")
        name = parts[-1].lower()
        cell = self.task.globals.get(name)
        if cell is None:
            raise RwsError(404, f"symbol {parts[-1]!r} not found in T_ROB1", -1073442809)
        return cell

    def get_symbol(self, path: str):
        from controller.rapid.lang.values import format_value

        cell = self._cell(path)
        v = cell.value
        text = f'"{v}"' if isinstance(v, str) else format_value(v)
        return state({"_type": "rap-data", "_title": path, "value": text})

    def set_symbol(self, path: str, text: str):
        from controller.irc5.controller import RapidError

        cell = self._cell(path)
        if cell.storage == "const":
            raise RwsError(400, f"{cell.name} is a CONST: it cannot be set", -1073442806)
        try:
            value = self.task.literal(text, cell.type)
        except (RapidError, Exception) as exc:  # noqa: BLE001 - any text that is not a value of the type
            raise RwsError(400, f"{text[:60]!r} is not a {cell.type}: {exc}") from None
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
            items.append({"_type": "elog-message-li", "_title": f"/rw/elog/0/{e.seq}",
                          "msgtype": {"info": "1", "warning": "2", "error": "3"}[e.severity], "code": str(int(e.code)),
                          "tstamp": ts, "title": e.title, "desc": e.description, "conseqs": "", "causes": "",
                          "actions": "", "argc": "0"})
        return state(*items)

    def loadmod(self, modulepath: str) -> None:
        """Load a module from $HOME in place of the program (checked first; the program must be stopped): the
        driver takes it at its next step, and the next start runs it from main."""
        from controller.rapid.lang.interp import load
        from controller.rapid.lang.parser import LoadError

        if not modulepath.startswith("$HOME/"):
            raise RwsError(400, f"modulepath {modulepath!r}: modules are loaded from $HOME/<name>.mod")
        p = self.home_path(modulepath[len("$HOME/"):])
        if not p.is_file():
            raise RwsError(404, f"{modulepath}: no such file")
        if self.c.running:
            raise RwsError(409, "stop the program before loading a module (rw/rapid/execution?action=stop)")
        try:
            load([p])
        except LoadError as exc:
            raise RwsError(400, "the module does not load: " + "; ".join(str(d) for d in exc.diagnostics[:5]),
                           -1073442814) from None
        self.requests.append(("loadmod", p))

    # ------------------------------------------------------------------ files
    def home_path(self, rel: str) -> Path:
        """A plain file name in the home folder (no separators, no '..', no symlink), or a 403/404."""
        name = unquote(rel)
        if name in ("", "."):
            return self.home
        if "/" in name or "\\" in name or name in ("..",) or name.startswith(".") or "\x00" in name:
            raise RwsError(403, f"{rel!r}: the file service reaches plain file names in $HOME only")
        p = self.home / name
        if p.is_symlink():
            raise RwsError(403, f"{name}: symbolic links are refused")
        return p


class _Handler(BaseHTTPRequestHandler):
    server_version = "IRC5-twin-RWS/1.0"
    protocol_version = "HTTP/1.1"

    def log_message(self, fmt, *args):  # quiet: the event log is the controller's log
        return

    def setup(self):
        import socket

        super().setup()
        # headers and body go out in separate writes: without this, Nagle and delayed ACKs add 40 ms a request
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    # ------------------------------------------------------------------ auth
    def _auth(self) -> bool:
        srv = self.server
        h = self.headers.get("Authorization", "")
        cookie = self.headers.get("Cookie", "")
        for part in cookie.split(";"):
            k, _, v = part.strip().partition("=")
            if k == "ABBCX" and v in srv.sessions:
                return True
        if not h.startswith("Digest "):
            return False
        d = _parse_digest(h)
        if d.get("username") != srv.user or d.get("realm") != REALM or d.get("nonce") not in srv.nonces:
            return False
        ha1 = _md5(f"{srv.user}:{REALM}:{srv.password}")
        ha2 = _md5(f"{self.command}:{d.get('uri', '')}")
        if d.get("qop") == "auth":
            expect = _md5(f"{ha1}:{d['nonce']}:{d.get('nc', '')}:{d.get('cnonce', '')}:auth:{ha2}")
        else:
            expect = _md5(f"{ha1}:{d['nonce']}:{ha2}")
        return secrets.compare_digest(expect, d.get("response", ""))

    def _challenge(self):
        nonce = secrets.token_hex(16)
        self.server.nonces.add(nonce)
        body = b'{"_embedded": {"status": {"code": -1073445865, "msg": "401 Unauthorized: digest authentication required"}}}'
        self.send_response(401)
        self.send_header("WWW-Authenticate", f'Digest realm="{REALM}", qop="auth", nonce="{nonce}", '
                                             f'opaque="{secrets.token_hex(8)}", algorithm=MD5')
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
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
        self.end_headers()
        if body:
            self.wfile.write(body)

    def _body(self) -> bytes:
        n = int(self.headers.get("Content-Length") or 0)
        if n > MAX_BODY_BYTES:
            raise RwsError(413, f"the request body is {n} bytes; at most {MAX_BODY_BYTES}")
        return self.rfile.read(n) if n else b""

    def _handle(self):
        self._new_session = None
        try:
            body = self._body()
        except RwsError as exc:
            self.close_connection = True
            self._reply(exc.status, {"_embedded": {"status": {"code": exc.code, "msg": exc.message}}})
            return
        if not self._auth():
            self._challenge()
            return
        if not any(p.strip().startswith("ABBCX=") for p in self.headers.get("Cookie", "").split(";")):
            self._new_session = secrets.token_hex(12)
            self.server.sessions.add(self._new_session)
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        path = url.path.strip("/")
        try:
            if path.startswith("poll/") and self.command == "GET":
                self._poll(path.split("/", 1)[1])  # a long-lived WebSocket: it takes the lock per poll itself
            else:
                with self.server.ctrl.lock:
                    self._route(path, query, body)
        except RwsError as exc:
            self._reply(exc.status, {"_embedded": {"status": {"code": exc.code, "msg": exc.message}}})

    do_GET = do_POST = do_PUT = do_DELETE = lambda self: self._handle()  # noqa: E731

    def _route(self, path: str, q: dict, body: bytes):
        ctrl: RwsController = self.server.ctrl
        m = self.command
        form = {k: v[0] for k, v in parse_qs(body.decode("latin-1")).items()} if m == "POST" and body else {}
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
            ctrl.loadmod(form.get("modulepath", ""))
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
                raise RwsError(404, f"signal {name!r} not found: the controller has {', '.join(ctrl.signals)}")
            if m == "GET":
                v = ctrl.signals[name]
                return self._reply(200, state({"_type": "ios-signal-li", "name": name, "lvalue": f"{v:g}"}))
            if action == "set":
                try:
                    ctrl.signals[name] = float(form.get("lvalue", ""))
                except ValueError:
                    raise RwsError(400, "lvalue must be a number") from None
                return self._reply(204)
        elif path.rstrip("/") in ("rw/elog/0",) and m == "GET":
            return self._reply(200, ctrl.elog())
        elif path == "fileservice/$HOME" or path.startswith("fileservice/$HOME/"):
            return self._files(path[len("fileservice/$HOME"):].lstrip("/"), body, q)
        elif path.startswith("fileservice"):
            raise RwsError(403, "the file service reaches $HOME only")
        elif path == "logout":
            return self._reply(204)
        elif path == "subscription" and m == "POST":
            return self._subscribe(body)
        raise RwsError(404, f"no resource {m} /{path}")

    # ------------------------------------------------------------------ subscriptions
    def _subscribe(self, body: bytes):
        srv = self.server
        form = parse_qs(body.decode("latin-1"))
        resources = []
        for i in form.get("resources", []):
            r = form.get(i, [None])[0]
            if r is None:
                raise RwsError(400, f"resource {i} is named in resources but not given")
            if not (r == "/rw/rapid/execution;ctrlexecstate" or r == "/rw/elog/0" or
                    (r.startswith("/rw/rapid/symbol/data/RAPID/") and r.endswith(";value"))):
                raise RwsError(400, f"{r!r}: the twin subscribes to /rw/rapid/execution;ctrlexecstate, "
                               "/rw/rapid/symbol/data/RAPID/<task>/<name>;value and /rw/elog/0")
            resources.append(r)
        if not resources:
            raise RwsError(400, "a subscription needs at least one resource")
        if len(srv.subscriptions) >= MAX_SUBSCRIPTIONS:
            raise RwsError(503, f"at most {MAX_SUBSCRIPTIONS} subscriptions")
        sid = str(len(srv.subscriptions) + 1)
        srv.subscriptions[sid] = resources
        host = self.headers.get("Host", f"{srv.server_address[0]}:{srv.server_address[1]}")
        page = (f'<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
                f'<base href="http://{host}/"/></head><body><div class="status">'
                f'<a href="ws://{host}/poll/{sid}" rel="self">poll</a></div></body></html>')
        return self._reply(201, raw=page.encode(), content_type="application/xhtml+xml;v=2.0")

    def _poll(self, sid: str):
        import base64
        import select

        srv = self.server
        resources = srv.subscriptions.get(sid)
        key = self.headers.get("Sec-WebSocket-Key")
        if resources is None or key is None or self.headers.get("Upgrade", "").lower() != "websocket":
            raise RwsError(404, f"no subscription {sid} to poll over a WebSocket")
        accept = base64.b64encode(hashlib.sha1((key + WS_GUID).encode()).digest()).decode()
        self.send_response(101, "Switching Protocols")
        self.send_header("Upgrade", "websocket")
        self.send_header("Connection", "Upgrade")
        self.send_header("Sec-WebSocket-Accept", accept)
        self.send_header("Sec-WebSocket-Protocol", "robapi2_subscription")
        self.end_headers()
        self.wfile.flush()
        self.close_connection = True
        sock = self.connection
        last: dict = {}
        ctrl: RwsController = srv.ctrl
        seen = len(ctrl.c.events.events)
        while not srv.closing:
            r, _, _ = select.select([sock], [], [], SUBSCRIPTION_POLL_S)
            if r and not self._ws_read(sock):
                return
            items = []
            with ctrl.lock:
                for res in resources:
                    if res.startswith("/rw/rapid/execution"):
                        v = "running" if ctrl.c.running else "stopped"
                        if last.get(res) != v:
                            items.append(f'<li class="rap-ctrlexecstate-ev" title="execution"><a href="{res}" '
                                         f'rel="self"/><span class="ctrlexecstate">{v}</span></li>')
                    elif res == "/rw/elog/0":
                        events = ctrl.c.events.events
                        for e in events[seen:]:
                            items.append(f'<li class="elog-message-ev" title="message"><a href="/rw/elog/0/{e.seq}" '
                                         f'rel="self"/><span class="seqnum">{e.seq}</span></li>')
                        seen = len(events)
                        v = seen
                    else:
                        sym = res[len("/rw/rapid/symbol/data/RAPID/"):-len(";value")]
                        try:
                            v = ctrl.get_symbol(sym)["_embedded"]["_state"][0]["value"]
                        except RwsError:
                            v = None
                        if v is not None and last.get(res) != v:
                            items.append(f'<li class="rap-data" title="{sym}"><a href="{res}" rel="self"/>'
                                         f'<span class="value">{v}</span></li>')
                    last[res] = v
            for item in items:
                page = ('<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
                        '</head><body><div class="state"><a href="/subscription/' + sid + '" rel="group"></a><ul>'
                        + item + '</ul></div></body></html>')
                try:
                    self._ws_send(sock, page.encode())
                except OSError:
                    return

    @staticmethod
    def _ws_send(sock, payload: bytes, opcode: int = 1) -> None:
        n = len(payload)
        head = bytes([0x80 | opcode])
        if n < 126:
            head += bytes([n])
        elif n < 65536:
            head += bytes([126]) + n.to_bytes(2, "big")
        else:
            head += bytes([127]) + n.to_bytes(8, "big")
        sock.sendall(head + payload)

    def _ws_read(self, sock) -> bool:
        """One frame from the client: False when it closes (or sends what is not a WebSocket frame)."""
        def exact(n):
            buf = b""
            while len(buf) < n:
                chunk = sock.recv(n - len(buf))
                if not chunk:
                    raise OSError("closed")
                buf += chunk
            return buf

        try:
            b0, b1 = exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = int.from_bytes(exact(2), "big")
            elif n == 127:
                n = int.from_bytes(exact(8), "big")
            if n > MAX_BODY_BYTES:
                return False
            mask = exact(4) if b1 & 0x80 else b"\0\0\0\0"
            data = bytes(c ^ mask[i % 4] for i, c in enumerate(exact(n)))
        except OSError:
            return False
        op = b0 & 0x0F
        if op == 8:  # close: answer and end
            try:
                self._ws_send(sock, data[:2], opcode=8)
            except OSError:
                pass
            return False
        if op == 9:  # ping
            self._ws_send(sock, data, opcode=10)
        return True

    def _files(self, rel: str, body: bytes, q: dict):
        """The file service on the controller's home, which may be the shared handshake folder: through
        `controller.transport.safedir.SafeDir` (regular files only, never a link, a FIFO or a device)."""
        from controller.transport.safedir import LinkError, SafeDir

        ctrl: RwsController = self.server.ctrl
        p = ctrl.home_path(rel)
        m = self.command
        try:
            sd = SafeDir(ctrl.home)
        except LinkError as exc:
            raise RwsError(500, str(exc)) from None
        try:
            if m == "GET":
                if p == ctrl.home:
                    items = [{"_type": "fs-file" if c.is_file() else "fs-dir", "_title": c.name}
                             for c in sorted(ctrl.home.iterdir()) if not c.is_symlink()]
                    return self._reply(200, state(*items))
                try:
                    data = sd.read_limited(p.name, MAX_BODY_BYTES)
                except FileNotFoundError:
                    raise RwsError(404, f"{rel}: no such file") from None
                return self._reply(200, raw=data, content_type="application/octet-stream")
            if m == "PUT":
                if p == ctrl.home:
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
    """The HTTP server in a thread: ``start()``, ``close()``; ``port`` is the bound port (0 picks one)."""

    def __init__(self, ctrl: RwsController, host: str = "127.0.0.1", port: int = 0,
                 user: str = DEFAULT_USER, password: str = DEFAULT_PASSWORD):
        self.httpd = ThreadingHTTPServer((host, port), _Handler)
        self.httpd.daemon_threads = True
        self.httpd.ctrl = ctrl
        self.httpd.user, self.httpd.password = user, password
        self.httpd.nonces, self.httpd.sessions = set(), set()
        self.httpd.subscriptions, self.httpd.closing = {}, False
        self.host, self.port = self.httpd.server_address[:2]
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="rws", daemon=True)

    def start(self) -> "RwsServer":
        self.thread.start()
        return self

    def close(self) -> None:
        self.httpd.closing = True
        self.httpd.shutdown()
        self.httpd.server_close()
