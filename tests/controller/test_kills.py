"""Issue 15: the handshake killed (SIGKILL) at each of its steps, on each side, and on a full disk.

The journaled consumer loses and repeats nothing whichever side dies at whichever step; the producer's frame
in progress at its kill is delivered once or not at all, never twice; the plain consumer (``twin consumer``)
recovers with a named event; the lost-semaphore rule brings back a handshake stopped between the producer's
two steps, with the twin's producer and with the thesis's MATLAB producer (a literal model of
``Communication.m``). Each kill is exact: `tests/controller/hostile_actors.py` sends SIGKILL to itself at the
N-th call of one of SafeDir's operations.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from controller.transport.files import format_frame

ROOT = Path(__file__).resolve().parents[2]
N = 6
KILL_FRAME = 3
TIMEOUT_S = 180  # a bound on a hang, never a time a case is expected to take
BOUND_S = 120  # the consumers' --seconds: below TIMEOUT_S, so a hang is the consumer's own time limit first


def _actor(*args, kill: str | None = None, matlab_kill: int | None = None, popen: bool = False):
    env = dict(os.environ)
    env.pop("TWIN_KILL", None)
    if kill:
        env["TWIN_KILL"] = kill
    if matlab_kill:
        env["TWIN_MATLAB_KILL"] = str(matlab_kill)
    cmd = [sys.executable, "-m", "tests.controller.hostile_actors", *map(str, args)]
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=TIMEOUT_S)


def _frames(out: Path) -> list[tuple[int, int]]:
    """(number, k) of every frame the consumer acted on, k from the frame's text k:2k:3k."""
    rows = []
    for ln in out.read_text().splitlines():
        number, text = ln.split(" ", 1)
        x, y, z = (float(v) for v in text.split(":"))
        assert (y, z) == (2 * x, 3 * x), f"frame {text!r} is not one the producer wrote"
        rows.append((int(number), int(x)))
    return rows


# ------------------------------------------------------------ the journaled consumer killed at each step
# outermost SafeDir calls of the journaled consumer: start() on a fresh directory creates Copy.txt and copies
# the first semaphoreB; then per frame f: replace (journal "taken"), remove semaphoreA, replace ("released"),
# copy semaphoreB, replace ("done").
f = KILL_FRAME
CONSUMER_STEPS = {
    "after reading, before the journal": f"replace:{3 * (f - 1) + 1}:before",
    "journal taken": f"replace:{3 * (f - 1) + 1}:after",
    "semaphoreA removed": f"remove:{f}:after",
    "journal released": f"replace:{3 * (f - 1) + 2}:after",
    "semaphoreB created": f"copy:{f + 1}:after",
    "journal done": f"replace:{3 * f}:after",
}
# the producer per frame: prepare (the buffer's text in a temporary file), remove semaphoreB, commit the
# buffer, create semaphoreA
PRODUCER_STEPS = {
    "text prepared": f"prepare:{f}:after",
    "semaphoreB removed": f"remove:{f}:after",
    "buffer written": f"commit:{f}:after",
    "semaphoreA created": f"create:{2 * f}:after",  # each frame creates its temporary file, then semaphoreA
}


def _consumer_killed(root: Path, step: str) -> dict:
    d = root / "hs"
    d.mkdir()
    out = root / "received.txt"
    prod = _actor("produce", d, N, "", "", 30, popen=True)
    try:
        first = _actor("journaled", d, N, out, kill=CONSUMER_STEPS[step])
        second = _actor("journaled", d, N, out)
        p_out, p_err = prod.communicate(timeout=TIMEOUT_S)
    finally:
        prod.kill()
    return {"first_rc": first.returncode, "second_rc": second.returncode, "second_err": second.stdout + second.stderr,
            "producer_rc": prod.returncode, "producer": p_out + p_err, "frames": _frames(out)}


