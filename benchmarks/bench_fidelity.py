"""Benchmark: full fidelity at speed, side by side in one run — capture per stereo pair (full vs region
rendering), the thesis preset's vision per pair on those rendered pairs, the real-time factor of `twin run`
at 1280 x 960 with and without recording, and `twin tune` evaluations per minute at full resolution, each
with the count of frames rendered whole (first frames, fallbacks, windows too large).

Prints a table and writes JSON (default benchmarks/results/fidelity.json). Takes about three minutes on a
2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import twin  # noqa: F401  (offscreen GL before MuJoCo loads)
from twin.experiment.loop import run
from twin.experiment.scenario import scenario
from twin.world.cameras import C270Rig
from twin.world.scene import Scene
from twin.station.operator import Operator
from vision.pipeline import VisualServoing


def capture_and_vision(pairs: int, name: str) -> tuple[dict, dict]:
    """Capture per pair by each mode on the scenario's operator path, and the thesis preset's vision on the
    pairs captured by region (the same images as the full render's; the test suite checks it)."""
    sc = scenario(name)
    scene = Scene.build(sc.scene)
    operator = Operator(sc.operator, sc.seed)
    capture, kept = {}, []
    for mode in ("full", "region"):
        with C270Rig(scene, settings=sc.cameras.capture, render=mode) as rig:
            scene.set_target(operator.p_m(0.0))
            rig.image("cam_left", 0.0)  # the first frame (the region cache's full one)
            rig.image("cam_right", 0.0)
            ts = []
            for k in range(1, pairs + 1):
                t = 2.0 + 0.2 * k  # the thesis's ~5 Hz, while the operator moves
                t0 = time.perf_counter()
                f = rig.capture(t, lambda tt: scene.set_target(operator.p_m(tt)), lambda tt: np.zeros(3))
                ts.append((time.perf_counter() - t0) * 1e3)
                if mode == "region":
                    kept.append((f.left.image, f.right.image, f.left.t))
            counts = rig.render_counts()
            capture[mode] = {"pair_median_ms": statistics.median(ts), "pair_p95_ms": float(np.percentile(ts, 95)),
                             "rendered_whole": counts.get("full", 0) + counts.get("fallback", 0) if counts else 2 * (pairs + 1),
                             "windows": counts.get("region", 0)}
        rig_truth = rig.true_rig("mm")
    vs = VisualServoing(rig_truth, "thesis")
    for left, right, t in kept[:5]:  # warm-up (first calls import and allocate)
        vs.step(left, right, None, t)
    vs.reset()
    ts = []
    for left, right, t in kept:
        t0 = time.perf_counter()
        vs.step(left, right, None, t)
        ts.append((time.perf_counter() - t0) * 1e3)
    d = vs.detector
    vision = {"pair_median_ms": statistics.median(ts), "pair_p95_ms": float(np.percentile(ts, 95)),
              "roi_share": d.roi_hits / max(1, d.roi_hits + d.full_passes), "pairs": len(ts)}
    return capture, vision


def loop_rtf(name: str, seconds: float) -> dict:
    rows = {}
    for mode in ("full", "region"):
        for record in (False, True):
            sc = scenario(name)
            sc = sc.with_(duration_s=seconds, cameras=replace(sc.cameras, render=mode))
            with tempfile.TemporaryDirectory() as d:
                m = run(sc, Path(d), record=record, make_plots=False)
            t = m["timing"]
            cap = t["capture"]
            rows[f"{mode}{' + recording' if record else ''}"] = {
                "real_time_factor": t["real_time_factor"], "wall_s": t["wall_s"],
                "rendered_whole": cap.get("full", 0) + cap.get("fallback", 0) if mode == "region" else None}
    return rows


def tune_rate(seconds: float, workers: int) -> dict:
    from twin.studies.tune import sweep

    space = {"preset": ["thesis"], "filters.window": [3, 6, 9], "filters.max_step_mm": [40.0, 80.0, 120.0]}
    rows = {}
    for mode in ("region", "full"):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            done = sweep(space, ["figure-eight", "steps"], 1, Path(d), seconds=seconds, width=1280, workers=workers,
                         render=mode)
            wall = time.perf_counter() - t0
        rows[mode] = {"evaluations": len(done), "wall_s": wall, "per_minute": 60.0 * len(done) / wall,
                      "rendered_whole": sum(int(r["full_frames"]) for r in done) if mode == "region" else None,
                      "stopped_by_a_fault": sum(1 for r in done if r["fault"])}
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=100, help="stereo pairs for capture and vision (default 100)")
    ap.add_argument("--scenario", default="thesis-demo", help="scenario (default thesis-demo)")
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds of each twin run (default 30)")
    ap.add_argument("--tune-seconds", type=float, default=20.0, help="simulated seconds per tune evaluation (default 20)")
    ap.add_argument("--workers", type=int, default=2, help="tune processes (default 2)")
    ap.add_argument("--no-tune", action="store_true", help="skip the tune sweep (the slowest part)")
    ap.add_argument("--json", default="benchmarks/results/fidelity.json", help="where to write the figures")
    args = ap.parse_args(argv)
    capture, vision = capture_and_vision(args.pairs, args.scenario)
    loop = loop_rtf(args.scenario, args.seconds)
    tune = {} if args.no_tune else tune_rate(args.tune_seconds, args.workers)
    dash = lambda v: "-" if v is None else str(v)  # noqa: E731
    print(f"full fidelity (1280 x 960, {args.scenario}), machine: {platform.node()} ({os.cpu_count()} cpus, Mesa EGL)")
    print(f"{'measure':>34}  {'full':>10}  {'region':>10}  {'whole frames (region)':>21}")
    print(f"{'capture per stereo pair, ms':>34}  {capture['full']['pair_median_ms']:10.2f}  "
          f"{capture['region']['pair_median_ms']:10.2f}  {capture['region']['rendered_whole']:>21}")
    print(f"{'vision per pair (thesis), ms':>34}  {'':>10}  {vision['pair_median_ms']:10.3f}  "
          f"{'p95 %.3f, ROI %.2f' % (vision['pair_p95_ms'], vision['roi_share']):>21}")
    for rec in (False, True):
        k = " + recording" if rec else ""
        print(f"{'twin run real-time factor' + (', recording' if rec else ''):>34}  "
              f"{loop['full' + k]['real_time_factor']:10.2f}  {loop['region' + k]['real_time_factor']:10.2f}  "
              f"{dash(loop['region' + k]['rendered_whole']):>21}")
    if tune:
        print(f"{'twin tune evaluations per minute':>34}  {tune['full']['per_minute']:10.1f}  "
              f"{tune['region']['per_minute']:10.1f}  {dash(tune['region']['rendered_whole']):>21}")
        print(f"  ({tune['region']['evaluations']} evaluations of {args.tune_seconds:g} s per mode, {args.workers} processes, "
              f"pool start-up included; {tune['region']['stopped_by_a_fault']} stopped early by a controller fault)")
    w = loop["region"]["wall_s"]
    print("  region run, wall s: " + ", ".join(f"{k} {v:.2f}" for k, v in w.items()))
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "fidelity", "machine": platform.node(), "scenario": args.scenario,
                               "capture": capture, "vision": vision, "loop": loop, "tune": tune}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
