"""Twin room (cli): `twin view RUN_DIR` — a finished run's recording served to a browser, on this machine only.

The web viewer is Rerun's own, served by the `rerun` command installed with the project (``--serve-web``,
bound to 127.0.0.1): the page on ``--port`` and the recording over gRPC on the next port. Both ports are
checked free before anything starts (one line if not); Ctrl-C (or ``--seconds``) stops the server and the
command ends with 0.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

from twin.errors import TwinError

HOST = "127.0.0.1"
DEFAULT_PORT = 9090


def rerun_binary() -> str:
    """The `rerun` command beside this interpreter (the project's), else on PATH."""
    here = Path(sys.executable).parent / "rerun"
    found = str(here) if here.exists() else shutil.which("rerun")
    if not found:
        raise TwinError("the rerun command is not installed (it comes with the rerun-sdk package: uv sync)")
    return found


def port_free(port: int, host: str = HOST) -> bool:
    """Whether a server could listen on the port now (as servers bind: a port whose last connections are in
    TIME_WAIT is free, one with a listening socket is not)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def check_ports(port: int) -> tuple[int, int]:
    """The web page's port and the gRPC port after it, both free on 127.0.0.1, or one line naming the busy one."""
    if not 1 <= port <= 65534:
        raise TwinError(f"--port must be in 1..65534 (the recording is served on the next port), got {port}")
    for p, what in ((port, "the viewer's page"), (port + 1, "the recording's gRPC")):
        if not port_free(p):
            raise TwinError(f"port {p} on {HOST} ({what}) is in use: choose another with --port (the viewer takes "
                            f"PORT and PORT + 1)")
    return port, port + 1


def viewer_url(web: int, grpc: int) -> str:
    return f"http://{HOST}:{web}/?url=" + urllib.parse.quote(f"rerun+http://{HOST}:{grpc}/proxy", safe="")


def recordings_in(run_dir: Path) -> list[Path]:
    """A run's recording (`recording_in`), or a wall-clock session's two (``DIR/producer/run.rrd`` and
    ``DIR/consumer/run.rrd``, either or both: `twin.experiment.wall_record`)."""
    run_dir = Path(run_dir)
    if run_dir.suffix != ".rrd" and not (run_dir / "run.rrd").exists():
        from twin.experiment.record import regular_or_absent
        from twin.experiment.wall_record import SIDES

        sides = [regular_or_absent(run_dir / side / "run.rrd", "give a session's folder") for side in SIDES]
        found = [r for r in sides if r.is_file()]
        if found:
            return found
    return [recording_in(run_dir)]


def recording_in(run_dir: Path) -> Path:
    """RUN_DIR/run.rrd, a regular file (not a link), or one line saying what is there instead."""
    run_dir = Path(run_dir)
    rrd = run_dir / "run.rrd" if run_dir.suffix != ".rrd" else run_dir
    from twin.experiment.record import regular_or_absent

    regular_or_absent(rrd, "give a run's folder")
    if not rrd.is_file():
        raise TwinError(f"{rrd} does not exist: give the folder of a run made with recording (twin run, without "
                        "--no-record), a session's folder (twin producer/consumer --record DIR), or a .rrd file")
    return rrd


def _wait_listening(port: int, proc: subprocess.Popen, timeout_s: float = 15.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc.poll() is not None:
            raise TwinError(f"the rerun server ended at once (exit {proc.returncode})")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex((HOST, port)) == 0:
                return
        time.sleep(0.1)
    raise TwinError(f"the rerun server did not listen on {HOST}:{port} within {timeout_s:g} s")


def stop(proc: subprocess.Popen) -> None:
    """End the server and everything it started: the `rerun` on PATH may be a wrapper that runs the viewer's
    binary as its child, so the whole process group (its own session) is signalled."""
    import os
    import signal

    for sig, wait_s in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue
        # the wrapper is gone; its child may still be ending
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.05)


class ViewerServer:
    """Rerun's web viewer and gRPC server (`rerun --serve-web`) on 127.0.0.1, as a context manager: the page on
    ``port``, the gRPC server on ``port + 1`` — serving ``rrd`` if given, else a proxy to which a run streams
    (`grpc_url`). Both ports are checked free first; on leaving (Ctrl-C, SIGTERM, an error) the server's whole
    process group is stopped. SIGTERM to this process becomes a clean stop too, not an orphaned server."""

    def __init__(self, port: int, rrd: Path | list[Path] | None = None, memory_limit: str = "25%"):
        self.web, self.grpc = check_ports(port)
        self.rrds = [] if rrd is None else [rrd] if isinstance(rrd, Path) else list(rrd)
        self.memory_limit = memory_limit
        self.proc: subprocess.Popen | None = None
        self._old_term = None

    @property
    def url(self) -> str:
        return viewer_url(self.web, self.grpc)

    @property
    def grpc_url(self) -> str:
        return f"rerun+http://{HOST}:{self.grpc}/proxy"

    def __enter__(self) -> "ViewerServer":
        import signal

        cmd = [rerun_binary(), "--serve-web", *(str(r) for r in self.rrds), "--web-viewer-port",
               str(self.web), "--port", str(self.grpc), "--bind", HOST, "--server-memory-limit", self.memory_limit]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     stdin=subprocess.DEVNULL, start_new_session=True)  # stopped whole (`stop`)
        try:
            self._old_term = signal.signal(signal.SIGTERM, self._on_term)
        except ValueError:  # not the main thread: the caller stops it
            self._old_term = None
        try:
            _wait_listening(self.web, self.proc)
            _wait_listening(self.grpc, self.proc)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _on_term(self, signum, frame):
        raise KeyboardInterrupt  # SIGTERM stops as Ctrl-C does

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def wait(self, seconds: float | None = None) -> None:
        """Serve until Ctrl-C, SIGTERM or ``seconds`` (None: no bound); the server ending is an error."""
        t0 = time.monotonic()
        try:
            while self.alive():
                if seconds is not None and time.monotonic() - t0 >= seconds:
                    return
                time.sleep(0.2)
        except KeyboardInterrupt:
            return
        raise TwinError(f"the rerun server ended (exit {self.proc.returncode})")

    def __exit__(self, exc_type, exc, tb) -> None:
        import signal

        if self.proc is not None:
            stop(self.proc)
        if self._old_term is not None:
            signal.signal(signal.SIGTERM, self._old_term)
            self._old_term = None


