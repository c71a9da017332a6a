"""Vision room: `PipelineSettings`, what a preset is made of — detection, filters, triangulation, the smoother
slot and the pose target (its own module: the presets are built from it, and the pipeline runs them)."""

from __future__ import annotations

from dataclasses import dataclass, field

from vision.camera import THESIS_ITERATIONS
from vision.detect import DetectionSettings
from vision.errors import SettingsError
from vision.filters import FilterSettings, SmootherSettings
from vision.pose import PoseTargetSettings
from vision.triangulate import METHODS

#: comp_distortion_oulu converges in a few steps; more than this is a typo, and a frame would never end.
MAX_ITERATIONS = 1000


@dataclass(frozen=True)
class PipelineSettings:
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    filters: FilterSettings = field(default_factory=FilterSettings)
    triangulation: str = "midpoint"
    iterations: int = THESIS_ITERATIONS
    smoother: SmootherSettings | None = None  # None: the thesis's moving-average band
    absolute: bool = False  # send toward the estimate from the robot's reported position (needs feedback)
    # skew compensation: the right image is taken this long after the left one (thesis: 0.071 s); the left
    # centroid is extrapolated to the right image's instant from its motion between frames (0: off)
    skew_compensation_s: float = 0.0
    # the frame's text: significant digits of each number, as MATLAB's dlmwrite writes it by default (5, the
    # thesis's); 0 writes the shortest text that reads back to the same double (exact)
    frame_digits: int = 5
    # the pose target (issue 26): a marker whose position goes through the filters above and whose rotation is
    # filtered on SO(3) and sent as X:Y:Z:RX:RY:RZ (`vision.pose`); None: the thesis's white ball
    pose: "PoseTargetSettings | None" = None

    def __post_init__(self):
        if not isinstance(self.frame_digits, int) or not 0 <= self.frame_digits <= 17:
            raise SettingsError(f"frame_digits must be a whole number in 0..17 (0: exact), got {self.frame_digits!r}")
        if self.absolute and self.smoother is None:
            raise SettingsError("the absolute-target mode needs a smoother (kalman or one-euro) in the filter slot")
        if self.triangulation not in METHODS:
            raise SettingsError(f"unknown triangulation {self.triangulation!r}: valid are {', '.join(METHODS)}")
        if not 0.0 <= self.skew_compensation_s <= 1.0:
            raise SettingsError(f"skew_compensation_s must be in [0, 1] s, got {self.skew_compensation_s!r}")
        if not isinstance(self.iterations, int) or not 1 <= self.iterations <= MAX_ITERATIONS:
            raise SettingsError(f"iterations must be a whole number in 1..{MAX_ITERATIONS} (the thesis's is 20), "
                                f"got {self.iterations!r}")
