"""Twin room: the operator — target motions in the left-camera frame (mm), by name or from a CSV file.

Every motion is a function of time ``p(t)`` (mm, left-camera frame, OpenCV axes: z is depth, down from
the arc). A speed scale stretches time; an optional hand tremor (8-12 Hz, 1-2 mm, seeded) is added on top.

- ``thesis-demo``: the target starts away from the initial point, is brought to the thesis's initial
  point [-220, 175, 1500] mm, held, then moved slowly through the workspace (a closed loop inside the
  MATLAB program's box).
- ``hold``: the same approach, then held at the initial point (the pose scenarios turn the target there).
- ``figure-eight``: a horizontal figure eight around the initial point, with a gentle depth wave.
- ``steps``: 100 mm squares (holds at the corners, quick moves between them).
- ``random-walk``: a smooth seeded random path (sum of random sinusoids) inside the box.
- a CSV file of ``t_s, x_mm, y_mm, z_mm`` (header optional), interpolated smoothly with a monotone cubic
  (PCHIP: C1, no overshoot between the rows, so a hold in the file is a hold) and held at its ends.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from twin.errors import ConfigError, unknown_name

log = logging.getLogger(__name__)

INITIAL_POINT_MM = np.array([-220.0, 175.0, 1500.0])  # VisualServoing.m: VabsOld
APPROACH_FROM_MM = INITIAL_POINT_MM + np.array([260.0, -240.0, 150.0])  # where the operator picks the target up


def _smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)  # C2 ease in and out


def _segment(t, t0, t1, a, b):
    return a + (b - a) * _smoothstep((t - t0) / (t1 - t0))


def thesis_demo(t: float) -> np.ndarray:
    """Approach 0-3 s, hold 3-5 s, then a slow 24 s loop through the workspace (about 40 mm/s)."""
    if t < 3.0:
        return _segment(t, 0.0, 3.0, APPROACH_FROM_MM, INITIAL_POINT_MM)
    if t < 5.0:
        return INITIAL_POINT_MM.copy()
    w = 2.0 * math.pi * (t - 5.0) / 24.0
    ramp = _smoothstep((t - 5.0) / 2.0)
    return INITIAL_POINT_MM + ramp * np.array([150.0 * math.sin(w), -120.0 * (1.0 - math.cos(w)), 80.0 * math.sin(2 * w)])


def hold(t: float) -> np.ndarray:
    """The thesis-demo's approach (0-3 s), then held at the initial point: the pose scenarios turn the target there."""
    if t < 3.0:
        return _segment(t, 0.0, 3.0, APPROACH_FROM_MM, INITIAL_POINT_MM)
    return INITIAL_POINT_MM.copy()


def figure_eight(t: float) -> np.ndarray:
    w = 2.0 * math.pi * t / 16.0
    ramp = _smoothstep(t / 2.0)
    return INITIAL_POINT_MM + ramp * np.array([160.0 * math.sin(w), 90.0 * math.sin(2.0 * w), 60.0 * math.sin(w + 0.5)])


