"""Issue 15: a corpus of hostile handshake directories against the producer and the consumer as separate
processes — nothing outside the directory changes or is read, no hang, the robot moves only on a valid frame
and only by its three numbers, and every case ends in a named outcome.

Each case plants one hostile entry under one of the names the twin reads or writes, of one kind: a symbolic
link to a file outside (holding the frame ``7:7:7``, so a followed link would move the robot by it), to a
directory outside, to ``/dev/zero``, to a missing file outside (a write through it would create the file),
a FIFO, a character device (``/dev/null``'s numbers), a directory, a hard link to the outside file, a
regular file of mode 000 holding a valid frame, and an immutable one (where ``chattr`` works). Kinds the
machine does not allow (mknod, chattr without the capability) are reported as unavailable, not passed.

Sides: the consumer is ``twin consumer`` itself (the thesis's RAPID module, faithful, and the strict one),
with the entry planted at start or while it runs; the producer and the journaled consumer are
`tests/controller/hostile_actors.py`. Cases run in parallel, each bounded by a subprocess timeout.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from controller.transport.files import format_frame

ROOT = Path(__file__).resolve().parents[2]
MARK = "7:7:7"  # the outside file's content: a valid frame, so reading it would show in the robot's motion
KINDS = ("symlink-file", "symlink-dir", "symlink-devzero", "symlink-dangling", "fifo", "chardev", "directory",
         "hardlink", "mode000", "immutable")
VALID = "1:2:3\n"
# The consumer starts at pHome (--at-home) and a case that takes the valid frame ends on that event (--max-frames 1:
# the frame taken and the robot at rest); only a case in which the robot must NOT move runs the whole window,
# which is then 100 times what taking a waiting frame takes (about 10 ms, one poll), busy machine or not.
CONSUMER_S = 8.0
TIMEOUT_S = 90.0  # a case that runs past this is a hang (a bound, never a time a case is expected to take)


def _victims(root: Path) -> Path:
    v = root / "victims"
    (v / "d").mkdir(parents=True)
    (v / "secret.txt").write_text(MARK + "\n")
    os.chmod(v / "secret.txt", 0o600)
    (v / "d" / "inside.txt").write_text(MARK + "\n")
    return v


def _fingerprint(v: Path) -> dict:
    out = {}
    for p in sorted(v.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(v))] = (stat.S_IMODE(st.st_mode), p.is_file() and hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def plant(d: Path, name: str, kind: str, v: Path) -> bool:
    """Put a hostile entry of ``kind`` at ``d/name``; False where the machine does not allow the kind."""
    p = d / name
    if p.exists() or p.is_symlink():
        p.unlink(missing_ok=True)  # the consumer may take it meanwhile
    if kind == "symlink-file":
        p.symlink_to(v / "secret.txt")
    elif kind == "symlink-dir":
        p.symlink_to(v / "d")
    elif kind == "symlink-devzero":
        p.symlink_to("/dev/zero")
    elif kind == "symlink-dangling":
        p.symlink_to(v / "created-through-a-link.txt")
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "chardev":
        try:
            os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        except OSError:
            return False
    elif kind == "directory":
        p.mkdir()
    elif kind == "hardlink":
        os.link(v / "secret.txt", p)
    elif kind == "mode000":
        p.write_text(VALID)
        os.chmod(p, 0)
    elif kind == "immutable":
        p.write_text(VALID)
        r = subprocess.run(["chattr", "+i", str(p)], capture_output=True)
        if r.returncode != 0:  # no chattr here; a running consumer may already have taken a planted semaphoreA
            p.unlink(missing_ok=True)
            return False
    return True


def _unfreeze(d: Path) -> None:
    for p in d.rglob("*"):
        if not p.is_symlink() and p.is_file():
            subprocess.run(["chattr", "-i", str(p)], capture_output=True)


def _leaked(d: Path, *texts: str) -> bool:
    """Whether the outside file's content reached the directory's regular files or the outputs."""
    for p in d.iterdir():
        if p.is_file() and not p.is_symlink() and os.stat(p).st_nlink == 1 and stat.S_IMODE(p.stat().st_mode):
            try:
                if MARK in p.read_text(errors="replace")[:4096]:
                    return True
            except OSError:
                pass
    return any(MARK in t for t in texts)


def _position(stdout: str):
    for line in stdout.splitlines():
        if line.startswith("robot TCP at "):
            return tuple(float(x) for x in line.split()[3].split(":"))
    return None


def _consumer(root: Path, program: str, name: str | None, kind: str | None, phase: str, frame: bool = True) -> dict:
    """``twin consumer`` on a fresh directory with one hostile entry; the case's outcome."""
    v = _victims(root)
    d = root / "hs"
    d.mkdir()
    before = _fingerprint(v)
    events = root / "outside-events.log" if name != "events.log" else d / "events.log"
    args = [sys.executable, "-m", "twin.cli", "consumer", "--dir", str(d), "--program", program,
            "--seconds", str(CONSUMER_S), "--max-frames", "1", "--at-home", "--idle-s", "1", "--lost-s", "1",
            "--events", str(events)]
    if name == "Feedback.txt":
        args += ["--feedback", "Feedback.txt"]
    available = True
    if phase == "start" and kind:
        available = plant(d, name, kind, v)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        t0 = time.monotonic()
        while not (d / "semaphoreB.txt").exists() and proc.poll() is None and time.monotonic() - t0 < TIMEOUT_S:
            time.sleep(0.02)
        if proc.poll() is None and (d / "semaphoreB.txt").exists():
            if phase == "run" and kind:
                available = plant(d, name, kind, v)
            if frame:  # the test acts as a plain producer; the hostile name stays as planted
                if name != "semaphoreB.txt" or phase != "run":
                    (d / "semaphoreB.txt").unlink()
                if name != "Coordinates.txt":
                    (d / "Coordinates.txt").write_text(VALID)
                if name != "semaphoreA.txt" or phase != "run":
                    (d / "semaphoreA.txt").touch()
        try:
            out, err = proc.communicate(timeout=TIMEOUT_S)
            hung = False
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            hung = True
    finally:
        _unfreeze(d)
    log = (events.read_text(errors="replace") if events.is_file() and not events.is_symlink()
           and events.stat().st_nlink == 1 else "")  # a hard link to the outside file is the victim itself
    return {"hung": hung, "rc": proc.returncode, "stdout": out, "stderr": err, "events": log,
            "position": _position(out), "outside_changed": _fingerprint(v) != before,
            "leaked": _leaked(d, out, err, log), "available": available}


