"""Twin room: the `twin` command line. Catches the packages' root errors once and exits with one line."""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

EXIT_ERROR = 2


def _add_scene_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene (defaults: the thesis's station)")
    g.add_argument("--arc-height-mm", type=float, default=2000.0, help="camera height above the floor (default 2000)")
    g.add_argument("--baseline-mm", type=float, default=70.0, help="distance between the cameras (default 70)")
    g.add_argument("--toe-in-deg", type=float, default=0.0, help="each camera turned toward the other (default 0)")
    g.add_argument(
        "--station-offset-mm",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=(-2500.0, 0.0, 0.0),
        help="where the station stands relative to Wobj_camera; 0 0 0 puts the arc over the robot "
        "(default -2500 0 0, beside the cell)",
    )
    g.add_argument("--width", type=int, default=1280, help="image width in px; the field of view is kept (default 1280)")
    g.add_argument(
        "--fov-reading",
        choices=("diagonal", "horizontal"),
        default="diagonal",
        help="how the C270's 60 deg field of view is read (default diagonal, Logitech's reading)",
    )
    g.add_argument("--target-mm", type=float, default=120.0, help="target ball diameter (default 120)")
    g.add_argument(
        "--distractor",
        type=float,
        nargs=4,
        action="append",
        default=[],
        metavar=("X", "Y", "Z", "SIZE"),
        help="a white sphere at X Y Z mm in the left-camera frame, SIZE mm across (repeatable)",
    )


def scene_config_from_args(args):
    from twin.scene import C270Optics, Distractor, SceneConfig

    optics = C270Optics(fov_reading=args.fov_reading)
    if args.width != optics.width_px:
        optics = optics.at_width(args.width)
    return SceneConfig(
        arc_height_mm=args.arc_height_mm,
        baseline_mm=args.baseline_mm,
        toe_in_deg=args.toe_in_deg,
        station_offset_mm=tuple(args.station_offset_mm),
        optics=optics,
        target_diameter_mm=args.target_mm,
        distractors=tuple(Distractor(tuple(d[:3]), d[3]) for d in args.distractor),
    )


def cmd_scene(args) -> int:
    import cv2

    from twin.cameras import C270Rig, LensModel
    from twin.scene import CAMERA_NAMES, Scene

    cfg = scene_config_from_args(args)
    scene = Scene.build(cfg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.xml").write_text(scene.to_xml())
    threshold = 0.6 * 255
    rows = []
    lenses = {n: LensModel.ideal() if args.ideal_lens else LensModel.webcam(n) for n in CAMERA_NAMES}
    with C270Rig(scene, lenses=lenses, renderer=args.renderer) as rig:
        cv2.imwrite(str(out / "left.png"), rig.image(CAMERA_NAMES[0], 0.0))
        cv2.imwrite(str(out / "right.png"), rig.image(CAMERA_NAMES[1], 0.0))
        start = np.array(cfg.target_start_mm) / 1000.0
        for depth in (1.1, 1.5, 2.0):
            scene.set_target(np.array([0.0, 0.0, depth]))
            area = int(np.count_nonzero(rig.image(CAMERA_NAMES[0], 0.0) > threshold))
            r_px = cfg.optics.f_px * cfg.target_diameter_mm / 2000.0 / depth
            rows.append((depth, area, math.pi * r_px * r_px))
        scene.set_target(start)
        lens = rig.left.bouguet
    o = cfg.optics
    print(f"scene written to {out}/ (scene.xml, left.png, right.png)")
    print(f"  images        {o.width_px} x {o.height_px} px, {o.fov_deg:g} deg field of view read as {o.fov_reading}")
    print(f"  intrinsics    fx = fy = {o.f_px:.2f} px, cc = ({o.cc_px[0]:.1f}, {o.cc_px[1]:.1f}) px, "
          f"pixel pitch {o.pixel_pitch_mm * 1000:.3f} um at {o.focal_mm:g} mm")
    print(f"  left lens     kc = {[round(k, 5) for k in lens.kc]}, cc = ({lens.cc[0]:.1f}, {lens.cc[1]:.1f}) px "
          f"({'ideal' if args.ideal_lens else 'webcam-like barrel'}); renderer {args.renderer}")
    print(f"  baseline      {cfg.baseline_mm:g} mm, toe-in {cfg.toe_in_deg:g} deg")
    print(f"  arc height    {cfg.arc_height_mm:g} mm; station offset {tuple(cfg.station_offset_mm)} mm")
    print(f"  target        {cfg.target_diameter_mm:g} mm ball at {tuple(cfg.target_start_mm)} mm (left camera)")
    print("  target area on the optical axis (pixels above 60 % grey, left C270 image; thesis needs > 4000):")
    print("      depth m    rendered px    predicted px")
    for depth, area, predicted in rows:
        print(f"      {depth:7.2f}    {area:11d}    {predicted:12.0f}")
    return 0


def cmd_consumer(args) -> int:
    from controller.irc5 import IRC5, EventCode, run_wall
    from controller.programs import thesis_main
    from controller.transport.files import LinkNames

    directory = Path(args.dir)
    events = Path(args.events) if args.events else directory / "events.log"
    c = IRC5(directory, names=LinkNames(buffer=args.buffer), strict=args.strict, event_file=events)
    c.bootstrap()
    print(f"emulated IRC5 on {directory} (buffer {args.buffer}, {'strict' if args.strict else 'faithful'} program), "
          f"events to {events}; Ctrl-C stops", flush=True)
    try:
        run_wall(c, thesis_main(c), seconds=args.seconds)
    except KeyboardInterrupt:
        c.events.add(c.now, EventCode.PROGRAM_STOPPED, "Program stopped", "stopped by the user (Ctrl-C)")
    print(f"{c.counters['frames']} frame(s), {c.counters['moves']} move(s), "
          f"{c.counters['strtoval_failed']} StrToVal failure(s), {c.counters['frames_skipped']} skipped, "
          f"{c.planner.corner_paths} corner path(s), {c.planner.stop_points} stop point(s)")
    for e in c.events.events:
        print(e.line())
    return 1 if c.fault is not None else 0


def _parse_board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--board must be COLSxROWS inner corners, e.g. 9x9; got {text!r}") from None
    if cols < 3 or rows < 3:
        raise argparse.ArgumentTypeError(f"--board needs at least 3x3 inner corners, got {text!r}")
    return cols, rows


def cmd_calibrate(args) -> int:
    from twin.calibrate import calibrate_pairs, calibrate_rendered, write_outputs
    from vision.sources import FolderSource

    out = Path(args.out)
    if args.images:
        src = FolderSource(args.images)
        pairs = [(p.left, p.right) for p in src]
        size = (pairs[0][0].shape[1], pairs[0][0].shape[0])
        result = calibrate_pairs(pairs, args.board, args.square, size, args.model, progress=True)
        truth = None
    else:
        cfg = scene_config_from_args(args)
        result, truth = calibrate_rendered(cfg, views=args.views, seed=args.seed, model=args.model,
                                           renderer=args.renderer, progress=True)
    report = write_outputs(out, result, truth)
    print(f"calibration written to {out}/ (stereo.yaml, Calib_Results_stereo.mat, residuals.png, report.json)")
    print(f"  views used     {report['views']}")
    print(f"  RMS            left {report['rms_left_px']:.3f} px, right {report['rms_right_px']:.3f} px, "
          f"stereo {report['rms_stereo_px']:.3f} px")
    print(f"  baseline       {report['baseline_mm']:.3f} mm")
    if truth is not None:
        e = report["errors_vs_truth"]
        print("  error against the ground truth:")
        print(f"      focal length   left {e['fc_left_rel'] * 100:.3f} %, right {e['fc_right_rel'] * 100:.3f} %")
        print(f"      principal pt   left {e['cc_left_px']:.2f} px, right {e['cc_right_px']:.2f} px")
        print(f"      distortion     left {e['kc_left_abs']:.4f}, right {e['kc_right_abs']:.4f} (max |dk|)")
        print(f"      baseline       {e['baseline_mm']:.3f} mm; T {e['T_mm']:.3f} mm; rotation {e['rotation_deg']:.4f} deg")
    return 0


def _scenario_from_args(args):
    from dataclasses import replace

    from twin.operator import OperatorSettings
    from twin.scenario import scenario

    sc = scenario(args.scenario)
    if args.operator:
        sc = sc.with_(operator=OperatorSettings(args.operator, sc.operator.speed_scale, sc.operator.tremor_mm))
    if args.seconds is not None:
        sc = sc.with_(duration_s=args.seconds)
    if args.seed is not None:
        sc = sc.with_(seed=args.seed)
    if args.renderer:
        sc = sc.with_(cameras=replace(sc.cameras, renderer=args.renderer))
    if args.width:
        sc = sc.with_(scene=replace(sc.scene, optics=sc.scene.optics.at_width(args.width)))
    if args.vision_preset:
        from twin.scenario import VisionSettings

        sc = sc.with_(vision=VisionSettings(args.vision_preset, sc.vision.calibration))
    return sc


def print_summary(m: dict) -> None:
    tr = m.get("tracking_mm") or {}
    tri = m.get("triangulation_error_mm") or {}
    fr = m["frames"]
    f = lambda v, fmt="{:.1f}": "-" if v is None else fmt.format(v)  # noqa: E731
    rows = [
        ("scenario", f"{m['scenario']} (seed {m['seed']}, {m['duration_s']:g} s simulated)"),
        ("movement starts", f(m.get("movement_start_s"), "{:.2f} s")),
        ("tracking error", f"RMS {f(tr.get('rms'))} mm, p95 {f(tr.get('p95'))} mm, max {f(tr.get('max'))} mm"),
        ("  per axis RMS", "-" if not tr else " / ".join(f"{v:.1f}" for v in tr["per_axis_rms"]) + " mm (X / Y / Z)"),
        ("  lag", f"{f(tr.get('lag_s'), '{:.2f}')} s (RMS at that lag {f(tr.get('rms_at_lag'))} mm)"),
        ("final drift", "-" if m.get("final_drift_mm") is None else
         " / ".join(f"{v:.1f}" for v in m["final_drift_mm"]) + f" mm (|d| {m['final_drift_norm_mm']:.1f} mm)"),
        ("triangulation error", "-" if not tri else "RMS " + " / ".join(f"{v:.1f}" for v in tri["rms"])
         + " mm, mean " + " / ".join(f"{v:.1f}" for v in tri["mean"]) + " mm"),
        ("vision states", ", ".join(f"{k} {v}" for k, v in m["vision"]["states"].items())),
        ("step limiter", f"{m['vision']['step_limited']} of {m['vision']['cycles']} cycles"),
        ("frames", f"sent {fr['sent']}, received {fr['received']}, lost {fr['lost']}, read twice {fr['read_twice']}, "
                   f"{fr['rate_hz']:.2f} Hz"),
        ("motion", f"{m['motion']['moves']} moves, {m['motion']['corner_paths']} corner paths, "
                   f"{m['motion']['stop_points']} stop points"),
        ("path length", f"robot {m['path_length_mm']['robot']:.0f} mm, target {m['path_length_mm']['target']:.0f} mm"),
        ("events", ", ".join(f"{k}: {v}" for k, v in m["events"].items())),
    ]
    if m.get("controller_fault"):
        rows.append(("controller stopped", f"{m['controller_fault']['name']} at {m['controller_fault']['program_pointer']}"))
    if "timing" in m:
        rows.append(("real-time factor", f"{m['timing']['real_time_factor']:.2f} (simulated s per wall s)"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")


def cmd_run(args) -> int:
    from twin.loop import run

    sc = _scenario_from_args(args)
    out = Path(args.out)
    print(f"running {sc.name}: {sc.duration_s:g} s simulated, {sc.scene.optics.width_px}x{sc.scene.optics.height_px}, "
          f"renderer {sc.cameras.renderer}, vision preset {sc.vision.preset}, seed {sc.seed}", flush=True)
    m = run(sc, out, record=not args.no_record, progress=True)
    print_summary(m)
    print(f"written to {out}/: metrics.json, timing.json, events.log, samples.csv, plots/*.png"
          + ("" if args.no_record else ", run.rrd"))
    if args.view and not args.no_record:
        import shutil
        import subprocess

        viewer = shutil.which("rerun")
        if viewer:
            subprocess.Popen([viewer, str(out / "run.rrd")])
        else:
            print("no Rerun viewer here: open run.rrd with `rerun run.rrd` on a machine with a display")
    return 0


def cmd_producer(args) -> int:
    from twin.producer import run_producer

    return run_producer(args)


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def cmd_geometry(args) -> int:
    from twin.geometry import Constraints, Geometry, StudySettings, evaluate, grid, heatmaps, run_study, verdict, write_csv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    readings = ("diagonal", "horizontal") if args.fov_reading == "both" else (args.fov_reading,)
    geoms = grid(args.baselines, args.heights, args.toe_ins, readings)
    s = StudySettings(sigma_px=args.sigma_px, speed_m_s=args.speed, coverage_samples=args.samples, seed=args.seed)
    rows = run_study(geoms, s, progress=True)
    write_csv(out / "geometry.csv", rows)
    files = heatmaps(out, rows, toe_in=args.toe_ins[0], reading=readings[0])
    thesis = evaluate(Geometry(), s)
    text = verdict(rows, Constraints(args.min_coverage, args.max_depth_sigma), thesis)
    (out / "verdict.txt").write_text(text + "\n")
    print(text)
    print(f"\nwritten to {out}/: geometry.csv ({len(rows)} geometries), verdict.txt, "
          + ", ".join(f.name for f in files))
    return 0


def cmd_tune(args) -> int:
    from twin.tune import load_space, pareto_plot, rank, sweep, write_best

    out = Path(args.out)
    space = load_space(args.space)
    rows = sweep(space, args.scenarios, args.seeds, out, seconds=args.seconds, width=args.width,
                 scheduler=args.scheduler, workers=args.workers, progress=True)
    ranked = rank(rows)
    pareto_plot(out / "pareto.png", ranked)
    best = write_best(out, ranked, rows)
    print(f"{len(rows)} evaluation(s) of {len(ranked)} configuration(s) on {', '.join(args.scenarios)} "
          f"x {args.seeds} seed(s), {args.seconds:g} s at {args.width} px")
    print(f"  {'rank':>4}  {'tracking mm':>11}  {'lag s':>5}  {'jitter':>8}  {'drift mm':>8}  {'rejects':>7}  "
          f"{'Hz':>4}  {'faults':>6}  configuration")
    for i, t in enumerate(ranked[:15], start=1):
        print(f"  {i:4d}  {t['score_mm']:11.1f}  {t['lag_s']:5.2f}  {t['jitter_mm_s2']:8.0f}  {t['final_drift_mm']:8.1f}  "
              f"{t['false_rejections']:7.1f}  {t['handshake_hz']:4.1f}  {t['faults']:6d}  {json.dumps(t['config'], sort_keys=True)}")
    from twin.tune import build_settings
    from vision.pipeline import PRESETS

    thesis = next((t for t in ranked if build_settings(t["config"]) == PRESETS["thesis"]), None)
    if thesis is not None and ranked[0] is not thesis:
        print(f"  score (mean tracking RMS, a run the controller stopped counts 1000 mm): best {ranked[0]['score_mm']:.1f} "
              f"mm, thesis constants {thesis['score_mm']:.1f} mm, factor {thesis['score_mm'] / ranked[0]['score_mm']:.2f}")
        for scen in args.scenarios:
            b = [r for r in rows if r["config_id"] == ranked[0]["config_id"] and r["scenario"] == scen]
            t = [r for r in rows if r["config_id"] == thesis["config_id"] and r["scenario"] == scen]
            if b and t:
                fb, ft = b[0]["fault"] or "no fault", t[0]["fault"] or "no fault"
                print(f"    {scen}: tracking RMS {float(b[0]['tracking_rms_mm']):.1f} mm ({fb}) vs thesis "
                      f"{float(t[0]['tracking_rms_mm']):.1f} mm ({ft}): factor "
                      f"{float(t[0]['tracking_rms_mm']) / float(b[0]['tracking_rms_mm']):.2f}")
    print(f"written to {out}/: evaluations.csv, pareto.png, {best.name} (use: twin run --vision-preset {best})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="twin",
        description="Digital-twin testbench of the vision-guided ABB IRB 120 (two C270 webcams, file "
        "semaphores, an emulated IRC5).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    p = sub.add_parser("scene", help="build the world, write scene.xml and the two camera images, print a summary")
    p.add_argument("--out", default="out/scene", help="output folder (default out/scene)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--ideal-lens", action="store_true", help="no distortion (default: the webcam-like barrel)")
    _add_scene_options(p)
    p.set_defaults(func=cmd_scene)
    p = sub.add_parser("run", help="the closed loop: operator, cameras, vision, files, emulated IRC5, MuJoCo")
    p.add_argument("--scenario", default="thesis-demo", help="a registered scenario (thesis-demo, figure-eight, steps, "
                   "random-walk, distractor, fast-operator, tremor) or a TOML file (default thesis-demo)")
    p.add_argument("--operator", default=None, help="override the operator: a registered motion or a CSV of t_s,x_mm,y_mm,z_mm")
    p.add_argument("--seconds", type=float, default=None, help="simulated seconds (default: the scenario's, 30)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the scenario's, 0)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default=None, help="renderer (default mujoco)")
    p.add_argument("--width", type=int, default=None, help="image width in px, field of view kept (default 1280)")
    p.add_argument("--vision-preset", default=None, help="thesis, subpixel, or a preset TOML written by `twin tune`")
    p.add_argument("--out", default="out/run", help="output folder (default out/run)")
    p.add_argument("--view", action="store_true", help="open the Rerun viewer on run.rrd where one can run")
    p.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("producer", help="the vision side on the wall clock: rendered cameras, the thesis's pipeline, "
                       "frames into a handshake directory")
    p.add_argument("--dir", required=True, help="the handshake directory")
    p.add_argument("--scenario", default="thesis-demo", help="scenario whose operator, scene and vision are used")
    p.add_argument("--seconds", type=float, default=None, help="stop after S seconds (default: the scenario's)")
    p.add_argument("--buffer", default="Coordinates.txt", help="buffer file name (default Coordinates.txt)")
    p.add_argument("--width", type=int, default=None, help="image width in px (default 1280)")
    p.set_defaults(func=cmd_producer)

    p = sub.add_parser("geometry", help="the geometry study: coverage, depth resolution, predicted errors, target "
                       "area and capture skew over a grid of baselines, arc heights and toe-in angles")
    p.add_argument("--out", default="out/geometry", help="output folder (default out/geometry)")
    p.add_argument("--baselines", type=_floats, default=[30, 50, 70, 100, 150, 200, 300, 400],
                   help="baselines in mm, comma-separated (default 30,...,400)")
    p.add_argument("--heights", type=_floats, default=[1200, 1500, 2000, 2500, 3000],
                   help="arc heights in mm (default 1200,1500,2000,2500,3000)")
    p.add_argument("--toe-ins", type=_floats, default=[0, 2.5, 5, 10], help="toe-in angles in deg (default 0,2.5,5,10)")
    p.add_argument("--fov-reading", choices=("diagonal", "horizontal", "both"), default="both",
                   help="reading of the C270's 60 deg (default both)")
    p.add_argument("--sigma-px", type=float, default=0.5, help="centroid noise in px (default 0.5)")
    p.add_argument("--speed", type=float, default=0.1, help="target speed in m/s for the skew error (default 0.1)")
    p.add_argument("--samples", type=int, default=3000, help="points per workspace for coverage (default 3000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples (default 0)")
    p.add_argument("--min-coverage", type=float, default=0.95, help="constraint: reach coverage (default 0.95)")
    p.add_argument("--max-depth-sigma", type=float, default=10.0, help="constraint: depth sigma at the floor, mm (default 10)")
    p.set_defaults(func=cmd_geometry)

    p = sub.add_parser("tune", help="sweep vision and filter settings over closed-loop runs; write the best as a preset")
    p.add_argument("--scenarios", nargs="+", default=["figure-eight", "steps"], help="scenarios (default figure-eight steps)")
    p.add_argument("--seeds", type=int, default=1, help="seeds per scenario (default 1)")
    p.add_argument("--space", default=None, help="search space TOML (default: the presets thesis, kalman, kalman-absolute)")
    p.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per evaluation (default 20)")
    p.add_argument("--width", type=int, default=640, help="image width per evaluation, px (default 640)")
    p.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address (tcp://host:8786) instead of the local pool")
    p.add_argument("--out", default="out/tune", help="output folder (default out/tune); an interrupted sweep resumes from it")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("calibrate", help="stereo calibration like the thesis's (Bouguet's toolbox) on rendered "
                       "images of the 1 x 1 m board, or on your own image pairs")
    p.add_argument("--out", default="out/calibration", help="output folder (default out/calibration)")
    p.add_argument("--views", type=int, default=28, help="board poses to render (default 28)")
    p.add_argument("--seed", type=int, default=0, help="seed of the board poses (default 0)")
    p.add_argument("--model", choices=("k1k2", "k1k2p", "full"), default="k1k2p",
                   help="distortion model (default k1k2p: radial k1 k2 and tangential, Bouguet's default)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--images", default=None, help="calibrate your own pairs from DIR/left and DIR/right instead")
    p.add_argument("--board", type=_parse_board, default=(9, 9), help="inner corners COLSxROWS (default 9x9)")
    p.add_argument("--square", type=float, default=100.0, help="square size in mm (default 100)")
    _add_scene_options(p)
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("consumer", help="run the emulated IRC5 (the thesis's RAPID program) on the wall clock "
                       "against a handshake directory")
    p.add_argument("--dir", required=True, help="the handshake directory (semaphores and buffer)")
    p.add_argument("--buffer", default="Coordinates.txt",
                   help="buffer file name (default Coordinates.txt, the RAPID program's; the MATLAB writes Coordenadas.txt)")
    p.add_argument("--strict", action="store_true", help="the strict program: validate frames, skip bad ones")
    p.add_argument("--seconds", type=float, default=None, help="stop after S seconds (default: run until stopped)")
    p.add_argument("--events", default=None, help="event log file (default DIR/events.log)")
    p.set_defaults(func=cmd_consumer)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    from controller.errors import ControllerError
    from twin.errors import TwinError

    roots: tuple[type[Exception], ...] = (ControllerError, TwinError)
    try:
        from vision.errors import VisionError

        roots += (VisionError,)
    except ImportError:
        pass
    try:
        return args.func(args)
    except roots as exc:
        print(f"twin {args.command}: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
