"""Example 1: the emulated IRC5 running the thesis's RAPID program against a directory, on the wall clock.

Anything that speaks the file protocol can be the producer; here it is `controller.transport.files.Producer`
in a thread, sending five relative moves. The controller needs no MuJoCo and no OpenCV.

    uv run python examples/01_irc5_against_a_directory.py [--dir DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import threading
from pathlib import Path

from controller.irc5 import IRC5, RapidFileSource, run_wall
from controller.programs import thesis
from controller.transport.files import Producer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default=None, help="handshake directory (default: a temporary one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(args.dir or tmp)
        d.mkdir(parents=True, exist_ok=True)
        c = IRC5()
        link = RapidFileSource(d)
        link.bootstrap()  # Copy.txt and the first semaphoreB, as the thesis's operator did by hand
        moves = [(20.0, 0.0, 0.0), (0.0, 20.0, 0.0), (0.0, 0.0, -20.0), (-20.0, -20.0, 20.0), (0.0, 0.0, 0.0)]
        producer = Producer(d, timeout_s=30.0)
        sender = threading.Thread(target=lambda: [producer.send(v) for v in moves], daemon=True)
        sender.start()
        run_wall(c, thesis(c, link), seconds=6.0)
        sender.join(timeout=1.0)
        print(f"{producer.sent} frame(s) sent, {c.counters['frames']} read, {c.counters['moves']} move(s)")
        print(f"robot at {[round(v, 1) for v in c.crobt().trans]} mm in Wobj_camera")
        for e in c.events.events:
            print(e.line())


if __name__ == "__main__":
    main()
