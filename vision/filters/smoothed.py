"""Vision room: beyond the thesis — the thesis's chain with a smoother (a registry name) in the band's slot."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision.errors import SettingsError
from vision.filters.base import (
    FilterResult,
    FilterSettings,
    FilterState,
    SmootherSettings,
    in_workspace,
    step_limit,
    thesis_front,
)
from vision.filters.kalman import KalmanSettings
from vision.filters.registry import SMOOTHERS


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
    smoother: SmootherSettings = field(default_factory=KalmanSettings)

    def __post_init__(self):
        if self.smoother.kind not in SMOOTHERS:
            raise SettingsError(f"no smoother is registered for {type(self.smoother).__name__} (kind "
                                f"{self.smoother.kind!r}): vision.filters.register_smoother(name, cls, settings)")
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
