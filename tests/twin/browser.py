"""A real browser for the tests: Debian's Chromium, headless, driven through the DevTools protocol over
``--remote-debugging-pipe`` (JSON messages ended by a NUL byte, Chromium reading on its fd 3 and writing on
its fd 4: no WebSocket library and no debugging port to collide with another test).

WebGL comes from SwiftShader (``--enable-unsafe-swiftshader``: Chromium's CPU renderer; the machine has no
GPU), which is what Rerun's web viewer needs to start. The flags that keep Chromium off the network are the
machine's notes' (a closed network refuses its background connections). Every wait is bounded; `close` ends
the browser's whole process group and removes its profile folder.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time

import pytest

FLAGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--disable-default-apps", "--mute-audio", "--window-size=1280,800",
         "--remote-debugging-pipe"]

#: A script run in every new document before the page's own: it keeps the Rerun viewer's `WebHandle` (the
#: page holds it in a local variable) on ``window.__twin_handle`` once the viewer starts, so the test can ask
#: the viewer what it has loaded (`save_recording`, the viewer's own encoding of its active recording). Both
#: names are the bundled web viewer's (`re_viewer.js` of rerun-sdk 0.41: `WebHandle.start`, `save_recording`);
#: after a Rerun upgrade, look there if the viewer never reports a recording.
KEEP_HANDLE = """
const __twinWatch = setInterval(() => {
  if (typeof wasm_bindgen !== 'undefined' && wasm_bindgen.WebHandle) {
    const start = wasm_bindgen.WebHandle.prototype.start;
    wasm_bindgen.WebHandle.prototype.start = function (canvas) { window.__twin_handle = this; return start.call(this, canvas); };
    clearInterval(__twinWatch);
  }
}, 1);
"""

#: The viewer's active recording as base64 RRD bytes, or '' while it has none.
SAVED_RECORDING = """(() => {
  const h = window.__twin_handle;
  if (!h) return '';
  let b;
  try { b = h.save_recording(); } catch (e) { return ''; }
  let s = '';
  for (let i = 0; i < b.length; i += 32768) s += String.fromCharCode.apply(null, b.subarray(i, i + 32768));
  return btoa(s);
})()"""


def chromium_or_skip() -> str:
    """The Chromium binary; in CI (``CI`` set) its absence fails, elsewhere it skips."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found:
        return found
    if os.environ.get("CI"):
        pytest.fail("chromium is not installed (.ci/run installs Debian's chromium package)")
    pytest.skip("chromium is not installed here (Debian: apt-get install chromium)")


class DevToolsError(RuntimeError):
    pass


class Chromium:
    """One headless Chromium with one page, spoken to through the DevTools protocol."""

    def __init__(self, binary: str, timeout_s: float = 30.0):
        self.profile = tempfile.mkdtemp(prefix="twin-chromium-")
        self.timeout_s = timeout_s
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        self.console: list[str] = []
        self._buf = b""
        self._id = 0

        def wire():  # in the child: its fd 3 reads our commands, its fd 4 carries its answers
            a, b = os.dup(to_chrome_r), os.dup(from_chrome_w)
            os.dup2(a, 3)
            os.dup2(b, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self.proc = subprocess.Popen([binary, *FLAGS, f"--user-data-dir={self.profile}", "about:blank"],
                                     preexec_fn=wire, close_fds=False, start_new_session=True,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        try:
            targets = self.call("Target.getTargets")["targetInfos"]
            page = next(t for t in targets if t["type"] == "page")
            self.session = self.call("Target.attachToTarget", {"targetId": page["targetId"], "flatten": True})["sessionId"]
            for domain in ("Page.enable", "Runtime.enable"):
                self.call(domain, session=self.session)
        except BaseException:
            self.close()
            raise

    # --- the protocol
    def _messages(self, timeout_s: float) -> list[dict]:
        ready, _, _ = select.select([self._from_chrome], [], [], timeout_s)
        if ready:
            chunk = os.read(self._from_chrome, 1 << 20)
            if not chunk:
                raise DevToolsError(f"chromium closed its pipe (exit {self.proc.poll()})")
            self._buf += chunk
        out = []
        while b"\0" in self._buf:
            raw, self._buf = self._buf.split(b"\0", 1)
            out.append(json.loads(raw))
        return out

    def _event(self, m: dict) -> None:
        if m.get("method") == "Runtime.consoleAPICalled":
            self.console.append(" ".join(str(a.get("value", a.get("description", ""))) for a in m["params"]["args"]))

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._id += 1
        msg: dict = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            for m in self._messages(0.5):
                if m.get("id") == self._id:
                    if "error" in m:
                        raise DevToolsError(f"{method}: {m['error']}")
                    return m.get("result", {})
                self._event(m)
        raise DevToolsError(f"{method}: no answer within {self.timeout_s:g} s")

    def pump(self, seconds: float) -> None:
        """Let the page run, collecting its console, for up to ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            for m in self._messages(min(left, 0.5)):
                self._event(m)

    # --- what a test asks
    def open(self, url: str, before: str | None = None) -> None:
        if before:
            self.call("Page.addScriptToEvaluateOnNewDocument", {"source": before}, session=self.session)
        self.call("Page.navigate", {"url": url}, session=self.session)

    def evaluate(self, expression: str):
        r = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=self.session)
        if "exceptionDetails" in r:
            raise DevToolsError(f"{expression[:60]}...: {r['exceptionDetails'].get('text')}")
        return r["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"}, session=self.session)["data"])

    def close(self) -> None:
        try:
            if self.proc.poll() is None:
                try:
                    os.write(self._to_chrome, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
                    self.proc.wait(timeout=5)
                except (OSError, subprocess.TimeoutExpired):
                    pass
            for sig in (signal.SIGTERM, signal.SIGKILL):  # the renderer and GPU helpers too
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                time.sleep(0.2)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        finally:
            for fd in (self._to_chrome, self._from_chrome):
                try:
                    os.close(fd)
                except OSError:
                    pass
            shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
