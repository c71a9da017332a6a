"""Twin room (cli): `twin consumer` — the emulated IRC5 on the wall clock, against a folder, a socket or an EGM sensor
(or a controller built from a system folder: `twin.cli.system`)."""

from __future__ import annotations

from pathlib import Path

from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS, help_text as transport_help
from twin.cli.common import SECONDS, add_network_option, host_port, networks_of, num, read_password


def add_parser(sub) -> None:
    p = sub.add_parser("consumer", help="run the emulated IRC5 (the thesis's RAPID program) on the wall clock "
                       "against a handshake directory, a socket or an EGM sensor")
    p.add_argument("--dir", default=None, help="the handshake directory (semaphores and buffer); with --system, the "
                   "folder of the controller's RAMDISK/, TEMP/ and events.log (default out/system)")
    p.add_argument("--system", default=None, metavar="DIR",
                   help="a controller built from a system folder (SYS.cfg, EIO.cfg and the modules in HOME/ or beside "
                   "them), its tasks started by an RWS client (or at once without --rws): the handshake options do "
                   "not apply")
    p.add_argument("--start", action="store_true", help="with --system --rws: start the NORMAL tasks at once (cycle "
                   "forever) instead of waiting for a client's start")
    p.add_argument("--buffer", default="Coordinates.txt",
                   help="buffer file name (default Coordinates.txt, the RAPID program's; the MATLAB writes Coordenadas.txt)")
    p.add_argument("--strict", action="store_true", help="the strict program: validate frames, skip bad ones")
    p.add_argument("--program", default=None, help="a built-in program (twin rapid list) or a RAPID module file "
                   ".mod/.sys (default thesis; thesis-strict with --strict)")
    p.add_argument("--feedback", default=None, help="report the robot's position in this file beside the buffer, "
                   "for a producer in the absolute-target mode (default: none, the thesis's protocol)")
    p.add_argument("--poll-s", type=num(0, 10, lo_open=True), default=0.01, help="the program's WaitTime while polling semaphoreA (default 0.01)")
    p.add_argument("--rws", type=host_port, default=None, metavar="HOST:PORT",
                   help="serve Robot Web Services on this address (e.g. 127.0.0.1:8080; port 0 picks one); an address "
                   "other than the loopback needs --rws-password-file")
    p.add_argument("--rws-password-file", default=None, metavar="FILE",
                   help="the RWS password of Default User, the first line of FILE (default: ABB's public default, "
                   "robotics, accepted on the loopback only)")
    p.add_argument("--rws-timeout-s", type=num(0, 3600, lo_open=True), default=10.0,
                   help="an RWS client has this long to send a whole request, and every read or write this long "
                   "(default 10)")
    p.add_argument("--rws-idle-s", type=num(0, 86400, lo_open=True), default=60.0,
                   help="an RWS connection kept alive with no request for this long is closed (default 60)")
    p.add_argument("--rws-max-connections", type=num(1, 10000, int), default=128,
                   help="RWS connections at once; at the cap the longest idle one is closed, and with none idle a "
                   "new one is answered 503 (default 128)")
    p.add_argument("--egm", type=host_port, default=None, metavar="HOST:PORT",
                   help="the EGM sensor (the UDP unicast device EGMSensor of the egm-joint, egm-pose and egm-pathcorr "
                   "programs)")
    p.add_argument("--transport", choices=list(TRANSPORTS), default=DEFAULT_TRANSPORT,
                   help=f"how frames reach the program — {transport_help()} (default {DEFAULT_TRANSPORT}; the folder is "
                   "--dir, the socket's port --socket-port, EGM's sensor --egm)")
    p.add_argument("--socket-port", type=num(1, 65535, int), default=1025,
                   help="with --transport socket: the port the module's SocketBind listens on, on the loopback "
                   "(default 1025, thesis-socket's)")
    add_network_option(p)
    p.add_argument("--seconds", type=SECONDS, default=None, help="stop after S seconds (default: run until stopped)")
    p.add_argument("--max-frames", type=num(1, 1e9, int), default=None,
                   help="stop once N frames are taken and the robot is at rest after their moves (event 90025; "
                   "default: run until stopped); with --seconds, whichever comes first")
    p.add_argument("--at-home", action="store_true",
                   help="start with the robot at the home keyframe (the thesis's pHome) instead of robot.toml's "
                   "start joints, so the program's first MoveL pHome takes no time")
    p.add_argument("--events", default=None, help="event log file (default DIR/events.log)")
    p.add_argument("--record", default=None, metavar="DIR",
                   help="record the session's controller side into DIR/consumer (the TCP and joints at 50 Hz, the "
                   "frames' stamps, the events, run.rrd; Unix times): with twin producer --record DIR, twin view DIR "
                   "shows both sides together")
    p.add_argument("--idle-s", type=num(0, 1e6), default=10.0,
                   help="an event when no frame has come for this long, again at each doubling (default 10; 0: never)")
    p.add_argument("--lost-s", type=num(0, 1e6), default=5.0,
                   help="the lost-semaphore rule: neither semaphore for this long and semaphoreB is re-created "
                   "(default 5; 0: never; on NFS, above the mount's attribute-cache time)")
    p.set_defaults(func=run)


def run(args) -> int:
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
