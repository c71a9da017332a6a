"""Waiting for events in tests: a condition polled until it holds, with a bound that only a hang reaches."""

from __future__ import annotations

import time


def wait_for(condition, bound_s: float, what: str, poll_s: float = 0.01):
    """Poll ``condition()`` until it returns a true value (returned); an AssertionError naming ``what`` after
    ``bound_s`` — a bound on a hang, never a time the test's work is expected to take."""
    t_end = time.monotonic() + bound_s
    while True:
        v = condition()
        if v:
            return v
        if time.monotonic() > t_end:
            raise AssertionError(f"waited {bound_s:g} s for {what}")
        time.sleep(poll_s)


def connect_when_listening(port: int, bound_s: float, what: str, host: str = "127.0.0.1"):
    """A TCP connection to ``host:port`` once something listens there (a RAPID server's SocketListen), within
    ``bound_s`` (a bound on a hang only)."""
    import socket

    def attempt():
        try:
            return socket.create_connection((host, port), timeout=5)
        except OSError:
            return None
    return wait_for(attempt, bound_s, what)
