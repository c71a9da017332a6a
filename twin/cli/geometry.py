"""Twin room (cli): `twin geometry` — the geometry study over baselines, arc heights, toe-in angles and cameras."""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.cli.common import SEED, floats_in, num


def add_parser(sub) -> None:
    p = sub.add_parser("geometry", help="the geometry study: coverage, depth resolution, predicted errors, target "
                       "area and capture skew over a grid of baselines, arc heights and toe-in angles")
    p.add_argument("--out", default="out/geometry", help="output folder (default out/geometry)")
    p.add_argument("--baselines", type=floats_in(0, 5000, lo_open=True), default=[30, 50, 70, 100, 150, 200, 300, 400],
                   help="baselines in mm, comma-separated (default 30,...,400)")
    p.add_argument("--heights", type=floats_in(100, 20000), default=[1200, 1500, 2000, 2500, 3000],
                   help="arc heights in mm (default 1200,1500,2000,2500,3000)")
    p.add_argument("--toe-ins", type=floats_in(-45, 45), default=[0, 2.5, 5, 10], help="toe-in angles in deg (default 0,2.5,5,10)")
    p.add_argument("--fov-reading", choices=("diagonal", "horizontal", "both"), default="both",
                   help="reading of the C270's 60 deg (default both)")
    p.add_argument("--cameras", type=camera_models, default=("c270",),
                   help="camera models of the catalogue, comma-separated (c270, c920, stereo-gs60; default c270, the "
                   "thesis's): their optics and capture skew")
    p.add_argument("--sigma-px", type=num(0, 100), default=0.5, help="centroid noise in px (default 0.5)")
    p.add_argument("--tag-sigma-px", type=num(0, 100), default=0.15,
                   help="the pose target's corner noise in px, for tag_orientation.csv (default 0.15)")
    p.add_argument("--speed", type=num(0, 10), default=0.1, help="target speed in m/s for the skew error (default 0.1)")
    p.add_argument("--samples", type=num(1, 10_000_000, int), default=3000, help="points per workspace for coverage (default 3000)")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the samples (default 0)")
    p.add_argument("--min-coverage", type=num(0, 1), default=0.95, help="constraint: reach coverage (default 0.95)")
    p.add_argument("--max-depth-sigma", type=num(0, 1e6, lo_open=True), default=10.0, help="constraint: depth sigma at the floor, mm (default 10)")
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.studies.geometry import Constraints, Geometry, StudySettings, evaluate, grid, heatmaps, run_study, verdict, write_csv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    readings = ("diagonal", "horizontal") if args.fov_reading == "both" else (args.fov_reading,)
    geoms = grid(args.baselines, args.heights, args.toe_ins, readings, args.cameras)
    s = StudySettings(sigma_px=args.sigma_px, speed_m_s=args.speed, coverage_samples=args.samples, seed=args.seed)
    rows = run_study(geoms, s, progress=True)
    write_csv(out / "geometry.csv", rows)
    files = heatmaps(out, rows, toe_in=args.toe_ins[0], reading=readings[0])
    thesis = evaluate(Geometry(), s)
    text = verdict(rows, Constraints(args.min_coverage, args.max_depth_sigma), thesis)
    (out / "verdict.txt").write_text(text + "\n")
    print(text)
    from twin.studies import tag_geometry as tg

    tags = tg.table(Geometry().rig(), sigma_px=args.tag_sigma_px)  # the pose target on the thesis's rig (issue 26)
    tg.write_csv(out / "tag_orientation.csv", tags)
    print(f"\npose target on the thesis's rig (corner noise {args.tag_sigma_px:g} px): predicted rotation error, p95 deg, "
          "tilt 25 deg, two cameras")
    print("  tag mm  " + "".join(f"{d / 1000:>8.1f} m" for d in tg.DEPTHS_MM))
    for size in tg.SIZES_MM:
        cells = [r.p95_deg for r in tags if r.size_mm == size and r.tilt_deg == 25.0 and r.stereo]
        print(f"  {size:>6g}  " + "".join(f"{v:>10.2f}" for v in cells))
    print(f"\nwritten to {out}/: geometry.csv ({len(rows)} geometries), verdict.txt, tag_orientation.csv, "
          + ", ".join(f.name for f in files))
    return 0


def camera_models(text: str) -> tuple[str, ...]:
    """Catalogue camera names, comma-separated."""
    from twin.station.catalogue import CATALOGUE

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CATALOGUE]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"expected camera models among {', '.join(CATALOGUE)}, got {text!r}")
    return names
