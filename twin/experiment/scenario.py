"""Twin room: scenarios — scene, operator, cameras, vision, controller, timing, seed and duration.

A scenario is a frozen value built from a registered name or from a TOML file a user writes; every
setting has the thesis's value as its default. TOML layout (all tables and keys optional)::

    name = "my-run"
    seed = 1
    duration_s = 30.0

    [scene]      # arc_height_mm, baseline_mm, toe_in_deg, station_offset_mm, width_px, fov_reading,
                 # target_diameter_mm, operator_hand, distractors = [[x_mm, y_mm, z_mm, size_mm, shape,
                 # marker, grey, glossy], ...] (from size_mm on optional; or tables with those keys)
    [operator]   # name ("thesis-demo", "figure-eight", "steps", "random-walk" or a CSV path),
                 # speed_scale, tremor_mm
    [cameras]    # lens ("webcam" or "ideal"), renderer ("mujoco" or "pyrender"), brightness, contrast,
                 # response ("uvc" or "midgrey"), noise_sigma, exposure_s, skew_s
    [vision]     # preset (a name or a .toml), calibration ("rendered": the station calibrated and cached, the
                 # default; "truth": the cameras' true parameters; or a .yaml/.mat path)
    [controller] # strict, buffer, dt_lookahead_s, override, feedback, program (a name or a .mod file),
                 # transport (a name of controller.transport.registry: `twin run --help` lists them)
    [timing]     # processing_s, producer_poll_s, consumer_poll_s, metrics_hz
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from pathlib import Path

from controller.transport.registry import DEFAULT as DEFAULT_TRANSPORT, TRANSPORTS
from twin.station.lens import CaptureSettings
from twin.errors import ConfigError, read_toml, unknown_name
from twin.station.operator import OperatorSettings
from twin.station.config import Distractor, SceneConfig
from vision.settings import PipelineSettings


@dataclass(frozen=True)
class VisionSettings:
    preset: "str | PipelineSettings" = "thesis"  # a named preset, a preset file (.toml) or a value
    # "rendered": the station calibrated as the thesis did (twin calibrate's thesis model, cached per station);
    # "truth": the cameras' true parameters (the ideal); or a calibration file (.yaml/.yml/.mat)
    calibration: str = "rendered"

    def __post_init__(self):
        from vision.presets import PRESETS

        cal = self.calibration
        if not isinstance(cal, str) or not (cal in ("rendered", "truth") or cal.lower().endswith((".yaml", ".yml", ".mat"))):
            raise ConfigError(f"vision.calibration must be rendered, truth or a .yaml/.yml/.mat file, got {cal!r}")
        if isinstance(self.preset, PipelineSettings):
            return
        if not isinstance(self.preset, str):
            raise ConfigError(f"vision.preset must be a preset name or a .toml file, got {self.preset!r}")
        if self.preset not in PRESETS and not self.preset.lower().endswith(".toml"):
            raise unknown_name("vision preset", self.preset, list(PRESETS))


@dataclass(frozen=True)
class ControllerSettings:
    strict: bool = False
    buffer: str = "Coordinates.txt"
    dt_lookahead_s: float = 0.1
    override: float = 1.0
    feedback: str | None = None  # absolute-target mode: the robot's position file beside the buffer (off)
    program: str | None = None  # a built-in program or a RAPID module file; None: the thesis's ("thesis-strict" with strict)
    transport: str = DEFAULT_TRANSPORT  # a name of controller.transport.registry.TRANSPORTS (the thesis's files)

    def __post_init__(self):
        from controller.programs import MODULE_SUFFIXES, program_names

        from controller.transport.safedir import is_plain_name

        for key in ("buffer", "feedback"):
            v = getattr(self, key)
            if v is not None and not is_plain_name(v):
                raise ConfigError(f"controller {key} {v!r} is not a plain file name: letters, digits, '_', '-' and "
                                  "'.', inside the handshake folder")
        if self.transport not in TRANSPORTS:
            raise unknown_name("controller transport", str(self.transport), list(TRANSPORTS))
        if self.program is not None and self.program not in program_names() and \
                not str(self.program).lower().endswith(MODULE_SUFFIXES):
            raise unknown_name("controller program", str(self.program), program_names() + ["<file>.mod"])


@dataclass(frozen=True)
class TimingSettings:
    """The simulated cost of what the thesis's PC does. Acquisition timing lives in `CaptureSettings`."""

    processing_s: float = 0.05  # MATLAB's detection + triangulation + filters per pair [assumed: not measured]
    producer_poll_s: float = 0.1  # Communication.m: pause(0.1)
    consumer_poll_s: float = 0.01  # RAPID: WaitTime 0.01
    metrics_hz: float = 50.0
    # of processing_s, the pose target's pose stage (corners, the pair's pose, the rotation filter) [measured:
    # bench_vision's thesis-pose/subpix, 8 ms a pair on the project's 2-core machine; 10 ms kept]
    pose_s: float = 0.01

    def __post_init__(self):
        if not 0.0 <= self.pose_s <= 5.0:
            raise ConfigError(f"timing.pose_s must be in [0, 5] s, got {self.pose_s!r}")
        for name in ("processing_s", "producer_poll_s", "consumer_poll_s"):
            if not 0.0 <= getattr(self, name) <= 5.0:
                raise ConfigError(f"timing.{name} must be in [0, 5] s, got {getattr(self, name)!r}")
        if self.producer_poll_s <= 0 or self.consumer_poll_s <= 0:
            raise ConfigError("timing poll periods must be > 0 s")
        if not 1.0 <= self.metrics_hz <= 1000.0:
            raise ConfigError(f"timing.metrics_hz must be in [1, 1000], got {self.metrics_hz!r}")


