"""The `twin` command line as a user runs it: a real subprocess."""

from __future__ import annotations

import subprocess
import sys

import cv2


def _twin(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "twin.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_scene_writes_its_files_and_summary(tmp_path):
    out = tmp_path / "scene"
    r = _twin("scene", "--out", str(out), "--width", "320")
    assert r.returncode == 0, r.stderr
    assert (out / "scene.xml").read_text().startswith("<mujoco")
    left = cv2.imread(str(out / "left.png"), cv2.IMREAD_UNCHANGED)
    assert left.shape == (240, 320) and left.max() == 255
    assert "fx = fy = 346.41 px" in r.stdout and "2.00" in r.stdout


def test_every_command_has_help():
    for args in (["--help"], ["scene", "--help"]):
        r = _twin(*args)
        assert r.returncode == 0 and "usage: twin" in r.stdout


def test_bad_setting_exits_non_zero_with_one_line(tmp_path):
    r = _twin("scene", "--out", str(tmp_path), "--baseline-mm", "0")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "baseline_mm must be in [1, 2000]" in r.stderr


def test_consumer_runs_the_irc5_against_a_directory(tmp_path):
    import os

    from controller.transport.files import Producer

    # ends on an event (the 5th frame taken and the robot at rest), bounded by --seconds only against a hang
    proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(tmp_path), "--max-frames", "5",
                             "--seconds", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p = Producer(tmp_path, poll_s=0.01, timeout_s=120)  # each send waits for the consumer's turn (its first: its start)
    for _ in range(5):
        p.send((2.0, 0.0, 0.0))
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    assert "5 frame(s), 6 move(s)" in out
    log = (tmp_path / "events.log").read_text()
    assert "Motors ON state" in log and "Program started" in log
    assert os.path.exists(tmp_path / "semaphoreB.txt")


def test_a_second_consumer_on_a_directory_is_refused_naming_the_first(tmp_path):
    first = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(tmp_path), "--seconds", "6"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        import time

        while not (tmp_path / "semaphoreB.txt").exists():
            time.sleep(0.05)
        r = _twin("consumer", "--dir", str(tmp_path), "--seconds", "1")
    finally:
        first.kill()
        first.communicate()
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"held by another consumer (pid {first.pid})" in r.stderr


def test_consumer_seconds_shorter_than_the_move_home_says_where_it_stopped(tmp_path):
    r = _twin("consumer", "--dir", str(tmp_path), "--seconds", "0.5")
    assert r.returncode == 0
    assert "90023 Time limit: stopped after 0.5 s (--seconds) at MainModule/main" in r.stdout and "MoveL pHome" in r.stdout


def test_run_never_deletes_a_handshake_folder_it_did_not_make(tmp_path):
    mine = tmp_path / "handshake" / "my-notes.txt"
    mine.parent.mkdir()
    mine.write_text("precious")
    r = _twin("run", "--seconds", "1", "--width", "160", "--calibration", "truth", "--no-record", "--out", str(tmp_path))
    assert r.returncode == 2 and "holds files a run does not write (my-notes.txt)" in r.stderr
    assert mine.read_text() == "precious"
    mine.unlink()
    r = _twin("run", "--seconds", "1", "--width", "160", "--calibration", "truth", "--no-record", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    r = _twin("run", "--seconds", "1", "--width", "160", "--calibration", "truth", "--no-record", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr  # a previous run's folder is replaced