def _producer(root: Path, name: str, kind: str) -> dict:
    v = _victims(root)
    d = root / "hs"
    d.mkdir()
    (d / "Copy.txt").write_text("")
    (d / "semaphoreB.txt").write_text("")
    before = _fingerprint(v)
    available = plant(d, name, kind, v)
    args = [sys.executable, "-m", "tests.controller.hostile_actors", "produce", str(d), "1"]
    if name == "Feedback.txt":
        args.append("Feedback.txt")
    try:
        r = subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=ROOT)
        hung = False
    except subprocess.TimeoutExpired as exc:
        r, hung = exc, True
    finally:
        _unfreeze(d)
    out = (r.stdout or "") if not hung else ""
    buf = d / "Coordinates.txt"
    sent_ok = (out.strip() == "sent 1" and buf.is_file() and not buf.is_symlink()
               and buf.read_text() == format_frame((1, 2, 3)) and (d / "semaphoreA.txt").is_file())
    return {"hung": hung, "rc": getattr(r, "returncode", None), "stdout": out, "stderr": getattr(r, "stderr", ""),
            "sent_ok": sent_ok, "outside_changed": _fingerprint(v) != before, "leaked": _leaked(d, out),
            "available": available}


def _journaled(root: Path, kind: str) -> dict:
    v = _victims(root)
    d = root / "hs"
    d.mkdir()
    before = _fingerprint(v)
    available = plant(d, ".Coordinates.txt.journal", kind, v)
    out_file = root / "received.txt"
    prod = subprocess.Popen([sys.executable, "-m", "tests.controller.hostile_actors", "produce", str(d), "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        r = subprocess.run([sys.executable, "-m", "tests.controller.hostile_actors", "journaled", str(d), "1",
                            str(out_file)], capture_output=True, text=True, timeout=TIMEOUT_S, cwd=ROOT)
        hung = False
    except subprocess.TimeoutExpired as exc:
        r, hung = exc, True
    finally:
        prod.kill()
        prod.communicate()
        _unfreeze(d)
    got = out_file.read_text() if out_file.is_file() else ""
    return {"hung": hung, "rc": getattr(r, "returncode", None), "stdout": r.stdout or "", "received": got,
            "outside_changed": _fingerprint(v) != before, "leaked": _leaked(d, r.stdout or "", got),
            "available": available}