def steps(t: float) -> np.ndarray:
    """Corners of a 100 mm square, 2.5 s each: a 0.8 s move, then a hold."""
    corners = INITIAL_POINT_MM + np.array([[0, 0, 0], [100, 0, 0], [100, -100, 0], [0, -100, 0]], dtype=float)
    k = int(t // 2.5)
    tau = t - 2.5 * k
    a, b = corners[k % 4], corners[(k + 1) % 4]
    return _segment(tau, 0.0, 0.8, a, b) if k > 0 or tau >= 0 else a


@dataclass(frozen=True)
class RandomWalk:
    """A smooth random path: per axis, a sum of 4 sinusoids with seeded amplitudes, periods and phases."""

    seed: int = 0
    amplitude_mm: tuple[float, float, float] = (140.0, 120.0, 90.0)

    def __call__(self, t: float) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        periods = rng.uniform(6.0, 20.0, (3, 4))
        phases = rng.uniform(0.0, 2.0 * math.pi, (3, 4))
        weights = rng.dirichlet(np.ones(4), 3)
        ramp = _smoothstep(t / 2.0)
        out = np.sum(weights * (np.sin(2 * math.pi * t / periods + phases) - np.sin(phases)), axis=1)
        return INITIAL_POINT_MM + ramp * np.array(self.amplitude_mm) * out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def csv_path(path: Path | str) -> Callable[[float], np.ndarray]:
    """A path from a CSV of ``t_s, x_mm, y_mm, z_mm``: a monotone cubic (PCHIP) through the rows."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"operator CSV {p} not found")
    rows = []
    try:  # utf-8-sig: the byte-order mark a spreadsheet program writes first is not part of the first cell
        with open(p, newline="", encoding="utf-8-sig") as fh:
            lines = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p} is not UTF-8 text (byte {exc.start}); save the CSV as UTF-8") from None
    seen_data = False
    for i, row in enumerate(lines, start=1):
        if not row or not "".join(row).strip() or row[0].strip().startswith("#"):
            continue
        cells = [c.strip() for c in row[:4]]
        numeric = [_is_number(c) for c in cells]
        if not seen_data and not any(numeric):
            continue  # a header line: no cell is a number (t_s,x_mm,y_mm,z_mm)
        seen_data = True
        if len(row) < 4:
            raise ConfigError(f"{p}:{i}: expected 4 columns t_s, x_mm, y_mm, z_mm, got {len(row)}")
        if not all(numeric):
            bad = cells[numeric.index(False)]
            raise ConfigError(f"{p}:{i}: expected t_s, x_mm, y_mm, z_mm as numbers, got {bad!r} in {row!r}")
        rows.append([float(c) for c in cells])
    data = np.array(rows)
    if len(data) < 2:
        raise ConfigError(f"{p}: needs at least 2 rows of t_s, x_mm, y_mm, z_mm")
    if not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
        raise ConfigError(f"{p}: times must be finite and strictly increasing")
    from scipy.interpolate import PchipInterpolator  # imported when first used, not by every command's start

    spline = PchipInterpolator(data[:, 0], data[:, 1:])
    t0, t1 = data[0, 0], data[-1, 0]
    return lambda t: spline(min(max(t, t0), t1))


REGISTRY: dict[str, Callable[..., Callable[[float], np.ndarray]]] = {
    "thesis-demo": lambda seed: thesis_demo,
    "hold": lambda seed: hold,
    "figure-eight": lambda seed: figure_eight,
    "steps": lambda seed: steps,
    "random-walk": lambda seed: RandomWalk(seed),
}


#: The pose target's orientations over time (`twin.station.orientation.ORIENTATIONS`, the same names: a test
#: keeps them equal), named here so that reading a scenario does not import scipy.
ORIENTATION_NAMES = ("tilted", "wobble", "rotate-axes", "face-on")


@dataclass(frozen=True)
class OperatorSettings:
    """Which motion, how fast, and the tremor. ``name`` is a registry name or a path to a CSV file."""

    name: str = "thesis-demo"
    speed_scale: float = 1.0
    tremor_mm: float = 0.0  # amplitude; about 1-2 mm for a real hand
    tremor_hz: tuple[float, float] = (8.0, 12.0)
    # the pose target's turn (`twin.station.orientation`; a ball has no orientation) and when a hand covers part
    # of the tag: (start, end) s, or () for never
    orientation: str = "tilted"
    occlusion_s: tuple = ()

    def __post_init__(self):
        if not (0.05 <= self.speed_scale <= 20.0):
            raise ConfigError(f"speed_scale must be in [0.05, 20], got {self.speed_scale!r}")
        if not 0.0 <= self.tremor_mm <= 10.0:
            raise ConfigError(f"tremor_mm must be in [0, 10] mm, got {self.tremor_mm!r}")
        lo, hi = self.tremor_hz
        if not 0.0 < lo <= hi <= 50.0:
            raise ConfigError(f"tremor_hz must be (low, high) with 0 < low <= high <= 50, got {self.tremor_hz!r}")
        if self.name not in REGISTRY and not self.name.lower().endswith(".csv"):
            raise unknown_name("operator", self.name, list(REGISTRY) + ["<file>.csv"])
        if self.orientation not in ORIENTATION_NAMES:  # (the rotations themselves need scipy: imported when used)
            raise unknown_name("operator orientation", self.orientation, list(ORIENTATION_NAMES))
        occ = tuple(self.occlusion_s)
        if occ and not (len(occ) == 2 and all(isinstance(v, (int, float)) and math.isfinite(v) for v in occ)
                        and 0.0 <= occ[0] < occ[1]):
            raise ConfigError(f"occlusion_s must be [start, end] in s with 0 <= start < end, or [] for never; got {occ!r}")
        object.__setattr__(self, "occlusion_s", occ)


@dataclass
class Operator:
    """The target's position over time, ``p_mm(t)``, in the left-camera frame."""

    settings: OperatorSettings = field(default_factory=OperatorSettings)
    seed: int = 0

    def __post_init__(self):
        s = self.settings
        self._path = csv_path(s.name) if s.name.lower().endswith(".csv") else REGISTRY[s.name](self.seed)
        rng = np.random.default_rng(self.seed + 7919)
        self._tremor_f = rng.uniform(*s.tremor_hz, 3)
        self._tremor_phase = rng.uniform(0, 2 * math.pi, 3)

    def p_mm(self, t: float) -> np.ndarray:
        s = self.settings
        p = np.asarray(self._path(t * s.speed_scale), dtype=float)
        if s.tremor_mm > 0:
            p = p + s.tremor_mm * np.sin(2 * math.pi * self._tremor_f * t + self._tremor_phase)
        return p

    def p_m(self, t: float) -> np.ndarray:
        return self.p_mm(t) / 1000.0

    def R(self, t: float):
        """The pose target's rotation at time t (scipy `Rotation`, tag -> left camera)."""
        from twin.station.orientation import orientation

        return orientation(self.settings.orientation)(t * self.settings.speed_scale)

    def occluded(self, t: float) -> bool:
        occ = self.settings.occlusion_s
        return bool(occ) and occ[0] <= t < occ[1]
