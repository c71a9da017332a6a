"""Controller room (RAPID language): socket messaging — ``SocketCreate``, ``SocketConnect``, ``SocketBind``,
``SocketListen``, ``SocketAccept``, ``SocketSend``, ``SocketReceive`` (``\\Str`` and ``\\RawData``),
``SocketClose``, ``SocketGetStatus`` (moved from `controller.rapid.lang.builtins`, a chapter of its own)."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.common import whole
from controller.rapid.lang.builtins.registry import PREDEFINED, P, builtin

# ---------------------------------------------------------------------- socket messaging
# RAPID's socket messaging (Application manual - Controller software IRC5, socket messaging): TCP stream
# sockets; a blocking instruction waits at most \Time s (60 by default) and is ERR_SOCK_TIMEOUT after it.
# The twin's sockets are non-blocking and polled every SOCKET_POLL_S [assumed] on the controller's clock, so
# they wait under SimPy and on the wall clock alike.
SOCKET_POLL_S = 0.01
SOCKET_DEFAULT_TIME_S = 60.0
SOCKET_STR_MAX = 80  # SocketReceive \Str: at most 80 characters
SOCKET_STATES = {"socket_created": 1.0, "socket_connected": 2.0, "socket_bound": 3.0, "socket_listening": 4.0,
                 "socket_closed": 5.0}


class SocketState:
    open_kind = "socket"  # counted against the task's bound of open sockets (`Task.may_open`)

    def __init__(self):
        import socket

        try:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        except OSError as exc:  # no descriptor left on the host (EMFILE, ENFILE): the module's error, not ours
            raise RapidError("ERR_SOCK_UNSPEC", f"SocketCreate: the host cannot make a socket ({exc.strerror})") from None
        self.sock.setblocking(False)
        self.status = SOCKET_STATES["socket_created"]

    def close(self):
        try:
            self.sock.close()
        finally:
            self.status = SOCKET_STATES["socket_closed"]


def _sock(a, name="socket") -> SocketState:
    v = a[name].get()
    if not isinstance(v.obj, SocketState) or v.obj.status == SOCKET_STATES["socket_closed"]:
        raise RapidError("ERR_SOCK_CLOSED", "the socket is not created (SocketCreate) or is closed")
    return v.obj


def _address(task, text: str, what: str, bind: bool = False) -> str:
    """The IPv4 address a module's socket may use under the controller's network policy (``c.networks``: the
    loopback unless the user allows more), or the RAPID error its ERROR handler takes. An address is an IP
    literal, as the manual's SocketConnect and SocketBind take it: a name is never looked up (no DNS call can
    block the controller's cycle or fail outside the program). ``SocketBind "0.0.0.0"`` (every interface) binds
    the loopback only, unless every address is allowed."""
    import ipaddress

    networks = [ipaddress.ip_network(n, strict=False) for n in task.c.networks]
    try:
        ip = ipaddress.IPv4Address(text)
    except (ipaddress.AddressValueError, ValueError):
        raise RapidError("ERR_SOCK_UNSPEC", f"{what}: {text[:40]!r} is not an IPv4 address such as \"127.0.0.1\" "
                         "(names are not looked up)") from None
    if bind and ip.is_unspecified and not any(n.prefixlen == 0 for n in networks):
        return "127.0.0.1"
    if not any(ip in n for n in networks):
        allowed = ", ".join(str(n) for n in networks)
        raise RapidError("ERR_SOCK_UNSPEC", f"{what}: {ip} is outside the networks the twin lets a module reach "
                         f"({allowed}; twin consumer --network CIDR allows more)")
    return str(ip)


def _port(task, port: float) -> int:
    p = int(task.socket_port) if getattr(task, "socket_port", None) else whole(port, "the port")
    if not 0 < p < 65536:
        raise RapidError("ERR_ARGVALUE", f"a port is 1..65535, got {p}")
    return p


def _wait_ready(task, sock, what: str, seconds: float, write: bool = False):
    """Poll until the socket is readable (writable): generator of waits; ERR_SOCK_TIMEOUT after ``seconds``."""
    import select

    start = task.c.now
    while True:
        hint = task.link_expects(what) if hasattr(task, "link_expects") else 0.0
        r, w, _ = select.select([] if write else [sock], [sock] if write else [], [], hint)
        if r or w:
            return
        if task.c.now - start >= seconds:
            raise RapidError("ERR_SOCK_TIMEOUT", f"{what}: nothing within {V.format_num(seconds)} s")
        yield from task.c.wait_time(SOCKET_POLL_S)


builtin("SocketCreate", "proc", [P("Socket", "socketdev", "var"), P("UDP", "switch", optional=True, switch=True)])(
    lambda task, a: _socket_create(task, a))


def _socket_create(task, a):
    if "udp" in a:
        raise RapidError("ERR_NOT_EMULATED", "SocketCreate \\UDP is not emulated: the twin's sockets are TCP")
    task.may_open("socket")
    s = SocketState()
    task.open_objects.append(s)
    a["socket"].set(V.ObjectValue("socketdev", s))


@builtin("SocketConnect", "proc", [P("Socket", "socketdev", "var"), P("Address", "string"), P("Port", "num"),
                                   P("Time", "num", optional=True)], waits=True)
def _socket_connect(task, a):
    import errno as _errno

    s = _sock(a)
    addr = (_address(task, a["address"], "SocketConnect"), _port(task, a["port"]))
    limit = a.get("time", SOCKET_DEFAULT_TIME_S)
    start = task.c.now
    while True:
        code = s.sock.connect_ex(addr)
        if code in (0, _errno.EISCONN):
            s.status = SOCKET_STATES["socket_connected"]
            return
        if code not in (_errno.EINPROGRESS, _errno.EALREADY, _errno.EWOULDBLOCK, _errno.ECONNREFUSED):
            raise RapidError("ERR_SOCK_UNSPEC", f"SocketConnect {addr[0]}:{addr[1]}: {os_strerror(code)}")
        if code == _errno.ECONNREFUSED:  # nobody listens yet: try again on a fresh socket
            s.sock.close()
            import socket

            s.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.sock.setblocking(False)
        if task.c.now - start >= limit:
            raise RapidError("ERR_SOCK_TIMEOUT", f"SocketConnect {addr[0]}:{addr[1]}: no connection within "
                             f"{V.format_num(limit)} s")
        yield from task.c.wait_time(SOCKET_POLL_S)


def os_strerror(code: int) -> str:
    import os

    return os.strerror(code)


@builtin("SocketBind", "proc", [P("Socket", "socketdev", "var"), P("LocalAddress", "string"), P("LocalPort", "num")])
def _socket_bind(task, a):
    import socket

    s = _sock(a)
    host = _address(task, a["localaddress"], "SocketBind", bind=True)
    s.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.sock.bind((host, _port(task, a["localport"])))
    except OSError as exc:
        raise RapidError("ERR_SOCK_ADDR_INUSE" if exc.errno == 98 else "ERR_SOCK_UNSPEC",
                         f"SocketBind {a['localaddress']}:{int(a['localport'])}: {exc.strerror}") from exc
    s.status = SOCKET_STATES["socket_bound"]


@builtin("SocketListen", "proc", [P("Socket", "socketdev", "var")])
def _socket_listen(task, a):
    s = _sock(a)
    s.sock.listen(1)
    s.status = SOCKET_STATES["socket_listening"]


@builtin("SocketAccept", "proc", [P("Socket", "socketdev", "var"), P("ClientSocket", "socketdev", "var"),
                                  P("ClientAddress", "string", "var", optional=True), P("Time", "num", optional=True)],
         waits=True)
def _socket_accept(task, a):
    s = _sock(a)
    while True:
        yield from _wait_ready(task, s.sock, "SocketAccept", a.get("time", SOCKET_DEFAULT_TIME_S))
        task.may_open("socket")
        try:
            conn, addr = s.sock.accept()
            break
        except BlockingIOError:  # the peer gave up between the poll and the accept: wait on
            continue
        except OSError as exc:  # no descriptor left (EMFILE): the module's error; the connection waits in the queue
            raise RapidError("ERR_SOCK_UNSPEC", f"SocketAccept: the host cannot take the connection "
                             f"({exc.strerror})") from None
    conn.setblocking(False)
    c = SocketState.__new__(SocketState)
    c.sock, c.status = conn, SOCKET_STATES["socket_connected"]
    task.open_objects.append(c)
    a["clientsocket"].set(V.ObjectValue("socketdev", c))
    if "clientaddress" in a:
        a["clientaddress"].set(addr[0])


@builtin("SocketSend", "proc", [P("Socket", "socketdev", "var"), P("Str", "string", optional=True),
                                P("RawData", "anytype", optional=True), P("Data", "anytype", optional=True),
                                P("NoOfBytes", "num", optional=True)], waits=True)
def _socket_send(task, a):
    s = _sock(a)
    if "rawdata" in a:  # a rawbytes as it is (its valid length, or \\NoOfBytes of it) [doc]
        v = a["rawdata"]
        if not isinstance(v, V.ObjectValue) or v.type != "rawbytes":
            raise RapidError("ERR_ARGVALUE", "SocketSend \\RawData takes a rawbytes")
        data = bytes(v.obj.data) if v.obj is not None else b""
        text = None
    elif "str" in a:
        data = a["str"].encode("latin-1")
        text = a["str"]
    else:
        raise RapidError("ERR_NOT_EMULATED", "SocketSend: \\Str and \\RawData are emulated (\\Data is not)")
    if "noofbytes" in a:
        data = data[:int(a["noofbytes"])]
    while data:
        yield from _wait_ready(task, s.sock, "SocketSend", SOCKET_DEFAULT_TIME_S, write=True)
        try:
            n = s.sock.send(data)
        except OSError as exc:
            raise RapidError("ERR_SOCK_CLOSED", f"SocketSend: {exc.strerror}") from exc
        data = data[n:]
    if text is not None:
        task.on_socket_send(text)


@builtin("SocketReceive", "proc", [P("Socket", "socketdev", "var"), P("Str", "string", "var", optional=True),
                                   P("RawData", "anytype", "var", optional=True), P("Data", "anytype", "var", optional=True),
                                   P("ReadNoOfBytes", "num", optional=True), P("NoRecBytes", "num", "var", optional=True),
                                   P("Time", "num", optional=True)], waits=True)
def _socket_receive(task, a):
    s = _sock(a)
    if "str" not in a and "rawdata" not in a:
        raise RapidError("ERR_NOT_EMULATED", "SocketReceive: \\Str and \\RawData are emulated (\\Data is not)")
    most = SOCKET_STR_MAX if "str" in a else 1024  # a string holds 80 characters, a rawbytes 1024 bytes [doc]
    n = int(a.get("readnoofbytes", most))
    n = max(1, min(n, most))
    yield from _wait_ready(task, s.sock, "SocketReceive", a.get("time", SOCKET_DEFAULT_TIME_S))
    try:
        data = s.sock.recv(n)
    except OSError as exc:
        task.on_socket_receive(None)
        raise RapidError("ERR_SOCK_CLOSED", f"SocketReceive: {exc.strerror}") from exc
    if not data:
        s.status = SOCKET_STATES["socket_closed"]
        task.on_socket_receive(None)
        raise RapidError("ERR_SOCK_CLOSED", "SocketReceive: the peer closed the connection")
    if "norecbytes" in a:
        a["norecbytes"].set(float(len(data)))
    if "rawdata" in a:
        from controller.rapid.lang.builtins.rawbytes import raw

        raw(a["rawdata"]).data[:] = data
        return
    text = data.decode("latin-1")
    a["str"].set(text)
    task.on_socket_receive(text)


@builtin("SocketClose", "proc", [P("Socket", "socketdev", "var")])
def _socket_close(task, a):
    v = a["socket"].get()
    if isinstance(v.obj, SocketState):
        v.obj.close()
        task.forget(v.obj)


@builtin("SocketGetStatus", "func", [P("Socket", "socketdev", "var")], "socketstatus")
def _socket_status(task, a):
    v = a["socket"].get()
    return v.obj.status if isinstance(v.obj, SocketState) else SOCKET_STATES["socket_closed"]


PREDEFINED.update({name: ("socketstatus", num) for name, num in SOCKET_STATES.items()})
