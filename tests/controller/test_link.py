"""The file-semaphore protocol: real files, a producer in another OS process, exact frame counts."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time

import pytest

from controller.transport.files import MAX_FRAME_BYTES, Consumer, FrameError, LinkError, LinkNames, parse_frame
from tests.conftest import scaled

def _actor(*args):
    return subprocess.Popen([sys.executable, "-m", "tests.controller.link_actors", *map(str, args)])


def _check(out, n):
    rows = [line.split() for line in out.read_text().splitlines()]
    assert [int(r[0]) for r in rows] == list(range(1, n + 1)), "each frame exactly once, in order, none lost"
    assert all(float(r[1]) == k and float(r[2]) == -k / 8 and abs(float(r[3]) - k * 1e-3) < 1e-12
               for k, r in enumerate(rows, start=1)), "values carried by the frames"


def test_frames_cross_between_two_processes_exactly_once_in_order(tmp_path):
    n = scaled(10_000)
    out = tmp_path / "received.txt"
    consumer = _actor("consume", tmp_path, n, 1, out)
    producer = _actor("produce", tmp_path, n, 2)
    assert producer.wait(timeout=300) == 0 and consumer.wait(timeout=60) == 0
    _check(out, n)


def test_consumer_killed_and_restarted_loses_and_repeats_nothing(tmp_path):
    n = scaled(3_000)
    out = tmp_path / "received.txt"
    rnd = random.Random(11)
    producer = _actor("produce", tmp_path, n, 3)
    consumer = _actor("consume", tmp_path, n, 4, out)
    kills = 0
    while producer.poll() is None and kills < 8:
        time.sleep(rnd.uniform(0.05, 0.4))
        if consumer.poll() is None:
            consumer.send_signal(signal.SIGKILL)
            consumer.wait()
            kills += 1
            consumer = _actor("consume", tmp_path, n, 5 + kills, out)
    assert producer.wait(timeout=300) == 0 and consumer.wait(timeout=60) == 0
    assert kills >= 3
    _check(out, n)


@pytest.mark.parametrize(
    "text, expected",
    [("12:-3.5:1e2", (12, -3.5, 100)), ("1:2:3\n", (1, 2, 3)), ("1:2:3\r\n", (1, 2, 3)), ("-0.5:.5:+7E-1", (-0.5, 0.5, 0.7))],
)
def test_what_dlmwrite_writes_is_accepted(text, expected):
    assert parse_frame(text) == pytest.approx(expected)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"), ("\n", "empty"), ("1:2", "2 field"), ("1:2:3:4", "4 field"), ("a:b:c", "not a number"),
        ("nan:0:0", "not a number"), ("inf:0:0", "not a number"), ("1e309:0:0", "not finite"),
        ("1,5:0:0", "not a number"), ("\ufeff1:2:3", "byte-order mark"), ("\u22121:2:3", "not a number"),
        (" 1:2:3", "not a number"), ("1:2:3\n\n", "not a number"), ("1:2:3\r", "not a number"),
        ("\u0661:2:3", "not a number"), ("\uff11:2:3", "not a number"), ("1:\u0967:3", "not a number"),
    ],
    ids=lambda v: repr(v) if isinstance(v, str) and not v.isascii() else None,
)
def test_bad_frames_are_named(text, message):
    with pytest.raises(FrameError, match=message):
        parse_frame(text)


def test_buffer_is_never_followed_through_a_symlink_nor_read_past_the_bound(tmp_path):
    c = Consumer(tmp_path)
    secret = tmp_path / "elsewhere.txt"
    secret.write_text("1:2:3")
    (tmp_path / "Coordinates.txt").symlink_to(secret)
    with pytest.raises(FrameError, match="symbolic link"):
        c.read_buffer()
    (tmp_path / "Coordinates.txt").unlink()
    (tmp_path / "Coordinates.txt").write_bytes(b"1" * (MAX_FRAME_BYTES + 1))
    with pytest.raises(FrameError, match="at most"):
        c.read_buffer()
    (tmp_path / "Coordinates.txt").write_bytes(b"\xff\xfe1:2:3")
    with pytest.raises(FrameError, match="not text"):
        c.read_buffer()


def test_a_bad_frame_still_releases_the_producer(tmp_path):
    c = Consumer(tmp_path, timeout_s=1)
    c.start()
    os.remove(tmp_path / "semaphoreB.txt")  # as the producer does
    (tmp_path / "Coordinates.txt").write_text("words")
    (tmp_path / "semaphoreA.txt").write_text("")
    assert c.receive() == "words"
    assert (tmp_path / "semaphoreB.txt").exists()


def test_copyfile_refuses_to_overwrite_semaphore_b(tmp_path):
    c = Consumer(tmp_path)
    c.start()
    with pytest.raises(LinkError, match="ERR_FILEEXIST"):
        c.copy_semaphore_b()


def test_start_with_both_semaphores_keeps_the_pending_frame(tmp_path):
    (tmp_path / "semaphoreA.txt").write_text("")
    (tmp_path / "semaphoreB.txt").write_text("")
    Consumer(tmp_path).start()
    assert (tmp_path / "semaphoreA.txt").exists() and not (tmp_path / "semaphoreB.txt").exists()


@pytest.mark.parametrize("bad", ["../escape.txt", "sub/file.txt", "", "..", "a b.txt"])
def test_names_cannot_leave_the_directory(bad):
    with pytest.raises(LinkError, match="not allowed"):
        LinkNames(buffer=bad)
    assert LinkNames(buffer="Coordenadas.txt").buffer == "Coordenadas.txt"
