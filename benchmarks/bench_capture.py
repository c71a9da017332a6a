"""Benchmark: capturing one stereo pair with the C270 model (render oversized, distort, grayscale, gain).

Per renderer at 1280 x 960 and, for MuJoCo, per render mode (full frames, and region rendering of
`twin.world.region` with its window / full / fallback counts), with the target moving along the thesis-demo
operator's path at the loop's cycle (0.2 s) and the operator's hand; and the share of each step of a full
frame. Prints a table and writes JSON (default benchmarks/results/capture.json).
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
    from twin.station.config import SceneConfig
    from twin.station.operator import Operator, OperatorSettings

    scene = Scene.build(SceneConfig(operator_hand=True))
    operator = Operator(OperatorSettings("thesis-demo"), 0)
    rows = {}
    for renderer, mode, n in (("mujoco", "full", args.pairs), ("mujoco", "region", args.pairs),
                              ("pyrender", "full", args.pyrender_pairs)):
        if n <= 0:
            continue
        with C270Rig(scene, renderer=renderer, render=mode) as rig:
            cam = rig.left
            sw, sh = cam.src_size
            scene.set_target(operator.p_m(0.0))
            rig.image("cam_left", 0.0)  # warm-up (and the region cache's first frame)
            rig.image("cam_right", 0.0)
            total, render, post = [], [], []
            for k in range(1, n + 1):
                t = 2.0 + 0.2 * k  # the operator moves from 2 s on
                t0 = time.perf_counter()
                rig.capture(t, lambda tt: scene.set_target(operator.p_m(tt)), lambda tt: np.zeros(3))
                t1 = time.perf_counter()
                total.append((t1 - t0) * 1e3)
                if mode == "full":
                    rgb = rig.backend.rgb("cam_left", sw, sh, cam.bouguet.fc[0])
                    t2 = time.perf_counter()
                    g = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
                    cv2.LUT(cv2.remap(g, cam._maps[0], cam._maps[1], cv2.INTER_LINEAR), rig._lut)
                    t3 = time.perf_counter()
                    render.append((t2 - t1) * 1e3)
                    post.append((t3 - t2) * 1e3)
            rows[f"{renderer} {mode}"] = {
                "pair_median_ms": statistics.median(total), "pair_p95_ms": float(np.percentile(total, 95)),
                "render_one_ms": statistics.median(render) if render else None,
                "distort_gray_one_ms": statistics.median(post) if post else None,
                "pairs": n, "render_size": [sw, sh], "counts": rig.render_counts()}
    print(f"C270 stereo capture at 1280x960, machine: {platform.node()} ({os.cpu_count()} cpus, Mesa EGL)")
    print(f"{'renderer':>16}  {'pair ms':>8}  {'p95 ms':>7}  {'render 1 ms':>11}  {'distort+gray 1 ms':>17}  "
          f"{'oversized':>10}  counts")
    f = lambda v, fmt: "-" if v is None else format(v, fmt)  # noqa: E731
    for name, r in rows.items():
        print(f"{name:>16}  {r['pair_median_ms']:8.1f}  {r['pair_p95_ms']:7.1f}  {f(r['render_one_ms'], '11.1f')}  "
              f"{f(r['distort_gray_one_ms'], '17.2f')}  {r['render_size'][0]}x{r['render_size'][1]}  {r['counts'] or ''}")
    if "mujoco full" in rows and "mujoco region" in rows:
        print(f"region / full, per pair: {rows['mujoco region']['pair_median_ms'] / rows['mujoco full']['pair_median_ms']:.2f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "capture", "machine": platform.node(), "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