LENSES = ("webcam", "ideal")


@dataclass(frozen=True)
class CameraSettings:
    model: str = "c270"  # the camera catalogue's (twin.station.catalogue): its optics and acquisition are the defaults
    lens: str = "webcam"
    renderer: str = "mujoco"
    capture: CaptureSettings = field(default_factory=CaptureSettings)
    # "region": only the window where something moved (twin.world.region, MuJoCo renderer only; equal to the
    # full render, tested); "full": every frame rendered whole
    render: str = "region"

    def __post_init__(self):
        from twin.station.catalogue import camera_model

        camera_model(self.model)  # a name the catalogue has
        if self.lens not in LENSES:
            raise unknown_name("lens", self.lens, LENSES)
        if self.renderer not in ("mujoco", "pyrender"):
            raise unknown_name("renderer", self.renderer, ("mujoco", "pyrender"))
        if self.render not in ("full", "region"):
            raise unknown_name("render mode", self.render, ("full", "region"))


@dataclass(frozen=True)
class Scenario:
    name: str = "thesis-demo"
    scene: SceneConfig = field(default_factory=SceneConfig)
    operator: OperatorSettings = field(default_factory=OperatorSettings)
    cameras: CameraSettings = field(default_factory=CameraSettings)
    vision: VisionSettings = field(default_factory=VisionSettings)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    timing: TimingSettings = field(default_factory=TimingSettings)
    seed: int = 0
    duration_s: float = 30.0

    def __post_init__(self):
        if not 0.1 <= self.duration_s <= 3600.0:
            raise ConfigError(f"duration_s must be in [0.1, 3600] s, got {self.duration_s!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a whole number >= 0, got {self.seed!r}")

    def with_(self, **kw) -> "Scenario":
        return replace(self, **kw)


#: A station where the threshold decides (section 2.8.2.2): a light-grey sheet on the floor, a glossy grey ball
#: whose highlight passes the threshold (and is too small for the area opening), and the operator's hand. With
#: the thesis's brightness 53 / contrast 57 only white passes; with the camera as it comes (the driver's
#: defaults) the sheet and the hand pass too.
GREY_OBJECTS = SceneConfig(operator_hand=True, distractors=(
    Distractor((250.0, 150.0, 1995.0), 600.0, "patch", grey=0.75),
    Distractor((150.0, -250.0, 1600.0), 150.0, "sphere", grey=0.45, glossy=True)))


#: The pose target's station (issue 26): the thesis's, with the AprilTag plate instead of the ball.
TAG_SCENE = SceneConfig(target="tag")
POSE_VISION = VisionSettings(preset="thesis-pose")


def _fast(s: Scenario) -> Scenario:
    return s.with_(operator=replace(s.operator, speed_scale=4.0))


