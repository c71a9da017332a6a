"""Stand-alone sides of the handshake for the hostile-directory and kill tests (run as ``python -m``).

``produce DIR N [FEEDBACK]``: the twin's producer (`controller.transport.files.Producer`) sends frames
(k, 2k, 3k) mm, k = 1..N, with a 2 s timeout; prints ``sent k`` per frame, or ``error: ...`` (one line) and
exits 2.
``journaled DIR N OUT``: the journaled consumer receives until frame N, appending ``number text`` to OUT
(skipping numbers already written, after a restart); a refusal prints ``error: ...`` and exits 2.
``matlab DIR N``: a literal model of the thesis's ``Communication.m`` (appendix A.5), frame k = (k, 2k, 3k):
``fopen('semaphoreB.txt','r')`` until it opens, ``pause(0.1)``; ``delete``; ``dlmwrite('Coordenadas.txt',
TRAMA, ':')``; ``fopen('semaphoreA.txt','w')``; ``fclose``. MATLAB follows links and truncates: that side
is the other machine, as unsafe as the thesis wrote it. Its progress goes to ``DIR/../matlab.progress``.

``TWIN_KILL=OP:N:WHEN`` (OP one of SafeDir's remove, commit, create, copy, replace; WHEN before or after):
the process sends itself SIGKILL at the N-th outermost call of that operation — a kill at an exact step of
the handshake. ``produce`` with ``PROGRESS`` writes ``sending k`` before each frame and ``sent k`` after, and
resumes after the last ``sending`` line (a frame in progress at a kill is never sent twice).
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import time
from pathlib import Path

from controller.errors import ControllerError
from controller.transport.files import JournaledConsumer, LinkNames, Producer
from controller.transport.safedir import SafeDir


def _arm_kill() -> None:
    spec = os.environ.get("TWIN_KILL")
    if not spec:
        return
    op, nth, when = spec.split(":")
    nth = int(nth)
    original = getattr(SafeDir, op)
    state = {"calls": 0, "depth": 0}

    @functools.wraps(original)
    def hooked(self, *a, **k):
        outer = state["depth"] == 0
        if outer:
            state["calls"] += 1
        hit = outer and state["calls"] == nth
        if hit and when == "before":
            os.kill(os.getpid(), signal.SIGKILL)
        state["depth"] += 1
        try:
            result = original(self, *a, **k)
        finally:
            state["depth"] -= 1
        if hit and when == "after":
            os.kill(os.getpid(), signal.SIGKILL)
        return result

    setattr(SafeDir, op, hooked)


def produce(directory: str, n: int, feedback: str | None = None, progress: str | None = None,
            timeout_s: float = 2.0) -> int:
    start = 1
    if progress and Path(progress).exists():
        sending = [int(ln.split()[1]) for ln in Path(progress).read_text().splitlines() if ln.startswith("sending ")]
        start = max(sending, default=0) + 1
    try:
        p = Producer(directory, poll_s=0.001, timeout_s=timeout_s, feedback=feedback)
        for k in range(start, n + 1):
            if progress:
                with open(progress, "a") as fh:
                    fh.write(f"sending {k}\n")
            p.send((k, 2 * k, 3 * k))
            if progress:
                with open(progress, "a") as fh:
                    fh.write(f"sent {k}\n")
            if feedback:
                p.feedback()
            print(f"sent {k}", flush=True)
    except ControllerError as exc:
        print(f"error: {exc}", flush=True)
        return 2
    return 0


def journaled(directory: str, n: int, out: str, buffer: str = "Coordinates.txt", until: int = 0,
              poll_s: float = 0.0005, lost_s: float = 0.5) -> int:
    """Receive until frame number ``n`` (or, with ``until``, until the frame whose X is ``until``)."""
    path = Path(out)
    lines = path.read_text().split("\n") if path.exists() else []
    complete = [ln for ln in lines if ln]
    if lines and lines[-1] != "":  # a line cut by the kill: the frame comes again
        complete = complete[:-1]
        path.write_text("".join(ln + "\n" for ln in complete))
    last = int(complete[-1].split()[0]) if complete else 0
    try:
        c = JournaledConsumer(directory, LinkNames(buffer=buffer), poll_s=poll_s, timeout_s=30, lost_s=lost_s)
        c.start()
        done = bool(until) and any(ln.split()[1].split(":")[0] in (str(until), f"{until}.0") for ln in complete)
        with open(path, "a") as fh:
            while not done and (until or last < n):
                number, text = c.receive_numbered()
                if number <= last:
                    continue
                fh.write(f"{number} {text.strip()}\n")
                fh.flush()
                last = number
                done = bool(until) and text.split(":")[0] in (str(until), f"{until}.0")
    except ControllerError as exc:
        print(f"error: {exc}", flush=True)
        return 2
    return 0


def matlab(directory: str, n: int, start: int = 1, buffer: str = "Coordenadas.txt", scale: float = 1.0,
           pause_s: float = 0.1) -> int:
    """``TWIN_MATLAB_KILL=k`` kills the model at frame k right after ``delete('semaphoreB.txt')``. ``buffer``:
    the appendix's name (``twin consumer --buffer Coordenadas.txt`` takes it); frame k is ``scale`` times
    (k, 2k, 3k), written as MATLAB's ``dlmwrite`` writes numbers (``%g``)."""
    os.chdir(directory)
    progress = Path("..") / "matlab.progress"
    kill_at = int(os.environ.get("TWIN_MATLAB_KILL", "0"))
    for k in range(start, n + 1):
        while True:  # semB=fopen('semaphoreB.txt','r'); while(semB==-1) pause(0.1); ... end; fclose(semB)
            try:
                open("semaphoreB.txt", "r").close()
                break
            except OSError:
                time.sleep(pause_s)
        os.remove("semaphoreB.txt")  # delete('semaphoreB.txt')
        if k == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        with open(buffer, "w") as fh:  # dlmwrite('Coordenadas.txt', TRAMA, ':')
            fh.write(":".join(f"{scale * v:g}" for v in (k, 2 * k, 3 * k)) + "\n")
        open("semaphoreA.txt", "w").close()  # semA=fopen('semaphoreA.txt','w'); fclose(semA)
        with open(progress, "a") as fh:
            fh.write(f"{k}\n")
    return 0


if __name__ == "__main__":
    _arm_kill()
    if sys.argv[1] == "twin":  # the twin command itself, with the kill armed
        from twin.cli.main import main

        sys.exit(main(sys.argv[2:]))
    role, d, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    if role == "produce":
        sys.exit(produce(d, count, (sys.argv[4] or None) if len(sys.argv) > 4 else None,
                         sys.argv[5] if len(sys.argv) > 5 else None, float(sys.argv[6]) if len(sys.argv) > 6 else 2.0))
    if role == "journaled":
        sys.exit(journaled(d, count, sys.argv[4], *(sys.argv[5:6]), *(int(x) for x in sys.argv[6:7])))
    if role == "matlab":
        sys.exit(matlab(d, count, int(sys.argv[4]) if len(sys.argv) > 4 else 1, *(sys.argv[5:6]),
                        *(float(x) for x in sys.argv[6:7])))
    sys.exit(f"unknown role {role!r}: produce, journaled or matlab")
