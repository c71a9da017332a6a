"""Benchmark: capturing one stereo pair with the C270 model (render oversized, distort, grayscale, gain).

Per renderer at 1280 x 960, and the share of each step. Prints a table and writes JSON (default
benchmarks/results/capture.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

from twin.world.cameras import C270Rig
from twin.world.scene import Scene


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=60, help="pairs with MuJoCo (default 60)")
    ap.add_argument("--pyrender-pairs", type=int, default=5, help="pairs with pyrender (default 5; it is slow here)")
    ap.add_argument("--json", default="benchmarks/results/capture.json", help="where to write the figures")
    args = ap.parse_args(argv)
    scene = Scene.build()
    rng = np.random.default_rng(0)
    rows = {}
    for renderer, n in (("mujoco", args.pairs), ("pyrender", args.pyrender_pairs)):
        if n <= 0:
            continue
        with C270Rig(scene, renderer=renderer) as rig:
            cam = rig.left
            sw, sh = cam.src_size
            rig.image("cam_left", 0.0)  # warm-up
            total, render, post = [], [], []
            for k in range(n):
                scene.set_target(np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.25, 0.25), rng.uniform(1.1, 2.0)]))
                t0 = time.perf_counter()
                rig.capture(k / 10.0, lambda t: None, lambda t: np.zeros(3))
                t1 = time.perf_counter()
                rgb = rig.backend.rgb("cam_left", sw, sh, cam.bouguet.fc[0])
                t2 = time.perf_counter()
                g = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
                cv2.LUT(cv2.remap(g, cam._maps[0], cam._maps[1], cv2.INTER_LINEAR), rig._lut)
                t3 = time.perf_counter()
                total.append((t1 - t0) * 1e3)
                render.append((t2 - t1) * 1e3)
                post.append((t3 - t2) * 1e3)
        rows[renderer] = {"pair_median_ms": statistics.median(total), "pair_p95_ms": float(np.percentile(total, 95)),
                          "render_one_ms": statistics.median(render), "distort_gray_one_ms": statistics.median(post),
                          "pairs": n, "render_size": [sw, sh]}
    print(f"C270 stereo capture at 1280x960, machine: {platform.node()} ({os.cpu_count()} cpus, Mesa EGL)")
    print(f"{'renderer':>9}  {'pair ms':>8}  {'p95 ms':>7}  {'render 1 ms':>11}  {'distort+gray 1 ms':>17}  {'oversized':>10}")
    for name, r in rows.items():
        print(f"{name:>9}  {r['pair_median_ms']:8.1f}  {r['pair_p95_ms']:7.1f}  {r['render_one_ms']:11.1f}  "
              f"{r['distort_gray_one_ms']:17.2f}  {r['render_size'][0]}x{r['render_size'][1]}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "capture", "machine": platform.node(), "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
