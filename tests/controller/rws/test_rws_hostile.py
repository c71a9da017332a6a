"""Issue 24, item 4: a corpus of hostile HTTP and WebSocket clients against ``twin consumer --rws``.

Each case is a real client on a real socket (loopback), bounded in time; after every case the legitimate client
(`abb_robot_client.rws.RWS`, one session for the whole corpus) reads the controller again. None may crash the
server, hold it, write outside its home or succeed without the password. Waits are for events (a reply, the
server closing the connection), each with a bound that only a hang reaches; the server's own deadline is set
short (``--rws-timeout-s 2``) so that the cases that test it end soon.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tests.controller.rws.serving import start_rws_consumer

import pytest
import requests

rws_mod = pytest.importorskip("abb_robot_client.rws")

ROOT = Path(__file__).resolve().parents[3]
USER, PASSWORD, REALM = "Default User", "robotics", "validusers@robotcontroller.com"
TIMEOUT_S = 2.0  # the server's deadline for a whole request (--rws-timeout-s)
IDLE_S = 6.0  # how long it keeps an idle connection (--rws-idle-s)
BOUND_S = 30.0  # a bound on a hang: never a time a case is expected to take
MODULE = '''MODULE Hostile
    PERS num counter := 0;
    PERS string note := "<b>&amp;</b>";
    PROC main()
        WHILE TRUE DO
            counter := counter + 1;
            WaitTime 0.05;
        ENDWHILE
    ENDPROC
ENDMODULE
'''
BROKEN = "MODULE Broken\n    PROC main()\n        this is not RAPID\n    ENDPROC\nENDMODULE\n"
OUTCOMES: dict[str, int] = {}


def _md5(s: str) -> str:
    return hashlib.md5(s.encode()).hexdigest()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("rws-hostile")
    (d / "hostile.mod").write_text(MODULE)
    home = d / "home"
    home.mkdir()
    outside = d / "outside"
    outside.mkdir()
    (outside / "broken.mod").write_text(BROKEN)
    proc, port = start_rws_consumer(home, "--program", str(d / "hostile.mod"), "--rws-timeout-s", str(TIMEOUT_S),
                                    "--rws-idle-s", str(IDLE_S), "--rws-max-connections", "64", "--seconds", "1800")
    legit = rws_mod.RWS(f"http://127.0.0.1:{port}")
    # A server closes a kept-alive connection that stays idle (here after IDLE_S); a client that reuses it at that
    # very instant sees it closed, and an HTTP library retries the idempotent GET on a new one: the client's own
    # requests session, told to do so (its code unchanged).
    from requests.adapters import HTTPAdapter
    from urllib3.util.retry import Retry

    legit._session.mount("http://", HTTPAdapter(max_retries=Retry(total=2, connect=2, read=2, status=0,
                                                                  allowed_methods=frozenset({"GET"}))))
    assert legit.get_execution_state().ctrlexecstate == "running"
    yield {"port": port, "home": home, "outside": outside, "proc": proc, "legit": legit, "dir": d}
    proc.kill()
    proc.communicate()
    print("\nRWS hostile corpus outcomes: " + json.dumps(OUTCOMES, sort_keys=True))


def _still_serving(s) -> None:
    """The legitimate client reads the controller, and the server process lives."""
    assert s["proc"].poll() is None, "the server process died"
    assert s["legit"].get_execution_state().ctrlexecstate == "running"
    assert int(float(s["legit"].get_rapid_variable("counter"))) > 0


def _tally(outcome: str) -> None:
    OUTCOMES[outcome] = OUTCOMES.get(outcome, 0) + 1


def _raw(port: int, data: bytes, read: bool = True) -> bytes:
    """Send bytes on a fresh connection; what the server answers until it closes (bounded)."""
    with socket.create_connection(("127.0.0.1", port), timeout=BOUND_S) as s:
        s.sendall(data)
        if not read:
            return b""
        out = b""
        s.settimeout(BOUND_S)
        while True:
            try:
                chunk = s.recv(65536)
            except (ConnectionResetError, TimeoutError):
                break
            if not chunk:
                break
            out += chunk
            if b"\r\n\r\n" in out:
                head, _, rest = out.partition(b"\r\n\r\n")
                m = re.search(rb"Content-Length: (\d+)", head)
                if m and len(rest) >= int(m.group(1)):
                    break
        return out


def _status(reply: bytes) -> int:
    m = re.match(rb"HTTP/1\.[01] (\d{3})", reply)
    return int(m.group(1)) if m else -1


def _challenge(port: int, path: str = "/rw/panel/opmode") -> dict:
    r = requests.get(f"http://127.0.0.1:{port}{path}", timeout=BOUND_S)
    assert r.status_code == 401
    from urllib.request import parse_http_list, parse_keqv_list

    return parse_keqv_list(parse_http_list(r.headers["WWW-Authenticate"][len("Digest "):]))


def _digest(method: str, uri: str, ch: dict, nc: int = 1, qop: bool = True, password: str = PASSWORD,
            user: str = USER, extra: str = "") -> str:
    ha1 = _md5(f"{user}:{REALM}:{password}")
    ha2 = _md5(f"{method}:{uri}")
    cnonce = "0a4f113b"
    if qop:
        resp = _md5(f"{ha1}:{ch['nonce']}:{nc:08x}:{cnonce}:auth:{ha2}")
        return (f'Digest username="{user}", realm="{REALM}", nonce="{ch["nonce"]}", uri="{uri}", '
                f'qop=auth, nc={nc:08x}, cnonce="{cnonce}", response="{resp}", algorithm=MD5{extra}')
    resp = _md5(f"{ha1}:{ch['nonce']}:{ha2}")
    return f'Digest username="{user}", realm="{REALM}", nonce="{ch["nonce"]}", uri="{uri}", response="{resp}"'


def _get(port: int, path: str, auth: str | None = None, **kw) -> requests.Response:
    headers = {"Authorization": auth} if auth else {}
    return requests.get(f"http://127.0.0.1:{port}{path}", headers=headers, timeout=BOUND_S, **kw)


# ---------------------------------------------------------------------- lengths and bodies
LENGTH_CASES = {
    "negative": (b"-1", 400), "minus zero": (b"-0", 400), "plus sign": (b"+5", 400), "hex": (b"0x10", 400),
    "exponent": (b"1e3", 400), "words": (b"abc", 400), "two values": (b"1, 2", 400), "empty": (b"", 400),
    "huge": (b"1000000000000", 413), "just over the bound": (b"1000001", 413), "20 digits": (b"9" * 20, 400),
}


@pytest.mark.parametrize("name", sorted(LENGTH_CASES))
def test_a_bad_content_length_is_refused_at_once_without_reading(server, name):
    value, want = LENGTH_CASES[name]
    # 100 bytes follow the head, fewer than any length named: a server that read a body would wait for the rest
    # and be cut at its deadline with no answer; the status says it answered on the head
    reply = _raw(server["port"], b"POST /rw/rapid/execution?action=stop HTTP/1.1\r\nHost: x\r\nContent-Length: " + value
                 + b"\r\n\r\n" + b"x" * 100)
    assert _status(reply) == want, reply[:200]
    _tally(f"length {want}")
    _still_serving(server)


@pytest.mark.parametrize("te", [b"chunked", b"gzip, chunked", b"identity"])
def test_a_transfer_encoding_is_refused(server, te):
    reply = _raw(server["port"], b"POST /rw/rapid/execution?action=stop HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: " + te
                 + b"\r\n\r\n5\r\nhello\r\n0\r\n\r\n")
    assert _status(reply) == 501 and b"Content-Length" in reply
    _tally("transfer-encoding 501")
    _still_serving(server)


def test_two_content_lengths_are_refused(server):
    reply = _raw(server["port"], b"POST /rw/rapid/execution HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n"
                 b"Content-Length: 5\r\n\r\nabcde")
    assert _status(reply) == 400
    _tally("length 400")
    _still_serving(server)


def test_an_unauthenticated_body_gets_401_and_the_connection_goes_on(server):
    body = b"value=1" * 1000
    req = (b"POST /rw/rapid/symbol/data/RAPID/T_ROB1/counter?action=set HTTP/1.1\r\nHost: x\r\nContent-Length: %d\r\n\r\n"
           % len(body) + body)
    with socket.create_connection(("127.0.0.1", server["port"]), timeout=BOUND_S) as s:
        s.sendall(req + b"GET /rw/panel/opmode HTTP/1.1\r\nHost: x\r\n\r\n")
        got = b""
        while got.count(b"HTTP/1.1 401") < 2:
            chunk = s.recv(65536)
            assert chunk, got
            got += chunk
    assert got.count(b"HTTP/1.1 401") == 2  # the discarded body was not taken for the next request
    _tally("401")
    _still_serving(server)


@pytest.mark.parametrize("name, data, want", [
    ("garbage", b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03" + b"\x00" * 64 + b"\r\n\r\n", 400),
    ("request line too long", b"GET /" + b"a" * 70000 + b" HTTP/1.1\r\n\r\n", 414),
    ("too many headers", b"GET / HTTP/1.1\r\n" + b"".join(b"X-%d: y\r\n" % i for i in range(150)) + b"\r\n", 431),
    ("bad version", b"GET / HTTP/9.9\r\nHost: x\r\n\r\n", 505),
])
def test_malformed_requests_get_an_http_error(server, name, data, want):
    reply = _raw(server["port"], data)
    # a request line that is not HTTP/1.x is answered as HTTP/0.9 would be: the error page alone
    assert _status(reply) == want or (_status(reply) == -1 and f"Error code: {want}".encode() in reply), reply[:300]
    _tally(f"malformed {want}")
    _still_serving(server)


# ---------------------------------------------------------------------- connections that hold on
def _closed_by_server(s: socket.socket) -> bool:
    s.settimeout(BOUND_S)
    try:
        while True:
            chunk = s.recv(4096)
            if not chunk:
                return True
    except ConnectionResetError:
        return True
    except TimeoutError:
        return False


def test_two_hundred_idle_connections_do_not_hold_the_server(server):
    conns = [socket.create_connection(("127.0.0.1", server["port"]), timeout=BOUND_S) for _ in range(200)]
    try:
        with ThreadPoolExecutor(16) as pool:
            closing = [pool.submit(_closed_by_server, c) for c in conns]
            while not all(f.done() for f in closing):  # the legitimate client gets in past them all the while
                _still_serving(server)
                time.sleep(0.1)
            closed = [f.result() for f in closing]
        assert all(closed), f"{closed.count(False)} idle connection(s) still open after {BOUND_S} s"
    finally:
        for c in conns:
            c.close()
    _tally("idle closed")
    _still_serving(server)


def test_a_header_sent_a_byte_at_a_time_is_cut_at_the_deadline(server):
    head = b"GET /rw/panel/opmode HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + b"z" * 400 + b"\r\n\r\n"
    cut, sent = False, 0
    with socket.create_connection(("127.0.0.1", server["port"]), timeout=BOUND_S) as s:
        for i, b in enumerate(head):
            sent = i
            try:
                s.sendall(bytes([b]))
            except (BrokenPipeError, ConnectionResetError):
                cut = True
                break
            if i % 10 == 9:
                _still_serving(server)  # others are served while this one trickles in
            r, _, _ = select_readable(s, 0.05)
            if r:
                cut = _closed_by_server(s)
                break
    assert cut, "the slow header was never cut"
    assert sent < len(head) - 1, "cut only once the whole head was in"  # the deadline, not the end of the head
    _tally("slow header cut")
    _still_serving(server)


def select_readable(s, timeout):
    import select

    return select.select([s], [], [], timeout)


def test_a_body_sent_too_slowly_is_cut_at_the_deadline(server):
    s0 = server["legit"]._session.cookies.get("ABBCX")
    with socket.create_connection(("127.0.0.1", server["port"]), timeout=BOUND_S) as s:
        s.sendall(b"POST /rw/panel/speedratio?action=setspeedratio HTTP/1.1\r\nHost: x\r\nCookie: ABBCX=%s\r\n"
                  b"Content-Length: 100000\r\n\r\nspeed-ratio=" % s0.encode())
        assert _closed_by_server(s)
    _tally("slow body cut")
    _still_serving(server)


# ---------------------------------------------------------------------- digest answers that must not pass
def test_a_digest_answer_is_bound_to_its_resource_nonce_count_and_qop(server):
    port = server["port"]
    ch = _challenge(port)
    ok = _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=1))
    assert ok.status_code == 200  # the control: a right answer passes
    cases = {
        "replayed on another resource": _get(port, "/rw/rapid/execution", _digest("GET", "/rw/panel/opmode", ch, nc=2)),
        "uri of another resource": _get(port, "/rw/rapid/execution",
                                        _digest("GET", "/rw/rapid/execution", ch, nc=3).replace(
                                            'uri="/rw/rapid/execution"', 'uri="/rw/panel/opmode"')),
        "nc repeated": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=1)),
        "nc going back": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=0)),
        "without qop": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, qop=False)),
        "wrong password": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=5, password="x")),
        "wrong user": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=6, user="Admin")),
        "another algorithm": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=7).replace(
            "algorithm=MD5", "algorithm=SHA-256")),
        "made-up nonce": _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", {"nonce": "00" * 16}, nc=1)),
        "basic": _get(port, "/rw/panel/opmode", "Basic " + base64.b64encode(f"{USER}:{PASSWORD}".encode()).decode()),
        "garbage": _get(port, "/rw/panel/opmode", 'Digest ,,,="=,"'),
        "unterminated quote": _get(port, "/rw/panel/opmode", 'Digest username="Default User, realm="x'),
    }
    for name, r in cases.items():
        assert r.status_code == 401, name
        assert "ABBCX" not in r.headers.get("Set-Cookie", ""), name
        _tally("digest 401")
    later = _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", ch, nc=9))
    assert later.status_code == 200  # a higher nc on the same nonce: the client's next request
    _still_serving(server)


def test_an_old_nonce_is_stale_and_thousands_of_401s_leave_memory_bounded(server):
    port = server["port"]
    old = _challenge(port)

    def rss_kib() -> int:
        status = Path(f"/proc/{server['proc'].pid}/status").read_text()
        return int(re.search(r"VmRSS:\s+(\d+) kB", status).group(1))

    def hammer(n: int) -> int:
        got = 0
        with socket.create_connection(("127.0.0.1", port), timeout=BOUND_S) as s:
            f = s.makefile("rb")
            for i in range(n):
                s.sendall(b"GET /rw/panel/opmode HTTP/1.1\r\nHost: x\r\n\r\n")
                line = f.readline()
                length = 0
                while True:
                    h = f.readline()
                    if h in (b"\r\n", b""):
                        break
                    if h.lower().startswith(b"content-length:"):
                        length = int(h.split(b":")[1])
                f.read(length)
                got += line.startswith(b"HTTP/1.1 401")
        return got

    with ThreadPoolExecutor(4) as pool:
        assert sum(pool.map(hammer, [250] * 4)) == 1000  # a warm-up: the server's buffers and caches reach size
    before = rss_kib()
    with ThreadPoolExecutor(4) as pool:
        assert sum(pool.map(hammer, [2500] * 4)) == 10_000
    after = rss_kib()
    growth_mib = (after - before) / 1024
    (server["dir"] / "rss.json").write_text(json.dumps({"before_kib": before, "after_kib": after}))
    print(f"\n10,000 unauthenticated requests: the server's RSS {before / 1024:.1f} -> {after / 1024:.1f} MiB")
    assert growth_mib < 8, f"memory grew by {growth_mib:.1f} MiB over 10,000 unauthenticated requests"
    # the first nonce is long forgotten (bounded store): a right answer to it is stale, never accepted
    r = _get(port, "/rw/panel/opmode", _digest("GET", "/rw/panel/opmode", old, nc=1))
    assert r.status_code == 401 and "stale=true" in r.headers["WWW-Authenticate"]
    _tally("stale 401")
    _still_serving(server)


def test_logout_ends_the_session(server):
    port = server["port"]
    s = requests.Session()
    s.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
    assert s.get(f"http://127.0.0.1:{port}/rw/panel/opmode?json=1", timeout=BOUND_S).status_code == 200
    cookie = s.cookies.get("ABBCX")
    assert cookie
    assert s.get(f"http://127.0.0.1:{port}/logout", timeout=BOUND_S).status_code == 204
    r = requests.get(f"http://127.0.0.1:{port}/rw/panel/opmode", cookies={"ABBCX": cookie}, timeout=BOUND_S)
    assert r.status_code == 401
    _tally("logout 401")
    _still_serving(server)


# ---------------------------------------------------------------------- subscriptions and WebSockets
def _session(port: int) -> requests.Session:
    s = requests.Session()
    s.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
    return s


def _subscribe(s: requests.Session, port: int, host: str | None = None, resource="/rw/rapid/execution;ctrlexecstate"):
    headers = {"Host": host} if host else {}
    return s.post(f"http://127.0.0.1:{port}/subscription", data={"resources": ["1"], "1": resource, "1-p": "1"},
                  headers=headers, timeout=BOUND_S)


def test_a_hundred_subscriptions_opened_and_closed_and_the_next_works(server):
    port = server["port"]
    s = _session(port)
    for i in range(100):
        r = _subscribe(s, port)
        assert r.status_code == 201, (i, r.text)
        sid = re.search(r"/poll/(\d+)", r.text).group(1)
        if i % 2:
            assert s.delete(f"http://127.0.0.1:{port}/subscription/{sid}", timeout=BOUND_S).status_code == 200
        else:  # the other half closed by their WebSocket closing
            ws = _ws_connect(port, sid, s.cookies.get("ABBCX"))
            ws.sendall(_frame(8, struct.pack("!H", 1000)))
            _ws_read_close(ws)
            ws.close()
            _wait_freed(s, port, sid)
    r = _subscribe(s, port)
    assert r.status_code == 201, r.text
    _tally("subscriptions freed")
    _still_serving(server)


def _wait_freed(s, port, sid):
    t_end = time.monotonic() + BOUND_S
    while s.delete(f"http://127.0.0.1:{port}/subscription/{sid}", timeout=BOUND_S).status_code != 404:
        assert time.monotonic() < t_end, f"subscription {sid} never freed after its WebSocket closed"
        time.sleep(0.02)


def _ws_connect(port: int, sid: str, cookie: str) -> socket.socket:
    key = base64.b64encode(os.urandom(16)).decode()
    sock = socket.create_connection(("127.0.0.1", port), timeout=BOUND_S)
    sock.sendall((f"GET /poll/{sid} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: robapi2_subscription"
                  f"\r\nCookie: ABBCX={cookie}\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        assert chunk, head
        head += chunk
    assert head.startswith(b"HTTP/1.1 101"), head
    return sock


def _frame(opcode: int, payload: bytes, mask: bool = True, rsv: int = 0, fin: bool = True, length=None) -> bytes:
    n = len(payload) if length is None else length
    b0 = (0x80 if fin else 0) | rsv << 4 | opcode
    if n < 126:
        head = bytes([b0, (0x80 if mask else 0) | n])
    elif n < 65536:
        head = bytes([b0, (0x80 if mask else 0) | 126]) + struct.pack("!H", n)
    else:
        head = bytes([b0, (0x80 if mask else 0) | 127]) + struct.pack("!Q", n)
    if not mask:
        return head + payload
    key = os.urandom(4)
    return head + key + bytes(c ^ key[i % 4] for i, c in enumerate(payload))


def _ws_read_close(sock: socket.socket) -> int | None:
    """Read server frames until its close frame (its status code) or the end of the connection (None)."""
    sock.settimeout(BOUND_S)
    buf = b""
    while True:
        try:
            chunk = sock.recv(65536)
        except (ConnectionResetError, TimeoutError):
            return None
        if not chunk:
            return None
        buf += chunk
        while len(buf) >= 2:
            op, n = buf[0] & 0x0F, buf[1] & 0x7F
            off = 2
            if n == 126:
                if len(buf) < 4:
                    break
                n, off = struct.unpack("!H", buf[2:4])[0], 4
            elif n == 127:
                if len(buf) < 10:
                    break
                n, off = struct.unpack("!Q", buf[2:10])[0], 10
            if len(buf) < off + n:
                break
            payload, buf = buf[off:off + n], buf[off + n:]
            if op == 8:
                return struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005


WS_CASES = {
    "unmasked frame": (_frame(1, b"hello", mask=False), 1002),
    "reserved bits": (_frame(1, b"hello", rsv=4), 1002),
    "oversized frame": (_frame(2, b"", length=10_000_000), 1009),
    "long control frame": (_frame(9, b"p" * 200), 1002),
    "fragmented control frame": (_frame(9, b"ping", fin=False), 1002),
    "unknown opcode": (_frame(3, b"x"), 1002),
    "text not UTF-8": (_frame(1, b"\xff\xfe"), 1007),
}


def _subscribed_ws(port: int):
    """A session, its subscription to the execution state, and that subscription's open WebSocket."""
    s = _session(port)
    sid = re.search(r"/poll/(\d+)", _subscribe(s, port).text).group(1)
    return s, sid, _ws_connect(port, sid, s.cookies.get("ABBCX"))