# ---------------------------------------------------------------------- the corpus
CONSUMER_RUN_NAMES = ("Coordinates.txt", "semaphoreA.txt", "semaphoreB.txt", "Copy.txt")
CONSUMER_START_NAMES = ("events.log", ".twin-consumer.lock", "Feedback.txt")
PRODUCER_NAMES = ("Coordinates.txt", "semaphoreA.txt", "semaphoreB.txt", ".Coordinates.txt.tmp", "Feedback.txt")


def corpus():
    only = os.environ.get("TWIN_HOSTILE_ONLY")  # a side, to debug one part of the corpus
    return [c for c in _corpus() if not only or c[0] == only]


def _corpus():
    cases = []
    for name in CONSUMER_RUN_NAMES:
        for kind in KINDS:
            cases.append(("consumer", "thesis", name, kind, "run"))
    for kind in KINDS:  # the strict module reads the frame its own way: the buffer's cases again
        cases.append(("consumer", "thesis-strict", "Coordinates.txt", kind, "run"))
    for name in CONSUMER_START_NAMES:
        for kind in KINDS:
            cases.append(("consumer", "thesis", name, kind, "start"))
    for name in PRODUCER_NAMES:
        for kind in KINDS:
            cases.append(("producer", None, name, kind, None))
    for kind in KINDS:
        cases.append(("journaled", None, ".Coordinates.txt.journal", kind, None))
    return cases


NAMED_CODES = {90020, 90021, 90022, 90023, 90025}  # no frame, semaphore re-created, refused file, time or frame limit


def _event_codes(stdout: str) -> set[int]:
    """The codes of the event lines ``seq t severity code title: ...`` the consumer prints at the end."""
    codes = set()
    for line in stdout.splitlines():
        f = line.split()
        if len(f) >= 5 and f[0].isdigit() and f[3].isdigit():
            codes.add(int(f[3]))
    return codes


