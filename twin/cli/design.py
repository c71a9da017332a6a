"""Twin room (cli): `twin design` — the rig chosen in the closed loop."""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.cli.common import SECONDS, WIDTH, num


def add_parser(sub) -> None:
    p = sub.add_parser("design", help="the rig chosen in the closed loop: the geometry study's candidates run on the "
                       "scenarios that matter, the static prediction beside the loop's measurement, a verdict")
    p.add_argument("--candidate", action="append", type=candidate, default=None, metavar="B:H[:T[:CAMERA]]",
                   help="a rig: baseline mm, arc height mm, toe-in deg, a catalogue camera (repeatable; default the "
                   "thesis's, the static verdict's nearest and five others: see twin.studies.design.CANDIDATES)")
    p.add_argument("--scenarios", nargs="+", default=["thesis-demo", "steps", "figure-eight", "fast-operator"],
                   help="scenarios (default thesis-demo steps figure-eight fast-operator)")
    p.add_argument("--builds", type=num(1, 1000, int), default=2, help="each rig built this many times: its cameras' "
                   "mounting errors drawn with seeds 0, 1, ... (default 2; 0 is the default station's), each build "
                   "calibrated as the thesis did")
    p.add_argument("--presets", nargs="+", default=["thesis", "subpixel"],
                   help="the vision's presets, each on every rig (default thesis subpixel: the thesis's software, and "
                   "whole sub-pixel blobs matched on the epipolar line)")
    p.add_argument("--seconds", type=SECONDS, default=20.0, help="simulated seconds per run (default 20)")
    p.add_argument("--width", type=WIDTH, default=None, help="every camera at this width, px (default: each model's "
                   "own, the C270's 1280)")
    p.add_argument("--render", choices=("full", "region"), default="region",
                   help="render every frame whole, or only where something moved (exact; default region)")
    p.add_argument("--workers", type=num(1, 256, int), default=2, help="local processes (default 2)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address (tcp://host:8786) instead of the local pool")
    p.add_argument("--sigma-px", type=num(0, 100), default=0.5, help="the static model's centroid noise in px (default 0.5)")
    p.add_argument("--out", default="out/design", help="output folder (default out/design); an interrupted run resumes from it")
    p.set_defaults(func=run)


def run(args) -> int:
    import time

    from twin.studies.design import CANDIDATES, plots, run_design, table, verdict
    from twin.studies.geometry import StudySettings
    from twin.studies.tune import _read_csv, throughput
    from vision.presets import PRESETS

    for name in args.presets:
        if name not in PRESETS:
            from twin.errors import unknown_name

            raise unknown_name("preset", name, PRESETS)
    out = Path(args.out)
    candidates = tuple(args.candidate) if args.candidate else CANDIDATES
    since = len(_read_csv(out / "timing.csv"))
    t0 = time.perf_counter()
    outs, rows = run_design(candidates, args.scenarios, args.builds, out, presets=tuple(args.presets), seconds=args.seconds,
                            width=args.width, scheduler=args.scheduler, workers=args.workers, progress=True,
                            render=args.render, s=StudySettings(sigma_px=args.sigma_px))
    pace = throughput(out, time.perf_counter() - t0, args.workers, since)
    files = plots(out, outs)
    text = table(outs) + "\n\n" + verdict(outs, args.sigma_px)
    (out / "verdict.txt").write_text(text + "\n")
    print(f"{len(rows)} closed-loop run(s): {len(candidates)} rig(s) x {', '.join(args.scenarios)} x {args.builds} build(s), "
          f"{args.seconds:g} s each, the vision's preset(s) {', '.join(args.presets)}")
    print(text)
    if pace.get("runs_per_min"):
        print(f"this sweep: {pace['runs']} run(s) over {pace['stations']} station(s), {pace['runs_per_min']:.1f} a minute "
              f"({pace['runs_per_min_without_calibration']:.1f} without the calibrations); calibrations made "
              f"{pace['calibrations_made']}, cache hit rate {pace['cache_hit_rate']:.0%}")
    print(f"written to {out}/: design.csv, design.json, verdict.txt, evaluations.csv, timing.csv, "
          + ", ".join(f.name for f in files))
    return 0


def candidate(text: str):
    """``twin design --candidate B:H[:T[:CAMERA]]``."""
    from twin.errors import ConfigError
    from twin.studies.design import parse_candidate

    try:
        return parse_candidate(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
