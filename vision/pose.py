"""Vision room: the pose stage of the pipeline (issue 26) — a marker target's position and orientation per pair,
and the relative rotation each frame carries.

Per pair: the tag's corners in each image (`vision.markers.MarkerDetector`), the pair's pose
(`vision.markers.stereo_pose`, the previous pose breaking a face-on tie), then the position goes through the
thesis's filters like the ball's triangulated point (the start gate, the outlier box, the 80 mm limiter, the
band), and the rotation through `vision.filters.rotation.RotationFilter` (one hemisphere, geodesic outlier
rejection, constant angular velocity). What is sent is the rotation since the orientation last sent,
``dR = R_now R_sent^T`` in the left camera's frame (Wobj_camera), limited to ``max_turn_deg`` per frame (the
rotation's step limiter) and zero inside ``deadband_deg`` (the noise floor, as the thesis's band keeps the
position), written as ZYX Euler angles in degrees (`controller.transport.files.POSE_FIELDS`). The robot's program
turns its tool by it (`thesis-pose`: ``OrientZYX(RZ, RY, RX) * CRobT().rot``), so the tool's orientation change
since the start follows the target's.

A restart of the rotation filter (several pairs in a row far from its prediction: a face-on flip corrected, or a
turn faster than the filter follows) takes the new orientation as the reference without turning the tool: a flip
of the vision is never a jump of the tool. A lost marker (no corners in either image) holds the robot: the pair's state is ``marker lost`` and the frame is
all zeros, as a lost ball's; an ambiguous pose without a previous one to choose holds the orientation (the
position still moves).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision.errors import SettingsError
from vision.filters.rotation import RotationFilter, exp, log, multiply, conjugate, normalized
from vision.markers import MarkerDetector, MarkerSpec, Pose, stereo_pose


@dataclass(frozen=True)
class RotationSettings:
    """The rotation's filter and limits [assumed: the twin's choices, tuned on the rendered scenarios]."""

    alpha: float = 0.5  # the share of the residual taken per pair
    beta: float = 0.1  # the share of the residual's rate taken into the angular velocity
    reject_deg: float = 20.0  # a measurement this far from the prediction is an outlier
    reject_limit: int = 3  # outliers in a row that restart the filter on the measurement
    max_turn_deg: float = 10.0  # the largest rotation one frame carries (the rotation's step limiter)
    deadband_deg: float = 0.3  # a rotation since the last one sent under this is not sent

    def __post_init__(self):
        if not (0.0 < self.alpha <= 1.0 and 0.0 <= self.beta <= 1.0):
            raise SettingsError(f"rotation alpha must be in (0, 1] and beta in [0, 1], got {self.alpha!r}, {self.beta!r}")
        for name, lo, hi in (("reject_deg", 0.1, 180.0), ("max_turn_deg", 0.1, 90.0), ("deadband_deg", 0.0, 10.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and lo <= v <= hi):
                raise SettingsError(f"rotation {name} must be in [{lo:g}, {hi:g}] deg, got {v!r}")
        if not isinstance(self.reject_limit, int) or self.reject_limit < 1:
            raise SettingsError(f"rotation reject_limit must be a whole number >= 1, got {self.reject_limit!r}")


@dataclass(frozen=True)
class PoseTargetSettings:
    """The marker the target carries and the rotation's settings."""

    marker: MarkerSpec = field(default_factory=MarkerSpec)
    rotation: RotationSettings = field(default_factory=RotationSettings)


def quat_of(R: np.ndarray) -> np.ndarray:
    """A rotation matrix's unit quaternion ``[w, x, y, z]`` (w >= 0)."""
    from scipy.spatial.transform import Rotation

    return normalized(Rotation.from_matrix(R).as_quat(scalar_first=True))


