"""Benchmark: handshakes per second between two processes (controller.transport.files), on local disk and on tmpfs.

Each row is a producer process and a consumer process exchanging frames through a fresh directory, with
the thesis's poll periods (producer 0.1 s, consumer 0.01 s) or the shortest poll. Prints a table and
writes JSON (default benchmarks/results/handshake.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import sys
from controller.transport.files import Consumer, JournaledConsumer, Producer
role, d, n, poll, kind = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
if role == "produce":
    p = Producer(d, poll_s=poll, timeout_s=600)
    for k in range(n):
        p.send((k, 0.0, 0.0))
else:
    c = (JournaledConsumer if kind == "journaled" else Consumer)(d, poll_s=poll, timeout_s=600)
    c.start()
    for k in range(n):
        c.receive_numbered() if kind == "journaled" else c.receive()
"""


def run(directory: Path, n: int, poll_p: float, poll_c: float, kind: str) -> float:
    cons = subprocess.Popen([sys.executable, "-c", CHILD, "consume", str(directory), str(n), str(poll_c), kind])
    time.sleep(0.3)
    t0 = time.perf_counter()
    prod = subprocess.Popen([sys.executable, "-c", CHILD, "produce", str(directory), str(n), str(poll_p), kind])
    prod.wait()
    cons.wait()
    if prod.returncode or cons.returncode:  # a failed child would otherwise read as a fast handshake
        raise SystemExit(f"a benchmark process failed (producer {prod.returncode}, consumer {cons.returncode})")
    return n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=2000, help="frames for the shortest-poll rows (default 2000)")
    ap.add_argument("--thesis-frames", type=int, default=30, help="frames for the thesis-poll rows (default 30)")
    ap.add_argument("--json", default="benchmarks/results/handshake.json", help="where to write the figures")
    args = ap.parse_args(argv)
    places = [("disk", Path(tempfile.gettempdir()))]
    if Path("/dev/shm").is_dir():
        places.append(("tmpfs", Path("/dev/shm")))
    rows = []
    for place, root in places:
        for label, pp, pc, n in (("thesis polls 0.1/0.01 s", 0.1, 0.01, args.thesis_frames),
                                 ("shortest poll 0.1 ms", 1e-4, 1e-4, args.frames)):
            for kind in ("plain", "journaled"):
                with tempfile.TemporaryDirectory(dir=root) as d:
                    rate = run(Path(d), n, pp, pc, kind)
                rows.append({"place": place, "polls": label, "consumer": kind, "frames": n, "handshakes_per_s": rate})
    print(f"handshakes between two processes, machine: {platform.node()} ({os.cpu_count()} cpus)")
    print(f"{'place':>6}  {'polls':>24}  {'consumer':>9}  {'frames':>6}  {'handshakes/s':>12}")
    for r in rows:
        print(f"{r['place']:>6}  {r['polls']:>24}  {r['consumer']:>9}  {r['frames']:>6}  {r['handshakes_per_s']:12.1f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "handshake", "machine": platform.node(), "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
