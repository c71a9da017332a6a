"""Benchmark: render time of one stereo pair of the default scene with the MuJoCo renderer.

Prints a table and writes JSON (default benchmarks/results/render.json). Offscreen EGL, multisampling off.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from twin.world.cameras import MujocoCameras
from twin.station.optics import C270Optics
from twin.world.scene import Scene
from twin.station.config import SceneConfig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=100, help="stereo pairs to time (default 100)")
    ap.add_argument("--widths", type=int, nargs="+", default=[1280, 640, 320], help="image widths (default 1280 640 320)")
    ap.add_argument("--json", default="benchmarks/results/render.json", help="where to write the figures")
    args = ap.parse_args(argv)
    rows = []
    for width in args.widths:
        scene = Scene.build(SceneConfig(optics=C270Optics().at_width(width)))
        rng = np.random.default_rng(0)
        with MujocoCameras(scene) as cams:
            cams.pair()  # warm-up: context and first upload
            rgb_ms, pair_ms = [], []
            for _ in range(args.pairs):
                scene.set_target(np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(1.1, 2.0)]))
                t0 = time.perf_counter()
                cams.rgb("cam_left")
                cams.rgb("cam_right")
                t1 = time.perf_counter()
                cams.pair()
                t2 = time.perf_counter()
                rgb_ms.append((t1 - t0) * 1e3)
                pair_ms.append((t2 - t1) * 1e3)
        o = scene.cfg.optics
        rows.append(
            {
                "width": o.width_px,
                "height": o.height_px,
                "rgb_pair_median_ms": statistics.median(rgb_ms),
                "gray_pair_median_ms": statistics.median(pair_ms),
                "gray_pair_p95_ms": float(np.percentile(pair_ms, 95)),
            }
        )
    print(f"stereo pair render, MuJoCo offscreen EGL, {args.pairs} pairs, machine: {platform.node()} "
          f"({platform.processor() or platform.machine()})")
    print(f"{'size':>11}  {'RGB pair ms':>12}  {'gray pair ms':>13}  {'gray p95 ms':>12}")
    for r in rows:
        print(f"{r['width']:>5}x{r['height']:<5}  {r['rgb_pair_median_ms']:12.2f}  {r['gray_pair_median_ms']:13.2f}  "
              f"{r['gray_pair_p95_ms']:12.2f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "render", "machine": platform.node(), "cpus": __import__("os").cpu_count(),
                               "pairs": args.pairs, "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
