"""Benchmark: the pose target's accuracy and cost on this rig's optics (issue 26) — an AprilTag drawn by its exact
homography into two C270-like images (1386 px focal length, 1280 x 960, 70 mm baseline; a slight blur and
sensor noise, seeded), at seeded poses: tilt 0-45 deg, depth 1.1-2.0 m, 150 mm and 100 mm tags. Per camera alone
and for the stereo pair: the rotation error as the geodesic angle (median, p95, max), the translation error per
axis (median of |error|), flips (over 10 deg), the detection rate, and the time per pair by corner refinement.

Prints a table and writes JSON (default benchmarks/results/markers.json). The drawing is not MuJoCo's rendering
(no lighting, no perspective texture filtering beyond INTER_AREA): a first, optimistic figure.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.vision.test_markers import CAM, RIG, draw, facing  # noqa: E402 - the drawing is the tests' oracle
from vision.markers import MarkerDetector, MarkerSpec, candidates, geodesic_deg, stereo_pose  # noqa: E402


def _degrade(img: np.ndarray, rng) -> np.ndarray:
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    return np.clip(img.astype(float) + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)


def run(size_mm: float, refine: str, n: int, seed: int, tilt_max: float = 45.0) -> dict:
    rng = np.random.default_rng(seed)
    spec = MarkerSpec(size_mm=size_mm, refine=refine)
    det = MarkerDetector(spec)
    rows = {"left": [], "stereo": []}
    found, seconds = 0, 0.0
    for _ in range(n):
        R = facing(rng.uniform(0.0, tilt_max), rng.uniform(0.0, 360.0))
        t = np.array([rng.uniform(-150, 150), rng.uniform(-100, 100), rng.uniform(1100, 2000)])
        il = _degrade(draw(spec, R, t, CAM), rng)
        ir = _degrade(draw(spec, RIG.R @ R, RIG.to_right(t), CAM), rng)
        t0 = time.perf_counter()
        cl, cr = det.corners(il), det.corners(ir)
        p = stereo_pose(cl, cr, RIG, spec)
        seconds += time.perf_counter() - t0
        if cl is None or cr is None:
            continue
        found += 1
        c = candidates(cl, RIG.left, spec)[0]
        rows["left"].append((geodesic_deg(c.R, R), *np.abs(c.t - t)))
        rows["stereo"].append((geodesic_deg(p.R, R), *np.abs(p.t - t)))
    out = {"size_mm": size_mm, "refine": refine, "poses": n, "detected": found / n, "ms_per_pair": 1000 * seconds / n}
    for k, v in rows.items():
        a = np.array(v) if v else np.full((1, 4), np.nan)
        out[k] = {"rot_median_deg": float(np.median(a[:, 0])), "rot_p95_deg": float(np.percentile(a[:, 0], 95)),
                  "rot_max_deg": float(np.max(a[:, 0])), "flips_over_10deg": int(np.sum(a[:, 0] > 10.0)),
                  "trans_median_mm": [float(x) for x in np.median(a[:, 1:], axis=0)]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=60, help="seeded poses per case (default 60)")
    ap.add_argument("--seed", type=int, default=26)
    ap.add_argument("--json", default="benchmarks/results/markers.json")
    args = ap.parse_args(argv)
    cases = [run(s, r, args.poses, args.seed) for s in (150.0, 100.0) for r in ("subpix", "apriltag")]
    print(f"pose target on {platform.machine()}, OpenCV {cv2.__version__}: {args.poses} seeded poses per case, "
          "tilt 0-45 deg, depth 1.1-2.0 m")
    print(f"  {'tag':>6s} {'corners':9s} {'found':>6s} {'ms/pair':>8s} | {'who':6s} {'median':>7s} {'p95':>7s} "
          f"{'max':>7s} {'flips':>5s} {'|dx| |dy| |dz| mm':>20s}")
    for c in cases:
        for who in ("left", "stereo"):
            r = c[who]
            tr = " ".join(f"{x:5.1f}" for x in r["trans_median_mm"])
            print(f"  {c['size_mm']:6.0f} {c['refine']:9s} {100 * c['detected']:5.0f}% {c['ms_per_pair']:8.1f} | "
                  f"{who:6s} {r['rot_median_deg']:7.2f} {r['rot_p95_deg']:7.2f} {r['rot_max_deg']:7.2f} "
                  f"{r['flips_over_10deg']:5d} {tr:>20s}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "cases": cases}, indent=2))
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
