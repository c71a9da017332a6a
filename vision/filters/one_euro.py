"""Vision room: the One Euro filter (Casiez, Roussel, Vogel, CHI 2012), a smoother for the filter slot."""

from __future__ import annotations

import math

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vision.errors import SettingsError
from vision.filters.base import SmootherSettings


@dataclass(frozen=True)
class OneEuroSettings(SmootherSettings):
    """The One Euro filter's: cutoff ``min_cutoff_hz`` at rest, rising with speed by ``beta`` (per mm/s), the
    derivative's cutoff ``d_cutoff_hz``."""

    kind: ClassVar[str] = "one-euro"
    min_cutoff_hz: float = 1.0
    beta: float = 0.02
    d_cutoff_hz: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        for name in ("min_cutoff_hz", "d_cutoff_hz"):
            if not getattr(self, name) > 0:
                raise SettingsError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not self.beta >= 0:
            raise SettingsError(f"beta must be >= 0, got {self.beta!r}")


class OneEuroSmoother:
    """The One Euro filter (Casiez, Roussel, Vogel, CHI 2012), per axis, at a fixed frame period."""

    def __init__(self, s: OneEuroSettings, p0: np.ndarray):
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
