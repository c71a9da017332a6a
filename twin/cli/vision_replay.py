"""Twin room (cli): `twin vision` — the vision pipeline alone over recorded stereo frames, one CSV row per frame.

What a user runs on frames recorded from real webcams; with the ``thesis`` preset the rows are the thesis's
MATLAB, frame by frame (`vision.replay`); with ``thesis-pose`` (and ``--tag-size-mm`` as printed) a tag's pose per
pair and the six-field frame.
"""

from __future__ import annotations

from twin.cli.common import num

from pathlib import Path


def run(args) -> int:
    from vision.calibration import load_stereo
    from vision.presets import resolve
    from vision.replay import replay, write_csv
    from vision.sources import FolderSource

    source = FolderSource(args.images)
    rig = load_stereo(args.calibration)
    from twin.cli.common import with_tag

    rows = replay(source, rig, with_tag(resolve(args.preset), args), period_s=args.period_s)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(out, rows)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["state"]] = counts.get(r["state"], 0) + 1
    sent = sum(1 for r in rows if r["sent_x_mm"] != "")
    if rows and "pose_state" in rows[0]:
        seen = sum(1 for r in rows if r["pose_state"] != "lost")
        print(f"pose target: the tag seen in {seen} of {len(rows)} pair(s)")
    print(f"{len(rows)} frame(s) of {args.images} with preset {args.preset}: {sent} frame(s) sent")
    for state, n in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"  {state:<34} {n}")
    print(f"written to {out}")
    return 0


def add_parser(sub) -> None:
    from vision.presets import PRESETS

    p = sub.add_parser("vision", help="run the vision pipeline over recorded stereo frames and write one CSV row per "
                       "frame (state, centroids, triangulated point, vector sent, VabsOld)")
    p.add_argument("--images", required=True, help="folder with left/ and right/ image pairs, read in name order")
    p.add_argument("--calibration", required=True, help="the stereo calibration: OpenCV YAML or Bouguet .mat")
    p.add_argument("--preset", default="thesis",
                   help=f"a named preset ({', '.join(PRESETS)}) or a preset TOML (default thesis)")
    p.add_argument("--period-s", type=num(0, 3600, lo_open=True), default=0.2,
                   help="time between frames, for the presets that compensate the capture skew (default 0.2)")
    from twin.cli.common import add_tag_options

    add_tag_options(p)
    p.add_argument("--out", default="out/vision/frames.csv", help="the CSV to write (default out/vision/frames.csv)")
    p.set_defaults(func=run)
