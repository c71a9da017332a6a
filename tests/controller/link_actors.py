"""Stand-alone producer and consumer processes for the handshake tests (run as ``python -m``)."""

from __future__ import annotations

import random
import sys
from pathlib import Path

from controller.transport.files import JournaledConsumer, Producer, WallClock, parse_frame


def produce(directory: str, n: int, seed: int) -> None:
    rnd, clock = random.Random(seed), WallClock()
    p = Producer(directory, poll_s=0.0002, timeout_s=60)
    for k in range(1, n + 1):
        p.send((k, -k / 8, k * 1e-3))
        if rnd.random() < 0.1:
            clock.sleep(rnd.uniform(0, 0.001))


def consume(directory: str, n: int, seed: int, out: str) -> None:
    """Receive until frame n, appending "number value" lines; after a restart, skip numbers already written."""
    rnd, clock = random.Random(seed), WallClock()
    path = Path(out)
    lines = path.read_text().split("\n") if path.exists() else []
    complete = [ln for ln in lines if ln]
    if lines and lines[-1] != "":  # a line cut by the kill: drop it, the frame comes again
        complete = complete[:-1]
        path.write_text("".join(ln + "\n" for ln in complete))
    last = int(complete[-1].split()[0]) if complete else 0
    c = JournaledConsumer(directory, poll_s=0.0002, timeout_s=60)
    c.start()
    with open(path, "a") as fh:
        while last < n:
            number, text = c.receive_numbered()
            if number <= last:
                continue  # delivered again after a restart: already acted on
            x, y, z = parse_frame(text)
            fh.write(f"{number} {x!r} {y!r} {z!r}\n")
            fh.flush()
            last = number
            if rnd.random() < 0.1:
                clock.sleep(rnd.uniform(0, 0.001))


if __name__ == "__main__":
    role, directory, n, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    if role == "produce":
        produce(directory, n, seed)
    else:
        consume(directory, n, seed, sys.argv[5])