def zyx_deg(q) -> np.ndarray:
    """A rotation's ``(RX, RY, RZ)``: the angles of ``Rz(RZ) Ry(RY) Rx(RX)`` in degrees (RAPID's OrientZYX)."""
    from scipy.spatial.transform import Rotation

    rz, ry, rx = Rotation.from_quat(normalized(q), scalar_first=True).as_euler("ZYX", degrees=True)
    return np.array([rx, ry, rz])


@dataclass
class PoseResult:
    pose: Pose  # the pair's pose (left camera, mm)
    corners: tuple  # (left, right) 4 x 2 corners or None each
    q_filtered: np.ndarray | None  # the filtered orientation (w, x, y, z), marker -> left camera
    rotation_state: str  # the filter's: start, tracking, outlier, restarted, lost, held (ambiguous)


class PoseStage:
    """Corners, the pair's pose and the rotation filter; ``turn(q, started, sending)`` gives the frame's rotation fields."""

    def __init__(self, rig, settings: PoseTargetSettings):
        self.rig, self.settings = rig, settings
        self.detector = MarkerDetector(settings.marker)
        r = settings.rotation
        self.filter = RotationFilter(r.alpha, r.beta, r.reject_deg, r.reject_limit)
        self.previous: Pose | None = None
        self.q_sent: np.ndarray | None = None  # the orientation the robot was last told to follow
        self._t: float | None = None
        self._corners: tuple = (None, None)  # the last pair's corners: where the tag is looked for first

    def reset(self) -> None:
        r = self.settings.rotation
        self.filter = RotationFilter(r.alpha, r.beta, r.reject_deg, r.reject_limit)
        self.previous, self.q_sent, self._t, self._corners = None, None, None, (None, None)

    def measure(self, left: np.ndarray, right: np.ndarray, t: float | None) -> PoseResult:
        last = self._corners
        cl, cr = self.detector.corners(left, last[0]), self.detector.corners(right, last[1])
        self._corners = (cl, cr)
        pose = stereo_pose(cl, cr, self.rig, self.settings.marker, self.previous)
        dt = 0.2 if t is None or self._t is None or not 0 < t - self._t < 5.0 else t - self._t
        self._t = t if t is not None else self._t
        if pose.state == "lost":
            q = self.filter.update(None, dt)
            return PoseResult(pose, (cl, cr), q, "lost")
        tie = pose.state == "ambiguous" and (self.previous is None or self.previous.R is None)
        self.previous = pose
        if tie:  # neither the other camera nor a previous pose told the two solutions apart: hold the rotation
            return PoseResult(pose, (cl, cr), self.filter.q, "held")
        q = self.filter.update(quat_of(pose.R), dt)
        return PoseResult(pose, (cl, cr), q, self.filter.state)

    def turn(self, q: np.ndarray | None, started: bool, sending: bool) -> np.ndarray:
        """The frame's ``(RX, RY, RZ)`` (deg): the filtered orientation since the one last sent, limited. Before the
        movement starts the reference follows the target (the robot's start is the target's orientation then);
        zeros while nothing moves (a lost marker, out of the workspace) and inside the dead band."""
        if q is None:
            return np.zeros(3)
        if not started or self.q_sent is None:
            self.q_sent = q.copy()
            return np.zeros(3)
        if not sending:
            return np.zeros(3)
        if self.filter.state == "restarted":  # a discontinuity of the vision (a flip corrected, a fast turn): the
            self.q_sent = q.copy()  # tool keeps its orientation and the new one is the reference, never a jump
            return np.zeros(3)
        r = log(multiply(q, conjugate(self.q_sent)))  # the rotation since, in the camera frame (left-multiplied)
        angle = float(np.degrees(np.linalg.norm(r)))
        s = self.settings.rotation
        if angle < s.deadband_deg:
            return np.zeros(3)
        if angle > s.max_turn_deg:
            r = r * (s.max_turn_deg / angle)
        d = exp(r)
        self.q_sent = normalized(multiply(d, self.q_sent))
        return zyx_deg(d)
