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


def recording_in(run_dir: Path) -> Path:
    """RUN_DIR/run.rrd, a regular file (not a link), or one line saying what is there instead."""
    run_dir = Path(run_dir)
    rrd = run_dir / "run.rrd" if run_dir.suffix != ".rrd" else run_dir
    if rrd.is_symlink() or (rrd.exists() and not rrd.is_file()):
        raise TwinError(f"{rrd} is not a regular file (a link, a folder or a device): give a run's folder")
    if not rrd.is_file():
        raise TwinError(f"{rrd} does not exist: give the folder of a run made with recording (twin run, without "
                        "--no-record), or a .rrd file")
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


def cmd_view(args) -> int:
    rrd = recording_in(Path(args.run_dir))
    web, grpc = check_ports(args.port)
    cmd = [rerun_binary(), "--serve-web", str(rrd), "--web-viewer-port", str(web), "--port", str(grpc),
           "--bind", HOST]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True)  # its own process group: stopped whole (see `stop`)
    try:
        _wait_listening(web, proc)
        print(f"serving {rrd} at {viewer_url(web, grpc)}", flush=True)
        print("  Ctrl-C stops the server", flush=True)
        t0 = time.monotonic()
        while proc.poll() is None:
            if args.seconds is not None and time.monotonic() - t0 >= args.seconds:
                break
            time.sleep(0.2)
        else:
            raise TwinError(f"the rerun server ended (exit {proc.returncode})")
    except KeyboardInterrupt:
        pass
    finally:
        stop(proc)
    print("stopped", flush=True)
    return 0


def add_parser(sub) -> None:
    from twin.cli.common import SECONDS, num

    p = sub.add_parser("view", help="serve a finished run's recording (run.rrd) to a browser on 127.0.0.1, "
                       "in Rerun's web viewer")
    p.add_argument("run_dir", help="a run's folder (twin run --out) or a .rrd file")
    p.add_argument("--port", type=num(1, 65534, int), default=DEFAULT_PORT,
                   help=f"the page's port; the recording is served on the next one (default {DEFAULT_PORT})")
    p.add_argument("--seconds", type=SECONDS, default=None, help="stop after S seconds (default: until Ctrl-C)")
    p.set_defaults(func=cmd_view)
