"""Twin room (cli): the `twin` command — one parser, one module per command group; the packages' root errors
are caught once and end in one line and a non-zero exit."""

from __future__ import annotations
import argparse
import logging
import signal
import sys
from twin.cli.common import EXIT_ERROR, OneLineParser, add_network_option, add_scene_options, host_port, parse_board, SECONDS, SEED, WIDTH, floats_in, num
from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS, help_text as transport_help
from twin.cli.station import cmd_calibrate, cmd_scene
from twin.cli import producer, rapid, view, vision_replay
from twin.cli.run import cmd_consumer, cmd_run
from twin.cli.studies import cmd_design, cmd_geometry, cmd_tune


def package_version() -> str:
    """The version the package was installed at (its one place is pyproject.toml's ``version``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("irb120-twin")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    from twin.experiment.scenario import REGISTRY
    from vision.presets import PRESETS

    parser = OneLineParser(
        prog="twin",
        description="Digital-twin testbench of the vision-guided ABB IRB 120 (two C270 webcams, file "
        "semaphores, an emulated IRC5).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)")
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}",
                        help="the installed package's version, and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    p = sub.add_parser("scene", help="build the world, write scene.xml and the two camera images, print a summary")
    p.add_argument("--out", default="out/scene", help="output folder (default out/scene)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--ideal-lens", action="store_true", help="no distortion (default: the webcam-like barrel)")
    add_scene_options(p)
    p.set_defaults(func=cmd_scene)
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
    p.add_argument("--serve", action="store_true", help="stream the run live to Rerun's web viewer on 127.0.0.1 (the "
                   "link is printed at the start; after the run it serves on until Ctrl-C)")
    p.add_argument("--port", type=num(1, 65534, int), default=9090,
                   help="with --serve: the viewer page's port; the recording's gRPC takes the next (default 9090)")
    p.set_defaults(func=cmd_run)

    producer.add_parser(sub)
    rapid.add_parser(sub)
    vision_replay.add_parser(sub)
    view.add_parser(sub)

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
    p.set_defaults(func=cmd_geometry)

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
    p.set_defaults(func=cmd_tune)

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
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("calibrate", help="stereo calibration like the thesis's (Bouguet's toolbox) on rendered "
                       "images of the 1 x 1 m board, or on your own image pairs")
    p.add_argument("--out", default="out/calibration", help="output folder (default out/calibration)")
    p.add_argument("--views", type=num(3, 1000, int), default=30, help="board poses to render (default 30, as the thesis)")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the board poses (default 0)")
    p.add_argument("--model", choices=("k1k2", "k1k2p", "full", "thesis"), default="thesis",
                   help="distortion model (default thesis: k1 k2 p1 p2 k3 and the skew estimated, the 3 views with the "
                   "highest error dropped; k1k2p is Bouguet's default)")
    p.add_argument("--renderer", choices=("mujoco", "pyrender"), default="mujoco", help="renderer (default mujoco)")
    p.add_argument("--images", default=None, help="calibrate your own pairs from DIR/left and DIR/right instead")
    p.add_argument("--board", type=parse_board, default=(9, 9),
                   help="inner corners COLSxROWS, or auto to try the common sizes (default 9x9)")
    p.add_argument("--strict", action="store_true", help="with --images: refuse a folder with an unreadable file or a "
                   "pair without the board, instead of skipping it")
    p.add_argument("--min-pairs", type=num(3, 10000, int), default=6, help="with --images: the fewest usable pairs (default 6)")
    p.add_argument("--square", type=num(0, 10000, lo_open=True), default=100.0, help="square size in mm (default 100)")
    add_scene_options(p)
    p.set_defaults(func=cmd_calibrate)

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
    p.set_defaults(func=cmd_consumer)
    return parser


def camera_models(text: str) -> tuple[str, ...]:
    """Catalogue camera names, comma-separated."""
    from twin.station.catalogue import CATALOGUE

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CATALOGUE]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"expected camera models among {', '.join(CATALOGUE)}, got {text!r}")
    return names


def candidate(text: str):
    """``twin design --candidate B:H[:T[:CAMERA]]``."""
    from twin.errors import ConfigError
    from twin.studies.design import parse_candidate

    try:
        return parse_candidate(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: The commands whose --out is a folder (the others' is a file, or they have none).
OUT_FOLDER_COMMANDS = ("scene", "run", "geometry", "tune", "design", "calibrate")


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
    previous = _stop_on_sigterm()
    try:
        if args.command in OUT_FOLDER_COMMANDS:  # an output folder: proven writable before the work
            from twin.experiment.record import check_out_dir

            check_out_dir(args.out)
        return args.func(args)
    except roots as exc:
        print(f"twin {args.command}: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:  # the operating system's errors, once: the file and what went wrong
        print(f"twin {args.command}: {os_error_line(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:  # Ctrl-C where a command has no stop of its own: one line, the shell's code
        print(f"twin {args.command}: interrupted (Ctrl-C or SIGTERM); what was being written may be incomplete", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _stop_on_sigterm():
    """SIGTERM (a service manager's stop, ``kill``) stops a command as Ctrl-C does: its records closed, its
    summary printed. It also stops a command started in the background by a script, whose SIGINT the shell
    ignores. Returns the handler it replaced (None off the main thread, where signals cannot be set)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def os_error_line(exc: OSError) -> str:
    """One line for an operating-system error: what failed, on which file, and what is needed."""
    import errno

    what = exc.strerror or str(exc)
    where = f" {exc.filename}" if exc.filename else ""
    hint = {errno.ENOSPC: "free some space or choose another --out",
            errno.EDQUOT: "free some space or choose another --out",
            errno.EACCES: "a folder this user may write into is needed",
            errno.EPERM: "a folder this user may write into is needed",
            errno.EROFS: "a writable folder is needed",
            errno.ENOTDIR: "a folder is needed there, not a file",
            errno.EEXIST: "a folder is needed there, not a file",
            errno.EISDIR: "a file is needed there, not a folder"}.get(exc.errno, "")
    return f"{what}:{where}" + (f" ({hint})" if hint else "")