@pytest.mark.parametrize("name", sorted(WS_CASES))
def test_a_bad_websocket_frame_closes_that_socket_only(server, name):
    port = server["port"]
    s, sid, ws = _subscribed_ws(port)
    data, code = WS_CASES[name]
    ws.sendall(data)
    assert _ws_read_close(ws) == code
    ws.close()
    _wait_freed(s, port, sid)
    _tally(f"websocket {code}")
    _still_serving(server)


def _recv_until(ws: socket.socket, marker: bytes) -> bytes:
    """What the server sends until ``marker`` has come (each read bounded)."""
    ws.settimeout(BOUND_S)
    got = b""
    while marker not in got:
        chunk = ws.recv(65536)
        assert chunk, got
        got += chunk
    return got


def test_a_ping_gets_its_pong(server):
    s, sid, ws = _subscribed_ws(server["port"])
    ws.sendall(_frame(9, b"are you there"))
    got = _recv_until(ws, b"are you there")
    assert bytes([0x8A, len(b"are you there")]) + b"are you there" in got  # a pong, unmasked, same payload
    ws.sendall(_frame(8, struct.pack("!H", 1000)))
    assert _ws_read_close(ws) == 1000
    ws.close()
    _tally("websocket pong")
    _still_serving(server)


def test_markup_in_host_and_values_is_escaped(server):
    port = server["port"]
    s = _session(port)
    r = _subscribe(s, port, host='x"/><script>alert(1)</script>')
    assert r.status_code == 201 and "<script>" not in r.text and "&lt;script&gt;" in r.text
    sid = re.search(r"/poll/(\d+)", r.text).group(1)
    s.delete(f"http://127.0.0.1:{port}/subscription/{sid}", timeout=BOUND_S)
    s = _session(port)  # the cookie of that Host would be a second one of another domain
    r = _subscribe(s, port, resource="/rw/rapid/symbol/data/RAPID/T_ROB1/note;value")
    sid = re.search(r"/poll/(\d+)", r.text).group(1)
    ws = _ws_connect(port, sid, s.cookies.get("ABBCX"))
    got = _recv_until(ws, b"</html>")
    assert b"<b>" not in got and b"&lt;b&gt;&amp;amp;&lt;/b&gt;" in got  # the PERS string's value, escaped
    ws.close()
    _wait_freed(s, port, sid)
    _tally("escaped")
    _still_serving(server)


