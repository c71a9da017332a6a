"""Vision room: a constant-velocity Kalman filter per axis, a smoother for the filter slot."""

from __future__ import annotations

import numpy as np

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the settings module imports the registry, which imports this one
    from vision.filters.smoothed import SmootherSettings


class KalmanSmoother:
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
