"""Benchmark: real-time factor of the closed loop (`twin run`) at 1280 x 960, per renderer, with the share of
wall time per stage (render, vision, protocol, motion = controller + scheduler, physics, recording).

Prints a table and writes JSON (default benchmarks/results/loop.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from dataclasses import replace
from pathlib import Path

from twin.experiment.loop import run
from twin.experiment.scenario import scenario


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0, help="simulated seconds with MuJoCo (default 15)")
    ap.add_argument("--pyrender-seconds", type=float, default=3.0, help="simulated seconds with pyrender (default 3)")
    ap.add_argument("--scenario", default="thesis-demo", help="scenario (default thesis-demo)")
    ap.add_argument("--json", default="benchmarks/results/loop.json", help="where to write the figures")
    args = ap.parse_args(argv)
    rows = {}
    for renderer, seconds in (("mujoco", args.seconds), ("pyrender", args.pyrender_seconds)):
        if seconds <= 0:
            continue
        sc = scenario(args.scenario)
        sc = sc.with_(duration_s=seconds, cameras=replace(sc.cameras, renderer=renderer))
        for record in (False, True):
            with tempfile.TemporaryDirectory() as d:
                m = run(sc, Path(d), record=record, make_plots=False)
            t = m["timing"]
            rows[f"{renderer}{' + recording' if record else ''}"] = {
                "real_time_factor": t["real_time_factor"], "simulated_s": seconds, "wall_s": t["wall_s"]["total"],
                "share": {**{k: v / t["wall_s"]["total"] for k, v in t["wall_s"].items() if k != "total"},
                          "setup+other": 1.0 - sum(v for k, v in t["wall_s"].items() if k != "total") / t["wall_s"]["total"]},
                "cycles": m["vision"]["cycles"]}
    print(f"closed loop {args.scenario} at 1280x960, machine: {platform.node()} ({os.cpu_count()} cpus, Mesa EGL)")
    stages = ["render", "vision", "protocol", "motion", "physics", "measurement", "recording", "setup+other"]
    print(f"{'run':>22}  {'RTF':>5}  {'cycles':>6}  " + "  ".join(f"{s:>11}" for s in stages))
    for name, r in rows.items():
        print(f"{name:>22}  {r['real_time_factor']:5.2f}  {r['cycles']:6d}  "
              + "  ".join(f"{100 * r['share'].get(s, 0):10.1f}%" for s in stages))
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "loop", "machine": platform.node(), "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
