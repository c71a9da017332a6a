"""Benchmark: where a closed-loop run's wall time goes — per stage, per call and per frame — for `twin run` of one
scenario (default thesis-demo, 30 simulated seconds at 1280 x 960), by each render mode.

The stages are the loop's own clocks (`twin.experiment.loop.Stages`): render (both cameras), vision (the
preset's pipeline), protocol (the handshake's files or sockets), physics (MuJoCo at 1 kHz with the servo
set-point at every step), measurement (the truth beside the run), motion (everything else: the RAPID program,
the planner, SimPy) and recording. A call is a rendered image, a stereo pair's vision, a sent frame, a physics
step. By region (as `twin run` does), the rig renders, and the vision decides, on a thread of the rig's own
beside the simulation (`twin.world.worker`): render and vision are that thread's, "waiting" is the simulation's thread waiting for it,
and the shares add up to more than 100 %; ``--one-thread`` runs everything on one thread (the same run).

Prints a table and writes JSON (default benchmarks/results/profile.json).

    uv run python benchmarks/bench_profile.py [--scenario thesis-demo] [--seconds 30] [--modes region full]
                                              [--one-thread]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from dataclasses import replace
from pathlib import Path

import twin  # noqa: F401  (offscreen GL before MuJoCo loads)
from twin.experiment.loop import run
from twin.experiment.scenario import scenario

STAGES = ("render", "vision", "protocol", "physics", "measurement", "motion", "waiting", "recording")


def profile(name: str, seconds: float, mode: str, background: bool | None = None) -> dict:
    sc = scenario(name)
    sc = sc.with_(duration_s=seconds, cameras=replace(sc.cameras, render=mode))
    with tempfile.TemporaryDirectory() as d:
        run(sc, Path(d), record=False, make_plots=False, background=background)  # the calibration cached, the imports
        m = run(sc, Path(d) / "again", record=False, make_plots=False, background=background)
    timing, frames = m["timing"], m["frames"]
    wall = timing["wall_s"]
    pairs = m["vision"]["cycles"]  # one stereo pair captured and processed a cycle
    calls = {"render": 2 * pairs, "vision": pairs, "protocol": frames.get("sent", 0),
             "physics": timing.get("physics_steps", 0), "measurement": pairs, "motion": 0, "waiting": 0,
             "recording": 0}
    rows = {}
    for s in STAGES:
        w = float(wall.get(s, 0.0))
        rows[s] = {"wall_s": w, "share": w / wall["total"] if wall["total"] else 0.0,
                   "ms_per_pair": 1e3 * w / pairs if pairs else None, "calls": calls[s],
                   "us_per_call": 1e6 * w / calls[s] if calls[s] else None}
    return {"mode": mode, "wall": wall, "total_s": wall["total"], "real_time_factor": timing["real_time_factor"], "pairs": pairs,
            "stages": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis-demo", help="scenario (default thesis-demo)")
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds (default 30)")
    ap.add_argument("--modes", nargs="+", default=["region", "full"], choices=["region", "full"],
                    help="render modes (default region full)")
    ap.add_argument("--one-thread", action="store_true", help="render and decide on the simulation's thread")
    ap.add_argument("--json", default="benchmarks/results/profile.json", help="where to write the figures")
    args = ap.parse_args(argv)
    out = {"machine": f"{platform.node() or 'vm'} ({platform.machine()}, {os.cpu_count()} cpus)",
           "scenario": args.scenario, "seconds": args.seconds, "runs": []}
    for mode in args.modes:
        r = profile(args.scenario, args.seconds, mode, background=False if args.one_thread else None)
        threads = "render and vision on the rig's thread" if "waiting" in r["wall"] else "one thread"
        out["runs"].append(r)
        print(f"{args.scenario}, {args.seconds:g} s simulated, render {mode}: {r['total_s']:.2f} s wall, real-time "
              f"factor {r['real_time_factor']:.2f}, {r['pairs']} stereo pairs, "
              f"{threads}  (machine: {out['machine']})")
        print(f"  {'stage':>11} {'wall s':>8} {'share':>7} {'ms/pair':>8} {'calls':>7} {'us/call':>9}")
        for s, row in r["stages"].items():
            per_pair = f"{row['ms_per_pair']:.2f}" if row["ms_per_pair"] is not None else "-"
            per_call = f"{row['us_per_call']:.1f}" if row["us_per_call"] is not None else "-"
            print(f"  {s:>11} {row['wall_s']:8.3f} {row['share']:7.1%} {per_pair:>8} {row['calls']:7d} {per_call:>9}")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
