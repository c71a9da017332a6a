"""Benchmark: the pose target's accuracy and cost on this rig's optics (issue 26) — an AprilTag drawn by its exact
homography into two C270-like images (1386 px focal length, 1280 x 960, 70 mm baseline; a slight blur and
sensor noise, seeded), at seeded poses: tilt 0-45 deg, depth 1.1-2.0 m, 150 mm and 100 mm tags. Per camera alone
and for the stereo pair: the rotation error as the geodesic angle (median, p95, max), the translation error per
axis (median of |error|), flips (over 10 deg), the detection rate, and the time per pair by corner refinement.

Prints a table and writes JSON (default benchmarks/results/markers.json). ``--source drawn`` (the default) is the
homography drawing (no lighting, no perspective texture filtering beyond INTER_AREA): a first, optimistic figure;
``--source rendered`` renders the tag plate in the MuJoCo station (`twin.world.scene`, the C270 image formation with
the thesis's camera settings and noise, ideal lenses, no mounting error, the cameras' true calibration), at depths
1.1-1.85 m: the floor is 2.0 m below the cameras, and a tilted plate held lower would be in it.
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


class Drawn:
    depth_mm = (1100.0, 2000.0)

    def __init__(self, size_mm: float, family: str = "apriltag_36h11"):
        self.rig = RIG

    def pair(self, spec, R, t, rng):
        return (_degrade(draw(spec, R, t, CAM), rng), _degrade(draw(spec, RIG.R @ R, RIG.to_right(t), CAM), rng))

    def close(self):
        pass


class Rendered:
    """The tag plate in the MuJoCo station, rendered as the twin's cameras form images."""

    depth_mm = (1100.0, 1850.0)

    def __init__(self, size_mm: float, family: str = "apriltag_36h11"):
        from twin.station.config import SceneConfig, TagTarget
        from twin.station.lens import LensModel
        from twin.station.mounting import MountingErrors
        from twin.world.cameras import C270Rig
        from twin.world.scene import Scene

        tag = TagTarget(family=family, size_mm=size_mm, margin_mm=20.0)
        self.scene = Scene.build(SceneConfig(target="tag", tag=tag, mounting=MountingErrors.none()))
        self.cams = C270Rig(self.scene, lenses={n: LensModel.ideal() for n in ("cam_left", "cam_right")},
                            rng=np.random.default_rng(0))
        self.rig = self.cams.true_rig("mm")
        self.t = 0.0

    def pair(self, spec, R, t, rng):
        self.scene.set_target_pose(np.asarray(t) / 1000.0, R)
        self.t += 1.0
        return self.cams.image("cam_left", self.t), self.cams.image("cam_right", self.t + 0.071)

    def close(self):
        self.cams.close()


def run(size_mm: float, refine: str, n: int, seed: int, tilt_max: float = 45.0, source=Drawn,
        family: str = "apriltag_36h11") -> dict:
    rng = np.random.default_rng(seed)
    spec = MarkerSpec(family=family, size_mm=size_mm, refine=refine)
    det = MarkerDetector(spec)
    rows = {"left": [], "stereo": []}
    found, seconds = 0, 0.0
    src = source(size_mm) if family == "apriltag_36h11" else source(size_mm, family)
    rig = src.rig
    tilts = []
    for _ in range(n):
        tilt = rng.uniform(0.0, tilt_max)
        R = facing(tilt, rng.uniform(0.0, 360.0))
        t = np.array([rng.uniform(-150, 150), rng.uniform(-100, 100), rng.uniform(*src.depth_mm)])
        il, ir = src.pair(spec, R, t, rng)
        t0 = time.perf_counter()
        cl, cr = det.corners(il), det.corners(ir)
        p = stereo_pose(cl, cr, rig, spec)
        seconds += time.perf_counter() - t0
        if cl is None or cr is None:
            continue
        found += 1
        tilts.append(tilt)
        c = candidates(cl, rig.left, spec)[0]
        rows["left"].append((geodesic_deg(c.R, R), *np.abs(c.t - t)))
        rows["stereo"].append((geodesic_deg(p.R, R), *np.abs(p.t - t)))
    src.close()
    out = {"family": family, "size_mm": size_mm, "refine": refine, "poses": n, "detected": found / n, "ms_per_pair": 1000 * seconds / n,
           "depth_mm": list(src.depth_mm)}
    for k, v in rows.items():
        a = np.array(v) if v else np.full((1, 4), np.nan)
        out[k] = {"rot_median_deg": float(np.median(a[:, 0])), "rot_p95_deg": float(np.percentile(a[:, 0], 95)),
                  "rot_max_deg": float(np.max(a[:, 0])), "flips_over_10deg": int(np.sum(a[:, 0] > 10.0)),
                  # where the goal (p95 < 1 deg) fails: near face-on; the tilted plate's figure apart
                  "rot_p95_tilt10_deg": float(np.percentile(a[np.array(tilts) >= 10.0, 0], 95))
                  if v and np.any(np.array(tilts) >= 10.0) else float("nan"),
                  "trans_median_mm": [float(x) for x in np.median(a[:, 1:], axis=0)]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=60, help="seeded poses per case (default 60)")
    ap.add_argument("--seed", type=int, default=26)
    ap.add_argument("--json", default=None, help="default benchmarks/results/markers[-rendered].json")
    ap.add_argument("--source", choices=("drawn", "rendered"), default="drawn",
                    help="tags drawn by their homography (default) or rendered in the MuJoCo station")
    ap.add_argument("--refinements", nargs="+", default=["subpix", "apriltag"], help="corner refinements")
    ap.add_argument("--charuco", action="store_true", help="also a ChArUco board, 5 x 5 squares of 50 mm (5x5_100)")
    args = ap.parse_args(argv)
    source = Drawn if args.source == "drawn" else Rendered
    cases = [run(s, r, args.poses, args.seed, source=source) for s in (150.0, 100.0) for r in args.refinements]
    if args.charuco:
        cases.append(run(250.0, "subpix", args.poses, args.seed, source=source, family="charuco_5x5_100"))
    lo, hi = source.depth_mm
    print(f"pose target ({args.source}) on {platform.machine()}, OpenCV {cv2.__version__}: {args.poses} seeded poses "
          f"per case, tilt 0-45 deg, depth {lo / 1000:.2f}-{hi / 1000:.2f} m")
    print(f"  {'tag':>6s} {'corners':9s} {'found':>6s} {'ms/pair':>8s} | {'who':6s} {'median':>7s} {'p95':>7s} "
          f"{'max':>7s} {'flips':>5s} {'p95>=10':>7s} {'|dx| |dy| |dz| mm':>20s}")
    for c in cases:
        for who in ("left", "stereo"):
            r = c[who]
            tr = " ".join(f"{x:5.1f}" for x in r["trans_median_mm"])
            print(f"  {c['size_mm']:6.0f}{'b' if c['family'].startswith('charuco') else ' '}{c['refine']:9s} {100 * c['detected']:5.0f}% {c['ms_per_pair']:8.1f} | "
                  f"{who:6s} {r['rot_median_deg']:7.2f} {r['rot_p95_deg']:7.2f} {r['rot_max_deg']:7.2f} "
                  f"{r['flips_over_10deg']:5d} {r['rot_p95_tilt10_deg']:7.2f} {tr:>20s}")
    out = Path(args.json or f"benchmarks/results/markers{'-rendered' if args.source == 'rendered' else ''}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "source": args.source, "cases": cases}, indent=2))
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
