"""Twin room (cli): `twin run` — the closed loop in simulated time, its summary and its files."""

from __future__ import annotations

from pathlib import Path

from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS, help_text as transport_help
from twin.cli.common import SECONDS, SEED, WIDTH, num, scenario_from_args


def add_parser(sub) -> None:
    from twin.experiment.scenario import REGISTRY
    from vision.presets import PRESETS

    p = sub.add_parser("run", help="the closed loop: operator, cameras, vision, files, emulated IRC5, MuJoCo")
    p.add_argument("--scenario", default="thesis-demo", help=f"a registered scenario ({', '.join(REGISTRY)}) or a "
                   "TOML file (default thesis-demo)")
    p.add_argument("--operator", default=None, help="override the operator: a registered motion or a CSV of t_s,x_mm,y_mm,z_mm")
    p.add_argument("--seconds", type=SECONDS, default=None, help="simulated seconds (default: the scenario's, 30)")
    p.add_argument("--seed", type=SEED, default=None, help="seed (default: the scenario's, 0)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default=None, help="renderer (default mujoco)")
    p.add_argument("--render", choices=("full", "region"), default=None,
                   help="render every frame whole, or only where something moved (exact; default: the scenario's, region)")
    p.add_argument("--width", type=WIDTH, default=None, help="image width in px, field of view kept (default 1280)")
    p.add_argument("--vision-preset", default=None, help=f"a named preset ({', '.join(PRESETS)}) or a preset TOML "
                   "written by `twin tune` (default: the scenario's, thesis)")
    p.add_argument("--program", default=None, help="the controller's program: a built-in (twin rapid list) or a RAPID "
                   "module file .mod/.sys (default: the scenario's, thesis; thesis-socket with --transport socket)")
    p.add_argument("--transport", choices=list(TRANSPORTS), default=None,
                   help=f"how frames reach the controller — {transport_help()} (default: the scenario's, "
                   f"{DEFAULT_TRANSPORT})")
    p.add_argument("--calibration", default=None, help="the vision's rig: rendered (the station calibrated as the thesis "
                   "did, cached), truth (the ideal) or a .yaml/.mat file (default: the scenario's, rendered)")
    p.add_argument("--out", default="out/run", help="output folder (default out/run)")
    p.add_argument("--view", action="store_true", help="open the Rerun viewer on run.rrd where one can run")
    p.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    p.add_argument("--one-thread", action="store_true", help="render and run the vision on the simulation's thread "
                   "(default with --render region: on a thread of the rig's own, beside it; the same run, bit for bit)")
    p.add_argument("--serve", action="store_true", help="stream the run live to Rerun's web viewer on 127.0.0.1 (the "
                   "link is printed at the start; after the run it serves on until Ctrl-C)")
    p.add_argument("--port", type=num(1, 65534, int), default=9090,
                   help="with --serve: the viewer page's port; the recording's gRPC takes the next (default 9090)")
    p.set_defaults(func=run)


def print_summary(m: dict) -> None:
    tr = m.get("tracking_mm") or {}
    tri = m.get("triangulation_error_mm") or {}
    fr = m["frames"]
    f = lambda v, fmt="{:.1f}": "-" if v is None else fmt.format(v)  # noqa: E731
    rows = [
        ("scenario", f"{m['scenario']} (seed {m['seed']}, {m['duration_s']:g} s simulated)"),
        *([] if "station" not in m else [("camera mounting", m["station"]["mounting"]),
                                         ("calibration", m["station"]["calibration"])]),
        ("movement starts", f(m.get("movement_start_s"), "{:.2f} s")),
        ("tracking error", f"RMS {f(tr.get('rms'))} mm, p95 {f(tr.get('p95'))} mm, max {f(tr.get('max'))} mm"),
        ("  per axis RMS", "-" if not tr else " / ".join(f"{v:.1f}" for v in tr["per_axis_rms"]) + " mm (X / Y / Z)"),
        ("  lag", f"{f(tr.get('lag_s'), '{:.2f}')} s (RMS at that lag {f(tr.get('rms_at_lag'))} mm)"),
        ("final drift", "-" if m.get("final_drift_mm") is None else
         " / ".join(f"{v:.1f}" for v in m["final_drift_mm"]) + f" mm (|d| {m['final_drift_norm_mm']:.1f} mm)"),
        ("triangulation error", "-" if not tri else "RMS " + " / ".join(f"{v:.1f}" for v in tri["rms"])
         + " mm, mean " + " / ".join(f"{v:.1f}" for v in tri["mean"]) + " mm"),
        *([] if not (tri or {}).get("split") else [
            (f"  from {label}", "RMS " + " / ".join(f"{v:.1f}" for v in tri["split"][key]["rms"]) + " mm")
            for key, label in (("calibration", "calibration"), ("centroid", "centroids"), ("skew", "capture skew"),
                               ("mounting", "camera mounting"))
            if key in tri["split"]]),
        ("vision states", ", ".join(f"{k} {v}" for k, v in m["vision"]["states"].items())),
        ("step limiter", f"{m['vision']['step_limited']} of {m['vision']['cycles']} cycles"),
        ("frames", f"sent {fr['sent']}, received {fr['received']}, lost {fr['lost']}, read twice {fr['read_twice']}, "
                   f"{fr['rate_hz']:.2f} Hz"),
        ("motion", f"{m['motion']['moves']} moves, {m['motion']['corner_paths']} corner paths, "
                   f"{m['motion']['stop_points']} stop points"),
        ("path length", f"robot {m['path_length_mm']['robot']:.0f} mm, target {m['path_length_mm']['target']:.0f} mm"),
        ("events", ", ".join(f"{k}: {v}" for k, v in m["events"].items())),
    ]
    lat = m.get("latency")
    if lat:
        longest = max(lat["intervals_ms"].items(), key=lambda kv: kv[1]["median"])
        rows.append(("latency", f"left exposure to move end {lat['total_ms']['median']:.0f} ms median, p95 "
                                f"{lat['total_ms']['p95']:.0f} ms, over {lat['frames']} frames; longest stage "
                                f"{longest[0]} ({longest[1]['median']:.0f} ms)"))
    if m.get("controller_fault"):
        rows.append(("controller stopped", f"{m['controller_fault']['name']} at {m['controller_fault']['program_pointer']}"))
    if "timing" in m:
        rows.append(("real-time factor", f"{m['timing']['real_time_factor']:.2f} (simulated s per wall s)"))
        cap = m["timing"].get("capture") or {}
        if cap.get("render") == "region":
            rows.append(("region rendering", f"{cap.get('region', 0)} windows, {cap.get('full', 0)} full frames, "
                                             f"{cap.get('fallback', 0)} fallbacks (both cameras)"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")


def run(args) -> int:
    import contextlib

    from twin.errors import TwinError
    from twin.experiment.loop import run as run_loop

    if args.serve and args.no_record:
        raise TwinError("--serve streams the recording, which --no-record turns off: give one of them")
    sc = scenario_from_args(args)
    out = Path(args.out)
    with contextlib.ExitStack() as stack:
        server = None
        if args.serve:
            from twin.cli.view import ViewerServer

            server = stack.enter_context(ViewerServer(args.port))
            print(f"streaming live to {server.url}", flush=True)
        print(f"running {sc.name}: {sc.duration_s:g} s simulated, {sc.scene.optics.width_px}x{sc.scene.optics.height_px}, "
              f"renderer {sc.cameras.renderer}, vision preset {sc.vision.preset}, seed {sc.seed}", flush=True)
        if sc.vision.calibration == "rendered":
            from twin.cache import cache_dir
            from twin.studies.calibration import station_calibration, station_key

            key = station_key(sc.scene, sc.cameras.lens, sc.cameras.capture)
            if not (cache_dir() / "calibration" / key / "stereo.yaml").is_file():
                print("calibrating this station first (rendered board, the thesis's model; once per station, cached "
                      f"in {cache_dir()})", flush=True)
            station_calibration(sc.scene, sc.cameras.lens, sc.cameras.capture, progress=True)
        m = run_loop(sc, out, record=not args.no_record, progress=True, stream_to=server.grpc_url if server else None,
                     background=False if args.one_thread else None)
        print_summary(m)
        print(f"written to {out}/: metrics.json, timing.json, events.log, samples.csv, latency.csv, plots/*.png"
              + ("" if args.no_record else ", run.rrd"))
        if server is not None:
            print(f"the run is over; still serving it at {server.url}", flush=True)
            print("  Ctrl-C stops the server", flush=True)
            server.wait()
            print("stopped", flush=True)
    if args.view and not args.no_record:
        import shutil
        import subprocess

        viewer = shutil.which("rerun")
        if viewer:
            subprocess.Popen([viewer, str(out / "run.rrd")])
        else:
            print("no Rerun viewer here: open run.rrd with `rerun run.rrd` on a machine with a display")
    return 0