def run(args) -> int:
    rrds = recordings_in(Path(args.run_dir))
    if len(rrds) == 2:  # a wall-clock session's two sides: their frames matched first (latency.csv)
        from twin.experiment.wall_record import join, summary

        for line in summary(join(Path(args.run_dir))):
            print(line, flush=True)
    with ViewerServer(args.port, rrds) as server:
        print(f"serving {' and '.join(str(r) for r in rrds)} at {server.url}", flush=True)
        print("  Ctrl-C stops the server", flush=True)
        server.wait(args.seconds)
    print("stopped", flush=True)
    return 0


def add_parser(sub) -> None:
    from twin.cli.common import SECONDS, num

    p = sub.add_parser("view", help="serve a finished run's recording (run.rrd), or a wall-clock session's two, to a "
                       "browser on 127.0.0.1, in Rerun's web viewer")
    p.add_argument("run_dir", help="a run's folder (twin run --out), a session's folder (twin producer and twin consumer "
                   "--record DIR: both sides on one time line, their frames matched into DIR/latency.csv) or a .rrd file")
    p.add_argument("--port", type=num(1, 65534, int), default=DEFAULT_PORT,
                   help=f"the page's port; the recording is served on the next one (default {DEFAULT_PORT})")
    p.add_argument("--seconds", type=SECONDS, default=None, help="stop after S seconds (default: until Ctrl-C)")
    p.set_defaults(func=run)
