"""Vision room: the thesis's post-processing stages of triangulated points (appendix A.1, section 2.8.2.7)
and the `Filter` protocol every filter of the slot follows.

Each stage is a plain function with the thesis's constant as its default. Positions are in mm in the
left-camera frame.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from vision.errors import SettingsError

log = logging.getLogger(__name__)


class State(enum.Enum):
    """The vision program's state per frame, one enum for the filters and the pipeline (the filters give
    the first four; detection gives the last two). The values are what metrics and logs write."""

    WAITING_FOR_START = "waiting for start"
    INITIALISING = "initialising"
    TRIANGULATING = "triangulating"
    OUT_OF_WORKSPACE = "out of workspace"
    NOT_DETECTED = "not detected"
    SEVERAL_OBJECTS = "several objects"
    MARKER_LOST = "marker lost"  # the pose target's tag is in neither image (issue 26): the robot holds


#: The filters' states are the vision program's (one enum, kept under the filters' old name).
FilterState = State


@dataclass(frozen=True)
class FilterSettings:
    """The thesis's constants (VisualServoing.m)."""

    initial_point_mm: tuple[float, float, float] = (-220.0, 175.0, 1500.0)  # VabsOld at start
    start_radius_mm: float = 200.0  # RS
    outlier_z_mm: tuple[float, float] = (0.0, 2000.0)  # z must be in [0, 2000)
    outlier_abs_y_mm: float = 650.0  # |y| < 650
    outlier_abs_x_mm: float = 750.0  # |x| < 750
    max_step_mm: float = 80.0  # r
    window: int = 6  # S
    workspace_max_x_mm: float = 280.0
    workspace_init_max_x_mm: float = 235.0
    workspace_abs_y_mm: float = 380.0
    workspace_min_z_mm: float = 1100.0

    def __post_init__(self):
        p = np.asarray(self.initial_point_mm, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise SettingsError(f"initial_point_mm must be 3 finite numbers, got {self.initial_point_mm!r}")
        object.__setattr__(self, "initial_point_mm", tuple(float(v) for v in p))
        for name in ("start_radius_mm", "outlier_abs_y_mm", "outlier_abs_x_mm", "max_step_mm", "workspace_abs_y_mm"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise SettingsError(f"{name} must be a positive number of mm, got {v!r}")
        if not isinstance(self.window, int) or self.window < 2:
            raise SettingsError(f"window (S) must be a whole number >= 2, got {self.window!r}")
        lo, hi = self.outlier_z_mm
        if not lo < hi:
            raise SettingsError(f"outlier_z_mm must be (low, high) with low < high, got {self.outlier_z_mm!r}")


# ---------------------------------------------------------------------- the stages
def start_gate(v_new, v_initial, radius_mm: float = 200.0) -> bool:
    """True once the target is within ``radius_mm`` of the initial point (inclusive, as ``<= RS^2``)."""
    d = np.asarray(v_new, dtype=float) - np.asarray(v_initial, dtype=float)
    return bool(d @ d <= radius_mm * radius_mm)


def outlier_gate(v_new, v_old, s: FilterSettings = FilterSettings()) -> np.ndarray:
    """A point outside the plausible box is replaced by the previous point (thesis: not discarded)."""
    x, y, z = np.asarray(v_new, dtype=float)
    lo, hi = s.outlier_z_mm
    if z >= hi or z < lo or abs(y) >= s.outlier_abs_y_mm or abs(x) >= s.outlier_abs_x_mm:
        return np.array(v_old, dtype=float)
    return np.array(v_new, dtype=float)


def matlab_max(v) -> float:
    """MATLAB's ``max`` of a vector: NaN entries are ignored (NaN only when every entry is NaN)."""
    return float(np.fmax.reduce(np.asarray(v, dtype=float)))


def step_limit(v_new, v_old, max_step_mm: float = 80.0) -> np.ndarray:
    """The step scaled by R over its largest component when that exceeds R (direction kept).

    As A.1 writes it: ``[C,i] = max(abs(Paso))`` ignores NaN, and a NaN ``C`` is not above R."""
    step = np.asarray(v_new, dtype=float) - np.asarray(v_old, dtype=float)
    c = matlab_max(np.abs(step))
    return step * (max_step_mm / c) if c > max_step_mm else step


def band_correction(window: np.ndarray, newest: int, v_old, z_half: bool = True) -> np.ndarray:
    """The moving-average band: the relative vector from ``v_old`` given the S points in ``window``.

    Per axis, with the mean m and the sample standard deviation s of the window: if the newest point is
    below ``m - s/2`` the axis goes to ``m - s``, above ``m + s/2`` to ``m + s``, else it does not move.
    The thesis moves Z only to ``m -+ s/2`` (``z_half``), unlike X and Y.
    """
    w = np.asarray(window, dtype=float)
    m = w.mean(axis=1)
    sd = w.std(axis=1, ddof=1)  # MATLAB's std normalises by N - 1
    target = np.asarray(w[:, newest], dtype=float)
    out = np.zeros(3)
    reach = np.array([1.0, 1.0, 0.5 if z_half else 1.0])
    for a in range(3):
        if target[a] < m[a] - sd[a] / 2.0:
            out[a] = m[a] - reach[a] * sd[a] - v_old[a]
        elif target[a] > m[a] + sd[a] / 2.0:
            out[a] = m[a] + reach[a] * sd[a] - v_old[a]
    return out


def in_workspace(v, initialising: bool, s: FilterSettings = FilterSettings()) -> bool:
    """The MATLAB's check before sending: x <= 280 (235 while initialising), |y| < 380, z >= 1100."""
    x, y, z = np.asarray(v, dtype=float)
    max_x = s.workspace_init_max_x_mm if initialising else s.workspace_max_x_mm
    return bool(x <= max_x and -s.workspace_abs_y_mm < y < s.workspace_abs_y_mm and z >= s.workspace_min_z_mm)


# ---------------------------------------------------------------------- the chain
def thesis_front(f, v_new) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """The stages before the smoothing slot, on a filter ``f`` with ``settings``, ``v_old`` and ``started``:
    start gate (None while waiting), outlier gate, step limiter. Returns (gated point, limited point, whether
    the limiter acted); marks the start."""
    s = f.settings
    v_new = np.asarray(v_new, dtype=float).reshape(3)
    if f.started == 0:
        if not start_gate(v_new, s.initial_point_mm, s.start_radius_mm):
            return None
        f.started = 1
        log.info("movement starts")
    v_new = outlier_gate(v_new, f.v_old, s)
    limited = f.v_old + step_limit(v_new, f.v_old, s.max_step_mm)
    return v_new, limited, bool(matlab_max(np.abs(v_new - f.v_old)) > s.max_step_mm)


@dataclass(frozen=True)
class FilterResult:
    state: FilterState
    send: np.ndarray | None  # the relative vector to send (mm), or None: nothing is sent
    v_filtered: np.ndarray | None  # VabsOld + PasoCorr (the point put in the window)
    v_corrected: np.ndarray | None  # VabsOld + Vrel (what the workspace check sees)
    step_scaled: bool = False  # the step limiter shortened this step


class Filter(Protocol):
    """What the pipeline's filter slot needs: ``reset()`` and one ``step`` per triangulated point (mm,
    left-camera frame). ``robot_mm`` is where the robot is expected to be (absolute-target mode), else None."""

    def reset(self) -> None: ...

    def step(self, v_new, robot_mm=None) -> FilterResult: ...


class Smoother(Protocol):
    """A smoother of the filter slot: built from its settings and the first point, then one update per point."""


    def __init__(self, settings, p0: np.ndarray): ...

    def update(self, z: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class SmootherSettings:
    """The settings of a smoother in the filter slot: each smoother has its own subclass (`KalmanSettings`,
    `OneEuroSettings`, a user's), registered with it under its ``kind`` (`vision.filters.register_smoother`).

    A settings file's ``[smoother]`` table names its ``kind`` (default ``kalman``); its other keys are that
    class's fields. ``dt_s`` is the nominal frame period every smoother is given (the twin's loop runs at about
    5 Hz; the thesis gives no figure)."""

    kind: ClassVar[str] = ""
    #: kind -> settings class, filled by `vision.filters.register_smoother`; a settings file's [smoother] table
    #: is read as the class its kind names (`vision.config`)
    KINDS: ClassVar[dict[str, type]] = {}
    DEFAULT_KIND: ClassVar[str] = "kalman"

    dt_s: float = 0.2

    def __post_init__(self):
        if not self.dt_s > 0:
            raise SettingsError(f"dt_s must be > 0, got {self.dt_s!r}")
