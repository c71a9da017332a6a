"""Controller room (RWS): the socket adapter of the RWS application (`RwsHTTPServer`, `RwsHandler`: HTTP in,
`controller.rws.app.Request` to the application, its `controller.rws.app.Response` out, digest authentication and
the WebSocket's bytes here), on an HTTP server that no client can hold — bounded connections, deadlines, bodies.

The standard library's threading HTTP server (`http.server`: request line and headers parsed there, at most
100 headers of 64 KiB), with what it leaves to its user:

- **connections**: at most ``max_connections`` at once. At the cap, the connection that has waited longest for
  its next request (idle, or sending its head a byte at a time) is closed to make room; when every connection is
  inside a request, the new one is answered ``503`` and closed at once, never queued behind the others.
- **deadlines**: a kept-alive connection may stay idle (no byte of a next request) for ``idle_s``; from its
  first byte, a request has ``timeout_s`` to come in whole (head and body), however slowly the bytes come (a
  reaper thread closes it past that), and every single read or write on its socket times out after
  ``timeout_s`` too. A request being handled and a WebSocket that was accepted are not reaped (the WebSocket's
  own writes still time out). A client that reuses a connection the server has just closed for idleness sees it
  closed, as with any HTTP server: its HTTP library opens another (or retries an idempotent request).
- **bodies**: `read_body` takes ``Content-Length`` only as digits (no sign, no spaces, one header) up to
  ``max_body``, and refuses ``Transfer-Encoding`` (chunked bodies: no length to bound before reading).
  `discard_body` reads a body in chunks and forgets it (an unauthenticated request's body is never kept).
"""

from __future__ import annotations

import logging
import re
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import urlsplit

from controller.rws.app import Request, error
from controller.rws.auth import DigestAuth, Sessions
from controller.rws.resources import RwsError
from controller.rws.subscriptions import serve_websocket

log = logging.getLogger(__name__)

MAX_CONNECTIONS = 128
TIMEOUT_S = 10.0
IDLE_S = 60.0
_DIGITS = re.compile(r"^[0-9]{1,18}$")


class BodyError(Exception):
    """A request whose body cannot be taken: ``status`` and a message that says what is accepted."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status, self.message = status, message


class _Conn:
    __slots__ = ("sock", "state", "since", "closed")

    def __init__(self, sock):
        self.sock, self.state, self.since, self.closed = sock, "waiting", time.monotonic(), False

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            try:
                self.sock.shutdown(socket.SHUT_RDWR)  # the handler's blocked read returns at once
            except OSError:
                pass


class BoundedHTTPServer(ThreadingHTTPServer):
    """`ThreadingHTTPServer` with a connection cap, a whole-request deadline and per-operation timeouts."""

    daemon_threads = True
    request_queue_size = 64

    def __init__(self, address, handler, max_connections: int = MAX_CONNECTIONS, timeout_s: float = TIMEOUT_S,
                 idle_s: float = IDLE_S):
        if max_connections < 1 or not timeout_s > 0 or not idle_s > 0:
            raise ValueError("max_connections must be >= 1, timeout_s and idle_s > 0")
        self.max_connections, self.timeout_s, self.idle_s = max_connections, timeout_s, idle_s
        self._conns: dict[int, _Conn] = {}
        self._conns_lock = threading.Lock()
        self._stop = threading.Event()
        super().__init__(address, handler)
        self._reaper = threading.Thread(target=self._reap, name="rws-reaper", daemon=True)
        self._reaper.start()

    # ------------------------------------------------------------------ admission
    def process_request(self, request, client_address):
        with self._conns_lock:
            live = [c for c in self._conns.values() if not c.closed]
            if len(live) >= self.max_connections:
                waiting = [c for c in live if c.state in ("idle", "waiting")]
                if not waiting:
                    self._refuse(request)
                    return
                victim = min(waiting, key=lambda c: c.since)
                victim.close()
            self._conns[id(request)] = _Conn(request)
        request.settimeout(self.timeout_s)
        super().process_request(request, client_address)

    @staticmethod
    def _refuse(request) -> None:
        body = b'{"_embedded": {"status": {"code": -1073445865, "msg": "503: too many connections"}}}'
        try:
            request.setblocking(False)
            request.send(b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: close\r\n"
                         b"Content-Length: %d\r\n\r\n" % len(body) + body)
        except OSError:
            pass
        try:
            request.close()
        except OSError:
            pass

    def shutdown_request(self, request):
        with self._conns_lock:
            self._conns.pop(id(request), None)
        super().shutdown_request(request)

    def mark(self, request, state: str) -> None:
        """The connection's state: ``idle`` (no byte of a request yet: its socket's idle timeout), ``waiting``
        (inside a request: the deadline runs), ``handling`` or ``websocket`` (not reaped)."""
        c = self._conns.get(id(request))
        if c is not None:
            c.state, c.since = state, time.monotonic()

    # ------------------------------------------------------------------ the deadline
    def _reap(self) -> None:
        period = min(0.25, self.timeout_s / 4)
        while not self._stop.wait(period):
            now = time.monotonic()
            with self._conns_lock:
                for c in self._conns.values():
                    if c.state == "waiting" and not c.closed and now - c.since > self.timeout_s:
                        c.close()

    def server_close(self):
        self._stop.set()
        with self._conns_lock:
            for c in self._conns.values():
                c.close()
        super().server_close()


class BoundedHandler(BaseHTTPRequestHandler):
    """A request handler that tells its server when it waits for a request and when it handles one."""

    protocol_version = "HTTP/1.1"

    def log_message(self, fmt, *args):  # quiet: the event log is the controller's log
        return

    def setup(self):
        super().setup()
        # headers and body go out in separate writes: without this, Nagle and delayed ACKs add 40 ms a request
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def handle_one_request(self):
        srv = self.server
        try:
            srv.mark(self.request, "idle")
            self.connection.settimeout(srv.idle_s)
            if not self.rfile.peek(1):  # the first byte of the next request (or one already buffered), or the end
                self.close_connection = True
                return
            self.connection.settimeout(srv.timeout_s)
            srv.mark(self.request, "waiting")
            super().handle_one_request()
        except (TimeoutError, ConnectionError, OSError, ValueError):  # timed out, cut, or closed by the reaper
            self.close_connection = True

    def handling(self) -> None:
        """The whole request is in: the deadline stops."""
        self.server.mark(self.request, "handling")

    def content_length(self, max_body: int) -> int:
        """The body's length from the headers, or a `BodyError` (411/413/400/501) that says what is accepted."""
        if self.headers.get("Transfer-Encoding") is not None:
            raise BodyError(501, "Transfer-Encoding is not accepted (a chunked body has no length to bound): send "
                                 "the body with a Content-Length")
        values = self.headers.get_all("Content-Length") or []
        if len(values) > 1:
            raise BodyError(400, "more than one Content-Length: send one")
        if not values:
            return 0
        text = values[0].strip()
        if not _DIGITS.match(text):
            raise BodyError(400, f"Content-Length {text[:20]!r} is not a number of bytes: digits only, 0 to {max_body}")
        n = int(text)
        if n > max_body:
            raise BodyError(413, f"the request body is {n} bytes; at most {max_body}")
        return n

    def read_body(self, n: int) -> bytes:
        data = self.rfile.read(n) if n else b""
        if len(data) != n:
            raise ConnectionError("the client closed the connection inside its body")
        return data

    def discard_body(self, n: int) -> None:
        while n > 0:
            chunk = self.rfile.read(min(n, 65536))
            if not chunk:
                raise ConnectionError("the client closed the connection inside its body")
            n -= len(chunk)


