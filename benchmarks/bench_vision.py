"""Benchmark: vision per stereo pair at 1280 x 960 (detection + triangulation + filters).

Compares the pipeline's presets (region of interest on) with a straightforward full-image implementation
(threshold and connected components of both whole images, then the same triangulation and filters).
Frames are drawn with OpenCV: a white ball moving through the workspace on a dark, noisy floor. The pose target's
presets (issue 26: `thesis-pose`, with each corner refinement of cv2.aruco) run on an AprilTag 36h11 of 150 mm drawn
by its exact homography on the same floor, turning as it moves; their rows give the share of the thesis's 5 Hz
cycle (200 ms) the pair takes. Prints a table and writes JSON (default benchmarks/results/vision.json).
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

from dataclasses import replace

from vision.camera import BouguetCamera, StereoRig
from vision.markers import REFINEMENTS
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


def tag_frames(n: int, rng, rig, spec):
    """Pairs of a tag (drawn by its plane's homography) moving and turning through the workspace."""
    side = 400
    tag = spec.image(side)
    b = (tag.shape[0] - side) // 2
    s = spec.size_mm / side
    A = np.array([[s, 0.0, -(b + side / 2) * s], [0.0, -s, (b + side / 2) * s], [0.0, 0.0, 1.0]])
    R0 = cv2.Rodrigues(np.array([np.pi, 0.0, 0.0]))[0]
    out = []
    for k in range(n):
        t = k / n * 2 * np.pi
        p = np.array([-220 + 120 * np.sin(t), 175 - 150 * np.sin(2 * t), 1500 + 200 * np.cos(t)])
        R = cv2.Rodrigues(np.radians([25 + 10 * np.sin(t), 8 * np.cos(t), 20 * np.sin(3 * t)]))[0] @ R0
        imgs = []
        for cam, Rc, tc in ((rig.left, R, p), (rig.right, rig.R @ R, rig.to_right(p))):
            floor = rng.normal(60, 4, (H, W)).clip(0, 255).astype(np.uint8)
            Hm = cam.K @ np.column_stack([Rc[:, 0], Rc[:, 1], tc]) @ A
            warped = cv2.warpPerspective(tag, Hm, (W, H), flags=cv2.INTER_AREA, borderValue=0)
            mask = cv2.warpPerspective(np.full_like(tag, 255), Hm, (W, H), flags=cv2.INTER_NEAREST, borderValue=0)
            imgs.append(np.where(mask > 0, warped, floor))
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
    ap.add_argument("--refinements", nargs="+", default=["subpix", "apriltag"], choices=sorted(REFINEMENTS),
                    help="the pose target's corner refinements to time (default subpix apriltag)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    seq = frames(args.pairs, rng)
    cam = BouguetCamera((F, F), ((W - 1) / 2, (H - 1) / 2), (-0.05, 0.01, 0, 0, 0), image_size=(W, H))
    rig = StereoRig(cam, cam, (0, 0, 0), (-70, 0, 0))
    rows = {}
    for name in sorted(n for n in PRESETS if PRESETS[n].pose is None):
        vs = VisualServoing(rig, name)
        ts = []
        for left, right in seq:
            t0 = time.perf_counter()
            vs.step(left, right)
            ts.append((time.perf_counter() - t0) * 1e3)
        rows[name] = {"median_ms": statistics.median(ts), "p95_ms": float(np.percentile(ts, 95)),
                      "roi_share": vs.detector.roi_hits / max(1, vs.detector.roi_hits + vs.detector.full_passes)}
    ideal = StereoRig(BouguetCamera((F, F), ((W - 1) / 2, (H - 1) / 2), image_size=(W, H)),
                      BouguetCamera((F, F), ((W - 1) / 2, (H - 1) / 2), image_size=(W, H)), (0, 0, 0), (-70, 0, 0))
    base_pose = PRESETS["thesis-pose"]
    tags = tag_frames(max(10, args.pairs // 4), rng, ideal, base_pose.pose.marker)
    for refine in args.refinements:
        settings = replace(base_pose, pose=replace(base_pose.pose, marker=replace(base_pose.pose.marker, refine=refine)))
        vs = VisualServoing(ideal, settings)
        ts, seen = [], 0
        for left, right in tags:
            t0 = time.perf_counter()
            d = vs.step(left, right)
            ts.append((time.perf_counter() - t0) * 1e3)
            seen += d.pose.pose.cameras == 2
        rows[f"thesis-pose/{refine}"] = {"median_ms": statistics.median(ts), "p95_ms": float(np.percentile(ts, 95)),
                                         "roi_share": 0.0, "cycle_share": statistics.median(ts) / 200.0,
                                         "both_seen": seen / len(tags), "pairs": len(tags)}
    filt, ts = ThesisFilter(), []
    for left, right in seq:
        t0 = time.perf_counter()
        naive(rig, filt, left, right)
        ts.append((time.perf_counter() - t0) * 1e3)
    rows["full-image"] = {"median_ms": statistics.median(ts), "p95_ms": float(np.percentile(ts, 95)), "roi_share": 0.0}
    base = rows["full-image"]["median_ms"]
    print(f"vision per stereo pair, {W}x{H}, {args.pairs} pairs, machine: {platform.node()} ({os.cpu_count()} cpus)")
    print(f"{'implementation':>22}  {'median ms':>10}  {'p95 ms':>8}  {'ROI share':>9}  {'speed-up':>8}  {'of 5 Hz':>7}")
    for name, r in rows.items():
        share = f"{100 * r['cycle_share']:6.1f}%" if "cycle_share" in r else ""
        print(f"{name:>22}  {r['median_ms']:10.3f}  {r['p95_ms']:8.3f}  {r['roi_share']:9.2f}  "
              f"{base / r['median_ms']:8.2f}  {share:>7}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "vision", "machine": platform.node(), "size": [W, H], "rows": rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
