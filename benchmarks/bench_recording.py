"""Benchmark: what the Rerun recording costs a run (`twin run`, 1280 x 960, region rendering).

Runs the scenario with and without the recording, alternately, a few times each, and prints per kind of run
the median wall time and real-time factor; for the recorded runs also the wall time the run's process spends
on the recording (`timing.json`'s ``recording``: describing the rows, encoding the images, piping them, and
waiting at the end for the writer's process) and its share, the extra wall time over the runs without
recording (which includes the writer's process using the CPU beside the run), and ``run.rrd``'s size per
simulated second.

Prints a table and writes JSON (default benchmarks/results/recording.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
from pathlib import Path

from twin.experiment.loop import run
from twin.experiment.scenario import scenario


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per run (default 30)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each kind (default 3)")
    ap.add_argument("--scenario", default="thesis-demo", help="scenario (default thesis-demo)")
    ap.add_argument("--json", default="benchmarks/results/recording.json", help="where to write the figures")
    args = ap.parse_args(argv)
    sc = scenario(args.scenario).with_(duration_s=args.seconds)
    runs: dict[bool, list[dict]] = {False: [], True: []}
    for i in range(args.repeats):
        for record in (False, True):
            with tempfile.TemporaryDirectory() as d:
                m = run(sc, Path(d), record=record, make_plots=False)
                size = (Path(d) / "run.rrd").stat().st_size if record else 0
            w = m["timing"]["wall_s"]
            runs[record].append({"wall_s": w["total"], "recording_s": w.get("recording", 0.0), "rrd_bytes": size,
                                 "rtf": m["timing"]["real_time_factor"]})
            print(f"  run {i + 1}/{args.repeats} {'with' if record else 'without'} recording: {w['total']:.2f} s",
                  flush=True)
    med = lambda rows, k: statistics.median(r[k] for r in rows)  # noqa: E731
    plain, rec = runs[False], runs[True]
    summary = {
        "simulated_s": args.seconds,
        "without": {"wall_s": med(plain, "wall_s"), "real_time_factor": med(plain, "rtf")},
        "with": {"wall_s": med(rec, "wall_s"), "real_time_factor": med(rec, "rtf"),
                 "recording_s": med(rec, "recording_s"),
                 "recording_share": statistics.median(r["recording_s"] / r["wall_s"] for r in rec),
                 "extra_wall_s": med(rec, "wall_s") - med(plain, "wall_s"),
                 "rrd_mb_per_sim_s": med(rec, "rrd_bytes") / 1e6 / args.seconds,
                 "rrd_mb": med(rec, "rrd_bytes") / 1e6},
        "runs": {"without": plain, "with": rec},
    }
    s = summary["with"]
    print(f"recording cost, {args.scenario} {args.seconds:g} s at 1280x960, median of {args.repeats}; machine: "
          f"{platform.node()} ({os.cpu_count()} cpus, Mesa EGL)")
    print(f"{'':>28}  {'wall s':>7}  {'RTF':>6}")
    print(f"{'without recording':>28}  {summary['without']['wall_s']:7.2f}  {summary['without']['real_time_factor']:6.2f}")
    print(f"{'with recording':>28}  {s['wall_s']:7.2f}  {s['real_time_factor']:6.2f}")
    print(f"{'recording, in the run':>28}  {s['recording_s']:7.2f}  share {100 * s['recording_share']:.1f} %")
    print(f"{'extra wall over no recording':>28}  {s['extra_wall_s']:7.2f}  "
          f"({100 * s['extra_wall_s'] / s['wall_s']:.1f} % of the recorded run)")
    print(f"{'run.rrd':>28}  {s['rrd_mb']:7.2f} MB, {s['rrd_mb_per_sim_s']:.3f} MB per simulated second")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "recording", "machine": platform.node(), **summary}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