REGISTRY: dict[str, Scenario] = {
    "thesis-demo": Scenario(),
    "figure-eight": Scenario(name="figure-eight", operator=OperatorSettings("figure-eight")),
    "steps": Scenario(name="steps", operator=OperatorSettings("steps")),
    "random-walk": Scenario(name="random-walk", operator=OperatorSettings("random-walk")),
    "distractor": Scenario(name="distractor",
                           scene=SceneConfig(distractors=(Distractor((150.0, -200.0, 1700.0), 120.0),))),
    "grey-objects": Scenario(name="grey-objects", scene=GREY_OBJECTS),
    "grey-objects-defaults": Scenario(name="grey-objects-defaults", scene=GREY_OBJECTS,
                                      cameras=CameraSettings(capture=CaptureSettings.driver_defaults())),
    "fast-operator": Scenario(name="fast-operator", operator=OperatorSettings("figure-eight", speed_scale=4.0)),
    "tremor": Scenario(name="tremor", operator=OperatorSettings("thesis-demo", tremor_mm=1.5)),
    # the pose target (issue 26): the tag's orientation guides the tool's (program thesis-pose)
    "pose-demo": Scenario(name="pose-demo", scene=TAG_SCENE, vision=POSE_VISION,
                          operator=OperatorSettings("thesis-demo", orientation="wobble")),
    "pose-rotate-axes": Scenario(name="pose-rotate-axes", scene=TAG_SCENE, vision=POSE_VISION, duration_s=34.0,
                                 operator=OperatorSettings("hold", orientation="rotate-axes")),
    "pose-face-on": Scenario(name="pose-face-on", scene=TAG_SCENE, vision=POSE_VISION,
                             operator=OperatorSettings("hold", orientation="face-on")),
    "pose-occlusion": Scenario(name="pose-occlusion", scene=SceneConfig(target="tag", occluder=True), vision=POSE_VISION,
                               operator=OperatorSettings("thesis-demo", orientation="wobble", occlusion_s=(12.0, 15.0))),
}


def scenario(name_or_file: str) -> Scenario:
    """A registered scenario by name, or one read from a TOML file."""
    if name_or_file in REGISTRY:
        return REGISTRY[name_or_file]
    if name_or_file.lower().endswith(".toml"):
        return load_toml(name_or_file)
    raise unknown_name("scenario", name_or_file, list(REGISTRY) + ["<file>.toml"])


SECTIONS = ("name", "seed", "duration_s", "scene", "operator", "cameras", "vision", "controller", "timing")


DISTRACTOR_FIELDS = ("x_mm", "y_mm", "z_mm", "size_mm", "shape", "marker", "grey", "glossy")


def _distractor(x, where: str) -> Distractor:
    """A distractor from ``[x_mm, y_mm, z_mm, size_mm, shape, marker, grey, glossy]`` (from size_mm on
    optional) or from a table with those keys."""
    if isinstance(x, dict):
        extra = set(x) - set(DISTRACTOR_FIELDS)
        if extra or not {"x_mm", "y_mm", "z_mm"} <= set(x):
            raise ConfigError(f"{where} must have x_mm, y_mm, z_mm and optionally {', '.join(DISTRACTOR_FIELDS[3:])}"
                              f"{'; unknown ' + ', '.join(sorted(extra)) if extra else ''}")
        x = [x[k] for k in DISTRACTOR_FIELDS[:3]] + [x.get(k, d) for k, d in zip(DISTRACTOR_FIELDS[3:], (
            120.0, "sphere", False, 1.0, False))]
    if not isinstance(x, (list, tuple)) or not 3 <= len(x) <= len(DISTRACTOR_FIELDS):
        raise ConfigError(f"{where} must be [{', '.join(DISTRACTOR_FIELDS)}] (from size_mm on optional), got {x!r}")
    try:
        return Distractor(tuple(float(v) for v in x[:3]), *x[3:])
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}; expected [{', '.join(DISTRACTOR_FIELDS)}]") from exc


def _scene_table(sc: dict, where: str, model: str = "c270") -> dict:
    """The file's [scene] (``width_px`` and ``fov_reading`` stand for the optics, the camera model's by default;
    distractors are lists)."""
    from twin.station.catalogue import camera_model

    if not isinstance(sc, dict):
        raise ConfigError(f"{where}: scene must be a table [scene], got {type(sc).__name__}")
    sc = dict(sc)
    base = camera_model(model).optics
    fov = sc.pop("fov_reading", base.fov_reading)
    if not isinstance(fov, str):
        raise ConfigError(f"{where} [scene]: fov_reading must be a string in quotes, got {fov!r}")
    optics = dataclasses.replace(base, fov_reading=fov)
    if "width_px" in sc:
        w = sc.pop("width_px")
        if not isinstance(w, int) or isinstance(w, bool):
            raise ConfigError(f"{where} [scene]: width_px must be an integer (pixels), got {w!r}")
        optics = optics.at_width(w)
    if "distractors" in sc:
        sc["distractors"] = tuple(_distractor(x, f"{where} [scene] distractors[{i}]")
                                  for i, x in enumerate(sc["distractors"]))
    return {**sc, "optics": optics}


