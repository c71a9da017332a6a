"""Vision room: filters on rotations done right (issue 26) — unit quaternions ``[w, x, y, z]`` (scalar first, as
RAPID's orient, EGM and MuJoCo have them) kept in one hemisphere (q and -q are one rotation: a filter that
averages them must see them on the same side), outlier rejection on the geodesic angle, and a constant-velocity
filter on SO(3): the state is a rotation and an angular velocity, predicted by the exponential map and corrected
by a fraction of the measured rotation's residual (an alpha-beta filter on the manifold). A lost measurement
(None) holds the last rotation (a state the caller reports), as a lost ball holds the robot; the first measurement
after the loss is taken as it is ("reacquired": the target may have turned meanwhile).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def normalized(q) -> np.ndarray:
    """A unit quaternion (``[w, x, y, z]``), w >= 0; ValueError for one of norm 0 or not finite."""
    q = np.asarray(q, dtype=float).reshape(4)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"a quaternion of norm {n}: not a rotation")
    q = q / n
    return q if q[0] >= 0 else -q


def same_hemisphere(q, ref) -> np.ndarray:
    """``q`` or ``-q``, whichever is nearer ``ref`` (the one a filter may average with ``ref``)."""
    q = np.asarray(q, dtype=float)
    return q if float(np.dot(q, ref)) >= 0 else -q


def multiply(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def conjugate(q) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def log(q) -> np.ndarray:
    """The rotation vector (rad) of a unit quaternion."""
    q = same_hemisphere(np.asarray(q, dtype=float), np.array([1.0, 0.0, 0.0, 0.0]))
    v = q[1:]
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return 2.0 * v
    return 2.0 * np.arctan2(s, q[0]) * v / s


def exp(r) -> np.ndarray:
    """The unit quaternion of a rotation vector (rad)."""
    r = np.asarray(r, dtype=float)
    a = float(np.linalg.norm(r))
    if a < 1e-12:
        return normalized(np.concatenate([[1.0], r / 2.0]))
    return np.concatenate([[np.cos(a / 2.0)], np.sin(a / 2.0) * r / a])


def geodesic_deg(a, b) -> float:
    """The angle between two rotations given as quaternions (deg), 0..180."""
    d = abs(float(np.dot(normalized(a), normalized(b))))
    return float(np.degrees(2.0 * np.arccos(min(1.0, d))))


def slerp(a, b, t: float) -> np.ndarray:
    """The rotation a fraction ``t`` of the way from ``a`` to ``b`` along the shorter arc."""
    a, b = normalized(a), same_hemisphere(normalized(b), normalized(a))
    return normalized(multiply(a, exp(t * log(multiply(conjugate(a), b)))))


@dataclass
class RotationFilter:
    """Constant angular velocity on SO(3), corrected by ``alpha`` of the rotation residual and ``beta`` of its
    rate; a measurement farther than ``reject_deg`` from the prediction is an outlier (counted, not used), and
    ``reject_limit`` outliers in a row take the measurement as the new start (the target really turned)."""

    alpha: float = 0.5
    beta: float = 0.1
    reject_deg: float = 20.0
    reject_limit: int = 3

    def __post_init__(self):
        if not (0.0 < self.alpha <= 1.0 and 0.0 <= self.beta <= 1.0):
            raise ValueError(f"alpha in (0, 1], beta in [0, 1]; got {self.alpha}, {self.beta}")
        if not self.reject_deg > 0:
            raise ValueError(f"reject_deg must be > 0, got {self.reject_deg}")
        self.q: np.ndarray | None = None
        self.w = np.zeros(3)  # rad/s, in the body frame
        self.rejected = 0
        self.rejected_in_row = 0
        self.state = "start"

    def update(self, q_meas, dt: float) -> np.ndarray | None:
        """The filtered rotation after a measurement (None: lost, the last rotation held)."""
        if q_meas is None:
            self.state = "lost" if self.q is not None else "start"
            self.w = np.zeros(3)  # held: no turn is extrapolated across the loss
            return self.q
        z = normalized(q_meas)
        if self.q is None:
            self.q, self.state = z, "tracking"
            return self.q
        if self.state == "lost":  # found again: the measurement is the state (the target may have turned meanwhile)
            self.q, self.w, self.state, self.rejected_in_row = z, np.zeros(3), "reacquired", 0
            return self.q
        pred = normalized(multiply(self.q, exp(self.w * dt)))
        z = same_hemisphere(z, pred)
        if geodesic_deg(z, pred) > self.reject_deg:
            self.rejected += 1
            self.rejected_in_row += 1
            if self.rejected_in_row < self.reject_limit:
                self.q, self.state = pred, "outlier"
                return self.q
            self.q, self.w, self.state, self.rejected_in_row = z, np.zeros(3), "restarted", 0
            return self.q
        self.rejected_in_row = 0
        r = log(multiply(conjugate(pred), z))  # the residual, in the body frame
        self.q = normalized(multiply(pred, exp(self.alpha * r)))
        if dt > 0:
            self.w = self.w + self.beta * r / dt
        self.state = "tracking"
        return self.q
