"""Vision room: the thesis's post-processing of triangulated points (appendix A.1, section 2.8.2.7).

Each stage is a plain function with the thesis's constant as its default; `ThesisFilter` chains them
exactly as the MATLAB main loop does and keeps its state (``VabsOld``, ``Empezar``, the ring of S points).
Positions are in mm in the left-camera frame.

Unusual choices of the thesis, kept in the preset and noted where they act:

- The reference of every relative vector is the previous *measurement* (``VabsOld := VabsNew``), not the
  robot's position: the robot integrates the vectors, so any error in one is never corrected later
  (drift by design).
- The band correction moves X and Y to mean +- sigma but Z only to mean +- sigma/2.
- An outlier is replaced by the previous point, which makes its step zero.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from vision.errors import SettingsError

log = logging.getLogger(__name__)


class FilterState(enum.Enum):
    WAITING_FOR_START = "waiting for start"
    INITIALISING = "initialising"
    TRIANGULATING = "triangulating"
    OUT_OF_WORKSPACE = "out of workspace"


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


def step_limit(v_new, v_old, max_step_mm: float = 80.0) -> np.ndarray:
    """The step scaled by R over its largest component when that exceeds R (direction kept)."""
    step = np.asarray(v_new, dtype=float) - np.asarray(v_old, dtype=float)
    c = float(np.max(np.abs(step)))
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
    return v_new, limited, bool(np.max(np.abs(v_new - f.v_old)) > s.max_step_mm)

@dataclass(frozen=True)
class FilterResult:
    state: FilterState
    send: np.ndarray | None  # the relative vector to send (mm), or None: nothing is sent
    v_filtered: np.ndarray | None  # VabsOld + PasoCorr (the point put in the window)
    v_corrected: np.ndarray | None  # VabsOld + Vrel (what the workspace check sees)
    step_scaled: bool = False  # the step limiter shortened this step


@dataclass
class ThesisFilter:
    """The MATLAB main loop's post-processing, point by point (one call per detected target)."""

    settings: FilterSettings = field(default_factory=FilterSettings)

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self.v_old = np.array(self.settings.initial_point_mm, dtype=float)  # VabsOld
        self.started = 0  # Empezar
        self.window = np.zeros((3, 0))  # FILTER
        self.slot = 0  # cont - 1

    def step(self, v_new) -> FilterResult:
        s = self.settings
        front = thesis_front(self, v_new)
        if front is None:
            return FilterResult(FilterState.WAITING_FOR_START, None, None, None)
        v_new, v_filtered, scaled = front
        if self.window.shape[1] < s.window:
            self.window = np.hstack([self.window, v_filtered.reshape(3, 1)])
        else:
            self.window[:, self.slot] = v_filtered
        newest = self.slot
        if self.window.shape[1] >= s.window:
            vrel = band_correction(self.window, newest, self.v_old)
        else:
            vrel = np.zeros(3)
        self.slot = (self.slot + 1) % s.window
        v_corrected = self.v_old + vrel
        initialising = self.started <= s.window
        if in_workspace(v_corrected, initialising=False, s=s) and not initialising:
            state, send = FilterState.TRIANGULATING, vrel
        elif in_workspace(v_corrected, initialising=True, s=s) and initialising:
            state, send = FilterState.INITIALISING, np.zeros(3)
        else:
            state, send = FilterState.OUT_OF_WORKSPACE, np.zeros(3)
        self.v_old = v_new  # the thesis: the next reference is this measurement, not the robot
        self.started += 1
        return FilterResult(state, send, v_filtered, v_corrected, scaled)


# ---------------------------------------------------------------------- beyond the thesis: the smoother slot
@dataclass(frozen=True)
class SmootherSettings:
    """Alternatives to the moving-average band, in the same slot of the chain.

    ``kind``: ``kalman`` (constant-velocity Kalman filter per axis: white-acceleration process noise
    ``q_mm_s2`` [mm/s^2 spectral density], measurement noise per axis ``r_mm``), or ``one-euro`` (Casiez et al.
    2012: cutoff ``min_cutoff_hz`` at rest, rising with speed by ``beta``, derivative cutoff
    ``d_cutoff_hz``). ``dt_s`` is the nominal frame period (the thesis's loop runs at about 5 Hz).
    """

    kind: str = "kalman"
    q_mm_s2: float = 2000.0
    r_mm: tuple[float, float, float] = (3.0, 3.0, 40.0)
    min_cutoff_hz: float = 1.0
    beta: float = 0.02
    d_cutoff_hz: float = 1.0
    dt_s: float = 0.2

    def __post_init__(self):
        if self.kind not in ("kalman", "one-euro"):
            raise SettingsError(f"unknown smoother {self.kind!r}: valid are kalman, one-euro")
        r = tuple(float(v) for v in self.r_mm)
        if len(r) != 3 or min(r) <= 0:
            raise SettingsError(f"r_mm must be 3 positive numbers, got {self.r_mm!r}")
        object.__setattr__(self, "r_mm", r)
        for name in ("q_mm_s2", "min_cutoff_hz", "d_cutoff_hz", "dt_s"):
            if not getattr(self, name) > 0:
                raise SettingsError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.beta < 0:
            raise SettingsError(f"beta must be >= 0, got {self.beta!r}")


