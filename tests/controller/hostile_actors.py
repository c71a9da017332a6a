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
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from controller.errors import ControllerError
from controller.transport.files import JournaledConsumer, LinkNames, Producer


def produce(directory: str, n: int, feedback: str | None = None) -> int:
    try:
        p = Producer(directory, poll_s=0.005, timeout_s=2.0, feedback=feedback)
        for k in range(1, n + 1):
            p.send((k, 2 * k, 3 * k))
            if feedback:
                p.feedback()
            print(f"sent {k}", flush=True)
    except ControllerError as exc:
        print(f"error: {exc}", flush=True)
        return 2
    return 0


def journaled(directory: str, n: int, out: str, buffer: str = "Coordinates.txt", poll_s: float = 0.0005,
              lost_s: float = 1.0) -> int:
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
        with open(path, "a") as fh:
            while last < n:
                number, text = c.receive_numbered()
                if number <= last:
                    continue
                fh.write(f"{number} {text.strip()}\n")
                fh.flush()
                last = number
    except ControllerError as exc:
        print(f"error: {exc}", flush=True)
        return 2
    return 0


def matlab(directory: str, n: int, start: int = 1, pause_s: float = 0.1) -> int:
    os.chdir(directory)
    progress = Path("..") / "matlab.progress"
    for k in range(start, n + 1):
        while True:  # semB=fopen('semaphoreB.txt','r'); while(semB==-1) pause(0.1); ... end; fclose(semB)
            try:
                open("semaphoreB.txt", "r").close()
                break
            except OSError:
                time.sleep(pause_s)
        os.remove("semaphoreB.txt")  # delete('semaphoreB.txt')
        with open("Coordenadas.txt", "w") as fh:  # dlmwrite('Coordenadas.txt', TRAMA, ':')
            fh.write(f"{k}:{2 * k}:{3 * k}\n")
        open("semaphoreA.txt", "w").close()  # semA=fopen('semaphoreA.txt','w'); fclose(semA)
        with open(progress, "a") as fh:
            fh.write(f"{k}\n")
    return 0


if __name__ == "__main__":
    role, d, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    if role == "produce":
        sys.exit(produce(d, count, sys.argv[4] if len(sys.argv) > 4 else None))
    if role == "journaled":
        sys.exit(journaled(d, count, sys.argv[4], *(sys.argv[5:6])))
    if role == "matlab":
        sys.exit(matlab(d, count, int(sys.argv[4]) if len(sys.argv) > 4 else 1))
    sys.exit(f"unknown role {role!r}: produce, journaled or matlab")
