"""Controller room: IRB 120 kinematics with pinocchio, built from the robot's MJCF (the one source of truth).

Forward kinematics and the Jacobian come from pinocchio. The inverse is closed form: the IRB 120 has a
spherical wrist, so the wrist centre fixes axes 1-3 (two shoulder branches x two elbow branches) and the
wrist orientation fixes axes 4-6 (two wrist branches, and axis 6 repeats every full turn within its
+-400 deg range). The geometric constants of the closed form are read off the pinocchio model built from
the MJCF, and the model is checked to have the structure the closed form assumes.

Selection rule (what the emulated IRC5 uses, `Kinematics.select`):

1. With a programmed configuration (ConfJ/ConfL on, the IRC5 default), keep the solutions with the same
   ``cfx`` whose ``cf1``, ``cf4``, ``cf6`` are the programmed quarter turns or an adjacent one (a joint a
   hair across 0 deg changes its quarter count; the IRC5's configuration check tolerates one quadrant
   [likely]); prefer an exact match among them. If none is left, raise `ConfigurationError` (event 50080).
2. Among what is left (all solutions when no configuration is programmed), take the one closest to the
   current joints in the Euclidean norm of the joint difference (rad); ties go to the first found.

confdata follows the reference section 2: cf1, cf4, cf6 are quarter revolutions of axes 1, 4, 6
(``int(a / 90deg)`` for a >= 0, ``int(a / 90deg - 1)`` truncated toward zero for a < 0); cfx is
``4 * (wrist centre behind axis 1) + 2 * (wrist centre behind the lower arm) + (axis 5 negative)``
[likely: the ABB table of cfx for six-axis arms].
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from controller.errors import (
    ConfigurationError,
    JointLimitError,
    ModelError,
    OutsideReachError,
)

if TYPE_CHECKING:
    from controller.robot import RobotDescription

log = logging.getLogger(__name__)

#: Joint-space agreement required between a candidate and the pose it must reproduce (m and rad).
POSE_TOLERANCE = 1e-9
#: Wrist singularity: |sin q5| below this makes axes 4 and 6 collinear; q4 is then kept at its current value.
WRIST_SINGULAR = 1e-9
#: Shoulder singularity: wrist centre closer than this to axis 1 (m); q1 is then kept at its current value.
SHOULDER_SINGULAR = 1e-9

MAX_SPEED_NUMERIC = "irb120/max_joint_speed"


def default_mjcf_path() -> Path:
    """The IRB 120 description shipped with the project (``assets/irb120/irb120.xml``)."""
    from controller.robot import default_robot

    return default_robot().mjcf


def read_max_joint_speeds(mjcf: Path, numeric: str = MAX_SPEED_NUMERIC) -> np.ndarray:
    """Maximum joint speeds (rad/s) from the MJCF's ``<custom><numeric name="irb120/max_joint_speed">``."""
    try:
        root = ET.parse(mjcf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read robot description {mjcf}: {exc}") from exc
    for node in root.iter("numeric"):
        if node.get("name") == numeric:
            values = np.array([float(v) for v in node.get("data", "").split()])
            if values.shape != (6,) or not np.all(values > 0):
                raise ModelError(f"{numeric} in {mjcf} must hold 6 positive speeds, got {values}")
            return values
    raise ModelError(f"{mjcf} has no <numeric name=\"{numeric}\"> with the joint speed limits")


def quarter_revolutions(angle: float) -> int:
    """RAPID confdata quarter count of one axis angle (rad), as in the reference section 2."""
    a = math.degrees(angle) / 90.0
    return int(a) if a >= 0 else int(a - 1.0)


@dataclass(frozen=True)
class IKSolution:
    """One inverse-kinematics solution: the joints (rad) and their confdata ``(cf1, cf4, cf6, cfx)``."""

    q: np.ndarray
    conf: tuple[int, int, int, int]


class Kinematics:
    """Forward, differential and inverse kinematics of tool0 in the robot base."""

    def __init__(self, robot: "RobotDescription | Path | str | None" = None):
        """``robot``: a description, an MJCF with a ``robot.toml`` beside it, or None (the shipped IRB 120)."""
        from controller.robot import RobotDescription

        if not isinstance(robot, RobotDescription):
            robot = RobotDescription.for_mjcf(robot)
        self.robot = robot
        self.mjcf = Path(robot.mjcf)
        if not self.mjcf.is_file():
            raise ModelError(f"robot description not found: {self.mjcf}")
        try:
            self.model = pin.buildModelFromMJCF(str(self.mjcf))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"pinocchio cannot build a model from {self.mjcf}: {exc}") from exc
        self.data = self.model.createData()
        names = tuple(self.model.names[1:])
        if names != tuple(robot.joint_names) or len(names) != 6:
            raise ModelError(f"{self.mjcf}: expected the six joints {tuple(robot.joint_names)} of its robot.toml, "
                             f"found {names}")
        if not self.model.existFrame(robot.tool_site):
            raise ModelError(f"{self.mjcf}: no site named {robot.tool_site!r}")
        self.tool_frame = self.model.getFrameId(robot.tool_site)
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        self.max_speed = read_max_joint_speeds(self.mjcf, robot.max_speed_numeric)
        self.model.velocityLimit = self.max_speed.copy()
        self._read_geometry()

    # ------------------------------------------------------------------ model structure
    def _read_geometry(self) -> None:
        """Take the closed form's constants off the model and check the structure it assumes."""
        placements = [self.model.jointPlacements[i] for i in range(1, 7)]
        for i, placement in enumerate(placements, start=1):
            if not np.allclose(placement.rotation, np.eye(3), atol=1e-12):
                raise ModelError(f"joint_{i} frame is rotated; the closed-form inverse needs unrotated frames")
        p = [np.array(pl.translation) for pl in placements]
        axes = []
        for i in range(1, 7):
            jm = self.model.joints[i]
            short = jm.shortname()
            axes.append(short[-1].lower() if short.startswith("JointModelR") else short)
        if axes != ["z", "y", "y", "x", "y", "x"]:
            raise ModelError(f"joint axes {axes} are not the IRB 120's z, y, y, x, y, x")
        if not (np.allclose(p[0], 0) and np.allclose(p[1][:2], 0) and np.allclose(p[2][:2], 0)):
            raise ModelError("joints 1-3 must be stacked on axis 1 for the closed-form inverse")
        if not (np.allclose(p[3][1], 0) and np.allclose(p[4][1:], 0) and np.allclose(p[5][1:], 0)):
            raise ModelError("joints 4-6 must lie on the forearm axis for a spherical wrist")
        self.d1 = float(p[1][2])  # base -> axis 2 height
        self.l2 = float(p[2][2])  # lower arm, axis 2 -> axis 3
        self.forearm = p[3] + p[4]  # axis 3 -> wrist centre (axis 5), in link 3
        self.d6 = float(p[5][0])  # wrist centre -> flange
        self.l3 = float(np.hypot(self.forearm[0], self.forearm[2]))
        self.phi = float(math.atan2(self.forearm[2], self.forearm[0]))
        self.T_flange_tool0 = self.model.frames[self.tool_frame].placement
        if self.model.frames[self.tool_frame].parentJoint != 6:
            raise ModelError(f"{self.robot.tool_site} must be attached to the last link")

    # ------------------------------------------------------------------ forward
    def forward(self, q: np.ndarray) -> pin.SE3:
        """Pose of tool0 in the base for joints ``q`` (rad)."""
        q = self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.tool_frame])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6x6 Jacobian of tool0, rows ``[v; omega]`` in base-aligned axes at the tool0 origin."""
        q = self._check_q(q)
        return pin.computeFrameJacobian(
            self.model, self.data, q, self.tool_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def confdata(self, q: np.ndarray) -> tuple[int, int, int, int]:
        """RAPID confdata ``(cf1, cf4, cf6, cfx)`` of joints ``q``."""
        q1, q2, q3, q4, q5, q6 = (float(v) for v in q)
        r, h = self._wrist_in_arm_plane(q2, q3)
        behind_axis1 = r < 0.0
        behind_lower_arm = (math.cos(q2) * r - math.sin(q2) * h) < 0.0
        cfx = 4 * behind_axis1 + 2 * behind_lower_arm + (q5 < 0.0)
        return (quarter_revolutions(q1), quarter_revolutions(q4), quarter_revolutions(q6), int(cfx))

    def _wrist_in_arm_plane(self, q2: float, q3: float) -> tuple[float, float]:
        """Wrist centre relative to axis 2, in the arm plane: (reach along the turned x, height)."""
        fx, fz = self.forearm[0], self.forearm[2]
        q23 = q2 + q3
        r = self.l2 * math.sin(q2) + fx * math.cos(q23) + fz * math.sin(q23)
        h = self.l2 * math.cos(q2) - fx * math.sin(q23) + fz * math.cos(q23)
        return r, h

    # ------------------------------------------------------------------ inverse
    def inverse(self, T_base_tool0: pin.SE3 | np.ndarray, q_current: np.ndarray | None = None) -> list[IKSolution]:
        """Every joint solution within the limits that puts tool0 at the pose.

        Raises `OutsideReachError` when no arm configuration reaches the pose and `JointLimitError` when
        it is reached only with a joint outside its limits. ``q_current`` settles the singular cases
        (wrist centre on axis 1, axes 4 and 6 aligned) by keeping those joints where they are.
        """
        T = self._as_se3(T_base_tool0)
        q_ref = np.zeros(6) if q_current is None else self._check_q(q_current)
        T_flange = T * self.T_flange_tool0.inverse()
        R = np.array(T_flange.rotation)
        wc = np.array(T_flange.translation) - R[:, 0] * self.d6
        candidates = []
        for q1, r in self._shoulder(wc, q_ref[0]):
            h = wc[2] - self.d1
            k = (r * r + h * h - self.l2**2 - self.l3**2) / (2.0 * self.l2 * self.l3)
            if abs(k) > 1.0 + 1e-12:
                continue
            s = math.asin(max(-1.0, min(1.0, k)))
            for q3 in (self.phi - s, self.phi - math.pi + s):
                beta = q3 - self.phi
                q2 = math.atan2(r, h) - math.atan2(self.l3 * math.cos(beta), self.l2 - self.l3 * math.sin(beta))
                R03 = pin.utils.rotate("z", q1) @ pin.utils.rotate("y", q2 + q3)
                for q4, q5, q6 in self._wrist(R03.T @ R, q_ref[3]):
                    candidates.append(np.array([q1, q2, q3, q4, q5, q6]))
        if not candidates:
            raise OutsideReachError(
                f"position {np.round(np.array(T.translation) * 1000, 2).tolist()} mm is outside the reach of the IRB 120"
            )
        base = np.array(candidates)
        base[:, :5] = (base[:, :5] + math.pi) % (2.0 * math.pi) - math.pi
        # every base solution once, verified against the pose (the closed form is exact; this guards it)
        verified = []
        for q in base:
            err = pin.log6(self.forward(np.clip(q, self.lower - 2 * math.pi, self.upper + 2 * math.pi)).actInv(T)).vector
            if np.max(np.abs(err)) <= POSE_TOLERANCE * 1e3:
                verified.append(q)
            else:
                log.debug("dropping candidate %s: pose residual %.2e", q, np.max(np.abs(err)))
        if not verified:
            raise OutsideReachError("the closed-form inverse found no candidate that reproduces the pose")
        # axis 6 repeats every full turn inside its range: expand, then keep what is within the limits
        turns = 2.0 * math.pi * np.arange(-3, 4)
        allq = np.repeat(np.array(verified), len(turns), axis=0)
        allq[:, 5] += np.tile(turns, len(verified))
        ok = np.all((allq >= self.lower - 1e-12) & (allq <= self.upper + 1e-12), axis=1)
        inside = np.clip(allq[ok], self.lower, self.upper)
        if inside.shape[0] == 0:
            near = allq[np.argmin(np.abs(allq[:, 5] - np.clip(allq[:, 5], self.lower[5], self.upper[5])))]
            raise JointLimitError(
                f"pose reachable only outside the joint limits ({len(verified)} arm/wrist solution(s); "
                f"for example {_violations(near, self.lower, self.upper)})"
            )
        solutions = []
        for q in inside:
            if not any(np.max(np.abs(q - s.q)) < 1e-12 for s in solutions):
                solutions.append(IKSolution(q, self.confdata(q)))
        return solutions

    def select(
        self,
        solutions: list[IKSolution],
        q_current: np.ndarray,
        conf: tuple[int, int, int, int] | None = None,
    ) -> IKSolution:
        """Pick one solution by the module's selection rule (programmed confdata, else closest)."""
        q_current = self._check_q(q_current)
        pool = solutions
        if conf is not None:
            conf = tuple(int(c) for c in conf)
            exact = [s for s in solutions if s.conf == conf]
            pool = exact or [s for s in solutions if s.conf[3] == conf[3]
                             and all(abs(a - b) <= 1 for a, b in zip(s.conf[:3], conf[:3]))]
            if not pool:
                have = sorted({s.conf for s in solutions})
                raise ConfigurationError(f"no solution with confdata {list(conf)}; reachable configurations: {have}")
        return min(pool, key=lambda s: float(np.linalg.norm(s.q - q_current)))

    def solve(
        self,
        T_base_tool0: pin.SE3 | np.ndarray,
        q_current: np.ndarray,
        conf: tuple[int, int, int, int] | None = None,
    ) -> IKSolution:
        """`inverse` then `select`."""
        return self.select(self.inverse(T_base_tool0, q_current), q_current, conf)

    # ------------------------------------------------------------------ helpers
    def _shoulder(self, wc: np.ndarray, q1_current: float):
        rho = math.hypot(wc[0], wc[1])
        if rho < SHOULDER_SINGULAR:
            return [(q1_current, 0.0), (_wrap(q1_current + math.pi), 0.0)]
        q1 = math.atan2(wc[1], wc[0])
        return [(q1, rho), (_wrap(q1 + math.pi), -rho)]

    @staticmethod
    def _wrist(R36: np.ndarray, q4_current: float):
        """Axes 4-6 from ``R36 = Rx(q4) Ry(q5) Rx(q6)``: both wrist branches."""
        s5 = math.hypot(R36[1, 0], R36[2, 0])
        q5 = math.atan2(s5, R36[0, 0])
        if s5 < WRIST_SINGULAR:
            theta = math.atan2(R36[2, 1], R36[1, 1])  # Rx(q4 + q6)
            return [(q4_current, 0.0, theta - q4_current)]
        q4 = math.atan2(R36[1, 0], -R36[2, 0])
        q6 = math.atan2(R36[0, 1], R36[0, 2])
        return [(q4, q5, q6), (_wrap(q4 + math.pi), -q5, _wrap(q6 + math.pi))]

    def _check_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joint vector must be 6 finite angles in rad, got {q!r}")
        return q

    @staticmethod
    def _as_se3(T) -> pin.SE3:
        if isinstance(T, pin.SE3):
            return T
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"pose must be a pinocchio SE3 or a finite 4x4 matrix, got shape {T.shape}")
        return pin.SE3(T[:3, :3], T[:3, 3])


def _wrap(a: float) -> float:
    """Angle into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _violations(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> str:
    bad = [
        f"joint_{i + 1}={math.degrees(v):.1f} deg not in [{math.degrees(lo[i]):.1f}, {math.degrees(hi[i]):.1f}]"
        for i, v in enumerate(q)
        if v < lo[i] - 1e-12 or v > hi[i] + 1e-12
    ]
    return "; ".join(bad)
