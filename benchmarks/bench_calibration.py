"""Benchmark: the rendered calibration's parameter errors against the truth over seeds, per model, on the
default station (with its mounting errors), and its wall time.

Prints a table and writes JSON (default benchmarks/results/calibration.json).

    uv run python benchmarks/bench_calibration.py [--seeds 10] [--width 640] [--models thesis k1k2p]
    uv run python benchmarks/bench_calibration.py --first-run 3    # a station's first calibration, 1280 px

``--first-run N``: the wall time of the default station's calibration as a first `twin run` on a new machine makes
it (`twin.studies.calibration.station_calibration` into an empty cache: the lenses' maps, 30 rendered views, their
corners, the thesis's model), N times, each in a new empty cache, after the imports.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from twin.station.config import SceneConfig
from twin.studies.calibration import calibrate_rendered
from vision.calibrate import compare

KEYS = ("fc_left_rel", "cc_left_px", "kc_left_abs", "baseline_mm", "T_mm", "rotation_deg")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="board-pose seeds (default 10)")
    ap.add_argument("--width", type=int, default=640, help="image width in px (default 640)")
    ap.add_argument("--views", type=int, default=30, help="views rendered per calibration (default 30)")
    ap.add_argument("--models", nargs="+", default=["thesis", "k1k2p"], help="models (default thesis k1k2p)")
    ap.add_argument("--json", default="benchmarks/results/calibration.json", help="where to write the figures")
    ap.add_argument("--first-run", type=int, default=0, metavar="N",
                    help="time N first calibrations of the default station into empty caches, and stop")
    args = ap.parse_args(argv)
    if args.first_run:
        return first_run(args.first_run, args.json)
    cfg = SceneConfig(optics=SceneConfig().optics.at_width(args.width))
    out = {"machine": f"{platform.node() or 'vm'} ({platform.machine()}, {os.cpu_count()} cpus)", "width": args.width,
           "views": args.views, "seeds": args.seeds, "models": {}}
    print(f"rendered calibration vs truth, {args.seeds} seeds, {args.views} views at {args.width} px, "
          f"default station (mounting {cfg.mounting.summary()}), machine: {out['machine']}")
    print(f"  {'model':>7}  {'views':>5}  " + "  ".join(f"{k:>12}" for k in KEYS) + "  wall s")
    for model in args.models:
        rows, wall, used = [], [], []
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            r, truth = calibrate_rendered(cfg, views=args.views, seed=seed, model=model)
            wall.append(time.perf_counter() - t0)
            rows.append(compare(r.rig, truth))
            used.append(r.views)
        med = {k: float(np.median([x[k] for x in rows])) for k in KEYS}
        mx = {k: float(np.max([x[k] for x in rows])) for k in KEYS}
        out["models"][model] = {"median": med, "max": mx, "views_used": used, "wall_s_median": float(np.median(wall))}
        print(f"  {model:>7}  {np.median(used):5.0f}  " + "  ".join(f"{med[k]:12.5f}" for k in KEYS)
              + f"  {np.median(wall):6.1f}  (median)")
        print(f"  {'':>7}  {'':>5}  " + "  ".join(f"{mx[k]:12.5f}" for k in KEYS) + "          (max)")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))
    print(f"written {args.json}")
    return 0


def first_run(n: int, json_path: str) -> int:
    import tempfile

    from twin.studies.calibration import station_calibration

    cfg, walls, reports = SceneConfig(), [], []
    machine = f"{platform.node() or 'vm'} ({platform.machine()}, {os.cpu_count()} cpus)"
    print(f"the default station's first calibration ({cfg.optics.width_px} px, maps included), {n} runs, "
          f"machine: {machine}")
    print(f"  {'run':>3}  {'wall s':>7}  {'views used':>10}  {'RMS px':>7}")
    keep = os.environ.get("TWIN_CACHE_DIR")
    try:
        for k in range(n):
            with tempfile.TemporaryDirectory() as d:
                os.environ["TWIN_CACHE_DIR"] = d
                t0 = time.perf_counter()
                _, rep = station_calibration(cfg)
                walls.append(time.perf_counter() - t0)
            reports.append(rep)
            print(f"  {k + 1:>3}  {walls[-1]:7.2f}  {rep['views_used']:>10}  {rep['rms_stereo_px']:7.3f}")
    finally:
        if keep is None:
            os.environ.pop("TWIN_CACHE_DIR", None)
        else:
            os.environ["TWIN_CACHE_DIR"] = keep
    print(f"  median {np.median(walls):.2f} s")
    out = {"machine": machine, "width": cfg.optics.width_px, "first_run_s": walls,
           "first_run_s_median": float(np.median(walls)), "reports": reports}
    path = Path(json_path).with_name("calibration-first-run.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"written {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
