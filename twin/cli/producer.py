"""Twin room (cli): `twin producer` — the one producer actor (`vision.producer`) on the wall clock, against a
handshake directory, a controller's socket (``--transport socket --controller HOST:PORT``: the client of the
``thesis-socket`` module, reconnecting when it drops the connection) or its EGM (``--transport egm --listen
HOST:PORT``: the sensor of the ``egm-pose`` module, `controller.transport.egm.EgmSensorStream`), the counterpart of
`twin consumer`.

Images come from the rendered C270 rig (the scenario's operator moving the target in real time), from a
folder of recorded pairs (``--images DIR``: ``DIR/left/*``, ``DIR/right/*``, in name order) or from two
webcams (``--webcams L R``). The pipeline gets the same settings as in `twin run`: the preset at the image
width, the calibration (``--calibration`` or the scenario's), the capture timing (left, 71 ms, right, 71 ms,
processing) and, in the absolute-target mode, the robot's feedback file beside the buffer.
"""

from __future__ import annotations

import csv
import logging
from pathlib import Path

import numpy as np

from controller.transport.base import WallOptions
from controller.transport.egm import EGM_PORT
from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS, help_text as transport_help
from twin.cli.common import SECONDS, WIDTH, num

log = logging.getLogger(__name__)


def vision_rig(calibration: str, scene_cfg, lens: str, capture=None):
    """The stereo rig the vision program uses: a calibration file, the station's truth (no rendering), or the
    station's rendered calibration ("rendered", cached)."""
    if calibration == "rendered":
        from twin.studies.calibration import station_calibration

        return station_calibration(scene_cfg, lens, capture)[0]
    if calibration != "truth":
        from vision.calibration import load_stereo

        return load_stereo(calibration)
    from twin.station.config import CAMERA_NAMES
    from twin.station.lens import LensModel
    from twin.station.truth import lens_camera, stereo_truth

    lenses = [LensModel.webcam(n) if lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES]
    return stereo_truth(scene_cfg, *(lens_camera(scene_cfg.optics, m) for m in lenses), "mm")


def home_mm(scene_cfg) -> np.ndarray:
    """Where the thesis's program starts the robot, in Wobj_camera (mm): the home keyframe through the
    kinematics, as the simulated loop computes it."""
    from controller.kinematics import Kinematics

    robot = scene_cfg.robot()
    kin = Kinematics(robot)
    return np.array(scene_cfg.wobj_camera().from_base(kin.forward(robot.home_joints())).trans)


def wall_options(args, **more) -> WallOptions:
    """The producer's options as its transport reads them (`controller.transport.base.WallOptions`)."""
    return WallOptions(directory=Path(args.dir) if args.dir else None, buffer=args.buffer, feedback=args.feedback,
                       controller=args.controller, listen=args.listen, timeout_s=args.timeout_s or None,
                       on_event=lambda text: print(f"producer: {text}", flush=True), **more)


def run(args) -> int:
    transport = TRANSPORTS[args.transport]
    transport.check_producer(wall_options(args))  # the directory, the buffer's name, the options it takes: before any work
    early = transport.open_early(wall_options(args))  # before the priority is lowered (EGM's 4 ms cycle)
    try:
        if args.nice:
            be_nice(args.nice)
        return _run_producer(args, transport, early)
    finally:
        if early is not None:
            early.close()


