"""Vision room: beyond the thesis — the thesis's chain with a smoother (a registry name) in the band's slot."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision.errors import SettingsError
from vision.filters.base import (
    FilterResult,
    FilterSettings,
    FilterState,
    in_workspace,
    step_limit,
    thesis_front,
)
from vision.filters.registry import SMOOTHERS


# ---------------------------------------------------------------------- beyond the thesis: the smoother slot
@dataclass(frozen=True)
class SmootherSettings:
    """Alternatives to the moving-average band, in the same slot of the chain.

    ``kind``: ``kalman`` (constant-velocity Kalman filter per axis: white-acceleration process noise
    ``q_mm_s2`` [mm/s^2 spectral density], measurement noise per axis ``r_mm``), or ``one-euro`` (Casiez et al.
    2012: cutoff ``min_cutoff_hz`` at rest, rising with speed by ``beta``, derivative cutoff
    ``d_cutoff_hz``). ``dt_s`` is the nominal frame period (the twin's loop runs at about 5 Hz; the thesis gives no figure).
    """

    kind: str = "kalman"
    q_mm_s2: float = 2000.0
    r_mm: tuple[float, float, float] = (3.0, 3.0, 40.0)
    min_cutoff_hz: float = 1.0
    beta: float = 0.02
    d_cutoff_hz: float = 1.0
    dt_s: float = 0.2

    def __post_init__(self):
        if self.kind not in SMOOTHERS:
            raise SettingsError(f"unknown smoother {self.kind!r}: valid are {', '.join(sorted(SMOOTHERS))}")
        r = tuple(float(v) for v in self.r_mm)
        if len(r) != 3 or min(r) <= 0:
            raise SettingsError(f"r_mm must be 3 positive numbers, got {self.r_mm!r}")
        object.__setattr__(self, "r_mm", r)
        for name in ("q_mm_s2", "min_cutoff_hz", "d_cutoff_hz", "dt_s"):
            if not getattr(self, name) > 0:
                raise SettingsError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.beta < 0:
            raise SettingsError(f"beta must be >= 0, got {self.beta!r}")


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
            self._impl = SMOOTHERS[self.smoother.kind](self.smoother, z)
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
