"""Twin room (cli): `twin tune` — a sweep of vision and filter settings over closed-loop runs."""

from __future__ import annotations

import json
from pathlib import Path

from twin.cli.common import SECONDS, WIDTH, num


def add_parser(sub) -> None:
    p = sub.add_parser("tune", help="sweep vision and filter settings over closed-loop runs; write the best as a preset")
    p.add_argument("--scenarios", nargs="+", default=["figure-eight", "steps"], help="scenarios (default figure-eight steps)")
    p.add_argument("--seeds", type=num(1, 1000, int), default=1, help="seeds per scenario (default 1)")
    p.add_argument("--space", default=None, help="search space TOML (default: the presets thesis, kalman, kalman-absolute)")
    p.add_argument("--seconds", type=SECONDS, default=20.0, help="simulated seconds per evaluation (default 20)")
    p.add_argument("--width", type=WIDTH, default=1280, help="image width per evaluation, px (default 1280, the "
                   "C270's; 640 is faster and differs from the full rendering by up to 14 %% in tracking error)")
    p.add_argument("--render", choices=("full", "region"), default="region",
                   help="render every frame whole, or only where something moved (exact; default region)")
    p.add_argument("--workers", type=num(1, 256, int), default=2, help="local processes (default 2)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address (tcp://host:8786) instead of the local pool")
    p.add_argument("--out", default="out/tune", help="output folder (default out/tune); an interrupted sweep resumes from it")
    p.set_defaults(func=run)


def run(args) -> int:
    import time

    from twin.studies.tune import (Task, _read_csv, build_scenario, build_settings, config_id, load_space,
                                   pareto_plot, rank, station_of, station_overrides, sweep, throughput, write_best)
    from vision.presets import PRESETS

    out = Path(args.out)
    space = load_space(args.space)
    since = len(_read_csv(out / "timing.csv"))
    t0 = time.perf_counter()
    rows = sweep(space, args.scenarios, args.seeds, out, seconds=args.seconds, width=args.width,
                 scheduler=args.scheduler, workers=args.workers, progress=True, render=args.render)
    pace = throughput(out, time.perf_counter() - t0, args.workers, since)
    ranked = rank(rows)
    pareto_plot(out / "pareto.png", ranked)
    best = write_best(out, ranked, rows)
    print(f"{len(rows)} evaluation(s) of {len(ranked)} configuration(s) on {', '.join(args.scenarios)} "
          f"x {args.seeds} seed(s), {args.seconds:g} s at {args.width} px, rendered by {args.render}")
    print(f"  {'rank':>4}  {'tracking mm':>11}  {'lag s':>5}  {'jitter':>8}  {'drift mm':>8}  {'rejects':>7}  "
          f"{'Hz':>4}  {'faults':>6}  configuration")
    for i, t in enumerate(ranked[:15], start=1):
        print(f"  {i:4d}  {t['score_mm']:11.1f}  {t['lag_s']:5.2f}  {t['jitter_mm_s2']:8.0f}  {t['final_drift_mm']:8.1f}  "
              f"{t['false_rejections']:7.1f}  {t['handshake_hz']:4.1f}  {t['faults']:6d}  {json.dumps(t['config'], sort_keys=True)}")
    default_station = station_of(build_scenario(Task({}, args.scenarios[0], 0, args.seconds, args.width)))
    station_by_id = {r["config_id"]: r.get("station") for r in rows}

    def thesis_station(config) -> bool:  # the thesis's station: the rows' station key (older CSVs: no station keys)
        station = station_by_id.get(config_id(config))
        return station == default_station if station else not station_overrides(config)

    thesis = next((t for t in ranked if build_settings(t["config"]) == PRESETS["thesis"] and thesis_station(t["config"])),
                  None)
    if thesis is not None and ranked[0] is not thesis:
        print(f"  score (mean tracking RMS, a run the controller stopped counts 1000 mm): best {ranked[0]['score_mm']:.1f} "
              f"mm, the thesis (its constants on its station) {thesis['score_mm']:.1f} mm, factor {thesis['score_mm'] / ranked[0]['score_mm']:.2f}")
        for scen in args.scenarios:
            b = [r for r in rows if r["config_id"] == ranked[0]["config_id"] and r["scenario"] == scen]
            t = [r for r in rows if r["config_id"] == thesis["config_id"] and r["scenario"] == scen]
            if b and t:
                fb, ft = b[0]["fault"] or "no fault", t[0]["fault"] or "no fault"
                print(f"    {scen}: tracking RMS {float(b[0]['tracking_rms_mm']):.1f} mm ({fb}) vs thesis "
                      f"{float(t[0]['tracking_rms_mm']):.1f} mm ({ft}): factor "
                      f"{float(t[0]['tracking_rms_mm']) / float(b[0]['tracking_rms_mm']):.2f}")
    if pace.get("runs_per_min"):
        print(f"  this sweep: {pace['runs']} run(s) over {pace['stations']} station(s), {pace['runs_per_min']:.1f} a minute "
              f"({pace['runs_per_min_without_calibration']:.1f} without the calibrations); calibrations made "
              f"{pace['calibrations_made']}, cache hit rate {pace['cache_hit_rate']:.0%}")
    print(f"written to {out}/: evaluations.csv, timing.csv, pareto.png, {best.name} (use: twin run --vision-preset {best})")
    return 0