def _run_producer(args, transport, early) -> int:
    from controller.transport.files import WallClock
    from twin.cli.common import scenario_from_args
    from twin.errors import ConfigError
    from vision.pipeline import VisualServoing
    from vision.presets import at_width, resolve
    from vision.producer import ProducerActor, ProducerTiming, run_on_clock
    from vision.sources import FolderSource, PairCapture

    sc = scenario_from_args(args)
    if args.images and args.webcams:
        raise ConfigError("--images and --webcams are two sources: give one")
    seconds = args.seconds if args.seconds is not None else (None if (args.images or args.webcams) else sc.duration_s)
    calibration = args.calibration or sc.vision.calibration
    timing = ProducerTiming(skew_s=sc.cameras.capture.skew_s,
                            processing_s=sc.timing.processing_s if args.processing_s is None else args.processing_s)
    cams = None
    if args.images:
        source = FolderSource(args.images)
        capture = PairCapture(source)
        width = source.image_size()[0]
    elif args.webcams:
        from vision.sources import WebcamCapture, WebcamMode, device

        w, h = args.webcam_size
        capture = WebcamCapture(*(device(d) for d in args.webcams),
                                WebcamMode(w, h, args.brightness, args.contrast))
        for line in capture.report:
            print(f"producer: {line}", flush=True)
        width = capture.size["left"][0]
    else:
        from twin.station.config import CAMERA_NAMES
        from twin.station.lens import LensModel
        from twin.station.operator import Operator
        from twin.world.cameras import C270Rig, RigCapture
        from twin.world.physics import World
        from twin.world.scene import Scene

        scene = Scene.build(sc.scene)
        q_home = scene.q_home
        operator = Operator(sc.operator, sc.seed)
        world = World(scene, operator, reference=lambda t: q_home)  # the robot holds home
        lenses = {n: LensModel.webcam(n) if sc.cameras.lens == "webcam" else LensModel.ideal() for n in CAMERA_NAMES}
        cams = C270Rig(scene, lenses=lenses, settings=sc.cameras.capture, renderer=sc.cameras.renderer,
                       rng=np.random.default_rng(sc.seed), render=sc.cameras.render)
        capture = RigCapture(cams, world)
        width = sc.scene.optics.width_px
    from twin.cli.common import with_tag

    settings = with_tag(at_width(resolve(sc.vision.preset), width), args)
    rig = cams.true_rig("mm") if cams is not None and calibration == "truth" else vision_rig(
        calibration, sc.scene, sc.cameras.lens, sc.cameras.capture)
    if args.webcams:
        capture.check_size(rig.left.image_size)
    clock = WallClock()
    sink, where, feedback = transport.producer_sink(
        wall_options(args, poll_s=sc.timing.producer_poll_s, digits=settings.frame_digits, absolute=settings.absolute),
        early)
    rows = []
    record = None
    if args.record:
        from twin.experiment.wall_record import ProducerRecord

        record = ProducerRecord(Path(args.record), truth=operator.p_mm if cams is not None else None)

    def on_cycle(c):
        name = capture.names[c.k] if isinstance(capture, PairCapture) else f"{c.t_left:.3f}"
        rows.append((c.k, name, c.decision.state.value, "" if c.text is None else c.text.strip()))
        if record is not None:
            record.cycle(c)

    actor = ProducerActor(capture, VisualServoing(rig, settings), sink, timing, home_mm=home_mm(sc.scene),
                          on_cycle=on_cycle)
    print(f"producer: {'images ' + args.images if args.images else 'webcams' if args.webcams else 'scenario ' + sc.name}, "
          f"preset {sc.vision.preset if isinstance(sc.vision.preset, str) else 'custom'}, calibration {calibration}"
          f"{', feedback ' + feedback if feedback else ''}; frames to {where}", flush=True)
    try:
        transport.wait_ready(sink, args.timeout_s or None)
        started = None if record is None else record.started
        run_on_clock(actor, clock, seconds, until=(lambda: sink.sent >= args.max_frames) if args.max_frames else None,
                     started=started)
    except KeyboardInterrupt:
        print("stopped by the user (Ctrl-C)")
    finally:
        if cams is not None:
            cams.close()
        if hasattr(sink, "close"):
            sink.close()
        if args.webcams:
            capture.close()
            print(capture.summary())
        if record is not None:
            record.close()
            print(f"recorded into {record.dir} (frames.csv, run.rrd)")
    if args.frames:
        with open(args.frames, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["cycle", "frame", "state", "sent"])
            w.writerows(rows)
    print(f"{actor.cycles} cycle(s), {sink.sent} frame(s) sent" + transport.summary(sink)
          + (f"; frames written to {args.frames}" if args.frames else ""))
    return 0


