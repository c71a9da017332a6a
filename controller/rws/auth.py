"""Controller room (RWS): who may talk to the controller — HTTP digest authentication and sessions, bounded.

Digest as RFC 7616 describes it with MD5 and ``qop="auth"`` (what RobotWare 6 asks for and clients answer): the
header parsed by the standard library (`urllib.request.parse_http_list`, `parse_keqv_list`), every field the
challenge requires present, the ``uri`` the very request target, ``nc`` strictly increasing per nonce (a replayed
answer is refused), nonces that expire (``stale=true`` then, so a client that knows the password simply answers
again) and are bounded in number (the oldest forgotten first), so that any number of unauthenticated requests
leaves the server's memory as it was. Sessions (the ``ABBCX`` cookie a client sends after its first answer) are
made only after a valid digest answer, end at logout or after ``idle_s`` unused, and are bounded in number too
(the least recently used forgotten first).
"""

from __future__ import annotations

import hashlib
import re
import secrets
import threading
import time
from collections import OrderedDict
from urllib.request import parse_http_list, parse_keqv_list

REALM = "validusers@robotcontroller.com"
DEFAULT_USER, DEFAULT_PASSWORD = "Default User", "robotics"
NONCE_TTL_S = 300.0
MAX_NONCES = 256
SESSION_IDLE_S = 1800.0
MAX_SESSIONS = 64  # [assumed] a bound of the twin's (RobotWare also limits its sessions; its number is not in the notes)
_NC = re.compile(r"^[0-9a-fA-F]{8}$")
REQUIRED = ("username", "realm", "nonce", "uri", "response", "qop", "nc", "cnonce")


def _md5(s: str) -> str:
    return hashlib.md5(s.encode("utf-8")).hexdigest()


def parse_digest(header: str) -> dict[str, str] | None:
    """The fields of an ``Authorization: Digest ...`` header (names in lower case), or None when it is not one."""
    scheme, _, rest = header.strip().partition(" ")
    if scheme.lower() != "digest" or not rest.strip():
        return None
    try:
        fields = parse_keqv_list(parse_http_list(rest))
    except ValueError:  # an item without '='
        return None
    return {k.strip().lower(): v for k, v in fields.items()}


class DigestAuth:
    """Nonces handed out in challenges and the answers checked against them (thread-safe)."""

    def __init__(self, user: str = DEFAULT_USER, password: str = DEFAULT_PASSWORD, realm: str = REALM,
                 nonce_ttl_s: float = NONCE_TTL_S, max_nonces: int = MAX_NONCES, clock=time.monotonic):
        self.user, self.password, self.realm = user, password, realm
        self.ttl, self.max = nonce_ttl_s, max_nonces
        self.clock = clock
        self._nonces: OrderedDict[str, list] = OrderedDict()  # nonce -> [created, highest nc seen]
        self._lock = threading.Lock()
        self._ha1 = _md5(f"{user}:{realm}:{password}")

    def challenge(self, stale: bool = False) -> str:
        """A ``WWW-Authenticate`` value with a fresh nonce (the oldest forgotten beyond `MAX_NONCES`)."""
        nonce = secrets.token_hex(16)
        now = self.clock()
        with self._lock:
            self._expire(now)
            self._nonces[nonce] = [now, 0]
            while len(self._nonces) > self.max:
                self._nonces.popitem(last=False)
        return (f'Digest realm="{self.realm}", qop="auth", nonce="{nonce}", opaque="{secrets.token_hex(8)}", '
                f'algorithm=MD5' + (", stale=true" if stale else ""))

    def _expire(self, now: float) -> None:
        while self._nonces:
            nonce, (created, _) = next(iter(self._nonces.items()))
            if now - created <= self.ttl:
                break
            self._nonces.popitem(last=False)

    def check(self, method: str, target: str, header: str) -> str:
        """``ok``, ``stale`` (a right answer to a nonce that expired or was forgotten: challenge again) or ``bad``."""
        d = parse_digest(header)
        if d is None or any(not d.get(k) for k in REQUIRED):
            return "bad"
        if (d["username"] != self.user or d["realm"] != self.realm or d["qop"] != "auth"
                or d.get("algorithm", "MD5").upper() != "MD5" or d["uri"] != target or not _NC.match(d["nc"])):
            return "bad"
        ha2 = _md5(f"{method}:{d['uri']}")
        expect = _md5(f"{self._ha1}:{d['nonce']}:{d['nc']}:{d['cnonce']}:auth:{ha2}")
        if not secrets.compare_digest(expect.encode(), d["response"].encode("utf-8", "replace")):
            return "bad"
        nc = int(d["nc"], 16)
        with self._lock:
            self._expire(self.clock())
            entry = self._nonces.get(d["nonce"])
            if entry is None:
                return "stale"
            if nc <= entry[1]:
                return "bad"  # a replayed answer (or one out of order)
            entry[1] = nc
        return "ok"


class Sessions:
    """The session cookies handed out after a valid answer (thread-safe, bounded, idle ones expire)."""

    def __init__(self, max_sessions: int = MAX_SESSIONS, idle_s: float = SESSION_IDLE_S, clock=time.monotonic):
        self.max, self.idle_s, self.clock = max_sessions, idle_s, clock
        self._last: OrderedDict[str, float] = OrderedDict()
        self._lock = threading.Lock()
        self.on_end = None  # called with a session that ends (logout, idle, evicted): its subscriptions go too

    def new(self) -> str:
        token = secrets.token_hex(12)
        ended = []
        with self._lock:
            ended += self._expire(self.clock())
            self._last[token] = self.clock()
            while len(self._last) > self.max:
                ended.append(self._last.popitem(last=False)[0])
        self._ended(ended)
        return token

    def valid(self, token: str) -> bool:
        ended = []
        with self._lock:
            ended += self._expire(self.clock())
            ok = token in self._last
            if ok:
                self._last[token] = self.clock()
                self._last.move_to_end(token)
        self._ended(ended)
        return ok

    def end(self, token: str) -> bool:
        with self._lock:
            found = self._last.pop(token, None) is not None
        if found:
            self._ended([token])
        return found

    def _expire(self, now: float) -> list[str]:
        out = []
        while self._last:
            token, last = next(iter(self._last.items()))
            if now - last <= self.idle_s:
                break
            self._last.popitem(last=False)
            out.append(token)
        return out

    def _ended(self, tokens: list[str]) -> None:
        if self.on_end is not None:
            for t in tokens:
                self.on_end(t)