class _Kalman:
    """Constant-velocity Kalman filter, independent per axis (state: position, velocity)."""

    def __init__(self, s: SmootherSettings, p0: np.ndarray):
        self.s = s
        self.x = np.zeros((3, 2))
        self.x[:, 0] = p0
        self.P = np.array([np.diag([r * r, 1e4]) for r in s.r_mm])

    def update(self, z: np.ndarray) -> np.ndarray:
        dt, q = self.s.dt_s, self.s.q_mm_s2
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        for a in range(3):
            x = F @ self.x[a]
            P = F @ self.P[a] @ F.T + Q
            S = P[0, 0] + self.s.r_mm[a] ** 2
            K = P[:, 0] / S
            x = x + K * (z[a] - x[0])
            P = P - np.outer(K, P[0, :])
            self.x[a], self.P[a] = x, P
        return self.x[:, 0].copy()


class _OneEuro:
    """The One Euro filter (Casiez, Roussel, Vogel, CHI 2012), per axis, at a fixed frame period."""

    def __init__(self, s: SmootherSettings, p0: np.ndarray):
        self.s = s
        self.x = np.array(p0, dtype=float)
        self.dx = np.zeros(3)

    @staticmethod
    def _alpha(cutoff: np.ndarray | float, dt: float):
        tau = 1.0 / (2.0 * math.pi * cutoff)
        return 1.0 / (1.0 + tau / dt)

    def update(self, z: np.ndarray) -> np.ndarray:
        dt = self.s.dt_s
        dz = (z - self.x) / dt
        a_d = self._alpha(self.s.d_cutoff_hz, dt)
        self.dx = a_d * dz + (1.0 - a_d) * self.dx
        cutoff = self.s.min_cutoff_hz + self.s.beta * np.abs(self.dx)
        a = self._alpha(cutoff, dt)
        self.x = a * z + (1.0 - a) * self.x
        return self.x.copy()


@dataclass
class SmoothedFilter:
    """The thesis's chain with a modern smoother in the band's slot.

    Start gate, outlier gate, step limiter, initialisation (the first S frames send zeros) and workspace
    check are the thesis's. The smoother estimates the target's position; the vector sent is the change of
    that estimate since the last frame sent — its reference is the filter's own estimate, not the previous
    raw measurement, so noise does not accumulate. In the absolute-target mode (`absolute_step`) the vector
    is instead the estimate minus the robot's reported position.
    """

    settings: FilterSettings = field(default_factory=FilterSettings)
    smoother: SmootherSettings = field(default_factory=SmootherSettings)

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self.v_old = np.array(self.settings.initial_point_mm, dtype=float)
        self.started = 0
        self.estimate = self.v_old.copy()
        self._impl = None

    def _smooth(self, z: np.ndarray) -> np.ndarray:
        if self._impl is None:
            self._impl = (_Kalman if self.smoother.kind == "kalman" else _OneEuro)(self.smoother, z)
            return z.copy()
        return self._impl.update(z)

    def step(self, v_new, robot_mm=None) -> FilterResult:
        s = self.settings
        first = self.started == 0
        front = thesis_front(self, v_new)
        if front is None:
            return FilterResult(FilterState.WAITING_FOR_START, None, None, None)
        if first:
            self.estimate = np.asarray(v_new, dtype=float).reshape(3).copy()
        v_new, limited, scaled = front
        est = self._smooth(limited)
        initialising = self.started <= s.window
        if robot_mm is not None:  # absolute-target mode: toward the estimate from where the robot is
            vrel = step_limit(est, np.asarray(robot_mm, dtype=float), s.max_step_mm)
            reference = np.asarray(robot_mm, dtype=float)
        else:
            vrel = est - self.estimate
            reference = self.estimate
        v_corrected = reference + vrel
        if initialising:
            ok = in_workspace(v_corrected, initialising=True, s=s)
            state, send = (FilterState.INITIALISING if ok else FilterState.OUT_OF_WORKSPACE), np.zeros(3)
            if robot_mm is None:
                vrel = np.zeros(3)
        elif in_workspace(v_corrected, initialising=False, s=s):
            state, send = FilterState.TRIANGULATING, vrel
        else:
            state, send = FilterState.OUT_OF_WORKSPACE, np.zeros(3)
            vrel = np.zeros(3)
        if robot_mm is None:
            self.estimate = self.estimate + (vrel if state is FilterState.TRIANGULATING else np.zeros(3))
            if initialising:
                self.estimate = est.copy()
        self.v_old = limited
        self.started += 1
        return FilterResult(state, send, est, v_corrected, scaled)