def size_wh(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels."""
    import argparse

    w, sep, h = text.lower().partition("x")
    if not sep or not (w.isdigit() and h.isdigit()) or not (16 <= int(w) <= 20000 and 16 <= int(h) <= 20000):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels (e.g. 1280x960), got {text!r}")
    return int(w), int(h)


def setting(text: str) -> float | None:
    """A driver setting: a number, or ``driver`` (None) to leave the driver's value."""
    import argparse

    if text == "driver":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'driver', got {text!r}") from None


def be_nice(n: int) -> None:
    """Lower this process's priority by ``n`` (the rendering's and OpenCV's threads, made later, inherit it): on one
    machine with the emulated controller, the vision gives way to its 4 ms EGM cycle (a real IRC5 is a computer of its
    own). Lowering one's own priority needs no privilege; a refusal is logged, not raised."""
    import os

    try:
        os.nice(n)
    except OSError as exc:
        log.warning("could not lower the producer's priority by %d: %s", n, exc.strerror)


def host_or_port(text: str) -> tuple[str, int | None]:
    """``HOST`` or ``HOST:PORT`` (the port None when not given)."""
    import argparse

    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, ""
    if not host or (port and not (port.isdigit() and 0 < int(port) < 65536)):
        raise argparse.ArgumentTypeError(f"expected HOST or HOST:PORT (e.g. 127.0.0.1:1025), got {text!r}")
    return host, int(port) if port else None


def add_parser(sub) -> None:
    p = sub.add_parser("producer", help="the vision side on the wall clock: rendered cameras, recorded frames or "
                       "webcams, the vision pipeline, frames into a handshake directory")
    p.add_argument("--dir", default=None, help="the handshake directory (the files' transport)")
    from twin.cli.common import host_port

    p.add_argument("--transport", choices=list(TRANSPORTS), default=DEFAULT_TRANSPORT,
                   help=f"how frames reach the controller — {transport_help()} (default {DEFAULT_TRANSPORT})")
    p.add_argument("--controller", type=host_or_port, default=None, metavar="HOST[:PORT]",
                   help="the controller: with --transport socket its address (default 127.0.0.1:1025, thesis-socket's "
                   "port); with egm its host, the only sender whose EgmRobot is taken (default 127.0.0.1); nothing but "
                   "the loopback unless given here")
    p.add_argument("--listen", type=host_port, default=None, metavar="HOST:PORT",
                   help=f"with --transport egm: where the sensor listens, the address of the controller's UDP device "
                   f"EGMSensor (default 127.0.0.1:{EGM_PORT})")
    p.add_argument("--scenario", default="thesis-demo", help="scenario whose operator, scene and vision are used")
    p.add_argument("--seconds", type=SECONDS, default=None,
                   help="stop after S seconds (default: the scenario's; with --images or --webcams, the end of the frames)")
    p.add_argument("--buffer", default="Coordinates.txt", help="buffer file name (default Coordinates.txt)")
    p.add_argument("--width", type=WIDTH, default=None, help="rendered image width in px (default 1280)")
    p.add_argument("--render", choices=("full", "region"), default=None,
                   help="render every frame whole, or only where something moved (exact; default: the scenario's, region)")
    p.add_argument("--images", default=None, help="recorded stereo pairs DIR/left/*, DIR/right/* instead of rendering")
    p.add_argument("--webcams", nargs=2, default=None, metavar=("LEFT", "RIGHT"),
                   help="two webcams instead of rendering: OpenCV device numbers (0 for /dev/video0), video files or "
                   "patterns of numbered images (DIR/left/%%03d.png: a recording played as a camera); read one after "
                   "the other, as the thesis did, each read timed")
    p.add_argument("--webcam-size", type=size_wh, default=(1280, 960), metavar="WxH",
                   help="the size asked of both webcams (default 1280x960, the thesis's)")
    p.add_argument("--brightness", type=setting, default="53",
                   help="the webcams' brightness, in the driver's scale, or 'driver' (default 53, the thesis's)")
    p.add_argument("--contrast", type=setting, default="57",
                   help="the webcams' contrast, in the driver's scale, or 'driver' (default 57, the thesis's)")
    from vision.presets import PRESETS

    p.add_argument("--vision-preset", default=None,
                   help=f"a named preset ({', '.join(PRESETS)}) or a preset TOML (default: the scenario's, thesis)")
    from twin.cli.common import add_tag_options

    add_tag_options(p)
    p.add_argument("--calibration", default=None,
                   help="the rig: rendered (the station calibrated, cached), truth, or OpenCV YAML / Bouguet .mat "
                   "(default: the scenario's, rendered)")
    p.add_argument("--feedback", default=None,
                   help="the robot's position file beside the buffer (default Feedback.txt in the absolute-target mode, else none)")
    p.add_argument("--processing-s", type=num(0, 10), default=None,
                   help="the pipeline's pause per pair, s (default: the scenario's, 0.05)")
    p.add_argument("--timeout-s", type=num(0, 1e6), default=30.0,
                   help="give up when the consumer has not given the turn back (semaphoreB), the socket's controller "
                   "has not answered, or no EgmRobot has come, for this long (default 30; 0: wait for ever)")
    p.add_argument("--nice", type=num(0, 19, int), default=10,
                   help="lower the producer's priority by N (its rendering and vision threads too), so that a controller "
                   "on the same machine keeps its EGM cycle (default 10; 0 leaves it)")
    p.add_argument("--frames", default=None, help="write cycle, frame, state and the sent frame per cycle to this CSV")
    p.add_argument("--record", default=None, metavar="DIR",
                   help="record the session's vision side into DIR/producer (frames.csv, run.rrd, Unix times): with "
                   "twin consumer --record DIR, twin view DIR shows both sides together")
    p.add_argument("--max-frames", type=num(1, 1e9, int), default=None,
                   help="stop once N frames are sent (default: no limit); with --seconds, whichever comes first")
    p.set_defaults(func=run, operator=None, seed=None, renderer=None)