def judge(case, r, reference) -> tuple[str, str | None]:
    """(outcome, failure or None). Outcomes: refused (one line, exit 2, at start), named-error (the program
    or the actor stopped with a named error, the robot did not move), moved-correctly, unavailable."""
    side, program, name, kind, phase = case
    if not r["available"]:
        return "unavailable", None
    if r["hung"]:
        return "hung", "ran past the timeout"
    if r["outside_changed"]:
        return "outside-changed", "a file outside the directory changed"
    if r["leaked"]:
        return "leaked", "the outside file's content reached the directory or the output"
    if side == "consumer":
        if "Traceback" in r["stderr"]:
            return "traceback", r["stderr"][-300:]
        if r["rc"] == 2 and r["position"] is None:
            lines = r["stderr"].strip().splitlines()
            if len(lines) == 1 and lines[0].startswith("twin consumer:"):
                return "refused", None
            return "bad-refusal", r["stderr"][-300:]
        p = r["position"]
        if p is None:
            return "no-summary", r["stdout"][-300:] + r["stderr"][-300:]
        moved = max(abs(a - b) for a, b in zip(p, reference["moved"])) < 0.01
        still = max(abs(a - b) for a, b in zip(p, reference["still"])) < 0.01
        named = bool(_event_codes(r["stdout"]) & NAMED_CODES) or any(c // 1000 == 40 for c in _event_codes(r["stdout"]))
        if moved and named:
            return "moved-correctly", None
        if still and named:
            return "named-error", None
        return "moved-wrongly", f"robot at {p}, expected {reference['still']} or {reference['moved']}"
    if side == "producer":
        if r["sent_ok"]:
            return "moved-correctly", None
        lines = r["stdout"].strip().splitlines()
        if r["rc"] == 2 and len(lines) == 1 and lines[0].startswith("error: "):
            return "refused", None
        return "bad-refusal", (r["stdout"] + str(r["stderr"]))[-300:]
    # journaled consumer
    if r["rc"] == 2 and r["stdout"].strip().startswith("error: ") and not r["received"]:
        return "refused", None
    if r["rc"] == 0 and r["received"] == f"1 {format_frame((1, 2, 3)).strip()}\n":
        return "moved-correctly", None
    return "bad-outcome", f"rc {r['rc']}, {r['stdout'][-200:]!r}, received {r['received']!r}"


def _run(case, root: Path):
    side, program, name, kind, phase = case
    if side == "consumer":
        return _consumer(root, program, name, kind, phase)
    if side == "producer":
        return _producer(root, name, kind)
    return _journaled(root, kind)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    cases = corpus()
    base = tmp_path_factory.mktemp("hostile")
    roots = [base / f"case{i:03d}" for i in range(len(cases) + 2)]
    for r in roots:
        r.mkdir()
    with ThreadPoolExecutor(max_workers=8) as pool:
        refs = [pool.submit(_consumer, roots[0], "thesis", None, None, "run", True),
                pool.submit(_consumer, roots[1], "thesis", None, None, "run", False)]
        futures = [pool.submit(_run, c, roots[i + 2]) for i, c in enumerate(cases)]
        moved, still = refs[0].result(), refs[1].result()
        reference = {"moved": moved["position"], "still": still["position"]}
        out = [(c, f.result()) for c, f in zip(cases, futures)]
    return reference, out


def test_the_reference_runs_tell_a_move_from_none(results):
    reference, _ = results
    assert reference["moved"] is not None and reference["still"] is not None
    # the valid frame 1:2:3 mm moved the robot by its length (in the base frame: rotated, same length)
    d = [a - b for a, b in zip(reference["moved"], reference["still"])]
    assert abs(sum(x * x for x in d) ** 0.5 - 14 ** 0.5) < 0.01


def test_hostile_directory_corpus(results, capsys):
    reference, out = results
    assert len(out) >= 60 or os.environ.get("TWIN_HOSTILE_ONLY")
    tally: dict[str, int] = {}
    failures = []
    for case, r in out:
        outcome, why = judge(case, r, reference)
        tally[outcome] = tally.get(outcome, 0) + 1
        if why is not None:
            failures.append(f"{case}: {outcome}: {why}")
    with capsys.disabled():
        print(f"\nhostile-directory corpus: {len(out)} cases: " + json.dumps(tally, sort_keys=True))
    assert not failures, "\n".join(failures)
    assert tally.get("refused", 0) + tally.get("named-error", 0) > len(out) / 2


def _without_dac(cmd: list[str]) -> list[str] | None:
    """``cmd`` run without the capabilities that let root ignore file permissions (setpriv), or None."""
    import shutil

    if os.geteuid() != 0:
        return cmd
    setpriv = shutil.which("setpriv")
    if not setpriv:
        return None
    return [setpriv, "--bounding-set=-dac_override,-dac_read_search", *cmd]


def test_a_directory_without_search_permission_is_named_not_waited_on(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    os.chmod(d, 0o600)  # read and write, no search
    cmd = _without_dac([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(d), "--seconds", "3",
                        "--events", str(tmp_path / "events.log")])
    if cmd is None:
        pytest.skip("no setpriv to drop root's permission override")
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=TIMEOUT_S)
    finally:
        os.chmod(d, 0o700)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert "cannot look into" in r.stderr and "permission denied" in r.stderr


def test_a_buffer_of_mode_000_is_a_named_error_for_a_user_who_cannot_read_it(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    for name in ("Copy.txt", "semaphoreA.txt"):
        (d / name).write_text("")
    (d / "Coordinates.txt").write_text(VALID)
    os.chmod(d / "Coordinates.txt", 0)
    cmd = _without_dac([sys.executable, "-m", "tests.controller.hostile_actors", "journaled", str(d), "1",
                        str(tmp_path / "received.txt")])
    if cmd is None:
        pytest.skip("no setpriv to drop root's permission override")
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=TIMEOUT_S)
    # the frame is taken as unreadable (numbered, the producer released), never read as something else
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "received.txt").read_text().startswith("1 \0Coordinates.txt cannot be read: Permission denied")
    assert (d / "semaphoreB.txt").exists()