# ---------------------------------------------------------------------- the RWS application's socket adapter
MAX_BODY_BYTES = 1_000_000
UNAUTHORIZED = b'{"_embedded": {"status": {"code": -1073445865, "msg": "401 Unauthorized: digest authentication required"}}}'


class RwsHTTPServer(BoundedHTTPServer):
    """The bounded server of one RWS application (`controller.rws.app.RwsApp`): its digest authentication and
    sessions (`controller.rws.auth`); ``closing`` ends the WebSockets."""

    def __init__(self, address, app, user: str, password: str, **bounds):
        self.app = app
        self.auth = DigestAuth(user, password)
        self.sessions = Sessions()
        self.sessions.on_end = app.subs.free_session  # a session's subscriptions end with it
        self.closing = False
        super().__init__(address, RwsHandler, **bounds)


class RwsHandler(BoundedHandler):
    """HTTP in, `controller.rws.app.Request` to the application, its `Response` out: the body's length first,
    then authentication, then the body (read only when authenticated), then the application; ``logout`` here
    (it ends the session); a ``poll`` answer's WebSocket served on this connection
    (`controller.rws.subscriptions.serve_websocket`)."""

    server_version = "IRC5-twin-RWS/1.0"
    server: RwsHTTPServer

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

    def _send(self, status: int, body: bytes, content_type: str | None, headers: tuple = ()) -> None:
        self.send_response(status)
        for k, v in headers:
            self.send_header(k, v)
        if content_type and body:
            self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if body:
            self.wfile.write(body)

    def _handle(self):
        srv = self.server
        try:
            n = self.content_length(MAX_BODY_BYTES)
        except BodyError as exc:
            self.close_connection = True  # where this request's body ends is unknown: the connection cannot go on
            r = error(exc)
            return self._send(r.status, r.body(), r.content_type)
        verdict = self._auth()
        if verdict not in ("session", "digest"):
            self.discard_body(n)  # read and forgotten (bounded, under the request's deadline): never kept
            self.handling()
            return self._send(401, UNAUTHORIZED, "application/json",
                              (("WWW-Authenticate", srv.auth.challenge(stale=verdict == "stale")),))
        body = self.read_body(n)
        self.handling()
        if urlsplit(self.path).path.strip("/") == "logout":
            if verdict == "session":
                srv.sessions.end(self._session_cookie())  # and its subscriptions with it
            return self._send(204, b"", None)
        new_session = srv.sessions.new() if verdict == "digest" else None
        host = self.headers.get("Host") or f"{srv.server_address[0]}:{srv.server_address[1]}"
        request = Request(self.command, self.path, body, host, new_session or self._session_cookie())
        r = srv.app.handle(request)
        cookie = (("Set-Cookie", f"ABBCX={new_session}; Path=/"),) if new_session else ()
        if r.websocket is None:
            return self._send(r.status, r.body(), r.content_type, cookie)
        # the request head as http.server parsed it, given to the WebSocket protocol as bytes (its parser then goes
        # on with the frames)
        self.close_connection = True
        head = f"GET {self.path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in self.headers.items()) + "\r\n"
        try:
            serve_websocket(self.connection, head.encode("latin-1", "replace"), r.websocket, srv.app.subs,
                            srv.app.ctrl, lambda: srv.closing, lambda: srv.mark(self.request, "websocket"))
        except RwsError as exc:
            r = error(exc)
            self._send(r.status, r.body(), r.content_type, cookie)

    do_GET = do_POST = do_PUT = do_DELETE = lambda self: self._handle()  # noqa: E731
