"""Twin room (cli): what the commands share — scene options, scenario overrides, argument types."""

from __future__ import annotations
import argparse
import math
from pathlib import Path

from twin.errors import ConfigError


EXIT_ERROR = 2


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line (what was wrong, what is accepted, where the help is)."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"{self.prog}: {message} (see {self.prog} --help)\n")


def add_scene_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scene (defaults: the thesis's station)")
    g.add_argument("--arc-height-mm", type=FINITE, default=2000.0, help="camera height above the floor (default 2000)")
    g.add_argument("--baseline-mm", type=FINITE, default=70.0, help="distance between the cameras (default 70)")
    g.add_argument("--toe-in-deg", type=FINITE, default=0.0, help="each camera turned toward the other (default 0)")
    g.add_argument(
        "--station-offset-mm",
        type=num(-20000, 20000),
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=(-2500.0, 0.0, 0.0),
        help="where the station stands relative to Wobj_camera; 0 0 0 puts the arc over the robot "
        "(default -2500 0 0, beside the cell)",
    )
    g.add_argument("--width", type=WIDTH, default=1280, help="image width in px; the field of view is kept (default 1280)")
    g.add_argument(
        "--fov-reading",
        choices=("diagonal", "horizontal"),
        default="diagonal",
        help="how the C270's 60 deg field of view is read (default diagonal, Logitech's reading)",
    )
    g.add_argument("--target-mm", type=FINITE, default=120.0, help="target ball diameter (default 120)")
    g.add_argument(
        "--distractor",
        type=num(-20000, 20000),
        nargs=4,
        action="append",
        default=[],
        metavar=("X", "Y", "Z", "SIZE"),
        help="a white sphere at X Y Z mm in the left-camera frame, SIZE mm across (repeatable)",
    )


def scene_config_from_args(args):
    from twin.station.optics import C270Optics
    from twin.station.config import Distractor, SceneConfig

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


def parse_board(text: str) -> "tuple[int, int] | str":
    if text.strip().lower() == "auto":
        return "auto"
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--board must be COLSxROWS inner corners, e.g. 9x9; got {text!r}") from None
    if cols < 3 or rows < 3:
        raise argparse.ArgumentTypeError(f"--board needs at least 3x3 inner corners, got {text!r}")
    return cols, rows


def scenario_from_args(args):
    from dataclasses import replace

    from twin.station.operator import OperatorSettings
    from twin.experiment.scenario import scenario

    sc = scenario(args.scenario)
    if args.operator:
        sc = sc.with_(operator=OperatorSettings(args.operator, sc.operator.speed_scale, sc.operator.tremor_mm))
    if args.seconds is not None:
        sc = sc.with_(duration_s=args.seconds)
    if args.seed is not None:
        sc = sc.with_(seed=args.seed)
    if args.renderer:
        sc = sc.with_(cameras=replace(sc.cameras, renderer=args.renderer))
    if getattr(args, "render", None):
        sc = sc.with_(cameras=replace(sc.cameras, render=args.render))
    if args.width:
        sc = sc.with_(scene=replace(sc.scene, optics=sc.scene.optics.at_width(args.width)))
    if getattr(args, "program", None):
        sc = sc.with_(controller=replace(sc.controller, program=args.program))
    if getattr(args, "transport", None):
        sc = sc.with_(controller=replace(sc.controller, transport=args.transport))
    if args.vision_preset:
        from twin.experiment.scenario import VisionSettings

        sc = sc.with_(vision=VisionSettings(args.vision_preset, sc.vision.calibration))
    if getattr(args, "calibration", None):
        sc = sc.with_(vision=replace(sc.vision, calibration=args.calibration))
    from vision.presets import resolve

    resolve(sc.vision.preset)  # a preset file read and checked now, before any calibration or rendering
    return sc


def num(lo=None, hi=None, kind=float, lo_open: bool = False):
    """An argparse type: a finite number of ``kind`` (an int is written without a point) within [lo, hi]
    (``lo_open``: lo itself excluded). The message says what is accepted."""
    what = "an integer" if kind is int else "a number"
    bounds = ([f"{'>' if lo_open else '>='} {lo:g}"] if lo is not None else []) + ([f"<= {hi:g}"] if hi is not None else [])
    rng = "".join(" " + b for b in [" and ".join(bounds)] if b)

    def parse(text: str):
        try:
            v = int(text) if kind is int else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}{rng}, got {text!r}") from None
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_open else v < lo)) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"expected {what}{rng}, got {text!r}")
        return v

    parse.__name__ = kind.__name__
    return parse


