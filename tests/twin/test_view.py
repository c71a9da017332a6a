"""Issue 17, serving (first part): `twin view RUN_DIR` serves a finished run's recording in Rerun's web viewer
on 127.0.0.1 — a real HTTP server for the page and the recording's gRPC port beside it —, stops cleanly on
Ctrl-C (SIGINT) with both ports free again, and refuses a port in use or a folder without a recording in one
line; and a real browser (headless Chromium, through the DevTools protocol) loads the page, whose viewer then
holds every entity of the recording with every row (asked of the viewer itself: its own encoding of the
recording it shows)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import replace
from pathlib import Path

import pytest

from tests.twin.browser import KEEP_HANDLE, SAVED_RECORDING, Chromium, chromium_or_skip
from tests.twin.rrd import rows_by_archetype
from twin.cli.view import port_free, rerun_binary
from twin.errors import TwinError


def _free_pair() -> int:
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            p = s.getsockname()[1]
        if p < 65534 and port_free(p) and port_free(p + 1):
            return p
    raise RuntimeError("no two free ports side by side")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from twin.experiment.loop import run
    from twin.experiment.scenario import VisionSettings, scenario

    try:
        rerun_binary()
    except TwinError:
        pytest.skip("the rerun command is not installed")
    sc = scenario("thesis-demo")
    sc = sc.with_(duration_s=2.0, scene=replace(sc.scene, optics=sc.scene.optics.at_width(160)),
                  vision=VisionSettings(sc.vision.preset, "truth"))
    out = tmp_path_factory.mktemp("view")
    run(sc, out, record=True, make_plots=False)
    return out


def _ports_freed(port: int) -> None:
    deadline = time.monotonic() + 10
    while not (port_free(port) and port_free(port + 1)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert port_free(port) and port_free(port + 1), "the server was left running"


def _twin(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "twin.cli", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kw)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_view_serves_the_page_and_stops_on_ctrl_c(run_dir, sig):
    port = _free_pair()
    p = _twin("view", str(run_dir), "--port", str(port), start_new_session=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("serving ") and f"http://127.0.0.1:{port}/?url=" in line, line + p.stderr.read()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            page = r.read().decode("utf-8", "replace")
        assert r.status == 200 and "<html" in page.lower()
        with socket.create_connection(("127.0.0.1", port + 1), timeout=5):
            pass  # the recording's gRPC port answers
        p.send_signal(sig)
        out, err = p.communicate(timeout=15)
        assert p.returncode == 0, err
        assert "stopped" in out and "Traceback" not in err
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    _ports_freed(port)


def test_a_port_in_use_and_a_folder_without_a_recording_are_one_line(run_dir, tmp_path):
    port = _free_pair()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", port))
        busy.listen()
        p = _twin("view", str(run_dir), "--port", str(port))
        out, err = p.communicate(timeout=30)
    assert p.returncode == 2 and err.strip().count("\n") == 0 and f"port {port} on 127.0.0.1" in err and "in use" in err
    p = _twin("view", str(tmp_path), "--port", str(port))
    out, err = p.communicate(timeout=30)
    assert p.returncode == 2 and err.strip().count("\n") == 0 and "run.rrd does not exist" in err
    (tmp_path / "run.rrd").symlink_to(Path(run_dir) / "run.rrd")
    p = _twin("view", str(tmp_path), "--port", str(port))
    out, err = p.communicate(timeout=30)
    assert p.returncode == 2 and "not a regular file" in err


def viewer_holds(browser: Chromium, url: str | None, expected: dict, tmp_path: Path, timeout_s: float = 120.0) -> dict:
    """Open ``url`` in the browser (None: the page already open) and wait until the Rerun viewer there holds
    ``expected`` (rows per entity and archetype, as `rows_by_archetype` reads them); the viewer's last answer is
    returned either way."""
    if url is not None:
        browser.open(url, before=KEEP_HANDLE)
    held: dict = {}
    deadline = time.monotonic() + timeout_s
    k = 0
    while time.monotonic() < deadline:
        browser.pump(2.0)
        data = browser.evaluate(SAVED_RECORDING)
        if not data:
            continue
        k += 1
        f = tmp_path / f"viewer-{k}.rrd"
        f.write_bytes(__import__("base64").b64decode(data))
        try:
            held = rows_by_archetype(f)
        except ValueError:  # the viewer's store holds no recording yet (only its blueprint): not yet
            continue
        if held == expected:
            break
    return held


def test_a_browser_loads_the_served_recording(run_dir, tmp_path):
    chromium = chromium_or_skip()
    expected = rows_by_archetype(Path(run_dir) / "run.rrd")
    assert len(expected) > 50  # robot links and geoms, cameras, images, overlays, plots, lanes
    port = _free_pair()
    p = _twin("view", str(run_dir), "--port", str(port), start_new_session=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("serving "), line + p.stderr.read()
        url = line.split(" at ", 1)[1].strip()
        with Chromium(chromium) as browser:
            held = viewer_holds(browser, url, expected, tmp_path)
            (tmp_path / "viewer.png").write_bytes(browser.screenshot())  # for a person looking at a failure
            assert any("Streaming messages from gRPC endpoint" in c for c in browser.console)  # it read the server
        missing = {k: v for k, v in expected.items() if held.get(k) != v}
        assert not missing, f"the viewer lacks {len(missing)} of {len(expected)} (entity, archetype): {sorted(missing)[:5]}"
        assert set(held) == set(expected)
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=15)
        assert p.returncode == 0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_run_serve_streams_the_run_to_a_browser(tmp_path):
    """`twin run --serve`: the link printed before the run, the run streamed through the server to the browser's
    viewer (which never reads the file) and equal there to the run.rrd written beside it, serving on after the
    run until Ctrl-C, then both ports free."""
    chromium = chromium_or_skip()
    port = _free_pair()
    out = tmp_path / "run"
    p = _twin("run", "--serve", "--port", str(port), "--seconds", "3", "--width", "160", "--calibration", "truth",
              "--out", str(out), start_new_session=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("streaming live to http://127.0.0.1:"), line + p.stderr.read()
        url = line.split(" to ", 1)[1].strip()
        with Chromium(chromium) as browser:
            browser.open(url, before=KEEP_HANDLE)  # while the run goes on
            lines = []
            for line in p.stdout:  # the run's summary, until it says it serves on
                lines.append(line)
                if line.startswith("the run is over"):
                    break
            assert lines and lines[-1].startswith("the run is over"), "".join(lines) + p.stderr.read()
            expected = rows_by_archetype(out / "run.rrd")
            assert len(expected) > 50
            held = viewer_holds(browser, None, expected, tmp_path)
        assert held == expected, sorted(k for k in expected if held.get(k) != expected[k])[:5]
        p.send_signal(signal.SIGINT)
        rest, err = p.communicate(timeout=15)
        assert p.returncode == 0 and "stopped" in rest and "Traceback" not in err, err
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    _ports_freed(port)


def test_run_serve_refuses_a_busy_port_and_no_record_in_one_line(tmp_path):
    port = _free_pair()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", port + 1))
        busy.listen()
        p = _twin("run", "--serve", "--port", str(port), "--seconds", "1", "--out", str(tmp_path / "a"))
        out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and err.strip().count("\n") == 0 and f"port {port + 1}" in err and "in use" in err, err
    assert not (tmp_path / "a" / "metrics.json").exists()  # nothing ran
    p = _twin("run", "--serve", "--no-record", "--seconds", "1", "--out", str(tmp_path / "b"))
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and err.strip().count("\n") == 0 and "--no-record" in err, err