def _producer_killed(root: Path, step: str) -> dict:
    d = root / "hs"
    d.mkdir()
    out, progress = root / "received.txt", root / "progress.txt"
    cons = _actor("journaled", d, 0, out, "Coordinates.txt", N, popen=True)
    try:
        while not (d / "semaphoreB.txt").exists():
            time.sleep(0.01)
        first = _actor("produce", d, N, "", progress, 10, kill=PRODUCER_STEPS[step])
        t0 = time.monotonic()
        second = _actor("produce", d, N, "", progress, 10)
        resumed_s = time.monotonic() - t0
        c_out, c_err = cons.communicate(timeout=TIMEOUT_S)
    finally:
        cons.kill()
    lines = progress.read_text().splitlines()
    return {"first_rc": first.returncode, "second_rc": second.returncode, "second": second.stdout + second.stderr,
            "consumer_rc": cons.returncode, "consumer": c_out + c_err, "frames": _frames(out),
            "sent": {int(ln.split()[1]) for ln in lines if ln.startswith("sent ")},
            "sending": [int(ln.split()[1]) for ln in lines if ln.startswith("sending ")], "resumed_s": resumed_s}


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    base = tmp_path_factory.mktemp("kills")
    jobs = [("consumer", s) for s in CONSUMER_STEPS] + [("producer", s) for s in PRODUCER_STEPS]
    with ThreadPoolExecutor(max_workers=5) as pool:
        futs = {}
        for i, (side, step) in enumerate(jobs):
            root = base / f"k{i}"
            root.mkdir()
            futs[(side, step)] = pool.submit(_consumer_killed if side == "consumer" else _producer_killed, root, step)
        return {k: v.result() for k, v in futs.items()}


@pytest.mark.parametrize("step", list(CONSUMER_STEPS))
def test_journaled_consumer_killed_at_a_step_loses_and_repeats_nothing(killed, step):
    r = killed[("consumer", step)]
    assert r["first_rc"] == -signal.SIGKILL, "the kill did not happen at that step"
    assert r["second_rc"] == 0, r["second_err"]
    assert r["producer_rc"] == 0, r["producer"]
    assert r["frames"] == [(k, k) for k in range(1, N + 1)]


@pytest.mark.parametrize("step", list(PRODUCER_STEPS))
def test_producer_killed_at_a_step_never_doubles_a_frame(killed, step):
    r = killed[("producer", step)]
    assert r["first_rc"] == -signal.SIGKILL, "the kill did not happen at that step"
    assert r["second_rc"] == 0, r["second"]
    assert r["consumer_rc"] == 0, r["consumer"]
    ks = [k for _, k in r["frames"]]
    numbers = [n for n, _ in r["frames"]]
    assert numbers == list(range(1, len(numbers) + 1))  # the consumer's numbering has no gap or repeat
    assert ks == sorted(set(ks)), "a frame came twice or out of order"
    in_progress = KILL_FRAME
    assert set(ks) >= r["sent"] and set(ks) <= set(range(1, N + 1))
    assert set(range(1, N + 1)) - set(ks) <= {in_progress}
    if step in ("semaphoreB removed", "buffer written"):  # neither semaphore: the lost-semaphore rule, once
        assert in_progress not in ks
        assert "re-created (lost-semaphore rule)" in r["consumer"]
        assert r["resumed_s"] < 0.5 + 2.0
    if step == "semaphoreA created":  # announced before the kill: delivered, and not sent again
        assert in_progress in ks