# ---------------------------------------------------------------------- loadmod and the file service
def test_loadmod_of_a_link_swapped_during_the_requests_never_reads_outside(server):
    port, home, outside = server["port"], server["home"], server["outside"]
    s = _session(port)
    good = home / "swap.mod"
    link = home / ".swap-link"
    plain = home / ".swap-plain"
    stop = threading.Event()
    s.post(f"http://127.0.0.1:{port}/rw/rapid/execution?action=stop", timeout=BOUND_S)
    t_end = time.monotonic() + BOUND_S
    while server["legit"].get_execution_state().ctrlexecstate != "stopped":  # the driver takes the stop at its step
        assert time.monotonic() < t_end
        time.sleep(0.02)

    def swapper():
        while not stop.is_set():
            plain.write_text(MODULE)
            os.replace(plain, good)  # a regular file with a module that loads
            link.symlink_to(outside / "broken.mod")
            os.replace(link, good)  # the same name, now a link to a module that does not load

    good.write_text(MODULE)  # the name exists from the start (each swap below is an atomic rename)
    t = threading.Thread(target=swapper, daemon=True)
    t.start()
    codes = []
    try:
        for _ in range(60):
            r = s.post(f"http://127.0.0.1:{port}/rw/rapid/tasks/T_ROB1?action=loadmod",
                       data={"modulepath": "$HOME/swap.mod"}, timeout=BOUND_S)
            codes.append(r.status_code)
            assert r.status_code in (204, 403), r.text  # 400 would be the outside module, read through the link
    finally:
        stop.set()
        t.join(BOUND_S)
    assert 204 in codes and 403 in codes, codes  # both sides of the swap were met
    for f in (good, link, plain):
        if f.is_symlink() or f.exists():
            f.unlink()
    # the last module loaded is the good one (the same text as the program's): start it
    s.post(f"http://127.0.0.1:{port}/rw/rapid/execution?action=start", timeout=BOUND_S)
    t_end = time.monotonic() + BOUND_S
    while server["legit"].get_execution_state().ctrlexecstate != "running":
        assert time.monotonic() < t_end
        time.sleep(0.02)
    _tally("loadmod through a link refused")
    _still_serving(server)