def floats_in(lo=None, hi=None, lo_open: bool = False):
    """An argparse type: comma-separated finite numbers within [lo, hi], at least one."""
    one = num(lo, hi, float, lo_open)

    def parse(text: str):
        parts = [v for v in text.split(",") if v.strip()]
        if not parts:
            raise argparse.ArgumentTypeError(f"expected comma-separated numbers (at least one), got {text!r}")
        try:
            return [one(v.strip()) for v in parts]
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"in {text!r}: {exc}") from None

    parse.__name__ = "numbers"
    return parse


FINITE = num()  # a finite number; the range is the configuration's to check (one message for CLI and TOML)
SECONDS = num(0, 1e6, lo_open=True)
SEED = num(0, 2**32 - 1, int)
WIDTH = num(64, 4096, int)


def add_tag_options(p: argparse.ArgumentParser) -> None:
    """The printed tag of a pose target (a preset with a pose, e.g. thesis-pose): family, id and size."""
    from vision.markers import BOARDS, FAMILIES

    g = p.add_argument_group("pose target (with a pose preset such as thesis-pose)")
    g.add_argument("--tag-family", default=None, choices=sorted(FAMILIES) + sorted(BOARDS),
                   help="the marker family printed on the plate: an AprilTag or ArUco dictionary, or a ChArUco board "
                   "(charuco_*: --tag-size-mm is then the board's side) (default the preset's, apriltag_36h11)")
    g.add_argument("--tag-id", type=num(0, 100000, int), default=None, help="the tag's id (default the preset's, 0)")
    g.add_argument("--tag-size-mm", type=num(1, 2000), default=None,
                   help="the black square's side as printed, mm (default the preset's, 150)")


def with_tag(settings, args):
    """The pipeline settings with the printed tag the options give; a one-line error without a pose preset."""
    from dataclasses import replace

    from twin.errors import ConfigError
    from vision.markers import MarkerError

    given = {k: v for k, v in (("family", args.tag_family), ("tag_id", args.tag_id), ("size_mm", args.tag_size_mm))
             if v is not None}
    if not given:
        return settings
    if settings.pose is None:
        raise ConfigError("--tag-family, --tag-id and --tag-size-mm describe a pose target: choose a pose preset "
                          "(--vision-preset thesis-pose, or a preset file with [pose])")
    try:
        marker = replace(settings.pose.marker, **given)
    except MarkerError as exc:
        raise ConfigError(str(exc)) from None
    return replace(settings, pose=replace(settings.pose, marker=marker))


def cidr(text: str) -> str:
    """``--network CIDR``: an IPv4 network (``192.168.125.0/24``, ``0.0.0.0/0`` for every address)."""
    import ipaddress

    try:
        return str(ipaddress.IPv4Network(text, strict=False))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an IPv4 network such as 192.168.125.0/24, got {text[:40]!r}") from None


def add_network_option(p) -> None:
    p.add_argument("--network", type=cidr, action="append", default=None, metavar="CIDR",
                   help="a network the modules' sockets may bind and connect in, besides the loopback (repeat for "
                   "more; 0.0.0.0/0: every address, and SocketBind 0.0.0.0 on every interface); default: the "
                   "loopback only")


def networks_of(args) -> tuple:
    """The controller's network policy from ``--network``: the loopback and what the user added."""
    from controller.irc5.controller import LOOPBACK_NETWORKS

    return LOOPBACK_NETWORKS + tuple(getattr(args, "network", None) or ())


def host_port(text: str) -> tuple[str, int]:
    """``HOST:PORT`` for an address option."""
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT (e.g. 127.0.0.1:6510), got {text!r}")
    return host, int(port)


def read_password(path: str) -> str:
    """The first line of a password file (`ConfigError` naming the file when it is missing, empty or huge)."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(4097)
    except OSError as exc:
        raise ConfigError(f"--rws-password-file {path}: {exc.strerror}") from None
    line = raw.decode("utf-8", "replace").splitlines()[0].strip() if raw.strip() else ""
    if not line or len(raw) > 4096:
        raise ConfigError(f"--rws-password-file {path}: expected one line holding the password (1 to 4096 bytes)")
    return line