# ------------------------------------------------------------ the thesis's MATLAB producer on the other side
def test_matlab_producer_killed_between_its_steps_recovers_by_the_rule(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    out = tmp_path / "received.txt"
    cons = _actor("journaled", d, 0, out, "Coordenadas.txt", N, popen=True)
    try:
        while not (d / "semaphoreB.txt").exists():
            time.sleep(0.01)
        first = _actor("matlab", d, N, matlab_kill=KILL_FRAME)
        assert first.returncode == -signal.SIGKILL
        assert not (d / "semaphoreA.txt").exists() and not (d / "semaphoreB.txt").exists()  # the lost state
        second = _actor("matlab", d, N, KILL_FRAME + 1)  # restarted with the next frame
        assert second.returncode == 0
        c_out, c_err = cons.communicate(timeout=TIMEOUT_S)
    finally:
        cons.kill()
    assert cons.returncode == 0, c_out + c_err
    assert [k for _, k in _frames(out)] == [k for k in range(1, N + 1) if k != KILL_FRAME]
    assert "re-created (lost-semaphore rule)" in c_err


def test_twin_consumer_against_matlab_killed_mid_handshake_names_the_recovery(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    # the thesis's RAPID module reads Coordinates.txt: the MATLAB model writes that name here
    cons = _actor("twin", "consumer", "--dir", d, "--max-frames", 1, "--at-home", "--seconds", BOUND_S, "--lost-s", 1,
                  "--idle-s", 30, popen=True)
    try:
        while not (d / "semaphoreB.txt").exists():
            time.sleep(0.01)
        first = _actor("matlab", d, 2, 1, "Coordinates.txt", matlab_kill=1)
        assert first.returncode == -signal.SIGKILL
        second = _actor("matlab", d, 2, 2, "Coordinates.txt")
        out, err = cons.communicate(timeout=TIMEOUT_S)
    finally:
        cons.kill()
    assert second.returncode == 0
    assert " 90021 Semaphore re-created" in out
    assert any(ln.startswith("1 frame(s)") for ln in out.splitlines()), out


def test_twin_consumer_killed_mid_handshake_names_the_recovery_at_restart(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    # killed right after RemoveFile semaphoreA of the first frame: neither semaphore is left
    first = _actor("twin", "consumer", "--dir", d, "--at-home", "--seconds", BOUND_S, kill="remove:1:after",
                   popen=True)
    try:
        while not (d / "semaphoreB.txt").exists():
            time.sleep(0.01)
        prod = _actor("produce", d, 2, "", tmp_path / "progress.txt", BOUND_S, popen=True)
        first.communicate(timeout=TIMEOUT_S)
        assert first.returncode == -signal.SIGKILL
        assert not (d / "semaphoreA.txt").exists() and not (d / "semaphoreB.txt").exists()
        second = _actor("twin", "consumer", "--dir", d, "--max-frames", 1, "--at-home", "--seconds", BOUND_S)
        prod.communicate(timeout=TIMEOUT_S)
    finally:
        first.kill()
        prod.kill()
    assert " 90024 Handshake recovered: neither semaphore at start" in second.stdout
    assert "1 frame(s)" in second.stdout  # frame 1 was in hand at the kill and is lost; frame 2 comes through
    assert prod.returncode == 0


# ------------------------------------------------------------ a full disk
@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB tmpfs with few inodes (root and mount permission needed; skipped elsewhere)."""
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k,nr_inodes=16", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({r.stderr.decode().strip()[:80]})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _fill(mnt: Path) -> list[Path]:
    """Fill the file system's data blocks; the files, to free them later."""
    fills, i = [], 0
    while True:
        p = mnt / f"fill{i}"
        try:
            with open(p, "wb") as fh:
                fh.write(b"\0" * 4096 * 4)
            fills.append(p)
            i += 1
        except OSError:
            if p.exists():
                fills.append(p)
            return fills


def test_full_disk_the_producer_keeps_the_turn_and_says_so(tiny_fs):
    d = tiny_fs / "hs"
    d.mkdir()
    (d / "Copy.txt").write_text("")
    (d / "semaphoreB.txt").write_text("")
    fills = _fill(tiny_fs)
    r = _actor("produce", d, 1)
    assert r.returncode == 2 and r.stdout.startswith("error: frame not sent: ") and "No space left" in r.stdout, r.stdout
    assert (d / "semaphoreB.txt").exists() and not (d / "semaphoreA.txt").exists()  # the handshake is whole
    assert sorted(p.name for p in d.iterdir()) == ["Copy.txt", "semaphoreB.txt"]  # nothing half-written
    for p in fills:
        p.unlink()
    r = _actor("produce", d, 1)
    assert r.returncode == 0 and (d / "Coordinates.txt").read_text() == format_frame((1, 2, 3))


def test_full_disk_the_journaled_consumer_resumes_without_loss(tiny_fs, tmp_path):
    d = tiny_fs / "hs"
    d.mkdir()
    out = tmp_path / "received.txt"
    prod = _actor("produce", d, 3, "", "", 30, popen=True)
    try:
        r = _actor("journaled", d, 1, out)  # on a disk with room: frame 1
        assert r.returncode == 0, r.stdout + r.stderr
        while not (d / "semaphoreA.txt").exists():  # frame 2 announced
            time.sleep(0.01)
        fills = _fill(tiny_fs)
        while True:  # the last inodes too: semaphoreB cannot be created
            try:
                (tiny_fs / f"inode{len(fills)}").touch()
                fills.append(tiny_fs / f"inode{len(fills)}")
            except OSError:
                break
        r = _actor("journaled", d, 3, out)
        assert r.returncode == 2 and "No space left on device" in r.stdout, r.stdout + r.stderr
        for p in fills:
            p.unlink()
        r = _actor("journaled", d, 3, out)
        assert r.returncode == 0, r.stdout + r.stderr
        prod.communicate(timeout=TIMEOUT_S)
    finally:
        prod.kill()
    assert [k for _, k in _frames(out)] == [1, 2, 3]
    assert [n for n, _ in _frames(out)] == [1, 2, 3]
