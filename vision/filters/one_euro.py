"""Vision room: the One Euro filter (Casiez, Roussel, Vogel, CHI 2012), a smoother for the filter slot."""

from __future__ import annotations

import math

import numpy as np

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the settings module imports the registry, which imports this one
    from vision.filters.smoothed import SmootherSettings


class OneEuroSmoother:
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
