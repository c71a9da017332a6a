"""Benchmark: closed-loop evaluations per minute for `twin tune` (20 s scenarios, local process pool), at
reduced and full resolution, rendered by region and whole, with the frames rendered whole in region mode.

Prints a table and writes JSON (default benchmarks/results/tune.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from twin.studies.tune import sweep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per evaluation (default 20)")
    ap.add_argument("--widths", type=int, nargs="+", default=[640, 1280], help="image widths (default 640 1280)")
    ap.add_argument("--renders", nargs="+", default=["region", "full"], choices=("region", "full"),
                    help="render modes (default region full)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--json", default="benchmarks/results/tune.json", help="where to write the figures")
    args = ap.parse_args(argv)
    # the thesis's filter constants around their values: the sweep a user runs (18 evaluations per row)
    space = {"preset": ["thesis"], "filters.window": [3, 6, 9], "filters.max_step_mm": [40.0, 80.0, 120.0]}
    rows = []
    for width in args.widths:
        for render in args.renders:
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                done = sweep(space, ["figure-eight", "steps"], 1, Path(d), seconds=args.seconds, width=width,
                             workers=args.workers, render=render)
                wall = time.perf_counter() - t0
            whole = sum(int(r["full_frames"]) for r in done) if render == "region" else None
            rows.append({"width": width, "render": render, "evaluations": len(done), "wall_s": wall,
                         "per_minute": 60.0 * len(done) / wall, "frames_rendered_whole": whole,
                         "stopped_by_a_fault": sum(1 for r in done if r["fault"])})
    print(f"twin tune evaluations, {args.seconds:g} s scenarios, {args.workers} processes (pool start-up included), "
          f"machine: {platform.node()} ({os.cpu_count()} cpus)")
    print(f"{'width':>6}  {'render':>6}  {'evaluations':>11}  {'wall s':>7}  {'per minute':>10}  {'whole frames':>12}  {'faults':>6}")
    for r in rows:
        whole = "-" if r["frames_rendered_whole"] is None else str(r["frames_rendered_whole"])
        print(f"{r['width']:>6}  {r['render']:>6}  {r['evaluations']:>11}  {r['wall_s']:7.1f}  {r['per_minute']:10.1f}  "
              f"{whole:>12}  {r['stopped_by_a_fault']:>6}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "tune", "machine": platform.node(), "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