@pytest.mark.parametrize("path", ["/fileservice/$HOME/../outside/broken.mod", "/fileservice/$HOME/%2e%2e%2fx",
                                  "/fileservice/$HOME/a%00b", "/fileservice/$TEMP/x", "/fileservice/$HOME/.swap"])
def test_the_file_service_writes_nowhere_else(server, path):
    s = _session(server["port"])
    before = sorted(p.name for p in server["outside"].iterdir())
    r = s.put(f"http://127.0.0.1:{server['port']}{path}", data=b"MODULE X\nENDMODULE\n", timeout=BOUND_S)
    assert r.status_code in (403, 404), (path, r.status_code)
    assert sorted(p.name for p in server["outside"].iterdir()) == before
    _tally(f"file service {r.status_code}")
    _still_serving(server)


# ---------------------------------------------------------------------- the address and the password
def test_a_public_address_with_the_default_password_is_refused_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(tmp_path), "--rws", "0.0.0.0:0",
                        "--seconds", "5"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "public default password" in lines[0], r.stderr
    assert not any(tmp_path.iterdir())  # refused before the handshake was touched


def test_a_password_of_ones_own_replaces_the_default(tmp_path):
    pw = tmp_path / "pw.txt"
    pw.write_text("not-robotics-42\n")
    home = tmp_path / "home"
    home.mkdir()
    proc, port = start_rws_consumer(home, "--rws-password-file", str(pw), "--seconds", "600")
    try:
        url = f"http://127.0.0.1:{port}/rw/panel/opmode?json=1"
        assert requests.get(url, auth=requests.auth.HTTPDigestAuth(USER, PASSWORD), timeout=BOUND_S).status_code == 401
        ok = requests.get(url, auth=requests.auth.HTTPDigestAuth(USER, "not-robotics-42"), timeout=BOUND_S)
        assert ok.status_code == 200
    finally:
        proc.kill()
        proc.communicate()
