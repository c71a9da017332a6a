"""Vision room: the thesis's post-processing of triangulated points (appendix A.1, section 2.8.2.7).

`ThesisFilter` chains the stages of `vision.filters.base` exactly as the MATLAB main loop does and keeps
its state (``VabsOld``, ``Empezar``, the ring of S points). Positions are in mm in the left-camera frame.

Unusual choices of the thesis, kept in the preset and noted where they act:

- The reference of every relative vector is the previous *measurement* (``VabsOld := VabsNew``), not the
  robot's position: the robot integrates the vectors, so any error in one is never corrected later
  (drift by design).
- The band correction moves X and Y to mean +- sigma but Z only to mean +- sigma/2.
- An outlier is replaced by the previous point, which makes its step zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision.filters.base import (
    FilterResult,
    FilterSettings,
    FilterState,
    band_correction,
    in_workspace,
    thesis_front,
)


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

    def step(self, v_new, robot_mm=None) -> FilterResult:
        """One detected point; ``robot_mm`` is accepted for the `Filter` protocol and not used (the thesis
        never looks at the robot)."""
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
