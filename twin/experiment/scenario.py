"""Twin room: scenarios — scene, operator, cameras, vision, controller, timing, seed and duration.

A scenario is a frozen value built from a registered name or from a TOML file a user writes; every
setting has the thesis's value as its default. TOML layout (all tables and keys optional)::

    name = "my-run"
    seed = 1
    duration_s = 30.0

    [scene]      # arc_height_mm, baseline_mm, toe_in_deg, station_offset_mm, width_px, fov_reading,
                 # target_diameter_mm, distractors = [[x_mm, y_mm, z_mm, size_mm], ...]
    [operator]   # name ("thesis-demo", "figure-eight", "steps", "random-walk" or a CSV path),
                 # speed_scale, tremor_mm
    [cameras]    # lens ("webcam" or "ideal"), renderer ("mujoco" or "pyrender"), brightness, contrast,
                 # noise_sigma, exposure_s, skew_s
    [vision]     # preset ("thesis", "subpixel"), calibration ("truth" or a .yaml/.mat path)
    [controller] # strict, buffer, dt_lookahead_s, override
    [timing]     # processing_s, producer_poll_s, consumer_poll_s, metrics_hz
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from pathlib import Path

from typing import TYPE_CHECKING

from twin.station.lens import CaptureSettings
from twin.errors import ConfigError, read_toml, unknown_name
from twin.station.operator import OperatorSettings
from twin.station.optics import C270Optics
from twin.station.config import Distractor, SceneConfig

if TYPE_CHECKING:
    from vision.pipeline import PipelineSettings


@dataclass(frozen=True)
class VisionSettings:
    preset: "str | PipelineSettings" = "thesis"  # a named preset, a preset file (.toml) or a value
    calibration: str = "truth"  # the rendered cameras' true parameters, or a calibration file

    def __post_init__(self):
        from vision.pipeline import PipelineSettings
        from vision.presets import PRESETS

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
    program: str | None = None  # a built-in RAPID program; None: the thesis's ("thesis-strict" with strict)

    def __post_init__(self):
        from controller.programs import PROGRAMS

        if self.program is not None and self.program not in PROGRAMS:
            raise unknown_name("controller program", str(self.program), PROGRAMS)


@dataclass(frozen=True)
class TimingSettings:
    """The simulated cost of what the thesis's PC does. Acquisition timing lives in `CaptureSettings`."""

    processing_s: float = 0.05  # MATLAB's detection + triangulation + filters per pair [assumed: not measured]
    producer_poll_s: float = 0.1  # Communication.m: pause(0.1)
    consumer_poll_s: float = 0.01  # RAPID: WaitTime 0.01
    metrics_hz: float = 50.0

    def __post_init__(self):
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
    lens: str = "webcam"
    renderer: str = "mujoco"
    capture: CaptureSettings = field(default_factory=CaptureSettings)

    def __post_init__(self):
        if self.lens not in LENSES:
            raise unknown_name("lens", self.lens, LENSES)
        if self.renderer not in ("mujoco", "pyrender"):
            raise unknown_name("renderer", self.renderer, ("mujoco", "pyrender"))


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


def _fast(s: Scenario) -> Scenario:
    return s.with_(operator=replace(s.operator, speed_scale=4.0))


REGISTRY: dict[str, Scenario] = {
    "thesis-demo": Scenario(),
    "figure-eight": Scenario(name="figure-eight", operator=OperatorSettings("figure-eight")),
    "steps": Scenario(name="steps", operator=OperatorSettings("steps")),
    "random-walk": Scenario(name="random-walk", operator=OperatorSettings("random-walk")),
    "distractor": Scenario(name="distractor",
                           scene=SceneConfig(distractors=(Distractor((150.0, -200.0, 1700.0), 120.0),))),
    "fast-operator": Scenario(name="fast-operator", operator=OperatorSettings("figure-eight", speed_scale=4.0)),
    "tremor": Scenario(name="tremor", operator=OperatorSettings("thesis-demo", tremor_mm=1.5)),
}


def scenario(name_or_file: str) -> Scenario:
    """A registered scenario by name, or one read from a TOML file."""
    if name_or_file in REGISTRY:
        return REGISTRY[name_or_file]
    if name_or_file.lower().endswith(".toml"):
        return load_toml(name_or_file)
    raise unknown_name("scenario", name_or_file, list(REGISTRY) + ["<file>.toml"])


def _check_keys(table: dict, allowed, where: str) -> None:
    extra = sorted(set(table) - set(allowed))
    if extra:
        import difflib

        hints = [f"{k!r}" + (f" (did you mean {difflib.get_close_matches(k, allowed, 1)[0]!r}?)"
                             if difflib.get_close_matches(k, allowed, 1) else "") for k in extra]
        raise ConfigError(f"{where}: unknown key(s) {', '.join(hints)}; valid are {', '.join(sorted(allowed))}")


def from_dict(d: dict, where: str = "scenario") -> Scenario:
    _check_keys(d, ("name", "seed", "duration_s", "scene", "operator", "cameras", "vision", "controller", "timing"), where)
    base = Scenario()
    sc = dict(d.get("scene", {}))
    _check_keys(sc, [f.name for f in dataclasses.fields(SceneConfig)] + ["width_px", "fov_reading"], f"{where} [scene]")
    optics = C270Optics(fov_reading=sc.pop("fov_reading", "diagonal"))
    if "width_px" in sc:
        optics = optics.at_width(int(sc.pop("width_px")))
    if "distractors" in sc:
        try:
            sc["distractors"] = tuple(Distractor(tuple(x[:3]), float(x[3]) if len(x) > 3 else 120.0) for x in sc["distractors"])
        except (TypeError, IndexError) as exc:
            raise ConfigError(f"{where} [scene] distractors must be [[x_mm, y_mm, z_mm, size_mm], ...]") from exc
    for key in ("station_offset_mm", "target_start_mm"):
        if key in sc:
            sc[key] = tuple(sc[key])
    scene = SceneConfig(optics=optics, **sc)
    op = d.get("operator", {})
    _check_keys(op, [f.name for f in dataclasses.fields(OperatorSettings)], f"{where} [operator]")
    if "tremor_hz" in op:
        op = {**op, "tremor_hz": tuple(op["tremor_hz"])}
    cams = dict(d.get("cameras", {}))
    cap_keys = [f.name for f in dataclasses.fields(CaptureSettings)]
    _check_keys(cams, ["lens", "renderer"] + cap_keys, f"{where} [cameras]")
    capture = CaptureSettings(**{k: cams.pop(k) for k in list(cams) if k in cap_keys})
    sections = {}
    for key, cls in (("vision", VisionSettings), ("controller", ControllerSettings), ("timing", TimingSettings)):
        t = d.get(key, {})
        _check_keys(t, [f.name for f in dataclasses.fields(cls)], f"{where} [{key}]")
        sections[key] = cls(**t)
    return Scenario(
        name=str(d.get("name", "custom")), scene=scene, operator=OperatorSettings(**op),
        cameras=CameraSettings(capture=capture, **cams), seed=int(d.get("seed", base.seed)),
        duration_s=float(d.get("duration_s", base.duration_s)), **sections,
    )


def load_toml(path: Path | str) -> Scenario:
    p = Path(path)
    data = read_toml(p, "scenario file")
    try:
        return from_dict(data, str(p))
    except TypeError as exc:
        raise ConfigError(f"{p}: {exc}") from exc
