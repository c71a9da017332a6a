"""Benchmark: vision per stereo pair at 1280 x 960 (detection + triangulation + filters).

Compares the pipeline's presets (region of interest on) with a straightforward full-image implementation
(threshold and connected components of both whole images, then the same triangulation and filters).
Frames are drawn with OpenCV: a white ball moving through the workspace on a dark, noisy floor.
Prints a table and writes JSON (default benchmarks/results/vision.json).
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

from vision.camera import BouguetCamera, StereoRig
from vision.filters import ThesisFilter
from vision.pipeline import VisualServoing
from vision.presets import PRESETS
from vision.triangulate import triangulate

W, H = 1280, 960
F = 800 / np.tan(np.radians(30))


def frames(n: int, rng):
    cam_cc = ((W - 1) / 2, (H - 1) / 2)
    out = []
    for k in range(n):
        t = k / n * 2 * np.pi
        p = np.array([-220 + 120 * np.sin(t), 175 - 150 * np.sin(2 * t), 1500 + 200 * np.cos(t)])
        imgs = []
        for dx in (0.0, -70.0):
            img = rng.normal(60, 4, (H, W)).clip(0, 255).astype(np.uint8)
            c = (int(round((F * (p[0] + dx) / p[2] + cam_cc[0]) * 16)), int(round((F * p[1] / p[2] + cam_cc[1]) * 16)))
            cv2.circle(img, c, int(round(F * 60 / p[2] * 16)), 240, -1, cv2.LINE_AA, 4)
            imgs.append(img)
        out.append((imgs[0], imgs[1]))
    return out


def naive(rig, filt, left, right):
    """Full-image threshold + connected components on both images, the thesis's rules, same maths after."""
    blobs = []
    for img in (left, right):
        _, m = cv2.threshold(img, 153, 1, cv2.THRESH_BINARY)
        n, _, stats, cents = cv2.connectedComponentsWithStats(m, connectivity=8)
        keep = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= 2000]
        blobs.append([(stats[i, cv2.CC_STAT_AREA], cents[i]) for i in keep])
    (bl, br) = blobs
    if len(bl) != 1 or bl[0][0] <= 4000 or len(br) != 1:
        return None
    X = triangulate(rig, bl[0][1].reshape(2, 1), br[0][1].reshape(2, 1))
    return filt.step(X[:, 0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=200, help="stereo pairs (default 200)")
    ap.add_argument("--json", default="benchmarks/results/vision.json", help="where to write the figures")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    seq = frames(args.pairs, rng)
    cam = BouguetCamera((F, F), ((W - 1) / 2, (H - 1) / 2), (-0.05, 0.01, 0, 0, 0), image_size=(W, H))
    rig = StereoRig(cam, cam, (0, 0, 0), (-70, 0, 0))
    rows = {}
    for name in sorted(PRESETS):
        vs = VisualServoing(rig, name)
        ts = []
        for left, right in seq:
            t0 = time.perf_counter()
            vs.step(left, right)
            ts.append((time.perf_counter() - t0) * 1e3)
        rows[name] = {"median_ms": statistics.median(ts), "p95_ms": float(np.percentile(ts, 95)),
                      "roi_share": vs.detector.roi_hits / max(1, vs.detector.roi_hits + vs.detector.full_passes)}
    filt, ts = ThesisFilter(), []
    for left, right in seq:
        t0 = time.perf_counter()
        naive(rig, filt, left, right)
        ts.append((time.perf_counter() - t0) * 1e3)
    rows["full-image"] = {"median_ms": statistics.median(ts), "p95_ms": float(np.percentile(ts, 95)), "roi_share": 0.0}
    base = rows["full-image"]["median_ms"]
    print(f"vision per stereo pair, {W}x{H}, {args.pairs} pairs, machine: {platform.node()} ({os.cpu_count()} cpus)")
    print(f"{'implementation':>15}  {'median ms':>10}  {'p95 ms':>8}  {'ROI share':>9}  {'speed-up':>8}")
    for name, r in rows.items():
        print(f"{name:>15}  {r['median_ms']:10.3f}  {r['p95_ms']:8.3f}  {r['roi_share']:9.2f}  {base / r['median_ms']:8.2f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "vision", "machine": platform.node(), "size": [W, H], "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
