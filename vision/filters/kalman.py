"""Vision room: a constant-velocity Kalman filter per axis, a smoother for the filter slot."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vision.errors import SettingsError
from vision.filters.base import SmootherSettings


@dataclass(frozen=True)
class KalmanSettings(SmootherSettings):
    """Constant-velocity Kalman filter per axis: white-acceleration process noise ``q_mm_s2`` [mm/s^2 spectral
    density], measurement noise per axis ``r_mm`` (x, y, z in the left camera's frame: depth is the noisiest)."""

    kind: ClassVar[str] = "kalman"
    q_mm_s2: float = 2000.0
    r_mm: tuple[float, float, float] = (3.0, 3.0, 40.0)

    def __post_init__(self):
        super().__post_init__()
        r = tuple(float(v) for v in self.r_mm)
        if len(r) != 3 or min(r) <= 0:
            raise SettingsError(f"r_mm must be 3 positive numbers, got {self.r_mm!r}")
        object.__setattr__(self, "r_mm", r)
        if not self.q_mm_s2 > 0:
            raise SettingsError(f"q_mm_s2 must be > 0, got {self.q_mm_s2!r}")


class KalmanSmoother:
    """Constant-velocity Kalman filter, independent per axis (state: position, velocity)."""

    def __init__(self, s: KalmanSettings, p0: np.ndarray):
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
