"""Controller room (RWS): subscriptions — ``POST subscription`` opens one on a list of resources and answers the
address of its WebSocket (``ws://host/poll/{id}``, subprotocol ``robapi2_subscription``), which pushes each change
as RobotWare 6's XHTML fragments (every value escaped): the execution state, a persistent variable's value, new
event-log entries. RFC 6455 framing by `websockets`' sans-I/O `ServerProtocol` (masked client frames only, reserved
bits and control frames checked, `MAX_WS_MESSAGE`); at most `MAX_SUBSCRIPTIONS` live at once, ids never reused,
freed by ``DELETE subscription/{id}``, when their WebSocket closes, and with their session (``logout``)."""

from __future__ import annotations

import codecs
import html
import itertools
import select
import threading
from urllib.parse import parse_qs

from websockets.frames import Opcode
from websockets.http11 import Request
from websockets.server import ServerProtocol

from controller.rws.resources import RwsError

SUBSCRIPTION_POLL_S = 0.05
MAX_SUBSCRIPTIONS = 16
MAX_RESOURCES = 64
MAX_WS_MESSAGE = 65536  # a client's WebSocket message beyond this closes the socket (1009); clients send none
SYMBOL = "/rw/rapid/symbol/data/RAPID/"


def esc(v) -> str:
    return html.escape(str(v), quote=True)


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


def requested(body: bytes) -> list[str]:
    """The resources a ``POST subscription`` body names (``resources=1&1=/rw/...``), or a 400 that says which
    the twin subscribes to."""
    form = parse_qs(body.decode("latin-1"))
    resources = []
    for i in form.get("resources", []):
        if len(resources) == MAX_RESOURCES:
            raise RwsError(400, f"at most {MAX_RESOURCES} resources in one subscription")
        r = form.get(i, [None])[0]
        if r is None:
            raise RwsError(400, f"resource {i[:20]!r} is named in resources but not given")
        if not (r == "/rw/rapid/execution;ctrlexecstate" or r == "/rw/elog/0" or
                (r.startswith(SYMBOL) and r.endswith(";value") and len(r) < 256)):
            raise RwsError(400, f"{r[:80]!r}: the twin subscribes to /rw/rapid/execution;ctrlexecstate, "
                           "/rw/rapid/symbol/data/RAPID/<task>/<name>;value and /rw/elog/0")
        resources.append(r)
    if not resources:
        raise RwsError(400, "a subscription needs at least one resource")
    return resources


def opened_page(host: str, sid: str) -> bytes:
    """The answer to ``POST subscription``: the WebSocket's address."""
    host = esc(host[:255])
    return (f'<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
            f'<base href="http://{host}/"/></head><body><div class="status">'
            f'<a href="ws://{host}/poll/{sid}" rel="self">poll</a></div></body></html>').encode()


class Watch:
    """What a subscription has pushed: the last value of each resource and the event log's cursor (a sequence
    number: the oldest events may be dropped meanwhile). `changes` is called under the controller's lock."""

    def __init__(self, ctrl, resources: list[str]):
        self.ctrl, self.resources = ctrl, resources
        self.last: dict = {}
        self.seen = ctrl.c.events.total

    def changes(self) -> list[str]:
        ctrl, items = self.ctrl, []
        for res in self.resources:
            if res.startswith("/rw/rapid/execution"):
                v = "running" if ctrl.c.running else "stopped"
                if self.last.get(res) != v:
                    items.append(f'<li class="rap-ctrlexecstate-ev" title="execution"><a href="{esc(res)}" '
                                 f'rel="self"/><span class="ctrlexecstate">{v}</span></li>')
            elif res == "/rw/elog/0":
                for e in ctrl.c.events.since(self.seen):
                    items.append(f'<li class="elog-message-ev" title="message"><a href="/rw/elog/0/{e.seq}" '
                                 f'rel="self"/><span class="seqnum">{e.seq}</span></li>')
                self.seen = ctrl.c.events.total
                v = self.seen
            else:
                sym = res[len(SYMBOL):-len(";value")]
                try:
                    v = ctrl.get_symbol(sym)["_embedded"]["_state"][0]["value"]
                except RwsError:
                    v = None
                if v is not None and self.last.get(res) != v:
                    items.append(f'<li class="rap-data" title="{esc(sym)}"><a href="{esc(res)}" rel="self"/>'
                                 f'<span class="value">{esc(v)}</span></li>')
            self.last[res] = v
        return items


def event_page(sid: str, item: str) -> bytes:
    return ('<?xml version="1.0" encoding="utf-8"?><html xmlns="http://www.w3.org/1999/xhtml"><head>'
            '</head><body><div class="state"><a href="/subscription/' + sid + '" rel="group"></a><ul>'
            + item + '</ul></div></body></html>').encode()


def _text_ok(frame, text: list) -> bool:
    """Whether a client's data frame keeps its text message valid UTF-8 (``text[0]``: the decoder)."""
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


def _flush(sock, proto) -> bool:
    """Send what the protocol has to send; False when the connection is over (or cannot be written)."""
    try:
        for chunk in proto.data_to_send():
            if chunk == b"":  # the protocol's end of the stream
                return False
            sock.sendall(chunk)
    except OSError:
        return False
    return True


def serve_websocket(sock, head: bytes, sid: str, subs: Subscriptions, ctrl, closing, accepted) -> None:
    """The subscription's WebSocket on ``sock``: the handshake (``head``, the request head as bytes: accept()
    checks Upgrade, Connection, the key, version 13, the subprotocol), then a change pushed as it comes, polled
    every `SUBSCRIPTION_POLL_S` until the client closes, ``closing()`` or the subscription is freed.
    ``accepted()`` is told once the handshake succeeded (the connection is then not reaped)."""
    resources = subs.get(sid)
    if resources is None:
        raise RwsError(404, f"no subscription {sid[:20]!r} to poll")
    proto = ServerProtocol(subprotocols=["robapi2_subscription"], max_size=MAX_WS_MESSAGE)
    proto.receive_data(head)
    requests_in = [e for e in proto.events_received() if isinstance(e, Request)]
    if not requests_in:
        raise RwsError(400, "not a WebSocket handshake")
    response = proto.accept(requests_in[0])
    proto.send_response(response)
    if not _flush(sock, proto) or response.status_code != 101:
        return
    accepted()
    watch = Watch(ctrl, resources)
    text = [None]  # the incremental UTF-8 decoder of the text message in progress
    try:
        while not closing() and subs.get(sid) is not None:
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
                    if not _text_ok(frame, text):
                        proto.fail(1007, "a text message that is not UTF-8")
                if not _flush(sock, proto) or proto.close_expected() or proto.state.name != "OPEN":
                    return
            with ctrl.lock:
                items = watch.changes()
            for item in items:
                proto.send_text(event_page(sid, item))
            if items and not _flush(sock, proto):
                return
    finally:
        subs.free(sid)  # a subscription lives as long as its WebSocket