def from_dict(d: dict, where: str = "scenario") -> Scenario:
    """A scenario from a TOML document (see the module docstring), through `vision.config.from_dict`."""
    from vision.config import from_dict as onto, unknown_keys_message

    if not isinstance(d, dict):
        raise ConfigError(f"{where} must be a table")
    extra = set(d) - set(SECTIONS)
    if extra:
        raise ConfigError(unknown_keys_message(extra, SECTIONS, where))
    d = dict(d)
    for section in ("scene", "operator", "cameras", "vision", "controller", "timing"):
        if section in d and not isinstance(d[section], dict):
            raise ConfigError(f"{where}: {section} must be a table [{section}], got {type(d[section]).__name__}")
    model = d["cameras"].get("model", "c270") if isinstance(d.get("cameras"), dict) else "c270"
    if not isinstance(model, str):
        raise ConfigError(f"{where} [cameras]: model must be a camera's name in quotes, got {model!r}")
    from twin.station.catalogue import camera_model, with_model

    camera_model(model)  # one line naming the catalogue's cameras
    modelled = with_model(Scenario(), model)  # the model's optics and acquisition: what the file's keys change
    if "scene" in d or model != "c270":
        scene = _scene_table(d.pop("scene", {}), where, model)
        optics = scene.pop("optics")
        d["scene"] = onto(SceneConfig, scene, f"{where} [scene]", SceneConfig(optics=optics), ConfigError)
    if "cameras" in d:
        cams = dict(d.pop("cameras"))
        cap_keys = {f.name for f in dataclasses.fields(CaptureSettings)}
        own = {"model", "lens", "renderer", "render"}
        extra = set(cams) - cap_keys - own
        if extra:
            raise ConfigError(unknown_keys_message(extra, cap_keys | own, f"{where} [cameras]"))
        capture = {k: cams.pop(k) for k in list(cams) if k in cap_keys}
        d["cameras"] = onto(CameraSettings, {**cams, "capture": capture}, f"{where} [cameras]", modelled.cameras,
                            ConfigError)
    d.setdefault("name", "custom")
    return onto(Scenario, d, where, None, ConfigError)


def to_dict(s: Scenario) -> dict:
    """The scenario as the TOML document `from_dict` reads (every setting written out)."""
    from vision.config import to_dict as plain

    out = plain(s)
    scene = out["scene"]
    optics = scene.pop("optics")
    scene["width_px"], scene["fov_reading"] = optics["width_px"], optics["fov_reading"]
    scene["distractors"] = [[*d.pos_camL_mm, d.size_mm, d.shape, d.marker, d.grey, d.glossy] for d in s.scene.distractors]
    if not scene["distractors"]:
        del scene["distractors"]
    cams = out["cameras"]
    cams.update(cams.pop("capture"))
    if not isinstance(s.vision.preset, str):
        raise ConfigError("a scenario whose preset is a value, not a name or file, is not written as TOML")
    return out


def save_toml(s: Scenario, path: Path | str, comment: str = "") -> None:
    from vision.config import dumps_toml

    Path(path).write_text(dumps_toml(to_dict(s), comment))


def load_toml(path: Path | str) -> Scenario:
    """A scenario file; a preset, calibration or operator file it names is taken relative to the file's folder
    (unless the path is absolute, or names a file from the current folder)."""
    p = Path(path)
    data = read_toml(p, "scenario file")
    for table, key, suffixes in (("vision", "preset", (".toml",)), ("vision", "calibration", (".yaml", ".yml", ".mat")),
                                 ("operator", "name", (".csv",)), ("controller", "program", (".mod", ".sys", ".prg"))):
        v = data.get(table, {}).get(key) if isinstance(data.get(table), dict) else None
        if isinstance(v, str) and v.lower().endswith(suffixes) and not Path(v).is_absolute() and not Path(v).exists():
            data[table] = {**data[table], key: str(p.parent / v)}
            v = data[table][key]
        if isinstance(v, str) and v.lower().endswith(suffixes) and not Path(v).is_file():
            raise ConfigError(f"{p}: [{table}] {key} names {v}, which is not a file (paths are taken relative to "
                              "the scenario's folder)")
    try:
        return from_dict(data, str(p))
    except TypeError as exc:
        raise ConfigError(f"{p}: {exc}") from exc
