"""Controller room (RWS): Robot Web Services 1.0, the subset clients use, on a real HTTP server —
`RwsController` (what is served: the emulated controller, its program or system, its home folder) and
`RwsServer` (the server in a thread).

The parts, one concern a module: `controller.rws.app` (the route table and ``handle(request) -> response``, no
socket), `controller.rws.resources` (what the routes share, and the protocol of what differs between the one
program's controller, `controller.rws.program`, and a system folder's, `controller.rws.system`),
`controller.rws.files` (the file service), `controller.rws.subscriptions` (subscriptions and their WebSocket),
`controller.rws.auth` (digest authentication, sessions) and `controller.rws.httpd` (the socket adapter on a
bounded HTTP server).

HTTP digest authentication (RFC 7616, MD5, qop "auth": nonces that expire, ``nc`` never replayed, the ``uri`` the
request's own) with the controller's default user (``Default User`` / ``robotics``); a 401 on every resource
without it, decided before any body is read (an unauthenticated body is discarded, never kept). Bound to the
loopback address unless told otherwise, and refused on any other address with the public default password; a
server no client can hold (a connection cap, a deadline for a whole request, timeouts on every read and write);
request bodies at most `controller.rws.httpd.MAX_BODY_BYTES`, with a ``Content-Length`` of digits (no chunked
bodies). The JSON forms (``?json=1``) are RobotWare 6's: a resource's state is ``{"_embedded": {"_state":
[...]}}``, an error ``{"_embedded": {"status": {"code": ..., "msg": ...}}}`` [the shapes as RobotWare 6 clients
read them; `abb-robot-client` is tested against this server].

Resources (`controller.rws.app.ROUTES`): ``rw/rapid/execution`` (state; start, stop, resetpp),
``rw/rapid/tasks``, ``rw/rapid/symbol/data/RAPID/T_ROB1/[Module/]name`` (get, set),
``rw/rapid/symbols?action=search-symbols``, ``rw/panel/ctrlstate``, ``rw/panel/opmode``, ``rw/panel/speedratio``,
``rw/motionsystem/mechunits/ROB_1/jointtarget`` and ``/robtarget``, ``rw/iosystem/signals/Local/DRV_1/NAME``,
``rw/elog/0``, ``fileservice/$HOME/...`` (list, read, upload, delete: plain names in the controller's home
folder only), ``logout``, and ``subscription`` (a WebSocket that pushes changes: `controller.rws.subscriptions`).

The controller's state is read and written from the server's threads under `RwsController.lock`, which the
wall-clock driver holds while it steps the program.
"""

from __future__ import annotations

import ipaddress
import threading
import time
from pathlib import Path

from controller.errors import ControllerError
from controller.rws.app import RwsApp
from controller.rws.auth import DEFAULT_PASSWORD, DEFAULT_USER
from controller.rws.files import plain_name
from controller.rws.httpd import IDLE_S, MAX_CONNECTIONS, TIMEOUT_S, RwsHTTPServer
from controller.rws.program import ProgramResources
from controller.rws.resources import Literal, RwsError, parse_client_literal, state
from controller.rws.system import SystemResources

__all__ = ["DEFAULT_PASSWORD", "DEFAULT_USER", "RwsConfigError", "RwsController", "RwsServer", "check_address",
           "is_loopback"]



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
        # what differs between the one program's controller and a system folder's (controller.rws.resources)
        self.resources = SystemResources(self) if system is not None else ProgramResources(self)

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

    # ------------------------------------------------------------------ resources (both backends)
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
        """Set a symbol to a literal of its type: ``text`` as the client sent it, or as `controller.rws.resources.parse_client_literal` parsed it
        (outside the lock); never an expression or a call, which a real controller does not take either."""
        from controller.irc5.controller import RapidError

        cell = self._cell(path)
        if cell.storage == "const":
            raise RwsError(400, f"{cell.name} is a CONST: it cannot be set", -1073442806)
        parsed = text.value if isinstance(text, Literal) else parse_client_literal(text).value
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
        """A plain file name in the home folder (or ``home``: a device's), or a 403
        (`controller.rws.files.plain_name`)."""
        return plain_name(self.home if home is None else home, rel)


class RwsServer:
    """The HTTP server in a thread: ``start()``, ``close()``; ``port`` is the bound port (0 picks one).

    A host other than the loopback is refused with the public default password (`RwsConfigError`)."""

    def __init__(self, ctrl: RwsController, host: str = "127.0.0.1", port: int = 0,
                 user: str = DEFAULT_USER, password: str = DEFAULT_PASSWORD,
                 max_connections: int = MAX_CONNECTIONS, timeout_s: float = TIMEOUT_S, idle_s: float = IDLE_S):
        check_address(host, password)
        self.app = RwsApp(ctrl)
        self.httpd = RwsHTTPServer((host, port), self.app, user, password, max_connections=max_connections,
                                   timeout_s=timeout_s, idle_s=idle_s)
        self.host, self.port = self.httpd.server_address[:2]
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="rws", daemon=True)

    def start(self) -> "RwsServer":
        self.thread.start()
        return self

    def close(self) -> None:
        self.httpd.closing = True
        self.httpd.shutdown()
        self.httpd.server_close()
