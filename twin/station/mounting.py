"""Twin room (station, no MuJoCo): how the two webcams are really mounted on the arc — a seeded error of each
camera's pose against the drawing.

The thesis's cameras "could not be fixed properly to the arc": two webcams on their own clips, aligned by
hand. The defaults say what such a mounting gives [assumed, not measured]: each camera turned by a few tenths
of a degree about each axis (sigma 0.5 deg: a clip that is only hand-tight rocks by about that on a 30 mm
foot) and displaced by about a millimetre (sigma 1 mm). The errors are drawn once per station from ``seed``,
so a station is the same station every run; ``MountingErrors.none()`` is the drawing itself (a standard rig).

What they do: the true rig is no longer a standard rig (the right camera is not exactly 70 mm along the left
one's x, the rows are no longer aligned), and the left camera is no longer exactly ``Wobj_camera``, which the
robot keeps as the thesis printed it: a target the vision locates perfectly in the real left-camera frame is
sent to the robot in the drawing's frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from twin.errors import ConfigError


@dataclass(frozen=True)
class MountingErrors:
    rotation_sigma_deg: float = 0.5  # per axis, each camera [assumed]
    translation_sigma_mm: float = 1.0  # per axis, each camera [assumed]
    seed: int = 0  # the station: the same errors every run

    def __post_init__(self):
        for name, hi in (("rotation_sigma_deg", 10.0), ("translation_sigma_mm", 50.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= hi):
                raise ConfigError(f"mounting.{name} must be in [0, {hi:g}], got {v!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"mounting.seed must be a whole number >= 0, got {self.seed!r}")

    @classmethod
    def none(cls) -> "MountingErrors":
        return cls(0.0, 0.0, 0)

    @property
    def is_none(self) -> bool:
        return self.rotation_sigma_deg == 0.0 and self.translation_sigma_mm == 0.0

    def poses(self) -> tuple[pin.SE3, pin.SE3]:
        """The real pose of the left and of the right camera in its drawn pose (SE3, metres)."""
        if self.is_none:
            return pin.SE3.Identity(), pin.SE3.Identity()
        rng = np.random.default_rng(self.seed)
        out = []
        for _ in range(2):
            from scipy.spatial.transform import Rotation

            rot = Rotation.from_rotvec(np.radians(rng.normal(0.0, self.rotation_sigma_deg, 3))).as_matrix()
            out.append(pin.SE3(rot, rng.normal(0.0, self.translation_sigma_mm, 3) / 1000.0))
        return out[0], out[1]

    def summary(self) -> str:
        if self.is_none:
            return "none (the drawing's standard rig)"
        parts = []
        for side, M in zip(("left", "right"), self.poses()):
            from scipy.spatial.transform import Rotation

            ang = np.degrees(Rotation.from_matrix(np.array(M.rotation)).as_rotvec())
            parts.append(f"{side} {' / '.join(f'{a:+.2f}' for a in ang)} deg, "
                         f"{' / '.join(f'{v * 1000:+.1f}' for v in M.translation)} mm")
        return "; ".join(parts) + f" (seed {self.seed})"
