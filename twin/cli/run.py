"""Twin room (cli): `twin run`, `twin producer`, `twin consumer` — the closed loop, and each side alone on the wall clock."""

from __future__ import annotations
from pathlib import Path
from twin.cli.common import networks_of, read_password, scenario_from_args


def cmd_consumer(args) -> int:
    from controller.irc5 import IRC5, EventCode, run_wall
    from controller.programs import check_link, program
    from controller.transport.base import WallOptions
    from controller.transport.files import LinkNames
    from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS

    from controller.transport.files import LinkError
    from controller.transport.watch import LinkWatch

    if getattr(args, "system", None):
        from twin.cli.system import cmd_consumer_system

        return cmd_consumer_system(args)
    if not args.dir:
        from twin.errors import ConfigError

        raise ConfigError("twin consumer needs --dir (the handshake directory), or --system DIR")
    directory = Path(args.dir)
    events = Path(args.events) if args.events else directory / "events.log"
    transport = TRANSPORTS[getattr(args, "transport", DEFAULT_TRANSPORT)]
    name = args.program or transport.default_program(strict=args.strict)
    make = program(name)
    names = LinkNames(buffer=args.buffer)
    taken = {names.semaphore_a: "semaphore A", names.semaphore_b: "semaphore B", names.buffer: "the buffer",
             names.copy: "Copy.txt"}
    if args.feedback in taken:
        raise LinkError(f"--feedback {args.feedback} is also {taken[args.feedback]}: give it a name of its own")
    if args.feedback:
        taken[args.feedback] = "the feedback file"
    if events.parent.resolve() == directory.resolve() and events.name in taken:
        raise LinkError(f"the event log {events.name} would be {taken[events.name]} of the handshake: choose another "
                        "--events or --buffer")
    options = WallOptions(directory=directory, buffer=args.buffer, feedback=args.feedback, poll_s=args.poll_s,
                          socket_port=args.socket_port, sensor=args.egm)
    transport.check(options)
    directory.mkdir(parents=True, exist_ok=True)  # the program's folder (HOME:) and the event log's, made if new
    if transport.watched:
        check_link(make, names, args.feedback)  # a module that would ignore --buffer or --feedback is refused now
    if args.rws:  # the password read and the address checked before anything starts
        from controller.rws.server import DEFAULT_PASSWORD, check_address

        password = read_password(args.rws_password_file) if args.rws_password_file else DEFAULT_PASSWORD
        check_address(args.rws[0], password)
    link = transport.consumer_link(options)
    from controller.irc5.drivers import frames_done
    from controller.kinematics import Kinematics

    kin = Kinematics()
    c = IRC5(kin=kin, q0=kin.robot.home_joints() if args.at_home else None, event_file=events)
    c.networks = networks_of(args)
    until = frames_done(args.max_frames) if args.max_frames else None
    c.tp_echo = lambda s: print(s, flush=True)
    if args.egm:
        c.uc_devices["egmsensor"] = args.egm
    found = link.bootstrap()
    if not transport.watched:
        watch = None
        where = transport.consumer_where(options)
        print(f"emulated IRC5 on {directory}, program {name} {where}, events to {events}; Ctrl-C stops", flush=True)
    else:
        if found not in ("fresh", "resumed"):
            c.events.add(0.0, EventCode.LINK_RECOVERED, "Handshake recovered", found, "warning")
        watch = LinkWatch(link, idle_s=args.idle_s or None, lost_s=args.lost_s or None)
        print(f"emulated IRC5 on {directory} (buffer {args.buffer}, program {name}"
              f"{', feedback ' + args.feedback if args.feedback else ''}), events to {events}; Ctrl-C stops", flush=True)
    rws = None
    record = None
    if getattr(args, "record", None):
        from twin.experiment.wall_record import SAMPLE_S, ConsumerRecord

        record = ConsumerRecord(Path(args.record), c)
        link_watch = watch
        watch = record.watch if link_watch is None else (lambda c_, t: (link_watch(c_, t), record.watch(c_, t)))
    import gc

    gc.collect()  # what is loaded now (the kinematics, the parsed program, the libraries) is kept out of the
    gc.freeze()  # collector's full passes, which otherwise pause the 4 ms EGM cycle by tens of ms on a big heap
    try:
        if args.rws:
            from controller.irc5.drivers import run_wall_served
            from controller.rws.server import RwsController, RwsServer

            from controller.programs import module_program

            def loader(module):  # (text, name) as RWS read it once: the file is not opened again
                prog = module_program([module], name=module[1])
                return lambda: prog(c, link)

            served = RwsController(c, directory, loader)
            rws = RwsServer(served, *args.rws, password=password,
                            max_connections=args.rws_max_connections, timeout_s=args.rws_timeout_s,
                            idle_s=args.rws_idle_s).start()
            who = "Default User / robotics" if password == DEFAULT_PASSWORD else "Default User / the password file's"
            print(f"RWS on http://{rws.host}:{rws.port}/ ({who}; $HOME is {directory})", flush=True)
            run_wall_served(c, lambda: make(c, link), seconds=args.seconds, name=name, served=served, watch=watch,
                            until=until, started=None if record is None else record.started)
        else:
            run_wall(c, make(c, link), seconds=args.seconds, name=name, watch=watch, until=until,
                     started=None if record is None else record.started,
                     **({"watch_period_s": SAMPLE_S} if record is not None else {}))
    except KeyboardInterrupt:
        c.events.add(c.now, EventCode.PROGRAM_STOPPED, "Program stopped", "stopped by the user (Ctrl-C)")
    finally:
        if rws is not None:
            rws.close()
        if record is not None:
            record.close()
            print(f"recorded into {record.dir} (samples.csv, stamps.csv, events.csv, run.rrd)", flush=True)
        gc.unfreeze()  # what was kept from the collector is its again: the libraries' objects are freed at the exit
    print(f"{c.counters['frames']} frame(s), {c.counters['moves']} move(s), "
          f"{c.counters['strtoval_failed']} StrToVal failure(s), {c.counters['frames_skipped']} skipped, "
          f"{c.planner.corner_paths} corner path(s), {c.planner.stop_points} stop point(s)")
    pt = c.crobt()
    p, q = pt.trans, pt.rot
    print(f"robot TCP at {p[0]:.3f}:{p[1]:.3f}:{p[2]:.3f} mm, orient {q[0]:.6f}:{q[1]:.6f}:{q[2]:.6f}:{q[3]:.6f} "
          "(Wobj_camera)")
    for ident, s in sorted((c.egm.sessions if c.egm else {}).items()):
        if s.periods.n:
            print(f"EGM {ident} cycle on the wall clock, {s.periods.line()}")
    sf = c.crobt_shortfall_mm
    print(f"CRobT shortfall {sf[0]:.3f}:{sf[1]:.3f}:{sf[2]:.3f} mm (what CRobT dropped of unfinished moves, summed)")
    for e in c.events.events:
        print(e.line())
    return 1 if c.fault is not None else 0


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


def cmd_run(args) -> int:
    import contextlib

    from twin.errors import TwinError
    from twin.experiment.loop import run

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
        m = run(sc, out, record=not args.no_record, progress=True, stream_to=server.grpc_url if server else None)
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
